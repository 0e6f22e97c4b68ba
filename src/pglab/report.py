"""``pglab report``: execute every notebook headlessly and build the report site.

Each notebook in ``labs/`` and ``replications/`` (jupytext percent ``.py`` sources) runs in its own
subprocess with nbclient (an explicit kernel, a per-cell timeout, an overall wall-clock limit, the
notebook's folder as working directory). The committed ``manifest.json`` of the report records each
notebook's content hash (its source, the scale, the library source and package versions) behind the
committed figures, so a notebook that is unchanged is not executed again, even on a fresh clone.

The site (``index.html``, a page per notebook rendered by nbconvert with its claims table first, the
figures it shows, and ``README.md`` for GitHub) references only files inside its own folder. ``default``
writes ``report/``, ``paper`` writes ``report/paper/``; ``smoke`` writes only under ``build/smoke/``.
"""

from __future__ import annotations

import argparse
import filecmp
import functools
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

from pglab.claims import CHECK_VERDICTS, KINDS, REPRODUCTION_VERDICTS, VERDICTS
from pglab.experiment import figure_dir, validate_scale
from pglab.paths import build_root, project_root
from pglab.provenance import cpu_model, git_commit, notebook_code_hash, package_versions

NOTEBOOK_FOLDERS = ("labs", "replications")
KERNEL_NAME = os.environ.get("PGLAB_KERNEL", "pglab")
"""The Jupyter kernel the report executes notebooks with (registered by ``make setup``)."""
TEMPLATES = Path(__file__).parent / "templates" / "report"
MANIFEST = "manifest.json"
CLAIM_FIELDS = ("id", "source", "statement", "expected", "measured", "verdict")
OPTIONAL_CLAIM_FIELDS = ("n", "rule", "interval", "figure")
SCALE_NOTES = {
    "smoke": "CI smoke budgets; numbers are not meaningful.",
    "default": "budgets chosen so every claim can be checked on one machine (some at the source's own protocol).",
    "paper": "the source documents' own protocols.",
}


@dataclass
class NotebookRun:
    """The outcome of one notebook in a report build."""

    name: str
    path: Path
    status: str = "pending"  # "executed", "cached", "failed", "stale" or "not built"
    seconds: float = 0.0
    error: str = ""
    title: str = ""
    intro: str = ""
    discussion: str = ""
    figures: list[Path] = field(default_factory=list)
    claims: list[dict[str, Any]] = field(default_factory=list)


def discover(root: Path | None = None) -> list[Path]:
    """The notebook sources: ``labs/*.py`` and ``replications/*.py`` with a jupytext header."""
    root = root or project_root()
    found = []
    for folder in NOTEBOOK_FOLDERS:
        for path in sorted((root / folder).glob("*.py")):
            if "jupytext:" in path.read_text()[:2000]:
                found.append(path)
    return found


def content_hash(path: Path, scale: str) -> str:
    """What decides whether a notebook must run again."""
    digest = hashlib.sha256()
    for part in (
        path.read_bytes(),
        scale.encode(),
        notebook_code_hash(path.read_text()).encode(),
        json.dumps(package_versions(), sort_keys=True).encode(),
    ):
        digest.update(part)
        digest.update(b"\0")
    return digest.hexdigest()


def site_hash() -> str:
    """What decides whether the pages must be rendered again: this module, its templates, nbconvert."""
    digest = hashlib.sha256(Path(__file__).read_bytes())
    for path in sorted(TEMPLATES.iterdir()):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    digest.update(metadata.version("nbconvert").encode())
    return digest.hexdigest()


def _executed_path(name: str, scale: str) -> Path:
    return build_root() / scale / "notebooks" / f"{name}.ipynb"


def _figures_written(folder: Path, seen: dict[Path, int]) -> list[str]:
    """Stems of the PNGs in ``folder`` written since ``seen`` (updated in place)."""
    written = []
    for png in sorted(folder.glob("*.png")):
        stamp = png.stat().st_mtime_ns
        if seen.get(png) != stamp:
            seen[png] = stamp
            written.append(png.stem)
    return written


#: (per-cell, per-notebook) limits in seconds when none is given. Smoke scale (CI) guards against a hung
#: notebook; default and paper builds train for as long as their protocol needs (a paper build takes hours,
#: and a run killed mid-training is lost), so they have no limit.
TIMEOUTS: dict[str, tuple[int | None, int | None]] = {
    "smoke": (1800, 3600),
    "default": (None, None),
    "paper": (None, None),
}


