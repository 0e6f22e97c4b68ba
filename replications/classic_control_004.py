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
# # REINFORCE with a baseline, one-step actor-critic and PPO on CartPole, Acrobot and LunarLander (seed 004)
# Source: seed 004 (REINFORCE with a learned state-value baseline, Algorithm 1, Figs. 1–6; one-step
# actor-critic, Algorithm 2, Figs. 7–9; PPO with the clipped surrogate, Algorithm 3, Figs. 10–12; and the
# comparison of Sec. 6), on gymnasium's CartPole-v1, Acrobot-v1 and LunarLander-v3 (seed 004's LunarLander-v2
# is v3 in gymnasium 1.x). All policies are softmax over the discrete actions.
#
# The algorithms are pglab's (`pglab.analysis.classic_control_004.seed_004_configs`), with seed 004's network sizes,
# learning rates, discount and budgets as its code has them (reference `lab_setups.md` §2; where the paper's
# text and its code differ, the code is used and the discussion says so). "Learned" means what seed 004's
# figures show: a run's 10-episode moving average reaches the env's gymnasium `reward_threshold` (CartPole 475,
# Acrobot −100, LunarLander 200). At default scale CartPole and Acrobot are trained with shortened budgets;
# on LunarLander actor-critic and PPO train at seed 004's own budgets (5,000 episodes; 2.048M steps), and
# REINFORCE (30,000 episodes a run; its cost is projected below) only at paper scale.

# %% tags=["parameters"]
from pglab.analysis.classic_control_004 import SEED_004_BUDGETS, Budget
from pglab.experiment import scaled

RUNS = scaled(smoke=1, default=10, paper=10)  # runs per algorithm and env (seed 004: 5; its Fig. 2 uses 10)
# LunarLander runs per algorithm: seed 004's own 5 (Figs. 9, 12). 10 would cost ~4,000 core-s of actor-critic
# alone (measured ~4,400 run-steps per CPU second in its batched engine x ~1.8M steps a run), over this build's
# budget of ~1,200 core-s for it.
LUNAR_RUNS = scaled(smoke=1, default=5, paper=5)
# LunarLander runs per batched sweep task: a task is stored when it ends, and REINFORCE's paper batch of 3 runs x
# 30,000 episodes was projected at ~2 h of one core, so paper-scale tasks of at most 2 keep finished work if a long
# build stops
LUNAR_MAX_GROUP = scaled(smoke=150, default=150, paper=2)
BUDGETS = scaled(
    smoke={
        "CartPole": Budget(4, 2, 2_000),
        "Acrobot": Budget(2, 1, 2_000),
        "LunarLander": Budget(2, 2, 16_384),
    },
    default={
        "CartPole": Budget(600, 500, 100_000),
        "Acrobot": Budget(1_000, 250, 100_000),
        "LunarLander": Budget(None, 5_000, 2_048_000),  # REINFORCE (30,000 episodes) only at paper scale
    },
    paper=SEED_004_BUDGETS,  # REINFORCE 3,000 / 3,000 / 30,000 episodes, AC 700 / 250 / 5,000, PPO 100k / 100k / 2.048M
)  # per env: Budget(REINFORCE episodes, actor-critic episodes, PPO env steps)
PROBE_EPISODES = scaled(smoke=2, default=50, paper=50)  # REINFORCE LunarLander probe: its cost per step
WINDOW = scaled(
    smoke=2, default=10, paper=10
)  # moving average of the learning curves (seed 004: 10 episodes)
TEST_EPISODES = scaled(smoke=2, default=20, paper=100)  # deterministic (argmax) test episodes per run
WORKERS = scaled(smoke=1, default=None, paper=None)  # training processes (None: PGLAB_WORKERS or all cores)

# %%
import math
import time
from dataclasses import replace
from functools import partial

import gymnasium as gym
import pandas as pd

