"""Tile coder: public tiles3 regression tables, hand-computed coordinates, properties of the offsets."""

from __future__ import annotations

import itertools
import math
import os
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.classic_control.pendulum import angle_normalize
from gymnasium.utils.env_checker import check_env

from pglab.envs.tiles import (
    IHT,
    MOUNTAIN_CAR_HIGH,
    MOUNTAIN_CAR_LOW,
    PENDULUM_HIGH,
    MountainCarTileFeatures,
    PendulumTileFeatures,
    TileCoder,
    mountain_car_coder,
    mountain_car_tiles,
    pendulum_coder,
    pendulum_state,
    pendulum_tiles,
    stable_hash,
    tiles,
    tileswrap,
)

# Public tiles3 regression tables: a 5×5 grid, IHT, 8 tilings, 2 tiles per dimension. Rows 0-14 are shared by
# both; the Mountain Car table (no wrap) opens new tiles at the upper edge, the pendulum table (angle wrapped)
# maps beta = +pi back onto beta = -pi.
_GRID_HEAD = [
    [0, 1, 2, 3, 4, 5, 6, 7],
    [0, 1, 8, 3, 9, 10, 6, 11],
    [12, 13, 8, 14, 9, 10, 15, 11],
    [12, 13, 16, 14, 17, 18, 15, 19],
    [20, 21, 16, 22, 17, 18, 23, 19],
    [0, 1, 2, 3, 24, 25, 26, 27],
    [0, 1, 8, 3, 28, 29, 26, 30],
    [12, 13, 8, 14, 28, 29, 31, 30],
    [12, 13, 16, 14, 32, 33, 31, 34],
    [20, 21, 16, 22, 32, 33, 35, 34],
    [36, 37, 38, 39, 24, 25, 26, 27],
    [36, 37, 40, 39, 28, 29, 26, 30],
    [41, 42, 40, 43, 28, 29, 31, 30],
    [41, 42, 44, 43, 32, 33, 31, 34],
    [45, 46, 44, 47, 32, 33, 35, 34],
]
PENDULUM_GOLDEN = _GRID_HEAD + [
    [36, 37, 38, 39, 4, 5, 6, 7],
    [36, 37, 40, 39, 9, 10, 6, 11],
    [41, 42, 40, 43, 9, 10, 15, 11],
    [41, 42, 44, 43, 17, 18, 15, 19],
    [45, 46, 44, 47, 17, 18, 23, 19],
    *_GRID_HEAD[:5],
]
MOUNTAIN_CAR_GOLDEN = _GRID_HEAD + [
    [36, 37, 38, 39, 48, 49, 50, 51],
    [36, 37, 40, 39, 52, 53, 50, 54],
    [41, 42, 40, 43, 52, 53, 55, 54],
    [41, 42, 44, 43, 56, 57, 55, 58],
    [45, 46, 44, 47, 56, 57, 59, 58],
    [60, 61, 62, 63, 48, 49, 50, 51],
    [60, 61, 64, 63, 52, 53, 50, 54],
    [65, 66, 64, 67, 52, 53, 55, 54],
    [65, 66, 68, 67, 56, 57, 55, 58],
    [69, 70, 68, 71, 56, 57, 59, 58],
]
PENDULUM_GRID = list(itertools.product(np.linspace(-np.pi, np.pi, 5), np.linspace(-2 * np.pi, 2 * np.pi, 5)))
MOUNTAIN_CAR_GRID = list(itertools.product(np.linspace(-1.2, 0.5, 5), np.linspace(-0.07, 0.07, 5)))


def test_pendulum_golden_table_tileswrap():
    iht, n = IHT(4096), 2
    got = [
        tileswrap(iht, 8, [n * (b + np.pi) / (2 * np.pi), n * (bd + 2 * np.pi) / (4 * np.pi)], [n, False])
        for b, bd in PENDULUM_GRID
    ]
    assert got == PENDULUM_GOLDEN
    assert got[20:] == got[:5]  # beta = +pi wraps onto beta = -pi


def test_mountain_car_golden_table_tiles():
    iht, n = IHT(1024), 2
    got = [tiles(iht, 8, [(x + 1.2) / 1.7 * n, (v + 0.07) / 0.14 * n]) for x, v in MOUNTAIN_CAR_GRID]
    assert got == MOUNTAIN_CAR_GOLDEN


