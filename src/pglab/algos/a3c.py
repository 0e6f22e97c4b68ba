"""A3C: asynchronous advantage actor-critic (Mnih et al. 2016; seed 003 slide 40), Hogwild-style on CPU.

``workers`` processes each own an environment and a local copy of the actor and critic. Each repeatedly

1. copies the shared parameters into its local networks,
2. acts for ``n_steps`` steps (episodes may end and restart inside a segment),
3. computes n-step returns bootstrapped from the critic, ``R_t = r_t + γ R_{t+1}`` (``R = V(s_{t+n})`` after the
   segment, 0 after a terminal state; a time-limit truncation adds ``γ V(s_final)`` to its reward, as SB3 does),
4. takes the gradient of ``−mean(log π(a|s) A) − c_e mean(H[π]) + c_v mean((R − V(s))²)`` with
   ``A = R − V(s)``, clips its norm and applies it to the *shared* parameters with a *shared* RMSprop (Mnih et
   al.'s "shared RMSProp"), without a lock and without a replay buffer.

With one worker this is exactly a synchronous A2C step on one env (:func:`a2c_loss`, :func:`n_step_returns`,
checked against Stable-Baselines3's rollout buffer and a hand computation in ``tests/test_a3c.py``); with more
workers the updates interleave asynchronously, so runs with ``workers > 1`` are not bit-reproducible (the
operating system schedules the processes). The defaults are SB3 ``A2C``'s (n_steps 5, RMSprop lr 7e-4,
α 0.99, ε 1e-5, vf_coef 0.5, max_grad_norm 0.5, 64-64 tanh nets) with Mnih et al.'s entropy bonus 0.01.
"""

from __future__ import annotations

import math
import os
import queue as queue_module
import time
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pandas as pd
import torch
import torch.multiprocessing as mp
from torch import nn

from pglab.algos.common.env import check_env_spaces, make_env
from pglab.algos.common.evaluation import run_tests
from pglab.results import RunResult, episodes_frame
from pglab.validation import check_int, check_real, check_widths

# ------------------------------------------------------------------------------------------------
# Networks and the update of one segment
# ------------------------------------------------------------------------------------------------


def _mlp(sizes: list[int], out_gain: float) -> nn.Sequential:
    """tanh MLP with SB3's orthogonal init (gain √2 on hidden layers, ``out_gain`` on the output)."""
    layers: list[nn.Module] = []
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        layer = nn.Linear(n_in, n_out)
        last = i == len(sizes) - 2
        nn.init.orthogonal_(layer.weight, gain=out_gain if last else math.sqrt(2))
        nn.init.zeros_(layer.bias)
        layers += [layer] if last else [layer, nn.Tanh()]
    return nn.Sequential(*layers)


