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
# seed 001 (Figs. 6–7: reward histories of PPO and SAC; test returns after 50,000 steps, PPO 500 ± 0 and
# SAC 495 ± 27, with SAC about 20× slower per run), on the lab's continuous cart-pole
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
from pglab.experiment import figure_dir, scaled

RF_RUNS = scaled(smoke=2, default=30, paper=30)  # REINFORCE runs per variant, as robot_learning_002 (002: 30)
RF_EPISODES = scaled(smoke=30, default=2_000, paper=50_000)  # episodes per run, as robot_learning_002
PPO_RUNS = scaled(smoke=1, default=3, paper=30)  # runs of SB3 PPO and of pglab's PPO (seed 002: 30)
PPO_STEPS = scaled(smoke=2_048, default=50_000, paper=50_000)  # env steps per PPO run (seed 001: 50,000)
SAC_RUNS = scaled(smoke=1, default=2, paper=30)  # SB3 SAC runs (seed 002: 30)
SAC_STEPS = scaled(smoke=300, default=10_000, paper=50_000)  # env steps per SAC run (reduced at default)
TEST_EPISODES = scaled(smoke=5, default=100, paper=100)  # deterministic test episodes per PPO/SAC run
WINDOW = scaled(smoke=5, default=20, paper=50)  # sliding window of the best average reward (Fig. 3)
CURVE_WINDOW = scaled(smoke=5, default=20, paper=50)  # moving average of the reward histories (seed 001: 50)
WORKERS = scaled(smoke=1, default=None, paper=None)  # training processes (None: PGLAB_WORKERS or all cores)
PROTOCOL_EPISODES = 50_000  # seed 002's REINFORCE budget, for the projected times
PROTOCOL_STEPS = 50_000  # seed 001's PPO/SAC budget, for the projected times
PAPER_RUNS = 30  # seed 002's runs per algorithm, for the paper-scale time estimate
CORES = 2  # this machine's cores, for the same estimate

# %%
import time

import matplotlib.pyplot as plt
import pandas as pd
import torch

from pglab.algos.ppo import PPOConfig
from pglab.algos.reinforce import seed_002_variants
from pglab.algos.sb3 import SB3PPOConfig, SB3SACConfig
from pglab.claims import Claims
from pglab.plots import bar_chart, learning_curve, scatter_ellipses
from pglab.analysis.ppo_vs_sac_002 import (
    ACTOR_CRITIC_FAMILY,
    REINFORCE_FAMILY,
    best_average,
    first_episodes,
    projected_env_steps,
    run_summary,
)
from pglab.sweep import run_sweep

torch.set_num_threads(1)
NOTEBOOK = "ppo_vs_sac_002"
out = figure_dir(NOTEBOOK)
notebook_start = time.perf_counter()
SB3_PPO, PGLAB_PPO, SAC = "PPO (SB3)", "PPO (pglab)", "SAC (SB3)"

# %% [markdown]
# ## Runs
# SAC is by far the most expensive: one gradient step on a 512-sample minibatch of two 256-256 critics and an
# actor after every env step. Here that costs tens of milliseconds per step on the shared 2-core machine
# (about 15 ms when it is quiet), so 50,000 steps take 15–40 minutes per run; the default scale therefore
# trains SAC for `SAC_STEPS` steps only, and its 50,000-step test return is checked at paper scale.

# %%
t0 = time.perf_counter()
reinforce = run_sweep(
    seed_002_variants(RF_EPISODES), range(RF_RUNS), workers=WORKERS, progress=False, desc="REINFORCE"
)
print(
    f"REINFORCE: {len(reinforce.runs)} runs, {reinforce.trained} trained now (the rest read from the store)"
)

# %%
sac = run_sweep(
    {SAC: SB3SACConfig(total_timesteps=SAC_STEPS, test_episodes=TEST_EPISODES)},
    range(SAC_RUNS),
    workers=WORKERS,
    progress=False,
    desc="SAC",
)
print(f"SAC: {sac.trained} of {len(sac.runs)} runs trained now")

# %%
ppo = run_sweep(
    {
        SB3_PPO: SB3PPOConfig(total_timesteps=PPO_STEPS, test_episodes=TEST_EPISODES),
        PGLAB_PPO: PPOConfig(total_timesteps=PPO_STEPS, test_episodes=TEST_EPISODES),
    },
    range(PPO_RUNS),
    workers=WORKERS,
    progress=False,
    desc="PPO",
)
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
# ends; one 95% covariance ellipse per family (a bivariate normal fitted to log10 episodes and return, so it
# can reach past the 500-step cap).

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
    )
fig3.groupby("algorithm")[["best_average_return", "episodes_to_best"]].mean().reindex(ORDER[:-1]).round(1)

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

# %%
claims = Claims(NOTEBOOK)
mean = summary["test_return"]
protocol = summary["protocol_s"]
rf_names = list(rf_label.values())
rf_mean = mean[rf_names]