@pytest.mark.parametrize("batched", [False, True])
def test_tile_coder_reproduces_both_golden_tables(batched):
    pend = TileCoder((-np.pi, -2 * np.pi), (np.pi, 2 * np.pi), tiles=2, num_tilings=8, wrap=(True, False))
    car = TileCoder((-1.2, -0.07), (0.5, 0.07), tiles=2, num_tilings=8, iht_size=1024)
    for coder, grid, golden in [
        (pend, PENDULUM_GRID, PENDULUM_GOLDEN),
        (car, MOUNTAIN_CAR_GRID, MOUNTAIN_CAR_GOLDEN),
    ]:
        got = coder.indices_batch(np.array(grid)) if batched else np.stack([coder.indices(p) for p in grid])
        assert got.dtype == np.int64
        np.testing.assert_array_equal(got, golden)


def test_coordinates_match_hand_computation():
    # numtilings 4, floats (1.3, 0.2): q = (5, 0); tiling t has (q0 + t) // 4 and (q1 + 3t) // 4.
    assert tiles(None, 4, [1.3, 0.2], ints=[7]) == [[0, 1, 0, 7], [1, 1, 0, 7], [2, 1, 1, 7], [3, 2, 2, 7]]
    # tileswrap reduces the offset mod 4 first, then wraps dim 0 with width 4: q = (15, 0).
    assert tileswrap(None, 4, [3.9, 0.2], [4, 0]) == [[0, 3, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]]
    assert tiles(None, 4, [3.9, 0.2]) == [[0, 3, 0], [1, 4, 0], [2, 4, 1], [3, 4, 2]]


def test_exactly_numtilings_distinct_active_tiles():
    rng = np.random.default_rng(0)
    for numtilings in (1, 3, 8, 16):
        coder = TileCoder((0, 0, 0), (1, 2, 3), tiles=(4, 5, 6), num_tilings=numtilings, iht_size=100_000)
        for x in rng.uniform(-0.5, 3.5, size=(50, 3)):
            active = coder.indices(x)
            assert active.shape == (numtilings,) and len(set(active.tolist())) == numtilings
            assert coder.dense(x).sum() == numtilings


def test_points_in_the_same_cell_share_every_tile():
    rng = np.random.default_rng(1)
    iht, n = IHT(100_000), 8
    for _ in range(100):
        q = rng.integers(-50, 50, size=3)
        a, b = (q + rng.uniform(0, 1, size=(2, 3))) / n  # same floor(f * n) in every dimension
        assert tiles(iht, n, a) == tiles(iht, n, b)
        assert tileswrap(iht, n, a, [5, 0, 7]) == tileswrap(iht, n, b, [5, 0, 7])


@pytest.mark.parametrize("dim", [0, 1, 2])
def test_shared_tiles_fall_linearly_with_displacement(dim):
    # Along dim i tiling t is offset by t*(2i+1)/n; for n = 8 the odd factor is coprime with n, so the offsets
    # mod n are a permutation of 0..n-1 and a shift of k/n tile widths leaves exactly n - k tilings unchanged.
    rng = np.random.default_rng(2)
    n, iht = 8, IHT(100_000)
    for _ in range(20):
        q = rng.integers(-40, 40, size=3)
        base = tiles(iht, n, (q + 0.5) / n)
        for k in range(n + 3):
            moved = q.copy()
            moved[dim] += k
            shared = len(set(base) & set(tiles(iht, n, (moved + 0.5) / n)))
            assert shared == max(n - k, 0), (q, k)  # k >= n: one tile width or more apart, nothing shared


def test_offsets_not_coprime_break_linear_overlap():
    # With n = 9 the offset factor 3 of dim 1 is not coprime with 9: the overlap after a 1/9 shift depends on
    # the point (3 or 0 tilings change), which is why tiles3's odd offsets suit power-of-two tilings.
    n, iht = 9, IHT(100_000)
    counts = set()
    for q1 in range(9):
        base, moved = (np.array([0, q1]) + 0.5) / n, (np.array([0, q1 + 1]) + 0.5) / n
        counts.add(len(set(tiles(iht, n, base)) & set(tiles(iht, n, moved))))
    assert counts == {6, 9}


