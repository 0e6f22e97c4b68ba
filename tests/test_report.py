"""The report pipeline on a throw-away project: execution, failure reporting, the committed manifest (a fresh
clone is up to date), the site's pages and links, the claims schema read defensively, smoke isolation."""

from __future__ import annotations

import json
import re
import shutil
import textwrap
from collections import Counter

import pytest

from pglab import report

HEADER = textwrap.dedent("""\
    # ---
    # jupyter:
    #   jupytext:
    #     text_representation:
    #       extension: .py
    #       format_name: percent
    #   kernelspec:
    #     display_name: Python (pglab)
    #     language: python
    #     name: python3
    # ---

    """)

GOOD = HEADER + textwrap.dedent("""\
    # %% [markdown]
    # # A good notebook
    # Source: a test.

    # %% tags=["parameters"]
    from pglab.experiment import current_scale, figure_dir, scaled
    N = scaled(smoke=2, default=3, paper=4)

    # %%
    import pandas as pd
    from pglab.claims import Claims
    from pglab.plots import bar_chart
    out = figure_dir("good")
    bar_chart(pd.DataFrame({"v": ["a", "b"], "y": [1.0, N]}), out / "bars", title="t", x="v", y="y", ylabel="y")
    claims = Claims("good")
    claims.check("n", source="test", statement="N is the scale's value", expected="3 at default",
                 measured=N, holds=N == 3, figure="bars")
    claims.write(out)

    # %% [markdown]
    # ## Discussion
    # Everything agrees.
    """)

NEW_SCHEMA = HEADER + textwrap.dedent("""\
    # %% [markdown]
    # # Claims in the new schema
    # Written as raw JSON, so the report is tested against the schema, not against one claims module.

    # %% tags=["parameters"]
    import json
    import pandas as pd
    from pglab.experiment import figure_dir
    from pglab.plots import bar_chart
    out = figure_dir("new_schema")

    # %%
    print("before the figure")

    # %%
    bar_chart(pd.DataFrame({"v": ["a", "b"], "y": [1.0, 2.0]}), out / "bars", title="t", x="v", y="y", ylabel="y")

    # %%
    from IPython.display import Image
    Image(filename=str(out / "bars.png"))  # an image output: the page links it as a file

    # %%
    base = {"source": "doc, Fig. 1", "statement": "s", "expected": "e", "measured": 1.5}
    claims = [
        {**base, "id": "exact", "kind": "check", "verdict": "holds", "n": None, "rule": "equal to 1e-12",
         "interval": None, "figure": "bars"},
        {**base, "id": "ordering", "kind": "reproduction", "verdict": "inconclusive", "n": 5,
         "rule": "95% CI of the difference above 0", "interval": [-0.5, 1.25], "figure": "bars"},
        {**base, "id": "unknown_figure", "kind": "reproduction", "verdict": "not reproduced", "n": 5,
         "rule": "r", "interval": [1, 2], "figure": "no_such_figure"},
    ]
    (out / "claims.json").write_text(json.dumps(claims))
    """)

BAD = GOOD.replace("# # A good notebook", "# # A bad notebook").replace(
    "N = scaled(smoke=2, default=3, paper=4)", "N = 1\nraise RuntimeError('boom in the parameters cell')"
)


@pytest.fixture
def project(tmp_path, monkeypatch):
    (tmp_path / "labs").mkdir()
    (tmp_path / "replications").mkdir()
    (tmp_path / "labs" / "good.py").write_text(GOOD)
    monkeypatch.setenv("PGLAB_ROOT", str(tmp_path))
    return tmp_path


def _statuses(readme: str) -> dict[str, str]:
    """notebook -> status, from the README's notebook table."""
    rows = [line.split("|") for line in readme.splitlines() if line.startswith("| [")]
    return {row[1].strip().split("]")[0][1:]: row[2].strip() for row in rows}


def _no_execution(monkeypatch) -> None:
    def refuse(run, *args, **kwargs):
        raise AssertionError(f"{run.name} was executed although nothing changed")

    monkeypatch.setattr(report, "_execute", refuse)


