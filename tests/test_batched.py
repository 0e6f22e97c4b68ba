"""The batched REINFORCE engine: hand-written backprop and Adam against torch, and run k of a batch against the
single run (``ReinforceConfig.run``) with the same seed, for every baseline."""

from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
import torch

import pglab.algos.reinforce.batched as batched
import pglab.policies
from pglab.algos.reinforce import ReinforceConfig
from pglab.algos.reinforce.batched import (
    BatchedReinforce,
    adam_step,
    adam_tables,
    net_act,
    net_grads,
    run_batched,
    supports,
)
from pglab.envs.cartpole import BatchedContinuousCartPole

torch.set_num_threads(1)

BASE = ReinforceConfig(episodes=30, test_episodes=5)
VARIANTS = {
    "none": BASE,
    "constant": replace(BASE, baseline="constant", baseline_value=50.0),
    "standardized": replace(BASE, baseline="standardized"),
    "learned": replace(BASE, baseline="learned"),
    "learned_sigma": replace(BASE, baseline="constant", baseline_value=20.0, learn_sigma=True),
}


def _torch_layers(policy) -> list[tuple[np.ndarray, np.ndarray]]:
    linears = [m for m in policy.modules() if isinstance(m, torch.nn.Linear)]
    return [(m.weight.detach().numpy(), m.bias.detach().numpy()) for m in linears]


def _max_difference(a, b) -> float:
    return max(
        float(np.abs(x - y).max())
        for (xw, xb), (yw, yb) in zip(a, b, strict=True)
        for x, y in ((xw, yw), (xb, yb))
    )


@pytest.mark.parametrize(("dtype", "rtol"), [(np.float64, 1e-12), (np.float32, 2e-5)])
def test_hand_backprop_and_forward_match_torch_autograd(dtype, rtol):
    rng = np.random.default_rng(0)
    n, steps, hidden = 3, 7, 5
    x_aug = np.concatenate([rng.standard_normal((n, steps, 4)), np.ones((n, steps, 1))], axis=-1)
    w1, w2, b2 = rng.standard_normal((n, 5, hidden)), rng.standard_normal((n, hidden)), rng.standard_normal(n)
    grad_out = rng.standard_normal((n, steps))

    out = [np.zeros((n, 5, hidden)), np.zeros((n, hidden)), np.zeros(n)]
    net_grads(w1, w2, x_aug.astype(dtype), np.matmul(x_aug.astype(dtype), w1.astype(dtype)), grad_out, out)
    tw1, tw2, tb2 = (torch.tensor(a, requires_grad=True) for a in (w1, w2, b2))
    outputs = torch.relu(torch.tensor(x_aug) @ tw1) @ tw2[:, :, None]
    (outputs[..., 0] + tb2[:, None]).mul(torch.tensor(grad_out)).sum().backward()
    for ours, theirs in zip(out, (tw1.grad, tw2.grad, tb2.grad), strict=True):
        np.testing.assert_allclose(ours, theirs.numpy(), rtol=rtol, atol=rtol)

    hidden_buffer = np.zeros((n, hidden), dtype=dtype)
    acted = net_act(
        w1.astype(dtype), w2.astype(dtype), b2.astype(dtype), x_aug[:, 0].astype(dtype), hidden_buffer
    )
    np.testing.assert_allclose(acted, outputs[:, 0, 0].detach().numpy() + b2, rtol=10 * rtol, atol=10 * rtol)


