"""Decision rules of pglab.stats: nominal coverage on simulated runs, and the three verdicts of each rule."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats as scipy_stats

from pglab.stats import (
    INCONCLUSIVE,
    NOT_REPRODUCED,
    REPRODUCED,
    Equivalence,
    Ordering,
    Threshold,
    all_of,
    confidence_interval,
    final_performance,
    iqm,
    runs_of,
    student_t_interval,
    time_to_threshold,
    valid_only_if,
)

REPS = 600  # Monte Carlo replications: SE of a 95% coverage estimate = sqrt(.95*.05/600) ≈ 0.89%
TOLERANCE = 3 * 0.0089


def _coverage(draw, truth, statistic, paired=False) -> float:
    rng = np.random.default_rng(7)
    hits = 0
    for _ in range(REPS):
        low, high = confidence_interval(draw(rng), statistic, paired=paired)
        hits += low <= truth <= high
    return hits / REPS


def test_mean_interval_covers_at_the_nominal_rate():
    """n = 50 normal runs with known mean 2: the bootstrap's coverage is within 3 Monte Carlo SE of 95%."""
    coverage = _coverage(lambda r: (r.normal(2.0, 1.0, 50),), 2.0, lambda x, axis=-1: x.mean(axis=axis))
    assert abs(coverage - 0.95) <= TOLERANCE, coverage


def test_unpaired_difference_interval_covers_at_the_nominal_rate():
    def draw(r):
        return r.normal(1.0, 1.0, 50), r.exponential(1.0, 50)  # true difference 1 − 1 = 0, one arm skewed

    coverage = _coverage(draw, 0.0, lambda a, b, axis=-1: a.mean(axis=axis) - b.mean(axis=axis))
    assert abs(coverage - 0.95) <= TOLERANCE, coverage


def test_with_few_runs_the_bootstrap_under_covers_and_the_rules_do_not():
    """n = 3 normal runs: the BCa bootstrap alone covers the mean far below 95%; a rule on the mean (its hull
    with the Student-t interval, exact for normal runs) covers at the nominal rate, as does an unpaired ordering
    of a normal and a skewed arm (Welch)."""
    rng = np.random.default_rng(7)
    bootstrap = rule = ordering = 0
    for _ in range(REPS):
        x = rng.normal(2.0, 1.0, 3)
        low, high = confidence_interval((x,), lambda v, axis=-1: v.mean(axis=axis))
        bootstrap += low <= 2.0 <= high
        low, high = Threshold(0.0, "x").decide(x).interval
        rule += low <= 2.0 <= high
        low, high = Ordering().decide(rng.normal(1.0, 1.0, 3), rng.exponential(1.0, 3)).interval
        ordering += low <= 0.0 <= high
    assert bootstrap / REPS < 0.85, bootstrap / REPS
    assert rule / REPS >= 0.95 - TOLERANCE, rule / REPS
    assert ordering / REPS >= 0.95 - TOLERANCE, ordering / REPS


def test_student_t_interval_by_hand():
    """One sample: mean ± t(0.975, n − 1) s / √n. Two: Welch's difference ± t(0.975, ν) √(s₁²/n₁ + s₂²/n₂),
    with the Welch–Satterthwaite ν."""
    x, y = np.array([1.0, 2.0, 4.0, 7.0]), np.array([0.0, 3.0, 3.5])
    half = scipy_stats.t.ppf(0.975, 3) * x.std(ddof=1) / 2.0
    assert np.allclose(student_t_interval((x,)), (x.mean() - half, x.mean() + half), rtol=1e-12)
    vx, vy = x.var(ddof=1) / 4, y.var(ddof=1) / 3
    nu = (vx + vy) ** 2 / (vx**2 / 3 + vy**2 / 2)
    half = scipy_stats.t.ppf(0.975, nu) * np.sqrt(vx + vy)
    d = x.mean() - y.mean()
    assert np.allclose(student_t_interval((x, y)), (d - half, d + half), rtol=1e-12)
    assert student_t_interval((np.full(3, 5.0), np.full(4, 2.0))) == (3.0, 3.0)
    assert student_t_interval((x[:2],)) is None


def test_rules_on_the_mean_report_the_hull_of_bootstrap_and_t_and_others_the_bootstrap():
    a, b = np.array([10.0, 12.0, 30.0]), np.array([9.0, 10.0, 11.0])
    boot = confidence_interval((a, b), lambda u, v, axis=-1: v.mean(axis=axis) - u.mean(axis=axis))
    t_low, t_high = student_t_interval((a, b))
    lower = Ordering(higher_is_better=False).decide(a, b)  # the statistic is mean(b) − mean(a)
    assert lower.interval == (min(boot[0], -t_high), max(boot[1], -t_low))
    assert lower.interval[0] < boot[0]  # with 3 runs the t-interval is the wider
    target = Equivalence(5.0, "x").decide(a, target=12.0)
    t_low, t_high = student_t_interval((a,))
    assert np.isclose(target.interval[0], t_low - 12.0) and np.isclose(target.interval[1], t_high - 12.0)
    median = Ordering(statistic="median").decide(a, b)
    assert median.interval == confidence_interval(
        (a, b), lambda u, v, axis=-1: np.median(u, axis=axis) - np.median(v, axis=axis)
    )
    assert "BCa bootstrap ∪ t" in lower.rule and "∪ t" not in median.rule


