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
# (`pglab.algos.offpolicy.tabular`, equations in its docstring: `e = φ + γλρ' e`, `F = i + γλρ' F`,
# `ψ = F ∇ln π + γλρ' ψ`) are a reconstruction that makes λ = 0 exactly Off-PAC and λ = 1 exactly the
# gradient of the excursion objective J_b = Σ_s d_b(s) v(s); the step sizes are ones that worked in the
# reference notes (§3.7) and are not the paper's. Off-PAC here is Degris et al.'s algorithm with a GTD(λ)
# critic unless the label says "TD critic" (the deck's slide form). The online corridor runs are checked
# against the exact expected update of the same algorithm (`pglab.mdp`, a linear solve of the MDP, which
# needs no step sizes), and the Imani policies are scored by their exact values.

# %% tags=["parameters"]
from pglab.experiment import figure_dir, scaled

N_RUNS = scaled(smoke=4, default=30, paper=30)  # runs per corridor / Imani variant (reference §5: >= 30)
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
CONTROL_RUNS = scaled(smoke=2, default=6, paper=30)  # Mountain Car / Pendulum runs per variant
MC_EPISODES = scaled(smoke=2, default=100, paper=1_000)  # behaviour episodes (<= 5000 steps each) per run
MC_EVAL_EVERY = scaled(smoke=1, default=10, paper=100)  # deck: evaluate every 100 episodes (paper scale)
PENDULUM_EPISODES = scaled(smoke=4, default=2_000, paper=2_000)  # 200-step behaviour episodes per run
PENDULUM_EVAL_EVERY = scaled(smoke=2, default=100, paper=100)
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
import numpy as np
import pandas as pd
from IPython.display import display

from pglab.algos.offpolicy import GACConfig, OffPACConfig, QLearningConfig
from pglab.algos.offpolicy.control import figure5_configs, figure6_configs
from pglab.analysis.gac_offpolicy_000 import (
    ABSORBED,
    Panel,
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
    theta_two_theta_frame,
    theta_two_theta_summary,
)
from pglab.claims import Claims
from pglab.plots import learning_curve
from pglab.sweep import run_sweep

NOTEBOOK = "gac_offpolicy_000"
out = figure_dir(NOTEBOOK)
claims = Claims(NOTEBOOK)
P_STAR, V_STAR = corridor_optimum()  # argmax v(S0) = 2 - sqrt(2), v* = -11.657
SEEDS = list(range(N_RUNS))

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

# %%
offpac_configs = {
    "Off-PAC(λ=0, GTD)": OffPACConfig(lam=0.0, critic="gtd", **corridor_budget),
    "Off-PAC(λ=0.9, GTD)": OffPACConfig(lam=0.9, critic="gtd", **corridor_budget),
}
offpac_corridor = run_sweep(offpac_configs, SEEDS, workers=WORKERS, desc="short corridor, Off-PAC")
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
theta_sweep = run_sweep(theta_configs, list(range(THETA_RUNS)), workers=WORKERS, desc="theta -> 2 theta")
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
# documented in `pglab.algos.offpolicy.control` (a reconstruction: the deck gives none). The deck evaluates
# every 100 behaviour episodes; at default scale this notebook trains 100 episodes and evaluates every 10
# (the paper budget is 1000 episodes, every 100).

