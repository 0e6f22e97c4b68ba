"""The fast learner of the control tasks (:mod:`pglab.algos.offpolicy.sparse`) against the dense reference
``LinearOffPolicyActorCritic.step`` (tabular.py), step by step on real Mountain Car and Pendulum behaviour blocks:
every variant, TD and GTD critics, across episode starts, truncations and terminations."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from pglab.algos.offpolicy.control import (
    MOUNTAIN_CAR_STEP_SIZES,
    MountainCarOffPolicyConfig,
    PendulumOffPolicyConfig,
)
from pglab.algos.offpolicy.sparse import STATE, SparseOffPolicyActorCritic
from pglab.algos.offpolicy.tabular import LinearOffPolicyActorCritic
from pglab.envs.classic_batched import BatchedMountainCar

N_RUNS, N_BLOCKS = 3, 6  # 6,000 steps per run


class _NearGoalMountainCar(BatchedMountainCar):
    """MountainCar-v0's dynamics with starts near the goal (x in [0.2, 0.45], v in [-0.02, 0.04]), so random
    behaviour reaches it in some episodes and rolls back into the valley in others."""

    def _draw_start(self, rng: np.random.Generator) -> np.ndarray:
        return np.array([rng.uniform(low=0.2, high=0.45), rng.uniform(low=-0.02, high=0.04)])


@dataclass(frozen=True)
class _NearGoalConfig(MountainCarOffPolicyConfig):
    def make_env(self, n_envs: int, max_episode_steps: int | None) -> BatchedMountainCar:
        return _NearGoalMountainCar(n_envs, max_episode_steps)


def _blocks(config, n_runs: int, n_blocks: int):
    """Consecutive behaviour blocks of seeds 0 .. n_runs - 1, made by the trainer's own block generator."""
    features = config.features()
    env = config.make_env(n_runs, config.behaviour_cap)
    streams = [np.random.SeedSequence(seed).spawn(2) for seed in range(n_runs)]
    start_rngs = [np.random.default_rng(s[0]) for s in streams]
    action_rngs = [np.random.default_rng(s[1]) for s in streams]
    obs, first = env.reset(start_rngs), np.ones(n_runs, dtype=bool)
    blocks = []
    for _ in range(n_blocks):
        block, obs, first = config._behaviour_block(env, obs, first, start_rngs, action_rngs, features)
        blocks.append(block)
    return blocks, features


def _assert_same_state(fast, dense, where: str) -> None:
    for name in STATE:
        expected = getattr(dense, name)
        scale = max(float(np.abs(expected).max()), 1e-300)
        np.testing.assert_allclose(
            getattr(fast, name), expected, rtol=0, atol=1e-12 * scale, err_msg=f"{name} at {where}"
        )


def _compare(reference: LinearOffPolicyActorCritic, blocks, features, random_start: bool = True) -> None:
    """Start both learners from the same (random, or the reference's) state and walk both through the blocks."""
    if random_start:
        rng = np.random.default_rng(0)
        reference.w[:] = rng.normal(scale=0.5, size=reference.w.shape)
        reference.theta[:] = rng.normal(scale=0.05, size=reference.theta.shape)
    fast = SparseOffPolicyActorCritic(reference)
    _assert_same_state(fast, reference, "the start")
    steps = 0
    for block in blocks:
        phi_shape = (*block["active"].shape[:2], features.n_features)
        phi = features(block["obs"].reshape(-1, block["obs"].shape[-1])).reshape(phi_shape)
        phi_next = features(block["next_obs"].reshape(-1, block["obs"].shape[-1])).reshape(phi_shape)
        phi_next *= ~block["terminated"][..., None]  # phi(terminal) = 0; truncation bootstraps
        inputs = fast.block_inputs(block)
        for t in range(len(phi)):
            reference.step(
                phi[t],
                block["actions"][t],
                block["reward"][t],
                phi_next[t],
                block["first"][t],
                block["b_prob"],
            )
            fast.learn(inputs, t, t + 1)
            steps += 1
            if steps % 1_000 == 0 or block["done"][t].any():
                _assert_same_state(fast, reference, f"step {steps}")
    assert steps >= 5_000
    assert np.isfinite(reference.theta).all() and np.abs(reference.theta).max() > 0.1  # it learned something


MOUNTAIN_CAR_CASES = [  # (algorithm, lambda, critic, alpha, beta): figure F5's variants and GTD critics
    ("offpac", 0.0, "td", *MOUNTAIN_CAR_STEP_SIZES["offpac", 0.0]),
    ("gac", 0.5, "td", *MOUNTAIN_CAR_STEP_SIZES["gac", 0.5]),
    ("gac", 0.9, "td", *MOUNTAIN_CAR_STEP_SIZES["gac", 0.9]),
    ("gac", 0.9, "gtd", 0.01, 0.01),
    ("offpac", 0.5, "gtd", 0.1, 0.1),
]