def test_paired_interval_uses_the_pairing():
    """A shared per-seed offset (large) cancels in the paired difference but widens the unpaired one."""
    rng = np.random.default_rng(3)
    seed_effect = rng.normal(0, 10, 20)
    a = seed_effect + 0.5 + rng.normal(0, 0.2, 20)
    b = seed_effect + rng.normal(0, 0.2, 20)
    paired = Ordering(paired=True).decide(a, b)
    unpaired = Ordering(paired=False).decide(a, b)
    assert paired.verdict == REPRODUCED and paired.interval[0] > 0.3
    assert unpaired.verdict == INCONCLUSIVE
    assert np.isclose(paired.estimate, np.mean(a - b))


def test_ordering_gives_each_verdict():
    rng = np.random.default_rng(0)
    high, low = rng.normal(10, 1, 12), rng.normal(0, 1, 12)
    assert Ordering().decide(high, low).verdict == REPRODUCED
    assert Ordering().decide(low, high).verdict == NOT_REPRODUCED
    assert Ordering().decide(low, rng.normal(0, 1, 12)).verdict == INCONCLUSIVE
    assert Ordering(higher_is_better=False).decide(low, high).verdict == REPRODUCED
    decision = Ordering().decide(high, low, names=("PPO", "REINFORCE"))
    assert decision.n == 12 and "PPO" in decision.rule and decision.interval[0] < decision.estimate


def test_equivalence_needs_the_whole_interval_inside_the_margin():
    rng = np.random.default_rng(1)
    close = rng.normal(495, 5, 20)
    assert Equivalence(27, "seed 001: ±27").decide(close, target=495).verdict == REPRODUCED
    assert Equivalence(27, "seed 001: ±27").decide(close - 100, target=495).verdict == NOT_REPRODUCED
    noisy = rng.normal(495, 80, 5)  # not significantly different, but far too uncertain to be equivalent
    assert Equivalence(27, "seed 001: ±27").decide(noisy, target=495).verdict == INCONCLUSIVE
    relative = Equivalence(1.0, "within a factor 2", relative=True)
    assert relative.decide(close, b=close + 3).verdict == REPRODUCED
    with pytest.raises(ValueError, match="exactly one of target"):
        Equivalence(1, "x").decide(close)
    with pytest.raises(ValueError, match="margin must be a positive"):
        Equivalence(0, "x")


def test_threshold_gives_each_verdict_and_is_inclusive_at_a_cap():
    assert Threshold(475, "CartPole-v1 reward_threshold").decide([500.0] * 10).verdict == REPRODUCED
    assert Threshold(500, "cap").decide([500.0] * 10).verdict == REPRODUCED  # every run at the cap reaches it
    assert Threshold(475, "x").decide([100.0, 110, 120, 130]).verdict == NOT_REPRODUCED
    assert Threshold(475, "x").decide([400.0, 500, 450, 490, 480]).verdict == INCONCLUSIVE
    assert Threshold(250, "x", above=False).decide([50.0, 60, 70]).verdict == REPRODUCED


def test_an_interval_touching_the_boundary_is_inconclusive():
    """Censored medians often give a bound exactly at 0: that neither confirms nor refutes the ordering."""
    tied = Ordering(statistic="median").decide([5.0, 5, 5, 5, 6], [5.0, 5, 5, 5, 5])
    assert tied.interval[0] == 0 and tied.verdict == INCONCLUSIVE
    assert Ordering(statistic="median").decide([5.0, 5, 5, 5, 5], [5.0, 5, 5, 5, 6]).verdict == INCONCLUSIVE


def test_too_few_runs_are_inconclusive():
    decision = Threshold(0, "x").decide([5.0, 6.0])
    assert decision.verdict == INCONCLUSIVE and decision.interval is None and decision.n == 2


def test_all_of_takes_the_deciding_part():
    yes = Threshold(0, "x").decide([5.0, 6.0, 7.0])
    maybe = Threshold(0, "x").decide([5.0, 6.0])
    no = Threshold(10, "x").decide([5.0, 6.0, 7.0])
    assert all_of([yes, yes]).verdict == REPRODUCED
    assert all_of([yes, maybe]).verdict == INCONCLUSIVE
    assert all_of([maybe, no]).verdict == NOT_REPRODUCED and all_of([maybe, no]).interval == no.interval


def test_an_invalid_measurement_is_inconclusive_whatever_it_shows():
    yes = Threshold(0, "x").decide([5.0, 6.0, 7.0])
    kept, voided = (
        valid_only_if(yes, True, "the machine was idle"),
        valid_only_if(yes, False, "the machine was idle"),
    )
    assert kept.verdict == REPRODUCED and voided.verdict == INCONCLUSIVE
    assert kept.interval == voided.interval == yes.interval and voided.estimate == yes.estimate
    assert kept.rule.endswith("decided only if the machine was idle") and "it was not" in voided.rule


