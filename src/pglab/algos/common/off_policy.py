"""The off-policy config and training loop of DDPG, SVG(0) and NAF (Stable-Baselines3's schedule).

A config subclass supplies ``make_agent(obs_dim, act_dim)``: an object with ``greedy(obs)`` and
``explore(obs, rng)`` (actions in the scaled box [-1, 1]^d) and ``update(batch) -> losses``. The loop owns the
replay buffer, the warm-up, the action scaling to the env's Box and the periodic deterministic evaluations.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from gymnasium import spaces

from pglab.algos.common.env import check_env_spaces, make_env
from pglab.algos.common.evaluation import eval_frame, eval_row, evaluate, summarize_evals
from pglab.algos.common.replay import ReplayBuffer
from pglab.results import RunResult, episodes_frame
from pglab.seeding import seed_everything
from pglab.validation import check_env_kwargs, check_int, check_real, check_widths


@dataclass(frozen=True)
class OffPolicyConfig:
    """Fields and protocol shared by DDPG, SVG(0) and NAF. Defaults: rl-baselines3-zoo's DDPG/TD3 Pendulum-v1
    hyperparameters (reference continuous_control.md §2.1), else Stable-Baselines3 defaults."""

    env_id: str = "Pendulum-v1"
    """Gymnasium id (1-D Box observations, bounded 1-D Box actions)."""
    env_kwargs: tuple = ()
    """Keyword arguments for ``gym.make`` as (name, value) pairs."""
    total_timesteps: int = 20_000
    """Training budget in env steps (zoo Pendulum-v1: 20k)."""
    learning_starts: int = 10_000
    """Env steps of uniform random actions before the first gradient step (zoo Pendulum-v1: 10k)."""
    buffer_size: int = 200_000
    """Replay buffer capacity (zoo Pendulum-v1: 2e5)."""
    batch_size: int = 256
    """Minibatch size (SB3 default)."""
    gamma: float = 0.98
    """Discount factor (zoo Pendulum-v1: 0.98)."""
    tau: float = 0.005
    """Polyak coefficient of the target networks (SB3 default)."""
    learning_rate: float = 1e-3
    """Adam step size of every network (zoo Pendulum-v1 and SB3 DDPG default: 1e-3)."""
    hidden_sizes: tuple = (400, 300)
    """Hidden widths of the actor and of the critic, ReLU (zoo Pendulum-v1: [400, 300])."""
    action_noise_std: float = 0.1
    """Std of the Gaussian exploration noise added to the scaled action in [-1, 1] (zoo Pendulum-v1: 0.1)."""
    train_freq: int = 1
    """Env steps between training phases (SB3 default)."""
    gradient_steps: int = 1
    """Gradient steps per training phase (SB3 default)."""
    eval_every: int = 1_000
    """Env steps between deterministic evaluations (pglab protocol; one more before training)."""
    eval_episodes: int = 10
    """Episodes per evaluation, on a separate env with seeds ``eval_seed(seed, k)`` (pglab protocol)."""

    label: ClassVar[str] = "off-policy"

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_env_kwargs(owner, self.env_kwargs)
        for name, low in [
            ("total_timesteps", 1),
            ("learning_starts", 0),
            ("buffer_size", 1),
            ("batch_size", 1),
            ("train_freq", 1),
            ("gradient_steps", 1),
            ("eval_every", 1),
            ("eval_episodes", 1),
        ]:
            check_int(owner, name, getattr(self, name), low)
        check_real(owner, "gamma", self.gamma, 0.0, 1.0)
        check_real(owner, "tau", self.tau, 0.0, 1.0, low_open=True)
        check_real(owner, "learning_rate", self.learning_rate, 0.0, low_open=True)
        check_real(owner, "action_noise_std", self.action_noise_std, 0.0)
        check_widths(owner, "hidden_sizes", self.hidden_sizes)
        check_env_spaces(owner, self.env_id, self.env_kwargs, discrete_actions=False, unbounded_actions=False)

    def make_agent(self, obs_dim: int, act_dim: int):
        """The learner (see the module docstring); each algorithm's subclass supplies it."""
        raise NotImplementedError

    def run(self, seed: int, progress: bool = False) -> RunResult:
        """Train one run from scratch with ``seed``; see :func:`train_off_policy`."""
        return train_off_policy(self, seed, progress)


