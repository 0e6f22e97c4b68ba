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
# # Off-PAC against the gradient actor-critic GAC(λ) under off-policy sampling
# Source: seed 000 (a slide deck, "Gradient Actor-Critic Algorithm under Off-policy Sampling and Function
# Approximation", most likely based on Maei 2018, arXiv 1802.07842), with Degris, White & Sutton 2012
# (Off-PAC), Imani, Graves & White 2018 (their counterexample) and Sutton & Barto Example 13.1 (the corridor).
#
# The deck gives two update rules, Off-PAC (critic `w += α ρ δ φ`, actor `θ += β ρ δ ∇ln π`) and GAC(λ)
# (`w += α ρ δ e^λ`, `θ += β ρ δ ψ^λ`, with e^λ and ψ^λ "combinations" of past features and scores), and a
# list of claims: GAC(λ = 1) converges to the optimum, its bias for λ = 1 − ε is O(γε/(1−γ)²), Off-PAC can
# be biased, λ ≈ 1 learns Pr(right) ≈ 0.6 on the short corridor while λ < 0.8 is strongly biased,
# Q-learning cannot learn the corridor's optimum, and Off-PAC fails on the θ→2θ example where GAC succeeds.
#
# **What is reconstructed.** The deck has no trace definitions, step sizes, λ grid, discount, run counts or
# numbers on its figures (its figures did not survive). The traces used here
# (`pglab.algos.offpolicy`, equations in its docstring: `e = φ + γλρ' e`, `F = i + γλρ' F`,
# `ψ = F ∇ln π + γλρ' ψ`) are a reconstruction that makes λ = 0 exactly Off-PAC and λ = 1 exactly the
# gradient of the excursion objective J_b = Σ_s d_b(s) v(s); the step sizes are ones that worked in the
# reference notes (§3.7) and are not the paper's. Off-PAC here is Degris et al.'s algorithm with a GTD(λ)
# critic unless the label says "TD critic" (the deck's slide form). The online corridor runs are checked
# against the exact expected update of the same algorithm (`pglab.mdp`, a linear solve of the MDP, which
# needs no step sizes), and the Imani policies are scored by their exact values.

# %% tags=["parameters"]
from pglab.experiment import scaled

N_RUNS = scaled(smoke=4, default=20, paper=30)  # runs per corridor / Imani variant (reference §5: >= 30)
WORKERS = scaled(smoke=1, default=None, paper=None)  # sweep processes (None: PGLAB_WORKERS or all cores);
# smoke runs are too small to pay for starting worker processes
CORRIDOR_STEPS = scaled(smoke=10_000, default=1_000_000, paper=20_000_000)  # behaviour steps per run
CORRIDOR_TRACE_EVERY = scaled(smoke=500, default=5_000, paper=50_000)  # steps between policy snapshots
CORRIDOR_LAMBDAS = (0.0, 0.5, 0.8, 0.9, 0.95)  # the GAC(λ) grid of F1 (λ = 1 and 0.99 are unstable online)
CORRIDOR_ALPHA, CORRIDOR_BETA = 1e-3, 3e-5  # critic / actor step sizes (reference §3.7, not the deck's)
Q_STEPS = scaled(smoke=10_000, default=100_000, paper=200_000)  # Q-learning steps per run
THETA_RUNS = scaled(smoke=3, default=10, paper=30)  # θ→2θ runs per variant
THETA_STEPS = scaled(smoke=10_000, default=500_000, paper=2_000_000)  # θ→2θ behaviour steps per run
THETA_TRACE_EVERY = scaled(smoke=500, default=5_000, paper=10_000)
IMANI_STEPS = scaled(smoke=4_000, default=40_000, paper=40_000)  # 2 steps per behaviour episode
IMANI_TRACE_EVERY = scaled(smoke=200, default=500, paper=500)
IMANI_ALPHA, IMANI_BETA = 1e-2, 1e-2  # Imani step sizes (RECON: chosen here; the original swept them)
SEED0 = 100  # every learning run uses seeds SEED0, SEED0 + 1, ...; step sizes were chosen on seeds < 100
CONTROL_RUNS = scaled(smoke=2, default=10, paper=30)  # Mountain Car / Pendulum runs per variant
FAILED_RUNS = scaled(smoke=1, default=3, paper=10)  # runs of the Pendulum variants that failed in tuning
MC_EPISODES = scaled(smoke=2, default=50, paper=1_000)  # behaviour episodes (<= 5000 steps each) per run
MC_EVAL_EVERY = scaled(smoke=1, default=5, paper=100)  # deck: evaluate every 100 episodes (paper scale)
MC_GRID = tuple(10 ** (k / 2) for k in range(-8, -1))  # 0.0001 … 0.1, factor √10 apart; GAC(0.9)'s grid:
MC_ALPHAS = scaled(smoke=MC_GRID[4:6], default=MC_GRID[2:], paper=MC_GRID[2:])  # critic, centred on 0.01
MC_BETAS = scaled(smoke=MC_GRID[2:4], default=MC_GRID[:5], paper=MC_GRID[:5])  # actor, centred on 0.001
TUNING_RUNS = scaled(smoke=1, default=3, paper=5)  # runs per grid cell, seeds 10,000 on
PENDULUM_EPISODES = scaled(smoke=4, default=2_000, paper=2_000)  # 200-step behaviour episodes per run
PENDULUM_EVAL_EVERY = scaled(smoke=2, default=100, paper=100)
CONTROL_MAX_GROUP = scaled(smoke=150, default=150, paper=30)  # MC / Pendulum runs per sweep task (stored when
# it ends, so a stopped paper build keeps finished batches; 15 runs cost 1.3x per run of 30, benchmarks/)
LAMBDA_GRID = scaled(
    smoke=(0.0, 0.5, 0.8, 0.9, 0.95, 1.0),
    default=tuple(i / 20 for i in range(21)),
    paper=tuple(i / 100 for i in range(101)),
)  # λ values of the analytic fixed-point curve (exact harness)
EPSILONS = scaled(
    smoke=(0.1, 0.03, 0.01),
    default=(0.5, 0.3, 0.2, 0.1, 0.05, 0.02, 0.01, 0.005, 0.002, 0.001),
    paper=tuple(10 ** (-k / 4) for k in range(2, 17)),
)  # ε = 1 - λ of the bias panel (exact harness)
BIAS_GAMMAS = (1.0, 0.99, 0.9)  # the bound γε/(1-γ)² is infinite at γ = 1, so γ < 1 is shown too

# %%
from dataclasses import replace

import numpy as np
import pandas as pd
from IPython.display import display

from pglab.algos.offpolicy import GACConfig, OffPACConfig, QLearningConfig
from pglab.algos.offpolicy.control import figure5_configs, figure6_configs
from pglab.analysis.gac_offpolicy_000 import (
    ABSORBED,
    Panel,
    bias_boundary_lambda,
    bias_vs_epsilon,
    corridor_optimum,
    corridor_pr_right,
    corridor_start_value,
    corridor_summary,
    fixed_point_curve,
    fixed_point_figure,
    gac_gradient_check,
    imani_start_values,
    lambda_colors,
    loglog_slope,
    median_curves,
    tail_means,
    theta_run_values,
    theta_two_theta_frame,
    theta_two_theta_summary,
)
from pglab.notebook import markdown, start_notebook
from pglab.plots import learning_curve
from pglab.stats import Equivalence, Ordering, Threshold, all_of, runs_of
from pglab.sweep import run_sweep

nb = start_notebook("gac_offpolicy_000")
out, claims = nb.out, nb.claims
P_STAR, V_STAR = corridor_optimum()  # argmax v(S0) = 2 - sqrt(2), v* = -11.657
SEEDS = list(range(SEED0, SEED0 + N_RUNS))
CONTROL_SEEDS = list(range(SEED0, SEED0 + CONTROL_RUNS))

