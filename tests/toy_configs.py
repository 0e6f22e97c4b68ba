"""Tiny experiment configs for the store and sweep tests (importable by spawned workers)."""

from __future__ import annotations

import os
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
