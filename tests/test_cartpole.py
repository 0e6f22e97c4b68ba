"""Continuous cart-pole: checked against gymnasium's CartPole-v1, its checkers, SB3 and hand computations."""

import os
import re
import warnings

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # gymnasium's pygame renderer, headless

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env as gym_check_env

import pglab  # noqa: F401  (registers pglab/ContinuousCartPole-v0)
from pglab.envs.cartpole import BatchedContinuousCartPole, ContinuousCartPoleEnv, render_frame

torch.set_num_threads(1)

ENV_ID = "pglab/ContinuousCartPole-v0"
#: Linear state-feedback gains that keep the pole up for 500 steps with +-1 N (found by a small search).
BALANCE_GAINS = np.array([1.0, 2.0, 20.0, 4.0])


def _push(right: bool) -> np.ndarray:
    return np.array([1.0 if right else -1.0], dtype=np.float32)


def test_force_scale_10_reproduces_cartpole_v1_step_for_step():
    """+-1 with force_scale=10 must be CartPole-v1's actions 1/0, including the TimeLimit truncation at 500."""
    ours, ref = gym.make(ENV_ID, force_scale=10.0), gym.make("CartPole-v1")
    n_terminated = n_truncated = 0
    for seed in range(4):
        rng = np.random.default_rng(seed)
        for episode in range(3):  # later episodes reset without a seed: same generator stream
            kwargs = {"seed": seed} if episode == 0 else {}
            obs, _ = ours.reset(**kwargs)
            ref_obs, _ = ref.reset(**kwargs)
            np.testing.assert_array_equal(obs, ref_obs)
            while True:
                # Pole-angle feedback with 30% random pushes: a mix of failures and 500-step episodes.
                right = bool(obs[2] + 0.5 * obs[3] > 0) if rng.random() > 0.3 else bool(rng.integers(2))
                obs, reward, terminated, truncated, _ = ours.step(_push(right))
                ref_obs, ref_reward, ref_terminated, ref_truncated, _ = ref.step(int(right))
                assert obs.dtype == np.float32
                np.testing.assert_array_equal(obs, ref_obs)
                assert (reward, terminated, truncated) == (ref_reward, ref_terminated, ref_truncated)
                if terminated or truncated:
                    n_terminated += terminated
                    n_truncated += truncated
                    break
    assert n_terminated > 0 and n_truncated > 0  # both episode ends were exercised


def test_spaces_and_registration_match_cartpole_v1():
    env, ref = gym.make(ENV_ID), gym.make("CartPole-v1")
    assert env.observation_space == ref.observation_space
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
    assert env.spec.max_episode_steps == ref.spec.max_episode_steps == 500
    assert env.spec.reward_threshold == ref.spec.reward_threshold == 475.0
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)


@pytest.mark.parametrize(
    ("kwargs", "action", "force"),
    [
        ({}, 5.0, 1.0),  # default: clipped to 1, force 1 N
        ({}, -7.0, -1.0),
        ({}, 0.37, 0.37),  # inside the box: untouched
        ({"force_scale": 3.0}, 5.0, 3.0),
        ({"action_bound": 0.5}, 2.0, 0.5),
        ({"action_bound": None}, 5.0, 5.0),  # unbounded: no clipping
    ],
)
def test_force_equals_cartpole_v1_with_that_force_magnitude(kwargs, action, force):
    """The applied force (after clipping) is checked against gymnasium's CartPole with force_mag = |force|."""
    env = ContinuousCartPoleEnv(**kwargs)
    ref = gym.make("CartPole-v1").unwrapped
    ref.force_mag = abs(force)
    obs, _ = env.reset(seed=11)
    ref_obs, _ = ref.reset(seed=11)
    for _ in range(15):
        obs, _, terminated, *_ = env.step(np.array([action], dtype=np.float32))
        ref_obs, _, ref_terminated, *_ = ref.step(int(force > 0))
        np.testing.assert_allclose(obs, ref_obs, rtol=1e-6, atol=1e-7)  # float32 bound 0.37 vs float64
        assert terminated == ref_terminated
        if terminated:
            break


def test_truncated_at_500_not_terminated():
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=0)
    for t in range(1, 501):
        obs, reward, terminated, truncated, _ = env.step(np.array([obs @ BALANCE_GAINS], dtype=np.float32))
        assert reward == 1.0 and not terminated
        assert truncated == (t == 500)