def test_ints_give_disjoint_tiles():
    iht = IHT(4096)
    x = [2.3, 4.1]
    per_action = [set(tiles(iht, 8, x, [a])) for a in range(3)]
    assert all(len(s) == 8 for s in per_action)
    assert all(not (a & b) for a, b in itertools.combinations(per_action + [set(tiles(iht, 8, x))], 2))
    assert set(tiles(iht, 8, x, [np.int64(1)])) == per_action[1]


def test_iht_overflow_warns_once_counts_and_hashes_stably():
    iht = IHT(10)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first = tiles(iht, 8, [0.1, 0.1])  # 8 new tuples: 0..7
        second = tiles(iht, 8, [5.1, 5.1])  # 2 stored (8, 9), then 6 hashed
        again = tiles(iht, 8, [5.1, 5.1])  # hashed tuples are not stored: 6 more hashed lookups
    assert first == list(range(8)) and second[:2] == [8, 9]
    assert [str(w.message) for w in caught] == ["IHT of size 10 is full, starting to allow collisions"]
    assert iht.count() == 10 and iht.is_full() and iht.overfull_count == 12
    coords = tiles(None, 8, [5.1, 5.1])
    assert second[2:] == again[2:] == [stable_hash(c) % 10 for c in coords[2:]]
    assert tiles(10, 8, [5.1, 5.1]) == [stable_hash(c) % 10 for c in coords]  # plain int size: hash directly


def test_hashed_indices_do_not_depend_on_pythonhashseed():
    code = "from pglab.envs.tiles import tiles; print(tiles(4096, 8, [1.7, -3.2, 9.9], [2]))"
    outs = {
        subprocess.run(
            [sys.executable, "-c", code],
            env={**os.environ, "PYTHONHASHSEED": seed},
            capture_output=True,
            text=True,
        ).stdout.strip()
        for seed in ("1", "2")
    }
    assert outs == {str(tiles(4096, 8, [1.7, -3.2, 9.9], [2]))}


def test_readonly_lookup_does_not_grow_the_table():
    iht = IHT(64)
    seen = tiles(iht, 4, [1.0, 2.0])
    assert tiles(iht, 4, [1.0, 2.0], readonly=True) == seen
    assert tileswrap(iht, 4, [30.0, 2.0], [0, 0], readonly=True) == [None] * 4 and iht.count() == 4


@pytest.mark.filterwarnings("ignore:IHT of size")
@pytest.mark.parametrize("wrap", [False, (True, False, True)])
def test_batch_equals_sequential_calls(wrap):
    # Random points inside and outside the box, per-row ints, and a table small enough to overflow.
    rng = np.random.default_rng(3)
    xs = rng.uniform(-1.5, 2.5, size=(400, 3)) * [1.0, 2.0, 3.0]
    acts = rng.integers(0, 3, size=(400, 1))
    seq, bat = (
        TileCoder((0, 0, 0), (1, 2, 3), (3, 4, 5), num_tilings=8, iht_size=1500, wrap=wrap, bias=True)
        for _ in range(2)
    )
    expected = np.stack([seq.indices(x, a) for x, a in zip(xs, acts, strict=True)])
    np.testing.assert_array_equal(bat.indices_batch(xs, acts), expected)
    assert bat.iht.dictionary == seq.iht.dictionary and bat.iht.overfull_count == seq.iht.overfull_count > 0
    dense = bat.dense_batch(xs[:5], acts[:5])
    np.testing.assert_array_equal(
        dense, np.stack([seq.dense(x, a) for x, a in zip(xs[:5], acts[:5], strict=True)])
    )
    assert bat.indices_batch(np.empty((0, 3))).shape == (0, 9)


def test_batch_lookup_with_huge_coordinates_uses_row_keys():
    rows = np.array([[0, 2**61, -(2**61)], [1, -(2**61), 2**61], [0, 2**61, -(2**61)], [2, 0, 0]])
    batch, seq = IHT(16), IHT(16)
    np.testing.assert_array_equal(batch.get_indices(rows), [seq.get_index(tuple(r)) for r in rows.tolist()])


