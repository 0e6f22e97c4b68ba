"""The results store: keys, atomic round trips, reuse, corruption detection."""

from __future__ import annotations

import gzip
import json
import stat
import tempfile

import pandas as pd
import pytest
from toy_configs import CountingConfig, calls

import pglab.store as store_module
from pglab.store import ResultStore, StoreError, run_key


def test_round_trip_preserves_tables_and_scalars(tmp_path):
    store = ResultStore(tmp_path / "store")
    config = CountingConfig(log=str(tmp_path / "log"))
    result = config.run(3)
    store.put(config, 3, result, wall_s=1.25)
    back = store.get(config, 3)
    pd.testing.assert_frame_equal(back.episodes, result.episodes, check_dtype=False)
    pd.testing.assert_frame_equal(back.tables["eval"], result.tables["eval"], check_dtype=False)
    assert back.scalars == result.scalars
    meta = store.meta(config, 3)
    assert meta["seed"] == 3 and meta["fields"]["episodes"] == 10 and meta["wall_s"] == 1.25
    assert {"torch", "gymnasium", "numpy"} <= set(meta["versions"])


def test_key_depends_on_config_seed_and_code(tmp_path, monkeypatch):
    a = CountingConfig(log="x")
    assert run_key(a, 0) == run_key(CountingConfig(log="x"), 0)
    assert run_key(a, 0) != run_key(a, 1)
    assert run_key(a, 0) != run_key(CountingConfig(log="x", episodes=11), 0)
    before = run_key(a, 0)
    monkeypatch.setattr(store_module, "code_hash", lambda module: "changed-code")
    assert run_key(a, 0) != before


@pytest.mark.parametrize("package", ["gymnasium", "numpy", "torch", "stable-baselines3"])
def test_run_stored_under_other_library_versions_is_not_reused(tmp_path, monkeypatch, package):
    store = ResultStore(tmp_path / "store")
    config = CountingConfig(log=str(tmp_path / "log"))
    store.put(config, 0, config.run(0), wall_s=0.0)
    assert store.get(config, 0) is not None
    installed = store_module.package_versions()
    upgraded = {**installed, package: installed[package] + ".post1"}
    monkeypatch.setattr(store_module, "package_versions", lambda: upgraded)
    assert store.get(config, 0) is None
    unrelated = {**installed, "matplotlib": "0.0"}  # plotting never changes a number a run produces
    monkeypatch.setattr(store_module, "package_versions", lambda: unrelated)
    assert store.get(config, 0) is not None