#: A running notebook's progress (its newest tqdm bar, and each code cell that ran this long) is echoed at most
#: this often, in seconds: a paper build's cell can train for hours, and its bars live inside the notebook.
PROGRESS_EVERY_S = 60.0
PROGRESS_PREFIX = "[pglab report] "
_TQDM_LINE = re.compile(r"\[\d+:\d\d")  # tqdm's "[elapsed<remaining" or "[elapsed, rate" bracket


class ProgressEcho:
    """Echo a notebook's progress through ``write``: its newest tqdm line from the text it streams to stderr,
    at most once every ``every_s`` (the first one at once), prefixed with the notebook's name."""

    def __init__(self, name: str, every_s: float, write=None, clock=time.monotonic) -> None:
        self.name, self.every_s, self.clock = name, every_s, clock
        self.write = write or (lambda line: print(line, file=sys.stderr, flush=True))
        self._last = -float("inf")

    def feed(self, text: str) -> None:
        """Take a chunk of a cell's stderr (tqdm redraws a bar after ``\\r``)."""
        bars = [part.strip() for part in re.split(r"[\r\n]", text) if _TQDM_LINE.search(part)]
        if bars and self.clock() - self._last >= self.every_s:
            self._last = self.clock()
            self.write(f"{PROGRESS_PREFIX}{self.name}: {bars[-1]}")

    def cell_done(self, index: int, source: str, seconds: float) -> None:
        """Report a code cell that ran at least ``every_s``."""
        if seconds >= self.every_s:
            head = source.strip().splitlines()[0][:60] if source.strip() else ""
            self.write(f"{PROGRESS_PREFIX}{self.name}: cell {index} (`{head}`) done in {seconds:.0f} s")


def execute_notebook(
    path: Path,
    scale: str,
    output: Path,
    cell_timeout: int | None,
    kernel: str = KERNEL_NAME,
    progress_every: float = PROGRESS_EVERY_S,
) -> None:
    """Run one notebook in this process (called in a subprocess by :func:`build`).

    Each code cell's metadata records the figures it wrote (``pglab.figures``), so the page shows them
    inline. Progress goes to stderr as :class:`ProgressEcho` lines; the stored outputs keep only the final
    state of each progress bar (nbclient's ``coalesce_streams``). Raises SystemExit(1) with a message naming
    the notebook and the failing cell.
    """
    import jupytext
    import nbformat
    from jupyter_client.kernelspec import NoSuchKernel
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError

    os.environ["PGLAB_SCALE"] = scale
    nb = jupytext.read(path)
    figures = figure_dir(path.stem, scale)
    seen: dict[Path, int] = {}
    _figures_written(figures, seen)
    echo = ProgressEcho(path.stem, progress_every)
    started = {}

    def note_start(cell_index, **_) -> None:
        started[cell_index] = time.monotonic()

    def record_figures(cell, cell_index, **_) -> None:
        written = _figures_written(figures, seen)
        if written:
            cell.metadata.setdefault("pglab", {})["figures"] = written
        echo.cell_done(cell_index, cell.source, time.monotonic() - started.get(cell_index, time.monotonic()))

    class EchoingClient(NotebookClient):
        def process_message(self, msg, cell, cell_index):
            if msg["msg_type"] == "stream" and msg["content"].get("name") == "stderr":
                echo.feed(msg["content"].get("text", ""))
            return super().process_message(msg, cell, cell_index)

    client = EchoingClient(
        nb,
        kernel_name=kernel,
        timeout=cell_timeout,
        startup_timeout=120,
        resources={"metadata": {"path": str(path.parent)}},
        on_cell_start=note_start,
        on_cell_executed=record_figures,
        coalesce_streams=True,  # a cell's stored stderr keeps each tqdm bar's last redraw, not every one
    )
    output.parent.mkdir(parents=True, exist_ok=True)
    try:
        client.execute()
    except NoSuchKernel:
        raise SystemExit(
            f"{path.name}: Jupyter kernel {kernel!r} is not installed; run `make setup`"
        ) from None
    except (CellExecutionError, CellTimeoutError) as err:
        failing = next(
            (
                i
                for i, c in enumerate(nb.cells)
                if c.cell_type == "code"
                and any(o.get("output_type") == "error" for o in c.get("outputs", []))
            ),
            None,
        )
        if isinstance(err, CellTimeoutError):
            failing = next(
                (
                    i
                    for i, c in reversed(list(enumerate(nb.cells)))
                    if c.cell_type == "code" and c.get("execution_count")
                ),
                failing,
            )
        nbformat.write(nb, output)
        where = "an unknown cell"
        if failing is not None:
            head = nb.cells[failing].source.strip().splitlines()[0][:80]
            where = f"cell {failing} (`{head}`)"
        lines = re.sub(r"\x1b\[[0-9;]*m", "", str(err)).strip().splitlines()
        summary = next((line for line in reversed(lines) if line.strip()), type(err).__name__)
        if isinstance(err, CellTimeoutError):
            summary = f"it ran past the per-cell limit of {cell_timeout} s (--cell-timeout)"
        raise SystemExit(f"{path.name} failed in {where}: {summary}") from None
    nbformat.write(nb, output)


