"""DDPG and SVG(0): off-policy value-gradient actor-critics (seed 003, slides 33-35), readable top to bottom.

Both learn a critic Q_w(s, a) from a replay buffer and move the actor along the critic's action gradient:

    DPG     grad_theta J = E_s[ grad_theta mu_theta(s) . grad_a Q_w(s, a)|a=mu_theta(s) ]
    SVG(0)  grad_theta J = E_{s, eps}[ grad_theta a_theta(s, eps) . grad_a Q_w(s, a)|a=a_theta(s, eps) ],
            a_theta(s, eps) = tanh(mu_theta(s) + sigma_theta(s) eps),  eps ~ N(0, I)   (reparameterisation)

The critic regresses on y = r + gamma (1 - terminated) Q_w-(s', a') with target networks that follow the learned
ones by Polyak averaging, w- <- (1 - tau) w- + tau w; a' = mu_theta-(s') for DDPG (Lillicrap et al. 2016), a
reparameterised sample of the target actor for SVG(0) (Heess et al. 2015). SVG(0) here is Stable-Baselines3's SAC
actor (tanh-squashed Gaussian with a state-dependent log-std head) without the entropy term and with DDPG's target
actor, so the two variants share everything but :meth:`DDPGAgent.actor_action`.

DDPG is Stable-Baselines3's ``DDPG`` step for step (its TD3 with one critic, policy delay 1 and no target noise):
same networks (ReLU MLPs, tanh actor output, the critic sees [s, a] at its input, torch's default init), one Adam
per network, critic step then actor step then Polyak updates (``tests/test_ddpg.py`` checks one update against SB3's).
Inside the agent actions live in [-1, 1]^d (SB3's scaled actions): exploration noise is added and clipped there and
the env receives low + (a + 1) (high - low) / 2. A time-limit truncation bootstraps (SB3's
``handle_timeout_termination``); only ``terminated`` zeroes the target.

This module also holds the off-policy training loop and the small torch pieces that :mod:`pglab.algos.naf` and
:mod:`pglab.algos.trpo` share (MLP, Polyak update, replay buffer, deterministic evaluation).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import gymnasium as gym
import numpy as np
import pandas as pd
import torch
import torch.nn.functional as F
from gymnasium import spaces
from torch import nn

import pglab  # noqa: F401  (registers the pglab environments)
from pglab.algos.ppo import make_env
from pglab.results import RunResult, episodes_frame
from pglab.seeding import eval_seed, seed_everything
from pglab.validation import check_env_kwargs, check_int, check_real, check_widths

# ---------------------------------------------------------------------------------------------------------
# Shared torch pieces


def mlp(
    sizes: tuple[int, ...], activation: type[nn.Module] = nn.ReLU, output: nn.Module | None = None
) -> nn.Sequential:
    """Linear layers of widths ``sizes`` with ``activation`` between them and an optional output module
    (SB3's ``create_mlp``: torch's default Linear init)."""
    layers: list[nn.Module] = []
    for k, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        if k:
            layers.append(activation())
        layers.append(nn.Linear(n_in, n_out))
    if output is not None:
        layers.append(output)
    return nn.Sequential(*layers)


@torch.no_grad()
def polyak_update(params, target_params, tau: float) -> None:
    """target <- (1 - tau) target + tau source, in place (the arithmetic of SB3's ``polyak_update``)."""
    targets = [p.data for p in target_params]
    torch._foreach_mul_(targets, 1.0 - tau)
    torch._foreach_add_(targets, [p.data for p in params], alpha=tau)


def adam(params, lr: float) -> torch.optim.Adam:
    """torch's Adam with its defaults (as SB3 builds it), using the multi-tensor kernels (fewer ops on CPU)."""
    return torch.optim.Adam(params, lr=lr, foreach=True)


def hard_copy(module: nn.Module) -> nn.Module:
    """A frozen copy of ``module`` to serve as its target network."""
    target = copy.deepcopy(module)
    target.requires_grad_(False)
    return target


@dataclass
class Batch:
    """A minibatch of transitions as float32 tensors of shape (B, ·); reward and terminated are (B, 1)."""

    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    next_obs: torch.Tensor
    terminated: torch.Tensor


class ReplayBuffer:
    """A ring buffer of (s, a, r, s', terminated); ``sample`` draws indices uniformly with replacement."""

    def __init__(self, capacity: int, obs_dim: int, act_dim: int) -> None:
        self.capacity, self.size, self.pos = capacity, 0, 0
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), np.float32)
        self.action = np.zeros((capacity, act_dim), np.float32)
        self.reward = np.zeros((capacity, 1), np.float32)
        self.terminated = np.zeros((capacity, 1), np.float32)

    def add(self, obs, action, reward: float, next_obs, terminated: bool) -> None:
        i = self.pos
        self.obs[i], self.action[i], self.reward[i] = obs, action, reward
        self.next_obs[i], self.terminated[i] = next_obs, float(terminated)
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        idx = rng.integers(0, self.size, size=batch_size)
        return Batch(
            *(
                torch.from_numpy(a[idx])
                for a in (self.obs, self.action, self.reward, self.next_obs, self.terminated)
            )
        )


