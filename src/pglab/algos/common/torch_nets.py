"""Small torch pieces of the off-policy learners and Q-Prop: MLP, Adam, Polyak averaging, target copies, Q(s, a)."""

from __future__ import annotations

import copy

import numpy as np
import torch
from torch import nn


def mlp(
    sizes: tuple[int, ...], activation: type[nn.Module] = nn.ReLU, output: nn.Module | None = None
) -> nn.Sequential:
    """Linear layers of widths ``sizes`` with ``activation`` between them and an optional output module
    (SB3's ``create_mlp``: torch's default Linear init)."""
    layers: list[nn.Module] = []
    for k, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        if k:
            layers.append(activation())
        layers.append(nn.Linear(n_in, n_out))
    if output is not None:
        layers.append(output)
    return nn.Sequential(*layers)


@torch.no_grad()
def polyak_update(params, target_params, tau: float) -> None:
    """target <- (1 - tau) target + tau source, in place (the arithmetic of SB3's ``polyak_update``)."""
    targets = [p.data for p in target_params]
    torch._foreach_mul_(targets, 1.0 - tau)
    torch._foreach_add_(targets, [p.data for p in params], alpha=tau)


def adam(params, lr: float) -> torch.optim.Adam:
    """torch's Adam with its defaults (as SB3 builds it), using the multi-tensor kernels (fewer ops on CPU)."""
    return torch.optim.Adam(params, lr=lr, foreach=True)


def hard_copy(module: nn.Module) -> nn.Module:
    """A frozen copy of ``module`` to serve as its target network."""
    target = copy.deepcopy(module)
    target.requires_grad_(False)
    return target


def obs_tensor(obs) -> torch.Tensor:
    """An observation (or a batch) as a float32 tensor."""
    return torch.as_tensor(np.asarray(obs, dtype=np.float32))


class QNetwork(nn.Module):
    """Q_w(s, a): a ReLU MLP on the concatenation [s, a] (SB3's ``ContinuousCritic`` with one critic)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden_sizes: tuple[int, ...]) -> None:
        super().__init__()
        self.q = mlp((obs_dim + act_dim, *hidden_sizes, 1))

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.q(torch.cat([obs, action], dim=-1))