# %% [markdown]
# ## The claims, declared before any run
# Each empirical statement of the deck is decided by a rule of `pglab.stats` over per-run values (the mean of
# the last 10% of each run's snapshots or evaluations), with a 95% interval over runs (BCa bootstrap ∪ t). The
# thresholds and margins come from the deck's own numbers or the task, never from a measurement:
# "≈ 0.6" is read to the deck's one decimal, [0.55, 0.65]; Mountain Car's is gymnasium's 200-step episode
# limit; Pendulum's the −200 per 200 steps of rl-zoo's solved band (as in `continuous_control_003`). Exact
# identities of the reconstructed algorithm (the exact harness) are `check`s, listed where they are measured.
#
# **Seeds.** The step sizes of Mountain Car were chosen on seeds 0–1 (15-episode sweeps, documented in
# `pglab.algos.offpolicy.control`), those of Pendulum and the Imani example on single runs at low seeds, the
# corridor's come from the reference notes; every run below uses seeds from 100 on, disjoint from all of them.
#
# **"λ = 1 − ε for less variance"** (the deck: "in practice, choose λ = 1 − ε for less variance but
# (potential) bias"). λ = 1 itself cannot be run online (its importance-sampling products absorb most runs at
# p ∈ {0, 1}, reference §3.7), so the claim is tested in the form the stored corridor grid allows: backing off
# from λ = 1 lowers the variance, i.e. the largest λ run (0.95) varies more than a clearly smaller one. The
# measure, fixed here before it is computed: a run's *within-run volatility*, the mean absolute change of
# Pr(right) between consecutive snapshots (every `CORRIDOR_TRACE_EVERY` behaviour steps) over the second half
# of the run, where λ ≥ 0.8 have settled near their fixed points. It is the noise of the actor's updates acting
# on the policy, which is what a longer trace with more importance ratios inflates. The partner is λ = 0.8,
# not λ = 0: λ = 0 and 0.5 are driven towards p = 1, where the softmax gradient p(1 − p) vanishes and any run
# looks calm whatever its update noise; λ = 0.8's fixed point (0.64, exact harness) is the nearest to
# λ = 0.95's (0.60), so the two have almost the same p(1 − p). Rule: Ordering of the mean volatility,
# GAC(0.95) above GAC(0.8), unpaired. The spread across runs (standard deviation of
# each run's final Pr(right)) and all five λ are shown beside it, not decided: the spread mixes update noise
# with absorption and with each λ's bias.
#
# **Mountain Car GAC(0.9) step sizes.** The seeds-0–1 choice (α = 0.01, β = 0.001) is kept and shown as
# "step sizes from seeds 0–1". A new grid on tuning seeds 10,000 on (`TUNING_RUNS` per cell, disjoint from
# the evaluation seeds 100 on), at this scale's episode budget: α ∈ {0.001, 0.0032, 0.01, 0.032, 0.1} ×
# β ∈ {0.0001, 0.00032, 0.001, 0.0032, 0.01} (factor √10 apart, a factor 100 in each, centred on the old
# choice), every cell shown. Rule, fixed before the grid ran: the chosen cell has the lowest median over its
# tuning runs of the claim's own per-run value (steps to goal, mean of the last 10% of evaluations); ties
# go to the lowest median of the run's mean over all its evaluations, then to the smaller α, then the smaller
# β. That cell alone is then run on the evaluation seeds and decides `mc_learns_gac_0.9`.

# %%
PLAIN_06 = Equivalence(0.05, "the deck's '≈ 0.6' to its one decimal: [0.55, 0.65]", statistic="mean")
ABOVE_06 = Threshold(0.65, "upper end of the deck's '≈ 0.6' to one decimal", above=True)
OPTIMAL = 0.99  # π(a1|s) = 1 is optimal on θ→2θ; 0.99 counts as reached (one rule for both variants)
CRITIC_CAP = 2.0  # log10 |w| = 2: ten times the largest possible |V| = r_max / (1 − γ) = 10 on θ→2θ
CONTROL_LABELS = {"offpac": "Off-PAC", "gac_0.5": "GAC(λ=0.5)", "gac_0.9": "GAC(λ=0.9)"}  # F5 / F6 variants
PLANNED = {  # id: (source, statement, rule or rules)
    "corridor_lambda_near_one": ("seed 000 (short corridor: λ ≈ 1 still learns the optimum ≈ 0.6)",
        "GAC(λ = 0.9) and GAC(λ = 0.95) learn Pr(right) ≈ 0.6 from uniform-random behaviour", PLAIN_06),
    "corridor_strong_bias_below_0.8": ("seed 000 (large biased solution for λ < 0.8)",
        "online GAC(λ = 0) and GAC(λ = 0.5) end above the '≈ 0.6' of λ ≈ 1", ABOVE_06),
    "corridor_offpac_biased": ("seed 000 (Off-PAC can have bias); reference §4.2",
        "Off-PAC(λ = 0) ends above the '≈ 0.6' of GAC(λ ≈ 1) (driven towards p = 1)", ABOVE_06),
    "theta_offpac_gtd_fails": ("seed 000 (θ→2θ: Off-PAC (λ = 0) fails); reference §4.3",
        "Off-PAC(λ = 0) with a GTD critic does not reach the optimal policy",
        Threshold(OPTIMAL, "π(a1|s) = 1 is optimal; 0.99 counts as reached", above=False)),
    "theta_offpac_td_diverges": ("seed 000 (θ→2θ, the deck's TD-critic Off-PAC); reference §4.3",
        "with the deck's plain TD(0) critic, Off-PAC's critic diverges",
        Threshold(CRITIC_CAP, "log10 of 10 × the largest possible |V| = 10", above=True)),
    "theta_gac_succeeds": ("seed 000 (θ→2θ: GAC with λ ≈ 1 learns the optimum)",
        "GAC(λ = 0.9) reaches the optimal policy (a1 in both states) with a bounded critic",
        (Threshold(OPTIMAL, "π(a1|s) = 1 is optimal; 0.99 counts as reached"),
         Threshold(CRITIC_CAP, "log10 of 10 × the largest possible |V| = 10", above=False))),
    "imani_offpac_vs_gac": ("seed 000 (Off-PAC can be biased); Imani, Graves & White 2018",
        "on the Imani counterexample GAC(0.9)'s target policy beats both Off-PACs and is near the optimum 2",
        (Ordering(), Threshold(1.5, "midway between the optimum 2 and a1-everywhere's 1 (Imani et al.)"))),
    "mc_behaviour_rarely_reaches_goal": ("seed 000 (Mountain Car: uniform-random behaviour needs > 5000 steps)",
        "the uniform-random behaviour policy reaches the goal within 5000 steps in fewer than half its episodes",
        Threshold(0.5, "deck: a uniform-random episode needs more than 5000 steps", above=False)),
    "corridor_variance_lambda": ("seed 000 ('in practice, choose λ = 1 − ε for less variance but (potential)"
        " bias')", "GAC(λ)'s Pr(right) varies more within a run as λ nears 1: GAC(λ = 0.95) is more volatile"
        " than GAC(λ = 0.8) (so λ = 1 − ε lowers the variance)", Ordering()),
    **{f"mc_learns_{tag}": ("seed 000 (Mountain Car example); reference §5 F5",
        f"the target policy of {label} learned from uniform-random data reaches the goal within 200 steps",
        Threshold(200, "MountainCar-v0's 200-step episode limit (gymnasium)", above=False))
       for tag, label in CONTROL_LABELS.items()},
    **{f"pendulum_stands_{tag}": ("seed 000 (Pendulum: the goal is to make the pendulum stand)",
        f"the Gaussian target policy of {label} learned from uniform torques swings the pendulum up and holds it",
        Threshold(-200, "Pendulum-v1 solved: top of rl-zoo's −150 … −200 band (continuous_control.md §2.1)"))
       for tag, label in CONTROL_LABELS.items() if tag != "gac_0.9"},
}  # fmt: skip