def _markdown_cells(path: Path) -> list[str]:
    import jupytext

    return [c.source for c in jupytext.read(path).cells if c.cell_type == "markdown"]


def _describe(run: NotebookRun) -> None:
    """Title and intro (first markdown cell) and the ``## Discussion`` cell of a notebook source."""
    cells = _markdown_cells(run.path)
    run.title = run.name
    if cells:
        lines = cells[0].strip().splitlines()
        if lines and lines[0].startswith("#"):
            run.title = lines[0].lstrip("# ").strip()
        run.intro = "\n".join(lines[1:]).strip()
    run.discussion = next((c.strip() for c in cells if c.lstrip().lower().startswith("## discussion")), "")
    if run.discussion:
        run.discussion = "\n".join(run.discussion.splitlines()[1:]).strip()


def read_claim_records(path: Path) -> list[dict[str, Any]]:
    """The claims of a ``claims.json`` as dicts with every schema key, read defensively.

    Files written before claims had a ``kind`` count as reproductions; a missing ``n``, ``rule``,
    ``interval`` or ``figure`` is ``None``.
    """
    data = json.loads(path.read_text())
    if not isinstance(data, list) or not all(isinstance(item, dict) for item in data):
        raise ValueError(f"{path}: claims.json must hold a JSON list of objects, got {type(data).__name__}")
    records = []
    for item in data:
        missing = [key for key in CLAIM_FIELDS if key not in item]
        if missing:
            raise ValueError(f"{path}: claim {item.get('id')!r} lacks {missing}; required: {CLAIM_FIELDS}")
        record = {key: item[key] for key in CLAIM_FIELDS}
        record["kind"] = item.get("kind") or "reproduction"
        record.update({key: item.get(key) for key in OPTIONAL_CLAIM_FIELDS})
        if record["kind"] not in KINDS:
            raise ValueError(f"{path}: claim {record['id']!r} has kind {record['kind']!r}; allowed: {KINDS}")
        allowed = VERDICTS[record["kind"]]
        if record["verdict"] not in allowed:
            raise ValueError(
                f"{path}: claim {record['id']!r} of kind {record['kind']!r} has verdict "
                f"{record['verdict']!r}; allowed: {allowed}"
            )
        records.append(record)
    return records


def tally(claims: list[dict[str, Any]]) -> tuple[dict[str, int], dict[str, int]]:
    """Verdict counts of the reproductions and of the checks, apart."""
    counts = Counter((c["kind"] == "check", c["verdict"]) for c in claims)
    return (
        {v: counts[False, v] for v in REPRODUCTION_VERDICTS},
        {v: counts[True, v] for v in CHECK_VERDICTS},
    )


def github_slug(heading: str, taken: Counter | None = None) -> str:
    """The anchor GitHub gives a markdown heading: lower case, punctuation dropped, spaces to hyphens;
    a repeated heading gets ``-1``, ``-2``, ... (counted in ``taken``)."""
    slug = re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")
    if taken is None:
        return slug
    unique = f"{slug}-{taken[slug]}" if taken[slug] else slug
    taken[slug] += 1
    return unique


def _value(value: Any) -> str:
    """A claim field as display text (``None`` as an empty cell)."""
    if value is None:
        return ""
    return value if isinstance(value, str) else json.dumps(value, ensure_ascii=False)


