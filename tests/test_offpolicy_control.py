"""Off-PAC / GAC(lambda) on tile-coded Mountain Car and Pendulum (seed 000, figures F5 and F6).

Checks against independent references: the tiles3 coder itself, a hand-written sparse one-step actor-critic on
gymnasium transitions, the closed-form Gaussian density, and the behaviour of frozen evaluation.
"""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest

from pglab.algos.offpolicy.control import (
    MountainCarOffPolicyConfig,
    PendulumOffPolicyConfig,
    figure5_configs,
    figure6_configs,
    mountain_car_features,
    pendulum_features,
)
from pglab.envs.tiles import mountain_car_coder, pendulum_coder, pendulum_state

# tiny budgets: behaviour episodes truncated at 200 steps
TINY_MC = dict(episodes=4, eval_every=2, behaviour_cap=200, eval_max_steps=100, eval_episodes=2)
TINY_PENDULUM = dict(episodes=4, eval_every=2, episode_steps=50, eval_episodes=2)


# ---------------------------------------------------------------------------------------------------------
# Features


def test_mountain_car_features_equal_the_tile_coder():
    """The table lookup gives the coder's own tiles (same IHT indices) for states inside, on and outside the box."""
    features = mountain_car_features(8, 8)
    count = features.coder.iht.count()
    rng = np.random.default_rng(0)
    states = np.concatenate(
        [
            np.stack([rng.uniform(-1.3, 0.7, 3000), rng.uniform(-0.08, 0.08, 3000)], axis=1),
            [[-1.2, -0.07], [0.6, 0.07], [0.5, 0.0], [-1.2, 0.07]],
        ]
    ).astype(np.float32)  # observations are float32, as gymnasium's
    np.testing.assert_array_equal(features.active(states), features.coder.indices_batch(states))
    assert features.coder.iht.count() == count  # every reachable tile was indexed up front
    phi = features(states)
    assert phi.shape == (len(states), count + 1) and (phi.sum(axis=1) == 9).all() and (phi[:, -1] == 1).all()
    # a plain coder numbers tiles in visiting order; the map's numbering is fixed before any state is seen
    plain = mountain_car_coder(8, 8, iht_size=8 * 81)
    plain.indices_batch(states[::-1])
    assert plain.iht.count() == count <= 8 * 81  # the states reach every tile of the box
    assert not np.array_equal(plain.indices_batch(states), features.active(states))
    np.testing.assert_array_equal(mountain_car_features(8, 8)(states), phi)


def test_pendulum_features_wrap_the_angle():
    features = pendulum_features(8, 8)
    rng = np.random.default_rng(1)
    theta = np.concatenate([rng.uniform(-math.pi, math.pi, 2000), [math.pi, -math.pi]])
    velocity = np.concatenate([rng.uniform(-8, 8, 2000), [8.0, -8.0]])
    obs = np.stack([np.cos(theta), np.sin(theta), velocity], axis=1).astype(np.float32)
    np.testing.assert_array_equal(features.active(obs), features.coder.indices_batch(pendulum_state(obs)))
    # theta = +pi and -pi are the same angle: same tiles at the same velocity
    ends = pendulum_state(np.array([[-1.0, 0.0, 0.5], [-1.0, -0.0, 0.5]]))
    assert ends[0, 0] == math.pi and ends[1, 0] == -math.pi
    np.testing.assert_array_equal(
        features.coder.indices_batch(ends)[0], features.coder.indices_batch(ends)[1]
    )
    assert features.n_tiles == len(set(features.coder.iht.dictionary.values())) <= 8 * 8 * 9


def test_feature_map_rejects_a_coder_with_bias():
    from pglab.algos.offpolicy.control import TileFeatureMap

    with pytest.raises(ValueError, match="bias=False"):
        TileFeatureMap(pendulum_coder(bias=True), pendulum_state)


# ---------------------------------------------------------------------------------------------------------
# The update: on-policy special case vs a hand-written one-step actor-critic, step-size scaling, rho


