"""pglab.analysis.lab01_reinforce_cartpole against independent references: hand-rolled gymnasium loops, the Gaussian CDF, the policy that
``ReinforceConfig.run`` builds, hand-written backprop of the REINFORCE score, numpy's covariance, a brute-force
grid over B and the exact t distribution of a one-sample t statistic."""

import math
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
import torch

from pglab.algos.reinforce import ReinforceConfig
from pglab.algos.reinforce import single as reinforce
from pglab.analysis.lab01_reinforce_cartpole import (
    ScoreSamples,
    best_constant_baseline,
    initial_policy,
    rollouts,
    score_samples,
    split_half_z,
    total_variance,
)
from pglab.seeding import eval_seed

torch.set_num_threads(1)

SIGMA = math.sqrt(5.0)  # the lab's exploration std (variance 5)
GAINS = np.array([0.5, 1.0, 20.0, 3.0])  # a linear controller that balances the pole


def phi(x: float) -> float:
    """Standard normal CDF."""
    return 0.5 * (1.0 + math.erf(x / math.sqrt(2.0)))


# --------------------------------------------------------------------------------------------------
# rollouts
# --------------------------------------------------------------------------------------------------


def noisy_linear(obs, rng):
    return np.array([GAINS[: len(obs)] @ obs]) + SIGMA * rng.standard_normal(1)


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        ("pglab/ContinuousCartPole-v0", {}),
        ("pglab/ContinuousCartPole-v0", {"action_bound": None, "action_penalty": 0.01}),
        ("Pendulum-v1", {}),  # Box(-2, 2): bound and reward (action cost) differ from the cart-pole's
    ],
)
def test_rollouts_match_a_hand_rolled_gymnasium_loop(env_id, kwargs):
    seed, episodes = 3, 3
    frame = rollouts(noisy_linear, episodes, seed, env_id=env_id, **kwargs)

    env, rng = gym.make(env_id, **kwargs), np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    for i in range(episodes):
        obs, _ = env.reset(seed=eval_seed(seed, i))
        total, steps, abs_sum, n_clipped, done = 0.0, 0, 0.0, 0, False
        while not done:
            action = noisy_linear(obs, rng)
            abs_sum += abs(action[0])
            n_clipped += int(not np.array_equal(np.clip(action, low, high), action))
            obs, reward, terminated, truncated, _ = env.step(action)
            total, steps, done = total + float(reward), steps + 1, terminated or truncated
        row = frame.iloc[i]
        assert row["episode"] == i
        assert row["return"] == total
        assert row["length"] == steps
        assert row["mean_abs_action"] == pytest.approx(abs_sum / steps, rel=1e-12)
        assert row["clip_fraction"] == pytest.approx(n_clipped / steps, rel=1e-12)
    env.close()
    assert len(frame) == episodes
    if kwargs.get("action_bound", 1.0) is None:
        assert (frame["clip_fraction"] == 0).all()  # unbounded Box: nothing is ever clipped


@pytest.mark.parametrize("mu", [0.0, 0.7])
def test_rollouts_clip_fraction_of_a_gaussian_policy_matches_the_closed_form(mu):
    """a ~ N(mu, 5) independent of the state: P(|a| > 1) = Phi((-1 - mu)/sigma) + Phi((mu - 1)/sigma).

    Per step the clip indicator is Bernoulli(p) independently of the past, but the episode length is a stopping
    time that depends on the actions, so the pooled fraction sum(clipped) / sum(length) is used (the mean of
    per-episode fractions is biased). By Wald's identities sum(clipped) - p * sum(length) has mean 0 and variance
    p (1 - p) E[sum(length)]; likewise for |a| against the folded-normal mean and variance.
    """
    frame = rollouts(lambda o, r: mu + SIGMA * r.standard_normal(1), 80, seed=11)
    p = phi((-1.0 - mu) / SIGMA) + phi((mu - 1.0) / SIGMA)
    if mu == 0.0:
        assert p == pytest.approx(2 * phi(-1 / SIGMA)) and p == pytest.approx(0.65472, abs=1e-5)
    steps = frame["length"].sum()
    assert steps > 1500  # enough steps for the normal approximation
    clipped = (frame["clip_fraction"] * frame["length"]).sum()
    z_clip = (clipped - p * steps) / math.sqrt(p * (1 - p) * steps)
    assert abs(z_clip) < 4, f"clip fraction {clipped / steps:.4f} vs closed form {p:.4f} (z = {z_clip:.2f})"

    abs_mean = SIGMA * math.sqrt(2 / math.pi) * math.exp(-(mu**2) / (2 * SIGMA**2)) + mu * (
        1 - 2 * phi(-mu / SIGMA)
    )
    abs_var = mu**2 + SIGMA**2 - abs_mean**2
    abs_sum = (frame["mean_abs_action"] * frame["length"]).sum()
    z_abs = (abs_sum - abs_mean * steps) / math.sqrt(abs_var * steps)
    assert abs(z_abs) < 4, f"mean |a| {abs_sum / steps:.4f} vs folded normal {abs_mean:.4f} (z = {z_abs:.2f})"


