"""Per-run summaries of notebook continuous_control_003 against hand-made tables."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import integrate, stats

from pglab.analysis.continuous_control_003 import (
    A2C,
    A3C_1,
    A3C_2,
    CosineBandit,
    a3c_claims,
    a3c_measurements,
    best_trial,
    censored_steps,
    critic_bias_study,
    critic_features,
    decide_a3c_claims,
    estimator_means,
    fit_critic,
    full_step_share,
    gradient_samples,
    per_run_mean,
    per_seed_bias,
    population_critic,
)
from pglab.stats import INCONCLUSIVE, REPRODUCED, Equivalence, Ordering, Threshold


def test_censored_steps_count_failures_at_the_common_budget():
    reach = pd.DataFrame(
        {
            "variant": ["DDPG", "DDPG", "TRPO"],
            "seed": [0, 1, 0],
            "steps": [6000.0, math.nan, math.nan],
            "reached": [True, False, False],
        }
    )
    got = censored_steps(reach, budget=100_000)
    assert got.to_dict() == {("DDPG", 0): 6000.0, ("DDPG", 1): 100_000.0, ("TRPO", 0): 100_000.0}
    with pytest.raises(ValueError, match="budget"):
        censored_steps(reach, budget=5000)


def test_per_run_mean_is_the_mean_over_each_runs_rows():
    table = pd.DataFrame(
        {"variant": ["a", "a", "a", "b"], "seed": [0, 0, 1, 0], "eval_return": [-100.0, -300.0, -50.0, 7.0]}
    )
    assert per_run_mean(table, "eval_return").to_dict() == {("a", 0): -200.0, ("a", 1): -50.0, ("b", 0): 7.0}


def test_full_step_share_counts_only_accepted_full_steps():
    updates = pd.DataFrame(
        {
            "variant": ["TRPO"] * 4 + ["Q-Prop"] * 2,
            "step_fraction": [1.0, 0.5, 1.0, 0.0, 1.0, 1.0],
            "accepted": [1.0, 1.0, 1.0, 0.0, 1.0, 0.0],
        }
    )
    assert full_step_share(updates).to_dict() == {"Q-Prop": 0.5, "TRPO": 0.5}


def objective_by_quadrature(bandit: CosineBandit, theta: float, sigma: float) -> float:
    """J(theta) = mean_s E_{a ~ N(theta s, sigma^2)} r(s, a), by adaptive quadrature (no closed form used)."""
    return float(
        np.mean(
            [
                integrate.quad(
                    lambda a, s=s: bandit.reward(s, a) * stats.norm.pdf(a, theta * s, sigma),
                    theta * s - 12 * sigma,
                    theta * s + 12 * sigma,
                    epsabs=1e-13,
                    epsrel=1e-13,
                )[0]
                for s in bandit.states
            ]
        )
    )


@pytest.mark.parametrize("sigma", [1.0, 0.5, 0.1])
def test_exact_gradient_is_the_central_difference_of_the_objective(sigma):
    bandit, h = CosineBandit(), 1e-4
    up = objective_by_quadrature(bandit, bandit.theta + h, sigma)
    down = objective_by_quadrature(bandit, bandit.theta - h, sigma)
    assert bandit.gradient(sigma) == pytest.approx((up - down) / (2 * h), abs=1e-6)


def test_fit_critic_matches_lstsq_and_recovers_a_line_through_the_data():
    rng = np.random.default_rng(0)
    features, targets = rng.standard_normal((50, 4)), rng.standard_normal(50)
    np.testing.assert_allclose(
        fit_critic(features, targets), np.linalg.lstsq(features, targets)[0], atol=1e-12
    )
    # hand case: y = 2 - 3x exactly on x = 0, 1, 2
    line = np.array([[1.0, 0.0], [1.0, 1.0], [1.0, 2.0]])
    np.testing.assert_allclose(fit_critic(line, np.array([2.0, -1.0, -4.0])), [2.0, -3.0], atol=1e-12)


@pytest.mark.parametrize("sigma", [1.0, 0.3])
def test_compatible_critic_is_unbiased_for_both_critic_estimators(sigma):
    """Sutton et al. 2000: with Q_w = w d/dtheta log pi fitted on-policy, E[score Q_w] = dJ/dtheta; by hand
    w* = E[score r] / E[score^2] = dJ/dtheta sigma^2 / E[s^2]."""
    bandit = CosineBandit()
    exact = bandit.gradient(sigma)
    w = population_critic("compatible", bandit, sigma)
    assert w[0] == pytest.approx(exact * sigma**2 / np.mean(np.square(bandit.states)), rel=1e-10)
    means = estimator_means("compatible", w, bandit, sigma)
    assert means["actor-critic"] == pytest.approx(exact, rel=1e-10)
    assert means["value gradient"] == pytest.approx(exact, rel=1e-10)


@pytest.mark.parametrize("sigma", [1.0, 0.1])
def test_quadratic_critic_fitted_on_policy_is_unbiased_although_misspecified(sigma):
    """Its features span the score (s a and s^2), so the normal equations give E[score (Q_w - r)] = 0; the cos
    term it cannot represent leaves a nonzero residual (checked, so the critic is really misspecified)."""
    bandit = CosineBandit()
    w = population_critic("quadratic", bandit, sigma)
    means = estimator_means("quadratic", w, bandit, sigma)
    assert means["actor-critic"] == pytest.approx(bandit.gradient(sigma), rel=1e-10)
    assert means["value gradient"] == pytest.approx(bandit.gradient(sigma), rel=1e-10)
    residual = bandit.expect(
        lambda s, a: (critic_features("quadratic", s, a, bandit, sigma)[0] @ w - bandit.reward(s, a)) ** 2,
        sigma,
    )
    assert residual > 1e-8  # the cos term is outside the family (at sigma = 0.1 it is nearly quadratic)


def test_critic_linear_in_a_gives_slope_times_mean_state_and_is_biased():
    """For Q_w = w0 + w1 s + w2 s^2 + w3 a: score * Q_w and s dQ_w/da both average to w3 mean(s) (by hand:
    E[(a - theta s) a | s] = sigma^2), far from dJ/dtheta, whose s^2 weighting the critic cannot express."""
    bandit, sigma = CosineBandit(), 0.5
    w = population_critic("linear in a", bandit, sigma)
    means = estimator_means("linear in a", w, bandit, sigma)
    assert means["actor-critic"] == pytest.approx(w[3] * np.mean(bandit.states), rel=1e-10)
    assert means["value gradient"] == pytest.approx(w[3] * np.mean(bandit.states), rel=1e-10)
    assert abs(means["actor-critic"] / bandit.gradient(sigma) - 1) > 0.5


def test_quadratic_critic_fitted_off_policy_by_hand():
    """On a ~ N(0, 1), independent of s, the quadratic family fits the polynomial part of r exactly and projects
    c cos a onto 1 and a^2: slope Cov(cos a, a^2) / Var(a^2) = -exp(-1/2) / 2 (E[a^2 cos a] = 0). So
    w = (., ., ., 0, 2k, -1 - c exp(-1/2) / 2) and the critic estimators' mean is 2 E[s^2] (k + theta w5)."""
    bandit, sigma = CosineBandit(), 0.3
    w = population_critic("quadratic, off-policy", bandit, sigma)
    w5 = -1 - bandit.c * math.exp(-0.5) / 2
    np.testing.assert_allclose(w[3:], [0.0, 2 * bandit.k, w5], atol=1e-12)
    mean_sq = np.mean(np.square(bandit.states))
    means = estimator_means("quadratic, off-policy", w, bandit, sigma)
    assert means["value gradient"] == pytest.approx(2 * mean_sq * (bandit.k + bandit.theta * w5), rel=1e-10)
    assert means["actor-critic"] == pytest.approx(means["value gradient"], rel=1e-10)