# %%
def reproduce(claim_id: str, decision, measured=None, figure: str | None = None):
    """Record the planned claim ``claim_id`` with the decision of its declared rule."""
    source, statement, _ = PLANNED[claim_id]
    return claims.reproduction(
        claim_id, source=source, statement=statement, decision=decision, measured=measured, figure=figure
    )


# %% [markdown]
# ## The exact harness: GAC(λ = 1) follows the gradient of J_b
# For a fixed policy the expected GAC(λ) actor update per behaviour step can be computed exactly from the
# corridor's model (reference §4.1). At λ = 1 it should equal ∇J_b for *any* critic, because the critic only
# acts as a control variate. We compare it with central finite differences of J_b(θ) for three critics: the
# TD(0) and TD(1) fixed points and a deliberately wrong constant.

# %%
gradient_check = gac_gradient_check(ps=(0.3, 0.5, 0.59, 0.7), gammas=(1.0, 0.9))
display(gradient_check.round(8))
gradient_error = float(gradient_check["max_abs_error"].max())

# %% [markdown]
# ## F1: short corridor, Pr(right) of the target policy under uniform-random behaviour
# Off-policy learning from a uniform-random behaviour policy restarted at S0 (d_b = (½, ⅓, ⅙)). GAC(λ) with a
# plain off-policy TD(λ) critic for λ in the grid, and Degris' Off-PAC with a GTD critic at λ = 0 (the
# deck's Off-PAC; at λ = 0 its actor equals GAC(0)) and at λ = 0.9 (Degris' own trace, which lacks GAC's
# emphasis F). The curves are run-medians with the interquartile band; the table gives the median of each
# run's last-20% average (reference §5), the runs absorbed at p < 0.02 or p > 0.98 and the analytic fixed
# point of the same algorithm. Reference lines: argmax J_b = 0.5917 (what GAC(1) maximises) and
# argmax v(S0) = 2 − √2 = 0.5858.

# %%
corridor_budget = dict(
    alpha=CORRIDOR_ALPHA, beta=CORRIDOR_BETA, total_timesteps=CORRIDOR_STEPS, trace_every=CORRIDOR_TRACE_EVERY
)
corridor_configs = {
    f"GAC(λ={lam:g})": GACConfig(lam=lam, critic="td", **corridor_budget) for lam in CORRIDOR_LAMBDAS
}
gac_corridor = run_sweep(corridor_configs, SEEDS, workers=WORKERS, desc="short corridor, GAC")
nb.record_runs("F1 short corridor, GAC(λ)", gac_corridor)

# %%
offpac_configs = {
    "Off-PAC(λ=0, GTD)": OffPACConfig(lam=0.0, critic="gtd", **corridor_budget),
    "Off-PAC(λ=0.9, GTD)": OffPACConfig(lam=0.9, critic="gtd", **corridor_budget),
}
offpac_corridor = run_sweep(offpac_configs, SEEDS, workers=WORKERS, desc="short corridor, Off-PAC")
nb.record_runs("F1 short corridor, Off-PAC", offpac_corridor)
corridor_configs.update(offpac_configs)
lam_of = {f"GAC(λ={lam:g})": (lam, "gac") for lam in CORRIDOR_LAMBDAS}
lam_of.update({"Off-PAC(λ=0, GTD)": (0.0, "offpac"), "Off-PAC(λ=0.9, GTD)": (0.9, "offpac")})

# %%
CURVE_WINDOW = 10  # each run's snapshots are smoothed over 10 points before the median (figure only)
trace = pd.concat([gac_corridor.table("trace"), offpac_corridor.table("trace")], ignore_index=True)
pr_right = corridor_pr_right(trace)
median_curves(
    pr_right,
    out / "f1_corridor_pr_right",
    title=f"seed 000 example 1 (short corridor): Pr(right) of the target policy under uniform-random behaviour"
    f"\n(run-median and quartile band over runs; each run smoothed over {CURVE_WINDOW} snapshots)",
    panels=[
        Panel(
            "pr_right",
            "Pr(right) of the target policy",
            "all variants",
            ylim=(0.45, 1.01),
            hlines=((0.5917, "argmax J_b 0.5917"),),
        ),
        Panel(
            "pr_right",
            "Pr(right) of the target policy",
            "zoom near the optimum",
            ylim=(0.56, 0.76),
            hlines=((0.5917, "argmax J_b 0.5917"), (P_STAR, "argmax v(S0) 0.5858")),
        ),
    ],
    hue_order=list(corridor_configs),
    dashed=list(offpac_configs),
    colors=lambda_colors([v for v in corridor_configs if v not in offpac_configs], list(offpac_configs)),
    window=CURVE_WINDOW,
)
corridor_scalars = pd.concat([gac_corridor.scalars, offpac_corridor.scalars], ignore_index=True)
corridor_table = corridor_summary(corridor_scalars, lam_of)
display(corridor_table.round(4))

# %% [markdown]
# ## Q-learning on the corridor
# Linear Q-learning on the same shared feature (ε-greedy, ε = 0.1, on-policy data) can only express
# Pr(right) ∈ {ε/2, 1 − ε/2}; the exact values of those policies show what it gives up.

# %%
q_sweep = run_sweep(
    {"Q-learning (ε=0.1)": QLearningConfig(total_timesteps=Q_STEPS)},
    SEEDS,
    workers=WORKERS,
    desc="Q-learning",
)
nb.record_runs("short corridor, Q-learning", q_sweep)
q_final = q_sweep.scalars["final_pi_right_S0"]
eps_greedy_values = {p: corridor_start_value(p) for p in (0.05, 0.95)}
q_table = pd.DataFrame(
    {
        "final ε-greedy Pr(right)": sorted(q_final.round(4).unique()),
    }
)
q_table["runs"] = [int((q_final.round(4) == p).sum()) for p in q_table["final ε-greedy Pr(right)"]]
q_table["exact v(S0) of that policy"] = [corridor_start_value(p) for p in q_table["final ε-greedy Pr(right)"]]
display(q_table)
print(f"best stochastic policy: p = {P_STAR:.4f}, v* = {V_STAR:.3f}")

# %% [markdown]
# ## F2: the bias of GAC(λ) against λ, and against ε = 1 − λ
# (a) the run-medians of F1 beside the analytic stable fixed points of the exact expected update with a
# TD(λ) critic, for GAC(λ) and for Degris' Off-PAC(λ); (b) the share of the optimal start value v* = −11.657
# lost at those fixed points (p → 1 loses everything and is left off the log axis); (c) the bias
# |p_λ − argmax J_b| of GAC(1 − ε) on a log-log scale for γ = 1, 0.99 and 0.9, beside the deck's bound
# shape γε/(1 − γ)² drawn with constant 1 (the deck gives no constant). With γ = 1 the bound is infinite,
# so it says nothing about the corridor as posed; the measured bias shrinks linearly in ε anyway.