def _mountain_car_transitions(n: int, seed: int):
    """(obs, action, reward, next_obs, terminated) from gymnasium's MountainCar-v0, ending with a goal step."""
    env = gym.make("MountainCar-v0")
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    out = []
    for t in range(n):
        if t == n - 2:  # put the car just below the goal, moving right, so the last step terminates
            env.unwrapped.state = np.array([0.49, 0.05])
            obs = np.array(env.unwrapped.state, dtype=np.float32)
        action = int(rng.integers(3))
        next_obs, reward, terminated, _, _ = env.step(action)
        out.append((obs, action, reward, next_obs, terminated))
        obs = next_obs
    assert out[-1][4]
    return out


def test_on_policy_case_equals_hand_written_one_step_actor_critic():
    """behaviour = target (rho = 1), lambda = 0: GAC and Off-PAC are w += a delta phi, theta += b delta grad ln pi."""
    gamma, alpha, beta = 0.9, 0.3, 0.2
    for algorithm in ("gac", "offpac"):
        config = MountainCarOffPolicyConfig(algorithm=algorithm, lam=0.0, gamma=gamma, alpha=alpha, beta=beta)
        features = config.features()
        learner = config.make_learner(1, features)
        rng = np.random.default_rng(5)
        w = rng.normal(size=features.n_features)  # start from non-zero parameters: a non-trivial softmax
        theta = rng.normal(scale=0.3, size=(3, features.n_features))
        learner.w[0], learner.theta[0] = w, theta
        w, theta = w.copy(), theta.copy()
        a_step, b_step = alpha / 9, beta / 9  # 8 tilings + bias active
        for k, (obs, action, reward, next_obs, terminated) in enumerate(_mountain_car_transitions(6, 3)):
            # hand-written, on the sparse active indices
            active = list(features.active(obs[None])[0]) + [features.n_features - 1]
            active_next = list(features.active(next_obs[None])[0]) + [features.n_features - 1]
            v = sum(w[i] for i in active)
            v_next = 0.0 if terminated else sum(w[i] for i in active_next)
            logits = [sum(theta[a, i] for i in active) for a in range(3)]
            z = sum(math.exp(h) for h in logits)
            pi = [math.exp(h) / z for h in logits]
            delta = reward + gamma * v_next - v
            for i in active:
                w[i] += a_step * delta
                for a in range(3):
                    theta[a, i] += b_step * delta * ((a == action) - pi[a])
            # the learner, told that the behaviour probability is pi(a|s) itself
            phi = features(obs[None])
            phi_next = features(next_obs[None]) * (not terminated)
            learner.step(
                phi,
                np.array([action]),
                np.array([reward]),
                phi_next,
                np.array([k == 0]),
                np.array([pi[action]]),
            )
            assert learner.rho_prev[0] == pytest.approx(1.0, abs=1e-12)
            np.testing.assert_allclose(learner.w[0], w, rtol=0, atol=1e-12)
            np.testing.assert_allclose(learner.theta[0], theta, rtol=0, atol=1e-12)


def test_gaussian_on_policy_case_and_rho_from_the_density():
    """Pendulum: the Gaussian actor's one-step update by hand, and rho = 4 N(a; mu, sigma^2) under b = U[-2, 2]."""
    gamma, alpha, beta = 0.95, 0.2, 0.05
    config = PendulumOffPolicyConfig(algorithm="gac", lam=0.0, gamma=gamma, alpha=alpha, beta=beta)
    features = config.features()
    rng = np.random.default_rng(2)
    env = gym.make("Pendulum-v1")
    obs, _ = env.reset(seed=4)
    for on_policy in (True, False):
        learner = config.make_learner(1, features)
        w = rng.normal(size=features.n_features)
        theta = rng.normal(scale=0.05, size=(2, features.n_features))
        learner.w[0], learner.theta[0] = w, theta
        w, theta = w.copy(), theta.copy()
        for k in range(5):
            action = float(rng.uniform(-2, 2))
            next_obs, reward, _, _, _ = env.step(np.array([action]))
            active = list(features.active(obs[None])[0]) + [features.n_features - 1]
            active_next = list(features.active(next_obs[None])[0]) + [features.n_features - 1]
            mu = sum(theta[0, i] for i in active)
            sigma = math.exp(sum(theta[1, i] for i in active))
            density = math.exp(-0.5 * ((action - mu) / sigma) ** 2) / (sigma * math.sqrt(2 * math.pi))
            b = density if on_policy else 0.25
            rho = density / b
            delta = reward + gamma * sum(w[i] for i in active_next) - sum(w[i] for i in active)
            for i in active:  # lambda = 0: e = phi, psi = g (F = 1)
                w[i] += alpha / 9 * rho * delta
                theta[0, i] += beta / 9 * rho * delta * (action - mu) / sigma**2
                theta[1, i] += beta / 9 * rho * delta * ((action - mu) ** 2 / sigma**2 - 1)
            learner.step(
                features(obs[None]),
                np.array([action]),
                np.array([reward]),
                features(next_obs[None]),
                np.array([k == 0]),
                np.array([b]),
            )
            assert learner.rho_prev[0] == pytest.approx(1.0 if on_policy else 4 * density, rel=1e-12)
            np.testing.assert_allclose(learner.w[0], w, rtol=0, atol=1e-10)
            np.testing.assert_allclose(learner.theta[0], theta, rtol=0, atol=1e-10)
            obs = next_obs


