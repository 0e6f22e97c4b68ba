"""The results store: keys, atomic round trips, reuse, corruption detection."""

from __future__ import annotations

import gzip
import json

import pandas as pd
import pytest
from toy_configs import CountingConfig, calls

from pglab.store import ResultStore, run_key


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
    import pglab.store as store_module

    before = run_key(a, 0)
    monkeypatch.setattr(store_module, "code_hash", lambda module: "changed-code")
    assert run_key(a, 0) != before


def test_load_or_run_reuses_stored_result(tmp_path):
    store = ResultStore(tmp_path / "store")
    config = CountingConfig(log=str(tmp_path / "log"))
    first = store.load_or_run(config, 0)
    second = store.load_or_run(config, 0)
    assert calls(config.log) == ["0"]
    pd.testing.assert_frame_equal(first.episodes, second.episodes, check_dtype=False)


@pytest.mark.parametrize("damage", ["truncate", "garbage", "tampered_payload"])
def test_corrupt_result_is_detected_and_recomputed(tmp_path, damage):
    store = ResultStore(tmp_path / "store")
    config = CountingConfig(log=str(tmp_path / "log"))
    store.load_or_run(config, 0)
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
    with pytest.warns(UserWarning, match="corrupt"):
        assert store.get(config, 0) is None
    store.load_or_run(config, 0)
    assert calls(config.log) == ["0", "0"]
    assert store.get(config, 0) is not None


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
