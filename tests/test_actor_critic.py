"""One-step actor-critic: one transition's losses against a hand computation, the I schedule, truncation, learning."""

from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
import torch

from pglab.algos.actor_critic import ActorCriticConfig
from pglab.policies import CategoricalMLPPolicy, GaussianMLPPolicy, ValueMLP

torch.set_num_threads(1)

STATE, NEXT_STATE = np.array([0.01, -0.02, 0.03, 0.04]), np.array([0.5, 0.3, -0.2, 0.1])
SHORT_ENV = "pglab-test/CartPole5-v1"
if SHORT_ENV not in gym.registry:  # CartPole-v1 truncated after 5 steps
    gym.register(
        SHORT_ENV, entry_point="gymnasium.envs.classic_control.cartpole:CartPoleEnv", max_episode_steps=5
    )


def _layers(module):
    linears = [m for m in module.modules() if isinstance(m, torch.nn.Linear)]
    return [(m.weight.detach().numpy(), m.bias.detach().numpy()) for m in linears]


def _grads(module):
    linears = [m for m in module.modules() if isinstance(m, torch.nn.Linear)]
    return [(m.weight.grad.numpy(), m.bias.grad.numpy()) for m in linears]


def _forward(layers, x):
    (w1, b1), (w2, b2) = layers
    return w2 @ np.maximum(w1 @ x + b1, 0.0) + b2


def _hand_backprop(layers, x, grad_out):
    """Gradient of grad_out . out(x) for a one-hidden-layer ReLU MLP."""
    (w1, b1), (w2, _) = layers
    pre = w1 @ x + b1
    d_pre = (w2.T @ grad_out) * (pre > 0)
    return [(np.outer(d_pre, x), d_pre), (np.outer(grad_out, np.maximum(pre, 0.0)), grad_out)]