@pytest.mark.parametrize("num_tilings", [4, 8, 16])
def test_step_sizes_are_divided_by_the_active_features(num_tilings):
    """From w = 0 one critic step moves V(s) by exactly alpha * rho * delta, whatever the number of tilings."""
    alpha, beta = 0.5, 0.2
    config = MountainCarOffPolicyConfig(num_tilings=num_tilings, alpha=alpha, beta=beta, lam=0.0)
    features = config.features()
    learner = config.make_learner(1, features)
    assert features.n_active == num_tilings + 1
    assert learner.alpha == pytest.approx(alpha / (num_tilings + 1))
    assert learner.beta == pytest.approx(beta / (num_tilings + 1))
    obs = np.array([[-0.5, 0.01]], dtype=np.float32)
    phi = features(obs)
    # theta = 0: pi uniform = b, so rho = 1; delta = -1 + gamma * 0 - 0
    learner.step(
        phi, np.array([2]), np.array([-1.0]), features(obs + 0.05), np.array([True]), np.array([1 / 3])
    )
    assert learner.w[0] @ phi[0] == pytest.approx(-alpha)
    # the actor: the logit of the action taken moves by beta * delta * (1 - 1/3) at this state
    assert learner.theta[0, 2] @ phi[0] == pytest.approx(-beta * 2 / 3)


def test_mountain_car_rho_is_three_pi():
    config = MountainCarOffPolicyConfig(lam=0.5)
    features = config.features()
    learner = config.make_learner(2, features)
    rng = np.random.default_rng(0)
    learner.theta[:] = rng.normal(size=learner.theta.shape)
    obs = np.array([[-0.5, 0.0], [0.1, 0.03]], dtype=np.float32)
    phi = features(obs)
    pi = learner.policy.probs(learner.theta, phi)
    action = np.array([0, 2])
    learner.step(phi, action, -np.ones(2), features(obs), np.ones(2, bool), np.full(2, 1 / 3))
    np.testing.assert_allclose(learner.rho_prev, 3 * pi[[0, 1], action], rtol=1e-12)


# ---------------------------------------------------------------------------------------------------------
# Training loop: tables, frozen evaluation, determinism


def test_eval_table_and_behaviour_log():
    result = MountainCarOffPolicyConfig(**TINY_MC).run(0)
    table = result.tables["eval"]
    assert list(table.columns) == [
        "behaviour_episode",
        "env_steps",
        "eval_steps_to_goal",
        "eval_return",
        "failures",
    ]
    assert table["behaviour_episode"].tolist() == [0, 2, 4]
    episodes = result.episodes
    assert len(episodes) == 4 and (episodes["length"] <= 200).all()
    assert table["env_steps"].tolist() == [
        0,
        int(episodes["length"][:2].sum()),
        int(episodes["length"].sum()),
    ]
    assert (episodes["return"] == -episodes["length"]).all()  # reward -1 per step
    # 2 evaluation episodes of at most 100 steps; a failure counts as the cap
    assert (
        (table["eval_steps_to_goal"] <= 100) & (table["eval_steps_to_goal"] == -table["eval_return"])
    ).all()
    assert table["failures"].between(0, 2).all()
    assert result.scalars["diverged"] == 0.0


