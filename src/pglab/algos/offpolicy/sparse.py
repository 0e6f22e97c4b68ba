"""The fast path of :class:`~pglab.algos.offpolicy.tabular.LinearOffPolicyActorCritic` for binary features with
exactly ``n_active`` ones per state (tile coding plus a bias unit), used by :mod:`pglab.algos.offpolicy.control`.

Same equations (tabular.py's module docstring), same parameters and traces, float64. The learner is told the
indices of the active features instead of a dense phi, and every per-step operation touches only those:

- logits / mu, sigma, pi(a|s) and w . (gamma phi' - phi) are gathers of the active entries of theta and w; the
  score (1[a] - pi) (x) phi (softmax) or (z / sigma, z^2 - 1) (x) phi (Gaussian) is computed on the active
  columns only, by the policy's own ``prob_and_score`` on the gathered parameters with phi = 1.
- Traces are scaled lazily: e = s_e e_hat, psi = s_psi psi_hat, so the decay e *= c is s_e *= c and
  e += phi is e_hat[active] += 1 / s_e. The parameters, which move along the traces every step, are kept as
  w = u_w + k_w e_hat and theta = u_theta + k_theta psi_hat (h = u_h + k_h e_hat for GTD): w += a e is
  k_w += a s_e, and a change of e_hat on the active entries is compensated in u_w there. The few updates that
  are not along a trace (GTD's phi' and phi terms) go into u directly.
- A run's scaled representation is folded back (u += k x_hat, x_hat *= s, s = 1, k = 0; O(n_features)) whenever
  its scale would leave [1 / SCALE_BOUND, SCALE_BOUND], and so at every trace restart (c = 0). Bounding the scale
  bounds the cancellation in u + k x_hat, so the results equal the dense update to rounding (tested step by step
  on Mountain Car and Pendulum behaviour, w, theta and traces within 1e-12 relative).

What is left dense is the folding (every few steps per run at lambda = 0.9, every step at lambda = 0) and,
for GTD, the dot product h . e. The active indices of a state must be distinct (each tiling has its own tiles).
"""

from __future__ import annotations

import numpy as np

from pglab.algos.offpolicy.tabular import LinearOffPolicyActorCritic

SCALE_BOUND = 64.0
"""A run's trace scales stay in [1 / SCALE_BOUND, SCALE_BOUND]: a run whose scale leaves it is folded at once."""
FOLD_EVERY, FOLD_SCALE = 16, 8.0
"""Every FOLD_EVERY updates, every run whose scale is outside [1 / FOLD_SCALE, FOLD_SCALE] is folded: fewer, larger
foldings. The schedule counts updates, the same for every run, so whether a run is folded never depends on the
other runs of the batch (``run_many(seeds)`` equals ``[run(s) for s in seeds]`` number for number)."""


def _per_run(values: np.ndarray, like: np.ndarray) -> np.ndarray:
    """Per-run values (rows,) shaped to broadcast against rows of ``like`` (rows, ...)."""
    return values.reshape(-1, *([1] * (like.ndim - 1)))


