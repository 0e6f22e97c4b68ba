"""The shape of pglab.algos: no algorithm family imports another, every config's code hash covers only its own
family (plus ``algos/common``), and every config field is part of the stored run's key."""

from __future__ import annotations

import ast
import dataclasses
import importlib
import pkgutil
import re
from pathlib import Path

import pytest

import pglab.algos
from pglab.provenance import dependency_files
from pglab.store import run_key

ALGOS = Path(pglab.algos.__file__).parent
COMMON = "common"
#: Declared exceptions to "no family imports another": family -> the families it may also import. The Discrete
#: REINFORCE engine (reinforce/discrete.py) reuses the actor-critic engine's GymLanes, BatchedMLP and numpy env twins
#: rather than copying them; moving them into algos/common would change actor_critic.py and so retrain its stored
#: LunarLander runs (an hour). Move them there when actor_critic.py next changes, and delete this entry.
ALLOWED_FOREIGN = {"reinforce": {"actor_critic"}}


def family_of(path: Path) -> str | None:
    """The family of a file under ``algos/``: its stem, or its subpackage's name (None outside ``algos/``)."""
    try:
        parts = path.resolve().relative_to(ALGOS.resolve()).parts
    except ValueError:
        return None
    if parts == ("__init__.py",):
        return None
    return parts[0] if len(parts) > 1 else Path(parts[0]).stem


def algos_modules() -> list[Path]:
    return sorted(p for p in ALGOS.rglob("*.py") if "__pycache__" not in p.parts)


def imported_algos_families(path: Path, *, runtime_only: bool) -> set[str]:
    """Families of the ``pglab.algos.*`` modules ``path`` imports anywhere (also inside functions); with
    ``runtime_only``, imports under ``if TYPE_CHECKING:`` do not count."""
    tree = ast.parse(path.read_text())
    skipped: set[int] = set()
    if runtime_only:
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                skipped |= {id(child) for stmt in node.body for child in ast.walk(stmt)}
    families = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        names = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            raise AssertionError(f"{path}: relative import; pglab uses absolute imports")
        for name in names:
            parts = name.split(".")
            if parts[:2] == ["pglab", "algos"] and len(parts) > 2:
                families.add(parts[2])
    return families


def test_the_scan_sees_the_families():
    families = {family_of(p) for p in algos_modules()} - {None}
    assert {"reinforce", "ppo", "trpo", "ddpg", "naf", "sb3", "offpolicy", "actor_critic", COMMON} <= families


@pytest.mark.parametrize("path", algos_modules(), ids=lambda p: p.relative_to(ALGOS).as_posix())
def test_no_algorithm_module_imports_another_family(path):
    own = family_of(path)
    allowed = {COMMON} if own in (COMMON, None) else {own, COMMON, *ALLOWED_FOREIGN.get(own, ())}
    foreign = imported_algos_families(path, runtime_only=False) - allowed
    assert not foreign, f"{path.relative_to(ALGOS)} imports algorithm families {sorted(foreign)}"


def test_runtime_imports_between_algos_modules_have_no_cycle():
    """Edges: module -> the pglab.algos modules it imports at run time; a cycle would make module order matter."""
    modules = {
        ".".join(("pglab", "algos", *p.relative_to(ALGOS).with_suffix("").parts)).removesuffix(".__init__"): p
        for p in algos_modules()
    }
    edges = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text())
        guarded = {
            id(child)
            for node in ast.walk(tree)
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
            for stmt in node.body
            for child in ast.walk(stmt)
        }
        targets = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and id(node) not in guarded:
                targets |= {
                    m for m in (node.module, *(f"{node.module}.{a.name}" for a in node.names)) if m in modules
                }
        edges[name] = targets - {name}

    def cycle_from(start, node, seen):
        for nxt in edges[node]:
            if nxt == start:
                return [*seen, nxt]
            if nxt not in seen:
                found = cycle_from(start, nxt, [*seen, nxt])
                if found:
                    return found
        return None

    cycles = [c for m in modules if (c := cycle_from(m, m, [m]))]
    assert not cycles, f"import cycles: {cycles}"


# ---------------------------------------------------------------------------------------------------------
# Every config class


