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
# # PPO vs SAC: reward and wall-clock against REINFORCE
# Source: seed 002 (Table 1: PPO and SAC hyperparameters; Fig. 2: average reward and wall-clock time per run
# of PPO and SAC beside the REINFORCE variants; Fig. 3: best average reward against the episodes needed) and
# seed 001 (Figs. 6–7: reward histories of PPO and SAC; its text: SAC "obviously much better" than PPO), with
# the lab's published runs behind seed 001 (reference `lab_setups.md` §1.6: test returns after 50,000 steps,
# PPO 500 ± 0 and SAC 495 ± 27, PPO 14.89 s and SAC 299.40 s per run), on the lab's continuous cart-pole
# (`pglab/ContinuousCartPole-v0`: CartPole-v1 dynamics, one real action clipped to ±1 N, at most 500 steps).
#
# PPO and SAC are Stable-Baselines3's, with seed 002's Table 1 (PPO: all SB3 defaults; SAC: SB3 defaults
# except batch size 512 and γ = 0.995), trained through `pglab.algos.sb3`, which logs every training episode
# and tests the deterministic policy for 100 episodes. pglab's own numpy PPO (`pglab.algos.ppo`) runs beside
# SB3's at identical hyperparameters. The five REINFORCE variants of seed 002 (no baseline, standardized
# returns, constant baselines B = 20, 50, 80) are **read from the results store**: they are exactly the runs
# of `replications/robot_learning_002.py` (same `seed_002_variants` configs, same seeds), trained once by
# whichever notebook runs first.
#
# Wall-clock is training time per run. REINFORCE runs are trained by pglab's batched engine, many runs in
# lockstep in one process, so a run has no clock of its own: it is charged the engine's measured cost per env
# step (summed batch time over summed env steps) times its own env steps (`pglab.analysis.ppo_vs_sac_002`).

# %% tags=["parameters"]
from pglab.experiment import scaled

RF_RUNS = scaled(smoke=2, default=30, paper=30)  # REINFORCE runs per variant, as robot_learning_002 (002: 30)
RF_EPISODES = scaled(smoke=30, default=2_000, paper=50_000)  # episodes per run, as robot_learning_002
PPO_RUNS = scaled(smoke=1, default=30, paper=30)  # runs of SB3 PPO and of pglab's PPO (seed 002: 30)
PPO_STEPS = scaled(smoke=2_048, default=50_000, paper=50_000)  # env steps per PPO run (seed 001: 50,000)
SAC_RUNS = scaled(smoke=1, default=3, paper=30)  # SB3 SAC runs (seed 001: >= 3, seed 002: 30)
SAC_STEPS = scaled(smoke=300, default=50_000, paper=50_000)  # env steps per SAC run (seed 001: 50,000)
TEST_EPISODES = scaled(smoke=5, default=100, paper=100)  # deterministic test episodes per PPO/SAC run
WINDOW = scaled(smoke=5, default=20, paper=50)  # sliding window of the best average reward (Fig. 3)
CURVE_WINDOW = scaled(smoke=5, default=20, paper=50)  # moving average of the reward histories (seed 001: 50)
WORKERS = scaled(smoke=1, default=None, paper=None)  # training processes (None: PGLAB_WORKERS or all cores)
PROTOCOL_EPISODES = 50_000  # seed 002's REINFORCE budget, for the projected times
PROTOCOL_STEPS = 50_000  # seed 001's PPO/SAC budget, for the projected times
PAPER_RUNS = 30  # seed 002's runs per algorithm, for the paper-scale time estimate
SAC_PPO_RATIO = 299.40 / 14.89  # lab's published runs (reference lab_setups.md §1.6): SAC / PPO s per run
CORES = 2  # this machine's cores, for the same estimate

