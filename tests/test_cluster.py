"""Sweeps on a real Dask cluster (a LocalCluster of 2 worker processes), and the SLURM job script.

The cluster is real: workers are separate processes that receive configs, train and return results, which
the client (this process) stores. No SLURM is needed: dask-jobqueue's generated job script is checked.
"""

from __future__ import annotations

import os
import re
import signal
import threading
import time
from collections import Counter
from pathlib import Path

import pytest
from dask_jobqueue import SLURMCluster
from distributed import Client, LocalCluster
from toy_configs import AnnouncingConfig, CountingConfig, calls, start_slow_sweep

from pglab.algos.reinforce import ReinforceConfig
from pglab.store import ResultStore
from pglab.sweep import resolve_scheduler, run_sweep

README = Path(__file__).resolve().parents[1] / "README.md"


class CountingStore(ResultStore):
    """A store that remembers every ``put``, to check each run is stored exactly once."""

    def __init__(self, root) -> None:
        super().__init__(root)
        self.puts: list[tuple[str, int, str | None]] = []

    def put(self, config, seed, result, wall_s, trainer=None):
        self.puts.append((repr(config), seed, trainer))
        return super().put(config, seed, result, wall_s, trainer=trainer)


@pytest.fixture(scope="module")
def cluster():
    """A running LocalCluster that sweeps reach by its address, as they would reach a SLURM cluster's."""
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as running:
        yield running


def _untimed(frame):
    """A table without its timing columns (wall-clock times differ between any two runs)."""
    return frame[[c for c in frame.columns if "wall" not in c]]


def test_local_cluster_sweep_stores_each_run_once_and_equals_the_process_pool(tmp_path, monkeypatch):
    """PGLAB_SCHEDULER=local:2, a sweep of 20 runs (issue #12): batched REINFORCE groups and single toy runs
    give the same runs as the process pool."""
    configs = {
        "none": ReinforceConfig(episodes=30, test_episodes=3),
        "constant": ReinforceConfig(episodes=30, test_episodes=3, baseline="constant"),
        "standardized": ReinforceConfig(episodes=30, test_episodes=3, baseline="standardized"),
        "toy": CountingConfig(log=str(tmp_path / "toy")),
    }
    seeds = [0, 1, 2, 3, 4]
    monkeypatch.setenv("PGLAB_SCHEDULER", "local:2")
    dask_store = CountingStore(tmp_path / "dask")
    on_dask = run_sweep(configs, seeds, store=dask_store, progress=False)
    monkeypatch.delenv("PGLAB_SCHEDULER")
    in_pool = run_sweep(configs, seeds, store=ResultStore(tmp_path / "pool"), workers=2, progress=False)

    every_run = {(repr(c), s) for c in configs.values() for s in seeds}
    assert Counter((c, s) for c, s, _ in dask_store.puts) == Counter(every_run)
    assert len(list((tmp_path / "dask").glob("*Config/*.json.gz"))) == len(every_run)
    assert {t for c, _, t in dask_store.puts if "Reinforce" in c} == {"run_group"}
    assert {t for c, _, t in dask_store.puts if "Counting" in c} == {"single"}
    assert on_dask.trained == in_pool.trained == 20 and list(on_dask.runs) == list(in_pool.runs)
    for key, pooled in in_pool.runs.items():
        run = on_dask.runs[key]
        assert _untimed(run.episodes).equals(_untimed(pooled.episodes)), key
        assert run.tables.keys() == pooled.tables.keys()
        for name in run.tables:
            assert _untimed(run.tables[name]).equals(_untimed(pooled.tables[name])), (key, name)
        untimed = {k: v for k, v in pooled.scalars.items() if "wall" not in k}
        assert {k: v for k, v in run.scalars.items() if "wall" not in k} == untimed, key
    # the Dask runs were stored by the client, and read back equal to what the workers returned
    stored = dask_store.get(configs["none"], 2)
    assert stored.episodes.equals(on_dask.runs[("none", 2)].episodes)


def test_a_worker_killed_mid_run_has_its_task_retried(cluster, tmp_path):
    """SIGKILL the worker process training a run: Dask reruns that task elsewhere and the sweep completes."""
    log = tmp_path / "log"
    config = AnnouncingConfig(log=str(log), sleep_s=2.0)
    with Client(cluster) as client:
        client.wait_for_workers(2, timeout=60)
        worker_pids = set(client.run(os.getpid).values())
    killed: list[tuple[int, int]] = []

    def kill_first_started() -> None:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            started = [line.split() for line in calls(log) if line.startswith("start")]
            if started:
                _, seed, pid = started[0]
                os.kill(int(pid), signal.SIGKILL)
                killed.append((int(seed), int(pid)))
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_first_started)
    killer.start()
    sweep = run_sweep(
        {"slow": config},
        [0, 1, 2],
        store=ResultStore(tmp_path / "store"),
        scheduler=cluster.scheduler_address,
    )
    killer.join()
    assert killed and killed[0][1] in worker_pids  # a worker was killed, not this process
    seed = killed[0][0]
    starts = Counter(int(line.split()[1]) for line in calls(log) if line.startswith("start"))
    assert starts[seed] == 2  # trained again after the kill
    assert sweep.trained == 3 and sorted(s for _, s in sweep.runs) == [0, 1, 2]
    for s in (0, 1, 2):  # the retried run is the same run
        expected = CountingConfig(log=str(tmp_path / "check")).run(s)
        assert sweep.runs[("slow", s)].episodes.equals(expected.episodes)


