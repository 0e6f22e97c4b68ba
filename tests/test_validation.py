"""pglab.validation: what each check accepts, what it rejects, and the message it gives."""

from __future__ import annotations

import ast
import math
import re
from pathlib import Path

import numpy as np
import pytest

import pglab
from pglab.validation import (
    check_choice,
    check_env_id,
    check_env_kwargs,
    check_int,
    check_real,
    check_seeds,
    check_widths,
)

# ---------------------------------------------------------------------------------------------------------
# check_int


@pytest.mark.parametrize("value", [0, 7, np.int64(7), np.int32(7), np.uint8(7)])
def test_check_int_accepts_ints_and_numpy_ints(value):
    out = check_int("C", "n", value, 0)
    assert out == int(value) and type(out) is int


@pytest.mark.parametrize("value", [True, False, np.bool_(True), 2.0, np.float64(2.0), "2", None, (2,)])
def test_check_int_rejects_non_ints(value):
    with pytest.raises(TypeError, match=r"^C\.n must be an int, got \w+ "):
        check_int("C", "n", value, 0)


@pytest.mark.parametrize(
    ("value", "low", "high", "message"),
    [
        (0, 1, None, "PPOConfig.n_envs must be an int >= 1, got 0"),
        (11, None, 10, "PPOConfig.n_envs must be an int <= 10, got 11"),
        (11, 1, 10, "PPOConfig.n_envs must be an int in [1, 10], got 11"),
        (np.int64(-3), 0, 10, "PPOConfig.n_envs must be an int in [0, 10], got np.int64(-3)"),
    ],
)
def test_check_int_rejects_out_of_range(value, low, high, message):
    with pytest.raises(ValueError) as info:
        check_int("PPOConfig", "n_envs", value, low, high)
    assert str(info.value) == message


def test_check_int_bounds_are_inclusive_and_optional():
    assert check_int("C", "n", 1, 1, 1) == 1
    assert check_int("C", "n", -(10**30)) == -(10**30)


# ---------------------------------------------------------------------------------------------------------
# check_real


@pytest.mark.parametrize("value", [0, 1, 0.5, np.float32(0.5), np.float64(0.25), np.int64(1)])
def test_check_real_accepts_numbers_and_numpy_scalars(value):
    out = check_real("C", "x", value, 0, 1)
    assert out == float(value) and type(out) is float


@pytest.mark.parametrize("value", [True, np.bool_(False), "0.5", None, [0.5], 1j])
def test_check_real_rejects_non_numbers(value):
    with pytest.raises(TypeError, match=r"^C\.x must be a real number, got "):
        check_real("C", "x", value)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.float32("nan")])
def test_check_real_rejects_non_finite_values_even_when_unbounded(value):
    with pytest.raises(ValueError, match=r"^C\.x must be a finite number in \(-inf, inf\), got "):
        check_real("C", "x", value)


def test_check_real_message_names_field_value_and_interval():
    with pytest.raises(ValueError) as info:
        check_real("ReinforceConfig", "gamma", 1.5, 0, 1)
    assert str(info.value) == "ReinforceConfig.gamma must be in [0, 1], got 1.5"
    with pytest.raises(ValueError) as info:
        check_real("ReinforceConfig", "learning_rate", math.nan, 0, low_open=True)
    assert str(info.value) == "ReinforceConfig.learning_rate must be a finite number in (0, inf), got nan"
    with pytest.raises(ValueError) as info:
        check_real("C", "x", 5.0, high=2.0, high_open=True)
    assert str(info.value) == "C.x must be in (-inf, 2.0), got 5.0"


@pytest.mark.parametrize(
    ("low_open", "high_open", "interval"),
    [(False, False, "[0, 1]"), (True, False, "(0, 1]"), (False, True, "[0, 1)"), (True, True, "(0, 1)")],
)
def test_check_real_open_and_closed_ends(low_open, high_open, interval):
    kwargs = {"low_open": low_open, "high_open": high_open}
    for end, is_open in [(0, low_open), (1, high_open)]:
        if is_open:
            with pytest.raises(ValueError, match=rf"must be in {re.escape(interval)}, got {end}$"):
                check_real("C", "x", end, 0, 1, **kwargs)
        else:
            assert check_real("C", "x", end, 0, 1, **kwargs) == end
    assert check_real("C", "x", 0.5, 0, 1, **kwargs) == 0.5
    for outside in (-1e-12, 1 + 1e-12):
        with pytest.raises(ValueError):
            check_real("C", "x", outside, 0, 1, **kwargs)


# ---------------------------------------------------------------------------------------------------------
# check_choice, check_widths, check_seeds, check_env_kwargs


def test_check_choice():
    assert check_choice("C", "critic", "gtd", ("td", "gtd")) == "gtd"
    for bad in ("lstd", "TD", None, 0):
        with pytest.raises(ValueError) as info:
            check_choice("C", "critic", bad, ("td", "gtd"))
        assert str(info.value) == f"C.critic must be one of ('td', 'gtd'), got {bad!r}"


def test_check_widths_accepts_tuples_of_positive_ints():
    out = check_widths("C", "hidden", (64, np.int64(32), 1))
    assert out == (64, 32, 1) and all(type(w) is int for w in out)
    assert check_widths("C", "net_arch", (), allow_empty=True) == ()


@pytest.mark.parametrize(
    ("value", "error"),
    [
        ([64], TypeError),
        (64, TypeError),
        ((64, 2.0), TypeError),
        ((64, True), TypeError),
        (("64",), TypeError),
        ((), ValueError),
        ((64, 0), ValueError),
        ((-1,), ValueError),
    ],
)
def test_check_widths_rejects(value, error):
    with pytest.raises(error) as info:
        check_widths("DDPGConfig", "hidden_sizes", value)
    assert str(info.value) == f"DDPGConfig.hidden_sizes must be a non-empty tuple of ints >= 1, got {value!r}"