# %%
import time
from functools import partial

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from pglab.algos.ppo import PPOConfig
from pglab.algos.reinforce import seed_002_variants
from pglab.algos.sb3 import SB3PPOConfig, SB3SACConfig
from pglab.analysis.ppo_vs_sac_002 import (
    ACTOR_CRITIC_FAMILY,
    REINFORCE_FAMILY,
    best_average,
    by_family,
    first_episodes,
    mean_return_within_steps,
    projected_env_steps,
    run_summary,
)
from pglab.analysis.stability import deviation_from_median, return_noise
from pglab.claims import ClaimSpec, Comparison, claims_table, interval_text, record, verdict_of
from pglab.notebook import markdown, start_notebook
from pglab.plots import bar_chart, learning_curve, scatter_ellipses, strip_box
from pglab.stats import Equivalence, Ordering, Threshold, final_performance
from pglab.sweep import run_sweep

nb = start_notebook("ppo_vs_sac_002")
out = nb.out
notebook_start = time.perf_counter()
SB3_PPO, PGLAB_PPO, SAC = "PPO (SB3)", "PPO (pglab)", "SAC (SB3)"
RF_NAMES = [f"REINFORCE {label}" for label in seed_002_variants(RF_EPISODES)]
SAC_SCALED = f"SAC (SB3) ÷ {SAC_PPO_RATIO:.1f}"

# %% [markdown]
# ## The claims and their rules, declared before any run
# One number per run decides each claim: its **test return** (100 deterministic episodes), its **protocol
# time** (training time per run at the seeds' protocols, projected from its measured cost per env step), its
# mean training return over the **first k episodes** or the first `SAC_STEPS` **env steps** (equal samples),
# its wall-clock for the first k episodes, or its log10 cost per env step. Different algorithms run in
# different processes with different random streams, so every comparison is unpaired.
# `ppo_best_compromise` (issue #11: its time criterion was never exercised) is now two orderings that both
# bite: PPO's reward above every REINFORCE variant's (the cheaper family) and its time below SAC's (the
# other high-reward algorithm). Nothing is tuned: every hyperparameter is seed 002's Table 1.

# %%
UNPAIRED, FASTER = Ordering(), Ordering(higher_is_better=False)
LAB_RUNS = "reference lab_setups.md §1.6 (the lab's published runs, seed 001's repo paper/example.tex)"
rf_spec = partial(ClaimSpec, source="seed 002 Fig. 2", quantity="test return", figure="fig2_test_return")
SEED_002_CLAIMS = [
    rf_spec("ppo_beats_reinforce", statement=f"{SB3_PPO} reaches a higher test return than every REINFORCE variant",
            parts=tuple(Comparison(UNPAIRED, SB3_PPO, rf) for rf in RF_NAMES)),
    rf_spec("sac_beats_reinforce", statement=f"{SAC} reaches a higher test return than every REINFORCE variant",
            parts=tuple(Comparison(UNPAIRED, SAC, rf) for rf in RF_NAMES)),
    ClaimSpec("ac_fraction_of_time", "seed 002 Fig. 2, §3", "per run, PPO and SAC take a fraction of "
              "REINFORCE's wall-clock (at the seeds' protocols)", "protocol time",
              tuple(Comparison(FASTER, ac, rf) for ac in (SB3_PPO, SAC) for rf in RF_NAMES),
              figure="fig2_wall_clock_protocol"),
    ClaimSpec("ppo_best_compromise", "seed 002 Fig. 2", "PPO is the best compromise between reward and time: "
              "it tests above every REINFORCE variant and trains faster than SAC", "test return | time",
              (*(Comparison(UNPAIRED, SB3_PPO, rf) for rf in RF_NAMES),
               Comparison(FASTER, f"{SB3_PPO} time", f"{SAC} time"))),
    ClaimSpec("sac_fewer_episodes", "seed 002 §3", "SAC is more sample-efficient than PPO: higher mean "
              "training return over the first k episodes", "first k episodes", (Comparison(UNPAIRED, SAC, SB3_PPO),)),
    ClaimSpec("sac_more_time", "seed 002 §3", "... but slower: more wall-clock for those k episodes",
              "wall-clock of first k episodes", (Comparison(UNPAIRED, SAC, SB3_PPO),)),
]  # fmt: skip

