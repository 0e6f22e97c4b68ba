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
# # Lab 3: learning a policy from someone else's data
# Source: seed 000 (off-policy actor-critic: Off-PAC and the gradient actor-critic GAC(λ) on the short
# corridor, and the θ→2θ counterexample), with reference `offpolicy_actor_critic.md`; Sutton & Barto,
# *Reinforcement Learning* 2nd ed., §5.5 (importance sampling), Example 13.1 (the short corridor) and §11.2
# (θ→2θ).
#
# Off-policy learning improves a *target* policy π from data collected by a *behaviour* policy b. You will
# (1) reweight behaviour returns with importance ratios and measure how their variance explodes as π moves away
# from b, (2) compute the behaviour's state distribution and see which objective an off-policy actor-critic
# climbs, then train Off-PAC and GAC(λ) on the corridor against their exact fixed points, and (3) see why a
# plain TD critic diverges off-policy on θ→2θ, from the sign of one number.
#
# Each **Exercise** ends with `check.exercise_N(...)`, which compares your function with pglab's reference on
# fixed inputs and says what is wrong. In the student edition (`make student`) each body raises
# `NotImplementedError` with the exercise's instructions; the solution edition holds the answers between
# `### BEGIN SOLUTION` and `### END SOLUTION`. `PGLAB_SCALE=smoke` runs in well under a minute; the default
# scale takes about 3 minutes on 2 cores.

# %% tags=["parameters"]
from pglab.experiment import scaled

EPISODES = scaled(smoke=1_000, default=20_000, paper=100_000)  # behaviour episodes on the corridor (Part 1)
BATCH = 10  # episodes per importance-sampling estimate
RUNS = scaled(smoke=2, default=10, paper=30)  # runs per learner (Parts 2 and 3; reference §5: >= 30)
CORRIDOR_STEPS = scaled(smoke=5_000, default=300_000, paper=1_000_000)  # behaviour steps per corridor run
THETA_STEPS = scaled(smoke=5_000, default=100_000, paper=500_000)  # behaviour steps per θ→2θ run
TRACE_EVERY = scaled(smoke=500, default=5_000, paper=10_000)  # steps between policy snapshots
WORKERS = scaled(smoke=1, default=None, paper=None)  # training processes (None: PGLAB_WORKERS or all cores)

# %%
import math
import time

import numpy as np
import pandas as pd

from pglab.algos.offpolicy import GACConfig, OffPACConfig
from pglab.analysis.gac_offpolicy_000 import (
    analytic_fixed_point,
    corridor_optimum,
    corridor_pr_right,
    theta_two_theta_frame,
)
from pglab.analysis.lab03_off_policy import ratio_moment, sample_episodes
from pglab.checks import lab03_off_policy as check
from pglab.envs.corridor import corridor_policy, short_corridor_mdp
from pglab.envs.counterexamples import theta_two_theta_mdp
from pglab.mdp import evaluate_policy, policy_transition, stationary_distribution
from pglab.notebook import markdown, start_notebook
from pglab.plots import learning_curve, line_plot
from pglab.stats import Ordering, Threshold, runs_of
from pglab.sweep import run_sweep

nb = start_notebook("lab03_off_policy")
out, claims = nb.out, nb.claims
notebook_start = time.perf_counter()


def recent(n: int) -> pd.DataFrame:
    """The last ``n`` claims, for display right after the measurement they use."""
    return claims.frame().tail(n)[["id", "kind", "measured", "verdict"]]


# %% [markdown]
# ## Part 1. Importance sampling on the short corridor
# The corridor (Sutton & Barto Example 13.1): cells S0, S1, S2 and the goal; −1 per step; in S1 the actions
# are reversed. Every cell looks the same to the agent, so a policy is one number p = Pr(right), with
# v_p(S0) = (2p − 4) / (p(1 − p)), best at p* = 2 − √2 ≈ 0.586. The behaviour b is uniform (p = 0.5).
# One behaviour episode S_0, A_0, …, S_(T−1), A_(T−1) carries the importance ratio
# ρ = Π_t π(A_t|S_t) / b(A_t|S_t), and E_b[ρ G] = v_π(S0).
#
# ### Exercise 1: the episode's importance ratio
# `pi` and `b` are arrays `[state, action]`; `states` and `actions` are the episode's, as integer arrays.


