"""``pglab report``: execute every notebook headlessly and assemble the report.

Each notebook in ``labs/`` and ``replications/`` (jupytext percent ``.py`` sources) runs in its own
subprocess with nbclient (an explicit kernel, a per-cell timeout, an overall wall-clock limit, the
notebook's folder as working directory). A notebook whose content hash (its source, the scale, the library
source and package versions) is unchanged since its last successful run is not executed again.
The report (``README.md`` for GitHub plus ``index.html``) has a section per notebook, one claims table over
all notebooks and a provenance stamp. ``default``/``paper`` write ``report/``; ``smoke`` writes only under
``build/smoke/``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from pglab.claims import read_claims
from pglab.experiment import figure_dir, validate_scale
from pglab.paths import build_root, project_root
from pglab.provenance import cpu_model, git_commit, notebook_code_hash, package_versions

NOTEBOOK_FOLDERS = ("labs", "replications")
KERNEL_NAME = os.environ.get("PGLAB_KERNEL", "pglab")
"""The Jupyter kernel the report executes notebooks with (registered by ``make setup``)."""


@dataclass
class NotebookRun:
    """The outcome of one notebook in a report build."""

    name: str
    path: Path
    status: str = "pending"  # "executed", "cached" or "failed"
    seconds: float = 0.0
    error: str = ""
    title: str = ""
    intro: str = ""
    discussion: str = ""
    figures: list[Path] = field(default_factory=list)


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


def _cache_file(name: str, scale: str) -> Path:
    return build_root() / "report-cache" / scale / f"{name}.json"


def _executed_path(name: str, scale: str) -> Path:
    return build_root() / scale / "notebooks" / f"{name}.ipynb"


def execute_notebook(
    path: Path, scale: str, output: Path, cell_timeout: int, kernel: str = KERNEL_NAME
) -> None:
    """Run one notebook in this process (called in a subprocess by :func:`build`).

    Raises SystemExit(1) with a message naming the notebook and the failing cell.
    """
    import jupytext
    from jupyter_client.kernelspec import NoSuchKernel
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError

    os.environ["PGLAB_SCALE"] = scale
    nb = jupytext.read(path)
    client = NotebookClient(
        nb,
        kernel_name=kernel,
        timeout=cell_timeout,
        startup_timeout=120,
        resources={"metadata": {"path": str(path.parent)}},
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
        import nbformat

        nbformat.write(nb, output)
        where = "an unknown cell"
        if failing is not None:
            head = nb.cells[failing].source.strip().splitlines()[0][:80]
            where = f"cell {failing} (`{head}`)"
        lines = re.sub(r"\x1b\[[0-9;]*m", "", str(err)).strip().splitlines()
        summary = next((line for line in reversed(lines) if line.strip()), type(err).__name__)
        raise SystemExit(f"{path.name} failed in {where}: {summary}") from None
    import nbformat

    nbformat.write(nb, output)


def _markdown_cells(path: Path) -> list[str]:
    import jupytext

    return [c.source for c in jupytext.read(path).cells if c.cell_type == "markdown"]


def _describe(run: NotebookRun) -> None:
    """Title and intro (first markdown cell) and the ``## Discussion`` cell of a notebook source."""
    cells = _markdown_cells(run.path)
    if cells:
        lines = cells[0].strip().splitlines()
        run.title = lines[0].lstrip("# ").strip() if lines and lines[0].startswith("#") else run.name
        run.intro = "\n".join(lines[1:]).strip()
    run.discussion = next((c.strip() for c in cells if c.lstrip().lower().startswith("## discussion")), "")
    if run.discussion:
        run.discussion = "\n".join(run.discussion.splitlines()[1:]).strip()


