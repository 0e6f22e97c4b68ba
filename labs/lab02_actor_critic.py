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
# # Lab 2: from REINFORCE to actor-critic and PPO
# Source: seed 004 (REINFORCE with a learned baseline, one-step actor-critic and PPO on CartPole-v1 and
# Acrobot-v1), seeds 001 and 002 (Task 4 of the cart-pole lab: PPO and SAC with Stable-Baselines3, reward and
# time), and Sutton & Barto, *Reinforcement Learning* 2nd ed., §6.2 (the random walk), §7.1 (n-step returns) and
# §13.5 (one-step actor-critic).
#
# REINFORCE weights each action by the Monte-Carlo return, which is unbiased and noisy. Actor-critic methods
# replace it with a target that *bootstraps* from a learned value, r + γ V(s'), which is less noisy and biased
# by the critic's error. You will (1) measure that trade-off exactly on a random walk whose true values are
# known, (2) write PPO's clipped objective and seed 004's "solved" criterion, (3) train the three algorithms of
# seed 004 on two classic-control tasks, and (4) compare SB3's PPO and SAC on the continuous cart-pole of lab 1
# in reward and in wall-clock time.
#
# Each **Exercise** asks for a short function and ends with `check.exercise_N(...)`, which compares it with
# pglab's reference on fixed inputs and says what is wrong. In the student edition (`make student`) each body
# raises `NotImplementedError` with the exercise's instructions; the solution edition holds the answers between
# `### BEGIN SOLUTION` and `### END SOLUTION`. `PGLAB_SCALE=smoke` runs everything in about a minute (too short
# to mean much); the default scale takes about 4 minutes on 2 cores and is what the answers refer to.

# %% tags=["parameters"]
from pglab.analysis.classic_control_004 import Budget
from pglab.experiment import scaled

WALKS = scaled(smoke=2_000, default=20_000, paper=200_000)  # sampled random walks (Part 1)
RUNS = scaled(smoke=1, default=3, paper=10)  # runs per algorithm and env (Part 2; seed 004: 5)
BUDGETS = scaled(
    smoke={"CartPole": Budget(4, 2, 2_000), "Acrobot": Budget(2, 1, 2_000)},
    default={"CartPole": Budget(400, 100, 30_000), "Acrobot": Budget(200, 60, 30_000)},
    paper={"CartPole": Budget(3_000, 700, 100_000), "Acrobot": Budget(3_000, 250, 100_000)},
)  # per env: Budget(REINFORCE episodes, actor-critic episodes, PPO env steps); seed 004's own in `paper`
TEST_EPISODES = scaled(smoke=2, default=10, paper=100)  # deterministic test episodes per run
SB3_RUNS = scaled(smoke=1, default=3, paper=10)  # SB3 PPO and SAC runs on the continuous cart-pole (Part 3)
SB3_PPO_STEPS = scaled(smoke=2_048, default=10_240, paper=50_000)  # seed 001: 50k for both
SAC_STEPS = scaled(smoke=200, default=1_000, paper=50_000)  # SAC costs ~20 ms per step here: tiny below paper
WORKERS = scaled(smoke=1, default=None, paper=None)  # training processes (None: PGLAB_WORKERS or all cores)

# %%
import time

import numpy as np
import pandas as pd

from pglab.algos.sb3 import SB3PPOConfig, SB3SACConfig
from pglab.analysis.classic_control_004 import (
    ALGORITHMS,
    SEED_004_BUDGETS,
    reward_threshold,
    sweep_configs,
    with_env_and_algorithm,
)
from pglab.analysis.lab01_reinforce_cartpole import steps_to_return
from pglab.analysis.lab02_actor_critic import bias_variance_by_n, random_walk, sample_walks
from pglab.checks import lab02_actor_critic as check
from pglab.mdp import evaluate_policy
from pglab.notebook import markdown, start_notebook
from pglab.plots import bar_chart, learning_curve, line_plot
from pglab.stats import Ordering, runs_of
from pglab.sweep import run_sweep

nb = start_notebook("lab02_actor_critic")
out, claims = nb.out, nb.claims
notebook_start = time.perf_counter()