def build(
    scale: str = "default",
    only: list[str] | None = None,
    force: bool = False,
    cell_timeout: int | None = None,
    notebook_timeout: int | None = None,
    quiet: bool = False,
    progress_every: float = PROGRESS_EVERY_S,
) -> int:
    """Execute the notebooks that changed and write the site; return the number of failed notebooks.

    ``cell_timeout`` / ``notebook_timeout`` (seconds) default to the scale's :data:`TIMEOUTS`. A running
    notebook's progress is printed at most every ``progress_every`` seconds (:class:`ProgressEcho`).

    ``only`` limits execution to those notebooks; the report still lists every notebook, marking the
    others ``cached`` (up to date), ``stale`` (outputs from older code or another scale's run) or ``not built``.
    With nothing changed (every notebook matches the manifest, the site code too) nothing is written.
    """
    scale = validate_scale(scale)
    cell_timeout = cell_timeout or TIMEOUTS[scale][0]
    notebook_timeout = notebook_timeout or TIMEOUTS[scale][1]
    started = time.perf_counter()
    paths = discover()
    if only:
        unknown = sorted(set(only) - {p.stem for p in paths})
        if unknown:
            raise ValueError(f"unknown notebook(s) {unknown}; known: {[p.stem for p in paths]}")
    selected = set(only) if only else {p.stem for p in paths}
    out = report_dir(scale)
    manifest = _read_manifest(out / MANIFEST)
    recorded = manifest.get("notebooks", {})
    runs = []
    env = {**os.environ, "PGLAB_SCALE": scale, "PGLAB_ROOT": str(project_root())}
    for path in paths:
        run = NotebookRun(path.stem, path)
        key = content_hash(path, scale)
        entry = recorded.get(run.name, {})
        claims_file = figure_dir(run.name, scale) / "claims.json"
        if entry.get("hash") == key and claims_file.is_file() and not (force and run.name in selected):
            run.status, run.seconds = "cached", entry.get("seconds", 0.0)
        elif run.name not in selected:
            run.status = "stale" if claims_file.is_file() else "not built"
        else:
            _execute(run, scale, cell_timeout, notebook_timeout, env, quiet, progress_every)
            if run.status == "executed":
                recorded[run.name] = {"hash": key, "seconds": round(run.seconds, 1)}
            else:
                recorded.pop(run.name, None)
        runs.append(run)
    site = site_hash()
    pages_present = all((out / f"{run.name}.html").is_file() for run in runs)
    if (
        not force
        and all(run.status == "cached" for run in runs)
        and manifest.get("site") == site
        and pages_present
    ):
        if not quiet:
            print(
                f"[pglab report] nothing changed: all {len(runs)} notebooks match {out / MANIFEST}; "
                f"{out} is up to date ({time.perf_counter() - started:.1f} s)",
                flush=True,
            )
        return 0
    for run in runs:
        _describe(run)
        claims_file = figure_dir(run.name, scale) / "claims.json"
        if claims_file.is_file() and run.status != "failed":
            run.claims = read_claim_records(claims_file)
        run.figures = sorted(figure_dir(run.name, scale).glob("*.png"))
    kept = write_site(runs, scale, time.perf_counter() - started, rerender=manifest.get("site") != site)
    manifest = {
        "scale": scale,
        "site": site if not kept else manifest.get("site"),
        "notebooks": {name: recorded[name] for name in sorted(recorded)},
    }
    _write_atomic(out / MANIFEST, json.dumps(manifest, indent=2) + "\n")
    failed = sum(r.status == "failed" for r in runs)
    if not quiet:
        if kept:
            print(
                f"[pglab report] kept the pages of {kept} from older site code: their executed notebooks "
                f"are not in {build_root()}; `--force --only {' '.join(kept)}` renders them anew",
                flush=True,
            )
        print(f"[pglab report] wrote {out}; {failed} notebook(s) failed", flush=True)
    return failed


