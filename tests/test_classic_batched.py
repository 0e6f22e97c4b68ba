"""The batched twins equal gymnasium's own MountainCar-v0, Pendulum-v1, CartPole-v1 and Acrobot-v1 step for step."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from pglab.envs.classic_batched import BatchedAcrobot, BatchedCartPole, BatchedMountainCar, BatchedPendulum

SEEDS = [0, 1, 7, 123]


def _compare(twin, envs, seeds, choose, n_steps):
    """Step the twin and the gymnasium envs with the same actions, resetting finished episodes in both."""
    rngs = [np.random.default_rng(seed) for seed in seeds]
    obs = twin.reset(rngs)
    for i, (env, seed) in enumerate(zip(envs, seeds, strict=True)):
        np.testing.assert_array_equal(obs[i], env.reset(seed=seed)[0])
    counts = {"terminated": 0, "truncated": 0}
    action_rng = np.random.default_rng(99)
    for _ in range(n_steps):
        action = choose(obs, action_rng)
        obs, reward, terminated, truncated = twin.step(action)
        for i, env in enumerate(envs):
            gym_action = (
                int(action[i]) if isinstance(env.action_space, gym.spaces.Discrete) else action[i : i + 1]
            )
            g_obs, g_reward, g_terminated, g_truncated, _ = env.step(gym_action)
            assert obs[i].dtype == g_obs.dtype
            np.testing.assert_array_equal(obs[i], g_obs)
            assert reward[i] == g_reward
            # the twins' convention: a step that terminates at the limit is not also truncated
            assert (terminated[i], truncated[i]) == (g_terminated, g_truncated and not g_terminated)
            if g_terminated or g_truncated:
                np.testing.assert_array_equal(twin.reset(rngs, np.arange(len(envs)) == i)[i], env.reset()[0])
                obs = twin.observation()
        counts["terminated"] += int(terminated.sum())
        counts["truncated"] += int(truncated.sum())
    return counts


def test_mountain_car_equals_gymnasium():
    limit = 150  # short limit so that the run sees both goals and truncations
    envs = [gym.make("MountainCar-v0", max_episode_steps=limit) for _ in SEEDS]
    twin = BatchedMountainCar(len(SEEDS), max_episode_steps=limit)

    def energy_pumping(obs, rng):  # push with the velocity, 30% random: reaches the goal in ~100-150 steps
        greedy = np.where(obs[:, 1] >= 0, 2, 0)
        return np.where(rng.random(len(obs)) < 0.3, rng.integers(0, 3, len(obs)), greedy)

    counts = _compare(twin, envs, SEEDS, energy_pumping, 1500)
    assert counts["terminated"] > 5 and counts["truncated"] > 5


def test_mountain_car_left_wall_and_random_walk():
    """Uniform actions from the left wall (velocity reset to 0 there) without a time limit."""
    envs = [gym.make("MountainCar-v0", max_episode_steps=10_000) for _ in SEEDS]
    twin = BatchedMountainCar(len(SEEDS))
    for env in envs:
        env.reset(seed=0)
        env.unwrapped.state = np.array([-1.19, -0.05])
    obs = twin.set_state(np.tile([-1.19, -0.05], (len(SEEDS), 1)))
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(500):
        action = rng.integers(0, 3, len(SEEDS))
        obs, reward, terminated, truncated = twin.step(action)
        hits += int((twin.state[:, 0] == -1.2).sum())
        for i, env in enumerate(envs):
            g_obs, g_reward, g_terminated, g_truncated, _ = env.step(int(action[i]))
            np.testing.assert_array_equal(obs[i], g_obs)
            assert (reward[i], terminated[i], truncated[i]) == (g_reward, g_terminated, g_truncated)
    assert hits > 0


def test_pendulum_equals_gymnasium():
    envs = [gym.make("Pendulum-v1") for _ in SEEDS]  # 200-step limit
    twin = BatchedPendulum(len(SEEDS), max_episode_steps=200)

    def torques(obs, rng):  # beyond the +-2 bounds too, to check the clipping
        return rng.uniform(-3.0, 3.0, len(obs))

    counts = _compare(twin, envs, SEEDS, torques, 450)
    assert counts["truncated"] == 2 * len(SEEDS) and counts["terminated"] == 0


def test_cartpole_equals_gymnasium():
    limit = 40  # short limit so that the run sees both failures and truncations
    envs = [gym.make("CartPole-v1", max_episode_steps=limit) for _ in SEEDS]
    twin = BatchedCartPole(len(SEEDS), max_episode_steps=limit)

    def balance(obs, rng):  # push towards the pole's lean, 70% random: about as many failures as truncations
        greedy = (obs[:, 2] + 0.5 * obs[:, 3] > 0).astype(np.int64)
        return np.where(rng.random(len(obs)) < 0.7, rng.integers(0, 2, len(obs)), greedy)

    counts = _compare(twin, envs, SEEDS, balance, 1500)
    assert counts["terminated"] > 10 and counts["truncated"] > 10


def test_acrobot_equals_gymnasium():
    limit = 80
    envs = [gym.make("Acrobot-v1", max_episode_steps=limit) for _ in SEEDS]
    twin = BatchedAcrobot(len(SEEDS), max_episode_steps=limit)

    def pump(obs, rng):  # torque along the second joint's velocity, 20% random: the goal in ~50-100 steps
        greedy = np.where(obs[:, 5] > 0, 2, 0)
        return np.where(rng.random(len(obs)) < 0.2, rng.integers(0, 3, len(obs)), greedy)

    counts = _compare(twin, envs, SEEDS, pump, 1500)
    assert counts["terminated"] > 5 and counts["truncated"] > 2


def test_reset_draws_gymnasium_start_states():
    twin = BatchedPendulum(2)
    obs = twin.reset([np.random.default_rng(5), np.random.default_rng(6)])
    env = gym.make("Pendulum-v1")
    np.testing.assert_array_equal(obs[1], env.reset(seed=6)[0])
    np.testing.assert_array_equal(twin.state[1], env.unwrapped.state)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: BatchedMountainCar(0), "BatchedMountainCar.n_envs must be a positive int, got 0"),
        (lambda: BatchedPendulum(2, max_episode_steps=0), "max_episode_steps must be a positive int or None"),
        (lambda: BatchedMountainCar(2).step(np.array([0, 3])), r"action must be 2 ints in \{0, 1, 2\}"),
        (lambda: BatchedPendulum(1).step(np.array([np.nan])), r"action must be 1 torques \(not NaN\)"),
        (lambda: BatchedPendulum(2).reset([np.random.default_rng(0)]), "needs 2 generators, got 1"),
        (lambda: BatchedCartPole(2).step(np.array([0, 2])), r"action must be 2 ints in \{0, 1\}, got"),
        (lambda: BatchedAcrobot(1).step(np.array([0.5])), r"action must be 1 ints in \{0, 1, 2\}"),
        (lambda: BatchedCartPole(1).set_state(np.zeros((1, 2))), r"state must have shape \(1, 4\)"),
    ],
)
def test_bad_input_raises(make, match):
    with pytest.raises(ValueError, match=match):
        make()
