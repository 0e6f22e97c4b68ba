# ---
# jupyter:
#   jupytext:
#     notebook_metadata_filter: -jupytext.text_representation.jupytext_version,-jupytext.text_representation.format_version
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python (pglab)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # REINFORCE baselines on the continuous cart-pole (seed 002 Figs. 1–2)
# Source: seed 002 (Fig. 1: average total reward, sliding window 500, over 30 runs × 50,000 episodes of
# REINFORCE without baseline, with standardized returns and with constant baselines B = 20, 50, 80; the
# REINFORCE half of Fig. 2: average reward against wall-clock time per run), on the lab's continuous
# cart-pole (`pglab/ContinuousCartPole-v0`: CartPole-v1 dynamics, one real action clipped to ±1 N, at most
# 500 steps, +1 per step).
#
# The policy is the lab's: a Gaussian `N(μ(s), 5)` (fixed variance 5, std √5 ≈ 2.24) whose mean is a 4-64-1
# ReLU MLP with N(0, 1) weights, Adam (lr 5e-3), γ = 0.98, one update per episode on the per-step mean loss
# (`pglab.algos.reinforce.seed_002_variants`). All 5 variants × all seeds train together in pglab's batched
# engine (`pglab.algos.reinforce.batched`), which runs exactly the single-run algorithm (checked below). The same runs
# are read from the results store by `replications/ppo_vs_sac_002.py` (same configs, same seeds).

# %% tags=["parameters"]
from pglab.experiment import figure_dir, scaled

RUNS = scaled(smoke=2, default=30, paper=30)  # runs per variant (seed 002: 30)
EPISODES = scaled(smoke=30, default=2_000, paper=50_000)  # episodes per run (seed 002: 50,000)
WINDOW = scaled(
    smoke=10, default=200, paper=500
)  # sliding window of Fig. 1 (seed 002: 500), scaled with EPISODES
CHECK_EPISODES = scaled(smoke=20, default=100, paper=100)  # episodes of the batched-vs-single-run check
WORKERS = scaled(smoke=1, default=None, paper=None)  # training processes (None: PGLAB_WORKERS or all cores)
PROTOCOL_EPISODES = 50_000  # seed 002's budget, for the projected paper-scale time
CORES = 2  # this machine's cores, for the same projection

# %%
import time

import numpy as np
import pandas as pd
import torch

from pglab.algos.reinforce import seed_002_variants
from pglab.analysis.ppo_vs_sac_002 import REINFORCE_FAMILY, projected_env_steps, run_summary
from pglab.claims import Claims
from pglab.plots import bar_chart, learning_curve, scatter_ellipses
from pglab.sweep import run_sweep

torch.set_num_threads(1)
NOTEBOOK = "robot_learning_002"
out = figure_dir(NOTEBOOK)
variants = seed_002_variants(EPISODES)
ORDER = list(variants)

# %% [markdown]
# ## Runs
# `run_sweep` trains only the runs missing from the results store, all five variants in one batched engine
# per worker.

# %%
t0 = time.perf_counter()
sweep = run_sweep(variants, range(RUNS), workers=WORKERS, progress=False, desc="REINFORCE 002")
sweep_wall = time.perf_counter() - t0
episodes = sweep.episodes
print(f"{len(sweep.runs)} runs, {sweep.trained} trained now, sweep took {sweep_wall:.0f} s")

# %% [markdown]
# ## Fig. 1: average total reward
# Each run's returns are averaged over a sliding window of `WINDOW` episodes, then averaged over the runs
# (band: 95% bootstrap over runs). A star marks each variant's best average; the dotted line is the 500-step cap.

# %%
learning_curve(
    episodes,
    out / "fig1_average_reward",
    title=f"seed 002 Fig. 1: REINFORCE variants, mean of {RUNS} runs × {EPISODES:,} episodes",
    window=WINDOW,
    max_return=500,
    mark_best=True,
    hue_order=ORDER,
    xlabel="episode",
    ylabel="total reward per episode",
)
mean_curve = episodes.pivot_table(index="episode", columns="variant", values="return", aggfunc="mean")[ORDER]
smooth = mean_curve.rolling(WINDOW, min_periods=WINDOW).mean()
best_avg = smooth.max()
last_avg = smooth.iloc[-1]
summary = run_summary(sweep, REINFORCE_FAMILY)
test_by_variant = summary.groupby("variant")["test_mean_return"].mean()[ORDER]
fig1_table = pd.DataFrame(
    {
        f"best {WINDOW}-episode average": best_avg,
        "episode of best": smooth.idxmax(),
        f"last {WINDOW}-episode average": last_avg,
        "mean test return (100 deterministic episodes)": test_by_variant,
        "runs with test return 500": summary.groupby("variant")["test_mean_return"].apply(
            lambda s: int((s >= 500).sum())
        )[ORDER],
    }
).round(1)
fig1_table