def test_vectorised_adam_matches_torch_adam_with_different_step_counts():
    rng = np.random.default_rng(1)
    n, size, lr = 3, 11, np.array([5e-3, 1e-2, 1e-3])
    block = np.zeros((n, 3, size))
    block[:, 0] = rng.standard_normal((n, size))
    params = [torch.nn.Parameter(torch.tensor(block[k, 0])) for k in range(n)]
    optimizers = [torch.optim.Adam([p], lr=float(lr[k])) for k, p in enumerate(params)]
    steps = np.zeros(n, dtype=np.int64)
    correction1, correction2_sqrt = adam_tables(40)
    for _ in range(40):
        runs = np.flatnonzero(rng.random(n) < 0.6)  # each run is updated on its own schedule
        if not len(runs):
            continue
        grads = rng.standard_normal((len(runs), size)) * 10.0 ** rng.uniform(-4, 2, (len(runs), 1))
        steps[runs] += 1
        rows = block[runs]
        adam_step(
            rows,
            grads,
            -np.repeat(lr[runs, None], size, 1),
            correction1[steps[runs]],
            correction2_sqrt[steps[runs]],
        )
        block[runs] = rows
        for row, k in enumerate(runs):
            params[k].grad = torch.tensor(grads[row])
            optimizers[k].step()
    for k in range(n):
        np.testing.assert_allclose(block[k, 0], params[k].detach().numpy(), rtol=1e-13, atol=1e-15)


def _engine_and_single(config, seeds, index, **engine_options):
    pairs = [(config, s) for s in seeds]
    engine = BatchedReinforce(pairs, **engine_options)
    engine.train()
    single, policy, value = config.train(seeds[index])
    return engine, engine.results()[index], single, policy, value


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_run_k_of_a_batch_equals_the_single_run(variant):
    config = VARIANTS[variant]
    engine, batched_result, single, policy, value = _engine_and_single(config, [11, 12, 13, 14], 2)
    np.testing.assert_array_equal(batched_result.episodes["return"], single.episodes["return"])
    assert _max_difference(engine.policy_arrays(2), _torch_layers(policy.mean_net)) < 1e-5
    if config.learn_sigma:
        assert abs(batched_result.scalars["final_sigma"] - single.scalars["final_sigma"]) < 1e-5
    if config.baseline == "learned":
        assert _max_difference(engine.value_arrays(2), _torch_layers(value)) < 1e-5
    assert batched_result.scalars["test_mean_return"] == single.scalars["test_mean_return"]


def test_float64_engine_without_waiting_matches_over_300_episodes():
    """Past the engine's blocks of pre-drawn initial states (256 episodes) and action noises (512 steps)."""
    config = replace(BASE, episodes=300, test_episodes=0)
    engine, batched_result, single, policy, _ = _engine_and_single(
        config, [21, 22], 1, compute_dtype=np.float64, max_wait=0
    )
    np.testing.assert_array_equal(batched_result.episodes["return"], single.episodes["return"])
    assert _max_difference(engine.policy_arrays(1), _torch_layers(policy.mean_net)) < 1e-9


def test_results_do_not_depend_on_the_other_runs_in_the_batch():
    """Bitwise: the same run alone and among 8 others (other baselines, seeds and budgets, batched updates)."""
    alone = BatchedReinforce([(VARIANTS["standardized"], 5)])
    alone.train()
    variants = [VARIANTS[name] for name in ("none", "constant", "standardized", "learned")]
    pairs = [(replace(c, episodes=20 + 7 * i), seed) for i, c in enumerate(variants) for seed in (3, 4)]
    pairs.insert(5, (VARIANTS["standardized"], 5))
    crowd = BatchedReinforce(pairs, min_batch=3)
    crowd.train()
    end = alone.policy_net.end
    np.testing.assert_array_equal(alone.log_length[0], crowd.log_length[5, :30])
    np.testing.assert_array_equal(alone.final_params[0, :end], crowd.final_params[5, :end])
    assert alone.results()[0].tables["test"].equals(crowd.results()[5].tables["test"])


def test_truncated_episodes_match_the_single_run(monkeypatch):
    """A balancing linear controller mu = k.x (two ReLU units) with small noise reaches the 500-step cap."""
    gains = np.array([1.0, 2.0, 20.0, 4.0])

    def balancing_init(sizes, scheme, rng):
        assert sizes == (4, 2, 1)
        return [(np.stack([gains, -gains]), np.zeros(2)), (np.array([[1.0, -1.0]]), np.zeros(1))]

    monkeypatch.setattr(pglab.policies, "mlp_init_arrays", balancing_init)
    monkeypatch.setattr(batched, "mlp_init_arrays", balancing_init)
    config = ReinforceConfig(
        episodes=4, hidden_sizes=(2,), sigma=0.05, learning_rate=1e-4, baseline="constant", test_episodes=2
    )
    engine, batched_result, single, policy, _ = _engine_and_single(config, [1, 2], 0)
    assert (single.episodes["length"] == 500).sum() >= 2 and single.scalars["test_mean_return"] == 500.0
    np.testing.assert_array_equal(batched_result.episodes["return"], single.episodes["return"])
    assert _max_difference(engine.policy_arrays(0), _torch_layers(policy.mean_net)) < 1e-5


