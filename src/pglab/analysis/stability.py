"""Stability of training, measured per run: within-run reward noise and across-run spread.

Shared by the notebooks that decide the seeds' "more stable" / "lower variance" statements
(``robot_learning_001``: normalization against none; ``ppo_vs_sac_002``: actor-critic against REINFORCE, SAC
against PPO), so that both use one definition:

- **noise** of a run (within-run volatility): the standard deviation of its episode returns around their
  trailing ``window``-episode average, over the later part of training. Residuals from the moving average
  exclude the learning trend, which a plain std of the returns would count as volatility.
- **spread** of an arm (across-run): each run's absolute deviation of a per-run value (e.g. its final return)
  from the median of its arm. The mean over an arm's runs is the mean absolute deviation from the median, a
  robust spread that a claim's rule (mean over runs, interval over runs) can decide. The bootstrap keeps the
  arm's median fixed, so its interval slightly understates the uncertainty; notebooks say so.
"""

from __future__ import annotations

import math

import pandas as pd

from pglab.validation import check_int, check_real

RUN_KEYS = ("variant", "seed")


def return_noise(
    episodes: pd.DataFrame, window: int, *, start_fraction: float = 0.5, by: tuple[str, str] = RUN_KEYS
) -> pd.DataFrame:
    """Per run (``by``): ``noise``, the std (ddof 1) of return minus its trailing ``window``-episode average
    (the current episode included; the first episodes average what there is), over the episodes from
    ``floor(start_fraction × episodes)`` on; ``late_mean``, the mean return of those episodes; and
    ``relative_noise`` = noise / late_mean (the spread of returns grows with their level)."""
    window = check_int("return_noise", "window", window, low=1)
    start_fraction = check_real("return_noise", "start_fraction", start_fraction, 0.0, 1.0, high_open=True)
    missing = [c for c in (*by, "episode", "return") if c not in episodes.columns]
    if missing:
        raise ValueError(
            f"return_noise: episodes table lacks columns {missing} (has {list(episodes.columns)})"
        )
    rows = []
    for keys, run in episodes.groupby(list(by), sort=True):
        returns = run.sort_values("episode")["return"].reset_index(drop=True)
        average = returns.rolling(window, min_periods=1).mean()
        late = slice(math.floor(start_fraction * len(returns)), None)
        noise = float((returns - average)[late].std())
        late_mean = float(returns[late].mean())
        rows.append({**dict(zip(by, keys, strict=True)), "noise": noise, "late_mean": late_mean})
    out = pd.DataFrame(rows)
    out["relative_noise"] = out["noise"] / out["late_mean"]
    return out


def deviation_from_median(values: pd.Series) -> pd.Series:
    """Per run: |value − median of its arm| (the arm is the first index level); same index as ``values``."""
    if not isinstance(values, pd.Series) or values.index.nlevels < 2:
        raise TypeError(
            "deviation_from_median: values must be a Series indexed by (arm, run), "
            f"got {type(values).__name__} with {getattr(values.index, 'nlevels', 0)} index level(s)"
        )
    medians = values.groupby(level=0).transform("median")
    return (values - medians).abs().rename(values.name)
