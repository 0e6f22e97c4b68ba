"""The env factory, and the check that an env id names an env whose spaces an algorithm supports."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import pglab  # noqa: F401  (registers the pglab environments)
from pglab.validation import check_env_id


def make_env(env_id: str, env_kwargs: tuple = ()) -> gym.Env:
    """``gym.make(env_id, **dict(env_kwargs))`` (pglab's own ids are registered on ``import pglab``)."""
    return gym.make(env_id, **dict(env_kwargs))


def check_env_spaces(
    owner: str, env_id: str, env_kwargs: tuple = (), *, discrete_actions: bool, unbounded_actions: bool
) -> None:
    """Raise a one-line ``ValueError`` naming ``owner.env_id`` unless the id is registered and its env has a 1-D
    Box observation space and a 1-D Box action space (finite bounds unless ``unbounded_actions``) or, if
    ``discrete_actions``, a Discrete one."""
    check_env_id(owner, "env_id", env_id)
    env = make_env(env_id, env_kwargs)
    obs, act = env.observation_space, env.action_space
    env.close()
    if not (isinstance(obs, spaces.Box) and len(obs.shape) == 1):
        raise ValueError(f"{owner}.env_id={env_id!r}: the observation space must be a 1-D Box, got {obs}")
    box = isinstance(act, spaces.Box) and len(act.shape) == 1
    if discrete_actions and not (box or isinstance(act, spaces.Discrete)):
        raise ValueError(
            f"{owner}.env_id={env_id!r}: the action space must be Discrete or a 1-D Box, got {act}"
        )
    if not discrete_actions and not box:
        raise ValueError(
            f"{owner}.env_id={env_id!r}: the action space must be a 1-D Box (continuous actions), got {act}"
        )
    if box and not unbounded_actions and not (np.isfinite(act.low).all() and np.isfinite(act.high).all()):
        raise ValueError(f"{owner}.env_id={env_id!r}: the action space must have finite bounds, got {act}")
