"""Tile coding with Sutton's tiles3 semantics, a vectorised coder for RL, and feature wrappers.

``IHT``, ``tiles`` and ``tileswrap`` reproduce tiles3 (incompleteideas.net/tiles/tiles3.html; Sutton & Barto
§9.5.4): input ``f_i`` is quantised to ``q_i = floor(f_i * numtilings)``; tiling ``t`` is displaced by
``t/numtilings`` of a tile width times the odd vector (1, 3, 5, ...); the tuple ``(t, coords..., ints...)``
is mapped to a consecutive index by the index hash table. Inputs are pre-scaled so that 1.0 is one tile width.

Deviations from tiles3 (only hashed indices differ; while an IHT has room every index is tiles3's):

- When the IHT is full, or when a plain ``int`` size is given, tiles3 falls back to Python's ``hash`` of the
  coordinate tuple. That value is implementation-defined (tuple hashing changed in CPython 3.8, and hashes of
  ``str`` depend on ``PYTHONHASHSEED``), so here the fallback is :func:`stable_hash`, a fixed 64-bit FNV-1a +
  splitmix64 hash of the integer coordinates: the same indices in every process and Python version.
- The "IHT full" message is a one-time ``RuntimeWarning`` per table instead of a ``print``; every hashed
  lookup is counted in ``IHT.overfull_count`` (as tiles3's ``overfullCount``).
- Bad input raises ``ValueError``/``TypeError`` naming the argument (tiles3 fails deep inside ``floor``);
  ``ints`` must be integers (e.g. an action index).

:class:`TileCoder` scales a box ``[low, high]`` to ``tiles`` tiles per dimension and calls the same
semantics, one point at a time (pure Python, ~10 µs) or for a batch (numpy); both assign IHT indices in the
same order, so a batch equals the sequence of single calls. The Mountain Car and Pendulum helpers build the
coders of seed 000 (Ex. 3 and 4) and gymnasium wrappers producing dense binary features.
"""

from __future__ import annotations

import functools
import itertools
import math
import operator
import warnings
from collections.abc import Callable, Sequence

import gymnasium as gym
import numpy as np

from pglab.validation import check_int

_MASK64 = (1 << 64) - 1
_FNV_OFFSET = 0xCBF29CE484222325
_FNV_PRIME = 0x100000001B3