def test_tile_coder_scaling_matches_tiles():
    rng = np.random.default_rng(4)
    coder = TileCoder((-1.0, 10.0), (3.0, 12.0), tiles=(6, 3), num_tilings=4, iht_size=512)
    iht = IHT(512)
    for x in rng.uniform((-2, 9), (4, 13), size=(200, 2)):
        floats = [(x[0] + 1.0) / 4.0 * 6, (x[1] - 10.0) / 2.0 * 3]
        assert coder.indices(x).tolist() == tiles(iht, 4, floats)


def test_bias_unit_and_dense_vector():
    coder = mountain_car_coder(bias=True)
    x = np.array([-0.5, 0.01])
    active, dense = coder.indices(x), coder.dense(x)
    assert coder.n_active == 9 and coder.n_features == 4097 and active[-1] == 4096
    assert dense.dtype == np.float32 and dense.sum() == 9 and (dense[active] == 1).all() and dense[-1] == 1


def test_points_one_tile_apart_in_mountain_car_share_nothing():
    coder = mountain_car_coder()
    x = np.array([-0.9, 0.013])
    step = (MOUNTAIN_CAR_HIGH[0] - MOUNTAIN_CAR_LOW[0]) / 8
    assert not set(coder.indices(x)) & set(coder.indices(x + [step, 0.0]))
    assert len(set(coder.indices(x)) & set(coder.indices(x + [step / 8 * 3, 0.0]))) == 5


@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version")
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")
def test_mountain_car_wrapper_matches_the_raw_observations():
    assert np.allclose(MOUNTAIN_CAR_LOW, gym.make("MountainCar-v0").observation_space.low)
    assert np.allclose(MOUNTAIN_CAR_HIGH, gym.make("MountainCar-v0").observation_space.high)
    check_env(MountainCarTileFeatures(gym.make("MountainCar-v0")), skip_render_check=True)
    wrapped = MountainCarTileFeatures(gym.make("MountainCar-v0"))
    raw_env, coder = gym.make("MountainCar-v0"), mountain_car_coder()
    obs, raw = wrapped.reset(seed=5)[0], raw_env.reset(seed=5)[0]
    raws = [raw]
    for a in [2, 0, 1, 2, 2, 0] * 30:
        assert obs in wrapped.observation_space and obs.sum() == 8
        np.testing.assert_array_equal(np.flatnonzero(obs), np.sort(mountain_car_tiles(coder, raw)))
        obs, raw = wrapped.step(a)[0], raw_env.step(a)[0]
        raws.append(raw)
    # The wrapper's table was filled in the same order, so the batched function agrees with it.
    np.testing.assert_array_equal(
        mountain_car_tiles(wrapped.coder, np.array(raws)), mountain_car_tiles(coder, np.array(raws))
    )


def test_mountain_car_float32_bounds_are_clipped():
    coder = mountain_car_coder()
    left_wall = np.array([-1.2, 0.0], dtype=np.float32)  # float32(-1.2) < -1.2
    assert coder.indices(left_wall).tolist() == coder.indices([-1.2, 0.0]).tolist()


@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version")
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")
def test_pendulum_wrapper_matches_the_env_state():
    assert PENDULUM_HIGH[1] == gym.make("Pendulum-v1").unwrapped.max_speed
    check_env(PendulumTileFeatures(gym.make("Pendulum-v1")), skip_render_check=True)
    wrapped = PendulumTileFeatures(gym.make("Pendulum-v1"), coder=pendulum_coder(bias=True))
    raw_env, coder = gym.make("Pendulum-v1"), pendulum_coder(bias=True)
    obs, raw = wrapped.reset(seed=6)[0], raw_env.reset(seed=6)[0]
    for u in np.linspace(-2, 2, 60):
        assert obs in wrapped.observation_space and obs.sum() == 9
        np.testing.assert_array_equal(np.flatnonzero(obs), np.sort(pendulum_tiles(coder, raw)))
        theta, theta_dot = raw_env.unwrapped.state  # float64 state behind the float32 observation
        angle, velocity = pendulum_state(raw)
        assert (
            abs(math.remainder(angle - angle_normalize(theta), 2 * math.pi)) < 1e-6
            and -math.pi <= angle <= math.pi
        )
        assert math.isclose(velocity, theta_dot, rel_tol=1e-6, abs_tol=1e-6)
        obs, raw = wrapped.step([u])[0], raw_env.step([u])[0]


