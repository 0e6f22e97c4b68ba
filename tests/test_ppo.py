"""pglab's numpy PPO against hand computations, torch autograd / torch.distributions and Stable-Baselines3."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer

from pglab.algos.common.gae import compute_gae
from pglab.algos.ppo import (
    ActorCritic,
    Adam,
    PPOConfig,
    Rollout,
    SyncEnvs,
    clip_grad_norm,
    clipped_surrogate,
    collect_rollout,
    orthogonal,
    ppo_loss_and_grad,
    ppo_update,
)

torch.set_num_threads(1)
CONTINUOUS_CARTPOLE = "pglab/ContinuousCartPole-v0"


# ---------------------------------------------------------------------------------------------------------
# GAE


def test_gae_by_hand_with_truncation_and_termination():
    # one env, 5 steps: a time limit at t=2 (bootstrapped from the final observation's value 0.9),
    # a failure at t=4 (not bootstrapped); γ = 0.9, λ = 0.8, so γλ = 0.72.
    rewards = np.ones((5, 1))
    values = np.array([[0.5], [0.4], [0.3], [0.6], [0.2]])
    next_values = np.array([[0.4], [0.3], [0.9], [0.2], [123.0]])  # 123 must be ignored (terminated)
    terminated = np.array([[0], [0], [0], [0], [1]], bool)
    truncated = np.array([[0], [0], [1], [0], [0]], bool)
    adv, ret = compute_gae(
        rewards, values, next_values, terminated, terminated | truncated, gamma=0.9, gae_lambda=0.8
    )
    # δ0 = 1 + .9·.4 - .5 = .86; δ1 = 1 + .9·.3 - .4 = .87; δ2 = 1 + .9·.9 - .3 = 1.51; δ3 = 1 + .9·.2 - .6 = .58;
    # δ4 = 1 - .2 = .8.  A4 = .8; A3 = .58 + .72·.8 = 1.156; A2 = 1.51 (chain cut by the time limit);
    # A1 = .87 + .72·1.51 = 1.9572; A0 = .86 + .72·1.9572 = 2.269184.
    expected = np.array([2.269184, 1.9572, 1.51, 1.156, 0.8])
    np.testing.assert_allclose(adv[:, 0], expected, rtol=1e-12)
    np.testing.assert_allclose(ret[:, 0], expected + values[:, 0], rtol=1e-12)


def test_gae_lambda_one_is_the_bootstrapped_discounted_return():
    # no episode end: with λ = 1 the return is Σ γ^k r_{t+k} + γ^(T-t) V(s_T), whatever the values are
    rng = np.random.default_rng(0)
    rewards, values = rng.normal(size=(6, 2)), rng.normal(size=(6, 2))
    last = rng.normal(size=2)
    next_values = np.concatenate([values[1:], last[None]])
    no_end = np.zeros((6, 2), bool)
    _, ret = compute_gae(rewards, values, next_values, no_end, no_end, gamma=0.95, gae_lambda=1.0)
    for t in range(6):
        expected = sum(0.95**k * rewards[t + k] for k in range(6 - t)) + 0.95 ** (6 - t) * last
        np.testing.assert_allclose(ret[t], expected, rtol=1e-10)


def test_gae_matches_sb3_rollout_buffer():
    """SB3 bootstraps a time limit by adding γ V(final obs) to the reward; pglab passes the value explicitly."""
    T, n, gamma, lam = 12, 3, 0.97, 0.9
    rng = np.random.default_rng(1)
    rewards = rng.normal(size=(T, n)).astype(np.float32)
    values = rng.normal(size=(T, n)).astype(np.float32)
    last_values = rng.normal(size=n).astype(np.float32)
    final_values = rng.normal(size=(T, n)).astype(np.float32)
    done = rng.random((T, n)) < 0.3
    truncated = done & (rng.random((T, n)) < 0.5)
    terminated = done & ~truncated
    next_values = np.concatenate([values[1:], last_values[None]])
    next_values = np.where(truncated, final_values, next_values)
    next_values = np.where(terminated, 99.0, next_values).astype(np.float32)  # ignored
    adv, ret = compute_gae(rewards, values, next_values, terminated, terminated | truncated, gamma, lam)

    space = gym.spaces.Box(-1, 1, (1,), np.float32)
    buffer = RolloutBuffer(T, space, space, device="cpu", gae_lambda=lam, gamma=gamma, n_envs=n)
    for t in range(T):
        buffer.add(
            np.zeros((n, 1), np.float32),
            np.zeros((n, 1), np.float32),
            rewards[t] + gamma * final_values[t] * truncated[t],
            done[t - 1] if t else np.ones(n, bool),
            torch.as_tensor(values[t]),
            torch.zeros(n),
        )
    buffer.compute_returns_and_advantage(torch.as_tensor(last_values), done[-1])
    np.testing.assert_allclose(adv, buffer.advantages, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(ret, buffer.returns, rtol=1e-5, atol=1e-5)


# ---------------------------------------------------------------------------------------------------------
# Clipped surrogate, distributions and gradients


def test_clipped_surrogate_by_hand():
    eps = 0.2
    advantages = np.array([1.0, 1.0, -1.0, -1.0, 2.0, -1.0, 1.0])
    ratio = np.array([1.5, 0.9, 0.5, 1.1, 1.0, 1.5, 0.5])
    loss, g_ratio = clipped_surrogate(ratio, advantages, eps)
    # min(rA, clip(r)A) per sample, and its slope in r (0 where the clipped term is the smaller one):
    #   A=1, r=1.5: min(1.5, 1.2) = 1.2, slope 0    A=1, r=0.9: 0.9, slope 1
    #   A=-1, r=0.5: min(-0.5, -0.8) = -0.8, 0       A=-1, r=1.1: -1.1, slope -1
    #   A=2, r=1: 2, slope 2                         A=-1, r=1.5: min(-1.5, -1.2) = -1.5, slope -1 (pessimistic)
    #   A=1, r=0.5: min(0.5, 0.8) = 0.5, slope 1
    objective = np.array([1.2, 0.9, -0.8, -1.1, 2.0, -1.5, 0.5])
    slope = np.array([0.0, 1.0, 0.0, -1.0, 2.0, -1.0, 1.0])
    assert loss == pytest.approx(-objective.mean(), abs=1e-12)
    np.testing.assert_allclose(g_ratio, -slope / len(ratio), atol=1e-12)

    r = torch.tensor(ratio, requires_grad=True)
    a = torch.tensor(advantages)
    torch_loss = -torch.min(a * r, a * torch.clamp(r, 1 - eps, 1 + eps)).mean()  # SB3's expression
    torch_loss.backward()
    assert loss == pytest.approx(torch_loss.item(), abs=1e-12)
    np.testing.assert_allclose(g_ratio, r.grad.numpy(), atol=1e-12)


def discrete_ac(seed=0, obs_dim=4, n=3):
    return ActorCritic(obs_dim, gym.spaces.Discrete(n), (16, 8), 0.0, np.random.default_rng(seed))


def gaussian_ac(seed=0, obs_dim=4, d=2, log_std_init=-0.3):
    space = gym.spaces.Box(-1.0, 1.0, (d,), np.float32)
    return ActorCritic(obs_dim, space, (16, 8), log_std_init, np.random.default_rng(seed))


def test_categorical_log_prob_and_entropy_match_torch():
    ac = discrete_ac()
    rng = np.random.default_rng(2)
    logits = (5 * rng.normal(size=(50, 3))).astype(np.float32)
    actions = rng.integers(0, 3, 50)
    log_prob, entropy, _ = ac.head.log_prob_entropy(logits, actions)
    dist = torch.distributions.Categorical(logits=torch.as_tensor(logits))
    np.testing.assert_allclose(log_prob, dist.log_prob(torch.as_tensor(actions)).numpy(), atol=1e-5)
    np.testing.assert_allclose(entropy, dist.entropy().numpy(), atol=1e-5)


def test_gaussian_log_prob_and_entropy_match_torch_and_closed_form():
    ac = gaussian_ac(log_std_init=-0.3)
    rng = np.random.default_rng(3)
    mean = rng.normal(size=(50, 2)).astype(np.float32)
    actions = (mean + 3 * rng.normal(size=(50, 2))).astype(
        np.float32
    )  # beyond the Box: log-prob of unclipped
    log_prob, entropy, _ = ac.head.log_prob_entropy(mean, actions)
    dist = torch.distributions.Normal(torch.as_tensor(mean), math.exp(-0.3))
    np.testing.assert_allclose(log_prob, dist.log_prob(torch.as_tensor(actions)).sum(1).numpy(), atol=1e-5)
    closed_form = 2 * 0.5 * math.log(2 * math.pi * math.e * math.exp(-0.3) ** 2)  # Σ_d ½ log(2πe σ²)
    np.testing.assert_allclose(entropy, closed_form, atol=1e-5)


def test_sampling_follows_the_distribution():
    rng = np.random.default_rng(4)
    ac = discrete_ac()
    logits = np.array([[0.5, -1.0, 2.0]], np.float32)
    n = 100_000
    noise = ac.head.noise(rng, (n, 1))
    actions = np.array([ac.head.sample(logits, noise[i])[0] for i in range(0, n)])
    p = np.exp(logits[0]) / np.exp(logits[0]).sum()
    freq = np.bincount(actions, minlength=3) / n
    np.testing.assert_allclose(freq, p, atol=5 * np.sqrt(p * (1 - p) / n).max())

    g = gaussian_ac(log_std_init=-0.3)
    draws = g.head.sample(np.zeros((n, 2), np.float32), g.head.noise(rng, (n,)))
    np.testing.assert_allclose(draws.std(0), math.exp(-0.3), rtol=0.02)
    np.testing.assert_allclose(draws.mean(0), 0.0, atol=0.02)
    assert np.abs(draws).max() > 1.0  # unbounded samples; only the env sees them clipped
    assert np.abs(g.head.to_env(draws)).max() <= 1.0


def test_orthogonal_init_has_orthonormal_rows_or_columns():
    rng = np.random.default_rng(5)
    tall, wide = orthogonal(64, 8, 2.0, rng), orthogonal(4, 64, math.sqrt(2), rng)
    np.testing.assert_allclose(tall.T @ tall, 4.0 * np.eye(8), atol=1e-10)
    np.testing.assert_allclose(wide @ wide.T, 2.0 * np.eye(4), atol=1e-10)


class TorchActorCritic(torch.nn.Module):
    """The same network in torch, built from pglab's weights, with SB3's PPO loss (the autograd oracle)."""

    def __init__(self, ac: ActorCritic):
        super().__init__()
        to = lambda a: torch.nn.Parameter(torch.tensor(np.array(a)))  # noqa: E731
        self.pi = torch.nn.ParameterList(
            [to(p) for W, b in zip(ac.pi.W, ac.pi.b, strict=True) for p in (W, b)]
        )
        self.vf = torch.nn.ParameterList(
            [to(p) for W, b in zip(ac.vf.W, ac.vf.b, strict=True) for p in (W, b)]
        )
        self.log_std = to(ac.head.log_std) if hasattr(ac.head, "log_std") else None

    @staticmethod
    def mlp(params, x):
        *hidden, W, b = params
        for Wh, bh in zip(hidden[0::2], hidden[1::2], strict=True):
            x = torch.tanh(x @ Wh + bh)
        return x @ W + b

    def loss(self, obs, actions, old_log_prob, advantages, returns, cfg):
        out, values = self.mlp(self.pi, obs), self.mlp(self.vf, obs)[:, 0]
        if self.log_std is None:
            dist = torch.distributions.Categorical(logits=out)
            log_prob, entropy = dist.log_prob(actions), dist.entropy()
        else:
            dist = torch.distributions.Normal(out, self.log_std.exp())
            log_prob, entropy = dist.log_prob(actions).sum(1), dist.entropy().sum(1)
        advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
        ratio = torch.exp(log_prob - old_log_prob)
        policy_loss = -torch.min(advantages * ratio, advantages * torch.clamp(ratio, 0.8, 1.2)).mean()
        value_loss = torch.nn.functional.mse_loss(returns, values)
        return policy_loss - cfg.ent_coef * entropy.mean() + cfg.vf_coef * value_loss

    def flat_grad(self):
        params = [*self.pi, *self.vf, *([self.log_std] if self.log_std is not None else [])]
        return torch.cat([p.grad.flatten() for p in params]).numpy()


@pytest.mark.parametrize("make_ac", [discrete_ac, gaussian_ac], ids=["categorical", "gaussian"])
def test_loss_and_gradient_match_torch_autograd(make_ac):
    ac = make_ac()
    ac.params += 0.3 * np.random.default_rng(6).normal(size=ac.params.shape).astype(np.float32)  # leave init
    rng = np.random.default_rng(7)
    B = 32
    obs = rng.normal(size=(B, 4)).astype(np.float32)
    if isinstance(ac.head, type(discrete_ac().head)):
        actions = rng.integers(0, 3, B)
    else:
        actions = rng.normal(size=(B, 2)).astype(np.float32) * 2
    # old log-probs spread around the current ones, so that some ratios are clipped on both sides
    log_prob_now = ac.head.log_prob_entropy(ac.pi.forward(obs)[0], actions)[0]
    old_log_prob = (log_prob_now + rng.normal(scale=0.3, size=B)).astype(np.float32)
    advantages, returns = rng.normal(size=B).astype(np.float32), rng.normal(size=B).astype(np.float32)
    cfg = PPOConfig(env_id="CartPole-v1", ent_coef=0.05, clip_range=0.2, vf_coef=0.5)
    stats = ppo_loss_and_grad(ac, obs, actions, old_log_prob, advantages, returns, cfg)

    oracle = TorchActorCritic(ac)
    loss = oracle.loss(*map(torch.as_tensor, (obs, actions, old_log_prob, advantages, returns)), cfg)
    loss.backward()
    assert 0 < stats["clip_fraction"] < 1
    assert stats["loss"] == pytest.approx(loss.item(), rel=1e-5)
    np.testing.assert_allclose(ac.grad, oracle.flat_grad(), rtol=1e-4, atol=1e-6)


def test_adam_and_gradient_clipping_match_torch():
    rng = np.random.default_rng(8)
    params = rng.normal(size=50).astype(np.float32)
    theta = torch.nn.Parameter(torch.tensor(params))
    torch_opt = torch.optim.Adam([theta], lr=3e-4, eps=1e-5)
    opt = Adam(params, lr=3e-4, eps=1e-5)
    for step in range(20):
        grad = (rng.normal(size=50) * (10 if step % 2 else 0.01)).astype(np.float32)  # clipped on odd steps
        theta.grad = torch.tensor(grad)
        torch_norm = torch.nn.utils.clip_grad_norm_([theta], 0.5).item()
        assert clip_grad_norm(grad, 0.5) == pytest.approx(torch_norm, rel=1e-5)
        np.testing.assert_allclose(grad, theta.grad.numpy(), rtol=1e-6)
        torch_opt.step()
        opt.step(grad)
    np.testing.assert_allclose(params, theta.detach().numpy(), rtol=1e-5, atol=1e-7)


# ---------------------------------------------------------------------------------------------------------
# One full update against SB3's PPO.train on the same rollout


def load_sb3_weights(ac: ActorCritic, policy) -> None:
    linear = lambda seq: [m for m in seq if isinstance(m, torch.nn.Linear)]  # noqa: E731
    pi_layers = linear(policy.mlp_extractor.policy_net) + [policy.action_net]
    vf_layers = linear(policy.mlp_extractor.value_net) + [policy.value_net]
    for net, layers in ((ac.pi, pi_layers), (ac.vf, vf_layers)):
        for W, b, layer in zip(net.W, net.b, layers, strict=True):
            W[...] = layer.weight.detach().numpy().T
            b[...] = layer.bias.detach().numpy()
    if hasattr(policy, "log_std"):
        ac.head.log_std[...] = policy.log_std.detach().numpy()


@pytest.mark.parametrize("env_id", ["CartPole-v1", "Pendulum-v1"])
def test_update_matches_sb3_train(env_id):
    n_steps, seed = 256, 3
    model = PPO("MlpPolicy", env_id, n_steps=n_steps, batch_size=64, n_epochs=2, seed=seed, device="cpu")
    _, callback = model._setup_learn(n_steps, callback=None)
    callback.on_training_start(locals(), globals())
    model.collect_rollouts(model.env, callback, model.rollout_buffer, n_rollout_steps=n_steps)
    buf = model.rollout_buffer
    batch = {
        "obs": buf.observations.reshape(n_steps, -1).copy(),
        "actions": buf.actions.reshape(n_steps, -1).copy(),
        "log_prob": buf.log_probs.reshape(-1).copy(),
        "advantages": buf.advantages.reshape(-1).copy(),
        "returns": buf.returns.reshape(-1).copy(),
    }
    space = model.action_space
    if isinstance(space, gym.spaces.Discrete):
        batch["actions"] = batch["actions"][:, 0].astype(np.int64)
    ac = ActorCritic(batch["obs"].shape[1], space, (64, 64), 0.0, np.random.default_rng(0))
    load_sb3_weights(ac, model.policy)
    before = ac.params.copy()

    np.random.seed(11)  # SB3 shuffles with np.random.permutation; pglab draws from the rng it is given
    model.train()
    cfg = PPOConfig(env_id=env_id, n_steps=n_steps, batch_size=64, n_epochs=2)
    ppo_update(ac, Adam(ac.params, cfg.learning_rate, cfg.adam_eps), batch, cfg, np.random.RandomState(11))

    sb3_after = ActorCritic(batch["obs"].shape[1], space, (64, 64), 0.0, np.random.default_rng(0))
    load_sb3_weights(sb3_after, model.policy)
    moved = np.abs(sb3_after.params - before).max()
    assert moved > 1e-3  # the update did something (another shuffle alone would differ by ~moved / 2)
    np.testing.assert_allclose(ac.params, sb3_after.params, atol=1e-3 * moved)


# ---------------------------------------------------------------------------------------------------------
# Environments and rollouts


def test_sync_envs_match_gymnasium_with_autoreset_and_final_observations():
    kwargs = (("max_episode_steps", 8),)
    envs = SyncEnvs("CartPole-v1", kwargs, n=2, seed=3)
    refs = [gym.make("CartPole-v1", max_episode_steps=8) for _ in range(2)]
    ref_obs = [ref.reset(seed=3 + i)[0] for i, ref in enumerate(refs)]
    rng = np.random.default_rng(9)
    rewards, term, trunc = np.zeros(2, np.float32), np.zeros(2, bool), np.zeros(2, bool)
    ref_returns, ref_ret, n_truncated = [], [0.0, 0.0], 0
    for _ in range(60):
        np.testing.assert_allclose(envs.obs, np.stack(ref_obs))
        actions = rng.integers(0, 2, 2)
        finals = dict(envs.step(actions, rewards, term, trunc))
        for i, ref in enumerate(refs):
            obs, r, te, tr, _ = ref.step(int(actions[i]))
            ref_ret[i] += r
            assert (rewards[i], term[i], trunc[i]) == (r, te, tr and not te)
            if tr and not te:
                np.testing.assert_allclose(finals[i], obs)
                n_truncated += 1
            else:
                assert i not in finals
            if te or tr:
                ref_returns.append(ref_ret[i])
                ref_ret[i] = 0.0
                obs, _ = ref.reset()
            ref_obs[i] = obs
    assert n_truncated > 0
    assert sorted(envs.log["return"]) == sorted(ref_returns)


def test_rollout_bootstraps_the_final_observation_of_truncated_episodes():
    ac = discrete_ac(obs_dim=4, n=2)
    envs = SyncEnvs("CartPole-v1", (("max_episode_steps", 5),), n=1, seed=0)
    buf = Rollout.empty(12, 1, 4, gym.spaces.Discrete(2))
    collect_rollout(ac, envs, buf, np.random.default_rng(0))
    # replay the same actions on an independent env to get every s_{t+1} (final observations before reset)
    ref = gym.make("CartPole-v1", max_episode_steps=5)
    obs, _ = ref.reset(seed=0)
    next_obs, ended = [], []
    for t in range(12):
        np.testing.assert_allclose(buf.obs[t, 0], obs)
        obs, _, te, tr, _ = ref.step(int(buf.actions[t, 0]))
        next_obs.append(obs)
        ended.append(te)
        if te or tr:
            obs, _ = ref.reset()
    assert buf.truncated.sum() == 2 and not buf.terminated.any()  # 5-step limit hit at t = 4 and 9
    np.testing.assert_allclose(buf.values[:, 0], ac.value(buf.obs[:, 0]), rtol=1e-6)
    np.testing.assert_allclose(
        buf.next_values[:, 0], ac.value(np.stack(next_obs).astype(np.float32)), rtol=1e-6
    )


# ---------------------------------------------------------------------------------------------------------
# Training runs: determinism, learning, validation


SMALL = dict(
    env_id="CartPole-v1", n_steps=128, batch_size=32, n_epochs=2, total_timesteps=512, test_episodes=3
)


def test_same_seed_same_run_and_different_seed_different_run():
    a, b, c = PPOConfig(**SMALL).run(0), PPOConfig(**SMALL).run(0), PPOConfig(**SMALL).run(1)
    cols = ["episode", "env_steps", "return", "length"]
    assert a.episodes[cols].equals(b.episodes[cols])
    assert a.tables["test"].equals(b.tables["test"])
    assert a.tables["updates"].equals(b.tables["updates"])
    assert not a.episodes[cols].equals(c.episodes[cols])
    assert a.scalars["env_steps"] == 512 and a.episodes["env_steps"].iloc[-1] <= 512
    assert set(a.scalars) >= {"test_mean_return", "test_std_return", "train_wall_s", "s_per_env_step"}


def test_several_envs_log_global_env_steps():
    cfg = PPOConfig(**{**SMALL, "n_envs": 3, "n_steps": 64})  # 3 rollouts of 3 x 64 steps
    a, b = cfg.run(2), cfg.run(2)
    assert a.episodes[["return", "length", "env_steps"]].equals(b.episodes[["return", "length", "env_steps"]])
    steps = a.episodes["env_steps"]
    assert steps.is_monotonic_increasing and steps.iloc[-1] <= a.scalars["env_steps"] == 3 * 3 * 64
    assert a.episodes["length"].sum() <= a.scalars["env_steps"]
    assert len(a.tables["updates"]) == 3


def test_learns_cartpole():
    result = PPOConfig(env_id="CartPole-v1", total_timesteps=16_384, test_episodes=5).run(0)
    first, last = result.episodes["return"].head(20).mean(), result.episodes["return"].tail(10).mean()
    assert last > 3 * first and last > 100, (first, last)


def test_runs_with_an_unbounded_action_space():
    cfg = PPOConfig(
        env_kwargs=(("action_bound", None),), n_steps=64, batch_size=32, total_timesteps=128, test_episodes=2
    )
    result = cfg.run(0)
    assert len(result.episodes) > 0 and np.isfinite(result.scalars["test_mean_return"])


@pytest.mark.parametrize(
    "field, value, error",
    [
        ("gamma", 1.5, ValueError),
        ("gae_lambda", -0.1, ValueError),
        ("learning_rate", 0.0, ValueError),
        ("clip_range", float("nan"), ValueError),
        ("n_steps", 0, ValueError),
        ("batch_size", 1, ValueError),  # advantage normalisation needs 2 samples
        ("batch_size", 129, ValueError),  # larger than one rollout (n_steps 128 x 1 env)
        ("n_epochs", 2.5, TypeError),
        ("total_timesteps", True, TypeError),
        ("hidden_sizes", (64, 0), ValueError),
        ("env_kwargs", {"max_episode_steps": 5}, TypeError),
        ("env_id", "NoSuchEnv-v0", ValueError),
        ("env_id", 7, TypeError),
    ],
)
def test_config_validation(field, value, error):
    with pytest.raises(error, match=f"^PPOConfig.{field}"):
        PPOConfig(**{**SMALL, field: value})


@pytest.mark.parametrize("env_id", ["FrozenLake-v1", "Blackjack-v1"])
def test_rejects_unsupported_spaces(env_id):
    with pytest.raises(
        ValueError, match=rf"^PPOConfig\.env_id='{env_id}': the observation space must be a 1-D Box"
    ):
        PPOConfig(env_id=env_id)


# ---------------------------------------------------------------------------------------------------------
# Agreement with SB3 PPO at identical hyperparameters (slow: SB3 needs ~1 ms per env step here)


T_975_DF4 = 2.7764451051977987  # Student t 97.5% quantile, 4 degrees of freedom (5 seeds per side)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ["CartPole-v1", CONTINUOUS_CARTPOLE])
def test_final_returns_agree_with_sb3(env_id):
    """The 95% interval of the difference of mean test returns (5 seeds each) contains 0.

    Welch's interval with the conservative df = 5 - 1 = 4. (Requiring each mean to lie in the other's own
    95% interval instead would fail ~15-20% of the time for two identical algorithms with 5 seeds.)
    """
    from pglab.algos.sb3 import SB3PPOConfig

    budget = dict(env_id=env_id, total_timesteps=8192, test_episodes=20)
    seeds = range(5)
    ours = np.array([PPOConfig(**budget).run(s).scalars["test_mean_return"] for s in seeds])
    sb3 = np.array([SB3PPOConfig(**budget).run(s).scalars["test_mean_return"] for s in seeds])
    half_width = T_975_DF4 * math.sqrt(ours.var(ddof=1) / 5 + sb3.var(ddof=1) / 5)
    assert abs(ours.mean() - sb3.mean()) <= half_width, (ours, sb3)