from pglab.analysis.classic_control_004 import (
    ACTOR_CRITIC,
    ALGORITHMS,
    ENVIRONMENTS,
    LABEL_SEPARATOR,
    PPO,
    REINFORCE,
    deviation_from_mean_curve,
    projected_train_seconds,
    reward_threshold,
    seed_004_arms,
    seed_004_configs,
    sweep_configs,
    with_env_and_algorithm,
)
from pglab.claims import ClaimSpec, Comparison, claims_table, record, verdict_of
from pglab.notebook import markdown, start_notebook
from pglab.plots import censored_bar_chart, censored_medians, learning_curve
from pglab.stats import Equivalence, Ordering, Threshold, time_to_threshold
from pglab.sweep import run_sweep

nb = start_notebook("classic_control_004")
out = nb.out
ENVS = list(BUDGETS)
ARMS = seed_004_arms(BUDGETS)  # (env, algorithm) pairs trained at this scale


def arm(env: str, algorithm: str) -> str:
    """The sweep's label of one (env, algorithm) arm."""
    return f"{env}{LABEL_SEPARATOR}{algorithm}"


# %% [markdown]
# ## The claims and their rules, declared before any run
# Per run: **episodes to solved** (the first episode whose 10-episode average reaches the env's gymnasium
# `reward_threshold`; a run that never gets there is right-censored at its budget, i.e. counted as needing
# at least its whole budget), **wall-clock to solved** (censored at its whole training time), **solved**
# (1 if it got there, else 0) and **deviation** (mean absolute distance of its moving average from its arm's
# mean curve: the band width seed 004 calls variance). Times are compared by their medians (defined while
# more than half the runs solve; failures count as ≥ budget, reference `statistics.md`); the algorithms run
# in separate processes, so comparisons are unpaired. "About N episodes" in seed 004 is
# taken as "median ≤ N", N from its text.
# Nothing is tuned: every hyperparameter is seed 004's code's (its own grid search is not repeated).

# %%
SOONER = Ordering(higher_is_better=False, statistic="median")
LESS = Ordering(higher_is_better=False)
within = partial(Threshold, above=False, statistic="median")
cp, ac = partial(arm, "CartPole"), partial(arm, "Acrobot")
on_episodes = partial(ClaimSpec, quantity="episodes to solved")
CLAIM_SPECS = [
    ClaimSpec("reinforce_cartpole_learns", "seed 004 Sec. 3.3, Figs. 1–2", "REINFORCE with a learned baseline "
              "learns to balance CartPole", "solved", (Comparison(Threshold(0.5, "most runs (seed 004 Fig. 2: its "
              "10 runs do)"), cp(REINFORCE)),), figure="episodes_to_solved_cartpole"),
    ClaimSpec("reinforce_acrobot_some_seeds", "seed 004 Sec. 3.4", "REINFORCE with a baseline learns Acrobot in "
              "only some seeds (3 of 5 in seed 004)", "solved", (Comparison(Equivalence(0.4, "strictly between "
              "none and all (seed 004: 3 of 5)"), ac(REINFORCE), target=0.6),), figure="episodes_to_solved_acrobot"),
    on_episodes("ac_cartpole_faster_than_reinforce", "seed 004 Sec. 4.2, Fig. 7", "one-step actor-critic learns "
                "CartPole in fewer episodes than REINFORCE, within about 500", parts=(Comparison(SOONER,
                cp(ACTOR_CRITIC), cp(REINFORCE)), Comparison(within(500, "seed 004 text: about 500"),
                cp(ACTOR_CRITIC))), figure="episodes_to_solved_cartpole"),
    ClaimSpec("ac_cartpole_lower_variance", "seed 004 Sec. 4.2", "actor-critic's CartPole rewards show lower "
              "variance than REINFORCE's", "deviation", (Comparison(LESS, cp(ACTOR_CRITIC), cp(REINFORCE)),),
              figure="learning_curves_cartpole"),
    on_episodes("ppo_cartpole_fastest", "seed 004 Sec. 5.2, Fig. 10", "PPO learns CartPole fastest, in about 250 "
                "episodes", parts=(Comparison(SOONER, cp(PPO), cp(ACTOR_CRITIC)), Comparison(SOONER, cp(PPO),
                cp(REINFORCE)), Comparison(within(250, "seed 004 text: about 250"), cp(PPO))),
                figure="episodes_to_solved_cartpole"),
    ClaimSpec("ppo_cartpole_lowest_variance", "seed 004 Sec. 5.2", "PPO's CartPole rewards vary less across runs "
              "than the other algorithms'", "deviation", (Comparison(LESS, cp(PPO), cp(ACTOR_CRITIC)),
              Comparison(LESS, cp(PPO), cp(REINFORCE))), figure="learning_curves_cartpole"),
]  # fmt: skip