def recent(n: int) -> pd.DataFrame:
    """The last ``n`` claims, for display right after the measurement they use."""
    return claims.frame().tail(n)[["id", "kind", "measured", "verdict"]]


# %% [markdown]
# ## Part 1. Bootstrapping: bias against variance
# Sutton & Barto's random walk (Example 6.2): five states A–E in a row, start in C, step left or right with
# probability 1/2; leaving on the right pays +1, on the left 0, no discount. The true values are
# v = (1, 2, 3, 4, 5)/6, here from an exact linear solve (`pglab.mdp.evaluate_policy`):

# %%
walk_mdp = random_walk(5)
true_v = evaluate_policy(walk_mdp, np.ones((5, 1))).V
start = int(np.argmax(walk_mdp.mu0))
print("v =", np.round(true_v, 4), " (closed form s/6:", np.round(np.arange(1, 6) / 6, 4), ")")

# %% [markdown]
# ### Exercise 1: the one-step TD target
# One-step actor-critic (seed 004 Algorithm 2) updates with δ = r + γ V(s') − V(s). Write the *target*
# r + γ V(s') for a batch of transitions; where the transition ended the episode there is no s', and the target
# is r alone.


# %%
def td_target(
    rewards: np.ndarray, next_values: np.ndarray, terminated: np.ndarray, gamma: float
) -> np.ndarray:
    """r + γ V(s') per transition, r alone where ``terminated``."""
    ### BEGIN SOLUTION Exercise 1: return rewards + gamma * next_values, without the V(s') term where terminated
    return rewards + gamma * np.where(terminated, 0.0, next_values)
    ### END SOLUTION


check.exercise_1(td_target)

# %% [markdown]
# ### Exercise 2: the n-step return
# Between the TD target and the Monte-Carlo return lie the n-step returns (Sutton & Barto §7.1):
# G^(n) = r_0 + γ r_1 + … + γ^(n−1) r_(n−1) + γ^n V(s_n), and just the discounted rewards if the episode ends
# before step n. Write it for the first state of one episode: `states[k]` is s_k, `values[s]` is the critic.


# %%
def n_step_return(rewards: np.ndarray, states: np.ndarray, values: np.ndarray, gamma: float, n: int) -> float:
    """G^(n) from the episode's first state."""
    ### BEGIN SOLUTION Exercise 2: n discounted rewards, plus gamma**n * values[states[n]] if the episode lasts > n steps
    steps = min(n, len(rewards))
    head = float(np.sum(gamma ** np.arange(steps) * rewards[:steps]))
    return head + (gamma**n * values[states[n]] if n < len(rewards) else 0.0)
    ### END SOLUTION


check.exercise_2(n_step_return)

# %% [markdown]
# Now the measurement: sample many walks from C and compute G^(n) from C for several n, once with the *true*
# values as the critic and once with a critic that overestimates every state by 0.2 (an imperfect critic, as a
# learned one always is). n = 1 is the TD target, n = 1000 is (for these short walks) the Monte-Carlo return.

# %%
walks = sample_walks(5, WALKS, seed=0)
ns = [1, 2, 3, 4, 6, 8, 12, 1_000]
critics = {"true values": true_v, "true values + 0.2": true_v + 0.2}
tradeoff = pd.concat(
    bias_variance_by_n(walks, critic, true_v[start], ns, target=n_step_return).assign(critic=name)
    for name, critic in critics.items()
)
tradeoff_long = tradeoff.assign(**{"bias²": tradeoff["bias"] ** 2}).melt(
    id_vars=["n", "critic"], value_vars=["bias²", "variance"], var_name="quantity"
)
line_plot(
    tradeoff_long.assign(curve=tradeoff_long["quantity"] + ", " + tradeoff_long["critic"]),
    out / "bias_variance_vs_n",
    title="n-step targets from C on the 5-state random walk: bias² and variance",
    x="n",
    y="value",
    hue="curve",
    logx=True,
    xlabel="n (1 = TD target, 1000 = Monte-Carlo return; log)",
    ylabel="bias² or variance of the target",
)
tradeoff.round(4)

