"""Stable-Baselines3 PPO, SAC and A2C as pglab experiments (seed 002 Table 1, Figs. 2-3; seed 001 Figs. 6-7;
A2C is the synchronous reference of seed 003's A3C, ``pglab.algos.a3c``).

Each config trains SB3's ``PPO``/``SAC``/``A2C`` with ``"MlpPolicy"`` on one env, logs every training episode through a
callback into pglab's tidy episode table (``pglab.results.episodes_frame``), then tests the deterministic policy
(``model.predict(obs, deterministic=True)``) with :func:`pglab.algos.common.evaluation.run_tests`, the protocol of
pglab's own algorithms (test episode ``k`` starts from ``reset(seed=eval_seed(seed, k))``). Hyperparameters not
listed in a config are SB3's defaults.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields
from typing import ClassVar

import numpy as np
from gymnasium import spaces
from stable_baselines3 import A2C, PPO, SAC
from stable_baselines3.common.base_class import BaseAlgorithm

from pglab.algos.common.env import check_env_spaces, make_env
from pglab.algos.common.evaluation import run_tests
from pglab.algos.common.sb3_logging import EpisodeLogger
from pglab.results import RunResult
from pglab.seeding import seed_everything
from pglab.validation import check_env_kwargs, check_int, check_real


@dataclass(frozen=True)
class _SB3Experiment:
    """Fields and protocol shared by the SB3 configs; subclasses add the algorithm's hyperparameters."""

    algorithm: ClassVar[type[BaseAlgorithm]]
    env_id: str = "pglab/ContinuousCartPole-v0"
    """Gymnasium id. Default: the lab's continuous CartPole (seeds 001, 002)."""
    env_kwargs: tuple = ()
    """Keyword arguments for ``gym.make`` as (name, value) pairs, e.g. ``(("action_bound", 2.0),)``."""
    total_timesteps: int = 50_000
    """Training budget in env steps (seed 001 §5.4: 50k for PPO and SAC; PPO rounds up to whole rollouts)."""
    test_episodes: int = 100
    """Deterministic test episodes after training (seeds 001 and 002 test over 100 episodes)."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_env_kwargs(owner, self.env_kwargs)
        check_int(owner, "total_timesteps", self.total_timesteps, 1)
        check_int(owner, "test_episodes", self.test_episodes, 1)
        check_env_spaces(owner, self.env_id, self.env_kwargs, discrete_actions=True, unbounded_actions=True)
        env = make_env(self.env_id, self.env_kwargs)
        try:
            self._check_action_space(env.action_space)
        finally:
            env.close()

    def _check_action_space(self, space: spaces.Space) -> None:
        """SB3 asserts finite Box bounds in ``BaseAlgorithm.__init__``; say why, and which option, first."""
        if isinstance(space, spaces.Box) and not (
            np.isfinite(space.low).all() and np.isfinite(space.high).all()
        ):
            raise ValueError(
                f"{type(self).__name__}: env_id={self.env_id!r} with env_kwargs={self.env_kwargs!r} has an "
                f"unbounded action space {space}; Stable-Baselines3 requires finite Box bounds (PPO clips its "
                f"Gaussian samples to them, SAC squashes its actions into them). Use a bounded action space "
                f"(e.g. drop action_bound=None from env_kwargs), or pglab's own PPO, which accepts unbounded actions."
            )

    def sb3_kwargs(self) -> dict:
        """The hyperparameters passed to the SB3 constructor: every field but the protocol ones above."""
        protocol = {f.name for f in fields(_SB3Experiment)}
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in protocol}

    def run(self, seed: int, progress: bool = False) -> RunResult:
        """Train one run from scratch with ``seed``, then test it over ``test_episodes`` deterministic episodes."""
        seed_everything(seed)  # python, numpy, torch; one torch thread
        model = self.algorithm(
            "MlpPolicy", make_env(self.env_id, self.env_kwargs), seed=seed, device="cpu", **self.sb3_kwargs()
        )
        logger = EpisodeLogger(progress)
        start = time.perf_counter()
        model.learn(self.total_timesteps, callback=logger)
        train_wall_s = time.perf_counter() - start
        model.get_env().close()

        scalars, test_table = run_tests(
            lambda obs: model.predict(obs, deterministic=True)[0],
            self.env_id,
            self.env_kwargs,
            seed,
            self.test_episodes,
        )
        return RunResult(
            episodes=logger.episodes(),
            tables={"test": test_table},
            scalars={
                **scalars,
                "train_wall_s": train_wall_s,
                "env_steps": float(model.num_timesteps),
                "s_per_env_step": train_wall_s / model.num_timesteps,
            },
        )


@dataclass(frozen=True)
class SB3PPOConfig(_SB3Experiment):
    """SB3 ``PPO("MlpPolicy")``; defaults are seed 002 Table 1 (all SB3 defaults)."""

    algorithm: ClassVar[type[BaseAlgorithm]] = PPO
    learning_rate: float = 3e-4
    """Adam step size (seed 002 Table 1; SB3 default)."""
    n_steps: int = 2048
    """Env steps per rollout (seed 002 Table 1; SB3 default)."""
    batch_size: int = 64
    """Minibatch size (seed 002 Table 1; SB3 default)."""
    gamma: float = 0.99
    """Discount factor (seed 002 Table 1; SB3 default)."""
    gae_lambda: float = 0.95
    """GAE λ (seed 002 Table 1; SB3 default)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = type(self).__name__
        check_real(owner, "learning_rate", self.learning_rate, 0.0, low_open=True)
        check_int(owner, "n_steps", self.n_steps, 2)  # SB3 normalises advantages: needs >= 2 samples
        check_int(owner, "batch_size", self.batch_size, 2)
        check_real(owner, "gamma", self.gamma, 0.0, 1.0)
        check_real(owner, "gae_lambda", self.gae_lambda, 0.0, 1.0)


