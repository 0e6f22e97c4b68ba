"""Small helpers for the course labs: rollouts of hand-written policies, and gradient samples at a fixed policy.

Everything here only *measures* (no training): the labs train with :mod:`pglab.algos` and use these helpers to
look inside one policy, e.g. how often its actions hit the cart-pole's force clip, or how noisy the REINFORCE
gradient estimate is for a given baseline (Sutton & Barto 2nd ed. §13.4).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pandas as pd
import torch

import pglab  # noqa: F401  (registers pglab/ContinuousCartPole-v0)
from pglab.algos.common.episodic import discounted_returns, env_action, make_policy, run_generators
from pglab.algos.reinforce import ReinforceConfig
from pglab.seeding import eval_seed


def rollouts(
    act: Callable[[np.ndarray, np.random.Generator], np.ndarray],
    episodes: int,
    seed: int,
    env_id: str = "pglab/ContinuousCartPole-v0",
    **env_kwargs,
) -> pd.DataFrame:
    """Run the policy ``act(obs, rng) -> action`` for ``episodes`` episodes (episode ``i`` reset with
    ``eval_seed(seed, i)``, noise from ``default_rng(seed)``) on an env with a Box action; one row per episode.

    Columns: ``episode, return, length, mean_abs_action`` (the largest |component| of the action as the policy
    chose it, before the env clips it, averaged over steps) and ``clip_fraction`` (share of steps with an action
    component outside the Box's bounds).
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"rollouts: episodes must be an int >= 1, got {episodes!r}")
    env = gym.make(env_id, **env_kwargs)
    if not isinstance(env.action_space, gym.spaces.Box):
        env.close()
        raise ValueError(f"rollouts: env {env_id!r} must have a Box action space, got {env.action_space}")
    low, high = env.action_space.low, env.action_space.high
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(episodes):
        obs, _ = env.reset(seed=eval_seed(seed, i))
        total, magnitudes, clipped, done = 0.0, [], [], False
        while not done:
            action = np.asarray(act(obs, rng), dtype=np.float64)
            magnitudes.append(float(np.abs(action).max()))
            clipped.append(bool(((action < low) | (action > high)).any()))
            obs, reward, terminated, truncated, _ = env.step(action)
            total, done = total + float(reward), terminated or truncated
        rows.append(
            {
                "episode": i,
                "return": total,
                "length": len(magnitudes),
                "mean_abs_action": float(np.mean(magnitudes)),
                "clip_fraction": float(np.mean(clipped)),
            }
        )
    env.close()
    return pd.DataFrame(rows)


def initial_policy(config: ReinforceConfig, seed: int):
    """The policy that run ``seed`` of ``config`` starts from, and that run's action generator.

    Drawn from the same random streams as :meth:`ReinforceConfig.run`, so it is exactly the untrained policy.
    """
    init_rng, action_rng = run_generators(seed)
    env = gym.make(config.env_id)
    policy = make_policy(env, config.hidden_sizes, config.init, config.sigma, config.learn_sigma, init_rng)
    env.close()
    return policy, action_rng


@dataclass(frozen=True)
class ScoreSamples:
    """Per-episode averages of the score ``psi_t = grad_theta log pi(a_t | s_t)`` at one fixed policy.

    Any baseline that is a constant B (or a per-episode constant) gives the lab's per-episode gradient estimate
    ``(1/T) sum_t (v_t - B) psi_t = weighted - B * plain``; multiply by ``lengths`` for the sum-over-steps loss.
    """

    weighted: np.ndarray
    """(episodes, parameters): ``(1/T) sum_t v_t psi_t`` with ``v_t`` the discounted return-to-go."""
    plain: np.ndarray
    """(episodes, parameters): ``(1/T) sum_t psi_t``."""
    lengths: np.ndarray
    """(episodes,): T."""
    return_mean: np.ndarray
    """(episodes,): the mean of ``v_t`` over the episode's steps."""
    return_std: np.ndarray
    """(episodes,): the population std of ``v_t`` over the episode's steps."""


def score_samples(config: ReinforceConfig, seed: int, episodes: int) -> ScoreSamples:
    """Sample ``episodes`` episodes from the untrained policy of run ``seed`` and record their score averages."""
    policy, rng = initial_policy(config, seed)
    env = gym.make(config.env_id)
    params = [p for p in policy.parameters() if p.requires_grad]
    weighted, plain, lengths, means, stds = [], [], [], [], []
    obs, _ = env.reset(seed=seed)
    for episode in range(episodes):
        if episode:
            obs, _ = env.reset()
        observations, actions, rewards, done = [], [], [], False
        while not done:
            action = policy.act(obs, rng)
            observations.append(obs)
            actions.append(action)
            obs, reward, terminated, truncated, _ = env.step(env_action(env, action))
            rewards.append(float(reward))
            done = terminated or truncated
        v = discounted_returns(rewards, config.gamma)
        obs_t = torch.as_tensor(np.asarray(observations), dtype=torch.float64)
        log_probs = policy.log_prob(obs_t, torch.as_tensor(np.asarray(actions)))
        for weights, out in (
            (torch.from_numpy(v), weighted),
            (torch.ones(len(v), dtype=torch.float64), plain),
        ):
            grads = torch.autograd.grad((log_probs * weights).mean(), params, retain_graph=True)
            out.append(torch.cat([g.reshape(-1) for g in grads]).numpy())
        lengths.append(len(v))
        means.append(v.mean())
        stds.append(v.std())
    env.close()
    return ScoreSamples(
        np.array(weighted), np.array(plain), np.array(lengths), np.array(means), np.array(stds)
    )


def total_variance(estimates: np.ndarray) -> float:
    """Trace of the covariance of per-episode gradient estimates ``(episodes, parameters)`` (ddof=1)."""
    return float(np.asarray(estimates).var(axis=0, ddof=1).sum())


def best_constant_baseline(samples: ScoreSamples) -> float:
    """The constant B minimising ``total_variance(weighted - B * plain)``: ``tr Cov(w, p) / tr Var(p)``."""
    w = samples.weighted - samples.weighted.mean(axis=0)
    p = samples.plain - samples.plain.mean(axis=0)
    return float((w * p).sum() / (p * p).sum())


def split_half_z(estimates: np.ndarray) -> float:
    """z-score of the mean of ``estimates`` (episodes, parameters) along a direction fitted on the other half.

    The first half's mean gives a unit direction; the second half's projections on it are averaged and divided
    by their standard error. If the true mean is zero, z is approximately standard normal, whatever the dimension.
    """
    estimates = np.asarray(estimates)
    half = len(estimates) // 2
    direction = estimates[:half].mean(axis=0)
    projections = estimates[half:] @ (direction / np.linalg.norm(direction))
    return float(projections.mean() / (projections.std(ddof=1) / np.sqrt(len(projections))))