# %%
CLAIM_SPECS += [
    on_episodes("ac_acrobot_fastest", "seed 004 Sec. 4.3, Fig. 8", "actor-critic learns Acrobot in the fewest "
                "episodes of the three (about 250)", parts=(Comparison(SOONER, ac(ACTOR_CRITIC), ac(PPO)),
                Comparison(SOONER, ac(ACTOR_CRITIC), ac(REINFORCE)), Comparison(within(250, "seed 004 text: "
                "about 250"), ac(ACTOR_CRITIC))), figure="episodes_to_solved_acrobot"),
    on_episodes("ppo_acrobot_between", "seed 004 Sec. 5.3, Fig. 11", "PPO learns Acrobot in about 500 episodes, "
                "between actor-critic and REINFORCE", parts=(Comparison(SOONER, ac(ACTOR_CRITIC), ac(PPO)),
                Comparison(SOONER, ac(PPO), ac(REINFORCE))), figure="episodes_to_solved_acrobot"),
    ClaimSpec("ppo_acrobot_less_time_than_ac", "seed 004 Sec. 5.3", "PPO needs considerably less training time "
              "than actor-critic on Acrobot", "wall-clock to solved", (Comparison(SOONER, ac(PPO),
              ac(ACTOR_CRITIC)),), figure="time_to_solved_acrobot"),
    on_episodes("overall_ranking", "seed 004 Sec. 6", "actor-critic is best on Acrobot and PPO best on CartPole "
                "(fewest episodes to solved)", parts=(Comparison(SOONER, ac(ACTOR_CRITIC), ac(PPO)),
                Comparison(SOONER, ac(ACTOR_CRITIC), ac(REINFORCE)), Comparison(SOONER, cp(PPO), cp(ACTOR_CRITIC)),
                Comparison(SOONER, cp(PPO), cp(REINFORCE)))),
    ClaimSpec("ppo_lunar_1000_vs_ac_5000", "seed 004 Sec. 5.4, Figs. 9, 12", "PPO lands LunarLander in about "
              "1,000 episodes, actor-critic needs about 5,000", "episodes to solved",
              (Comparison(within(1_000, "seed 004 text: about 1,000"), arm("LunarLander", PPO)),
               Comparison(SOONER, arm("LunarLander", PPO), arm("LunarLander", ACTOR_CRITIC))),
              figure="episodes_to_solved_lunarlander"),
    ClaimSpec("reinforce_lunar_learns", "seed 004 Sec. 3.5, Figs. 5–6", "REINFORCE with a baseline learns to land "
              "within 30,000 episodes", "LunarLander solved", (Comparison(Threshold(0.5, "most runs (seed 004 "
              "Fig. 6)"), arm("LunarLander", REINFORCE)),), min_scale="paper"),
]  # fmt: skip

# %% [markdown]
# Two claims span LunarLander's arms as trained at this scale: REINFORCE on LunarLander (30,000 episodes a run)
# is trained only at paper scale, so below it the variance claim compares PPO with actor-critic only and
# "all learn all" leaves out REINFORCE on LunarLander (its own claim, `reinforce_lunar_learns`, is then "not
# checked").