def test_site_pages_figures_and_a_second_build_that_changes_nothing(project, monkeypatch, capsys):
    (project / "replications" / "new_schema.py").write_text(NEW_SCHEMA)
    assert report.build("default", quiet=True) == 0
    site = project / "report"
    readme = (site / "README.md").read_text()
    assert "| n | check | test | N is the scale's value | 3 at default | 3 | **holds** |" in readme
    assert "| exact | check | doc, Fig. 1 | s | e | 1.5 | **holds** |" in readme
    # GitHub keeps underscores in heading anchors: "## new_schema" is #new_schema
    assert "| [new_schema](#new_schema) | executed |" in readme and "\n## new_schema\n" in readme
    assert "![bars](figures/good/bars.png)" in readme and "Everything agrees." in readme
    assert (site / "figures" / "good" / "bars.png").read_bytes() == (
        project / "figures" / "good" / "bars.png"
    ).read_bytes()

    index = (site / "index.html").read_text()
    totals = dict(re.findall(r'<h2>(\w+)</h2>\s*<p class="total">(\d+)</p>', index))
    assert totals == {"Reproductions": "2", "Checks": "2"}  # counted apart
    for chip in ("2 holds", "0 fails", "0 reproduced", "1 not reproduced", "1 inconclusive"):
        assert f'<span class="chip v-{chip[2:].replace(" ", "-")}">{chip}</span>' in index, chip
    assert 'href="new_schema.html"' in index and 'href="good.html"' in index
    assert '<a href="#fig-bars"' in (site / "good.html").read_text()  # Claims.check(..., figure="bars")

    page = (site / "new_schema.html").read_text()
    assert "before the figure" in page  # the executed notebook's output
    assert page.index("before the figure") < page.index(
        'id="fig-bars"'
    )  # inline, under the cell that drew it
    assert page.index('id="claims"') < page.index("before the figure")  # claims first
    assert '<a href="#fig-bars"' in page and "unknown_figure</td>" in page  # no link to a missing figure
    assert "[-0.5, 1.25]" in page and "95% CI of the difference above 0" in page
    assert "data:image/png;base64" not in page  # figures and image outputs are files
    outputs = list((site / "outputs" / "new_schema").glob("*.png"))
    assert len(outputs) == 1 and f'src="outputs/new_schema/{outputs[0].name}"' in page
    assert "://" not in page.replace("http://www.w3.org", "")  # nothing outside the site

    manifest = json.loads((site / "manifest.json").read_text())
    assert manifest["notebooks"]["good"]["hash"] == report.content_hash(
        project / "labs" / "good.py", "default"
    )
    assert manifest["site"] == report.site_hash()

    before = {p: p.stat().st_mtime_ns for p in site.rglob("*")}
    _no_execution(monkeypatch)
    capsys.readouterr()
    assert report.build("default") == 0
    assert "nothing changed: all 2 notebooks match" in capsys.readouterr().out
    assert {p: p.stat().st_mtime_ns for p in site.rglob("*")} == before


def test_fresh_clone_is_up_to_date_and_one_changed_notebook_reexecutes_alone(project, tmp_path, monkeypatch):
    (project / "replications" / "new_schema.py").write_text(NEW_SCHEMA)
    assert report.build("default", quiet=True) == 0
    clone = tmp_path / "clone"  # what git tracks: sources, figures/, report/ (not build/)
    for folder in ("labs", "replications", "figures", "report"):
        shutil.copytree(project / folder, clone / folder)
    monkeypatch.setenv("PGLAB_ROOT", str(clone))
    with monkeypatch.context() as patched:
        _no_execution(patched)
        assert report.build("default", quiet=True) == 0

    kept = (clone / "report" / "new_schema.html").read_text()
    (clone / "labs" / "good.py").write_text(GOOD + "\n# %% [markdown]\n# A new closing remark.\n")
    assert report.build("default", quiet=True) == 0
    readme = (clone / "report" / "README.md").read_text()
    assert _statuses(readme) == {"good": "executed", "new_schema": "cached"}
    assert "A new closing remark." in (clone / "report" / "good.html").read_text()
    assert (clone / "report" / "new_schema.html").read_text() == kept  # no executed copy here: kept

    assert report.build("default", force=True, quiet=True) == 0
    assert _statuses((clone / "report" / "README.md").read_text()) == {
        "good": "executed",
        "new_schema": "executed",
    }


def test_smoke_writes_only_under_build(project):
    assert report.build("default", quiet=True) == 0
    before = {p: p.stat().st_mtime_ns for p in (project / "figures").rglob("*")}
    committed = {p: p.stat().st_mtime_ns for p in (project / "report").rglob("*")}
    assert report.build("smoke", quiet=True) == 0
    assert {p: p.stat().st_mtime_ns for p in (project / "figures").rglob("*")} == before
    assert {p: p.stat().st_mtime_ns for p in (project / "report").rglob("*")} == committed
    smoke_readme = (project / "build" / "smoke" / "report" / "README.md").read_text()
    assert "| n | check | test | N is the scale's value | 3 at default | 2 | **fails** |" in smoke_readme