# %%
SEED_001_CLAIMS = [
    ClaimSpec("sac_obviously_better", "seed 001 §5.4 (text)", "SAC is obviously much better than PPO (compared "
              f"here at equal samples: mean training return over the first {SAC_STEPS:,} env steps)",
              "first env steps", (Comparison(UNPAIRED, SAC, SB3_PPO),), figure="ppo_sac_reward_vs_episode"),
    ClaimSpec("sac_ppo_time_ratio", LAB_RUNS, f"SAC is about {SAC_PPO_RATIO:.0f}× slower than PPO per env step "
              "(PPO 14.89 s, SAC 299.40 s per 50k-step run)", "log10 s per env step",
              (Comparison(Equivalence(np.log10(2), "within a factor 2 of the lab's ratio (machine-dependent)"),
                          SAC_SCALED, SB3_PPO),)),
    ClaimSpec("ppo_test_001", LAB_RUNS, f"after {PROTOCOL_STEPS:,} steps SB3 PPO (defaults) tests at 500 ± 0",
              "test return", (Comparison(Threshold(475.0, "the env's reward_threshold 475"), SB3_PPO),),
              figure="fig2_test_return"),
    ClaimSpec("sac_test_001", LAB_RUNS, f"after {PROTOCOL_STEPS:,} steps SB3 SAC tests at 495 ± 27",
              "test return at 50k SAC steps", (Comparison(Equivalence(27.0, "the lab's ± 27"), SAC, target=495.0),)),
]  # fmt: skip
PGLAB_MARGIN = Equivalence(50.0, "±10% of the 500-step maximum (this project's tolerance; SB3 gives no ±)")

# %% [markdown]
# ### Stability: seed 002 Fig. 3 and §3, seed 001 §5.4
# Seed 002 says its Fig. 3 shows the actor-critic family's "lower variance", that SAC "is less stable" while
# PPO "has a smooth convergence", and that REINFORCE "suffers from extreme instabilities at training time";
# seed 001 says the opposite of PPO: its path "is not linear as the SAC", with "its own spikes and decreases".
# Two measures per run, declared here (`pglab.analysis.stability`, the same as robot_learning_001's):
# - **noise** (within-run volatility): std of the training returns around their trailing `CURVE_WINDOW`-episode
#   average over the second half of the run: how much the curve jumps around its current level, with the
#   learning trend removed (a plain std of the returns would count steady learning as instability);
# - **spread** (across runs): each run's absolute deviation of its final return (mean of its last 10% of
#   episodes, `pglab.stats.final_performance`) from the median of its arm: the mean over an arm is its mean
#   absolute deviation, robust to one outlying run (the bootstrap keeps the median fixed: a slightly too
#   narrow interval).
# Fig. 3 pools a family's runs (one ellipse per family), so the family claims pool them too: actor-critic =
# SB3 PPO + SAC, REINFORCE = its five variants, spread around the family's median. All unpaired. SAC has
# `SAC_RUNS` runs: its comparisons are likely inconclusive, and that is the result at this n. Both measures are
# in return units; a run stuck near a low return has a low noise too, which the discussion weighs.

# %%
CALMER = Ordering(higher_is_better=False)
AC, RF = ACTOR_CRITIC_FAMILY, REINFORCE_FAMILY
STABILITY_CLAIMS = [
    ClaimSpec("ac_family_lower_spread", "seed 002 Fig. 3", "the actor-critic family (PPO, SAC) has a lower spread "
              "of final returns across runs than the REINFORCE family", "family spread", (Comparison(CALMER, AC, RF),),
              figure="fig3_final_return_spread"),
    ClaimSpec("ac_family_less_noisy", "seed 002 Fig. 3, §3", "... and less noisy training curves (REINFORCE "
              "'suffers from extreme instabilities at training time')", "family noise", (Comparison(CALMER, AC, RF),),
              figure="fig3_noise"),
    ClaimSpec("sac_less_stable_noise", "seed 002 §3", "SAC is less stable than PPO (PPO has a smooth "
              "convergence): SAC's training curve is noisier", "noise", (Comparison(UNPAIRED, SAC, SB3_PPO),),
              figure="fig3_noise"),
    ClaimSpec("sac_less_stable_spread", "seed 002 §3", "... and SAC's final returns spread more across runs",
              "spread", (Comparison(UNPAIRED, SAC, SB3_PPO),), figure="fig3_final_return_spread"),
    ClaimSpec("ppo_spikier_001", "seed 001 §5.4 (text)", "PPO's path 'is not linear as the SAC', with 'its own "
              "spikes and decreases': PPO's training curve is noisier than SAC's", "noise",
              (Comparison(UNPAIRED, SB3_PPO, SAC),), figure="fig3_noise"),
]  # fmt: skip
claims_table(SEED_002_CLAIMS + SEED_001_CLAIMS + STABILITY_CLAIMS)

