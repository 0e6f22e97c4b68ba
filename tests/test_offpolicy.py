"""Off-PAC, GAC(lambda) and Q-learning against hand-written references, the exact harness and closed forms."""

from __future__ import annotations

import dataclasses
import json
import math
import warnings

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch

from pglab import mdp as M
from pglab.algos.offpolicy import (
    GACConfig,
    LinearOffPolicyActorCritic,
    OffPACConfig,
    QLearningConfig,
    make_tabular_env,
)
from pglab.algos.offpolicy.tabular import _Log
from pglab.envs.corridor import corridor_fixed_points, corridor_policy, short_corridor_mdp
from pglab.policies import LinearGaussianPolicy, LinearSoftmaxPolicy

# ---------------------------------------------------------------- policies


def test_softmax_score_matches_finite_differences_of_log_prob():
    rng = np.random.default_rng(0)
    policy = LinearSoftmaxPolicy(n_actions=3, n_features=4)
    theta, phi = rng.normal(size=(3, 4)), rng.normal(size=4)
    for action in range(3):
        prob, score = policy.prob_and_score(theta[None], phi[None], np.array([action]))
        assert prob[0] == pytest.approx(np.exp(theta @ phi)[action] / np.exp(theta @ phi).sum(), rel=1e-12)
        fd = np.zeros_like(theta)
        for idx in np.ndindex(theta.shape):
            step = np.zeros_like(theta)
            step[idx] = 1e-6
            up = np.log(policy.probs((theta + step)[None], phi[None])[0, action])
            down = np.log(policy.probs((theta - step)[None], phi[None])[0, action])
            fd[idx] = (up - down) / 2e-6
        np.testing.assert_allclose(score[0], fd, atol=1e-8)


def test_gaussian_density_and_score_match_torch():
    rng = np.random.default_rng(1)
    policy = LinearGaussianPolicy(n_features=3)
    theta, phi, actions = rng.normal(size=(5, 2, 3)) * 0.5, rng.normal(size=(5, 3)), rng.normal(size=5)
    density, score = policy.prob_and_score(theta, phi, actions)
    theta_t = torch.tensor(theta, requires_grad=True)
    phi_t = torch.tensor(phi)
    mu, log_sigma = (theta_t * phi_t[:, None, :]).sum(-1).unbind(-1)
    log_prob = torch.distributions.Normal(mu, log_sigma.exp()).log_prob(torch.tensor(actions))
    log_prob.sum().backward()
    np.testing.assert_allclose(np.log(density), log_prob.detach().numpy(), atol=1e-12)
    np.testing.assert_allclose(policy.log_density(theta, phi, actions), log_prob.detach().numpy(), atol=1e-12)
    np.testing.assert_allclose(score, theta_t.grad.numpy(), atol=1e-12)


# ---------------------------------------------------------------- behaviour data


def test_collected_behaviour_data_matches_the_model():
    mdp = short_corridor_mdp()
    env = make_tabular_env("pglab/ShortCorridor-v0", 1.0, n_runs=20)
    rngs = [np.random.default_rng(s) for s in range(20)]
    env.reset(np.array([rng.random() for rng in rngs]))
    block = env.collect(20_000, rngs)
    # every transition is one the model allows, rewards are R[s, a], b_prob = 1/2
    allowed = np.concatenate([mdp.P, mdp.termination.T[:, :, None]], axis=2)[
        block.action, block.obs, block.next_obs
    ]
    assert np.all(allowed > 0)
    np.testing.assert_array_equal(block.reward, -1.0)
    np.testing.assert_array_equal(block.b_prob, 0.5)
    # episodes restart in S0, and each step after a termination is a first step
    np.testing.assert_array_equal(block.first[1:], block.terminated[:-1])
    assert np.all(block.obs[block.first] == 0)
    # state frequencies against d_b = (1/2, 1/3, 1/6): per-run frequencies as independent samples
    freqs = np.stack([(block.obs == s).mean(axis=0) for s in range(3)], axis=1)
    se = freqs.std(axis=0, ddof=1) / np.sqrt(len(rngs))
    assert np.all(np.abs(freqs.mean(axis=0) - M.behaviour_distribution(mdp, M.uniform_policy(mdp))) < 5 * se)