@dataclass(frozen=True)
class SB3SACConfig(_SB3Experiment):
    """SB3 ``SAC("MlpPolicy")``; defaults are seed 002 Table 1 (SB3 defaults except batch_size and gamma)."""

    algorithm: ClassVar[type[BaseAlgorithm]] = SAC
    learning_rate: float = 3e-4
    """Adam step size of actor, critics and temperature (seed 002 Table 1; SB3 default)."""
    buffer_size: int = 1_000_000
    """Replay buffer capacity (seed 002 Table 1; SB3 default)."""
    learning_starts: int = 100
    """Env steps of uniform random actions before learning starts (seed 002 Table 1; SB3 default)."""
    batch_size: int = 512
    """Minibatch size (seed 002 Table 1; SB3 default is 256)."""
    tau: float = 0.005
    """Polyak coefficient of the target critics (seed 002 Table 1; SB3 default)."""
    gamma: float = 0.995
    """Discount factor (seed 002 Table 1; SB3 default is 0.99)."""
    train_freq: int = 1
    """Env steps between updates (seed 002 Table 1; SB3 default)."""
    gradient_steps: int = 1
    """Gradient steps per update (seed 002 Table 1; SB3 default; -1 = as many as env steps)."""
    target_update_interval: int = 1
    """Gradient steps between target updates (seed 002 Table 1; SB3 default)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = type(self).__name__
        check_real(owner, "learning_rate", self.learning_rate, 0.0, low_open=True)
        check_int(owner, "buffer_size", self.buffer_size, 1)
        check_int(owner, "learning_starts", self.learning_starts, 0)
        check_int(owner, "batch_size", self.batch_size, 1)
        check_real(owner, "tau", self.tau, 0.0, 1.0)
        check_real(owner, "gamma", self.gamma, 0.0, 1.0)
        check_int(owner, "train_freq", self.train_freq, 1)
        check_int(owner, "target_update_interval", self.target_update_interval, 1)
        if not (isinstance(self.gradient_steps, int) and self.gradient_steps == -1):
            check_int(owner, "gradient_steps", self.gradient_steps, 1)

    def _check_action_space(self, space: spaces.Space) -> None:
        super()._check_action_space(space)
        if not isinstance(space, spaces.Box):
            raise ValueError(
                f"{type(self).__name__}: SAC needs a continuous (Box) action space, but env {self.env_id!r} "
                f"has {space}"
            )


@dataclass(frozen=True)
class SB3A2CConfig(_SB3Experiment):
    """SB3 ``A2C("MlpPolicy")`` on one env: the synchronous counterpart of ``pglab.algos.a3c.A3CConfig``.

    Defaults are SB3's (RMSprop, α 0.99, 64-64 tanh nets), except ``ent_coef``, set to A3C's entropy bonus
    (Mnih et al. 2016: 0.01; SB3's default is 0), so that the two differ only in being (a)synchronous.
    """

    algorithm: ClassVar[type[BaseAlgorithm]] = A2C
    env_id: str = "CartPole-v1"
    """Gymnasium id (the A3C claims of seed 003 are measured on CartPole-v1)."""
    learning_rate: float = 7e-4
    """RMSprop step size (SB3 default; A3CConfig's default)."""
    n_steps: int = 5
    """Env steps per update (SB3 default; A3C's n_steps per worker)."""
    gamma: float = 0.99
    """Discount factor (SB3 default)."""
    gae_lambda: float = 1.0
    """GAE λ; 1 gives A3C's n-step returns (SB3 default)."""
    ent_coef: float = 0.01
    """Entropy bonus (A3C's, Mnih et al. 2016; SB3's default is 0)."""
    vf_coef: float = 0.5
    """Weight of the value loss (SB3 default)."""
    max_grad_norm: float = 0.5
    """Gradient norm clip (SB3 default)."""
    rms_prop_eps: float = 1e-5
    """RMSprop epsilon (SB3 default)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = type(self).__name__
        check_real(owner, "learning_rate", self.learning_rate, 0.0, low_open=True)
        check_int(owner, "n_steps", self.n_steps, 1)
        check_real(owner, "gamma", self.gamma, 0.0, 1.0)
        check_real(owner, "gae_lambda", self.gae_lambda, 0.0, 1.0)
        check_real(owner, "ent_coef", self.ent_coef, 0.0)
        check_real(owner, "vf_coef", self.vf_coef, 0.0)
        check_real(owner, "max_grad_norm", self.max_grad_norm, 0.0, low_open=True)
        check_real(owner, "rms_prop_eps", self.rms_prop_eps, 0.0, low_open=True)