@pytest.mark.parametrize(
    ("force", "clipped"), [(0.5, 0.0), (1.0, 0.0), (1.0001, 1.0), (-1.5, 1.0), (-1.0, 0.0)]
)
def test_rollouts_constant_force_clips_exactly_beyond_the_bound(force, clipped):
    frame = rollouts(lambda o, r: np.array([force]), 2, seed=0)
    assert (frame["clip_fraction"] == clipped).all()
    assert (frame["mean_abs_action"] == abs(force)).all()


class _AsymmetricBoxEnv(gym.Env):
    """Action Box([0], [2]) (asymmetric, like CarRacing's gas and brake), five steps, reward = clipped action."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Box(0.0, 2.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        reward = float(np.clip(action, 0.0, 2.0)[0])
        return np.zeros(1, np.float32), reward, self.t >= 5, False, {}


@pytest.mark.parametrize(("force", "clipped"), [(-0.5, 1.0), (0.5, 0.0), (2.5, 1.0)])
def test_rollouts_count_actions_below_an_asymmetric_lower_bound_as_clipped(force, clipped):
    env_id = "labkit_test/AsymmetricBox-v0"
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=_AsymmetricBoxEnv)
    frame = rollouts(lambda o, r: np.array([force]), 1, seed=0, env_id=env_id)
    assert frame.loc[0, "clip_fraction"] == clipped
    assert frame.loc[0, "return"] == pytest.approx(5 * min(max(force, 0.0), 2.0))


def test_rollouts_reject_a_discrete_env_and_bad_episode_counts():
    with pytest.raises(ValueError, match=r"CartPole-v1.*Box"):
        rollouts(lambda o, r: 0, 1, seed=0, env_id="CartPole-v1")
    for bad in (0, -2, 2.0, True, "3"):
        with pytest.raises(ValueError, match=rf"episodes must be an int >= 1, got {bad!r}"):
            rollouts(lambda o, r: np.zeros(1), bad, seed=0)


# --------------------------------------------------------------------------------------------------
# initial_policy
# --------------------------------------------------------------------------------------------------

INITIAL_CONFIGS = {
    "lab default (Gaussian, continuous cart-pole)": ReinforceConfig(episodes=1, test_episodes=0),
    "Pendulum, learned sigma, two layers": ReinforceConfig(
        env_id="Pendulum-v1", episodes=1, test_episodes=0, hidden_sizes=(8, 8), sigma=1.5, learn_sigma=True
    ),
    "CartPole-v1 categorical, learned baseline": ReinforceConfig(
        env_id="CartPole-v1",
        episodes=1,
        test_episodes=0,
        hidden_sizes=(16,),
        init="uniform",
        baseline="learned",
    ),
}


@pytest.mark.parametrize("config", INITIAL_CONFIGS.values(), ids=INITIAL_CONFIGS.keys())
def test_initial_policy_is_the_policy_the_run_starts_from(config, monkeypatch):
    """Capture the policy ``ReinforceConfig.run`` builds (before its first update) and compare; then the first
    training episode, which that run samples with the untrained policy and its action stream from
    ``reset(seed=seed)``, must be reproduced by ``initial_policy``'s policy and generator."""
    seed = 5
    captured = []
    original = reinforce.make_policy

    def capturing_make_policy(*args, **kwargs):
        policy = original(*args, **kwargs)
        captured.append({k: v.detach().clone() for k, v in policy.state_dict().items()})
        return policy

    monkeypatch.setattr(reinforce, "make_policy", capturing_make_policy)
    result = config.run(seed)
    monkeypatch.undo()

    policy, rng = initial_policy(config, seed)
    assert len(captured) == 1
    state = policy.state_dict()
    assert state.keys() == captured[0].keys()
    for name, tensor in captured[0].items():
        assert torch.equal(state[name], tensor), name

    env = gym.make(config.env_id)
    obs, _ = env.reset(seed=seed)
    total, steps, done = 0.0, 0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(reinforce.env_action(env, policy.act(obs, rng)))
        total, steps, done = total + float(reward), steps + 1, terminated or truncated
    env.close()
    # Pendulum's reward depends continuously on every action, so equal returns pin the whole action stream.
    assert result.episodes.loc[0, "return"] == pytest.approx(total, rel=1e-12, abs=1e-12)
    assert result.episodes.loc[0, "length"] == steps

    other, _ = initial_policy(config, seed + 1)  # the seed matters
    assert not all(torch.equal(other.state_dict()[name], tensor) for name, tensor in captured[0].items())


