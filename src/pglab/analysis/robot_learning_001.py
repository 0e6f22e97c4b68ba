"""Seed 001 §5.1–5.2: plateaus of the reward history, decided per run.

Seed 001 says the 100-episode average of REINFORCE without a baseline shows "periods of improvement followed
by plateaus (e.g., between episodes 300-700)", and that with b = 20 it shows "steady progress even if
sometimes it still has some little plateaus (e.g. near the 300 episodes and near 700 episodes)". Operational
reading, declared before the runs (``replications/robot_learning_001.py``), with ``width`` = the figures'
100-episode average:

- the **local slope** at episode c is the change between the mean return of the ``width`` episodes before c
  and that of the ``width`` episodes from c on, per episode: (mean[c, c+w) − mean[c−w, c)) / w;
- the run's **overall slope** is the same between its first and its last ``width`` episodes:
  (mean[n−w, n) − mean[0, w)) / (n − w);
- a **plateau near e** is a centre c within ``reach`` episodes of e whose local slope is at most ``fraction``
  times the overall slope; a **plateau between a and b** is a slope between the blocks [a, a+w) and
  [b−w, b) at most ``fraction`` times the overall slope;
- a run with no overall progress (overall slope <= 0) has no plateau: a plateau is a pause in progress.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pglab.validation import check_int, check_real


def _block_mean(returns: np.ndarray, start: int, width: int) -> float:
    return float(returns[start : start + width].mean())


def local_slope(returns: np.ndarray, centre: int, width: int) -> float:
    """(mean of returns[centre:centre+width] − mean of returns[centre−width:centre]) / width."""
    returns = np.asarray(returns, dtype=float)
    width = check_int("local_slope", "width", width, low=1)
    centre = check_int("local_slope", "centre", centre, low=width, high=len(returns) - width)
    return (_block_mean(returns, centre, width) - _block_mean(returns, centre - width, width)) / width


def overall_slope(returns: np.ndarray, width: int) -> float:
    """(mean of the last ``width`` returns − mean of the first ``width``) / (n − width)."""
    returns = np.asarray(returns, dtype=float)
    width = check_int("overall_slope", "width", width, low=1, high=len(returns) - 1)
    n = len(returns)
    return (_block_mean(returns, n - width, width) - _block_mean(returns, 0, width)) / (n - width)


def plateau_near(returns: np.ndarray, episode: int, *, width: int, reach: int, fraction: float) -> bool:
    """Whether some centre within ``reach`` of ``episode`` (and ``width`` from both ends) has a local slope at
    most ``fraction`` × the overall slope, in a run whose overall slope is positive."""
    returns = np.asarray(returns, dtype=float)
    check_real("plateau_near", "fraction", fraction, 0.0, 1.0)
    check_int("plateau_near", "reach", reach, low=0)
    overall = overall_slope(returns, width)
    low, high = max(width, episode - reach), min(len(returns) - width, episode + reach)
    if overall <= 0 or low > high:
        return False
    return any(local_slope(returns, c, width) <= fraction * overall for c in range(low, high + 1))


def plateau_between(returns: np.ndarray, start: int, end: int, *, width: int, fraction: float) -> bool:
    """Whether the slope from the block [start, start+width) to the block [end−width, end) is at most
    ``fraction`` × the overall slope, in a run whose overall slope is positive."""
    returns = np.asarray(returns, dtype=float)
    check_real("plateau_between", "fraction", fraction, 0.0, 1.0)
    start = check_int("plateau_between", "start", start, low=0)
    end = check_int("plateau_between", "end", end, low=start + 2 * width, high=len(returns))
    overall = overall_slope(returns, width)
    slope = (_block_mean(returns, end - width, width) - _block_mean(returns, start, width)) / (
        end - width - start
    )
    return bool(overall > 0 and slope <= fraction * overall)


def _run_returns(episodes: pd.DataFrame):
    """(variant, seed, returns ordered by episode) per run."""
    for (variant, seed), run in episodes.groupby(["variant", "seed"], sort=True):
        yield variant, seed, run.sort_values("episode")["return"].to_numpy(dtype=float)


def plateau_table(
    episodes: pd.DataFrame,
    *,
    near: tuple[int, ...],
    between: tuple[int, int],
    width: int,
    reach: int,
    fraction: float,
) -> pd.DataFrame:
    """Per run: variant, seed, overall_slope, ``near_<e>`` (plateau near episode e, as 0/1) for each e in
    ``near``, and ``between_<a>_<b>`` (plateau between the two episodes of ``between``, as 0/1)."""
    rows = []
    for variant, seed, returns in _run_returns(episodes):
        row = {"variant": variant, "seed": seed, "overall_slope": overall_slope(returns, width)}
        for e in near:
            row[f"near_{e}"] = float(plateau_near(returns, e, width=width, reach=reach, fraction=fraction))
        a, b = between
        row[f"between_{a}_{b}"] = float(plateau_between(returns, a, b, width=width, fraction=fraction))
        rows.append(row)
    return pd.DataFrame(rows)


def plateau_profile(episodes: pd.DataFrame, *, width: int, fraction: float, step: int = 10) -> pd.DataFrame:
    """Per variant and centre episode c (every ``step`` episodes): the fraction of its runs whose local slope at
    c is at most ``fraction`` × their overall slope (runs without overall progress count as no plateau).
    Columns: variant, episode, plateau_fraction, runs."""
    step = check_int("plateau_profile", "step", step, low=1)
    rows = []
    for variant, seed, returns in _run_returns(episodes):
        overall = overall_slope(returns, width)
        for c in range(width, len(returns) - width + 1, step):
            flat = overall > 0 and local_slope(returns, c, width) <= fraction * overall
            rows.append({"variant": variant, "seed": seed, "episode": c, "flat": float(flat)})
    frame = pd.DataFrame(rows)
    return (
        frame.groupby(["variant", "episode"], sort=False)["flat"]
        .agg(plateau_fraction="mean", runs="size")
        .reset_index()
    )