def test_failing_notebook_is_named_and_the_rest_still_builds(project):
    (project / "replications" / "bad.py").write_text(BAD)
    assert report.build("default", quiet=True) == 1
    readme = (project / "report" / "README.md").read_text()
    assert _statuses(readme) == {"good": "executed", "bad": "failed"}
    expected = (
        "bad.py failed in cell 1 (`from pglab.experiment import current_scale, figure_dir, scaled`): "
        "RuntimeError: boom in the parameters cell"
    )
    assert expected in readme and expected in (project / "report" / "bad.html").read_text()
    assert "| n |" in readme
    assert "bad" not in json.loads((project / "report" / "manifest.json").read_text())["notebooks"]


def test_unknown_scale_and_notebook_are_clear_errors(project):
    with pytest.raises(ValueError, match="unknown scale 'huge'"):
        report.build("huge")
    with pytest.raises(ValueError, match=r"unknown notebook\(s\) \['nope'\]"):
        report.build("default", only=["nope"])


def test_only_executes_the_selected_notebook_but_lists_all(project):
    (project / "replications" / "bad.py").write_text(BAD)
    assert report.build("default", only=["good"], quiet=True) == 0
    readme = (project / "report" / "README.md").read_text()
    assert _statuses(readme) == {"good": "executed", "bad": "not built"}


def test_claims_are_read_defensively_and_reproductions_and_checks_tallied_apart(tmp_path):
    old = {
        "id": "a",
        "source": "s",
        "statement": "t",
        "expected": "e",
        "measured": 1,
        "verdict": "reproduced",
    }
    new = {**old, "id": "b", "kind": "check", "verdict": "fails", "n": 3, "rule": "r", "interval": [0, 1]}
    path = tmp_path / "claims.json"
    path.write_text(json.dumps([old, new]))
    first, second = report.read_claim_records(path)
    assert first == {**old, "kind": "reproduction", "n": None, "rule": None, "interval": None, "figure": None}
    assert second == {**new, "figure": None}
    reproductions, checks = report.tally([first, second])
    assert reproductions == {"reproduced": 1, "not reproduced": 0, "inconclusive": 0, "not checked": 0}
    assert checks == {"holds": 0, "fails": 1, "not checked": 0}

    path.write_text(json.dumps([{**new, "verdict": "reproduced"}]))
    with pytest.raises(ValueError, match=r"claim 'b' of kind 'check' has verdict 'reproduced'; allowed: \("):
        report.read_claim_records(path)
    path.write_text(json.dumps([{**new, "kind": "opinion"}]))
    with pytest.raises(
        ValueError, match=r"claim 'b' has kind 'opinion'; allowed: \('check', 'reproduction'\)"
    ):
        report.read_claim_records(path)
    path.write_text(json.dumps([{"id": "c", "verdict": "holds"}]))
    with pytest.raises(
        ValueError, match=r"claim 'c' lacks \['source', 'statement', 'expected', 'measured'\]"
    ):
        report.read_claim_records(path)


def test_github_slug_matches_githubs_heading_anchors():
    """Anchors as GitHub renders them (github-slugger): lower case, punctuation dropped, each space a hyphen,
    underscores and non-ASCII letters kept, repeats numbered."""
    assert report.github_slug("Provenance") == "provenance"
    assert report.github_slug("robot_learning_002") == "robot_learning_002"
    assert report.github_slug("Hello, World!") == "hello-world"
    assert report.github_slug("Figs. 3–5 (seed 001)") == "figs-35-seed-001"
    assert report.github_slug("`pglab report` a - b") == "pglab-report-a---b"
    assert report.github_slug("Über Größe") == "über-größe"
    taken = Counter()
    assert [report.github_slug("Claims", taken) for _ in range(3)] == ["claims", "claims-1", "claims-2"]