def test_pendulum_angle_wraps_around():
    eps = 1e-3
    near = [np.array([math.cos(t), math.sin(t), 1.0]) for t in (math.pi - eps, -math.pi + eps)]
    wrapped = pendulum_coder()
    a, b = (set(pendulum_tiles(wrapped, o).tolist()) for o in near)
    assert len(a & b) >= 7  # 2 eps is 0.0025 tile widths: at most one tiling changes
    unwrapped = TileCoder((-math.pi, -8), (math.pi, 8), 8, 8)
    a, b = (set(unwrapped.indices(pendulum_state(o)).tolist()) for o in near)
    assert not a & b
    np.testing.assert_array_equal(
        pendulum_tiles(wrapped, np.stack(near)), [pendulum_tiles(wrapped, o) for o in near]
    )


@pytest.mark.parametrize(
    "call, error, match",
    [
        (lambda: tiles(IHT(8), 0, [0.1]), ValueError, "numtilings must be >= 1, got 0"),
        (lambda: tiles(IHT(8), 2.5, [0.1]), TypeError, "numtilings must be an int"),
        (lambda: tiles(IHT(8), 4, [0.1, float("nan")]), ValueError, "floats must be finite"),
        (lambda: tileswrap(IHT(8), 4, [math.inf], [2]), ValueError, "floats must be finite"),
        (lambda: tiles(IHT(8), 4, [0.1], ints=[0.5]), TypeError, "ints must be integers"),
        (lambda: tiles("iht", 4, [0.1]), TypeError, "iht_or_size must be an IHT"),
        (lambda: tileswrap(IHT(8), 4, [0.1], [2, 2]), ValueError, "wrapwidths has 2 entries for 1 floats"),
        (lambda: tileswrap(IHT(8), 4, [0.1], [-2]), ValueError, "wrapwidths must be positive ints"),
        (lambda: IHT(0), ValueError, "IHT.size must be an int >= 1, got 0"),
        (lambda: TileCoder((0, 0), (1, 1, 1)), ValueError, "TileCoder.high must have 2 entries"),
        (lambda: TileCoder((0, 1), (1, 1)), ValueError, "TileCoder.high must be > low"),
        (lambda: TileCoder((0, 0), (1, 1), tiles=(4, 0)), ValueError, "TileCoder.tiles must be >= 1"),
        (lambda: TileCoder((0, 0), (1, 1), tiles=2.5), TypeError, "TileCoder.tiles must be integers"),
        (lambda: TileCoder((0, 0), (1, 1), num_tilings=0), ValueError, "numtilings must be >= 1"),
        (lambda: TileCoder((0, 0), (1, np.nan)), ValueError, "TileCoder.low and high must be finite"),
        (lambda: TileCoder((0, 0), (1, 1)).indices([0.5, np.nan]), ValueError, "x must be finite"),
        (lambda: TileCoder((0, 0), (1, 1)).indices([0.5]), ValueError, "x must have 2 entries"),
        (lambda: TileCoder((0, 0), (1, 1)).indices_batch([[0.5, np.nan]]), ValueError, "xs must be finite"),
        (
            lambda: TileCoder((0, 0), (1, 1)).indices_batch([0.5, 0.5]),
            ValueError,
            r"xs must have shape \(N, 2\)",
        ),
        (
            lambda: TileCoder((0, 0), (1, 1)).indices_batch([[0.5, 0.5]], [0.5]),
            TypeError,
            "ints must be integers",
        ),
        (lambda: pendulum_state(np.zeros(2)), ValueError, r"obs must have shape \(3,\)"),
        (lambda: MountainCarTileFeatures(gym.make("CartPole-v1")), ValueError, r"shape \(2,\)"),
        (lambda: PendulumTileFeatures(gym.make("MountainCar-v0")), ValueError, r"shape \(3,\)"),
    ],
)
def test_bad_input_raises_clear_errors(call, error, match):
    with pytest.raises(error, match=match):
        call()
