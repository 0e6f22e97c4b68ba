"""The fast path of :class:`~pglab.algos.offpolicy.tabular.LinearOffPolicyActorCritic` for binary features with
exactly ``n_active`` ones per state (tile coding plus a bias unit), used by :mod:`pglab.algos.offpolicy.control`.

Same equations (tabular.py's module docstring), same parameters and traces, float64. The step sizes (alpha,
beta, alpha_h) may differ from run to run, so one batch can train a step-size grid. The learner is told the
indices of the active features instead of a dense phi, and every per-step operation touches only those:

- logits / mu, sigma, pi(a|s) and w . (gamma phi' - phi) are gathers of the active entries of theta and w; the
  score (1[a] - pi) (x) phi (softmax) or (z / sigma, z^2 - 1) (x) phi (Gaussian) is computed on the active
  columns only, by the policy's own ``prob_and_score`` on the gathered parameters with phi = 1.
- Traces are scaled lazily (critic and actor traces decay alike, lambda_critic = lambda_actor): e = s e_hat,
  psi = s psi_hat, so the decay e *= c is s *= c and e += phi is e_hat[active] += 1 / s. The parameters, which
  move along the traces every step, are kept as w = u_w + k_w e_hat and theta = u_theta + k_theta psi_hat
  (h = u_h + k_h e_hat for GTD): w += a e is k_w += a s, and a change of e_hat on the active entries is
  compensated in u_w there. The few updates not along a trace (GTD's phi' and phi terms) go into u directly.
  Critic and actor share one array per role ((R, 1 + P, n_features): block 0 the critic, then theta's P rows),
  so one gather and one scatter serve both.
- A run's scaled representation is folded back (u += k x_hat, x_hat *= s, s = 1, k = 0; O(n_features)) whenever
  its scale would leave [1 / SCALE_BOUND, SCALE_BOUND], and so at every trace restart (c = 0). Bounding the scale
  bounds the cancellation in u + k x_hat, so the results equal the dense update to rounding (tested step by step
  on Mountain Car and Pendulum behaviour, w, theta and traces within 1e-12 relative).

What is left dense is the folding and, for GTD, the dot product h . e. A run folds every few steps at
lambda = 0.9 with pi near uniform (c ~ 0.9), but also whenever c is tiny, which a peaked pi makes frequent
(rho = pi / b ~ 0 for the actions pi avoids), so the gain over the dense update shrinks as the policy learns
(``benchmarks/offpolicy_control_throughput.py`` measures it on a learned policy). A run with c = 0 at two
consecutive steps (lambda = 0: every step) has x_hat nonzero only on the previous step's entries, and its
folding touches only those. The active indices of a state must be distinct (each tiling has its own tiles).
"""

from __future__ import annotations

import numpy as np

from pglab.algos.offpolicy.tabular import LinearOffPolicyActorCritic

SCALE_BOUND = 64.0
"""A run's trace scales stay in [1 / SCALE_BOUND, SCALE_BOUND]: a run whose scale leaves it is folded at once."""
FOLD_EVERY, FOLD_SCALE = 16, 8.0
"""Every FOLD_EVERY updates, every run whose scale is outside [1 / FOLD_SCALE, FOLD_SCALE] is folded: fewer, larger
foldings. The schedule counts updates, the same for every run, so whether a run is folded never depends on the
other runs of the batch (a run trained in a batch, whatever the others' seeds and step sizes, equals the run trained
alone, number for number)."""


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


def _per_run(values: np.ndarray, like: np.ndarray) -> np.ndarray:
    """Per-run values (rows,) shaped to broadcast against rows of ``like`` (rows, ...)."""
    return values.reshape(-1, *([1] * (like.ndim - 1)))