# %% [markdown]
# ## Runs
# SAC is by far the most expensive: one gradient step on a 512-sample minibatch of two 256-256 critics and an
# actor after every env step (its measured cost per step is in the summary below), so the default scale
# trains seed 001's own protocol only, `SAC_RUNS` runs of `SAC_STEPS` steps, not seed 002's 30 runs (paper
# scale, or a cluster: see the README). The claims state that n, and the interval decides (with 3 runs most
# SAC orderings will be inconclusive).

# %%
t0 = time.perf_counter()
reinforce = run_sweep(seed_002_variants(RF_EPISODES), range(RF_RUNS), workers=WORKERS, desc="REINFORCE")
print(
    f"REINFORCE: {len(reinforce.runs)} runs, {reinforce.trained} trained now (the rest read from the store)"
)

# %%
sac = run_sweep(
    {SAC: SB3SACConfig(total_timesteps=SAC_STEPS, test_episodes=TEST_EPISODES)},
    range(SAC_RUNS),
    workers=WORKERS,
    desc="SAC",
)
nb.record_runs("SAC", sac)
print(f"SAC: {sac.trained} of {len(sac.runs)} runs trained now")

# %%
ppo = run_sweep(
    {
        SB3_PPO: SB3PPOConfig(total_timesteps=PPO_STEPS, test_episodes=TEST_EPISODES),
        PGLAB_PPO: PPOConfig(total_timesteps=PPO_STEPS, test_episodes=TEST_EPISODES),
    },
    range(PPO_RUNS),
    workers=WORKERS,
    desc="PPO",
)
nb.record_runs("PPO", ppo)
print(
    f"PPO: {ppo.trained} of {len(ppo.runs)} runs trained now; the three sweeps took {time.perf_counter() - t0:.0f} s"
)

# %%
rf_label = {label: f"REINFORCE {label}" for label in seed_002_variants(RF_EPISODES)}
runs = pd.concat(
    [
        run_summary(reinforce, REINFORCE_FAMILY).assign(algorithm=lambda d: d["variant"].map(rf_label)),
        run_summary(sac, ACTOR_CRITIC_FAMILY).assign(algorithm=lambda d: d["variant"]),
        run_summary(ppo, ACTOR_CRITIC_FAMILY).assign(algorithm=lambda d: d["variant"]),
    ],
    ignore_index=True,
)
episodes = pd.concat(
    [
        reinforce.episodes.assign(algorithm=lambda d: d["variant"].map(rf_label)),
        sac.episodes.assign(algorithm=lambda d: d["variant"]),
        ppo.episodes.assign(algorithm=lambda d: d["variant"]),
    ],
    ignore_index=True,
)
ORDER = [*rf_label.values(), SB3_PPO, SAC, PGLAB_PPO]

# Per-run time at the seeds' protocols: REINFORCE at 50,000 episodes (its remaining episodes as long as its
# last 100), PPO and SAC at 50,000 env steps, each at the run's measured cost per env step
rf_steps = projected_env_steps(reinforce.episodes, PROTOCOL_EPISODES, tail=100)
runs = runs.merge(rf_steps[["variant", "seed", "projected_env_steps"]], on=["variant", "seed"], how="left")
runs["protocol_steps"] = runs["projected_env_steps"].fillna(PROTOCOL_STEPS)
runs["protocol_s"] = runs["s_per_env_step"] * runs["protocol_steps"]
summary = (
    runs.groupby("algorithm")
    .agg(
        runs=("seed", "size"),
        test_return=("test_mean_return", "mean"),
        test_std=("test_std_return", "mean"),
        episodes=("episodes", "mean"),
        env_steps=("env_steps", "mean"),
        train_s=("train_s", "mean"),
        ms_per_step=("s_per_env_step", lambda s: 1e3 * s.mean()),
        protocol_s=("protocol_s", "mean"),
    )
    .reindex(ORDER)
)
summary.round(2)