# %% [markdown]
# Two numbers can be derived by hand. From C the walk moves to B or D, so the TD target with the true critic is
# v(B) = 1/3 or v(D) = 2/3 with probability 1/2 each: variance (1/6)² = 1/36 ≈ 0.028. The Monte-Carlo return is
# 1 or 0 with probability 1/2: variance 1/4, nine times more. With the +0.2 critic the TD target is off by
# exactly 0.2 (every walk bootstraps after one step), while the Monte-Carlo return ignores the critic.

# %%
by = tradeoff.set_index(["critic", "n"])
td_true, mc_true = by.loc[("true values", 1)], by.loc[("true values", 1_000)]
td_off, mc_off = by.loc[("true values + 0.2", 1)], by.loc[("true values + 0.2", 1_000)]
claims.check(
    "td_and_mc_variance",
    source="Sutton & Barto Example 6.2, §6.2 (derived)",
    statement="from C, the TD target with the true critic has variance 1/36 and the Monte-Carlo return 1/4",
    expected="both sampled variances within 5% of 1/36 and 1/4",
    measured=[round(td_true["variance"], 4), round(mc_true["variance"], 4)],
    holds=bool(abs(td_true["variance"] / (1 / 36) - 1) < 0.05 and abs(mc_true["variance"] / 0.25 - 1) < 0.05),
    n=WALKS,
    figure="bias_variance_vs_n",
)
recent(1)

# %%
claims.check(
    "mc_unbiased_td_biased_by_critic",
    source="Sutton & Barto §6.2, §13.5",
    statement="the Monte-Carlo return is unbiased whatever the critic; the TD target is biased by exactly the "
    "critic's error at the next state (+0.2), and unbiased with the true critic",
    expected="|bias| < 4 SE for MC (both critics) and TD (true critic); |TD bias - 0.2| < 4 SE (+0.2 critic)",
    measured=[round(b, 4) for b in (mc_true["bias"], mc_off["bias"], td_true["bias"], td_off["bias"])],
    holds=bool(
        all(abs(row["bias"]) < 4 * row["bias_se"] for row in (mc_true, mc_off, td_true))
        and abs(td_off["bias"] - 0.2) < 4 * td_off["bias_se"]
    ),
    n=WALKS,
    figure="bias_variance_vs_n",
)
claims.check(
    "n_step_tradeoff",
    source="Sutton & Barto §7.1",
    statement="with the imperfect critic, a longer lookahead n lowers the bias and raises the variance",
    expected="bias(n=1) > bias(n=1000) + 4 SE and variance(n=1) < variance(n=1000)",
    measured={
        "bias": [round(td_off["bias"], 4), round(mc_off["bias"], 4)],
        "variance": [round(td_off["variance"], 4), round(mc_off["variance"], 4)],
    },
    holds=bool(
        td_off["bias"] > mc_off["bias"] + 4 * np.hypot(td_off["bias_se"], mc_off["bias_se"])
        and td_off["variance"] < mc_off["variance"]
    ),
    n=WALKS,
    figure="bias_variance_vs_n",
)
recent(2)

# %% [markdown]
# **Question 1.** Why does the mean squared error of the TD target stay below the Monte-Carlo return's here,
# even with the biased critic? *Answer:* MSE = bias² + variance; the critic's error of 0.2 costs 0.04, the TD
# target's variance is about 0.03, while the Monte-Carlo variance is 0.25 (see the table's `mse` column). A
# critic that is off by more than about √(0.25 − 0.028) ≈ 0.47 would reverse that. Actor-critic bets that a
# learned critic gets good enough quickly; REINFORCE never needs it to.
#
# ## Part 2. REINFORCE with a baseline, one-step actor-critic and PPO (seed 004)
# PPO (seed 004 Algorithm 3) reuses each batch of experience for several epochs. To keep the new policy near the
# one that collected the data it maximises the *clipped* objective of Schulman et al. (2017), per sample
# min(r A, clip(r, 1 − ε, 1 + ε) A), with r = π_new(a|s) / π_old(a|s) and A the advantage.
#
# ### Exercise 3: PPO's clipped objective