# %%
def episode_ratio(pi: np.ndarray, b: np.ndarray, states: np.ndarray, actions: np.ndarray) -> float:
    """ρ = Π_t π(A_t|S_t) / b(A_t|S_t) over one episode."""
    ### BEGIN SOLUTION Exercise 1: multiply pi[s, a] / b[s, a] over the episode's (state, action) pairs
    return float(np.prod(pi[states, actions] / b[states, actions]))
    ### END SOLUTION


check.exercise_1(episode_ratio)

# %% [markdown]
# ### Exercise 2: ordinary and weighted importance sampling
# From n episodes with returns G_i and ratios ρ_i: ordinary IS is (1/n) Σ ρ_i G_i (unbiased), weighted IS is
# Σ ρ_i G_i / Σ ρ_i (biased for finite n, usually far less variable; Sutton & Barto §5.5).


# %%
def ordinary_is(returns: np.ndarray, ratios: np.ndarray) -> float:
    """(1/n) Σ ρ_i G_i."""
    ### BEGIN SOLUTION Exercise 2: the mean of ratios * returns
    return float(np.mean(ratios * returns))
    ### END SOLUTION


def weighted_is(returns: np.ndarray, ratios: np.ndarray) -> float:
    """Σ ρ_i G_i / Σ ρ_i."""
    ### BEGIN SOLUTION Exercise 2: the ratio-weighted average of the returns
    return float(np.sum(ratios * returns) / np.sum(ratios))
    ### END SOLUTION


check.exercise_2(ordinary_is, weighted_is)

# %% [markdown]
# Now sample behaviour episodes and estimate the value of the *optimal* target policy p* from them, in batches
# of 10 episodes (what a learner sees between updates).

# %%
corridor = short_corridor_mdp()
b = corridor_policy(0.5)
p_star, v_star = corridor_optimum()
pi_star = corridor_policy(p_star)
behaviour = sample_episodes(corridor, b, EPISODES, seed=0)
returns = np.array([e.rewards.sum() for e in behaviour])
ratios = np.array([episode_ratio(pi_star, b, e.states, e.actions) for e in behaviour])
batches = pd.DataFrame(
    [
        {"ordinary IS": ordinary_is(g, r), "weighted IS": weighted_is(g, r)}
        for g, r in zip(returns.reshape(-1, BATCH), ratios.reshape(-1, BATCH), strict=True)
    ]
)
is_table = batches.agg(["mean", "var"]).T.assign(**{"true v_π(S0)": v_star})
is_table.loc["behaviour return (no reweighting)"] = [
    returns.mean(),
    returns.reshape(-1, BATCH).mean(1).var(),
    v_star,
]
is_table.round(3)

# %% [markdown]
# How far can π move from b before the ratios become useless? The variance of ρ is E_b[ρ²] − 1, and E_b[ρ²] can
# be computed exactly (`ratio_moment`: a linear solve over the chain weighted by π²/b). It is finite only
# for p in a narrow band around 0.5: beyond it, long episodes make ρ² grow faster than their probability falls.
# Even at p* the *fourth* moment is infinite, so the sampled E_b[ρ²] there settles only slowly.

