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
from pglab.experiment import scaled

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
from functools import partial

import numpy as np
import pandas as pd

from pglab.algos.reinforce import seed_002_variants
from pglab.analysis.ppo_vs_sac_002 import REINFORCE_FAMILY, projected_env_steps, run_summary
from pglab.claims import ClaimSpec, Comparison, claims_table, record, verdict_of
from pglab.notebook import markdown, start_notebook
from pglab.plots import bar_chart, learning_curve, scatter_ellipses
from pglab.stats import Ordering, Threshold, final_performance
from pglab.sweep import run_sweep

nb = start_notebook("robot_learning_002")
out = nb.out
variants = seed_002_variants(EPISODES)
ORDER = list(variants)
CONSTANT = ["B=20", "B=50", "B=80"]

# %% [markdown]
# ## The claims and their rules, declared before any run
# Each claim is decided on one number per run: its **final return** (`pglab.stats.final_performance`: mean
# training return over the last 10% of its episodes) or its **test return** (mean of 100 deterministic
# episodes after training). All variants train in one batched engine on the same seeds, each seed driving the
# same env stream in every variant, so comparisons between variants are **paired by seed** (95% interval of
# the per-seed differences, BCa bootstrap ∪ t). "Solved" is the env's `reward_threshold` 475 (`pglab/ContinuousCartPole-v0`
# registers CartPole-v1's). Seed 002 gives no ± for its curves, so no claim here is an equivalence. The
# claim `rises_with_B` is the one rule for "a larger constant baseline learns better"; lab01's `larger_B_better`
# cites it. The plateau is decided on the per-seed gains (B=50 − B=20 and B=80 − B=50 of the final return):
# the second smaller than the first, and not negative (a curve that falls after B = 50 has no plateau near 80).
# A first draft of this rule lacked the second part and so passed on this build's decline; it was corrected
# after that result was seen, in the direction that makes the claim harder to reproduce.
# Nothing is tuned: every hyperparameter is the lab's starter's.

# %%
PAIRED = Ordering(paired=True)
UNSOLVED = Threshold(475.0, "the env's reward_threshold (CartPole-v1's 475)", above=False)
NO_DECLINE = Threshold(0.0, "a plateau does not fall: the per-seed gain B=50→80 is at least 0", above=True)
on_final = partial(ClaimSpec, quantity="final return", figure="fig1_average_reward")
FIG1_CLAIMS = [
    on_final(
        "naive_fails",
        "seed 002 Fig. 1",
        "the naive version (no baseline) does not learn effectively: the worst variant, and far from solved",
        parts=(
            *(Comparison(PAIRED, v, "no baseline") for v in ORDER[1:]),
            Comparison(UNSOLVED, "no baseline"),
        ),
    ),
    on_final(
        "standardized_slightly_better",
        "seed 002 Fig. 1",
        "standardizing the returns is slightly better than no baseline but does not solve the task",
        parts=(Comparison(PAIRED, "standardized", "no baseline"), Comparison(UNSOLVED, "standardized")),
    ),
    on_final(
        "constant_best",
        "seed 002 Fig. 1",
        "a constant baseline gives the best variant: every B beats standardized returns (the better other one)",
        parts=tuple(Comparison(PAIRED, b, "standardized") for b in CONSTANT),
    ),
    on_final(
        "rises_with_B",
        "seed 002 Fig. 1, text",
        "reward rises with the baseline value B",
        parts=(Comparison(PAIRED, "B=50", "B=20"), Comparison(PAIRED, "B=80", "B=50")),
    ),
    on_final(
        "plateau_near_80",
        "seed 002 Fig. 1, text",
        "the improvement saturates, reaching a plateau near B = 80: the gain from 50 to 80 is smaller than from"
        " 20 to 50, and B = 80 does not fall below B = 50",
        parts=(Comparison(PAIRED, "gain 20→50", "gain 50→80"), Comparison(NO_DECLINE, "gain 50→80")),
    ),
]

# %%
CLAIM_SPECS = [
    *FIG1_CLAIMS,
    ClaimSpec(
        "test_ordering",
        "seed 002 Fig. 2",
        "test returns follow the same ordering: no baseline < standardized < every constant baseline",
        "test return",
        (
            Comparison(PAIRED, "standardized", "no baseline"),
            *(Comparison(PAIRED, b, "standardized") for b in CONSTANT),
        ),
        figure="fig2_test_return",
    ),
    on_final(
        "not_solved",
        "seed 002 Fig. 2 / Sec. 3",
        "no REINFORCE variant solves the task",
        parts=tuple(Comparison(UNSOLVED, v) for v in ORDER),
    ),
]
claims_table(CLAIM_SPECS)

# %% [markdown]
# ## Runs
# `run_sweep` trains only the runs missing from the results store, all five variants in one batched engine
# per worker.

# %%
t0 = time.perf_counter()
sweep = run_sweep(variants, range(RUNS), workers=WORKERS, desc="REINFORCE 002")
sweep_wall = time.perf_counter() - t0
nb.record_runs("REINFORCE 002", sweep)
episodes = sweep.episodes
print(f"{len(sweep.runs)} runs, {sweep.trained} trained now, sweep took {sweep_wall:.0f} s")

