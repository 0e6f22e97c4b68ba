"""NAF, Normalized Advantage Functions (Gu et al. 2016; seed 003, slide 18): Q-learning with continuous actions.

The Q-network is built so that its maximum over actions is known in closed form:

    Q(s, a) = V(s) + A(s, a),   A(s, a) = -1/2 (a - mu(s))^T P(s) (a - mu(s)),   P(s) = L(s) L(s)^T

with L(s) lower-triangular and a positive (exp) diagonal, so P(s) is positive definite, A <= 0 and
max_a Q(s, a) = Q(s, mu(s)) = V(s). Three ReLU MLPs output V, mu (tanh, in the scaled action box [-1, 1]^d) and the
entries of L (the parameterisation of rllab++'s ``naf_mlp_q_function``, whose default shares no layers). The TD target needs
no maximisation: y = r + gamma (1 - terminated) V_w-(s'), with a Polyak-averaged target network w-; the loss
(y - Q_w(s, a))^2 trains all three heads. Exploration adds Gaussian noise to mu(s), as DDPG does.

Everything else -- replay, schedule, evaluation, the defaults of :class:`NAFConfig` -- is the off-policy loop of
:mod:`pglab.algos.common.off_policy` (DDPG's too), so NAF and DDPG differ only in how the critic is parameterised and what the actor is.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pandas as pd
import torch
import torch.nn.functional as F
from torch import nn

from pglab.algos.common.off_policy import OffPolicyConfig
from pglab.algos.common.replay import Batch
from pglab.algos.common.torch_nets import adam, hard_copy, mlp, obs_tensor, polyak_update


@dataclass(frozen=True)
class NAFConfig(OffPolicyConfig):
    """NAF on the off-policy loop of :mod:`pglab.algos.common.off_policy`. Defaults are DDPG's (zoo Pendulum-v1), so the two
    compare at equal budgets; the NAF paper's own per-task settings were not retrieved (reference §2.3)."""

    label: ClassVar[str] = "NAF"

    def make_agent(self, obs_dim: int, act_dim: int) -> NAFAgent:
        return NAFAgent(self, obs_dim, act_dim)


class NAFNetwork(nn.Module):
    """Q(s, a) = V(s) - 1/2 (a - mu(s))^T L(s) L(s)^T (a - mu(s)) with separate ReLU MLPs for V, mu and L
    (rllab++'s ``NAFMLPQFunction`` with its default ``action_merge_layer=0``: no shared layers)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden_sizes: tuple[int, ...]) -> None:
        super().__init__()
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self.v_net = mlp((obs_dim, *hidden_sizes, 1))
        self.mu_net = mlp((obs_dim, *hidden_sizes, act_dim), output=nn.Tanh())
        self.l_net = mlp((obs_dim, *hidden_sizes, act_dim * (act_dim + 1) // 2))
        rows, cols = torch.tril_indices(act_dim, act_dim)
        self.register_buffer("rows", rows, persistent=False)
        self.register_buffer("cols", cols, persistent=False)

    def heads(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """V(s) (B, 1), mu(s) (B, d) in [-1, 1], and L(s) (B, d, d) lower-triangular with exp() on the diagonal."""
        entries = self.l_net(obs)
        entries = torch.where(self.rows == self.cols, entries.exp(), entries)
        L = obs.new_zeros(obs.shape[0], self.act_dim, self.act_dim)
        L[:, self.rows, self.cols] = entries
        return self.v_net(obs), self.mu_net(obs), L

    def precision(self, obs: torch.Tensor) -> torch.Tensor:
        """P(s) = L(s) L(s)^T, (B, d, d), positive definite."""
        _, _, L = self.heads(obs)
        return L @ L.transpose(1, 2)

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        """V(s) = max_a Q(s, a), (B, 1)."""
        return self.v_net(obs)

    def mu(self, obs: torch.Tensor) -> torch.Tensor:
        """The greedy action argmax_a Q(s, a), (B, d)."""
        return self.mu_net(obs)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Q(s, a), (B, 1); A = -1/2 |L^T (a - mu)|^2."""
        v, mu, L = self.heads(obs)
        z = (L.transpose(1, 2) @ (action - mu).unsqueeze(-1)).squeeze(-1)
        return v - 0.5 * (z * z).sum(-1, keepdim=True)


class NAFAgent:
    """A NAF network, its Polyak target and one Adam; :meth:`update` is one Q-learning step."""

    def __init__(self, cfg: OffPolicyConfig, obs_dim: int, act_dim: int) -> None:
        self.gamma, self.tau, self.noise_std, self.act_dim = cfg.gamma, cfg.tau, cfg.action_noise_std, act_dim
        self.q = NAFNetwork(obs_dim, act_dim, cfg.hidden_sizes)
        self.q_target = hard_copy(self.q)
        self.opt = adam(self.q.parameters(), cfg.learning_rate)

    @torch.no_grad()
    def greedy(self, obs: np.ndarray) -> np.ndarray:
        return self.q.mu(obs_tensor(obs)[None])[0].numpy()

    def explore(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """clip(mu(s) + N(0, noise_std^2), -1, 1)."""
        action = self.greedy(obs)
        if self.noise_std > 0:
            action = np.clip(action + self.noise_std * rng.standard_normal(self.act_dim), -1.0, 1.0)
        return action

    def update(self, batch: Batch) -> dict[str, float]:
        """Regress Q_w(s, a) on r + gamma (1 - terminated) V_w-(s'), then move the target network."""
        with torch.no_grad():
            target = batch.reward + (1.0 - batch.terminated) * self.gamma * self.q_target.value(
                batch.next_obs
            )
        loss = F.mse_loss(self.q(batch.obs, batch.action), target)
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        polyak_update(self.q.parameters(), self.q_target.parameters(), self.tau)
        return {"critic_loss": loss.item()}


def greedy_action_check(
    net: NAFNetwork, n_states: int, rng: np.random.Generator, grid_points: int = 2001
) -> pd.DataFrame:
    """For random states s ~ N(0, I): the smallest eigenvalue of P(s), the distance between mu(s) and the argmax
    of Q(s, .) over a dense grid of the action box [-1, 1] (1-D actions), and |Q(s, mu(s)) - V(s)|.

    One row per state, computed in float64; an exact identity leaves an argmax error of at most half the grid step
    1 / (grid_points - 1).
    """
    if net.act_dim != 1:
        raise ValueError(
            f"greedy_action_check grids a 1-D action box; this network has act_dim={net.act_dim}"
        )
    net = copy.deepcopy(net).double()  # float64, so that flat Q(s, .) (small P) still has a resolvable argmax
    obs = torch.as_tensor(rng.standard_normal((n_states, net.obs_dim)), dtype=torch.float64)
    grid = torch.linspace(-1.0, 1.0, grid_points, dtype=torch.float64)
    with torch.no_grad():
        v, mu, _ = net.heads(obs)
        q_grid = net(obs.repeat_interleave(grid_points, 0), grid.repeat(n_states)[:, None]).view(
            n_states, grid_points
        )
        eig_min = torch.linalg.eigvalsh(net.precision(obs))[:, 0]
        gap = (net(obs, mu) - v).abs()[:, 0]
    return pd.DataFrame(
        {
            "mu": mu[:, 0].numpy(),
            "grid_argmax": grid[q_grid.argmax(1)].numpy(),
            "min_eig_P": eig_min.numpy(),
            "abs_Q_mu_minus_V": gap.numpy(),
        }
    ).assign(argmax_error=lambda d: (d["grid_argmax"] - d["mu"]).abs())