# %% [markdown]
# `train_s` is the measured training time per run at this notebook's budgets; `protocol_s` is what one run
# would take here at the seeds' protocols (REINFORCE 50,000 episodes, PPO and SAC 50,000 steps), from the
# measured cost per env step.
#
# ## Seed 002 Fig. 2: average reward and wall-clock per run

# %%
seed002 = runs[runs["algorithm"] != PGLAB_PPO]
budgets = f"REINFORCE {RF_EPISODES:,} episodes, PPO {PPO_STEPS:,} steps, SAC {SAC_STEPS:,} steps"
bar_chart(
    seed002,
    out / "fig2_test_return",
    title=f"seed 002 Fig. 2: test return per run\n({budgets})",
    x="algorithm",
    y="test_mean_return",
    ylabel=f"mean return of {TEST_EPISODES} deterministic test episodes",
    order=ORDER[:-1],
)
bar_chart(
    seed002,
    out / "fig2_wall_clock",
    title=f"seed 002 Fig. 2: training wall-clock per run\n({budgets})",
    x="algorithm",
    y="train_s",
    ylabel="training time per run [s] (log scale)",
    order=ORDER[:-1],
    log=True,
)
bar_chart(
    seed002,
    out / "fig2_wall_clock_protocol",
    title="seed 002 Fig. 2 at the seeds' protocols: wall-clock per run, projected\n"
    f"(REINFORCE {PROTOCOL_EPISODES:,} episodes, PPO and SAC {PROTOCOL_STEPS:,} steps; measured s per step)",
    x="algorithm",
    y="protocol_s",
    ylabel="projected training time per run [s] (log scale)",
    order=ORDER[:-1],
    log=True,
)

# %% [markdown]
# ## Seed 002 Fig. 3: best average reward against the episodes needed
# One point per run: the best sliding-window mean of its training return and the episode at which that window
# ends; a 95% covariance ellipse per family of at least 10 runs (a bivariate normal fitted to log10 episodes
# and return, clipped to the feasible returns [0, 500]; issue #11: an ellipse over 5 points reached 700 and −80).
# This figure is seed 002's; the claims use per-run final or test returns, not these maxima.

# %%
best = best_average(episodes, WINDOW).merge(
    runs[["variant", "seed", "family", "algorithm"]], on=["variant", "seed"]
)
fig3 = best[best["algorithm"] != PGLAB_PPO]
with plt.rc_context({"legend.loc": (1.02, 0.0)}):  # legend beside the axes: inside it hides SAC's points
    scatter_ellipses(
        fig3,
        out / "fig3_best_average_vs_episodes",
        title=f"seed 002 Fig. 3: best {WINDOW}-episode average reward of each run\n({budgets})",
        x="episodes_to_best",
        y="best_average_return",
        hue="family",
        style="algorithm",
        xlabel="training episodes needed to reach it (log scale)",
        ylabel=f"best {WINDOW}-episode average return",
        logx=True,
        y_range=(0, 500),
    )
fig3.groupby("algorithm")[["best_average_return", "episodes_to_best"]].mean().reindex(ORDER[:-1]).round(1)

# %% [markdown]
# ## Seed 002 Fig. 3: stability within and across runs
# Left: each run's noise (the within-run volatility declared above); right: each run's final return, whose
# spread across runs the spread claims decide. Every run is a point.

# %%
noise = return_noise(episodes, CURVE_WINDOW, by=("algorithm", "seed"))
stability = noise.merge(
    final_performance(episodes, by=("algorithm", "seed")).rename("final_return").reset_index()
)
seed002_order = ORDER[:-1]
for name, column, ylabel in (
    ("fig3_noise", "noise", f"std around the {CURVE_WINDOW}-episode average (2nd half)"),
    ("fig3_final_return_spread", "final_return", "final return (mean of the last 10% of episodes)"),
):
    strip_box(
        stability,
        out / name,
        title=f"seed 002 Fig. 3, stability: {column.replace('_', ' ')} per run\n({budgets})",
        x="algorithm",
        y=column,
        ylabel=ylabel,
        order=seed002_order,
    )