def stable_hash(coords: Sequence[int]) -> int:
    """A process- and version-independent 64-bit hash of a tuple of ints (FNV-1a, splitmix64 finaliser)."""
    h = _FNV_OFFSET
    for c in coords:
        h = ((h ^ (c & _MASK64)) * _FNV_PRIME) & _MASK64
    h = ((h ^ (h >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    h = ((h ^ (h >> 27)) * 0x94D049BB133111EB) & _MASK64
    return h ^ (h >> 31)


class IHT:
    """Index hash table: coordinate tuple -> consecutive index 0, 1, 2, ... in order of first request.

    When ``size`` indices are taken, new tuples are hashed (``stable_hash(coords) % size``) and may collide;
    the first such lookup warns once and each one increments ``overfull_count``.
    """

    def __init__(self, size: int):
        self.size = check_int("IHT", "size", size, 1)
        self.overfull_count = 0
        self.dictionary: dict[tuple[int, ...], int] = {}

    def count(self) -> int:
        """Number of stored tuples (indices handed out without collision)."""
        return len(self.dictionary)

    def is_full(self) -> bool:
        return len(self.dictionary) >= self.size

    def get_index(self, coords: tuple[int, ...], readonly: bool = False) -> int | None:
        """Index of ``coords``; a new tuple gets the next free index (``None`` if ``readonly``)."""
        index = self.dictionary.get(coords)
        if index is not None:
            return index
        if readonly:
            return None
        count = len(self.dictionary)
        if count < self.size:
            self.dictionary[coords] = count
            return count
        if self.overfull_count == 0:
            warnings.warn(
                f"IHT of size {self.size} is full, starting to allow collisions", RuntimeWarning, stacklevel=2
            )
        self.overfull_count += 1
        return stable_hash(coords) % self.size

    def get_indices(self, rows: np.ndarray) -> np.ndarray:
        """``get_index`` of every row of an int array, in row order, as ``len(rows)`` sequential calls would.

        Each distinct row is looked up once, in order of first appearance, so indices and ``overfull_count``
        equal those of the sequential calls.
        """
        rows = np.asarray(rows, dtype=np.int64)
        if rows.ndim != 2:
            raise ValueError(f"IHT.get_indices: rows must be a 2-D int array, got shape {rows.shape}")
        low = rows.min(axis=0, initial=0)
        spans = [h - lo + 1 for lo, h in zip(low.tolist(), rows.max(axis=0, initial=0).tolist(), strict=True)]
        if math.prod(spans) < 2**63:  # fast path: one mixed-radix int64 key per row, a 1-D unique
            strides = np.cumprod([1, *spans[:-1]], dtype=np.int64)
            _, first, inverse, counts = np.unique(
                (rows - low) @ strides, return_index=True, return_inverse=True, return_counts=True
            )
            unique = rows[first]
        else:
            unique, first, inverse, counts = np.unique(
                rows, axis=0, return_index=True, return_inverse=True, return_counts=True
            )
        keys = unique.tolist()
        out = np.empty(len(keys), dtype=np.int64)
        for u in np.argsort(first, kind="stable").tolist():
            before = self.overfull_count
            out[u] = self.get_index(tuple(keys[u]))
            if self.overfull_count > before:  # a hashed tuple is never stored: every occurrence is a lookup
                self.overfull_count += int(counts[u]) - 1
        return out[inverse.reshape(-1)]


def _check_numtilings(numtilings: int) -> int:
    if isinstance(numtilings, bool) or not isinstance(numtilings, (int, np.integer)):
        raise TypeError(f"numtilings must be an int, got {type(numtilings).__name__} {numtilings!r}")
    if numtilings < 1:
        raise ValueError(f"numtilings must be >= 1, got {numtilings}")
    return int(numtilings)


def _check_table(iht_or_size: IHT | int | None) -> IHT | int | None:
    if iht_or_size is None or isinstance(iht_or_size, IHT):
        return iht_or_size
    if isinstance(iht_or_size, (int, np.integer)) and not isinstance(iht_or_size, bool) and iht_or_size >= 1:
        return int(iht_or_size)
    raise TypeError(f"iht_or_size must be an IHT, an int >= 1 or None, got {iht_or_size!r}")


def _quantise(floats: Sequence[float], numtilings: int) -> list[int]:
    qfloats = []
    for f in floats:
        f = float(f)
        if not math.isfinite(f):
            raise ValueError(f"floats must be finite, got {list(floats)!r}")
        qfloats.append(math.floor(f * numtilings))
    return qfloats


def _check_ints(ints: Sequence[int]) -> list[int]:
    try:
        return [operator.index(i) for i in ints]
    except TypeError:
        raise TypeError(f"ints must be integers (e.g. an action index), got {list(ints)!r}") from None


@functools.lru_cache(maxsize=64)
def _offsets(numtilings: int, n_dims: int, wrapping: bool) -> tuple[tuple[int, ...], ...]:
    """``offsets[i][t]``: displacement of tiling t on dimension i in 1/numtilings tile widths, ``t*(1+2i)``.

    tileswrap reduces it mod numtilings, which relabels a tiling's coordinates (so that ``c mod width`` is a
    whole number of revolutions) without moving its tiles.
    """
    return tuple(
        tuple(t * (1 + 2 * i) % numtilings if wrapping else t * (1 + 2 * i) for t in range(numtilings))
        for i in range(n_dims)
    )


def _tile_indices(table, numtilings, qfloats, offsets, wrapwidths, ints, readonly=False) -> list:
    """The tiles3 loop: tuple ``(t, [(q_i + b_ti) // numtilings] mod width_i ..., ints...)`` -> ``table``."""
    columns = []  # coordinate of every tiling, one dimension at a time (faster than one tiling at a time)
    for q, offs, width in zip(qfloats, offsets, wrapwidths, strict=True):
        column = [(q + b) // numtilings for b in offs]
        columns.append([c % width for c in column] if width else column)
    keys = list(
        zip(range(numtilings), *columns, *map(itertools.repeat, ints), strict=False)
    )  # repeat: endless
    if table is None:
        return [list(key) for key in keys]
    if isinstance(table, IHT):  # inline lookup of stored tuples: the hot path of TileCoder.indices
        stored, result = table.dictionary.get, []
        for key in keys:
            index = stored(key)
            result.append(table.get_index(key, readonly) if index is None else index)
        return result
    return [stable_hash(key) % table for key in keys]


def tiles(
    iht_or_size: IHT | int | None,
    numtilings: int,
    floats: Sequence[float],
    ints: Sequence[int] = (),
    readonly: bool = False,
) -> list:
    """tiles3 ``tiles``: ``numtilings`` indices of the tiles containing ``floats`` (1.0 = one tile width).

    Tiling ``t`` has coordinate ``(q_i + t*(1+2i)) // numtilings`` on dimension ``i``. With an ``IHT`` the
    result is a list of ints (``None`` for unseen tiles if ``readonly``); with an int size, hashed indices;
    with ``None``, the raw coordinate lists ``[t, c_0, ..., ints...]``.
    """
    table, numtilings = _check_table(iht_or_size), _check_numtilings(numtilings)
    qfloats = _quantise(floats, numtilings)
    wrapwidths = [0] * len(qfloats)
    offsets = _offsets(numtilings, len(qfloats), False)
    return _tile_indices(table, numtilings, qfloats, offsets, wrapwidths, _check_ints(ints), readonly)


def tileswrap(
    iht_or_size: IHT | int | None,
    numtilings: int,
    floats: Sequence[float],
    wrapwidths: Sequence[int | None],
    ints: Sequence[int] = (),
    readonly: bool = False,
) -> list:
    """tiles3 ``tileswrap``: as :func:`tiles`, but dimension ``i`` wraps around after ``wrapwidths[i]`` tiles.

    The coordinate is ``c = (q_i + (t*(1+2i) mod numtilings)) // numtilings``, then ``c mod width`` where the
    width is truthy; ``0``/``False``/``None`` (or a missing trailing entry) means no wrap. Use it for angles
    with width = tiles per revolution.
    """
    table, numtilings = _check_table(iht_or_size), _check_numtilings(numtilings)
    qfloats = _quantise(floats, numtilings)
    if len(wrapwidths) > len(qfloats):
        raise ValueError(
            f"wrapwidths has {len(wrapwidths)} entries for {len(qfloats)} floats: {wrapwidths!r}"
        )
    for width in wrapwidths:
        if width and (isinstance(width, bool) or not isinstance(width, (int, np.integer)) or width < 0):
            raise ValueError(f"wrapwidths must be positive ints or 0/False/None, got {wrapwidths!r}")
    widths = [int(w) if w else 0 for w in wrapwidths] + [0] * (len(qfloats) - len(wrapwidths))
    offsets = _offsets(numtilings, len(qfloats), True)
    return _tile_indices(table, numtilings, qfloats, offsets, widths, _check_ints(ints), readonly)


def _as_tuple(name: str, value, n: int | None, kind: type) -> tuple:
    """A scalar broadcast to ``n`` entries, or a 1-D sequence of ``n`` entries, each of type ``kind``."""
    arr = np.asarray(value)
    if arr.ndim > 1 or arr.size == 0:
        raise ValueError(f"TileCoder.{name} must be a scalar or a 1-D sequence, got {value!r}")
    values = arr.reshape(-1).tolist()
    if n is not None and len(values) == 1:
        values = values * n
    if n is not None and len(values) != n:
        raise ValueError(f"TileCoder.{name} must have {n} entries (one per dimension), got {value!r}")
    if kind is int and not all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        raise TypeError(f"TileCoder.{name} must be integers, got {value!r}")
    if kind is float and not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        raise TypeError(f"TileCoder.{name} must be real numbers, got {value!r}")
    return tuple(kind(v) for v in values)


class TileCoder:
    """Tile coding of the box ``[low, high]`` with ``tiles`` tiles per dimension and ``num_tilings`` tilings.

    Dimension ``i`` is scaled to ``f_i = (x_i - low_i) / (high_i - low_i) * tiles_i`` and coded with
    :func:`tiles` (or :func:`tileswrap` with width ``tiles_i`` on dimensions where ``wrap[i]``, so that
    ``low_i`` and ``high_i`` are the same point). Points outside the box still get tiles of the infinite
    tilings. Active indices lie in ``[0, iht_size)``; with ``bias`` an always-active unit ``iht_size`` is
    appended, so there are ``n_active = num_tilings + bias`` of ``n_features = iht_size + bias``.
    ``ints`` (e.g. an action) select disjoint tiles in the same table. ``clip`` clips non-wrapped
    dimensions into ``[low, high]`` first: gymnasium's float32 observations round the bounds outwards
    (float32(-1.2) < -1.2), which would otherwise open a spurious row of edge tiles.
    """

    def __init__(
        self,
        low: Sequence[float],
        high: Sequence[float],
        tiles: int | Sequence[int] = 8,
        num_tilings: int = 8,
        iht_size: int = 4096,
        wrap: bool | Sequence[bool] = False,
        bias: bool = False,
        clip: bool = False,
    ):
        self.low = _as_tuple("low", low, None, float)
        self.n_dims = len(self.low)
        self.high = _as_tuple("high", high, self.n_dims, float)
        if not all(math.isfinite(v) for v in self.low + self.high):
            raise ValueError(f"TileCoder.low and high must be finite, got low={low!r}, high={high!r}")
        if not all(h > lo for lo, h in zip(self.low, self.high, strict=True)):
            raise ValueError(
                f"TileCoder.high must be > low in every dimension, got low={low!r}, high={high!r}"
            )
        self.tiles = _as_tuple("tiles", tiles, self.n_dims, int)
        if not all(n >= 1 for n in self.tiles):
            raise ValueError(f"TileCoder.tiles must be >= 1 in every dimension, got {tiles!r}")
        self.wrap = _as_tuple("wrap", wrap, self.n_dims, bool)
        self.num_tilings = _check_numtilings(num_tilings)
        self.iht = IHT(iht_size)
        self.bias = bool(bias)
        self.clip = bool(clip)
        self.n_active = self.num_tilings + self.bias
        self.n_features = self.iht.size + self.bias
        self._width = tuple(h - lo for lo, h in zip(self.low, self.high, strict=True))
        self._wrapwidths = [n if w else 0 for n, w in zip(self.tiles, self.wrap, strict=True)]
        self._offsets = _offsets(self.num_tilings, self.n_dims, any(self.wrap))  # tileswrap's if any wraps
        # Clip interval per dimension (infinite where not clipped, i.e. without clip or on a wrapped dim).
        clip_dims = [self.clip and not w for w in self.wrap]
        self._clip_low = tuple(lo if c else -math.inf for lo, c in zip(self.low, clip_dims, strict=True))
        self._clip_high = tuple(h if c else math.inf for h, c in zip(self.high, clip_dims, strict=True))
        self._dims = tuple(
            zip(self._clip_low, self._clip_high, self.low, self._width, self.tiles, strict=True)
        )

    def _quantise(self, x) -> list[int]:
        """``q_i = floor(f_i * num_tilings)`` of one point, with tiles3's and ``indices_batch``'s float ops."""
        values = x.tolist() if isinstance(x, np.ndarray) else list(x)
        if len(values) != self.n_dims:
            raise ValueError(f"TileCoder: x must have {self.n_dims} entries, got {x!r}")
        if not all(map(math.isfinite, values)):
            raise ValueError(f"TileCoder: x must be finite, got {x!r}")
        t = self.num_tilings
        return [
            math.floor((min(max(v, a), b) - lo) / w * n * t)
            for v, (a, b, lo, w, n) in zip(values, self._dims, strict=True)
        ]

    def indices(self, x: Sequence[float], ints: Sequence[int] = ()) -> np.ndarray:
        """Active feature indices of one point ``x`` (shape ``(n_dims,)``): int64 array of ``n_active``."""
        q, ints = self._quantise(x), _check_ints(ints)
        active = _tile_indices(self.iht, self.num_tilings, q, self._offsets, self._wrapwidths, ints)
        if self.bias:
            active.append(self.iht.size)
        return np.array(active, dtype=np.int64)

    def indices_batch(self, xs: np.ndarray, ints: Sequence[int] | np.ndarray = ()) -> np.ndarray:
        """Active indices of each row of ``xs`` (shape ``(N, n_dims)``): int64 array ``(N, n_active)``.

        ``ints`` is one sequence for all rows or an ``(N, m)`` int array. Equal to ``N`` calls of ``indices``.
        """
        xs = np.asarray(xs, dtype=np.float64)
        if xs.ndim != 2 or xs.shape[1] != self.n_dims:
            raise ValueError(f"TileCoder: xs must have shape (N, {self.n_dims}), got {xs.shape}")
        if not np.isfinite(xs).all():
            bad = xs[~np.isfinite(xs).all(axis=1)][0]
            raise ValueError(f"TileCoder: xs must be finite, got a row {bad.tolist()!r}")
        n = len(xs)
        xs = np.clip(xs, self._clip_low, self._clip_high)
        scaled = (xs - np.array(self.low)) / np.array(self._width) * np.array(self.tiles, dtype=np.float64)
        q = np.floor(scaled * self.num_tilings)
        if np.abs(q).max(initial=0.0) >= 2.0**62:
            raise ValueError("TileCoder: xs is too far outside [low, high] to be coded in int64")
        offsets = np.array(self._offsets, dtype=np.int64).T  # (num_tilings, n_dims)
        coords = (q.astype(np.int64)[:, None, :] + offsets[None]) // self.num_tilings
        for i, width in enumerate(self._wrapwidths):
            if width:
                coords[:, :, i] %= width
        ints_rows = self._ints_rows(ints, n)
        tiling = np.broadcast_to(np.arange(self.num_tilings)[None, :, None], (n, self.num_tilings, 1))
        m = ints_rows.shape[1]
        extra = np.broadcast_to(ints_rows[:, None, :], (n, self.num_tilings, m))
        rows = np.concatenate([tiling, coords, extra], axis=2).reshape(
            n * self.num_tilings, 1 + self.n_dims + m
        )
        active = self.iht.get_indices(rows).reshape(n, self.num_tilings)
        if self.bias:
            active = np.concatenate([active, np.full((n, 1), self.iht.size, dtype=np.int64)], axis=1)
        return active

    @staticmethod
    def _ints_rows(ints: Sequence[int] | np.ndarray, n: int) -> np.ndarray:
        """``ints`` as an ``(n, m)`` int64 array: one sequence repeated, or one row per point."""
        arr = np.asarray(ints)
        if arr.size == 0:
            return np.empty((n, 0), dtype=np.int64)
        if not np.issubdtype(arr.dtype, np.integer):
            raise TypeError(f"ints must be integers (e.g. an action index), got {ints!r}")
        if arr.ndim == 1:
            return np.broadcast_to(arr.astype(np.int64), (n, len(arr)))
        if arr.ndim == 2 and arr.shape[0] == n:
            return arr.astype(np.int64)
        raise ValueError(
            f"TileCoder: ints must be one sequence or an array with {n} rows, got shape {arr.shape}"
        )

    def dense(self, x: Sequence[float], ints: Sequence[int] = ()) -> np.ndarray:
        """Binary float32 feature vector of length ``n_features`` (an index hit twice by a collision is 1)."""
        out = np.zeros(self.n_features, dtype=np.float32)
        out[self.indices(x, ints)] = 1.0
        return out

    def dense_batch(self, xs: np.ndarray, ints: Sequence[int] | np.ndarray = ()) -> np.ndarray:
        """Binary float32 features of each row of ``xs``: shape ``(N, n_features)``."""
        active = self.indices_batch(xs, ints)
        out = np.zeros((len(active), self.n_features), dtype=np.float32)
        np.put_along_axis(out, active, 1.0, axis=1)
        return out


# ---------------------------------------------------------------------------------------------------------
# Mountain Car (seed 000 Ex. 3) and Pendulum (seed 000 Ex. 4)

#: gymnasium MountainCar-v0 observation bounds: position [min_position, max_position], velocity ±max_speed.
MOUNTAIN_CAR_LOW = (-1.2, -0.07)
MOUNTAIN_CAR_HIGH = (0.6, 0.07)
#: Pendulum-v1 state (θ, θ̇): θ = atan2(sin θ, cos θ) ∈ [-π, π] (wrapped), θ̇ ∈ ±max_speed = ±8.
PENDULUM_LOW = (-math.pi, -8.0)
PENDULUM_HIGH = (math.pi, 8.0)


def mountain_car_coder(
    num_tilings: int = 8, tiles: int = 8, iht_size: int = 4096, bias: bool = False
) -> TileCoder:
    """Coder of MountainCar-v0's (position, velocity).

    Defaults: 8 tilings of 8×8 tiles and IHT 4096, Sutton & Barto's Mountain Car coder (§10.1, p. 246 footnote:
    ``tiles(IHT(4096), 8, [8*x/(0.5+1.2), 8*xdot/(0.07+0.07)], A)``), which seed 000 Ex. 3 uses. Differences:
    gymnasium's bounds (position up to 0.6, not the book's 0.5), a grid starting at ``low`` (the book omits
    the shift), and no action int (learners keep per-action weights; pass ``ints=[a]`` for the book's
    disjoint per-action tiles). ``bias=True`` appends an always-on unit (as Off-PAC Mountain Car setups do).
    """
    return TileCoder(MOUNTAIN_CAR_LOW, MOUNTAIN_CAR_HIGH, tiles, num_tilings, iht_size, bias=bias, clip=True)


def pendulum_coder(
    num_tilings: int = 8, tiles: int = 8, iht_size: int = 4096, bias: bool = False
) -> TileCoder:
    """Coder of Pendulum-v1's (θ, θ̇) with θ wrapped (``tileswrap``, ``tiles`` tiles per revolution).

    Seed 000 Ex. 4 tiles (angle, angular velocity) without fixing the grid; the defaults (8 tilings of 8×8
    tiles, IHT 4096) are the Mountain Car ones, and a common choice for tile-coded pendulum swing-up.
    """
    return TileCoder(
        PENDULUM_LOW, PENDULUM_HIGH, tiles, num_tilings, iht_size, wrap=(True, False), bias=bias, clip=True
    )


def pendulum_state(obs: np.ndarray) -> np.ndarray:
    """Pendulum-v1 observation(s) ``(..., 3)`` = (cos θ, sin θ, θ̇) -> ``(..., 2)`` = (θ, θ̇), θ ∈ [-π, π]."""
    obs = np.asarray(obs, dtype=np.float64)
    if obs.ndim not in (1, 2) or obs.shape[-1] != 3:
        raise ValueError(f"pendulum_state: obs must have shape (3,) or (N, 3), got {obs.shape}")
    if obs.ndim == 1:  # one observation: skip np.stack (3x faster), same arctan2
        return np.array([np.arctan2(obs[1], obs[0]), obs[2]])
    return np.stack([np.arctan2(obs[:, 1], obs[:, 0]), obs[:, 2]], axis=1)


def _active(coder: TileCoder, states: np.ndarray) -> np.ndarray:
    if states.ndim == 1:
        return coder.indices(states)
    if states.ndim == 2:
        return coder.indices_batch(states)
    raise ValueError(f"observations must have shape (n_dims,) or (N, n_dims), got {states.shape}")


def mountain_car_tiles(coder: TileCoder, obs: np.ndarray) -> np.ndarray:
    """Active indices of a MountainCar-v0 observation ``(2,)`` -> ``(n_active,)``, or a batch ``(N, 2)``."""
    return _active(coder, np.asarray(obs))  # float32 -> Python float is exact: no float64 copy needed


def pendulum_tiles(coder: TileCoder, obs: np.ndarray) -> np.ndarray:
    """Active indices of a Pendulum-v1 observation ``(3,)`` -> ``(n_active,)``, or a batch ``(N, 3)``."""
    return _active(coder, pendulum_state(obs))


class TileFeatures(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """Replace the observation by ``coder.dense(to_state(obs))``: float32 binary, ``Box(0, 1, (n_features,))``.

    The coder's IHT grows as states are visited; share one ``coder`` between a training env and its
    evaluation env so that both use the same indices.
    """

    def __init__(self, env: gym.Env, coder: TileCoder, to_state: Callable[[np.ndarray], np.ndarray]):
        # Recorded (not copied) so that an env re-made from its spec shares this coder; subclasses record first.
        gym.utils.RecordConstructorArgs.__init__(self, coder=coder, to_state=to_state, _disable_deepcopy=True)
        gym.ObservationWrapper.__init__(self, env)
        self.coder = coder
        self.to_state = to_state
        self.observation_space = gym.spaces.Box(0.0, 1.0, (coder.n_features,), np.float32)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return self.coder.dense(self.to_state(observation))


def _check_obs_shape(env: gym.Env, shape: tuple[int, ...], wrapper: str) -> None:
    if env.observation_space.shape != shape:
        raise ValueError(
            f"{wrapper} needs an observation space of shape {shape}, got {env.observation_space} from {env}"
        )


class MountainCarTileFeatures(TileFeatures):
    """MountainCar-v0 with tile-coded observations (default coder: :func:`mountain_car_coder`)."""

    def __init__(self, env: gym.Env, coder: TileCoder | None = None):
        _check_obs_shape(env, (2,), "MountainCarTileFeatures")
        gym.utils.RecordConstructorArgs.__init__(self, coder=coder, _disable_deepcopy=True)
        super().__init__(env, coder if coder is not None else mountain_car_coder(), np.asarray)


class PendulumTileFeatures(TileFeatures):
    """Pendulum-v1 with tile-coded (θ, θ̇) observations (default coder: :func:`pendulum_coder`)."""

    def __init__(self, env: gym.Env, coder: TileCoder | None = None):
        _check_obs_shape(env, (3,), "PendulumTileFeatures")
        gym.utils.RecordConstructorArgs.__init__(self, coder=coder, _disable_deepcopy=True)
        super().__init__(env, coder if coder is not None else pendulum_coder(), pendulum_state)
