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
# # Model-free continuous control: NAF, DPG/DDPG, SVG(0), TRPO and Q-Prop
# Source: seed 003 (a survey lecture, "Model-free Continuous Control RL": Gaussian policies, NAF, policy
# gradients, value gradients (DPG, SVG), TRPO, A3C, Q-Prop), with the original papers for details: Gu et al.
# 2016 (NAF), Silver et al. 2014 and Lillicrap et al. 2016 (DPG, DDPG), Heess et al. 2015 (SVG), Schulman et
# al. 2015 (TRPO), Gu et al. 2017 (Q-Prop); hyperparameters from Stable-Baselines3, sb3-contrib and
# rl-baselines3-zoo where the lecture is silent.
#
# The lecture makes two kinds of statements. Some are equations (NAF's greedy action is μ(s); the DPG is a
# limit of the stochastic policy gradient; the reparameterised value gradient is an unbiased low-variance
# estimate; Q-Prop's control variate leaves the gradient unbiased and reduces its variance); they are checked
# exactly or by Monte Carlo at every scale. The others are qualitative ("value gradients are off-policy and
# sample-efficient", "Q-Prop is more sample-efficient than TRPO"); they are checked by learning runs on
# Pendulum-v1 with pglab's own DDPG, SVG(0), NAF, TRPO and Q-Prop and with Stable-Baselines3's DDPG as an
# external reference. The lecture's MuJoCo robots are far outside a 2-core CPU budget.

# %% tags=["parameters"]
from pglab.experiment import scaled

SEEDS = scaled(smoke=1, default=3, paper=5)  # independent training runs per method (seeds 0, 1, ...)
MATCH_SEEDS = scaled(smoke=1, default=5, paper=10)  # runs of pglab DDPG and SB3 DDPG for their equivalence
OFF_STEPS = scaled(smoke=600, default=10_000, paper=20_000)  # env steps per DDPG/SVG(0)/NAF run (zoo: 20k)
OFF_WARMUP = scaled(smoke=300, default=1_000, paper=10_000)  # uniform-random steps first (zoo: 10k)
OFF_NET = scaled(smoke=(16, 16), default=(64, 64), paper=(400, 300))  # hidden widths (zoo: 400-300)
OFF_BATCH = scaled(smoke=32, default=64, paper=256)  # replay minibatch (SB3 default 256)
OFF_EVAL_EVERY = scaled(smoke=300, default=1_000, paper=1_000)  # env steps between evaluations
TRPO_STEPS = scaled(smoke=2_048, default=100_000, paper=200_000)  # env steps per TRPO/Q-Prop run (zoo: 100k)
TRPO_BATCH = scaled(smoke=512, default=2_048, paper=2_048)  # env steps per policy update (zoo: 2 x 1024)
TRPO_EVAL_EVERY = scaled(smoke=1_024, default=4_096, paper=4_096)
QPROP_RATIO = scaled(smoke=0.25, default=0.25, paper=1.0)  # critic steps per env step (rllab++: 1)
QPROP_WARMUP = scaled(smoke=512, default=10_000, paper=10_000)  # transitions before the critic trains
EVAL_EPISODES = scaled(smoke=2, default=10, paper=20)  # deterministic episodes per evaluation
BANDIT_SAMPLES = scaled(smoke=100_000, default=1_000_000, paper=4_000_000)  # Monte Carlo samples per sigma
QPROP_BATCHES = scaled(smoke=100, default=400, paper=2_000)  # gradient estimates per eta on the bandit
BIAS_SIGMAS = (1.0, 0.5, 0.3, 0.1)  # policy standard deviations of the critic-bias study (section 6)
BIAS_SEEDS = scaled(
    smoke=3, default=20, paper=50
)  # independent seeds of the whole fit-and-estimate procedure
BIAS_REPLICATIONS = scaled(
    smoke=5, default=50, paper=200
)  # critic fits + gradient batches per seed and sigma
CRITIC_FIT_SAMPLES = 1_000  # on-policy (s, a, r) samples each critic is fitted on (this notebook's choice)
GRADIENT_BATCH = 1_000  # fresh samples each gradient estimate averages (this notebook's choice)
NAF_NETWORKS = scaled(smoke=3, default=10, paper=30)  # random NAF networks for the greedy-action check
THRESHOLD = -200.0  # Pendulum-v1 "solved": the upper end of rl-zoo's -150 ... -200 band (reference §2.1)
WORKERS = scaled(smoke=1, default=None, paper=None)  # training processes (None: PGLAB_WORKERS or all cores)

# %%
import time
from dataclasses import asdict

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns
import torch

from pglab.algos.ddpg import DDPGConfig, SB3DDPGConfig, SVG0Config
from pglab.algos.naf import NAFConfig, NAFNetwork, greedy_action_check
from pglab.algos.trpo import (
    GaussianPolicy,
    QPropConfig,
    QuadraticBandit,
    TRPOConfig,
    bandit_exact_gradient,
    bandit_gradient_samples,
)
from pglab.analysis.continuous_control_003 import (
    censored_steps,
    cosine_bandit,
    full_step_share,
    per_run_mean,
    steps_to_threshold,
)
from pglab.notebook import markdown, start_notebook
from pglab.plots import bar_chart, learning_curve, line_plot, save, use_style
from pglab.stats import Equivalence, Ordering, Threshold, all_of, runs_of
from pglab.sweep import run_sweep

nb = start_notebook("continuous_control_003")
out, claims = nb.out, nb.claims
notebook_start = time.perf_counter()


# %%
def recent(n: int) -> pd.DataFrame:
    """The last ``n`` claims checked, for display right after the measurement they use."""
    return claims.frame().tail(n)[["id", "measured", "verdict"]]


def verdict(claim_id: str) -> str:
    """A recorded claim's verdict with its n and interval, for prose."""
    c = next(c for c in claims.items if c.id == claim_id)
    ci = f", 95% CI [{c.interval[0]:.4g}, {c.interval[1]:.4g}]" if c.interval else ""
    return f"*{c.verdict}* (n = {c.n}{ci})"


def reached_label(steps: float) -> float | str:
    """A median number of env steps for the claims table; +inf (not reached by half the runs) as text."""
    return float(steps) if np.isfinite(steps) else "not reached"


# %% [markdown]
# ## The learning claims, declared before any run
# The equations of the lecture are `check`s, decided where they are measured. The learning statements are
# reproductions decided by a rule of `pglab.stats` over runs (95% interval: BCa bootstrap ∪ t), declared here.
# Per-run summaries: env steps until an evaluation reaches −200 (runs that never do count as the largest
# budget, 100k steps, so no arm gains from a short budget), the mean evaluation return over the run (area
# under the curve) and, for Q-Prop's critic, the mean correlation of Ā with Â over a run's updates. No
# hyperparameter was tuned here (rl-zoo / rllab++ settings); the runs use seeds 0, 1, ...

# %%
FEWER_STEPS = Ordering(higher_is_better=False, statistic="median")
PLANNED = {  # id: (source, statement, rule)
    "off_policy_sample_efficient": (
        "seed 003 slide 35 ('off-policy ... high sample efficiency')",
        "off-policy value-gradient methods (DDPG, SVG(0), NAF) reach −200 on Pendulum-v1 in fewer env steps than TRPO",
        FEWER_STEPS,
    ),
    "naf_vs_ddpg": (
        "Gu et al. 2016 (NAF) abstract; reference §2.3",
        "NAF learns faster than DDPG (the NAF paper reports it better on most robotic tasks)",
        FEWER_STEPS,
    ),
    "qprop_beats_trpo": (
        "seed 003 slide 42; Gu et al. 2017 abstract ('substantial gains in sample efficiency')",
        "conservative Q-Prop is more sample-efficient than TRPO (here: Pendulum-v1, mean evaluation return over the run)",
        Ordering(paired=True),  # same seed, same env stream: Q-Prop is TRPO exactly until its critic trains
    ),
    "qprop_variance_in_runs": (
        "seed 003 slide 47",
        "with a learned critic on Pendulum-v1 the control variate carries information: Ā correlates with Â"
        " more than a shuffled (uninformative) critic would",
        Threshold(0.0, "the correlation of a shuffled critic's Ā with Â: 0 by symmetry"),
    ),
}
#: pglab DDPG vs SB3 DDPG is a check ("pglab's X learns like library Y"), decided by an interval.
MATCH = Equivalence(
    25.0,
    "the smallest gap rl-zoo's Pendulum-v1 table resolves between methods: DDPG −152 vs PPO −172 / TRPO −175",
)


def reproduce(claim_id: str, decision, measured=None, figure: str | None = None):
    """Record the planned claim ``claim_id`` with the decision of its declared rule."""
    source, statement, _ = PLANNED[claim_id]
    return claims.reproduction(
        claim_id, source=source, statement=statement, decision=decision, measured=measured, figure=figure
    )