stability.groupby("algorithm")[["noise", "final_return"]].agg(["mean", "std"]).reindex(seed002_order).round(2)

# %% [markdown]
# ## Seed 001 Figs. 6–7: reward histories of PPO and SAC

# %%
for fig, label, steps in (("fig6_ppo", SB3_PPO, PPO_STEPS), ("fig7_sac", SAC, SAC_STEPS)):
    learning_curve(
        episodes[episodes["algorithm"] == label],
        out / f"{fig}_reward_history",
        title=f"seed 001 Fig. {fig[3]}: reward history of {label}, {steps:,} env steps",
        x="env_steps",
        hue="algorithm",
        window=CURVE_WINDOW,
        max_return=500,
        xlabel="env steps",
        ylabel="training episode return",
    )
learning_curve(
    episodes[episodes["algorithm"].isin([SB3_PPO, SAC])],
    out / "ppo_sac_reward_vs_episode",
    title="seed 002 §3: PPO vs SAC per training episode",
    x="episode",
    hue="algorithm",
    window=WINDOW,
    max_return=500,
    xlabel="training episode",
    ylabel="training episode return",
)
learning_curve(
    episodes[episodes["algorithm"].isin([SB3_PPO, SAC, PGLAB_PPO])],
    out / "ppo_sac_reward_vs_wall_clock",
    title="seed 002 §3: PPO vs SAC against wall-clock",
    x="wall_s",
    hue="algorithm",
    window=WINDOW,
    max_return=500,
    xlabel="training wall-clock [s]",
    ylabel="training episode return",
)

# %% [markdown]
# ## pglab's PPO beside Stable-Baselines3's, at identical hyperparameters

# %%
learning_curve(
    episodes[episodes["algorithm"].isin([SB3_PPO, PGLAB_PPO])],
    out / "pglab_vs_sb3_ppo",
    title=f"PPO: pglab (numpy) vs Stable-Baselines3, seed 002 Table 1, {PPO_STEPS:,} env steps",
    x="env_steps",
    hue="algorithm",
    window=CURVE_WINDOW,
    max_return=500,
    xlabel="env steps",
    ylabel="training episode return",
)
bar_chart(
    runs[runs["algorithm"].isin([SB3_PPO, PGLAB_PPO])],
    out / "pglab_vs_sb3_ppo_wall_clock",
    title=f"PPO training wall-clock per run, {PPO_STEPS:,} env steps",
    x="algorithm",
    y="train_s",
    ylabel="training time per run [s]",
    order=[SB3_PPO, PGLAB_PPO],
)
summary.loc[[SB3_PPO, PGLAB_PPO], ["test_return", "test_std", "train_s", "ms_per_step"]].round(3)

# %% [markdown]
# ## Claims
# The per-run values each claim is decided on (see the declarations above); k is the fewest training episodes
# of any SAC or PPO run, so that every run contributes the same episodes.

# %%
by_run = runs.set_index(["algorithm", "seed"])
test, protocol_time = by_run["test_mean_return"], by_run["protocol_s"]
sb3_runs = episodes[episodes["algorithm"].isin([SB3_PPO, SAC])]
k = int(sb3_runs.groupby(["variant", "seed"]).size().min())
head = first_episodes(sb3_runs, k).set_index(["variant", "seed"])
log_cost = pd.concat(  # log10 s per env step; the SAC arm divided by the lab's ratio
    {
        SB3_PPO: np.log10(by_run.loc[SB3_PPO, "s_per_env_step"]),
        SAC_SCALED: np.log10(by_run.loc[SAC, "s_per_env_step"] / SAC_PPO_RATIO),
    }
)
family_of = {**{rf: RF for rf in RF_NAMES}, SB3_PPO: AC, SAC: AC}
per_algorithm = stability.set_index(["algorithm", "seed"])
per_run = {
    "family spread": deviation_from_median(by_family(per_algorithm["final_return"], family_of)),
    "family noise": by_family(per_algorithm["noise"], family_of),
    "noise": per_algorithm["noise"],
    "spread": deviation_from_median(per_algorithm["final_return"]),
    "test return": test,
    "protocol time": protocol_time,
    "test return | time": pd.concat([test, protocol_time.rename(lambda a: f"{a} time", level=0)]),
    "first k episodes": head["mean_return"],
    "wall-clock of first k episodes": head["wall_s"],
    "first env steps": mean_return_within_steps(sb3_runs, SAC_STEPS),
    "log10 s per env step": log_cost,
    "test return at 50k SAC steps": test if SAC_STEPS == PROTOCOL_STEPS else None,
}

