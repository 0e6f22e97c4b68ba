"""Results on disk: one file per (config, seed), written atomically, reused on rerun.

A run is keyed by the SHA-256 of its config (class and fields), its seed, the library's source
(:func:`pglab.provenance.code_hash`: the config's module and everything it imports from pglab, plus the
environments) and the versions of the libraries that train it (:data:`KEYED_PACKAGES`), so neither a code
change nor an upgrade can serve a stale result. Each file is gzip-compressed JSON holding the metadata and
the run's tables, plus a checksum of the payload, so a truncated or corrupt file is detected (and discarded
by :meth:`ResultStore.get`, so the run is recomputed).

A finished run is never lost: :meth:`ResultStore.check_writable` fails fast before training, and if writing
a finished run fails anyway (disk full, a read-only folder, a directory in the file's place), the run is
saved under :func:`rescue_roots` and the :class:`StoreError` says where.

Runs too long for one session survive a fresh clone through the *archive* (:func:`pglab.paths.archive_root`,
committed to git): the store reads a run there when its own folder lacks it, and :meth:`ResultStore.archive_runs`
(``pglab archive``) copies stored runs into it. Archived runs are keyed like any other, so a code or version
change makes them unreachable rather than stale.
"""

from __future__ import annotations

import gzip
import hashlib
import io
import json
import os
import tempfile
import warnings
import zlib
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd

from pglab.experiment import config_dict
from pglab.paths import archive_root, build_root, results_root
from pglab.provenance import code_hash, git_commit, package_versions
from pglab.results import RunResult

FORMAT_VERSION = 1

#: Libraries whose version is part of a run's key: an upgrade of any of them retrains instead of reusing.
KEYED_PACKAGES = ("gymnasium", "numpy", "torch", "stable-baselines3")

#: What trained a stored run (recorded in its metadata): ``config.run``, ``config.run_many`` or
#: ``type(config).run_group``.
TRAINERS = ("single", "run_many", "run_group")

#: Result files are readable by everyone (a course server's shared results folder), writable by the owner.
FILE_MODE = 0o644


def run_key(config: Any, seed: int) -> str:
    """The content hash that names a stored run."""
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    return _key(config_dict(config), seed, type(config).__module__)


def _key(config: dict[str, Any], seed: int, module: str) -> str:
    """:func:`run_key` of a config given as :func:`~pglab.experiment.config_dict` data, defined in ``module``."""
    identity = {
        "config": config,
        "seed": seed,
        "code": code_hash(module),
        "versions": {name: package_versions()[name] for name in KEYED_PACKAGES},
        "format": FORMAT_VERSION,
    }
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()


def _frame_to_json(frame: pd.DataFrame) -> dict[str, Any]:
    """Columns as plain lists (Python's float repr round-trips float64 exactly) plus their dtypes."""
    return {
        "columns": [str(c) for c in frame.columns],
        "dtypes": [str(frame[c].dtype) for c in frame.columns],
        "data": [frame[c].tolist() for c in frame.columns],
    }


def _frame_from_json(data: dict[str, Any]) -> pd.DataFrame:
    if "dtypes" not in data:  # files written before exact storage (pandas "split" JSON, 15 digits)
        return pd.read_json(io.StringIO(json.dumps(data)), orient="split", dtype=False, precise_float=True)
    columns = {
        name: pd.Series(values, dtype=dtype if dtype != "object" else None)
        for name, dtype, values in zip(data["columns"], data["dtypes"], data["data"], strict=True)
    }
    return pd.DataFrame(columns, columns=data["columns"])


#: zlib level 1: a run of 83k logged episodes compresses in 0.09 s instead of 2.95 s at gzip's default 9, for an
#: 11% larger file (measured here); results/ is a local cache, so writing speed matters more than size.
_GZIP_LEVEL = 1


class CorruptResult(Exception):
    """A stored result that cannot be read back (truncated, bad checksum, wrong format)."""


class StoreError(Exception):
    """The results folder cannot be written, or a finished run could not be stored in it (the message says
    where the run was saved instead)."""


def rescue_roots() -> list[Path]:
    """Where a finished run goes when the store cannot take it, in order: ``$TMPDIR/pglab-rescued``, then
    ``<root>/build/rescued``; each holds the store's own layout, so ``ResultStore(folder)`` reads it back."""
    return [Path(tempfile.gettempdir()) / "pglab-rescued", build_root() / "rescued"]