# %%
lunar = partial(arm, "LunarLander")
most = Threshold(0.5, "most runs (seed 004 Sec. 6; issue #13: its PPO solved Acrobot in 3 of 5 runs)")
CLAIM_SPECS += [
    ClaimSpec("ppo_lunar_lower_variance", "seed 004 Sec. 5.4, Fig. 12", "PPO's LunarLander rewards vary less "
              "across runs than the other algorithms' (REINFORCE's part at paper scale only)", "deviation",
              tuple(Comparison(LESS, lunar(PPO), lunar(other)) for env, other in ARMS
                    if env == "LunarLander" and other != PPO), figure="learning_curves_lunarlander"),
    ClaimSpec("all_learn_all_envs", "seed 004 Sec. 6", "all algorithms learn all environments: most runs of "
              "every (env, algorithm) solve it (REINFORCE on LunarLander at paper scale only)", "solved",
              tuple(Comparison(most, arm(env, algorithm)) for env, algorithm in ARMS)),
]  # fmt: skip
claims_table(CLAIM_SPECS)

# %% [markdown]
# ## Runs
# One sweep trains every (env, algorithm, seed) not yet in the results store, spread over the worker
# processes. REINFORCE and the one-step actor-critic train in their batched engines (N runs in lockstep,
# each equal to its single-run loop: `pglab.algos.reinforce.batched`, `pglab.algos.actor_critic.run_batched`),
# PPO one run per task. A batched run's wall-clock is its batch's (all N runs share each tick), so its
# time-to-solved is the time this build needed for those runs, not that of a run trained alone.

# %%
t0 = time.perf_counter()
classic = {env: budget for env, budget in BUDGETS.items() if env != "LunarLander"}
sweeps = {
    "seed 004": run_sweep(sweep_configs(classic, TEST_EPISODES), range(RUNS), workers=WORKERS),
    "seed 004 LunarLander": run_sweep(
        sweep_configs({"LunarLander": BUDGETS["LunarLander"]}, TEST_EPISODES),
        range(LUNAR_RUNS),
        workers=WORKERS,
        max_group=LUNAR_MAX_GROUP,
    ),
}
for label, sweep in sweeps.items():
    nb.record_runs(label, sweep)
sweep_s = time.perf_counter() - t0
print(
    f"{sum(len(s.runs) for s in sweeps.values())} runs, {sum(s.trained for s in sweeps.values())} trained now, "
    f"sweeps took {sweep_s:.0f} s"
)
episodes = with_env_and_algorithm(pd.concat([s.episodes for s in sweeps.values()], ignore_index=True))
scalars = with_env_and_algorithm(pd.concat([s.scalars for s in sweeps.values()], ignore_index=True))

# %% [markdown]
# ## Learning curves (seed 004 Figs. 2, 4, 6–12)
# Mean over runs of each run's 10-episode moving average (band: 95% bootstrap over runs, n in the legend;
# seed 004 draws mean ± 1 SD and pads runs that stopped early, which we do not need: no run stops early here). The dotted line
# is the env's "solved" threshold; the x-axis is episodes, as in seed 004 (PPO's number of episodes varies with
# their length because its budget is env steps).

# %%
for env in ENVS:
    budget = BUDGETS[env]
    learning_curve(
        episodes[episodes["env"] == env],
        out / f"learning_curves_{env.lower()}",
        title=f"seed 004: {env} ({budget.describe()})",
        hue="algorithm",
        hue_order=ALGORITHMS,
        window=WINDOW,
        max_return=reward_threshold(env),
        max_label="solved",
        xlabel="episode",
        ylabel="total reward per episode",
    )