# %%
claims = nb.claims
record(claims, SEED_002_CLAIMS + SEED_001_CLAIMS + STABILITY_CLAIMS, per_run)
ppo_final = final_performance(
    episodes[episodes["algorithm"].isin([SB3_PPO, PGLAB_PPO])], by=("algorithm", "seed")
)
matches = Comparison(PGLAB_MARGIN, PGLAB_PPO, SB3_PPO).decide(ppo_final)
claims.check(
    "pglab_ppo_matches_sb3",
    source="pglab.algos.ppo against Stable-Baselines3 (seed 002 Table 1 hyperparameters)",
    statement="pglab's PPO learns like SB3's: final training return (mean of the last 10% of episodes; not at "
    "the 500 cap, unlike the test returns) equivalent within the margin",
    expected="holds if the 95% CI of the difference lies inside the margin (inconclusive counts as fails)",
    measured={"difference": matches.estimate},
    decision=matches,
    min_scale="default",
    figure="pglab_vs_sb3_ppo",
)
speedup = summary.loc[SB3_PPO, "train_s"] / summary.loc[PGLAB_PPO, "train_s"]
claims.check(
    "pglab_ppo_faster",
    source="benchmarks/ppo_speed.py (measured there; here as a sanity check)",
    statement="pglab's numpy PPO trains faster than SB3's PPO at identical hyperparameters",
    expected="SB3 / pglab mean training time per run > 2",
    measured=round(speedup, 1),
    n=PPO_RUNS,
    holds=bool(speedup > 2),
)
nb.finish()
claims  # noqa: B018

# %% [markdown]
# ### How long seed 002's protocol would take here
# 30 runs per algorithm, REINFORCE 50,000 episodes per run, PPO and SAC 50,000 env steps per run, on this
# machine's 2 cores, from the measured cost per env step:

# %%
paper = (summary["protocol_s"] * PAPER_RUNS / CORES / 3600).rename("hours for 30 runs on 2 cores")
print(paper.round(2).to_string())
print(f"total: {paper.sum():.1f} h; this notebook took {time.perf_counter() - notebook_start:.0f} s")

# %% [markdown]
# ## Discussion


# %%
def said(claim_id: str) -> str:
    claim = verdict_of(claims, claim_id)
    return f"**{claim.verdict}** (`{claim_id}`, n = {claim.n})"