# ---------------------------------------------------------------------------------------------------------
# Training loop


class ActionScaler:
    """Maps scaled actions in [-1, 1]^d to the env's Box and back (SB3's scale_action / unscale_action)."""

    def __init__(self, space: spaces.Box) -> None:
        self.low, self.high = space.low.astype(np.float64), space.high.astype(np.float64)

    def to_env(self, scaled: np.ndarray) -> np.ndarray:
        return (self.low + 0.5 * (np.asarray(scaled, np.float64) + 1.0) * (self.high - self.low)).astype(
            np.float32
        )


def train_off_policy(cfg: OffPolicyConfig, seed: int, progress: bool = False) -> RunResult:
    """Train ``cfg.make_agent(...)`` for ``cfg.total_timesteps`` env steps, evaluating every ``cfg.eval_every``.

    SB3's schedule: steps 0 .. learning_starts - 1 take uniform random actions; after env step t (counting from 1)
    with t > learning_starts and t % train_freq == 0 the agent does ``gradient_steps`` updates.
    RNG streams: the numpy Generator of ``seed_everything(seed)`` draws warm-up actions, exploration noise and
    replay indices, in that order of use; torch's global generator (seeded too) draws initial weights and
    SVG(0)'s reparameterisation noise.
    """
    rng = seed_everything(seed)
    env, eval_env = make_env(cfg.env_id, cfg.env_kwargs), make_env(cfg.env_id, cfg.env_kwargs)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    scaler = ActionScaler(env.action_space)
    agent = cfg.make_agent(obs_dim, act_dim)
    buffer = ReplayBuffer(cfg.buffer_size, obs_dim, act_dim)

    def greedy_env_action(o: np.ndarray) -> np.ndarray:
        return scaler.to_env(agent.greedy(o))

    log: dict[str, list] = {"return": [], "length": [], "wall_s": []}
    eval_rows: list[dict] = []
    start = time.perf_counter()

    def evaluate_now(t: int) -> None:
        returns, _ = evaluate(greedy_env_action, eval_env, seed, cfg.eval_episodes)
        eval_rows.append(eval_row(returns, t, time.perf_counter() - start))

    evaluate_now(0)
    obs, _ = env.reset(seed=seed)
    episode_return, episode_length = 0.0, 0
    steps = range(cfg.total_timesteps)
    if progress:
        from tqdm.auto import tqdm

        steps = tqdm(steps, desc=f"{cfg.label} seed {seed}", unit="step")
    for t in steps:
        if t < cfg.learning_starts:
            action = rng.uniform(-1.0, 1.0, act_dim).astype(np.float32)
        else:
            action = agent.explore(obs, rng)
        next_obs, reward, terminated, truncated, _ = env.step(scaler.to_env(action))
        buffer.add(obs, action, reward, next_obs, terminated)
        episode_return, episode_length = episode_return + float(reward), episode_length + 1
        if terminated or truncated:
            log["return"].append(episode_return)
            log["length"].append(episode_length)
            log["wall_s"].append(time.perf_counter() - start)
            obs, _ = env.reset()
            episode_return, episode_length = 0.0, 0
        else:
            obs = next_obs

        done_steps = t + 1
        if done_steps % cfg.eval_every == 0 or done_steps == cfg.total_timesteps:
            evaluate_now(done_steps)  # before this step's training, as SB3's callbacks see it
        if done_steps > cfg.learning_starts and done_steps % cfg.train_freq == 0:
            for _ in range(cfg.gradient_steps):
                losses = agent.update(buffer.sample(cfg.batch_size, rng))
            if not all(math.isfinite(v) for v in losses.values()):
                raise FloatingPointError(
                    f"{cfg.label} seed {seed}: non-finite losses {losses} at env step {done_steps}"
                )
    train_wall_s = time.perf_counter() - start
    env.close()
    eval_env.close()
    return RunResult(
        episodes=episodes_frame(log["return"], log["length"], log["wall_s"]),
        tables={"eval": eval_frame(eval_rows)},
        scalars=summarize_evals(eval_rows, train_wall_s, cfg.total_timesteps),
    )
