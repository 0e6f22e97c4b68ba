"""pglab.checks.lab03_off_policy: answers written here from the definitions pass, typical mistakes fail with
the message that names them."""

from __future__ import annotations

import numpy as np
import pytest

from pglab.checks import ExerciseError
from pglab.checks import lab03_off_policy as check


def episode_ratio(pi, b, states, actions):
    rho = 1.0
    for s, a in zip(states, actions, strict=True):
        rho *= pi[s][a] / b[s][a]
    return rho


def _steps(pi, b, s, a):
    return np.asarray(pi)[s, a] / np.asarray(b)[s, a]


@pytest.mark.parametrize(
    ("wrong", "message"),
    [
        (lambda pi, b, s, a: episode_ratio(b, pi, s, a), "upside down"),
        (lambda pi, b, s, a: _steps(pi, b, s, a).sum(), "summed"),
        (lambda pi, b, s, a: _steps(pi, b, s, a).mean(), "averaged"),
        (lambda pi, b, s, a: _steps(pi, b, s, a)[-1], "last step only"),
        (lambda pi, b, s, a: np.log(_steps(pi, b, s, a)).sum(), "log rho"),
        (lambda pi, b, s, a: np.prod(np.asarray(pi)[s, a]), "divide by the behaviour"),
    ],
)
def test_exercise_1(wrong, message, capsys):
    check.exercise_1(episode_ratio)
    assert capsys.readouterr().out.startswith("Exercise 1: correct.")
    with pytest.raises(ExerciseError, match=f"^Exercise 1: .*{message}"):
        check.exercise_1(wrong)


def ordinary_is(returns, ratios):
    return sum(r * g for r, g in zip(ratios, returns, strict=True)) / len(returns)


def weighted_is(returns, ratios):
    return sum(r * g for r, g in zip(ratios, returns, strict=True)) / sum(ratios)


@pytest.mark.parametrize(
    ("ordinary", "weighted", "message"),
    [
        (weighted_is, ordinary_is, "swapped"),
        (lambda g, r: np.mean(g), weighted_is, "ignored the ratios"),
        (lambda g, r: np.mean(np.asarray(g) / r), weighted_is, "do not divide"),
        (lambda g, r: np.sum(np.asarray(r) * g), weighted_is, "returned the sum"),
        (ordinary_is, lambda g, r: np.mean(g), "ignored the ratios"),
    ],
)
def test_exercise_2(ordinary, weighted, message, capsys):
    check.exercise_2(ordinary_is, weighted_is)
    assert capsys.readouterr().out.startswith("Exercise 2: correct.")
    with pytest.raises(ExerciseError, match=f"^Exercise 2: .*{message}"):
        check.exercise_2(ordinary, weighted)


def visit_distribution(P_b, mu0):
    """Power iteration of the occupancy, summed (independent of the linear solve)."""
    visits, occupancy = np.zeros(len(mu0)), np.asarray(mu0, float)
    for _ in range(5_000):
        visits += occupancy
        occupancy = P_b.T @ occupancy
    return visits / visits.sum()


@pytest.mark.parametrize(
    ("wrong", "message"),
    [
        (lambda P, mu: np.linalg.solve(np.eye(3) - P.T, mu), "divide by their sum"),
        (lambda P, mu: (lambda x: x / x.sum())(np.linalg.solve(np.eye(3) - P, mu)), "transpose P_b"),
        (lambda P, mu: mu, "start distribution"),
        (lambda P, mu: np.ones(3) / 3, "solve"),
    ],
)
def test_exercise_3(wrong, message, capsys):
    check.exercise_3(visit_distribution)
    assert capsys.readouterr().out.startswith("Exercise 3: correct.")
    with pytest.raises(ExerciseError, match=f"^Exercise 3: .*{message}"):
        check.exercise_3(wrong)


def td_matrix(features, d, P_pi, gamma):
    """Sum over states of d(s) phi(s) (phi(s) - gamma E[phi(s')])^T, written as a loop."""
    A = np.zeros((features.shape[1], features.shape[1]))
    for s in range(len(d)):
        A += d[s] * np.outer(features[s], features[s] - gamma * P_pi[s] @ features)
    return A


@pytest.mark.parametrize(
    ("wrong", "message"),
    [
        (lambda F, d, P, g: -td_matrix(F, d, P, g), "wrong sign"),
        (lambda F, d, P, g: F.T @ (np.eye(2) - g * P) @ F, "weight the states by d"),
        (lambda F, d, P, g: td_matrix(F, d, P, 1.0), "forgot gamma"),
        (lambda F, d, P, g: F.T @ (np.eye(2) - g * P) @ np.diag(d) @ F, "D goes next to"),
        (lambda F, d, P, g: td_matrix(F, d, P, g).T, "transpose of A"),
        (lambda F, d, P, g: td_matrix(F, d, P, g)[0], "shape \\(2, 2\\)"),
    ],
)
def test_exercise_4(wrong, message, capsys):
    check.exercise_4(td_matrix)
    assert capsys.readouterr().out.startswith("Exercise 4: correct.")
    with pytest.raises(ExerciseError, match=f"^Exercise 4: .*{message}"):
        check.exercise_4(wrong)
