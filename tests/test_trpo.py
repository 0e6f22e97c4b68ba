"""TRPO and Q-Prop (pglab.algos.trpo) against numpy's linear solve, an explicitly built Fisher matrix, closed-form
Gaussian KLs, hand-computed GAE, Monte Carlo expectations under the policy, and each other (eta = 0)."""

from __future__ import annotations

import copy
import math

import numpy as np
import pandas as pd
import pytest
import torch
from torch.func import functional_call
from torch.nn.utils import parameters_to_vector

from pglab.algos.common.gae import compute_gae
from pglab.algos.common.torch_nets import QNetwork
from pglab.algos.trpo import (
    GaussianPolicy,
    QPropConfig,
    QuadraticBandit,
    TRPOConfig,
    bandit_exact_gradient,
    bandit_gradient_samples,
    conjugate_gradient,
    fisher_vector_product,
    mean_kl,
    policy_surrogates,
    qprop_eta,
    taylor_control_variate,
    trust_region_step,
)

TINY = dict(
    total_timesteps=1024, n_steps=256, hidden_sizes=(16,), eval_every=512, eval_episodes=1, n_critic_updates=2
)
QPROP_TINY = dict(critic_hidden_sizes=(16,), critic_learning_starts=256, critic_updates_ratio=0.25)


def small_policy(seed: int = 0, obs_dim: int = 3, act_dim: int = 2) -> GaussianPolicy:
    torch.manual_seed(seed)
    policy = GaussianPolicy(obs_dim, act_dim, (4,), log_std_init=-0.3).double()
    with torch.no_grad():
        policy.mean[-1].weight.mul_(50.0)  # undo the 0.01 output gain, so the mean depends on the state
        policy.log_std.copy_(torch.tensor([-0.3, 0.2][:act_dim], dtype=torch.float64))
    return policy


def closed_form_kl(mu0, std0, mu1, std1) -> torch.Tensor:
    """mean_s sum_i KL(N(mu0, std0^2) || N(mu1, std1^2)), written out."""
    kl = torch.log(std1 / std0) + (std0**2 + (mu0 - mu1) ** 2) / (2 * std1**2) - 0.5
    return kl.sum(-1).mean()


def test_conjugate_gradient_solves_an_spd_system():
    rng = np.random.default_rng(0)
    m = rng.standard_normal((20, 20))
    a = m @ m.T + 0.5 * np.eye(20)
    b = rng.standard_normal(20)
    A, B = torch.as_tensor(a), torch.as_tensor(b)
    x = conjugate_gradient(lambda v: A @ v, B, max_iter=60, residual_tol=1e-20)
    np.testing.assert_allclose(x.numpy(), np.linalg.solve(a, b), rtol=1e-8, atol=1e-10)
    # a few iterations already descend: the residual shrinks monotonically in the A-norm error
    errors = [
        np.linalg.norm(conjugate_gradient(lambda v: A @ v, B, max_iter=k).numpy() - np.linalg.solve(a, b))
        for k in (1, 5, 10)
    ]
    assert errors[0] > errors[1] > errors[2]


def test_fisher_vector_product_equals_explicit_fisher_matrix():
    policy = small_policy()
    obs = torch.randn(7, 3, dtype=torch.float64)
    params = list(policy.parameters())
    names = [n for n, _ in policy.named_parameters()]
    flat = parameters_to_vector(params).detach()
    with torch.no_grad():
        old = policy.distribution(obs)
    fvp = fisher_vector_product(mean_kl(old, policy.distribution(obs)), params, damping=0.1)

    # F = mean_s J(s)^T diag(1/sigma^2, 2) J(s), J = d(mu(s), log sigma) / d theta: the Fisher matrix of a Gaussian
    def outputs(theta: torch.Tensor) -> torch.Tensor:
        pieces, start = {}, 0
        for name, p in zip(names, params, strict=True):
            pieces[name] = theta[start : start + p.numel()].view_as(p)
            start += p.numel()
        mean = functional_call(
            policy.mean, {k[5:]: v for k, v in pieces.items() if k.startswith("mean.")}, (obs,)
        )
        return torch.cat([mean, pieces["log_std"].expand(len(obs), -1)], dim=1)  # (N, 2 act_dim)

    jac = torch.autograd.functional.jacobian(outputs, flat)  # (N, 4, n_params)
    sigma2 = policy.log_std.detach().exp() ** 2
    metric = torch.diag(torch.cat([1.0 / sigma2, torch.full((2,), 2.0, dtype=torch.float64)]))
    fisher = torch.einsum("nip,ij,njq->pq", jac, metric, jac) / len(obs)
    for seed in range(3):
        v = torch.randn(len(flat), dtype=torch.float64, generator=torch.Generator().manual_seed(seed))
        torch.testing.assert_close(fvp(v), fisher @ v + 0.1 * v, rtol=1e-9, atol=1e-11)


