"""Generalised advantage estimation (Schulman et al. 2016), shared by PPO and TRPO."""

from __future__ import annotations

import numpy as np


def compute_gae(
    rewards: np.ndarray,
    values: np.ndarray,
    next_values: np.ndarray,
    terminated: np.ndarray,
    episode_end: np.ndarray,
    gamma: float,
    gae_lambda: float,
) -> tuple[np.ndarray, np.ndarray]:
    """GAE(λ) advantages and λ-returns (advantage + value) of a rollout, arrays of shape (T,) or (T, n_envs).

    ``next_values[t]`` is V of the state reached by step t: the next observation, or the final observation
    when the episode was truncated at t (a time limit is bootstrapped); it is ignored where ``terminated``.
    ``episode_end[t]`` marks the last step of an episode (terminated or truncated), where the λ-chain is cut:
    δ_t = r_t + γ (1 - terminated_t) V(s_{t+1}) - V(s_t) and A_t = δ_t + γλ (1 - end_t) A_{t+1}.
    """
    deltas = rewards + gamma * (1.0 - terminated) * next_values - values  # TD errors
    decay = gamma * gae_lambda * (1.0 - episode_end)  # 0 across an episode end
    advantages = np.zeros_like(deltas)
    running = np.zeros_like(deltas[0])
    for t in reversed(range(len(deltas))):  # A_t = δ_t + γλ A_{t+1} within an episode
        running = deltas[t] + decay[t] * running
        advantages[t] = running
    return advantages, advantages + values
