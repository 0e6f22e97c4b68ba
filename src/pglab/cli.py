"""The ``pglab`` command: build the report, train and inspect stored runs, run benchmarks.

Mistakes in the command line or the environment (a bad value, an unknown name, an unwritable results
folder) are reported as one line ``pglab: error: ...`` with exit status 2; anything else is a bug and keeps
its traceback.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import datetime
import importlib
import inspect
import os
import pkgutil
import runpy
import sys
import threading
import time
import types
import typing
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from pglab import __version__
from pglab.paths import project_root

DESCRIPTION = (
    "Reproducible policy-gradient labs and paper replications: build the report, train and inspect runs."
)

EXAMPLES = """examples:
  pglab report --scale smoke --only lab01_reinforce_cartpole
  pglab run pglab.algos.reinforce:ReinforceConfig --seed 0 --set episodes=300 --set baseline=constant
  pglab sweep pglab.algos.reinforce:ReinforceConfig --seeds 0 1 2 --workers 2
  pglab show ReinforceConfig
  pglab archive ReinforceConfig --since 2026-12-20
  pglab list
  pglab bench reinforce_throughput --seconds 2
"""

#: Scalars of a batched engine's runs; an unbatched run is a batch of one whose share is its own time.
BATCH_COLUMNS = {
    "batch_runs": 1.0,
    "batch_train_wall_s": "train_wall_s",
    "amortized_train_wall_s": "train_wall_s",
}


class UserError(Exception):
    """A mistake in the command line or the environment: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage mistake raises :class:`UserError` (one line) instead of printing usage."""

    def error(self, message: str) -> typing.NoReturn:
        raise UserError(f"{message} (see `{self.prog} -h`)")


@contextmanager
def _user_input() -> Iterator[None]:
    """Turn the ValueError/TypeError of validating user input (configs, scales, env vars) into a UserError."""
    try:
        yield
    except (ValueError, TypeError) as err:
        raise UserError(str(err)) from None


def _int_at_least(low: int, what: str):
    """An argparse ``type`` for ints >= ``low``; the error names the value and what is allowed (``what``)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"expected {what}, got {value}")
        return value

    return parse


_non_negative_int = _int_at_least(0, "a non-negative integer")
_positive_int = _int_at_least(1, "a positive integer")


def _utc_time(text: str) -> datetime.datetime:
    """An argparse ``type`` for an ISO date or time (UTC unless it names a zone)."""
    try:
        moment = datetime.datetime.fromisoformat(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected an ISO date or time such as 2026-12-20 or 2026-12-20T15:00, got {text!r}"
        ) from None
    return moment if moment.tzinfo else moment.replace(tzinfo=datetime.UTC)


# ---------------------------------------------------------------------------------------------- configs


def _is_config_class(obj: Any) -> bool:
    return isinstance(obj, type) and dataclasses.is_dataclass(obj) and callable(getattr(obj, "run", None))


def _module_configs(module: types.ModuleType) -> dict[str, type]:
    """The public config classes ``module`` offers: defined in it or, for a package, in its submodules."""
    prefix = f"{module.__name__}."
    return {
        name: obj
        for name, obj in sorted(vars(module).items())
        if _is_config_class(obj)
        and not name.startswith("_")
        and (obj.__module__ == module.__name__ or obj.__module__.startswith(prefix))
    }


def config_classes() -> list[str]:
    """Every pglab config class as ``module:Class`` (what ``pglab run`` takes), by its shortest import path
    (``pglab.algos.reinforce:ReinforceConfig`` rather than the submodule that defines it)."""
    import pglab.algos

    modules = sorted(
        (info.name for info in pkgutil.walk_packages(pglab.algos.__path__, "pglab.algos.")),
        key=lambda name: (name.count("."), name),
    )
    names: dict[type, str] = {}
    for module_name in modules:
        for name, cls in _module_configs(importlib.import_module(module_name)).items():
            names.setdefault(cls, f"{module_name}:{name}")
    return sorted(names.values())


def _config_class(target: str) -> type:
    """The class named by ``module:Class``; a missing module or class is a UserError listing what exists."""
    module_name, sep, class_name = target.partition(":")
    if not (sep and module_name and class_name):
        raise UserError(
            f"config must be module:Class, e.g. pglab.algos.reinforce:ReinforceConfig, got {target!r} "
            "(`pglab list` shows them all)"
        )
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as err:
        missing = err.name or ""
        if not (module_name == missing or module_name.startswith(f"{missing}.")):
            raise  # the module exists but an import inside it is broken: a bug, keep the traceback
        raise UserError(f"no module named {module_name!r} (`pglab list` shows the config classes)") from None
    cls = getattr(module, class_name, None)
    if not _is_config_class(cls):
        raise UserError(
            f"{module_name} has no config class {class_name!r}; it has {sorted(_module_configs(module)) or 'none'}"
        )
    return cls