@pytest.mark.parametrize("family", ["linear in a", "quadratic", "compatible"])
def test_estimator_means_agree_with_monte_carlo(family):
    bandit, sigma, n = CosineBandit(), 0.5, 400_000
    rng = np.random.default_rng(1)
    w = rng.standard_normal(critic_features(family, np.zeros(1), np.zeros(1), bandit, sigma)[0].shape[1])
    s, a = bandit.sample(n, sigma, rng)
    samples = gradient_samples(family, w, s, a, bandit, sigma)
    for name, mean in estimator_means(family, w, bandit, sigma).items():
        standard_error = samples[name].std() / math.sqrt(n)
        assert abs(samples[name].mean() - mean) < 4.5 * standard_error, name
    assert estimator_means(family, w, bandit, sigma)["REINFORCE"] == pytest.approx(
        bandit.gradient(sigma), rel=1e-10
    )


def test_per_seed_bias_summarises_replications():
    study = critic_bias_study(CosineBandit(), [0.5], [0, 1], n_fit=200, n_batch=100, replications=3)
    summary = per_seed_bias(study)
    assert len(study) == 2 * 3 * 9 and len(summary) == 2 * 9  # REINFORCE + 4 families x 2 estimators
    first = study[
        (study["seed"] == 0) & (study["family"] == "quadratic") & (study["estimator"] == "value gradient")
    ]
    row = summary[
        (summary["seed"] == 0)
        & (summary["family"] == "quadratic")
        & (summary["estimator"] == "value gradient")
    ]
    assert row["estimate"].item() == pytest.approx(first["estimate"].mean())
    assert row["spread"].item() == pytest.approx(first["estimate"].std(ddof=1))
    assert row["relative_bias"].item() == pytest.approx(
        first["estimate"].mean() / CosineBandit().gradient(0.5) - 1
    )


def test_bad_family_and_sigma_name_the_field():
    bandit = CosineBandit()
    with pytest.raises(ValueError, match="family must be one of"):
        critic_features("cubic", np.zeros(2), np.zeros(2), bandit, 0.5)
    with pytest.raises(ValueError, match="sigma must be in"):
        bandit.gradient(0.0)


