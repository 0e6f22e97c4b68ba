"""REINFORCE (single run): losses against hand-written gradients, baselines against quadrature, learning, errors."""

import math
import statistics
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
import torch

from pglab.algos.reinforce import ReinforceConfig, discounted_returns, standardize
from pglab.policies import CategoricalMLPPolicy, GaussianMLPPolicy, ValueMLP

torch.set_num_threads(1)

# A 3-step episode: observations, actions, rewards; gamma = 0.9.
OBS = np.array([[0.01, -0.02, 0.03, 0.04], [0.5, 0.3, -0.2, 0.1], [-0.4, 0.2, 0.6, -0.3]])
GAUSSIAN_ACTIONS = [np.array([0.8]), np.array([-1.7]), np.array([2.5])]
REWARDS = [1.0, 0.5, 2.0]
# Returns-to-go by hand: v2 = 2, v1 = 0.5 + 0.9 * 2 = 2.3, v0 = 1 + 0.9 * 2.3 = 3.07.
HAND_RETURNS = [3.07, 2.3, 2.0]


def _layers(module) -> list[tuple[np.ndarray, np.ndarray]]:
    linears = [m for m in module.modules() if isinstance(m, torch.nn.Linear)]
    return [(m.weight.detach().numpy(), m.bias.detach().numpy()) for m in linears]


def _grads(module) -> list[tuple[np.ndarray, np.ndarray]]:
    linears = [m for m in module.modules() if isinstance(m, torch.nn.Linear)]
    return [(m.weight.grad.numpy(), m.bias.grad.numpy()) for m in linears]


def _hand_backprop(layers, obs, grad_out):
    """Gradient of sum_t grad_out[t] . out(obs[t]) for a one-hidden-layer ReLU MLP, written out step by step."""
    (w1, b1), (w2, b2) = layers
    g = [np.zeros_like(w1), np.zeros_like(b1), np.zeros_like(w2), np.zeros_like(b2)]
    for x, d_out in zip(obs, grad_out, strict=True):
        pre = w1 @ x + b1
        hidden = np.maximum(pre, 0.0)
        g[2] += np.outer(d_out, hidden)
        g[3] += d_out
        d_pre = (w2.T @ d_out) * (pre > 0)
        g[0] += np.outer(d_pre, x)
        g[1] += d_pre
    return [(g[0], g[1]), (g[2], g[3])]


def _forward(layers, x):
    (w1, b1), (w2, b2) = layers
    return w2 @ np.maximum(w1 @ x + b1, 0.0) + b2


