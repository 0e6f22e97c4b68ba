"""Sweeps: configs × seeds, cached in the results store, fanned out over processes or a Dask cluster.

Each task trains one run, or a group of runs for configs with a batched engine (``run_many`` on a
config, or a ``run_group`` static method on its class that trains many configs of that class together),
and *returns* its runs. The calling process (the client) stores each finished task's runs as soon as the
task completes, so workers need no access to the results folder (a cluster needs no shared filesystem), an
interrupted sweep keeps every finished task, and a rerun trains only what is missing.

Where tasks run (every backend is a :class:`concurrent.futures.Executor`, so there is one code path):

- ``workers=1``: in this process (no pickling, easy debugging);
- by default: a local process pool, one torch thread per worker;
- ``scheduler="local:N"`` (or ``PGLAB_SCHEDULER=local:N``): a Dask ``LocalCluster`` of N single-threaded
  worker processes;
- ``scheduler="tcp://host:port"``: an existing Dask scheduler, e.g. that of a dask-jobqueue
  ``SLURMCluster`` (see the README), through ``Client.get_executor()``.

Ctrl-C stops a sweep within about a second: workers are stopped, finished runs are kept, and
``KeyboardInterrupt`` is re-raised after saying so (Ctrl-C is ignored in the seconds a ``local:N`` cluster
takes to start). Each sweep writes a log under ``<results>/logs/``.
"""

from __future__ import annotations

import ctypes
import dataclasses
import itertools
import logging
import multiprocessing
import os
import re
import signal
import sys
import threading
import time
import traceback
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd
from tqdm.auto import tqdm

from pglab.results import RunResult
from pglab.store import ResultStore, StoreError, run_key
from pglab.validation import check_int

_PR_SET_PDEATHSIG = 1  # linux/prctl.h

#: A task: the (variant label, config, seed) of each run it trains.
Task = list[tuple[str, Any, int]]


@dataclass
class SweepResult:
    """All runs of a sweep, with tidy views that add ``variant`` and ``seed`` columns."""

    runs: dict[tuple[str, int], RunResult] = field(default_factory=dict)
    trained: int = 0
    """How many runs this call trained (the rest came from the store)."""
    configs: dict[str, Any] = field(default_factory=dict)
    """The config of each variant."""
    trainers: dict[tuple[str, int], str] = field(default_factory=dict)
    """How each run trained in this call was trained (``single``, ``run_many``, ``run_group``)."""
    store: ResultStore | None = None
    """The store the runs came from (read for the trainer of reused runs)."""
    log_path: Path | None = None
    """This sweep's log file."""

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

    def records(self) -> list[dict[str, Any]]:
        """Which runs lie behind this sweep: one dict per run, for a figure's record of its inputs.

        Keys: ``variant``, ``seed``, ``config`` (class name), ``overrides`` (fields that differ from the
        class defaults), ``key`` (the run's store key), ``trainer`` and ``reused`` (read from the store).
        """
        records = []
        for variant, seed in self.runs:
            config = self.configs[variant]
            reused = (variant, seed) not in self.trainers
            if reused and self.store is not None:
                trainer = self.store.meta(config, seed).get("trainer")
            else:
                trainer = self.trainers.get((variant, seed))
            records.append(
                {
                    "variant": variant,
                    "seed": seed,
                    "config": type(config).__name__,
                    "overrides": _overrides(config),
                    "key": run_key(config, seed),
                    "trainer": trainer,
                    "reused": reused,
                }
            )
        return records


def _overrides(config: Any) -> dict[str, Any]:
    """The fields of a config dataclass that differ from their defaults (fields without one included)."""
    changed = {}
    for spec in dataclasses.fields(config):
        value = getattr(config, spec.name)
        if spec.default is not dataclasses.MISSING:
            default = spec.default
        elif spec.default_factory is not dataclasses.MISSING:
            default = spec.default_factory()
        else:
            changed[spec.name] = value
            continue
        if value != default:
            changed[spec.name] = value
    return changed


def _init_worker() -> None:
    import torch

    torch.set_num_threads(1)


#: Thread-count variables of the numerical libraries (numpy's OpenBLAS, OpenMP, MKL). They are read once, when a
#: library loads, so a worker must start with them: set in its initializer, numpy has already started its BLAS
#: threads. One BLAS thread per worker, because parallelism comes from the workers; a second one per worker was
#: measured taking 40% of each worker's CPU on 2 cores (2026-12-20, gdb: ``blas_thread_server``).
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def _single_threaded_children() -> Iterator[None]:
    """Processes started inside inherit ``THREAD_VARIABLES`` = 1, unless the user has set any of them (then the
    user's threading is kept as it is)."""
    unset = [] if any(name in os.environ for name in THREAD_VARIABLES) else list(THREAD_VARIABLES)
    os.environ.update(dict.fromkeys(unset, "1"))
    try:
        yield
    finally:
        for name in unset:
            os.environ.pop(name, None)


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