class ActorCritic(nn.Module):
    """Separate actor and critic MLPs; categorical policy for Discrete actions, Gaussian (state-independent
    log-std, initialised at 0 as SB3) for Box actions."""

    def __init__(self, obs_dim: int, action_space: gym.Space, hidden_sizes: tuple[int, ...]) -> None:
        super().__init__()
        self.discrete = isinstance(action_space, gym.spaces.Discrete)
        n_out = int(action_space.n) if self.discrete else int(np.prod(action_space.shape))
        self.actor = _mlp([obs_dim, *hidden_sizes, n_out], out_gain=0.01)
        self.critic = _mlp([obs_dim, *hidden_sizes, 1], out_gain=1.0)
        self.log_std = None if self.discrete else nn.Parameter(torch.zeros(n_out))

    def distribution(self, obs: torch.Tensor) -> torch.distributions.Distribution:
        out = self.actor(obs)
        if self.discrete:
            return torch.distributions.Categorical(logits=out)
        return torch.distributions.Normal(out, self.log_std.exp())

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        return self.critic(obs).squeeze(-1)

    def log_prob_entropy(self, obs: torch.Tensor, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        dist = self.distribution(obs)
        if self.discrete:
            return dist.log_prob(actions), dist.entropy()
        return dist.log_prob(actions).sum(-1), dist.entropy().sum(-1)

    @torch.no_grad()
    def act_deterministic(self, obs: np.ndarray) -> np.ndarray | int:
        """The mode of the policy (argmax, or the Gaussian mean; the env clips it), for test episodes."""
        out = self.actor(torch.as_tensor(obs, dtype=torch.float32))
        return int(out.argmax()) if self.discrete else out.numpy().astype(np.float64)


def n_step_returns(
    rewards: np.ndarray, episode_starts: np.ndarray, last_value: float, last_done: bool, gamma: float
) -> np.ndarray:
    """n-step returns of one segment: ``R_t = r_t + γ (1 − start_{t+1}) R_{t+1}``, ``R_n = V(s_n)`` unless done.

    ``episode_starts[t]`` is 1 where step t begins a new episode (SB3's convention), ``last_done`` whether the
    segment's last step ended its episode. Equals SB3's ``RolloutBuffer.compute_returns_and_advantage`` with
    ``gae_lambda = 1``.
    """
    returns = np.empty(len(rewards), dtype=np.float64)
    running = 0.0 if last_done else float(last_value)
    for t in reversed(range(len(rewards))):
        if t + 1 < len(rewards) and episode_starts[t + 1]:
            running = 0.0
        running = float(rewards[t]) + gamma * running
        returns[t] = running
    return returns


def a2c_loss(
    model: ActorCritic,
    obs: torch.Tensor,
    actions: torch.Tensor,
    returns: torch.Tensor,
    vf_coef: float,
    ent_coef: float,
) -> torch.Tensor:
    """SB3 A2C's loss on one batch: policy gradient + vf_coef · MSE − ent_coef · entropy (means)."""
    values = model.value(obs)
    log_prob, entropy = model.log_prob_entropy(obs, actions)
    advantages = (returns - values).detach()
    policy_loss = -(advantages * log_prob).mean()
    value_loss = torch.nn.functional.mse_loss(returns, values)
    return policy_loss + vf_coef * value_loss - ent_coef * entropy.mean()


class SharedRMSprop:
    """RMSprop (torch's, uncentred, no momentum) whose running averages live in shared memory, so every worker
    updates the same statistics (Mnih et al. 2016, "shared RMSProp")."""

    def __init__(self, params: list[nn.Parameter], lr: float, alpha: float, eps: float) -> None:
        self.params, self.lr, self.alpha, self.eps = params, lr, alpha, eps
        self.square_avg = [torch.zeros_like(p).share_memory_() for p in params]

    @torch.no_grad()
    def step(self, grads: list[torch.Tensor]) -> None:
        for p, g, avg in zip(self.params, grads, self.square_avg, strict=True):
            avg.mul_(self.alpha).addcmul_(g, g, value=1 - self.alpha)
            p.addcdiv_(g, avg.sqrt().add_(self.eps), value=-self.lr)


# ------------------------------------------------------------------------------------------------
# Config
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class A3CConfig:
    """A3C; defaults are SB3 A2C's (reference continuous_control.md §1.8) plus Mnih et al.'s entropy 0.01."""

    env_id: str = "CartPole-v1"
    """Gymnasium env id; Discrete actions get a categorical policy, Box actions a Gaussian one (clipped)."""
    workers: int = 2
    """Asynchronous actor-learner processes (each with its own env); 1 trains in this process."""
    total_timesteps: int = 100_000
    """Env steps summed over all workers."""
    n_steps: int = 5
    """Steps per worker between updates (Mnih et al.'s t_max; SB3 A2C's n_steps)."""
    gamma: float = 0.99
    """Discount factor."""
    learning_rate: float = 7e-4
    """RMSprop step size (SB3 A2C)."""
    rms_alpha: float = 0.99
    """RMSprop smoothing constant (SB3 A2C)."""
    rms_prop_eps: float = 1e-5
    """RMSprop epsilon (SB3 A2C)."""
    vf_coef: float = 0.5
    """Weight of the critic's squared error (SB3 A2C)."""
    ent_coef: float = 0.01
    """Weight of the entropy bonus (Mnih et al. 2016; SB3's default is 0)."""
    max_grad_norm: float = 0.5
    """Gradient norm clip per update (SB3 A2C)."""
    hidden_sizes: tuple[int, ...] = (64, 64)
    """Hidden widths of the actor and of the critic, tanh (SB3's MlpPolicy)."""
    test_episodes: int = 100
    """Deterministic test episodes after training (``pglab.algos.common.evaluation.run_tests``)."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_env_spaces(owner, self.env_id, discrete_actions=True, unbounded_actions=False)
        check_int(owner, "workers", self.workers, 1, 64)
        check_int(owner, "total_timesteps", self.total_timesteps, 1)
        check_int(owner, "n_steps", self.n_steps, 1)
        check_real(owner, "gamma", self.gamma, 0, 1)
        check_real(owner, "learning_rate", self.learning_rate, 0, low_open=True)
        check_real(owner, "rms_alpha", self.rms_alpha, 0, 1, high_open=True)
        check_real(owner, "rms_prop_eps", self.rms_prop_eps, 0, low_open=True)
        check_real(owner, "vf_coef", self.vf_coef, 0)
        check_real(owner, "ent_coef", self.ent_coef, 0)
        check_real(owner, "max_grad_norm", self.max_grad_norm, 0, low_open=True)
        object.__setattr__(self, "hidden_sizes", check_widths(owner, "hidden_sizes", self.hidden_sizes))
        check_int(owner, "test_episodes", self.test_episodes, 0)

    def build(self, seed: int) -> tuple[ActorCritic, SharedRMSprop]:
        """The shared model (initialised from ``seed``) and its shared optimiser."""
        env = make_env(self.env_id)
        torch.manual_seed(seed)
        model = ActorCritic(int(np.prod(env.observation_space.shape)), env.action_space, self.hidden_sizes)
        env.close()
        model.share_memory()
        optimizer = SharedRMSprop(
            list(model.parameters()), self.learning_rate, self.rms_alpha, self.rms_prop_eps
        )
        return model, optimizer

    def learn(self, seed: int, model: ActorCritic, optimizer: SharedRMSprop) -> tuple[list[list[tuple]], int]:
        """Train the shared ``model`` with ``workers`` asynchronous learners; their episode logs and the env
        steps taken (the budget, overshot by at most ``workers * n_steps``)."""
        ctx = mp.get_context("spawn")
        counter = ctx.Value("q", 0)
        start = time.perf_counter()
        if self.workers == 1:
            return [_learn(0, self, seed, model, optimizer, counter, start, None)], counter.value
        queue = ctx.Queue()
        procs = [
            ctx.Process(target=_learn, args=(rank, self, seed, model, optimizer, counter, start, queue))
            for rank in range(self.workers)
        ]
        for proc in procs:
            proc.start()
        try:
            logs = _collect(queue, procs)
        finally:
            for proc in procs:
                if proc.is_alive():
                    proc.terminate()
                proc.join()
        return logs, counter.value

    def run(self, seed: int, progress: bool = False) -> RunResult:
        """Train (``progress`` is accepted for the CLI; workers report only their episodes), then test the
        shared policy deterministically. Records the 1-minute load average at the start, since the wall-clock
        of asynchronous workers depends on how many cores are free."""
        load_average_1min = os.getloadavg()[0]
        model, optimizer = self.build(seed)
        start = time.perf_counter()
        logs, env_steps = self.learn(seed, model, optimizer)
        train_wall = time.perf_counter() - start
        scalars, test_table = run_tests(model.act_deterministic, self.env_id, (), seed, self.test_episodes)
        scalars.update(
            train_wall_s=train_wall,
            env_steps=float(env_steps),
            workers=float(self.workers),
            load_average_1min=load_average_1min,
        )
        return RunResult(episodes=_merge_logs(logs), tables={"test": test_table}, scalars=scalars)


# ------------------------------------------------------------------------------------------------
# One actor-learner
# ------------------------------------------------------------------------------------------------


def _collect(queue, procs) -> list[list[tuple]]:
    """Every worker's episode log, in rank order; a worker that fails or dies raises RuntimeError at once
    (instead of leaving the parent waiting for a log that never comes)."""
    logs: dict[int, list[tuple]] = {}
    while len(logs) < len(procs):
        try:
            rank, log = queue.get(timeout=1.0)
        except queue_module.Empty:
            dead = [
                (r, p.exitcode) for r, p in enumerate(procs) if p.exitcode not in (None, 0) and r not in logs
            ]
            if dead:
                raise RuntimeError(f"A3C workers died before reporting (rank, exit code): {dead}") from None
            continue
        if isinstance(log, str):
            raise RuntimeError(f"A3C worker {rank} failed: {log}")
        logs[rank] = log
    return [logs[rank] for rank in range(len(procs))]


def worker_seed(seed: int, rank: int) -> int:
    """The seed of worker ``rank``'s env and action sampling in run ``seed`` (distinct across runs and workers)."""
    return 1_000 * int(seed) + int(rank)


def _learn(rank, config, seed, shared, optimizer, counter, start, queue):
    """Worker ``rank``: act, compute the segment's gradient locally, apply it to the shared parameters.

    Returns (or puts on ``queue`` as ``(rank, log)``) its episode log: rows of (return, length, global env steps
    at the episode's end, wall seconds since ``start``, rank); a failure is put on the queue as its message.
    """
    try:
        torch.set_num_threads(1)
        log = _act_and_learn(rank, config, seed, shared, optimizer, counter, start)
    except Exception as err:  # noqa: BLE001 - reported to the parent, which raises
        if queue is None:
            raise
        queue.put((rank, f"{type(err).__name__}: {err}"))
        return None
    if queue is not None:
        queue.put((rank, log))
    return log


def _act_and_learn(rank, config, seed, shared, optimizer, counter, start) -> list[tuple]:
    env = make_env(config.env_id)
    own_seed = worker_seed(seed, rank)
    torch.manual_seed(own_seed)
    obs, _ = env.reset(seed=own_seed)
    local = ActorCritic(int(np.prod(env.observation_space.shape)), env.action_space, config.hidden_sizes)
    low, high = (None, None) if local.discrete else (env.action_space.low, env.action_space.high)
    log, ep_return, ep_length, episode_start = [], 0.0, 0, True
    while counter.value < config.total_timesteps:
        local.load_state_dict(shared.state_dict())
        seg_obs, seg_actions, seg_rewards, seg_starts = [], [], [], []
        done = False
        for _ in range(config.n_steps):
            with torch.no_grad():
                action = local.distribution(torch.as_tensor(obs, dtype=torch.float32)).sample()
            env_action = (
                int(action) if local.discrete else np.clip(action.numpy().astype(np.float64), low, high)
            )
            next_obs, reward, terminated, truncated, _ = env.step(env_action)
            ep_return, ep_length = ep_return + float(reward), ep_length + 1
            if truncated and not terminated:  # bootstrap the time limit, as SB3 does
                with torch.no_grad():
                    reward = float(reward) + config.gamma * float(
                        local.value(torch.as_tensor(next_obs, dtype=torch.float32))
                    )
            seg_obs.append(obs)
            seg_actions.append(action)
            seg_rewards.append(float(reward))
            seg_starts.append(episode_start)
            with counter.get_lock():
                counter.value += 1
                steps_now = counter.value
            done = terminated or truncated
            episode_start = done
            if done:
                log.append((ep_return, ep_length, steps_now, time.perf_counter() - start, rank))
                ep_return, ep_length = 0.0, 0
                next_obs, _ = env.reset()
            obs = next_obs
        with torch.no_grad():
            last_value = float(local.value(torch.as_tensor(obs, dtype=torch.float32)))
        returns = n_step_returns(np.array(seg_rewards), np.array(seg_starts), last_value, done, config.gamma)
        loss = a2c_loss(
            local,
            torch.as_tensor(np.array(seg_obs), dtype=torch.float32),
            torch.stack(seg_actions),
            torch.as_tensor(returns, dtype=torch.float32),
            config.vf_coef,
            config.ent_coef,
        )
        local.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(local.parameters(), config.max_grad_norm)
        optimizer.step([p.grad for p in local.parameters()])
    env.close()
    return log


def _merge_logs(logs: list[list[tuple]]) -> pd.DataFrame:
    """All workers' episodes in the order they ended (global env steps), as the tidy episode table."""
    rows = sorted((row for log in logs for row in log), key=lambda row: row[2])
    frame = episodes_frame(
        [r[0] for r in rows], [r[1] for r in rows], [r[3] for r in rows], worker=[r[4] for r in rows]
    )
    frame["env_steps"] = np.array([r[2] for r in rows], dtype=np.int64)
    return frame
