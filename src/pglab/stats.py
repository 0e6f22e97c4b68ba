"""Decision rules for claims: an interval over independent runs decides, never a point comparison.

A notebook declares a rule (:class:`Ordering`, :class:`Equivalence` or :class:`Threshold`) together with its
claim, before anything is measured, then hands the rule one number per run (a per-run summary such as
:func:`final_performance`). The rule returns a :class:`Decision`: the point estimate, the 95% confidence
interval of the decisive statistic, n, the rule in words, and a verdict:

- ``reproduced`` when the interval lies wholly on the claim's side of the boundary,
- ``not reproduced`` when it lies wholly on the other side,
- ``inconclusive`` when it contains the boundary (or there are too few runs to form an interval).

Intervals are BCa bootstrap intervals over runs (``scipy.stats.bootstrap``, seeded), as recommended for the
few-run regime by Agarwal et al. 2021 (rliable) and Efron & Tibshirani 1993; see reference ``statistics.md``.
The bootstrap under-covers with few runs (on normal runs, 73% instead of 95% at n = 3, 84% at n = 5, 91% at
n = 10; ``tests/test_stats.py``), so a
rule on the mean reports the hull of the bootstrap interval and the Student-t one (Welch's for two unpaired
arms), which is exact for normal runs at any n: with few runs the t-interval's width governs, with many the
two agree. Medians and IQMs keep the bootstrap interval alone.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from scipy import stats as scipy_stats

REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE = "reproduced", "not reproduced", "inconclusive"

#: Coverage of every interval a rule reports.
CONFIDENCE = 0.95
#: Bootstrap resamples; 10,000 keeps the Monte Carlo error of a 95% endpoint well below its sampling error.
N_RESAMPLES = 10_000
#: Seed of every bootstrap, so a rebuild gives the same interval.
BOOTSTRAP_SEED = 20261216
#: Fewer runs than this cannot form an interval: the verdict is inconclusive.
MIN_RUNS = 3

STATISTICS = ("mean", "median", "iqm")


def iqm(values: np.ndarray, axis: int = -1) -> np.ndarray:
    """Interquartile mean: the mean of the middle 50% of the values (rliable's IQM, robust to a few collapses)."""
    return scipy_stats.trim_mean(values, 0.25, axis=axis)


_STATISTIC = {"mean": np.mean, "median": np.median, "iqm": iqm}


@dataclass(frozen=True)
class Decision:
    """What a rule decided: verdict, point estimate, 95% interval of the decisive statistic, n, the rule."""

    verdict: str
    estimate: float
    interval: tuple[float, float] | None
    n: int
    rule: str


def _as_runs(values: Sequence[float] | np.ndarray | pd.Series, name: str) -> np.ndarray:
    array = np.asarray(values, dtype=float).ravel()
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite per-run values, got {array.tolist()!r}")
    return array


def confidence_interval(
    samples: tuple[np.ndarray, ...], statistic, *, paired: bool = False
) -> tuple[float, float] | None:
    """The BCa bootstrap 95% interval of ``statistic(*samples)``; None if any sample has < MIN_RUNS runs.

    A sample whose values are all equal gives the degenerate interval [v, v] (the bootstrap cannot vary it).
    Unpaired samples are resampled independently; paired ones by shared index (the per-seed pairing).
    """
    if min(len(s) for s in samples) < MIN_RUNS:
        return None
    if all(np.ptp(s) == 0 for s in samples):
        value = float(statistic(*samples, axis=-1))
        return value, value
    for method in ("BCa", "percentile"):  # BCa is undefined on near-degenerate data (NaN): fall back
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # BCa's warning on such data; the NaN is handled here
            result = scipy_stats.bootstrap(
                samples,
                statistic,
                paired=paired,
                vectorized=True,
                confidence_level=CONFIDENCE,
                n_resamples=N_RESAMPLES,
                method=method,
                rng=np.random.default_rng(BOOTSTRAP_SEED),
            )
        low, high = result.confidence_interval
        if math.isfinite(low) and math.isfinite(high):
            break
    return float(low), float(high)


def student_t_interval(samples: tuple[np.ndarray, ...]) -> tuple[float, float] | None:
    """The Student-t 95% interval of mean(x) for one sample, or Welch's of mean(x) − mean(y) for two unpaired
    ones (``scipy.stats.ttest_1samp`` / ``ttest_ind(equal_var=False)``); None if any has < MIN_RUNS runs.

    Samples whose values are all equal give the degenerate interval of their (difference of) means.
    """
    if not 1 <= len(samples) <= 2:
        raise ValueError(f"student_t_interval takes one or two samples, got {len(samples)}")
    if min(len(s) for s in samples) < MIN_RUNS:
        return None
    if all(np.ptp(s) == 0 for s in samples):
        value = float(samples[0][0] - (samples[1][0] if len(samples) == 2 else 0.0))
        return value, value
    if len(samples) == 1:
        result = scipy_stats.ttest_1samp(samples[0], 0.0)
    else:
        result = scipy_stats.ttest_ind(*samples, equal_var=False)
    interval = result.confidence_interval(CONFIDENCE)
    return float(interval.low), float(interval.high)


def _with_t_interval(
    interval: tuple[float, float] | None,
    statistic: str,
    samples: tuple[np.ndarray, ...],
    sign: float = 1.0,
    shift: float = 0.0,
) -> tuple[float, float] | None:
    """For the mean, the hull of the bootstrap ``interval`` and the t-interval of ``sign`` × (mean of the
    ``samples``, or their difference) − ``shift``, the same quantity; other statistics keep ``interval``."""
    if statistic != "mean" or interval is None:
        return interval
    t = student_t_interval(samples)
    ends = sorted((sign * t[0] - shift, sign * t[1] - shift))
    return min(interval[0], ends[0]), max(interval[1], ends[1])


def _verdict(
    interval: tuple[float, float] | None, low_bound: float, high_bound: float, *, closed: bool = False
) -> str:
    """Reproduced if the interval lies inside (low_bound, high_bound) (``closed``: [low_bound, high_bound]),
    not reproduced if it lies wholly outside, inconclusive otherwise (or without an interval)."""
    if interval is None:
        return INCONCLUSIVE
    low, high = interval
    inside = (low >= low_bound and high <= high_bound) if closed else (low > low_bound and high < high_bound)
    outside = high < low_bound or low > high_bound  # an interval touching the boundary does not decide
    if inside:
        return REPRODUCED
    if outside:
        return NOT_REPRODUCED
    return INCONCLUSIVE


def _method(statistic: str) -> str:
    """How a rule on ``statistic`` forms its interval, for its text."""
    return "BCa bootstrap ∪ t" if statistic == "mean" else "BCa bootstrap"


def _check_statistic(statistic: str) -> None:
    if statistic not in STATISTICS:
        raise ValueError(f"statistic must be one of {STATISTICS}, got {statistic!r}")


@dataclass(frozen=True)
class Ordering:
    """ "A is better than B": the 95% CI of statistic(A) − statistic(B) against 0 (lower is better if asked).

    ``paired=True`` when the two arms share seeds *and* the design pairs them (same seed drives the same
    environment stream); the interval is then over per-seed differences.
    """

    higher_is_better: bool = True
    paired: bool = False
    statistic: str = "mean"

    def __post_init__(self) -> None:
        _check_statistic(self.statistic)

    def describe(self, a: str = "A", b: str = "B") -> str:
        high, low = (a, b) if self.higher_is_better else (b, a)
        pairing = "paired by seed" if self.paired else "over runs"
        return (
            f"{a} {'above' if self.higher_is_better else 'below'} {b}: 95% CI ({pairing}, {_method(self.statistic)}) of"
            f" {self.statistic}({high}) − {self.statistic}({low}); reproduced if > 0, not reproduced if < 0,"
            " else inconclusive"
        )

    def decide(self, a, b, *, names: tuple[str, str] = ("A", "B")) -> Decision:
        a, b = _as_runs(a, names[0]), _as_runs(b, names[1])
        sign = 1.0 if self.higher_is_better else -1.0
        func = _STATISTIC[self.statistic]
        if self.paired:
            if len(a) != len(b):
                raise ValueError(f"paired arms need equal run counts, got {len(a)} and {len(b)}")
            diff = sign * (a - b)
            interval = confidence_interval((diff,), lambda d, axis=-1: func(d, axis=axis))
            interval = _with_t_interval(interval, self.statistic, (diff,))
            estimate = float(func(diff))
        else:
            interval = confidence_interval(
                (a, b), lambda x, y, axis=-1: sign * (func(x, axis=axis) - func(y, axis=axis))
            )
            interval = _with_t_interval(interval, self.statistic, (a, b), sign=sign)
            estimate = float(sign * (func(a) - func(b)))
        return Decision(
            _verdict(interval, 0.0, math.inf), estimate, interval, min(len(a), len(b)), self.describe(*names)
        )


@dataclass(frozen=True)
class Equivalence:
    """ "A is about X" / "A matches B": the 95% CI of statistic(A) − X (or − statistic(B)) inside ±margin.

    ``margin`` is fixed in advance from the source (its own ±, its rounding, a stated factor) and
    ``margin_source`` says which. With ``relative=True`` the margin is a fraction of X. A non-significant
    difference is never equivalence: the whole interval must lie inside the margin.
    """

    margin: float
    margin_source: str
    relative: bool = False
    statistic: str = "mean"
    paired: bool = False

    def __post_init__(self) -> None:
        _check_statistic(self.statistic)
        if not (isinstance(self.margin, int | float) and self.margin > 0 and math.isfinite(self.margin)):
            raise ValueError(f"Equivalence.margin must be a positive finite number, got {self.margin!r}")
        if not self.margin_source:
            raise ValueError("Equivalence.margin_source must say where the margin comes from")

    def _bound(self, target: float) -> float:
        return self.margin * abs(target) if self.relative else self.margin

    def describe(self, a: str = "A", b: str = "X", target: float | None = None) -> str:
        width = f"±{self.margin:g}×|{b}|" if self.relative else f"±{self.margin:g}"
        return (
            f"95% CI ({_method(self.statistic)}) of {self.statistic}({a}) − {b} inside {width}"
            f" ({self.margin_source}): reproduced if inside,"
            " not reproduced if wholly outside, else inconclusive"
        )

    def decide(
        self, a, *, target: float | None = None, b=None, names: tuple[str, str] = ("A", "B")
    ) -> Decision:
        if (target is None) == (b is None):
            raise ValueError("Equivalence.decide needs exactly one of target= (a number) or b= (runs)")
        a = _as_runs(a, names[0])
        func = _STATISTIC[self.statistic]
        if b is None:
            bound = self._bound(float(target))
            interval = confidence_interval((a,), lambda x, axis=-1: func(x, axis=axis) - target)
            interval = _with_t_interval(interval, self.statistic, (a,), shift=float(target))
            estimate = float(func(a) - target)
            rule = self.describe(names[0], f"{target:g}")
        else:
            b = _as_runs(b, names[1])
            bound = self._bound(float(func(b)))
            if self.paired:
                diff = a - b
                interval = confidence_interval((diff,), lambda d, axis=-1: func(d, axis=axis))
                interval = _with_t_interval(interval, self.statistic, (diff,))
            else:
                interval = confidence_interval(
                    (a, b), lambda x, y, axis=-1: func(x, axis=axis) - func(y, axis=axis)
                )
                interval = _with_t_interval(interval, self.statistic, (a, b))
            estimate = float(func(a) - func(b))
            rule = self.describe(*names)
        n = len(a) if b is None else min(len(a), len(b))
        return Decision(_verdict(interval, -bound, bound), estimate, interval, n, rule)


@dataclass(frozen=True)
class Threshold:
    """ "A reaches T": the 95% CI of statistic(A) above T (or below, with ``above=False``).

    ``value_source`` names where T comes from (the source's number, or the env's ``reward_threshold``).
    """

    value: float
    value_source: str
    above: bool = True
    statistic: str = "mean"

    def __post_init__(self) -> None:
        _check_statistic(self.statistic)
        if not math.isfinite(self.value):
            raise ValueError(f"Threshold.value must be finite, got {self.value!r}")
        if not self.value_source:
            raise ValueError("Threshold.value_source must say where the threshold comes from")

    def describe(self, a: str = "A") -> str:
        side = ">" if self.above else "<"
        return (
            f"95% CI ({_method(self.statistic)}) of {self.statistic}({a}) {side}= {self.value:g} ({self.value_source}):"
            " reproduced if the CI lies"
            f" wholly {'at or above' if self.above else 'at or below'} it, not reproduced if wholly on the other side,"
            " else inconclusive"
        )

    def decide(self, a, *, name: str = "A") -> Decision:
        a = _as_runs(a, name)
        func = _STATISTIC[self.statistic]
        interval = _with_t_interval(
            confidence_interval((a,), lambda x, axis=-1: func(x, axis=axis)), self.statistic, (a,)
        )
        bounds = (self.value, math.inf) if self.above else (-math.inf, self.value)
        verdict = _verdict(interval, *bounds, closed=True)
        return Decision(verdict, float(func(a)), interval, len(a), self.describe(name))


def all_of(decisions: Sequence[Decision], rule: str | None = None) -> Decision:
    """A conjunction ("A < B < C"): reproduced if every part is, not reproduced if any part is not.

    The reported estimate and interval are those of the deciding part: the first failing part, else the first
    inconclusive one, else the first part.
    """
    if not decisions:
        raise ValueError("all_of needs at least one decision")
    verdicts = [d.verdict for d in decisions]
    if NOT_REPRODUCED in verdicts:
        pick = decisions[verdicts.index(NOT_REPRODUCED)]
        verdict = NOT_REPRODUCED
    elif INCONCLUSIVE in verdicts:
        pick = decisions[verdicts.index(INCONCLUSIVE)]
        verdict = INCONCLUSIVE
    else:
        pick, verdict = decisions[0], REPRODUCED
    text = rule or " AND ".join(d.rule for d in decisions)
    return Decision(verdict, pick.estimate, pick.interval, min(d.n for d in decisions), text)


def valid_only_if(decision: Decision, valid: bool, condition: str) -> Decision:
    """``decision`` if its measurement was valid, else the same estimate and interval as inconclusive.

    For a rule that is only meaningful under a condition stated with the claim (e.g. wall-clock compared only
    on a machine that was not busy): ``condition`` is added to the rule's text either way.
    """
    rule = f"{decision.rule}; decided only if {condition}"
    if valid:
        return replace(decision, rule=rule)
    return replace(decision, verdict=INCONCLUSIVE, rule=f"{rule} (it was not, so inconclusive)")


def final_performance(
    episodes: pd.DataFrame,
    *,
    fraction: float = 0.1,
    by: Sequence[str] = ("variant", "seed"),
    value: str = "return",
) -> pd.Series:
    """Per run: the mean of ``value`` over the last ``fraction`` of its training episodes.

    The robust summary of reference ``statistics.md`` (the maximum of a smoothed curve is biased upward and
    grows with noise). Returns a Series indexed by ``by``.
    """
    if not 0 < fraction <= 1:
        raise ValueError(f"fraction must be in (0, 1], got {fraction!r}")
    by = list(by)

    def tail_mean(group: pd.DataFrame) -> float:
        k = max(1, math.ceil(len(group) * fraction))
        return float(group.sort_values("episode")[value].iloc[-k:].mean())

    return episodes.groupby(by)[["episode", value]].apply(tail_mean)


def time_to_threshold(
    episodes: pd.DataFrame,
    threshold: float,
    window: int = 10,
    train_wall_s: pd.Series | None = None,
) -> pd.DataFrame:
    """Per run (variant, seed): when the mean return of its last ``window`` training episodes (a full window)
    first reaches ``threshold``, right-censored at the run's budget.

    Columns: ``variant, seed``; ``episode`` (1-based count of episodes trained), ``wall_s`` and ``env_steps``
    (of the episode table, where it has them) at that episode, NaN if never reached; ``reached``; ``episodes``
    (the run's budget); ``train_wall_s`` (from the given Series indexed by (variant, seed), else the run's last
    ``wall_s``); ``episode_or_budget`` and ``wall_or_budget``: the time to the threshold, or the whole budget
    for a run that never got there. A failure needs at least its budget, so medians over these count it as
    late, not as missing (reference ``statistics.md``, time-to-threshold with failures).
    """
    if isinstance(window, bool) or not isinstance(window, int) or window < 1:
        raise ValueError(f"time_to_threshold: window must be an int >= 1, got {window!r}")
    if not math.isfinite(threshold):
        raise ValueError(f"time_to_threshold: threshold must be finite, got {threshold!r}")
    missing = [c for c in ("variant", "seed", "episode", "return") if c not in episodes.columns]
    if missing:
        raise ValueError(f"time_to_threshold: the episode table lacks columns {missing}")
    rows = []
    for (variant, seed), run in episodes.groupby(["variant", "seed"], sort=False):
        run = run.sort_values("episode")
        moving = run["return"].rolling(window, min_periods=window).mean().to_numpy()
        hits = np.flatnonzero(moving >= threshold)
        first = int(hits[0]) if len(hits) else None

        def at_first(column: str, run: pd.DataFrame = run, first: int | None = first) -> float:
            return math.nan if first is None or column not in run else float(run[column].iloc[first])

        if train_wall_s is not None:
            budget_wall = float(train_wall_s.loc[(variant, seed)])
        else:
            budget_wall = float(run["wall_s"].iloc[-1]) if "wall_s" in run else math.nan
        rows.append(
            {
                "variant": variant,
                "seed": seed,
                "episode": math.nan if first is None else float(first + 1),
                "wall_s": at_first("wall_s"),
                "env_steps": at_first("env_steps"),
                "reached": first is not None,
                "episodes": len(run),
                "train_wall_s": budget_wall,
            }
        )
    out = pd.DataFrame(rows)
    out["episode_or_budget"] = out["episode"].where(out["reached"], out["episodes"]).astype(float)
    out["wall_or_budget"] = out["wall_s"].where(out["reached"], out["train_wall_s"]).astype(float)
    return out


def runs_of(per_run: pd.Series, variant: str) -> np.ndarray:
    """The per-run values of one variant (ordered by seed), from a Series indexed by (variant, seed)."""
    if variant not in per_run.index.get_level_values(0):
        raise KeyError(
            f"no runs of variant {variant!r}; have {sorted(set(per_run.index.get_level_values(0)))}"
        )
    return per_run.xs(variant, level=0).sort_index().to_numpy(dtype=float)