@dataclass(frozen=True)
class TaskOutput:
    """What a task sends back to the client: its runs, the wall time per run, and how they were trained."""

    results: list[RunResult]
    wall_s: float
    trainer: str


def _train(pairs: list[tuple[Any, int]], progress: bool = False) -> TaskOutput:
    """Train ``pairs`` (configs with seeds) as one task; runs in a worker and returns the runs.

    ``progress`` shows the batched engine's own bar (episodes), so a long batched task is not silent.
    """
    _init_worker()
    start = time.perf_counter()
    configs = [c for c, _ in pairs]
    seeds = [s for _, s in pairs]
    first = configs[0]
    if len(pairs) > 1 and hasattr(type(first), "run_group"):
        trainer, results = "run_group", type(first).run_group(pairs, progress=progress)
    elif len(pairs) > 1:
        trainer, results = "run_many", first.run_many(seeds, progress=progress)
    else:
        trainer, results = "single", [first.run(seeds[0])]
    if len(results) != len(pairs):
        raise RuntimeError(f"{type(first).__name__} returned {len(results)} results for {len(pairs)} runs")
    return TaskOutput(results, (time.perf_counter() - start) / len(pairs), trainer)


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


_LOCAL = re.compile(r"local:(\d+)")
_ADDRESS = re.compile(r"(tcp|tls)://[^\s/:]+:\d+")


def resolve_scheduler(scheduler: str | None = None) -> str | None:
    """The Dask scheduler a sweep uses: ``scheduler`` if given, else ``PGLAB_SCHEDULER``; None = process pool.

    Allowed: ``local:N`` (a Dask LocalCluster of N >= 1 worker processes) or an address ``tcp://host:port``
    (``tls://`` too) of a running scheduler.
    """
    name, value = ("scheduler", scheduler) if scheduler is not None else ("PGLAB_SCHEDULER", None)
    if scheduler is None:
        value = os.environ.get("PGLAB_SCHEDULER")
        if value is None:
            return None
    local = _LOCAL.fullmatch(value)
    if (local and int(local.group(1)) >= 1) or _ADDRESS.fullmatch(value):
        return value
    raise ValueError(
        f"{name} must be 'local:N' (a Dask LocalCluster of N >= 1 workers) or a Dask scheduler address "
        f"'tcp://host:port' (unset for the local process pool), got {value!r}"
    )


def _plan(missing: Task, workers: int, max_group: int) -> list[Task]:
    """Group missing runs into tasks: batched configs are dealt round-robin so every worker gets a like share."""
    tasks: list[Task] = []
    groups: dict[Any, Task] = {}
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


@contextmanager
def _sigint_blocked() -> Iterator[None]:
    """Spawn worker processes with Ctrl-C blocked; they inherit this thread's signal mask and keep it.

    Ctrl-C in a terminal reaches every process of its group. Only the sweep's process should act on it (it
    stops the workers); a worker must not also print a ``KeyboardInterrupt`` traceback. The sweep's process
    still gets a Ctrl-C sent meanwhile, when the mask is restored (or at once, through another thread).
    """
    if not hasattr(signal, "pthread_sigmask"):  # not POSIX
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class _ProcessPool(ProcessPoolExecutor):
    """The default backend: spawned single-threaded workers (one torch and one BLAS thread) that die with the
    sweep and stop at once on error."""

    def __init__(self, workers: int) -> None:
        super().__init__(
            workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init_pool_worker,
            initargs=(os.getpid(),),
        )

    def submit(self, fn, /, *args, **kwargs):
        with _sigint_blocked(), _single_threaded_children():  # submit spawns the workers
            return super().submit(fn, *args, **kwargs)

    def stop_now(self) -> None:
        """Cancel queued tasks and end running ones now (``shutdown`` would wait for them to finish)."""
        # _processes is private (Python 3.14 adds terminate_workers() for this); shutdown() clears it
        processes = list((self._processes or {}).values())
        self.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        for process in processes:
            process.join(timeout=2)
            if process.is_alive():
                process.kill()


@contextmanager
def _pool_executor(workers: int) -> Iterator[Executor]:
    pool = _ProcessPool(workers)
    try:
        yield pool
    except BaseException:
        pool.stop_now()
        raise
    pool.shutdown(wait=True)