# %%
curve = fixed_point_curve(LAMBDA_GRID)
bias = bias_vs_epsilon(EPSILONS, BIAS_GAMMAS)
fixed_point_figure(
    curve,
    corridor_table,
    bias,
    out / "f2_bias_vs_lambda",
    title="seed 000 example 1: GAC(λ) is biased below λ ≈ 0.8, and its bias shrinks linearly in ε = 1 − λ",
    references=[(0.5917, "argmax J_b"), (P_STAR, "argmax v(S0)")],
)
small_eps = bias[bias["epsilon"] <= 0.05]
slopes = {g: loglog_slope(part, "epsilon", "bias") for g, part in small_eps.groupby("gamma")}
display(curve[curve["lambda"].isin([0.0, 0.5, 0.8, 0.9, 0.95, 1.0])].round(4))
display(bias.round(6))
print("log-log slope of the bias for ε <= 0.05:", {g: round(s, 3) for g, s in slopes.items()})

# %% [markdown]
# ## F7: the variance of GAC(λ) against λ on the corridor (the deck's "λ = 1 − ε for less variance")
# From the F1 runs (nothing new is trained). (a) Within a run: the mean absolute change of Pr(right) between
# consecutive snapshots over the second half of the run (the measure declared above); (b) across runs: the
# standard deviation over runs of each run's final Pr(right) (mean of its last 10% of snapshots). Both with
# 95% bootstrap intervals over runs. λ = 0 and 0.5 sit near p = 1, where the softmax gradient vanishes, so
# their low values are partly saturation (see the declaration above).

# %%
from pglab.analysis.gac_offpolicy_000 import variance_by_lambda, variance_figure, within_run_volatility

VOLATILITY_START = 0.5  # the second half of each run's snapshots (declared above)
corridor_runs = tail_means(
    pr_right, "pr_right", "env_steps"
)  # per run: mean Pr(right), last 10% of snapshots
volatility = within_run_volatility(pr_right, "pr_right", "env_steps", start_fraction=VOLATILITY_START)
gac_lams = {f"GAC(λ={lam:g})": lam for lam in CORRIDOR_LAMBDAS}
variance_table = variance_by_lambda(volatility, corridor_runs, gac_lams)
variance_figure(
    variance_table,
    out / "f7_corridor_variance",
    title="seed 000 ('λ = 1 − ε for less variance'): variance of GAC(λ)'s Pr(right) on the short corridor",
    volatility_label=f"mean |Δ Pr(right)| per {CORRIDOR_TRACE_EVERY:,} steps\n(second half of a run)",
)
display(variance_table.round(5))

# %% [markdown]
# ## F3: θ→2θ (two states, φ = 1 and 2, γ = 0.9)
# Action a1 (→ s2, reward +1) is optimal in both states (V* = 10). Uniform behaviour, 20-step episodes
# (truncated, bootstrapping). Off-PAC(λ = 0) with a GTD critic is pulled towards the TD fixed point, where
# its advantage estimate of a1, 1 + γw, is 0 at a stochastic policy (w = −1/γ); with the deck's plain TD
# critic the critic diverges (off-policy TD(0) is unstable here: its A matrix is negative for γ > 0.82).
# GAC(λ = 0.9) uses a plain TD(0.9) critic. Step sizes: reference §3.7 (λ = 0: α = α_h = β = 5·10⁻⁴;
# GAC: α = 10⁻⁴, β = 5·10⁻⁴). The table gives the run-medians of each run's last-20% average of π(a1|s),
# the runs that end optimal (π(a1|s) > 0.99 in both states) and the final critic weight.

# %%
theta_budget = dict(
    env_id="pglab/ThetaTwoTheta-v0", gamma=0.9, total_timesteps=THETA_STEPS, trace_every=THETA_TRACE_EVERY
)
theta_configs = {
    "Off-PAC(λ=0, GTD critic)": OffPACConfig(
        lam=0.0, critic="gtd", alpha=5e-4, alpha_h=5e-4, beta=5e-4, **theta_budget
    ),
    "Off-PAC(λ=0, TD critic)": OffPACConfig(lam=0.0, critic="td", alpha=5e-4, beta=5e-4, **theta_budget),
    "GAC(λ=0.9, TD critic)": GACConfig(lam=0.9, critic="td", alpha=1e-4, beta=5e-4, **theta_budget),
}
theta_seeds = list(range(SEED0, SEED0 + THETA_RUNS))
theta_sweep = run_sweep(theta_configs, theta_seeds, workers=WORKERS, desc="theta -> 2 theta")
nb.record_runs("F3 theta -> 2 theta", theta_sweep)
theta_frame = theta_two_theta_frame(theta_sweep.table("trace"))
median_curves(
    theta_frame,
    out / "f3_theta_two_theta",
    title="seed 000 example 2 (θ→2θ, γ = 0.9): target policy and critic weight w (V-hat = (w, 2w))",
    panels=[
        Panel("pi_a1_s1", "π(a1 | s1) (run-median, quartile band)", "π(a1|s1); optimum 1", ylim=(0.0, 1.02)),
        Panel("pi_a1_s2", "π(a1 | s2) (run-median, quartile band)", "π(a1|s2); optimum 1", ylim=(0.0, 1.02)),
        Panel(
            "abs_w",
            "|w| (log scale)",
            "critic |w|; true V = (10, 10)",
            logy=True,
            hlines=((10.0, "V* = 10"),),
        ),
    ],
    hue_order=list(theta_configs),
)
theta_table = theta_two_theta_summary(theta_sweep.scalars, gamma=0.9)
display(theta_table.round(4))

# %% [markdown]
# ## F4: the Imani, Graves & White (2018) counterexample
# s0 leads to s1 (a0) or s2 (a1); s1 pays +2 for a0, s2 pays +1 for a1; s1 and s2 share one feature, so the
# target policy must pick one action distribution for both. The optimum (a0 everywhere) has v(s0) = 2.
# Behaviour b(a0) = 0.25 (with uniform behaviour Off-PAC does not fail). v(s0) of each logged target
# policy is computed exactly with `pglab.mdp`. Off-PAC at λ = 0 and at λ = 0.9 (GTD critics) against
# GAC(λ = 0.9) (TD critic); the step sizes α = β = 10⁻² are this notebook's choice.

# %%
imani_budget = dict(
    env_id="pglab/ImaniCounterexample-v0",
    alpha=IMANI_ALPHA,
    beta=IMANI_BETA,
    total_timesteps=IMANI_STEPS,
    trace_every=IMANI_TRACE_EVERY,
)
imani_configs = {
    "Off-PAC(λ=0, GTD)": OffPACConfig(lam=0.0, critic="gtd", **imani_budget),
    "Off-PAC(λ=0.9, GTD)": OffPACConfig(lam=0.9, critic="gtd", **imani_budget),
    "GAC(λ=0.9)": GACConfig(lam=0.9, critic="td", **imani_budget),
}
imani_sweep = run_sweep(imani_configs, SEEDS, workers=WORKERS, desc="Imani counterexample")
nb.record_runs("F4 Imani counterexample", imani_sweep)
imani_values = imani_start_values(imani_sweep.table("trace"))
learning_curve(
    imani_values,
    out / "f4_imani_v_s0",
    title="Imani et al. 2018 counterexample: v(s0) of the target policy (optimum 2)\n"
    "(mean over runs, 95% bootstrap band)",
    x="behaviour_episodes",
    y="v_s0",
    max_return=2.0,
    mark_best=False,
    hue_order=list(imani_configs),
    xlabel="behaviour episodes (2 steps each)",
    ylabel="exact v(s0) of the target policy",
)
final_imani = imani_values[imani_values["env_steps"] == imani_values["env_steps"].max()]
imani_table = final_imani.groupby("variant", sort=False)[["v_s0", "pi_a0_s0", "pi_a0_aliased"]].median()
display(imani_table.round(4))