def batch_for(policy: GaussianPolicy, n: int = 64, seed: int = 1):
    gen = torch.Generator().manual_seed(seed)
    obs = torch.randn(n, 3, generator=gen, dtype=torch.float64)
    with torch.no_grad():
        dist = policy.distribution(obs)
        actions = dist.loc + dist.scale * torch.randn(n, 2, generator=gen, dtype=torch.float64)
    advantages = torch.randn(n, generator=gen, dtype=torch.float64) + 3 * actions[:, 0]
    return obs, actions, advantages


@pytest.mark.parametrize("target_kl", [1e-2, 1e-6])
def test_line_search_respects_the_kl_limit_and_improves_the_surrogate(target_kl):
    policy = small_policy(1)
    obs, actions, advantages = batch_for(policy)
    with torch.no_grad():
        old = policy.distribution(obs)
        mu0, std0 = old.loc.clone(), old.scale.clone()
    surrogate, kl, _ = policy_surrogates(policy, obs, actions, advantages, normalize=True)
    before = surrogate().item()
    cfg = TRPOConfig(target_kl=target_kl, cg_damping=0.0, cg_max_steps=40)
    info = trust_region_step(policy, surrogate, kl, cfg)
    with torch.no_grad():
        new = policy.distribution(obs)
        measured = closed_form_kl(mu0, std0, new.loc, new.scale).item()
    assert info["accepted"] == 1.0
    assert 0 < measured <= target_kl
    assert info["kl"] == pytest.approx(measured, rel=1e-9)
    assert surrogate().item() > before
    if target_kl == 1e-6:  # small steps: KL ~ 1/2 x^T F x is accurate, so trial c lands at KL = c^2 target_kl
        assert measured == pytest.approx(info["step_fraction"] ** 2 * target_kl, rel=0.03)


def test_line_search_rejects_a_step_that_never_improves():
    policy = small_policy(2)
    obs, actions, advantages = batch_for(policy)
    start = parameters_to_vector(policy.parameters()).detach().clone()
    surrogate, kl, _ = policy_surrogates(policy, obs, actions, advantages, normalize=True)

    def hostile() -> torch.Tensor:  # same gradient at theta_old, but any move of size > 1e-9 loses
        return surrogate() - 1e12 * ((parameters_to_vector(policy.parameters()) - start) ** 2).sum()

    info = trust_region_step(policy, hostile, kl, TRPOConfig(line_search_max_iter=5))
    assert info["accepted"] == 0.0 and info["line_search_trials"] == 5
    assert torch.equal(parameters_to_vector(policy.parameters()).detach(), start)


def test_gae_matches_a_hand_computation():
    gamma, lam = 0.9, 0.8
    r = np.array([1.0, 2.0, 0.5, -1.0, 3.0])
    v = np.array([0.5, 1.0, 1.5, 2.0, 2.5])
    v_next = np.array([1.0, 1.5, 7.0, 2.5, 4.0])  # step 2 is truncated (V of its real final state is 7.0)
    terminated = np.array([0.0, 0.0, 0.0, 1.0, 0.0])  # step 3 ends its episode by termination
    end = np.array([0.0, 0.0, 1.0, 1.0, 0.0])  # the rollout stops after step 4 mid-episode
    adv, ret = compute_gae(r, v, v_next, terminated, end, gamma, lam)
    d = [
        1.0 + 0.9 * 1.0 - 0.5,
        2.0 + 0.9 * 1.5 - 1.0,
        0.5 + 0.9 * 7.0 - 1.5,
        -1.0 - 2.0,
        3.0 + 0.9 * 4.0 - 2.5,
    ]
    a4 = d[4]
    a3 = d[3]
    a2 = d[2]
    a1 = d[1] + 0.72 * a2
    a0 = d[0] + 0.72 * a1
    np.testing.assert_allclose(adv, [a0, a1, a2, a3, a4], rtol=1e-12)
    np.testing.assert_allclose(ret, np.array([a0, a1, a2, a3, a4]) + v, rtol=1e-12)
    # lambda = 1, no bootstrapping inside an episode: advantages are discounted returns-to-go minus V
    adv1, _ = compute_gae(
        r[:4], v[:4], np.append(v[1:4], 0.0), np.array([0, 0, 0, 1.0]), np.array([0, 0, 0, 1.0]), gamma, 1.0
    )
    returns_to_go = [sum(gamma**k * r[t + k] for k in range(4 - t)) for t in range(4)]
    np.testing.assert_allclose(adv1, np.array(returns_to_go) - v[:4], rtol=1e-12)