def test_termination_from_set_state_matches_cartpole_v1_then_stepping_raises_until_reset():
    """The failing step is CartPole-v1's; a further step raises (CartPole-v1 only warns), as the tabular envs do."""
    env, ref = ContinuousCartPoleEnv(force_scale=10.0), gym.make("CartPole-v1").unwrapped
    env.reset(seed=0)
    ref.reset(seed=0)
    start = np.array([2.39, 1.0, 0.1, 0.0])  # the cart crosses x = 2.4 on the next step
    env.state, ref.state = start.copy(), start.copy()
    obs, reward, terminated, truncated, _ = env.step(_push(True))
    assert (reward, terminated, truncated) == ref.step(1)[1:4] == (1.0, True, False)
    with pytest.raises(RuntimeError, match="after the episode terminated; call reset"):
        env.step(_push(True))
    env.reset(seed=1)
    assert env.step(_push(True))[1:3] == (1.0, False)


def _warnings_of(check, env) -> set[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check(env)
    return {str(w.message) for w in caught}


@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
def test_gymnasium_check_env_passes_with_no_warning_cartpole_v1_lacks(render_mode):
    ours = _warnings_of(gym_check_env, gym.make(ENV_ID, render_mode=render_mode).unwrapped)
    theirs = _warnings_of(gym_check_env, gym.make("CartPole-v1", render_mode=render_mode).unwrapped)
    assert ours <= theirs  # e.g. both warn that the velocity bounds are infinite


def test_sb3_check_env_passes_on_bounded_env_and_ppo_refuses_unbounded():
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(ContinuousCartPoleEnv(), warn=True)
    with pytest.raises(AssertionError, match="finite lower and upper bound"):
        PPO("MlpPolicy", ContinuousCartPoleEnv(action_bound=None), device="cpu")


@pytest.mark.parametrize(
    ("options", "max_episode_steps", "action_shape"),
    [
        ({}, 500, "flat"),
        ({"force_scale": 0.5, "action_bound": None, "action_penalty": 0.05}, 120, "column"),
    ],
)
def test_batched_twin_equals_separate_gym_make_envs(options, max_episode_steps, action_shape):
    """Env i of the twin = gym.make env reset once with seeds[i], then reset() after each episode."""
    seeds = [7, 0, 123, 7, 42, 5, 99, 1]  # a repeated seed gives an identical env
    n = len(seeds)
    twin = BatchedContinuousCartPole(n, max_episode_steps=max_episode_steps, **options)
    refs = [gym.make(ENV_ID, max_episode_steps=max_episode_steps, **options) for _ in seeds]
    obs = twin.reset(seeds)
    ref_obs = np.stack([env.reset(seed=s)[0] for env, s in zip(refs, seeds, strict=True)])
    np.testing.assert_array_equal(obs, ref_obs)
    ref_steps = np.zeros(n, dtype=int)
    noise = np.linspace(0.0, 2.0, n)  # quiet envs reach the time limit, noisy ones fail
    rng = np.random.default_rng(0)
    n_terminated = n_truncated = 0
    for _ in range(2500):
        actions = (obs @ BALANCE_GAINS + noise * rng.standard_normal(n)).astype(np.float32)
        obs, reward, terminated, truncated, final_obs = twin.step(
            actions if action_shape == "flat" else actions[:, None]
        )
        ref_steps += 1
        for i, env in enumerate(refs):
            o, r, te, tr, _ = env.step(actions[i : i + 1])
            np.testing.assert_array_equal(final_obs[i], o)
            assert (reward[i], terminated[i], truncated[i]) == (r, te, tr)
            if te or tr:
                o, _ = env.reset()
                ref_steps[i] = 0
            np.testing.assert_array_equal(obs[i], o)
        np.testing.assert_array_equal(twin.episode_steps, ref_steps)
        n_terminated += terminated.sum()
        n_truncated += truncated.sum()
    assert obs.dtype == final_obs.dtype == np.float32 and reward.dtype == np.float64
    assert n_terminated >= 5 and n_truncated >= 5  # several auto-resets of both kinds


def test_unknown_option_is_named_through_gym_make():
    with pytest.raises(TypeError, match="foo"):
        gym.make(ENV_ID, foo=1)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"force_scale": 0.0}, r"force_scale must be in \(0\.0, inf\), got 0\.0"),
        ({"force_scale": -1.0}, r"force_scale must be .*got -1\.0"),
        ({"force_scale": float("nan")}, r"force_scale must be a finite.*got nan"),
        ({"action_bound": 0.0}, r"action_bound must be in \(0\.0, .*\], got 0\.0"),
        ({"action_bound": float("inf")}, r"action_bound must be a finite number in \(0\.0, .*\], got inf"),
        ({"action_penalty": -0.1}, r"action_penalty must be in \[0\.0, inf\), got -0\.1"),
        ({"render_mode": "human"}, r"render_mode must be None or 'rgb_array', got 'human'"),
    ],
)
def test_bad_option_values_raise_value_error_naming_them(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        ContinuousCartPoleEnv(**kwargs)
    if "render_mode" not in kwargs:
        with pytest.raises(ValueError, match=pattern):
            BatchedContinuousCartPole(3, **kwargs)


def test_bad_option_types_and_batched_arguments():
    with pytest.raises(TypeError, match=r"force_scale must be a real number, got str '1'"):
        ContinuousCartPoleEnv(force_scale="1")
    with pytest.raises(ValueError, match=r"num_envs must be an int >= 1, got 0"):
        BatchedContinuousCartPole(0)
    with pytest.raises(ValueError, match=r"max_episode_steps must be an int >= 1, got 0"):
        BatchedContinuousCartPole(2, max_episode_steps=0)
    twin = BatchedContinuousCartPole(2)
    with pytest.raises(ValueError, match=r"need 2 seeds .*got 3"):
        twin.reset([0, 1, 2])
    with pytest.raises(ValueError, match=r"seeds must be ints >= 0, got -1"):
        twin.reset([0, -1])
    with pytest.raises(RuntimeError, match="reset"):
        twin.step(np.zeros(2))


@pytest.mark.parametrize(
    ("action", "pattern"),
    [
        (np.array([0.1, 0.2]), re.escape("shape (1,), got shape (2,)")),
        (np.array([[0.1]]), re.escape("shape (1,), got shape (1, 1)")),
        (0.5, re.escape("shape (1,), got shape ()")),
        (np.array([np.nan]), r"must be finite, got nan"),
        (np.array([-np.inf]), r"must be finite, got -inf"),
    ],
)
def test_bad_actions_raise_value_error_naming_them(action, pattern):
    env = ContinuousCartPoleEnv(action_bound=None)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=pattern):
        env.step(action)