# %% [markdown]
# The bias claims of section 6 (seed 003 slides 25, 27, 35), declared before it computes anything. The critics
# are fitted by least squares on the one-step cosine bandit of section 2; the claims' misspecified critic is
# the family "linear in a" (Q_w = w0 + w1 s + w2 s² + w3 a), the control is Sutton et al.'s compatible critic.
# Each seed repeats the whole procedure (fit, then estimate on fresh samples) `BIAS_REPLICATIONS` times; a
# claim holds at every σ of `BIAS_SIGMAS`. The seed gives no number for "biased", so a relative bias of 10% of
# |∇J| is this project's threshold for *materially* biased (and the margin of "unbiased").

# %%
BIAS_CRITIC = "linear in a"  # the misspecified critic of the bias claims
VARIANCE_FAMILIES = ("linear in a", "quadratic", "compatible")  # the critics of the two variance claims
MATERIAL_BIAS = 0.10
MATERIAL_SOURCE = "this project's threshold for a material bias: 10% of |∇J| (seed 003 states no number)"

# %%
PLANNED |= {
    "actor_critic_biased": (
        "seed 003 slide 27 ('reduce variance, but biased estimate')",
        "actor-critic with a misspecified least-squares critic (linear in a) is materially biased:"
        " per seed |mean estimate / ∇J − 1| above 10%, at every σ",
        Threshold(MATERIAL_BIAS, MATERIAL_SOURCE),
    ),
    "value_gradient_biased": (
        "seed 003 slide 35 ('biased estimate – it depends on function approximation of Q')",
        "the value gradient ∇_a Q_w ∂a/∂θ with the same critic is materially biased, at every σ",
        Threshold(MATERIAL_BIAS, MATERIAL_SOURCE),
    ),
    "compatible_critic_unbiased": (
        "Sutton et al. 2000 Thm. 2 (compatible function approximation)",
        "a compatible critic Q_w = w ∇θ log π fitted by least squares removes the bias: the actor-critic and"
        " value-gradient means lie within 10% of ∇J, at every σ",
        Equivalence(MATERIAL_BIAS, MATERIAL_SOURCE, relative=True),
    ),
    "off_policy_value_gradient_biased": (
        "seed 003 slide 35 ('biased estimate – it depends on function approximation of Q'; 'off-policy')",
        "the value gradient with the quadratic critic fitted off-policy (on a ~ N(0, 1), as from a replay"
        " buffer of exploratory actions) is materially biased, at every σ",
        Threshold(MATERIAL_BIAS, MATERIAL_SOURCE),
    ),
    "fitted_value_gradient_low_variance": (
        "seed 003 slide 35 ('low-variance estimate') against slide 25 ('high-variance')",
        "with a fitted critic of each on-policy family, the value gradient's per-sample std is below"
        " REINFORCE's (paired by seed), at every σ",
        Ordering(higher_is_better=False, paired=True),
    ),
    "value_gradient_less_stable": (
        "seed 003 slide 35 ('less stable') against slide 25 ('stable')",
        "the value-gradient estimate (a fitted critic of each on-policy family, then a batch) spreads more across"
        " independent replications than REINFORCE's estimate from the same batch size (paired by seed), at every σ",
        Ordering(higher_is_better=True, paired=True),
    ),
}


# %% [markdown]
# The A3C claims of section 7 (seed 003 slide 40: asynchronous actor-learners, Mnih et al. 2016), declared before
# any run, the same three on CartPole-v1 and on the continuous cart-pole `pglab/ContinuousCartPole-v0` (seeds
# 001/002's env: CartPole's physics and +1 reward with a force in [−1, 1] N, so a Gaussian policy), built by
# one function (`pglab.analysis.continuous_control_003.a3c_claims`). **The return bar** on both is CartPole-v0's
# `reward_threshold`, 195 (Gymnasium's registry: the classic "solved" bar of the cart-pole task). The envs' own
# 475 (CartPole-v1's; pglab's registration of the continuous cart-pole copies it) is out of these budgets (earlier
# CartPole trials at 40k steps and this section's probes of the continuous cart-pole at
# 30-50k steps, on tuning seeds 10,000-10,001 only, stayed below it on average). "Learns" is a mean test return
# above the bar; "faster" is the wall-clock to the first episode at which the mean of the last `A3C_WINDOW`
# training episodes reaches it (a run that never gets there is censored at its own training time); "like A2C"
# is the final training return (mean of the last 10% of episodes, `pglab.stats.final_performance`) within
# ±10% of the episode cap (500 steps, so ±50) of SB3's A2C, the project's tolerance (`PGLAB_MARGIN` of
# ppo_vs_sac_002). **This machine has 2 cores** (shared with other jobs, so each run records the 1-minute load
# average at its start); the A3C runs train one at a time, so a 2-worker run has both cores to itself as far as
# this notebook goes. A wall-clock comparison on a busy machine measures the load, so the timing claim is
# decided only if the median 1-minute load average at the runs' start is at most the number of cores;
# otherwise it is inconclusive.

# %%
import os

import gymnasium as gym

from pglab.analysis.continuous_control_003 import a3c_claims

A3C_SEEDS = scaled(smoke=2, default=10, paper=20)  # runs per arm (seeds 0, 1, ...), on each env
A3C_STEPS = {  # env steps per run, summed over workers
    "CartPole-v1": scaled(smoke=1_000, default=40_000, paper=100_000),
    "pglab/ContinuousCartPole-v0": scaled(smoke=1_000, default=50_000, paper=100_000),  # budget from probes
}
A3C_TEST_EPISODES = scaled(smoke=2, default=20, paper=100)  # deterministic test episodes per run
A3C_TUNING_SEEDS = scaled(smoke=[10_000], default=[10_000, 10_001], paper=[10_000, 10_001])
A3C_WINDOW = 10  # training episodes in the moving average of the wall-clock claim
CARTPOLE_BAR = gym.spec("CartPole-v0").reward_threshold  # 195: Gymnasium's "solved" bar for CartPole
A3C_SUFFIX = {"CartPole-v1": "", "pglab/ContinuousCartPole-v0": "_continuous_cartpole"}  # claim/figure ids
CORES = os.cpu_count()  # wall-clock is compared only if the runs found the machine free (see the claim)

# %%
for env_id, suffix in A3C_SUFFIX.items():
    PLANNED |= a3c_claims(
        env_id,
        CARTPOLE_BAR,
        f"CartPole-v0's reward_threshold (Gymnasium); {env_id}'s {gym.spec(env_id).reward_threshold:g} is out of this budget",
        0.1 * gym.spec(env_id).max_episode_steps,
        f"±10% of {env_id}'s 500-step maximum return (the project's tolerance, as in ppo_vs_sac_002)",
        A3C_WINDOW,
        suffix,
    )


# %% [markdown]
# ## 1. NAF: a Q-function whose maximum over actions is known (slide 18)
# Q-learning needs max_a Q(s, a), which is hard to compute when actions are continuous. NAF restricts the
# advantage to a concave quadratic,
#
# Q(s, a) = V(s) + A(s, a),  A(s, a) = −½ (a − μ(s))ᵀ P(s) (a − μ(s)),  P(s) = L(s) L(s)ᵀ,
#
# with L lower-triangular and a positive (exp) diagonal, so P is positive definite, A ≤ 0, and
# **max_a Q(s, a) = V(s), attained at a = μ(s)**: the target r + γ max Q(s′, ·) is r + γ V(s′), and μ is the
# greedy policy. We check this on randomly initialised NAF networks (1-D actions) against a 4001-point grid of
# the action box: an exact identity leaves an argmax error of at most half a grid step (2.5e-4).

# %%
rng = np.random.default_rng(0)
naf_checks = []
for k in range(NAF_NETWORKS):
    torch.manual_seed(k)
    net = NAFNetwork(obs_dim=3, act_dim=1, hidden_sizes=(64, 64))
    naf_checks.append(greedy_action_check(net, 50, rng, grid_points=4_001).assign(network=k))
naf_checks = pd.concat(naf_checks, ignore_index=True)
print(naf_checks[["min_eig_P", "argmax_error", "abs_Q_mu_minus_V"]].describe().loc[["min", "max"]])
claims.check(
    "naf_greedy_action",
    source="seed 003 slide 18; Gu et al. 2016",
    min_scale="smoke",
    statement="NAF's P(s) is positive definite, its greedy action argmax_a Q(s, a) is mu(s) and max_a Q = V(s)",
    expected="min eigenvalue > 0; grid argmax within half a grid step (2.5e-4) of mu; |Q(s, mu) - V| < 1e-9",
    measured={
        "min_eig_P": naf_checks["min_eig_P"].min(),
        "max_argmax_error": naf_checks["argmax_error"].max(),
        "max_abs_Q_mu_minus_V": naf_checks["abs_Q_mu_minus_V"].max(),
    },
    holds=bool(
        (naf_checks["min_eig_P"] > 0).all()
        and naf_checks["argmax_error"].max() <= 2.5e-4 + 1e-12
        and naf_checks["abs_Q_mu_minus_V"].max() < 1e-9
    ),
)
recent(1)