def _assert_grads(actual, expected):
    for (gw, gb), (ew, eb) in zip(actual, expected, strict=True):
        np.testing.assert_allclose(gw, ew, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(gb, eb, rtol=1e-10, atol=1e-12)


def test_returns_and_standardized_weights_match_a_hand_computation():
    np.testing.assert_allclose(discounted_returns(REWARDS, 0.9), HAND_RETURNS, rtol=1e-15)
    mean, std = statistics.fmean(HAND_RETURNS), statistics.pstdev(HAND_RETURNS)  # eq. 2, population std
    expected = [(v - mean) / (std + 1e-8) for v in HAND_RETURNS]
    np.testing.assert_allclose(standardize(np.array(HAND_RETURNS), 1e-8), expected, rtol=1e-12)


@pytest.mark.parametrize(
    ("baseline", "learn_sigma"),
    [("none", False), ("constant", False), ("standardized", False), ("none", True), ("constant", True)],
)
def test_gaussian_policy_gradient_matches_hand_computation(baseline, learn_sigma):
    config = ReinforceConfig(
        gamma=0.9, baseline=baseline, baseline_value=2.5, sigma=1.3, learn_sigma=learn_sigma
    )
    policy = GaussianMLPPolicy(4, 1, (3,), "normal", 1.3, learn_sigma, np.random.default_rng(0))
    loss, value_loss = config.losses(policy, None, OBS, GAUSSIAN_ACTIONS, REWARDS)
    assert value_loss is None
    loss.backward()

    returns = np.array(HAND_RETURNS)
    weights = {
        "none": returns,
        "constant": returns - 2.5,
        "standardized": (returns - statistics.fmean(HAND_RETURNS)) / (statistics.pstdev(HAND_RETURNS) + 1e-8),
    }[baseline]
    layers, sigma, horizon = _layers(policy), 1.3, len(OBS)
    means = np.array([_forward(layers, x) for x in OBS])
    actions = np.array(GAUSSIAN_ACTIONS)
    # loss = -(1/T) sum_t w_t log N(a_t; mu_t, sigma^2): d/dmu_t = -(w_t / T) (a_t - mu_t) / sigma^2.
    grad_mean = -(weights[:, None] / horizon) * (actions - means) / sigma**2
    _assert_grads(_grads(policy), _hand_backprop(layers, OBS, grad_mean))
    if learn_sigma:  # d/d log sigma = -(1/T) sum_t w_t ((a_t - mu_t)^2 / sigma^2 - 1)
        expected = -np.sum(weights[:, None] * ((actions - means) ** 2 / sigma**2 - 1.0)) / horizon
        np.testing.assert_allclose(policy.log_std.grad.numpy(), [expected], rtol=1e-10)


def test_learned_baseline_gradients_match_hand_computation():
    config = ReinforceConfig(gamma=0.9, baseline="learned", sigma=1.3)
    rng = np.random.default_rng(1)
    policy = GaussianMLPPolicy(4, 1, (3,), "normal", 1.3, False, rng)
    value = ValueMLP(4, (5,), "uniform", rng)
    loss, value_loss = config.losses(policy, value, OBS, GAUSSIAN_ACTIONS, REWARDS)
    (loss + value_loss).backward()  # disjoint parameters: each gets its own loss's gradient

    returns, horizon = np.array(HAND_RETURNS), len(OBS)
    value_layers = _layers(value)
    values = np.array([_forward(value_layers, x)[0] for x in OBS])
    # value_loss = mean_t (V_t - v_t)^2; the policy weight v_t - V_t is not differentiated.
    _assert_grads(
        _grads(value), _hand_backprop(value_layers, OBS, (2.0 * (values - returns) / horizon)[:, None])
    )
    layers = _layers(policy)
    means = np.array([_forward(layers, x) for x in OBS])
    grad_mean = -((returns - values)[:, None] / horizon) * (np.array(GAUSSIAN_ACTIONS) - means) / 1.3**2
    _assert_grads(_grads(policy), _hand_backprop(layers, OBS, grad_mean))


def test_categorical_policy_gradient_matches_hand_computation():
    config = ReinforceConfig(env_id="CartPole-v1", gamma=0.9, baseline="constant", baseline_value=1.0)
    policy = CategoricalMLPPolicy(4, 2, (3,), "uniform", np.random.default_rng(2))
    actions = [0, 1, 1]
    loss, _ = config.losses(policy, None, OBS, actions, REWARDS)
    loss.backward()
    layers, horizon = _layers(policy), len(OBS)
    grad_logits = []
    for x, action, w in zip(OBS, actions, np.array(HAND_RETURNS) - 1.0, strict=True):
        logits = _forward(layers, x)
        probs = np.exp(logits - logits.max()) / np.exp(logits - logits.max()).sum()
        grad_logits.append(-(w / horizon) * (np.eye(2)[action] - probs))  # d(-log softmax_a)/dz = p - onehot
    _assert_grads(_grads(policy), _hand_backprop(layers, OBS, grad_logits))


def test_baselines_leave_the_expected_gradient_unchanged_on_a_gaussian_bandit():
    """One-step episodes a ~ N(mu(s), sigma^2) at a fixed s, reward r(a) = 50 - (a - 0.7)^2 (an offset like a cart-pole return).

    The expectation over a is computed by Gauss-Hermite quadrature, exact here (polynomial integrand), so the
    constant and state-value baselines must give the no-baseline expected gradient to rounding, which must be
    -d/dtheta E[r] = 2 (mu - 0.7) d mu / d theta. A baseline near E[r] must also lower the variance.
    """
    rng = np.random.default_rng(3)
    sigma, state = 1.3, OBS[1]
    policy = GaussianMLPPolicy(4, 1, (8,), "normal", sigma, False, rng)
    value = ValueMLP(4, (8,), "uniform", rng)
    mu = float(policy.act_deterministic(state)[0])
    nodes, node_weights = np.polynomial.hermite.hermgauss(40)

    def reward(a: float) -> float:
        return 50.0 - (a - 0.7) ** 2

    def moments(config):
        mean, second = 0.0, 0.0
        for x, weight in zip(nodes, node_weights, strict=True):
            a = mu + math.sqrt(2.0) * sigma * x
            policy.zero_grad()
            loss, _ = config.losses(policy, value, [state], [np.array([a])], [reward(a)])
            loss.backward()
            grad = torch.cat([p.grad.flatten() for p in policy.parameters()]).numpy()
            mean = mean + weight / math.sqrt(math.pi) * grad
            second += weight / math.sqrt(math.pi) * float(grad @ grad)
        return mean, second

    plain = ReinforceConfig(sigma=sigma)
    expected_plain, second_plain = moments(plain)
    policy.zero_grad()
    mean_out = policy.mean_net(torch.as_tensor(state))
    mean_out.backward()
    d_mu = torch.cat([p.grad.flatten() for p in policy.parameters()]).numpy()
    np.testing.assert_allclose(expected_plain, 2.0 * (mu - 0.7) * d_mu, rtol=1e-9, atol=1e-12)

    expected_reward = 50.0 - ((mu - 0.7) ** 2 + sigma**2)
    for config in (
        replace(plain, baseline="constant", baseline_value=20.0),
        replace(plain, baseline="constant", baseline_value=80.0),
        replace(plain, baseline="constant", baseline_value=expected_reward),
        replace(plain, baseline="learned"),
    ):
        expected, _ = moments(config)
        np.testing.assert_allclose(expected, expected_plain, rtol=1e-9, atol=1e-12)
    _, second_centered = moments(replace(plain, baseline="constant", baseline_value=expected_reward))
    assert second_centered < 0.1 * second_plain


def _random_policy_mean_return(env_id: str, episodes: int = 100) -> float:
    env = gym.make(env_id)
    env.action_space.seed(123)
    total = 0
    for i in range(episodes):
        env.reset(seed=10_000 + i)
        done = False
        while not done:
            _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            total += reward
            done = terminated or truncated
    return total / episodes


def test_learned_baseline_learns_the_continuous_cartpole():
    random_mean = _random_policy_mean_return("pglab/ContinuousCartPole-v0")
    result = ReinforceConfig(episodes=250, baseline="learned", test_episodes=10).run(0)
    assert result.episodes["return"].iloc[:50].mean() < 1.5 * random_mean  # it starts near random...
    assert result.episodes["return"].iloc[-100:].mean() > 1.5 * random_mean  # ...and learns
    assert result.scalars["test_mean_return"] > 2.5 * random_mean


def test_categorical_reinforce_learns_cartpole_v1():
    random_mean = _random_policy_mean_return("CartPole-v1")
    config = ReinforceConfig(
        env_id="CartPole-v1", init="uniform", learning_rate=3e-3, episodes=200, test_episodes=10
    )
    result = config.run(0)
    assert result.episodes["return"].iloc[-50:].mean() > 2.0 * random_mean


def test_same_seed_same_numbers_and_the_result_tables():
    config = ReinforceConfig(episodes=25, baseline="standardized", learn_sigma=True, test_episodes=5)
    first, second, other = config.run(4), config.run(4), config.run(5)
    assert first.episodes.drop(columns="wall_s").equals(second.episodes.drop(columns="wall_s"))
    assert first.tables["test"].equals(second.tables["test"])
    assert first.scalars["final_sigma"] == second.scalars["final_sigma"]
    assert not np.array_equal(first.episodes["return"], other.episodes["return"])
    assert list(first.episodes.columns) == ["episode", "env_steps", "return", "length", "wall_s"]
    assert len(first.episodes) == 25 and len(first.tables["test"]) == 5
    assert (first.episodes["return"] == first.episodes["length"]).all()  # +1 per step
    assert first.episodes["env_steps"].iloc[-1] == first.episodes["length"].sum()


@pytest.mark.parametrize(
    ("changes", "error", "match"),
    [
        ({"gamma": 1.5}, ValueError, r"ReinforceConfig\.gamma must be in \[0, 1\], got 1\.5"),
        ({"episodes": 0}, ValueError, r"ReinforceConfig\.episodes must be an int >= 1, got 0"),
        ({"episodes": 2.5}, TypeError, r"ReinforceConfig\.episodes must be an int"),
        (
            {"learning_rate": 0.0},
            ValueError,
            r"ReinforceConfig\.learning_rate must be in \(0, inf\), got 0\.0",
        ),
        (
            {"learning_rate": float("nan")},
            ValueError,
            r"ReinforceConfig\.learning_rate must be a finite number in \(0, inf\), got nan",
        ),
        (
            {"baseline": "mean"},
            ValueError,
            r"ReinforceConfig\.baseline must be one of .*'learned'.*got 'mean'",
        ),
        ({"sigma": -1.0}, ValueError, r"ReinforceConfig\.sigma must be in \(0, inf\), got -1\.0"),
        (
            {"hidden_sizes": (64, 0)},
            ValueError,
            r"ReinforceConfig\.hidden_sizes must be a non-empty tuple of ints >= 1, got \(64, 0\)",
        ),
        ({"hidden_sizes": [64]}, TypeError, r"ReinforceConfig\.hidden_sizes must be a non-empty tuple"),
        ({"init": "xavier"}, ValueError, r"ReinforceConfig\.init must be one of"),
        ({"learn_sigma": 1}, TypeError, r"ReinforceConfig\.learn_sigma must be a bool"),
        ({"env_id": "NoSuchEnv-v9"}, ValueError, r"ReinforceConfig\.env_id must be a registered"),
        ({"test_episodes": -1}, ValueError, r"ReinforceConfig\.test_episodes must be an int >= 0, got -1"),
        ({"baseline_value": "20"}, TypeError, r"ReinforceConfig\.baseline_value must be a real number"),
    ],
)
def test_bad_config_values_raise_clear_errors(changes, error, match):
    with pytest.raises(error, match=match):
        ReinforceConfig(**changes)


def test_bad_seed_raises():
    with pytest.raises(ValueError, match="seed must be a non-negative int"):
        ReinforceConfig(episodes=1).run(-1)