# ---------------------------------------------------------------------------------------------------------
# Q-Prop


def random_critic(seed: int = 0) -> QNetwork:
    torch.manual_seed(seed)
    return QNetwork(3, 2, (16,)).double()


def test_qprop_with_eta_zero_is_exactly_the_trpo_step():
    policy = small_policy(3)
    twin = copy.deepcopy(policy)
    obs, actions, advantages = batch_for(policy)
    cfg = TRPOConfig()
    trpo = trust_region_step(policy, *policy_surrogates(policy, obs, actions, advantages, True)[:2], cfg)
    qprop = trust_region_step(
        twin, *policy_surrogates(twin, obs, actions, advantages, True, random_critic(), "zero")[:2], cfg
    )
    assert trpo == qprop
    for p, q in zip(policy.parameters(), twin.parameters(), strict=True):
        assert torch.equal(p, q)
    # ... while a non-zero eta changes the step
    third = copy.deepcopy(twin)
    trust_region_step(
        third, *policy_surrogates(third, obs, actions, advantages, True, random_critic(), "one")[:2], cfg
    )
    assert not torch.equal(parameters_to_vector(third.parameters()), parameters_to_vector(twin.parameters()))


def test_qprop_run_with_eta_zero_equals_trpo_run():
    trpo = TRPOConfig(**TINY).run(2)
    qprop = QPropConfig(**TINY, **QPROP_TINY, eta="zero").run(2)
    pd.testing.assert_frame_equal(trpo.episodes.drop(columns="wall_s"), qprop.episodes.drop(columns="wall_s"))
    pd.testing.assert_frame_equal(
        trpo.tables["eval"].drop(columns="wall_s"), qprop.tables["eval"].drop(columns="wall_s")
    )
    assert qprop.tables["updates"]["critic_loss"].notna().all()  # the critic trained from the first batch on
    conservative = QPropConfig(**TINY, **QPROP_TINY).run(2)
    assert not np.allclose(conservative.tables["eval"]["eval_return"], trpo.tables["eval"]["eval_return"])


def test_control_variate_has_zero_mean_under_the_policy():
    """E_pi[grad log pi(a|s) A-bar(s, a)] = E_s[grad_a Q(s, mu) grad_theta mu(s)] and E_pi[A-bar] = 0 (Monte Carlo)."""
    policy, critic = small_policy(4), random_critic(4)
    gen = torch.Generator().manual_seed(0)
    obs = torch.randn(6, 3, generator=gen, dtype=torch.float64).repeat(2_000, 1)
    params = list(policy.parameters())
    with torch.no_grad():
        dist = policy.distribution(obs)
    analytic_objective = (
        (taylor_control_variate(critic, obs, dist.loc, dist.loc)[1] * policy.mean(obs)).sum(-1).mean()
    )
    analytic = torch.cat(
        [
            torch.zeros_like(p).reshape(-1) if g is None else g.reshape(-1)  # log_std does not enter mu(s)
            for p, g in zip(
                params, torch.autograd.grad(analytic_objective, params, allow_unused=True), strict=True
            )
        ]
    )
    estimates, a_bar_means = [], []
    for _ in range(40):
        actions = dist.loc + dist.scale * torch.randn(obs.shape[0], 2, generator=gen, dtype=torch.float64)
        a_bar, _ = taylor_control_variate(critic, obs, actions, dist.loc)
        objective = (policy.log_prob(obs, actions) * a_bar.detach()).mean()
        estimates.append(torch.cat([g.reshape(-1) for g in torch.autograd.grad(objective, params)]).numpy())
        a_bar_means.append(a_bar.mean().item())
    estimates = np.stack(estimates)
    se = estimates.std(0, ddof=1) / math.sqrt(len(estimates))
    assert np.all(np.abs(estimates.mean(0) - analytic.numpy()) < 4.5 * se + 1e-9)
    assert abs(np.mean(a_bar_means)) < 4.5 * np.std(a_bar_means, ddof=1) / math.sqrt(len(a_bar_means))


