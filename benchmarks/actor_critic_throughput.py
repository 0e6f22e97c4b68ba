"""One-step actor-critic throughput on CartPole-v1 at seed 004's settings: the single run against the batched engine.

Measures run-steps per second (environment steps summed over runs) of

(a) pglab's single run, ``ActorCriticConfig.run`` (torch autograd and Adam, one gymnasium env), consecutive runs
    of ``--single-episodes`` episodes with seeds 0, 1, ...;
(b) the batched engine, ``BatchedActorCritic``, N = 5 runs in lockstep (seeds 0-4) and N = 20 (for scale).

Both train seed 004's CartPole configuration from scratch (128-64 nets, lr 1e-4 / 1e-3, gamma 0.99, I factor, no
test episodes) for a fixed budget of seconds, the variants interleaved and repeated; the median rate is reported.
Rates are given per wall-clock second and per CPU second of the process. On a quiet machine they agree; on a shared
machine the CPU rate is the better estimate of the quiet-machine rate, and the ratio uses it.

    .venv/bin/python benchmarks/actor_critic_throughput.py [--seconds 20] [--repeats 3]

The last line reads ``ratio: batched/single=<b/a>`` for N = 5.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import torch  # noqa: E402

from pglab.algos.actor_critic import ActorCriticConfig, BatchedActorCritic  # noqa: E402

#: Seed 004's CartPole actor-critic (the defaults), without the final test episodes.
CONFIG = ActorCriticConfig(env_id="CartPole-v1", episodes=700, test_episodes=0)


def single_loop(seconds: float, episodes: int) -> tuple[int, float, float]:
    """(a): consecutive ``ActorCriticConfig.run`` calls of ``episodes`` episodes for ``seconds``."""
    config = ActorCriticConfig(env_id=CONFIG.env_id, episodes=episodes, test_episodes=0)
    steps, wall, cpu, seed = 0, time.perf_counter(), time.process_time(), 0
    while time.perf_counter() - wall < seconds:
        steps += int(config.run(seed).episodes["length"].sum())
        seed += 1
    return steps, time.perf_counter() - wall, time.process_time() - cpu


def batched_loop(seconds: float, runs: int) -> tuple[int, float, float]:
    """(b): the engine with ``runs`` runs in lockstep for ``seconds`` (set-up excluded)."""
    engine = BatchedActorCritic([(CONFIG, seed) for seed in range(runs)])
    wall, cpu = time.perf_counter(), time.process_time()
    engine.train(max_seconds=seconds)
    return engine.run_steps, time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="training budget of one measurement")
    parser.add_argument("--repeats", type=int, default=3, help="measurements per variant (median reported)")
    parser.add_argument("--single-episodes", type=int, default=50, help="episodes of each single run in (a)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    variants = {
        "(a) ActorCriticConfig.run": (single_loop, args.single_episodes),
        "(b) batched, N=5": (batched_loop, 5),
        "(b) batched, N=20": (batched_loop, 20),
    }
    rates: dict[str, tuple[list[float], list[float]]] = {name: ([], []) for name in variants}
    print(
        f"actor-critic run-steps per second on {CONFIG.env_id} ({args.repeats} x {args.seconds:g} s, median)"
    )
    print(f"load average at start {os.getloadavg()}")
    for _ in range(args.repeats):  # interleaved, so that a change of machine load hits every variant alike
        for name, (loop, arg) in variants.items():
            steps, wall, cpu = loop(args.seconds, arg)
            rates[name][0].append(steps / wall)
            rates[name][1].append(steps / cpu)
    print(f"{'variant':<32} {'per wall s':>12} {'per CPU s':>12}")
    medians = {}
    for name, (walls, cpus) in rates.items():
        medians[name] = statistics.median(walls), statistics.median(cpus)
        print(f"{name:<32} {medians[name][0]:>12,.0f} {medians[name][1]:>12,.0f}")
    single, batched = medians["(a) ActorCriticConfig.run"], medians["(b) batched, N=5"]
    print(f"load average at end {os.getloadavg()}")
    print(f"wall-clock ratio (N=5): batched/single={batched[0] / single[0]:.1f}")
    print(f"ratio: batched/single={batched[1] / single[1]:.1f}")


if __name__ == "__main__":
    main()
