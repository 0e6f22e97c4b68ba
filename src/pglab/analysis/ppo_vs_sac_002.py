"""Figure data for seed 002 Figs. 2-3 and seed 001 Figs. 6-7: REINFORCE, PPO and SAC runs side by side.

Tidy DataFrames for :mod:`pglab.plots`, computed from stored sweeps (:class:`pglab.sweep.SweepResult`): one
row per run with its test return and training cost, each run's best sliding-window return and when it was
reached, and each run's state after its first ``k`` episodes. Nothing here trains anything.

Training cost of a run ("train_s") is its training wall-clock, except for runs trained by the batched REINFORCE
engine (:mod:`pglab.algos.reinforce.batched`), which steps many runs in lockstep in one process, so a run's own clock
counts its whole batch. The engine reports each run's equal share of its batch (``amortized_train_wall_s``);
since a tick costs about the same for every active run, a run's cost is rather its share of the env steps:
the engine's cost per env step (the batched runs' summed shares over their summed env steps) times the run's
env steps. This keeps the total and charges a run of long episodes more than one of short episodes.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pglab.sweep import SweepResult

REINFORCE_FAMILY = "REINFORCE variants"
ACTOR_CRITIC_FAMILY = "actor-critic"
RUN_KEYS = ["variant", "seed"]


def _runs(episodes: pd.DataFrame):
    """(variant, seed, run's episodes sorted by episode) for every run of a tidy episodes table."""
    needed = [*RUN_KEYS, "episode", "env_steps", "return", "length", "wall_s"]
    missing = [c for c in needed if c not in episodes.columns]
    if missing:
        raise ValueError(f"episodes table lacks columns {missing} (has {list(episodes.columns)})")
    for (variant, seed), run in episodes.groupby(RUN_KEYS, sort=False):
        yield variant, seed, run.sort_values("episode")


def run_summary(sweep: SweepResult, family: str) -> pd.DataFrame:
    """One row per run: variant, seed, family, test return (mean, std over test episodes), training episodes,
    env steps, training cost ``train_s`` (see the module docstring for batched REINFORCE runs) and
    ``s_per_env_step`` = train_s / env steps."""
    if not sweep.runs:
        raise ValueError("run_summary: the sweep has no runs")
    scalars = sweep.scalars.set_index(RUN_KEYS)
    for name in ("test_mean_return", "test_std_return", "train_wall_s"):
        if name not in scalars.columns:
            raise ValueError(f"run_summary: runs lack the scalar {name!r} (have {list(scalars.columns)})")
    counts = sweep.episodes.groupby(RUN_KEYS, sort=False).agg(
        episodes=("episode", "size"), logged_env_steps=("env_steps", "max")
    )
    out = scalars.join(counts)
    # SB3 runs count the steps of their last, unfinished episode too; REINFORCE runs end on an episode
    env_steps = out["env_steps"] if "env_steps" in out.columns else pd.Series(np.nan, index=out.index)
    out["env_steps"] = env_steps.fillna(out["logged_env_steps"]).astype(float)
    out["train_s"] = out["train_wall_s"].astype(float)
    if "amortized_train_wall_s" in out.columns:
        batched = out["amortized_train_wall_s"].notna()
        rate = out.loc[batched, "amortized_train_wall_s"].sum() / out.loc[batched, "env_steps"].sum()
        out.loc[batched, "train_s"] = rate * out.loc[batched, "env_steps"]
    out["family"] = family
    out["s_per_env_step"] = out["train_s"] / out["env_steps"]
    columns = ["family", "test_mean_return", "test_std_return", "episodes", "env_steps", "train_s"]
    return out[[*columns, "s_per_env_step"]].reset_index()


def best_average(episodes: pd.DataFrame, window: int) -> pd.DataFrame:
    """Each run's best sliding-window mean of the training return and the episodes needed to reach it.

    Only full windows count (a lucky first episode is not a best average); a run with fewer episodes than
    ``window`` uses one window over all of them. Columns: variant, seed, window, best_average_return,
    episodes_to_best (1-based: the window's last episode), env_steps_to_best, wall_s_to_best.
    """
    if isinstance(window, bool) or not isinstance(window, int) or window < 1:
        raise ValueError(f"best_average: window must be an int >= 1, got {window!r}")
    rows = []
    for variant, seed, run in _runs(episodes):
        w = min(window, len(run))
        smooth = run["return"].rolling(w).mean().to_numpy()
        best = int(np.nanargmax(smooth))
        rows.append(
            {
                "variant": variant,
                "seed": seed,
                "window": w,
                "best_average_return": float(smooth[best]),
                "episodes_to_best": int(run["episode"].iloc[best]) + 1,
                "env_steps_to_best": int(run["env_steps"].iloc[best]),
                "wall_s_to_best": float(run["wall_s"].iloc[best]),
            }
        )
    return pd.DataFrame(rows)


def first_episodes(episodes: pd.DataFrame, k: int) -> pd.DataFrame:
    """Each run after its first ``k`` training episodes: mean return over them, env steps and wall-clock used.

    Raises ValueError if a run has fewer than ``k`` episodes (its numbers would not be comparable).
    """
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise ValueError(f"first_episodes: k must be an int >= 1, got {k!r}")
    rows = []
    for variant, seed, run in _runs(episodes):
        if len(run) < k:
            raise ValueError(
                f"first_episodes: run ({variant!r}, seed {seed}) has {len(run)} episodes < k = {k}"
            )
        head = run.iloc[:k]
        rows.append(
            {
                "variant": variant,
                "seed": seed,
                "episodes": k,
                "mean_return": float(head["return"].mean()),
                "env_steps": int(head["env_steps"].iloc[-1]),
                "wall_s": float(head["wall_s"].iloc[-1]),
            }
        )
    return pd.DataFrame(rows)


def projected_env_steps(episodes: pd.DataFrame, target_episodes: int, tail: int = 100) -> pd.DataFrame:
    """Env steps each episodic run would take for ``target_episodes`` episodes, if its remaining episodes were
    as long as the mean of its last ``tail`` ones (for projecting a shortened REINFORCE run to seed 002's
    50,000 episodes; a run that already has ``target_episodes`` keeps its own steps). Columns: variant, seed, episodes, env_steps, projected_env_steps."""
    if isinstance(target_episodes, bool) or not isinstance(target_episodes, int) or target_episodes < 1:
        raise ValueError(f"projected_env_steps: target_episodes must be an int >= 1, got {target_episodes!r}")
    if isinstance(tail, bool) or not isinstance(tail, int) or tail < 1:
        raise ValueError(f"projected_env_steps: tail must be an int >= 1, got {tail!r}")
    rows = []
    for variant, seed, run in _runs(episodes):
        steps = int(run["env_steps"].iloc[-1])
        per_episode = float(run["length"].iloc[-tail:].mean())
        remaining = max(target_episodes - len(run), 0)
        rows.append(
            {
                "variant": variant,
                "seed": seed,
                "episodes": len(run),
                "env_steps": steps,
                "projected_env_steps": steps + remaining * per_episode,
            }
        )
    return pd.DataFrame(rows)


def mean_return_within_steps(episodes: pd.DataFrame, steps: int) -> pd.Series:
    """Per run (variant, seed): the mean training return of the episodes that end within the first ``steps``
    env steps (to compare algorithms trained for different budgets at equal samples). Raises ValueError if a
    run has no episode that ends within ``steps``."""
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise ValueError(f"mean_return_within_steps: steps must be an int >= 1, got {steps!r}")
    values = {}
    for variant, seed, run in _runs(episodes):
        inside = run[run["env_steps"] <= steps]
        if inside.empty:
            raise ValueError(
                f"mean_return_within_steps: run ({variant!r}, seed {seed}) ends no episode within {steps} steps"
            )
        values[(variant, seed)] = float(inside["return"].mean())
    return pd.Series(values).rename_axis(RUN_KEYS)


def by_family(values: pd.Series, family: dict[str, str]) -> pd.Series:
    """Per-run values indexed by (algorithm, seed), re-indexed by (family, "algorithm/seed"): the runs of a
    family's algorithms pooled into one arm, as seed 002's Fig. 3 pools them (one ellipse per family).
    Algorithms without a family are dropped."""
    if not isinstance(values, pd.Series) or values.index.nlevels != 2:
        raise TypeError(
            f"by_family: values must be a Series indexed by (algorithm, seed), got {type(values).__name__}"
        )
    unknown = set(family) - set(values.index.get_level_values(0))
    if unknown:
        raise ValueError(
            f"by_family: no runs of {sorted(unknown)}; have {sorted(set(values.index.get_level_values(0)))}"
        )
    kept = values[values.index.get_level_values(0).isin(list(family))]
    index = pd.MultiIndex.from_tuples(
        [(family[algorithm], f"{algorithm}/{seed}") for algorithm, seed in kept.index],
        names=["family", "run"],
    )
    return pd.Series(kept.to_numpy(), index=index, name=values.name)