def test_batched_bad_actions_raise_value_error_naming_them():
    twin = BatchedContinuousCartPole(3)
    twin.reset([0, 1, 2])
    with pytest.raises(ValueError, match=re.escape("shape (3,) or (3, 1), got shape (4,)")):
        twin.step(np.zeros(4))
    with pytest.raises(ValueError, match=r"must be finite, got nan at flat index 1"):
        twin.step(np.array([0.0, np.nan, 0.0]))


@pytest.mark.parametrize(
    ("action_bound", "action", "expected"),
    [
        (1.0, 0.5, 1 - 0.3 * 0.25),  # 0.925
        (1.0, -3.0, 1 - 0.3 * 1.0),  # clipped to -1 before the penalty: 0.7
        (None, -3.0, 1 - 0.3 * 9.0),  # unbounded: the raw action is penalised, -1.7
    ],
)
def test_action_penalty_reward_is_hand_computed_value(action_bound, action, expected):
    env = ContinuousCartPoleEnv(action_bound=action_bound, action_penalty=0.3)
    env.reset(seed=0)
    assert env.step(np.array([action], dtype=np.float32))[1] == pytest.approx(expected, rel=1e-12)
    twin = BatchedContinuousCartPole(1, action_bound=action_bound, action_penalty=0.3)
    twin.reset([0])
    assert twin.step(np.array([action]))[1][0] == pytest.approx(expected, rel=1e-12)


def test_rgb_array_render_matches_gymnasium_cartpole_picture():
    pytest.importorskip("pygame")
    env = ContinuousCartPoleEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (400, 600, 3) and frame.dtype == np.uint8
    ref = gym.make("CartPole-v1", render_mode="rgb_array").unwrapped
    ref.reset(seed=0)
    for state in ([0.0, 0.0, 0.0, 0.0], [1.2, 0.0, 0.15, 0.0], [-2.0, 0.0, -0.2, 0.0]):
        ref.state = np.array(state)
        differing = np.any(render_frame(np.array(state)) != ref.render(), axis=-1).mean()
        assert differing < 0.005  # only anti-aliased edges differ
    ref.close()