# --------------------------------------------------------------------------------------------------
# score_samples: hand-written REINFORCE gradient of each episode
# --------------------------------------------------------------------------------------------------


def linear_layers(module) -> list[tuple[np.ndarray, np.ndarray]]:
    return [
        (m.weight.detach().numpy().copy(), m.bias.detach().numpy().copy())
        for m in module.modules()
        if isinstance(m, torch.nn.Linear)
    ]


def mlp_forward(layers, x):
    """Output and pre-activations of Linear -> (ReLU -> Linear)* in numpy."""
    pres, h = [], x
    for k, (w, b) in enumerate(layers):
        pre = w @ (np.maximum(h, 0.0) if k else h) + b
        pres.append(pre)
        h = pre
    return h, pres


def mlp_backprop(layers, x, pres, d_out):
    """Gradients of d_out . output(x) for each layer's (weight, bias), by the chain rule."""
    grads = [None] * len(layers)
    delta = d_out
    for k in range(len(layers) - 1, -1, -1):
        inp = np.maximum(pres[k - 1], 0.0) if k else x
        grads[k] = (np.outer(delta, inp), delta.copy())
        if k:
            delta = (layers[k][0].T @ delta) * (pres[k - 1] > 0)
    return grads


def hand_discounted_returns(rewards, gamma):
    return np.array([sum(gamma**j * r for j, r in enumerate(rewards[t:])) for t in range(len(rewards))])


SCORE_CONFIGS = {
    "lab default (Gaussian, continuous cart-pole)": ReinforceConfig(),
    "Pendulum, learned sigma, two layers": ReinforceConfig(
        env_id="Pendulum-v1", hidden_sizes=(8, 8), sigma=1.5, learn_sigma=True, gamma=0.9
    ),
    "CartPole-v1 categorical": ReinforceConfig(env_id="CartPole-v1", hidden_sizes=(16,), init="uniform"),
}


