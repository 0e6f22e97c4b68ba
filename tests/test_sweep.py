"""Sweeps: caching, batching, parallel workers, and resuming after a kill."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from toy_configs import BatchedCountingConfig, CountingConfig, calls

from pglab.algos.reinforce import seed_002_variants
from pglab.provenance import code_hash
from pglab.store import ResultStore
from pglab.sweep import _plan, run_sweep


def test_sweep_trains_once_then_reuses(tmp_path):
    store = ResultStore(tmp_path / "store")
    configs = {
        "a": CountingConfig(log=str(tmp_path / "a")),
        "b": CountingConfig(log=str(tmp_path / "b"), episodes=7),
    }
    first = run_sweep(configs, [0, 1, 2], store=store, workers=1, progress=False)
    assert first.trained == 6 and len(first.runs) == 6
    again = run_sweep(configs, [0, 1, 2], store=store, workers=1, progress=False)
    assert again.trained == 0
    assert sorted(calls(tmp_path / "a")) == ["0", "1", "2"]
    episodes = again.episodes
    assert set(episodes["variant"]) == {"a", "b"} and set(episodes["seed"]) == {0, 1, 2}
    assert len(episodes) == 3 * 10 + 3 * 7
    assert list(again.scalars.columns[:2]) == ["variant", "seed"] and len(again.scalars) == 6
    assert len(again.table("eval")) == 6


def test_batched_config_trains_missing_seeds_in_one_call(tmp_path):
    store = ResultStore(tmp_path / "store")
    config = BatchedCountingConfig(log=str(tmp_path / "log"))
    run_sweep({"x": config}, [0, 1], store=store, workers=1, progress=False)
    run_sweep({"x": config}, [0, 1, 2, 3, 4], store=store, workers=1, progress=False)
    assert calls(config.log) == ["many 0 1", "many 2 3 4"]
    # the batched path gives exactly what separate runs give
    single = CountingConfig(log=str(tmp_path / "single")).run(3)
    assert store.get(config, 3).episodes["return"].tolist() == single.episodes["return"].tolist()


def test_batched_runs_are_dealt_round_robin_over_workers():
    """Missing runs come variant by variant; dealt round-robin, every worker's batch holds every variant."""
    variants = seed_002_variants(10)
    missing = [(label, config, seed) for label, config in variants.items() for seed in range(30)]
    tasks = _plan(missing, workers=2, max_group=150)
    assert [len(task) for task in tasks] == [75, 75]
    for task in tasks:
        assert {label: sum(1 for lb, _, _ in task if lb == label) for label in variants} == dict.fromkeys(
            variants, 15
        )
    assert sorted((lb, s) for task in tasks for lb, _, s in task) == sorted((lb, s) for lb, _, s in missing)
    assert [len(t) for t in _plan(missing, workers=1, max_group=40)] == [
        38,
        38,
        37,
        37,
    ]  # max_group caps a task


def test_process_pool_gives_the_same_results_as_inline(tmp_path):
    configs = {"a": CountingConfig(log=str(tmp_path / "log"))}
    inline = run_sweep(configs, [0, 1, 2, 3], store=ResultStore(tmp_path / "s1"), workers=1, progress=False)
    pooled = run_sweep(configs, [0, 1, 2, 3], store=ResultStore(tmp_path / "s2"), workers=2, progress=False)
    assert pooled.trained == 4
    for key in inline.runs:
        assert inline.runs[key].episodes.equals(pooled.runs[key].episodes)


def test_killed_sweep_resumes_with_only_unfinished_runs(tmp_path):
    """Kill a sweep midway (SIGKILL), rerun it: only the runs that had not finished are trained again."""
    store_root, log = tmp_path / "store", tmp_path / "log"
    code_hash.cache_clear()  # hash the library as the subprocess will see it
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from toy_configs import CountingConfig
        from pglab.store import ResultStore
        from pglab.sweep import run_sweep
        run_sweep({{"slow": CountingConfig(log={str(log)!r}, sleep_s=0.4)}}, list(range(8)),
                  store=ResultStore({str(store_root)!r}), workers=1, progress=False)
    """)
    proc = subprocess.Popen(
        [sys.executable, "-c", script], start_new_session=True, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 60
    while len(list(store_root.rglob("*.json.gz"))) < 3:
        assert proc.poll() is None, f"the sweep ended before it could be killed: {proc.stderr.read()}"
        assert time.monotonic() < deadline, "the sweep stored nothing within 60 s"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = {int(s) for s in calls(log)}
    stored = len(list(store_root.rglob("*.json.gz")))
    assert 3 <= stored < 8
    config = CountingConfig(log=str(log), sleep_s=0.4)
    store = ResultStore(store_root)
    stored_seeds = {s for s in range(8) if store.get(config, s) is not None}
    assert len(stored_seeds) == stored
    resumed = run_sweep({"slow": config}, list(range(8)), store=store, workers=1, progress=False)
    assert resumed.trained == 8 - stored
    retrained = [int(s) for s in calls(log)][len(finished) :]
    assert sorted(retrained) == sorted(set(range(8)) - stored_seeds)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the parent-death signal is Linux's prctl")
def test_pool_workers_die_with_a_killed_sweep(tmp_path):
    """SIGKILL only the sweep's own process: its pool workers must not go on training orphaned runs."""
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from toy_configs import CountingConfig
        from pglab.store import ResultStore
        from pglab.sweep import run_sweep
        if __name__ == "__main__":
            run_sweep({{"slow": CountingConfig(log={str(tmp_path / "log")!r}, sleep_s=30)}}, [0, 1],
                      store=ResultStore({str(tmp_path / "store")!r}), workers=2, progress=False)
    """)
    (tmp_path / "sweep.py").write_text(script)
    proc = subprocess.Popen([sys.executable, str(tmp_path / "sweep.py")], stderr=subprocess.PIPE, text=True)

    def children() -> set[int]:
        found = set()
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == proc.pid and "spawn_main" in (stat.parent / "cmdline").read_text():
                found.add(int(stat.parent.name))
        return found

    deadline = time.monotonic() + 60
    while len(workers := children()) < 2:
        assert proc.poll() is None, f"the sweep ended early: {proc.stderr.read()}"
        assert time.monotonic() < deadline, "the sweep started no 2 workers within 60 s"
        time.sleep(0.1)
    time.sleep(2)  # let the workers run their initializer
    proc.kill()  # the sweep only, not its process group
    proc.wait()

    def running(pid: int) -> bool:  # a zombie (state Z) has already exited
        try:
            return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
        except OSError:
            return False

    deadline = time.monotonic() + 20
    try:
        while alive := sorted(pid for pid in workers if running(pid)):
            assert time.monotonic() < deadline, f"pool workers {alive} outlived the killed sweep"
            time.sleep(0.1)
    finally:
        for pid in workers:  # never leave orphans behind, even when the assertion fails
            if running(pid):
                os.kill(pid, signal.SIGKILL)


def test_bad_sweep_arguments_are_clear_errors(tmp_path):
    config = CountingConfig(log=str(tmp_path / "log"))
    with pytest.raises(ValueError, match="at least one config"):
        run_sweep({}, [0])
    with pytest.raises(ValueError, match="distinct ints"):
        run_sweep({"a": config}, [0, 0])
