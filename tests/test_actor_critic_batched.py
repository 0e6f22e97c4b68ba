"""The batched actor-critic engine is ActorCriticConfig.run, N runs at a time: same returns, same parameters.

The reference is the single run itself (torch autograd, torch.optim.Adam, gymnasium's env); its parameters are
read from the Adam it builds. Bars: identical episode returns and test episodes, parameters within 1e-5 (the
engine reaches ~1e-13: only the order of float64 sums differs).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from pglab.algos.actor_critic import ActorCriticConfig, BatchedActorCritic, run_batched
from pglab.algos.reinforce import ReinforceConfig

EPISODES = 20
CARTPOLE = ActorCriticConfig(env_id="CartPole-v1", episodes=EPISODES, test_episodes=3)  # seed 004's setting
ACROBOT = replace(CARTPOLE, env_id="Acrobot-v1")
LUNAR = replace(CARTPOLE, env_id="LunarLander-v3", discount_updates=False)  # seed 004's: no I factor


def _single(config: ActorCriticConfig, seed: int, monkeypatch) -> tuple[object, np.ndarray]:
    """``config.run(seed)`` and its final parameters (actor layers then critic layers, weight then bias)."""
    built = []

    class RecordingAdam(torch.optim.Adam):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            built.append(self)

    with monkeypatch.context() as patch:
        patch.setattr(torch.optim, "Adam", RecordingAdam)
        result = config.run(seed)
    (optimizer,) = built
    params = [p.detach().numpy().ravel() for group in optimizer.param_groups for p in group["params"]]
    return result, np.concatenate(params)


def _batched(pairs) -> tuple[list, list[np.ndarray]]:
    """The engine's results and each run's final parameters, in the single run's order."""
    batch = BatchedActorCritic(pairs)
    batch.train()
    params = []
    for k in range(len(pairs)):
        layers = batch.actor.unload(batch.final_actor[k]) + batch.critic.unload(batch.final_critic[k])
        params.append(np.concatenate([array.ravel() for layer in layers for array in layer]))
    return batch.results(), params


def _assert_same_run(single, batched, single_params, batched_params) -> None:
    np.testing.assert_array_equal(batched.episodes["return"], single.episodes["return"])
    np.testing.assert_array_equal(batched.episodes["length"], single.episodes["length"])
    np.testing.assert_allclose(batched_params, single_params, rtol=0, atol=1e-5)
    np.testing.assert_array_equal(batched.tables["test"]["return"], single.tables["test"]["return"])


@pytest.mark.parametrize(
    "config",
    [
        CARTPOLE,
        replace(CARTPOLE, discount_updates=False, bootstrap_truncated=True),
        pytest.param(ACROBOT, marks=pytest.mark.slow),
        pytest.param(
            replace(ACROBOT, discount_updates=False, bootstrap_truncated=True), marks=pytest.mark.slow
        ),
        LUNAR,
    ],
    ids=[
        "cartpole-seed004",
        "cartpole-no-I-bootstrap",
        "acrobot-seed004",
        "acrobot-no-I-bootstrap",
        "lunarlander-seed004-gym-lanes",
    ],
)
def test_batch_equals_single_runs(config, monkeypatch):
    # Acrobot: ~500 steps per early episode; LunarLander (one gymnasium env per run): a batch of 3
    seeds = {"CartPole-v1": [0, 1], "Acrobot-v1": [1], "LunarLander-v3": [0, 2]}[config.env_id]
    batch = [0, 1, 2] if config.env_id == "LunarLander-v3" else [0, 1]
    results, params = _batched([(config, seed) for seed in batch])
    for seed in seeds:
        single, single_params = _single(config, seed, monkeypatch)
        _assert_same_run(single, results[seed], single_params, params[seed])
        assert single_params.shape == params[seed].shape
        drift = np.abs(params[seed] - single_params).max()
        assert drift < 1e-10, f"seed {seed}: parameters drift by {drift:.1e} in float64"
    if (
        config.env_id == "Acrobot-v1"
    ):  # the random early policy hits the 500-step limit: truncation is exercised
        assert (results[1].episodes["length"] == 500).any()
    assert set(results[0].scalars) == set(single.scalars)
    assert list(results[0].episodes.columns) == list(single.episodes.columns)
    assert set(results[0].tables) == set(single.tables)