# %% [markdown]
# ## 2. Value gradients: DPG and SVG(0) (slides 33-35)
# With a critic Q, the policy can follow the critic's action gradient instead of weighting log-likelihoods by
# returns:
#
# DPG: ∇_θ J = E_s[ ∇_θ μ_θ(s) ∇_a Q(s, a)|_{a=μ_θ(s)} ],
# SVG(0): ∇_θ J = E_{s,ε}[ ∇_a Q(s, a)|_{a=μ(s)+σ(s)ε} ∇_θ(μ_θ(s) + σ_θ(s) ε) ],  ε ~ N(0, I).
#
# Three checks on a one-step bandit with a closed form, r(s, a) = −(a − ks)² + c cos a and a ~ N(θs, σ²):
# (i) the stochastic policy gradient tends to the DPG as σ → 0 (Silver et al. 2014) — here the gap is
# c(1 − e^{−σ²/2}) E[s sin θs] = O(σ²); (ii) the likelihood-ratio estimator ∇log π · r and the
# reparameterised (SVG) estimator ∇_a r · ∂a/∂θ estimate the same gradient; (iii) the value gradient is the
# low-variance one (slide 35), and the likelihood ratio's variance explodes as σ → 0.

# %%
sigmas = np.array([1.0, 0.5, 0.3, 0.1, 0.03, 0.01])
bandit = cosine_bandit(sigmas, n_samples=BANDIT_SAMPLES)
print(
    bandit[
        [
            "sigma",
            "stochastic_pg",
            "dpg",
            "gap",
            "lr_mean",
            "lr_se",
            "reparam_mean",
            "reparam_se",
            "lr_sample_std",
            "reparam_sample_std",
        ]
    ].to_string(index=False, float_format=lambda v: f"{v:.4g}")
)

# %%
line_plot(
    bandit,
    out / "dpg_limit_gap",
    title="seed 003 slide 33: the stochastic PG tends to the DPG as σ → 0",
    x="sigma",
    y="gap",
    xlabel="policy standard deviation σ",
    ylabel="|∇J(σ) − DPG| (exact)",
    logx=True,
    logy=True,
)
estimator_std = pd.concat(
    [
        pd.DataFrame(
            {
                "sigma": bandit["sigma"],
                "per-sample std": bandit["lr_sample_std"],
                "estimator": "likelihood ratio ∇log π · r",
            }
        ),
        pd.DataFrame(
            {
                "sigma": bandit["sigma"],
                "per-sample std": bandit["reparam_sample_std"],
                "estimator": "reparameterised ∇_a r · ∂a/∂θ (SVG)",
            }
        ),
    ]
)

# %%
line_plot(
    estimator_std,
    out / "value_gradient_variance",
    title="seed 003 slide 35: value gradients are low-variance (bandit, per-sample std)",
    x="sigma",
    y="per-sample std",
    hue="estimator",
    xlabel="policy standard deviation σ",
    ylabel="std of one gradient sample",
    logx=True,
    logy=True,
)

# %%
slope = np.polyfit(np.log(bandit["sigma"][1:]), np.log(bandit["gap"][1:]), 1)[0]
claims.check(
    "dpg_is_sigma_limit",
    source="seed 003 slide 33; Silver et al. 2014 Thm. 2",
    min_scale="smoke",
    statement="the DPG is the sigma -> 0 limit of the stochastic policy gradient",
    expected="gap shrinks monotonically, ~ sigma^2 (log-log slope 2 +- 0.1), < 1e-4 |DPG| at sigma = 0.01",
    measured={"slope": slope, "relative_gap_at_0.01": bandit["gap"].iloc[-1] / abs(bandit["dpg"].iloc[0])},
    holds=bool(
        np.all(np.diff(bandit["gap"]) < 0)
        and abs(slope - 2) < 0.1
        and bandit["gap"].iloc[-1] < 1e-4 * abs(bandit["dpg"].iloc[0])
    ),
)
z_lr = ((bandit["lr_mean"] - bandit["stochastic_pg"]) / bandit["lr_se"]).abs()
z_rep = ((bandit["reparam_mean"] - bandit["stochastic_pg"]) / bandit["reparam_se"]).abs()
claims.check(
    "svg_equals_likelihood_ratio",
    source="seed 003 slide 33 (SVG); Heess et al. 2015",
    min_scale="smoke",
    statement="the reparameterised (SVG) and likelihood-ratio estimators are unbiased for the same gradient",
    expected="both Monte Carlo means within 4.5 standard errors of the closed form, at every sigma",
    measured={"max_z_lr": z_lr.max(), "max_z_reparam": z_rep.max()},
    holds=bool(z_lr.max() < 4.5 and z_rep.max() < 4.5),
)
ratio = bandit["lr_sample_std"] / bandit["reparam_sample_std"]
claims.check(
    "value_gradient_low_variance",
    source="seed 003 slide 35",
    min_scale="smoke",
    statement="value gradients are low-variance estimates (compared with likelihood-ratio policy gradients)",
    expected="per-sample std ratio LR / reparameterised > 1 at every sigma, growing ~ 1/sigma",
    measured={f"sigma={s:g}": r for s, r in zip(bandit["sigma"], ratio, strict=True)},
    holds=bool((ratio > 1).all() and np.all(np.diff(ratio) > 0)),
)
recent(3)

# %% [markdown]
# ## 3. Learning Pendulum-v1 with off-policy value-gradient methods
# pglab's DDPG is Stable-Baselines3's `DDPG` step for step (a unit test replays one SB3 update); SVG(0) is the
# same code with a reparameterised tanh-Gaussian actor (SB3 SAC's actor without the entropy term, exploring with
# its own noise); NAF runs on the same replay loop. All share the rl-zoo Pendulum-v1 hyperparameters (γ = 0.98,
# τ = 0.005, Adam 1e-3, Gaussian noise 0.1 in the scaled action box) except for the budget-bound ones, which
# the parameters cell sets per scale (network widths, minibatch, warm-up and total steps; the paper scale uses
# the zoo's). SB3's DDPG runs at exactly the same hyperparameters. Every 1000 steps the deterministic policy is
# evaluated for `EVAL_EPISODES` episodes from fixed start states.
#
# The on-policy baselines, TRPO and Q-Prop, use sb3-contrib's TRPO defaults with the zoo's Pendulum settings
# (γ = 0.9, 2048 steps per update, 15 critic epochs; the zoo's gSDE exploration is not implemented) and
# Q-Prop the authors' critic settings (rllab++) except `critic_updates_ratio` at default scale (see the
# parameters cell; the authors use one critic step per env step).

# %%
off_common = dict(
    total_timesteps=OFF_STEPS,
    learning_starts=OFF_WARMUP,
    hidden_sizes=OFF_NET,
    batch_size=OFF_BATCH,
    eval_every=OFF_EVAL_EVERY,
    eval_episodes=EVAL_EPISODES,
)
trpo_common = dict(
    total_timesteps=TRPO_STEPS, n_steps=TRPO_BATCH, eval_every=TRPO_EVAL_EVERY, eval_episodes=EVAL_EPISODES
)
ddpg = DDPGConfig(**off_common)
variants = {  # the longest runs first, so the two workers finish together
    "Q-Prop": QPropConfig(
        **trpo_common,
        eta="conservative",
        critic_updates_ratio=QPROP_RATIO,
        critic_learning_starts=QPROP_WARMUP,
    ),
    "TRPO": TRPOConfig(**trpo_common),
    "SB3 DDPG": SB3DDPGConfig(**asdict(ddpg)),
    "SVG(0)": SVG0Config(**off_common),
    "DDPG": ddpg,
    "NAF": NAFConfig(**off_common),
}
sweep = run_sweep(variants, seeds=range(SEEDS), workers=WORKERS, desc="continuous control")
nb.record_runs("Pendulum-v1, every method", sweep)
# pglab DDPG vs SB3 DDPG on more seeds (the first SEEDS come from the store)
pair = {name: variants[name] for name in ("SB3 DDPG", "DDPG")}
match_sweep = run_sweep(pair, seeds=range(MATCH_SEEDS), workers=WORKERS, desc="DDPG vs SB3")
nb.record_runs("Pendulum-v1, pglab DDPG vs SB3 DDPG", match_sweep)
evals = sweep.table("eval")
scalars = sweep.scalars
print(f"trained {sweep.trained} runs now, {len(sweep.runs) - sweep.trained} from the store")
print(
    scalars.groupby("variant")[["final_eval_return", "best_eval_return", "train_wall_s", "s_per_env_step"]]
    .mean()
    .round(4)
    .to_string()
)

# %%
METHODS = ["DDPG", "SB3 DDPG", "SVG(0)", "NAF", "TRPO", "Q-Prop"]  # one order (and colour) in every figure
off_policy = METHODS[:4]


