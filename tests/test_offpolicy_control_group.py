"""Many configs in one lockstep batch (``run_group`` / ``run_batched`` of :mod:`pglab.algos.offpolicy.control`):
per-run step sizes in the fast learner against the dense reference (tabular.py, which broadcasts per-run step
sizes), and every run of a mixed group against the same config and seed trained alone, number for number."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest
from test_offpolicy_control_fast import N_BLOCKS, N_RUNS, _blocks, _compare, _NearGoalConfig

from pglab.algos.offpolicy.control import (
    MountainCarOffPolicyConfig,
    PendulumOffPolicyConfig,
    batch_key,
    run_batched,
)
from pglab.algos.offpolicy.sparse import SparseOffPolicyActorCritic
from pglab.store import ResultStore
from pglab.sweep import run_sweep

TINY_MC = dict(episodes=2, eval_every=2, behaviour_cap=400, eval_max_steps=20, eval_episodes=1)
TINY_PENDULUM = dict(episodes=4, eval_every=2, episode_steps=100, eval_episodes=1)
#: per-run (alpha, beta, alpha_h) of three runs: step sizes far apart (alpha_h None = alpha / 100)
STEP_SIZES = [(0.5, 0.5, None), (0.01, 0.001, 0.002), (0.1, 0.05, None)]


def _grid(base, step_sizes=STEP_SIZES) -> list:
    return [dataclasses.replace(base, alpha=a, beta=b, alpha_h=h) for a, b, h in step_sizes]


SMALL_STEPS = [(0.01, 0.01, None), (0.001, 0.0001, 0.0005), (0.02, 0.003, None)]


@pytest.mark.parametrize(
    ("base", "step_sizes"),
    [
        (_NearGoalConfig(algorithm="gac", lam=0.9, critic="gtd", behaviour_cap=400), SMALL_STEPS),
        (_NearGoalConfig(algorithm="offpac", lam=0.5, critic="td", behaviour_cap=400), STEP_SIZES),
        (PendulumOffPolicyConfig(algorithm="gac", lam=0.5, critic="gtd"), STEP_SIZES),
    ],
    ids=["mountain_car_gac_gtd", "mountain_car_offpac_td", "pendulum_gac_gtd"],
)
def test_per_run_step_sizes_equal_the_dense_reference(base, step_sizes):
    """Three runs with their own alpha, beta, alpha_h: the fast learner follows the dense update, whose step sizes
    broadcast per run (alpha (R, 1), beta (R, 1, 1)), step by step for 6,000 steps to 1e-12. (GAC(0.9) gets small
    steps, like test_offpolicy_control_fast's GTD case: at alpha = beta = 0.5 its theta grows past 10 and the two
    learners' rounding drifts apart by 3e-12 of the largest entry within 1,200 steps.)"""
    blocks, features = _blocks(base, N_RUNS, N_BLOCKS)
    reference = base.make_learner(N_RUNS, features, _grid(base, step_sizes))
    assert reference.alpha.shape == (N_RUNS, 1) and reference.beta.shape == (N_RUNS, 1, 1)
    alpha_h = [a / 100 if h is None else h for a, _, h in step_sizes]
    np.testing.assert_allclose(reference.alpha_h[:, 0], np.array(alpha_h) / 9, rtol=1e-15)
    _compare(reference, blocks, features)


def _assert_same_run(alone, together, where: str) -> None:
    """Every number of two RunResults but the wall-clock ones (NaN equal to NaN)."""
    pd.testing.assert_frame_equal(
        alone.tables["eval"], together.tables["eval"], obj=f"eval of {where}", check_exact=True
    )
    drop = {"columns": "wall_s"}
    pd.testing.assert_frame_equal(
        alone.episodes.drop(**drop),
        together.episodes.drop(**drop),
        obj=f"episodes of {where}",
        check_exact=True,
    )
    scalars = {k: v for k, v in alone.scalars.items() if k != "train_wall_s"}
    assert scalars == pytest.approx({k: together.scalars[k] for k in scalars}, rel=0, abs=0, nan_ok=True), (
        where
    )


MIXED_GROUPS = {
    # GAC and Off-PAC, TD and GTD, step sizes per run, plus configs of another lambda and another budget
    "mountain_car": [
        *_grid(MountainCarOffPolicyConfig(algorithm="gac", lam=0.9, critic="td", **TINY_MC)),
        *_grid(MountainCarOffPolicyConfig(algorithm="offpac", lam=0.0, critic="gtd", **TINY_MC))[:2],
        MountainCarOffPolicyConfig(algorithm="gac", lam=0.5, critic="td", **TINY_MC),
        MountainCarOffPolicyConfig(algorithm="gac", lam=0.9, critic="td", **{**TINY_MC, "episodes": 4}),
    ],
    "pendulum": [
        *_grid(PendulumOffPolicyConfig(algorithm="gac", lam=0.5, critic="gtd", **TINY_PENDULUM)),
        *_grid(PendulumOffPolicyConfig(algorithm="offpac", lam=0.0, critic="td", **TINY_PENDULUM))[1:],
        PendulumOffPolicyConfig(algorithm="gac", lam=0.5, critic="td", **{**TINY_PENDULUM, "episodes": 2}),
    ],
}


@pytest.mark.parametrize("task", sorted(MIXED_GROUPS))
def test_run_group_equals_each_run_alone(task, monkeypatch):
    """A mixed group, seeds repeated across configs and in shuffled order: each result equals config.run(seed)
    in every non-timing number, and the configs that differ only in step sizes were trained as one batch."""
    configs = MIXED_GROUPS[task]
    seeds = [3, 0, 3, 1, 0, 2, 3, 1][: len(configs)]
    pairs = list(zip(configs, seeds, strict=True))[::-1]
    batches = []
    train_batch = type(configs[0]).train_batch

    def recording(self, batch_configs, batch_seeds, progress=False):
        batches.append(len(batch_configs))
        return train_batch(self, batch_configs, batch_seeds, progress)

    monkeypatch.setattr(type(configs[0]), "train_batch", recording)
    together = type(configs[0]).run_group(pairs)
    assert sorted(batches) == sorted([1, 1, 2, 3] if task == "mountain_car" else [1, 2, 3])
    monkeypatch.undo()
    for (config, seed), result in zip(pairs, together, strict=True):
        _assert_same_run(config.run(seed), result, f"{config} seed {seed}")
    assert len({r.scalars["final_max_abs_theta"] for r in together}) == len(pairs)  # all different runs


def test_train_batch_parameters_equal_train_alone():
    """The parameters at the end of each run's budget, bitwise, for a batch of three step sizes."""
    configs = _grid(MountainCarOffPolicyConfig(algorithm="gac", lam=0.9, critic="gtd", **TINY_MC))
    together = configs[0].train_batch(configs, [5, 5, 6])
    for r, (config, seed) in enumerate(zip(configs, [5, 5, 6], strict=True)):
        alone = config.train([seed])
        np.testing.assert_array_equal(alone.w[0], together.w[r])
        np.testing.assert_array_equal(alone.theta[0], together.theta[r])
    assert not np.array_equal(together.theta[0], together.theta[1])  # same seed, other step sizes


@pytest.mark.parametrize(
    "base",
    [
        MountainCarOffPolicyConfig(algorithm="gac", lam=0.9, critic="td", **TINY_MC),
        PendulumOffPolicyConfig(algorithm="offpac", lam=0.0, critic="gtd", **TINY_PENDULUM),
    ],
    ids=["mountain_car", "pendulum"],
)
def test_a_diverging_run_leaves_its_batch_alone(base):
    """One absurd step size (alpha = beta = 1e6) in a batch of four: that run diverges (NaN evaluations), the
    others are not diverged and equal their runs alone, and so does the diverged run itself."""
    configs = _grid(base, [(0.1, 0.01, None), (1e6, 1e6, None), (0.5, 0.5, None), (0.01, 0.001, None)])
    pairs = [(c, 7) for c in configs]
    with pytest.warns(UserWarning, match="diverged"):
        together = run_batched(pairs)
    assert [r.scalars["diverged"] for r in together] == [0.0, 1.0, 0.0, 0.0]
    assert together[1].tables["eval"][base.evaluate_columns[0]].iloc[1:].isna().all()
    for (config, seed), result in zip(pairs, together, strict=True):
        if config.alpha == 1e6:
            with pytest.warns(UserWarning, match="diverged"):
                alone = config.run(seed)
        else:
            alone = config.run(seed)
        _assert_same_run(alone, result, f"alpha={config.alpha}")


def test_batch_key_and_bad_groups():
    base = MountainCarOffPolicyConfig()
    assert batch_key(base) == batch_key(dataclasses.replace(base, alpha=0.3, beta=2.0, alpha_h=1e-3))
    for field, value in (("lam", 0.5), ("critic", "gtd"), ("episodes", 200), ("algorithm", "offpac")):
        assert batch_key(base) != batch_key(dataclasses.replace(base, **{field: value})), field
    assert batch_key(base) != batch_key(PendulumOffPolicyConfig())
    with pytest.raises(
        TypeError,
        match=r"takes \(MountainCarOffPolicyConfig or PendulumOffPolicyConfig, seed\) pairs, got a str",
    ):
        run_batched([("gac", 0)])
    with pytest.raises(ValueError, match="seeds must be non-negative"):
        run_batched([(base, -1)])
    features = base.features()
    with pytest.raises(ValueError, match=r"make_learner: runs must hold n_runs=2 configs"):
        base.make_learner(2, features, [base, dataclasses.replace(base, lam=0.5)])
    reference = base.make_learner(3, features)
    reference.alpha = np.ones((2, 1))
    with pytest.raises(ValueError, match=r"alpha must be a scalar or one value per run \(shape \(3,\)"):
        SparseOffPolicyActorCritic(reference)


def test_a_sweep_trains_a_step_size_grid_as_one_batch(tmp_path, monkeypatch):
    """run_sweep hands a class's runs to run_group: a 2 x 2 grid with 2 seeds is one batch of 8 runs, stored as
    trained by run_group, each run equal to its run alone."""
    base = MountainCarOffPolicyConfig(algorithm="gac", lam=0.9, **TINY_MC)
    grid = {
        f"{a}, {b}": dataclasses.replace(base, alpha=a, beta=b) for a in (0.01, 0.1) for b in (0.001, 0.1)
    }
    batches = []
    train_batch = MountainCarOffPolicyConfig.train_batch

    def recording(self, configs, seeds, progress=False):
        batches.append(len(configs))
        return train_batch(self, configs, seeds, progress)

    monkeypatch.setattr(MountainCarOffPolicyConfig, "train_batch", recording)
    sweep = run_sweep(grid, [0, 1], store=ResultStore(tmp_path / "store"), workers=1, progress=False)
    assert batches == [8]
    assert {r["trainer"] for r in sweep.records()} == {"run_group"}
    monkeypatch.undo()
    eval_table, scalars = sweep.table("eval"), sweep.scalars
    for label, config in grid.items():
        for seed in (0, 1):
            alone = config.run(seed)
            rows = eval_table[(eval_table["variant"] == label) & (eval_table["seed"] == seed)]
            expected = alone.tables["eval"]
            pd.testing.assert_frame_equal(
                expected, rows[expected.columns].reset_index(drop=True), check_dtype=False, check_exact=True
            )
            stored = scalars[(scalars["variant"] == label) & (scalars["seed"] == seed)].iloc[0]
            for name in ("final_max_abs_w", "final_max_abs_theta"):  # the parameters at the end
                assert stored[name] == alone.scalars[name], (label, seed, name)