def test_qprop_gradient_is_unbiased_and_has_lower_variance_on_a_quadratic_bandit():
    """One-step bandit r(s, a) = -|a - 2 - tanh(s_12)|^2 with the true Q as critic: E[g_QProp] = E[g_TRPO] = the
    closed-form gradient, and Q-Prop's variance is much smaller (Q is nearly linear where the policy samples)."""
    policy = small_policy(5)
    bandit = QuadraticBandit(act_dim=2, offset=2.0)
    obs = torch.randn(32, 3, generator=torch.Generator().manual_seed(2), dtype=torch.float64)
    samples = bandit_gradient_samples(
        policy, bandit, obs, 300, ("zero", "one"), torch.Generator().manual_seed(3)
    )

    # E_a[r] = -|mu - m|^2 - sum sigma^2 for a Gaussian policy: its gradient, written out here
    mean = policy.mean(obs)
    expected_reward = (
        (-((mean - 2.0 - torch.tanh(obs[:, :2])) ** 2) - torch.exp(2 * policy.log_std)).sum(-1).mean()
    )
    exact = torch.cat(
        [g.reshape(-1) for g in torch.autograd.grad(expected_reward, list(policy.parameters()))]
    ).numpy()
    np.testing.assert_allclose(bandit_exact_gradient(policy, bandit, obs), exact, rtol=1e-12, atol=1e-14)
    for eta, grads in samples.items():
        se = grads.std(0, ddof=1) / math.sqrt(len(grads))
        assert np.all(np.abs(grads.mean(0) - exact) < 4.5 * se + 1e-12), eta
    assert samples["one"].var(0).sum() < 0.5 * samples["zero"].var(0).sum()


def test_eta_options():
    adv = torch.tensor([1.0, -2.0, 3.0, -0.5])
    a_bar = torch.tensor([0.5, 1.0, -1.0, -2.0])
    assert qprop_eta(adv, a_bar, "zero").tolist() == [0, 0, 0, 0]
    assert qprop_eta(adv, a_bar, "one").tolist() == [1, 1, 1, 1]
    assert qprop_eta(adv, a_bar, "conservative").tolist() == [1, 0, 0, 1]
    assert qprop_eta(adv, a_bar, "aggressive").tolist() == [1, -1, -1, 1]
    with pytest.raises(ValueError, match="eta must be one of"):
        qprop_eta(adv, a_bar, "two")


def test_run_is_deterministic():
    cfg = QPropConfig(**TINY, **QPROP_TINY)
    first, second = cfg.run(1), cfg.run(1)
    pd.testing.assert_frame_equal(
        first.episodes.drop(columns="wall_s"), second.episodes.drop(columns="wall_s")
    )
    pd.testing.assert_frame_equal(
        first.tables["eval"].drop(columns="wall_s"), second.tables["eval"].drop(columns="wall_s")
    )
    assert list(first.tables["eval"]["env_steps"]) == [0, 512, 1024]


@pytest.mark.parametrize(
    ("cls", "kwargs", "error", "match"),
    [
        (
            TRPOConfig,
            {"target_kl": 0.0},
            ValueError,
            r"TRPOConfig.target_kl must be in \(0.0, inf\), got 0.0",
        ),
        (
            TRPOConfig,
            {"line_search_shrinking_factor": 1.0},
            ValueError,
            r"TRPOConfig.line_search_shrinking_factor must be in \(0.0, 1.0\), got 1.0",
        ),
        (TRPOConfig, {"n_steps": 1}, ValueError, r"TRPOConfig.n_steps must be an int >= 2, got 1"),
        (TRPOConfig, {"normalize_advantage": 1}, TypeError, r"TRPOConfig.normalize_advantage must be a bool"),
        (
            TRPOConfig,
            {"env_id": "CartPole-v1"},
            ValueError,
            r"TRPOConfig\.env_id='CartPole-v1': the action space must be a 1-D Box",
        ),
        (
            QPropConfig,
            {"eta": "half"},
            ValueError,
            r"QPropConfig.eta must be one of \('zero', 'one', 'conservative', 'aggressive'\), got 'half'",
        ),
        (
            QPropConfig,
            {"critic_tau": 2.0},
            ValueError,
            r"QPropConfig.critic_tau must be in \(0.0, 1.0\], got 2.0",
        ),
    ],
)
def test_config_validation(cls, kwargs, error, match):
    with pytest.raises(error, match=match):
        cls(**kwargs)
