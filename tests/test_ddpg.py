"""DDPG and SVG(0) (pglab.algos.ddpg) against finite differences, closed-form bandit gradients, Gauss-Hermite
quadrature, the likelihood-ratio estimator and Stable-Baselines3's DDPG update."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import torch
from torch import nn

from pglab.algos.common.off_policy import ActionScaler
from pglab.algos.common.replay import Batch, ReplayBuffer
from pglab.algos.ddpg import (
    DDPGAgent,
    DDPGConfig,
    DeterministicActor,
    GaussianActor,
    SVG0Config,
    dpg_objective,
    svg0_objective,
)
from pglab.analysis.continuous_control_003 import cosine_bandit, steps_to_threshold

TINY = dict(
    total_timesteps=400,
    learning_starts=200,
    batch_size=16,
    hidden_sizes=(16, 16),
    eval_every=200,
    eval_episodes=1,
)


def quadratic_critic(obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    """A known smooth critic: Q(s, a) = -|a - 0.5 tanh(s W)|^2 + 0.3 sum(a) + sum(s), with a fixed W."""
    w = torch.linspace(-1.0, 1.0, obs.shape[1] * action.shape[1], dtype=obs.dtype).view(obs.shape[1], -1)
    target = 0.5 * torch.tanh(obs @ w)
    return (-((action - target) ** 2).sum(-1) + 0.3 * action.sum(-1) + obs.sum(-1))[:, None]


def params_of(module: nn.Module) -> list[torch.Tensor]:
    return [p for p in module.parameters()]


def flat_grad(value: torch.Tensor, module: nn.Module, **kwargs) -> torch.Tensor:
    return torch.cat([g.reshape(-1) for g in torch.autograd.grad(value, params_of(module), **kwargs)])


# ---------------------------------------------------------------------------------------------------------
# DPG


def test_dpg_gradient_equals_finite_differences_and_chain_rule():
    torch.manual_seed(0)
    actor = DeterministicActor(3, 2, (5,)).double()
    obs = torch.randn(6, 3, dtype=torch.float64)
    grad = flat_grad(dpg_objective(actor, quadratic_critic, obs), actor)

    # central finite differences of J(theta) = mean_s Q(s, mu_theta(s))
    flat = torch.nn.utils.parameters_to_vector(actor.parameters()).detach()
    fd = torch.zeros_like(flat)
    h = 1e-6
    with torch.no_grad():
        for i in range(len(flat)):
            values = []
            for sign in (1.0, -1.0):
                shifted = flat.clone()
                shifted[i] += sign * h
                torch.nn.utils.vector_to_parameters(shifted, actor.parameters())
                values.append(dpg_objective(actor, quadratic_critic, obs).item())
            fd[i] = (values[0] - values[1]) / (2 * h)
        torch.nn.utils.vector_to_parameters(flat, actor.parameters())
    np.testing.assert_allclose(grad.numpy(), fd.numpy(), rtol=1e-6, atol=1e-8)

    # the DPG formula itself: mean_s J_mu(s)^T grad_a Q(s, a)|a=mu(s), with explicit Jacobians
    expected = torch.zeros_like(flat)
    for s in obs:
        mu = actor(s[None])
        a = mu.detach().requires_grad_(True)
        (dq,) = torch.autograd.grad(quadratic_critic(s[None], a).sum(), a)
        jac = torch.stack(
            [flat_grad(mu[0, j], actor, retain_graph=True) for j in range(2)]
        )  # (act_dim, n_params)
        expected += jac.T @ dq[0] / len(obs)
    np.testing.assert_allclose(grad.numpy(), expected.numpy(), rtol=1e-10, atol=1e-12)


def bandit_gradients(theta: float, sigma: float, k: float, c: float, s: np.ndarray) -> float:
    """d/d theta E_{a ~ N(theta s, sigma^2)}[-(a - k s)^2 + c cos a], averaged over states s (closed form:
    E cos(a) = exp(-sigma^2 / 2) cos(theta s))."""
    return float(np.mean(-2 * (theta - k) * s**2 - c * np.exp(-(sigma**2) / 2) * s * np.sin(theta * s)))


def test_stochastic_policy_gradient_tends_to_dpg():
    """Silver et al. 2014: the stochastic PG of N(mu_theta(s), sigma^2) tends to the DPG as sigma -> 0."""
    theta, k, c = 0.4, 1.3, 2.0
    s = np.array([-1.5, -0.4, 0.3, 0.9, 2.0])
    actor = nn.Linear(1, 1, bias=False).double()
    with torch.no_grad():
        actor.weight.fill_(theta)

    def reward(obs, action):
        return -((action - k * obs) ** 2) + c * torch.cos(action)

    obs = torch.as_tensor(s[:, None])
    dpg = flat_grad(dpg_objective(actor, reward, obs), actor).item()
    assert dpg == pytest.approx(bandit_gradients(theta, 0.0, k, c, s), rel=1e-12)
    sigmas = np.array([1.0, 0.3, 0.1, 0.03, 0.01])
    gaps = np.array([abs(bandit_gradients(theta, sg, k, c, s) - dpg) for sg in sigmas])
    assert np.all(np.diff(gaps) < 0) and gaps[-1] < 1e-4 * abs(dpg)
    # the gap is O(sigma^2): c (1 - exp(-sigma^2/2)) mean(s sin(theta s)) / sigma^2 -> c/2 mean(s sin(theta s))
    np.testing.assert_allclose(
        gaps[1:] / sigmas[1:] ** 2, abs(c / 2 * np.mean(s * np.sin(theta * s))), rtol=0.05
    )

    # the closed form is the likelihood-ratio gradient: a Monte Carlo check at sigma = 0.5
    rng = np.random.default_rng(0)
    sigma, n = 0.5, 400_000
    states = rng.choice(s, n)
    a = theta * states + sigma * rng.standard_normal(n)
    per_sample = (a - theta * states) * states / sigma**2 * (-((a - k * states) ** 2) + c * np.cos(a))
    se = per_sample.std() / math.sqrt(n)
    assert abs(per_sample.mean() - bandit_gradients(theta, sigma, k, c, s)) < 4.5 * se


def test_likelihood_ratio_variance_grows_as_sigma_shrinks():
    """Linear-quadratic bandit: the LR estimate is unbiased for the DPG at every sigma, but its variance ~ 1/sigma^2."""
    theta, k = 0.4, 1.3
    rng = np.random.default_rng(1)
    s = rng.standard_normal(200_000)
    variances = {}
    for sigma in (0.1, 0.01):
        a = theta * s + sigma * rng.standard_normal(len(s))
        per_sample = (a - theta * s) * s / sigma**2 * (-((a - k * s) ** 2))
        exact = -2 * (theta - k) * np.mean(s**2)  # = the DPG for every sigma (the sigma^2 term has no theta)
        assert abs(per_sample.mean() - exact) < 4.5 * per_sample.std() / math.sqrt(len(s))
        variances[sigma] = per_sample.var()
    assert 60 < variances[0.01] / variances[0.1] < 160


def test_cosine_bandit_table_agrees_with_the_closed_form():
    table = cosine_bandit([1.0, 0.1], n_samples=200_000, seed=2)
    s = np.array([-1.5, -0.4, 0.3, 0.9, 2.0])
    for row in table.itertuples():
        assert row.stochastic_pg == pytest.approx(bandit_gradients(0.4, row.sigma, 1.3, 2.0, s), rel=1e-12)
        assert row.dpg == pytest.approx(bandit_gradients(0.4, 0.0, 1.3, 2.0, s), rel=1e-12)
        assert abs(row.lr_mean - row.stochastic_pg) < 4.5 * row.lr_se
        assert abs(row.reparam_mean - row.stochastic_pg) < 4.5 * row.reparam_se


# ---------------------------------------------------------------------------------------------------------
# SVG(0)


def batch_means(gradient_of_batch, n_batches: int) -> tuple[np.ndarray, np.ndarray]:
    grads = np.stack([gradient_of_batch(b).numpy() for b in range(n_batches)])
    return grads.mean(0), grads.std(0, ddof=1) / math.sqrt(n_batches)


def test_svg0_reparameterised_gradient_equals_likelihood_ratio_in_expectation():
    torch.manual_seed(0)
    actor = GaussianActor(2, 1, (4,)).double()
    with torch.no_grad():
        actor.log_std.bias.fill_(-0.7)  # sigma ~ 0.5, so tanh is far from saturation
    obs = torch.randn(5, 2, dtype=torch.float64)

    # exact gradient of E_eps Q(s, tanh(mu + sigma eps)) by 60-point Gauss-Hermite quadrature
    nodes, weights = np.polynomial.hermite.hermgauss(60)
    eps = torch.as_tensor(np.sqrt(2) * nodes).repeat(len(obs))[:, None]
    w = torch.as_tensor(weights / np.sqrt(np.pi)).repeat(len(obs))
    obs_q = obs.repeat_interleave(len(nodes), 0)
    exact_objective = (quadratic_critic(obs_q, actor(obs_q, eps))[:, 0] * w).sum() / len(obs)
    exact = flat_grad(exact_objective, actor).numpy()

    n_batches, per_batch = 40, 2_000
    generator = torch.Generator().manual_seed(1)
    obs_mc = obs.repeat(per_batch, 1)

    def reparameterised(_: int) -> torch.Tensor:
        noise = torch.randn(len(obs_mc), 1, generator=generator, dtype=torch.float64)
        return flat_grad(svg0_objective(actor, quadratic_critic, obs_mc, noise), actor)

    def likelihood_ratio(_: int) -> torch.Tensor:
        dist = actor.distribution(obs_mc)
        noise = torch.randn(len(obs_mc), 1, generator=generator, dtype=torch.float64)
        u = (dist.loc + dist.scale * noise).detach()
        q = quadratic_critic(obs_mc, torch.tanh(u))[:, 0].detach()
        return flat_grad((dist.log_prob(u)[:, 0] * q).mean(), actor)  # tanh's Jacobian term has no theta

    rep_mean, rep_se = batch_means(reparameterised, n_batches)
    lr_mean, lr_se = batch_means(likelihood_ratio, n_batches)
    assert np.all(np.abs(rep_mean - exact) < 4.5 * rep_se + 1e-9)
    assert np.all(np.abs(lr_mean - exact) < 4.5 * lr_se + 1e-9)
    # the value gradient is the low-variance estimator (seed 003 slide 35)
    assert np.median(rep_se / lr_se) < 0.5


# ---------------------------------------------------------------------------------------------------------
# Against Stable-Baselines3


def test_ddpg_update_matches_stable_baselines3():
    from stable_baselines3 import DDPG
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.type_aliases import ReplayBufferSamples

    cfg = DDPGConfig(batch_size=32, hidden_sizes=(32, 32), gamma=0.98, tau=0.05, learning_rate=3e-3)
    model = DDPG(
        "MlpPolicy",
        "Pendulum-v1",
        learning_rate=cfg.learning_rate,
        batch_size=cfg.batch_size,
        tau=cfg.tau,
        gamma=cfg.gamma,
        policy_kwargs={"net_arch": list(cfg.hidden_sizes)},
        seed=0,
        device="cpu",
    )
    model.set_logger(configure(None, []))
    agent = DDPGAgent(cfg, 3, 1)
    agent.actor.mu.load_state_dict(model.actor.mu.state_dict())
    agent.actor_target.mu.load_state_dict(model.actor_target.mu.state_dict())
    agent.critic.q.load_state_dict(model.critic.qf0.state_dict())
    agent.critic_target.q.load_state_dict(model.critic_target.qf0.state_dict())

    gen = torch.Generator().manual_seed(0)
    batches = [
        Batch(
            torch.randn(32, 3, generator=gen),
            torch.rand(32, 1, generator=gen) * 2 - 1,
            -torch.rand(32, 1, generator=gen) * 10,
            torch.randn(32, 3, generator=gen),
            (torch.rand(32, 1, generator=gen) < 0.2).float(),
        )
        for _ in range(4)
    ]
    queue = list(batches)
    model.replay_buffer.sample = lambda batch_size, env=None: ReplayBufferSamples(
        (b := queue.pop(0)).obs, b.action, b.next_obs, b.terminated, b.reward, None
    )
    model.train(gradient_steps=len(batches), batch_size=cfg.batch_size)
    for batch in batches:
        agent.update(batch)
    for mine, theirs in [
        (agent.actor.mu, model.actor.mu),
        (agent.actor_target.mu, model.actor_target.mu),
        (agent.critic.q, model.critic.qf0),
        (agent.critic_target.q, model.critic_target.qf0),
    ]:
        for p, q in zip(mine.parameters(), theirs.parameters(), strict=True):
            torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6)

    # actions in [-1, 1] reach the env as SB3's unscale_action sends them
    scaled = np.array([-1.0, -0.3, 0.0, 0.8, 1.0], dtype=np.float32)[:, None]
    scaler = ActionScaler(model.action_space)
    np.testing.assert_allclose(
        [scaler.to_env(a) for a in scaled], [model.policy.unscale_action(a) for a in scaled], rtol=1e-6
    )


# ---------------------------------------------------------------------------------------------------------
# Replay, thresholds, runs: determinism and the result protocol


def test_replay_buffer_keeps_the_latest_transitions():
    buffer = ReplayBuffer(3, obs_dim=1, act_dim=1)
    for i in range(5):
        buffer.add([i], [i / 10], float(i), [i + 1], terminated=i == 4)
    assert buffer.size == 3
    assert sorted(buffer.obs[:, 0].tolist()) == [2.0, 3.0, 4.0]
    batch = buffer.sample(200, np.random.default_rng(0))
    assert set(batch.obs[:, 0].tolist()) == {2.0, 3.0, 4.0}
    torch.testing.assert_close(batch.next_obs, batch.obs + 1)
    torch.testing.assert_close(batch.reward, batch.obs)
    torch.testing.assert_close(batch.terminated, (batch.obs == 4).float())


def test_steps_to_threshold():
    table = pd.DataFrame(
        {
            "variant": ["a"] * 4 + ["b"] * 3,
            "seed": [0] * 4 + [0] * 3,
            "env_steps": [0, 10, 20, 30, 0, 10, 20],
            "eval_return": [-900, -150, -300, -100, -900, -500, -400],
        }
    )
    reach = steps_to_threshold(table, -200).set_index("variant")
    assert reach.loc["a", "steps"] == 10 and reach.loc["a", "reached"]
    assert math.isnan(reach.loc["b", "steps"]) and not reach.loc["b", "reached"]
    assert reach.loc["b", "steps_or_budget"] == 20


@pytest.mark.parametrize("config_class", [DDPGConfig, SVG0Config])
def test_run_is_deterministic_and_follows_the_protocol(config_class):
    cfg = config_class(**TINY)
    first, second = cfg.run(3), cfg.run(3)
    pd.testing.assert_frame_equal(
        first.episodes.drop(columns="wall_s"), second.episodes.drop(columns="wall_s")
    )
    pd.testing.assert_frame_equal(
        first.tables["eval"].drop(columns="wall_s"), second.tables["eval"].drop(columns="wall_s")
    )
    assert list(first.tables["eval"]["env_steps"]) == [0, 200, 400]
    assert list(first.episodes["length"]) == [200, 200]  # Pendulum-v1 is truncated at 200 steps
    assert first.scalars["final_eval_return"] == first.tables["eval"]["eval_return"].iloc[-1]
    other = cfg.run(4)
    assert not np.allclose(other.episodes["return"], first.episodes["return"])


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"gamma": 1.5}, ValueError, r"DDPGConfig.gamma must be in \[0.0, 1.0\], got 1.5"),
        ({"tau": 0.0}, ValueError, r"DDPGConfig.tau must be in \(0.0, 1.0\], got 0.0"),
        (
            {"hidden_sizes": ()},
            ValueError,
            r"DDPGConfig.hidden_sizes must be a non-empty tuple of ints >= 1, got \(\)",
        ),
        (
            {"hidden_sizes": [64, 64]},
            TypeError,
            r"DDPGConfig.hidden_sizes must be a non-empty tuple of ints >= 1, got \[64, 64\]",
        ),
        ({"batch_size": 0}, ValueError, r"DDPGConfig.batch_size must be an int >= 1, got 0"),
        ({"total_timesteps": 10.0}, TypeError, r"DDPGConfig.total_timesteps must be an int"),
        ({"action_noise_std": -0.1}, ValueError, r"DDPGConfig.action_noise_std"),
        (
            {"env_id": "CartPole-v1"},
            ValueError,
            r"DDPGConfig\.env_id='CartPole-v1': the action space must be a 1-D Box",
        ),
    ],
)
def test_config_validation(kwargs, error, match):
    with pytest.raises(error, match=match):
        DDPGConfig(**kwargs)