def test_collected_data_truncates_theta_two_theta_at_twenty_steps():
    env = make_tabular_env("pglab/ThetaTwoTheta-v0", 0.9, n_runs=3)
    rngs = [np.random.default_rng(s) for s in range(3)]
    env.reset(np.array([rng.random() for rng in rngs]))
    block = env.collect(95, rngs)
    assert not block.terminated.any()
    expected = np.zeros(95, dtype=bool)
    expected[19::20] = True
    np.testing.assert_array_equal(block.truncated, np.repeat(expected[:, None], 3, axis=1))
    assert np.all(block.obs[block.first] == 0) and block.first[::20].all()
    np.testing.assert_array_equal(block.next_obs, block.action == 0)  # a1 -> s2 (1), a2 -> s1 (0)


# ---------------------------------------------------------------- learner vs a literal reference implementation


def gym_trajectory(env_id: str, gamma: float, behaviour: np.ndarray, n_steps: int, seed: int):
    """Behaviour transitions sampled with the gymnasium env itself: (s, a, r, s2, terminated, first)."""
    env = gym.make(env_id, gamma=gamma)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    first, out = True, []
    for _ in range(n_steps):
        action = int(rng.choice(behaviour.shape[1], p=behaviour[obs]))
        next_obs, reward, terminated, truncated, _ = env.step(action)
        out.append((obs, action, reward, next_obs, terminated, first))
        first = terminated or truncated
        obs = env.reset()[0] if first else next_obs
    return env.unwrapped.model, out


def reference_learner(
    model, features, behaviour, trajectory, *, gamma, lam, alpha, alpha_h, beta, algo, critic
):
    """Plain per-step loop of one run, written from the papers' equations.

    GAC: reference §3.3 with rho outside the traces. Off-PAC: Degris et al. (2012) Algorithm 1 with rho inside
    (z = rho (phi + gamma lambda z), z_u = rho (g + gamma lambda z_u)), v / h / u names as in the paper.
    """
    n_actions, k = model.n_actions, features.shape[1]
    w, h, theta = np.zeros(k), np.zeros(k), np.zeros((n_actions, k))
    e, F, psi, rho_prev = np.zeros(k), 0.0, np.zeros((n_actions, k)), 0.0
    z, z_u = np.zeros(k), np.zeros((n_actions, k))
    for s, a, r, s2, terminated, first in trajectory:
        phi = features[s]
        phi2 = np.zeros(k) if terminated else features[s2]
        logits = theta @ phi
        pi = np.exp(logits - logits.max()) / np.exp(logits - logits.max()).sum()
        g = (np.eye(n_actions)[a] - pi)[:, None] * phi[None, :]
        rho = pi[a] / behaviour[s, a]
        delta = r + gamma * w @ phi2 - w @ phi
        if first:
            e, F, psi, rho_prev, z, z_u = (
                np.zeros(k),
                0.0,
                np.zeros_like(psi),
                0.0,
                np.zeros(k),
                np.zeros_like(z_u),
            )
        if algo == "gac":
            c = gamma * lam * rho_prev
            e = phi + c * e
            F = 1.0 + c * F
            psi = F * g + c * psi
            if critic == "td":
                w_new = w + alpha * rho * delta * e
            else:
                w_new = w + alpha * (rho * delta * e - gamma * (1 - lam) * rho * (e @ h) * phi2)
                h = h + alpha_h * (rho * delta * e - (h @ phi) * phi)
            theta = theta + beta * rho * delta * psi
        else:
            z = rho * (phi + gamma * lam * z)
            if critic == "td":
                w_new = w + alpha * delta * z
            else:
                w_new = w + alpha * (delta * z - gamma * (1 - lam) * (h @ z) * phi2)
                h = h + alpha_h * (delta * z - (h @ phi) * phi)
            z_u = rho * (g + gamma * lam * z_u)
            theta = theta + beta * delta * z_u
        w, rho_prev = w_new, rho
    return w, h, theta