for label, budget in ((SB3_PPO, f"{PPO_STEPS:,} steps"), (SAC, f"{SAC_STEPS:,} steps")):
    claims.check(
        f"{label.split()[0].lower()}_beats_reinforce",
        source="seed 002 Fig. 2",
        statement=f"{label} ({budget}) reaches a higher test return than every REINFORCE variant "
        f"({RF_EPISODES:,} episodes)",
        expected=f"mean test return of {label} > that of every REINFORCE variant",
        measured={label: mean[label], **rf_mean.to_dict()},
        holds=bool(mean[label] > rf_mean.max()),
    )

claims.check(
    "ac_fraction_of_time",
    source="seed 002 Fig. 2, §3",
    statement="per run, PPO and SAC take a fraction of REINFORCE's wall-clock time (at the seeds' protocols: "
    f"{PROTOCOL_STEPS:,} steps against {PROTOCOL_EPISODES:,} episodes; projected from measured s per step)",
    expected="projected time per run of PPO and of SAC < that of every REINFORCE variant",
    measured=protocol[[SB3_PPO, SAC, *rf_names]].round(1).to_dict(),
    holds=bool(protocol[[SB3_PPO, SAC]].max() < protocol[rf_names].min()),
)

near_best = mean[mean >= 0.95 * mean[ORDER[:-1]].max()].index.intersection(ORDER[:-1])
claims.check(
    "ppo_best_compromise",
    source="seed 002 Fig. 2",
    statement="PPO is the best compromise between reward and time: of the algorithms within 5% of the best "
    "mean test return, it takes the least time per run (at the seeds' protocols, projected)",
    expected="PPO (SB3) = argmin projected time among algorithms with test return ≥ 95% of the best "
    "(measured: [test return, projected s per run])",
    measured={name: [round(mean[name], 1), round(protocol[name], 1)] for name in ORDER[:-1]},
    holds=bool(protocol[near_best].idxmin() == SB3_PPO),
)

sb3_runs = episodes[episodes["algorithm"].isin([SB3_PPO, SAC])]
k = int(sb3_runs.groupby(["variant", "seed"]).size().min())  # the fewest episodes of any SAC or PPO run
head = sb3_runs[sb3_runs["episode"] < k]
head_best = best_average(head, WINDOW).merge(first_episodes(head, k), on=["variant", "seed"])
at_k = head_best.groupby("variant")[["best_average_return", "wall_s", "env_steps"]].mean()
claims.check(
    "sac_fewer_episodes_more_time",
    source="seed 002 §3",
    statement=f"SAC is more sample-efficient but slower: within the first {k} training episodes it reaches a "
    f"higher {WINDOW}-episode average return than PPO, yet spends more wall-clock on them",
    expected="SAC > PPO in best average return within k episodes, and SAC > PPO in wall-clock for them",
    measured={name: row.round(1).to_dict() for name, row in at_k.iterrows()},
    holds=bool(
        at_k.loc[SAC, "best_average_return"] > at_k.loc[SB3_PPO, "best_average_return"]
        and at_k.loc[SAC, "wall_s"] > at_k.loc[SB3_PPO, "wall_s"]
    ),
)

ratio = summary.loc[SAC, "ms_per_step"] / summary.loc[SB3_PPO, "ms_per_step"]
claims.check(
    "sac_ppo_time_ratio",
    source="seed 001 §5.4 (PPO 14.89 s, SAC 299.40 s per 50k-step run)",
    statement="SAC is about 20× slower than PPO per env step (Stable-Baselines3, same env)",
    expected="ratio of training s per env step in [10, 40] (about 20×, within a factor 2)",
    measured=round(ratio, 1),
    holds=bool(10 <= ratio <= 40),
)

ppo_tests = runs.loc[runs["algorithm"] == SB3_PPO, ["test_mean_return", "test_std_return"]]
claims.check(
    "ppo_test_001",
    source="seed 001 §5.4",
    statement=f"after {PROTOCOL_STEPS:,} steps, SB3 PPO (defaults) tests at 500 ± 0",
    expected="500 ± 0 (one run); reproduced if the mean over runs ≥ 475 (the env's solved threshold)",
    measured=[f"{m:.1f} ± {s:.1f}" for m, s in ppo_tests.to_numpy()],
    holds=bool(ppo_tests["test_mean_return"].mean() >= 475) if PPO_STEPS == PROTOCOL_STEPS else None,
)
sac_tests = runs.loc[runs["algorithm"] == SAC, ["test_mean_return", "test_std_return"]]
claims.check(
    "sac_test_001",
    source="seed 001 §5.4",
    statement=f"after {PROTOCOL_STEPS:,} steps, SB3 SAC (defaults) tests at 495 ± 27 "
    f"(here: {SAC_STEPS:,} steps)",
    expected="mean over runs within 495 ± 27; checked only with the full 50,000 steps",
    measured=[f"{m:.1f} ± {s:.1f}" for m, s in sac_tests.to_numpy()],
    holds=bool(abs(sac_tests["test_mean_return"].mean() - 495) <= 27)
    if SAC_STEPS == PROTOCOL_STEPS
    else None,
)