# %%
p_grid = np.round(np.linspace(0.3, 0.7, 81), 4)
second = pd.DataFrame(
    {
        "target Pr(right) p": p_grid,
        "E_b[ρ²]": [ratio_moment(corridor, corridor_policy(p), b) for p in p_grid],
    }
)
finite = second[np.isfinite(second["E_b[ρ²]"])]
line_plot(
    finite,
    out / "ratio_moment",
    title="Short corridor, uniform behaviour: E_b[ρ²] of the episode's importance ratio (exact)",
    x="target Pr(right) p",
    y="E_b[ρ²]",
    logy=True,
    xlabel="Pr(right) of the target policy (behaviour: 0.5)",
    ylabel="E_b[ρ²] (log; missing = infinite)",
    vlines=[(p_star, "p* = 2 − √2")],
    points=[(p_star, float(np.mean(ratios**2)), "sampled at p*")],
)
print(
    f"E_b[ρ²] is finite for p in [{finite['target Pr(right) p'].min()}, {finite['target Pr(right) p'].max()}]"
)

# %%
ois_se = float(np.std(ratios * returns, ddof=1) / math.sqrt(EPISODES))
exact_second = ratio_moment(corridor, pi_star, b)
claims.check(
    "ordinary_is_unbiased",
    source="Sutton & Barto §5.5",
    statement="ordinary importance sampling of uniform-behaviour returns estimates v(S0) of the optimal policy "
    "without bias, and E_b[ρ] = 1",
    expected="|mean ρG − v*| < 4 SE and |mean ρ − 1| < 4 SE, v* = −(6 + 4√2) = −11.657",
    measured=[round(float(np.mean(ratios * returns)), 3), round(float(ratios.mean()), 4)],
    holds=bool(
        abs(np.mean(ratios * returns) - v_star) < 4 * ois_se
        and abs(ratios.mean() - 1) < 4 * ratios.std(ddof=1) / math.sqrt(EPISODES)
    ),
    n=EPISODES,
)
recent(1)

# %%
near = corridor_policy(0.55)  # a target whose E_b[ρ⁴] is finite, so the sampled E_b[ρ²] has a standard error
near_sq = np.array([episode_ratio(near, b, e.states, e.actions) for e in behaviour]) ** 2
near_exact = ratio_moment(corridor, near, b)
near_se = math.sqrt((ratio_moment(corridor, near, b, power=4) - near_exact**2) / EPISODES)
claims.check(
    "ratio_moment_exact",
    source="Sutton & Barto §5.5 (derived: the chain weighted by π²/b)",
    statement="the sampled E_b[ρ²] for the target p = 0.55 agrees with the exact one, and E_b[ρ²] is infinite "
    "at p = 0.3 and 0.7",
    expected="|sampled − exact| < 4 SE (SE from the exact E_b[ρ⁴]); exact E_b[ρ²] = inf at p = 0.3 and 0.7",
    measured=[round(float(near_sq.mean()), 4), round(near_exact, 4), round(near_se, 4)],
    holds=bool(
        abs(near_sq.mean() - near_exact) < 4 * near_se
        and all(math.isinf(ratio_moment(corridor, corridor_policy(p), b)) for p in (0.3, 0.7))
    ),
    n=EPISODES,
    figure="ratio_moment",
)
claims.check(
    "weighted_is_less_variable",
    source="Sutton & Barto §5.5",
    statement=f"over batches of {BATCH} episodes, weighted IS varies less than ordinary IS",
    expected="variance(weighted) < variance(ordinary) over the batches",
    measured=is_table["var"].round(3).to_dict(),
    holds=bool(is_table.loc["weighted IS", "var"] < is_table.loc["ordinary IS", "var"]),
    n=len(batches),
)
recent(2)

# %% [markdown]
# ## Part 2. Which objective does an off-policy actor-critic climb?
# Off-PAC and GAC(λ) follow the gradient of the *excursion* objective J_b(π) = Σ_s d_b(s) v_π(s): the target's
# values weighted by how often the *behaviour* visits each state, not v_π(S0).
#
# ### Exercise 3: the behaviour's state distribution d_b
# Given P_b (the state-to-state matrix under b; rows may sum to < 1, the rest terminates) and the start
# distribution μ0, the expected visits per episode x satisfy x = μ0 + P_bᵀ x. Return x normalised to sum 1.


