"""Self-checks for lab 3 (off-policy actor-critic): the episode's importance ratio, ordinary and weighted
importance sampling, the behaviour state distribution and the off-policy TD(0) matrix."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pglab.analysis.lab03_off_policy import episode_ratio
from pglab.checks import as_array, as_real, close, fail, passed
from pglab.envs.corridor import corridor_policy, short_corridor_mdp
from pglab.envs.counterexamples import theta_two_theta_mdp
from pglab.mdp import (
    TabularMDP,
    behaviour_distribution,
    policy_transition,
    stationary_distribution,
    td_system,
)


def exercise_1(student_ratio: Callable[..., float]) -> None:
    """``episode_ratio(pi, b, states, actions)`` against prod_t pi(A_t|S_t) / b(A_t|S_t)."""
    pi, b = corridor_policy(0.7), np.array([[0.5, 0.5], [0.25, 0.75], [0.6, 0.4]])
    states, actions = np.array([0, 0, 1, 0, 1, 2, 2]), np.array([0, 1, 1, 1, 0, 0, 1])
    got = as_real(1, student_ratio(pi, b, states, actions), "episode_ratio(...)")
    want = episode_ratio(pi, b, states, actions)
    if close(got, want):
        passed(1, f"rho = {want:.4f} on the test episode; E_b[rho] = 1 for every target policy.")
        return
    steps = pi[states, actions] / b[states, actions]
    mistakes = (
        (
            episode_ratio(b, pi, states, actions),
            "your ratio is upside down: rho = pi / b (target over behaviour).",
        ),
        (steps.sum(), "you summed the per-step ratios; the episode's ratio is their product."),
        (steps.mean(), "you averaged the per-step ratios; the episode's ratio is their product."),
        (steps[-1], "you used the last step only; multiply over every step of the episode."),
        (np.log(steps).sum(), "that is log rho; exponentiate it (or multiply the ratios)."),
        (np.prod(pi[states, actions]), "divide by the behaviour's probabilities b(A_t|S_t) too."),
    )
    what = f"episode_ratio = {got:.4f}, expected {want:.4f}"
    fail(1, f"{what}: " + next((text for wrong, text in mistakes if close(got, wrong)), "check the product."))


def exercise_2(ordinary_is: Callable[..., float], weighted_is: Callable[..., float]) -> None:
    """``ordinary_is(returns, ratios)`` = mean(rho G) and ``weighted_is`` = sum(rho G) / sum(rho)."""
    returns, ratios = np.array([-4.0, -10.0, -6.0, -20.0]), np.array([2.0, 0.5, 1.0, 0.25])
    want_o, want_w = float(np.mean(ratios * returns)), float(np.sum(ratios * returns) / ratios.sum())
    got_o = as_real(2, ordinary_is(returns, ratios), "ordinary_is(...)")
    got_w = as_real(2, weighted_is(returns, ratios), "weighted_is(...)")
    if close(got_o, want_w) and close(got_w, want_o):
        fail(2, "you swapped them: ordinary IS divides by n, weighted IS by the sum of the ratios.")
    for name, got, want in (("ordinary_is", got_o, want_o), ("weighted_is", got_w, want_w)):
        if close(got, want):
            continue
        mistakes = (
            (returns.mean(), "you ignored the ratios: behaviour returns estimate v_b, not v_pi."),
            (float(np.mean(returns / ratios)), "multiply the returns by rho, do not divide."),
            (float(np.sum(ratios * returns)), "you returned the sum; ordinary IS divides it by n."),
        )
        what = f"{name} = {got:.4f}, expected {want:.4f}"
        fail(
            2, f"{what}: " + next((text for wrong, text in mistakes if close(got, wrong)), "see the formula.")
        )
    if not close(weighted_is(returns, np.full(4, 3.0)), returns.mean()):
        fail(2, "weighted_is with equal ratios must give the plain mean of the returns.")
    passed(2, "ordinary IS is unbiased; weighted IS is biased for finite n but never leaves the range of G.")


def exercise_3(visit_distribution: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> None:
    """``visit_distribution(P_b, mu0)``: expected visits per episode under b, normalised (d_b)."""
    corridor = short_corridor_mdp()
    chain = TabularMDP(  # one action, a non-symmetric substochastic P_b (rows leak into termination)
        P=np.array([[[0.1, 0.6, 0.2], [0.0, 0.3, 0.5], [0.4, 0.0, 0.2]]]),
        R=np.zeros((3, 1)),
        mu0=np.array([1.0, 0.0, 0.0]),
        features=np.eye(3),
        gamma=1.0,
    )
    cases = (
        ("the corridor, uniform b", corridor, corridor_policy(0.5)),
        ("the corridor, Pr(right) = 0.8", corridor, corridor_policy(0.8)),
        ("a 3-state chain", chain, np.ones((3, 1))),
    )
    for label, mdp, b in cases:
        P_b, _ = policy_transition(mdp, b)
        got = as_array(3, visit_distribution(P_b, mdp.mu0), f"visit_distribution({label})", (3,))
        want = behaviour_distribution(mdp, b)
        if close(got, want):
            continue
        visits = np.linalg.solve(np.eye(3) - P_b.T, mdp.mu0)
        wrong_side = np.linalg.solve(np.eye(3) - P_b, mdp.mu0)
        mistakes = (
            (visits, "those are expected visit counts; divide by their sum to get a distribution."),
            (wrong_side / wrong_side.sum(), "transpose P_b: visits flow forward, x = mu0 + P_b^T x."),
            (mdp.mu0, "that is the start distribution; d_b counts every visit of the episode."),
        )
        what = f"visit_distribution({label}) = {np.round(got, 4)}, expected {np.round(want, 4)}"
        fail(
            3,
            f"{what}: "
            + next((text for wrong, text in mistakes if close(got, wrong)), "solve (I - P_b^T) x = mu0."),
        )
    passed(3, "d_b = normalised (I - P_b^T)^-1 mu0, pglab.mdp.behaviour_distribution.")


def exercise_4(td_matrix: Callable[..., np.ndarray]) -> None:
    """``td_matrix(features, d, P_pi, gamma)`` against A = Phi^T D (I - gamma P_pi) Phi (off-policy TD(0))."""
    mdp = theta_two_theta_mdp(0.9)
    pi = np.array([[0.9, 0.1], [0.7, 0.3]])
    P_pi, _ = policy_transition(mdp, pi)
    d = stationary_distribution(policy_transition(mdp, np.full((2, 2), [0.7, 0.3]))[0])  # (0.3, 0.7)
    features = np.array([[1.0, 0.5], [2.0, -1.0]])  # two features, so every transposition shows
    got = as_array(4, td_matrix(features, d, P_pi, mdp.gamma), "td_matrix(...)", (2, 2))
    want = td_system(mdp, pi, d, 0.0, features)[0]
    if close(got, want):
        passed(4, "A = Phi^T D (I - gamma P_pi) Phi; the expected TD(0) update is c - A w.")
        return
    D, eye, Phi = np.diag(d), np.eye(2), features
    mistakes = (
        (-want, "wrong sign: A = Phi^T D (I - gamma P_pi) Phi (TD is stable when A is positive definite)."),
        (Phi.T @ (eye - mdp.gamma * P_pi) @ Phi, "weight the states by d: A = Phi^T D (I - gamma P_pi) Phi."),
        (Phi.T @ D @ (eye - P_pi) @ Phi, "you forgot gamma in front of P_pi."),
        (Phi.T @ (eye - mdp.gamma * P_pi) @ D @ Phi, "D goes next to Phi^T: Phi^T D (I - gamma P_pi) Phi."),
        (Phi @ D @ (eye - mdp.gamma * P_pi) @ Phi.T, "transpose: the features matrix is (states, features)."),
        (want.T, "you built the transpose of A."),
    )
    what = f"td_matrix = {np.round(got, 4).tolist()}, expected {np.round(want, 4).tolist()}"
    fail(4, f"{what}: " + next((text for wrong, text in mistakes if close(got, wrong)), "see the formula."))