@pytest.mark.parametrize("config", SCORE_CONFIGS.values(), ids=SCORE_CONFIGS.keys())
def test_score_samples_match_a_hand_computed_reinforce_gradient(config):
    """Roll the untrained policy out in numpy (documented streams: actions from ``SeedSequence(seed).spawn(2)[1]``,
    env ``reset(seed=seed)`` then ``reset()``), compute psi_t = grad log pi(a_t|s_t) by hand and compare the
    per-episode ``(1/T) sum v_t psi_t`` and ``(1/T) sum psi_t``; also check that ``weighted - B * plain`` is the
    negative gradient of the training loss with a constant baseline B."""
    seed, episodes, b = 2, 3, 7.5
    samples = score_samples(config, seed, episodes)
    policy, _ = initial_policy(config, seed)
    params = [p for p in policy.parameters() if p.requires_grad]
    n_params = sum(p.numel() for p in params)
    assert samples.weighted.shape == samples.plain.shape == (episodes, n_params)

    layers = linear_layers(policy)
    linear_params = [
        p for m in policy.modules() if isinstance(m, torch.nn.Linear) for p in (m.weight, m.bias)
    ]
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[1])
    env = gym.make(config.env_id)
    discrete = isinstance(env.action_space, gym.spaces.Discrete)
    loss_config = replace(config, baseline="constant", baseline_value=b)
    obs, _ = env.reset(seed=seed)
    for e in range(episodes):
        if e:
            obs, _ = env.reset()
        observations, actions, rewards, scores, done = [], [], [], [], False
        while not done:
            x = np.asarray(obs, dtype=np.float64)
            out, pres = mlp_forward(layers, x)
            if discrete:
                probs = np.exp(out - out.max()) / np.exp(out - out.max()).sum()
                action = int(rng.choice(len(probs), p=probs))
                d_out, d_log_std = np.eye(len(probs))[action] - probs, None
            else:
                action = out + config.sigma * rng.standard_normal(out.shape)
                z = (action - out) / config.sigma
                d_out, d_log_std = z / config.sigma, z**2 - 1.0
            layer_grads = [g for pair in mlp_backprop(layers, x, pres, d_out) for g in pair]
            grads = {id(p): g for p, g in zip(linear_params, layer_grads, strict=True)}
            if config.learn_sigma:
                grads[id(policy.log_std)] = d_log_std
            scores.append(np.concatenate([np.ravel(grads[id(p)]) for p in params]))
            observations.append(obs)
            actions.append(action)
            obs, reward, terminated, truncated, _ = env.step(reinforce.env_action(env, action))
            rewards.append(float(reward))
            done = terminated or truncated
        v, scores = hand_discounted_returns(rewards, config.gamma), np.array(scores)
        assert samples.lengths[e] == len(rewards)
        np.testing.assert_allclose(samples.weighted[e], (v[:, None] * scores).mean(0), rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(samples.plain[e], scores.mean(0), rtol=1e-8, atol=1e-10)
        assert samples.return_mean[e] == pytest.approx(v.mean(), rel=1e-12)
        assert samples.return_std[e] == pytest.approx(
            math.sqrt(((v - v.mean()) ** 2).mean()), rel=1e-9, abs=1e-12
        )

        loss, _ = loss_config.losses(policy, None, observations, actions, rewards)
        loss_grad = torch.autograd.grad(loss, params)
        np.testing.assert_allclose(
            -torch.cat([g.reshape(-1) for g in loss_grad]).numpy(),
            samples.weighted[e] - b * samples.plain[e],
            rtol=1e-8,
            atol=1e-10,
        )
    env.close()


# --------------------------------------------------------------------------------------------------
# total_variance and best_constant_baseline
# --------------------------------------------------------------------------------------------------


def test_total_variance_is_the_trace_of_numpys_covariance():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((37, 6)) @ rng.standard_normal((6, 6)) + 3.0
    assert total_variance(x) == pytest.approx(np.trace(np.cov(x, rowvar=False)), rel=1e-12)
    by_hand = ((x - x.mean(0)) ** 2).sum() / (len(x) - 1)
    assert total_variance(x) == pytest.approx(by_hand, rel=1e-12)
    assert total_variance(x[:, :1]) == pytest.approx(np.var(x[:, 0], ddof=1), rel=1e-12)


def synthetic_samples(n: int, d: int, seed: int) -> ScoreSamples:
    """plain ~ N(0, I_d), weighted = G * plain + noise with G = 10 + 3 (plain_1^2 - 1) + N(0, 4) per episode.

    Population optimum: B* = E[G p.p] / E[p.p] = (10 d + 3 E[(p_1^2 - 1) p_1^2]) / d = 10 + 6 / d.
    """
    rng = np.random.default_rng(seed)
    plain = rng.standard_normal((n, d))
    g = 10.0 + 3.0 * (plain[:, 0] ** 2 - 1.0) + 2.0 * rng.standard_normal(n)
    weighted = g[:, None] * plain + 0.5 * rng.standard_normal((n, d))
    ones = np.ones(n)
    return ScoreSamples(weighted, plain, ones, ones, ones)


def test_best_constant_baseline_minimises_the_total_variance_on_a_brute_force_grid():
    s = synthetic_samples(300, 5, seed=1)
    best = best_constant_baseline(s)
    grid = np.linspace(0.0, 25.0, 2501)  # step 0.01
    variances = [total_variance(s.weighted - b * s.plain) for b in grid]
    assert abs(grid[int(np.argmin(variances))] - best) <= 0.01
    at_best = total_variance(s.weighted - best * s.plain)
    assert at_best <= min(variances) + 1e-12
    # Exactly a parabola around B*: tr Var(w - (B* + delta) p) = tr Var(w - B* p) + delta^2 tr Var(p).
    for delta in (-3.0, 0.5, 4.0):
        shifted = total_variance(s.weighted - (best + delta) * s.plain)
        assert shifted == pytest.approx(at_best + delta**2 * total_variance(s.plain), rel=1e-10)


@pytest.mark.parametrize("d", [1, 4])
def test_best_constant_baseline_converges_to_the_closed_form(d):
    """B* = E[g.g G] / E[g.g] = 10 + 6/d for the synthetic samples; tolerance 5 delta-method standard errors."""
    n = 100_000
    s = synthetic_samples(n, d, seed=2)
    expected = 10.0 + 6.0 / d
    numerator = (s.weighted * s.plain).sum(1)
    denominator = (s.plain**2).sum(1)
    ratio = numerator.sum() / denominator.sum()
    se = np.std(numerator - ratio * denominator) / math.sqrt(n) / denominator.mean()
    best = best_constant_baseline(s)
    assert abs(best - expected) < 5 * se, f"B* = {best:.4f}, closed form {expected:.4f}, se {se:.4f}"
    assert 5 * se < 0.2 * 6.0 / d  # power: the tolerance is far below the distance 6/d to the naive B = E[G]


# --------------------------------------------------------------------------------------------------
# split_half_z
# --------------------------------------------------------------------------------------------------


def t_statistic(x: np.ndarray) -> float:
    return float(x.mean() / (x.std(ddof=1) / math.sqrt(len(x))))


def test_split_half_z_is_the_t_statistic_of_the_second_half_along_the_first_halfs_mean():
    rng = np.random.default_rng(4)
    one_d = rng.normal(0.2, 1.0, size=(21, 1))  # odd count: the second half has 11 rows
    sign = np.sign(one_d[:10, 0].mean())
    assert split_half_z(one_d) == pytest.approx(sign * t_statistic(one_d[10:, 0]), rel=1e-12)

    two_d = rng.standard_normal((30, 2))
    two_d[:15] -= two_d[:15].mean(0)
    two_d[:15, 1] -= 1.0  # first-half mean (0, -1): the direction is -e_2
    assert split_half_z(two_d) == pytest.approx(-t_statistic(two_d[15:, 1]), rel=1e-12)


@pytest.mark.parametrize(("n", "d"), [(200, 1), (100, 300)])
def test_split_half_z_is_t_distributed_under_a_zero_mean_null(n, d):
    """Gaussian rows with mean 0 and unequal variances: given the first half, the second half's projections are
    i.i.d. normal with mean 0, so z ~ Student t with nu = n - n//2 - 1 (variance nu/(nu-2), ~N(0, 1)),
    whatever d, even d > n. Tolerances: 4 standard errors of the sample mean, variance and tail share."""
    reps, nu = 600, n - n // 2 - 1
    rng = np.random.default_rng(7)
    scales = np.exp(np.linspace(-2.0, 2.0, d))
    z = np.array([split_half_z(scales * rng.standard_normal((n, d))) for _ in range(reps)])
    var_t = nu / (nu - 2)
    excess_kurtosis = 6 / (nu - 4)
    assert abs(z.mean()) < 4 * math.sqrt(var_t / reps)
    assert abs(z.var(ddof=1) - var_t) < 4 * var_t * math.sqrt((2 + excess_kurtosis) / reps)
    tail = 2 * phi(-1.96)  # P(|N(0,1)| > 1.96) = 0.05; P(|t_nu| > 1.96) exceeds it by < 0.006 for nu >= 49
    assert abs(np.mean(np.abs(z) > 1.96) - tail) < 4 * math.sqrt(tail * (1 - tail) / reps) + 0.006


def test_split_half_z_is_large_for_a_nonzero_mean():
    """Mean of norm 1 in 50 dimensions, unit noise, n = 400: E z ~ sqrt(200) * cos(angle) ~ 12."""
    rng = np.random.default_rng(8)
    mean = rng.standard_normal(50)
    mean /= np.linalg.norm(mean)
    z = split_half_z(mean + rng.standard_normal((400, 50)))
    assert z > 6
    assert split_half_z(-mean + rng.standard_normal((400, 50))) > 6  # a positive z for any non-zero mean