def test_the_client_shows_progress_over_completed_runs(cluster, tmp_path, capsys):
    """tqdm counts runs (stored ones included) as tasks complete on the cluster, ending at the total."""
    store = ResultStore(tmp_path / "store")
    configs = {
        "a": CountingConfig(log=str(tmp_path / "a"), sleep_s=0.5),
        "b": CountingConfig(log=str(tmp_path / "b"), sleep_s=0.5),
    }
    run_sweep(configs, [0], store=store, workers=1, progress=False)
    capsys.readouterr()
    run_sweep(configs, [0, 1, 2], store=store, scheduler=cluster.scheduler_address, desc="toy runs")
    bar = capsys.readouterr().err
    counts = [int(done) for done in re.findall(r"toy runs:\s+\d+%\|[^|]*\| (\d)/6", bar)]
    assert counts[0] == 2 and counts[-1] == 6 and counts == sorted(counts), bar
    assert len(set(counts)) >= 3, bar  # it moved as tasks completed, not only at the end


@pytest.mark.parametrize(
    "value", ["local", "local:0", "local:-2", "local:two", "4", "", "tcp://host", "http://h:1"]
)
def test_a_malformed_scheduler_is_a_one_line_error(monkeypatch, value):
    monkeypatch.setenv("PGLAB_SCHEDULER", value)
    with pytest.raises(
        ValueError, match=r"^PGLAB_SCHEDULER must be 'local:N'.* got " + re.escape(repr(value))
    ):
        resolve_scheduler()
    with pytest.raises(ValueError, match=r"^scheduler must be 'local:N'") as raised:
        run_sweep({"a": CountingConfig(log="unused")}, [0], scheduler=value)
    assert "\n" not in str(raised.value)


def test_scheduler_values_that_are_allowed(monkeypatch):
    monkeypatch.delenv("PGLAB_SCHEDULER", raising=False)
    assert resolve_scheduler() is None  # the local process pool
    monkeypatch.setenv("PGLAB_SCHEDULER", "local:3")
    assert resolve_scheduler() == "local:3"
    assert resolve_scheduler("tcp://10.1.2.3:8786") == "tcp://10.1.2.3:8786"  # the argument wins


def _readme_block(marker: str) -> str:
    """The python code block that follows ``<!-- marker -->`` in the README."""
    text = README.read_text()
    found = re.search(rf"<!-- {marker} -->\s*```python\n(.*?)```", text, re.DOTALL)
    assert found, f"README has no python block after <!-- {marker} -->"
    return found.group(1)


def test_the_readme_slurm_example_generates_the_job_script_it_promises():
    """Run the README's SLURMCluster construction (no jobs submitted) and read the job script it would send."""
    namespace: dict = {}
    exec(_readme_block("slurm-cluster"), namespace)  # noqa: S102 - the project's own README
    cluster: SLURMCluster = namespace["cluster"]
    try:
        script = cluster.job_script()
        directives = [line for line in script.splitlines() if line.startswith("#SBATCH")]
        assert "#SBATCH --cpus-per-task=8" in directives
        assert "#SBATCH --mem=15G" in directives  # 16 GB in GiB, as dask-jobqueue writes it
        assert "#SBATCH -t 04:00:00" in directives
        worker = next(line for line in script.splitlines() if "distributed.cli.dask_worker" in line)
        assert cluster.scheduler_address in worker
        assert "--nworkers 8" in worker and "--nthreads 1" in worker
        assert "--preload pglab.sweep" in worker
    finally:
        cluster.close()


def test_ctrl_c_stops_a_local_cluster_sweep_without_worker_tracebacks(tmp_path):
    """SIGINT to the process group (a terminal's Ctrl-C) once tasks run: the sweep stops, keeps its runs."""
    store_root = tmp_path / "store"
    proc = start_slow_sweep(tmp_path, store_root, tmp_path / "log", 'scheduler="local:2"', timeout_s=120)
    sent = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    try:
        _, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:  # never leave a cluster behind, even when the test fails
            os.killpg(proc.pid, signal.SIGKILL)
    stopped_after = time.monotonic() - sent
    assert proc.returncode == 130, stderr
    assert stopped_after < 3, f"the sweep took {stopped_after:.1f} s to stop"
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    kept = len(list(store_root.glob("*Config/*.json.gz")))
    assert f"sweep interrupted: kept {kept} finished runs" in stderr and f"remaining {40 - kept}" in stderr
    deadline = time.monotonic() + 10
    while True:  # no worker process of the cluster outlives the sweep
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        assert time.monotonic() < deadline, "the cluster's processes outlived the interrupted sweep"
        time.sleep(0.1)