def eval_curves(df: pd.DataFrame, name: str, title: str, order: list[str], symlog: bool = False) -> None:
    """Mean evaluation return per method (95% bootstrap band over seeds) with the threshold as a dotted line."""
    use_style()
    fig, ax = plt.subplots(figsize=(8, 4.8))
    learning_curve(
        df,
        None,
        title=title,
        x="env_steps",
        y="eval_return",
        hue_order=order,
        mark_best=False,
        xlabel="environment steps" + (" (linear to 1000, then log)" if symlog else ""),
        ylabel=f"mean return of {EVAL_EPISODES} evaluation episodes",
        ax=ax,
    )
    ax.axhline(THRESHOLD, ls=":", color="black", lw=1.2, label=f"threshold {THRESHOLD:g}")
    if symlog:
        ax.set_xscale("symlog", linthresh=1_000, linscale=0.5)
        ticks = [t for t in (0, 1_000, 10_000, 100_000, 1_000_000) if t <= df["env_steps"].max()]
        ax.set_xticks(ticks, [f"{t:,}" for t in ticks])
        ax.set_xlim(0, df["env_steps"].max())
    ax.legend(fontsize="small", loc="lower right" if not symlog else "upper left")
    save(fig, out / name, df)
    plt.close(fig)


# %%
eval_curves(
    evals[evals["variant"].isin(off_policy)],
    "pendulum_off_policy",
    "seed 003 slides 18, 33: off-policy methods on Pendulum-v1 (deterministic evaluations)",
    off_policy,
)
eval_curves(
    evals,
    "pendulum_all_methods",
    "seed 003: value-gradient vs on-policy methods on Pendulum-v1",
    METHODS,
    symlog=True,
)

# %% [markdown]
# Samples to threshold: the first evaluation at or above −200. The bars show runs that never get there at
# their own budget (a lower bound) and say how many reached it; the claims count them at the largest budget
# of all arms (100k steps), so a short budget earns no arm a smaller number.

# %%
reach = steps_to_threshold(evals, THRESHOLD)
# the median over seeds with never-reached runs as +inf: finite only if at least half of the runs reached it
reach_summary = (
    reach.assign(steps_inf=reach["steps"].fillna(np.inf))
    .groupby("variant", sort=False)
    .agg(
        median_steps=("steps_inf", "median"),
        reached=("reached", "sum"),
        runs=("reached", "size"),
        budget=("budget", "max"),
    )
)
print(reach_summary.to_string())
counts = reach.groupby("variant")["reached"].agg(["sum", "size"])
bar_label = {v: f"{v}\n{counts.loc[v, 'sum']}/{counts.loc[v, 'size']} reached" for v in METHODS}
bar_chart(
    reach.assign(method=reach["variant"].map(bar_label)),
    out / "steps_to_threshold",
    title=f"seed 003: env steps to an evaluation return of {THRESHOLD:g} on Pendulum-v1",
    x="method",
    y="steps_or_budget",
    ylabel="env steps (log; runs never reaching it: their budget)",
    order=[bar_label[v] for v in METHODS],
    log=True,
)

# %%
match_final = match_sweep.scalars.set_index(["variant", "seed"])["final_eval_return"]
match = MATCH.decide(
    runs_of(match_final, "DDPG"), b=runs_of(match_final, "SB3 DDPG"), names=("DDPG", "SB3 DDPG")
)
claims.check(
    "ddpg_matches_sb3",
    source="SB3 DDPG (reference §1.6); rl-zoo Pendulum-v1 table (margin)",
    min_scale="default",
    statement="pglab's DDPG learns Pendulum-v1 like Stable-Baselines3's DDPG at identical hyperparameters",
    expected="the whole 95% CI of the difference inside the margin (an interval that cannot show it: fails)",
    measured={
        "pglab": float(runs_of(match_final, "DDPG").mean()),
        "sb3": float(runs_of(match_final, "SB3 DDPG").mean()),
        "diff": match.estimate,
        "interval verdict": match.verdict,
    },
    decision=match,
    figure="pendulum_off_policy",
)
steps = censored_steps(reach, budget=float(reach["budget"].max()))
efficient = [
    FEWER_STEPS.decide(runs_of(steps, m), runs_of(steps, "TRPO"), names=(m, "TRPO"))
    for m in ("DDPG", "SVG(0)", "NAF")
]
reproduce(
    "off_policy_sample_efficient",
    all_of(efficient),
    measured={k: reached_label(v) for k, v in reach_summary["median_steps"].items()},
    figure="steps_to_threshold",
)
reproduce(
    "naf_vs_ddpg",
    FEWER_STEPS.decide(runs_of(steps, "NAF"), runs_of(steps, "DDPG"), names=("NAF", "DDPG")),
    measured={k: reached_label(reach_summary["median_steps"][k]) for k in ("NAF", "DDPG")},
    figure="steps_to_threshold",
)
recent(3)


# %% [markdown]
# ## 4. TRPO: a KL trust region solved with conjugate gradients (slides 37-39)
# TRPO maximises L(θ) = E_old[π_θ(a|s)/π_old(a|s) · A(s, a)] subject to E_s KL(π_old ‖ π_θ) ≤ δ. With a
# linear model of L (gradient g) and a quadratic model of the KL (Hessian F, the Fisher matrix) the step is
# θ − θ_old ∝ F⁻¹g, the natural gradient: conjugate gradient finds it from Fisher-vector products
# Fv = ∇(∇KL · v) (double backprop), it is scaled to the boundary, β = √(2δ / xᵀFx), and a backtracking
# line search keeps the exact KL ≤ δ with an improved surrogate (else the update is rejected). The unit tests
# check CG against `numpy.linalg.solve`, the Fisher-vector product against an explicit Fisher matrix, and the
# line search against closed-form KLs; here are the same quantities in the Pendulum runs (δ = 0.01).
# Accepted steps stay inside the region by construction (a trial with KL > δ is rejected), so
# `trpo_trust_region` is a `check` of the line search, not a reproduction. What could fail is the quadratic
# model: the share of updates whose *full* natural-gradient step (step fraction 1) was accepted shows how well
# xᵀFx predicts the true KL at the boundary (it is reported, not claimed: the lecture states no number).

# %%
updates = sweep.table("updates")
delta = TRPOConfig().target_kl
print(
    updates.groupby("variant")[["kl", "step_fraction", "accepted", "cg_residual"]]
    .describe()
    .loc[:, (slice(None), ["min", "50%", "max"])]
    .round(4)
    .to_string()
)
accepted = updates[updates["accepted"] == 1.0]
first_step = full_step_share(updates)
claims.check(
    "trpo_trust_region",
    source="seed 003 slides 37-39",
    min_scale="smoke",
    statement="pglab's line search keeps every accepted TRPO/Q-Prop update inside the trust region"
    " (a check of the code: it rejects any trial with KL > delta)",
    expected=f"max KL / delta <= 1 over all accepted updates (delta = {delta})",
    measured={
        "max_kl_over_delta": accepted["kl"].max() / delta,
        "median_kl_over_delta": accepted["kl"].median() / delta,
        "accepted_fraction": updates["accepted"].mean(),
        **{f"full step accepted, {v}": share for v, share in first_step.items()},
        "median_cg_residual": updates["cg_residual"].median(),
    },
    holds=bool(len(accepted) and accepted["kl"].max() <= delta),
)
recent(1)

# %% [markdown]
# ## 5. Q-Prop: a Taylor-expansion control variate from an off-policy critic (slides 42-48)
# Q-Prop expands an off-policy critic Q_w (trained DDPG-style) to first order around the policy mean,
# Ā(s, a) = ∇_a Q_w(s, μ(s)) · (a − μ(s)), subtracts it from the Monte Carlo advantage and adds back its
# expectation analytically:
#
# ∇J = E_π[∇log π(a|s) (Â(s, a) − η Ā(s, a))] + E_s[η ∇_a Q_w(s, μ(s)) ∇_θ μ_θ(s)]
#
# — a likelihood-ratio term with a smaller learning signal plus a DPG-like term. Because
# E_π[∇log π · Ā] equals the second term for a Gaussian policy, the estimator is unbiased for any η that does not
# depend on the action; "adaptive" Q-Prop (slide 48) sets η per sample from the sign of Â·Ā as the authors' code
# does (conservative: η = 1[ÂĀ > 0], aggressive: η = sign(ÂĀ)), which does depend on the action. A one-step
# bandit whose Q and V are known (r = −|a − m(s)|², the critic is the true Q) shows unbiasedness and the
# variance reduction of each variant; η = 0 is the plain likelihood-ratio (TRPO) gradient.

# %%
torch.manual_seed(0)
policy = GaussianPolicy(3, 2, (16,), log_std_init=-0.3).double()
quadratic = QuadraticBandit(act_dim=2, offset=2.0)
states = torch.randn(32, 3, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
grads = bandit_gradient_samples(
    policy,
    quadratic,
    states,
    QPROP_BATCHES,
    ("zero", "one", "conservative", "aggressive"),
    torch.Generator().manual_seed(2),
)
exact = bandit_exact_gradient(policy, quadratic, states)
qprop_table = pd.DataFrame(
    [
        {
            "eta": eta,
            "max_bias_z": float(np.max(np.abs(g.mean(0) - exact) / (g.std(0, ddof=1) / np.sqrt(len(g))))),
            "relative_bias": float(np.linalg.norm(g.mean(0) - exact) / np.linalg.norm(exact)),
            "total_variance": float(g.var(0).sum()),
            "variance_vs_eta_zero": float(g.var(0).sum() / grads["zero"].var(0).sum()),
        }
        for eta, g in grads.items()
    ]
)
print(qprop_table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))

