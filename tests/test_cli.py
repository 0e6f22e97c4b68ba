"""The ``pglab`` command as a user runs it (``python -m pglab`` in a subprocess): bad input and faults end
in one line and exit status 2, never a traceback, and never lose a finished run.

Faults of the results folder are real: a full disk is a 4 KiB tmpfs and a read-only folder a read-only
tmpfs, each mounted in a private mount namespace (``unshare --user --map-root-user --mount``), so even root
cannot write there and nothing outside the test sees the mount.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from toy_configs import CountingConfig, calls

import pglab
from pglab.cli import BATCH_COLUMNS, build_parser
from pglab.store import ResultStore

SRC = Path(pglab.__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent
REINFORCE = "pglab.algos.reinforce:ReinforceConfig"
PPO = "pglab.algos.ppo:PPOConfig"
TOY = "toy_configs:CountingConfig"


@pytest.fixture
def env(tmp_path) -> dict[str, str]:
    """The environment of a user's shell: this checkout's pglab, a private store and temporary folder."""
    (tmp_path / "tmp").mkdir()
    return {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(SRC), str(TESTS)]),
        "PGLAB_RESULTS": str(tmp_path / "results"),
        "TMPDIR": str(tmp_path / "tmp"),
        "OMP_NUM_THREADS": "1",
        "MPLBACKEND": "Agg",
    }


def pglab_cli(*args: str, env: dict[str, str], prefix: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*prefix, sys.executable, "-m", "pglab", *args], env=env, capture_output=True, text=True, timeout=120
    )


def assert_user_error(proc: subprocess.CompletedProcess, *fragments: str, trained: bool = False) -> str:
    """Exit status 2 and a single ``pglab: error:`` line on stderr that contains every fragment; only that
    line, unless the run ``trained`` first (then its progress output comes before)."""
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    assert [line for line in lines if "error" in line] == lines[-1:], proc.stderr
    assert lines[-1].startswith("pglab: error: ") and (trained or len(lines) == 1), proc.stderr
    for fragment in fragments:
        assert fragment in lines[-1], (fragment, lines[-1])
    return lines[-1]


def in_mount_namespace(tmpfs_options: str, folder: Path) -> tuple[str, ...]:
    """A command prefix that runs the rest with a fresh tmpfs (``tmpfs_options``) mounted on ``folder``."""
    unshare = shutil.which("unshare")
    assert unshare, "util-linux unshare is needed to mount a private tmpfs"
    folder.mkdir(parents=True, exist_ok=True)
    mount = f'mount -t tmpfs -o {tmpfs_options} tmpfs "{folder}" && exec "$@"'
    return (unshare, "--user", "--map-root-user", "--mount", "sh", "-c", mount, "sh")


# ---------------------------------------------------------------------------------- bad input, one line


@pytest.mark.parametrize(
    ("setting", "fragments"),
    [
        ("episodes=abc", ["episodes=abc", "not a Python literal"]),
        ("episodes=0", ["ReinforceConfig.episodes", ">= 1", "got 0"]),
        ("episodes=-5", ["ReinforceConfig.episodes", "got -5"]),
        ("learning_rate=1e999", ["ReinforceConfig.learning_rate", "finite", "got inf"]),
        ("gamma=1.5", ["ReinforceConfig.gamma", "[0, 1]", "got 1.5"]),
        ("sigma=0", ["ReinforceConfig.sigma", "got 0"]),
        ("hidden_sizes=(64,0)", ["ReinforceConfig.hidden_sizes", "ints >= 1", "(64, 0)"]),
        ("hidden_sizes=(64,", ["hidden_sizes=(64,", "not a Python literal"]),
        ("env_id=NoSuchEnv-v0", ["ReinforceConfig.env_id", "NoSuchEnv-v0"]),
        ("env_id=Blackjack-v1", ["Blackjack-v1"]),
        ("baseline=foo", ["ReinforceConfig.baseline", "'constant'", "got 'foo'"]),
        ("no_such_field=1", ["no_such_field=1", "'episodes'"]),
        ("episodes", ["'episodes'", "FIELD=VALUE"]),
    ],
)
def test_bad_config_value_is_one_line(env, setting, fragments):
    tiny = ["--set", "episodes=2"] if not setting.startswith("episodes") else []  # if validation let it pass
    assert_user_error(pglab_cli("run", REINFORCE, "--set", setting, *tiny, env=env), *fragments)


def test_ppo_batch_larger_than_its_rollout_is_one_line(env):
    tiny = ["--set", "total_timesteps=256"]  # if validation let it pass
    proc = pglab_cli("run", PPO, "--set", "batch_size=1000", "--set", "n_steps=128", *tiny, env=env)
    assert_user_error(proc, "batch_size", "1000")


@pytest.mark.parametrize(
    ("target", "fragments"),
    [
        ("no_such_module:Config", ["no module named 'no_such_module'"]),
        ("pglab.algos.no_such_algo:Config", ["'pglab.algos.no_such_algo'"]),
        ("pglab.algos.reinforce:NoSuchConfig", ["'NoSuchConfig'", "ReinforceConfig"]),
        ("ReinforceConfig", ["module:Class", "'ReinforceConfig'"]),
    ],
)
def test_unknown_config_is_one_line(env, target, fragments):
    assert_user_error(pglab_cli("run", target, env=env), *fragments)


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (["run", TOY, "--seed", "-1"], ["--seed", "non-negative", "-1"]),
        (["run", TOY, "--seed", "x"], ["--seed", "'x'"]),
        (["sweep", TOY, "--seeds", "0", "0"], ["--seeds", "distinct", "0 0"]),
        (["sweep", TOY, "--seeds"], ["--seeds"]),
        (["sweep", REINFORCE, "--workers", "0"], ["--workers", "positive", "0"]),
        (["sweep", REINFORCE, "--workers", "-3"], ["--workers", "-3"]),
        (["sweep", PPO, "--workers", "0"], ["--workers", "0"]),
        (["run", TOY, "--set", "log=x", "--set", "log=y"], ["log", "twice"]),
        (["report", "--only"], ["--only", "expected at least one argument"]),
        (["report", "--only", "no_such_notebook"], ["no_such_notebook", "lab01_reinforce_cartpole"]),
        (["report", "--cell-timeout", "-5"], ["--cell-timeout", "positive", "-5"]),
        (["report", "--scale", "huge"], ["'huge'", "smoke, default, paper"]),
        (["bench", "no_such_bench"], ["'no_such_bench'", "reinforce_throughput"]),
        (["no_such_command"], ["'no_such_command'"]),
        ([], ["COMMAND"]),
    ],
)
def test_bad_argument_is_one_line(env, args, fragments):
    assert_user_error(pglab_cli(*args, env=env), *fragments)


@pytest.mark.parametrize(
    ("variable", "value", "args", "fragments"),
    [
        ("PGLAB_SCALE", "huge", ["report"], ["PGLAB_SCALE", "'huge'", "smoke, default, paper"]),
        ("PGLAB_RESULTS", "", ["run", TOY, "--set", "log=LOG"], ["PGLAB_RESULTS", "''"]),
        ("PGLAB_WORKERS", "abc", ["sweep", TOY, "--set", "log=LOG"], ["PGLAB_WORKERS", "'abc'"]),
    ],
)
def test_bad_environment_variable_is_one_line_and_trains_nothing(
    env, tmp_path, variable, value, args, fragments
):
    log = tmp_path / "log"
    proc = pglab_cli(*[a.replace("LOG", str(log)) for a in args], env={**env, variable: value})
    assert_user_error(proc, *fragments)
    assert calls(log) == []


# ---------------------------------------------------------------------------------- faults of the store


def test_results_path_that_is_a_file_fails_before_training(env, tmp_path):
    Path(env["PGLAB_RESULTS"]).write_text("not a folder")
    log = tmp_path / "log"
    proc = pglab_cli("run", TOY, "--set", f"log={log}", env=env)
    assert_user_error(proc, f"results folder {env['PGLAB_RESULTS']} is not writable")
    assert calls(log) == []


def test_read_only_results_folder_fails_before_training(env, tmp_path):
    log = tmp_path / "log"
    prefix = in_mount_namespace("ro", Path(env["PGLAB_RESULTS"]))
    proc = pglab_cli("run", TOY, "--set", f"log={log}", env=env, prefix=prefix)
    assert_user_error(proc, f"results folder {env['PGLAB_RESULTS']} is not writable", "Read-only file system")
    assert calls(log) == []


def _rescued_run(line: str, config: CountingConfig, seed: int, env: dict[str, str]) -> pd.DataFrame:
    """The run the error line says it saved, read back from there; it must be the run ``config`` trains."""
    rescue_root = Path(env["TMPDIR"]) / "pglab-rescued"
    rescued = ResultStore(rescue_root)
    assert f"saved to {rescued.path(config, seed)}" in line
    back = rescued.get(config, seed)
    assert back is not None
    pd.testing.assert_frame_equal(back.episodes, config.run(seed).episodes, check_dtype=False)
    return back.episodes


def test_disk_full_after_training_rescues_the_finished_run(env, tmp_path):
    """A 4 KiB tmpfs takes the 5-byte writability probe but not the 18 KB result of 2000 episodes."""
    config = CountingConfig(log=str(tmp_path / "log"), episodes=2000)
    prefix = in_mount_namespace("size=4k", Path(env["PGLAB_RESULTS"]))
    proc = pglab_cli(
        "run", TOY, "--set", f"log={config.log}", "--set", "episodes=2000", env=env, prefix=prefix
    )
    line = assert_user_error(
        proc, "No space left on device", str(ResultStore(env["PGLAB_RESULTS"]).root), trained=True
    )
    assert calls(config.log) == ["0"]  # trained once, then the store refused the file
    _rescued_run(line, config, 0, env)


def test_directory_in_place_of_the_result_file_rescues_the_finished_run(env, tmp_path):
    config = CountingConfig(log=str(tmp_path / "log"))
    blocked = ResultStore(env["PGLAB_RESULTS"]).path(config, 3)
    (blocked / "something").mkdir(parents=True)
    proc = pglab_cli("run", TOY, "--set", f"log={config.log}", "--seed", "3", env=env)
    line = assert_user_error(proc, f"could not store CountingConfig seed 3 at {blocked}", trained=True)
    _rescued_run(line, config, 3, env)


def test_ctrl_c_during_a_run_is_one_line_and_stores_nothing(env, tmp_path):
    config = CountingConfig(log=str(tmp_path / "log"), sleep_s=60.0)
    args = ["run", TOY, "--set", f"log={config.log}", "--set", "sleep_s=60.0"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "pglab", *args], env=env, stderr=subprocess.PIPE, text=True
    )
    seen = ""
    while seen.count("elapsed") < 2:  # the elapsed time ticked: training (a 60 s sleep) is under way
        char = proc.stderr.read(1)
        assert char, f"pglab ended before training: {seen}"
        seen += char
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=30)
    stderr = seen + proc.stderr.read()  # the same buffered stream (communicate would skip its buffer)
    assert proc.returncode == 130 and "Traceback" not in stderr, stderr
    assert stderr.strip().split("\n")[-1].startswith("pglab: interrupted")
    assert not ResultStore(env["PGLAB_RESULTS"]).path(config, 0).exists()


# ---------------------------------------------------------------------------------- commands that work


def test_run_stores_then_reuses_and_show_lists_it(env, tmp_path):
    log = tmp_path / "log"
    first = pglab_cli("run", TOY, "--set", f"log={log}", "--seed", "2", env=env)
    second = pglab_cli("run", TOY, "--set", f"log={log}", "--seed", "2", env=env)
    assert first.returncode == second.returncode == 0, first.stderr + second.stderr
    assert calls(log) == ["2"]
    assert "1 trained, 0 reused" in first.stdout and "0 trained, 1 reused" in second.stdout
    assert f"CountingConfig(log='{log}')" in second.stdout  # the variant names its overrides
    assert "elapsed" in first.stderr  # no progress hook: a ticking elapsed time instead

    path = ResultStore(env["PGLAB_RESULTS"]).path(CountingConfig(log=str(log)), 2)
    assert oct(path.stat().st_mode & 0o777) == "0o644"
    meta = json.loads(gzip.decompress(path.read_bytes()))["meta"]
    shown = pglab_cli("show", "CountingConfig", env=env)
    assert shown.returncode == 0, shown.stderr
    for text in (
        f"seed 2  key {meta['key'][:12]}",
        str(path),
        "trainer single",
        f"torch {meta['versions']['torch']}",
    ):
        assert text in shown.stdout, (text, shown.stdout)
    assert f'log="{log}"' in shown.stdout
    assert "1 stored run of CountingConfig" in shown.stdout
    assert "0 stored runs of ReinforceConfig" in pglab_cli("show", "ReinforceConfig", env=env).stdout


def _header(stdout: str) -> list[str]:
    return next(line.split() for line in stdout.splitlines() if line.split()[:1] == ["variant"])


def test_fresh_reused_and_batched_runs_print_the_same_columns_without_nan(env):
    """Seed 0 trained alone, seeds 1-2 by the batched engine, then all three reused: one column order."""
    small = ["--set", "episodes=2", "--set", "test_episodes=1"]
    single = pglab_cli("run", REINFORCE, *small, env=env)
    assert single.returncode == 0, single.stderr
    assert "REINFORCE seed 0" in single.stderr  # the algorithm's per-episode progress bar
    mixed = pglab_cli("sweep", REINFORCE, "--seeds", "0", "1", "2", "--workers", "1", *small, env=env)
    reused = pglab_cli("sweep", REINFORCE, "--seeds", "0", "1", "2", "--workers", "1", *small, env=env)
    assert mixed.returncode == reused.returncode == 0, mixed.stderr + reused.stderr
    assert "2 trained, 1 reused" in mixed.stdout and "0 trained, 3 reused" in reused.stdout
    assert _header(mixed.stdout) == _header(reused.stdout)
    assert _header(mixed.stdout)[:3] == ["variant", "seed", "test_mean_return"]
    assert _header(single.stdout) == [c for c in _header(mixed.stdout) if c not in BATCH_COLUMNS]
    assert "NaN" not in mixed.stdout and "NaN" not in reused.stdout
    assert "ReinforceConfig(episodes=2, test_episodes=1)" in reused.stdout


def test_bench_passes_its_arguments_to_the_script(env):
    proc = pglab_cli("bench", "reinforce_throughput", "--help", env=env)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("usage: reinforce_throughput.py [-h] [--seconds SECONDS]")


def test_list_names_notebooks_configs_benchmarks_and_scales(env):
    proc = pglab_cli("list", env=env)
    assert proc.returncode == 0, proc.stderr
    for text in ("lab01_reinforce_cartpole", REINFORCE, PPO, "reinforce_throughput", "smoke, default, paper"):
        assert text in proc.stdout


def test_version_and_description_without_markup(env):
    version = pglab_cli("--version", env=env)
    assert (version.returncode, version.stdout.strip()) == (0, f"pglab {pglab.__version__}")
    helped = pglab_cli("-h", env=env)
    assert helped.returncode == 0 and "``" not in helped.stdout and ":class:" not in helped.stdout
    assert helped.stdout.startswith("usage: pglab ")


def test_every_argument_has_a_help_text():
    def walk(parser: argparse.ArgumentParser):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                yield from action._choices_actions
                for sub in action.choices.values():
                    yield from walk(sub)
            else:
                yield action

    missing = [a.dest for a in walk(build_parser()) if not a.help or a.help == argparse.SUPPRESS]
    assert missing == []


def test_show_piped_into_a_reader_that_leaves_early_ends_quietly(env, tmp_path):
    """`pglab show | head -1`: the closed pipe ends the command with status 141 and no traceback.

    The reader's end is closed before the command starts, so every write meets a closed pipe (a reader that
    reads one line first races the writer: a short listing fits in the pipe buffer and is written whole).
    """
    log = tmp_path / "log"
    for seed in range(3):
        assert pglab_cli("run", TOY, "--set", f"log={log}", "--seed", str(seed), env=env).returncode == 0
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader has left
    try:
        show = subprocess.run(
            [sys.executable, "-m", "pglab", "show", "CountingConfig"],
            env=env,
            stdout=write_end,
            stderr=subprocess.PIPE,
            timeout=120,
        )
    finally:
        os.close(write_end)
    assert show.returncode == 141, show.stderr.decode()
    assert show.stderr.decode() == ""


def test_archive_names_and_prunes_the_runs_this_code_cannot_reach(env, tmp_path):
    log = tmp_path / "log"
    assert pglab_cli("run", TOY, "--set", f"log={log}", "--seed", "4", env=env).returncode == 0
    assert pglab_cli("archive", env=env).returncode == 0
    (archived,) = Path(env["PGLAB_ARCHIVE"]).glob("*/*.json.gz")
    document = json.loads(gzip.decompress(archived.read_bytes()))
    document["meta"]["fields"]["log"] += "-as-an-older-config"  # the key on file is no longer this config's
    archived.write_bytes(gzip.compress(json.dumps(document).encode()))
    warned = pglab_cli("archive", env=env)
    assert warned.returncode == 0 and "1 archived run(s) cannot be reached" in warned.stdout, warned.stdout
    assert archived.is_file()
    pruned = pglab_cli("archive", "--prune", env=env)
    assert pruned.returncode == 0 and "removed 1 archived run(s)" in pruned.stdout, pruned.stdout
    assert not archived.exists()
    mixed = pglab_cli("archive", "--prune", "--since", "2000-01-01", env=env)
    assert mixed.returncode == 2 and mixed.stderr.count("\n") == 1 and "copies nothing" in mixed.stderr


def test_archive_carries_a_run_to_a_fresh_store_and_rejects_a_bad_time(env, tmp_path):
    log = tmp_path / "log"
    assert pglab_cli("run", TOY, "--set", f"log={log}", "--seed", "4", env=env).returncode == 0
    archived = pglab_cli("archive", "CountingConfig", "--since", "2000-01-01", env=env)
    assert archived.returncode == 0, archived.stderr
    assert "archived 1 run" in archived.stdout and f"git add {env['PGLAB_ARCHIVE']}" in archived.stdout
    assert "archived 0 runs" in pglab_cli("archive", env=env).stdout

    fresh = {**env, "PGLAB_RESULTS": str(tmp_path / "fresh")}  # a new clone: empty results, same archive
    rerun = pglab_cli("run", TOY, "--set", f"log={log}", "--seed", "4", env=fresh)
    assert rerun.returncode == 0 and "0 trained, 1 reused" in rerun.stdout, rerun.stderr
    assert calls(log) == ["4"]
    shown = pglab_cli("show", env=fresh).stdout
    assert env["PGLAB_ARCHIVE"] in shown and "1 stored run in" in shown
    assert_user_error(pglab_cli("archive", "--since", "yesterday", env=env), "'yesterday'", "ISO date")