def _accepts_str(hint: Any) -> bool:
    """Whether a field annotation admits a plain string (``str``, ``str | None``, ``Literal['a', ...]``)."""
    if hint is str:
        return True
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        return any(_accepts_str(arg) for arg in typing.get_args(hint))
    return origin is typing.Literal and any(isinstance(arg, str) for arg in typing.get_args(hint))


def _parse_value(owner: str, name: str, text: str, hint: Any) -> Any:
    """A ``--set`` value as a Python literal; bare words are strings only for string fields."""
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError, MemoryError, RecursionError):
        if _accepts_str(hint):
            return text
        raise UserError(
            f"--set {name}={text}: {text!r} is not a Python literal for {owner}.{name}; "
            "write numbers as 3 or 1e-3, tuples as (64, 64), strings as 'text'"
        ) from None


def make_config(target: str, assignments: Sequence[str]) -> tuple[Any, str]:
    """Build ``module:Class`` with ``FIELD=VALUE`` overrides; return it with its label, e.g.
    ``ReinforceConfig(episodes=300)`` (the variant column of the output)."""
    cls = _config_class(target)
    owner = cls.__name__
    fields = [f.name for f in dataclasses.fields(cls) if f.init]
    try:
        hints = typing.get_type_hints(cls)
    except NameError:  # an annotation naming something only imported for type checking
        hints = {}
    overrides: dict[str, Any] = {}
    for item in assignments:
        name, sep, text = item.partition("=")
        if not sep or name not in fields:
            raise UserError(
                f"--set {item!r}: expected FIELD=VALUE with FIELD one of {owner}'s fields {fields}"
            )
        if name in overrides:
            raise UserError(f"--set {name} is given twice; give each field once")
        overrides[name] = _parse_value(owner, name, text, hints.get(name))
    with _user_input():
        config = cls(**overrides)
    label = f"{owner}({', '.join(f'{k}={v!r}' for k, v in overrides.items())})" if overrides else owner
    return config, label


# ---------------------------------------------------------------------------------------------- output


def _store(writable: bool = True):
    """The results store of ``PGLAB_RESULTS``; checked writable (before any training) unless only read."""
    from pglab.store import ResultStore

    with _user_input():
        store = ResultStore()
    if writable:
        store.check_writable()
    return store


def _print_runs(rows: list[dict[str, Any]], trained: int, root: Path) -> None:
    """One row per run (variant, seed, then its scalars in the order it reports them); unbatched runs get the
    batch columns of a batch of one, so a mixed table has no NaN."""
    import pandas as pd

    frame = pd.DataFrame(rows)
    for column, fill in BATCH_COLUMNS.items():
        if column in frame:
            frame[column] = frame[column].fillna(frame[fill] if fill in frame else fill)
    with pd.option_context("display.width", 200, "display.max_columns", None):
        print(frame.to_string(index=False))
    print(f"{trained} trained, {len(rows) - trained} reused from {root}")


@contextmanager
def _elapsed(desc: str) -> Iterator[None]:
    """A ticking elapsed-time line on stderr, for a config whose ``run`` has no ``progress`` hook."""
    from tqdm.auto import tqdm

    done = threading.Event()
    bar = tqdm(
        desc=desc, bar_format="{desc}: {elapsed} elapsed (this config reports no per-episode progress)"
    )

    def tick() -> None:
        while not done.wait(0.5):
            bar.refresh()

    ticker = threading.Thread(target=tick, daemon=True)
    try:
        ticker.start()
        yield
    finally:
        done.set()
        if ticker.is_alive():
            ticker.join()
        bar.close()


def _train(config: Any, seed: int, desc: str):
    """``config.run(seed)`` with per-episode progress if the config has a ``progress`` hook."""
    if "progress" in inspect.signature(config.run).parameters:
        return config.run(seed, progress=True)
    with _elapsed(desc):
        return config.run(seed)


# ---------------------------------------------------------------------------------------------- commands


