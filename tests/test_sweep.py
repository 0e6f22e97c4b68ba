"""Sweeps: caching, batching, parallel workers, and resuming after a kill."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from toy_configs import BatchedCountingConfig, CountingConfig, FailingConfig, calls, start_slow_sweep

from pglab.algos.reinforce import seed_002_variants
from pglab.provenance import code_hash
from pglab.store import ResultStore, StoreError, run_key
from pglab.sweep import THREAD_VARIABLES, _plan, run_sweep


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
        from pglab.store import ResultStore, run_key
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


def _pool_workers(parent: int) -> set[int]:
    """The pids of the spawned pool workers of process ``parent`` (read from /proc)."""
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == parent and "spawn_main" in (stat.parent / "cmdline").read_text():
                found.add(int(stat.parent.name))
        except OSError:
            continue
    return found


def _running(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie, state Z, has already exited)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the parent-death signal is Linux's prctl")
def test_pool_workers_die_with_a_killed_sweep(tmp_path):
    """SIGKILL only the sweep's own process: its pool workers must not go on training orphaned runs."""
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from toy_configs import CountingConfig
        from pglab.store import ResultStore, run_key
        from pglab.sweep import run_sweep
        if __name__ == "__main__":
            run_sweep({{"slow": CountingConfig(log={str(tmp_path / "log")!r}, sleep_s=30)}}, [0, 1],
                      store=ResultStore({str(tmp_path / "store")!r}), workers=2, progress=False)
    """)
    (tmp_path / "sweep.py").write_text(script)
    proc = subprocess.Popen([sys.executable, str(tmp_path / "sweep.py")], stderr=subprocess.PIPE, text=True)

    deadline = time.monotonic() + 60
    while len(workers := _pool_workers(proc.pid)) < 2:
        assert proc.poll() is None, f"the sweep ended early: {proc.stderr.read()}"
        assert time.monotonic() < deadline, "the sweep started no 2 workers within 60 s"
        time.sleep(0.1)
    time.sleep(2)  # let the workers run their initializer
    proc.kill()  # the sweep only, not its process group
    proc.wait()

    deadline = time.monotonic() + 20
    try:
        while alive := sorted(pid for pid in workers if _running(pid)):
            assert time.monotonic() < deadline, f"pool workers {alive} outlived the killed sweep"
            time.sleep(0.1)
    finally:
        for pid in workers:  # never leave orphans behind, even when the assertion fails
            if _running(pid):
                os.kill(pid, signal.SIGKILL)


def test_bad_sweep_arguments_are_clear_errors(tmp_path):
    config = CountingConfig(log=str(tmp_path / "log"))
    with pytest.raises(ValueError, match="at least one config"):
        run_sweep({}, [0])
    with pytest.raises(ValueError, match="distinct ints"):
        run_sweep({"a": config}, [0, 0])
    for workers in (0, -3):
        with pytest.raises(ValueError, match=rf"^run_sweep.workers must be an int >= 1, got {workers}$"):
            run_sweep({"a": config}, [0], store=ResultStore(tmp_path / "store"), workers=workers)
    with pytest.raises(TypeError, match="run_sweep.workers must be an int"):
        run_sweep({"a": config}, [0], store=ResultStore(tmp_path / "store"), workers="2")
    assert calls(config.log) == []  # nothing trained


def test_an_unwritable_store_fails_before_training(tmp_path):
    (tmp_path / "not_a_folder").write_text("a file where the results folder should be")
    config = CountingConfig(log=str(tmp_path / "log"))
    with pytest.raises(StoreError, match="not_a_folder"):
        run_sweep(
            {"a": config}, [0, 1], store=ResultStore(tmp_path / "not_a_folder"), workers=1, progress=False
        )
    assert calls(config.log) == []


def test_records_name_the_runs_behind_a_sweep(tmp_path):
    store = ResultStore(tmp_path / "store")
    plain = CountingConfig(log=str(tmp_path / "a"), episodes=7)
    batched = BatchedCountingConfig(log=str(tmp_path / "b"))
    run_sweep({"plain": plain}, [0], store=store, workers=1, progress=False)
    sweep = run_sweep({"plain": plain, "batched": batched}, [0, 1], store=store, workers=1, progress=False)
    records = {(r["variant"], r["seed"]): r for r in sweep.records()}
    assert list(records) == [("plain", 0), ("plain", 1), ("batched", 0), ("batched", 1)]
    assert records[("plain", 0)] == {
        "variant": "plain",
        "seed": 0,
        "config": "CountingConfig",
        "overrides": {"log": plain.log, "episodes": 7},  # sleep_s keeps its default
        "key": store.path(plain, 0).name.removesuffix(".json.gz"),
        "trainer": "single",  # read back from the store: trained by the first sweep
        "reused": True,
    }
    assert records[("plain", 1)]["reused"] is False and records[("plain", 1)]["trainer"] == "single"
    assert [records[("batched", s)]["trainer"] for s in (0, 1)] == ["run_many", "run_many"]
    assert records[("batched", 1)]["key"] == run_key(batched, 1)
    assert store.meta(batched, 1)["trainer"] == "run_many"


def test_a_failing_task_stops_no_other_and_every_sweep_is_logged(tmp_path):
    """One run raises: the others are stored, the error is raised at the end, and the log tells it all."""
    store = ResultStore(tmp_path / "store")
    configs = {
        "ok": CountingConfig(log=str(tmp_path / "ok")),
        "bad": FailingConfig(log=str(tmp_path / "bad")),
    }
    with pytest.raises(ValueError, match="FailingConfig fails for seed 1") as raised:
        run_sweep(configs, [0, 1, 2], store=store, workers=1, progress=False)
    assert any("1 sweep tasks failed" in note for note in raised.value.__notes__)
    assert len(list(store.root.rglob("*.json.gz"))) == 5
    (log_file,) = (store.root / "logs").glob("sweep-*.log")
    lines = log_file.read_text().splitlines()
    assert re.search(r"start: 2 variants x 3 seeds; 0 stored, 6 to train in 6 tasks", lines[0])
    done = [line for line in lines if " done [" in line]
    assert len(done) == 5 and all(re.search(r"\(single\) in \d+\.\d s$", line) for line in done)
    assert any(" error [" in line and "bad seed 1" in line for line in lines)
    assert any("ValueError: FailingConfig fails for seed 1" in line for line in lines)  # the traceback
    assert "end: 1 tasks failed; 5 runs trained and kept" in lines[-1]
    sweep = run_sweep({"ok": configs["ok"]}, [0, 1, 2], store=store, workers=1, progress=False)
    assert sweep.trained == 0 and sweep.log_path != log_file
    assert "end: 0 trained, 3 reused" in sweep.log_path.read_text().splitlines()[-1]


@pytest.mark.parametrize("send", [os.kill, os.killpg], ids=["to the sweep", "to its process group (Ctrl-C)"])
def test_sigint_stops_a_pool_sweep_cleanly_and_keeps_finished_runs(tmp_path, send):
    """SIGINT mid-sweep: stop within ~2 s, no traceback from any worker, say what was kept, rerun the rest."""
    store_root, log = tmp_path / "store", tmp_path / "log"
    code_hash.cache_clear()  # hash the library as the subprocess will see it
    proc = start_slow_sweep(tmp_path, store_root, log, "workers=2", timeout_s=90)
    workers = _pool_workers(proc.pid)
    sent = time.monotonic()
    send(proc.pid, signal.SIGINT)
    _, stderr = proc.communicate(timeout=30)
    stopped_after = time.monotonic() - sent
    assert proc.returncode == 130, stderr
    assert stopped_after < 3, f"the sweep took {stopped_after:.1f} s to stop"
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    kept = len(list(store_root.glob("*Config/*.json.gz")))
    assert f"sweep interrupted: kept {kept} finished runs ({kept} trained now, 0 reused)" in stderr, stderr
    assert f"a rerun trains the remaining {40 - kept}" in stderr
    assert len(workers) == 2
    deadline = time.monotonic() + 5
    while alive := sorted(pid for pid in workers if _running(pid)):
        assert time.monotonic() < deadline, f"pool workers {alive} outlived the interrupted sweep"
        time.sleep(0.1)
    (log_file,) = (store_root / "logs").glob("sweep-*.log")
    assert "sweep interrupted: kept" in log_file.read_text().splitlines()[-1]
    config = CountingConfig(log=str(log), sleep_s=0.5)
    stored_seeds = {seed for seed in range(40) if ResultStore(store_root).get(config, seed) is not None}
    assert len(stored_seeds) == kept and stored_seeds <= {int(seed) for seed in calls(log)}


def test_workers_start_with_one_blas_thread_and_the_parent_keeps_its_environment(tmp_path, monkeypatch):
    """Parallelism comes from the workers: each must start with one BLAS thread (numpy reads the variable when
    it loads, before any initializer runs). Asked of OpenBLAS itself in the worker; a user's own setting is kept."""
    from toy_configs import ThreadsConfig

    for name in THREAD_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    sweep = run_sweep(
        {"t": ThreadsConfig()}, [0, 1], store=ResultStore(tmp_path / "s"), workers=2, progress=False
    )
    assert sweep.scalars["blas_threads"].tolist() == [1.0, 1.0]
    assert "OPENBLAS_NUM_THREADS" not in os.environ  # the sweep's own environment is left as it was
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")
    sweep = run_sweep(
        {"t": ThreadsConfig()}, [2, 3], store=ResultStore(tmp_path / "s"), workers=2, progress=False
    )
    assert sweep.scalars["blas_threads"].tolist() == [2.0, 2.0]
