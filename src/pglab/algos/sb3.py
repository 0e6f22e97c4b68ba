"""Stable-Baselines3 PPO and SAC as pglab experiments (seed 002 Table 1, Figs. 2-3; seed 001 Figs. 6-7).

Each config trains SB3's ``PPO``/``SAC`` with ``"MlpPolicy"`` on one env, logs every training episode through a
callback into pglab's tidy episode table (``pglab.results.episodes_frame``), then tests the deterministic policy
with SB3's ``evaluate_policy`` on a separate env whose first reset uses ``pglab.seeding.eval_seed(seed, 0)``
(the protocol of pglab's own algorithms). Hyperparameters not listed in a config are SB3's defaults.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields
from typing import ClassVar

import numpy as np
import pandas as pd
from gymnasium import spaces
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from pglab.algos.ppo import make_env
from pglab.results import RunResult, episodes_frame
from pglab.seeding import eval_seed, seed_everything
from pglab.validation import check_env_kwargs, check_int, check_real


class EpisodeLogger(BaseCallback):
    """Log return, length, total env steps and wall-clock (since training start) of every training episode.

    Returns are summed from the rewards the env hands SB3 at each step, before PPO adds its time-limit
    bootstrap to them; ``progress`` shows a tqdm bar over env steps.
    """

    def __init__(self, progress: bool = False):
        super().__init__()
        self.progress = progress
        self.log: dict[str, list] = {"return": [], "length": [], "env_steps": [], "wall_s": []}

    def _on_training_start(self) -> None:
        n_envs = self.training_env.num_envs
        self._return, self._length = np.zeros(n_envs), np.zeros(n_envs, np.int64)
        self._bar = None
        if self.progress:
            from tqdm.auto import tqdm

            self._bar = tqdm(
                total=self.locals["total_timesteps"], desc=type(self.model).__name__, unit="step"
            )
        self._t0 = time.perf_counter()

    def _on_step(self) -> bool:
        self._return += self.locals["rewards"]
        self._length += 1
        for i in np.flatnonzero(self.locals["dones"]):
            self.log["return"].append(float(self._return[i]))
            self.log["length"].append(int(self._length[i]))
            self.log["env_steps"].append(self.num_timesteps)
            self.log["wall_s"].append(time.perf_counter() - self._t0)
            self._return[i], self._length[i] = 0.0, 0
        if self._bar is not None:
            self._bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        if self._bar is not None:
            self._bar.close()

    def episodes(self) -> pd.DataFrame:
        log = self.log
        return episodes_frame(log["return"], log["length"], log["wall_s"], env_steps=log["env_steps"])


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
        if not isinstance(self.env_id, str) or not self.env_id:
            raise TypeError(f"{owner}.env_id must be a non-empty gymnasium id string, got {self.env_id!r}")
        check_env_kwargs(owner, self.env_kwargs)
        check_int(owner, "total_timesteps", self.total_timesteps, 1)
        check_int(owner, "test_episodes", self.test_episodes, 1)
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

        test_env = DummyVecEnv([lambda: Monitor(make_env(self.env_id, self.env_kwargs))])
        test_env.seed(eval_seed(seed, 0))  # applied at evaluate_policy's first reset
        test_returns, test_lengths = evaluate_policy(
            model,
            test_env,
            n_eval_episodes=self.test_episodes,
            deterministic=True,
            return_episode_rewards=True,
        )
        test_env.close()
        return RunResult(
            episodes=logger.episodes(),
            tables={
                "test": pd.DataFrame(
                    {"episode": range(len(test_returns)), "return": test_returns, "length": test_lengths}
                )
            },
            scalars={
                "test_mean_return": float(np.mean(test_returns)),
                "test_std_return": float(np.std(test_returns)),
                "test_mean_length": float(np.mean(test_lengths)),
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