# %% [markdown]
# ## F5: Mountain Car from uniform-random behaviour
# MountainCar-v0 (gymnasium dynamics), tile-coded (8 tilings of 8 × 8 tiles plus a bias unit, step sizes
# divided by the 9 active features), softmax target policy, γ = 0.99. The behaviour policy picks the three
# actions uniformly at random and rarely reaches the goal within its 5000-step cap. The *target* policy is
# evaluated with learning frozen (5 episodes sampled from π, capped at 1000 steps; a failure counts as 1000).
# Off-PAC (λ = 0) against GAC(λ = 0.5) and GAC(λ = 0.9), each with the step sizes of the short sweep
# documented in `pglab.algos.offpolicy.control` (a reconstruction: the deck gives none; chosen on seeds 0–1,
# evaluated here on seeds from 100). The deck evaluates every 100 behaviour episodes; at default scale this
# notebook trains 50 episodes and evaluates every 5 (the target policies of the previous build's 100-episode
# runs had settled after 30; the paper budget is 1000 episodes, every 100). The tuning grid, not re-run here:
# α ∈ {0.5, 0.1, 0.01} × β ∈ {0.1, 0.01, 0.001}, extended where the best lay on its edge (β ∈ {0.5, 2}; for
# GAC(0.9) also α = 0.001, β = 10⁻⁴ and a GTD critic), each scored by the mean steps-to-goal over 15 episodes.

# %%
mc_configs = figure5_configs(episodes=MC_EPISODES, eval_every=MC_EVAL_EVERY)
OLD_GAC, TUNED_GAC = "GAC(λ=0.9), step sizes from seeds 0–1", "GAC(λ=0.9), step sizes from seeds 10,000+"
mc_configs[OLD_GAC] = mc_configs.pop("GAC(λ=0.9)")  # same config (same stored runs), clearer label
mc_sweep = run_sweep(
    mc_configs, CONTROL_SEEDS, workers=WORKERS, max_group=CONTROL_MAX_GROUP, desc="Mountain Car"
)
nb.record_runs("F5 Mountain Car", mc_sweep)

# %% [markdown]
# ### F5b: the GAC(λ = 0.9) step-size grid on tuning seeds
# The grid and the rule declared at the top: every cell is the seeds-0–1 config with another (α, β), run on
# the tuning seeds at this scale's budget; its value is the median over those runs of the claim's per-run
# value (steps to goal, mean of the last 10% of evaluations). A run whose parameters stop being finite has
# no evaluation and counts as never reaching the goal (the evaluation cap), like a failed evaluation episode.
# The heat map shows every cell; the table gives every run.

# %%
from pglab.analysis.gac_offpolicy_000 import best_cell, grid_heatmap, grid_table, step_size_grid

TUNING_SEEDS = list(range(10_000, 10_000 + TUNING_RUNS))  # disjoint from every evaluation seed (100 on)
grid_configs = step_size_grid(mc_configs[OLD_GAC], MC_ALPHAS, MC_BETAS)
grid_sweep = run_sweep(
    grid_configs,
    TUNING_SEEDS,
    workers=WORKERS,
    max_group=CONTROL_MAX_GROUP,
    desc="Mountain Car GAC(0.9) grid",
)
nb.record_runs("F5b Mountain Car GAC(0.9) step-size grid (tuning seeds)", grid_sweep)
EVAL_CAP = mc_configs[OLD_GAC].eval_max_steps
grid_runs = tail_means(grid_sweep.table("eval"), "eval_steps_to_goal", "behaviour_episode").fillna(EVAL_CAP)
grid = grid_table(grid_runs, grid_configs)
whole_run = grid_sweep.scalars.fillna({"mean_eval_steps_to_goal": EVAL_CAP})
grid["whole_run_median"] = grid["variant"].map(
    whole_run.groupby("variant")["mean_eval_steps_to_goal"].median()
)
grid["diverged"] = grid["variant"].map(grid_sweep.scalars.groupby("variant")["diverged"].sum())
chosen = best_cell(grid, tie_break=grid.set_index("variant")["whole_run_median"])
grid_heatmap(
    grid,
    out / "f5b_mountain_car_grid",
    title=f"Mountain Car, GAC(λ = 0.9): median steps to goal over {TUNING_RUNS} tuning runs per cell\n"
    f"(seeds {TUNING_SEEDS[0]}–{TUNING_SEEDS[-1]}, last 10% of evaluations; cap {EVAL_CAP}); chosen: {chosen}",
    value_label="median steps to goal (cap 1000)",
)
display(grid.round({"median": 1, "whole_run_median": 1}))
runner_up = grid.sort_values("median").iloc[1]  # for the prose: how close the choice was
print("chosen cell:", chosen, "| runner-up:", runner_up["variant"], runner_up["median"])

# %%
tuned_sweep = run_sweep(
    {TUNED_GAC: grid_configs[chosen]},
    CONTROL_SEEDS,
    workers=WORKERS,
    max_group=CONTROL_MAX_GROUP,
    desc="MC tuned",
)
nb.record_runs("F5 Mountain Car, GAC(0.9) at the grid's chosen step sizes", tuned_sweep)
mc_eval = pd.concat([mc_sweep.table("eval"), tuned_sweep.table("eval")], ignore_index=True)
learning_curve(
    mc_eval,
    out / "f5_mountain_car",
    title="seed 000 example 3 (Mountain Car): target policy learned from uniform-random behaviour\n"
    "(mean over runs, 95% bootstrap band)",
    x="behaviour_episode",
    y="eval_steps_to_goal",
    mark_best=False,
    hue_order=[*mc_configs, TUNED_GAC],
    xlabel="behaviour episodes (uniform-random actions, each ≤ 5000 steps)",
    ylabel="steps to goal of the target policy (cap 1000)",
)
mc_scalars = pd.concat([mc_sweep.scalars, tuned_sweep.scalars], ignore_index=True)
mc_table = mc_scalars.groupby("variant", sort=False)[
    [
        "final_eval_steps_to_goal",
        "final_failures",
        "mean_eval_steps_to_goal",
        "behaviour_goal_rate",
        "diverged",
    ]
].median()
display(mc_table.round(3))

# %% [markdown]
# ## F6: Pendulum, continuous torque
# Pendulum-v1 (gymnasium dynamics), tile-coded (angle, angular velocity), linear Gaussian target policy
# (μ = θ_μ·φ, σ = exp(θ_σ·φ)), uniform behaviour torques on [−2, 2] (ρ = 4 N(a; μ, σ²)), 200-step
# episodes, γ = 0.9. Off-PAC (λ = 0) against GAC(λ = 0.5), with the step sizes documented in
# `pglab.algos.offpolicy.control` (reconstruction, chosen on single runs at low seeds). Two variants failed
# in that tuning and are run again here on the evaluation seeds (fewer runs, `FAILED_RUNS`): GAC(λ = 0.9)
# at GAC(0.5)'s step sizes, and Off-PAC with γ = 0.99. The deck gives no numbers; the claim uses the −200
# of rl-zoo's "solved" band for Pendulum-v1. What the tuning found (single runs, not re-run here): α ≤ 0.02
# let σ grow while the critic lagged; α ≥ 0.1 let the critic diverge and threw μ outside [−2, 2]; GAC(0.5)
# collapsed or oscillated at β = 0.001.