# %% [markdown]
# ## When does each algorithm learn?
# Per run: the first episode at which its 10-episode average reaches the threshold, and the training
# wall-clock at that episode (one process per run). Bars are medians over **all** runs, a run that never got
# there counted at its budget (open circles; hatched "≥" when half or more failed, so the median is only a
# lower bound), labelled with n solved / n. (Issue #11: the previous bars averaged only the runs that solved.)

# %%
learned = pd.concat(
    [time_to_threshold(episodes[episodes["env"] == env], reward_threshold(env), WINDOW) for env in ENVS],
    ignore_index=True,
)
learned = with_env_and_algorithm(learned)
for env in ENVS:
    for column, what, stem in (
        ("episode_or_budget", "episodes", "episodes"),
        ("wall_or_budget", "training wall-clock [s]", "time"),
    ):
        censored_bar_chart(
            learned[learned["env"] == env].assign(**{"budget": learned[column]}),
            out / f"{stem}_to_solved_{env.lower()}",
            title=f"seed 004, {env}: {what} until the {WINDOW}-episode average ≥ {reward_threshold(env):g}",
            x="algorithm",
            y=column,
            reached="reached",
            budget="budget",
            ylabel=what,
            order=ALGORITHMS,
        )

# %%
per_run = learned.set_index(["variant", "seed"])
deviation = deviation_from_mean_curve(episodes, WINDOW)
medians = {
    column: censored_medians(learned, x="variant", y=column, reached="reached", budget=column)
    .set_index("variant")
    .rename(columns={"median": name, "lower_bound": f"{name} is a lower bound"})
    for column, name in (("episode_or_budget", "median episodes"), ("wall_or_budget", "median wall_s"))
}
summary = (
    medians["episode_or_budget"][["runs", "solved", "median episodes", "median episodes is a lower bound"]]
    .join(medians["wall_or_budget"][["median wall_s", "median wall_s is a lower bound"]])
    .join(scalars.groupby("variant")[["test_mean_return", "train_wall_s"]].mean())
    .join(episodes.groupby(["variant", "seed"])["length"].sum().groupby(level=0).mean().rename("env_steps"))
    .join(deviation.groupby(level=0).mean().rename("mean deviation"))
)
summary["ms_per_env_step"] = 1e3 * summary["train_wall_s"] / summary["env_steps"]
summary = summary.round(3)
summary.to_csv(out / "summary.csv")
summary

# %% [markdown]
# ## REINFORCE on LunarLander: its projected cost
# Below paper scale REINFORCE is not trained on LunarLander: seed 004's 30,000 episodes a run make it this
# notebook's most expensive arm even in pglab's batched engine for Discrete actions
# (`pglab.algos.reinforce.discrete`: the runs act in lockstep, one gymnasium LunarLander each; Box2D's step and
# each episode's update are not batched away, so it is about twice a run trained alone). Its cost is projected
# from a probe at seed 004's settings: `LUNAR_RUNS` runs of `PROBE_EPISODES` episodes in one batch (seeds 10,000
# on, outside the evaluation seeds). Their wall-clock per run-step, times `LUNAR_RUNS` × 30,000 episodes × the
# mean episode length of this build's LunarLander actor-critic runs (a proxy: REINFORCE's own lengths are not known
# before it runs), and at most the TimeLimit's 1,000 steps an episode. On 2 cores the sweep trains the runs in two
# batches, so the larger batch (⌈LUNAR_RUNS / 2⌉ runs) sets the time. Where the runs were trained (paper scale),
# their measured cost is printed beside the projection.