# %%
one = qprop_table.set_index("eta").loc["one"]
zero = qprop_table.set_index("eta").loc["zero"]
claims.check(
    "qprop_unbiased",
    source="seed 003 slides 44-47; Gu et al. 2017 eq. (6)",
    min_scale="smoke",
    statement="Q-Prop's control variate keeps the policy gradient unbiased (eta = 1, exact critic)",
    expected="every gradient component within 4.5 standard errors of the closed form, for eta = 1 and eta = 0",
    measured={"max_z_eta_one": one["max_bias_z"], "max_z_eta_zero": zero["max_bias_z"]},
    holds=bool(one["max_bias_z"] < 4.5 and zero["max_bias_z"] < 4.5),
)
claims.check(
    "qprop_reduces_variance",
    source="seed 003 slide 47 ('control variate'); Gu et al. 2017",
    min_scale="smoke",
    statement="the Taylor control variate reduces the variance of the policy-gradient estimate",
    expected="total variance of the eta = 1 estimate < that of the plain likelihood-ratio estimate",
    measured=one["variance_vs_eta_zero"],
    holds=bool(one["variance_vs_eta_zero"] < 1),
)
conservative = qprop_table.set_index("eta").loc["conservative"]
claims.check(
    "conservative_eta_biased",
    source="seed 003 slide 48 (adaptive Q-Prop); rllab++ per-sample eta; Gu et al. 2017 (unbiased for eta(s))",
    min_scale="smoke",
    statement="against the slides' reading: conservative Q-Prop with the authors' per-sample eta ="
    " 1[A-hat A-bar > 0] is biased, because eta then depends on the action",
    expected="some gradient component more than 4.5 standard errors from the closed form (eta = 1 stays within)",
    measured={
        "max_z": conservative["max_bias_z"],
        "relative_bias": conservative["relative_bias"],
        "variance_vs_eta_zero": conservative["variance_vs_eta_zero"],
    },
    holds=bool(conservative["max_bias_z"] > 4.5 and one["max_bias_z"] < 4.5),
)
recent(3)

# %% [markdown]
# In the Pendulum runs the critic is learned, so the control variate only helps as far as Ā correlates with
# the GAE advantage. Each Q-Prop update records the correlation of Â and Ā and the variance ratio
# Var(Â − ηĀ) / Var(Â) of the learning signal (1 = no reduction). The conservative η = 1[ÂĀ > 0] shrinks
# |Â − ηĀ| whatever Ā is, so a ratio below 1 cannot show that the critic helps (an earlier build counted a median
# ratio below 1 as the reproduction). The claim now compares with a shuffled critic, whose
# Ā is independent of Â: its correlation with Â is 0 by symmetry, so the critic carries information only if
# the per-run mean correlation is above 0.

# %%
qprop_updates = updates[(updates["variant"] == "Q-Prop") & updates["var_ratio"].notna()]
if len(qprop_updates):
    learning_curve(
        qprop_updates,
        out / "qprop_variance_ratio",
        title="seed 003 slide 47: Q-Prop's variance reduction on Pendulum-v1",
        x="env_steps",
        y="var_ratio",
        mark_best=False,
        xlabel="environment steps",
        ylabel="Var(Â − ηĀ) / Var(Â) per update",
    )
    print(qprop_updates[["cv_corr", "var_ratio", "eta_mean"]].describe().round(3).to_string())

# %%
auc = per_run_mean(evals, "eval_return")  # per run: mean evaluation return over the run
reproduce(
    "qprop_beats_trpo",
    PLANNED["qprop_beats_trpo"][2].decide(
        runs_of(auc, "Q-Prop"), runs_of(auc, "TRPO"), names=("Q-Prop", "TRPO")
    ),
    measured={
        "auc_trpo": float(runs_of(auc, "TRPO").mean()),
        "auc_qprop": float(runs_of(auc, "Q-Prop").mean()),
        "median_steps_trpo": reached_label(reach_summary["median_steps"]["TRPO"]),
        "median_steps_qprop": reached_label(reach_summary["median_steps"]["Q-Prop"]),
    },
    figure="pendulum_all_methods",
)
critic_corr = per_run_mean(qprop_updates, "cv_corr")  # per run: mean corr(Â, Ā) over the critic's updates
reproduce(
    "qprop_variance_in_runs",
    PLANNED["qprop_variance_in_runs"][2].decide(critic_corr, name="mean corr(Â, Ā)")
    if len(critic_corr)
    else None,
    measured={
        "mean corr(A-hat, A-bar)": float(critic_corr.mean()) if len(critic_corr) else None,
        "median var ratio (conservative eta)": float(qprop_updates["var_ratio"].median())
        if len(qprop_updates)
        else None,
    },
    figure="qprop_variance_ratio",
)
recent(2)

# %% [markdown]
# ## 6. Bias of approximate critics (seed 003 slides 27, 35)
# Section 2 gave the value gradient the true reward as its critic, and it was unbiased. Slides 27 and 35 say
# that with a *learned* critic Q_w ≈ Q both the actor-critic gradient E[∇θ log π · Q_w] and the value gradient
# E[∇_a Q_w ∂a/∂θ] are biased, because they inherit the critic's approximation error. On the cosine bandit
# (r = −(a − ks)² + c cos a, a ~ N(θs, σ²), five states) the exact ∇J is known, so the bias can be measured.
# Each critic is fitted by least squares on `CRITIC_FIT_SAMPLES` samples of π (except the off-policy one);
# each estimator then averages `GRADIENT_BATCH` fresh samples of π. The critic families (none contains the true reward):
#
# - **linear in a**: Q_w = w0 + w1 s + w2 s² + w3 a, the claims' misspecified critic;
# - **quadratic**: Q_w = w0 + w1 s + w2 s² + w3 a + w4 sa + w5 a², the reward without its cos term;
# - **compatible**: Q_w = w ∇θ log π = w (a − θs)s/σ² (Sutton et al. 2000), the control;
# - **quadratic, off-policy**: the quadratic family fitted on a behaviour policy a ~ N(0, 1) instead of π, as a
#   DDPG critic is fitted on a replay buffer of older, exploratory actions (slide 35: "off-policy").
#
# Two facts predict the outcome before any sampling. (1) Stein's lemma for a Gaussian policy,
# E[(a − θs)/σ² · f(a)] = E[f′(a)], makes the actor-critic and value-gradient estimators with the *same*
# critic equal in expectation: they share one bias and differ only in variance. (2) The least-squares normal
# equations say E[φ (Q_w − r)] = 0 for every feature φ; if the features span the score ∇θ log π, then
# E[∇θ log π · Q_w] = E[∇θ log π · r] = ∇J. The compatible critic is the extreme case; the quadratic critic
# spans it too (sa and s²), so it should be unbiased although it cannot represent r. The critic linear in a
# lacks the sa term; the off-policy critic's normal equations hold under the behaviour policy, not under π.
# The population (infinite-sample) critics are checked first, exactly by quadrature.

# %%
from pglab.analysis.continuous_control_003 import (
    CRITIC_FAMILIES,
    ESTIMATORS,
    CosineBandit,
    critic_bias_study,
    estimator_means,
    per_seed_bias,
    population_critic,
)

bandit_b = CosineBandit()  # section 2's problem: theta 0.4, k 1.3, c 2, five states