def build(
    scale: str = "default",
    only: list[str] | None = None,
    force: bool = False,
    cell_timeout: int = 1800,
    notebook_timeout: int = 3600,
    quiet: bool = False,
) -> int:
    """Execute the notebooks that changed and write the report; return the number of failed notebooks.

    ``only`` limits execution to those notebooks; the report still lists every notebook, marking the
    others ``cached`` (up to date), ``stale`` (outputs from older code or another scale's run) or ``not built``.
    """
    scale = validate_scale(scale)
    started = time.perf_counter()
    paths = discover()
    if only:
        unknown = sorted(set(only) - {p.stem for p in paths})
        if unknown:
            raise ValueError(f"unknown notebook(s) {unknown}; known: {[p.stem for p in paths]}")
    selected = set(only) if only else {p.stem for p in paths}
    runs = []
    env = {**os.environ, "PGLAB_SCALE": scale, "PGLAB_ROOT": str(project_root())}
    for path in paths:
        run = NotebookRun(path.stem, path)
        _describe(run)
        key = content_hash(path, scale)
        cache = _cache_file(run.name, scale)
        cached = json.loads(cache.read_text()) if cache.is_file() else {}
        claims_present = (figure_dir(run.name, scale) / "claims.json").is_file()
        if cached.get("hash") == key and claims_present and (not force or run.name not in selected):
            run.status, run.seconds = "cached", cached.get("seconds", 0.0)
        elif run.name not in selected:
            run.status = "stale" if claims_present else "not built"
        else:
            if not quiet:
                print(
                    f"[pglab report] executing {path.relative_to(project_root())} at scale {scale} ...",
                    flush=True,
                )
            t0 = time.perf_counter()
            cmd = [
                sys.executable,
                "-m",
                "pglab.report",
                "--execute-one",
                str(path),
                "--scale",
                scale,
                "--output",
                str(_executed_path(run.name, scale)),
                "--cell-timeout",
                str(cell_timeout),
            ]
            try:
                proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=notebook_timeout)
                ok, message = proc.returncode == 0, (proc.stderr.strip().splitlines() or ["no output"])[-1]
            except subprocess.TimeoutExpired:
                ok, message = False, f"{path.name} exceeded the overall limit of {notebook_timeout} s"
            run.seconds = time.perf_counter() - t0
            if ok:
                run.status = "executed"
                cache.parent.mkdir(parents=True, exist_ok=True)
                cache.write_text(json.dumps({"hash": key, "seconds": run.seconds}))
            else:
                run.status, run.error = "failed", message
                cache.unlink(missing_ok=True)
                print(f"[pglab report] FAILED {message}", file=sys.stderr, flush=True)
            if not quiet:
                print(f"[pglab report] {run.name}: {run.status} in {run.seconds:.1f} s", flush=True)
        run.figures = sorted(figure_dir(run.name, scale).glob("*.png"))
        runs.append(run)
    write_report(runs, scale, time.perf_counter() - started)
    return sum(r.status == "failed" for r in runs)


def report_dir(scale: str) -> Path:
    """``report/`` for the default scale, ``report/paper/`` for paper scale, under ``build/`` for smoke."""
    return {
        "smoke": build_root() / "smoke" / "report",
        "default": project_root() / "report",
        "paper": project_root() / "report" / "paper",
    }[validate_scale(scale)]


def _cell(value) -> str:
    text = json.dumps(value, ensure_ascii=False) if not isinstance(value, str) else value
    return text.replace("|", "\\|").replace("\n", " ")