def dask_setup(worker: Any) -> None:
    """Dask's preload hook (``--preload pglab.sweep``): one torch thread, and Ctrl-C left to the client.

    The workers of a ``local:N`` cluster share the terminal's process group, so Ctrl-C reaches them too;
    the client stops the cluster itself, and a worker must not print a ``KeyboardInterrupt`` traceback.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _init_worker()


@contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Ignore Ctrl-C while a local Dask cluster starts: its worker processes inherit the ignored signal.

    Dask spawns them from its own threads, so :func:`_sigint_blocked` cannot reach them, and a worker
    interrupted while it boots fails the cluster's start with tracebacks. A Ctrl-C in these seconds is lost.
    """
    if threading.current_thread() is not threading.main_thread():  # only the main thread sets handlers
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextmanager
def _dask_executor(scheduler: str) -> Iterator[tuple[Executor, int]]:
    """A Dask client's executor and the cluster's thread count; a ``local:N`` cluster lives for this sweep."""
    from distributed import Client, LocalCluster

    local = _LOCAL.fullmatch(scheduler)
    with ExitStack() as stack:
        if local:
            with _sigint_ignored(), _single_threaded_children():
                cluster = LocalCluster(
                    n_workers=int(local.group(1)),
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    preload=["pglab.sweep"],  # dask_setup, in each worker, a restarted one too
                    silence_logs=logging.ERROR,  # not the workers' warnings about tasks cancelled by Ctrl-C
                )
            stack.callback(cluster.close)
        client = stack.enter_context(Client(cluster if local else scheduler))
        if not client.nthreads():  # e.g. SLURM jobs still queued: tasks could not start anyway
            client.wait_for_workers(1)
        executor = client.get_executor(pure=False)
        try:
            yield executor, sum(client.nthreads().values())
        except BaseException:
            executor.shutdown(wait=False)  # cancels what is still queued or running
            if local:  # a closing worker waits for its running task; this cluster's workers are ours to stop
                for pid in client.run(os.getpid, on_error="ignore").values():
                    os.kill(pid, signal.SIGKILL)
            raise


