"""Claims: a source document's statements, each checked against measured results.

A notebook states every claim of its source as a :class:`Claim` and writes them to ``claims.json``. A claim
has a ``kind``:

- ``check``: an identity against an oracle (a closed form, finite differences, a linear solve, another library
  on identical inputs). Verdicts ``holds`` / ``fails`` / ``not checked``.
- ``reproduction``: an empirical statement of a source document about learning results, decided by a rule of
  :mod:`pglab.stats` declared with the claim (an interval over independent runs). Verdicts ``reproduced`` /
  ``not reproduced`` / ``inconclusive`` / ``not checked``.

A claim that does not reproduce is data, not a bug to hide: its verdict and measured value are kept.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pglab.experiment import SCALES, current_scale, validate_scale
from pglab.stats import Decision, Equivalence, Ordering, Threshold, all_of, iqm, runs_of

KINDS = ("check", "reproduction")
REPRODUCTION_VERDICTS = ("reproduced", "not reproduced", "inconclusive", "not checked")
CHECK_VERDICTS = ("holds", "fails", "not checked")
VERDICTS = {"reproduction": REPRODUCTION_VERDICTS, "check": CHECK_VERDICTS}
CLAIM_KEYS = (
    "id",
    "source",
    "statement",
    "expected",
    "measured",
    "verdict",
    "kind",
    "n",
    "rule",
    "interval",
    "figure",
)


@dataclass(frozen=True)
class Claim:
    """One checked statement; ``measured`` is a number, a string or a small list/dict of numbers."""

    id: str
    source: str
    statement: str
    expected: str
    measured: Any
    verdict: str
    kind: str
    n: int | None = None
    """Independent runs behind the measurement (None where there are none, e.g. a closed form)."""
    rule: str = ""
    """The decision rule in words."""
    interval: list[float] | None = None
    """[lo, hi]: the 95% CI of the decisive statistic, or None."""
    figure: str | None = None
    """Stem of the figure (beside claims.json) the claim is about."""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"Claim {self.id!r}: kind must be one of {KINDS}, got {self.kind!r}")
        if self.verdict not in VERDICTS[self.kind]:
            raise ValueError(
                f"Claim {self.id!r}: a {self.kind}'s verdict must be one of {VERDICTS[self.kind]}, got {self.verdict!r}"
            )
        for name in ("id", "source", "statement", "expected", "rule"):
            if not isinstance(getattr(self, name), str) or not getattr(self, name):
                raise ValueError(f"Claim.{name} must be a non-empty string, got {getattr(self, name)!r}")
        if self.n is not None and (not isinstance(self.n, int) or isinstance(self.n, bool) or self.n < 1):
            raise ValueError(f"Claim {self.id!r}: n must be a positive int or None, got {self.n!r}")
        if self.interval is not None and (len(self.interval) != 2 or self.interval[0] > self.interval[1]):
            raise ValueError(
                f"Claim {self.id!r}: interval must be [lo, hi] with lo <= hi, got {self.interval!r}"
            )


def _plain(value: Any) -> Any:
    """Numbers and containers as plain JSON values (numpy scalars become floats, NaN becomes None)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if hasattr(value, "item") and callable(value.item):
        value = value.item()
    if isinstance(value, float):
        return None if math.isnan(value) else float(f"{value:.6g}")
    return value


