"""Claims (kinds, verdicts, scale gating, claims.json schema) and plots (PNG + CSV, bootstrap band)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pglab.claims import CLAIM_KEYS, Claim, Claims, read_claims
from pglab.plots import bar_chart, bootstrap_mean_ci, learning_curve, strip_box
from pglab.stats import Equivalence, Threshold


def test_claims_verdicts_and_json_schema(tmp_path):
    claims = Claims("nb", scale="default")
    claims.check(
        "c1",
        source="closed form",
        statement="s",
        expected="= 450",
        measured=np.float64(450.0),
        holds=True,
    )
    claims.check("c2", source="closed form", statement="s", expected="> 400", measured=12.5, holds=False)
    claims.check("c3", source="seed 002", statement="s", expected="x", measured=None, holds=None)
    decision = Threshold(400, "seed 002 Fig. 1").decide([450.0, 460.0, 470.0, 480.0])
    claims.reproduction("c4", source="seed 002 Fig. 1", statement="s", decision=decision, figure="fig1")
    claims.reproduction("c5", source="seed 002", statement="s", decision=decision, min_scale="paper")
    claims.reproduction("c6", source="seed 002", statement="s", decision=None)
    data = json.loads(claims.write(tmp_path).read_text())
    assert [set(d) for d in data] == [set(CLAIM_KEYS)] * 6
    assert [d["verdict"] for d in data] == [
        "holds",
        "fails",
        "not checked",
        "reproduced",
        "not checked",
        "not checked",
    ]
    assert [d["kind"] for d in data] == ["check"] * 3 + ["reproduction"] * 3
    assert data[0]["measured"] == 450.0 and isinstance(data[0]["measured"], float)
    assert data[3]["n"] == 4 and data[3]["interval"][0] > 400 and data[3]["figure"] == "fig1"
    assert data[3]["measured"] == 465.0 and "400" in data[3]["rule"]
    assert [c.id for c in read_claims(tmp_path / "claims.json")] == ["c1", "c2", "c3", "c4", "c5", "c6"]
    assert claims.counts()["reproduction"]["reproduced"] == 1 and claims.counts()["check"]["fails"] == 1


def test_a_check_decided_by_a_rule_holds_only_if_the_rule_establishes_it():
    claims = Claims("nb", scale="default")
    close = Equivalence(10, "test").decide([100.0, 101, 99, 100], target=100)
    unsure = Equivalence(10, "test").decide([50.0, 150, 100, 100], target=100)
    assert claims.check("a", source="SB3", statement="s", expected="e", decision=close).verdict == "holds"
    claim = claims.check("b", source="SB3", statement="s", expected="e", decision=unsure)
    assert (
        claim.verdict == "fails" and claim.n == 4 and claim.interval is not None and claim.rule == unsure.rule
    )
    with pytest.raises(ValueError, match="not both"):
        claims.check("c", source="SB3", statement="s", expected="e", decision=close, holds=True)


def test_smoke_scale_leaves_learning_claims_unchecked():
    claims = Claims("nb", scale="smoke")
    decision = Threshold(1.0, "test").decide([3.0, 3.5, 4.0])
    claim = claims.reproduction("c", source="seed 001", statement="s", decision=decision)
    assert claim.verdict == "not checked" and claim.measured == 3.5
    exact = claims.check("exact", source="closed form", statement="s", expected="e", measured=3.0, holds=True)
    assert exact.verdict == "holds"


def test_claim_errors_name_the_problem():
    claims = Claims("nb", scale="default")
    claims.check("dup", source="s", statement="s", expected="e", measured=1, holds=True)
    with pytest.raises(ValueError, match="'dup' is used twice"):
        claims.check("dup", source="s", statement="s", expected="e", measured=1, holds=True)
    with pytest.raises(ValueError, match="unknown scale 'huge'"):
        Claims("nb", scale="huge")
    with pytest.raises(ValueError, match="verdict must be one of"):
        Claim("x", "s", "s", "e", 1, "reproduced", "check", rule="r")
    with pytest.raises(ValueError, match="kind must be one of"):
        Claim("x", "s", "s", "e", 1, "holds", "identity", rule="r")


def test_bootstrap_interval_covers_the_mean_and_shrinks_with_runs():
    rng = np.random.default_rng(0)
    few = rng.normal(10, 2, size=(5, 1))
    many = rng.normal(10, 2, size=(500, 1))
    m_few, lo_few, hi_few = bootstrap_mean_ci(few)
    m_many, lo_many, hi_many = bootstrap_mean_ci(many)
    assert lo_few[0] <= m_few[0] <= hi_few[0]
    assert (hi_many - lo_many)[0] < (hi_few - lo_few)[0]
    # the 95% interval of 500 N(10, 2) draws is about ±1.96·2/√500 = ±0.175
    assert (hi_many - lo_many)[0] == pytest.approx(2 * 1.96 * 2 / np.sqrt(500), rel=0.2)


def test_learning_curve_writes_png_and_the_csv_behind_it(tmp_path):
    rows = [
        {"variant": v, "seed": s, "episode": e, "return": (e if v == "up" else 5.0) + s}
        for v in ("up", "flat")
        for s in range(3)
        for e in range(50)
    ]
    png = learning_curve(pd.DataFrame(rows), tmp_path / "fig", title="test", window=10, max_return=50)
    assert png.is_file() and png.stat().st_size > 1000
    data = pd.read_csv(tmp_path / "fig.csv")
    flat = data[data["variant"] == "flat"]
    assert np.allclose(flat["mean"], 6.0)  # (5+0 + 5+1 + 5+2) / 3, unaffected by smoothing
    up = data[data["variant"] == "up"].sort_values("episode")
    # sliding window of 10 over e + s: at episode 49 the mean of 40..49 is 44.5, plus the mean seed offset 1
    assert up["mean"].iloc[-1] == pytest.approx(45.5)
    with pytest.raises(ValueError, match="column 'steps'"):
        learning_curve(pd.DataFrame(rows), tmp_path / "bad", title="t", x="steps")


def test_bar_chart_aggregates_per_category(tmp_path):
    df = pd.DataFrame({"variant": ["a"] * 4 + ["b"] * 2, "wall_s": [1, 2, 3, 4, 10, 20]})
    bar_chart(df, tmp_path / "bars", title="t", x="variant", y="wall_s", ylabel="s")
    data = pd.read_csv(tmp_path / "bars.csv")
    assert data["mean"].tolist() == [2.5, 15.0] and data["runs"].tolist() == [4, 2]


def test_covariance_ellipse_covers_95_percent_of_a_gaussian_sample():
    from pglab.plots import covariance_ellipse

    rng = np.random.default_rng(1)
    cov = np.array([[4.0, 1.5], [1.5, 1.0]])
    points = rng.multivariate_normal([3.0, -1.0], cov, size=20_000)
    centre, width, height, angle = covariance_ellipse(points)
    a = np.radians(angle)
    rot = np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
    local = (points - centre) @ rot.T
    inside = (local[:, 0] / (width / 2)) ** 2 + (local[:, 1] / (height / 2)) ** 2 <= 1
    assert inside.mean() == pytest.approx(0.95, abs=0.005)
    assert np.allclose(centre, [3.0, -1.0], atol=0.05)
    with pytest.raises(ValueError, match="at least 3 points"):
        covariance_ellipse(points[:2])


def _runs_table(n_runs: int) -> pd.DataFrame:
    rows = [
        {"variant": "up", "seed": s, "episode": e, "return": float(e + 10 * s)}
        for s in range(n_runs)
        for e in range(20)
    ]
    return pd.DataFrame(rows)


def test_learning_curve_shows_individual_runs_below_five(tmp_path):
    learning_curve(_runs_table(2), tmp_path / "few", title="t")
    few = pd.read_csv(tmp_path / "few.csv")
    # two runs: no band, each run's curve kept; run 1 is run 0 shifted by 10, the mean halfway
    assert few["ci_low"].isna().all() and few["ci_high"].isna().all()
    assert np.allclose(few["run_1"] - few["run_0"], 10.0) and np.allclose(few["mean"], few["run_0"] + 5.0)
    learning_curve(_runs_table(5), tmp_path / "many", title="t")
    many = pd.read_csv(tmp_path / "many.csv")
    assert not any(c.startswith("run_") for c in many.columns)
    assert (many["ci_low"] < many["mean"]).all() and (many["mean"] < many["ci_high"]).all()


def _captured_figure(monkeypatch):
    import pglab.plots as plots

    captured = []
    monkeypatch.setattr(plots.plt, "close", captured.append)
    return captured


def test_scatter_ellipses_draws_none_below_min_points_and_clips_to_the_feasible_range(tmp_path, monkeypatch):
    from pglab.plots import scatter_ellipses

    rng = np.random.default_rng(2)
    df = pd.DataFrame(
        {"x": rng.normal(10, 1, 12), "y": np.r_[np.full(6, 0.0), np.full(6, 500.0)], "g": ["a"] * 12}
    )
    captured = _captured_figure(monkeypatch)
    scatter_ellipses(df, tmp_path / "s", title="t", x="x", y="y", hue="g", y_range=(0, 500), min_points=10)
    scatter_ellipses(df.iloc[:5], tmp_path / "s5", title="t", x="x", y="y", hue="g", min_points=10)
    clipped, too_few = ([ln for ln in fig.axes[0].get_lines() if len(ln.get_ydata()) > 2] for fig in captured)
    # half the runs at 0, half at 500: the fitted ellipse reaches past both; clipped, it stays inside
    (outline,) = clipped
    assert outline.get_ydata().min() == 0.0 and outline.get_ydata().max() == 500.0
    assert len(too_few) == 0
    with pytest.raises(ValueError, match="min_points must be >= 3"):
        scatter_ellipses(df, tmp_path / "bad", title="t", x="x", y="y", hue="g", min_points=2)


def test_ellipse_outline_lies_on_the_ellipse():
    from pglab.plots import ellipse_outline

    points = ellipse_outline(np.array([1.0, 2.0]), 6.0, 2.0, 90.0)
    # rotated by 90°: semi-axis 3 along y, 1 along x
    assert np.allclose(((points[:, 0] - 1.0) / 1.0) ** 2 + ((points[:, 1] - 2.0) / 3.0) ** 2, 1.0)


def test_censored_medians_count_failures_at_their_budget(tmp_path):
    from pglab.plots import censored_bar_chart, censored_medians

    df = pd.DataFrame(
        {
            "algo": ["a"] * 5 + ["b"] * 4,
            "episode": [10, 20, 30, np.nan, np.nan, 5, np.nan, np.nan, np.nan],
            "reached": [True, True, True, False, False, True, False, False, False],
            "budget": [100] * 5 + [50] * 4,
        }
    )
    table = censored_medians(df, x="algo", y="episode", reached="reached", budget="budget")
    # a: 10, 20, 30, ≥100, ≥100 -> median 30 (3 of 5 solved: exact); solvers-only mean would say 20
    # b: 5, ≥50, ≥50, ≥50 -> median 50, only a lower bound (1 of 4 solved)
    assert table["median"].tolist() == [30.0, 50.0] and table["solved"].tolist() == [3, 1]
    assert table["runs"].tolist() == [5, 4] and table["lower_bound"].tolist() == [False, True]
    censored_bar_chart(
        df, tmp_path / "c", title="t", x="algo", y="episode", reached="reached", budget="budget", ylabel="ep"
    )
    assert pd.read_csv(tmp_path / "c.csv")["median"].tolist() == [30.0, 50.0]
    with pytest.raises(ValueError, match="column 'missing'"):
        censored_medians(df, x="algo", y="missing", reached="reached", budget="budget")


def test_strip_box_keeps_every_run_of_the_ordered_categories(tmp_path):
    from pglab.plots import strip_box

    df = pd.DataFrame({"algo": ["a", "a", "a", "b", "b", "c"], "noise": [1.0, 2.0, 4.0, 0.5, 0.5, 9.0]})
    png = strip_box(
        df, tmp_path / "strip", title="t", x="algo", y="noise", ylabel="std", order=["b", "a", "z"]
    )
    assert png.is_file() and png.stat().st_size > 1000
    data = pd.read_csv(tmp_path / "strip.csv")
    # one row per run of the listed categories; "c" is not asked for and "z" has no runs
    assert sorted(data["noise"]) == [0.5, 0.5, 1.0, 2.0, 4.0] and set(data["algo"]) == {"a", "b"}


def test_strip_box_draws_the_same_figure_twice(tmp_path):
    """Every run is a point spread evenly over its box, not randomly jittered: a rebuild from the same runs
    writes the same PNG, byte for byte (seaborn's stripplot drew from numpy's global random state)."""
    runs = pd.DataFrame({"variant": ["a"] * 7 + ["b"] * 3, "value": np.arange(10.0)})
    images = [
        strip_box(
            runs, tmp_path / f"spread_{k}", title="t", x="variant", y="value", ylabel="value"
        ).read_bytes()
        for k in range(2)
    ]
    assert images[0] == images[1]
