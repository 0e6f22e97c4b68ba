"""Off-PAC / GAC(lambda) throughput on tile-coded Mountain Car (or Pendulum, ``--task pendulum``): the dense
reference against the fast path.

Both learn from the same behaviour blocks of the task's default config (Mountain Car: GAC(0.9), TD critic, 8 x 8
tilings + bias, behaviour episodes of up to 5,000 steps; Pendulum: GAC(0.5), 200-step episodes), in the same
call, R = 1 and R = 15 runs in lockstep (``--runs``), from the same state: the fast learner's after ``--warmup``
blocks (20,000 steps): a policy that has learned, as in most of a paper-scale run.

(a) dense: the blocks' features built as dense phi (N, n_features), then
    ``LinearOffPolicyActorCritic.step`` step by step (what the trainer did before the fast path);
(b) fast: ``SparseOffPolicyActorCritic.learn`` on the blocks' active indices, a block per compiled call (``train``
    splits a block where an episode ends).

Simulating and tile-coding a block (common to both) is timed once and added to each, so a rate is run-steps
(behaviour steps summed over runs) per CPU second of training, evaluation excluded (a few target episodes every
100 behaviour episodes). CPU seconds of this process, the variants interleaved; the median of the repeats.
On a loaded machine only the ratios mean something.

Then (Mountain Car only; ``--grid-episodes 0`` skips it) the GAC(0.9) step-size grid of gac_offpolicy_000 (5
alphas x 5 betas, F5b) with 2 seeds, trained end to end (behaviour, learning, two evaluations of one 200-step
episode per run) from theta = 0 for ``--grid-episodes`` behaviour episodes: (c) as one lockstep batch of 50 runs
(``run_batched``, what ``run_sweep`` does with a group), against (d) config by config (``run_many`` of the 2
seeds, what the trainer did before per-run step sizes). Its rate counts each run's own behaviour steps.

    .venv/bin/python benchmarks/offpolicy_control_throughput.py [--blocks 2] [--repeats 3] [--warmup 20] [--task pendulum] [--runs 1 15] [--grid-episodes 2]

The last line reads ``ratio: fast/dense=<b/a>`` for R = 15.
"""

from __future__ import annotations

import argparse
import copy
import os
import statistics
import time
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pglab.algos.offpolicy.control import (  # noqa: E402
    MountainCarOffPolicyConfig,
    PendulumOffPolicyConfig,
    run_batched,
)
from pglab.algos.offpolicy.sparse import STATE, SparseOffPolicyActorCritic  # noqa: E402

#: The default configurations (GAC(0.9) on Mountain Car, GAC(0.5) on Pendulum), by ``--task``.
CONFIGS = {"mountain_car": MountainCarOffPolicyConfig(), "pendulum": PendulumOffPolicyConfig()}


def behaviour_blocks(config, n_runs: int, n_blocks: int) -> tuple[list[dict], float, object]:
    """``n_blocks`` consecutive behaviour blocks of runs 0 .. n_runs - 1 and the CPU seconds they took."""
    features = config.features()
    env = config.make_env(n_runs, config.behaviour_cap)
    streams = [np.random.SeedSequence(seed).spawn(2) for seed in range(n_runs)]
    start_rngs = [np.random.default_rng(s[0]) for s in streams]
    action_rngs = [np.random.default_rng(s[1]) for s in streams]
    obs, first = env.reset(start_rngs), np.ones(n_runs, dtype=bool)
    blocks, cpu = [], time.process_time()
    for _ in range(n_blocks):
        block, obs, first = config._behaviour_block(env, obs, first, start_rngs, action_rngs, features)
        blocks.append(block)
    return blocks, time.process_time() - cpu, features


def learned_state(config, blocks: list[dict], features) -> SparseOffPolicyActorCritic:
    """The fast learner after learning from ``blocks`` (the warm-up): rates are then measured on a policy that
    has learned something, as in most of a paper-scale run."""
    learner = SparseOffPolicyActorCritic(config.make_learner(len(blocks[0]["b_prob"]), features))
    for block in blocks:
        learner.learn(learner.block_inputs(block), 0, len(block["actions"]))
    return learner


def dense_learning(config, blocks: list[dict], features, start: SparseOffPolicyActorCritic) -> float:
    """(a): CPU seconds of dense features and the dense update over the blocks, from the state ``start``."""
    learner = config.make_learner(len(blocks[0]["b_prob"]), features)
    for name in STATE:
        getattr(learner, name)[:] = getattr(start, name)
    cpu = time.process_time()
    with np.errstate(over="ignore", invalid="ignore"):
        for block in blocks:
            shape = (*block["obs"].shape[:2], features.n_features)
            phi = features(block["obs"].reshape(-1, block["obs"].shape[-1])).reshape(shape)
            phi_next = features(block["next_obs"].reshape(-1, block["obs"].shape[-1])).reshape(shape)
            phi_next *= block["live"][..., None]
            for t in range(len(phi)):
                learner.step(
                    phi[t],
                    block["actions"][t],
                    block["reward"][t],
                    phi_next[t],
                    block["first"][t],
                    block["b_prob"],
                )
    return time.process_time() - cpu