# %% [markdown]
# ## Fig. 2 (REINFORCE half): reward against wall-clock time per run
# The batched engine trains many runs in lockstep in one process, so a run is charged the engine's measured
# cost per env step times its own env steps (`pglab.analysis.ppo_vs_sac_002.run_summary`). Test return: mean of 100
# deterministic (mean-action) episodes after training.

# %%
scatter_ellipses(
    summary,
    out / "fig2_reward_vs_time",
    title=f"seed 002 Fig. 2 (REINFORCE): test return vs training time, {EPISODES:,} episodes per run",
    x="train_s",
    y="test_mean_return",
    hue="variant",
    xlabel="training wall-clock per run [s]",
    ylabel="mean test return (100 episodes)",
)
bar_chart(
    summary,
    out / "fig2_test_return",
    title="seed 002 Fig. 2 (REINFORCE): mean test return per variant",
    x="variant",
    y="test_mean_return",
    ylabel="mean test return (100 deterministic episodes)",
    order=ORDER,
)
bar_chart(
    summary,
    out / "fig2_wall_clock",
    title="seed 002 Fig. 2 (REINFORCE): training wall-clock per run",
    x="variant",
    y="train_s",
    ylabel="training wall-clock per run [s]",
    order=ORDER,
)
steps = projected_env_steps(episodes, PROTOCOL_EPISODES, tail=100)
rate = summary["train_s"].sum() / summary["env_steps"].sum()  # engine seconds per env step (one core)
paper_hours = rate * steps["projected_env_steps"].sum() / len(steps) * 150 / CORES / 3600
time_table = summary.groupby("variant")[["train_s", "env_steps"]].mean().loc[ORDER].round(1)
print(f"engine cost {rate * 1e6:.2f} µs per env step; measured sweep wall-clock {sweep_wall:.0f} s")
print(
    f"projected paper scale (150 runs × {PROTOCOL_EPISODES:,} episodes on {CORES} cores): ~{paper_hours:.1f} h"
)
time_table

# %% [markdown]
# ## The batched engine is the single-run algorithm
# One run per variant is trained again for `CHECK_EPISODES` episodes with the plain one-run loop
# (`ReinforceConfig.run`) and compared with the batched engine (`run_many`): episode returns must be identical.

# %%
check = {}
for label, config in seed_002_variants(CHECK_EPISODES).items():
    single = config.run(0).episodes["return"].to_numpy()
    batched = config.run_many([0])[0].episodes["return"].to_numpy()
    check[label] = int(np.sum(single != batched))
check

# %% [markdown]
# ## Claims

