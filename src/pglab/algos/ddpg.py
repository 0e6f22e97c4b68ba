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

The training loop, replay buffer and evaluation protocol are :mod:`pglab.algos.common.off_policy`'s (shared with
NAF); ``SB3DDPGConfig`` runs Stable-Baselines3's ``DDPG`` under the same protocol, as the external reference.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from pglab.algos.common.env import make_env
from pglab.algos.common.evaluation import eval_frame, eval_row, evaluate, summarize_evals
from pglab.algos.common.off_policy import OffPolicyConfig
from pglab.algos.common.replay import Batch
from pglab.algos.common.torch_nets import QNetwork, adam, hard_copy, mlp, obs_tensor, polyak_update
from pglab.results import RunResult
from pglab.seeding import seed_everything

# ---------------------------------------------------------------------------------------------------------
# Configs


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
# Stable-Baselines3 DDPG at the same hyperparameters (external reference)


def train_sb3_ddpg(cfg: SB3DDPGConfig, seed: int, progress: bool = False) -> RunResult:
    """SB3 ``DDPG("MlpPolicy")`` with every hyperparameter of ``cfg``; training episodes and periodic
    deterministic evaluations are logged exactly as
    :func:`pglab.algos.common.off_policy.train_off_policy` logs them."""
    from stable_baselines3 import DDPG
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    from pglab.algos.common.sb3_logging import EpisodeLogger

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
            eval_rows.append(eval_row(returns, self.num_timesteps, time.perf_counter() - start))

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
        scalars=summarize_evals(eval_rows, train_wall_s, model.num_timesteps),
    )
