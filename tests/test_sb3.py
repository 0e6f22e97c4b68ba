"""pglab.algos.sb3 against Stable-Baselines3 itself (its Monitor, its signatures, its assertion) and seed 002."""

from __future__ import annotations

import inspect

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import A2C, PPO, SAC
from stable_baselines3.common.monitor import Monitor

from pglab.algos.sb3 import SB3A2CConfig, SB3PPOConfig, SB3SACConfig

SMALL_PPO = dict(n_steps=64, batch_size=32, total_timesteps=256, test_episodes=3)
SMALL_SAC = dict(learning_starts=100, batch_size=32, buffer_size=1_000, total_timesteps=160, test_episodes=2)
SMALL = [
    pytest.param(SB3PPOConfig, {**SMALL_PPO, "env_id": "CartPole-v1"}, id="ppo-cartpole"),
    pytest.param(SB3PPOConfig, SMALL_PPO, id="ppo-continuous-cartpole"),
    pytest.param(SB3SACConfig, SMALL_SAC, id="sac-continuous-cartpole"),
    pytest.param(SB3A2CConfig, dict(total_timesteps=300, test_episodes=2), id="a2c-cartpole"),
    pytest.param(
        SB3A2CConfig,
        dict(env_id="pglab/ContinuousCartPole-v0", total_timesteps=300, test_episodes=2),
        id="a2c-continuous-cartpole",
    ),
]
EPISODE_COLUMNS = ["episode", "env_steps", "return", "length"]


@pytest.mark.parametrize("config_class, kwargs", SMALL)
def test_episode_table_matches_sb3_monitor(config_class, kwargs):
    cfg = config_class(**kwargs)
    episodes = cfg.run(seed=4).episodes
    # the same run in plain SB3: SB3 wraps the env in its Monitor, which records every episode
    model = cfg.algorithm(
        "MlpPolicy", gym.make(cfg.env_id, **dict(cfg.env_kwargs)), seed=4, device="cpu", **cfg.sb3_kwargs()
    )
    model.learn(cfg.total_timesteps)
    monitor = model.get_env().envs[0]
    assert isinstance(monitor, Monitor)
    assert len(episodes) == len(monitor.get_episode_rewards()) > 2
    np.testing.assert_allclose(episodes["return"], monitor.get_episode_rewards(), rtol=1e-12)
    assert episodes["length"].tolist() == monitor.get_episode_lengths()
    assert episodes["env_steps"].tolist() == np.cumsum(monitor.get_episode_lengths()).tolist()
    assert episodes["wall_s"].is_monotonic_increasing


@pytest.mark.parametrize("config_class, kwargs", SMALL)
def test_same_seed_same_run(config_class, kwargs):
    cfg = config_class(**kwargs)
    a, b, c = cfg.run(0), cfg.run(0, progress=True), cfg.run(1)
    assert a.episodes[EPISODE_COLUMNS].equals(b.episodes[EPISODE_COLUMNS])
    assert a.tables["test"].equals(b.tables["test"])
    assert not a.episodes[EPISODE_COLUMNS].equals(c.episodes[EPISODE_COLUMNS])
    assert len(a.tables["test"]) == cfg.test_episodes
    assert a.scalars["test_mean_return"] == pytest.approx(a.tables["test"]["return"].mean())
    assert a.scalars["s_per_env_step"] == pytest.approx(a.scalars["train_wall_s"] / a.scalars["env_steps"])


TABLE_1 = {  # seed 002, Table 1
    SB3PPOConfig: dict(learning_rate=3e-4, n_steps=2048, batch_size=64, gamma=0.99, gae_lambda=0.95),
    SB3SACConfig: dict(
        learning_rate=3e-4,
        buffer_size=1_000_000,
        learning_starts=100,
        batch_size=512,
        tau=0.005,
        gamma=0.995,
        train_freq=1,
        gradient_steps=1,
        target_update_interval=1,
    ),
    # A2C: SB3's defaults except the entropy bonus, A3C's (Mnih et al. 2016), not a seed 002 row
    SB3A2CConfig: dict(
        learning_rate=7e-4,
        n_steps=5,
        gamma=0.99,
        gae_lambda=1.0,
        ent_coef=0.01,
        vf_coef=0.5,
        max_grad_norm=0.5,
        rms_prop_eps=1e-5,
    ),
}
DIFFERS_FROM_SB3 = {PPO: set(), SAC: {"batch_size", "gamma"}, A2C: {"ent_coef"}}


@pytest.mark.parametrize(
    "config_class, algorithm", [(SB3PPOConfig, PPO), (SB3SACConfig, SAC), (SB3A2CConfig, A2C)]
)
def test_defaults_are_table_1_and_reach_sb3(config_class, algorithm):
    cfg = config_class()
    assert cfg.sb3_kwargs() == TABLE_1[config_class]
    sb3_defaults = {k: p.default for k, p in inspect.signature(algorithm.__init__).parameters.items()}
    differs = {k for k, v in cfg.sb3_kwargs().items() if sb3_defaults[k] != v}
    assert differs == DIFFERS_FROM_SB3[algorithm]  # as seed 002 says for PPO and SAC
    model = cfg.algorithm("MlpPolicy", gym.make(cfg.env_id), device="cpu", **cfg.sb3_kwargs())
    for name, value in cfg.sb3_kwargs().items():
        if name == "rms_prop_eps":  # A2C hands it to its RMSprop instead of keeping it
            got = model.policy.optimizer.defaults["eps"]
        else:
            got = getattr(model, name)
        got = got.frequency if name == "train_freq" else got  # SB3 stores TrainFreq(1, "step")
        assert got == value, name


@pytest.mark.parametrize("config_class", [SB3PPOConfig, SB3SACConfig])
def test_unbounded_action_space_is_refused_with_the_reason(config_class):
    unbounded = (("action_bound", None),)
    with pytest.raises(AssertionError, match="finite lower and upper bound"):  # what SB3 itself would say
        config_class.algorithm("MlpPolicy", gym.make("pglab/ContinuousCartPole-v0", action_bound=None))
    with pytest.raises(ValueError, match=r"action_bound.*None.*unbounded action space.*finite Box bounds"):
        config_class(env_kwargs=unbounded)


@pytest.mark.parametrize(
    "config_class, field, value, error",
    [
        (SB3PPOConfig, "total_timesteps", 0, ValueError),
        (SB3PPOConfig, "test_episodes", 1.5, TypeError),
        (SB3PPOConfig, "gamma", 1.01, ValueError),
        (SB3PPOConfig, "batch_size", 1, ValueError),
        (SB3PPOConfig, "env_kwargs", [("action_bound", 2.0)], TypeError),
        (SB3SACConfig, "tau", -0.1, ValueError),
        (SB3SACConfig, "learning_rate", 0, ValueError),
        (SB3SACConfig, "gradient_steps", 0, ValueError),
        (SB3SACConfig, "env_id", "CartPole-v1", ValueError),  # SAC needs a Box action space
        (SB3A2CConfig, "n_steps", 0, ValueError),
        (SB3A2CConfig, "rms_prop_eps", 0.0, ValueError),
    ],
)
def test_config_validation(config_class, field, value, error):
    with pytest.raises(error, match="Box" if field == "env_id" else field):
        config_class(**{field: value})


def test_sac_accepts_gradient_steps_minus_one():
    assert SB3SACConfig(gradient_steps=-1).sb3_kwargs()["gradient_steps"] == -1