def _episodes(variant: str, seed: int, returns: list[float], wall_s: list[float]) -> pd.DataFrame:
    lengths = [int(r) for r in returns]
    return pd.DataFrame(
        {
            "variant": variant,
            "seed": seed,
            "episode": range(len(returns)),
            "return": returns,
            "wall_s": wall_s,
            "env_steps": pd.Series(lengths).cumsum(),
        }
    )


def test_a3c_claims_carry_the_given_bar_margin_and_ids():
    planned = a3c_claims("pglab/ContinuousCartPole-v0", 195.0, "bar src", 50.0, "margin src", 10, "_ccp")
    assert list(planned) == [
        "a3c_learns_without_replay_ccp",
        "a3c_two_workers_faster_ccp",
        "a3c_data_efficiency_like_a2c_ccp",
    ]
    learns, faster, like_a2c = (rule for _, _, rule in planned.values())
    assert learns == Threshold(195.0, "bar src")
    assert faster == Ordering(higher_is_better=False, statistic="median")
    assert like_a2c == Equivalence(50.0, "margin src")
    assert all("pglab/ContinuousCartPole-v0" in statement for _, statement, _ in planned.values())
    assert list(a3c_claims("CartPole-v1", 195.0, "b", 50.0, "m", 10)) == [
        "a3c_learns_without_replay",
        "a3c_two_workers_faster",
        "a3c_data_efficiency_like_a2c",
    ]
    with pytest.raises(ValueError, match="window"):
        a3c_claims("CartPole-v1", 195.0, "b", 50.0, "m", 0)


def test_best_trial_is_the_highest_mean_over_seeds():
    scalars = pd.DataFrame(
        {
            "variant": ["defaults", "defaults", "n_steps 20", "n_steps 20"],
            "seed": [10_000, 10_001] * 2,
            "test_mean_return": [100.0, 300.0, 250.0, 200.0],
        }
    )
    table, chosen = best_trial(scalars)
    assert chosen == "n_steps 20"  # means 200 and 225
    assert table["mean"].tolist() == [200.0, 225.0] and list(table.index) == ["defaults", "n_steps 20"]


def _a3c_sweep(load: float) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Ten seeds per arm, ten episodes per run, window 1, bar 100: every run first reaches the bar at its last
    episode, the 2-worker runs at 0.5 s per episode (5 s + 0.01 s × seed), the 1-worker ones at 1 s per episode
    (10 s + 0.01 s × seed); A2C never does (censored at its 12 s). Final training return (last 10% = last
    episode): 200 + s for A3C, 190 + s for A2C; test return 300 + s."""
    frames, rows = [], []
    for arm, per_episode, last in ((A3C_2, 0.5, 200.0), (A3C_1, 1.0, 200.0), (A2C, 1.0, 90.0)):
        for s in range(10):
            wall = [per_episode * (k + 1) + 0.01 * s for k in range(10)]
            frames.append(_episodes(arm, s, [50.0] * 9 + [last + s], wall))
            rows.append(
                {"variant": arm, "seed": s, "test_mean_return": 300.0 + s, "train_wall_s": 12.0}
                | {"load_average_1min": load}
            )
    return pd.concat(frames, ignore_index=True), pd.DataFrame(rows).set_index(["variant", "seed"])


def test_decide_a3c_claims_by_hand():
    planned = a3c_claims("CartPole-v1", 100.0, "bar src", 50.0, "margin src", 1, "_x")
    episodes, scalars = _a3c_sweep(load=1.0)
    m = a3c_measurements(episodes, scalars, bar=100.0, window=1)
    (learns, d_learns, m_learns), (faster, d_faster, m_faster), (like, d_like, m_like) = decide_a3c_claims(
        planned, m, cores=2, suffix="_x"
    )
    assert (learns, faster, like) == tuple(planned)
    assert m_learns == {A3C_2: 304.5, A3C_1: 304.5, A2C: 304.5}
    assert d_learns.verdict == REPRODUCED and d_learns.n == 10
    assert m_faster["median s, A3C, 2 workers"] == pytest.approx(5.045)  # 5 s + 0.01 × median seed 4.5
    assert m_faster["median s, A3C, 1 worker"] == pytest.approx(10.045)
    assert m_faster["reached, A3C, 1 worker"] == 10 and m_faster["mean 1-min load at start"] == 1.0
    assert d_faster.verdict == REPRODUCED and d_faster.estimate == pytest.approx(5.0)  # 1 worker − 2 workers
    assert m_like == {A3C_2: 204.5, A3C_1: 204.5, A2C: 94.5}  # 110 apart: outside ±50
    assert d_like.verdict != REPRODUCED and d_like.estimate == pytest.approx(110.0)


def test_wall_clock_claim_is_inconclusive_on_a_busy_machine():
    planned = a3c_claims("CartPole-v1", 100.0, "bar src", 50.0, "margin src", 1)
    episodes, scalars = _a3c_sweep(load=3.0)
    decisions = decide_a3c_claims(planned, a3c_measurements(episodes, scalars, 100.0, 1), cores=2)
    timing = decisions[1][1]
    assert timing.verdict == INCONCLUSIVE and timing.estimate == pytest.approx(5.0)
    assert "at most the 2 cores" in timing.rule
