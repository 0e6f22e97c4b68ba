"""The Discrete-action REINFORCE engine is ReinforceConfig.run, N runs at a time: same episodes, same parameters.

The reference is the single run itself (torch autograd, torch.optim.Adam, gymnasium's env, ``Generator.choice``);
its trained policy and value net come from ``ReinforceConfig.train``. Bars: identical episode returns, lengths and
test episodes, every parameter within 1e-10 (the engine differs only in the rounding of float64 sums).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

import pglab.algos.reinforce.discrete as discrete
from pglab.algos.reinforce import ReinforceConfig
from pglab.algos.reinforce.discrete import BatchedDiscreteReinforce, run_batched
from pglab.analysis.classic_control_004 import REINFORCE, SEED_004_BUDGETS, seed_004_configs

torch.set_num_threads(1)

# seed 004's REINFORCE (softmax policy, learned baseline, torch's init, gamma 0.99) with small nets and a step
# size large enough that 20 updates move the policy visibly
CARTPOLE = ReinforceConfig(
    env_id="CartPole-v1",
    episodes=20,
    hidden_sizes=(32, 16),
    init="uniform",
    learning_rate=1e-2,
    gamma=0.99,
    baseline="learned",
    value_hidden_sizes=(16,),
    value_learning_rate=1e-2,
    test_episodes=3,
)
LUNAR = replace(CARTPOLE, env_id="LunarLander-v3", value_hidden_sizes=(16, 8))
ACROBOT = replace(CARTPOLE, env_id="Acrobot-v1", episodes=5)  # the random policy hits the 500-step limit
#: classic_control_004's own LunarLander REINFORCE (256-128-64 nets, lr 1e-4), its first 20 episodes
LUNAR_004 = replace(
    seed_004_configs("LunarLander", SEED_004_BUDGETS["LunarLander"])[REINFORCE], episodes=20, test_episodes=2
)


def _torch_params(*modules) -> np.ndarray:
    """Every Linear's weight then bias, module by module, flattened (the engine's ``unload`` order)."""
    arrays = [
        array
        for module in modules
        if module is not None
        for m in module.modules()
        if isinstance(m, torch.nn.Linear)
        for array in (m.weight.detach().numpy(), m.bias.detach().numpy())
    ]
    return np.concatenate([a.ravel() for a in arrays])


def _engine_params(engine: BatchedDiscreteReinforce, k: int) -> np.ndarray:
    layers = engine.policy_arrays(k)
    if engine.configs[k].baseline == "learned":
        layers += engine.value_arrays(k)
    return np.concatenate([array.ravel() for layer in layers for array in layer])


def _batched(pairs) -> tuple[BatchedDiscreteReinforce, list]:
    engine = BatchedDiscreteReinforce(pairs)
    engine.train()
    return engine, engine.results()


@pytest.mark.parametrize(
    "config",
    [
        CARTPOLE,
        replace(CARTPOLE, baseline="standardized"),
        replace(CARTPOLE, baseline="none", init="normal"),
        LUNAR,
        replace(LUNAR, baseline="constant", baseline_value=-100.0),
        LUNAR_004,
        ACROBOT,
    ],
    ids=[
        "cartpole-learned",
        "cartpole-standardized",
        "cartpole-none-normal-init",
        "lunarlander-learned-gym-lanes",
        "lunarlander-constant",
        "lunarlander-classic-control-004",
        "acrobot-learned-truncated",
    ],
)
def test_run_k_of_a_batch_equals_the_single_run(config):
    engine, results = _batched([(config, seed) for seed in (0, 1, 2)])
    for k in (0, 2):
        single, policy, value = config.train(k)
        np.testing.assert_array_equal(results[k].episodes["return"], single.episodes["return"])
        np.testing.assert_array_equal(results[k].episodes["length"], single.episodes["length"])
        expected = _torch_params(policy, value)
        assert _engine_params(engine, k).shape == expected.shape
        drift = np.abs(_engine_params(engine, k) - expected).max()
        assert drift < 1e-10, f"seed {k}: parameters drift by {drift:.1e} from the single run's"
        np.testing.assert_array_equal(results[k].tables["test"]["return"], single.tables["test"]["return"])
        assert set(results[k].scalars) == set(single.scalars)
        assert list(results[k].episodes.columns) == list(single.episodes.columns)
    if config.env_id == "Acrobot-v1":
        assert (results[0].episodes["length"] == 500).any()  # truncation is exercised


def test_training_moves_the_parameters():
    """The equality above is not that of two untrained nets: 20 updates move the policy and the value net."""
    engine = BatchedDiscreteReinforce([(CARTPOLE, 0)])
    initial = engine.block[0, 0].copy()
    engine.train()
    moved = np.abs(engine.final_params[0] - initial)
    end = engine.policy_net.end
    assert moved[:end].max() > 1e-3 and moved[end:].max() > 1e-3


def test_a_run_does_not_depend_on_its_batch():
    """Bitwise: seed 1 alone, beside two other runs (other baselines, one retiring early), and in another split."""
    alone, alone_results = _batched([(CARTPOLE, 1)])
    crowd = [
        (replace(CARTPOLE, baseline="standardized"), 0),
        (CARTPOLE, 1),
        (replace(CARTPOLE, episodes=4), 2),
    ]
    together, together_results = _batched(crowd)
    split, split_results = _batched(
        [(replace(CARTPOLE, baseline="constant", test_episodes=1), 5), (CARTPOLE, 1)]
    )
    for engine, results, k in ((together, together_results, 1), (split, split_results, 1)):
        np.testing.assert_array_equal(results[k].episodes["return"], alone_results[0].episodes["return"])
        np.testing.assert_array_equal(_engine_params(engine, k), _engine_params(alone, 0))
        np.testing.assert_array_equal(
            results[k].tables["test"]["return"], alone_results[0].tables["test"]["return"]
        )
    assert len(together_results[2].episodes) == 4 and len(split_results[0].tables["test"]) == 1


def test_run_group_sends_discrete_configs_to_the_engine(monkeypatch):
    """Discrete configs are batched by env and widths; the continuous cart-pole and the rest go their old way."""
    built = []

    class Recording(BatchedDiscreteReinforce):
        def __init__(self, pairs):
            built.append([seed for _, seed in pairs])
            super().__init__(pairs)

    monkeypatch.setattr(discrete, "BatchedDiscreteReinforce", Recording)
    small = replace(CARTPOLE, episodes=5, test_episodes=1)
    continuous = ReinforceConfig(episodes=5, test_episodes=1)
    pairs = [
        (small, 0),
        (continuous, 1),
        (replace(small, baseline="none", learning_rate=1e-3), 2),  # same batch: only the widths must agree
        (replace(small, hidden_sizes=(8,)), 3),  # a batch of its own
        (replace(continuous, hidden_sizes=(8, 8)), 4),  # no engine: config.run
    ]
    results = ReinforceConfig.run_group(pairs)
    assert built == [[0, 2], [3]]
    for result, (config, seed) in zip(results, pairs, strict=True):
        np.testing.assert_array_equal(result.episodes["return"], config.run(seed).episodes["return"])
    assert results[1].scalars["batch_runs"] == 1.0  # the continuous cart-pole engine still trains it
    many = small.run_many([0], progress=True)  # the bar counts the slowest run's episodes
    np.testing.assert_array_equal(many[0].episodes["return"], results[0].episodes["return"])
    assert built[-1] == [0]


def test_non_finite_training_stops_both_paths():
    """A step size of 1e300 sends the logits to inf after one update; both paths stop at that episode's first step
    (the single run in ``Generator.choice``, on NaN probabilities)."""
    config = replace(CARTPOLE, baseline="none", learning_rate=1e300)
    with (
        np.errstate(all="ignore"),
        pytest.raises(FloatingPointError, match="seed 3: non-finite logits in episode 1"),
    ):
        BatchedDiscreteReinforce([(config, 3)]).train()
    with pytest.raises(ValueError, match="Probabilities contain NaN"):
        config.run(3)


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda: BatchedDiscreteReinforce([]), ValueError, r"needs at least one \(config, seed\) pair"),
        (
            lambda: BatchedDiscreteReinforce([(ReinforceConfig(), 0)]),
            ValueError,
            r"env_id must have Discrete actions and a time limit, got 'pglab/ContinuousCartPole-v0'",
        ),
        (
            lambda: BatchedDiscreteReinforce([(CARTPOLE, 0), (replace(CARTPOLE, hidden_sizes=(8,)), 1)]),
            ValueError,
            r"must share \('env_id', 'hidden_sizes', 'value_hidden_sizes'\), they differ in \['hidden_sizes'\]",
        ),
        (lambda: BatchedDiscreteReinforce([(CARTPOLE, -1)]), ValueError, r"seeds must be non-negative ints"),
        (
            lambda: run_batched([(CARTPOLE, 0.5)]),
            TypeError,
            r"seeds must be non-negative ints, got float 0.5",
        ),
        (
            lambda: BatchedDiscreteReinforce([(CARTPOLE, 0)]).results(),
            RuntimeError,
            "training has not finished",
        ),
    ],
)
def test_bad_input_raises(call, error, match):
    with pytest.raises(error, match=match):
        call()