def _run_echoing(cmd: list[str], env, timeout: int | None, quiet: bool) -> tuple[int | None, str]:
    """Run ``cmd``, printing its :data:`PROGRESS_PREFIX` stderr lines as they come (unless ``quiet``); return
    its exit status (None if it ran past ``timeout`` and was killed) and its last other stderr line."""
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    others: list[str] = []

    def read() -> None:
        for line in proc.stderr:
            if line.startswith(PROGRESS_PREFIX):
                if not quiet:
                    print(line.rstrip(), flush=True)
            elif line.strip():
                others.append(line.strip())

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        status = proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        status = None
    reader.join()
    return status, (others or ["no output"])[-1]


def _execute(
    run: NotebookRun,
    scale: str,
    cell_timeout: int | None,
    notebook_timeout: int | None,
    env,
    quiet: bool,
    progress_every: float = PROGRESS_EVERY_S,
) -> None:
    """Execute one notebook in a subprocess, echoing its progress, and set its status, time and error."""
    if not quiet:
        source = run.path.relative_to(project_root())
        print(f"[pglab report] executing {source} at scale {scale} ...", flush=True)
    t0 = time.perf_counter()
    cmd = [
        sys.executable,
        "-m",
        "pglab.report",
        "--execute-one",
        str(run.path),
        "--scale",
        scale,
        "--output",
        str(_executed_path(run.name, scale)),
        "--progress-every",
        str(progress_every),
        *(["--cell-timeout", str(cell_timeout)] if cell_timeout else []),
    ]
    status, message = _run_echoing(cmd, env, notebook_timeout, quiet)
    ok = status == 0
    if status is None:
        message = f"{run.path.name} exceeded the overall limit of {notebook_timeout} s"
    run.seconds = time.perf_counter() - t0
    if ok:
        run.status = "executed"
    else:
        run.status, run.error = "failed", message
        print(f"[pglab report] FAILED {message}", file=sys.stderr, flush=True)
    if not quiet:
        print(f"[pglab report] {run.name}: {run.status} in {run.seconds:.1f} s", flush=True)


def _read_manifest(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text()) if path.is_file() else {}


def _write_atomic(target: Path, text: str) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=target.parent)
    with os.fdopen(fd, "w") as handle:
        handle.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, target)


def _write_if_changed(target: Path, content: str | bytes) -> None:
    """Write ``target`` only when its content differs (keeps unchanged files untouched)."""
    data = content.encode() if isinstance(content, str) else content
    if not (target.is_file() and target.read_bytes() == data):
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)


def report_dir(scale: str) -> Path:
    """``report/`` for the default scale, ``report/paper/`` for paper scale, under ``build/`` for smoke."""
    return {
        "smoke": build_root() / "smoke" / "report",
        "default": project_root() / "report",
        "paper": project_root() / "report" / "paper",
    }[validate_scale(scale)]


def _copy_figures(run: NotebookRun, out: Path) -> dict[str, str]:
    """Copy a notebook's PNGs into ``<out>/figures/<notebook>/``; return stem -> site-relative path."""
    target = out / "figures" / run.name
    target.mkdir(parents=True, exist_ok=True)
    for old in target.glob("*.png"):
        if old.name not in {png.name for png in run.figures}:
            old.unlink()
    for png in run.figures:
        copy = target / png.name
        if not (copy.is_file() and filecmp.cmp(png, copy, shallow=False)):
            shutil.copyfile(png, copy)
    return {png.stem: f"figures/{run.name}/{png.name}" for png in run.figures}


def _notebook_context(run: NotebookRun, figure_src: dict[str, str]) -> dict[str, Any]:
    verdicts = Counter(c["verdict"] for c in run.claims)
    counts = {v: verdicts[v] for v in dict.fromkeys(REPRODUCTION_VERDICTS + CHECK_VERDICTS) if verdicts[v]}
    claims = [
        {
            **{key: _value(c[key]) for key in (*CLAIM_FIELDS, "kind", "n", "rule", "interval")},
            "verdict": c["verdict"],
            "figure_href": f"#fig-{c['figure']}" if c["figure"] in figure_src else None,
        }
        for c in run.claims
    ]
    return {
        "name": run.name,
        "title": run.title,
        "source": run.path.relative_to(project_root()).as_posix(),
        "page": f"{run.name}.html",
        "status": run.status,
        "seconds": run.seconds,
        "error": run.error,
        "counts": counts,
        "claims": claims,
    }