# %%
pendulum_configs = figure6_configs(episodes=PENDULUM_EPISODES, eval_every=PENDULUM_EVAL_EVERY)
pendulum_sweep = run_sweep(
    pendulum_configs, CONTROL_SEEDS, workers=WORKERS, max_group=CONTROL_MAX_GROUP, desc="Pendulum"
)
nb.record_runs("F6 Pendulum", pendulum_sweep)
tuning_failures = {
    "GAC(λ=0.9), failed in tuning": replace(pendulum_configs["GAC(λ=0.5)"], lam=0.9),
    "Off-PAC γ=0.99, failed in tuning": replace(pendulum_configs["Off-PAC"], gamma=0.99),
}
failed_sweep = run_sweep(
    tuning_failures,
    CONTROL_SEEDS[:FAILED_RUNS],
    workers=WORKERS,
    max_group=CONTROL_MAX_GROUP,
    desc="Pendulum, failed",
)
nb.record_runs("F6 Pendulum, variants that failed in tuning", failed_sweep)

# %%
learning_curve(
    pendulum_sweep.table("eval"),
    out / "f6_pendulum",
    title="seed 000 example 4 (Pendulum): target policy learned from uniform-random torques\n"
    "(mean over runs, 95% bootstrap band)",
    x="behaviour_episode",
    y="eval_return",
    hue_order=list(pendulum_configs),
    xlabel="behaviour episodes (200 steps of uniform-random torque each)",
    ylabel="return of the target policy per 200 steps",
)
pendulum_scalars = pd.concat([pendulum_sweep.scalars, failed_sweep.scalars], ignore_index=True)
pendulum_table = pendulum_scalars.groupby("variant", sort=False).agg(
    runs=("seed", "size"),
    final_eval_return=("final_eval_return", "median"),
    mean_eval_return=("mean_eval_return", "median"),
    diverged=("diverged", "sum"),
)
display(pendulum_table.round(1))


# %% [markdown]
# ## Claims
# **Checks** are identities of the reconstructed algorithm: the exact harness (no runs) at every scale, and
# the online runs against their own exact expected update at the default budget. **Reproductions** are the
# deck's statements, decided by the rules declared above (`not checked` at smoke scale).

# %%
p_one = float(curve.query("kind == 'gac' and `lambda` == 1.0")["pr_right"].iloc[0])
p_degris = float(curve.query("kind == 'offpac' and `lambda` == 1.0")["pr_right"].iloc[0])
boundary = bias_boundary_lambda(0.65)  # bisection over λ ∈ (0, 0.99), so (0.5, 0.8) is covered
gac_curve = curve[curve["kind"] == "gac"].sort_values("lambda")["pr_right"].to_numpy()
bounded = bias[bias["gamma"] < 1]
bias_ratio = float((bounded["bias"] / bounded["bound_shape"]).max())
EXACT = [  # id, source, statement, expected, measured, holds
    ("gac1_exact_gradient", "seed 000 (GAC converges to the optimum at λ = 1); reference §3.4 T1",
     "the expected GAC(λ = 1) actor update equals ∇J_b for any critic (exact harness vs finite differences)",
     "max |update − FD gradient| < 1e-6 (γ = 1 and 0.9, 4 policies, 3 critics)", gradient_error,
     gradient_error < 1e-6),
    ("gac1_fixed_point", "seed 000 (short corridor: λ ≈ 1 learns the optimum ≈ 0.6)",
     "the stable fixed point of GAC(1) is the maximiser of J_b, Pr(right) ≈ 0.6", "0.5917 ± 1e-4", p_one,
     abs(p_one - 0.5917) < 1e-4),
    ("degris_trace_biased", "reference §3.5 / §6.2 (Degris et al. 2012 trace, not in the deck)",
     "Degris' Off-PAC(λ = 1) without emphasis is biased even with an exact critic: it stops at 2/3",
     "2/3 ± 1e-4", p_degris, abs(p_degris - 2 / 3) < 1e-4),
    ("analytic_bias_below_0.8", "seed 000 (large biased solution for λ < 0.8; λ ≈ 1 learns ≈ 0.6)",
     "GAC(λ)'s analytic fixed point falls with λ and leaves the deck's '≈ 0.6' (rises above 0.65) below a λ"
     " that rounds to the deck's 0.8",
     "fixed point non-increasing in λ; the λ where it crosses 0.65 lies in [0.75, 0.85) (one decimal)",
     {"crossing lambda": boundary, "non-increasing": bool(np.all(np.diff(gac_curve) <= 1e-12))},
     0.75 <= boundary < 0.85 and np.all(np.diff(gac_curve) <= 1e-12)),
    ("bias_linear_in_eps", "seed 000 (bias of λ = 1 − ε is O(γε/(1−γ)²))",
     "the fixed-point bias |p_λ − argmax J_b| shrinks linearly in ε, below γε/(1−γ)² (constant 1) for γ < 1",
     "log-log slope in [0.9, 1.1] for ε ≤ 0.05 at γ = 1, 0.99, 0.9; bias ≤ γε/(1−γ)² at γ = 0.99, 0.9",
     {f"slope gamma={g:g}": v for g, v in slopes.items()} | {"max bias / bound": bias_ratio},
     all(0.9 <= v <= 1.1 for v in slopes.values()) and bias_ratio <= 1),
    ("q_learning_eps_greedy_value", "seed 000 (Q-learning cannot learn the optimum); S&B Ex. 13.1",
     "the best policy Q-learning can express on the shared feature (ε-greedy, ε = 0.1) is far worse than v*",
     "v(S0) = −44.2 at p = 0.95 vs v* = −11.657", {"eps-greedy 0.95": eps_greedy_values[0.95], "v*": V_STAR},
     abs(eps_greedy_values[0.95] + 44.2) < 0.05 and abs(V_STAR + 11.657) < 1e-3),
]  # fmt: skip
for claim_id, source, statement, expected, measured, holds in EXACT:
    claims.check(
        claim_id, source=source, statement=statement, expected=expected, measured=measured, holds=bool(holds)
    )

# %%
ONLINE = Equivalence(0.01, "reference §5: online run-averages within ±0.01 of the analytic fixed point")
analytic = corridor_table.set_index("variant")["analytic_fixed_point"]
online_variants = [v for v, (lam, _) in lam_of.items() if lam >= 0.5]
online = [
    ONLINE.decide(runs_of(corridor_runs, v), target=float(analytic[v]), names=(v, "analytic"))
    for v in online_variants
]
claims.check(
    "corridor_online_matches_analytic",
    source="reference §4.2 / §5 (tolerance ±0.01)",
    statement="online run-averages of GAC(λ ∈ {0.5, 0.8, 0.9, 0.95}) and Degris' Off-PAC(0.9) match the exact"
    " expected update's fixed points",
    expected="for each variant, the 95% CI over runs (BCa bootstrap ∪ t) of the mean run-average minus its analytic"
    " fixed point lies inside ±0.01 (reference §5)",
    measured={
        f"{v.replace('λ', 'lam')} CI": d.interval for v, d in zip(online_variants, online, strict=True)
    },
    decision=all_of(online),  # an inconclusive interval fails: the match was not shown
    figure="f2_bias_vs_lambda",
    min_scale="default",
)

# %%
absorbed = {r["variant"]: int(r["absorbed_at_0"] + r["absorbed_at_1"]) for _, r in corridor_table.iterrows()}
gac_online = [v for v in online_variants if v.startswith("GAC")]
claims.check(
    "corridor_no_failures_up_to_0.95",
    source="reference §3.7 / §6.6 (λ ≤ 0.95 is stable with α = 1e-3)",
    statement=f"no GAC(λ ∈ [0.5, 0.95]) run is absorbed at p < {ABSORBED} or p > {1 - ABSORBED}",
    expected="0 absorbed runs for each of λ = 0.5, 0.8, 0.9, 0.95",
    measured={v.replace("λ", "lam"): absorbed[v] for v in gac_online},
    holds=all(absorbed[v] == 0 for v in gac_online),
    n=N_RUNS,
    min_scale="default",
)
q_values = [corridor_start_value(p) for p in q_final]
at_eps_greedy = int(np.isclose(q_final, 0.05).sum() + np.isclose(q_final, 0.95).sum())
claims.check(
    "q_learning_deterministic",
    source="seed 000 (Q-learning cannot learn the optimum)",
    statement="every Q-learning run ends ε-greedy (Pr(right) ∈ {0.05, 0.95}), worth at most −44.2 from S0",
    expected="all runs at 0.05 or 0.95; max exact v(S0) ≤ −44.2 < v* = −11.66",
    measured={"runs at 0.05 / 0.95": at_eps_greedy, "best v(S0)": float(max(q_values))},
    holds=at_eps_greedy == N_RUNS and max(q_values) <= -44.2,
    n=N_RUNS,
    min_scale="default",
)