def test_initial_states_are_the_gymnasium_resets():
    engine = BatchedReinforce([(BASE, 7), (BASE, 8)])
    env = gym.make("pglab/ContinuousCartPole-v0")
    expected = []
    for episode in range(10):
        env.reset(**({"seed": 8} if episode == 0 else {}))
        expected.append(env.unwrapped.state.copy())
    np.testing.assert_array_equal(engine.reset_draws[1, :10], np.array(expected))
    twin = BatchedContinuousCartPole(2)
    twin.reset([7, 8])
    np.testing.assert_array_equal(engine.state, twin.state)


def test_run_many_and_run_batched_equal_single_runs_in_order():
    config = replace(BASE, episodes=15, test_episodes=2)
    discrete = ReinforceConfig(env_id="CartPole-v1", episodes=5, test_episodes=1)
    deep = replace(config, hidden_sizes=(8, 8))
    assert supports(config) and not supports(discrete) and not supports(deep)
    constant = replace(config, baseline="constant", baseline_value=50.0, episodes=25)
    many = config.run_many([2, 3])
    pairs = [(discrete, 1), (config, 3), (deep, 4), (constant, 3)]
    mixed = run_batched(pairs)
    for result, (cfg, seed) in zip(many + mixed, [(config, 2), (config, 3), *pairs], strict=True):
        single = cfg.run(seed)
        np.testing.assert_array_equal(result.episodes["return"], single.episodes["return"])
        assert result.scalars["test_mean_return"] == single.scalars["test_mean_return"]
    assert len(mixed[3].episodes) == 25
    assert mixed[1].scalars["batch_runs"] == mixed[3].scalars["batch_runs"] == 2.0  # one batch for both
    grouped = ReinforceConfig.run_group([(config, 2)])[0].episodes
    assert grouped.drop(columns="wall_s").equals(many[0].episodes.drop(columns="wall_s"))


def test_non_finite_parameters_stop_both_paths_with_a_clear_error():
    config = replace(BASE, learning_rate=1e308)
    with pytest.raises(FloatingPointError, match="REINFORCE seed 3: non-finite"):
        BatchedReinforce([(config, 3)]).train()
    with pytest.raises(FloatingPointError, match="REINFORCE seed 3: non-finite"):
        config.run(3)


def test_bad_batches_raise_clear_errors():
    with pytest.raises(ValueError, match=r"may differ only in .*not \['gamma'\]"):
        BatchedReinforce([(BASE, 1), (replace(BASE, gamma=0.9), 2)])
    with pytest.raises(ValueError, match="cannot run"):
        BatchedReinforce([(replace(BASE, hidden_sizes=(8, 8)), 1)])
    with pytest.raises(ValueError, match="at least one"):
        BatchedReinforce([])
    with pytest.raises(ValueError, match="max_wait must be an int >= 0, got -1"):
        BatchedReinforce([(BASE, 1)], max_wait=-1)
    with pytest.raises(ValueError, match="min_batch must be an int >= 1 or None, got 0"):
        BatchedReinforce([(BASE, 1)], min_batch=0)
    with pytest.raises(ValueError, match="compute_dtype must be float32 or float64"):
        BatchedReinforce([(BASE, 1)], compute_dtype=np.float16)
    with pytest.raises(TypeError, match="takes \\(ReinforceConfig, seed\\) pairs"):
        ReinforceConfig.run_group([("config", 1)])
    with pytest.raises(ValueError, match="seeds must be non-negative ints, got -2"):
        run_batched([(BASE, -2)])
    with pytest.raises(RuntimeError, match="training has not finished"):
        BatchedReinforce([(BASE, 1)]).results()
