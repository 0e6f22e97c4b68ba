"""Sweeps: configs × seeds, cached in the results store, fanned out over worker processes.

Each task trains one run, or a group of runs for configs with a batched engine (``run_many`` on a
config, or a ``run_group`` static method on its class that trains many configs of that class together),
and writes every finished run to the store from the worker itself. An interrupted sweep therefore loses
at most the runs in flight, and a rerun trains only what is missing.

The executor seam is :class:`concurrent.futures.Executor`: the default is a local process pool (one
torch thread per worker); any object with the same ``submit`` contract (e.g. a Dask
``Client.get_executor()``) can be passed instead without touching callers.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any

import pandas as pd
from tqdm.auto import tqdm

from pglab.results import RunResult
from pglab.store import ResultStore

_PR_SET_PDEATHSIG = 1  # linux/prctl.h


@dataclass
class SweepResult:
    """All runs of a sweep, with tidy views that add ``variant`` and ``seed`` columns."""

    runs: dict[tuple[str, int], RunResult] = field(default_factory=dict)
    trained: int = 0
    """How many runs this call trained (the rest came from the store)."""

    def _concat(self, pick) -> pd.DataFrame:
        frames = []
        for (variant, seed), result in self.runs.items():
            frame = pick(result)
            if frame is None:
                continue
            frames.append(frame.assign(variant=variant, seed=seed))
        if not frames:
            return pd.DataFrame()
        out = pd.concat(frames, ignore_index=True)
        front = ["variant", "seed"]
        return out[front + [c for c in out.columns if c not in front]]

    @property
    def episodes(self) -> pd.DataFrame:
        """Every run's per-episode table, stacked."""
        return self._concat(lambda r: r.episodes)

    def table(self, name: str) -> pd.DataFrame:
        """Every run's extra table ``name`` (e.g. ``"eval"``), stacked."""
        return self._concat(lambda r: r.tables.get(name))

    @property
    def scalars(self) -> pd.DataFrame:
        """One row per run with its scalar summaries."""
        rows = [{"variant": v, "seed": s, **r.scalars} for (v, s), r in self.runs.items()]
        return pd.DataFrame(rows)


def _init_worker() -> None:
    import torch

    torch.set_num_threads(1)
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def _init_pool_worker(parent: int) -> None:
    """A pool worker: one torch thread, and on Linux it dies with the sweep's process.

    Without this, killing the sweep (``kill <pid>``, a closed notebook kernel) leaves its workers training
    orphaned runs on every core. Linux's parent-death signal (``prctl(PR_SET_PDEATHSIG)``) fires however the
    sweep's process ends, SIGKILL included.
    """
    _init_worker()
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != parent:  # the parent died before the signal was armed
            os._exit(1)


def _train_and_store(
    store_root: str, pairs: list[tuple[Any, int]], progress: bool = False
) -> list[RunResult]:
    """Train ``pairs`` (configs with seeds) as one task and store each run; runs in a worker.

    ``progress`` shows the batched engine's own bar (episodes), so a long batched task is not silent.
    """
    _init_worker()
    store = ResultStore(store_root)
    start = time.perf_counter()
    configs = [c for c, _ in pairs]
    seeds = [s for _, s in pairs]
    first = configs[0]
    if len(pairs) > 1 and hasattr(type(first), "run_group"):
        results = type(first).run_group(pairs, progress=progress)
    elif len(pairs) > 1:
        results = first.run_many(seeds, progress=progress)
    else:
        results = [first.run(seeds[0])]
    if len(results) != len(pairs):
        raise RuntimeError(f"{type(first).__name__} returned {len(results)} results for {len(pairs)} runs")
    per_run = (time.perf_counter() - start) / len(pairs)
    for (config, seed), result in zip(pairs, results, strict=True):
        store.put(config, seed, result, per_run)
    return results