def test_uniform_target_policy_fails_and_energy_pumping_reaches_the_goal():
    """The evaluation against gymnasium facts: theta = 0 is uniform random (never at the goal within 300 steps);
    a softmax that pushes with the velocity reaches it in about 100-150 steps."""
    config = MountainCarOffPolicyConfig(eval_max_steps=300, eval_episodes=5)
    features = config.features()
    policy = config.make_policy(features.n_features)
    theta = np.zeros(policy.param_shape)
    random_row = config.evaluate(features, policy, theta, np.random.default_rng(0))
    assert random_row == {"eval_steps_to_goal": 300.0, "eval_return": -300.0, "failures": 5.0}
    # tile weights from the sign of the velocity at each quantisation cell's centre (a near-greedy pump)
    grid_v = np.linspace(-0.07, 0.07, 65)
    grid_x = np.linspace(-1.2, 0.6, 65)
    xs, vs = np.meshgrid(grid_x, grid_v, indexing="ij")
    states = np.stack([xs.ravel(), vs.ravel()], axis=1).astype(np.float32)
    phi = features(states)
    sign = np.where(states[:, 1] >= 0, 1.0, -1.0)
    votes = (phi * sign[:, None]).sum(axis=0) / np.maximum(phi.sum(axis=0), 1)
    theta[2] = 5 * votes
    theta[0] = -5 * votes
    row = config.evaluate(features, policy, theta, np.random.default_rng(0))
    assert row["failures"] == 0 and row["eval_steps_to_goal"] < 200


@pytest.mark.parametrize(
    ("config_class", "tiny"),
    [(MountainCarOffPolicyConfig, TINY_MC), (PendulumOffPolicyConfig, TINY_PENDULUM)],
)
def test_evaluation_is_frozen(config_class, tiny):
    """Evaluating changes nothing: the run evaluated at episodes 0, 2, 4 and the run evaluated at 0 and 4 give
    the same evaluation at episode 4 (its seed depends on the episode only), and evaluate() writes nothing."""
    often = config_class(**tiny).run(3).tables["eval"]
    rarely = config_class(**{**tiny, "eval_every": 4}).run(3).tables["eval"]
    assert often["behaviour_episode"].tolist() == [0, 2, 4] and rarely["behaviour_episode"].tolist() == [0, 4]
    pd.testing.assert_frame_equal(often.iloc[[0, 2]].reset_index(drop=True), rarely)
    config = config_class(**tiny)
    features = config.features()
    learner = config.make_learner(1, features)
    learner.theta[:] = np.random.default_rng(0).normal(scale=0.1, size=learner.theta.shape)
    before = {
        name: getattr(learner, name).copy() for name in ("w", "theta", "e", "F", "psi", "h", "rho_prev")
    }
    config.evaluate(features, learner.policy, learner.theta[0], np.random.default_rng(0))
    for name, value in before.items():
        np.testing.assert_array_equal(getattr(learner, name), value)


@pytest.mark.parametrize(
    ("config_class", "tiny"),
    [(MountainCarOffPolicyConfig, TINY_MC), (PendulumOffPolicyConfig, TINY_PENDULUM)],
)
def test_determinism_and_run_many_equals_run(config_class, tiny):
    config = config_class(algorithm="gac", lam=0.5, **tiny)
    together = config.train([4, 9])
    for r, seed in enumerate([4, 9]):
        alone = config.train([seed])
        np.testing.assert_array_equal(alone.w[0], together.w[r])
        np.testing.assert_array_equal(alone.theta[0], together.theta[r])
        pd.testing.assert_frame_equal(alone.results[0].tables["eval"], together.results[r].tables["eval"])
        drop = {"columns": "wall_s"}
        pd.testing.assert_frame_equal(
            alone.results[0].episodes.drop(**drop), together.results[r].episodes.drop(**drop)
        )
    again = config.train([4, 9])
    np.testing.assert_array_equal(again.theta, together.theta)
    assert not np.array_equal(together.theta[0], together.theta[1])  # different seeds, different runs
    assert np.abs(together.theta).max() > 0 and np.abs(together.w).max() > 0