def _cmd_run(args: argparse.Namespace) -> int:
    config, label = make_config(args.config, args.set)
    store = _store()
    result = store.get(config, args.seed)
    trained = result is None
    if trained:
        start = time.perf_counter()
        result = _train(config, args.seed, f"{label} seed {args.seed}")
        path = store.put(config, args.seed, result, time.perf_counter() - start, trainer="single")
        print(f"stored {path}")
    _print_runs([{"variant": label, "seed": args.seed, **result.scalars}], int(trained), store.root)
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from pglab.sweep import default_workers, run_sweep

    repeated = sorted({s for s in args.seeds if args.seeds.count(s) > 1})
    if repeated:
        raise UserError(
            f"--seeds must be distinct, got {' '.join(map(str, args.seeds))} ({repeated} repeated)"
        )
    config, label = make_config(args.config, args.set)
    if args.workers is None:
        with _user_input():
            args.workers = default_workers()
    store = _store()
    sweep = run_sweep({label: config}, args.seeds, store=store, workers=args.workers)
    rows = [{"variant": v, "seed": s, **run.scalars} for (v, s), run in sweep.runs.items()]
    _print_runs(rows, sweep.trained, store.root)
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from pglab.experiment import validate_scale
    from pglab.report import build, discover

    with _user_input():
        scale = validate_scale(args.scale)
    if args.only:
        known = [p.stem for p in discover()]
        unknown = [name for name in args.only if name not in known]
        if unknown:
            raise UserError(f"--only: unknown notebook(s) {unknown}; known: {known}")
    failed = build(scale, args.only, args.force, args.cell_timeout, args.notebook_timeout)
    return 1 if failed else 0


def _benchmarks() -> dict[str, Path]:
    return {p.stem: p for p in sorted((project_root() / "benchmarks").glob("*.py"))}


def _cmd_bench(args: argparse.Namespace) -> int:
    scripts = _benchmarks()
    if args.name not in scripts:
        raise UserError(f"unknown benchmark {args.name!r}; known: {sorted(scripts)}")
    script = str(scripts[args.name])
    saved = sys.argv
    sys.argv = [script, *args.args]  # the benchmark parses its own options
    try:
        runpy.run_path(script, run_name="__main__")
    finally:
        sys.argv = saved
    return 0


def _first_line(path: Path) -> str:
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    return doc.strip().splitlines()[0] if doc.strip() else ""


def _cmd_list(args: argparse.Namespace) -> int:
    from pglab.experiment import SCALES
    from pglab.report import discover

    root = project_root()
    print("notebooks (pglab report --only NAME):")
    for path in discover():
        print(f"  {path.stem:<32} {path.relative_to(root)}")
    print("config classes (pglab run MODULE:CLASS):")
    for name in config_classes():
        print(f"  {name}")
    print("benchmarks (pglab bench NAME [ARGS...]):")
    for name, path in _benchmarks().items():
        print(f"  {name:<32} {_first_line(path)}")
    print(f"scales (--scale or PGLAB_SCALE): {', '.join(SCALES)}")
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    import json

    store = _store(writable=False)
    config_class = args.config_class.rpartition(":")[2] if args.config_class else None
    count = 0
    for path, meta in store.stored(config_class):
        count += 1
        if meta is None:
            print(f"{path}\n  corrupt: will be recomputed by the next run that needs it")
            continue
        versions = ", ".join(f"{k} {v}" for k, v in meta["versions"].items())
        fields = ", ".join(f"{k}={json.dumps(v)}" for k, v in meta["fields"].items())
        print(
            f"{meta['class'].rpartition('.')[2]} seed {meta['seed']}  key {meta['key'][:12]}  "
            f"wall {meta['wall_s']:.1f} s  finished {meta['finished']}  trainer {meta.get('trainer') or 'not recorded'}\n"
            f"  path: {path}\n  config: {fields}\n  versions: {versions}\n  commit: {meta['commit']}"
        )
    runs = "run" if count == 1 else "runs"
    where = f"{store.root}" + (f" and the archive {store.archive}" if store.archive is not None else "")
    print(f"{count} stored {runs}{f' of {config_class}' if config_class else ''} in {where}")
    return 0