class Claims:
    """The claims of one notebook, decided at the current scale.

    ``check(...)`` records an identity (holds / fails); ``reproduction(...)`` records an empirical claim whose
    verdict its declared rule decides from per-run values. A claim whose ``min_scale`` is above the current
    scale (e.g. a learning result at ``smoke`` scale) is recorded as ``not checked`` with its measured value.
    """

    def __init__(self, notebook: str, scale: str | None = None) -> None:
        self.notebook = notebook
        self.scale = validate_scale(scale or current_scale())
        self.items: list[Claim] = []

    def _add(self, claim: Claim) -> Claim:
        if any(c.id == claim.id for c in self.items):
            raise ValueError(f"claim id {claim.id!r} is used twice in {self.notebook}")
        self.items.append(claim)
        return claim

    def _checked_at(self, min_scale: str) -> bool:
        validate_scale(min_scale)
        return SCALES.index(self.scale) >= SCALES.index(min_scale)

    def check(
        self,
        id: str,
        *,
        source: str,
        statement: str,
        expected: str,
        measured: Any = None,
        holds: bool | None = None,
        decision: Decision | None = None,
        rule: str | None = None,
        n: int | None = None,
        figure: str | None = None,
        min_scale: str = "smoke",
    ) -> Claim:
        """Record an identity against an oracle: ``holds`` (None: could not be checked), or a ``decision`` of a
        :mod:`pglab.stats` rule over runs ("pglab's X learns like library Y"), which holds only if the rule
        establishes it (``reproduced``); an inconclusive interval fails, since the identity was not shown."""
        interval = None
        if decision is not None:
            if holds is not None:
                raise ValueError(f"claim {id!r}: give holds= or decision=, not both")
            holds = decision.verdict == "reproduced"
            rule, n = rule or decision.rule, decision.n
            interval = None if decision.interval is None else [_plain(v) for v in decision.interval]
            measured = decision.estimate if measured is None else measured
        if holds is None or not self._checked_at(min_scale):
            verdict = "not checked"
        else:
            verdict = "holds" if bool(holds) else "fails"
        claim = Claim(
            id,
            source,
            statement,
            expected,
            _plain(measured),
            verdict,
            "check",
            n,
            rule or expected,
            interval,
            figure,
        )
        return self._add(claim)

    def reproduction(
        self,
        id: str,
        *,
        source: str,
        statement: str,
        decision: Decision | None,
        measured: Any = None,
        figure: str | None = None,
        min_scale: str = "default",
    ) -> Claim:
        """Record an empirical claim decided by a rule of :mod:`pglab.stats` (``decision = rule.decide(...)``).

        ``measured`` defaults to the decision's point estimate; pass per-arm numbers to show more. A
        ``decision`` of None (the data could not be had) is ``not checked``.
        """
        if decision is None:
            verdict, expected, n, interval = "not checked", "(no data)", None, None
        else:
            verdict = decision.verdict if self._checked_at(min_scale) else "not checked"
            expected, n = decision.rule, decision.n
            interval = None if decision.interval is None else [_plain(v) for v in decision.interval]
        if measured is None and decision is not None:
            measured = decision.estimate
        claim = Claim(
            id,
            source,
            statement,
            expected,
            _plain(measured),
            verdict,
            "reproduction",
            n,
            expected,
            interval,
            figure,
        )
        return self._add(claim)

    def counts(self) -> dict[str, dict[str, int]]:
        """Verdict counts per kind, e.g. ``{"reproduction": {"reproduced": 3, ...}, "check": {...}}``."""
        out = {kind: dict.fromkeys(VERDICTS[kind], 0) for kind in KINDS}
        for claim in self.items:
            out[claim.kind][claim.verdict] += 1
        return out

    def frame(self) -> pd.DataFrame:
        """The claims as a table (for display in the notebook)."""
        return pd.DataFrame([asdict(c) for c in self.items], columns=list(CLAIM_KEYS))

    def _repr_html_(self) -> str:
        return self.frame().to_html(index=False)

    def write(self, folder: str | os.PathLike) -> Path:
        """Write ``claims.json`` (a JSON list of objects with exactly :data:`CLAIM_KEYS`) atomically."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        target = folder / "claims.json"
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=folder)
        with os.fdopen(fd, "w") as handle:
            json.dump([asdict(c) for c in self.items], handle, indent=2)
            handle.write("\n")
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; claims are meant to be read by everyone
        os.replace(tmp, target)
        return target


def read_claims(path: str | os.PathLike) -> list[Claim]:
    """Load a ``claims.json``, checking its schema."""
    data = json.loads(Path(path).read_text())
    if not isinstance(data, list):
        raise ValueError(f"{path}: claims.json must hold a JSON list, got {type(data).__name__}")
    claims = []
    for item in data:
        if set(item) != set(CLAIM_KEYS):
            raise ValueError(f"{path}: claim keys must be exactly {CLAIM_KEYS}, got {sorted(item)}")
        claims.append(Claim(**item))
    return claims


# --------------------------------------------------------------------------------------------------
# Claims declared as data before measuring, decided from per-run values
# --------------------------------------------------------------------------------------------------
#
# A notebook writes its claim list near the top, before any training cell, as ClaimSpec objects: id, source,
# statement, the per-run quantity it is decided on, and its rule as one or more Comparisons (a rule of
# pglab.stats applied to named arms). After training, record() decides each spec from a Series of per-run values
# indexed by (arm, seed) and writes it to the notebook's Claims. A conjunction ("A < B < C") is decided by
# pglab.stats.all_of over its parts.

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