# %%
def clipped_objective(ratio: np.ndarray, advantage: np.ndarray, clip_range: float) -> np.ndarray:
    """min(r A, clip(r, 1 - ε, 1 + ε) A) per sample."""
    ### BEGIN SOLUTION Exercise 3: per sample, the min of ratio * advantage and the ratio clipped to [1-ε, 1+ε] times advantage
    return np.minimum(ratio * advantage, np.clip(ratio, 1.0 - clip_range, 1.0 + clip_range) * advantage)
    ### END SOLUTION


check.exercise_3(clipped_objective)

# %% [markdown]
# **Question 2.** For a positive advantage, what is the gradient of the objective in r once r > 1 + ε, and why
# is that the point? *Answer:* zero: the clipped term is the smaller one and does not depend on r, so the
# update stops pushing that action's probability up once it has grown by a factor 1 + ε. For a negative
# advantage the same happens below 1 − ε. The min makes it a pessimistic bound: a ratio on the *wrong* side is
# never clipped.
#
# ### Exercise 4: when is a run "solved"?
# Seed 004 calls a run solved when its 10-episode moving average of returns reaches the env's
# `reward_threshold` (CartPole-v1 475, Acrobot-v1 −100). Write `episodes_to_solve(returns, threshold, window)`:
# the number of episodes trained when a full window's mean first reaches the threshold (1-based), or `None`.


# %%
def episodes_to_solve(returns: np.ndarray, threshold: float, window: int) -> int | None:
    """The first episode count at which the trailing ``window``-episode mean is >= ``threshold``, else None."""
    ### BEGIN SOLUTION Exercise 4: slide a full window over the returns; return the 1-based end of the first that reaches it
    means = np.convolve(returns, np.ones(window) / window, mode="valid")
    reached = np.flatnonzero(means >= threshold)
    return int(reached[0]) + window if len(reached) else None
    ### END SOLUTION


check.exercise_4(episodes_to_solve)

# %% [markdown]
# Now train seed 004's three algorithms with its hyperparameters (`pglab.analysis.classic_control_004`) on the
# budgets of `BUDGETS`: short ones at smoke and default scale, seed 004's own at paper scale (there these are
# the runs of `replications/classic_control_004`). REINFORCE and actor-critic train for a fixed number of
# episodes, PPO for a fixed number of env steps. Runs are cached: a second execution only redraws.

# %%
budget_label = (
    "seed 004's budgets" if BUDGETS == {env: SEED_004_BUDGETS[env] for env in BUDGETS} else "short budgets"
)
sweep = run_sweep(sweep_configs(BUDGETS, TEST_EPISODES), range(RUNS), workers=WORKERS, desc="seed 004 runs")
episodes = with_env_and_algorithm(sweep.episodes)
scalars = with_env_and_algorithm(sweep.scalars)
for env in BUDGETS:
    learning_curve(
        episodes[episodes["env"] == env],
        out / f"learning_curves_{env.lower()}",
        title=f"seed 004 on {env} ({budget_label}), {RUNS} runs each",
        hue="algorithm",
        hue_order=ALGORITHMS,
        window=10 if min(BUDGETS[env].actor_critic_episodes, BUDGETS[env].reinforce_episodes) >= 20 else 1,
        max_return=reward_threshold(env),
        max_label="solved",
        ylabel="training episode return",
    )

# %% [markdown]
# Per run, the episodes until solved (your Exercise 4), the env steps and wall-clock it trained. A run that is
# never solved counts as "≥ its budget", so the table shows how many runs got there.

# %%
solved_rows = []
for (env, algorithm, seed), run in episodes.groupby(["env", "algorithm", "seed"]):
    solved = episodes_to_solve(run.sort_values("episode")["return"].to_numpy(), reward_threshold(env), 10)
    count = np.nan if solved is None else float(solved)
    solved_rows.append({"env": env, "algorithm": algorithm, "seed": seed, "episodes to solve": count})
solved = pd.DataFrame(solved_rows)
table = scalars.groupby(["env", "algorithm"])[["test_mean_return", "train_wall_s"]].mean()
table["env_steps"] = (
    episodes.groupby(["env", "algorithm", "seed"])["length"].sum().groupby(["env", "algorithm"]).mean()
)
table["solved"] = solved.groupby(["env", "algorithm"])["episodes to solve"].apply(
    lambda s: f"{s.notna().sum()}/{len(s)}"
)
table["median episodes to solve"] = solved.groupby(["env", "algorithm"])["episodes to solve"].median()
table.round(1)

