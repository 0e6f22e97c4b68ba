"""Off-PAC / GAC(lambda) throughput on tile-coded Mountain Car: the dense reference against the fast path.

Both learn from the same behaviour blocks of ``MountainCarOffPolicyConfig`` (default: GAC(0.9), TD critic, 8 x 8
tilings + bias, behaviour episodes of up to 5,000 steps), in the same call, R = 1 and R = 15 runs in lockstep:

(a) dense: the blocks' features built as dense phi (N, n_features), then
    ``LinearOffPolicyActorCritic.step`` step by step (what the trainer did before the fast path);
(b) fast: ``SparseOffPolicyActorCritic.update_active`` on the blocks' active indices (what ``train`` runs).

Simulating and tile-coding a block (common to both) is timed once and added to each, so a rate is run-steps
(behaviour steps summed over runs) per CPU second of training, evaluation excluded (a few target episodes every
100 behaviour episodes). CPU seconds of this process, the variants interleaved; the median of the repeats.
On a loaded machine only the ratios mean something.

    .venv/bin/python benchmarks/offpolicy_control_throughput.py [--blocks 2] [--repeats 3]

The last line reads ``ratio: fast/dense=<b/a>`` for R = 15.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pglab.algos.offpolicy.control import MountainCarOffPolicyConfig  # noqa: E402
from pglab.algos.offpolicy.sparse import SparseOffPolicyActorCritic  # noqa: E402

CONFIG = MountainCarOffPolicyConfig()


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


def dense_learning(config, blocks: list[dict], features) -> float:
    """(a): CPU seconds of dense features and the dense update over the blocks."""
    learner = config.make_learner(len(blocks[0]["b_prob"]), features)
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


def fast_learning(config, blocks: list[dict], features) -> float:
    """(b): CPU seconds of the fast update over the blocks (with its block-level index preparation)."""
    learner = SparseOffPolicyActorCritic(config.make_learner(len(blocks[0]["b_prob"]), features))
    cpu = time.process_time()
    with np.errstate(over="ignore", invalid="ignore"):
        for block in blocks:
            inputs = learner.block_inputs(block)
            for t in range(len(block["actions"])):
                learner.update_active(*(x[t] for x in inputs[:-1]), inputs[-1])
    return time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--blocks", type=int, default=2, help="behaviour blocks (1,000 steps each) per repeat"
    )
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    ratios = {}
    for n_runs in (1, 15):
        rates = {"dense": [], "fast": []}
        for _ in range(args.repeats):
            blocks, common, features = behaviour_blocks(CONFIG, n_runs, args.blocks)
            run_steps = n_runs * sum(len(b["actions"]) for b in blocks)
            dense = dense_learning(CONFIG, blocks, features)
            fast = fast_learning(CONFIG, blocks, features)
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
    print(f"ratio: fast/dense={ratios[15]:.2f}")


if __name__ == "__main__":
    main()
