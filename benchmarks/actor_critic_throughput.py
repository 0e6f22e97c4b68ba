"""One-step actor-critic throughput at seed 004's settings: the single run against the batched engine.

Measures run-steps per second (environment steps summed over runs) on CartPole-v1 and on LunarLander-v3 of

(a) pglab's single run, ``ActorCriticConfig.run`` (torch autograd and Adam, one gymnasium env), consecutive runs
    of ``--single-episodes`` episodes with seeds 0, 1, ...;
(b) the batched engine, ``BatchedActorCritic``, N = 5 runs in lockstep (seeds 0-4), and N = 20 on CartPole (for
    scale). CartPole runs on the engine's numpy twin of the env; LunarLander (Box2D) on one gymnasium env per run
    (``GymLanes``), so only the policies and updates are batched there.

Both train seed 004's configuration from scratch (128-64 nets, lr 1e-4 / 1e-3, gamma 0.99; the I factor on
CartPole, not on LunarLander; no test episodes) for a fixed budget of seconds, the variants interleaved and
repeated; the median rate is reported. Rates are given per wall-clock second and per CPU second of the process.
On a quiet machine they agree; on a shared machine the CPU rate is the better estimate of the quiet-machine rate,
and the ratios use it. The rates are those of the first episodes of training (short LunarLander crashes).

    .venv/bin/python benchmarks/actor_critic_throughput.py [--seconds 20] [--repeats 3]

The last line reads ``ratio: batched/single=<b/a>`` for N = 5 on CartPole-v1.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from dataclasses import replace

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import torch  # noqa: E402

from pglab.algos.actor_critic import ActorCriticConfig, BatchedActorCritic  # noqa: E402

#: Seed 004's CartPole actor-critic (the defaults), without the final test episodes.
CONFIG = ActorCriticConfig(env_id="CartPole-v1", episodes=700, test_episodes=0)
#: Seed 004's LunarLander actor-critic: 5,000 episodes, no I factor.
LUNAR = replace(CONFIG, env_id="LunarLander-v3", episodes=5_000, discount_updates=False)
SINGLE, BATCHED = "(a) ActorCriticConfig.run", "(b) batched, N=5"


def single_loop(config: ActorCriticConfig, seconds: float, episodes: int) -> tuple[int, float, float]:
    """(a): consecutive ``config.run`` calls of ``episodes`` episodes for ``seconds``."""
    config = replace(config, episodes=episodes)
    steps, wall, cpu, seed = 0, time.perf_counter(), time.process_time(), 0
    while time.perf_counter() - wall < seconds:
        steps += int(config.run(seed).episodes["length"].sum())
        seed += 1
    return steps, time.perf_counter() - wall, time.process_time() - cpu


def batched_loop(config: ActorCriticConfig, seconds: float, runs: int) -> tuple[int, float, float]:
    """(b): the engine with ``runs`` runs of ``config`` in lockstep for ``seconds`` (set-up excluded)."""
    engine = BatchedActorCritic([(config, seed) for seed in range(runs)])
    wall, cpu = time.perf_counter(), time.process_time()
    engine.train(max_seconds=seconds)
    return engine.run_steps, time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="training budget of one measurement")
    parser.add_argument("--repeats", type=int, default=3, help="measurements per variant (median reported)")
    parser.add_argument(
        "--single-episodes", type=int, default=50, help="episodes of each CartPole run in (a)"
    )
    parser.add_argument(
        "--lunar-episodes", type=int, default=5, help="episodes of each LunarLander run in (a)"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    variants = {
        CONFIG.env_id: {
            SINGLE: (single_loop, CONFIG, args.single_episodes),
            BATCHED: (batched_loop, CONFIG, 5),
            "(b) batched, N=20": (batched_loop, CONFIG, 20),
        },
        LUNAR.env_id: {SINGLE: (single_loop, LUNAR, args.lunar_episodes), BATCHED: (batched_loop, LUNAR, 5)},
    }
    rates = {(env, name): ([], []) for env, group in variants.items() for name in group}
    print(f"actor-critic run-steps per second ({args.repeats} x {args.seconds:g} s, median)")
    print(f"load average at start {os.getloadavg()}")
    for _ in range(args.repeats):  # interleaved, so that a change of machine load hits every variant alike
        for env, group in variants.items():
            for name, (loop, config, arg) in group.items():
                steps, wall, cpu = loop(config, args.seconds, arg)
                rates[env, name][0].append(steps / wall)
                rates[env, name][1].append(steps / cpu)
    print(f"{'env':<16} {'variant':<32} {'per wall s':>12} {'per CPU s':>12}")
    medians = {}
    for (env, name), (walls, cpus) in rates.items():
        medians[env, name] = statistics.median(walls), statistics.median(cpus)
        print(f"{env:<16} {name:<32} {medians[env, name][0]:>12,.0f} {medians[env, name][1]:>12,.0f}")
    print(f"load average at end {os.getloadavg()}")
    lunar_single, lunar_batched = medians[LUNAR.env_id, SINGLE], medians[LUNAR.env_id, BATCHED]
    print(f"{LUNAR.env_id} ratio (N=5, per CPU s): batched/single={lunar_batched[1] / lunar_single[1]:.1f}")
    single, batched = medians[CONFIG.env_id, SINGLE], medians[CONFIG.env_id, BATCHED]
    print(f"wall-clock ratio (N=5): batched/single={batched[0] / single[0]:.1f}")
    print(f"ratio: batched/single={batched[1] / single[1]:.1f}")


if __name__ == "__main__":
    main()
