"""Self-checks for lab 2 (actor-critic): the TD target, the n-step return, PPO's clipped objective and the episode
at which a run is solved."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from pglab.algos.ppo import clipped_surrogate
from pglab.analysis.lab02_actor_critic import n_step_return, td_target
from pglab.checks import as_array, as_real, close, fail, passed
from pglab.stats import time_to_threshold


def exercise_1(student_td_target: Callable[..., np.ndarray]) -> None:
    """``td_target(rewards, next_values, terminated, gamma)`` against r + γ V(s') (r alone at termination)."""
    rewards = np.array([1.0, 0.0, -1.0, 2.0, 1.0])
    next_values = np.array([0.5, 2.0, 1.5, -1.0, 3.0])
    terminated = np.array([False, False, True, False, True])
    gamma = 0.9
    got = as_array(1, student_td_target(rewards, next_values, terminated, gamma), "td_target(...)", (5,))
    want = td_target(rewards, next_values, terminated, gamma)
    if close(got, want):
        passed(1, "r + γ V(s'), and r alone where the episode ended.")
        return
    what = f"td_target = {np.round(got, 3)}, expected {np.round(want, 3)}"
    mistakes = (
        (
            rewards + gamma * next_values,
            "at a terminal transition there is no next state: the target is r alone.",
        ),
        (
            rewards + gamma * np.where(terminated, next_values, 0.0),
            "your mask is inverted: drop V(s') where done.",
        ),
        (rewards + np.where(terminated, 0.0, next_values), "you forgot the discount γ in front of V(s')."),
        (gamma * rewards + np.where(terminated, 0.0, next_values), "γ multiplies V(s'), not the reward."),
    )
    fail(1, f"{what}: " + next((text for wrong, text in mistakes if close(got, wrong)), "see r + γ V(s')."))


def _n_step_cases() -> list[tuple[str, np.ndarray, np.ndarray, int]]:
    """(label, rewards, states, n): an episode longer than n, one ending before n, and n = 1."""
    long_rewards, long_states = np.array([1.0, 0.0, 2.0, 0.0, 1.0, 3.0]), np.array([2, 1, 0, 1, 2, 3])
    return [
        ("a 6-step episode, n = 3", long_rewards, long_states, 3),
        ("a 6-step episode, n = 1", long_rewards, long_states, 1),
        ("a 6-step episode, n = 10 (longer than the episode)", long_rewards, long_states, 10),
        ("a 6-step episode, n = 6 (exactly its length)", long_rewards, long_states, 6),
    ]


def exercise_2(student_n_step_return: Callable[..., float]) -> None:
    """``n_step_return(rewards, states, values, gamma, n)`` against G^(n) from the first state."""
    values, gamma = np.array([0.5, -1.0, 2.0, 4.0]), 0.9
    for label, rewards, states, n in _n_step_cases():
        got = as_real(2, student_n_step_return(rewards, states, values, gamma, n), f"n_step_return({label})")
        want = n_step_return(rewards, states, values, gamma, n)
        if close(got, want):
            continue
        what = f"n_step_return on {label} = {got:.4f}, expected {want:.4f}"
        head = float(np.sum(gamma ** np.arange(min(n, len(rewards))) * rewards[: min(n, len(rewards))]))
        mistakes = [(head, "you forgot to bootstrap: add γ^n V(s_n) while the episode is still running.")]
        if n < len(rewards):
            mistakes += [
                (
                    head + gamma ** (n - 1) * values[states[n]],
                    "the bootstrap is discounted by γ^n, not γ^(n-1).",
                ),
                (
                    head + gamma**n * values[states[n - 1]],
                    "off by one: bootstrap from s_n, the state after n steps.",
                ),
                (
                    float(np.sum(gamma ** np.arange(len(rewards)) * rewards)),
                    "you summed every reward (the MC return).",
                ),
            ]
        else:
            mistakes += [
                (head + gamma**n * values[states[-1]], "the episode ended before n steps: no bootstrap.")
            ]
        fail(
            2, f"{what}: " + next((text for wrong, text in mistakes if close(got, wrong)), "check each term.")
        )
    passed(2, "n rewards, then γ^n V(s_n) unless the episode ended first (n = 1: the TD target; n ≥ T: MC).")


def exercise_3(clipped_objective: Callable[..., np.ndarray]) -> None:
    """``clipped_objective(ratio, advantage, clip_range)`` per sample against min(r A, clip(r, 1±ε) A)."""
    ratio = np.array([0.5, 0.9, 1.0, 1.3, 1.5, 0.7, 1.1, 1.4])
    advantage = np.array([1.0, 1.0, 2.0, 1.0, -1.0, -2.0, -1.0, 0.5])
    eps = 0.2
    got = as_array(3, clipped_objective(ratio, advantage, eps), "clipped_objective(...)", ratio.shape)
    # pglab's PPO loss, one sample at a time: minus the objective of that sample
    want = np.array(
        [-clipped_surrogate(ratio[i : i + 1], advantage[i : i + 1], eps)[0] for i in range(len(ratio))]
    )
    if not close(got, want):
        what = f"clipped_objective = {np.round(got, 3)}, expected {np.round(want, 3)}"
        clipped = np.clip(ratio, 1 - eps, 1 + eps) * advantage
        mistakes = (
            (-want, "you returned the loss (minus the objective); return the objective itself."),
            (clipped, "without the min, a ratio on the wrong side of the clip is never penalised."),
            (
                np.maximum(ratio * advantage, clipped),
                "take the min of the two terms (a pessimistic bound), not the max.",
            ),
            (ratio * advantage, "you did not clip the ratio at all."),
            (
                np.minimum(ratio * advantage, ratio * np.clip(advantage, -eps, eps)),
                "clip the ratio, not the advantage.",
            ),
            (
                np.minimum(ratio * advantage, np.clip(ratio, -eps, eps) * advantage),
                "clip r to [1-ε, 1+ε], not [-ε, ε].",
            ),
        )
        fail(
            3, f"{what}: " + next((text for wrong, text in mistakes if close(got, wrong)), "see the formula.")
        )
    passed(3, "min(r A, clip(r, 1-ε, 1+ε) A), the objective pglab's PPO maximises.")


def exercise_4(episodes_to_solve: Callable[..., int | None]) -> None:
    """``episodes_to_solve(returns, threshold, window)`` against seed 004's 'solved' episode (1-based, or None)."""
    cases = {
        "rising returns": ([10, 50, 100, 200, 300, 500, 500, 400], 300.0, 3),
        "a run that is never solved": ([10, 20, 30, 40], 100.0, 2),
        "a window that ends exactly on the threshold": ([0, 100, 200, 0], 150.0, 2),
        "one huge first episode": ([1000, 0, 0, 0, 0, 400, 400], 300.0, 3),
    }
    for label, (returns, threshold, window) in cases.items():
        got = episodes_to_solve(np.array(returns, dtype=float), threshold, window)
        frame = pd.DataFrame({"variant": "x", "seed": 0, "episode": range(len(returns)), "return": returns})
        reference = time_to_threshold(frame, threshold, window)["episode"].iloc[0]
        want = None if np.isnan(reference) else int(reference)
        if got == want:
            continue
        what = f"episodes_to_solve({label}: {returns}, threshold={threshold}, window={window}) = {got!r}, expected {want!r}"
        if want is None:
            fail(4, f"{what}: return None when no {window}-episode average reaches the threshold.")
        if got == want - 1:
            fail(4, f"{what}: count episodes from 1 (the answer is how many episodes were trained).")
        if isinstance(got, int | np.integer) and got < want:
            fail(4, f"{what}: a window needs {window} full episodes (no average of fewer at the start).")
        fail(
            4,
            f"{what}: the first episode whose trailing {window}-episode mean is ≥ the threshold (≥, not >).",
        )
    passed(4, "the first episode (1-based) whose trailing window mean reaches the threshold, or None.")