# %%
mc_configs = figure5_configs(episodes=MC_EPISODES, eval_every=MC_EVAL_EVERY)
mc_sweep = run_sweep(mc_configs, list(range(CONTROL_RUNS)), workers=WORKERS, desc="Mountain Car")
learning_curve(
    mc_sweep.table("eval"),
    out / "f5_mountain_car",
    title="seed 000 example 3 (Mountain Car): target policy learned from uniform-random behaviour\n"
    "(mean over runs, 95% bootstrap band)",
    x="behaviour_episode",
    y="eval_steps_to_goal",
    mark_best=False,
    hue_order=list(mc_configs),
    xlabel="behaviour episodes (uniform-random actions, each ≤ 5000 steps)",
    ylabel="steps to goal of the target policy (cap 1000)",
)
mc_table = mc_sweep.scalars.groupby("variant", sort=False)[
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
# `pglab.algos.offpolicy.control` (reconstruction; GAC(0.9) and γ = 0.99 did not learn there). The deck
# gives no numbers: the target policy's return per 200-step episode starts near −1150 (θ = 0) and a
# policy that swings the pendulum up and holds it scores roughly −150 to −250.

# %%
pendulum_configs = figure6_configs(episodes=PENDULUM_EPISODES, eval_every=PENDULUM_EVAL_EVERY)
pendulum_sweep = run_sweep(pendulum_configs, list(range(CONTROL_RUNS)), workers=WORKERS, desc="Pendulum")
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
pendulum_table = pendulum_sweep.scalars.groupby("variant", sort=False)[
    ["final_eval_return", "mean_eval_return", "diverged"]
].median()
display(pendulum_table.round(1))

# %% [markdown]
# ## Claims
# Exact-harness claims are checked at every scale; learning claims need the default budget.


# %%
def row(table: pd.DataFrame, variant: str) -> pd.Series:
    return table.set_index("variant").loc[variant]


claims.check(
    "gac1_exact_gradient",
    source="seed 000 (GAC converges to the optimum at λ = 1); reference §3.4 T1",
    min_scale="smoke",
    statement="the expected GAC(λ = 1) actor update equals ∇J_b for any critic (exact harness vs finite differences)",
    expected="max |update − FD gradient| < 1e-6 (γ = 1 and 0.9, 4 policies, 3 critics)",
    measured=gradient_error,
    holds=gradient_error < 1e-6,
)
p_one = float(curve.query("kind == 'gac' and `lambda` == 1.0")["pr_right"].iloc[0])
claims.check(
    "gac1_fixed_point",
    source="seed 000 (short corridor: λ ≈ 1 learns the optimum ≈ 0.6)",
    min_scale="smoke",
    statement="the stable fixed point of GAC(1) is the maximiser of J_b, Pr(right) ≈ 0.6",
    expected="0.5917 ± 1e-4",
    measured=p_one,
    holds=abs(p_one - 0.5917) < 1e-4,
)
p_degris = float(curve.query("kind == 'offpac' and `lambda` == 1.0")["pr_right"].iloc[0])
claims.check(
    "degris_trace_biased",
    source="reference §3.5 / §6.2 (Degris et al. 2012 trace, not in the deck)",
    min_scale="smoke",
    statement="Degris' Off-PAC(λ = 1) without emphasis is biased even with an exact critic: it stops at 2/3",
    expected="2/3 ± 1e-4",
    measured=p_degris,
    holds=abs(p_degris - 2 / 3) < 1e-4,
)
loss_low = curve.query("kind == 'gac' and `lambda` <= 0.5")["relative_loss"]
loss_high = curve.query("kind == 'gac' and `lambda` >= 0.8")["relative_loss"]
claims.check(
    "analytic_bias_below_0.8",
    source="seed 000 (large biased solution for λ < 0.8)",
    min_scale="smoke",
    statement="at GAC(λ)'s analytic fixed points the relative loss in v(S0) is large for λ ≤ 0.5 and small for λ ≥ 0.8",
    expected="loss ≥ 15% for every λ ≤ 0.5 (∞ where p → 1); ≤ 1.5% for every λ ≥ 0.8",
    measured={"min loss, lam <= 0.5": float(loss_low.min()), "max loss, lam >= 0.8": float(loss_high.max())},
    holds=bool(loss_low.min() >= 0.15 and loss_high.max() <= 0.015),
)
bounded = bias[bias["gamma"] < 1]
claims.check(
    "bias_linear_in_eps",
    source="seed 000 (bias of λ = 1 − ε is O(γε/(1−γ)²))",
    min_scale="smoke",
    statement="the fixed-point bias |p_λ − argmax J_b| shrinks linearly in ε, below γε/(1−γ)² (constant 1) for γ < 1",
    expected="log-log slope in [0.9, 1.1] for ε ≤ 0.05 at γ = 1, 0.99, 0.9; bias ≤ γε/(1−γ)² at γ = 0.99, 0.9",
    measured={f"slope gamma={g:g}": s for g, s in slopes.items()}
    | {"max bias / bound": float((bounded["bias"] / bounded["bound_shape"]).max())},
    holds=all(0.9 <= s <= 1.1 for s in slopes.values())
    and bool((bounded["bias"] <= bounded["bound_shape"]).all()),
)
claims.check(
    "q_learning_eps_greedy_value",
    source="seed 000 (Q-learning cannot learn the optimum); S&B Ex. 13.1",
    min_scale="smoke",
    statement="the best policy Q-learning can express on the shared feature (ε-greedy, ε = 0.1) is far worse than v*",
    expected="v(S0) = −44.2 at p = 0.95 vs v* = −11.657",
    measured={"eps-greedy 0.95": eps_greedy_values[0.95], "v*": V_STAR},
    holds=abs(eps_greedy_values[0.95] + 44.2) < 0.05 and abs(V_STAR + 11.657) < 1e-3,
)

# learning claims (default scale)
near_one = {lam: float(row(corridor_table, f"GAC(λ={lam:g})")["median_pr_right"]) for lam in (0.9, 0.95)}
claims.check(
    "corridor_lambda_near_one",
    source="seed 000 (short corridor: λ ≈ 1 still learns the optimum ≈ 0.6)",
    statement="GAC(λ ≈ 1) learns Pr(right) ≈ 0.6 from uniform-random behaviour (run-median of the last 20%)",
    expected="λ = 0.95: 0.60 ± 0.01; λ = 0.9: 0.60 ± 0.02 (analytic 0.602, 0.613)",
    measured={f"lam={lam:g}": v for lam, v in near_one.items()},
    holds=abs(near_one[0.95] - 0.6) <= 0.01 and abs(near_one[0.9] - 0.6) <= 0.02,
)
gac_rows = corridor_table[(corridor_table["kind"] == "gac") & (corridor_table["lambda"] >= 0.5)]
claims.check(
    "corridor_online_matches_analytic",
    source="reference §4.2 / §5 (tolerance ±0.01)",
    statement="online GAC(λ) run-medians match the analytic fixed points, λ ∈ {0.5, 0.8, 0.9, 0.95}",
    expected="|median − analytic| ≤ 0.01 for each λ",
    measured={f"lam={r['lambda']:g}": r["median_minus_analytic"] for _, r in gac_rows.iterrows()},
    holds=bool((gac_rows["median_minus_analytic"].abs() <= 0.01).all()),
)
absorbed = {r["variant"]: int(r["absorbed_at_0"] + r["absorbed_at_1"]) for _, r in corridor_table.iterrows()}
claims.check(
    "corridor_no_failures_up_to_0.95",
    source="reference §3.7 / §6.6 (λ ≤ 0.95 is stable with α = 1e-3)",
    statement=f"no GAC(λ ∈ [0.5, 0.95]) run is absorbed at p < {ABSORBED} or p > {1 - ABSORBED}",
    expected="0 absorbed runs for each of λ = 0.5, 0.8, 0.9, 0.95",
    measured={v.replace("λ", "lam"): absorbed[v] for v in gac_rows["variant"]},
    holds=all(absorbed[v] == 0 for v in gac_rows["variant"]),
)
loss_05 = float(row(corridor_table, "GAC(λ=0.5)")["relative_loss_at_median"])
loss_09 = float(row(corridor_table, "GAC(λ=0.9)")["relative_loss_at_median"])
to_one = float(row(corridor_table, "GAC(λ=0)")["min_final_pr_right"])
claims.check(
    "corridor_strong_bias_below_0.8",
    source="seed 000 (large biased solution for λ < 0.8)",
    statement="online GAC(λ < 0.8) ends far from the optimum in value; λ ≥ 0.9 loses almost nothing",
    expected="λ = 0: every run's final Pr(right) > 0.95 (p → 1); λ = 0.5: loss in v(S0) ≥ 15%; λ = 0.9: < 1%",
    measured={"lam=0 lowest final p": to_one, "loss lam=0.5": loss_05, "loss lam=0.9": loss_09},
    holds=to_one > 0.95 and loss_05 >= 0.15 and loss_09 < 0.01,
)
offpac0_to_one = float(row(corridor_table, "Off-PAC(λ=0, GTD)")["min_final_pr_right"])
degris_09 = float(row(corridor_table, "Off-PAC(λ=0.9, GTD)")["median_pr_right"])
claims.check(
    "corridor_offpac_biased",
    source="seed 000 (Off-PAC can have bias); reference §4.2",
    statement="Off-PAC(λ = 0) is driven to p → 1; Degris' Off-PAC(λ = 0.9) stops at its biased fixed point 0.704",
    expected="λ = 0: every run's final Pr(right) > 0.95; λ = 0.9: median 0.704 ± 0.01",
    measured={"lam=0 lowest final p": offpac0_to_one, "lam=0.9 median": degris_09},
    holds=offpac0_to_one > 0.95 and abs(degris_09 - 0.7037) <= 0.01,
)
q_values = [corridor_start_value(p) for p in q_final]
claims.check(
    "q_learning_deterministic",
    source="seed 000 (Q-learning cannot learn the optimum)",
    statement="every Q-learning run ends ε-greedy (Pr(right) ∈ {0.05, 0.95}), worth at most −44.2 from S0",
    expected="all runs at 0.05 or 0.95; max exact v(S0) ≤ −44.2 < v* = −11.66",
    measured={
        "runs at 0.05 / 0.95": int(np.isclose(q_final, 0.05).sum() + np.isclose(q_final, 0.95).sum()),
        "best v(S0)": float(max(q_values)),
    },
    holds=bool(
        np.isclose(q_final, 0.05).sum() + np.isclose(q_final, 0.95).sum() == N_RUNS and max(q_values) <= -44.2
    ),
)
gtd, td, gac = (row(theta_table, v) for v in theta_configs)
claims.check(
    "theta_offpac_gtd_fails",
    source="seed 000 (θ→2θ: Off-PAC (λ = 0) fails); reference §4.3",
    statement="Off-PAC(λ = 0) with a GTD critic stays stochastic near (0.75, 0.90), critic w near −1/γ",
    expected="no run optimal; median π(a1|s1) < 0.9 (reference: ≈ 0.75), π(a1|s2) ≈ 0.90; w ≈ −1.1",
    measured={
        "runs optimal": int(gtd["runs_optimal"]),
        "pi(a1|s1)": float(gtd["median_pi_a1_s1"]),
        "pi(a1|s2)": float(gtd["median_pi_a1_s2"]),
        "median w": float(gtd["median_final_w"]),
    },
    holds=int(gtd["runs_optimal"]) == 0 and float(gtd["median_pi_a1_s1"]) < 0.9,
)
claims.check(
    "theta_offpac_td_diverges",
    source="seed 000 (θ→2θ, the deck's TD-critic Off-PAC); reference §4.3",
    statement="with the deck's plain TD(0) critic, Off-PAC's critic diverges",
    expected="|w| > 1e6 (or non-finite) in every run",
    measured={"runs with |w| > 1e6": int(td["critic_blew_up"]), "max |w|": float(td["max_abs_final_w"])},
    holds=int(td["critic_blew_up"]) == THETA_RUNS,
)
claims.check(
    "theta_gac_succeeds",
    source="seed 000 (θ→2θ: GAC with λ ≈ 1 learns the optimum)",
    statement="GAC(λ = 0.9) reaches the optimal policy (a1 in both states) with a bounded critic",
    expected="π(a1|s) > 0.99 in both states in every run; |w| < 100",
    measured={"runs optimal": int(gac["runs_optimal"]), "max |w|": float(gac["max_abs_final_w"])},
    holds=int(gac["runs_optimal"]) == THETA_RUNS and float(gac["max_abs_final_w"]) < 100,
)
imani_v = imani_table["v_s0"]
claims.check(
    "imani_offpac_vs_gac",
    source="seed 000 (Off-PAC can be biased); Imani, Graves & White 2018",
    statement="on the Imani counterexample Off-PAC's target policy is worth 0.5-1 from s0, GAC's ≈ 2 (the optimum)",
    expected="Off-PAC(λ = 0) and Off-PAC(λ = 0.9) run-medians in [0.45, 1.05]; GAC(0.9) ≥ 1.9",
    measured={v.replace("λ", "lam"): float(imani_v[v]) for v in imani_configs},
    holds=bool(
        all(0.45 <= imani_v[v] <= 1.05 for v in list(imani_configs)[:2]) and imani_v["GAC(λ=0.9)"] >= 1.9
    ),
)
mc_goal_rate = float(mc_sweep.scalars["behaviour_goal_rate"].median())
claims.check(
    "mc_behaviour_rarely_reaches_goal",
    source="seed 000 (Mountain Car: uniform-random behaviour needs > 5000 steps); reference §4.5",
    statement="the uniform-random behaviour policy rarely reaches the goal within 5000 steps",
    expected="< 20% of behaviour episodes end at the goal before the cap (reference: 6.4 per 100)",
    measured=mc_goal_rate,
    holds=mc_goal_rate < 0.2,
)
mc_final = mc_table["final_eval_steps_to_goal"]
claims.check(
    "mc_target_policy_learns",
    source="seed 000 (Mountain Car example); reference §5 F5 (qualitative: both reach <= 200 steps)",
    statement="the target policies of Off-PAC and GAC(λ) learned from uniform-random data reach the goal fast",
    expected="run-median of the final evaluation ≤ 200 steps for each of Off-PAC, GAC(0.5), GAC(0.9)",
    measured={v.replace("λ", "lam"): float(mc_final[v]) for v in mc_configs},
    holds=bool((mc_final <= 200).all()),
)
pendulum_final = pendulum_table["final_eval_return"]
pendulum_start = float(pendulum_sweep.table("eval").query("behaviour_episode == 0")["eval_return"].median())
claims.check(
    "pendulum_stands",
    source="seed 000 (Pendulum: the goal is to make the pendulum stand; no numbers given)",
    statement="the Gaussian target policy learned from uniform torques swings the pendulum up",
    expected="run-median final return > −400 per 200 steps for Off-PAC and GAC(0.5) (θ = 0 policy ≈ −1150)",
    measured={"theta=0 policy": pendulum_start}
    | {v.replace("λ", "lam"): float(pendulum_final[v]) for v in pendulum_configs},
    holds=bool((pendulum_final > -400).all()),
)
claims.write(out)
claims

# %% [markdown]
# ## Discussion
# **Reproduced, with a reconstructed algorithm.** Every claim of the deck that can be checked on the two
# tabular examples holds for the GAC(λ) reconstruction in `pglab.algos.offpolicy.tabular`. The exact harness shows
# why: at λ = 1 the expected GAC update equals ∇J_b for any critic (to 1e-8 against finite differences),
# so its fixed point on the corridor is argmax J_b = 0.5917, the "≈ 0.6" of the deck. This is the optimum
# of the *excursion* objective (cells weighted by the behaviour's visits ½, ⅓, ⅙), not of v(S0), whose
# argmax is 2 − √2 = 0.5858; the deck does not say which one it means, and 0.6 fits both. Below λ = 1 the
# fixed point moves right and the value lost grows fast below λ ≈ 0.8 (20% of v* at λ = 0.5, p → 1 and
# v → −∞ for λ ≤ 0.3); the bias is linear in ε = 1 − λ (log-log slope 1.01 at γ = 1, 0.99 and 0.9) and
# far below the deck's O(γε/(1−γ)²) shape with constant 1, which is infinite, so vacuous, at the corridor's
# own γ = 1. Degris' Off-PAC(λ) trace (no emphasis) is biased even at λ = 1: it stops at 2/3.
#
# At default scale (30 runs × 10⁶ behaviour steps, α = 10⁻³, β = 3·10⁻⁵) we measured run-medians of
# 0.775, 0.639, 0.614 and 0.606 for λ = 0.5, 0.8, 0.9, 0.95, within 0.005 of the analytic fixed points, with
# no run absorbed at p ≈ 0 or 1; λ = 0 and Off-PAC(λ = 0) were still climbing past 0.98 towards p = 1, and
# Degris' Off-PAC(0.9) settled at 0.708 (analytic 0.704). The price of λ → 1 shows in the spread: the
# quartile range of the last-20% averages widens from 0.002 at λ = 0.5 to 0.012 at λ = 0.95, and the
# reference notes found λ = 0.99 and 1 unstable online (importance-ratio products in F and ψ), which is
# why λ = 1 is only checked with the exact harness here. Linear Q-learning on the shared feature ended
# ε-greedy at Pr(right) = 0.95 in every run, worth −44.2 against −11.66 for the best stochastic policy.
#
# On θ→2θ (γ = 0.9, our choice: the deck gives no γ), Off-PAC(λ = 0) with a GTD critic never became
# optimal: its policy did not settle but oscillated, in phase across runs, around the stochastic point
# where 1 + γw = 0 (last-20% medians π(a1|s1) = 0.74, π(a1|s2) = 0.86, w ≈ −1.3 against −1/γ = −1.11;
# the reference notes report a plateau near (0.75, 0.90)). With the deck's plain TD(0) critic, w grew
# geometrically (|w| ≈ 10²⁵ after 5·10⁵ steps) while the actor happened to saturate on a1: "Off-PAC fails"
# means a biased policy with the GTD critic and a divergent critic with the TD one. GAC(0.9) reached
# π(a1|s) > 0.99 in both states in every run with w ≈ 9 (true V = 10). On the Imani counterexample,
# Off-PAC(λ = 0) ended at v(s0) = 0.50 (the aliased TD critic gives s0 no signal) and Off-PAC(λ = 0.9) at
# 0.99 (a1 everywhere, the answer of the emphasis-free gradient), GAC(0.9) at 1.99 of the optimal 2; this is
# the emphasis term at work, since Degris' λ alone does not fix it.
#
# **Mountain Car and Pendulum** use the step sizes of the short sweeps documented in
# `pglab.algos.offpolicy.control` and a reduced budget at default scale (100 Mountain Car episodes instead of
# 1000). Uniform-random behaviour reached the goal within 5000 steps in 6.5% of its episodes (reference:
# 6.4 per 100). From that data Off-PAC and GAC(0.5) learned target policies that reach the goal in about
# 100–110 steps, but GAC(0.9) did not: after a first dip its target policy never reached the goal within the
# 1000-step evaluation cap, so the qualitative "both learn" claim is not reproduced for λ = 0.9 at this budget
# and these step sizes. On Pendulum (γ = 0.9, our choice) the Gaussian target policy improved from about
# −1270 to −181 (Off-PAC) and −388 (GAC(0.5)) per 200 steps. The deck shows these two examples without
# numbers, so they are qualitative checks; GAC shows no advantage over Off-PAC on them here.
#
# **What is not the source's.** The trace definitions, every step size, the λ grid, the discounts of θ→2θ
# and Pendulum, the Imani step sizes, the run counts and all budgets are reconstructions (reference §3.3,
# §3.7, §7); the paper the deck is probably based on (Maei 2018) could not be read beyond its abstract.
