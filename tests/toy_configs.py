"""Tiny experiment configs for the store and sweep tests (importable by spawned workers)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pglab.results import RunResult, episodes_frame


def _random_run(seed: int, episodes: int) -> RunResult:
    rng = np.random.default_rng(seed)
    lengths = rng.integers(5, 50, size=episodes).tolist()
    return RunResult(
        episodes=episodes_frame([float(n) for n in lengths], lengths, [0.0] * episodes),
        tables={"eval": episodes_frame([1.5], [3], [0.1])},
        scalars={"final": float(lengths[-1])},
    )


@dataclass(frozen=True)
class CountingConfig:
    """Writes one line per training call to ``log``, so tests can count what was (re)computed."""

    log: str
    episodes: int = 10
    sleep_s: float = 0.0

    def run(self, seed: int) -> RunResult:
        time.sleep(self.sleep_s)
        with Path(self.log).open("a") as handle:
            handle.write(f"{seed}\n")
        return _random_run(seed, self.episodes)


@dataclass(frozen=True)
class BatchedCountingConfig(CountingConfig):
    """The same runs, trained through ``run_many`` (one line per call, listing its seeds)."""

    def run_many(self, seeds: list[int], progress: bool = False) -> list[RunResult]:
        with Path(self.log).open("a") as handle:
            handle.write(f"many {' '.join(map(str, seeds))}\n")
        return [_random_run(s, self.episodes) for s in seeds]


@dataclass(frozen=True)
class AnnouncingConfig(CountingConfig):
    """Also writes ``start <seed> <pid>`` before training, so a test can kill the worker process training it."""

    def run(self, seed: int) -> RunResult:
        with Path(self.log).open("a") as handle:
            handle.write(f"start {seed} {os.getpid()}\n")
        return super().run(seed)


@dataclass(frozen=True)
class FailingConfig(CountingConfig):
    """Raises for seed ``fail_seed`` (a config that breaks mid-sweep); other seeds train as usual."""

    fail_seed: int = 1

    def run(self, seed: int) -> RunResult:
        if seed == self.fail_seed:
            raise ValueError(f"FailingConfig fails for seed {seed}")
        return super().run(seed)


def calls(log: str | Path) -> list[str]:
    path = Path(log)
    return path.read_text().split("\n")[:-1] if path.exists() else []


def start_slow_sweep(
    folder: Path, store_root: Path, log: Path, backend: str, timeout_s: float
) -> subprocess.Popen:
    """Start, in its own session, a script that sweeps 40 half-second ``CountingConfig`` runs with ``backend``
    (e.g. ``"workers=2"`` or ``'scheduler="local:2"'``; Ctrl-C exits 130), and return once it has stored two."""
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from toy_configs import CountingConfig
        from pglab.store import ResultStore
        from pglab.sweep import run_sweep
        if __name__ == "__main__":
            try:
                run_sweep({{"slow": CountingConfig(log={str(log)!r}, sleep_s=0.5)}}, list(range(40)),
                          store=ResultStore({str(store_root)!r}), {backend}, progress=False)
            except KeyboardInterrupt:
                sys.exit(130)
    """)
    (folder / "sweep.py").write_text(script)
    proc = subprocess.Popen(
        [sys.executable, str(folder / "sweep.py")], start_new_session=True, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + timeout_s
    while len(list(store_root.glob("*Config/*.json.gz"))) < 2:
        assert proc.poll() is None, f"the sweep ended before it could be interrupted: {proc.stderr.read()}"
        assert time.monotonic() < deadline, f"the sweep stored nothing within {timeout_s:g} s"
        time.sleep(0.05)
    return proc


def blas_threads() -> int:
    """How many threads this process's numpy OpenBLAS uses, asked of the library itself."""
    import ctypes

    import numpy  # noqa: F401  (loads its OpenBLAS)

    with open("/proc/self/maps") as maps:
        library = next(line.split()[-1] for line in maps if "openblas" in line.split()[-1])
    lib = ctypes.CDLL(library)
    getter = next(
        getattr(lib, name)
        for name in (
            "scipy_openblas_get_num_threads64_",
            "openblas_get_num_threads64_",
            "openblas_get_num_threads",
        )
        if hasattr(lib, name)
    )
    return int(getter())


@dataclass(frozen=True)
class ThreadsConfig:
    """Reports the BLAS threads of the process that trains it (a scalar), to test the workers' set-up."""

    def run(self, seed: int) -> RunResult:
        result = _random_run(seed, 1)
        result.scalars["blas_threads"] = float(blas_threads())
        return result