@pytest.mark.parametrize(
    ("env_id", "gamma"),
    [("pglab/ShortCorridor-v0", 1.0), ("pglab/ThetaTwoTheta-v0", 0.9), ("pglab/ImaniCounterexample-v0", 1.0)],
)
@pytest.mark.parametrize(
    ("algo", "critic"), [("gac", "td"), ("gac", "gtd"), ("offpac", "td"), ("offpac", "gtd")]
)
def test_vectorised_learner_equals_the_reference_equations(env_id, gamma, algo, critic):
    behaviour = gym.make(env_id).unwrapped.behaviour
    model, trajectory = gym_trajectory(env_id, gamma, behaviour, 1500, seed=4)
    settings = dict(gamma=gamma, lam=0.7, alpha=0.02, alpha_h=0.05, beta=0.05, algo=algo, critic=critic)
    w_ref, h_ref, theta_ref = reference_learner(model, model.features, behaviour, trajectory, **settings)

    policy = LinearSoftmaxPolicy(model.n_actions, model.n_features)
    learner = LinearOffPolicyActorCritic(
        policy,
        1,
        model.n_features,
        gamma=gamma,
        lam_critic=0.7,
        lam_actor=0.7,
        alpha=0.02,
        alpha_h=0.05,
        beta=0.05,
        critic=critic,
        emphatic=algo == "gac",
    )
    for s, a, r, s2, terminated, first in trajectory:
        phi2 = np.zeros(model.n_features) if terminated else model.features[s2]
        learner.step(
            model.features[[s]],
            np.array([a]),
            np.array([r]),
            phi2[None],
            np.array([first]),
            behaviour[[s], [a]],
        )
    np.testing.assert_allclose(learner.w[0], w_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(learner.theta[0], theta_ref, rtol=1e-9, atol=1e-12)
    if critic == "gtd":
        np.testing.assert_allclose(learner.h[0], h_ref, rtol=1e-9, atol=1e-12)
    assert np.abs(theta_ref).max() > 1e-2  # the policy moved, so the comparison is not between zeros


@pytest.mark.parametrize("critic", ["td", "gtd"])
def test_gac_lambda_zero_equals_offpac_lambda_zero_update_for_update(critic):
    common = dict(critic=critic, alpha=0.01, beta=0.01, total_timesteps=2000, trace_every=50)
    gac = GACConfig(lam=0.0, **common).run(3)
    offpac = OffPACConfig(lam=0.0, **common).run(3)
    pd.testing.assert_frame_equal(gac.tables["trace"], offpac.tables["trace"], check_exact=True)
    assert gac.tables["trace"]["pi_right"].std() > 1e-3  # the policy moved
    # with lambda > 0 the emphasis makes them different algorithms
    gac_half = GACConfig(lam=0.5, **common).run(3).tables["trace"]
    offpac_half = OffPACConfig(lam=0.5, **common).run(3).tables["trace"]
    assert not np.allclose(gac_half["pi_right"], offpac_half["pi_right"])


# ---------------------------------------------------------------- online sample mean vs exact expected update


def sample_mean_directions(
    env_id, gamma, theta, w, lam, emphatic, interest, n_runs=100, n_steps=8_000, seed=0
):
    """Per-run time averages of the online (critic, actor) directions with frozen parameters."""
    env = make_tabular_env(env_id, gamma, n_runs)
    policy = LinearSoftmaxPolicy(env.action_space.n, env.n_features)
    learner = LinearOffPolicyActorCritic(
        policy, n_runs, env.n_features, gamma=gamma, lam_critic=lam, lam_actor=lam, alpha=0.0, beta=0.0,
        emphatic=emphatic, interest=interest,
    )  # fmt: skip
    learner.theta[:] = theta
    learner.w[:] = w
    rngs = [np.random.default_rng(seed + r) for r in range(n_runs)]
    env.reset(np.array([rng.random() for rng in rngs]))
    block = env.collect(n_steps, rngs)
    critic_sum, actor_sum = 0.0, 0.0
    for t in range(n_steps):
        critic, actor = learner.step(
            env.features(block.obs[t]), block.action[t], block.reward[t], env.features(block.next_obs[t]),
            block.first[t], block.b_prob[t],
        )  # fmt: skip
        critic_sum, actor_sum = critic_sum + critic, actor_sum + actor.reshape(n_runs, -1)
    return critic_sum / n_steps, actor_sum / n_steps


@pytest.mark.parametrize(
    ("env_id", "lam", "emphatic", "interest"),
    [
        ("pglab/ShortCorridor-v0", 0.8, True, "excursion"),
        ("pglab/ShortCorridor-v0", 0.8, False, "excursion"),
        ("pglab/ShortCorridor-v0", 0.6, True, "start"),
        ("pglab/ImaniCounterexample-v0", 1.0, True, "excursion"),
    ],
)
def test_online_sample_mean_update_matches_exact_expected_update(env_id, lam, emphatic, interest):
    env = gym.make(env_id)
    mdp, b = env.unwrapped.model, env.unwrapped.behaviour
    policy = LinearSoftmaxPolicy(mdp.n_actions, mdp.n_features)
    theta = np.array([[0.0], [-0.4]]) if mdp.n_features == 1 else np.array([[0.3, -0.2], [-0.1, 0.4]])
    w = np.full(mdp.n_features, -8.0) if mdp.n_features == 1 else np.array([0.7, 1.1])
    critic_runs, actor_runs = sample_mean_directions(env_id, mdp.gamma, theta, w, lam, emphatic, interest)

    pi, score = policy.table(theta, mdp.features), policy.score_table(theta, mdp.features)
    d = M.behaviour_distribution(mdp, b)
    mass = M.start_interest_mass(mdp, b) if interest == "start" else d
    exact_actor = M.expected_actor_update(
        mdp, pi, score, d, lam, mdp.features @ w, mass, "gac" if emphatic else "offpac"
    )
    A, c = M.td_system(mdp, pi, d, lam)
    exact_critic = c - A @ w
    for runs, exact in [(actor_runs, exact_actor), (critic_runs, exact_critic)]:
        se = runs.std(axis=0, ddof=1) / np.sqrt(len(runs))
        assert np.all(np.abs(runs.mean(axis=0) - exact) < 4.5 * se + 1e-12), (runs.mean(axis=0), exact, se)
        assert np.abs(exact).max() > 10 * se.max()  # the check has power: the update is far from zero


def test_gaussian_learner_sample_mean_update_on_a_bandit():
    """One-step episodes, behaviour U[-2, 2], reward -(a - 1)^2: E_b[rho delta g] = int_{-2}^{2} pi(a) (r - V) g da."""
    n_runs, n_steps = 50, 4000
    policy = LinearGaussianPolicy(n_features=1)
    learner = LinearOffPolicyActorCritic(
        policy, n_runs, 1, gamma=0.9, lam_critic=0.9, lam_actor=0.9, alpha=0.0, beta=0.0
    )
    learner.theta[:] = [[0.3], [np.log(0.5)]]
    learner.w[:] = -0.4
    rng = np.random.default_rng(0)
    actions = rng.uniform(-2, 2, size=(n_steps, n_runs))
    total = 0.0
    for a in actions:
        _, actor = learner.step(
            np.ones((n_runs, 1)),
            a,
            -((a - 1) ** 2),
            np.zeros((n_runs, 1)),
            np.ones(n_runs, bool),
            np.full(n_runs, 0.25),
        )
        total = total + actor[:, :, 0]
    runs = total / n_steps
    grid = np.linspace(-2, 2, 400_001)
    density = np.exp(-0.5 * ((grid - 0.3) / 0.5) ** 2) / (0.5 * np.sqrt(2 * np.pi))
    advantage = -((grid - 1) ** 2) + 0.4
    scores = np.stack([(grid - 0.3) / 0.25, ((grid - 0.3) / 0.5) ** 2 - 1])
    exact = np.trapezoid(density * advantage * scores, grid, axis=1)
    assert exact == pytest.approx([1.4, -0.5], abs=1e-2)  # nearly the untruncated gradient of E_pi[r]
    se = runs.std(axis=0, ddof=1) / np.sqrt(n_runs)
    assert np.all(np.abs(runs.mean(axis=0) - exact) < 4.5 * se)


# ---------------------------------------------------------------- configs, determinism, results


@pytest.mark.parametrize(
    "config",
    [
        GACConfig(lam=0.9, alpha=0.01, beta=0.003, total_timesteps=3000, trace_every=500),
        OffPACConfig(
            env_id="pglab/ThetaTwoTheta-v0",
            gamma=0.9,
            alpha=0.01,
            beta=0.01,
            total_timesteps=2000,
            trace_every=500,
        ),
        QLearningConfig(alpha=0.1, total_timesteps=2000, trace_every=500),
    ],
    ids=["gac", "offpac-gtd", "qlearning"],
)
def test_run_many_equals_separate_runs_and_is_deterministic(config):
    together = config.run_many([5, 6, 7])
    for seed, result in zip([5, 6, 7], together, strict=True):
        alone = config.run(seed)
        pd.testing.assert_frame_equal(alone.tables["trace"], result.tables["trace"])
        pd.testing.assert_frame_equal(
            alone.tables["behaviour"].drop(columns="wall_s"),
            result.tables["behaviour"].drop(columns="wall_s"),
        )
        same = {k: v for k, v in alone.scalars.items() if k != "train_wall_s"}
        assert same == pytest.approx(
            {k: v for k, v in result.scalars.items() if k != "train_wall_s"}, nan_ok=True
        )
    assert not together[0].tables["trace"].equals(together[1].tables["trace"])


def test_run_result_tables_and_behaviour_summary():
    result = OffPACConfig(critic="td", total_timesteps=1000, trace_every=250, alpha=0.01, beta=0.01).run(0)
    trace = result.tables["trace"]
    assert list(trace.columns) == ["env_steps", "state", "pi_left", "pi_right", "v_hat"]
    assert trace["env_steps"].unique().tolist() == [0, 250, 500, 750, 1000]
    np.testing.assert_allclose(trace["pi_left"] + trace["pi_right"], 1.0)
    assert result.episodes.empty  # behaviour episodes are summarised per block, not logged one by one
    behaviour = result.tables["behaviour"]
    assert behaviour["env_steps"].tolist() == [250, 500, 750, 1000]
    np.testing.assert_array_equal(behaviour["return_mean"], -behaviour["length_mean"])  # -1 a step
    assert (behaviour["episodes"] * behaviour["length_mean"]).sum() <= 1000
    assert result.scalars["final_pi_right_S0"] == trace["pi_right"].iloc[-1]
    tail = trace[(trace["state"] == "S0") & (trace["env_steps"] >= 800)]["pi_right"].mean()
    assert result.scalars["tail_pi_right_S0"] == pytest.approx(tail)
    assert result.scalars["diverged"] == 0.0


def test_diverging_run_is_flagged_and_keeps_its_log():
    config = GACConfig(lam=0.9, alpha=50.0, beta=50.0, total_timesteps=2000, trace_every=100)
    with pytest.warns(UserWarning, match="diverged"):
        result = config.run(0)
    assert result.scalars["diverged"] == 1.0 and result.scalars["diverged_at_step"] <= 2000
    assert result.tables["trace"]["env_steps"].iloc[-1] == 2000 and len(result.tables["behaviour"]) == 20


def test_configs_are_json_serialisable_experiments():
    for config in (GACConfig(), OffPACConfig(), QLearningConfig(), GACConfig(behaviour=((0.5, 0.5),) * 3)):
        json.dumps(dataclasses.asdict(config))
        assert callable(config.run) and callable(config.run_many)
    with pytest.raises(dataclasses.FrozenInstanceError):
        GACConfig().lam = 0.5


@pytest.mark.parametrize(
    ("cls", "kwargs", "error", "match"),
    [
        (GACConfig, {"gamma": 1.5}, ValueError, r"GACConfig.gamma must be in \[0.0, 1.0\], got 1.5"),
        (GACConfig, {"lam": -0.1}, ValueError, r"GACConfig.lam must be in \[0.0, 1.0\], got -0.1"),
        (GACConfig, {"lam_actor": 2}, ValueError, r"GACConfig.lam_actor must be in"),
        (
            GACConfig,
            {"critic": "lstd"},
            ValueError,
            r"GACConfig.critic must be one of \('td', 'gtd'\), got 'lstd'",
        ),
        (GACConfig, {"interest": "all"}, ValueError, r"GACConfig.interest must be one of"),
        (GACConfig, {"alpha": -1e-3}, ValueError, r"GACConfig.alpha must be in \[0.0, inf\), got -0.001"),
        (
            OffPACConfig,
            {"beta": float("nan")},
            ValueError,
            r"OffPACConfig.beta must be a finite number in \[0.0, inf\), got nan",
        ),
        (OffPACConfig, {"alpha": "0.1"}, TypeError, r"OffPACConfig.alpha must be a real number"),
        (
            OffPACConfig,
            {"total_timesteps": 0},
            ValueError,
            r"OffPACConfig.total_timesteps must be an int >= 1, got 0",
        ),
        (OffPACConfig, {"total_timesteps": 1e6}, TypeError, r"OffPACConfig.total_timesteps must be an int"),
        (OffPACConfig, {"env_id": "pglab/Nope-v0"}, ValueError, r"OffPACConfig.env_id must be a registered"),
        (OffPACConfig, {"env_id": "CartPole-v1"}, ValueError, r"must name a tabular pglab env"),
        (OffPACConfig, {"behaviour": ((0.5, 0.5),)}, ValueError, r"OffPACConfig.behaviour must have shape"),
        (OffPACConfig, {"behaviour": ((1.0, 0.0),) * 3}, ValueError, r"every action positive probability"),
        (OffPACConfig, {"behaviour": [[0.5, 0.5]] * 3}, TypeError, r"OffPACConfig.behaviour must be a tuple"),
        (OffPACConfig, {"features": "tiles"}, ValueError, r"OffPACConfig.features must be one of"),
        (QLearningConfig, {"epsilon": 1.5}, ValueError, r"QLearningConfig.epsilon must be in \[0.0, 1.0\]"),
    ],
)
def test_config_validation(cls, kwargs, error, match):
    with pytest.raises(error, match=match):
        cls(**kwargs)


def test_bad_seeds():
    config = GACConfig(total_timesteps=10, trace_every=5)
    with pytest.raises(ValueError, match="non-empty"):
        config.run_many([])
    with pytest.raises(ValueError, match="non-negative ints, got -1"):
        config.run(-1)


# ---------------------------------------------------------------- Q-learning


def test_q_learning_with_the_shared_feature_ends_deterministic():
    """Seed 000: Q-learning cannot learn the stochastic optimum; it can only express Pr(right) in {eps/2, 1-eps/2}."""
    results = QLearningConfig(total_timesteps=10_000, trace_every=1000).run_many([0, 1, 2, 3])
    mdp = short_corridor_mdp()
    v_star = M.start_value(mdp, corridor_policy(2 - math.sqrt(2)))
    for result in results:
        p = result.scalars["final_pi_right_S0"]
        assert p in (pytest.approx(0.95), pytest.approx(0.05))
        assert M.start_value(mdp, corridor_policy(p)) < v_star - 30  # -44.2 or -82.1 vs -11.66


def test_q_learning_with_one_hot_features_finds_q_star():
    mdp = short_corridor_mdp()
    Q = np.zeros((3, 2))
    for _ in range(200):  # value iteration (independent of the learner)
        Q = mdp.R + np.einsum("ast,t->sa", mdp.P, Q.max(axis=1))
    result = QLearningConfig(features="one_hot", alpha=0.1, total_timesteps=15_000, trace_every=15_000).run(0)
    final = result.tables["trace"].query("env_steps == 15000").set_index("state").loc[["S0", "S1", "S2"]]
    np.testing.assert_allclose(final[["q_left", "q_right"]].to_numpy(), Q, atol=0.05)
    np.testing.assert_allclose(Q, [[-4, -3], [-2, -4], [-3, -1]])


# ---------------------------------------------------------------- slow: online convergence to the fixed points


@pytest.mark.slow
def test_online_gac_converges_near_the_analytic_fixed_point():
    """Reference §5 F1: run-median of the last-20% average of Pr(right) within 0.01 of the §4.2 fixed point.

    lambda = 0.8 with the §3.7 setting that also works for lambda <= 0.8 (alpha 1e-3, beta 3e-4, 6e5 steps).
    """
    config = GACConfig(lam=0.8, alpha=1e-3, beta=3e-4, total_timesteps=600_000, trace_every=10_000)
    results = config.run_many(list(range(20)))
    tails = np.array([r.scalars["tail_pi_right_S0"] for r in results])
    target = corridor_fixed_points(0.8)[0].x  # 0.6387
    assert np.median(tails) == pytest.approx(target, abs=0.01), (np.median(tails), target, np.sort(tails))


def test_behaviour_summary_counts_episodes_across_blocks_as_worked_by_hand():
    """Two runs, two blocks of 4 steps. Run 0: an episode of 2 steps (1 + 2 = 3) ends in block 1; in block 2 the
    episode begun in block 1 ends (3 + 4 + 5 = 12, 3 steps), then another (6 + 7 + 8 = 21, 3 steps). Run 1: no
    episode ends in block 1; one of 6 steps (4 + 2 + 2 = 8) ends in block 2."""
    log = _Log(2)
    done = np.zeros((4, 2), dtype=bool)
    done[1, 0] = True
    log.episodes(np.array([[1.0, 1.0], [2.0, 1.0], [3.0, 1.0], [4.0, 1.0]]), done, 4, 0.5)
    done = np.zeros((4, 2), dtype=bool)
    done[[0, 3], 0] = True
    done[1, 1] = True
    log.episodes(np.array([[5.0, 2.0], [6.0, 2.0], [7.0, 2.0], [8.0, 2.0]]), done, 8, 1.0)
    first, second = log.blocks
    np.testing.assert_array_equal(first["episodes"], [1, 0])
    np.testing.assert_array_equal(first["return_mean"], [3.0, np.nan])
    np.testing.assert_array_equal(first["length_mean"], [2.0, np.nan])
    np.testing.assert_array_equal(second["episodes"], [2, 1])
    np.testing.assert_array_equal(second["return_mean"], [(12.0 + 21.0) / 2, 8.0])
    np.testing.assert_array_equal(second["length_mean"], [3.0, 6.0])
    np.testing.assert_array_equal(log.partial_return, [0.0, 4.0])
    np.testing.assert_array_equal(log.partial_length, [0, 2])


def test_a_lambda_and_step_size_grid_trains_as_one_batch_equal_to_each_run_alone(monkeypatch):
    """The corridor's lambda sweep: configs that differ only in lambdas and step sizes share one lockstep batch,
    and each run equals its run alone bit for bit (also beside a diverging run and with a GTD critic)."""
    budget = dict(total_timesteps=2000, trace_every=100)
    pairs = [
        (GACConfig(lam=0.0, **budget), 3),
        (GACConfig(lam=0.9, alpha=0.01, beta=0.003, **budget), 3),
        (GACConfig(lam=0.5, lam_actor=0.8, **budget), 4),
        (GACConfig(lam=0.9, alpha=50.0, beta=50.0, **budget), 0),  # diverges by step 1,700
        (OffPACConfig(lam=0.9, critic="gtd", alpha_h=0.002, **budget), 3),
        (OffPACConfig(lam=0.0, critic="gtd", **budget), 6),
    ]
    batches = []
    train_batch = GACConfig.train_batch

    def spy(self, configs, seeds, progress=False):
        batches.append(len(configs))
        return train_batch(self, configs, seeds, progress)

    monkeypatch.setattr(GACConfig, "train_batch", spy)
    with pytest.warns(UserWarning, match="diverged"):
        gac = GACConfig.run_group(pairs[:4])
    assert batches == [4]  # one lockstep batch for the whole GAC grid
    offpac = OffPACConfig.run_group(pairs[4:])
    for (config, seed), grouped in zip(pairs, gac + offpac, strict=True):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            alone = config.run(seed)
        pd.testing.assert_frame_equal(alone.tables["trace"], grouped.tables["trace"])
        assert {k: v for k, v in alone.scalars.items() if k != "train_wall_s"} == pytest.approx(
            {k: v for k, v in grouped.scalars.items() if k != "train_wall_s"}, nan_ok=True
        )
    assert gac[3].scalars["diverged"] == 1.0 and gac[1].scalars["diverged"] == 0.0
    with pytest.raises(ValueError, match="at most in"):
        GACConfig(**budget).train_batch([GACConfig(gamma=0.9, **budget)], [0])
    with pytest.raises(
        TypeError, match=r"run_group takes \(OffPACConfig or GACConfig, seed\) pairs, got a QLe"
    ):
        GACConfig.run_group([(QLearningConfig(), 0)])