# %%
lunar_budget = SEED_004_BUDGETS["LunarLander"]
probe_config = replace(seed_004_configs("LunarLander", lunar_budget, 1)[REINFORCE], episodes=PROBE_EPISODES)
probe_seeds = range(10_000, 10_000 + LUNAR_RUNS)
probe = run_sweep({"LunarLander | REINFORCE probe": probe_config}, probe_seeds, workers=1)
nb.record_runs("REINFORCE LunarLander probe", probe)
steps_per_episode = float(episodes.loc[episodes["variant"] == lunar(ACTOR_CRITIC), "length"].mean())
run_s = projected_train_seconds(probe.episodes, lunar_budget.reinforce_episodes, steps_per_episode)
cap = gym.spec(ENVIRONMENTS["LunarLander"]).max_episode_steps
cap_s = projected_train_seconds(probe.episodes, lunar_budget.reinforce_episodes, cap)
larger_batch = math.ceil(LUNAR_RUNS / 2)
ms_per_step = 1e3 * probe.episodes["wall_s"].max() / probe.episodes["length"].sum()
trained = scalars[scalars["variant"] == lunar(REINFORCE)]
measured = (
    f" Measured here: {len(trained)} runs, mean episode length"
    f" {episodes.loc[episodes['variant'] == lunar(REINFORCE), 'length'].mean():.0f} steps, the longest batch"
    f" trained in {trained['train_wall_s'].max() / 3600:.1f} h."
    if len(trained)
    else ""
)
markdown(
    f"""REINFORCE on LunarLander: {ms_per_step:.3f} ms per run-step (probe: {LUNAR_RUNS} runs × {PROBE_EPISODES}
episodes in one batch) × {lunar_budget.reinforce_episodes:,} episodes × {steps_per_episode:.0f} steps ≈
**{run_s / 3600:.1f} h per run** ({cap_s / 3600:.1f} h if every episode ran to the {cap:,}-step cap), so
{larger_batch * run_s / 3600:.1f}–{larger_batch * cap_s / 3600:.1f} h for {LUNAR_RUNS} runs on 2 cores (a batch of
{larger_batch} sets the time).{measured}"""
)

# %% [markdown]
# ## Claims
# Every statement of seed 004 decided by its rule declared above.

# %%
quantities = {
    "episodes to solved": per_run["episode_or_budget"],
    "wall-clock to solved": per_run["wall_or_budget"],
    "solved": per_run["reached"].astype(float),
    "deviation": deviation,
}
# REINFORCE on LunarLander is trained only at paper scale; below it its claim is "not checked"
quantities["LunarLander solved"] = quantities["solved"] if ("LunarLander", REINFORCE) in ARMS else None
claims = nb.claims
record(claims, CLAIM_SPECS, quantities)
nb.finish()
claims

# %% [markdown]
# ## Discussion
# The claims table gives the measured values at the scale the report was built at. At default scale the budgets
# are shorter than seed 004's (REINFORCE 600 CartPole / 1,000 Acrobot episodes instead of 3,000; actor-critic
# 500 instead of 700 CartPole episodes, Acrobot's 250 as in seed 004; PPO's 100k steps as in seed 004). On
# LunarLander actor-critic and PPO train at seed 004's budgets and run count (5 runs each), REINFORCE only at
# paper scale (its projected cost is above). The summary's `ms_per_env_step` is each algorithm's measured
# training cost per env step (actor-critic, with two optimiser steps per env step, is the most expensive per
# step; its batched engine steps LunarLander through one gymnasium env per run, and a batched run's wall-clock
# is its batch's). A claim about "fewer episodes" is only checked where every algorithm's budget is long enough
# to show it; PPO's LunarLander budget is env steps, so its number of episodes varies with their length.
#
# What pglab does differently from seed 004, deliberately or of necessity:
# - No early stopping and no padding: seed 004 stops a REINFORCE run when its last 10 episodes average above
#   499 (CartPole) and pads stopped runs with 500 before averaging, which flatters the mean and shrinks the
#   band (reference §2.4). Here every run trains its whole budget and the band is a bootstrap interval.
# - Seed 004's CartPole REINFORCE resets the env with the same seed every episode (every episode starts from
#   the same state); pglab seeds the env once per run, the standard protocol.
# - The paper says REINFORCE's value net is 128-64 on CartPole and that Acrobot uses the CartPole sizes; the
#   code has a 4-64-1 value net and 256-128-64 Acrobot nets. We follow the code. The paper's "CartPole-V2" is
#   CartPole-v1 (500-step cap).
# - Seed 004's PPO uses two Adam optimisers (policy lr 1e-3, value lr 5e-3), ReLU 128-64 nets, the
#   Monte-Carlo return minus V(s) as advantage and rollouts of at least 2,000 steps or 10 episodes. pglab's PPO
#   (the SB3-equivalent one, checked against SB3 in `tests/test_ppo.py`) uses one Adam at lr 1e-3 over separate
#   tanh 128-64 policy and value nets, GAE with λ = 1 (the Monte-Carlo return, bootstrapped only where a
#   rollout cuts an episode) and fixed 2,000-step rollouts (16,384 on LunarLander); clipping 0.2, 10 epochs,
#   minibatches 32 / 256, entropy bonus 0.01, per-minibatch advantage normalisation and no gradient clipping
#   are seed 004's.
# - Actor-critic treats a time-limit truncation as terminal (V(S') = 0), as seed 004's code does; at the
#   500-step CartPole cap this biases the critic, a plausible cause of runs collapsing after they reach 500
#   (the reference notes that 2 of 5 of seed 004's own runs collapse by episode 700).


