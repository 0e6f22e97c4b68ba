"""One-step actor-critic (episodic), Sutton & Barto 2nd ed. §13.5, as seed 004's Algorithm 2.

After every step, with ``delta = R + gamma * v(S') - v(S)`` (``v(S') = 0`` at a terminal state)::

    critic: one Adam step on  I * (R + gamma * v(S') - v(S))^2      (v(S') not differentiated)
    actor:  one Adam step on -I * delta * log pi(A|S)              (delta not differentiated)
    I <- gamma * I                                                  (I = 1 at the start of each episode)

The ``I`` factor is optional (``discount_updates``): seed 004's code multiplies *both* losses by it for CartPole
and Acrobot and drops it for LunarLander (reference lab_setups.md §2.2). The critic's loss is torch's
``mse_loss`` as in seed 004's code, whose gradient is ``2 delta grad v`` rather than Algorithm 2's ``delta grad v``
(Adam makes the factor nearly irrelevant). Seed 004 treats a time-limit truncation as terminal (``v(S') = 0``),
biased at the 500-step cap; ``bootstrap_truncated=True`` bootstraps instead.

Random streams as in :mod:`pglab.algos.reinforce`: ``init`` (actor layers, then critic layers), ``actions`` (one
draw per step), the env reset with ``seed`` then without, test episode ``i`` with ``eval_seed(seed, i)``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F
from tqdm.auto import tqdm

from pglab.algos.common.episodic import env_action, make_policy, obs_dim, run_generators
from pglab.algos.common.evaluation import run_tests
from pglab.policies import INIT_SCHEMES, GaussianMLPPolicy, ValueMLP
from pglab.results import RunResult, episodes_frame
from pglab.seeding import seed_everything
from pglab.validation import check_choice, check_int, check_real, check_widths


@dataclass(frozen=True)
class ActorCriticConfig:
    """One-step actor-critic; defaults are seed 004's CartPole setting (reference lab_setups.md §2.2)."""

    env_id: str = "CartPole-v1"
    """Gymnasium env id (seed 004: CartPole-v1, Acrobot-v1, LunarLander-v3); Box(k) actions get a Gaussian policy."""
    episodes: int = 700
    """Training episodes (seed 004: CartPole 700, Acrobot 250, LunarLander 5000)."""
    hidden_sizes: tuple[int, ...] = (128, 64)
    """Hidden widths of the actor MLP, ReLU (seed 004)."""
    value_hidden_sizes: tuple[int, ...] = (128, 64)
    """Hidden widths of the critic MLP, ReLU (seed 004)."""
    init: str = "uniform"
    """Init of both MLPs: ``uniform`` (torch Linear's default, as seed 004) or ``normal`` (N(0, 1), the lab's)."""
    learning_rate: float = 1e-4
    """Adam step size of the actor (seed 004, all envs)."""
    value_learning_rate: float = 1e-3
    """Adam step size of the critic (seed 004, all envs)."""
    gamma: float = 0.99
    """Discount factor (seed 004)."""
    discount_updates: bool = True
    """Multiply both losses by I = gamma^t (seed 004: True for CartPole and Acrobot, False for LunarLander)."""
    bootstrap_truncated: bool = False
    """Bootstrap v(S') when the time limit truncates (False: treat it as terminal, as seed 004's code)."""
    sigma: float = math.sqrt(5.0)
    """Standard deviation of a Gaussian policy (Box actions; the lab's variance 5), the initial one if learned."""
    learn_sigma: bool = False
    """Learn a state-independent log-std (Box actions only)."""
    test_episodes: int = 100
    """Deterministic test episodes after training (argmax or mean action)."""

    def __post_init__(self) -> None:
        name = type(self).__name__
        if not isinstance(self.env_id, str) or not self.env_id:
            raise TypeError(f"{name}.env_id must be a non-empty str, got {self.env_id!r}")
        if self.env_id not in gym.registry:
            raise ValueError(f"{name}.env_id must be a registered gymnasium env id, got {self.env_id!r}")
        check_int(name, "episodes", self.episodes, low=1)
        check_widths(name, "hidden_sizes", self.hidden_sizes)
        check_widths(name, "value_hidden_sizes", self.value_hidden_sizes)
        check_choice(name, "init", self.init, INIT_SCHEMES)
        check_real(name, "learning_rate", self.learning_rate, low=0, low_open=True)
        check_real(name, "value_learning_rate", self.value_learning_rate, low=0, low_open=True)
        check_real(name, "gamma", self.gamma, low=0, high=1)
        for flag in ("discount_updates", "bootstrap_truncated", "learn_sigma"):
            if not isinstance(getattr(self, flag), bool):
                raise TypeError(f"{name}.{flag} must be a bool, got {getattr(self, flag)!r}")
        check_real(name, "sigma", self.sigma, low=0, low_open=True)
        check_int(name, "test_episodes", self.test_episodes, low=0)

    def losses(self, log_prob, values, reward, terminal, discount) -> tuple[torch.Tensor, torch.Tensor]:
        """Critic and actor losses of one transition.

        ``log_prob`` is ``log pi(A|S)``, ``values`` is ``[v(S), v(S')]`` (both differentiable), ``terminal`` means
        ``v(S') = 0``, ``discount`` is the current I.
        """
        next_value = 0.0 if terminal else values[1].item()
        target = torch.tensor(reward + self.gamma * next_value, dtype=torch.float64)
        delta = target.item() - values[0].item()
        return discount * F.mse_loss(values[0], target), -discount * delta * log_prob

    def run(self, seed: int, progress: bool = False) -> RunResult:
        """Train one run from scratch with seed ``seed``, then test it deterministically."""
        seed_everything(seed)
        init_rng, action_rng = run_generators(seed)
        env = gym.make(self.env_id)
        policy = make_policy(env, self.hidden_sizes, self.init, self.sigma, self.learn_sigma, init_rng)
        value = ValueMLP(obs_dim(env), self.value_hidden_sizes, self.init, init_rng)
        # One Adam over both nets (a parameter group each, so each keeps its own step size; the update of every
        # parameter is that of a separate Adam) in torch's multi-tensor form: less Python overhead per step.
        groups = [
            {"params": policy.parameters(), "lr": self.learning_rate},
            {"params": value.parameters(), "lr": self.value_learning_rate},
        ]
        optimizer = torch.optim.Adam(groups, foreach=True)

        returns, lengths, walls = [], [], []
        start = time.perf_counter()
        obs, _ = env.reset(seed=seed)
        for episode in tqdm(range(self.episodes), disable=not progress, desc=f"actor-critic seed {seed}"):
            if episode:
                obs, _ = env.reset()
            discount, total, length, done = 1.0, 0.0, 0, False
            while not done:
                distribution = policy(torch.as_tensor(obs, dtype=torch.float64))
                action = policy.sample(distribution, action_rng)
                next_obs, reward, terminated, truncated, _ = env.step(env_action(env, action))
                terminal = terminated or (truncated and not self.bootstrap_truncated)
                values = value(torch.as_tensor(np.stack([obs, next_obs]), dtype=torch.float64))
                log_prob = policy.log_prob_of(distribution, torch.as_tensor(action))
                value_loss, policy_loss = self.losses(log_prob, values, float(reward), terminal, discount)
                loss = value_loss + policy_loss  # disjoint parameters: each net gets its own loss's gradient
                if not torch.isfinite(loss):
                    raise FloatingPointError(
                        f"actor-critic seed {seed}: non-finite loss at episode {episode}"
                    )
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                if self.discount_updates:
                    discount *= self.gamma
                obs, total, length = next_obs, total + float(reward), length + 1
                done = terminated or truncated
            returns.append(total)
            lengths.append(length)
            walls.append(time.perf_counter() - start)
        env.close()
        train_wall = time.perf_counter() - start

        scalars, test_table = run_tests(
            lambda o: env_action(env, policy.act_deterministic(o)), self.env_id, (), seed, self.test_episodes
        )
        scalars.update(train_wall_s=train_wall, test_wall_s=time.perf_counter() - start - train_wall)
        if isinstance(policy, GaussianMLPPolicy):
            scalars["final_sigma"] = float(policy.std()[0].detach())
        return RunResult(episodes_frame(returns, lengths, walls), {"test": test_table}, scalars)