def fast_learning(blocks: list[dict], start: SparseOffPolicyActorCritic) -> float:
    """(b): CPU seconds of the fast update over the blocks (with its block-level index preparation) from the
    state ``start`` (a copy of it learns)."""
    learner = copy.deepcopy(start)
    cpu = time.process_time()
    for block in blocks:
        learner.learn(learner.block_inputs(block), 0, len(block["actions"]))
    return time.process_time() - cpu


def grid_learning(episodes: int, batched: bool) -> tuple[float, int]:
    """(c) or (d): CPU seconds of training the 25-cell x 2-seed grid, and the run-steps it trained."""
    grid = [
        MountainCarOffPolicyConfig(
            alpha=10 ** (a / 2),
            beta=10 ** (b / 2),
            episodes=episodes,
            eval_every=episodes,
            eval_max_steps=200,
            eval_episodes=1,
        )
        for a in range(-6, -1)  # 0.001 ... 0.1 (MC_ALPHAS)
        for b in range(-8, -3)  # 0.0001 ... 0.01 (MC_BETAS)
    ]
    seeds = [10_000, 10_001]
    cpu = time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a grid's largest steps may diverge
        if batched:
            results = run_batched([(config, seed) for config in grid for seed in seeds])
        else:
            results = [result for config in grid for result in config.run_many(seeds)]
    cpu = time.process_time() - cpu
    return cpu, sum(int(r.episodes["length"].sum()) for r in results)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--blocks", type=int, default=2, help="behaviour blocks (1,000 steps each) per repeat"
    )
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--warmup", type=int, default=20, help="blocks learned (fast) before measuring")
    parser.add_argument("--task", choices=sorted(CONFIGS), default="mountain_car")
    parser.add_argument(
        "--runs", type=int, nargs="+", default=[1, 15], help="runs in lockstep (R) to measure"
    )
    parser.add_argument(
        "--grid-episodes", type=int, default=2, help="behaviour episodes per grid run (0: no grid)"
    )
    args = parser.parse_args()
    config = CONFIGS[args.task]
    ratios = {}
    for n_runs in args.runs:
        rates = {"dense": [], "fast": []}
        blocks, common, features = behaviour_blocks(config, n_runs, args.warmup + args.repeats * args.blocks)
        common *= args.blocks / len(blocks)  # CPU seconds of simulating and coding one repeat's blocks
        start = learned_state(config, blocks[: args.warmup], features)
        for repeat in range(args.repeats):
            measured = blocks[args.warmup + repeat * args.blocks :][: args.blocks]
            run_steps = n_runs * sum(len(b["actions"]) for b in measured)
            dense = dense_learning(config, measured, features, start)
            fast = fast_learning(measured, start)
            rates["dense"].append(run_steps / (common + dense))
            rates["fast"].append(run_steps / (common + fast))
            print(
                f"R={n_runs:2d}: behaviour {common:.2f} s, dense learning {dense:.2f} s, fast learning {fast:.2f} s"
                f" (learner-only ratio {dense / fast:.2f}) for {run_steps} run-steps",
                flush=True,
            )
        dense_rate, fast_rate = (statistics.median(rates[k]) for k in ("dense", "fast"))
        ratios[n_runs] = statistics.median(f / d for f, d in zip(rates["fast"], rates["dense"], strict=True))
        print(
            f"R={n_runs:2d}: dense {dense_rate:,.0f} run-steps/CPU s ({1e6 / dense_rate:.1f} us per run-step),"
            f" fast {fast_rate:,.0f} ({1e6 / fast_rate:.1f} us); median ratio {ratios[n_runs]:.2f}",
            flush=True,
        )
    if args.task == "mountain_car" and args.grid_episodes > 0:
        grid_ratios, rates = [], {"batch": [], "per_config": []}
        for _ in range(args.repeats):
            (batch, steps), (per_config, steps_per_config) = (
                grid_learning(args.grid_episodes, batched) for batched in (True, False)
            )
            assert steps == steps_per_config  # the same runs
            rates["batch"].append(steps / batch)
            rates["per_config"].append(steps / per_config)
            grid_ratios.append(per_config / batch)
            print(
                f"grid 25 x 2: one batch {batch:.2f} s, per-config run_many {per_config:.2f} s for {steps} run-steps",
                flush=True,
            )
        batch_rate, per_config_rate = (statistics.median(rates[k]) for k in ("batch", "per_config"))
        print(
            f"grid 25 x 2, {args.grid_episodes} episodes: one batch {batch_rate:,.0f} run-steps/CPU s"
            f" ({1e6 / batch_rate:.1f} us per run-step), per-config run_many {per_config_rate:,.0f}"
            f" ({1e6 / per_config_rate:.1f} us); median ratio batch/per-config={statistics.median(grid_ratios):.2f}",
            flush=True,
        )
    if 15 in ratios:
        print(f"ratio: fast/dense={ratios[15]:.2f}")


if __name__ == "__main__":
    main()
