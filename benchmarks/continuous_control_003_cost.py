"""The CPU cost of continuous_control_003's paper-scale Pendulum sweep, measured on short runs and projected.

The paper scale trains DDPG, SB3 DDPG, SVG(0) and NAF at rl-zoo's 400-300 nets and batch 256 for 20,000 env
steps (10,000 uniform-random warm-up steps, then one update per step), and TRPO and Q-Prop for 200,000 steps
(Q-Prop's critic one update per env step after 10,000 transitions); see the notebook's parameters cell. Training
each for the whole budget would take hours, so each is measured on a short run:

- the off-policy methods run twice, for the warm-up only and for the warm-up plus ``--updates`` learning steps;
  the difference over ``--updates`` is the CPU time of one learning step;
- TRPO and Q-Prop run ``--batches`` policy batches of 2,048 steps; Q-Prop's extra time over TRPO, over its
  critic's steps, is the CPU time of one critic step.

CPU (process) time with one torch thread, so other jobs on the machine inflate it little. The projection
multiplies these by the paper protocol's steps and runs (``RUNS``); evaluation episodes are left out (20
evaluations of 20 Pendulum episodes per off-policy run, ≈ 80,000 actor forward passes).

    .venv/bin/python benchmarks/continuous_control_003_cost.py [--updates 300] [--batches 10]

The last line reads ``projected: <core-seconds> core-s for the Pendulum sweep``.
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import torch  # noqa: E402

from pglab.algos.ddpg import DDPGConfig, SB3DDPGConfig, SVG0Config  # noqa: E402
from pglab.algos.naf import NAFConfig  # noqa: E402
from pglab.algos.trpo import QPropConfig, TRPOConfig  # noqa: E402

#: The notebook's paper scale (SEEDS = 5 per method; MATCH_SEEDS = 10 for the two DDPGs).
RUNS = {"DDPG": 10, "SB3 DDPG": 10, "SVG(0)": 5, "NAF": 5, "TRPO": 5, "Q-Prop": 5}
OFF_STEPS, OFF_WARMUP, TRPO_STEPS, QPROP_WARMUP, TRPO_BATCH = 20_000, 10_000, 200_000, 10_000, 2_048
NO_EVAL = 10**9  # eval_every beyond the run: only the final evaluation, the same in both runs of a pair
OFF = dict(
    learning_starts=OFF_WARMUP, hidden_sizes=(400, 300), batch_size=256, eval_every=NO_EVAL, eval_episodes=20
)
OFF_POLICY = {"DDPG": DDPGConfig, "SB3 DDPG": SB3DDPGConfig, "SVG(0)": SVG0Config, "NAF": NAFConfig}


def cpu_seconds(config) -> float:
    """CPU time of ``config.run(0)``."""
    start = time.process_time()
    config.run(0)
    return time.process_time() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--updates", type=int, default=300, help="learning steps of each off-policy probe")
    parser.add_argument(
        "--batches", type=int, default=10, help="policy batches of the TRPO and Q-Prop probes"
    )
    args = parser.parse_args()
    min_batches = QPROP_WARMUP // TRPO_BATCH + 1  # Q-Prop's critic must train in the probe
    if args.updates < 1 or args.batches < min_batches:
        parser.error(
            f"--updates must be ≥ 1 and --batches ≥ {min_batches}, got {args.updates} and {args.batches}"
        )
    torch.set_num_threads(1)
    projected = {}
    for name, cls in OFF_POLICY.items():
        warmup_only = cls(total_timesteps=OFF_WARMUP, **OFF)
        warmup_s = cpu_seconds(warmup_only)
        per_update = (
            cpu_seconds(replace(warmup_only, total_timesteps=OFF_WARMUP + args.updates)) - warmup_s
        ) / args.updates
        projected[name] = warmup_s + per_update * (OFF_STEPS - OFF_WARMUP)
        print(
            f"{name}: {1e3 * per_update:.2f} ms CPU per learning step, warm-up {warmup_s:.1f} s", flush=True
        )
    steps = args.batches * TRPO_BATCH
    common = dict(total_timesteps=steps, n_steps=TRPO_BATCH, eval_every=NO_EVAL, eval_episodes=20)
    per_env_step = cpu_seconds(TRPOConfig(**common)) / steps
    qprop = QPropConfig(
        **common, eta="conservative", critic_updates_ratio=1.0, critic_learning_starts=QPROP_WARMUP
    )
    per_critic_step = (cpu_seconds(qprop) - per_env_step * steps) / (steps - QPROP_WARMUP)
    projected["TRPO"] = per_env_step * TRPO_STEPS
    projected["Q-Prop"] = projected["TRPO"] + per_critic_step * (TRPO_STEPS - QPROP_WARMUP)
    print(
        f"TRPO: {1e6 * per_env_step:.0f} µs CPU per env step; Q-Prop's critic: {1e6 * per_critic_step:.0f} µs per step"
    )
    for name, seconds in projected.items():
        print(f"{name}: {seconds:,.0f} core-s a run × {RUNS[name]} runs = {seconds * RUNS[name]:,.0f} core-s")
    print(f"projected: {sum(s * RUNS[n] for n, s in projected.items()):,.0f} core-s for the Pendulum sweep")


if __name__ == "__main__":
    main()
