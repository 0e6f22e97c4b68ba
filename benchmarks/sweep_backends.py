"""One sweep on the local process pool and on a Dask LocalCluster (``PGLAB_SCHEDULER=local:N``): same runs?

Trains ``--runs`` seeds of two small real configs, each backend into its own empty store (a temporary folder,
so nothing is reused):

- ``ReinforceConfig(episodes=E)``: a batched engine, so the runs travel as one group (task) per worker;
- ``ActorCriticConfig(episodes=E // 5)``: a per-step learner, one task per run.

Wall times include starting the workers (the pool's processes, the cluster's scheduler and workers) and
storing the results, as a user sees them. Every non-timing field (episode tables, extra tables, scalars
without ``wall`` in their name) is compared run by run.

    .venv/bin/python benchmarks/sweep_backends.py [--runs 20] [--episodes 50] [--workers 2]

The last line reads ``identical: <True|False> pool_s=<x> dask_s=<y>`` (all configs together).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

from pglab.algos.actor_critic import ActorCriticConfig  # noqa: E402
from pglab.algos.reinforce import ReinforceConfig  # noqa: E402
from pglab.store import ResultStore  # noqa: E402
from pglab.sweep import SweepResult, run_sweep  # noqa: E402


def _untimed(frame):
    return frame[[c for c in frame.columns if "wall" not in c]]


def same_runs(a: SweepResult, b: SweepResult) -> bool:
    """Whether two sweeps hold the same runs, equal in every non-timing field."""
    if list(a.runs) != list(b.runs):
        return False
    for key, run in a.runs.items():
        other = b.runs[key]
        if (
            not _untimed(run.episodes).equals(_untimed(other.episodes))
            or run.tables.keys() != other.tables.keys()
        ):
            return False
        if any(not _untimed(t).equals(_untimed(other.tables[name])) for name, t in run.tables.items()):
            return False
        if {k: v for k, v in run.scalars.items() if "wall" not in k} != {
            k: v for k, v in other.scalars.items() if "wall" not in k
        }:
            return False
    return True


def timed_sweep(configs, seeds, scheduler: str | None, workers: int) -> tuple[SweepResult, float]:
    with tempfile.TemporaryDirectory() as root:
        start = time.perf_counter()
        sweep = run_sweep(configs, seeds, store=ResultStore(root), workers=workers, scheduler=scheduler)
        return sweep, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=20, help="seeds per config (default 20)")
    parser.add_argument("--episodes", type=int, default=50, help="REINFORCE episodes per run (default 50)")
    parser.add_argument("--workers", type=int, default=2, help="pool processes = Dask workers (default 2)")
    args = parser.parse_args()
    seeds = list(range(args.runs))
    suites = {
        f"ReinforceConfig(episodes={args.episodes})": {"reinforce": ReinforceConfig(episodes=args.episodes)},
        f"ActorCriticConfig(episodes={args.episodes // 5})": {
            "actor-critic": ActorCriticConfig(episodes=args.episodes // 5)
        },
    }
    identical, pool_total, dask_total = True, 0.0, 0.0
    for name, configs in suites.items():
        pooled, pool_s = timed_sweep(configs, seeds, None, args.workers)
        clustered, dask_s = timed_sweep(configs, seeds, f"local:{args.workers}", args.workers)
        same = same_runs(pooled, clustered) and pooled.trained == clustered.trained == args.runs
        print(
            f"{name} x {args.runs} runs: pool {pool_s:.1f} s, Dask local:{args.workers} {dask_s:.1f} s, same: {same}"
        )
        identical, pool_total, dask_total = identical and same, pool_total + pool_s, dask_total + dask_s
    print(f"identical: {identical} pool_s={pool_total:.1f} dask_s={dask_total:.1f}")


if __name__ == "__main__":
    main()
