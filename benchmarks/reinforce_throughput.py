"""REINFORCE throughput on the continuous cart-pole: the lab's starter loop, pglab's single run, the batched engine.

Measures run-steps per second (environment steps summed over runs) of

(a) the starter-style loop: a gymnasium env, the starter's torch policy returning ``Normal``, an autograd graph built
    step by step with a per-step ``log_prob`` append, one update per episode (as the lab's starter code does);
(b) pglab's single-run loop, ``ReinforceConfig.run`` (log-probabilities recomputed in one batch per episode);
(c) the batched engine, ``BatchedReinforce``, at N = 30 and N = 150 runs in one process, and N = 150 split over two
    processes (75 runs each: what ``run_sweep`` does with 2 workers).

and, on a Discrete-action env, seed 004's REINFORCE with a learned baseline on LunarLander-v3
(``pglab.analysis.classic_control_004.seed_004_configs``: 256-128-64 nets, lr 1e-4) as

(d) pglab's single run, ``ReinforceConfig.run``, consecutive runs of ``--lunar-episodes`` episodes;
(e) the Discrete engine, ``BatchedDiscreteReinforce``, consecutive batches of N = 5 such runs (one gymnasium env
    per run: the policies are batched, Box2D is not). Both include their set-up and measure the first episodes of
    training (short crashes of a near-random policy).

Variants (a)-(c) train the same configuration (the lab's defaults: no baseline, fixed variance 5) from scratch for a
fixed budget of seconds, repeated; the median rate is reported. Rates are given two ways: per wall-clock second and
per CPU second of the busiest process. On a quiet machine they agree; on a shared machine (the 2-core box this
project runs on) the CPU rate is the better estimate of the quiet-machine wall rate, and the ratios use it.

    .venv/bin/python benchmarks/reinforce_throughput.py [--seconds 20] [--repeats 3]

The line before the last reads ``Discrete (LunarLander-v3) CPU ratio: batched/single=<e/d>``; the last line reads
``ratios: batched/starter=<c/a> batched/single=<c/b>`` for N = 150 (the two-process split).
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

import pglab  # noqa: E402, F401  (registers pglab/ContinuousCartPole-v0)
from pglab.algos.reinforce import ReinforceConfig  # noqa: E402
from pglab.algos.reinforce.batched import BatchedReinforce  # noqa: E402
from pglab.algos.reinforce.discrete import BatchedDiscreteReinforce  # noqa: E402
from pglab.analysis.classic_control_004 import (  # noqa: E402
    REINFORCE,
    SEED_004_BUDGETS,
    seed_004_configs,
)

CONFIG = ReinforceConfig(episodes=50_000, test_episodes=0)
#: Seed 004's LunarLander REINFORCE with a learned baseline, without the final test episodes.
LUNAR = replace(seed_004_configs("LunarLander", SEED_004_BUDGETS["LunarLander"])[REINFORCE], test_episodes=0)


class StarterPolicy(torch.nn.Module):
    """The lab's starter policy: 4-64-1 ReLU, N(0, 1) weights, zero biases, returns Normal(mean, sqrt(5))."""

    def __init__(self) -> None:
        super().__init__()
        self.fc1 = torch.nn.Linear(4, 64)
        self.fc2_mean = torch.nn.Linear(64, 1)
        self.sigmasquared = 5
        for layer in (self.fc1, self.fc2_mean):
            torch.nn.init.normal_(layer.weight)
            torch.nn.init.zeros_(layer.bias)

    def forward(self, x: torch.Tensor) -> torch.distributions.Normal:
        mean = self.fc2_mean(torch.relu(self.fc1(x)))
        return torch.distributions.Normal(mean, np.sqrt(self.sigmasquared))


def starter_loop(seconds: float) -> tuple[int, float, float]:
    """(a): the starter's training loop for ``seconds``; returns (env steps, wall s, CPU s)."""
    torch.manual_seed(0)
    env = gym.make("pglab/ContinuousCartPole-v0")
    policy = StarterPolicy()
    optimizer = torch.optim.Adam(policy.parameters(), lr=CONFIG.learning_rate)
    steps, wall, cpu = 0, time.perf_counter(), time.process_time()
    obs, _ = env.reset(seed=0)
    while time.perf_counter() - wall < seconds:
        log_probs, rewards, done = [], [], False
        while not done:
            distribution = policy(torch.from_numpy(obs).float())
            action = distribution.sample()
            log_probs.append(distribution.log_prob(action))
            obs, reward, terminated, truncated, _ = env.step(action.detach().numpy())
            rewards.append(reward)
            done = terminated or truncated
        returns, running = [], 0.0
        for reward in reversed(rewards):
            running = reward + CONFIG.gamma * running
            returns.append(running)
        returns = torch.tensor(returns[::-1], dtype=torch.float32)
        loss = -(torch.stack(log_probs).squeeze(-1).squeeze(-1) * returns).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        steps += len(rewards)
        obs, _ = env.reset()
    return steps, time.perf_counter() - wall, time.process_time() - cpu