def _write_atomically(target: Path, data: bytes) -> None:
    """Write ``data`` to ``target`` (mode :data:`FILE_MODE`) through a temporary file in the same folder and
    a rename, so a reader never sees a partial file."""
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".part", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as raw:
            os.fchmod(raw.fileno(), FILE_MODE)
            raw.write(data)
            raw.flush()
            os.fsync(raw.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _reason(err: OSError) -> str:
    return err.strerror or str(err) or type(err).__name__


class ResultStore:
    """A folder of stored runs, ``<root>/<ConfigClass>/<key>.json.gz``, read through to an optional archive
    folder of the same layout (read-only here; written only by :meth:`archive_runs`).

    ``ResultStore()`` is the project's store: ``PGLAB_RESULTS`` (or ``results/``) over the committed
    :func:`~pglab.paths.archive_root`. An explicit ``root`` has no archive unless one is given.
    """

    def __init__(
        self, root: str | os.PathLike | None = None, archive: str | os.PathLike | None = None
    ) -> None:
        self.root = Path(root) if root is not None else results_root()
        if archive is None and root is None:
            archive = archive_root()
        self.archive = Path(archive) if archive is not None else None

    def path(self, config: Any, seed: int) -> Path:
        """Where this store writes the run (in its own folder, never the archive)."""
        return self.root / type(config).__name__ / f"{run_key(config, seed)}.json.gz"

    def _find(self, config: Any, seed: int) -> Path | None:
        """The run's file: in the store's folder, else in the archive; None if in neither."""
        path = self.path(config, seed)
        if path.is_file():
            return path
        if self.archive is not None:
            archived = self.archive / path.relative_to(self.root)
            if archived.is_file():
                return archived
        return None

    def check_writable(self) -> None:
        """Raise :class:`StoreError` naming the folder unless a file can be created (and removed) in it.

        Call it before training, so a read-only or misplaced results folder fails in a second, not after
        hours of training.
        """
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            fd, probe = tempfile.mkstemp(prefix=".probe-", dir=self.root)
            try:
                os.write(fd, b"pglab")
            finally:
                os.close(fd)
                os.unlink(probe)
        except OSError as err:
            raise StoreError(
                f"results folder {self.root} is not writable ({_reason(err)}); "
                "set PGLAB_RESULTS to a writable folder"
            ) from None

    def put(
        self, config: Any, seed: int, result: RunResult, wall_s: float, trainer: str | None = None
    ) -> Path:
        """Write one run atomically and return its path; ``trainer`` (one of :data:`TRAINERS`) is recorded.

        If the store cannot take the file, the run is saved under :func:`rescue_roots` and
        :class:`StoreError` says where (a finished run is never lost to a full disk).
        """
        if trainer is not None and trainer not in TRAINERS:
            raise ValueError(f"trainer must be one of {TRAINERS} or None, got {trainer!r}")
        payload = {
            "episodes": _frame_to_json(result.episodes),
            "tables": {name: _frame_to_json(t) for name, t in result.tables.items()},
            "scalars": {k: float(v) for k, v in result.scalars.items()},
        }
        payload_text = json.dumps(payload)  # insertion order: stored and fresh runs list scalars alike
        document = {
            "format": FORMAT_VERSION,
            "meta": {
                **config_dict(config),
                "seed": seed,
                "key": run_key(config, seed),
                "code": code_hash(type(config).__module__),
                "commit": git_commit(),
                "versions": package_versions(),
                "trainer": trainer,
                "wall_s": float(wall_s),
                "finished": datetime.now(UTC).isoformat(timespec="seconds"),
            },
            "payload_sha256": hashlib.sha256(payload_text.encode()).hexdigest(),
            "payload": payload_text,
        }
        data = gzip.compress(json.dumps(document).encode(), compresslevel=_GZIP_LEVEL, mtime=0)
        target = self.path(config, seed)
        try:
            _write_atomically(target, data)
        except OSError as err:
            problem = f"could not store {type(config).__name__} seed {seed} at {target} ({_reason(err)})"
            raise StoreError(f"{problem}; {self._rescue(target, data)}") from err
        return target

    def _rescue(self, target: Path, data: bytes) -> str:
        """Save a run the store could not take under the first usable :func:`rescue_roots`; say where."""
        relative = target.relative_to(self.root)
        failures = []
        for root in rescue_roots():
            try:
                _write_atomically(root / relative, data)
            except OSError as err:
                failures.append(f"{root}: {_reason(err)}")
                continue
            return (
                f"the finished run was saved to {root / relative}; "
                f"move it to {target} to reuse it, or read it with ResultStore({str(root)!r})"
            )
        return f"saving it elsewhere failed too ({'; '.join(failures)}), so this run is lost"

    def _read(self, path: Path) -> tuple[dict[str, Any], RunResult]:
        try:
            with gzip.open(path, "rb") as gz:
                document = json.loads(gz.read())
            payload_text = document["payload"]
            if hashlib.sha256(payload_text.encode()).hexdigest() != document["payload_sha256"]:
                raise CorruptResult(f"{path}: payload checksum mismatch")
            if document.get("format") != FORMAT_VERSION:
                raise CorruptResult(f"{path}: format {document.get('format')!r}, expected {FORMAT_VERSION}")
            payload = json.loads(payload_text)
            result = RunResult(
                episodes=_frame_from_json(payload["episodes"]),
                tables={name: _frame_from_json(t) for name, t in payload["tables"].items()},
                scalars=payload["scalars"],
            )
        except CorruptResult:
            raise
        except (OSError, EOFError, ValueError, KeyError, TypeError, zlib.error) as err:
            raise CorruptResult(f"{path}: {type(err).__name__}: {err}") from None
        return document["meta"], result

    def get(self, config: Any, seed: int) -> RunResult | None:
        """The stored (or archived) run, or None if absent. A corrupt file in the store's folder is removed
        (with a warning) and None returned; a corrupt archived file is left for git to restore, with a warning."""
        path = self._find(config, seed)
        if path is None:
            return None
        try:
            return self._read(path)[1]
        except CorruptResult as err:
            if path.is_relative_to(self.root):
                warnings.warn(
                    f"discarding corrupt stored result ({err}); it will be recomputed", stacklevel=2
                )
                path.unlink(missing_ok=True)
            else:
                warnings.warn(
                    f"ignoring corrupt archived result ({err}); it will be recomputed", stacklevel=2
                )
            return None

    def meta(self, config: Any, seed: int) -> dict[str, Any]:
        """The stored (or archived) run's metadata (config, seed, versions, commit, trainer, wall time)."""
        return self._read(self._find(config, seed) or self.path(config, seed))[0]

    def stored(
        self, config_class: str | None = None, archived: bool = True
    ) -> Iterator[tuple[Path, dict[str, Any] | None]]:
        """Every stored run's path and metadata (None if the file is corrupt), optionally of one config class
        (its name, e.g. ``ReinforceConfig``): the store's folder in path order, then (if ``archived``) the
        archive's runs that the folder lacks."""
        pattern = f"{config_class}/*.json.gz" if config_class else "*/*.json.gz"
        own = sorted(self.root.glob(pattern))
        names = {path.relative_to(self.root) for path in own}
        others = [] if self.archive is None or not archived else sorted(self.archive.glob(pattern))
        for path in own + [p for p in others if p.relative_to(self.archive) not in names]:
            try:
                yield path, self._read(path)[0]
            except CorruptResult:
                yield path, None

    def unreachable_archived(self) -> list[Path]:
        """The archived runs this code can never read: the key it computes for their config and seed is not
        theirs, because a module they import (:func:`~pglab.provenance.code_hash`) or a keyed library version
        changed since they were trained. Corrupt files are left out (``get`` reports them; git restores them)."""
        if self.archive is None:
            return []
        unreachable = []
        for path in sorted(self.archive.glob("*/*.json.gz")):
            try:
                meta = self._read(path)[0]
            except CorruptResult:
                continue
            config = {"class": meta["class"], "fields": meta["fields"]}
            if _key(config, meta["seed"], meta["class"].rpartition(".")[0]) != meta["key"]:
                unreachable.append(path)
        return unreachable

    def archive_runs(self, config_class: str | None = None, since: datetime | None = None) -> list[Path]:
        """Copy the store's runs (optionally of one config class, finished at or after ``since``) into the
        archive, skipping runs it already holds; return the archive paths written. Corrupt runs are skipped."""
        if self.archive is None:
            raise StoreError(f"the store at {self.root} has no archive folder to copy runs into")
        written = []
        for path, meta in self.stored(config_class, archived=False):
            if meta is None or (since is not None and datetime.fromisoformat(meta["finished"]) < since):
                continue
            target = self.archive / path.relative_to(self.root)
            if target.is_file():
                continue
            _write_atomically(target, path.read_bytes())  # a copy cut short leaves no partial file
            written.append(target)
        return written