def config_classes() -> list[type]:
    """Public dataclasses with ``run`` defined in ``pglab.algos`` modules (``algos/common`` holds only bases)."""
    found = {}
    for info in pkgutil.walk_packages(pglab.algos.__path__, "pglab.algos."):
        module = importlib.import_module(info.name)
        for obj in vars(module).values():
            if (
                isinstance(obj, type)
                and obj.__module__ == info.name
                and dataclasses.is_dataclass(obj)
                and callable(getattr(obj, "run", None))
                and not obj.__name__.startswith("_")
                and family_of(Path(module.__file__)) != COMMON
            ):
                found[f"{obj.__module__}.{obj.__qualname__}"] = obj
    return [found[k] for k in sorted(found)]


CONFIGS = config_classes()


def test_every_algorithm_has_its_configs():
    names = {c.__name__ for c in CONFIGS}
    assert {
        "ReinforceConfig",
        "ActorCriticConfig",
        "PPOConfig",
        "TRPOConfig",
        "QPropConfig",
        "DDPGConfig",
        "SVG0Config",
        "SB3DDPGConfig",
        "NAFConfig",
        "SB3PPOConfig",
        "SB3SACConfig",
        "OffPACConfig",
        "GACConfig",
        "QLearningConfig",
        "MountainCarOffPolicyConfig",
        "PendulumOffPolicyConfig",
    } <= names


@pytest.mark.parametrize("config_class", CONFIGS, ids=lambda c: c.__name__)
def test_code_hash_covers_no_other_family(config_class):
    own = family_of(Path(importlib.import_module(config_class.__module__).__file__))
    families = {family_of(p) for p in dependency_files([config_class.__module__])} - {None}
    assert own in families
    allowed = {own, COMMON, *ALLOWED_FOREIGN.get(own, ())}
    assert families - allowed == set(), f"{config_class.__name__} is keyed by {sorted(families)}"


# ---------------------------------------------------------------------------------------------------------
# Changing any field of any config changes the stored run's key

#: Alternatives for fields whose valid values cannot be guessed from their default.
SPECIAL = {
    "env_id": ["pglab/ContinuousCartPole-v0", "CartPole-v1", "Pendulum-v1", "pglab/ImaniCounterexample-v0"],
    "env_kwargs": [(("max_episode_steps", 50),)],
    "behaviour": [((0.5, 0.5), (0.5, 0.5), (0.5, 0.5)), ((0.25, 0.75), (0.25, 0.75))],
}


def _choices(config, name) -> list:
    """The allowed values of a choice field, read from the error a nonsense value raises."""
    try:
        dataclasses.replace(config, **{name: "not-a-choice"})
    except (TypeError, ValueError) as err:
        match = re.search(r"must be one of (\(.*?\))", str(err))
        if match:
            return list(ast.literal_eval(match.group(1)))
    return []


def candidates(config, name: str) -> list:
    default = getattr(config, name)
    if name in SPECIAL:
        return SPECIAL[name]
    if isinstance(default, bool):
        return [not default]
    if isinstance(default, int):
        return [default * 2, default + 1, default - 1]
    if isinstance(default, float):
        return [default / 2, default * 2, 0.5, 0.0]
    if isinstance(default, str):
        return _choices(config, name)
    if isinstance(default, tuple):
        return [(*default, 8), (8,)]
    if default is None:
        return [0.5, 0.01, 1]
    return []


@pytest.mark.parametrize("config_class", CONFIGS, ids=lambda c: c.__name__)
def test_changing_any_field_changes_the_run_key(config_class):
    config = config_class()
    key = run_key(config, 0)
    assert run_key(config_class(), 0) == key  # equal configs, equal keys
    untested, unkeyed = [], []
    for field in dataclasses.fields(config):
        for value in candidates(config, field.name):
            if value == getattr(config, field.name):
                continue
            try:
                changed = dataclasses.replace(config, **{field.name: value})
            except (TypeError, ValueError):
                continue
            if run_key(changed, 0) == key:
                unkeyed.append(field.name)
            break
        else:
            untested.append(field.name)
    assert untested == [], f"{config_class.__name__}: no valid other value tried for {untested}"
    assert unkeyed == [], f"{config_class.__name__}: fields not in the run key: {unkeyed}"