# %%
claims = Claims(NOTEBOOK)
b = best_avg
claims.check(
    "batched_equals_single",
    source="pglab.algos.reinforce.batched",
    min_scale="smoke",
    statement=f"the batched engine reproduces the single-run algorithm (episode returns, {CHECK_EPISODES} episodes, seed 0)",
    expected="0 differing episodes in every variant",
    measured=check,
    holds=all(v == 0 for v in check.values()),
)
claims.check(
    "naive_fails",
    source="seed 002 Fig. 1",
    statement="the naive version (no baseline) does not learn effectively: the worst variant, far from 500",
    expected=f"lowest best {WINDOW}-episode average, < 250",
    measured=round(float(b["no baseline"]), 1),
    holds=bool(b["no baseline"] == b.min() and b["no baseline"] < 250),
)
claims.check(
    "standardized_slightly_better",
    source="seed 002 Fig. 1",
    statement="standardizing the returns is slightly better than no baseline but does not solve the task",
    expected="no baseline < standardized < 475 (best average)",
    measured={
        "no baseline": round(float(b["no baseline"]), 1),
        "standardized": round(float(b["standardized"]), 1),
    },
    holds=bool(b["no baseline"] < b["standardized"] < 475),
)
claims.check(
    "constant_best",
    source="seed 002 Fig. 1",
    statement="a constant baseline gives the best variant",
    expected="argmax of the best averages is one of B = 20, 50, 80",
    measured=str(b.idxmax()),
    holds=bool(b.idxmax().startswith("B=")),
)
claims.check(
    "rises_with_B",
    source="seed 002 Fig. 1, text",
    statement="reward rises with the baseline value B",
    expected="best average B=20 < B=50 < B=80",
    measured={k: round(float(b[k]), 1) for k in ("B=20", "B=50", "B=80")},
    holds=bool(b["B=20"] < b["B=50"] < b["B=80"]),
)
claims.check(
    "plateau_near_80",
    source="seed 002 Fig. 1, text",
    statement="the improvement saturates, reaching a plateau near B = 80",
    expected="B=80 ≥ B=50 and the gain 50→80 smaller than the gain 20→50 (best averages)",
    measured={
        "gain 20→50": round(float(b["B=50"] - b["B=20"]), 1),
        "gain 50→80": round(float(b["B=80"] - b["B=50"]), 1),
    },
    holds=bool(b["B=80"] >= b["B=50"] and b["B=80"] - b["B=50"] < b["B=50"] - b["B=20"]),
)
t = test_by_variant
claims.check(
    "test_ordering",
    source="seed 002 Fig. 2",
    statement="test returns follow the same ordering: no baseline < standardized < every constant baseline",
    expected="no baseline < standardized < min(B=20, B=50, B=80) (mean test return)",
    measured={k: round(float(v), 1) for k, v in t.items()},
    holds=bool(t["no baseline"] < t["standardized"] < t[["B=20", "B=50", "B=80"]].min()),
)
claims.check(
    "not_solved",
    source="seed 002 Fig. 2 / Sec. 3",
    statement="no REINFORCE variant solves the task (mean curve reaches the 500 cap)",
    expected="every best average < 475",
    measured=round(float(b.max()), 1),
    holds=bool(b.max() < 475),
)
claims.write(out)
claims

# %% [markdown]
# ## Discussion
# The claims table gives the measured values at the scale this report was built at (at default scale: 30 runs
# × 2,000 episodes per variant instead of seed 002's 50,000, window 200 instead of 500); at this budget the
# runs are still early in training, so the comparison is of learning speed, not of final performance.
# What reproduces at default scale: the naive version learns least (its average stays near its initial
# ~45 steps), standardized returns help somewhat without solving the task, and every constant baseline is
# clearly better than both, in the training curves and in the deterministic test returns.
# What does not reproduce at default scale: reward does not rise monotonically with B. B = 50 is best and
# B = 80 falls behind both B = 50 and (by its best average) B = 20, so "a plateau near 80" is not reproduced;
# the curves of B = 50 and B = 80 are still rising at the last episode (their stars sit at the end), so the
# ordering at 50,000 episodes is open. A plausible reason is the budget: a baseline above the current episode
# length makes most returns-to-go negative, so while episodes last 20–60 steps B = 80 mostly pushes the mean
# action away from what it just did, and only starts to reward good episodes once they are long.
#
# The ±1 N clip: the policy's std is √5 ≈ 2.24, so even around a mean of 0 about 65% of the sampled actions
# are clipped by the env, and a mean beyond ±1 is indistinguishable to the env from ±1. The deterministic test
# policy (the mean) is free of that sampling noise, which is why test returns are far above training
# returns; and gradients keep pushing the mean of "good" actions beyond ±1 N where they have no effect, which
# adds variance that no constant baseline removes. This, not the choice of baseline, limits all variants.
#
# The batched engine trained every run; the check above shows it reproduces the one-run loop episode for
# episode (the library tests also check parameters to 1e-5). At default scale the sweep of 150 runs took
# ~2.5 minutes of wall-clock on the loaded 2-core machine (about 1–2 s per run, charged by env steps; runs
# that learn take longer because their episodes are longer), and the whole notebook ~3 minutes. The paper
# scale projected above (from the measured cost per env step and each run's last 100 episode lengths) is a
# lower bound, since runs keep improving and their episodes get longer.
#
# Paper scale (150 runs × 50,000 episodes, 1.66 × 10⁹ env steps, `PGLAB_SCALE=paper`) was run twice on this
# 2-core machine (2026-12-13): on an otherwise idle machine the sweep took **21.9 minutes** of wall-clock (the
# first attempt took 33.4 minutes while sharing the cores with two stray processes), and the two sweeps gave
# identical episode returns and test returns in all 150 runs. The lab's starter-style loop (3,830 env steps
# per second per core, `benchmarks/reinforce_throughput.py`) would need about 60 hours on both cores for the
# same steps. Its figures, tables and
# claims are in `figures/paper/robot_learning_002/` and `report/paper/`; the claims table of a paper-scale
# build gives the measured values at 50,000 episodes with the document's 500-episode window.