# %%
def visit_distribution(P_b: np.ndarray, mu0: np.ndarray) -> np.ndarray:
    """d_b: expected visits per episode under b, normalised."""
    ### BEGIN SOLUTION Exercise 3: solve (I - P_b^T) x = mu0 for x, then divide x by its sum
    visits = np.linalg.solve(np.eye(len(mu0)) - P_b.T, mu0)
    return visits / visits.sum()
    ### END SOLUTION


check.exercise_3(visit_distribution)

# %%
d_b = visit_distribution(policy_transition(corridor, b)[0], corridor.mu0)
p_fine = np.linspace(0.45, 0.75, 3_001)
values = np.array([evaluate_policy(corridor, corridor_policy(p)).V for p in p_fine])
objectives = pd.DataFrame({"p": p_fine, "J_b(p) = d_b · v_p": values @ d_b, "v_p(S0)": values[:, 0]})
argmax_jb, argmax_v = (float(p_fine[np.argmax(objectives[c])]) for c in ("J_b(p) = d_b · v_p", "v_p(S0)"))
line_plot(
    objectives.melt(id_vars="p", var_name="objective", value_name="value"),
    out / "excursion_objective",
    title="Short corridor: the excursion objective J_b and the start value v(S0)",
    x="p",
    y="value",
    hue="objective",
    xlabel="Pr(right) of the target policy",
    ylabel="objective (−steps to the goal)",
    vlines=[(argmax_jb, f"argmax J_b {argmax_jb:.4f}"), (argmax_v, f"argmax v(S0) {argmax_v:.4f}")],
)
print("d_b =", np.round(d_b, 4), f" argmax J_b = {argmax_jb:.4f}, argmax v(S0) = {argmax_v:.4f}")
claims.check(
    "excursion_argmax",
    source="reference offpolicy_actor_critic.md (argmax J_b = 0.5917); Sutton & Barto Example 13.1 (2 − √2)",
    statement="under uniform behaviour the excursion objective peaks at p = 0.5917, not at the start-value "
    "optimum 2 − √2 = 0.5858",
    expected="|argmax J_b − 0.5917| ≤ 2e-4 and |argmax v(S0) − 0.5858| ≤ 2e-4 (grid step 1e-4)",
    measured=[round(argmax_jb, 4), round(argmax_v, 4)],
    holds=abs(argmax_jb - 0.5917) <= 2e-4 and abs(argmax_v - p_star) <= 2e-4,
    figure="excursion_objective",
)
recent(1)

# %% [markdown]
# Now train them (`pglab.algos.offpolicy`, reference §3.7 step sizes α = 10⁻³, β = 3·10⁻⁵, uniform behaviour,
# target starting at p = 0.5): GAC(0) (at λ = 0 it is also Off-PAC's actor), GAC(0.9) with a TD(0.9) critic,
# and Degris et al.'s Off-PAC(0.9) with a GTD critic, whose trace lacks GAC's emphasis. Each has an exact fixed
# point: the stable zero of its expected update (`pglab.envs.corridor.corridor_fixed_points`).
# `replications/gac_offpolicy_000` runs the full λ sweep for longer.

# %%
corridor_budget = dict(alpha=1e-3, beta=3e-5, total_timesteps=CORRIDOR_STEPS, trace_every=TRACE_EVERY)
learners = {
    "GAC(λ=0)": (GACConfig(lam=0.0, critic="td", **corridor_budget), 0.0, "gac"),
    "GAC(λ=0.9)": (GACConfig(lam=0.9, critic="td", **corridor_budget), 0.9, "gac"),
    "Off-PAC(λ=0.9, GTD)": (OffPACConfig(lam=0.9, critic="gtd", **corridor_budget), 0.9, "offpac"),
}
corridor_runs = run_sweep(
    {k: v[0] for k, v in learners.items()}, range(RUNS), workers=WORKERS, desc="corridor"
)
learning_curve(
    corridor_pr_right(corridor_runs.table("trace")),
    out / "corridor_pr_right",
    title=f"Short corridor, uniform behaviour: Pr(right) of the target ({RUNS} runs; p* = {p_star:.4f})",
    x="env_steps",
    y="pr_right",
    xlabel="behaviour steps",
    ylabel="Pr(right) of the target policy",
    mark_best=False,
)
final_p = corridor_runs.scalars.set_index(["variant", "seed"])["tail_pi_right_S0"]
fixed = pd.DataFrame(
    {
        "median final Pr(right)": final_p.groupby("variant").median(),
        "exact fixed point": {k: analytic_fixed_point(lam, variant=v) for k, (_, lam, v) in learners.items()},
    }
)
fixed.round(4)

