"""Helpers of ``replications/continuous_control_003.py`` (seed 003): the DPG-vs-stochastic-PG bandit of slide 33,
the env steps each learner needs to reach a return threshold, and the per-run summaries its claims are decided
on (one number per run, :mod:`pglab.stats`). Nothing here trains a learner."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import torch
from torch import nn

from pglab.algos.ddpg import dpg_objective


def steps_to_threshold(eval_table: pd.DataFrame, threshold: float) -> pd.DataFrame:
    """Per run (``variant``, ``seed``): the first evaluated env step whose ``eval_return`` >= ``threshold``.

    Columns: variant, seed, steps (NaN if never reached), budget (the run's last evaluated env step), reached,
    steps_or_budget (steps, or the budget for runs that never reached it: a lower bound, censored).
    """
    rows = []
    for (variant, seed), run in eval_table.groupby(["variant", "seed"], sort=False):
        run = run.sort_values("env_steps")
        hits = run.loc[run["eval_return"] >= threshold, "env_steps"]
        budget = float(run["env_steps"].max())
        steps = float(hits.iloc[0]) if len(hits) else math.nan
        rows.append(
            {
                "variant": variant,
                "seed": seed,
                "steps": steps,
                "budget": budget,
                "reached": bool(len(hits)),
                "steps_or_budget": steps if len(hits) else budget,
            }
        )
    return pd.DataFrame(rows)


def cosine_bandit(
    sigmas,
    *,
    theta: float = 0.4,
    k: float = 1.3,
    c: float = 2.0,
    states: tuple[float, ...] = (-1.5, -0.4, 0.3, 0.9, 2.0),
    n_samples: int = 200_000,
    seed: int = 0,
) -> pd.DataFrame:
    """Stochastic and deterministic policy gradients on a one-step bandit with a closed form.

    Reward r(s, a) = -(a - k s)^2 + c cos(a), states uniform on ``states``, policy a ~ N(theta s, sigma^2):
    exact stochastic PG  d/dtheta E[r] = mean_s[-2 (theta - k) s^2 - c exp(-sigma^2 / 2) s sin(theta s)]
    (E cos a = exp(-sigma^2/2) cos(theta s)); DPG = d/dtheta mean_s r(s, theta s), by :func:`dpg_objective` and
    autograd with the reward as a known critic. Per sigma, also the Monte Carlo mean, standard error and
    per-sample std of the likelihood-ratio estimator (a - theta s) s / sigma^2 r(s, a) and of the reparameterised
    (SVG) estimator s dr/da(s, a), both unbiased for the stochastic PG.
    """
    s = np.asarray(states, dtype=np.float64)
    actor = nn.Linear(1, 1, bias=False).double()
    with torch.no_grad():
        actor.weight.fill_(theta)

    def reward(obs, action):
        return -((action - k * obs) ** 2) + c * torch.cos(action)

    (dpg,) = torch.autograd.grad(dpg_objective(actor, reward, torch.as_tensor(s[:, None])), actor.weight)
    rng = np.random.default_rng(seed)
    rows = []
    for sigma in sigmas:
        states_mc = rng.choice(s, n_samples)
        a = theta * states_mc + sigma * rng.standard_normal(n_samples)
        r = -((a - k * states_mc) ** 2) + c * np.cos(a)
        likelihood_ratio = (a - theta * states_mc) * states_mc / sigma**2 * r
        reparameterised = states_mc * (-2 * (a - k * states_mc) - c * np.sin(a))
        exact = np.mean(-2 * (theta - k) * s**2 - c * np.exp(-(sigma**2) / 2) * s * np.sin(theta * s))
        row = {"sigma": sigma, "stochastic_pg": exact, "dpg": dpg.item(), "gap": abs(exact - dpg.item())}
        for name, samples in (("lr", likelihood_ratio), ("reparam", reparameterised)):
            row |= {
                f"{name}_mean": samples.mean(),
                f"{name}_se": samples.std() / math.sqrt(n_samples),
                f"{name}_sample_std": samples.std(),
            }
        rows.append(row)
    return pd.DataFrame(rows)


def censored_steps(reach: pd.DataFrame, budget: float) -> pd.Series:
    """Per (variant, seed): env steps to the threshold, a run that never reached it counted as ``budget``.

    ``reach`` is the table of ``steps_to_threshold`` (columns variant, seed, steps, reached). Counting every
    failure at one common budget (the largest of all arms) gives no arm credit for a short budget.
    """
    if (reach.loc[reach["reached"], "steps"] > budget).any():
        raise ValueError(
            f"budget {budget} is below a reached run's steps; pass the largest budget of all arms"
        )
    steps = reach["steps"].where(reach["reached"], budget)
    return pd.Series(steps.to_numpy(dtype=float), index=pd.MultiIndex.from_frame(reach[["variant", "seed"]]))


def per_run_mean(table: pd.DataFrame, column: str) -> pd.Series:
    """Per (variant, seed): the mean of ``column`` over a run's rows (e.g. the area under its eval curve)."""
    return table.groupby(["variant", "seed"])[column].mean()


def full_step_share(updates: pd.DataFrame) -> pd.Series:
    """Per variant: the share of TRPO updates whose first trial, the full natural-gradient step scaled to the
    KL boundary by the quadratic model, was accepted (``step_fraction`` 1 and ``accepted``)."""
    first = (updates["step_fraction"] == 1.0) & (updates["accepted"] == 1.0)
    return first.groupby(updates["variant"]).mean()


# --- A3C (seed 003 slide 40): wall-clock to a return threshold


def wall_clock_to_threshold(
    episodes: pd.DataFrame, train_wall_s: pd.Series, threshold: float, window: int
) -> pd.DataFrame:
    """Per run (``variant``, ``seed``): the wall-clock seconds (``wall_s`` of the episode table) at the end of the
    first episode whose mean return over the last ``window`` episodes (a full window) is >= ``threshold``.

    A run that never gets there is censored at its training time ``train_wall_s[(variant, seed)]``, so it counts
    as at least as slow as it was allowed to be. Columns: variant, seed, wall_s and env_steps (NaN if never
    reached), reached, censored_wall_s (wall_s, else the run's training time).
    """
    if window < 1:
        raise ValueError(f"wall_clock_to_threshold: window must be an int >= 1, got {window!r}")
    rows = []
    for (variant, seed), run in episodes.groupby(["variant", "seed"], sort=False):
        run = run.sort_values("episode")
        moving = run["return"].rolling(window, min_periods=window).mean()
        hits = run.loc[moving >= threshold]
        reached = bool(len(hits))
        wall = float(hits["wall_s"].iloc[0]) if reached else math.nan
        rows.append(
            {
                "variant": variant,
                "seed": seed,
                "wall_s": wall,
                "env_steps": float(hits["env_steps"].iloc[0]) if reached else math.nan,
                "reached": reached,
                "censored_wall_s": wall if reached else float(train_wall_s.loc[(variant, seed)]),
            }
        )
    return pd.DataFrame(rows)
