"""Per-run summaries of notebook continuous_control_003 against hand-made tables."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import integrate, stats

from pglab.analysis.continuous_control_003 import (
    CosineBandit,
    censored_steps,
    critic_bias_study,
    critic_features,
    estimator_means,
    fit_critic,
    full_step_share,
    gradient_samples,
    per_run_mean,
    per_seed_bias,
    population_critic,
    wall_clock_to_threshold,
)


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


def test_wall_clock_to_threshold_by_hand():
    """Window 2, threshold 40: run A's moving means are (-, 20, 40, 35), so it reaches 40 at episode 2 (3.0 s,
    10 + 30 + 50 = 90 env steps); run B's are (-, 25): its single 50 is no full window, so it is censored at its
    training time, 9.5 s."""
    episodes = pd.concat(
        [
            _episodes("A", 0, [10, 30, 50, 20], [1.0, 2.0, 3.0, 4.0]),
            _episodes("B", 0, [50, 0], [0.5, 0.6]),
        ]
    )
    train_wall = pd.Series({("A", 0): 4.5, ("B", 0): 9.5})
    table = wall_clock_to_threshold(episodes, train_wall, threshold=40.0, window=2).set_index("variant")
    assert table.loc["A", ["wall_s", "env_steps", "censored_wall_s"]].tolist() == [3.0, 90.0, 3.0]
    assert bool(table.loc["A", "reached"]) and not bool(table.loc["B", "reached"])
    assert math.isnan(table.loc["B", "wall_s"]) and math.isnan(table.loc["B", "env_steps"])
    assert table.loc["B", "censored_wall_s"] == 9.5


def test_wall_clock_to_threshold_window_one_is_the_first_good_episode():
    episodes = _episodes("A", 3, [10, 45, 60], [1.0, 2.5, 4.0])
    table = wall_clock_to_threshold(episodes, pd.Series({("A", 3): 5.0}), threshold=40.0, window=1)
    assert table["wall_s"].tolist() == [2.5] and table["seed"].tolist() == [3]


def test_wall_clock_to_threshold_rejects_an_empty_window():
    with pytest.raises(ValueError, match="window must be an int >= 1, got 0"):
        wall_clock_to_threshold(_episodes("A", 0, [1.0], [1.0]), pd.Series({("A", 0): 1.0}), 1.0, 0)