# %%
distance = (final_p - p_star).abs()
claims.reproduction(
    "gac_lambda_reduces_bias",
    source="seed 000 example 1 (GAC(λ)'s bias falls as λ → 1); exact fixed points GAC(0) → 1, GAC(0.9) 0.613",
    statement="GAC(0.9) ends closer to the optimum p* = 2 − √2 than GAC(0)",
    decision=Ordering(higher_is_better=False).decide(
        runs_of(distance, "GAC(λ=0.9)"), runs_of(distance, "GAC(λ=0)"), names=("GAC(0.9)", "GAC(0)")
    ),
    measured=distance.groupby("variant").median().round(4).to_dict(),
    figure="corridor_pr_right",
)
claims.reproduction(
    "offpac_trace_biased",
    source="seed 000 example 1 (Off-PAC's λ-trace without emphasis is biased); exact fixed points 0.704 vs 0.613",
    statement="Off-PAC(0.9) ends at a larger Pr(right), further from p*, than GAC(0.9)",
    decision=Ordering().decide(
        runs_of(final_p, "Off-PAC(λ=0.9, GTD)"),
        runs_of(final_p, "GAC(λ=0.9)"),
        names=("Off-PAC(0.9)", "GAC(0.9)"),
    ),
    measured=final_p.groupby("variant").median().round(4).to_dict(),
    figure="corridor_pr_right",
)
recent(2)

# %% [markdown]
# ## Part 3. θ→2θ: why a TD critic diverges off-policy
# Two states with features φ(s1) = 1 and φ(s2) = 2, so the critic is (w, 2w); action a1 moves to s2 with
# reward +1, a2 to s1 with 0 (γ = 0.9; a1 everywhere is optimal, V* = 10). The expected off-policy TD(0) update
# is w ← w + α (c − A w) with A = Φᵀ D (I − γ P_π) Φ: D weights the states by the *behaviour's* distribution,
# P_π moves by the *target's* policy. TD converges when A > 0 and diverges when A < 0.
#
# ### Exercise 4: the off-policy TD(0) matrix
# `features` is (states, features), `d` the state weighting, `P_pi` the target's state-to-state matrix.


# %%
def td_matrix(features: np.ndarray, d: np.ndarray, P_pi: np.ndarray, gamma: float) -> np.ndarray:
    """A = Φᵀ D (I − γ P_π) Φ."""
    ### BEGIN SOLUTION Exercise 4: features.T @ diag(d) @ (I - gamma * P_pi) @ features
    return features.T @ np.diag(d) @ (np.eye(len(d)) - gamma * P_pi) @ features
    ### END SOLUTION


check.exercise_4(td_matrix)

# %% [markdown]
# With π(a1|s) = p in both states, uniform behaviour (d_b = (1/2, 1/2)) gives A = 2.5 − 1.5 γ (1 + p), negative
# once p > 5/(3γ) − 1 ≈ 0.85 at γ = 0.9. On-policy (D = d_π = (1 − p, p)) gives A = 1 + 3p − γ(1 + p)², which
# is ≥ p(1 − p) > 0 for every γ < 1: on-policy TD is always stable, off-policy TD is not once the target
# prefers a1 more than the data does.

