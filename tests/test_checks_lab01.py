"""pglab.checks.lab01_reinforce_cartpole: correct answers (written here from the closed forms) pass, and each
typical wrong answer fails with the message that names its mistake."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pglab.analysis.lab01_reinforce_cartpole import ScoreSamples
from pglab.checks import ExerciseError
from pglab.checks import lab01_reinforce_cartpole as check


def phi(x: float) -> float:
    return 0.5 * (1.0 + math.erf(x / math.sqrt(2.0)))


def p_clipped(mu, sigma, bound=1.0):
    return phi((-bound - mu) / sigma) + 1.0 - phi((bound - mu) / sigma)


def test_exercise_1_accepts_the_closed_form(capsys):
    check.exercise_1(p_clipped)
    assert "Exercise 1: correct. P(|a| > 1) = 0.6547" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("wrong", "message"),
    [
        (lambda m, s, b=1.0: 1.0 - p_clipped(m, s, b), "NOT clipped"),
        (lambda m, s, b=1.0: 1.0 - phi((b - m) / s), "one tail only"),
        (lambda m, s, b=1.0: p_clipped(m, s * s, b), "divided by the variance"),
        (lambda m, s, b=1.0: p_clipped(0.0, s, b), "ignores the mean"),
        (lambda m, s, b=1.0: p_clipped(m, s, 1.0), "ignores `bound`"),
        (lambda m, s, b=1.0: 2 * p_clipped(m, s, b), "lies in \\[0, 1\\]"),
        (lambda m, s, b=1.0: p_clipped(m, s, b) + 0.01, "Φ\\(\\(-bound - mu\\)/sigma\\)"),
        (lambda m, s, b=1.0: [p_clipped(m, s, b)], "should return one number, got list"),
    ],
)
def test_exercise_1_names_the_mistake(wrong, message):
    with pytest.raises(ExerciseError, match=f"^Exercise 1: .*{message}"):
        check.exercise_1(wrong)


def returns_to_go(rewards, gamma):
    """Written from the definition v_t = sum_k gamma^(k-t) r_k (quadratic, on purpose independent)."""
    n = len(rewards)
    return np.array([sum(gamma ** (k - t) * rewards[k] for k in range(t, n)) for t in range(n)])


def standardized(v, eps=1e-8):
    v = np.asarray(v)
    return (v - v.mean()) / (np.sqrt(((v - v.mean()) ** 2).mean()) + eps)


def test_exercise_2_accepts_the_definition(capsys):
    check.exercise_2(returns_to_go, standardized)
    assert capsys.readouterr().out.startswith("Exercise 2: correct.")


@pytest.mark.parametrize(
    ("wrong", "message"),
    [
        (lambda r, g: returns_to_go(r, g) - np.asarray(r), "must include r_t itself"),
        (lambda r, g: np.append(returns_to_go(r, g)[1:], 0.0), "off by one: your v_t is v_\\{t\\+1\\}"),
        (
            lambda r, g: np.array([sum(g ** (t - k) * r[k] for k in range(t + 1)) for t in range(len(r))]),
            "(BEFORE t|reverse order)",
        ),
        (lambda r, g: np.cumsum(np.asarray(r)[::-1])[::-1], "did not discount"),
        (
            lambda r, g: np.array([sum(g**k * r[k] for k in range(t, len(r))) for t in range(len(r))]),
            "from the episode's start",
        ),
        (lambda r, g: np.full(len(r), returns_to_go(r, g)[0]), "whole episode's return"),
        (lambda r, g: returns_to_go(r, g)[::-1], "reverse order"),
        (lambda r, g: returns_to_go(r, g)[:-1], "should have shape \\(4,\\), got shape \\(3,\\)"),
        (lambda r, g: returns_to_go(r, g) * 1.1, "expected"),
    ],
)
def test_exercise_2_names_the_returns_to_go_mistake(wrong, message):
    with pytest.raises(ExerciseError, match=f"^Exercise 2: returns_to_go.*{message}"):
        check.exercise_2(wrong, standardized)


def test_exercise_2_tells_a_forward_sum_from_reversed_returns_on_uneven_rewards():
    rewards = [1.0, 2.0, 0.0, -1.0, 3.0]
    forward = np.array([sum(0.9 ** (t - k) * rewards[k] for k in range(t + 1)) for t in range(5)])
    assert "BEFORE t" in check._returns_diagnosis(np.array(rewards), 0.9, forward)
    assert "reverse order" in check._returns_diagnosis(
        np.array(rewards), 0.9, returns_to_go(rewards, 0.9)[::-1]
    )


@pytest.mark.parametrize(
    ("wrong", "message"),
    [
        (lambda v, eps=1e-8: (v - v.mean()) / (v.std(ddof=1) + eps), "population std"),
        (lambda v, eps=1e-8: v / (v.std() + eps), "subtract the episode's mean"),
        (lambda v, eps=1e-8: (v - v.mean()) / (v.var() + eps), "divided by the variance"),
        (lambda v, eps=1e-8: (v - v.mean()) / v.std(), "contains NaN"),  # a constant episode: 0 / 0
        (lambda v, eps=1e-8: np.maximum((v - v.mean()) / (v.std() + eps), 0.0), "mean 0"),
    ],
)
def test_exercise_2_names_the_standardized_mistake(wrong, message):
    with np.errstate(invalid="ignore", divide="ignore"):
        with pytest.raises(ExerciseError, match=f"^Exercise 2: standardized.*{message}"):
            check.exercise_2(returns_to_go, wrong)


def best_baseline(samples: ScoreSamples) -> float:
    """The minimiser of the parabola tr Cov(w - B p) found by evaluating it at three points (independent)."""

    def variance(b):
        return np.var(samples.weighted - b * samples.plain, axis=0, ddof=1).sum()

    v0, v1, v2 = variance(0.0), variance(1.0), variance(2.0)
    curvature, slope = (v2 - 2 * v1 + v0) / 2, v1 - v0 - (v2 - 2 * v1 + v0) / 2
    return -slope / (2 * curvature)


def test_exercise_3_accepts_the_parabola_minimum(capsys):
    check.exercise_3(best_baseline)
    assert capsys.readouterr().out.startswith("Exercise 3: correct. B* = ")


def _raw(samples):
    return float((samples.weighted * samples.plain).sum() / (samples.plain**2).sum())


@pytest.mark.parametrize(
    ("wrong", "message"),
    [
        (_raw, "subtract each parameter's mean"),
        (lambda s: 1.0 / best_baseline(s), "upside down"),
        (lambda s: -best_baseline(s), "wrong sign"),
        (lambda s: best_baseline(s) + 1.0, "Set d/dB"),
        (lambda s: np.array([1.0, 2.0]), "one number"),
    ],
)
def test_exercise_3_names_the_mistake(wrong, message):
    with pytest.raises(ExerciseError, match=f"^Exercise 3: .*{message}"):
        check.exercise_3(wrong)


def test_a_stub_raises_its_own_message_through_the_check():
    def stub(*_):
        raise NotImplementedError("Exercise 1: write it")

    with pytest.raises(NotImplementedError, match="Exercise 1: write it"):
        check.exercise_1(stub)
