"""Self-checks for the lab exercises: one module per lab, one ``exercise_N`` function per exercise.

A check calls the student's function (or takes their value) on fixed inputs, compares it with pglab's reference
and, when they differ, raises :class:`ExerciseError` saying in one or two sentences *what* is wrong (a shape, a
sign, an off-by-one in the returns-to-go), recognised by comparing with the typical wrong answers. A correct
answer prints one line. In a notebook::

    from pglab.checks import lab01_reinforce_cartpole as check
    check.exercise_2(returns_to_go, standardized)
"""

from __future__ import annotations

from typing import NoReturn

import numpy as np


class ExerciseError(AssertionError):
    """A wrong answer to a lab exercise; the message says what is wrong and how to find it."""


def fail(exercise: int, message: str) -> NoReturn:
    """Stop with ``Exercise N: message``."""
    raise ExerciseError(f"Exercise {exercise}: {message}")


def passed(exercise: int, message: str) -> None:
    """Report a correct answer."""
    print(f"Exercise {exercise}: correct. {message}")


def as_array(exercise: int, value, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a float array of ``shape``, or an ExerciseError naming ``name`` and what it got."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        fail(exercise, f"{name} should be an array of numbers, got {type(value).__name__} {value!r:.80}.")
    if array.shape != shape:
        fail(exercise, f"{name} should have shape {shape}, got shape {array.shape}.")
    if not np.isfinite(array).all():
        fail(exercise, f"{name} contains NaN or inf: {np.array2string(array, precision=3)}.")
    return array


def as_real(exercise: int, value, name: str) -> float:
    """``value`` as a finite float, or an ExerciseError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        if not (isinstance(value, np.ndarray) and value.size == 1):
            fail(exercise, f"{name} should return one number, got {type(value).__name__} {value!r:.80}.")
    number = float(np.asarray(value).reshape(()))
    if not np.isfinite(number):
        fail(exercise, f"{name} should be a finite number, got {number}.")
    return number


def close(actual, expected, tolerance: float = 1e-8) -> bool:
    """Equal within ``tolerance`` (absolute, and relative to the expected value's size)."""
    expected = np.asarray(expected, dtype=np.float64)
    actual = np.asarray(actual, dtype=np.float64)
    return actual.shape == expected.shape and bool(
        np.all(np.abs(actual - expected) <= tolerance * (1.0 + np.abs(expected)))
    )