def write_site(runs: list[NotebookRun], scale: str, seconds: float, rerender: bool = False) -> list[str]:
    """Write the landing page, the notebook pages, the figures they show and ``README.md``.

    A notebook's page is rendered when it ran in this build, when it is missing, or when ``rerender``
    (the site code changed) and its executed notebook is at hand; otherwise the existing page is kept.
    Returns the names of the pages kept although ``rerender`` asked for new ones.
    """
    out = report_dir(scale)
    out.mkdir(parents=True, exist_ok=True)
    reproductions, checks = tally([c for run in runs for c in run.claims])
    figure_src = {run.name: _copy_figures(run, out) for run in runs}
    site = {
        "scale": scale,
        "scale_note": SCALE_NOTES[scale],
        "reproductions": reproductions,
        "checks": checks,
        "failed": sum(r.status == "failed" for r in runs),
        "notebooks": [_notebook_context(run, figure_src[run.name]) for run in runs],
        "paper": "paper/index.html"
        if scale == "default" and (out / "paper" / "index.html").is_file()
        else None,
        "provenance": {
            "commit": git_commit(),
            "scale": scale,
            "built": f"{datetime.now(UTC).isoformat(timespec='seconds')} in {seconds:.0f} s",
            "CPU": cpu_model(),
            "packages": ", ".join(f"{k} {v}" for k, v in package_versions().items()),
        },
    }
    kept = []
    exporter = None
    for run, context in zip(runs, site["notebooks"], strict=True):
        page, executed = out / context["page"], _executed_path(run.name, scale)
        if page.is_file() and not (run.status in ("executed", "failed") or rerender):
            continue
        if page.is_file() and not executed.is_file():
            kept.append(run.name)
            continue
        exporter = exporter or _notebook_exporter()
        _write_notebook_page(exporter, run, site, context, figure_src[run.name], out)
    if exporter is not None:
        _write_if_changed(out / "assets" / "jupyterlab.css", _jupyterlab_css(exporter))
    _write_if_changed(out / "assets" / "site.css", (TEMPLATES / "site.css").read_text())
    (out / "index.html").write_text(_templates().get_template("index.html.j2").render(site=site))
    (out / "README.md").write_text(_readme(runs, site, figure_src))
    return kept


def _notebook_exporter():
    """nbconvert's HTML exporter with the site's template; output images become files, not base64."""
    from nbconvert import HTMLExporter
    from nbconvert.preprocessors import ExtractOutputPreprocessor

    exporter = HTMLExporter(
        template_file="notebook.html.j2",
        extra_template_paths=[str(TEMPLATES)],
        exclude_input_prompt=True,
        exclude_output_prompt=True,
    )
    exporter.register_preprocessor(ExtractOutputPreprocessor, enabled=True)
    return exporter


def _jupyterlab_css(exporter) -> str:
    """JupyterLab's light theme and nbconvert's code highlighting, shared by every notebook page."""
    from jupyterlab_pygments import JupyterStyle
    from pygments.formatters import HtmlFormatter

    loader, env = exporter.environment.loader, exporter.environment
    parts = [loader.get_source(env, f"static/{name}")[0] for name in ("index.css", "theme-light.css")]
    return "\n".join([*parts, HtmlFormatter(style=JupyterStyle).get_style_defs(".highlight")])


def _write_notebook_page(exporter, run, site, context, figure_src: dict[str, str], out: Path) -> None:
    """Render the executed notebook (or, without one, just its claims) with its figures inline."""
    import nbformat

    executed = _executed_path(run.name, site["scale"])
    nb = nbformat.read(executed, as_version=4) if executed.is_file() else nbformat.v4.new_notebook()
    nb.metadata["title"] = run.title
    placed = set()
    for cell in nb.cells:
        for stem in cell.get("metadata", {}).get("pglab", {}).get("figures", []):
            if stem in figure_src and stem not in placed:
                placed.add(stem)
                html = _figure_html(stem, figure_src[stem])
                cell.outputs.append(nbformat.v4.new_output("display_data", data={"text/html": html}))
    extra = [
        {"stem": stem, "src": src, "anchor": f"fig-{stem}"}
        for stem, src in figure_src.items()
        if stem not in placed
    ]
    resources = {
        "output_files_dir": f"outputs/{run.name}",
        "pglab": {"site": site, "notebook": context, "extra_figures": extra, "executed": executed.is_file()},
    }
    html, resources = exporter.from_notebook_node(nb, resources=resources)
    for name, data in resources.get("outputs", {}).items():
        _write_if_changed(out / name, data)
    (out / context["page"]).write_text(html)


