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
# LunarLander (millions of steps per run) is trained only at paper scale.

# %% tags=["parameters"]
from pglab.analysis.classic_control_004 import SEED_004_BUDGETS, Budget
from pglab.experiment import figure_dir, scaled

RUNS = scaled(smoke=1, default=5, paper=5)  # runs per algorithm and env (seed 004: 5; its Fig. 2 uses 10)
BUDGETS = scaled(
    smoke={"CartPole": Budget(4, 2, 2_000), "Acrobot": Budget(2, 1, 2_000)},
    default={"CartPole": Budget(600, 500, 100_000), "Acrobot": Budget(1_000, 250, 100_000)},
    paper=SEED_004_BUDGETS,  # REINFORCE 3,000 / 3,000 / 30,000 episodes, AC 700 / 250 / 5,000, PPO 100k / 100k / 2.048M
)  # per env: Budget(REINFORCE episodes, actor-critic episodes, PPO env steps)
WINDOW = scaled(
    smoke=2, default=10, paper=10
)  # moving average of the learning curves (seed 004: 10 episodes)
TEST_EPISODES = scaled(smoke=2, default=20, paper=100)  # deterministic (argmax) test episodes per run
WORKERS = scaled(smoke=1, default=None, paper=None)  # training processes (None: PGLAB_WORKERS or all cores)

# %%
import time

import pandas as pd
import torch

from pglab.claims import Claims
from pglab.analysis.classic_control_004 import (
    ACTOR_CRITIC,
    ALGORITHMS,
    PPO,
    REINFORCE,
    episodes_to_threshold,
    median_or_never,
    reward_threshold,
    run_spread,
    sweep_configs,
    with_env_and_algorithm,
)
from pglab.plots import bar_chart, learning_curve
from pglab.sweep import run_sweep

torch.set_num_threads(1)
NOTEBOOK = "classic_control_004"
out = figure_dir(NOTEBOOK)
ENVS = list(BUDGETS)

# %% [markdown]
# ## Runs
# One sweep trains every (env, algorithm, seed) not yet in the results store, spread over the worker processes.

# %%
t0 = time.perf_counter()
sweep = run_sweep(sweep_configs(BUDGETS, TEST_EPISODES), range(RUNS), workers=WORKERS, progress=False)
print(f"{len(sweep.runs)} runs, {sweep.trained} trained now, sweep took {time.perf_counter() - t0:.0f} s")
episodes = with_env_and_algorithm(sweep.episodes)
scalars = with_env_and_algorithm(sweep.scalars)

# %% [markdown]
# ## Learning curves (seed 004 Figs. 2, 4, 6–12)
# Mean over runs of each run's 10-episode moving average (band: 95% bootstrap over runs; seed 004 draws
# mean ± 1 SD and pads runs that stopped early, which we do not need: no run stops early here). The dotted line
# is the env's "solved" threshold; the x-axis is episodes, as in seed 004 (PPO's number of episodes varies with
# their length because its budget is env steps).

