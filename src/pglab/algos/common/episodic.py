"""Pieces of the episodic learners (REINFORCE and its batched engine, the one-step actor-critic): the random
streams of a run, the policy for an env's action space, returns-to-go and the env's action format."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from pglab.policies import CategoricalMLPPolicy, GaussianMLPPolicy


def run_generators(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """The ``(init, actions)`` generators of run ``seed``: ``SeedSequence(seed).spawn(2)``."""
    init_seq, action_seq = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(init_seq), np.random.default_rng(action_seq)


def discounted_returns(rewards, gamma: float) -> np.ndarray:
    """Returns-to-go ``v_t = r_t + gamma * v_{t+1}`` (the starter's ``discount_rewards``), float64."""
    returns = np.empty(len(rewards), dtype=np.float64)
    running = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        running = rewards[t] + gamma * running
        returns[t] = running
    return returns


def obs_dim(env: gym.Env) -> int:
    """The number of observation coordinates."""
    return int(np.prod(env.observation_space.shape))


def make_policy(
    env: gym.Env, hidden_sizes, init, sigma, learn_sigma, rng
) -> GaussianMLPPolicy | CategoricalMLPPolicy:
    """A Gaussian MLP policy for a 1-D Box action space (any width), a categorical one for a Discrete space."""
    space = env.action_space
    if isinstance(space, gym.spaces.Discrete):
        return CategoricalMLPPolicy(obs_dim(env), int(space.n), hidden_sizes, init, rng)
    if isinstance(space, gym.spaces.Box) and len(space.shape) == 1:
        return GaussianMLPPolicy(obs_dim(env), space.shape[0], hidden_sizes, init, sigma, learn_sigma, rng)
    raise ValueError(f"only Discrete and 1-D Box action spaces are supported, got {space}")


def env_action(env: gym.Env, action):
    """The action in the form ``env.step`` takes (a float64 array for Box spaces, an int for Discrete)."""
    return (
        action if isinstance(env.action_space, gym.spaces.Discrete) else np.asarray(action, dtype=np.float64)
    )