# %%
def said(claim_id: str) -> str:
    claim = verdict_of(claims, claim_id)
    return f"**{claim.verdict}** (`{claim_id}`: {claim.measured}, n = {claim.n})"


def solved(env: str, algorithm: str) -> str:
    row = summary.loc[arm(env, algorithm)]
    return f"{int(row['solved'])}/{int(row['runs'])}"


markdown(
    f"""Measured at this build's scale ({RUNS} runs per arm;
the sweeps took {sweep_s:.0f} s). Runs solved: CartPole REINFORCE {solved("CartPole", REINFORCE)}, actor-critic
{solved("CartPole", ACTOR_CRITIC)}, PPO {solved("CartPole", PPO)}; Acrobot REINFORCE {solved("Acrobot", REINFORCE)},
actor-critic {solved("Acrobot", ACTOR_CRITIC)}, PPO {solved("Acrobot", PPO)}.

- REINFORCE learns CartPole: {said("reinforce_cartpole_learns")}; Acrobot only in some seeds:
  {said("reinforce_acrobot_some_seeds")}.
- Actor-critic faster than REINFORCE on CartPole: {said("ac_cartpole_faster_than_reinforce")}; with lower
  variance: {said("ac_cartpole_lower_variance")}.
- PPO fastest on CartPole: {said("ppo_cartpole_fastest")}; lowest variance: {said("ppo_cartpole_lowest_variance")}.
- Actor-critic fastest on Acrobot: {said("ac_acrobot_fastest")}; PPO between: {said("ppo_acrobot_between")};
  PPO less wall-clock than actor-critic on Acrobot: {said("ppo_acrobot_less_time_than_ac")}.
- Overall ranking: {said("overall_ranking")}.
- LunarLander, runs solved: actor-critic {solved("LunarLander", ACTOR_CRITIC)}, PPO {solved("LunarLander", PPO)}.
  PPO in about 1,000 episodes, before actor-critic: {said("ppo_lunar_1000_vs_ac_5000")}; PPO with the lower
  variance: {said("ppo_lunar_lower_variance")}; REINFORCE learns it: {said("reinforce_lunar_learns")}.
- All algorithms learn all environments: {said("all_learn_all_envs")}."""
)

# %% [markdown]
# Our PPO differs from seed 004's (list above), so an Acrobot result is about this PPO at seed 004's
# settings, not about PPO in general. With `RUNS` runs per arm, orderings need a difference of about one
# across-run standard deviation to be decided (reference statistics.md); an "inconclusive" says the runs do
# not settle it.
