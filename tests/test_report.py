"""The report pipeline on a throw-away project: execution, failure reporting, caching, smoke isolation."""

from __future__ import annotations

import json
import textwrap

import pytest

from pglab import report

GOOD = textwrap.dedent("""\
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
                 measured=N, holds=N == 3, min_scale="smoke")
    claims.write(out)

    # %% [markdown]
    # ## Discussion
    # Everything agrees.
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


def test_report_builds_caches_and_keeps_smoke_apart(project):
    assert report.build("default", quiet=True) == 0
    readme = (project / "report" / "README.md").read_text()
    assert "| good | n | test | N is the scale's value | 3 at default | 3 | **reproduced** |" in readme
    assert "![bars](../figures/good/bars.png)" in readme and "Everything agrees." in readme
    assert "commit:" in readme and "CPU:" in readme and (project / "report" / "index.html").is_file()
    assert (project / "figures" / "good" / "bars.csv").is_file()
    cache = json.loads((project / "build" / "report-cache" / "default" / "good.json").read_text())
    first_seconds = cache["seconds"]

    import time

    start = time.perf_counter()
    assert report.build("default", quiet=True) == 0
    assert time.perf_counter() - start < 0.1 * first_seconds + 0.5
    assert "| [good](#good) | cached |" in (project / "report" / "README.md").read_text()

    before = {p: p.stat().st_mtime_ns for p in (project / "figures").rglob("*")}
    assert report.build("smoke", quiet=True) == 0
    assert {p: p.stat().st_mtime_ns for p in (project / "figures").rglob("*")} == before
    smoke_readme = (project / "build" / "smoke" / "report" / "README.md").read_text()
    assert (
        "| good | n | test | N is the scale's value | 3 at default | 2 | **not reproduced** |" in smoke_readme
    )


def test_failing_notebook_is_named_and_the_rest_still_builds(project):
    (project / "replications" / "bad.py").write_text(BAD)
    assert report.build("default", quiet=True) == 1
    readme = (project / "report" / "README.md").read_text()
    assert "| [bad](#bad) | failed |" in readme and "| [good](#good) | executed |" in readme
    expected = (
        "bad.py failed in cell 1 (`from pglab.experiment import current_scale, figure_dir, scaled`): "
        "RuntimeError: boom in the parameters cell"
    )
    assert expected in readme
    assert "| good | n |" in readme


def test_unknown_scale_and_notebook_are_clear_errors(project):
    with pytest.raises(ValueError, match="unknown scale 'huge'"):
        report.build("huge")
    with pytest.raises(ValueError, match=r"unknown notebook\(s\) \['nope'\]"):
        report.build("default", only=["nope"])


def test_only_executes_the_selected_notebook_but_lists_all(project):
    (project / "replications" / "bad.py").write_text(BAD)
    assert report.build("default", only=["good"], quiet=True) == 0
    readme = (project / "report" / "README.md").read_text()
    assert "| [good](#good) | executed |" in readme and "| [bad](#bad) | not built |" in readme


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