def single_loop(seconds: float) -> tuple[int, float, float]:
    """(b): consecutive ``ReinforceConfig.run`` calls (200 episodes, seeds 0, 1, ...) for ``seconds``."""
    config = ReinforceConfig(episodes=200, test_episodes=0)
    steps, wall, cpu, seed = 0, time.perf_counter(), time.process_time(), 0
    while time.perf_counter() - wall < seconds:
        steps += int(config.run(seed).episodes["length"].sum())
        seed += 1
    return steps, time.perf_counter() - wall, time.process_time() - cpu


def batched_loop(seconds: float, runs: int, first_seed: int = 0) -> tuple[int, float, float]:
    """(c): the engine with ``runs`` runs in lockstep for ``seconds`` (set-up excluded)."""
    torch.set_num_threads(1)
    engine = BatchedReinforce([(CONFIG, s) for s in range(first_seed, first_seed + runs)])
    wall, cpu = time.perf_counter(), time.process_time()
    engine.train(max_seconds=seconds)
    return engine.run_steps, time.perf_counter() - wall, time.process_time() - cpu


def batched_two_processes(seconds: float, runs: int) -> tuple[int, float, float]:
    """(c) split over two processes of ``runs / 2`` runs each; CPU time is that of the busier process."""
    half = runs // 2
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        parts = list(pool.map(batched_loop, [seconds, seconds], [half, runs - half], [0, half]))
    return sum(p[0] for p in parts), max(p[1] for p in parts), max(p[2] for p in parts)


def lunar_single_loop(seconds: float, episodes: int) -> tuple[int, float, float]:
    """(d): consecutive ``ReinforceConfig.run`` calls of ``episodes`` LunarLander episodes for ``seconds``."""
    config = replace(LUNAR, episodes=episodes)
    steps, wall, cpu, seed = 0, time.perf_counter(), time.process_time(), 0
    while time.perf_counter() - wall < seconds:
        steps += int(config.run(seed).episodes["length"].sum())
        seed += 1
    return steps, time.perf_counter() - wall, time.process_time() - cpu


def lunar_batched_loop(seconds: float, episodes: int, runs: int = 5) -> tuple[int, float, float]:
    """(e): consecutive batches of ``runs`` LunarLander runs of ``episodes`` episodes for ``seconds``."""
    config = replace(LUNAR, episodes=episodes)
    steps, wall, cpu, seed = 0, time.perf_counter(), time.process_time(), 0
    while time.perf_counter() - wall < seconds:
        engine = BatchedDiscreteReinforce([(config, s) for s in range(seed, seed + runs)])
        engine.train()
        steps += engine.run_steps
        seed += runs
    return steps, time.perf_counter() - wall, time.process_time() - cpu


def measure(name: str, loop, repeats: int, *args) -> tuple[float, float]:
    """Median wall and CPU rates (run-steps per second) over ``repeats`` calls of ``loop(*args)``."""
    walls, cpus = [], []
    for _ in range(repeats):
        steps, wall, cpu = loop(*args)
        walls.append(steps / wall)
        cpus.append(steps / cpu)
    wall_rate, cpu_rate = statistics.median(walls), statistics.median(cpus)
    print(f"{name:<44} {wall_rate:>12,.0f} {cpu_rate:>12,.0f}", flush=True)
    return wall_rate, cpu_rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="training budget of one measurement")
    parser.add_argument("--repeats", type=int, default=3, help="measurements per variant (median reported)")
    parser.add_argument(
        "--lunar-episodes", type=int, default=10, help="episodes of each LunarLander run in (d) and (e)"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(
        f"REINFORCE run-steps per second ({args.repeats} x {args.seconds:g} s each, median); load {os.getloadavg()}"
    )
    print(f"{'variant':<44} {'per wall s':>12} {'per CPU s':>12}")
    starter = measure("(a) starter-style loop", starter_loop, args.repeats, args.seconds)
    single = measure("(b) ReinforceConfig.run", single_loop, args.repeats, args.seconds)
    measure("(c) batched, N=30, 1 process", batched_loop, args.repeats, args.seconds, 30)
    one = measure("(c) batched, N=150, 1 process", batched_loop, args.repeats, args.seconds, 150)
    two = measure(
        "(c) batched, N=150, 2 processes x 75", batched_two_processes, args.repeats, args.seconds, 150
    )
    print(f"wall-clock ratios (N=150, 2 processes): batched/starter={two[0] / starter[0]:.0f} "
          f"batched/single={two[0] / single[0]:.0f}")  # fmt: skip
    print(
        f"CPU ratios (N=150, 1 process): batched/starter={one[1] / starter[1]:.0f} batched/single={one[1] / single[1]:.0f}"
    )
    lunar_single = measure(
        "(d) ReinforceConfig.run, LunarLander-v3",
        lunar_single_loop,
        args.repeats,
        args.seconds,
        args.lunar_episodes,
    )
    lunar_batched = measure(
        "(e) batched, N=5, LunarLander-v3",
        lunar_batched_loop,
        args.repeats,
        args.seconds,
        args.lunar_episodes,
    )
    print(f"Discrete (LunarLander-v3) CPU ratio: batched/single={lunar_batched[1] / lunar_single[1]:.1f}")
    print(f"ratios: batched/starter={two[1] / starter[1]:.0f} batched/single={two[1] / single[1]:.0f}")


if __name__ == "__main__":
    main()