# %% [markdown]
# Seed 004 finds PPO the fastest learner on CartPole and one-step actor-critic the fastest on Acrobot. We test
# both on these budgets, with the interval of a difference of medians over the runs (`pglab.stats`):
# PPO against REINFORCE in env steps until the 10-episode average reaches 475 (both capped at PPO's budget,
# a run that never gets there counting as the cap), and actor-critic against REINFORCE in episodes until −100
# (capped at actor-critic's episode budget). With 3 runs per arm (default scale; paper scale has 10) expect
# wide intervals.

# %%
fewer = Ordering(higher_is_better=False, statistic="median")
names = {"REINFORCE": ALGORITHMS[0], "AC": ALGORITHMS[1], "PPO": ALGORITHMS[2]}
cartpole = episodes[episodes["env"] == "CartPole"].assign(variant=lambda d: d["algorithm"])
cap_steps = BUDGETS["CartPole"].ppo_timesteps
cartpole_steps = steps_to_return(cartpole, threshold=reward_threshold("CartPole"), window=10, cap=cap_steps)
claims.reproduction(
    "ppo_cartpole_fewer_steps",
    source="seed 004 Sec. 6 (PPO learns CartPole fastest); threshold: CartPole-v1's reward_threshold",
    statement=f"PPO needs fewer env steps than REINFORCE with a baseline until CartPole's 10-episode average "
    f"reaches 475 (runs capped at {cap_steps} steps)",
    decision=fewer.decide(
        runs_of(cartpole_steps, names["PPO"]),
        runs_of(cartpole_steps, names["REINFORCE"]),
        names=("PPO", "REINFORCE"),
    ),
    measured={k: float(cartpole_steps[v].median()) for k, v in names.items()},
    figure="learning_curves_cartpole",
)
cap_episodes = BUDGETS["Acrobot"].actor_critic_episodes
acrobot = solved[solved["env"] == "Acrobot"].set_index(["algorithm", "seed"])["episodes to solve"]
acrobot = acrobot.fillna(cap_episodes).clip(upper=cap_episodes)
claims.reproduction(
    "ac_acrobot_fewer_episodes",
    source="seed 004 Sec. 4.3 and 6 (actor-critic learns Acrobot fastest); threshold: Acrobot-v1's reward_threshold",
    statement=f"one-step actor-critic needs fewer episodes than REINFORCE with a baseline until Acrobot's "
    f"10-episode average reaches −100 (runs capped at {cap_episodes} episodes)",
    decision=fewer.decide(
        runs_of(acrobot, names["AC"]), runs_of(acrobot, names["REINFORCE"]), names=("AC", "REINFORCE")
    ),
    measured={k: float(acrobot[v].median()) for k, v in names.items()},
    figure="learning_curves_acrobot",
)
recent(2)

# %% [markdown]
# ## Part 3. SB3's PPO and SAC on the continuous cart-pole (Task 4)
# Back to lab 1's continuous cart-pole (±1 N). Stable-Baselines3's PPO (on-policy, one gradient phase per 2048
# steps) and SAC (off-policy, one gradient step on a 512-sample replay batch *per env step*) with seed 002's
# settings. SAC is expensive per step, so below paper scale it gets only a few hundred to a thousand steps
# (`SAC_STEPS`), far fewer than PPO: compare the time per env step, and read those returns as "after equal
# *time*", not equal steps. At paper scale both train seed 001's 50,000 steps.

# %%
sb3 = run_sweep(
    {
        "SB3 PPO": SB3PPOConfig(total_timesteps=SB3_PPO_STEPS, test_episodes=TEST_EPISODES),
        "SB3 SAC": SB3SACConfig(total_timesteps=SAC_STEPS, test_episodes=TEST_EPISODES),
    },
    range(SB3_RUNS),
    workers=WORKERS,
    desc="SB3 runs",
)
sb3_table = sb3.scalars.groupby("variant")[
    ["test_mean_return", "env_steps", "train_wall_s", "s_per_env_step"]
]
sb3_table = sb3_table.mean().assign(ms_per_env_step=lambda t: 1000 * t["s_per_env_step"])
bar_chart(
    sb3.scalars.assign(ms_per_env_step=lambda d: 1000 * d["s_per_env_step"]),
    out / "sb3_time_per_step",
    title=f"Task 4: wall-clock per env step, SB3 PPO vs SAC ({SB3_RUNS} runs each)",
    x="variant",
    y="ms_per_env_step",
    ylabel="training wall-clock per env step (ms, log)",
    log=True,
)
sb3_table.drop(columns="s_per_env_step").round(2)