def obs_tensor(obs) -> torch.Tensor:
    return torch.as_tensor(np.asarray(obs, dtype=np.float32))


def evaluate(
    act: Callable[[np.ndarray], np.ndarray], env: gym.Env, seed: int, episodes: int
) -> tuple[list, list]:
    """Returns and lengths of ``episodes`` episodes of the deterministic policy ``act`` (obs -> env action);
    episode k starts from ``reset(seed=eval_seed(seed, k))``, so every method of a run sees the same starts."""
    returns, lengths = [], []
    for k in range(episodes):
        obs, _ = env.reset(seed=eval_seed(seed, k))
        total, length, done = 0.0, 0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(act(obs))
            total, length, done = total + float(reward), length + 1, terminated or truncated
        returns.append(total)
        lengths.append(length)
    return returns, lengths


def check_box_env(owner: str, env: gym.Env) -> None:
    """The off-policy and TRPO learners need a 1-D Box observation and a bounded 1-D Box action space."""
    obs, act = env.observation_space, env.action_space
    if not (isinstance(obs, spaces.Box) and len(obs.shape) == 1):
        raise ValueError(f"{owner}: the observation space must be a 1-D Box, got {obs}")
    if not (isinstance(act, spaces.Box) and len(act.shape) == 1):
        raise ValueError(f"{owner}: the action space must be a 1-D Box (continuous actions), got {act}")
    if not (np.isfinite(act.low).all() and np.isfinite(act.high).all()):
        raise ValueError(f"{owner}: the action space must have finite bounds, got {act}")


def eval_frame(rows: list[dict]) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=["env_steps", "eval_return", "eval_std", "wall_s"])


def run_summary(eval_rows: list[dict], train_wall_s: float, env_steps: int) -> dict[str, float]:
    """Scalars every learner reports: the last evaluation, the best one, and the time per env step."""
    table = eval_frame(eval_rows)
    return {
        "final_eval_return": float(table["eval_return"].iloc[-1]),
        "best_eval_return": float(table["eval_return"].max()),
        "train_wall_s": train_wall_s,
        "env_steps": float(env_steps),
        "s_per_env_step": train_wall_s / env_steps,
    }


def steps_to_threshold(eval_table: pd.DataFrame, threshold: float) -> pd.DataFrame:
    """Per run (``variant``, ``seed``): the first evaluated env step whose ``eval_return`` >= ``threshold``.

    Columns: variant, seed, steps (NaN if never reached), budget (the run's last evaluated env step), reached,
    steps_or_budget (steps, or the budget for runs that never reached it: a lower bound, censored).
    """
    rows = []
    for (variant, seed), run in eval_table.groupby(["variant", "seed"], sort=False):
        run = run.sort_values("env_steps")
        hits = run.loc[run["eval_return"] >= threshold, "env_steps"]
        budget = float(run["env_steps"].max())
        steps = float(hits.iloc[0]) if len(hits) else math.nan
        rows.append(
            {
                "variant": variant,
                "seed": seed,
                "steps": steps,
                "budget": budget,
                "reached": bool(len(hits)),
                "steps_or_budget": steps if len(hits) else budget,
            }
        )
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------------------------------
# Configs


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
        if not isinstance(self.env_id, str) or not self.env_id:
            raise TypeError(f"{owner}.env_id must be a non-empty gymnasium id string, got {self.env_id!r}")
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
        env = make_env(self.env_id, self.env_kwargs)
        try:
            check_box_env(owner, env)
        finally:
            env.close()

    def make_agent(self, obs_dim: int, act_dim: int):
        raise NotImplementedError

    def run(self, seed: int, progress: bool = False) -> RunResult:
        """Train one run from scratch with ``seed``; see :func:`train_off_policy`."""
        return train_off_policy(self, seed, progress)


@dataclass(frozen=True)
class DDPGConfig(OffPolicyConfig):
    """DDPG (Lillicrap et al. 2016) = Stable-Baselines3 ``DDPG``; defaults: zoo Pendulum-v1 (see the base class)."""

    label: ClassVar[str] = "DDPG"

    def make_agent(self, obs_dim: int, act_dim: int) -> DDPGAgent:
        return DDPGAgent(self, obs_dim, act_dim)


