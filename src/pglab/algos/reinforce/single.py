"""REINFORCE (Williams 1992) with the baselines of seed 002, one update per episode.

The lab's algorithm (seed 001/002, reference lab_setups.md §1.3): a Gaussian policy ``N(mu(s), 5)`` whose mean is
a 4-64-1 ReLU MLP with N(0, 1) weights, Adam (lr 5e-3), gamma 0.98 and, after every episode, one gradient step
on the *mean* over the episode's steps (the ``1/T`` of seed 002's eq. 1)::

    loss = -(1/T) * sum_t log pi(a_t | s_t) * (v_t - b_t)

with ``v_t`` the discounted return-to-go and the baseline ``b_t`` one of
``none`` (eq. 1), ``constant`` B (eq. 3), ``standardized`` returns (eq. 2: ``(v_t - mean) / (std + eps)`` over
the episode replace ``v_t - b_t``) or ``learned`` (eq. 4: a state-value MLP fitted to ``v_t`` by MSE with its own
Adam, seed 004's REINFORCE with baseline, without a gamma^t factor as in seed 004's code).
A Discrete action space gets a categorical (softmax) policy instead (CartPole-v1, Acrobot-v1, LunarLander-v3).

``run_many`` / ``run_group`` train many runs at once (:func:`pglab.algos.reinforce.discrete.run_batched`):
Discrete-action configs on :mod:`pglab.algos.reinforce.discrete`, the continuous cart-pole on
:mod:`pglab.algos.reinforce.batched`, anything else one run at a time. Random streams of a run with seed ``s`` (both
batched engines draw the same numbers in the same order, which is what makes their runs equal to these):

1. ``init``: ``SeedSequence(s).spawn(2)[0]``: the policy's layers, then the value net's (learned baseline only),
   each layer's weight ``(out, in)`` then bias (:func:`pglab.policies.mlp_init_arrays`).
2. ``actions``: ``SeedSequence(s).spawn(2)[1]``: per step one standard normal per action dimension (Gaussian,
   ``a = mu + sigma * eps``) or one uniform (categorical, ``Generator.choice``). Nothing else uses it.
3. the training env: ``reset(seed=s)`` before the first episode, ``reset()`` after (gymnasium's own generator).
4. test episode ``i`` (deterministic: the mean, or the most probable action): ``reset(seed=eval_seed(s, i))``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
import torch
import torch.nn.functional as F
from tqdm.auto import tqdm

from pglab.algos.common.env import check_env_spaces, make_env
from pglab.algos.common.episodic import discounted_returns, env_action, make_policy, obs_dim, run_generators
from pglab.algos.common.evaluation import run_tests
from pglab.algos.reinforce.batched import standardize
from pglab.algos.reinforce.discrete import run_batched
from pglab.policies import INIT_SCHEMES, GaussianMLPPolicy, ValueMLP
from pglab.results import RunResult, episodes_frame
from pglab.seeding import seed_everything
from pglab.validation import check_choice, check_int, check_real, check_widths

BASELINES = ("none", "constant", "standardized", "learned")


# --------------------------------------------------------------------------------------------------
# Config and single-run training loop
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReinforceConfig:
    """REINFORCE with an optional baseline; defaults are the lab's (seed 001/002) unless a line says otherwise."""

    env_id: str = "pglab/ContinuousCartPole-v0"
    """Gymnasium env id; Box(k) actions get a Gaussian policy, Discrete ones a categorical policy (seed 004)."""
    episodes: int = 1000
    """Training episodes (the starter's ``--train_episodes``; seed 002 uses 50,000)."""
    hidden_sizes: tuple[int, ...] = (64,)
    """Hidden layer widths of the policy MLP (starter: one layer of 64, ReLU)."""
    init: str = "normal"
    """Policy weight init: ``normal`` = N(0, 1) weights, zero biases (starter) or ``uniform`` (torch Linear default)."""
    learning_rate: float = 5e-3
    """Adam step size of the policy (starter)."""
    gamma: float = 0.98
    """Discount factor (starter, seed 002)."""
    baseline: str = "none"
    """``none`` (eq. 1), ``constant`` (eq. 3), ``standardized`` (eq. 2) or ``learned`` (eq. 4) (seed 002)."""
    baseline_value: float = 20.0
    """B of the constant baseline (seed 001 uses 20; seed 002 compares 20, 50, 80)."""
    standardize_eps: float = 1e-8
    """eps in ``(v - mean) / (std + eps)`` of the standardized returns (seed 001's formula)."""
    sigma: float = math.sqrt(5.0)
    """Standard deviation of the Gaussian policy (starter: variance 5), the initial one if learned."""
    learn_sigma: bool = False
    """Learn a state-independent log-std with the policy (the lab's fixed variance if False)."""
    value_hidden_sizes: tuple[int, ...] = (64,)
    """Hidden widths of the learned baseline's value MLP (seed 004's CartPole value net as coded: 4-64-1)."""
    value_init: str = "uniform"
    """Init of the value MLP (torch Linear's default distribution)."""
    value_learning_rate: float = 1e-2
    """Adam step size of the value MLP, loss ``mean((V(s_t) - v_t)^2)`` (seed 004's CartPole alpha_value)."""
    test_episodes: int = 100
    """Deterministic test episodes after training (the starter's ``--test``: 100, mean action)."""

    def __post_init__(self) -> None:
        name = type(self).__name__
        check_env_spaces(name, self.env_id, discrete_actions=True, unbounded_actions=True)
        check_int(name, "episodes", self.episodes, low=1)
        check_widths(name, "hidden_sizes", self.hidden_sizes)
        check_choice(name, "init", self.init, INIT_SCHEMES)
        check_real(name, "learning_rate", self.learning_rate, low=0, low_open=True)
        check_real(name, "gamma", self.gamma, low=0, high=1)
        check_choice(name, "baseline", self.baseline, BASELINES)
        check_real(name, "baseline_value", self.baseline_value)
        check_real(name, "standardize_eps", self.standardize_eps, low=0)
        check_real(name, "sigma", self.sigma, low=0, low_open=True)
        if not isinstance(self.learn_sigma, bool):
            raise TypeError(f"{name}.learn_sigma must be a bool, got {self.learn_sigma!r}")
        check_widths(name, "value_hidden_sizes", self.value_hidden_sizes)
        check_choice(name, "value_init", self.value_init, INIT_SCHEMES)
        check_real(name, "value_learning_rate", self.value_learning_rate, low=0, low_open=True)
        check_int(name, "test_episodes", self.test_episodes, low=0)

    def run(self, seed: int, progress: bool = False) -> RunResult:
        """Train one run from scratch with seed ``seed``, then test it; see the module docstring for the streams."""
        return self.train(seed, progress)[0]

    def train(self, seed: int, progress: bool = False) -> tuple[RunResult, torch.nn.Module, ValueMLP | None]:
        """:meth:`run`, also returning the trained policy and value net (None without a learned baseline)."""
        seed_everything(seed)  # python, numpy, torch (one thread); the streams below are separate
        init_rng, action_rng = run_generators(seed)
        env = make_env(self.env_id)
        policy = make_policy(env, self.hidden_sizes, self.init, self.sigma, self.learn_sigma, init_rng)
        optimizer = torch.optim.Adam(policy.parameters(), lr=self.learning_rate)
        value = value_optimizer = None
        if self.baseline == "learned":
            value = ValueMLP(obs_dim(env), self.value_hidden_sizes, self.value_init, init_rng)
            value_optimizer = torch.optim.Adam(value.parameters(), lr=self.value_learning_rate)

        returns, lengths, walls = [], [], []
        start = time.perf_counter()
        obs, _ = env.reset(seed=seed)
        for episode in tqdm(range(self.episodes), disable=not progress, desc=f"REINFORCE seed {seed}"):
            if episode:
                obs, _ = env.reset()
            observations, actions, rewards = [], [], []
            done = False
            while not done:
                action = policy.act(obs, action_rng)
                observations.append(obs)
                actions.append(action)
                obs, reward, terminated, truncated, _ = env.step(env_action(env, action))
                rewards.append(float(reward))
                done = terminated or truncated

            self._update(
                policy, optimizer, value, value_optimizer, (observations, actions, rewards), seed, episode
            )
            returns.append(float(sum(rewards)))
            lengths.append(len(rewards))
            walls.append(time.perf_counter() - start)
        env.close()
        train_wall = time.perf_counter() - start

        scalars, test_table = run_tests(
            lambda o: env_action(env, policy.act_deterministic(o)), self.env_id, (), seed, self.test_episodes
        )
        scalars.update(train_wall_s=train_wall, test_wall_s=time.perf_counter() - start - train_wall)
        if isinstance(policy, GaussianMLPPolicy):
            scalars["final_sigma"] = float(policy.std()[0].detach())
        return (
            RunResult(episodes_frame(returns, lengths, walls), {"test": test_table}, scalars),
            policy,
            value,
        )

    def losses(
        self, policy, value, observations, actions, rewards
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """The policy loss of one finished episode (and the learned baseline's value loss, else None).

        ``loss = -(1/T) sum_t log pi(a_t|s_t) w_t`` with ``w_t`` the return-to-go minus the baseline (the
        standardized returns for ``standardized``; ``v_t - V(s_t)`` with V not differentiated for ``learned``),
        and ``value_loss = mean_t (V(s_t) - v_t)^2`` (torch's ``mse_loss``).
        """
        obs = torch.as_tensor(np.asarray(observations), dtype=torch.float64)
        returns = discounted_returns(rewards, self.gamma)
        value_loss = None
        if self.baseline == "learned":
            values = value(obs)
            value_loss = F.mse_loss(values, torch.from_numpy(returns))
            weights = torch.from_numpy(returns) - values.detach()
        elif self.baseline == "standardized":
            weights = torch.from_numpy(standardize(returns, self.standardize_eps))
        elif self.baseline == "constant":
            weights = torch.from_numpy(returns - self.baseline_value)
        else:
            weights = torch.from_numpy(returns)
        loss = -(policy.log_prob(obs, torch.as_tensor(np.asarray(actions))) * weights).mean()
        return loss, value_loss

    def _update(self, policy, optimizer, value, value_optimizer, episode, seed: int, index: int) -> None:
        """One Adam step on the policy loss (and one on the value loss) of a finished ``episode``."""
        loss, value_loss = self.losses(policy, value, *episode)
        if not torch.isfinite(loss):
            raise FloatingPointError(
                f"REINFORCE seed {seed}: non-finite loss {loss.item()} at episode {index}"
            )
        for opt, objective in ((value_optimizer, value_loss), (optimizer, loss)):
            if objective is not None:
                opt.zero_grad()
                objective.backward()
                opt.step()
                if not all(torch.isfinite(p).all() for group in opt.param_groups for p in group["params"]):
                    raise FloatingPointError(
                        f"REINFORCE seed {seed}: non-finite parameters after episode {index}"
                    )

    def run_many(self, seeds: list[int], progress: bool = False) -> list[RunResult]:
        """``[self.run(s) for s in seeds]``, trained together by the batched engine where it applies."""
        return run_batched([(self, s) for s in seeds], progress=progress)

    @staticmethod
    def run_group(pairs: list[tuple[ReinforceConfig, int]], progress: bool = False) -> list[RunResult]:
        """Train many ``(config, seed)`` pairs, batching those the engine can run together (see ``run_batched``)."""
        pairs = list(pairs)
        for config, _ in pairs:
            if not isinstance(config, ReinforceConfig):
                raise TypeError(
                    f"run_group takes (ReinforceConfig, seed) pairs, got a {type(config).__name__}"
                )
        return run_batched(pairs, progress=progress)


def seed_002_variants(episodes: int = 50_000) -> dict[str, ReinforceConfig]:
    """The five REINFORCE variants of seed 002's Fig. 1 (no baseline, standardized returns, B = 20, 50, 80).

    They differ only in the baseline, so all of them (x 30 seeds: 150 runs) train as one batch of the engine.
    """
    base = ReinforceConfig(episodes=episodes)
    variants = {"no baseline": base, "standardized": replace(base, baseline="standardized")}
    for value in (20.0, 50.0, 80.0):
        variants[f"B={value:g}"] = replace(base, baseline="constant", baseline_value=value)
    return variants