def test_pendulum_eval_table():
    result = PendulumOffPolicyConfig(**TINY_PENDULUM).run(0)
    table = result.tables["eval"]
    assert list(table.columns) == ["behaviour_episode", "env_steps", "eval_return"]
    assert table["env_steps"].tolist() == [0, 100, 200]
    assert (result.episodes["length"] == 50).all()
    # rewards are -(angle^2 + 0.1 velocity^2 + 0.001 u^2) >= -(pi^2 + 6.4 + 0.004) per step
    assert ((table["eval_return"] < 0) & (table["eval_return"] >= -50 * (math.pi**2 + 6.4 + 0.004))).all()


def test_configs_are_json_serialisable_dataclasses():
    from pglab.experiment import config_dict

    for config in (MountainCarOffPolicyConfig(), PendulumOffPolicyConfig()):
        fields = config_dict(config)["fields"]
        assert "evaluate_columns" not in fields and "episodes" in fields
        assert dataclasses.replace(config, lam=0.7).lam == 0.7
    for configs in (figure5_configs(20, 5), figure6_configs(20, 5)):
        assert all(c.episodes == 20 and c.eval_every == 5 for c in configs.values())
    assert list(figure5_configs()) == ["Off-PAC", "GAC(λ=0.5)", "GAC(λ=0.9)"]


# ---------------------------------------------------------------------------------------------------------
# Validation


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        (
            {"algorithm": "sarsa"},
            ValueError,
            r"MountainCarOffPolicyConfig.algorithm must be one of \('offpac', 'gac'\)",
        ),
        ({"lam": 1.5}, ValueError, r"MountainCarOffPolicyConfig.lam must be in \[0.0, 1.0\], got 1.5"),
        ({"gamma": -0.1}, ValueError, "gamma must be in"),
        ({"critic": "lstd"}, ValueError, "critic must be one of"),
        ({"alpha": -1.0}, ValueError, "alpha must be in"),
        ({"beta": "0.1"}, TypeError, "beta must be a real number"),
        ({"alpha_h": math.nan}, ValueError, "alpha_h must be a finite number in"),
        ({"num_tilings": 0}, ValueError, "num_tilings must be an int >= 1, got 0"),
        ({"tiles": 2.5}, TypeError, "tiles must be an int"),
        ({"eval_every": 0}, ValueError, "eval_every must be an int >= 1"),
        (
            {"episodes": 150},
            ValueError,
            "episodes must be a multiple of eval_every=100, got 150",
        ),
        ({"behaviour_cap": 0}, ValueError, "behaviour_cap must be an int >= 1"),
        ({"eval_max_steps": True}, TypeError, "eval_max_steps must be an int"),
    ],
)
def test_mountain_car_config_validation(kwargs, error, match):
    with pytest.raises(error, match=match):
        MountainCarOffPolicyConfig(**kwargs)


def test_pendulum_config_validation_and_seeds():
    with pytest.raises(ValueError, match="PendulumOffPolicyConfig.episode_steps must be an int >= 1, got 0"):
        PendulumOffPolicyConfig(episode_steps=0)
    with pytest.raises(ValueError, match="seeds must be"):
        PendulumOffPolicyConfig(**TINY_PENDULUM).run_many([])
    with pytest.raises(ValueError, match="seeds must be non-negative ints"):
        PendulumOffPolicyConfig(**TINY_PENDULUM).run(-1)


# ---------------------------------------------------------------------------------------------------------
# Learning (slow)


@pytest.mark.slow
def test_mountain_car_offpac_learns_from_uniform_random_data():
    """After 10 uniform-random behaviour episodes (<= 50k steps) the target policy reaches the goal far faster than
    the random policy, which never reaches it within the 1000-step evaluation cap (seed 0, fixed)."""
    config = figure5_configs(episodes=10, eval_every=10)["Off-PAC"]
    table = config.run(0).tables["eval"]
    assert table["eval_steps_to_goal"].iloc[0] == 1000.0  # theta = 0: the uniform policy
    assert table["eval_steps_to_goal"].iloc[-1] < 400 and table["failures"].iloc[-1] == 0