@pytest.mark.parametrize(("algorithm", "lam", "critic", "alpha", "beta"), MOUNTAIN_CAR_CASES)
def test_fast_equals_dense_on_mountain_car(algorithm, lam, critic, alpha, beta):
    """6,000 steps of 3 runs with episode starts, truncations (cap 400) and terminations (starts near the goal)."""
    config = _NearGoalConfig(
        algorithm=algorithm, lam=lam, critic=critic, alpha=alpha, beta=beta, behaviour_cap=400
    )
    blocks, features = _blocks(config, N_RUNS, N_BLOCKS)
    terminated = sum(int(b["terminated"].sum()) for b in blocks)
    truncated = sum(int((b["done"] & ~b["terminated"]).sum()) for b in blocks)
    assert terminated >= 10 and truncated >= 3  # the blocks cross both kinds of episode end
    _compare(config.make_learner(N_RUNS, features), blocks, features)


@pytest.mark.parametrize(
    ("algorithm", "lam", "critic"), [("gac", 0.5, "td"), ("offpac", 0.0, "gtd"), ("gac", 0.9, "gtd")]
)
def test_fast_equals_dense_on_pendulum(algorithm, lam, critic):
    """Pendulum's linear Gaussian actor: 6,000 steps of 3 runs, 30 truncated episodes each."""
    config = PendulumOffPolicyConfig(algorithm=algorithm, lam=lam, critic=critic)
    blocks, features = _blocks(config, N_RUNS, N_BLOCKS)
    _compare(config.make_learner(N_RUNS, features), blocks, features)


def test_fast_equals_dense_with_start_interest_and_growing_traces():
    """What the configs do not use but the learner supports: interest at episode starts only, and
    gamma lambda = 1 (c = rho, up to 3: the trace scale grows as well as shrinks)."""
    config = _NearGoalConfig(behaviour_cap=400)
    blocks, features = _blocks(config, N_RUNS, N_BLOCKS)
    reference = LinearOffPolicyActorCritic(
        config.make_policy(features.n_features),
        N_RUNS,
        features.n_features,
        gamma=1.0,
        lam_critic=1.0,
        lam_actor=1.0,
        alpha=0.001,
        beta=0.001,
        critic="gtd",
        alpha_h=0.0001,
        emphatic=True,
        interest="start",
    )
    _compare(reference, blocks, features)


def test_unequal_lambdas_are_refused():
    features = MountainCarOffPolicyConfig().features()
    options = dict(gamma=0.9, alpha=0.1, beta=0.1)
    dense = LinearOffPolicyActorCritic(
        MountainCarOffPolicyConfig().make_policy(features.n_features),
        1,
        features.n_features,
        lam_critic=0.9,
        lam_actor=0.5,
        **options,
    )
    with pytest.raises(ValueError, match="lam_actor must equal lam_critic"):
        SparseOffPolicyActorCritic(dense)


def test_feature_indices_are_the_dense_features():
    """indices(obs) lists exactly the ones of features(obs), the bias unit last, each index once."""
    features = MountainCarOffPolicyConfig().features()
    rng = np.random.default_rng(0)
    obs = np.stack([rng.uniform(-1.2, 0.6, 500), rng.uniform(-0.07, 0.07, 500)], axis=1).astype(np.float32)
    index = features.indices(obs)
    assert index.shape == (500, 9) and (index[:, -1] == features.n_features - 1).all()
    assert all(len(set(row)) == 9 for row in index.tolist())
    phi = features(obs)
    np.testing.assert_array_equal(np.sort(index, axis=1), np.stack([np.flatnonzero(row) for row in phi]))


def test_run_many_equals_run_alone():
    """Five runs in lockstep, their episodes ending at different steps (each end splits the compiled calls of
    every run of the batch): each run's parameters equal its run alone, number for number."""
    config = MountainCarOffPolicyConfig(
        lam=0.9,
        alpha=0.1,
        beta=0.1,
        episodes=2,
        eval_every=2,
        behaviour_cap=400,
        eval_max_steps=20,
        eval_episodes=1,
    )
    seeds = [0, 1, 2, 3, 4]
    together = config.train(seeds)
    for r, seed in enumerate(seeds):
        alone = config.train([seed])
        np.testing.assert_array_equal(alone.w[0], together.w[r])
        np.testing.assert_array_equal(alone.theta[0], together.theta[r])


@pytest.mark.slow
def test_fast_equals_dense_into_the_learned_phase():
    """30,000 steps of GAC(0.9) at figure F5's step sizes from theta = 0: the policy becomes peaked (rho ~ 0 for
    the actions it avoids, so the traces often restart), and the two learners still agree to 1e-12."""
    config = MountainCarOffPolicyConfig()
    blocks, features = _blocks(config, N_RUNS, 30)
    reference = config.make_learner(N_RUNS, features)
    _compare(reference, blocks, features, random_start=False)
    # a peaked policy: in the last block, c = gamma lambda rho < 1 / 64 at > 1% of the steps
    last = blocks[-1]
    phi = features(last["obs"].reshape(-1, 2)).reshape(*last["active"].shape[:2], features.n_features)
    pi = reference.policy.probs(reference.theta[None], phi)
    rho = 3.0 * np.take_along_axis(pi, last["actions"][..., None], axis=-1)[..., 0]
    assert (config.gamma * config.lam * rho < 1.0 / 64).mean() > 0.01
