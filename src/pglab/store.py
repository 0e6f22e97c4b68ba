"""Results on disk: one file per (config, seed), written atomically, reused on rerun.

A run is keyed by the SHA-256 of its config (class and fields), its seed and the library's source
(:func:`pglab.provenance.code_hash`: the config's module and everything it imports from pglab, plus the
environments), so a code change can never serve a stale result. Each file is
gzip-compressed JSON holding the metadata and the run's tables, plus a checksum of the payload, so a
truncated or corrupt file is detected (and recomputed by :meth:`ResultStore.load_or_run`).
"""

from __future__ import annotations

import gzip
import hashlib
import io
import json
import os
import tempfile
import time
import warnings
import zlib
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd

from pglab.experiment import config_dict
from pglab.paths import results_root
from pglab.provenance import code_hash, git_commit, package_versions
from pglab.results import RunResult

FORMAT_VERSION = 1


def run_key(config: Any, seed: int) -> str:
    """The content hash that names a stored run."""
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    identity = {
        "config": config_dict(config),
        "seed": seed,
        "code": code_hash(type(config).__module__),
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


class ResultStore:
    """A folder of stored runs: ``<root>/<ConfigClass>/<key>.json.gz``."""

    def __init__(self, root: str | os.PathLike | None = None) -> None:
        self.root = Path(root) if root is not None else results_root()

    def path(self, config: Any, seed: int) -> Path:
        return self.root / type(config).__name__ / f"{run_key(config, seed)}.json.gz"

    def exists(self, config: Any, seed: int) -> bool:
        return self.path(config, seed).is_file()

    def check_writable(self) -> None:
        """Fail before training, not after: create and remove a probe file in the store's folder."""
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            fd, probe = tempfile.mkstemp(prefix=".probe-", dir=self.root)
            os.close(fd)
            Path(probe).unlink()
        except OSError as err:
            raise OSError(f"results folder {self.root} is not writable: {err.strerror or err}") from None

    def put(
        self, config: Any, seed: int, result: RunResult, wall_s: float, trainer: str | None = None
    ) -> Path:
        """Write one run atomically (temporary file in the same folder, then rename).

        ``trainer`` records how the run was trained: ``"single"``, ``"run_many"`` or ``"run_group"``.
        """
        payload = {
            "episodes": _frame_to_json(result.episodes),
            "tables": {name: _frame_to_json(t) for name, t in result.tables.items()},
            "scalars": {k: float(v) for k, v in result.scalars.items()},
        }
        payload_text = json.dumps(payload, sort_keys=True)
        document = {
            "format": FORMAT_VERSION,
            "meta": {
                **config_dict(config),
                "seed": seed,
                "key": run_key(config, seed),
                "code": code_hash(type(config).__module__),
                "commit": git_commit(),
                "versions": package_versions(),
                "wall_s": float(wall_s),
                "trainer": trainer,
                "finished": datetime.now(UTC).isoformat(timespec="seconds"),
            },
            "payload_sha256": hashlib.sha256(payload_text.encode()).hexdigest(),
            "payload": payload_text,
        }
        target = self.path(config, seed)
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".part", dir=target.parent)
        try:
            with (
                os.fdopen(fd, "wb") as raw,
                gzip.GzipFile(fileobj=raw, mode="wb", mtime=0, compresslevel=_GZIP_LEVEL) as gz,
            ):
                gz.write(json.dumps(document).encode())
                gz.flush()
                raw.flush()
                os.fsync(raw.fileno())
            os.replace(tmp, target)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return target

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
        """The stored run, or None if absent; a corrupt file is removed (with a warning) and None returned."""
        path = self.path(config, seed)
        if not path.is_file():
            return None
        try:
            return self._read(path)[1]
        except CorruptResult as err:
            warnings.warn(f"discarding corrupt stored result ({err}); it will be recomputed", stacklevel=2)
            path.unlink(missing_ok=True)
            return None

    def meta(self, config: Any, seed: int) -> dict[str, Any]:
        """The stored run's metadata (config, seed, versions, commit, wall time)."""
        return self._read(self.path(config, seed))[0]

    def load_or_run(self, config: Any, seed: int) -> RunResult:
        """Reuse the stored run if present and intact, otherwise train it and store it."""
        result = self.get(config, seed)
        if result is None:
            start = time.perf_counter()
            result = config.run(seed)
            self.put(config, seed, result, time.perf_counter() - start)
        return result
