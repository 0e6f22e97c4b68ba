"""Claims declared as data (pglab.claims): decided by hand-computable cases."""

from __future__ import annotations

import pandas as pd
import pytest

from pglab.claims import (
    Claims,
    ClaimSpec,
    Comparison,
    arm_means,
    claims_table,
    interval_text,
    record,
    verdict_of,
)
from pglab.stats import Equivalence, Ordering, Threshold


def _per_run() -> pd.Series:
    values = {"A": [10.0, 11.0, 12.0, 13.0], "B": [0.0, 1.0, 2.0, 3.0]}
    return pd.Series(
        [v for arm in values for v in values[arm]],
        index=pd.MultiIndex.from_tuples([(arm, s) for arm in values for s in range(4)]),
    )


ABOVE = Comparison(Ordering(paired=True), "A", "B")  # every per-seed difference is 10: interval [10, 10]
B_ABOVE_5 = Comparison(Threshold(5.0, "a test value"), "B")  # B's runs 0..3: the interval lies below 5


def test_a_single_part_is_its_rule_and_a_conjunction_fails_on_any_part():
    per_run = _per_run()
    ordering = ClaimSpec("o", "src", "A above B", "q", (ABOVE,)).decide(per_run)
    assert (
        ordering.verdict == "reproduced" and ordering.estimate == 10.0 and ordering.interval == (10.0, 10.0)
    )
    both = ClaimSpec("c", "src", "A above B and B above 5", "q", (ABOVE, B_ABOVE_5)).decide(per_run)
    assert both.verdict == "not reproduced" and both.estimate == 1.5  # the failing part: mean of B = 1.5
    assert both.rule.startswith("q: ") and " AND " in both.rule and both.n == 4


def test_equivalence_to_a_source_number():
    near = Comparison(Equivalence(5.0, "±5 from a test"), "A", target=11.5)  # mean 11.5: interval ⊂ ±1.5
    assert ClaimSpec("e", "src", "A about 11.5", "q", (near,)).decide(_per_run()).verdict == "reproduced"


def test_record_writes_decided_and_unmeasured_claims():
    claims = Claims("nb", scale="default")
    specs = [
        ClaimSpec("o", "src", "A above B", "final", (ABOVE,), figure="fig1"),
        ClaimSpec("t", "src", "B above 5", "test", (B_ABOVE_5,)),
    ]
    decided, unmeasured = record(claims, specs, {"final": _per_run(), "test": None})
    assert decided.verdict == "reproduced" and decided.measured == {"A": 11.5, "B": 1.5}
    assert decided.n == 4 and decided.interval == [10.0, 10.0] and decided.figure == "fig1"
    assert unmeasured.verdict == "not checked" and verdict_of(claims, "t") is unmeasured
    assert interval_text(decided) == "[10.0, 10.0]" and interval_text(unmeasured) == "no interval"
    assert claims_table(specs)["rule"].str.contains("paired by seed").tolist() == [True, False]
    with pytest.raises(ValueError, match="'o' is decided on 'final', not among"):
        record(Claims("nb", scale="default"), specs[:1], {"test": _per_run()})


def test_bad_specs_name_the_problem():
    with pytest.raises(ValueError, match="Ordering needs a second arm b"):
        Comparison(Ordering(), "A")
    with pytest.raises(ValueError, match="a Threshold takes one arm"):
        Comparison(Threshold(1.0, "x"), "A", "B")
    with pytest.raises(ValueError, match="at least one Comparison"):
        ClaimSpec("x", "s", "s", "q", ())
    with pytest.raises(ValueError, match=r"share one statistic, got \['mean', 'median'\]"):
        ClaimSpec("x", "s", "s", "q", (ABOVE, Comparison(Ordering(statistic="median"), "A", "B")))
    with pytest.raises(KeyError, match="no runs of variant 'C'"):
        arm_means(_per_run(), ["C"])


def test_arm_means_use_the_rules_statistic():
    per_run = pd.Series([0.0, 1.0, 10.0], index=pd.MultiIndex.from_tuples([("A", 0), ("A", 1), ("A", 2)]))
    assert arm_means(per_run, ["A"]) == {"A": 3.667} and arm_means(per_run, ["A"], "median") == {"A": 1.0}
