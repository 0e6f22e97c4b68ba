"""Exact tools over finite MDPs: the test oracles of the tabular replications.

A :class:`TabularMDP` holds only non-terminal states; probability mass that leaves ``P[a, s, :]``
(rows summing to less than one) is termination, and a terminal state has value 0 and features 0.

Policies are tables ``pi[s, a]`` (rows sum to one); the gradient tools take a score table
``score[s, a, k] = d ln pi(a|s) / d theta_k`` so they work for any parameterisation.
Everything here is a linear solve: values (:func:`evaluate_policy`), the behaviour state distribution
(:func:`behaviour_distribution`), objectives, the TD(lambda) fixed point of a linear critic under off-policy
weighting (:func:`td_fixed_point`), the exact expected update of GAC(lambda) / Degris Off-PAC(lambda)
(:func:`expected_actor_update`, reference ``offpolicy_actor_critic.md`` §4.1) and the roots of an update
direction along a one-parameter policy family (:func:`fixed_points_1d`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from pglab.validation import check_real

_ATOL = 1e-9


def _as_float_array(value, name: str, ndim: int) -> np.ndarray:
    """A read-only float64 copy of ``value`` with ``ndim`` dimensions and finite entries, or a clear error."""
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a numeric array, got {type(value).__name__}") from None
    if array.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimensions, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {array}")
    array.setflags(write=False)
    return array


def check_gamma(gamma: float, name: str = "gamma") -> float:
    """Return ``gamma`` as a float if it is a number in [0, 1], else raise naming ``name`` (``Owner.field``)."""
    owner, _, field = name.rpartition(".")
    return check_real(owner or "mdp", field, gamma, 0, 1)


@dataclass(frozen=True)
class TabularMDP:
    """A finite MDP with non-terminal states only.

    P[a, s, s2]: transition probability (rows may sum to < 1: the rest terminates);
    R[s, a]: expected reward (the environments emit it deterministically);
    mu0[s]: start distribution; features[s, k]: state features (terminal features are 0);
    gamma: discount. Arrays are validated and stored as read-only float64 copies.
    """

    P: np.ndarray
    R: np.ndarray
    mu0: np.ndarray
    features: np.ndarray
    gamma: float
    state_names: tuple[str, ...] = ()
    action_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        P = _as_float_array(self.P, "TabularMDP.P", 3)
        n_actions, n_states, n_next = P.shape
        if n_actions < 1 or n_states < 1 or n_next != n_states:
            raise ValueError(f"TabularMDP.P must have shape (n_actions, n_states, n_states), got {P.shape}")
        if np.any(P < 0) or np.any(P.sum(axis=2) > 1 + _ATOL):
            raise ValueError("TabularMDP.P must be non-negative with rows summing to at most 1")
        R = _as_float_array(self.R, "TabularMDP.R", 2)
        if R.shape != (n_states, n_actions):
            raise ValueError(
                f"TabularMDP.R must have shape (n_states, n_actions) = {(n_states, n_actions)}, got {R.shape}"
            )
        mu0 = _as_float_array(self.mu0, "TabularMDP.mu0", 1)
        if mu0.shape != (n_states,) or np.any(mu0 < 0) or abs(mu0.sum() - 1) > _ATOL:
            raise ValueError(f"TabularMDP.mu0 must be a probability vector of length {n_states}, got {mu0}")
        features = _as_float_array(self.features, "TabularMDP.features", 2)
        if features.shape[0] != n_states or features.shape[1] < 1:
            raise ValueError(
                f"TabularMDP.features must have shape (n_states={n_states}, n_features), got {features.shape}"
            )
        gamma = check_gamma(self.gamma, "TabularMDP.gamma")
        for name, names, n in (
            ("state_names", self.state_names, n_states),
            ("action_names", self.action_names, n_actions),
        ):
            if names and len(names) != n:
                raise ValueError(f"TabularMDP.{name} must be empty or have {n} entries, got {names}")
        for name, value in (("P", P), ("R", R), ("mu0", mu0), ("features", features), ("gamma", gamma)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "state_names", tuple(self.state_names))
        object.__setattr__(self, "action_names", tuple(self.action_names))

    @property
    def n_states(self) -> int:
        return self.P.shape[1]

    @property
    def n_actions(self) -> int:
        return self.P.shape[0]

    @property
    def n_features(self) -> int:
        return self.features.shape[1]

    @property
    def termination(self) -> np.ndarray:
        """termination[s, a]: probability that taking a in s ends the episode."""
        return np.clip(1.0 - self.P.sum(axis=2).T, 0.0, 1.0)

    @property
    def can_terminate(self) -> bool:
        return bool(np.any(self.termination > _ATOL))

    def with_gamma(self, gamma: float) -> TabularMDP:
        """The same MDP with another discount."""
        return replace(self, gamma=gamma)


# --------------------------------------------------------------------------------------------------
# Policies as tables
# --------------------------------------------------------------------------------------------------


def check_policy(mdp: TabularMDP, pi, name: str = "pi") -> np.ndarray:
    """``pi`` as a float array of shape (n_states, n_actions) with probability rows, or a clear error."""
    pi = np.asarray(pi, dtype=np.float64)
    shape = (mdp.n_states, mdp.n_actions)
    if pi.shape != shape:
        raise ValueError(f"{name} must have shape (n_states, n_actions) = {shape}, got {pi.shape}")
    if not np.all(np.isfinite(pi)) or np.any(pi < 0) or np.any(np.abs(pi.sum(axis=1) - 1) > 1e-8):
        raise ValueError(f"{name} rows must be probability vectors, got {pi}")
    return pi


def _check_score(mdp: TabularMDP, score) -> np.ndarray:
    score = np.asarray(score, dtype=np.float64)
    if score.ndim != 3 or score.shape[:2] != (mdp.n_states, mdp.n_actions):
        raise ValueError(
            f"score must have shape (n_states, n_actions, n_params) = ({mdp.n_states}, {mdp.n_actions}, k), "
            f"got {score.shape}"
        )
    return score


def _check_state_vector(mdp: TabularMDP, x, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.shape != (mdp.n_states,) or not np.all(np.isfinite(x)):
        raise ValueError(f"{name} must be a finite vector of length n_states={mdp.n_states}, got {x}")
    return x


def _check_lambda(lam: float, name: str = "lam") -> float:
    return check_gamma(lam, name)


def uniform_policy(mdp: TabularMDP) -> np.ndarray:
    """pi[s, a] = 1 / n_actions."""
    return np.full((mdp.n_states, mdp.n_actions), 1.0 / mdp.n_actions)


def policy_transition(mdp: TabularMDP, pi) -> tuple[np.ndarray, np.ndarray]:
    """(P_pi[s, s2], r_pi[s]) of the Markov chain induced by ``pi``."""
    pi = check_policy(mdp, pi)
    P_pi = np.einsum("sa,ast->st", pi, mdp.P)
    r_pi = np.sum(pi * mdp.R, axis=1)
    return P_pi, r_pi


def _solve(matrix: np.ndarray, rhs: np.ndarray, what: str) -> np.ndarray:
    try:
        solution = np.linalg.solve(matrix, rhs)
    except np.linalg.LinAlgError:
        raise ValueError(f"{what}: the linear system is singular") from None
    if np.linalg.cond(matrix) > 1e12 or not np.all(np.isfinite(solution)):
        raise ValueError(
            f"{what}: the linear system is singular (condition number {np.linalg.cond(matrix):.3g})"
        )
    return solution


@dataclass(frozen=True)
class PolicyValues:
    """V[s] and Q[s, a] of a policy (terminal values are 0)."""

    V: np.ndarray
    Q: np.ndarray


def evaluate_policy(mdp: TabularMDP, pi) -> PolicyValues:
    """Exact V^pi = (I - gamma P_pi)^-1 r_pi and Q^pi = R + gamma P V^pi by a linear solve.

    Raises ValueError when the value is undefined (gamma = 1 and pi never terminates from some state).
    """
    P_pi, r_pi = policy_transition(mdp, pi)
    V = _solve(
        np.eye(mdp.n_states) - mdp.gamma * P_pi, r_pi, "evaluate_policy (does pi terminate when gamma=1?)"
    )
    Q = mdp.R + mdp.gamma * np.einsum("ast,t->sa", mdp.P, V)
    return PolicyValues(V=V, Q=Q)


def start_value(mdp: TabularMDP, pi) -> float:
    """The start-state objective sum_s mu0(s) V^pi(s)."""
    return float(mdp.mu0 @ evaluate_policy(mdp, pi).V)


def expected_visits(mdp: TabularMDP, b, horizon: int | None = None) -> np.ndarray:
    """Expected number of visits per episode to each state under ``b``, starting from mu0.

    Without ``horizon``: (I - P_b^T)^-1 mu0, which needs b to terminate with probability one.
    With ``horizon`` H (a time limit): sum_{t < H} (P_b^T)^t mu0.
    """
    P_b, _ = policy_transition(mdp, check_policy(mdp, b, "b"))
    if horizon is None:
        return _solve(np.eye(mdp.n_states) - P_b.T, mdp.mu0, "expected_visits (b must terminate w.p. 1)")
    if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)) or horizon < 1:
        raise ValueError(f"horizon must be a positive int or None, got {horizon!r}")
    visits, occupancy = np.zeros(mdp.n_states), mdp.mu0.copy()
    for _ in range(int(horizon)):
        visits += occupancy
        occupancy = P_b.T @ occupancy
    return visits


def stationary_distribution(P: np.ndarray) -> np.ndarray:
    """The unique stationary distribution d = P^T d of a stochastic matrix (ValueError if not unique)."""
    n = P.shape[0]
    if np.any(np.abs(P.sum(axis=1) - 1) > 1e-8):
        raise ValueError("stationary_distribution needs a stochastic matrix (rows summing to 1)")
    system = np.vstack([P.T - np.eye(n), np.ones((1, n))])
    rhs = np.concatenate([np.zeros(n), [1.0]])
    if np.linalg.matrix_rank(system) < n:
        raise ValueError("stationary_distribution: the chain has no unique stationary distribution")
    d, *_ = np.linalg.lstsq(system, rhs, rcond=None)
    return np.clip(d, 0.0, None) / np.clip(d, 0.0, None).sum()


def behaviour_distribution(mdp: TabularMDP, b, horizon: int | None = None) -> np.ndarray:
    """The state distribution d_b of behaviour data (reference §1).

    Episodic (some mass terminates under b) or with a ``horizon`` (time-limit episodes restarted from mu0):
    normalised expected visits per episode. Continuing (P_b stochastic, no horizon): the stationary
    distribution of P_b.
    """
    b = check_policy(mdp, b, "b")
    P_b, _ = policy_transition(mdp, b)
    if horizon is None and np.all(np.abs(P_b.sum(axis=1) - 1) < _ATOL):
        return stationary_distribution(P_b)
    visits = expected_visits(mdp, b, horizon)
    return visits / visits.sum()


def start_interest_mass(mdp: TabularMDP, b, horizon: int | None = None) -> np.ndarray:
    """Per-step interest mass of the start-state objective: mu0 / (expected episode length under b).

    This is what i(S_t) = 1[t is an episode's first step] contributes per behaviour step, on the same
    per-step scale as d_b, so expected updates with it are comparable with those of the excursion objective.
    """
    return mdp.mu0 / expected_visits(mdp, b, horizon).sum()


def excursion_objective(mdp: TabularMDP, pi, d) -> float:
    """J_b = sum_s d(s) V^pi(s): the excursion objective for a behaviour state distribution d."""
    return float(_check_state_vector(mdp, d, "d") @ evaluate_policy(mdp, pi).V)


def emphatic_weights(mdp: TabularMDP, pi, interest_mass) -> np.ndarray:
    """m = (I - gamma P_pi^T)^-1 interest_mass: the state weighting of the exact off-policy gradient."""
    P_pi, _ = policy_transition(mdp, pi)
    i = _check_state_vector(mdp, interest_mass, "interest_mass")
    return _solve(np.eye(mdp.n_states) - mdp.gamma * P_pi.T, i, "emphatic_weights")


def policy_gradient(mdp: TabularMDP, pi, score, interest_mass) -> np.ndarray:
    """Exact gradient of sum_s interest_mass(s) V^pi(s): sum_s m(s) sum_a pi score Q (emphatic weights m)."""
    pi = check_policy(mdp, pi)
    score = _check_score(mdp, score)
    m = emphatic_weights(mdp, pi, interest_mass)
    Q = evaluate_policy(mdp, pi).Q
    return np.einsum("s,sa,sak->k", m, pi * Q, score)


# --------------------------------------------------------------------------------------------------
# Linear critic: off-policy TD(lambda) fixed point
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TDFixedPoint:
    """The off-policy TD(lambda) system A w = c and its solution w (critic V-hat = features @ w).

    The expected critic update at weights w is c - A w; A not positive definite means plain TD may diverge.
    """

    w: np.ndarray
    A: np.ndarray
    c: np.ndarray


def td_system(mdp: TabularMDP, pi, d, lam: float, features=None) -> tuple[np.ndarray, np.ndarray]:
    """(A, c) of off-policy TD(lambda) with state weighting d (reference §4.1 step 2).

    K = (I - gamma lambda P_pi)^-1, A = Phi^T D K (I - gamma P_pi) Phi, c = Phi^T D K r_pi.
    """
    lam = _check_lambda(lam)
    d = _check_state_vector(mdp, d, "d")
    Phi = mdp.features if features is None else np.asarray(features, dtype=np.float64)
    if Phi.ndim != 2 or Phi.shape[0] != mdp.n_states:
        raise ValueError(f"features must have shape (n_states={mdp.n_states}, n_features), got {Phi.shape}")
    P_pi, r_pi = policy_transition(mdp, pi)
    eye = np.eye(mdp.n_states)
    DK = np.diag(d) @ _solve(eye - mdp.gamma * lam * P_pi, eye, "td_system (I - gamma lambda P_pi)")
    A = Phi.T @ DK @ (eye - mdp.gamma * P_pi) @ Phi
    c = Phi.T @ DK @ r_pi
    return A, c


def td_fixed_point(mdp: TabularMDP, pi, d, lam: float, features=None) -> TDFixedPoint:
    """The TD(lambda) (= GTD(lambda)) fixed point w = A^-1 c of a linear critic under weighting d."""
    A, c = td_system(mdp, pi, d, lam, features)
    return TDFixedPoint(w=_solve(A, c, "td_fixed_point (A is singular)"), A=A, c=c)


# --------------------------------------------------------------------------------------------------
# Exact expected actor updates (reference §4.1 steps 3-5)
# --------------------------------------------------------------------------------------------------

Variant = Literal["gac", "offpac"]


def expected_td_errors(mdp: TabularMDP, critic_values) -> np.ndarray:
    """delta-hat[s, a] = R[s, a] + gamma sum_s2 P[a, s, s2] V-hat(s2) - V-hat(s) (V-hat(terminal) = 0)."""
    v = _check_state_vector(mdp, critic_values, "critic_values")
    return mdp.R + mdp.gamma * np.einsum("ast,t->sa", mdp.P, v) - v[:, None]


def expected_actor_update(
    mdp: TabularMDP,
    pi,
    score,
    d,
    lam: float,
    critic_values,
    interest_mass=None,
    variant: Variant = "gac",
) -> np.ndarray:
    """Expected per-step actor update E_b[rho_t delta_t psi_t] for a fixed critic V-hat = ``critic_values``.

    ``d`` is the behaviour state distribution, ``interest_mass`` the per-step interest (default d: the
    excursion objective; use :func:`start_interest_mass` for the start-state one). ``variant="gac"`` uses the
    emphasis-weighted trace of GAC(lambda) (f = (I - gamma lambda P_pi^T)^-1 interest_mass); ``"offpac"``
    is Degris' Off-PAC(lambda) trace (f = d). At lambda = 1 the GAC update is the exact gradient of
    sum_s interest_mass(s) V^pi(s) for any critic; at lambda = 0 both variants coincide.
    """
    pi = check_policy(mdp, pi)
    score = _check_score(mdp, score)
    lam = _check_lambda(lam)
    d = _check_state_vector(mdp, d, "d")
    interest = d if interest_mass is None else _check_state_vector(mdp, interest_mass, "interest_mass")
    if variant not in ("gac", "offpac"):
        raise ValueError(f"variant must be 'gac' or 'offpac', got {variant!r}")
    P_pi, _ = policy_transition(mdp, pi)
    carry = np.eye(mdp.n_states) - mdp.gamma * lam * P_pi.T
    f = _solve(carry, interest, "expected_actor_update (emphasis)") if variant == "gac" else d
    u = f[:, None, None] * score  # u[s, a, k]: the trace's new term F g at (s, a)
    inflow = mdp.gamma * lam * np.einsum("sa,ast,sak->tk", pi, mdp.P, u)
    y = _solve(carry, inflow, "expected_actor_update (carried trace)")  # y[s, k]
    delta = expected_td_errors(mdp, critic_values)
    return np.einsum("sa,sak->k", pi * delta, u + y[:, None, :])


def expected_actor_update_td(
    mdp: TabularMDP,
    pi,
    score,
    d,
    lam: float,
    interest_mass=None,
    variant: Variant = "gac",
    critic_lam: float | None = None,
) -> np.ndarray:
    """:func:`expected_actor_update` with the critic at its TD(``critic_lam``) fixed point (default lam)."""
    w = td_fixed_point(mdp, pi, d, lam if critic_lam is None else critic_lam).w
    return expected_actor_update(mdp, pi, score, d, lam, mdp.features @ w, interest_mass, variant)


# --------------------------------------------------------------------------------------------------
# Fixed points along a one-parameter family
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FixedPoint:
    """A zero of an update direction g(x) on [lo, hi]; ``stable`` if g decreases through it (ascent x += g).

    ``boundary`` marks an attracting end of the interval (g > 0 up to hi, or g < 0 down to lo).
    """

    x: float
    stable: bool
    boundary: bool = False


def fixed_points_1d(
    direction: Callable[[float], float], lo: float, hi: float, n_grid: int = 400, xtol: float = 1e-12
) -> list[FixedPoint]:
    """All sign changes of ``direction`` on a grid over [lo, hi], refined by bisection, plus boundary attractors."""
    if not lo < hi:
        raise ValueError(f"fixed_points_1d needs lo < hi, got lo={lo}, hi={hi}")
    if n_grid < 2:
        raise ValueError(f"n_grid must be >= 2, got {n_grid}")
    grid = np.linspace(lo, hi, n_grid)
    values = np.array([direction(float(x)) for x in grid])
    points: list[FixedPoint] = []
    if values[0] < 0:
        points.append(FixedPoint(float(lo), stable=True, boundary=True))
    for i in range(n_grid - 1):
        left, right = values[i], values[i + 1]
        if left == 0:
            if 0 < i and values[i - 1] != 0 and np.sign(values[i - 1]) != np.sign(right):
                points.append(FixedPoint(float(grid[i]), stable=bool(values[i - 1] > 0)))
            continue
        if np.sign(left) == np.sign(right) or right == 0:
            continue
        a, b, fa = grid[i], grid[i + 1], left
        while b - a > xtol:
            mid = 0.5 * (a + b)
            fm = direction(float(mid))
            if np.sign(fm) == np.sign(fa):
                a, fa = mid, fm
            else:
                b = mid
        points.append(FixedPoint(float(0.5 * (a + b)), stable=bool(left > 0)))
    if values[-1] > 0:
        points.append(FixedPoint(float(hi), stable=True, boundary=True))
    return points