# %%
theta = theta_two_theta_mdp(0.9)
uniform_b = np.full((2, 2), 0.5)
d_uniform = stationary_distribution(policy_transition(theta, uniform_b)[0])
rows = []
for p in np.linspace(0.0, 1.0, 101):
    P_pi = policy_transition(theta, np.array([[p, 1 - p], [p, 1 - p]]))[0]
    for label, d in (("off-policy (d_b uniform)", d_uniform), ("on-policy (d_π)", np.array([1 - p, p]))):
        rows.append(
            {"π(a1)": p, "weighting": label, "A": float(td_matrix(theta.features, d, P_pi, 0.9)[0, 0])}
        )
a_frame = pd.DataFrame(rows)
line_plot(
    a_frame,
    out / "theta_two_theta_A",
    title="θ→2θ (γ = 0.9): the off-policy TD(0) key number A against the target's π(a1)",
    x="π(a1)",
    y="A",
    hue="weighting",
    xlabel="π(a1 | s) of the target policy (behaviour 0.5)",
    ylabel="A = Φᵀ D (I − γ P_π) Φ (TD diverges where A < 0)",
    hlines=[(0.0, "stability boundary")],
)
# %%
off = a_frame[a_frame["weighting"].str.startswith("off")].set_index("π(a1)")["A"]
on = a_frame[a_frame["weighting"].str.startswith("on")].set_index("π(a1)")["A"]
ps = off.index.to_numpy()
claims.check(
    "td_matrix_closed_form",
    source="Sutton & Barto §11.2 (θ→2θ); derived closed forms",
    statement="off-policy A = 2.5 − 1.5γ(1 + p) turns negative at p > 5/(3γ) − 1, on-policy A = 1 + 3p − γ(1 + p)² "
    "stays positive",
    expected="max deviation from both closed forms < 1e-12; on-policy A > 0 for p in (0, 1]; off-policy A(1) < 0",
    measured=[
        float(np.abs(off.to_numpy() - (2.5 - 1.35 * (1 + ps))).max()),
        float(on.min()),
        float(off.iloc[-1]),
    ],
    holds=bool(
        np.abs(off.to_numpy() - (2.5 - 1.35 * (1 + ps))).max() < 1e-12
        and np.abs(on.to_numpy() - (1 + 3 * ps - 0.9 * (1 + ps) ** 2)).max() < 1e-12
        and on.iloc[1:].min() > 0
        and off.iloc[-1] < 0
    ),
    figure="theta_two_theta_A",
)
recent(1)

# %% [markdown]
# So as Off-PAC's target learns to prefer a1, its own critic's A turns negative and a plain TD critic must
# diverge; a GTD critic (gradient-TD, Sutton et al. 2009) descends a true objective and stays bounded. We train
# Off-PAC(λ = 0) with both critics (reference §3.7 step sizes α = α_h = β = 5·10⁻⁴, 20-step episodes).

# %%
theta_budget = dict(
    env_id="pglab/ThetaTwoTheta-v0", gamma=0.9, total_timesteps=THETA_STEPS, trace_every=TRACE_EVERY
)
theta_configs = {
    "Off-PAC, TD critic": OffPACConfig(lam=0.0, critic="td", alpha=5e-4, beta=5e-4, **theta_budget),
    "Off-PAC, GTD critic": OffPACConfig(
        lam=0.0, critic="gtd", alpha=5e-4, alpha_h=5e-4, beta=5e-4, **theta_budget
    ),
}
theta_runs = run_sweep(theta_configs, range(RUNS), workers=WORKERS, desc="theta -> 2 theta")
theta_trace = theta_two_theta_frame(theta_runs.table("trace"))
median_w = theta_trace.groupby(["variant", "env_steps"])["abs_w"].median().reset_index()
line_plot(
    median_w,
    out / "theta_two_theta_w",
    title=f"θ→2θ: the critic weight |w| under Off-PAC(0), median of {RUNS} runs",
    x="env_steps",
    y="abs_w",
    hue="variant",
    logy=True,
    xlabel="behaviour steps",
    ylabel="|w| (log; the true values are 10 and 10)",
    hlines=[(10.0, "V* = 10")],
)
# a run the engine stopped as diverged (non-finite weights) counts as |w| = 1e12
final_w = (
    theta_runs.scalars.set_index(["variant", "seed"])["final_v_hat_s1"].abs().fillna(np.inf).clip(upper=1e12)
)
final_w.groupby("variant").median()

