"""A3C: n-step returns equal SB3's rollout buffer, one update equals an A2C step by hand, workers learn."""

from __future__ import annotations

import inspect
import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import A2C
from stable_baselines3.common.buffers import RolloutBuffer

from pglab.algos.a3c import A3CConfig, ActorCritic, n_step_returns, worker_seed


@pytest.mark.parametrize("last_done", [False, True])
def test_n_step_returns_equal_sb3_rollout_buffer(last_done):
    """SB3's A2C computes its targets with GAE(λ = 1); on random data ours must agree to float32 precision."""
    rng = np.random.default_rng(0)
    n = 7
    rewards = rng.normal(size=n).astype(np.float32)
    values = rng.normal(size=n).astype(np.float32)
    starts = np.array([1, 0, 0, 1, 0, 0, 1], dtype=np.float32)
    last_value = 0.37
    buffer = RolloutBuffer(n, gym.spaces.Box(-1, 1, (1,)), gym.spaces.Discrete(2), gamma=0.9, gae_lambda=1.0)
    for t in range(n):
        buffer.add(
            np.zeros((1, 1)),
            np.zeros((1, 1)),
            rewards[t : t + 1],
            starts[t : t + 1],
            torch.tensor([values[t]]),
            torch.zeros(1),
        )
    buffer.compute_returns_and_advantage(torch.tensor([last_value]), np.array([last_done]))
    ours = n_step_returns(rewards, starts, last_value, last_done, 0.9)
    np.testing.assert_allclose(ours, buffer.returns[:, 0], rtol=1e-6, atol=1e-6)


def test_n_step_returns_by_hand():
    """r = (1, 2, 3), a new episode at step 2, bootstrap V = 10, γ = 0.5."""
    returns = n_step_returns(np.array([1.0, 2.0, 3.0]), np.array([1, 0, 1]), 10.0, False, 0.5)
    assert returns.tolist() == [1 + 0.5 * 2, 2.0, 3 + 0.5 * 10]


def categorical_log_prob_entropy(hand: ActorCritic, x: torch.Tensor, actions: list) -> tuple:
    """log π(a|s) and H[π(·|s)] of a softmax policy, written out: log π = logits − logsumexp(logits)."""
    logits = hand.actor(x)
    log_pi = logits - torch.logsumexp(logits, dim=1, keepdim=True)
    chosen = log_pi[torch.arange(len(actions)), torch.tensor([int(a) for a in actions])]
    return chosen, -(log_pi.exp() * log_pi).sum(1)


def gaussian_log_prob_entropy(hand: ActorCritic, x: torch.Tensor, actions: list) -> tuple:
    """log N(a; μ(s), σ²) = −(a − μ)²/(2σ²) − log σ − ½ log 2π and H = ½ + ½ log 2π + log σ, summed over the
    action's dimensions; ``a`` is the sampled (unclipped) action, as SB3 stores it."""
    mean, log_std = hand.actor(x), hand.log_std
    a = torch.stack(actions)
    log_prob = -((a - mean) ** 2) / (2 * torch.exp(2 * log_std)) - log_std - 0.5 * math.log(2 * math.pi)
    entropy = (0.5 + 0.5 * math.log(2 * math.pi) + log_std).expand_as(mean)
    return log_prob.sum(1), entropy.sum(1)