def test_batch_composition_and_budgets_do_not_change_a_run():
    """Run 1 alone equals run 1 beside others, also when a neighbour retires early (shorter budget)."""
    config = replace(CARTPOLE, episodes=15)
    alone, (alone_params,) = _batched([(config, 1)])
    together, together_params = _batched([(config, 0), (config, 1), (replace(config, episodes=4), 2)])
    np.testing.assert_array_equal(together[1].episodes["return"], alone[0].episodes["return"])
    np.testing.assert_array_equal(together_params[1], alone_params)  # bitwise: every operation is row-wise
    np.testing.assert_array_equal(together[1].tables["test"]["return"], alone[0].tables["test"]["return"])
    assert len(together[2].episodes) == 4 and len(together[0].episodes) == 15


def test_same_seeds_same_numbers():
    first, first_params = _batched([(CARTPOLE, 3), (CARTPOLE, 4)])
    second, second_params = _batched([(CARTPOLE, 3), (CARTPOLE, 4)])
    for a, b, pa, pb in zip(first, second, first_params, second_params, strict=True):
        np.testing.assert_array_equal(a.episodes["return"], b.episodes["return"])
        np.testing.assert_array_equal(pa, pb)
    assert not np.array_equal(first[0].episodes["return"], first[1].episodes["return"])


def test_run_group_batches_what_it_can_and_runs_the_rest_alone():
    continuous = ActorCriticConfig(env_id="pglab/ContinuousCartPole-v0", episodes=2, test_episodes=1)
    pairs = [(continuous, 0), (replace(CARTPOLE, episodes=3), 0), (CARTPOLE, 5)]
    results = ActorCriticConfig.run_group(pairs)
    expected = continuous.run(0)
    np.testing.assert_array_equal(results[0].episodes["return"], expected.episodes["return"])
    assert [len(r.episodes) for r in results] == [2, 3, EPISODES]
    many = replace(CARTPOLE, episodes=3).run_many([0])
    np.testing.assert_array_equal(many[0].episodes["return"], results[1].episodes["return"])


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        (lambda: CARTPOLE.run_many([]), ValueError, r"seeds must be a non-empty list"),
        (lambda: CARTPOLE.run_many([0, -1]), ValueError, r"seeds must be non-negative ints, got -1"),
        (lambda: CARTPOLE.run_many([0.5]), TypeError, r"seeds must be non-negative ints, got float 0.5"),
        (lambda: run_batched([(ReinforceConfig(), 0)]), TypeError, r"got a ReinforceConfig"),
        (lambda: BatchedActorCritic([]), ValueError, r"needs at least one \(config, seed\) pair"),
        (
            lambda: BatchedActorCritic([(replace(CARTPOLE, env_id="pglab/ContinuousCartPole-v0"), 0)]),
            ValueError,
            r"BatchedActorCritic.env_id must have Discrete actions, got 'pglab/ContinuousCartPole-v0' \(Box",
        ),
        (
            lambda: BatchedActorCritic([(CARTPOLE, 0), (replace(CARTPOLE, gamma=0.9), 1)]),
            ValueError,
            r"may differ only in \('episodes', 'test_episodes'\), not \['gamma'\]",
        ),
    ],
)
def test_bad_input_raises(call, error, match):
    with pytest.raises(error, match=match):
        call()


def test_training_restores_subnormal_arithmetic():
    """The engine flushes subnormals while it trains (speed) and restores IEEE gradual underflow after."""
    _batched([(replace(CARTPOLE, episodes=2), 0)])
    assert np.array([1e-300])[0] * 1e-10 > 0.0
