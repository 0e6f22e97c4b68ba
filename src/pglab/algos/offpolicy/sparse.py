"""The fast path of :class:`~pglab.algos.offpolicy.tabular.LinearOffPolicyActorCritic` for binary features with
exactly ``n_active`` ones per state (tile coding plus a bias unit), used by :mod:`pglab.algos.offpolicy.control`.

Same equations (tabular.py's module docstring), same parameters and traces, float64, with per-run step sizes
(alpha, beta, alpha_h), so one batch can train a step-size grid. The learner is told the indices of the active
features instead of a dense phi, and walks through many steps of a behaviour block in one compiled call
(:func:`numba.njit`): the trainer calls Python only where a run's episode ends. Per run and step, the policy
(softmax logits or Gaussian mu, sigma), V(S_t), V(S_{t+1}) and h . phi are gathers of the active entries; the
traces and parameters are updated densely in one fused pass (e = c e, w += alpha rho delta e over all features,
then the phi terms on the active entries), the arithmetic of the dense update in a different order, so the two
agree to rounding (tested step by step on Mountain Car and Pendulum behaviour, 1e-12 of the largest entry).
Each run's numbers are computed from its own row only, so a run's numbers do not depend on its batch.
``benchmarks/offpolicy_control_throughput.py`` measures the two.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pglab.algos.offpolicy.tabular import LinearOffPolicyActorCritic
from pglab.policies import LinearGaussianPolicy, LinearSoftmaxPolicy

STATE = ("w", "h", "theta", "e", "psi", "F", "rho_prev")
"""The learner's state, named and shaped as the dense reference's."""


def _step_size_per_run(name: str, value, n_runs: int) -> np.ndarray:
    """A step size of the reference learner, a scalar or one per run (shape (R,) or (R, 1, ...), as the dense
    update broadcasts it over a run's rows), as an array (R,)."""
    values = np.asarray(value, dtype=np.float64)
    if values.ndim == 0:
        return np.full(n_runs, float(values))
    if values.shape[0] != n_runs or values.size != n_runs:
        raise ValueError(
            f"SparseOffPolicyActorCritic: {name} must be a scalar or one value per run (shape ({n_runs},) or "
            f"({n_runs}, 1, ...)), got shape {values.shape}"
        )
    return values.reshape(n_runs).copy()


class SparseOffPolicyActorCritic:
    """R runs of :class:`LinearOffPolicyActorCritic` updated from the indices of binary features. The step sizes
    ``alpha``, ``beta``, ``alpha_h`` are per run, arrays (R,) (the reference's scalars or per-run arrays); every
    other hyperparameter is shared. The state (:data:`STATE`) is held as the reference holds it."""

    def __init__(self, reference: LinearOffPolicyActorCritic) -> None:
        """The fast learner with the hyperparameters and a copy of the state of ``reference``."""
        if not np.array_equal(reference.lam_actor, reference.lam_critic) or np.ndim(reference.lam_critic):
            raise ValueError(
                "SparseOffPolicyActorCritic: lam_actor must equal lam_critic and be one value for all runs, got "
                f"lam_actor={reference.lam_actor}, lam_critic={reference.lam_critic}"
            )
        if not isinstance(reference.policy, LinearSoftmaxPolicy | LinearGaussianPolicy):
            raise TypeError(
                "SparseOffPolicyActorCritic: the policy must be a LinearSoftmaxPolicy or LinearGaussianPolicy, "
                f"got {type(reference.policy).__name__}"
            )
        self.policy, self.gamma, self.lam = (
            reference.policy,
            float(reference.gamma),
            float(reference.lam_critic),
        )
        n_runs = reference.w.shape[0]
        self.alpha, self.beta, self.alpha_h = (
            _step_size_per_run(name, getattr(reference, name), n_runs)
            for name in ("alpha", "beta", "alpha_h")
        )
        self.gtd, self.emphatic, self.start_interest = (
            reference.gtd,
            reference.emphatic,
            reference.start_interest,
        )
        for name in STATE:
            setattr(self, name, np.array(getattr(reference, name), dtype=np.float64))

    def block_inputs(self, block: dict) -> tuple[np.ndarray, ...]:
        """The per-step inputs of :meth:`learn` for a behaviour block (they do not depend on the learner): ``block``
        has ``active``, ``active_next`` (T, R, n), ``actions``, ``reward``, ``live`` (0 where S_{t+1} is terminal,
        phi = 0), ``first`` (T, R) and ``b_prob`` (R,). Returns active, active_next, actions (float64), reward,
        live, keep (0 at an episode's first step: the traces restart), interest i(S_t), each (T, R, ...), and
        1 / b (R,)."""
        active, active_next = (
            np.ascontiguousarray(block[k], dtype=np.int64) for k in ("active", "active_next")
        )
        keep = (~block["first"]).astype(np.float64)
        interest = block["first"].astype(np.float64) if self.start_interest else np.ones_like(keep)
        actions, reward, live = (
            np.ascontiguousarray(block[k], dtype=np.float64) for k in ("actions", "reward", "live")
        )
        return active, active_next, actions, reward, live, keep, interest, 1.0 / np.asarray(block["b_prob"])

    def learn(self, inputs: tuple[np.ndarray, ...], start: int, stop: int) -> None:
        """Apply steps ``start .. stop - 1`` of :meth:`block_inputs`'s ``inputs`` to every run, in order."""
        _learn_steps(
            start,
            stop,
            *inputs,
            self.gamma,
            self.lam,
            self.alpha,
            self.beta,
            self.alpha_h,
            self.gtd,
            self.emphatic,
            isinstance(self.policy, LinearSoftmaxPolicy),
            self.w,
            self.h,
            self.theta,
            self.e,
            self.psi,
            self.F,
            self.rho_prev,
        )


_SQRT_2PI = math.sqrt(2.0 * math.pi)


@njit(cache=True, nogil=True)
def _learn_steps(
    start, stop, active, active_next, actions, reward, live, keep, interest, inv_b,
    gamma, lam, alpha, beta, alpha_h, gtd, emphatic, softmax,
    w, h, theta, e, psi, F, rho_prev,
):  # fmt: skip
    """The dense update (tabular.py's ``LinearOffPolicyActorCritic.update``) of every run for steps start .. stop - 1,
    with phi the indicator of ``active[t, r]`` and phi' that of ``active_next[t, r]`` times ``live[t, r]``."""
    n_runs, n_rows, n_features = theta.shape
    n_active = active.shape[2]
    linear, coefficient = np.empty(n_rows), np.empty(n_rows)
    for t in range(start, stop):
        for r in range(n_runs):
            now, after = active[t, r], active_next[t, r]
            # pi(A_t|S_t) and the score's coefficients (the score is coefficient[p] * phi on row p)
            for p in range(n_rows):
                total = 0.0
                for j in range(n_active):
                    total += theta[r, p, now[j]]
                linear[p] = total
            if softmax:
                largest = linear.max()
                normaliser = 0.0
                for p in range(n_rows):
                    linear[p] = math.exp(linear[p] - largest)
                    normaliser += linear[p]
                action = int(actions[t, r])
                for p in range(n_rows):
                    coefficient[p] = -linear[p] / normaliser
                coefficient[action] += 1.0
                pi_a = linear[action] / normaliser
            else:
                sigma = math.exp(linear[1])
                z = (actions[t, r] - linear[0]) / sigma
                pi_a = math.exp(-0.5 * z * z) / (sigma * _SQRT_2PI)
                coefficient[0], coefficient[1] = z / sigma, z * z - 1.0
            rho = pi_a * inv_b[r]
            c = gamma * lam * (rho_prev[r] * keep[t, r])  # traces restart at an episode's first step

            # TD error with the critic before this step's update
            v_now, v_next = 0.0, 0.0
            for j in range(n_active):
                v_now += w[r, now[j]]
                v_next += w[r, after[j]]
            delta = reward[t, r] + gamma * live[t, r] * v_next - v_now
            rho_delta = rho * delta
            if emphatic:
                F[r] = c * F[r] + interest[t, r]
                for p in range(n_rows):
                    coefficient[p] *= F[r]

            # e = c e + phi, w += alpha (rho delta e [- gamma (1 - lambda) rho (h . e) phi']), GTD's h
            critic_step = alpha[r] * rho_delta
            if gtd:
                h_phi, h_e = 0.0, 0.0
                for j in range(n_active):
                    h_phi += h[r, now[j]]
                for k in range(n_features):
                    e[r, k] *= c
                for j in range(n_active):
                    e[r, now[j]] += 1.0
                for k in range(n_features):
                    h_e += h[r, k] * e[r, k]
                    w[r, k] += critic_step * e[r, k]
                    h[r, k] += alpha_h[r] * rho_delta * e[r, k]
                gtd_term = alpha[r] * gamma * (1.0 - lam) * rho * h_e * live[t, r]
                for j in range(n_active):
                    h[r, now[j]] -= alpha_h[r] * h_phi
                    w[r, after[j]] -= gtd_term
            else:
                for k in range(n_features):
                    e[r, k] *= c
                    w[r, k] += critic_step * e[r, k]
                for j in range(n_active):
                    e[r, now[j]] += 1.0
                    w[r, now[j]] += critic_step
            # psi = c psi + F g, theta += beta rho delta psi
            actor_step = beta[r] * rho_delta
            for p in range(n_rows):
                for k in range(n_features):
                    psi[r, p, k] *= c
                    theta[r, p, k] += actor_step * psi[r, p, k]
                for j in range(n_active):
                    psi[r, p, now[j]] += coefficient[p]
                    theta[r, p, now[j]] += actor_step * coefficient[p]
            rho_prev[r] = rho