# %%
population = pd.DataFrame(
    [
        {"sigma": sig, "family": fam, "exact": bandit_b.gradient(sig)}
        | estimator_means(fam, population_critic(fam, bandit_b, sig), bandit_b, sig)
        for sig in BIAS_SIGMAS
        for fam in CRITIC_FAMILIES
    ]
)
population["relative_bias"] = population["actor-critic"] / population["exact"] - 1
print(population.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
stein_gap = (population["actor-critic"] - population["value gradient"]).abs().max()
spanning = population[population["family"].isin(["quadratic", "compatible"])]["relative_bias"].abs().max()
claims.check(
    "critic_bias_population",
    source="seed 003 slides 27, 35; Stein's lemma; Sutton et al. 2000 (least-squares normal equations)",
    min_scale="smoke",
    statement="with infinite-sample least-squares critics: actor-critic and value gradient have the same mean;"
    " on-policy critics whose features span ∇θ log π (quadratic, compatible) are unbiased; the critic linear"
    " in a is not",
    expected="|AC − VG| < 1e-9 |∇J|; |bias| < 1e-9 |∇J| for quadratic and compatible; > 10% for linear in a",
    measured={
        "max |AC - VG| / |grad|": stein_gap / population["exact"].abs().min(),
        "max |relative bias|, spanning critics": spanning,
        **{
            f"relative bias, {r.family}, sigma={r.sigma:g}": r.relative_bias
            for r in population[population["family"].str.startswith(("linear", "quadratic,"))].itertuples()
        },
    },
    holds=bool(
        stein_gap < 1e-9 * population["exact"].abs().min()
        and spanning < 1e-9
        and (population[population["family"] == BIAS_CRITIC]["relative_bias"].abs() > MATERIAL_BIAS).all()
    ),
)
recent(1)

# %% [markdown]
# Now the procedure itself, with its sampling noise: per σ and seed, `BIAS_REPLICATIONS` independent critic
# fits, each followed by one gradient batch. Per seed we keep the mean estimate (its relative bias), the mean
# per-sample std, and the spread (std across replications of the batch estimate: how much one update's
# gradient varies from one critic fit and batch to the next).

# %%
cpu_start = time.process_time()
study = critic_bias_study(
    bandit_b,
    BIAS_SIGMAS,
    range(BIAS_SEEDS),
    n_fit=CRITIC_FIT_SAMPLES,
    n_batch=GRADIENT_BATCH,
    replications=BIAS_REPLICATIONS,
)
per_seed = per_seed_bias(study)
bias_cpu_s = time.process_time() - cpu_start
bias_table = per_seed.groupby(["sigma", "family", "estimator"], sort=False)[
    ["relative_bias", "sample_std", "spread"]
].mean()
print(f"{len(study):,} estimates in {bias_cpu_s:.1f} CPU s")
print(bias_table.to_string(float_format=lambda v: f"{v:.4g}"))


def seed_values(sigma: float, family: str, estimator: str, column: str) -> np.ndarray:
    """One number per seed (ordered by seed) of the per-seed summary, for a rule of pglab.stats."""
    rows = per_seed[
        (per_seed["sigma"] == sigma) & (per_seed["family"] == family) & (per_seed["estimator"] == estimator)
    ]
    return rows.sort_values("seed")[column].to_numpy()


# %%
panels = list(CRITIC_FAMILIES)
shown = pd.concat(  # REINFORCE (no critic) beside the critic estimators in every panel
    [per_seed[per_seed["family"] == fam] for fam in panels]
    + [per_seed[per_seed["estimator"] == "REINFORCE"].assign(family=fam) for fam in panels]
).rename(columns={"family": "critic"})
use_style()
grid = sns.catplot(
    shown,
    kind="point",
    x="sigma",
    y="relative_bias",
    hue="estimator",
    col="critic",
    col_order=panels,
    hue_order=list(ESTIMATORS),
    order=sorted(BIAS_SIGMAS),
    errorbar=("ci", 95),
    seed=0,
    dodge=0.3,
    linestyles="none",
    height=3.6,
    aspect=0.9,
)
for ax in grid.axes.flat:
    ax.axhspan(-MATERIAL_BIAS, MATERIAL_BIAS, color="gray", alpha=0.15)
    ax.axhline(0, color="black", lw=0.8)
grid.set_axis_labels("policy standard deviation σ", "estimator mean / ∇J − 1")
grid.figure.suptitle(
    f"seed 003 slides 27, 35: bias of least-squares critics (mean, 95% CI over n = {BIAS_SEEDS} seeds;"
    f" band ±{MATERIAL_BIAS:.0%})",
    y=1.04,
)
save(grid.figure, out / "critic_bias", shown)
plt.close(grid.figure)

# %%
variability = per_seed.melt(
    id_vars=["sigma", "family", "estimator", "seed"], value_vars=["sample_std", "spread"], var_name="measure"
).rename(columns={"family": "critic"})
grid = sns.relplot(
    variability,
    kind="line",
    x="sigma",
    y="value",
    hue="critic",
    hue_order=["true reward", *CRITIC_FAMILIES],
    style="estimator",
    style_order=list(ESTIMATORS),
    col="measure",
    markers=True,
    errorbar=("ci", 95),
    seed=0,
    height=4,
    facet_kws={"sharey": False},
)
grid.set(xscale="log", yscale="log", xticks=list(BIAS_SIGMAS), xticklabels=[f"{s:g}" for s in BIAS_SIGMAS])
grid.set_axis_labels("policy standard deviation σ", "std of the gradient estimate")
grid.axes.flat[0].set_title("per sample")
grid.axes.flat[1].set_title(f"across replications (batch of {GRADIENT_BATCH:,})")
grid.figure.suptitle(f"seed 003 slides 25, 35: variance and stability (n = {BIAS_SEEDS} seeds)", y=1.04)
save(grid.figure, out / "critic_variance", variability)
plt.close(grid.figure)


# %%
def biased(claim_id: str, family: str, estimator: str) -> None:
    """Decide a planned "materially biased" claim on the per-seed |relative bias|, at every sigma."""
    decision = all_of(
        [
            PLANNED[claim_id][2].decide(
                np.abs(seed_values(sig, family, estimator, "relative_bias")), name=f"|bias| σ={sig:g}"
            )
            for sig in BIAS_SIGMAS
        ]
    )
    measured = {
        f"sigma={sig:g}": bias_table.loc[(sig, family, estimator), "relative_bias"] for sig in BIAS_SIGMAS
    }
    reproduce(claim_id, decision, measured=measured, figure="critic_bias")


biased("actor_critic_biased", BIAS_CRITIC, "actor-critic")
biased("value_gradient_biased", BIAS_CRITIC, "value gradient")
biased("off_policy_value_gradient_biased", "quadratic, off-policy", "value gradient")
critic_estimators = [(sig, e) for sig in BIAS_SIGMAS for e in ("actor-critic", "value gradient")]
compatible = all_of(
    [
        PLANNED["compatible_critic_unbiased"][2].decide(
            seed_values(sig, "compatible", e, "estimate"),
            target=bandit_b.gradient(sig),
            names=(f"{e} σ={sig:g}", "∇J"),
        )
        for sig, e in critic_estimators
    ]
)
reproduce(
    "compatible_critic_unbiased",
    compatible,
    measured={
        f"{e}, sigma={sig:g}": bias_table.loc[(sig, "compatible", e), "relative_bias"]
        for sig, e in critic_estimators
    },
    figure="critic_bias",
)
recent(4)


# %%
def versus_reinforce(claim_id: str, column: str) -> None:
    """Decide a planned ordering of the value gradient (each on-policy critic) against REINFORCE, every sigma."""
    pairs = [(sig, fam) for sig in BIAS_SIGMAS for fam in VARIANCE_FAMILIES]
    reinforce = {sig: seed_values(sig, "true reward", "REINFORCE", column) for sig in BIAS_SIGMAS}
    decision = all_of(
        [
            PLANNED[claim_id][2].decide(
                seed_values(sig, fam, "value gradient", column),
                reinforce[sig],
                names=(f"VG ({fam}) σ={sig:g}", "REINFORCE"),
            )
            for sig, fam in pairs
        ]
    )
    measured = {
        f"VG/REINFORCE, {fam}, sigma={sig:g}": bias_table.loc[(sig, fam, "value gradient"), column]
        / bias_table.loc[(sig, "true reward", "REINFORCE"), column]
        for sig, fam in pairs
    }
    reproduce(claim_id, decision, measured=measured, figure="critic_variance")


versus_reinforce("fitted_value_gradient_low_variance", "sample_std")
versus_reinforce("value_gradient_less_stable", "spread")
recent(2)

# %%
bias_claims = {c.id: c for c in claims.items}


def stated(claim_id: str) -> str:
    """A claim's verdict with n and its deciding 95% interval, for the prose."""
    c = bias_claims[claim_id]
    ci = f", deciding 95% CI [{c.interval[0]:.3g}, {c.interval[1]:.3g}]" if c.interval else ""
    return f"*{c.verdict}* (n = {c.n} seeds{ci})"


pop = population.set_index(["family", "sigma"])["relative_bias"]
off = pop["quadratic, off-policy"]  # exact (infinite-sample) biases of the off-policy critic
spread_ratio = bias_claims["value_gradient_less_stable"].measured
markdown(
    f"**Bias of approximate critics.** With infinite data the critic linear in a misses ∇J by"
    f" {pop[BIAS_CRITIC].abs().mean():.0%} at every σ (range {np.ptp(pop[BIAS_CRITIC]):.1%}), and the actor-critic"
    " and value-gradient means agree to rounding (Stein's lemma), so the two estimators share one bias. With"
    f" {CRITIC_FIT_SAMPLES:,}-sample fits, the actor-critic is materially biased: {stated('actor_critic_biased')};"
    f" so is the value gradient: {stated('value_gradient_biased')}. The quadratic critic cannot represent"
    " c cos a either, yet fitted on-policy it is exactly unbiased in the limit, like the compatible critic"
    f" (fitted: {stated('compatible_critic_unbiased')}): least squares makes E[∇θ log π (Q_w − r)] = 0 whenever"
    " the features span the score. The bias therefore comes from what the critic misses *along ∇θ log π*, not"
    " from misspecification as such. Fitted off-policy (a ~ N(0, 1)) the same quadratic critic has an exact bias"
    f" of {', '.join(f'{v:+.0%} at σ = {s:g}' for s, v in off.items())} (fitted:"
    f" {stated('off_policy_value_gradient_biased')}; the claim covers every σ, and the exact bias is below 10%"
    f" at σ = {', '.join(f'{s:g}' for s, v in off.items() if abs(v) < MATERIAL_BIAS) or 'none'}): its normal"
    " equations hold under the behaviour policy, and"
    " the bias grows as π moves away from it. This is slide 35's point: a value gradient from an off-policy"
    " critic depends on where the critic was fitted.\n\n"
    f"**Variance and stability.** Per sample, the value gradient against REINFORCE:"
    f" {stated('fitted_value_gradient_low_variance')}. Across independent critic fits and batches of"
    f" {GRADIENT_BATCH:,}, the value gradient's spread is {min(spread_ratio.values()):.2f}–"
    f'{max(spread_ratio.values()):.2f} times REINFORCE\'s over critics and σ, so "less stable" is'
    f" {stated('value_gradient_less_stable')} here. On a one-step bandit with a fixed policy the critic's fit"
    " noise is the only source of instability; the slide's instability comes from training, where the actor"
    " follows a critic that is learned from the actor's own changing data (section 3's DDPG runs). The critic"
    " linear in a shows the danger of a low variance: its value gradient is the most repeatable and the most"
    f" wrong. The study cost {bias_cpu_s:.1f} CPU s ({len(study):,} gradient estimates)."
)


# %% [markdown]
# ## 7. A3C: asynchronous actor-learners (seed 003 slide 40)
# A3C (Mnih et al. 2016) runs several actor-learners, each with its own environment and a local copy of the
# networks; each acts for `n_steps` steps, computes the n-step advantage gradient of
# −log π(a|s) A − c_e H[π] + c_v (R − V(s))² and applies it to the *shared* parameters with a shared RMSprop,
# asynchronously (Hogwild: no lock) and with no replay buffer. `pglab.algos.a3c` implements it with
# torch.multiprocessing; with one worker an update equals a synchronous A2C step computed by hand (unit test,
# for the categorical and the Gaussian policy). The reference is Stable-Baselines3's A2C, the synchronous
# variant, at the same settings (RMSprop 7e-4, n-step returns, entropy bonus 0.01, 64-64 tanh networks; for Box
# actions a state-independent log-std starting at 0, actions clipped to the box, the unclipped action's
# log-probability in the loss). The claims were declared at the top, on CartPole-v1 (7a) and on the continuous
# cart-pole (7b); both parts run the same code below.
#
# **Tuning (seeds 10,000 and up only).** The defaults are SB3 A2C's; earlier CartPole trials
# (same seeds, 40k steps) tried two changes, a smaller learning rate and longer segments. They are run on each
# env with this code (2 workers) and every variant is shown; the variant with the highest mean test return is
# used for all three arms on that env, A2C included, so the arms differ only in (a)synchrony and the number of
# workers.

# %%
from IPython.display import display

from pglab.algos.a3c import A3CConfig
from pglab.algos.sb3 import SB3A2CConfig
from pglab.analysis.continuous_control_003 import (
    A2C,
    A3C_1,
    A3C_2,
    a3c_claim_ids,
    a3c_measurements,
    best_trial,
    decide_a3c_claims,
)

A3C_TRIALS = {"defaults": {}, "learning_rate 3e-4": {"learning_rate": 3e-4}, "n_steps 20": {"n_steps": 20}}
A3C_ARMS = (A3C_2, A3C_1, A2C)


def a3c_tuning(env_id: str) -> str:
    """Train every trial of ``A3C_TRIALS`` (2 workers) on the tuning seeds; show them all; the best trial."""
    base = dict(env_id=env_id, total_timesteps=A3C_STEPS[env_id], test_episodes=A3C_TEST_EPISODES)
    tuning = run_sweep(
        {name: A3CConfig(workers=2, **base, **change) for name, change in A3C_TRIALS.items()},
        seeds=A3C_TUNING_SEEDS,
        workers=1,
        desc=f"A3C tuning, {env_id}",
    )
    nb.record_runs(f"{env_id}, A3C tuning (seeds >= 10,000)", tuning)
    table, chosen = best_trial(tuning.scalars)
    print(table.round(1).to_string())
    display(
        markdown(
            f"Tuning on {env_id}: the highest mean test return over seeds {', '.join(map(str, A3C_TUNING_SEEDS))}"
            f" is {table['mean'].max():.0f}, by `{chosen}` ({A3C_TRIALS[chosen] or 'the defaults'}), against"
            f" {env_id}'s reward_threshold {gym.spec(env_id).reward_threshold:g}."
        )
    )
    return chosen


# %%
def a3c_runs(env_id: str, chosen: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The three arms at the tuned settings, run one at a time so a 2-worker run has both cores; the episode
    table and the per-run scalars (indexed by variant and seed)."""
    base = dict(env_id=env_id, total_timesteps=A3C_STEPS[env_id], test_episodes=A3C_TEST_EPISODES)
    change = A3C_TRIALS[chosen]
    arms = {
        A3C_2: A3CConfig(workers=2, **base, **change),
        A3C_1: A3CConfig(workers=1, **base, **change),
        A2C: SB3A2CConfig(**base, **change),
    }
    sweep = run_sweep(arms, seeds=range(A3C_SEEDS), workers=1, desc=f"A3C vs A2C, {env_id}")
    nb.record_runs(f"{env_id}, A3C (1 and 2 workers) and SB3 A2C", sweep)
    scalars = sweep.scalars.set_index(["variant", "seed"])
    print(f"trained {sweep.trained} runs now, {len(sweep.runs) - sweep.trained} from the store")
    columns = ["test_mean_return", "train_wall_s", "env_steps", "load_average_1min"]
    print(scalars.groupby("variant", sort=False)[columns].mean().round(2).to_string())
    return sweep.episodes, scalars


# %%
def a3c_figures(env_id: str, episodes: pd.DataFrame, m) -> None:
    """Learning curves against env steps and wall-clock to the bar, per arm, for the claims on ``env_id``."""
    suffix = A3C_SUFFIX[env_id]
    learning_curve(
        episodes,
        out / f"a3c_learning_curves{suffix}",
        title=f"seed 003 slide 40: A3C (1 and 2 asynchronous workers) and SB3 A2C on {env_id}",
        x="env_steps",
        y="return",
        window=A3C_WINDOW,
        hue_order=list(A3C_ARMS),
        max_return=CARTPOLE_BAR,
        max_label="CartPole-v0 solved",
        mark_best=False,
        xlabel="environment steps (summed over workers)",
        ylabel="training episode return",
    )
    reached = m.wall.groupby("variant")["reached"].agg(["sum", "size"])
    label = {v: f"{v}\n{reached.loc[v, 'sum']}/{reached.loc[v, 'size']} reached" for v in A3C_ARMS}
    bar_chart(
        m.wall.assign(arm=m.wall["variant"].map(label)),
        out / f"a3c_wall_clock{suffix}",
        title=f"seed 003 slide 40, {env_id}:\nwall-clock to a {A3C_WINDOW}-episode mean return of {CARTPOLE_BAR:g}",
        x="arm",
        y="wall_or_budget",
        ylabel="wall-clock seconds (never reached: the run's training time)",
        order=[label[v] for v in A3C_ARMS],
    )
    print(m.wall.groupby("variant", sort=False)[["wall_s", "wall_or_budget", "env_steps"]].median().round(1))


# %%
def a3c_decide(env_id: str, m) -> pd.DataFrame:
    """Record the three A3C claims on ``env_id`` by their declared rules; show them."""
    suffix = A3C_SUFFIX[env_id]
    figures = [f"a3c_learning_curves{suffix}", f"a3c_wall_clock{suffix}", f"a3c_learning_curves{suffix}"]
    decided = decide_a3c_claims(PLANNED, m, CORES, suffix)
    for (claim_id, decision, measured), figure in zip(decided, figures, strict=True):
        reproduce(claim_id, decision, measured=measured, figure=figure)
    return recent(3)


# %%
def a3c_summary(env_id: str, chosen: str, episodes: pd.DataFrame, scalars: pd.DataFrame, m):
    """The measured paragraph of the A3C claims on ``env_id``, every number rendered from the runs."""
    learns, faster, like_a2c = a3c_claim_ids(A3C_SUFFIX[env_id])
    load = m.load.dropna()
    first_episode_s = episodes[episodes["episode"] == 0].groupby("variant")["wall_s"].median()
    cpu_s = scalars["train_wall_s"] * scalars["workers"].fillna(1.0)  # core-seconds, at most
    idle = load.median() <= CORES
    return markdown(
        f"**A3C on {env_id}, measured** ({A3C_SEEDS} runs per arm, {A3C_STEPS[env_id]:,} env steps each,"
        f" hyperparameters `{chosen}` from the tuning seeds). Mean test return: "
        + ", ".join(f"{arm} {runs_of(m.test, arm).mean():.0f}" for arm in A3C_ARMS)
        + f" (bar {CARTPOLE_BAR:g}): learns without replay {verdict(learns)}. Median wall-clock to a"
        f" {A3C_WINDOW}-episode mean of {CARTPOLE_BAR:g}: "
        + ", ".join(f"{arm} {np.median(runs_of(m.censored, arm)):.1f} s" for arm in (A3C_1, A3C_2))
        + f": two workers faster {verdict(faster)}. This machine has {CORES} cores; the 1-minute load average"
        f" at the start of the runs was {load.min():.1f} to {load.max():.1f} (median {load.median():.1f}), "
        + (
            "so the runs had the machine to themselves"
            if idle
            else "so a 2-worker run rarely had two free cores and its wall-clock measures the load as much as A3C"
        )
        + ". The wall-clock includes starting the worker processes (the first episode ends after a median of "
        + ", ".join(f"{first_episode_s[arm]:.1f} s ({arm})" for arm in (A3C_1, A3C_2))
        + "). Final training return, A3C with 2 workers against SB3's A2C at matched env steps: "
        + ", ".join(f"{arm} {runs_of(m.final, arm).mean():.0f}" for arm in (A3C_2, A2C))
        + f", {verdict(like_a2c)}. Training cost of these runs: at most {cpu_s.sum():.0f} core-seconds"
        " (wall-clock × workers; the tuning runs not counted)."
    )


# %% [markdown]
# ### 7a. CartPole-v1 (discrete actions, categorical policy)

# %%
cartpole_chosen = a3c_tuning("CartPole-v1")

# %%
cartpole_episodes, cartpole_scalars = a3c_runs("CartPole-v1", cartpole_chosen)
cartpole_a3c = a3c_measurements(cartpole_episodes, cartpole_scalars, CARTPOLE_BAR, A3C_WINDOW)
a3c_figures("CartPole-v1", cartpole_episodes, cartpole_a3c)

# %%
a3c_decide("CartPole-v1", cartpole_a3c)

# %%
a3c_summary("CartPole-v1", cartpole_chosen, cartpole_episodes, cartpole_scalars, cartpole_a3c)

# %% [markdown]
# ### 7b. The continuous cart-pole (Box actions, Gaussian policy)
# `pglab/ContinuousCartPole-v0`: CartPole-v1's state, failure thresholds, +1 reward and 500-step cap, with a
# force of at most 1 N (CartPole-v1 pushes with 10 N), so balancing takes finer, sustained pushes. A3C and A2C
# sample a ~ N(μ(s), σ²) with a learned, state-independent σ (starting at 1) and the env clips a to [−1, 1].

# %%
continuous_chosen = a3c_tuning("pglab/ContinuousCartPole-v0")

# %%
continuous_episodes, continuous_scalars = a3c_runs("pglab/ContinuousCartPole-v0", continuous_chosen)
continuous_a3c = a3c_measurements(continuous_episodes, continuous_scalars, CARTPOLE_BAR, A3C_WINDOW)
a3c_figures("pglab/ContinuousCartPole-v0", continuous_episodes, continuous_a3c)

# %%
a3c_decide("pglab/ContinuousCartPole-v0", continuous_a3c)

# %%
a3c_summary(
    "pglab/ContinuousCartPole-v0", continuous_chosen, continuous_episodes, continuous_scalars, continuous_a3c
)


# %% [markdown]
# ## Claims

# %%
print(f"notebook wall-clock: {time.perf_counter() - notebook_start:.0f} s")
nb.finish()
claims.frame()

# %% [markdown]
# ## Discussion

# %%
said = {c.id: c for c in claims.items}
aggressive = qprop_table.set_index("eta").loc["aggressive"]
markdown(
    "**Equations (checked at every scale).** NAF's construction does what slide 18 says: for every random"
    " network P(s) is positive definite, the grid maximiser of Q(s, ·) is μ(s) and Q(s, μ(s)) = V(s). On the"
    f" bandit the exact stochastic policy gradient approaches the DPG like σ^{slope:.2f} (slide 33; Silver et"
    " al. 2014), the reparameterised SVG estimator and the likelihood-ratio estimator agree with the closed"
    " form, and the likelihood ratio's per-sample spread grows like 1/σ while the value gradient's stays"
    f" bounded, {ratio.iloc[-1]:.0f} times smaller at σ = {bandit['sigma'].iloc[-1]:g} (slide 35). Q-Prop's"
    f" Taylor control variate leaves the gradient unbiased with η = 1 and cuts its variance by a factor of"
    f" {1 / one['variance_vs_eta_zero']:.1f} when the critic is exact. *Adaptive* Q-Prop as the authors' code"
    " implements it (slide 48: η = 1[ÂĀ > 0] or sign(ÂĀ), per sample) is biased, because η then depends on"
    f" the action: the conservative estimate misses the exact gradient by {conservative['relative_bias']:.0%}"
    f" of its norm (one component by {conservative['max_bias_z']:.0f} standard errors), the aggressive one by"
    f" {aggressive['relative_bias']:.0%}, while η = 1 misses by {one['relative_bias']:.0%}, its Monte Carlo"
    " noise (`conservative_eta_biased`, a check against the exact gradient:"
    f" {said['conservative_eta_biased'].verdict}; it was `conservative_eta_unbiased`, not reproduced, before"
    " checks and reproductions were told apart). The unbiasedness argument holds for an η(s) of the state only."
)

# %%
final_means = scalars.groupby("variant")["final_eval_return"].mean()
match_claim, corr_claim = said["ddpg_matches_sb3"], said["qprop_variance_in_runs"]
markdown(
    f"**Learning, at default scale ({SEEDS} seeds per method; {MATCH_SEEDS} for the two DDPGs).** Median env"
    f" steps to −200: {', '.join(f'{k} {reached_label(v)}' for k, v in reach_summary['median_steps'].items())};"
    f" runs reaching it: {', '.join(f'{k} {r.reached}/{r.runs}' for k, r in reach_summary.iterrows())}. Final"
    f" mean returns: {', '.join(f'{k} {v:.0f}' for k, v in final_means.items())} (rl-zoo at 20k steps: DDPG"
    " −152, SAC −157; TRPO −175 at 100k with gSDE). Off-policy value gradients learn in fewer env steps than"
    f" TRPO: {verdict('off_policy_sample_efficient')}; NAF faster than DDPG: {verdict('naf_vs_ddpg')}."
    f" pglab's DDPG against SB3's (±{MATCH.margin:g}): final {match_claim.measured['pglab']:.1f} vs"
    f" {match_claim.measured['sb3']:.1f}, difference CI {match_claim.interval}, interval verdict"
    f" *{match_claim.measured['interval verdict']}*, so the check *{match_claim.verdict}* (an equivalence"
    " that the runs cannot show is not established; the unit test that replays SB3's update is the strong"
    f" check). Q-Prop against TRPO (paired by seed): {verdict('qprop_beats_trpo')}. The learned critic's"
    f" Taylor term correlates with the GAE advantages at {corr_claim.measured['mean corr(A-hat, A-bar)']}"
    f" on average over runs, against 0 for a shuffled critic: {verdict('qprop_variance_in_runs')}. Until the"
    f" critic trains ({QPROP_WARMUP:,} transitions) Q-Prop is TRPO exactly, so the curves coincide there by"
    " construction. The paper's gains are on MuJoCo locomotion with larger batches and one critic step per"
    f" env step (here {QPROP_RATIO}); Pendulum with γ = 0.9 is a short-horizon task whose GAE advantages are"
    " already accurate."
)

# %% [markdown]
# **Differences from the sources.** The lecture gives no hyperparameters; ours are rl-zoo's for Pendulum-v1
# (DDPG, TRPO) and rllab++'s defaults for the Q-Prop critic, with smaller networks, warm-up and critic update
# ratio at default scale to fit the CPU budget (the paper scale restores them). TRPO uses KL(π_old ‖ π_θ) as
# on slide 38 (sb3-contrib uses the reverse direction; both have the same Fisher matrix) and no gSDE. Q-Prop
# normalises the residual and the analytic term by the same advantage scale (rllab++ normalises only the
# residual) and uses the control variate only once its critic trains (after 10k transitions). NAF has
# separate V, μ and L networks (rllab++'s default); with a shared trunk μ saturated at the action bound in a
# first trial. SVG(0) squashes actions with tanh and uses DDPG's target actor.
#
# **Runs.** 3 seeds per method at default scale (5 for the two DDPGs), against the ≥ 10 of the project's
# rule: a DDPG/SVG(0)/NAF run costs 20-40 s of CPU (timed here, under load), an SB3 DDPG run about twice
# that, and the notebook's share of the 2-core budget is about 5 minutes. The intervals say what so few runs
# can decide; most orderings between similar methods come out inconclusive at this n (`statistics.md`).
#
# **Not checked.** The lecture's MuJoCo tasks (1M-step runs are out of a CPU budget), MountainCarContinuous-v0
# (an exploration problem: the zoo's DDPG needs Ornstein-Uhlenbeck noise and 300k steps), SB3's TD3/SAC
# (≈ 300 s of CPU per 20k-step Pendulum run, reference §2.4), and A3C on Pendulum-v1 (SB3's A2C needs 1M
# steps there, reference §2.1; section 7 measures A3C on CartPole-v1 and the continuous cart-pole).