def write_report(runs: list[NotebookRun], scale: str, seconds: float) -> Path:
    """Assemble ``README.md`` and ``index.html`` from the notebooks' figures and claims."""
    out = report_dir(scale)
    out.mkdir(parents=True, exist_ok=True)
    claims_rows = []
    for run in runs:
        claims_file = figure_dir(run.name, scale) / "claims.json"
        if claims_file.is_file() and run.status != "failed":
            claims_rows += [(run.name, c) for c in read_claims(claims_file)]
    counts = {
        v: sum(c.verdict == v for _, c in claims_rows)
        for v in ("reproduced", "not reproduced", "not checked")
    }
    versions = package_versions()
    lines = [
        "# pglab report",
        "",
        f"Regenerated by `pglab report --scale {scale}` (`make report`). Scale **{scale}**: "
        + {
            "smoke": "CI smoke budgets; numbers are not meaningful.",
            "default": "budgets chosen so every claim can be checked within minutes.",
            "paper": "the source documents' own protocols.",
        }[scale],
        "",
        f"Claims: **{counts['reproduced']} reproduced**, **{counts['not reproduced']} not reproduced**, "
        f"{counts['not checked']} not checked, over {len(runs)} notebooks "
        f"({sum(r.status == 'failed' for r in runs)} failed).",
        "",
        "| notebook | status | time (s) |",
        "|---|---|---|",
    ]
    lines += [f"| [{r.name}](#{r.name.replace('_', '-')}) | {r.status} | {r.seconds:.0f} |" for r in runs]
    lines += [
        "",
        "## Claims",
        "",
        "| notebook | id | source | statement | expected | measured | verdict |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {nb} | {_cell(c.id)} | {_cell(c.source)} | {_cell(c.statement)} | {_cell(c.expected)} | "
        f"{_cell(c.measured)} | **{c.verdict}** |"
        for nb, c in claims_rows
    ]
    for run in runs:
        lines += ["", f"## {run.name}", "", f"**{run.title}**", ""]
        if run.intro:
            lines += [run.intro, ""]
        source = run.path.relative_to(project_root()).as_posix()
        lines += [f"Notebook: [`{source}`](../{source}) — status: {run.status}.", ""]
        if run.status == "failed":
            lines += [f"> **Failed:** {run.error}", ""]
        for png in run.figures:
            rel = os.path.relpath(png, out)
            lines += [f"![{png.stem}]({Path(rel).as_posix()})", ""]
        if run.discussion:
            lines += ["### Discussion", "", run.discussion, ""]
    lines += [
        "",
        "## Provenance",
        "",
        f"- commit: `{git_commit()}`",
        f"- scale: `{scale}`",
        f"- built: {datetime.now(UTC).isoformat(timespec='seconds')} in {seconds:.0f} s",
        f"- CPU: {cpu_model()}",
        "- packages: " + ", ".join(f"{k} {v}" for k, v in versions.items()),
        "",
    ]
    readme = out / "README.md"
    readme.write_text("\n".join(lines))
    _write_html(readme, out / "index.html")
    return readme


def _write_html(readme: Path, target: Path) -> None:
    from markdown_it import MarkdownIt

    body = MarkdownIt("commonmark").enable("table").render(readme.read_text())
    style = (
        "body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;line-height:1.45}"
        "table{border-collapse:collapse;font-size:0.85em}td,th{border:1px solid #ccc;padding:3px 6px}"
        "img{max-width:100%}blockquote{color:#a00}"
    )
    target.write_text(
        f"<!doctype html><html><head><meta charset='utf-8'><title>pglab report</title>"
        f"<style>{style}</style></head><body>{body}</body></html>\n"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="pglab report", description=__doc__.splitlines()[0])
    parser.add_argument("--scale", default=os.environ.get("PGLAB_SCALE", "default"))
    parser.add_argument("--only", nargs="*", help="notebook names (file stems) to build")
    parser.add_argument("--force", action="store_true", help="execute even if nothing changed")
    parser.add_argument("--cell-timeout", type=int, default=1800, help="seconds per cell")
    parser.add_argument("--notebook-timeout", type=int, default=3600, help="seconds per notebook")
    parser.add_argument("--execute-one", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--output", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    scale = validate_scale(args.scale)
    if args.execute_one:
        execute_notebook(args.execute_one, scale, args.output, args.cell_timeout)
        return 0
    failed = build(scale, args.only, args.force, args.cell_timeout, args.notebook_timeout)
    print(f"[pglab report] wrote {report_dir(scale) / 'README.md'}; {failed} notebook(s) failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
