"""Lab 3's measurements: importance sampling on the short corridor, exactly and by sampling.

Episodes are drawn from a behaviour policy b of a :class:`~pglab.mdp.TabularMDP` (rewards are the model's,
deterministic per state and action, as in the corridor). The per-episode importance ratio
rho = prod_t pi(A_t|S_t) / b(A_t|S_t) reweights a behaviour return into an unbiased estimate of the target's
value; its moments E_b[rho^k] are computed exactly here by a linear solve, and is infinite when the
weighted chain M[s, s'] = sum_a pi(a|s)^2 / b(a|s) P[a, s, s'] has spectral radius >= 1. Nothing here trains.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from pglab.mdp import TabularMDP, check_policy
from pglab.validation import check_int


@dataclass(frozen=True)
class Episode:
    """One behaviour episode: states S_0..S_(T-1), actions A_0..A_(T-1), rewards R_1..R_T."""

    states: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray


def sample_episodes(mdp: TabularMDP, b, episodes: int, seed: int, max_steps: int = 10_000) -> list[Episode]:
    """``episodes`` episodes of behaviour ``b`` from ``mdp.mu0`` (ValueError if one exceeds ``max_steps``)."""
    b = check_policy(mdp, b, "b")
    episodes = check_int("sample_episodes", "episodes", episodes, 1)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(episodes):
        state, states, actions = int(rng.choice(mdp.n_states, p=mdp.mu0)), [], []
        while state is not None:
            if len(states) == max_steps:
                raise ValueError(f"sample_episodes: an episode exceeded max_steps={max_steps}")
            action = int(rng.choice(mdp.n_actions, p=b[state]))
            states.append(state)
            actions.append(action)
            moves = mdp.P[action, state]
            u = rng.random()
            state = int(np.searchsorted(np.cumsum(moves), u, side="right")) if u < moves.sum() else None
        states, actions = np.array(states), np.array(actions)
        out.append(Episode(states, actions, mdp.R[states, actions]))
    return out


def episode_ratio(pi, b, states, actions) -> float:
    """prod_t pi(A_t|S_t) / b(A_t|S_t) over one episode."""
    pi, b = np.asarray(pi, float), np.asarray(b, float)
    return float(np.prod(pi[states, actions] / b[states, actions]))


def ratio_moment(mdp: TabularMDP, pi, b, power: int = 2) -> float:
    """E_b[rho^power] of the whole-episode ratio from mu0 (gamma plays no role), ``inf`` if it diverges.

    Per step the ratio's power weighs b(a|s) by (pi/b)^power, i.e. the chain M[s, s'] = sum_a pi^power / b^(power-1)
    P[a, s, s'] with exits through termination; the moment is mu0^T (I - M)^-1 exits when M's spectral radius < 1.
    """
    pi, b = check_policy(mdp, pi, "pi"), check_policy(mdp, b, "b")
    power = check_int("ratio_moment", "power", power, 1)
    if np.any((b == 0) & (pi > 0)):
        raise ValueError("ratio_moment: pi takes an action that b never takes (no coverage)")
    weights = np.divide(pi**power, b ** (power - 1), out=np.zeros_like(pi), where=b > 0)  # (s, a)
    M = np.einsum("sa,ast->st", weights, mdp.P)
    if np.max(np.abs(np.linalg.eigvals(M))) >= 1.0 - 1e-12:
        return float("inf")
    exits = np.sum(weights * mdp.termination, axis=1)
    return float(mdp.mu0 @ np.linalg.solve(np.eye(mdp.n_states) - M, exits))


def is_batches(returns, ratios, batch: int) -> pd.DataFrame:
    """Ordinary (mean of rho G) and weighted (sum rho G / sum rho) IS estimates over consecutive batches."""
    returns, ratios = np.asarray(returns, float), np.asarray(ratios, float)
    batch = check_int("is_batches", "batch", batch, 1)
    n = len(returns) // batch
    g = returns[: n * batch].reshape(n, batch)
    r = ratios[: n * batch].reshape(n, batch)
    weighted = np.divide((r * g).sum(1), r.sum(1), out=np.full(n, np.nan), where=r.sum(1) > 0)
    return pd.DataFrame({"batch": np.arange(n), "ordinary": (r * g).mean(1), "weighted": weighted})
