"""GAC(lambda) throughput on the short corridor: gac_offpolicy_000's lambda sweep (F1) trained as one lockstep
batch against a batch per lambda.

Both train the notebook's five GAC(lambda) variants (lambda in 0, 0.5, 0.8, 0.9, 0.95, TD critic, alpha 1e-3,
beta 3e-5) with ``--seeds`` seeds each for ``--steps`` behaviour steps, in the same call:

(a) per lambda: ``GACConfig.run_many(seeds)`` for each variant (a batch of ``--seeds`` runs; what the sweep did
    before per-run lambdas);
(b) grid: ``GACConfig.run_group(pairs)`` of all variants at once (one batch of 5 x ``--seeds`` runs; what
    ``run_sweep`` now does with a worker's share of the sweep).

A rate is run-steps (behaviour steps summed over runs) per CPU second of this process; the variants are
interleaved and the median of ``--repeats`` is kept. On a loaded machine only the ratio means something.

    .venv/bin/python benchmarks/corridor_throughput.py [--seeds 15] [--steps 100000] [--repeats 3]

The last line reads ``ratio: grid/per_lambda=<b/a>``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

from pglab.algos.offpolicy import GACConfig  # noqa: E402

LAMBDAS = (0.0, 0.5, 0.8, 0.9, 0.95)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seeds", type=int, default=15, help="seeds per lambda (default 15: 30 runs / 2 workers)"
    )
    parser.add_argument("--steps", type=int, default=100_000, help="behaviour steps per run")
    parser.add_argument("--repeats", type=int, default=3, help="repeats of each variant; the median is kept")
    args = parser.parse_args()
    configs = [
        GACConfig(lam=lam, critic="td", alpha=1e-3, beta=3e-5, total_timesteps=args.steps, trace_every=50_000)
        for lam in LAMBDAS
    ]
    seeds = list(range(args.seeds))
    run_steps = len(configs) * len(seeds) * args.steps
    variants = {
        "per_lambda": lambda: [config.run_many(seeds) for config in configs],
        "grid": lambda: GACConfig.run_group([(config, seed) for config in configs for seed in seeds]),
    }
    rates: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(args.repeats):
        for name, train in variants.items():
            start = time.process_time()
            train()
            rates[name].append(run_steps / (time.process_time() - start))
    medians = {name: statistics.median(values) for name, values in rates.items()}
    for name, rate in medians.items():
        print(f"{name}: {rate:,.0f} run-steps per CPU second ({1e6 / rate:.2f} us per run-step)")
    print(f"ratio: grid/per_lambda={medians['grid'] / medians['per_lambda']:.2f}")


if __name__ == "__main__":
    main()
