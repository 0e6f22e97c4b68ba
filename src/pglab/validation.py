"""Config validation shared by every algorithm's ``__post_init__``.

Each check raises ``TypeError`` for a value of the wrong type and ``ValueError`` for a wrong value, with a
message ``"{owner}.{name} must be ..., got {value!r}"`` that names the field, the bad value and what is
allowed. ``bool`` is never accepted as a number; numpy integer and floating scalars are.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable

import numpy as np


def _interval(low, high, low_open: bool, high_open: bool) -> str:
    """``[low, high]`` style text; an infinite end is always open."""
    left = "(-inf" if low is None else f"{'(' if low_open else '['}{low}"
    right = "inf)" if high is None else f"{high}{')' if high_open else ']'}"
    return f"{left}, {right}"


def check_int(owner: str, name: str, value, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an int, if it is an int (or numpy integer) in ``[low, high]``; ``None`` = unbounded."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(f"{owner}.{name} must be an int, got {type(value).__name__} {value!r}")
    if (low is not None and value < low) or (high is not None and value > high):
        if high is None:
            allowed = f">= {low}"
        elif low is None:
            allowed = f"<= {high}"
        else:
            allowed = f"in [{low}, {high}]"
        raise ValueError(f"{owner}.{name} must be an int {allowed}, got {value!r}")
    return int(value)


def check_real(
    owner: str,
    name: str,
    value,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """``value`` as a float, if it is a finite real number between ``low`` and ``high`` (closed unless open)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(f"{owner}.{name} must be a real number, got {type(value).__name__} {value!r}")
    allowed = _interval(low, high, low_open, high_open)
    if not math.isfinite(value):
        raise ValueError(f"{owner}.{name} must be a finite number in {allowed}, got {value!r}")
    below = low is not None and (value <= low if low_open else value < low)
    above = high is not None and (value >= high if high_open else value > high)
    if below or above:
        raise ValueError(f"{owner}.{name} must be in {allowed}, got {value!r}")
    return float(value)


def check_choice(owner: str, name: str, value, allowed: tuple[str, ...]) -> str:
    """``value``, if it is one of ``allowed``."""
    if value not in allowed:
        raise ValueError(f"{owner}.{name} must be one of {allowed}, got {value!r}")
    return value


def check_widths(owner: str, name: str, value, *, allow_empty: bool = False) -> tuple[int, ...]:
    """Hidden-layer widths: a tuple (non-empty unless ``allow_empty``) of ints >= 1."""
    what = "a tuple" if allow_empty else "a non-empty tuple"
    if not isinstance(value, tuple) or not all(
        isinstance(w, int | np.integer) and not isinstance(w, bool) for w in value
    ):
        raise TypeError(f"{owner}.{name} must be {what} of ints >= 1, got {value!r}")
    if (not value and not allow_empty) or any(w < 1 for w in value):
        raise ValueError(f"{owner}.{name} must be {what} of ints >= 1, got {value!r}")
    return tuple(int(w) for w in value)


def check_seeds(seeds: Iterable[int]) -> list[int]:
    """``seeds`` as a list of ints, if it is a non-empty collection of non-negative ints."""
    if isinstance(seeds, str) or not isinstance(seeds, Iterable):
        raise TypeError(f"seeds must be a non-empty list of non-negative ints, got {seeds!r}")
    seeds = list(seeds)
    if not seeds:
        raise ValueError("seeds must be a non-empty list of non-negative ints, got []")
    for seed in seeds:
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
            raise TypeError(f"seeds must be non-negative ints, got {type(seed).__name__} {seed!r}")
        if seed < 0:
            raise ValueError(f"seeds must be non-negative ints, got {seed!r}")
    return [int(seed) for seed in seeds]


def check_env_kwargs(owner: str, env_kwargs) -> None:
    """Raise unless ``env_kwargs`` is a tuple of (str, JSON-serialisable value) pairs."""
    pairs_ok = isinstance(env_kwargs, tuple) and all(
        isinstance(p, tuple) and len(p) == 2 and isinstance(p[0], str) for p in env_kwargs
    )
    if not pairs_ok:
        raise TypeError(
            f"{owner}.env_kwargs must be a tuple of (name, value) pairs, e.g. (('action_bound', None),), "
            f"got {env_kwargs!r}"
        )
    try:
        json.dumps(env_kwargs)
    except TypeError as err:
        raise TypeError(
            f"{owner}.env_kwargs values must be JSON-serialisable, got {env_kwargs!r}: {err}"
        ) from None


def check_env_id(owner: str, name: str, value) -> str:
    """``value``, if it is the id of a registered gymnasium env (pglab's own register on ``import pglab``)."""
    import gymnasium as gym

    if not isinstance(value, str) or not value:
        raise TypeError(f"{owner}.{name} must be a non-empty gymnasium env id string, got {value!r}")
    if value not in gym.registry:
        raise ValueError(
            f"{owner}.{name} must be a registered gymnasium env id, e.g. 'CartPole-v1', got {value!r}"
        )
    return value
