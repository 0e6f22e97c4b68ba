"""Lab 2's measurements: the bias and variance of bootstrapped targets on a random walk with a known value.

Sutton & Barto's random walk (Example 6.2): states 1..n in a row, start in the middle, step left or right with
probability 1/2, reward +1 for leaving on the right and 0 on the left, no discount, so v(s) = s / (n + 1). An
n-step target G^(n) = r_0 + γ r_1 + ... + γ^(n-1) r_(n-1) + γ^n V(s_n) interpolates between the one-step TD
target (n = 1, what one-step actor-critic uses) and the Monte-Carlo return (n ≥ T, what REINFORCE uses); with an
imperfect critic V its bias shrinks and its variance grows with n. Nothing here trains.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from pglab.mdp import TabularMDP
from pglab.validation import check_int


@dataclass(frozen=True)
class Walk:
    """One episode: the states s_0..s_(T-1) visited (0-based indices) and the rewards r_0..r_(T-1)."""

    states: np.ndarray
    rewards: np.ndarray


def random_walk(n_states: int = 5) -> TabularMDP:
    """The random walk as a one-action :class:`TabularMDP` (expected rewards; for exact values)."""
    n_states = check_int("random_walk", "n_states", n_states, 1)
    P = np.zeros((1, n_states, n_states))
    for s in range(n_states):
        for step in (-1, 1):
            if 0 <= s + step < n_states:
                P[0, s, s + step] = 0.5
    R = np.zeros((n_states, 1))
    R[-1, 0] = 0.5  # leaving on the right (probability 1/2 from the last state) pays 1
    mu0 = np.zeros(n_states)
    mu0[n_states // 2] = 1.0
    return TabularMDP(P=P, R=R, mu0=mu0, features=np.eye(n_states), gamma=1.0)


def sample_walks(n_states: int, episodes: int, seed: int) -> list[Walk]:
    """``episodes`` random walks from the middle state with the real rewards (+1 only on the right exit)."""
    n_states = check_int("sample_walks", "n_states", n_states, 1)
    episodes = check_int("sample_walks", "episodes", episodes, 1)
    rng = np.random.default_rng(seed)
    walks = []
    for _ in range(episodes):
        state, states = n_states // 2, []
        while 0 <= state < n_states:
            states.append(state)
            state += 1 if rng.random() < 0.5 else -1
        rewards = np.zeros(len(states))
        rewards[-1] = float(state == n_states)
        walks.append(Walk(np.array(states), rewards))
    return walks


def td_target(rewards, next_values, terminated, gamma: float) -> np.ndarray:
    """One-step targets r + γ V(s') (r alone where the transition terminated)."""
    rewards, next_values = np.asarray(rewards, dtype=float), np.asarray(next_values, dtype=float)
    return rewards + gamma * np.where(np.asarray(terminated, dtype=bool), 0.0, next_values)


def n_step_return(rewards, states, values, gamma: float, n: int) -> float:
    """G^(n) from the episode's first state: n discounted rewards, then γ^n V(s_n) if the episode is still on."""
    rewards, states, values = np.asarray(rewards, float), np.asarray(states), np.asarray(values, float)
    steps = min(n, len(rewards))
    target = float(np.sum(gamma ** np.arange(steps) * rewards[:steps]))
    return target + (gamma**n * values[states[n]] if n < len(rewards) else 0.0)


def bias_variance_by_n(
    walks: Sequence[Walk],
    critic: np.ndarray,
    true_value: float,
    ns: Sequence[int],
    gamma: float = 1.0,
    target: Callable[..., float] = n_step_return,
) -> pd.DataFrame:
    """Per n: the mean of ``target(...)`` over the walks minus ``true_value`` (bias), its variance (ddof 1),
    the mean squared error and the standard error of the bias. ``target`` has :func:`n_step_return`'s signature."""
    rows = []
    for n in ns:
        targets = np.array([target(w.rewards, w.states, critic, gamma, n) for w in walks])
        rows.append(
            {
                "n": n,
                "bias": targets.mean() - true_value,
                "variance": targets.var(ddof=1),
                "mse": np.mean((targets - true_value) ** 2),
                "bias_se": targets.std(ddof=1) / np.sqrt(len(targets)),
            }
        )
    return pd.DataFrame(rows)