def test_each_scale_writes_its_own_folders(project):
    """default → figures/ and report/; paper beside them (figures/paper/, report/paper/); smoke only under build/."""
    from pglab.experiment import figure_dir

    assert figure_dir("good", "default") == project / "figures" / "good"
    assert figure_dir("good", "paper") == project / "figures" / "paper" / "good"
    assert figure_dir("good", "smoke") == project / "build" / "smoke" / "figures" / "good"
    assert report.report_dir("default") == project / "report"
    assert report.report_dir("paper") == project / "report" / "paper"
    assert report.report_dir("smoke") == project / "build" / "smoke" / "report"
    with pytest.raises(ValueError, match="'paper'"):
        figure_dir("paper", "default")  # would collide with the paper-scale folder
    with pytest.raises(ValueError, match="huge"):
        report.report_dir("huge")


SLOW = GOOD.replace(
    "# %% [markdown]\n# ## Discussion",
    "# %%\nimport time\ntime.sleep(12)\n\n# %% [markdown]\n# ## Discussion",
)


def test_a_cell_over_its_limit_fails_by_name_and_default_scale_has_no_limit(project, monkeypatch):
    (project / "labs" / "good.py").write_text(SLOW)
    assert report.build("smoke", cell_timeout=8, quiet=True) == 1
    smoke_readme = (project / "build" / "smoke" / "report" / "README.md").read_text()
    assert "good.py failed in cell 3 (`import time`): it ran past the per-cell limit of 8 s" in smoke_readme
    limits = []  # what the default scale hands the notebook subprocess
    run = report._run_echoing

    def spy(cmd, env, timeout, quiet):
        limits.append((timeout, "--cell-timeout" in cmd))
        return run(cmd, env, timeout, quiet)

    monkeypatch.setattr(report, "_run_echoing", spy)
    assert report.build("default", quiet=True) == 0  # the 12 s cell runs to the end
    assert limits == [(None, False)] and report.TIMEOUTS["default"] == report.TIMEOUTS["paper"] == (
        None,
        None,
    )


def test_progress_echo_keeps_the_newest_tqdm_bar_and_throttles():
    lines, now = [], [0.0]
    echo = report.ProgressEcho("nb", every_s=60, write=lines.append, clock=lambda: now[0])
    echo.feed("TqdmWarning: IProgress not found\n")  # not a bar: never echoed
    echo.feed("\rsweep:  10%|#         | 1/10 [00:06<00:54,  6.00s/it]")
    now[0] = 30.0
    echo.feed("\rsweep:  20%|##        | 2/10 [00:12<00:48,  6.00s/it]")  # within the minute: held back
    now[0] = 61.0
    echo.feed(
        "\rsweep:  30%|###       | 3/10 [00:18<00:42,  6.00s/it]\rsweep:  40%|####      | 4/10 [00:24<00:36,  6.00s/it]"
    )
    echo.cell_done(7, "\nresult = run_sweep(configs)\nmore()", seconds=59.0)
    echo.cell_done(8, "result = run_sweep(configs)\nmore()", seconds=125.4)
    assert lines == [
        "[pglab report] nb: sweep:  10%|#         | 1/10 [00:06<00:54,  6.00s/it]",
        "[pglab report] nb: sweep:  40%|####      | 4/10 [00:24<00:36,  6.00s/it]",
        "[pglab report] nb: cell 8 (`result = run_sweep(configs)`) done in 125 s",
    ]


PROGRESSING = GOOD.replace(
    "# %% [markdown]\n# ## Discussion",
    "# %%\nimport time\nfrom tqdm.auto import tqdm\nfor _ in tqdm(range(4), desc='toy loop'):\n    time.sleep(0.6)\n\n"
    "# %% [markdown]\n# ## Discussion",
)


def test_a_running_notebook_prints_its_progress_and_its_slow_cells(project, capsys):
    (project / "labs" / "good.py").write_text(PROGRESSING)
    assert report.build("smoke", progress_every=0.5) == 0
    out = capsys.readouterr().out
    bars = [line for line in out.splitlines() if line.startswith("[pglab report] good: toy loop:")]
    assert bars and all(re.search(r"\d/4 \[", line) for line in bars), out
    assert re.search(r"^\[pglab report\] good: cell 3 \(`import time`\) done in \d+ s$", out, re.M), out
    assert "IProgress" not in out
    executed = json.loads((project / "build" / "smoke" / "notebooks" / "good.ipynb").read_text())
    stored = "".join(
        "".join(o["text"])
        for c in executed["cells"]
        for o in c.get("outputs", [])
        if o.get("name") == "stderr"
    )
    assert stored.count("toy loop") == 1 and "4/4 [" in stored, stored  # the bar's last state, not 5 redraws
    assert report.build("smoke", progress_every=0.5, quiet=True, force=True) == 0
    assert capsys.readouterr().out == ""