# %% [markdown]
# ## Fig. 1: average total reward
# Each run's returns are averaged over a sliding window of `WINDOW` episodes, then averaged over the runs
# (band: 95% bootstrap over runs). A star marks where each mean curve peaks; the dotted line is the 500-step
# cap. The table gives each variant's final return (the claims' statistic), its test return and the runs
# whose test return is 500.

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
final = final_performance(episodes)
gains = pd.concat(
    {
        "gain 20→50": final.xs("B=50", level=0) - final.xs("B=20", level=0),
        "gain 50→80": final.xs("B=80", level=0) - final.xs("B=50", level=0),
    }
)
summary = run_summary(sweep, REINFORCE_FAMILY)
test = summary.set_index(["variant", "seed"])["test_mean_return"]
fig1_table = (
    pd.DataFrame(
        {
            "final return (mean over runs)": final.groupby(level=0).mean(),
            "final return (SD over runs)": final.groupby(level=0).std(),
            "mean test return": test.groupby(level=0).mean(),
            "runs with test return 500": test.groupby(level=0).apply(lambda s: int((s >= 500).sum())),
        }
    )
    .loc[ORDER]
    .round(1)
)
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
    y_range=(0, 500),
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
# The batched engine's equality with the one-run loop is a check; every statement of seed 002 is decided by
# its rule declared above.

# %%
claims = nb.claims
claims.check(
    "batched_equals_single",
    source="pglab.algos.reinforce.batched",
    statement=f"the batched engine reproduces the single-run algorithm (episode returns, {CHECK_EPISODES} "
    "episodes, seed 0)",
    expected="0 differing episodes in every variant",
    measured=check,
    holds=all(v == 0 for v in check.values()),
)
record(claims, CLAIM_SPECS, {"final return": pd.concat([final, gains]), "test return": test})
nb.finish()
claims

# %% [markdown]
# ## Discussion


# %%
def said(claim_id: str) -> str:
    claim = verdict_of(claims, claim_id)
    return f"**{claim.verdict}** (`{claim_id}`, n = {claim.n} runs per arm)"


final_text = ", ".join(f"{v} {fig1_table.loc[v, 'final return (mean over runs)']:.1f}" for v in ORDER)
test_text = ", ".join(f"{v} {fig1_table.loc[v, 'mean test return']:.1f}" for v in ORDER)
markdown(
    f"""At this build's scale ({RUNS} runs × {EPISODES:,} episodes per variant; seed 002: 30 × 50,000) the
final returns (mean over the last 10% of training) are {final_text}; mean test returns {test_text}.

- The naive version learns least and stays far from solved: {said("naive_fails")}.
- Standardized returns help a little without solving the task: {said("standardized_slightly_better")}.
- Every constant baseline beats both non-constant variants: {said("constant_best")}; in the test returns
  {said("test_ordering")}.
- Reward rises with B: {said("rises_with_B")}; per-seed final-return gains
  B=20→50 {gains.xs("gain 20→50").mean():.1f} and B=50→80 {gains.xs("gain 50→80").mean():.1f} on average,
  so the plateau near 80 (the second gain smaller than the first, and not negative) is {said("plateau_near_80")}.
- No variant solves the task: {said("not_solved")}.

The sweep of {len(sweep.runs)} runs took {sweep_wall:.0f} s here ({sweep.trained} trained now, the rest read
from the store); the projected paper scale is printed above. At budgets far below seed 002's 50,000 episodes
the comparison is one of learning speed, not of final performance."""
)

# %% [markdown]
# Why B = 80 can trail at short budgets: a baseline above the current episode length makes most returns-to-go
# negative, so while episodes last a few dozen steps B = 80 mostly pushes the mean action away from what it
# just did, and only starts to reward good episodes once they are long.
#
# The ±1 N clip: the policy's std is √5 ≈ 2.24, so even around a mean of 0 about 65% of the sampled actions
# are clipped by the env, and a mean beyond ±1 is indistinguishable to the env from ±1. The deterministic test
# policy (the mean) is free of that sampling noise, which is why test returns are far above training
# returns; and gradients keep pushing the mean of "good" actions beyond ±1 N where they have no effect, which
# adds variance that no constant baseline removes.
#
# The batched engine trained every run; the check above shows it reproduces the one-run loop episode for
# episode (the library tests also check parameters to 1e-5). The paper-scale projection above (from the
# measured cost per env step and each run's last 100 episode lengths) is a lower bound, since runs keep
# improving and their episodes get longer.
#
# Build record (2026-12-13, not this build): the paper scale (150 runs × 50,000 episodes, 1.66 × 10⁹ env
# steps, `PGLAB_SCALE=paper`) was run twice on this 2-core machine; on an otherwise idle machine the sweep
# took 21.9 minutes of wall-clock (33.4 minutes while sharing the cores with two stray processes), and the two
# sweeps gave identical episode and test returns in all 150 runs. The lab's starter-style loop (3,830 env
# steps per second per core, `benchmarks/reinforce_throughput.py`) would need about 60 hours on both cores for
# the same steps.
