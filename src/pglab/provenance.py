"""Provenance: the code hash that keys stored results, package versions, commit and machine."""

from __future__ import annotations

import ast
import functools
import hashlib
import platform
import subprocess
from importlib import metadata
from pathlib import Path

from pglab.paths import project_root

#: Modules whose source does not change any number a run produces (plotting, claims, reporting, CLI).
PRESENTATION_MODULES = frozenset({"plots.py", "claims.py", "report.py", "cli.py"})

_PACKAGES = (
    "pglab",
    "numpy",
    "pandas",
    "torch",
    "gymnasium",
    "stable-baselines3",
    "sb3-contrib",
    "matplotlib",
)


#: Modules every run depends on, whatever it imports: the environments (gymnasium ids are resolved by
#: name, not import) and the experiment plumbing.
ALWAYS_HASHED = ("__init__.py", "envs/", "results.py", "seeding.py", "experiment.py", "paths.py")

_PACKAGE = Path(__file__).resolve().parent


def _module_file(module: str) -> Path | None:
    """The source file of a ``pglab...`` module name, or None if it is not part of pglab."""
    if module != "pglab" and not module.startswith("pglab."):
        return None
    if module == "pglab":
        return _PACKAGE / "__init__.py"
    relative = Path(*module.split(".")[1:])
    for candidate in (_PACKAGE / relative.with_suffix(".py"), _PACKAGE / relative / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _imported_modules(source: str, package: str) -> set[str]:
    """The pglab modules a source imports (``import pglab.x``, ``from pglab.x import y``, relative imports
    resolved against ``package``, the package the source belongs to)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parent = parts[: len(parts) - (node.level - 1)]
                base = ".".join(parent + ([base] if base else []))
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)
    return {m for m in found if _module_file(m) is not None}


def dependency_files(roots: list[str] | None = None, source: str | None = None) -> list[Path]:
    """pglab source files reached from ``roots`` (module names) and/or a ``source`` text by imports.

    Always includes :data:`ALWAYS_HASHED`; ``roots=None`` and ``source=None`` means the whole library.
    """
    if roots is None and source is None:
        return sorted(p for p in _PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)
    pending = set(roots or [])
    if source is not None:
        pending |= _imported_modules(source, "")
    seen: dict[str, Path] = {}
    while pending:
        module = pending.pop()
        path = _module_file(module)
        if path is None or module in seen:
            continue
        seen[module] = path
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        pending |= _imported_modules(path.read_text(), package) - set(seen)
    files = set(seen.values())
    for item in ALWAYS_HASHED:
        files.update(_PACKAGE.joinpath(item).rglob("*.py") if item.endswith("/") else [_PACKAGE / item])
    return sorted(p for p in files if "__pycache__" not in p.parts)


def _hash_files(files: list[Path]) -> str:
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.relative_to(_PACKAGE).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


@functools.cache
def code_hash(module: str) -> str:
    """SHA-256 of the code a config defined in ``module`` runs: that module, what it imports from pglab
    (transitively) and :data:`ALWAYS_HASHED`, never the presentation modules (plots, claims, report, cli).

    A stored run is keyed by this, so changing an algorithm or an environment retrains its runs, while
    changing a figure, or an unrelated algorithm, does not.
    """
    files = [
        p
        for p in dependency_files([module])
        if p.relative_to(_PACKAGE).as_posix() not in PRESENTATION_MODULES
    ]
    return _hash_files(files)


def notebook_code_hash(source: str) -> str:
    """SHA-256 of the pglab code a notebook source imports (presentation modules included)."""
    return _hash_files(dependency_files(source=source))


@functools.cache
def package_versions() -> dict[str, str]:
    """Installed versions of the packages that shape results, plus Python."""
    versions = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


#: What builds write into a checkout (regenerated figures and site, archived runs): changes there do not make
#: the code that produced them dirty.
BUILD_OUTPUTS = ("figures", "report", "archive")


@functools.cache
def git_commit() -> str:
    """The checkout's commit (``<sha>``, or ``<sha>-dirty`` if a tracked file outside :data:`BUILD_OUTPUTS` has
    changed), or ``unknown`` outside git."""
    root = project_root()
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            [
                "git",
                "status",
                "--porcelain",
                "--untracked-files=no",
                "--",
                ".",
                *(f":!{d}" for d in BUILD_OUTPUTS),
            ],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return f"{sha}-dirty" if dirty else sha


@functools.cache
def cpu_model() -> str:
    """The CPU's model name and core count."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    return f"{model} ({os.cpu_count()} cores)"