ms = summary["ms_per_step"]
calm = stability.groupby("algorithm")[["noise"]].mean()
rf_protocol = summary.loc[RF_NAMES, "protocol_s"]
markdown(
    f"""Budgets of this build: REINFORCE {RF_RUNS} runs × {RF_EPISODES:,} episodes per variant, PPO
{PPO_RUNS} runs × {PPO_STEPS:,} steps (SB3 and pglab each), SAC {SAC_RUNS} runs × {SAC_STEPS:,} steps.

**Reward.** PPO tests above every REINFORCE variant: {said("ppo_beats_reinforce")}; SAC, at its shorter
budget: {said("sac_beats_reinforce")}. PPO at 500 ± 0 after {PROTOCOL_STEPS:,} steps (the lab's runs):
{said("ppo_test_001")} (mean test return {summary.loc[SB3_PPO, "test_return"]:.1f}). SAC at 495 ± 27:
{said("sac_test_001")} (after {SAC_STEPS:,} steps its mean test return is {summary.loc[SAC, "test_return"]:.1f}).
Seed 001's "SAC is obviously much better than PPO", at equal samples: {said("sac_obviously_better")}.

**Wall-clock.** Measured cost per env step: SB3 PPO {ms[SB3_PPO]:.2f} ms, SAC {ms[SAC]:.1f} ms, pglab PPO
{ms[PGLAB_PPO]:.2f} ms; SAC / PPO = {ms[SAC] / ms[SB3_PPO]:.1f}× (the lab's runs: {SAC_PPO_RATIO:.1f}×):
{said("sac_ppo_time_ratio")}. SAC is more sample-efficient ({said("sac_fewer_episodes")}) and slower
({said("sac_more_time")}) over the first {k} episodes. Projected to the seeds' protocols, a REINFORCE run takes
{rf_protocol.min():.1f}–{rf_protocol.max():.1f} s here (pglab's batched engine steps all runs in lockstep),
PPO {summary.loc[SB3_PPO, "protocol_s"]:.1f} s and SAC {summary.loc[SAC, "protocol_s"]:.0f} s, so "actor-critic
methods take a fraction of REINFORCE's time" is {said("ac_fraction_of_time")}; seed 002's ordering reflects
REINFORCE trained one run at a time through torch autograd. PPO as the best compromise (reward above
REINFORCE, time below SAC): {said("ppo_best_compromise")}.

**Stability** (noise: std around the {CURVE_WINDOW}-episode average, 2nd half; spread: mean absolute
deviation of final returns from the median). Mean noise: SB3 PPO {calm.loc[SB3_PPO, "noise"]:.1f}, SAC
{calm.loc[SAC, "noise"]:.1f}, REINFORCE variants {calm.loc[RF_NAMES, "noise"].min():.1f}–{calm.loc[RF_NAMES, "noise"].max():.1f}.
The actor-critic family spreads less across runs ({said("ac_family_lower_spread")}) and is less noisy
({said("ac_family_less_noisy")}). Seed 002's "SAC is less stable than PPO": noisier
{said("sac_less_stable_noise")}, wider spread {said("sac_less_stable_spread")}; seed 001's opposite reading
("PPO has its own spikes and decreases"): {said("ppo_spikier_001")}."""
)

# %%
final_sd = ppo_final.groupby(level="algorithm").std()  # across seeds, per implementation
half_width = 1.96 * final_sd.mean() * np.sqrt(2 / PPO_RUNS)
markdown(
    f"""**pglab's PPO** against SB3's at identical hyperparameters: {said("pglab_ppo_matches_sb3")}
(difference {matches.estimate:.1f}, 95% CI {interval_text(verdict_of(claims, "pglab_ppo_matches_sb3"))}). The
two draw their initial weights and action noise from different generators, so their runs are unpaired, and
their final returns spread by an SD of {final_sd.mean():.0f} across seeds, so the interval's expected half-width
at {PPO_RUNS} runs each, 1.96 SD √(2 / n), is {half_width:.0f}: against the ±{PGLAB_MARGIN.margin:.0f} margin, even
two identical implementations would seldom show equivalence at this n. The one-update tests pin pglab's update to SB3's `PPO.train`. pglab's PPO is
{summary.loc[SB3_PPO, "train_s"] / summary.loc[PGLAB_PPO, "train_s"]:.1f}× faster per run
({said("pglab_ppo_faster")}). This notebook took {time.perf_counter() - notebook_start:.0f} s."""
)

# %% [markdown]
# **Protocol differences.** Seed 001 tests over 300 episodes with SB3 1.6.2, where the 500-step cap was a
# true terminal without bootstrap (reference §1.2); here SB3 2.9 sees it as a time limit and bootstraps, and
# the test uses 100 episodes, as seed 002. SAC's hyperparameters are seed 002's Table 1 (batch 512,
# γ = 0.995) for both seeds' claims; seed 001 says it used SB3's defaults (batch 256, γ = 0.99). The numbers
# 500 ± 0, 495 ± 27 and the run times 14.89 s / 299.40 s come from the lab's published runs (reference §1.6),
# not from seed 001's §5.4. The SAC / PPO time ratio depends on the machine and its load.
