"""Claims declared as data before measuring, then decided from per-run values (seed 002's lab and its kin).

A notebook writes its claim list near the top, before any training cell, as :class:`ClaimSpec` objects: id,
source, statement, the per-run quantity it is decided on, and its rule as one or more :class:`Comparison` s
(a rule of :mod:`pglab.stats` applied to named arms). After training, :func:`record` decides each spec from a
Series of per-run values indexed by (arm, seed) and writes it to the notebook's :class:`pglab.claims.Claims`.
A conjunction ("A < B < C") is decided by :func:`pglab.stats.all_of` over its parts. The notebooks
robot_learning_001, robot_learning_002, ppo_vs_sac_002 and classic_control_004 share this helper.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from pglab.claims import Claim, Claims
from pglab.stats import Decision, Equivalence, Ordering, Threshold, all_of, iqm, runs_of

Rule = Ordering | Equivalence | Threshold


@dataclass(frozen=True)
class Comparison:
    """One part of a claim's rule: ``rule`` on the runs of arm ``a`` (against arm ``b`` for an ordering or an
    equivalence between arms, or against the number ``target`` for an equivalence with a source's value)."""

    rule: Rule
    a: str
    b: str | None = None
    target: float | None = None

    def __post_init__(self) -> None:
        needs_b = isinstance(self.rule, Ordering) or (
            isinstance(self.rule, Equivalence) and self.target is None
        )
        if needs_b and self.b is None:
            raise ValueError(f"Comparison of {self.a!r}: a {type(self.rule).__name__} needs a second arm b")
        if isinstance(self.rule, Threshold) and (self.b is not None or self.target is not None):
            raise ValueError(f"Comparison of {self.a!r}: a Threshold takes one arm, got b={self.b!r}")

    def arms(self) -> tuple[str, ...]:
        return (self.a,) if self.b is None else (self.a, self.b)

    def decide(self, per_run: pd.Series) -> Decision:
        """The rule's decision on the runs of the arms (ordered by seed, so paired rules pair by seed)."""
        a = runs_of(per_run, self.a)
        if isinstance(self.rule, Threshold):
            return self.rule.decide(a, name=self.a)
        if isinstance(self.rule, Equivalence) and self.target is not None:
            return self.rule.decide(a, target=self.target, names=(self.a, f"{self.target:g}"))
        b = runs_of(per_run, self.b)
        if isinstance(self.rule, Ordering):
            return self.rule.decide(a, b, names=(self.a, self.b))
        return self.rule.decide(a, b=b, names=(self.a, self.b))


@dataclass(frozen=True)
class ClaimSpec:
    """A reproduction claim declared before measuring: what it says, on which per-run quantity, by which rule."""

    id: str
    source: str
    statement: str
    quantity: str
    """Key of the per-run table the claim is decided on (e.g. "final return", "test return")."""
    parts: tuple[Comparison, ...]
    figure: str | None = None
    min_scale: str = "default"

    def __post_init__(self) -> None:
        if not self.parts:
            raise ValueError(f"ClaimSpec {self.id!r}: parts must hold at least one Comparison")
        statistics = {part.rule.statistic for part in self.parts}
        if len(statistics) > 1:
            raise ValueError(
                f"ClaimSpec {self.id!r}: parts must share one statistic, got {sorted(statistics)}"
            )

    def arms(self) -> list[str]:
        return list(dict.fromkeys(arm for part in self.parts for arm in part.arms()))

    def decide(self, per_run: pd.Series) -> Decision:
        """One decision: the single part's, or the conjunction of all parts (:func:`pglab.stats.all_of`)."""
        decisions = [part.decide(per_run) for part in self.parts]
        if len(decisions) == 1:
            return decisions[0]
        return all_of(decisions, rule=f"{self.quantity}: " + " AND ".join(d.rule for d in decisions))


def arm_means(per_run: pd.Series, arms: Sequence[str], statistic: str = "mean") -> dict[str, float]:
    """``statistic`` (mean, median or iqm) over the runs of each arm to 4 significant digits (the measured
    values shown beside a verdict)."""
    func = {"mean": np.mean, "median": np.median, "iqm": iqm}[statistic]
    return {arm: float(f"{func(runs_of(per_run, arm)):.4g}") for arm in arms}


def record(
    claims: Claims, specs: Sequence[ClaimSpec], per_run: Mapping[str, pd.Series | None]
) -> list[Claim]:
    """Decide every spec on ``per_run[spec.quantity]`` and record it; a quantity mapped to None (not measured
    at this scale) records the claim as "not checked"."""
    out = []
    for spec in specs:
        if spec.quantity not in per_run:
            raise ValueError(
                f"claim {spec.id!r} is decided on {spec.quantity!r}, not among {sorted(per_run)}"
            )
        values = per_run[spec.quantity]
        decision = None if values is None else spec.decide(values)
        statistic = spec.parts[0].rule.statistic  # a spec's parts share their statistic
        measured = None if values is None else arm_means(values, spec.arms(), statistic)
        out.append(
            claims.reproduction(
                spec.id,
                source=spec.source,
                statement=spec.statement,
                decision=decision,
                measured=measured,
                figure=spec.figure,
                min_scale=spec.min_scale,
            )
        )
    return out


def claims_table(specs: Sequence[ClaimSpec]) -> pd.DataFrame:
    """The declared claims (id, source, statement, quantity, rule in words) for display before training."""
    rows = [
        {
            "id": s.id,
            "source": s.source,
            "statement": s.statement,
            "decided on": s.quantity,
            "rule": " AND ".join(_describe(p) for p in s.parts),
        }
        for s in specs
    ]
    return pd.DataFrame(rows)


def _describe(part: Comparison) -> str:
    if isinstance(part.rule, Ordering):
        return part.rule.describe(part.a, part.b)
    if isinstance(part.rule, Threshold):
        return part.rule.describe(part.a)
    return part.rule.describe(part.a, part.b if part.target is None else f"{part.target:g}")


def verdict_of(claims: Claims, claim_id: str) -> Claim:
    """The recorded claim ``claim_id`` (for discussion text rendered from verdicts)."""
    for claim in claims.items:
        if claim.id == claim_id:
            return claim
    raise KeyError(f"no claim {claim_id!r}; have {[c.id for c in claims.items]}")


def interval_text(claim: Claim, digits: int = 1) -> str:
    """ "[lo, hi]" of a claim's 95% interval, or "no interval" (too few runs)."""
    if claim.interval is None:
        return "no interval"
    low, high = claim.interval
    return f"[{low:.{digits}f}, {high:.{digits}f}]"