class _SweepLog:
    """``<results>/logs/sweep-<UTC time>-<pid>[-n].log``: start, each finished task, errors, end."""

    def __init__(self, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        stem = f"sweep-{datetime.now(UTC).strftime('%Y%m%dT%H%M%S')}Z-{os.getpid()}"
        for attempt in itertools.count():  # two sweeps in one second get two files
            self.path = folder / (f"{stem}.log" if attempt == 0 else f"{stem}-{attempt}.log")
            try:
                self._file = self.path.open("x", encoding="utf-8")
                break
            except FileExistsError:
                continue

    def write(self, message: str) -> None:
        now = datetime.now(UTC).isoformat(timespec="seconds")
        self._file.write(f"{now} {message}\n")
        self._file.flush()

    def close(self) -> None:
        self._file.close()


def _describe(task: Task) -> str:
    """``label seeds 0,1,2; label2 seed 3``: the runs of a task, for the log."""
    seeds: dict[str, list[str]] = {}
    for label, _, seed in task:
        seeds.setdefault(label, []).append(str(seed))
    return "; ".join(f"{label} seed{'s' * (len(s) > 1)} {','.join(s)}" for label, s in seeds.items())


def _outcomes(executor: Executor | None, tasks: list[Task], progress: bool) -> Iterator[tuple[Task, Any]]:
    """Each task with its :class:`TaskOutput`, or the exception it raised, in order of completion."""
    if executor is None:
        for task in tasks:
            try:
                outcome = _train([(c, s) for _, c, s in task], progress)
            except Exception as err:  # noqa: BLE001 - reported by the caller, which raises it at the end
                outcome = err
            yield task, outcome
        return
    futures = {executor.submit(_train, [(c, s) for _, c, s in task], progress): task for task in tasks}
    for future in as_completed(futures):
        error = future.exception()
        yield futures[future], error if error is not None else future.result()


def run_sweep(
    configs: Mapping[str, Any],
    seeds: Sequence[int],
    *,
    store: ResultStore | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    executor: Executor | None = None,
    max_group: int = 150,
    progress: bool = True,
    desc: str = "runs",
) -> SweepResult:
    """Train every ``(variant, seed)`` not already stored, then return all runs.

    ``configs`` maps a variant label (used in figures) to its config; every variant runs every seed.
    ``workers=1`` trains in this process; more use a process pool of that size (default
    :func:`default_workers`), or ``executor`` if given. ``scheduler`` (default ``PGLAB_SCHEDULER``) runs
    the tasks on Dask instead: ``"local:N"`` or ``"tcp://host:port"`` (see :func:`resolve_scheduler`);
    the cluster's thread count then sets how batched runs are split into tasks.

    A task that fails does not stop the others: their runs are stored, then the first error is raised.
    """
    if not configs:
        raise ValueError("run_sweep needs at least one config, got an empty mapping")
    seeds = list(seeds)
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be a non-empty list of distinct ints, got {seeds!r}")
    workers = default_workers() if workers is None else check_int("run_sweep", "workers", workers, low=1)
    scheduler = resolve_scheduler(scheduler)
    store = store or ResultStore()
    store.check_writable()
    result = SweepResult(configs=dict(configs), store=store)
    missing: Task = []
    for label, config in configs.items():
        for seed in seeds:
            stored = store.get(config, seed)
            if stored is None:
                missing.append((label, config, seed))
            else:
                result.runs[(label, seed)] = stored
    reused = len(result.runs)
    log = _SweepLog(store.root / "logs")
    result.log_path = log.path
    bar = tqdm(total=len(seeds) * len(configs), initial=reused, desc=desc, disable=not progress)
    errors: list[Exception] = []
    start = time.perf_counter()
    try:
        with _backend(missing, workers, max_group, scheduler, executor) as (executor_, tasks, where):
            log.write(
                f"start: {len(configs)} variants x {len(seeds)} seeds; {reused} stored, "
                f"{len(missing)} to train in {len(tasks)} tasks on {where}"
            )
            for done, (task, outcome) in enumerate(_outcomes(executor_, tasks, progress), start=1):
                if isinstance(outcome, Exception):
                    errors.append(outcome)
                    trace = "".join(traceback.format_exception(outcome)).rstrip().replace("\n", "\n    ")
                    log.write(f"error [{done}/{len(tasks)}] {_describe(task)}:\n    {trace}")
                    continue
                for (label, config, seed), run in zip(task, outcome.results, strict=True):
                    try:
                        store.put(config, seed, run, outcome.wall_s, trainer=outcome.trainer)
                    except StoreError as err:  # the run was rescued elsewhere; the message says where
                        errors.append(err)
                        log.write(f"error storing {label} seed {seed}: {err}")
                    result.runs[(label, seed)] = run
                    result.trainers[(label, seed)] = outcome.trainer
                result.trained += len(task)
                bar.update(len(task))
                log.write(
                    f"done [{done}/{len(tasks)}] {_describe(task)} ({outcome.trainer}) "
                    f"in {outcome.wall_s * len(task):.1f} s"
                )
    except KeyboardInterrupt:
        bar.close()
        left = len(missing) - result.trained
        message = (
            f"sweep interrupted: kept {len(result.runs)} finished runs ({result.trained} trained now, "
            f"{reused} reused); a rerun trains the remaining {left}"
        )
        log.write(message)
        print(f"{message} (log: {log.path})", file=sys.stderr)
        raise
    except Exception as err:
        log.write(f"aborted: {type(err).__name__}: {err}")
        raise
    else:
        if errors:
            log.write(f"end: {len(errors)} tasks failed; {result.trained} runs trained and kept")
        else:
            log.write(
                f"end: {result.trained} trained, {reused} reused in {time.perf_counter() - start:.1f} s"
            )
    finally:
        bar.close()
        log.close()
    if errors:
        errors[0].add_note(f"{len(errors)} sweep tasks failed; every other run is stored (log: {log.path})")
        raise errors[0]
    order = {(label, seed): i for i, (label, seed) in enumerate((lb, s) for lb in configs for s in seeds)}
    result.runs = dict(sorted(result.runs.items(), key=lambda kv: order[kv[0]]))
    return result


@contextmanager
def _backend(
    missing: Task, workers: int, max_group: int, scheduler: str | None, executor: Executor | None
) -> Iterator[tuple[Executor | None, list[Task], str]]:
    """Where the missing runs train (None = this process), their tasks, and a name for the log."""
    if not missing:
        yield None, [], "nothing"
    elif scheduler is not None:
        with _dask_executor(scheduler) as (dask_executor, slots):
            yield dask_executor, _plan(missing, max(slots, 1), max_group), f"Dask {scheduler}"
    else:
        tasks = _plan(missing, workers, max_group)
        if executor is not None:
            yield executor, tasks, type(executor).__name__
        elif workers == 1 or len(tasks) <= 1:
            yield None, tasks, "this process"
        else:
            with _pool_executor(min(workers, len(tasks))) as pool:
                yield pool, tasks, f"a pool of {min(workers, len(tasks))} processes"