# %%
def lam_runs(lam: float) -> np.ndarray:
    return runs_of(corridor_runs, f"GAC(λ={lam:g})")


near_one = [
    PLAIN_06.decide(lam_runs(lam), target=0.6, names=(f"GAC(λ={lam:g})", "0.6")) for lam in (0.9, 0.95)
]
reproduce(
    "corridor_lambda_near_one",
    all_of(near_one),
    measured={f"lam={lam:g}": float(lam_runs(lam).mean()) for lam in (0.9, 0.95)},
    figure="f1_corridor_pr_right",
)
biased = [ABOVE_06.decide(lam_runs(lam), name=f"GAC(λ={lam:g})") for lam in (0.0, 0.5)]
reproduce(
    "corridor_strong_bias_below_0.8",
    all_of(biased),
    measured={f"lam={lam:g}": float(lam_runs(lam).mean()) for lam in (0.0, 0.5)},
    figure="f2_bias_vs_lambda",
)
offpac_runs = runs_of(corridor_runs, "Off-PAC(λ=0, GTD)")
reproduce(
    "corridor_offpac_biased", ABOVE_06.decide(offpac_runs, name="Off-PAC(λ=0)"), figure="f1_corridor_pr_right"
)
variance_partners = ("GAC(λ=0.95)", "GAC(λ=0.8)")  # declared above: the largest λ against λ = 0.8
reproduce(
    "corridor_variance_lambda",
    PLANNED["corridor_variance_lambda"][2].decide(
        *(runs_of(volatility, v) for v in variance_partners), names=variance_partners
    ),
    measured={f"volatility {v.replace('λ', 'lam')}": float(runs_of(volatility, v).mean()) for v in gac_lams},
    figure="f7_corridor_variance",
)

# %%
theta_runs = theta_run_values(theta_frame, theta_sweep.scalars)
gtd_variant, td_variant, gac_variant = theta_configs
gtd_row = theta_table.set_index("variant").loc[gtd_variant]
reproduce(
    "theta_offpac_gtd_fails",
    PLANNED["theta_offpac_gtd_fails"][2].decide(
        runs_of(theta_runs["min_pi_a1"], gtd_variant), name=gtd_variant
    ),
    measured={
        "mean min_s pi(a1|s)": float(runs_of(theta_runs["min_pi_a1"], gtd_variant).mean()),
        "mean pi(a1|s1)": float(runs_of(theta_runs["pi_a1_s1"], gtd_variant).mean()),
        "mean pi(a1|s2)": float(runs_of(theta_runs["pi_a1_s2"], gtd_variant).mean()),
        "median final w": float(gtd_row["median_final_w"]),
    },
    figure="f3_theta_two_theta",
)
reproduce(
    "theta_offpac_td_diverges",
    PLANNED["theta_offpac_td_diverges"][2].decide(
        runs_of(theta_runs["log10_abs_w"], td_variant), name=td_variant
    ),
    figure="f3_theta_two_theta",
)
policy_rule, critic_rule = PLANNED["theta_gac_succeeds"][2]
gac_parts = [
    policy_rule.decide(runs_of(theta_runs["min_pi_a1"], gac_variant), name=f"{gac_variant} min_s π(a1|s)"),
    critic_rule.decide(runs_of(theta_runs["log10_abs_w"], gac_variant), name=f"{gac_variant} log10|w|"),
]
reproduce("theta_gac_succeeds", all_of(gac_parts), figure="f3_theta_two_theta")

# %%
imani_runs = tail_means(imani_values, "v_s0", "env_steps")  # per run: exact v(s0), last 10% of snapshots
order_rule, optimum_rule = PLANNED["imani_offpac_vs_gac"][2]
gac_imani = runs_of(imani_runs, "GAC(λ=0.9)")
imani_parts = [
    order_rule.decide(gac_imani, runs_of(imani_runs, v), names=("GAC(λ=0.9)", v))
    for v in list(imani_configs)[:2]
] + [optimum_rule.decide(gac_imani, name="GAC(λ=0.9)")]
reproduce(
    "imani_offpac_vs_gac",
    all_of(imani_parts),
    measured={v.replace("λ", "lam"): float(runs_of(imani_runs, v).mean()) for v in imani_configs},
    figure="f4_imani_v_s0",
)

# %%
# the behaviour (uniform random) of a seed is the same for every variant: one variant's runs are the sample
goal_rate = mc_sweep.scalars.query("variant == 'Off-PAC'")["behaviour_goal_rate"]
reproduce(
    "mc_behaviour_rarely_reaches_goal",
    PLANNED["mc_behaviour_rarely_reaches_goal"][2].decide(goal_rate, name="behaviour goal rate"),
)
mc_runs = tail_means(mc_eval, "eval_steps_to_goal", "behaviour_episode").fillna(EVAL_CAP)  # diverged: cap
pendulum_evals = pd.concat([pendulum_sweep.table("eval"), failed_sweep.table("eval")], ignore_index=True)
pendulum_runs = tail_means(pendulum_evals, "eval_return", "behaviour_episode")
MC_LABELS = {**CONTROL_LABELS, "gac_0.9": TUNED_GAC}  # GAC(0.9) is decided at the grid's chosen step sizes
chosen_config = grid_configs[chosen]
mc_measured = {  # the seeds-0–1 step sizes' result stays visible beside the decisive one
    "mc_learns_gac_0.9": {
        "chosen alpha": chosen_config.alpha,
        "chosen beta": chosen_config.beta,
        "mean steps, chosen step sizes": float(runs_of(mc_runs, TUNED_GAC).mean()),
        "mean steps, step sizes from seeds 0-1": float(runs_of(mc_runs, OLD_GAC).mean()),
    }
}
for prefix, runs, figure, labels in (
    ("mc_learns", mc_runs, "f5_mountain_car", MC_LABELS),
    ("pendulum_stands", pendulum_runs, "f6_pendulum", CONTROL_LABELS),
):
    for tag, label in labels.items():
        if f"{prefix}_{tag}" in PLANNED:
            decision = PLANNED[f"{prefix}_{tag}"][2].decide(runs_of(runs, label), name=label)
            reproduce(f"{prefix}_{tag}", decision, measured=mc_measured.get(f"{prefix}_{tag}"), figure=figure)
nb.finish()

# %% [markdown]
# ## Discussion

# %%
said = {c.id: c for c in claims.items}


def verdict(claim_id: str) -> str:
    """The verdict of a claim with its interval, for the prose below."""
    c = said[claim_id]
    ci = f", 95% CI [{c.interval[0]:.4g}, {c.interval[1]:.4g}]" if c.interval else ""
    return f"*{c.verdict}* (n = {c.n}{ci})"


