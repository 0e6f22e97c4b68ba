"""pglab.checks.lab02_actor_critic: answers written here from the definitions pass, and each typical mistake
fails with the message that names it."""

from __future__ import annotations

import numpy as np
import pytest

from pglab.checks import ExerciseError
from pglab.checks import lab02_actor_critic as check


def td_target(rewards, next_values, terminated, gamma):
    return np.array(
        [
            r + (0.0 if done else gamma * v)
            for r, v, done in zip(rewards, next_values, terminated, strict=True)
        ]
    )


@pytest.mark.parametrize(
    ("wrong", "message"),
    [
        (lambda r, v, d, g: r + g * v, "no next state"),
        (lambda r, v, d, g: r + g * np.where(d, v, 0.0), "inverted"),
        (lambda r, v, d, g: r + np.where(d, 0.0, v), "forgot the discount"),
        (lambda r, v, d, g: g * r + np.where(d, 0.0, v), "not the reward"),
        (lambda r, v, d, g: td_target(r, v, d, g)[:-1], "shape \\(5,\\)"),
    ],
)
def test_exercise_1(wrong, message, capsys):
    check.exercise_1(td_target)
    assert capsys.readouterr().out.startswith("Exercise 1: correct.")
    with pytest.raises(ExerciseError, match=f"^Exercise 1: .*{message}"):
        check.exercise_1(wrong)


def n_step_return(rewards, states, values, gamma, n):
    """A step-by-step loop, written independently of pglab's vectorised one."""
    total = 0.0
    for k in range(len(rewards)):
        if k == n:
            return total + gamma**n * values[states[n]]
        total += gamma**k * rewards[k]
    return total


def _head(r, n, g):
    m = min(n, len(r))
    return float(sum(g**k * r[k] for k in range(m)))


@pytest.mark.parametrize(
    ("wrong", "message"),
    [
        (lambda r, s, v, g, n: _head(r, n, g), "forgot to bootstrap"),
        (
            lambda r, s, v, g, n: _head(r, n, g) + (g ** (n - 1) * v[s[n]] if n < len(r) else 0.0),
            "γ\\^n, not γ\\^\\(n-1\\)",
        ),
        (lambda r, s, v, g, n: _head(r, n, g) + (g**n * v[s[n - 1]] if n < len(r) else 0.0), "off by one"),
        (lambda r, s, v, g, n: _head(r, 10**6, g), "every reward|bootstrap"),
        (lambda r, s, v, g, n: _head(r, n, g) + g**n * v[s[min(n, len(r) - 1)]], "ended before n steps"),
        (lambda r, s, v, g, n: [n_step_return(r, s, v, g, n)], "one number"),
    ],
)
def test_exercise_2(wrong, message, capsys):
    check.exercise_2(n_step_return)
    assert capsys.readouterr().out.startswith("Exercise 2: correct.")
    with pytest.raises(ExerciseError, match=f"^Exercise 2: .*({message})"):
        check.exercise_2(wrong)


def clipped_objective(ratio, advantage, eps):
    out = []
    for r, a in zip(ratio, advantage, strict=True):
        clipped_r = min(max(r, 1 - eps), 1 + eps)
        out.append(min(r * a, clipped_r * a))
    return np.array(out)


@pytest.mark.parametrize(
    ("wrong", "message"),
    [
        (lambda r, a, e: -clipped_objective(r, a, e), "the loss"),
        (lambda r, a, e: np.clip(r, 1 - e, 1 + e) * a, "without the min"),
        (lambda r, a, e: np.maximum(r * a, np.clip(r, 1 - e, 1 + e) * a), "not the max"),
        (lambda r, a, e: r * a, "did not clip"),
        (lambda r, a, e: np.minimum(r * a, r * np.clip(a, -e, e)), "not the advantage"),
        (lambda r, a, e: np.minimum(r * a, np.clip(r, -e, e) * a), "not \\[-ε, ε\\]"),
        (lambda r, a, e: clipped_objective(r, a, e).mean(), "shape"),
    ],
)
def test_exercise_3(wrong, message, capsys):
    check.exercise_3(clipped_objective)
    assert capsys.readouterr().out.startswith("Exercise 3: correct.")
    with pytest.raises(ExerciseError, match=f"^Exercise 3: .*{message}"):
        check.exercise_3(wrong)


def episodes_to_solve(returns, threshold, window):
    for end in range(window, len(returns) + 1):
        if np.mean(returns[end - window : end]) >= threshold:
            return end
    return None


def _partial_windows(returns, threshold, window):
    for end in range(1, len(returns) + 1):
        if np.mean(returns[max(0, end - window) : end]) >= threshold:
            return end
    return None


@pytest.mark.parametrize(
    ("wrong", "message"),
    [
        (
            lambda r, t, w: (lambda e: None if e is None else e - 1)(episodes_to_solve(r, t, w)),
            "count episodes from 1",
        ),
        (_partial_windows, "full episodes"),
        (lambda r, t, w: episodes_to_solve(r, t + 1e-9, w), "≥, not >"),
        (lambda r, t, w: episodes_to_solve(r, t, w) or len(r), "return None"),
    ],
)
def test_exercise_4(wrong, message, capsys):
    check.exercise_4(episodes_to_solve)
    assert capsys.readouterr().out.startswith("Exercise 4: correct.")
    with pytest.raises(ExerciseError, match=f"^Exercise 4: .*{message}"):
        check.exercise_4(wrong)