@dataclass(frozen=True)
class SVG0Config(OffPolicyConfig):
    """SVG(0) (Heess et al. 2015): DDPG with a reparameterised tanh-Gaussian actor; the actor's own noise explores."""

    action_noise_std: float = 0.0
    """Extra Gaussian noise on the sampled action; 0: SVG(0) explores with its own policy noise (Heess et al.)."""

    label: ClassVar[str] = "SVG(0)"

    def make_agent(self, obs_dim: int, act_dim: int) -> SVG0Agent:
        return SVG0Agent(self, obs_dim, act_dim)


@dataclass(frozen=True)
class SB3DDPGConfig(DDPGConfig):
    """Stable-Baselines3's ``DDPG`` at exactly the hyperparameters of :class:`DDPGConfig`, logged and evaluated
    with the same protocol (the external reference for pglab's DDPG)."""

    label: ClassVar[str] = "SB3 DDPG"

    def run(self, seed: int, progress: bool = False) -> RunResult:
        return train_sb3_ddpg(self, seed, progress)


# ---------------------------------------------------------------------------------------------------------
# Networks


class QNetwork(nn.Module):
    """Q_w(s, a): a ReLU MLP on the concatenation [s, a] (SB3's ``ContinuousCritic`` with one critic)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden_sizes: tuple[int, ...]) -> None:
        super().__init__()
        self.q = mlp((obs_dim + act_dim, *hidden_sizes, 1))

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.q(torch.cat([obs, action], dim=-1))


class DeterministicActor(nn.Module):
    """mu_theta(s) = tanh(MLP(s)) in [-1, 1]^d (SB3's TD3/DDPG ``Actor``)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden_sizes: tuple[int, ...]) -> None:
        super().__init__()
        self.mu = mlp((obs_dim, *hidden_sizes, act_dim), output=nn.Tanh())

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.mu(obs)


LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0
"""Clamp of the Gaussian actor's log-std head (SB3 SAC's values)."""


class GaussianActor(nn.Module):
    """a_theta(s, eps) = tanh(mu(s) + sigma(s) eps): a ReLU trunk with a mean head and a log-std head
    (SB3's SAC ``Actor`` without gSDE); ``eps = 0`` gives the deterministic action tanh(mu(s))."""

    def __init__(self, obs_dim: int, act_dim: int, hidden_sizes: tuple[int, ...]) -> None:
        super().__init__()
        self.trunk = mlp((obs_dim, *hidden_sizes), output=nn.ReLU())
        self.mean = nn.Linear(hidden_sizes[-1], act_dim)
        self.log_std = nn.Linear(hidden_sizes[-1], act_dim)

    def distribution(self, obs: torch.Tensor) -> torch.distributions.Normal:
        """The Gaussian of the pre-squash action u = mu(s) + sigma(s) eps."""
        h = self.trunk(obs)
        log_std = self.log_std(h).clamp(LOG_STD_MIN, LOG_STD_MAX)
        return torch.distributions.Normal(self.mean(h), log_std.exp())

    def forward(self, obs: torch.Tensor, eps: torch.Tensor | None = None) -> torch.Tensor:
        dist = self.distribution(obs)
        u = dist.loc if eps is None else dist.loc + dist.scale * eps
        return torch.tanh(u)


def dpg_objective(actor: Callable, critic: Callable, obs: torch.Tensor) -> torch.Tensor:
    """mean_s Q(s, mu_theta(s)); its gradient in theta is the deterministic policy gradient (slide 33, DPG)."""
    return critic(obs, actor(obs)).mean()


def svg0_objective(
    actor: GaussianActor, critic: Callable, obs: torch.Tensor, eps: torch.Tensor
) -> torch.Tensor:
    """mean Q(s, a_theta(s, eps)) for given noise; its gradient is the reparameterised SVG(0) estimate (slide 33)."""
    return critic(obs, actor(obs, eps)).mean()


# ---------------------------------------------------------------------------------------------------------
# Agents


class DDPGAgent:
    """Actor, critic, their targets and optimisers; :meth:`update` is one gradient step of both."""

    def __init__(self, cfg: OffPolicyConfig, obs_dim: int, act_dim: int) -> None:
        self.gamma, self.tau, self.noise_std, self.act_dim = cfg.gamma, cfg.tau, cfg.action_noise_std, act_dim
        # creation order of SB3's TD3Policy._build: actor, actor target, critic, critic target
        self.actor = self.make_actor(obs_dim, act_dim, cfg.hidden_sizes)
        self.actor_target = hard_copy(self.make_actor(obs_dim, act_dim, cfg.hidden_sizes))
        self.actor_target.load_state_dict(self.actor.state_dict())
        self.critic = QNetwork(obs_dim, act_dim, cfg.hidden_sizes)
        self.critic_target = hard_copy(QNetwork(obs_dim, act_dim, cfg.hidden_sizes))
        self.critic_target.load_state_dict(self.critic.state_dict())
        self.actor_opt = adam(self.actor.parameters(), cfg.learning_rate)
        self.critic_opt = adam(self.critic.parameters(), cfg.learning_rate)

    def make_actor(self, obs_dim: int, act_dim: int, hidden_sizes: tuple[int, ...]) -> nn.Module:
        return DeterministicActor(obs_dim, act_dim, hidden_sizes)

    def actor_action(self, actor: nn.Module, obs: torch.Tensor) -> torch.Tensor:
        """The action whose critic gradient trains the actor (and, for the target actor, forms the target)."""
        return actor(obs)

    @torch.no_grad()
    def greedy(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic action mu(s) in [-1, 1]^d."""
        return self.actor(obs_tensor(obs)).numpy()

    def explore(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Behaviour action: clip(mu(s) + N(0, noise_std^2), -1, 1) (SB3's NormalActionNoise)."""
        action = self.greedy(obs)
        if self.noise_std > 0:
            action = np.clip(action + self.noise_std * rng.standard_normal(self.act_dim), -1.0, 1.0)
        return action

    def update(self, batch: Batch) -> dict[str, float]:
        """One critic step on the TD target, one actor step on -mean Q(s, a_theta(s)), then Polyak updates."""
        with torch.no_grad():
            next_q = self.critic_target(batch.next_obs, self.actor_action(self.actor_target, batch.next_obs))
            target = batch.reward + (1.0 - batch.terminated) * self.gamma * next_q
        critic_loss = F.mse_loss(self.critic(batch.obs, batch.action), target)
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()

        actor_loss = -self.critic(batch.obs, self.actor_action(self.actor, batch.obs)).mean()
        self.actor_opt.zero_grad()
        actor_loss.backward()
        self.actor_opt.step()

        polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
        polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)
        return {"critic_loss": critic_loss.item(), "actor_loss": actor_loss.item()}


class SVG0Agent(DDPGAgent):
    """DDPG with a reparameterised stochastic actor: a_theta(s, eps) = tanh(mu(s) + sigma(s) eps)."""

    def make_actor(self, obs_dim: int, act_dim: int, hidden_sizes: tuple[int, ...]) -> nn.Module:
        return GaussianActor(obs_dim, act_dim, hidden_sizes)

    def actor_action(self, actor: nn.Module, obs: torch.Tensor) -> torch.Tensor:
        return actor(obs, torch.randn(obs.shape[0], self.act_dim))

    def explore(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A sample tanh(mu + sigma eps) of the current actor (eps from ``rng``), plus optional extra noise."""
        eps = torch.from_numpy(rng.standard_normal(self.act_dim).astype(np.float32))
        with torch.no_grad():
            action = self.actor(obs_tensor(obs), eps).numpy()
        if self.noise_std > 0:
            action = np.clip(action + self.noise_std * rng.standard_normal(self.act_dim), -1.0, 1.0)
        return action


# ---------------------------------------------------------------------------------------------------------
# Training loop (shared by DDPG, SVG(0) and NAF)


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
        eval_rows.append(
            {
                "env_steps": t,
                "eval_return": float(np.mean(returns)),
                "eval_std": float(np.std(returns)),
                "wall_s": time.perf_counter() - start,
            }
        )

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
        scalars=run_summary(eval_rows, train_wall_s, cfg.total_timesteps),
    )


# ---------------------------------------------------------------------------------------------------------
# Stable-Baselines3 DDPG at the same hyperparameters (external reference)


def train_sb3_ddpg(cfg: SB3DDPGConfig, seed: int, progress: bool = False) -> RunResult:
    """SB3 ``DDPG("MlpPolicy")`` with every hyperparameter of ``cfg``; training episodes and periodic
    deterministic evaluations are logged exactly as :func:`train_off_policy` logs them."""
    from stable_baselines3 import DDPG
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    from pglab.algos.sb3 import EpisodeLogger

    seed_everything(seed)
    env, eval_env = make_env(cfg.env_id, cfg.env_kwargs), make_env(cfg.env_id, cfg.env_kwargs)
    act_dim = env.action_space.shape[0]
    noise = (
        NormalActionNoise(np.zeros(act_dim), cfg.action_noise_std * np.ones(act_dim))
        if cfg.action_noise_std
        else None
    )
    model = DDPG(
        "MlpPolicy",
        env,
        learning_rate=cfg.learning_rate,
        buffer_size=cfg.buffer_size,
        learning_starts=cfg.learning_starts,
        batch_size=cfg.batch_size,
        tau=cfg.tau,
        gamma=cfg.gamma,
        train_freq=cfg.train_freq,
        gradient_steps=cfg.gradient_steps,
        action_noise=noise,
        policy_kwargs={"net_arch": list(cfg.hidden_sizes)},
        seed=seed,
        device="cpu",
    )
    eval_rows: list[dict] = []

    class PeriodicEval(BaseCallback):
        def _evaluate(self) -> None:
            returns, _ = evaluate(
                lambda o: model.predict(o, deterministic=True)[0], eval_env, seed, cfg.eval_episodes
            )
            eval_rows.append(
                {
                    "env_steps": self.num_timesteps,
                    "eval_return": float(np.mean(returns)),
                    "eval_std": float(np.std(returns)),
                    "wall_s": time.perf_counter() - start,
                }
            )

        def _on_training_start(self) -> None:
            self._evaluate()

        def _on_step(self) -> bool:
            if self.num_timesteps % cfg.eval_every == 0 or self.num_timesteps == cfg.total_timesteps:
                self._evaluate()
            return True

    logger = EpisodeLogger(progress)
    start = time.perf_counter()
    model.learn(cfg.total_timesteps, callback=[logger, PeriodicEval()])
    train_wall_s = time.perf_counter() - start
    env.close()
    eval_env.close()
    return RunResult(
        episodes=logger.episodes(),
        tables={"eval": eval_frame(eval_rows)},
        scalars=run_summary(eval_rows, train_wall_s, model.num_timesteps),
    )


# ---------------------------------------------------------------------------------------------------------
# Exact check: the DPG is the sigma -> 0 limit of the stochastic policy gradient (seed 003 slide 33)


def cosine_bandit(
    sigmas,
    *,
    theta: float = 0.4,
    k: float = 1.3,
    c: float = 2.0,
    states: tuple[float, ...] = (-1.5, -0.4, 0.3, 0.9, 2.0),
    n_samples: int = 200_000,
    seed: int = 0,
) -> pd.DataFrame:
    """Stochastic and deterministic policy gradients on a one-step bandit with a closed form.

    Reward r(s, a) = -(a - k s)^2 + c cos(a), states uniform on ``states``, policy a ~ N(theta s, sigma^2):
    exact stochastic PG  d/dtheta E[r] = mean_s[-2 (theta - k) s^2 - c exp(-sigma^2 / 2) s sin(theta s)]
    (E cos a = exp(-sigma^2/2) cos(theta s)); DPG = d/dtheta mean_s r(s, theta s), by :func:`dpg_objective` and
    autograd with the reward as a known critic. Per sigma, also the Monte Carlo mean, standard error and
    per-sample std of the likelihood-ratio estimator (a - theta s) s / sigma^2 r(s, a) and of the reparameterised
    (SVG) estimator s dr/da(s, a), both unbiased for the stochastic PG.
    """
    s = np.asarray(states, dtype=np.float64)
    actor = nn.Linear(1, 1, bias=False).double()
    with torch.no_grad():
        actor.weight.fill_(theta)

    def reward(obs, action):
        return -((action - k * obs) ** 2) + c * torch.cos(action)

    (dpg,) = torch.autograd.grad(dpg_objective(actor, reward, torch.as_tensor(s[:, None])), actor.weight)
    rng = np.random.default_rng(seed)
    rows = []
    for sigma in sigmas:
        states_mc = rng.choice(s, n_samples)
        a = theta * states_mc + sigma * rng.standard_normal(n_samples)
        r = -((a - k * states_mc) ** 2) + c * np.cos(a)
        likelihood_ratio = (a - theta * states_mc) * states_mc / sigma**2 * r
        reparameterised = states_mc * (-2 * (a - k * states_mc) - c * np.sin(a))
        exact = np.mean(-2 * (theta - k) * s**2 - c * np.exp(-(sigma**2) / 2) * s * np.sin(theta * s))
        row = {"sigma": sigma, "stochastic_pg": exact, "dpg": dpg.item(), "gap": abs(exact - dpg.item())}
        for name, samples in (("lr", likelihood_ratio), ("reparam", reparameterised)):
            row |= {
                f"{name}_mean": samples.mean(),
                f"{name}_se": samples.std() / math.sqrt(n_samples),
                f"{name}_sample_std": samples.std(),
            }
        rows.append(row)
    return pd.DataFrame(rows)