# %%
above = Threshold(100.0, "ten times the true value V* = 10")
claims.reproduction(
    "td_critic_diverges",
    source="seed 000 example 2; Sutton & Barto §11.2 (θ→2θ)",
    statement="with a plain TD critic, Off-PAC's critic weight grows far beyond the true values",
    decision=above.decide(runs_of(final_w, "Off-PAC, TD critic"), name="final |w|, TD critic"),
    figure="theta_two_theta_w",
)
claims.reproduction(
    "gtd_critic_bounded",
    source="seed 000 example 2 (GTD critics are stable off-policy)",
    statement="with a GTD critic, Off-PAC's critic weight stays of the order of the true values",
    decision=Threshold(100.0, "ten times the true value V* = 10", above=False).decide(
        runs_of(final_w, "Off-PAC, GTD critic"), name="final |w|, GTD critic"
    ),
    figure="theta_two_theta_w",
)
recent(2)

# %% [markdown]
# ## Claims

# %%
print(f"whole notebook: {time.perf_counter() - notebook_start:.0f} s")
nb.finish()

# %% [markdown]
# ## Discussion
# **What agrees with the sources.** Importance sampling behaves as Sutton & Barto §5.5 says: ordinary IS is
# unbiased, weighted IS varies less, and the ratio's variance, computed exactly, is finite only for targets
# close to the behaviour. The excursion objective that off-policy actor-critics climb peaks at a different
# policy than the start value, and the learners on the corridor head for their own exact fixed points, with the
# emphasis-free Off-PAC trace biased further than GAC's (seed 000). On θ→2θ the sign of one number explains the
# divergence of a TD critic off-policy, and a GTD critic avoids it.
#
# **Where we differ or add.** (1) The corridor runs are short (a few hundred thousand steps, 10 runs; seed 000's
# replication in `replications/gac_offpolicy_000` runs a million steps and the whole λ grid), so a learner may
# still be on its way to its fixed point: the claims compare learners, not their distance to the fixed point.
# (2) The closed forms for A on θ→2θ are derived here for the two-state chain with both states sharing π. (3)
# The IS variance curve is exact; no sample could show an infinite variance, only estimates that never settle.

# %%
verdict = {c.id: c.verdict for c in claims.items}
markdown(
    f"**The numbers behind the discussion** ({claims.scale} scale). {EPISODES} behaviour episodes: ordinary IS "
    f"{np.mean(ratios * returns):.3f} against v* = {v_star:.3f}; batch variances ordinary "
    f"{is_table.loc['ordinary IS', 'var']:.2f}, weighted {is_table.loc['weighted IS', 'var']:.2f}; E_b[ρ²] at p* "
    f"{exact_second:.3f} exact, {np.mean(ratios**2):.3f} sampled, finite for p in "
    f"[{finite['target Pr(right) p'].min()}, {finite['target Pr(right) p'].max()}]. argmax J_b {argmax_jb:.4f}, "
    f"argmax v(S0) {argmax_v:.4f}. Corridor medians: "
    + ", ".join(f"{k} {v:.3f}" for k, v in fixed["median final Pr(right)"].items())
    + f" (GAC(0.9) closer to p* than GAC(0): *{verdict['gac_lambda_reduces_bias']}*; Off-PAC(0.9) above GAC(0.9): "
    f"*{verdict['offpac_trace_biased']}*). θ→2θ median final |w|: "
    + ", ".join(f"{k} {v:.3g}" for k, v in final_w.groupby("variant").median().items())
    + f" (TD diverges: *{verdict['td_critic_diverges']}*; GTD bounded: *{verdict['gtd_critic_bounded']}*)."
)