gap = mean[PGLAB_PPO] - mean[SB3_PPO]
claims.check(
    "pglab_ppo_matches_sb3",
    source="this issue (pglab.algos.ppo against SB3, seed 002 Table 1)",
    statement="pglab's PPO reaches the same test return as SB3's PPO at identical hyperparameters",
    expected="|mean test return difference| ≤ 50 (10% of the maximum 500)",
    measured={PGLAB_PPO: mean[PGLAB_PPO], SB3_PPO: mean[SB3_PPO]},
    holds=bool(abs(gap) <= 50),
)
speedup = summary.loc[SB3_PPO, "train_s"] / summary.loc[PGLAB_PPO, "train_s"]
claims.check(
    "pglab_ppo_faster",
    source="this issue (benchmarks/ppo_speed.py)",
    statement="pglab's numpy PPO trains faster than SB3's PPO at identical hyperparameters",
    expected="SB3 / pglab training time per run > 2",
    measured=round(speedup, 1),
    holds=bool(speedup > 2),
)
claims.write(out)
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
# **Reward: reproduced.** PPO (SB3, Table 1 = SB3 defaults, 50,000 steps) tests at or near the 500-step cap,
# as seed 001's 500 ± 0, and above every REINFORCE variant (`ppo_beats_reinforce`, `ppo_test_001`); SAC beats
# them too although it trained for only a fifth of seed 001's budget (`sac_beats_reinforce`). In Fig. 3 the
# actor-critic runs sit at higher best averages after far fewer episodes than the REINFORCE runs, whose best
# windows mostly come at the end of their 2,000 episodes (they are still improving when the budget ends; at
# seed 002's 50,000 episodes they would move right). The training curves of PPO (Fig. 6) stay below its test
# returns because they are episodes of the stochastic policy, the test uses its mean action.
#
# **Wall-clock: the ordering of seed 002 holds for SAC against PPO, not for REINFORCE.** SAC is the more
# sample-efficient and the slower of the two (`sac_fewer_episodes_more_time`): within the same first episodes
# it climbs well above PPO, yet spends tens of times longer on them, since it takes one gradient step of two
# 256-256 critics and an actor on 512 samples after every env step; PPO is the best reward/time compromise
# (`ppo_best_compromise`). At default scale we measured SAC ≈ 36× slower than SB3 PPO per env step
# (`sac_ppo_time_ratio`; seed 001: 20× on its laptop). The ratio depends on the machine and its load: on this
# shared 2-core box SAC's per-step cost ranged from about 15 ms (quiet) to 130 ms (four notebooks at once),
# PPO's from 1.5 to 3.3 ms. "Actor-critic methods take a fraction of REINFORCE's time" is **not reproduced**
# (`ac_fraction_of_time`): pglab trains REINFORCE in a batched engine that steps all runs in lockstep, at
# 0.01–0.03 ms per env step and run, so at default scale we measured that even seed 002's 50,000 episodes
# project to about 0.5–1.5 minutes per run, about as long as PPO's 50,000 steps and 36–140× less than SAC's.
# Seed 002's ordering reflects REINFORCE trained one run at a time through torch autograd for 50,000
# episodes; what survives is that REINFORCE does not reach PPO's reward within its budget.
#
# **pglab's PPO** reaches the same test return as SB3's at identical hyperparameters, and its learning curve
# lies inside SB3's band (`pglab_ppo_matches_sb3`), about 6× faster per run (`pglab_ppo_faster`).
#
# **Budgets and what was not checked.** At default scale SAC trains 10,000 steps instead of 50,000 (two runs):
# at the measured 70–130 ms per step here, one 50,000-step run takes one to two hours, so its 50,000-step test
# return (seed 001: 495 ± 27) is left to paper scale (`sac_test_001`: not checked; after 10,000 steps we measured
# about 375). PPO runs 3 seeds instead of 30. At default scale the whole notebook took about 20 minutes on the
# shared machine under a load average of 6–8, SAC alone about 12 of them; seed 002's protocol (30 runs per
# algorithm, REINFORCE 50,000 episodes, PPO and SAC 50,000 steps) would take about 17 hours on its 2 cores,
# 15 of them SAC (table above). Seed 001 tests over 300 episodes with SB3 1.6.2, where the 500-step cap was
# a true terminal without bootstrap (reference §1.2); here SB3 2.9 sees it as a time limit and bootstraps, and
# the test uses 100 episodes, as seed 002. SAC's hyperparameters are seed 002's Table 1 (batch 512,
# γ = 0.995) for both seeds' claims; seed 001 says it used SB3's defaults (batch 256, γ = 0.99).