class SparseOffPolicyActorCritic:
    """R runs of :class:`LinearOffPolicyActorCritic` updated from the indices of binary features. The step sizes
    ``alpha``, ``beta``, ``alpha_h`` are per run, arrays (R,) (the reference's scalars or per-run arrays); every
    other hyperparameter is shared. ``w``, ``h``, ``theta``, ``e``, ``psi`` are properties computed from the scaled
    representation (fresh arrays: writing into them changes nothing); ``F`` and ``rho_prev`` are stored as such."""

    def __init__(self, reference: LinearOffPolicyActorCritic) -> None:
        """The fast learner with the hyperparameters and in the state of ``reference`` (which is not changed)."""
        if reference.lam_actor != reference.lam_critic:
            raise ValueError(
                "SparseOffPolicyActorCritic: lam_actor must equal lam_critic (one trace scale), got "
                f"lam_actor={reference.lam_actor}, lam_critic={reference.lam_critic}"
            )
        for name in ("policy", "gamma", "lam_critic"):
            setattr(self, name, getattr(reference, name))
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
        self.F, self.rho_prev = reference.F.copy(), reference.rho_prev.copy()
        n_runs, n_theta_rows, n_features = reference.theta.shape  # blocks: w, then theta's rows
        self._u = np.concatenate([reference.w[:, None], reference.theta], axis=1)  # (R, 1 + P, K)
        self._hat = np.concatenate([reference.e[:, None], reference.psi], axis=1)
        self._k = np.zeros((n_runs, 2))  # k_w, k_theta
        self._u_h, self._k_h = reference.h.copy(), np.zeros(n_runs)
        self._scale = np.ones(n_runs)
        self._fold_buffer = np.empty_like(self._u)
        self._step_sizes = np.stack([self.alpha, self.beta], axis=1)  # (R, 2): the steps of k_w, k_theta
        self._u_flat, self._hat_flat, self._u_h_flat = (
            self._u.reshape(-1),
            self._hat.reshape(-1),
            self._u_h.reshape(-1),
        )
        self._updates = 0  # counts update_active calls (the folding schedule)
        # runs whose x_hat is nonzero only on the last step's entries (_last into u, _last_h into u_h)
        self._sparse = np.zeros(n_runs, dtype=bool)
        self._last = self._last_h = np.zeros((n_runs, 0), dtype=np.int64)
        self._ones = np.ones((n_runs, 1))  # phi on the active entries (broadcast)
        self._columns = np.zeros(0, dtype=np.int64)  # which k (0: w, 1: theta) each gathered entry moves with
        runs = np.arange(n_runs)
        n_blocks = 1 + n_theta_rows
        self._block_offset = ((runs[:, None] * n_blocks + np.arange(n_blocks)) * n_features)[:, :, None]
        self._row_offset = (runs * n_features)[:, None]

    # --- the state, as the dense learner holds it --------------------------------------------------------
    @property
    def w(self) -> np.ndarray:
        return self._u[:, 0] + self._k[:, :1] * self._hat[:, 0]

    @property
    def h(self) -> np.ndarray:
        return self._u_h + self._k_h[:, None] * self._hat[:, 0]

    @property
    def e(self) -> np.ndarray:
        return self._scale[:, None] * self._hat[:, 0]

    @property
    def theta(self) -> np.ndarray:
        return self._u[:, 1:] + self._k[:, 1, None, None] * self._hat[:, 1:]

    @property
    def psi(self) -> np.ndarray:
        return self._scale[:, None, None] * self._hat[:, 1:]

    # --- block-level preparation -------------------------------------------------------------------------
    def block_inputs(self, block: dict) -> tuple[np.ndarray, ...]:
        """The arguments of :meth:`update_active` for every step of a behaviour block (they do not depend on the
        learner): ``block`` has ``active``, ``active_next`` (T, R, n), ``actions``, ``reward``, ``live`` (0 where
        S_{t+1} is terminal, phi = 0), ``first`` (T, R) and ``b_prob`` (R,). Every entry but the last (inv_b,
        (R,)) has the leading axis T."""
        active, active_next = (
            np.asarray(block[k], dtype=np.int64)[..., None, :] for k in ("active", "active_next")
        )
        n_active, n_blocks = active.shape[-1], self._block_offset.shape[1]
        # flat indices of S_t's features in every block (w, theta rows), then of S_{t+1}'s in w's block
        index = np.concatenate(
            [
                (self._block_offset + active).reshape(*active.shape[:2], -1),
                (self._block_offset[:, :1] + active_next)[..., 0, :],
            ],
            axis=-1,
        )
        self._columns = np.repeat([0] + [1] * (n_blocks - 1) + [0], n_active)
        # w . (gamma phi' - phi) = sum of coefficient * (gathered values): -1 at S_t in w, gamma at S_{t+1}
        coefficient = np.zeros(index.shape)
        coefficient[..., :n_active] = -1.0
        coefficient[..., n_blocks * n_active :] = (self.gamma * block["live"])[..., None]
        index_h = self._row_offset + np.concatenate([active, active_next], axis=-1)[..., 0, :]
        keep = (~block["first"]).astype(np.float64)
        interest = block["first"].astype(np.float64) if self.start_interest else np.ones_like(keep)
        actions, reward = block["actions"], block["reward"]
        return index, coefficient, index_h, actions, reward, keep, interest, 1.0 / block["b_prob"]

    # --- the update --------------------------------------------------------------------------------------
    def _fold(self, bound: float) -> None:
        """Fold the runs whose scale is outside [1 / bound, bound] (c = 0 included): u += k x_hat and k = 0 (u_h,
        k_h too), then x_hat *= scale and scale = 1 (in place; the values do not change). When most runs fold,
        whole arrays are updated, the other runs with k = 0 and scale = 1 (which leave their numbers as they are),
        so a run's numbers never depend on the other runs of the batch."""
        fold = ~((self._scale >= 1.0 / bound) & (self._scale <= bound))
        # c = 0 where x_hat is nonzero only on the last step's entries: fold and clear those entries only
        clear = fold & self._sparse & (self._scale == 0.0)
        if clear.any():
            rows = np.flatnonzero(clear)
            last, n_active = self._last[rows], self._last_h.shape[1]
            self._u_flat[last] += self._k[rows][:, self._columns[: last.shape[1]]] * self._hat_flat[last]
            if self.gtd:
                self._u_h_flat[self._last_h[rows]] += (
                    self._k_h[rows, None] * self._hat_flat[last[:, :n_active]]
                )
            self._hat_flat[last] = 0.0
            fold &= ~clear
            self._k[clear], self._k_h[clear], self._scale[clear] = 0.0, 0.0, 1.0
            if not fold.any():
                return
        block_k = [0] + [1] * (self._u.shape[1] - 1)  # k_w for w's block, k_theta for theta's
        if 3 * np.count_nonzero(fold) > len(fold):
            k = np.where(fold[:, None], self._k, 0.0)[:, block_k]
            np.multiply(self._hat, k[:, :, None], out=self._fold_buffer)
            self._u += self._fold_buffer
            if self.gtd:
                self._u_h += np.where(fold, self._k_h, 0.0)[:, None] * self._hat[:, 0]
            self._hat *= np.where(fold, self._scale, 1.0)[:, None, None]
        else:
            rows = np.flatnonzero(fold)
            self._u[rows] += self._k[rows][:, block_k, None] * self._hat[rows]
            if self.gtd:
                self._u_h[rows] += self._k_h[rows, None] * self._hat[rows, 0]
            self._hat[rows] *= _per_run(self._scale[rows], self._hat)
        self._k[fold], self._k_h[fold], self._scale[fold] = 0.0, 0.0, 1.0

    def update_active(self, index, coefficient, index_h, action, reward, keep, interest, inv_b) -> None:
        """:meth:`LinearOffPolicyActorCritic.update` for binary features, with one step of :meth:`block_inputs`
        (``index``: S_t's flat indices into w and theta, then S_{t+1}'s into w; keep, interest, inv_b as there)."""
        n_runs, n_blocks = self._u.shape[:2]
        n_active = index.shape[1] // (n_blocks + 1)
        now = index[:, : n_blocks * n_active]  # S_t in every block
        k = self._k[:, self._columns]
        values = self._u_flat[index] + k * self._hat_flat[index]  # w(S_t), theta(S_t), w(S_{t+1})
        theta_active = values[:, n_active : n_blocks * n_active].reshape(n_runs, n_blocks - 1, n_active)
        pi_a, score = self.policy.prob_and_score(theta_active, self._ones, action)
        rho = pi_a * inv_b
        c = (self.gamma * self.lam_critic) * (
            self.rho_prev * keep
        )  # traces restart at an episode's first step

        # traces: e_t = phi_t + c_t e_{t-1}, F_t = i_t + c_t F_{t-1}, psi_t = F_t g_t + c_t psi_{t-1}
        self._updates += 1
        bound = FOLD_SCALE if self._updates % FOLD_EVERY == 0 else SCALE_BOUND
        self._scale *= c
        if not (self._scale.min() >= 1.0 / bound and self._scale.max() <= bound):
            self._fold(bound)
            k = self._k[:, self._columns]
        if self.emphatic:
            self.F *= c
            self.F += interest
            score *= self.F[:, None, None]
        # x_hat grows by (phi, F g) / scale on S_t's entries; u changes so that u + k x_hat does not
        added = np.empty((n_runs, n_blocks, n_active))
        added[:, 0], added[:, 1:] = 1.0, score
        added /= self._scale[:, None, None]
        added = added.reshape(n_runs, -1)
        self._u_flat[now] -= k[:, : now.shape[1]] * added
        self._hat_flat[now] += added
        if self.gtd:
            self._u_h_flat[index_h[:, :n_active]] -= self._k_h[:, None] * added[:, :n_active]
        # where c = 0, x_hat is now nonzero only on S_t's entries
        self._sparse, self._last, self._last_h = c == 0.0, now, index_h[:, :n_active]

        # TD error with the critic before this step's update
        delta = reward + (coefficient * values).sum(axis=1)
        rho_delta = rho * delta
        if self.gtd:  # h . e and h . phi with h before this step's update
            e_hat = self._hat[:, 0]
            h_e = self._scale * (
                np.einsum("rk,rk->r", self._u_h, e_hat) + self._k_h * np.einsum("rk,rk->r", e_hat, e_hat)
            )
            h_index = index_h[:, :n_active]
            h_phi = (self._u_h_flat[h_index] + self._k_h[:, None] * self._hat_flat[now[:, :n_active]]).sum(
                axis=1
            )
            self._k_h += self.alpha_h * rho_delta * self._scale
            self._u_h_flat[h_index] -= (self.alpha_h * h_phi)[:, None]
            # - alpha gamma (1 - lambda) rho (h . e) phi(S_{t+1}), with gamma phi(S_{t+1}) from the coefficients
            gtd_term = (self.alpha * (1.0 - self.lam_critic)) * rho * h_e
            tail = slice(n_blocks * n_active, None)
            self._u_flat[index[:, tail]] -= gtd_term[:, None] * coefficient[:, tail]
        self._k += (rho_delta * self._scale)[:, None] * self._step_sizes
        self.rho_prev = rho