# %%
claims.reproduction(
    "sac_slower_per_step",
    source="seed 001 §5.4 and reference lab_setups §1.6 (SAC about 20× slower than PPO over the same 50k steps)",
    statement="SB3's SAC spends more wall-clock per env step than SB3's PPO on the continuous cart-pole",
    decision=Ordering().decide(
        runs_of(sb3.scalars.set_index(["variant", "seed"])["s_per_env_step"], "SB3 SAC"),
        runs_of(sb3.scalars.set_index(["variant", "seed"])["s_per_env_step"], "SB3 PPO"),
        names=("SAC", "PPO"),
    ),
    measured=(1000 * sb3_table["s_per_env_step"]).round(2).to_dict(),
    figure="sb3_time_per_step",
)
recent(1)

# %% [markdown]
# **Question 3 (seed 002's Q4: reward and time).** Which would you run on a real robot, where env steps are
# expensive, and which in a fast simulator, where wall-clock is? *Answer:* SAC learns from every sample many
# times (a gradient step per env step, off-policy replay), so it needs few samples but much compute per
# sample; PPO throws each batch away after 10 epochs, so it needs many samples but little compute per sample.
# On a robot samples dominate the cost and SAC's efficiency pays; in a fast simulator PPO's cheap steps win.
#
# ## Claims

# %%
print(f"whole notebook: {time.perf_counter() - notebook_start:.0f} s")
nb.finish()

# %% [markdown]
# ## Discussion
# **What agrees with the sources.** On the random walk the exact trade-off of Sutton & Barto §6–7 appears as
# derived: the Monte-Carlo return is unbiased with nine times the variance of the TD target, the TD target is
# biased by exactly the critic's error, and n-step returns move between the two. SB3's SAC costs far more
# wall-clock per env step than its PPO, as seeds 001 and 002 found.
#
# **Where we differ or add.** (1) Budgets: at default scale Part 2 trains 60–400 episodes and 30,000 PPO steps
# per run with 3 runs per arm (seed 004: up to 3,000 episodes and 100,000 steps, 5 runs), so most runs stop
# before they are solved and the claims' intervals are wide; paper scale trains seed 004's own budgets with 10
# runs per arm, the runs of `replications/classic_control_004`. (2) "Fastest" is measured with censoring at a
# common cap (a run that never gets there counts as the cap), not by averaging only the runs that got there,
# which flatters an algorithm that often fails. (3) At default scale SAC trains for only a thousand steps, so
# its returns there say nothing about what it reaches after 50,000 (paper scale trains seed 001's 50,000; the
# test return against seed 001's 495 ± 27 is `replications/ppo_vs_sac_002`'s claim `sac_test_001`); the time
# per step does not depend on the budget.

# %%
verdict = {c.id: c.verdict for c in claims.items}
markdown(
    f"**The numbers behind the discussion** ({claims.scale} scale). Random walk, {WALKS} walks: TD variance "
    f"{td_true['variance']:.4f} (exact 1/36 = {1 / 36:.4f}), MC variance {mc_true['variance']:.4f} (exact 0.25), TD "
    f"bias with the +0.2 critic {td_off['bias']:.3f}. Seed 004 on {budget_label} ({RUNS} runs): PPO fewer steps "
    f"on CartPole *{verdict['ppo_cartpole_fewer_steps']}*, actor-critic fewer episodes on Acrobot "
    f"*{verdict['ac_acrobot_fewer_episodes']}*. SB3 ms per env step: "
    + ", ".join(f"{k} {1000 * v:.2f}" for k, v in sb3_table["s_per_env_step"].items())
    + f" (SAC slower per step: *{verdict['sac_slower_per_step']}*)."
)