@pytest.mark.parametrize("damage", ["truncate", "garbage", "tampered_payload"])
def test_corrupt_result_is_detected_and_discarded(tmp_path, damage):
    store = ResultStore(tmp_path / "store")
    config = CountingConfig(log=str(tmp_path / "log"))
    store.put(config, 0, config.run(0), wall_s=0.0)
    path = store.path(config, 0)
    raw = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(raw[: len(raw) // 2])
    elif damage == "garbage":
        path.write_bytes(raw[:20] + b"\x00" * 40 + raw[60:])
    else:
        document = json.loads(gzip.decompress(raw))
        document["payload"] = document["payload"].replace('"final": ', '"final": 1')
        path.write_bytes(gzip.compress(json.dumps(document).encode()))
    assert [meta for _, meta in store.stored()] == [None]
    with pytest.warns(UserWarning, match="corrupt"):
        assert store.get(config, 0) is None
    assert not path.exists()  # removed, so the next sweep recomputes it


def test_files_are_world_readable_and_record_trainer_and_scalar_order(tmp_path):
    store = ResultStore(tmp_path / "store")
    config = CountingConfig(log=str(tmp_path / "log"))
    result = config.run(0)
    result.scalars = {"zeta": 1.0, "alpha": 2.0, "mid": 3.0}
    path = store.put(config, 0, result, wall_s=0.5, trainer="run_group")
    assert stat.S_IMODE(path.stat().st_mode) == 0o644
    assert list(store.get(config, 0).scalars) == ["zeta", "alpha", "mid"]  # as a fresh run lists them
    assert store.meta(config, 0)["trainer"] == "run_group"
    assert [(p, m["seed"]) for p, m in store.stored("CountingConfig")] == [(path, 0)]
    assert list(store.stored("OtherConfig")) == []
    with pytest.raises(ValueError, match="trainer must be one of .*'single'.*got 'batched'"):
        store.put(config, 0, result, wall_s=0.5, trainer="batched")


def test_check_writable_leaves_nothing_and_names_a_folder_it_cannot_use(tmp_path):
    store = ResultStore(tmp_path / "new" / "store")
    store.check_writable()
    assert list(store.root.iterdir()) == []  # the probe file is gone
    (tmp_path / "file").write_text("in the folder's place")
    with pytest.raises(StoreError, match=f"results folder {tmp_path / 'file'} is not writable"):
        ResultStore(tmp_path / "file").check_writable()


def test_run_the_store_cannot_take_is_rescued_and_reads_back(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    store = ResultStore(tmp_path / "store")
    config = CountingConfig(log=str(tmp_path / "log"))
    result = config.run(4)
    store.path(config, 4).mkdir(parents=True)  # a directory in the file's place
    rescued = ResultStore(tmp_path / "tmp" / "pglab-rescued")
    with pytest.raises(StoreError, match=f"saved to {rescued.path(config, 4)}"):
        store.put(config, 4, result, wall_s=1.0, trainer="single")
    back = rescued.get(config, 4)
    pd.testing.assert_frame_equal(back.episodes, result.episodes, check_dtype=False)
    assert rescued.meta(config, 4)["trainer"] == "single"


def test_bad_seed_and_non_config_are_rejected(tmp_path):
    with pytest.raises(ValueError, match="seed must be a non-negative int, got -1"):
        run_key(CountingConfig(log="x"), -1)
    with pytest.raises(TypeError, match="dataclass instance"):
        run_key({"not": "a config"}, 0)


def test_code_hash_follows_imports_not_the_whole_library():
    """A run's key covers its algorithm module and what it imports, never plots or unrelated algorithms."""
    from pglab.provenance import dependency_files

    names = {
        p.relative_to(p.parents[1]).as_posix() if p.parent.name != "pglab" else p.name
        for p in dependency_files(["pglab.algos.offpolicy.tabular"])
    }
    assert {"tabular.py", "mdp.py", "results.py", "seeding.py", "cartpole.py", "corridor.py"} <= {
        n.split("/")[-1] for n in names
    }
    assert not {"plots.py", "report.py", "ppo.py", "reinforce.py", "trpo.py"} & {
        n.split("/")[-1] for n in names
    }
    notebook = dependency_files(source="from pglab.plots import line_plot\nimport pglab.mdp as m\n")
    assert {"plots.py", "mdp.py"} <= {p.name for p in notebook}


def test_round_trip_is_exact_to_the_last_bit(tmp_path):
    """Same seed, same numbers: a stored run reads back bit-identical (no decimal rounding)."""
    import numpy as np

    from pglab.results import RunResult, episodes_frame

    rng = np.random.default_rng(7)
    values = (rng.standard_normal(200) * 10.0 ** rng.integers(-12, 12, size=200)).tolist()
    frame = episodes_frame(values, list(range(1, 201)), (rng.random(200) / 3).tolist(), label=["x"] * 200)
    result = RunResult(frame, tables={"trace": frame[["episode", "return"]]}, scalars={"s": 1 / 3})
    store = ResultStore(tmp_path / "store")
    config = CountingConfig(log=str(tmp_path / "log"))
    store.put(config, 0, result, wall_s=0.0)
    back = store.get(config, 0)
    pd.testing.assert_frame_equal(back.episodes, frame, check_exact=True)
    pd.testing.assert_frame_equal(back.tables["trace"], frame[["episode", "return"]], check_exact=True)
    assert back.scalars["s"] == 1 / 3


def test_rescue_falls_back_to_the_build_folder_and_says_when_nothing_worked(tmp_path, monkeypatch):
    (tmp_path / "not-a-dir").write_text("TMPDIR points at a file")
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "not-a-dir"))
    monkeypatch.setenv("PGLAB_ROOT", str(tmp_path / "root"))
    store = ResultStore(tmp_path / "store")
    config = CountingConfig(log=str(tmp_path / "log"))
    store.path(config, 0).mkdir(parents=True)
    in_build = ResultStore(tmp_path / "root" / "build" / "rescued")
    with pytest.raises(StoreError, match=f"saved to {in_build.path(config, 0)}"):
        store.put(config, 0, config.run(0), wall_s=0.0)
    assert in_build.get(config, 0) is not None
    (tmp_path / "root" / "build").rename(tmp_path / "old-build")
    (tmp_path / "root" / "build").write_text("the build folder is a file too")
    with pytest.raises(StoreError, match="saving it elsewhere failed too .* so this run is lost"):
        store.put(config, 0, config.run(0), wall_s=0.0)


def test_archived_run_is_reused_by_a_fresh_store_and_never_written_by_it(tmp_path):
    """The committed archive is how a paper-scale run outlives its machine: a new, empty store finds the run
    there, a sweep reuses it without training, and nothing the store writes lands in the archive."""
    from pglab.sweep import run_sweep

    log = tmp_path / "log"
    config = CountingConfig(log=str(log))
    trained = ResultStore(tmp_path / "old", archive=tmp_path / "archive")
    trained.put(config, 0, config.run(0), wall_s=2.0, trainer="single")
    trained.put(config, 1, config.run(1), wall_s=2.0, trainer="single")
    assert {p.name for p in trained.archive_runs()} == {trained.path(config, s).name for s in (0, 1)}
    assert trained.archive_runs() == []  # already archived: nothing copied twice

    fresh = ResultStore(tmp_path / "new", archive=tmp_path / "archive")
    back = fresh.get(config, 1)
    pd.testing.assert_frame_equal(back.episodes, config.run(1).episodes, check_dtype=False)
    assert fresh.meta(config, 1)["wall_s"] == 2.0 and fresh.meta(config, 1)["trainer"] == "single"
    log.unlink()
    sweep = run_sweep({"a": config}, [0, 1, 2], store=fresh, workers=1, progress=False)
    assert sweep.trained == 1 and calls(log) == ["2"]
    assert [r["reused"] for r in sweep.records()] == [True, True, False]
    assert fresh.path(config, 2).is_file()
    assert not (tmp_path / "archive" / "CountingConfig" / fresh.path(config, 2).name).exists()
    seeds = [meta["seed"] for _, meta in fresh.stored("CountingConfig")]
    assert seeds[0] == 2 and sorted(seeds[1:]) == [0, 1]  # its own runs first, then the archived ones
    assert ResultStore(tmp_path / "new").get(config, 0) is None  # an explicit root has no archive by default


def test_archived_runs_are_keyed_like_stored_ones_and_selected_by_class_and_time(tmp_path, monkeypatch):
    from datetime import UTC, datetime, timedelta

    config = CountingConfig(log=str(tmp_path / "log"))
    store = ResultStore(tmp_path / "store", archive=tmp_path / "archive")
    store.put(config, 0, config.run(0), wall_s=0.0)
    assert store.archive_runs("ReinforceConfig") == []
    assert store.archive_runs(since=datetime.now(UTC) + timedelta(minutes=1)) == []
    assert len(store.archive_runs("CountingConfig", since=datetime.now(UTC) - timedelta(minutes=1))) == 1
    fresh = ResultStore(tmp_path / "fresh", archive=tmp_path / "archive")
    assert fresh.get(config, 0) is not None
    monkeypatch.setattr(store_module, "code_hash", lambda module: "changed-code")
    assert fresh.get(config, 0) is None  # a code change makes an archived run unreachable, not stale
    with pytest.raises(StoreError, match="no archive folder"):
        ResultStore(tmp_path / "bare").archive_runs()


def test_unreachable_archived_runs_are_the_ones_whose_key_the_code_no_longer_computes(tmp_path, monkeypatch):
    """An archived run is reachable iff :func:`run_key` of its stored config and seed is its file's key: a
    change to a module it imports, or to a keyed library's version, strands it."""
    config = CountingConfig(log=str(tmp_path / "log"))
    store = ResultStore(tmp_path / "store", archive=tmp_path / "archive")
    for seed in (0, 1):
        store.put(config, seed, config.run(seed), wall_s=0.0)
    archived = store.archive_runs()
    assert store.unreachable_archived() == []
    monkeypatch.setattr(store_module, "code_hash", lambda module: "changed-code")
    assert store.unreachable_archived() == sorted(archived)
    monkeypatch.undo()
    monkeypatch.setattr(
        store_module, "package_versions", lambda: {name: "9.9" for name in store_module.KEYED_PACKAGES}
    )
    assert store.unreachable_archived() == sorted(archived)
    assert ResultStore(tmp_path / "bare").unreachable_archived() == []  # no archive, nothing stranded


def test_every_run_in_the_committed_archive_is_reachable_by_this_code(tmp_path):
    """`archive/` is committed so paper builds span sessions; a change to a module its runs import re-keys them
    (this happened once: a refactor of paths.py stranded 240 corridor runs). Revert the change, or retrain and
    `pglab archive --prune`."""
    from pglab.paths import project_root

    committed = ResultStore(tmp_path, archive=project_root() / "archive")
    assert len(list(committed.archive.glob("*/*.json.gz"))) > 0
    unreachable = committed.unreachable_archived()
    assert unreachable == [], f"{len(unreachable)} archived runs are unreachable, e.g. {unreachable[0]}"


def test_corrupt_archived_run_is_recomputed_but_left_for_git_to_restore(tmp_path):
    config = CountingConfig(log=str(tmp_path / "log"))
    store = ResultStore(tmp_path / "store", archive=tmp_path / "archive")
    store.put(config, 0, config.run(0), wall_s=0.0)
    (archived,) = store.archive_runs()
    archived.write_bytes(archived.read_bytes()[:40])
    fresh = ResultStore(tmp_path / "fresh", archive=tmp_path / "archive")
    with pytest.warns(UserWarning, match="ignoring corrupt archived result"):
        assert fresh.get(config, 0) is None
    assert archived.is_file()