def _cmd_archive(args: argparse.Namespace) -> int:
    store = _store(writable=False)
    if args.prune:
        if args.config_class or args.since:
            raise UserError(
                "pglab archive --prune removes stranded runs and copies nothing: drop the class and --since"
            )
        removed = store.unreachable_archived()
        for path in removed:
            path.unlink()
        print(
            f"removed {len(removed)} archived run(s) this code cannot reach; commit: git add -A {store.archive}"
        )
        return 0
    config_class = args.config_class.rpartition(":")[2] if args.config_class else None
    with _user_input():
        written = store.archive_runs(config_class, since=args.since)
    megabytes = sum(path.stat().st_size for path in written) / 1e6
    runs = "run" if len(written) == 1 else "runs"
    print(
        f"archived {len(written)} {runs} ({megabytes:.1f} MB) from {store.root} into {store.archive}"
        + (f"; commit them: git add {store.archive}" if written else "")
    )
    unreachable = store.unreachable_archived()
    if unreachable:
        print(
            f"{len(unreachable)} archived run(s) cannot be reached by this code (a module they import or a "
            f"library version changed since they were trained; first: {unreachable[0]}); "
            "`pglab archive --prune` removes them"
        )
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``pglab`` argument parser (every argument has a help text)."""
    parser = _Parser(
        prog="pglab",
        description=DESCRIPTION,
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"pglab {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    report = sub.add_parser("report", help="execute notebooks and assemble the report")
    report.add_argument(
        "--scale",
        default=None,
        help="smoke, default or paper (default: $PGLAB_SCALE, else default)",
    )
    report.add_argument("--only", nargs="+", metavar="NAME", help="build only these notebooks (file stems)")
    report.add_argument("--force", action="store_true", help="execute even if nothing changed")
    report.add_argument(
        "--cell-timeout",
        type=_positive_int,
        default=None,
        metavar="SECONDS",
        help="limit per cell (default: 1800 at smoke scale, none at default and paper scale)",
    )
    report.add_argument(
        "--notebook-timeout",
        type=_positive_int,
        default=None,
        metavar="SECONDS",
        help="limit per notebook (default: 3600 at smoke scale, none at default and paper scale)",
    )
    report.set_defaults(handler=_cmd_report)

    config_help = (
        "config class as module:Class, e.g. pglab.algos.reinforce:ReinforceConfig (see `pglab list`)"
    )
    set_help = "override a config field (repeatable); VALUE is a Python literal, bare words for string fields"
    run = sub.add_parser("run", help="train one run (or reuse it) and store it")
    run.add_argument("config", help=config_help)
    run.add_argument("--seed", type=_non_negative_int, default=0, help="training seed, >= 0 (default 0)")
    run.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help=set_help)
    run.set_defaults(handler=_cmd_run)

    sweep = sub.add_parser("sweep", help="train a config over seeds (cached, parallel)")
    sweep.add_argument("config", help=config_help)
    sweep.add_argument(
        "--seeds", type=_non_negative_int, nargs="+", default=[0], help="distinct seeds, >= 0 (default 0)"
    )
    sweep.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help=set_help)
    sweep.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        help="worker processes, >= 1 (default: $PGLAB_WORKERS, else the number of cores)",
    )
    sweep.set_defaults(handler=_cmd_sweep)

    show = sub.add_parser("show", help="list stored runs: config, seed, key, path, versions, wall time")
    show.add_argument(
        "config_class", nargs="?", help="only runs of this config class (Class or module:Class)"
    )
    show.set_defaults(handler=_cmd_show)

    archive = sub.add_parser(
        "archive",
        help="copy stored runs into the committed archive (archive/), so a fresh clone reuses them",
    )
    archive.add_argument(
        "config_class", nargs="?", help="only runs of this config class (Class or module:Class)"
    )
    archive.add_argument(
        "--since",
        type=_utc_time,
        default=None,
        metavar="TIME",
        help="only runs finished at or after this ISO date or time (UTC unless it names a zone)",
    )
    archive.add_argument(
        "--prune",
        action="store_true",
        help="only remove the archived runs this code cannot reach (trained by code or library versions since changed); copies nothing",
    )
    archive.set_defaults(handler=_cmd_archive)

    listing = sub.add_parser("list", help="list notebooks, config classes, benchmarks and scales")
    listing.set_defaults(handler=_cmd_list)

    bench = sub.add_parser("bench", help="run a benchmark script from benchmarks/ with its own arguments")
    bench.add_argument("name", help="benchmark name (file stem in benchmarks/, see `pglab list`)")
    bench.add_argument(
        "args", nargs=argparse.REMAINDER, help="arguments for the benchmark (see `pglab bench NAME -h`)"
    )
    bench.set_defaults(handler=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``pglab`` command; user errors print one line and return 2."""
    from pglab.store import StoreError

    try:
        args = build_parser().parse_args(argv)
        if args.command == "report" and args.scale is None:
            from pglab.experiment import current_scale

            with _user_input():
                args.scale = current_scale()
        status = args.handler(args)
        sys.stdout.flush()  # inside the try, so a reader that already left is handled below, not at exit
        return status
    except (UserError, StoreError) as err:
        print(f"pglab: error: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            "pglab: interrupted; finished runs are kept, a rerun trains only what is missing", file=sys.stderr
        )
        return 130
    except BrokenPipeError:  # the reader left (e.g. `pglab show | head`): stop quietly, as `ls | head` does
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so the exit flush cannot fail again
        return 141  # 128 + SIGPIPE, the shell's status for a command killed by a closed pipe


if __name__ == "__main__":
    sys.exit(main())