class SparseOffPolicyActorCritic:
    """R runs of :class:`LinearOffPolicyActorCritic` (same hyperparameters, same state) updated from the indices
    of binary features. ``w``, ``h``, ``theta``, ``e``, ``psi`` are properties computed from the scaled
    representation (fresh arrays: writing into them changes nothing); ``F`` and ``rho_prev`` are stored as such."""

    def __init__(self, reference: LinearOffPolicyActorCritic) -> None:
        """The fast learner with the hyperparameters and in the state of ``reference`` (which is not changed)."""
        for name in ("policy", "gamma", "lam_critic", "lam_actor", "alpha", "beta", "alpha_h"):
            setattr(self, name, getattr(reference, name))
        self.gtd, self.emphatic, self.start_interest = (
            reference.gtd,
            reference.emphatic,
            reference.start_interest,
        )
        self.F, self.rho_prev = reference.F.copy(), reference.rho_prev.copy()
        n_runs, n_blocks, n_features = reference.theta.shape
        self._u_w, self._u_h, self._e_hat = reference.w.copy(), reference.h.copy(), reference.e.copy()
        self._u_theta, self._psi_hat = reference.theta.copy(), reference.psi.copy()
        self._k_w, self._k_h, self._k_theta = np.zeros(n_runs), np.zeros(n_runs), np.zeros(n_runs)
        # flat views for gathers and scatters on active indices
        self._flat = {
            name: getattr(self, name).reshape(-1)
            for name in ("_u_w", "_u_h", "_e_hat", "_u_theta", "_psi_hat")
        }
        self._s_e = np.ones(n_runs)
        critic = [(self._u_w, self._k_w, self._e_hat)] + (
            [(self._u_h, self._k_h, self._e_hat)] if self.gtd else []
        )
        actor = [(self._u_theta, self._k_theta, self._psi_hat)]
        # trace families (scale, hats, parameters moving along them, c_actor?): one if both traces decay alike
        if self.lam_actor == self.lam_critic:
            self._s_psi = self._s_e
            self._families = [(self._s_e, [self._e_hat, self._psi_hat], critic + actor, False)]
        else:
            self._s_psi = np.ones(n_runs)
            self._families = [
                (self._s_e, [self._e_hat], critic, False),
                (self._s_psi, [self._psi_hat], actor, True),
            ]
        self._updates = 0  # counts update_active calls (the folding schedule)
        self._ones = np.ones((n_runs, 1))  # phi on the active entries (broadcast)
        runs = np.arange(n_runs)
        self._row_offset = (runs * n_features)[:, None]  # (R, 1)
        self._block_offset = ((runs[:, None] * n_blocks + np.arange(n_blocks)) * n_features)[:, :, None]

    # --- the state, as the dense learner holds it --------------------------------------------------------
    @property
    def w(self) -> np.ndarray:
        return self._u_w + self._k_w[:, None] * self._e_hat

    @property
    def h(self) -> np.ndarray:
        return self._u_h + self._k_h[:, None] * self._e_hat

    @property
    def e(self) -> np.ndarray:
        return self._s_e[:, None] * self._e_hat

    @property
    def theta(self) -> np.ndarray:
        return self._u_theta + self._k_theta[:, None, None] * self._psi_hat

    @property
    def psi(self) -> np.ndarray:
        return self._s_psi[:, None, None] * self._psi_hat

    # --- block-level preparation -------------------------------------------------------------------------
    def flat_indices(self, active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat indices of active features ``(..., R, n)`` into w, h, e (``(..., R, n)``) and into theta, psi
        (``(..., R, P, n)``)."""
        active = np.asarray(active, dtype=np.int64)
        return self._row_offset + active, self._block_offset + active[..., None, :]

    def block_inputs(self, block: dict) -> tuple[np.ndarray, ...]:
        """The arguments of :meth:`update_active` for every step of a behaviour block (they do not depend on the
        learner): ``block`` has ``active``, ``active_next`` (T, R, n), ``actions``, ``reward``, ``live`` (0 where
        S_{t+1} is terminal, phi = 0), ``first`` (T, R) and ``b_prob`` (R,). Every entry but the last (inv_b,
        (R,)) has the leading axis T."""
        index, index_theta = self.flat_indices(block["active"])
        index_next, _ = self.flat_indices(block["active_next"])
        # w . (gamma phi' - phi) = sum of td_coefficient * w[td_index]: -1 on S_t's features, gamma on S_{t+1}'s
        td_index = np.concatenate([index, index_next], axis=-1)
        next_coefficient = np.broadcast_to((self.gamma * block["live"])[..., None], index_next.shape)
        td_coefficient = np.concatenate([np.full(index.shape, -1.0), next_coefficient], axis=-1)
        keep = (~block["first"]).astype(np.float64)
        interest = block["first"].astype(np.float64) if self.start_interest else np.ones_like(keep)
        actions, reward = block["actions"], block["reward"]
        return td_index, td_coefficient, index_theta, actions, reward, keep, interest, 1.0 / block["b_prob"]

    # --- the update --------------------------------------------------------------------------------------
    @staticmethod
    def _fold(scale: np.ndarray, hats: list[np.ndarray], moving: list[tuple], bound: float) -> None:
        """Fold the runs whose scale is outside [1 / bound, bound] (c = 0 included): u += k x_hat, k = 0 for every
        (u, k, x_hat) in ``moving``, then x_hat *= scale and scale = 1 (in place; the values do not change)."""
        rows = np.flatnonzero(~((scale >= 1.0 / bound) & (scale <= bound)))
        for u, k, hat in moving:
            u[rows] += _per_run(k[rows], u) * hat[rows]
            k[rows] = 0.0
        for hat in hats:
            hat[rows] *= _per_run(scale[rows], hat)
        scale[rows] = 1.0

    def update_active(
        self, td_index, td_coefficient, index_theta, action, reward, keep, interest, inv_b
    ) -> None:
        """:meth:`LinearOffPolicyActorCritic.update` for binary features, with one step of
        :meth:`block_inputs` (td_index holds S_t's then S_{t+1}'s flat indices into w, index_theta S_t's into
        theta; keep, interest and inv_b as there)."""
        flat = self._flat
        n_active = index_theta.shape[-1]
        index, index_next = td_index[:, :n_active], td_index[:, n_active:]
        theta_active = (
            flat["_u_theta"][index_theta] + self._k_theta[:, None, None] * flat["_psi_hat"][index_theta]
        )
        pi_a, score = self.policy.prob_and_score(theta_active, self._ones, action)
        rho = pi_a * inv_b
        rho_prev = self.rho_prev * keep  # traces restart at an episode's first step
        c_critic = (self.gamma * self.lam_critic) * rho_prev
        c_actor = c_critic if self.lam_actor == self.lam_critic else (self.gamma * self.lam_actor) * rho_prev

        # traces: e_t = phi_t + c_t e_{t-1}, F_t = i_t + c_t F_{t-1}, psi_t = F_t g_t + c_t psi_{t-1}
        self._updates += 1
        bound = FOLD_SCALE if self._updates % FOLD_EVERY == 0 else SCALE_BOUND
        for scale, hats, moving, actor in self._families:
            scale *= c_actor if actor else c_critic
            if not (scale.min() >= 1.0 / bound and scale.max() <= bound):
                self._fold(scale, hats, moving, bound)
        added = (1.0 / self._s_e)[:, None]  # e_hat grows by this on the active entries
        flat["_u_w"][index] -= self._k_w[:, None] * added  # so that u + k e_hat does not change
        if self.gtd:
            flat["_u_h"][index] -= self._k_h[:, None] * added
        flat["_e_hat"][index] += added
        if self.emphatic:
            self.F *= c_actor
            self.F += interest
            score *= self.F[:, None, None]
        score /= self._s_psi[:, None, None]
        flat["_u_theta"][index_theta] -= self._k_theta[:, None, None] * score
        flat["_psi_hat"][index_theta] += score

        # TD error with the critic before this step's update
        w_td = flat["_u_w"][td_index] + self._k_w[:, None] * flat["_e_hat"][td_index]
        delta = reward + (td_coefficient * w_td).sum(axis=1)
        rho_delta = rho * delta
        if self.gtd:  # h . e and h . phi with h before this step's update
            h_e = self._s_e * (
                np.einsum("rk,rk->r", self._u_h, self._e_hat)
                + self._k_h * np.einsum("rk,rk->r", self._e_hat, self._e_hat)
            )
            h_phi = (flat["_u_h"][index] + self._k_h[:, None] * flat["_e_hat"][index]).sum(axis=1)
            self._k_h += self.alpha_h * rho_delta * self._s_e
            flat["_u_h"][index] -= (self.alpha_h * h_phi)[:, None]
            # - alpha gamma (1 - lambda) rho (h . e) phi(S_{t+1}), with gamma phi(S_{t+1}) from td_coefficient
            gtd_term = (self.alpha * (1.0 - self.lam_critic)) * rho * h_e
            flat["_u_w"][index_next] -= gtd_term[:, None] * td_coefficient[:, n_active:]
        self._k_w += self.alpha * rho_delta * self._s_e
        self._k_theta += self.beta * rho_delta * self._s_psi
        self.rho_prev = rho