# %%
for env in ENVS:
    budget = BUDGETS[env]
    learning_curve(
        episodes[episodes["env"] == env],
        out / f"learning_curves_{env.lower()}",
        title=f"seed 004: {env}, mean of {RUNS} runs (REINFORCE {budget.reinforce_episodes:,} episodes, "
        f"AC {budget.actor_critic_episodes:,}, PPO {budget.ppo_timesteps:,} steps)",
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
# wall-clock at that episode (one process per run). A run that never reaches it counts as infinitely late in
# the medians.

# %%
learned = pd.concat(
    [
        with_env_and_algorithm(
            episodes_to_threshold(episodes[episodes["env"] == env], reward_threshold(env), WINDOW)
        )
        for env in ENVS
    ],
    ignore_index=True,
)
reached = learned[learned["reached"]]
for env in ENVS:
    if not (reached["env"] == env).any():
        print(f"{env}: no run reached the threshold, no bar chart")
        continue
    for column, what in (("episode", "episodes"), ("wall_s", "training wall-clock [s]")):
        bar_chart(
            reached[reached["env"] == env],
            out / f"{'episodes' if column == 'episode' else 'time'}_to_solved_{env.lower()}",
            title=f"seed 004, {env}: {what} until solved\n({WINDOW}-episode average ≥ "
            f"{reward_threshold(env):g}; runs that got there)",
            x="algorithm",
            y=column,
            ylabel=what,
            order=[a for a in ALGORITHMS if a in set(reached.loc[reached["env"] == env, "algorithm"])],
        )
spread = pd.concat(  # (env, algorithm) -> across-run SD of the moving average
    {
        env: run_spread(episodes[episodes["env"] == env].assign(variant=lambda d: d["algorithm"]), WINDOW)
        for env in ENVS
    }
)
summary = (
    learned.groupby(["env", "algorithm"])
    .agg(
        runs_solved=("reached", "sum"),
        median_episode_solved=("episode", median_or_never),
        median_wall_s_solved=("wall_s", median_or_never),
    )
    .join(
        scalars.groupby(["env", "algorithm"]).agg(
            test_return=("test_mean_return", "mean"), train_wall_s=("train_wall_s", "mean")
        )
    )
    .join(episodes.groupby(["env", "algorithm"])["length"].sum().rename("env_steps") / RUNS)
    .join(spread.rename_axis(["env", "algorithm"]).rename("across_run_sd"))
    .round(1)
)
summary["ms_per_env_step"] = (1e3 * summary["train_wall_s"] / summary["env_steps"]).round(3)
summary.to_csv(out / "summary.csv")
summary

# %% [markdown]
# ## Claims

# %%
claims = Claims(NOTEBOOK)


def row(env: str, algo: str) -> pd.Series:
    return summary.loc[(env, algo)]


def episodes_solved(env: str) -> dict[str, float]:
    return {a: row(env, a)["median_episode_solved"] for a in ALGORITHMS}


cp, ac = "CartPole", "Acrobot"
claims.check(
    "reinforce_cartpole_learns",
    source="seed 004 Sec. 3.3, Figs. 1–2",
    statement="REINFORCE with a learned baseline learns to balance CartPole",
    expected=f"every run's {WINDOW}-episode average reaches 475",
    measured=f"{int(row(cp, REINFORCE)['runs_solved'])}/{RUNS} runs",
    holds=bool(row(cp, REINFORCE)["runs_solved"] == RUNS),
)
claims.check(
    "reinforce_acrobot_some_seeds",
    source="seed 004 Sec. 3.4",
    statement="REINFORCE with a baseline learns Acrobot in only some seeds (3 of 5 in seed 004)",
    expected="at least one run but not every run reaches −100",
    measured=f"{int(row(ac, REINFORCE)['runs_solved'])}/{RUNS} runs",
    holds=bool(0 < row(ac, REINFORCE)["runs_solved"] < RUNS),
)
e = episodes_solved(cp)
claims.check(
    "ac_cartpole_faster_than_reinforce",
    source="seed 004 Sec. 4.2, Fig. 7",
    statement="one-step actor-critic learns CartPole in fewer episodes than REINFORCE, within about 500",
    expected="median episode reaching 475: actor-critic < REINFORCE and ≤ 500",
    measured={a: e[a] for a in (ACTOR_CRITIC, REINFORCE)},
    holds=bool(e[ACTOR_CRITIC] < e[REINFORCE] and e[ACTOR_CRITIC] <= 500),
)
s = spread.loc[cp]
claims.check(
    "ac_cartpole_lower_variance",
    source="seed 004 Sec. 4.2",
    statement="actor-critic's CartPole rewards show lower variance than REINFORCE's",
    expected=f"across-run SD of the {WINDOW}-episode average: actor-critic < REINFORCE",
    measured={a: round(float(s[a]), 1) for a in (ACTOR_CRITIC, REINFORCE)},
    holds=bool(s[ACTOR_CRITIC] < s[REINFORCE]),
)
claims.check(
    "ppo_cartpole_fastest",
    source="seed 004 Sec. 5.2, Fig. 10",
    statement="PPO learns CartPole fastest, in about 250 episodes",
    expected="median episode reaching 475: PPO ≤ 250 and the smallest of the three",
    measured=e,
    holds=bool(e[PPO] <= 250 and e[PPO] == min(e.values())),
)
claims.check(
    "ppo_cartpole_lowest_variance",
    source="seed 004 Sec. 5.2",
    statement="PPO's CartPole rewards vary less across runs than the other algorithms'",
    expected=f"across-run SD of the {WINDOW}-episode average: PPO the smallest",
    measured={a: round(float(s[a]), 1) for a in ALGORITHMS},
    holds=bool(s[PPO] == s.min()),
)
e = episodes_solved(ac)
claims.check(
    "ac_acrobot_fastest",
    source="seed 004 Sec. 4.3, Fig. 8",
    statement="actor-critic learns Acrobot in the fewest episodes of the three (about 250)",
    expected="median episode reaching −100: actor-critic the smallest and ≤ 250",
    measured=e,
    holds=bool(e[ACTOR_CRITIC] == min(e.values()) and e[ACTOR_CRITIC] <= 250),
)
claims.check(
    "ppo_acrobot_between",
    source="seed 004 Sec. 5.3, Fig. 11",
    statement="PPO learns Acrobot in about 500 episodes, between actor-critic and REINFORCE",
    expected="median episode reaching −100: actor-critic < PPO < REINFORCE",
    measured=e,
    holds=bool(e[ACTOR_CRITIC] < e[PPO] < e[REINFORCE]),
)
w = {a: row(ac, a)["median_wall_s_solved"] for a in (PPO, ACTOR_CRITIC)}
claims.check(
    "ppo_acrobot_less_time_than_ac",
    source="seed 004 Sec. 5.3",
    statement="PPO needs considerably less training time than actor-critic on Acrobot",
    expected="median wall-clock until −100 is reached: PPO < actor-critic",
    measured={a: f"{v:.0f} s" for a, v in w.items()},
    holds=bool(w[PPO] < w[ACTOR_CRITIC]),
)
ranking = {env: min(episodes_solved(env), key=episodes_solved(env).get) for env in ENVS}
claims.check(
    "overall_ranking",
    source="seed 004 Sec. 6",
    statement="actor-critic is best on Acrobot and PPO best on every other environment",
    expected="fewest median episodes to solved: actor-critic on Acrobot, PPO elsewhere",
    measured=ranking,
    holds=all(
        (a == ACTOR_CRITIC) == (env == "Acrobot") and a in (ACTOR_CRITIC, PPO) for env, a in ranking.items()
    ),
)
trained_lunar = "LunarLander" in ENVS  # only at paper scale; otherwise both claims are "not checked"
lunar = episodes_solved("LunarLander") if trained_lunar else "not trained at this scale"
claims.check(
    "ppo_lunar_1000_vs_ac_5000",
    source="seed 004 Sec. 5.4, Figs. 9, 12",
    statement="PPO lands LunarLander in about 1,000 episodes, actor-critic needs about 5,000",
    expected="median episode reaching 200: PPO ≤ 1,000 < actor-critic",
    measured=lunar,
    holds=bool(lunar[PPO] <= 1_000 < lunar[ACTOR_CRITIC]) if trained_lunar else None,
    min_scale="paper",
)
lunar_reinforce = row("LunarLander", REINFORCE)["runs_solved"] if trained_lunar else None
claims.check(
    "reinforce_lunar_learns",
    source="seed 004 Sec. 3.5, Figs. 5–6",
    statement="REINFORCE with a baseline learns to land within 30,000 episodes",
    expected="most runs' 10-episode average reaches 200",
    measured=f"{int(lunar_reinforce)}/{RUNS} runs" if trained_lunar else "not trained at this scale",
    holds=bool(lunar_reinforce > RUNS / 2) if trained_lunar else None,
    min_scale="paper",
)
claims.write(out)
claims

# %% [markdown]
# ## Discussion
# The claims table gives the measured values at the scale the report was built at. At default scale the budgets
# are shorter than seed 004's (REINFORCE 600 CartPole / 1,000 Acrobot episodes instead of 3,000; actor-critic
# 500 instead of 700 CartPole episodes, Acrobot's 250 as in seed 004; PPO's 100k steps as in seed 004), and
# LunarLander is left to paper scale. The summary's `ms_per_env_step` is each algorithm's measured training
# cost per env step on one core (actor-critic, with two optimiser steps per env step, is the most expensive
# per step); with seed 004's LunarLander step counts (actor-critic 1.6–2.0 M steps over 5,000 episodes, PPO
# 0.44–0.68 M over 1,000 episodes, reference §2.3) a LunarLander run costs tens of minutes to about an hour,
# so the paper scale of all three environments needs several hours on two cores. Claims that need LunarLander are therefore "not checked"
# unless the paper scale was run, and a claim about "fewer episodes" is only checked where every algorithm's
# budget is long enough to show it.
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
#
# What the default-scale build measured (2026-12-13; the claims table of each build has its own values):
# reproduced — REINFORCE with a baseline learns CartPole in every run and Acrobot in only some (4 of 5; seed
# 004: 3 of 5); actor-critic learns CartPole in fewer episodes than REINFORCE (median 231 vs 335) and learns
# Acrobot fastest by far (median 34 episodes); PPO learns CartPole fastest (215) with the smallest spread; so
# "actor-critic best on Acrobot, PPO best on CartPole" holds. Not reproduced — actor-critic's CartPole rewards
# are *more* spread than REINFORCE's, not less (across-run SD 77 vs 39: every actor-critic run reaches 500 and
# then falls back, one for good — its last 10 episodes average 9 — and the others to 10-episode averages of
# 47–181 before recovering; this is the drop of its mean curve after episode ~370); and on Acrobot pglab's PPO is
# the slowest of the three (median 358 episodes, 3 of 5 runs solved within 100k steps; seed 004: about 500
# episodes, between the other two), so it also needs more wall-clock than actor-critic to get there (58 s vs
# 7 s), the opposite of seed 004's "considerably less training time". Our PPO differs from seed 004's (list
# above), so the Acrobot result is about this PPO at seed 004's settings, not about PPO in general.