def _assert_grads(actual, expected):
    for (gw, gb), (ew, eb) in zip(actual, expected, strict=True):
        np.testing.assert_allclose(gw, ew, rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(gb, eb, rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize("terminal", [False, True])
@pytest.mark.parametrize("kind", ["categorical", "gaussian"])
def test_one_transition_matches_a_hand_computation(kind, terminal):
    config = ActorCriticConfig(gamma=0.9)
    rng = np.random.default_rng(0)
    if kind == "categorical":
        policy, action = CategoricalMLPPolicy(4, 2, (3,), "uniform", rng), 1
    else:
        policy, action = GaussianMLPPolicy(4, 1, (3,), "normal", 1.5, False, rng), np.array([0.7])
    value = ValueMLP(4, (5,), "uniform", rng)
    reward, discount = 1.0, 0.9**2
    distribution = policy(torch.as_tensor(STATE))
    log_prob = policy.log_prob_of(distribution, torch.as_tensor(action))
    values = value(torch.as_tensor(np.stack([STATE, NEXT_STATE])))
    value_loss, policy_loss = config.losses(log_prob, values, reward, terminal, discount)
    (value_loss + policy_loss).backward()

    value_layers, layers = _layers(value), _layers(policy)
    v, v_next = _forward(value_layers, STATE)[0], _forward(value_layers, NEXT_STATE)[0]
    target = reward + (0.0 if terminal else 0.9 * v_next)
    delta = target - v
    # critic: d/dw of I (target - v(S))^2 with the target fixed = 2 I (v(S) - target) grad v(S).
    _assert_grads(_grads(value), _hand_backprop(value_layers, STATE, np.array([2 * discount * (v - target)])))
    # actor: d/dtheta of -I delta log pi(A|S).
    out = _forward(layers, STATE)
    if kind == "categorical":
        probs = np.exp(out - out.max()) / np.exp(out - out.max()).sum()
        d_out = -discount * delta * (np.eye(2)[action] - probs)
    else:
        d_out = -discount * delta * (action - out) / 1.5**2
    _assert_grads(_grads(policy), _hand_backprop(layers, STATE, d_out))


@pytest.mark.parametrize("discount_updates", [True, False])
def test_the_update_factor_i_is_gamma_to_the_step_and_restarts_each_episode(monkeypatch, discount_updates):
    calls = []
    original = ActorCriticConfig.losses

    def recording(self, log_prob, values, reward, terminal, discount):
        calls.append((discount, terminal))
        return original(self, log_prob, values, reward, terminal, discount)

    monkeypatch.setattr(ActorCriticConfig, "losses", recording)
    config = ActorCriticConfig(env_id=SHORT_ENV, episodes=3, gamma=0.8, discount_updates=discount_updates)
    result = config.run(0)
    expected = []
    for length in result.episodes["length"]:
        expected += [0.8**t if discount_updates else 1.0 for t in range(length)]
    np.testing.assert_allclose([d for d, _ in calls], expected, rtol=1e-15)


@pytest.mark.parametrize("bootstrap", [False, True])
def test_truncation_is_terminal_only_without_bootstrapping(monkeypatch, bootstrap):
    flags = []
    original = ActorCriticConfig.losses

    def recording(self, log_prob, values, reward, terminal, discount):
        flags.append(terminal)
        return original(self, log_prob, values, reward, terminal, discount)

    monkeypatch.setattr(ActorCriticConfig, "losses", recording)
    result = ActorCriticConfig(
        env_id=SHORT_ENV, episodes=4, bootstrap_truncated=bootstrap, test_episodes=0
    ).run(1)
    assert (result.episodes["length"] == 5).all()  # CartPole never fails within 5 steps from near upright
    ends = np.cumsum(result.episodes["length"]) - 1
    assert [flags[i] for i in ends] == [not bootstrap] * 4
    assert not any(flag for i, flag in enumerate(flags) if i not in set(ends))


def test_same_seed_same_numbers():
    config = ActorCriticConfig(episodes=4, test_episodes=2, hidden_sizes=(16,), value_hidden_sizes=(16,))
    first, second = config.run(2), config.run(2)
    assert first.episodes.drop(columns="wall_s").equals(second.episodes.drop(columns="wall_s"))
    assert first.tables["test"].equals(second.tables["test"])
    gaussian = replace(config, env_id="pglab/ContinuousCartPole-v0", learn_sigma=True).run(2)
    assert list(gaussian.episodes.columns) == ["episode", "env_steps", "return", "length", "wall_s"]
    assert gaussian.scalars["final_sigma"] != config.sigma  # the log-std was learned


@pytest.mark.slow
def test_actor_critic_learns_cartpole_v1():
    env = gym.make("CartPole-v1")
    env.action_space.seed(0)
    lengths = []
    for i in range(50):
        env.reset(seed=10_000 + i)
        length, done = 0, False
        while not done:
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            length, done = length + 1, terminated or truncated
        lengths.append(length)
    config = ActorCriticConfig(
        episodes=150,
        hidden_sizes=(32,),
        value_hidden_sizes=(32,),
        learning_rate=3e-3,
        value_learning_rate=1e-2,
        discount_updates=False,
    )
    result = config.run(0)
    assert result.episodes["return"].iloc[-30:].mean() > 2.0 * np.mean(lengths)


@pytest.mark.parametrize(
    ("changes", "error", "match"),
    [
        ({"gamma": -0.1}, ValueError, r"ActorCriticConfig\.gamma must be in \[0, 1\], got -0\.1"),
        ({"learning_rate": 0}, ValueError, r"ActorCriticConfig\.learning_rate must be in \(0, inf\), got 0"),
        (
            {"value_learning_rate": "fast"},
            TypeError,
            r"ActorCriticConfig\.value_learning_rate must be a real number",
        ),
        ({"episodes": 0}, ValueError, r"ActorCriticConfig\.episodes must be an int >= 1, got 0"),
        (
            {"hidden_sizes": ()},
            ValueError,
            r"ActorCriticConfig\.hidden_sizes must be a non-empty tuple of ints >= 1, got \(\)",
        ),
        ({"discount_updates": "yes"}, TypeError, r"ActorCriticConfig\.discount_updates must be a bool"),
        ({"env_id": "Nope-v0"}, ValueError, r"ActorCriticConfig\.env_id must be a registered"),
        (
            {"env_id": "Blackjack-v1"},
            ValueError,
            r"ActorCriticConfig\.env_id='Blackjack-v1': the observation space",
        ),
        ({"init": "he"}, ValueError, r"ActorCriticConfig\.init must be one of"),
    ],
)
def test_bad_config_values_raise_clear_errors(changes, error, match):
    with pytest.raises(error, match=match):
        ActorCriticConfig(**changes)