@pytest.mark.parametrize(
    ("env_id", "log_prob_entropy"),
    [
        pytest.param("CartPole-v1", categorical_log_prob_entropy, id="categorical"),
        pytest.param("pglab/ContinuousCartPole-v0", gaussian_log_prob_entropy, id="gaussian"),
    ],
)
def test_one_worker_update_equals_an_a2c_step_by_hand(env_id, log_prob_entropy):
    """One segment of 4 steps with one worker == the A2C loss, gradient clip and RMSprop written out by hand."""
    config = A3CConfig(
        env_id=env_id, workers=1, total_timesteps=4, n_steps=4, gamma=0.9, test_episodes=0, max_grad_norm=0.1
    )
    seed = 3
    model, optimizer = config.build(seed)
    before = {k: v.clone() for k, v in model.state_dict().items()}
    _, steps = config.learn(seed, model, optimizer)
    after = model.state_dict()
    assert steps == 4

    # Replay the worker's random streams: env reset and torch seed from worker_seed, a local net drawn first.
    env = gym.make(config.env_id)
    torch.manual_seed(worker_seed(seed, 0))
    obs, _ = env.reset(seed=worker_seed(seed, 0))
    hand = ActorCritic(4, env.action_space, config.hidden_sizes)
    hand.load_state_dict(before)
    discrete = isinstance(env.action_space, gym.spaces.Discrete)
    states, actions, rewards = [], [], []
    for _ in range(4):
        with torch.no_grad():
            action = hand.distribution(torch.as_tensor(obs, dtype=torch.float32)).sample()
        states.append(obs)
        actions.append(action)
        env_action = int(action) if discrete else np.clip(action.numpy().astype(np.float64), -1.0, 1.0)
        obs, reward, terminated, truncated, _ = env.step(env_action)
        rewards.append(float(reward))
        assert not (terminated or truncated)  # the cart-poles last more than 4 steps from any start
    if not discrete:  # the seed samples an action outside the box: the log-prob is of the unclipped one
        assert any(abs(float(a)) > 1.0 for a in actions)
    x = torch.as_tensor(np.array(states), dtype=torch.float32)
    with torch.no_grad():
        bootstrap = float(hand.value(torch.as_tensor(obs, dtype=torch.float32)))
    targets = torch.tensor(
        [sum(0.9**k * r for k, r in enumerate(rewards[t:])) + 0.9 ** (4 - t) * bootstrap for t in range(4)]
    )
    chosen, entropy = log_prob_entropy(hand, x, actions)
    v = hand.critic(x)[:, 0]
    advantage = (targets - v).detach()
    loss = -(advantage * chosen).mean() + 0.5 * ((targets - v) ** 2).mean() - 0.01 * entropy.mean()
    grads = torch.autograd.grad(loss, list(hand.parameters()))
    norm = math.sqrt(sum(float((g**2).sum()) for g in grads))
    scale = min(1.0, 0.1 / (norm + 1e-6))
    names = [name for name, _ in hand.named_parameters()]
    assert ("log_std" in names) != discrete  # the Gaussian's log-std is a learned parameter, updated too
    for name, g in zip(names, grads, strict=True):
        g = g * scale
        expected = before[name] - 7e-4 * g / (torch.sqrt(0.01 * g * g) + 1e-5)  # first RMSprop step, α = 0.99
        torch.testing.assert_close(after[name], expected, rtol=1e-5, atol=1e-6)
    assert any(not torch.equal(before[k], after[k]) for k in before)


def test_one_worker_is_deterministic():
    config = A3CConfig(workers=1, total_timesteps=600, test_episodes=2)
    a, b = config.run(5), config.run(5)
    assert a.episodes["return"].tolist() == b.episodes["return"].tolist()
    assert a.scalars["test_mean_return"] == b.scalars["test_mean_return"]


def test_two_asynchronous_workers_share_one_budget():
    result = A3CConfig(workers=2, total_timesteps=2_000, test_episodes=2).run(0)
    episodes = result.episodes
    assert set(episodes["worker"]) == {0, 1}
    assert episodes["env_steps"].is_monotonic_increasing
    assert 2_000 <= result.scalars["env_steps"] <= 2_000 + 2 * 5
    assert len(result.tables["test"]) == 2


def test_continuous_actions_run():
    result = A3CConfig(env_id="Pendulum-v1", workers=1, total_timesteps=400, test_episodes=1).run(0)
    assert len(result.episodes) == 2 and result.episodes["length"].tolist() == [200, 200]


def test_defaults_are_sb3_a2c_constructor_defaults_under_its_names():
    """One name per idea: the fields A3C shares with SB3's A2C (and pglab's SB3A2CConfig) carry SB3's names and
    SB3's defaults, read from ``A2C.__init__``; only the entropy bonus is Mnih et al.'s 0.01 (SB3: 0)."""
    sb3 = inspect.signature(A2C.__init__).parameters
    config = A3CConfig()
    for name in ("learning_rate", "n_steps", "gamma", "vf_coef", "max_grad_norm", "rms_prop_eps"):
        assert getattr(config, name) == sb3[name].default, name
    assert config.ent_coef == 0.01 and sb3["ent_coef"].default == 0.0


def test_run_records_the_load_average_at_its_start(monkeypatch):
    monkeypatch.setattr("pglab.algos.a3c.os.getloadavg", lambda: (1.25, 0.5, 0.25))
    result = A3CConfig(workers=1, total_timesteps=50, test_episodes=1).run(0)
    assert result.scalars["load_average_1min"] == 1.25


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("ent_coef", -0.1, "A3CConfig.ent_coef must be"),
        ("vf_coef", -1.0, "A3CConfig.vf_coef must be"),
        ("rms_prop_eps", 0.0, "A3CConfig.rms_prop_eps must be"),
        ("workers", 0, "A3CConfig.workers must be an int in"),
        ("n_steps", 0, "A3CConfig.n_steps must be an int >= 1"),
        ("gamma", 1.5, "A3CConfig.gamma must be in"),
        ("learning_rate", 0.0, "A3CConfig.learning_rate must be in"),
    ],
)
def test_bad_config_names_the_field(field, value, message):
    with pytest.raises(ValueError, match=message):
        A3CConfig(**{field: value})


@pytest.mark.slow
def test_asynchronous_workers_learn_cartpole():
    """40k steps (20-step segments) lift the last 20 episodes' mean far above a random policy's ≈ 22 steps."""
    result = A3CConfig(workers=2, total_timesteps=40_000, n_steps=20, test_episodes=5).run(0)
    assert result.episodes["return"].tail(20).mean() > 100