markdown(
    f"**The exact harness ({sum(said[k].verdict == 'holds' for k, *_ in EXACT)} of {len(EXACT)} checks hold).**"
    f" At λ = 1 the expected GAC update equals ∇J_b for any critic (max error {gradient_error:.1e} against"
    f" finite differences), so its fixed point on the corridor is argmax J_b = {p_one:.4f}, the deck's"
    ' "≈ 0.6". That is the optimum of the *excursion* objective (cells weighted by the behaviour\'s visits'
    f" ½, ⅓, ⅙), not of v(S0), whose argmax is 2 − √2 = {P_STAR:.4f}; 0.6 fits both. Below λ = 1 the fixed"
    f' point rises monotonically and leaves the deck\'s "≈ 0.6" (crosses 0.65) at λ = {boundary:.3f}, which'
    " rounds to the deck's 0.8 (`analytic_bias_below_0.8`, now decided over every λ, including the"
    " (0.5, 0.8) the earlier grid skipped, against the deck's own two numbers to their one decimal). The bias"
    " is linear in ε = 1 − λ (log-log slopes"
    f" {', '.join(f'{v:.3f}' for v in slopes.values())} at γ = {', '.join(f'{g:g}' for g in slopes)}) and far"
    f" below the deck's γε/(1−γ)² with constant 1 (at most {bias_ratio:.2g} of it), which is infinite, so"
    f" vacuous, at the corridor's own γ = 1. Degris' Off-PAC(λ) trace is biased even at λ = 1: {p_degris:.4f}."
)

# %%
means = {v: float(runs_of(corridor_runs, v).mean()) for v in corridor_configs}
markdown(
    f"**Corridor, online ({N_RUNS} runs per variant, seeds {SEEDS[0]}–{SEEDS[-1]}).** Run-averages of Pr(right)"
    " (last 10% of each run): "
    + ", ".join(f"{v} {m:.3f}" for v, m in means.items())
    + f". λ ≈ 1 learns ≈ 0.6: {verdict('corridor_lambda_near_one')}, one rule (±0.05, the deck's rounding)"
    f" for λ = 0.9 and 0.95 alike; λ = 0 and 0.5 stay biased: {verdict('corridor_strong_bias_below_0.8')};"
    f" Off-PAC(λ = 0) is biased: {verdict('corridor_offpac_biased')}. Against the exact expected update of the"
    f" same algorithm (±0.01): {said['corridor_online_matches_analytic'].verdict}. The deck's 'λ = 1 − ε for less"
    " variance' (F7): the within-run volatility of Pr(right) grows with λ ("
    + ", ".join(f"λ = {r['lambda']:g}: {r['volatility']:.2g}" for _, r in variance_table.iterrows())
    + f" per {CORRIDOR_TRACE_EVERY:,} steps), GAC(0.95) above GAC(0.8): {verdict('corridor_variance_lambda')};"
    " the spread across runs of the final Pr(right) (not decided) is "
    + ", ".join(f"{r['spread']:.2g}" for _, r in variance_table.iterrows())
    + " for the same λ. λ = 1 itself could not be run online (reference §3.7), so the deck's comparison with"
    " λ = 1 is tested within λ ≤ 0.95."
    f" Linear Q-learning ended"
    f" ε-greedy in {at_eps_greedy} of {N_RUNS} runs ({said['q_learning_deterministic'].verdict})."
    f"\n\n**θ→2θ ({THETA_RUNS} runs).** Off-PAC(λ = 0) with a GTD critic does not reach the optimum:"
    f" {verdict('theta_offpac_gtd_fails')}; it is pulled towards the stochastic point where its advantage"
    " estimate 1 + γw of a1 vanishes (w = −1/γ ="
    f" {-1 / 0.9:.2f}); the last-10% means are π(a1|s1) = {said['theta_offpac_gtd_fails'].measured['mean pi(a1|s1)']:.2f},"
    f" π(a1|s2) = {said['theta_offpac_gtd_fails'].measured['mean pi(a1|s2)']:.2f}, median final"
    f" w = {gtd_row['median_final_w']:.2f}. F3 shows whether the policy settles there or oscillates around it;"
    " the reference notes' plateau near (0.75, 0.90) and w ≈ −1.1 are reported, not tested (an earlier"
    " expected text named them without testing them). The deck's plain TD(0) critic"
    f" diverges: {verdict('theta_offpac_td_diverges')} (in log10 |w|); GAC(0.9) reaches the optimal policy with"
    f" a bounded critic: {verdict('theta_gac_succeeds')}."
    f"\n\n**Imani counterexample ({N_RUNS} runs).** Exact v(s0) of the target policies: "
    + ", ".join(f"{v} {runs_of(imani_runs, v).mean():.2f}" for v in imani_configs)
    + f" (optimum 2): {verdict('imani_offpac_vs_gac')}; GAC(0.9) differs from Degris' Off-PAC(0.9) only by"
    " the emphasis F of its actor trace."
)

# %%
markdown(
    f"**Mountain Car ({CONTROL_RUNS} runs per variant, seeds {CONTROL_SEEDS[0]}–{CONTROL_SEEDS[-1]}).**"
    f" Uniform-random behaviour reached the goal within 5000 steps in"
    f" {goal_rate.mean():.1%} of its episodes: {verdict('mc_behaviour_rarely_reaches_goal')}. Steps to the"
    " goal of the target policies (last 10% of evaluations, cap 1000): "
    + "; ".join(f"{v} {runs_of(mc_runs, v).mean():.0f}, {verdict(f'mc_learns_{t}')}" for t, v in MC_LABELS.items())
    + f". Off-PAC and GAC(0.5) use step sizes chosen on seeds 0–1. GAC(0.9) is decided at the cell the"
    f" declared rule picked from the {len(grid)}-cell grid on tuning seeds {TUNING_SEEDS[0]}–{TUNING_SEEDS[-1]}"
    f" (F5b): α = {chosen_config.alpha:.3g}, β = {chosen_config.beta:.3g}, tuning median {grid['median'].min():.1f}"
    f" (runner-up {runner_up['variant']}, {runner_up['median']:.1f});"
    f" {int((grid['median'] < EVAL_CAP).sum())} of {len(grid)} cells had a median below the cap and"
    f" {int(grid['diverged'].sum())} tuning runs diverged. At the step sizes from seeds 0–1 (α ="
    f" {mc_configs[OLD_GAC].alpha:g}, β = {mc_configs[OLD_GAC].beta:g}) GAC(0.9) took"
    f" {runs_of(mc_runs, OLD_GAC).mean():.0f} steps on the same evaluation seeds."
    + f"\n\n**Pendulum ({CONTROL_RUNS} runs per variant).** Return per 200 steps of the target policies"
    " (last 10% of evaluations) against the −200 of rl-zoo's solved band: "
    + "; ".join(f"{v} {runs_of(pendulum_runs, v).mean():.0f}, {verdict(f'pendulum_stands_{t}')}"
                for t, v in CONTROL_LABELS.items() if t != "gac_0.9")
    + ". The two variants that failed in the original tuning, re-run on the evaluation seeds"
    f" ({FAILED_RUNS} runs each, not claims): "
    + "; ".join(f"{v} {runs_of(pendulum_runs, v).mean():.0f}" for v in tuning_failures)
    + ". Earlier builds judged `pendulum_stands` against −400, just below the measured GAC(0.5) median; the"
    " threshold now comes from the task."
)  # fmt: skip

# %% [markdown]
# **What is not the source's.** The trace definitions, every step size, the λ grid, the discounts of θ→2θ
# and Pendulum, the Imani step sizes, the run counts and all budgets are reconstructions (reference §3.3,
# §3.7, §7); the paper the deck is probably based on (Maei 2018) could not be read beyond its abstract. The
# figures show run-medians with quartile bands and the table's last-20% averages (reference §5); the claims
# use each run's last-10% mean (`pglab.stats.final_performance`) and a 95% interval over runs (BCa bootstrap ∪ t).