def test_iqm_and_final_performance_by_hand():
    assert iqm(np.array([0.0, 1, 2, 3, 4, 5, 6, 100])) == pytest.approx(3.5)  # middle half: 2, 3, 4, 5
    episodes = pd.DataFrame(
        {
            "variant": ["a"] * 20 + ["b"] * 10,
            "seed": [0] * 10 + [1] * 10 + [0] * 10,
            "episode": list(range(10)) * 3,
            "return": list(range(10)) + [5.0] * 10 + list(range(10, 20)),
        }
    )
    per_run = final_performance(episodes, fraction=0.2)  # last 2 of 10 episodes
    assert per_run[("a", 0)] == 8.5 and per_run[("a", 1)] == 5.0 and per_run[("b", 0)] == 18.5
    assert runs_of(per_run, "a").tolist() == [8.5, 5.0]
    with pytest.raises(KeyError, match="no runs of variant 'c'"):
        runs_of(per_run, "c")
    with pytest.raises(ValueError, match="fraction must be in"):
        final_performance(episodes, fraction=0)


def test_non_finite_runs_are_an_error():
    with pytest.raises(ValueError, match="finite per-run values"):
        Threshold(0, "x").decide([1.0, float("nan"), 2.0])
    with pytest.raises(ValueError, match="statistic must be one of"):
        Ordering(statistic="max")


def _episodes(returns_by_run: dict[tuple[str, int], list[float]]) -> pd.DataFrame:
    """Episode tables by hand: episode i of a run ends at wall 0.5 (i + 1) s, after 10 (i + 1) env steps."""
    rows = [
        {
            "variant": v,
            "seed": s,
            "episode": i,
            "return": r,
            "wall_s": 0.5 * (i + 1),
            "env_steps": 10 * (i + 1),
        }
        for (v, s), returns in returns_by_run.items()
        for i, r in enumerate(returns)
    ]
    return pd.DataFrame(rows)


def test_time_to_threshold_by_hand():
    """Window 2, threshold 10. Run (a, 0): 2-episode means -, 5, 10, 5, 5, 10, so the 3rd episode (1.5 s, 30
    steps). (a, 1) never: censored at its 6 episodes and 3.0 s. (b, 0): its first full window (episodes 1-2,
    mean 10) reaches it at episode 2. (c, 0): a single episode is no full window."""
    table = _episodes(
        {("a", 0): [0, 10, 10, 0, 10, 10], ("a", 1): [0] * 6, ("b", 0): [10, 10], ("c", 0): [20]}
    )
    out = time_to_threshold(table, threshold=10.0, window=2).set_index(["variant", "seed"])
    assert out.loc[("a", 0), ["episode", "wall_s", "env_steps", "episode_or_budget", "wall_or_budget"]].tolist() == [
        3.0, 1.5, 30.0, 3.0, 1.5
    ]  # fmt: skip
    assert not out.loc[("a", 1), "reached"] and np.isnan(out.loc[("a", 1), "episode"])
    assert out.loc[("a", 1), ["episodes", "episode_or_budget", "wall_or_budget"]].tolist() == [6, 6.0, 3.0]
    assert out.loc[("b", 0), "episode"] == 2.0
    assert not out.loc[("c", 0), "reached"]  # one episode is no full window of 2


def test_time_to_threshold_censors_at_the_given_training_time():
    """A run's training time (e.g. with its test episodes or process start-up) can exceed its last episode's
    wall-clock; a run that never reaches the threshold is censored at the given time, one that does is not."""
    table = _episodes({("a", 0): [50, 50], ("b", 0): [1, 1]})
    train_wall = pd.Series({("a", 0): 4.0, ("b", 0): 9.5})
    out = time_to_threshold(table, 40.0, window=1, train_wall_s=train_wall).set_index("variant")
    assert out.loc["a", "wall_or_budget"] == 0.5 and out.loc["b", "wall_or_budget"] == 9.5


def test_time_to_threshold_without_wall_clock_columns_still_counts_episodes():
    table = _episodes({("a", 0): [0, 5, 9]}).drop(columns=["wall_s", "env_steps"])
    out = time_to_threshold(table, 5.0, window=1)
    assert out["episode"].tolist() == [2.0] and np.isnan(out["wall_s"].iloc[0])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"window": 0}, "window must be an int >= 1, got 0"),
        ({"window": 2.5}, "window must be an int >= 1, got 2.5"),
        ({"threshold": float("nan")}, "threshold must be finite, got nan"),
    ],
)
def test_time_to_threshold_rejects_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        time_to_threshold(_episodes({("a", 0): [1.0]}), **{"threshold": 1.0, "window": 1, **kwargs})


def test_time_to_threshold_names_missing_columns():
    with pytest.raises(ValueError, match=r"lacks columns \['return'\]"):
        time_to_threshold(pd.DataFrame({"variant": ["a"], "seed": [0], "episode": [0]}), 1.0, 1)