@functools.cache
def _templates():
    """The site's Jinja2 templates (HTML-escaped)."""
    import jinja2

    return jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), autoescape=True)


def _figure_html(stem: str, src: str) -> str:
    """A figure element (anchor ``fig-<stem>``, what claims link to) for a notebook cell's output."""
    macros = _templates().get_template("site.html.j2").module
    return str(macros.figure({"stem": stem, "src": src, "anchor": f"fig-{stem}"}))


def _cell(value: Any) -> str:
    return _value(value).replace("|", "\\|").replace("\n", " ")


def _readme(runs: list[NotebookRun], site: dict[str, Any], figure_src: dict[str, dict[str, str]]) -> str:
    """``README.md`` for GitHub: tallies, a section per notebook (claims, figures, discussion), provenance.

    Links point at the anchors GitHub derives from the headings (:func:`github_slug`).
    """
    taken: Counter = Counter()
    anchors = {run.name: github_slug(run.name, taken) for run in runs}
    provenance_anchor = github_slug("Provenance", taken)

    def chips(counts: dict[str, int]) -> str:
        return ", ".join(f"**{n} {verdict}**" for verdict, n in counts.items())

    lines = [
        "# pglab report",
        "",
        f"Regenerated by `pglab report --scale {site['scale']}` (`make report`). Scale **{site['scale']}**: "
        f"{site['scale_note']} The web version is [index.html](index.html) (a page per notebook).",
        "",
        f"Reproductions: {chips(site['reproductions'])}.",
        "",
        f"Checks: {chips(site['checks'])}.",
        "",
        f"{len(runs)} notebooks ({site['failed']} failed); [provenance](#{provenance_anchor}).",
        "",
        "| notebook | status | time (s) | verdicts |",
        "|---|---|---|---|",
    ]
    for run, context in zip(runs, site["notebooks"], strict=True):
        counts = ", ".join(f"{n} {v}" for v, n in context["counts"].items())
        lines.append(f"| [{run.name}](#{anchors[run.name]}) | {run.status} | {run.seconds:.0f} | {counts} |")
    for run, context in zip(runs, site["notebooks"], strict=True):
        lines += ["", f"## {run.name}", "", f"**{run.title}**", ""]
        if run.intro:
            lines += [run.intro, ""]
        lines += [f"Notebook: `{context['source']}` — status: {run.status}.", ""]
        if run.status == "failed":
            lines += [f"> **Failed:** {run.error}", ""]
        if run.claims:
            lines += [
                "| id | kind | source | statement | expected | measured | verdict |",
                "|---|---|---|---|---|---|---|",
            ]
            lines += [
                f"| {_cell(c['id'])} | {c['kind']} | {_cell(c['source'])} | {_cell(c['statement'])} | "
                f"{_cell(c['expected'])} | {_cell(c['measured'])} | **{c['verdict']}** |"
                for c in run.claims
            ]
            lines.append("")
        for stem, src in figure_src[run.name].items():
            lines += [f"![{stem}]({src})", ""]
        if run.discussion:
            lines += ["### Discussion", "", run.discussion, ""]
    lines += ["", "## Provenance", ""]
    lines += [f"- {key}: {value}" for key, value in site["provenance"].items()]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m pglab.report ...`` is ``pglab report ...``; ``--execute-one`` is the per-notebook subprocess
    that :func:`build` starts (not for users)."""
    argv = sys.argv[1:] if argv is None else argv
    if "--execute-one" not in argv:
        from pglab.cli import main as cli_main

        return cli_main(["report", *argv])
    parser = argparse.ArgumentParser(prog="pglab report --execute-one")
    parser.add_argument("--scale", default=os.environ.get("PGLAB_SCALE", "default"))
    parser.add_argument("--cell-timeout", type=int, default=None)
    parser.add_argument("--execute-one", type=Path, required=True)
    parser.add_argument("--output", type=Path)
    parser.add_argument("--progress-every", type=float, default=PROGRESS_EVERY_S)
    args = parser.parse_args(argv)
    execute_notebook(
        args.execute_one,
        validate_scale(args.scale),
        args.output,
        args.cell_timeout,
        progress_every=args.progress_every,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