def test_check_widths_allow_empty_still_rejects_bad_widths():
    with pytest.raises(ValueError, match=r"^P\.net_arch must be a tuple of ints >= 1, got \(0,\)$"):
        check_widths("P", "net_arch", (0,), allow_empty=True)


def test_check_seeds_accepts_numpy_ints_and_any_iterable():
    out = check_seeds([0, np.int64(3), 7])
    assert out == [0, 3, 7] and all(type(s) is int for s in out)
    assert check_seeds(range(2)) == [0, 1]
    assert check_seeds(np.arange(3)) == [0, 1, 2]


@pytest.mark.parametrize(
    ("seeds", "error", "message"),
    [
        ([], ValueError, "seeds must be a non-empty list of non-negative ints, got []"),
        ([0, -1], ValueError, "seeds must be non-negative ints, got -1"),
        ([True], TypeError, "seeds must be non-negative ints, got bool True"),
        ([1.0], TypeError, "seeds must be non-negative ints, got float 1.0"),
        (3, TypeError, "seeds must be a non-empty list of non-negative ints, got 3"),
        ("12", TypeError, "seeds must be a non-empty list of non-negative ints, got '12'"),
    ],
)
def test_check_seeds_rejects(seeds, error, message):
    with pytest.raises(error) as info:
        check_seeds(seeds)
    assert str(info.value) == message


def test_check_env_kwargs():
    check_env_kwargs("C", ())
    check_env_kwargs("C", (("action_bound", None), ("max_episode_steps", 5)))
    with pytest.raises(TypeError, match=r"^C\.env_kwargs must be a tuple of \(name, value\) pairs"):
        check_env_kwargs("C", {"action_bound": None})
    with pytest.raises(TypeError, match=r"^C\.env_kwargs must be a tuple of \(name, value\) pairs"):
        check_env_kwargs("C", ((1, 2),))
    with pytest.raises(TypeError, match=r"^C\.env_kwargs values must be JSON-serialisable"):
        check_env_kwargs("C", (("bound", object()),))


# ---------------------------------------------------------------------------------------------------------
# check_env_id


def test_check_env_id_accepts_registered_ids_including_pglab_ones():
    assert check_env_id("C", "env_id", "CartPole-v1") == "CartPole-v1"
    assert check_env_id("C", "env_id", "pglab/ContinuousCartPole-v0") == "pglab/ContinuousCartPole-v0"


def test_check_env_id_names_the_field_and_the_value():
    with pytest.raises(ValueError) as info:
        check_env_id("PPOConfig", "env_id", "NoSuchEnv-v0")
    assert str(info.value) == (
        "PPOConfig.env_id must be a registered gymnasium env id, e.g. 'CartPole-v1', got 'NoSuchEnv-v0'"
    )
    for value in (None, 3, ""):
        with pytest.raises(TypeError, match=r"^C\.env_id must be a non-empty gymnasium env id string"):
            check_env_id("C", "env_id", value)


SPACE_CHECKED = [
    "pglab.algos.reinforce:ReinforceConfig",
    "pglab.algos.ppo:PPOConfig",
    "pglab.algos.trpo:TRPOConfig",
    "pglab.algos.ddpg:DDPGConfig",
    "pglab.algos.naf:NAFConfig",
    "pglab.algos.sb3:SB3PPOConfig",
]


def _config_class(path: str) -> type:
    import importlib

    module, name = path.split(":")
    return getattr(importlib.import_module(module), name)


@pytest.mark.parametrize("config_path", [*SPACE_CHECKED, "pglab.algos.actor_critic:ActorCriticConfig"])
def test_configs_refuse_unknown_env_ids_at_construction(config_path):
    config_class = _config_class(config_path)
    with pytest.raises(
        ValueError, match=rf"^{config_class.__name__}\.env_id must be a registered gymnasium env id"
    ):
        config_class(env_id="NoSuchEnv-v0")


@pytest.mark.parametrize("config_path", SPACE_CHECKED)
def test_configs_refuse_unsupported_spaces_at_construction(config_path):
    """Blackjack-v1 (a Tuple observation space) is a one-line ValueError at construction, not a crash in training."""
    config_class = _config_class(config_path)
    name = config_class.__name__
    with pytest.raises(
        ValueError, match=rf"^{name}\.env_id='Blackjack-v1': the observation space must be a 1-D Box"
    ):
        config_class(env_id="Blackjack-v1")


# ---------------------------------------------------------------------------------------------------------
# One copy: no other pglab module defines its own config-validation helper

HELPER_KINDS = (
    "number",
    "int",
    "float",
    "real",
    "choice",
    "hidden",
    "widths",
    "net_arch",
    "seeds",
    "env_kwargs",
)
HELPER_NAMES = {f"{prefix}check_{kind}" for prefix in ("", "_") for kind in HELPER_KINDS}


def test_no_module_redefines_a_validation_helper():
    package = Path(pglab.__file__).parent
    modules = sorted(p for p in package.rglob("*.py") if p.name != "validation.py")
    assert any(p.parent.name == "algos" for p in modules)  # the scan does see the algorithm modules
    offenders = [
        f"{path.relative_to(package)}:{node.lineno} {node.name}"
        for path in modules
        for node in ast.walk(ast.parse(path.read_text()))
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.name in HELPER_NAMES
    ]
    assert offenders == []
