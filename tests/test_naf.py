"""NAF (pglab.algos.naf): the quadratic advantage's closed-form maximum, checked by grids, by Newton's method on
autograd derivatives and by eigenvalues; plus the TD target, determinism and validation."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest
import torch

from pglab.algos.common.replay import Batch
from pglab.algos.naf import NAFAgent, NAFConfig, NAFNetwork, greedy_action_check

TINY = dict(
    total_timesteps=400,
    learning_starts=200,
    batch_size=16,
    hidden_sizes=(16, 16),
    eval_every=200,
    eval_episodes=1,
)


def random_network(act_dim: int, seed: int) -> NAFNetwork:
    torch.manual_seed(seed)
    net = NAFNetwork(4, act_dim, (16,)).double()
    with torch.no_grad():  # larger weights than torch's init, so P(s) varies a lot across states
        for p in net.parameters():
            p.mul_(3.0)
    return net


@pytest.mark.parametrize("act_dim", [1, 2, 3])
def test_precision_is_symmetric_positive_definite_and_the_hessian_of_q(act_dim):
    net = random_network(act_dim, act_dim)
    obs = torch.randn(50, 4, dtype=torch.float64)
    P = net.precision(obs)
    torch.testing.assert_close(P, P.transpose(1, 2))
    assert torch.linalg.eigvalsh(P).min() > 0
    # Q is quadratic in a with Hessian -P(s): compare with autograd's Hessian at a random action
    for i in range(5):
        s, a = obs[i : i + 1], torch.randn(1, act_dim, dtype=torch.float64)
        hessian = torch.autograd.functional.hessian(lambda x, s=s: net(s, x[None])[0, 0], a[0])
        torch.testing.assert_close(hessian, -P[i], rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("act_dim", [1, 2])
def test_greedy_action_is_the_grid_argmax(act_dim):
    net = random_network(act_dim, 10 + act_dim)
    obs = torch.randn(10, 4, dtype=torch.float64)
    points = 2001 if act_dim == 1 else 201
    axis = torch.linspace(-1.0, 1.0, points, dtype=torch.float64)
    grid = torch.tensor(list(itertools.product(axis.tolist(), repeat=act_dim)), dtype=torch.float64)
    half_step = 1.0 / (points - 1)
    with torch.no_grad():
        v, mu, _ = net.heads(obs)
        eig = torch.linalg.eigvalsh(net.precision(obs))
        for i in range(len(obs)):
            q = net(obs[i].expand(len(grid), -1), grid)[:, 0]
            best = grid[q.argmax()]
            # if mu is the maximiser, Q(best) >= Q(grid point nearest mu) bounds |best - mu| by the conditioning of P
            bound = half_step * torch.sqrt(act_dim * eig[i, -1] / eig[i, 0])
            assert torch.linalg.vector_norm(best - mu[i]) <= bound + 1e-12
            assert q.max() <= v[i, 0] + 1e-12  # no action beats V(s)
        torch.testing.assert_close(net(obs, mu), v, rtol=0, atol=1e-12)  # Q(s, mu(s)) = V(s)


def test_greedy_action_is_where_newton_converges():
    """Unconstrained maximisation over R^3 from random starts, using only autograd's gradient and Hessian of Q."""
    net = random_network(3, 7)
    obs = torch.randn(10, 4, dtype=torch.float64)
    mu = net.mu(obs).detach()
    for i in range(len(obs)):
        s = obs[i : i + 1]
        a = 3 * torch.randn(3, dtype=torch.float64)
        for _ in range(3):  # Newton is exact in one step for a quadratic; two more steps must not move it
            grad = torch.autograd.functional.jacobian(lambda x, s=s: net(s, x[None])[0, 0], a)
            hess = torch.autograd.functional.hessian(lambda x, s=s: net(s, x[None])[0, 0], a)
            a = a - torch.linalg.solve(hess, grad)
        torch.testing.assert_close(a, mu[i], rtol=1e-9, atol=1e-9)


def test_greedy_action_check_reports_the_identities():
    net = random_network(1, 3).float()  # the check runs in float64 whatever the network's dtype
    table = greedy_action_check(net, 30, np.random.default_rng(0), grid_points=4001)
    assert (table["min_eig_P"] > 0).all()
    assert table["argmax_error"].max() <= 1.0 / 4000 + 1e-6
    assert table["abs_Q_mu_minus_V"].max() < 1e-12
    with pytest.raises(ValueError, match="act_dim=2"):
        greedy_action_check(random_network(2, 0), 3, np.random.default_rng(0))


def test_update_regresses_q_on_the_target_networks_value():
    """One Adam step on (r + gamma (1 - terminated) V_target(s') - Q(s, a))^2, computed here by hand."""
    torch.manual_seed(0)
    cfg = NAFConfig(hidden_sizes=(8,), gamma=0.9, tau=0.5, learning_rate=1e-2)
    agent = NAFAgent(cfg, 3, 1)
    with torch.no_grad():  # make the target network differ from the online one
        for p in agent.q_target.parameters():
            p.add_(0.3)
    gen = torch.Generator().manual_seed(1)
    batch = Batch(
        torch.randn(8, 3, generator=gen),
        torch.rand(8, 1, generator=gen) * 2 - 1,
        torch.randn(8, 1, generator=gen),
        torch.randn(8, 3, generator=gen),
        torch.tensor([[0.0], [1.0]] * 4),
    )
    with torch.no_grad():
        v_next = agent.q_target.v_net(batch.next_obs)
        target = batch.reward + 0.9 * (1 - batch.terminated) * v_next
        expected_loss = ((agent.q(batch.obs, batch.action) - target) ** 2).mean().item()
        online = [p.clone() for p in agent.q.parameters()]
        old_target = [p.clone() for p in agent.q_target.parameters()]
    loss = agent.update(batch)["critic_loss"]
    assert loss == pytest.approx(expected_loss, rel=1e-6)
    for new_t, old_t, p_old, p_new in zip(
        agent.q_target.parameters(), old_target, online, agent.q.parameters(), strict=True
    ):
        assert not torch.equal(p_old, p_new)  # the online network moved
        torch.testing.assert_close(new_t, 0.5 * old_t + 0.5 * p_new)  # Polyak with tau = 0.5


def test_run_is_deterministic():
    cfg = NAFConfig(**TINY)
    first, second = cfg.run(5), cfg.run(5)
    pd.testing.assert_frame_equal(
        first.episodes.drop(columns="wall_s"), second.episodes.drop(columns="wall_s")
    )
    pd.testing.assert_frame_equal(
        first.tables["eval"].drop(columns="wall_s"), second.tables["eval"].drop(columns="wall_s")
    )
    assert list(first.tables["eval"]["env_steps"]) == [0, 200, 400]


def test_config_validation():
    with pytest.raises(ValueError, match=r"NAFConfig.learning_rate must be in \(0.0, inf\), got -1"):
        NAFConfig(learning_rate=-1)
    with pytest.raises(
        ValueError, match="NAFConfig\\.env_id='MountainCar-v0': the action space must be a 1-D Box"
    ):
        NAFConfig(env_id="MountainCar-v0")