class _InlineExecutor(Executor):
    """Runs tasks in the calling process (``workers=1``): no pickling, easy debugging."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as err:  # noqa: BLE001 - re-raised by future.result()
            future.set_exception(err)
        return future


def default_workers() -> int:
    """``PGLAB_WORKERS`` if set, else the number of CPU cores."""
    value = os.environ.get("PGLAB_WORKERS", str(os.cpu_count() or 1))
    try:
        workers = int(value)
    except ValueError:
        raise ValueError(f"PGLAB_WORKERS must be a positive integer, got {value!r}") from None
    if workers < 1:
        raise ValueError(f"PGLAB_WORKERS must be a positive integer, got {value!r}")
    return workers


def _plan(
    missing: list[tuple[str, Any, int]], workers: int, max_group: int
) -> list[list[tuple[str, Any, int]]]:
    """Group missing runs into tasks: batched configs are dealt round-robin so every worker gets a like share."""
    tasks: list[list[tuple[str, Any, int]]] = []
    groups: dict[Any, list[tuple[str, Any, int]]] = {}
    for item in missing:
        _, config, _ = item
        cls = type(config)
        if hasattr(cls, "run_group"):
            groups.setdefault(cls, []).append(item)
        elif hasattr(config, "run_many"):
            groups.setdefault(config, []).append(item)
        else:
            tasks.append([item])
    for items in groups.values():
        # Round-robin chunks: missing runs come variant by variant, and variants differ in episode length (a
        # learning variant's episodes are longer), so contiguous chunks would leave one worker idle at the end.
        n_chunks = min(len(items), max(workers, -(-len(items) // max_group)))
        tasks.extend(items[i::n_chunks] for i in range(n_chunks))
    return tasks


def run_sweep(
    configs: Mapping[str, Any],
    seeds: Sequence[int],
    *,
    store: ResultStore | None = None,
    workers: int | None = None,
    executor: Executor | None = None,
    max_group: int = 150,
    progress: bool = True,
    desc: str = "runs",
) -> SweepResult:
    """Train every ``(variant, seed)`` not already stored, then return all runs.

    ``configs`` maps a variant label (used in figures) to its config; every variant runs every seed.
    ``workers=1`` trains in this process; more use a process pool (or ``executor`` if given).
    """
    if not configs:
        raise ValueError("run_sweep needs at least one config, got an empty mapping")
    seeds = list(seeds)
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be a non-empty list of distinct ints, got {seeds!r}")
    store = store or ResultStore()
    result = SweepResult()
    missing: list[tuple[str, Any, int]] = []
    for label, config in configs.items():
        for seed in seeds:
            stored = store.get(config, seed)
            if stored is None:
                missing.append((label, config, seed))
            else:
                result.runs[(label, seed)] = stored
    workers = workers or default_workers()
    tasks = _plan(missing, workers, max_group)
    own_pool = None
    if executor is None:
        if workers == 1 or len(tasks) <= 1:
            executor = _InlineExecutor()
        else:
            ctx = multiprocessing.get_context("spawn")
            own_pool = ProcessPoolExecutor(
                min(workers, len(tasks)),
                mp_context=ctx,
                initializer=_init_pool_worker,
                initargs=(os.getpid(),),
            )
            executor = own_pool
    bar = tqdm(total=len(seeds) * len(configs), initial=len(result.runs), desc=desc, disable=not progress)
    try:
        futures = {
            executor.submit(_train_and_store, str(store.root), [(c, s) for _, c, s in task], progress): task
            for task in tasks
        }
        for future in as_completed(futures):
            task = futures[future]
            for (label, _, seed), run in zip(task, future.result(), strict=True):
                result.runs[(label, seed)] = run
            result.trained += len(task)
            bar.update(len(task))
    finally:
        bar.close()
        if own_pool is not None:
            own_pool.shutdown(wait=True, cancel_futures=True)
    order = {(label, seed): i for i, (label, seed) in enumerate((lb, s) for lb in configs for s in seeds)}
    result.runs = dict(sorted(result.runs.items(), key=lambda kv: order[kv[0]]))
    return result
