"""Exact finite-MDP tools against closed forms, hand computations and finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from pglab import mdp as M
from pglab.envs.corridor import corridor_fixed_points, corridor_policy, corridor_score, short_corridor_mdp
from pglab.envs.counterexamples import imani_behaviour, imani_mdp, theta_two_theta_mdp
from pglab.policies import LinearSoftmaxPolicy

SQRT2 = np.sqrt(2.0)


def golden_max(f, lo: float, hi: float, tol: float = 1e-10) -> float:
    """Maximiser of a unimodal f on [lo, hi] (independent of pglab's root finder)."""
    ratio = (np.sqrt(5) - 1) / 2
    a, b = lo, hi
    while b - a > tol:
        c, d = b - ratio * (b - a), a + ratio * (b - a)
        if f(c) > f(d):
            b = d
        else:
            a = c
    return 0.5 * (a + b)


# ---------------------------------------------------------------- short corridor ground truth


@pytest.mark.parametrize("p", [0.1, 0.3, 0.5, 2 - SQRT2, 0.8, 0.97])
def test_corridor_values_match_closed_form(p):
    V = M.evaluate_policy(short_corridor_mdp(), corridor_policy(p)).V
    assert V[0] == pytest.approx((2 * p - 4) / (p * (1 - p)), rel=1e-12)
    assert V[1] == pytest.approx((p - 3) / (p * (1 - p)), rel=1e-12)
    assert V[2] == pytest.approx(-1 + (1 - p) * V[1], rel=1e-12)  # Bellman at S2 by hand


def test_corridor_optimum_is_two_minus_sqrt_two():
    mdp = short_corridor_mdp()
    p_star = golden_max(lambda p: M.start_value(mdp, corridor_policy(p)), 0.01, 0.99)
    assert p_star == pytest.approx(2 - SQRT2, abs=1e-6)
    assert M.start_value(mdp, corridor_policy(p_star)) == pytest.approx(-11.657, abs=1e-3)
    assert M.start_value(mdp, corridor_policy(2 - SQRT2)) == pytest.approx(-(6 + 4 * SQRT2), abs=1e-9)


def test_corridor_epsilon_greedy_values():
    mdp = short_corridor_mdp()
    assert M.start_value(mdp, corridor_policy(0.95)) == pytest.approx(-44.2, abs=0.05)
    assert M.start_value(mdp, corridor_policy(0.05)) == pytest.approx(-82.1, abs=0.05)


def test_corridor_uniform_behaviour_visits_and_distribution():
    mdp = short_corridor_mdp()
    b = M.uniform_policy(mdp)
    np.testing.assert_allclose(M.expected_visits(mdp, b), [6, 4, 2], atol=1e-12)
    np.testing.assert_allclose(M.behaviour_distribution(mdp, b), [1 / 2, 1 / 3, 1 / 6], atol=1e-12)
    np.testing.assert_allclose(M.start_interest_mass(mdp, b), [1 / 12, 0, 0], atol=1e-12)


@pytest.mark.parametrize(("gamma", "argmax"), [(1.0, 0.5917), (0.99, 0.5937), (0.9, 0.6129)])
def test_corridor_excursion_objective_peak(gamma, argmax):
    mdp = short_corridor_mdp(gamma)
    d = M.behaviour_distribution(mdp, M.uniform_policy(mdp))
    np.testing.assert_allclose(d, [1 / 2, 1 / 3, 1 / 6], atol=1e-12)  # d_b does not depend on gamma
    p_max = golden_max(lambda p: M.excursion_objective(mdp, corridor_policy(p), d), 0.01, 0.99)
    assert p_max == pytest.approx(argmax, abs=5e-5)


# ---------------------------------------------------------------- theta -> 2 theta and Imani


@pytest.mark.parametrize("gamma", [0.0, 0.5, 0.9, 0.99])
def test_theta_two_theta_always_a1_value(gamma):
    mdp = theta_two_theta_mdp(gamma)
    values = M.evaluate_policy(mdp, np.array([[1.0, 0.0], [1.0, 0.0]]))
    np.testing.assert_allclose(values.V, 1 / (1 - gamma), rtol=1e-12)
    np.testing.assert_allclose(values.Q[:, 1], gamma / (1 - gamma), rtol=1e-12, atol=1e-12)  # a2: 0 + gamma V


@pytest.mark.parametrize("gamma", [0.5, 0.8, 5 / 6, 0.9, 0.99])
def test_theta_two_theta_td0_matrix(gamma):
    mdp = theta_two_theta_mdp(gamma)
    b = M.uniform_policy(mdp)
    always_a1 = np.array([[1.0, 0.0], [1.0, 0.0]])
    d = M.behaviour_distribution(mdp, b)
    np.testing.assert_allclose(d, [0.5, 0.5], atol=1e-12)
    A, _ = M.td_system(mdp, always_a1, d, lam=0.0)
    assert A[0, 0] == pytest.approx(2.5 - 3 * gamma, abs=1e-12)
    d20 = M.behaviour_distribution(mdp, b, horizon=20)
    np.testing.assert_allclose(d20, [10.5 / 20, 9.5 / 20], atol=1e-12)
    A20, _ = M.td_system(mdp, always_a1, d20, lam=0.0)
    assert A20[0, 0] == pytest.approx(2.425 - 2.95 * gamma, abs=1e-12)


def test_theta_two_theta_td0_matrix_changes_sign_at_five_sixths():
    b = np.full((2, 2), 0.5)
    always_a1 = np.array([[1.0, 0.0], [1.0, 0.0]])

    def a_of_gamma(gamma):
        mdp = theta_two_theta_mdp(gamma)
        return M.td_system(mdp, always_a1, M.behaviour_distribution(mdp, b), 0.0)[0][0, 0]

    roots = M.fixed_points_1d(a_of_gamma, 0.0, 1.0, n_grid=7)
    assert [r.x for r in roots if not r.boundary] == [pytest.approx(5 / 6, abs=1e-9)]


def test_imani_distribution_and_optimum():
    mdp = imani_mdp()
    b = imani_behaviour()
    d = M.behaviour_distribution(mdp, b)
    np.testing.assert_allclose(d, [0.5, 0.125, 0.375], atol=1e-12)
    # enumerate deterministic policies the aliased features can express: (action in s0, action in s1 = s2)
    results = {}
    for a0 in (0, 1):
        for a_alias in (0, 1):
            pi = np.zeros((3, 2))
            pi[0, a0] = 1.0
            pi[1:, a_alias] = 1.0
            results[(a0, a_alias)] = (M.start_value(mdp, pi), M.excursion_objective(mdp, pi, d))
    best = max(results, key=lambda k: results[k][0])
    assert best == (0, 0)
    assert results[best] == (pytest.approx(2.0), pytest.approx(1.25))
    assert results[(1, 1)] == (pytest.approx(1.0), pytest.approx(0.875))  # Off-PAC's exact-Q limit (§4.4)


# ---------------------------------------------------------------- distributions, TD fixed points


def test_stationary_distribution_continuing_chain():
    P = np.array([[0.9, 0.1], [0.3, 0.7]])
    np.testing.assert_allclose(
        M.stationary_distribution(P), [0.75, 0.25], atol=1e-12
    )  # balance 0.1 d0 = 0.3 d1
    with pytest.raises(ValueError, match="unique"):
        M.stationary_distribution(np.eye(2))


def test_expected_visits_with_horizon_matches_simulation_free_count():
    mdp = short_corridor_mdp()
    b = M.uniform_policy(mdp)
    # long horizons converge to the untruncated visits; horizon 1 counts only the start
    np.testing.assert_allclose(M.expected_visits(mdp, b, horizon=2000), [6, 4, 2], atol=1e-9)
    np.testing.assert_allclose(M.expected_visits(mdp, b, horizon=1), [1, 0, 0])
    np.testing.assert_allclose(M.expected_visits(mdp, b, horizon=2), [1.5, 0.5, 0])


def test_td_fixed_point_lambda_one_is_weighted_least_squares():
    mdp = imani_mdp()
    pi = np.array([[0.3, 0.7], [0.6, 0.4], [0.6, 0.4]])
    d = M.behaviour_distribution(mdp, imani_behaviour())
    V = M.evaluate_policy(mdp, pi).V
    Phi = mdp.features
    w_ls = np.linalg.lstsq(np.sqrt(d)[:, None] * Phi, np.sqrt(d) * V, rcond=None)[0]
    np.testing.assert_allclose(M.td_fixed_point(mdp, pi, d, lam=1.0).w, w_ls, atol=1e-12)


@pytest.mark.parametrize("lam", [0.0, 0.5, 0.9])
def test_td_fixed_point_with_tabular_features_is_the_true_value(lam):
    mdp = short_corridor_mdp(0.9)
    pi = corridor_policy(0.4)
    d = M.behaviour_distribution(mdp, M.uniform_policy(mdp))
    w = M.td_fixed_point(mdp, pi, d, lam, features=np.eye(3)).w
    np.testing.assert_allclose(w, M.evaluate_policy(mdp, pi).V, atol=1e-10)


# ---------------------------------------------------------------- gradients and expected updates

POLICY = LinearSoftmaxPolicy(n_actions=2, n_features=1)


def corridor_theta(p: float) -> np.ndarray:
    return np.array([[0.1], [0.1 + np.log(p / (1 - p))]])  # arbitrary offset: only the difference matters


def finite_difference(f, theta: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    grad = np.zeros(theta.size)
    for j in range(theta.size):
        step = np.zeros(theta.size)
        step[j] = eps
        grad[j] = (f(theta + step.reshape(theta.shape)) - f(theta - step.reshape(theta.shape))) / (2 * eps)
    return grad


@pytest.mark.parametrize("gamma", [1.0, 0.9])
@pytest.mark.parametrize("p", [0.3, 0.5, 0.59, 0.7])
@pytest.mark.parametrize("critic", ["td1", "biased"])
def test_gac_lambda_one_expected_update_is_the_gradient_of_j_b(gamma, p, critic):
    """Reference T1: for any fixed critic, GAC(1)'s expected update equals dJ_b/dtheta."""
    mdp = short_corridor_mdp(gamma)
    d = M.behaviour_distribution(mdp, M.uniform_policy(mdp))
    theta = corridor_theta(p)
    pi = POLICY.table(theta, mdp.features)
    critic_values = (
        mdp.features @ M.td_fixed_point(mdp, pi, d, 1.0).w if critic == "td1" else np.array([3.0, -7.0, 1.5])
    )
    update = M.expected_actor_update(mdp, pi, POLICY.score_table(theta, mdp.features), d, 1.0, critic_values)
    fd = finite_difference(lambda t: M.excursion_objective(mdp, POLICY.table(t, mdp.features), d), theta)
    np.testing.assert_allclose(update, fd, atol=1e-6)
    assert np.abs(fd).max() > 1e-3 or p == 0.59  # a non-trivial gradient (0.59 is near the optimum)


def test_gac_lambda_one_start_interest_is_the_gradient_of_the_start_value():
    mdp = imani_mdp()
    b = imani_behaviour()
    d = M.behaviour_distribution(mdp, b)
    policy = LinearSoftmaxPolicy(n_actions=2, n_features=2)
    theta = np.array([[0.2, -0.4], [-0.1, 0.3]])
    pi = policy.table(theta, mdp.features)
    mass = M.start_interest_mass(mdp, b)
    update = M.expected_actor_update(
        mdp, pi, policy.score_table(theta, mdp.features), d, 1.0, np.zeros(3), mass
    )
    scale = M.expected_visits(mdp, b).sum()  # the per-step update is the gradient / episode length
    fd = finite_difference(lambda t: M.start_value(mdp, policy.table(t, mdp.features)), theta)
    np.testing.assert_allclose(update * scale, fd, atol=1e-6)


def test_policy_gradient_matches_finite_differences():
    mdp = theta_two_theta_mdp(0.9)
    d = M.behaviour_distribution(mdp, M.uniform_policy(mdp))
    theta = np.array([[0.4], [-0.3]])
    pi = POLICY.table(theta, mdp.features)
    grad = M.policy_gradient(mdp, pi, POLICY.score_table(theta, mdp.features), d)
    fd = finite_difference(lambda t: M.excursion_objective(mdp, POLICY.table(t, mdp.features), d), theta)
    np.testing.assert_allclose(grad, fd, atol=1e-6)


def test_lambda_zero_gac_equals_offpac_and_offpac_lambda_one_is_not_the_gradient():
    mdp = short_corridor_mdp()
    d = M.behaviour_distribution(mdp, M.uniform_policy(mdp))
    theta = corridor_theta(0.6)
    pi, score = POLICY.table(theta, mdp.features), POLICY.score_table(theta, mdp.features)
    v = np.array([-10.0, -8.0, -4.0])
    gac0 = M.expected_actor_update(mdp, pi, score, d, 0.0, v, variant="gac")
    np.testing.assert_allclose(gac0, M.expected_actor_update(mdp, pi, score, d, 0.0, v, variant="offpac"))
    # hand computation at lambda = 0: sum_s d(s) sum_a pi delta-hat score
    delta = mdp.R + np.einsum("ast,t->sa", mdp.P, v) - v[:, None]
    np.testing.assert_allclose(gac0, np.einsum("s,sa,sak->k", d, pi * delta, score), atol=1e-12)
    # Off-PAC(1) with the true values is g_OffPAC = sum_s d sum_a grad pi Q (reference §2), not grad J_b
    true_v = M.evaluate_policy(mdp, pi)
    offpac1 = M.expected_actor_update(mdp, pi, score, d, 1.0, true_v.V, variant="offpac")
    np.testing.assert_allclose(offpac1, np.einsum("s,sa,sak->k", d, pi * true_v.Q, score), atol=1e-10)
    assert not np.allclose(offpac1, M.policy_gradient(mdp, pi, score, d), atol=1e-3)


# Reference §4.2 table: analytic stable fixed points of Pr(right); None = p -> 1
FIXED_POINT_TABLE = {
    "gac, gamma=1": (
        1.0,
        "gac",
        [None, None, 0.866, 0.775, 0.715, 0.671, 0.639, 0.625, 0.613, 0.602, 0.594, 0.5917],
    ),
    "gac, gamma=0.99": (
        0.99,
        "gac",
        [None, None, 0.870, 0.779, 0.718, 0.674, 0.641, 0.627, 0.615, 0.604, 0.596, 0.5937],
    ),
    "offpac, gamma=1": (
        1.0,
        "offpac",
        [None, None, None, None, 0.889, 0.810, 0.750, 0.726, 0.704, 0.684, 0.670, 0.6667],
    ),
}
LAMBDAS = [0.0, 0.2, 0.4, 0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 0.95, 0.99, 1.0]


@pytest.mark.parametrize("row", list(FIXED_POINT_TABLE))
def test_corridor_fixed_points_match_reference_table(row):
    gamma, variant, expected = FIXED_POINT_TABLE[row]
    for lam, value in zip(LAMBDAS, expected, strict=True):
        points = corridor_fixed_points(lam, gamma, variant)
        assert len(points) == 1, (lam, points)
        if value is None:
            assert points[0].boundary and points[0].x > 0.99, (lam, points)
        else:
            assert not points[0].boundary
            assert points[0].x == pytest.approx(value, abs=1e-3), lam


def test_corridor_fixed_points_at_lambda_one_are_the_objective_maximisers():
    mdp = short_corridor_mdp()
    d = M.behaviour_distribution(mdp, M.uniform_policy(mdp))
    p_j = golden_max(lambda p: M.excursion_objective(mdp, corridor_policy(p), d), 0.01, 0.99)
    assert corridor_fixed_points(1.0)[0].x == pytest.approx(p_j, abs=1e-7)
    assert corridor_fixed_points(1.0, interest="start")[0].x == pytest.approx(2 - SQRT2, abs=1e-7)
    assert corridor_fixed_points(1.0, variant="offpac")[0].x == pytest.approx(2 / 3, abs=1e-7)


def test_fixed_points_1d_finds_roots_and_stability():
    cubic = M.fixed_points_1d(lambda x: -(x - 0.25) * (x - 0.5) * (x - 0.75), 0.0, 1.0, n_grid=11)
    # 0.5 lies on the grid (an exact zero), 0.25 and 0.75 between grid points
    assert [(round(p.x, 9), p.stable, p.boundary) for p in cubic] == [
        (0.25, True, False),
        (0.5, False, False),
        (0.75, True, False),
    ]
    assert M.fixed_points_1d(lambda x: 1 - x / 2, 0.0, 1.0) == [M.FixedPoint(1.0, stable=True, boundary=True)]
    assert M.fixed_points_1d(lambda x: x - 2, 0.0, 1.0) == [M.FixedPoint(0.0, stable=True, boundary=True)]
    with pytest.raises(ValueError, match="lo < hi"):
        M.fixed_points_1d(lambda x: x, 1.0, 0.0)


# ---------------------------------------------------------------- bad input


def test_tabular_mdp_validation():
    good = short_corridor_mdp()
    with pytest.raises(ValueError, match="TabularMDP.gamma must be in \\[0, 1\\], got 1.5"):
        M.TabularMDP(good.P, good.R, good.mu0, good.features, 1.5)
    with pytest.raises(ValueError, match="TabularMDP.P must have 3 dimensions"):
        M.TabularMDP(good.P[0], good.R, good.mu0, good.features, 1.0)
    with pytest.raises(ValueError, match="rows summing to at most 1"):
        M.TabularMDP(good.P * 2, good.R, good.mu0, good.features, 1.0)
    with pytest.raises(ValueError, match="TabularMDP.R must have shape"):
        M.TabularMDP(good.P, good.R.T, good.mu0, good.features, 1.0)
    with pytest.raises(ValueError, match="TabularMDP.mu0 must be a probability vector"):
        M.TabularMDP(good.P, good.R, [0.5, 0.0, 0.0], good.features, 1.0)
    with pytest.raises(ValueError, match="TabularMDP.features must have shape"):
        M.TabularMDP(good.P, good.R, good.mu0, np.ones((2, 1)), 1.0)
    with pytest.raises(TypeError, match="TabularMDP.gamma must be a real number"):
        M.TabularMDP(good.P, good.R, good.mu0, good.features, "0.9")
    with pytest.raises(ValueError, match="must be finite"):
        M.TabularMDP(good.P, good.R * np.nan, good.mu0, good.features, 1.0)
    with pytest.raises(ValueError):
        good.P[0, 0, 0] = 0.5  # arrays are read-only


def test_tool_validation():
    mdp = short_corridor_mdp()
    with pytest.raises(ValueError, match=r"p \(Pr\(right\)\) must be a number in \[0, 1\], got 1.2"):
        corridor_policy(1.2)
    with pytest.raises(ValueError, match="gamma must be in"):
        short_corridor_mdp(-0.1)
    with pytest.raises(ValueError, match="pi must have shape"):
        M.evaluate_policy(mdp, np.ones((2, 2)) / 2)
    with pytest.raises(ValueError, match="pi rows must be probability vectors"):
        M.evaluate_policy(mdp, np.ones((3, 2)))
    with pytest.raises(ValueError, match="singular"):
        M.evaluate_policy(mdp, corridor_policy(1.0))  # never reaches the goal with gamma = 1
    with pytest.raises(ValueError, match="lam must be in"):
        M.td_fixed_point(mdp, corridor_policy(0.5), np.ones(3) / 3, lam=1.1)
    with pytest.raises(ValueError, match="d must be a finite vector of length n_states=3"):
        M.td_fixed_point(mdp, corridor_policy(0.5), np.ones(2) / 2, lam=0.5)
    with pytest.raises(ValueError, match="score must have shape"):
        M.expected_actor_update(mdp, corridor_policy(0.5), np.ones((3, 2)), np.ones(3) / 3, 0.5, np.zeros(3))
    with pytest.raises(ValueError, match="variant must be 'gac' or 'offpac'"):
        M.expected_actor_update(
            mdp, corridor_policy(0.5), np.ones((3, 2, 1)), np.ones(3) / 3, 0.5, np.zeros(3), variant="ace"
        )
    with pytest.raises(ValueError, match="horizon must be a positive int"):
        M.expected_visits(mdp, M.uniform_policy(mdp), horizon=0)
    with pytest.raises(ValueError, match="b must terminate"):
        M.expected_visits(mdp, corridor_policy(0.0))


@pytest.mark.parametrize("p", [0.2, 0.6])
def test_corridor_score_is_the_softmax_score(p):
    np.testing.assert_allclose(
        corridor_score(p), POLICY.score_table(corridor_theta(p), np.ones((3, 1))), atol=1e-12
    )
