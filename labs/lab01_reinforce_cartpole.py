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
# # Lab 1: REINFORCE and its baselines on the continuous cart-pole
# Source: seed 001 and seed 002 (two reports on the same lab: REINFORCE without a baseline, with a constant
# baseline and with standardized returns on a continuous cart-pole, then PPO/SAC with Stable-Baselines3), and
# Sutton & Barto, *Reinforcement Learning* 2nd ed., §13.3–13.4 (REINFORCE, REINFORCE with baseline).
#
# You will (1) get to know the environment and the lab's Gaussian policy, (2) compute discounted returns,
# (3) train four REINFORCE variants and *measure* why a baseline helps, (4) see what an unbounded action
# space plus a +1 survival reward would do on a real machine, (5) move to discrete actions and (6) compare
# with PPO. Each **Exercise** asks for a short function and ends with `check.exercise_N(...)`, which compares
# your function with pglab's on fixed inputs and says what is wrong. In the student edition (`make student`)
# each body raises `NotImplementedError` with the exercise's instructions until you write it; the solution
# edition holds the answers between `### BEGIN SOLUTION` and `### END SOLUTION`. Each **Question** is answered
# with a measurement from this notebook.
#
# Run the notebook top to bottom. `PGLAB_SCALE=smoke` runs everything in about a minute (numbers are then
# too small to mean much); the default scale takes roughly 10 minutes of compute on 2 cores (longer on a busy
# machine) and is what the answers refer to. Trained runs are cached: a second run of the notebook only redraws.

# %% tags=["parameters"]
from pglab.experiment import figure_dir, scaled

N_RUNS = scaled(smoke=2, default=10, paper=30)  # independent runs per REINFORCE variant (seed 002: 30)
EPISODES = scaled(smoke=60, default=2_000, paper=50_000)  # training episodes per run (seed 001: 1,000)
WINDOW = scaled(smoke=10, default=100, paper=500)  # sliding window of the learning curves (seed 002: 500)
TEST_EPISODES = scaled(smoke=5, default=100, paper=100)  # deterministic test episodes after training
ROLLOUT_EPISODES = scaled(smoke=5, default=50, paper=100)  # episodes per hand-written policy (Part 1)
MC_SAMPLES = scaled(smoke=200_000, default=2_000_000, paper=20_000_000)  # Gaussian samples (Exercise 1)
GRAD_SEEDS = scaled(smoke=1, default=2, paper=5)  # initial policies whose gradient noise we measure (Q1)
GRAD_EPISODES = scaled(smoke=150, default=2_000, paper=10_000)  # sampled episodes per initial policy
GAIN_EPISODES = scaled(smoke=3, default=20, paper=100)  # episodes per controller gain and setting (Q2)
DISCRETE_RUNS = scaled(smoke=1, default=10, paper=30)  # runs on CartPole-v1 (Q3)
DISCRETE_EPISODES = scaled(smoke=15, default=300, paper=1_000)
DISCRETE_TEST_EPISODES = scaled(smoke=3, default=20, paper=100)
PPO_RUNS = scaled(smoke=1, default=10, paper=30)  # Stable-Baselines3 PPO runs (Task 4)
PPO_TEST_EPISODES = scaled(smoke=3, default=20, paper=100)
PPO_STEPS = scaled(smoke=2_048, default=50_000, paper=50_000)  # env steps per PPO run (seed 001: 50k)
WORKERS = scaled(smoke=1, default=None, paper=None)  # training processes (None: PGLAB_WORKERS or all cores)

# %%
import math
import time
from dataclasses import replace
from statistics import NormalDist

import gymnasium as gym
import numpy as np
import pandas as pd
import torch

from pglab.algos.reinforce import ReinforceConfig, discounted_returns, standardize
from pglab.algos.sb3 import SB3PPOConfig
from pglab.analysis.lab01_reinforce_cartpole import (
    ScoreSamples,
    initial_policy,
    rollouts,
    score_samples,
    split_half_z,
    steps_to_return,
    total_variance,
)
from pglab.checks import lab01_reinforce_cartpole as check
from pglab.claims import Claims
from pglab.envs.cartpole import ContinuousCartPoleEnv
from pglab.notebook import markdown
from pglab.plots import bar_chart, learning_curve, line_plot
from pglab.stats import Ordering, all_of, runs_of
from pglab.sweep import run_sweep

# %%
torch.set_num_threads(1)
NOTEBOOK = "lab01_reinforce_cartpole"
out = figure_dir(NOTEBOOK)
claims = Claims(NOTEBOOK)


def recent(n: int) -> pd.DataFrame:
    """The last ``n`` claims checked, for display right after the measurement they use."""
    return claims.frame().tail(n)[["id", "measured", "verdict"]]


notebook_start = time.perf_counter()
SIGMA = math.sqrt(5.0)  # the lab's policy: variance 5

# %% [markdown]
# ## Part 1. The environment
# `pglab/ContinuousCartPole-v0` is gymnasium's CartPole-v1 (same physics, same failure thresholds
# |x| > 2.4 m or |θ| > 12°, +1 reward per step, at most 500 steps) with one change: the action is a real
# number, **clipped to [−1, 1] and used as the force in newtons**. (CartPole-v1 pushes with ±10 N.)
# The observation is (x, ẋ, θ, θ̇).

# %%
env = ContinuousCartPoleEnv()
print("action space:", env.action_space, "  observation space:", env.observation_space)
obs, _ = env.reset(seed=0)
for action in (0.5, 1.0, 25.0):  # a force of 25 is clipped to 1: the same next state as 1.0
    env.reset(seed=0)
    print(f"action {action:5}: next state {env.step(np.array([action]))[0]}")

# %% [markdown]
# The lab's policy is a Gaussian, a ~ N(μ(s), σ²), with a fixed **variance σ² = 5** (std √5 ≈ 2.24) and a
# mean μ(s) from a 4-64-1 ReLU network. The Gaussian is unbounded, the force is not, so whatever the network
# outputs, every sample beyond ±1 is silently turned into ±1 N.
#
# ### Exercise 1: how often does the policy hit the clip?
# For a ~ N(μ, σ²) compute P(|a| > 1) in closed form, as a function of μ and σ. (Hint: write it with the
# standard normal CDF Φ; `statistics.NormalDist().cdf` is Φ.) What is it for μ = 0 and σ² = 5?


# %%
def p_clipped(mu: float, sigma: float, bound: float = 1.0) -> float:
    """P(|a| > bound) for a ~ N(mu, sigma^2)."""
    ### BEGIN SOLUTION Exercise 1: return P(|a| > bound) for a ~ N(mu, sigma^2), with Φ = NormalDist().cdf
    phi = NormalDist().cdf
    return phi((-bound - mu) / sigma) + 1.0 - phi((bound - mu) / sigma)
    ### END SOLUTION


check.exercise_1(p_clipped)
print(f"P(|a| > 1) for mu = 0, sigma^2 = 5: {p_clipped(0.0, SIGMA):.4f}")

# %% [markdown]
# Check your formula against sampling (the sampling error of a frequency is √(p(1−p)/n)):

# %%
rng = np.random.default_rng(0)
check_mus = (0.0, 1.0, 3.0)
sampled = {mu: float(np.mean(np.abs(mu + SIGMA * rng.standard_normal(MC_SAMPLES)) > 1.0)) for mu in check_mus}
z_scores = {
    mu: (sampled[mu] - p_clipped(mu, SIGMA))
    / math.sqrt(p_clipped(mu, SIGMA) * (1 - p_clipped(mu, SIGMA)) / MC_SAMPLES)
    for mu in check_mus
}
print(
    pd.DataFrame(
        {"closed form": {m: p_clipped(m, SIGMA) for m in check_mus}, "sampled": sampled, "z": z_scores}
    )
)

mus = np.linspace(-4, 4, 161)
curve = pd.concat(
    pd.DataFrame({"policy mean μ": mus, "P(|a| > 1)": [p_clipped(m, s) for m in mus], "std": label})
    for s, label in ((SIGMA, "σ = √5 (the lab)"), (1.0, "σ = 1"), (0.3, "σ = 0.3"))
)
line_plot(
    curve,
    out / "p_clipped",
    title="Share of Gaussian actions the ±1 N clip saturates",
    x="policy mean μ",
    y="P(|a| > 1)",
    hue="std",
    xlabel="policy mean μ(s) (action units = N)",
    ylabel="P(|a| > 1)",
    points=[(m, sampled[m], "sampled" if m == 0 else "") for m in check_mus],
)
# %%
claims.check(
    "clip_probability",
    source="reference lab_setups §1.2 (derived)",
    min_scale="smoke",
    statement="with variance 5 and mean 0, about 65% of the lab's Gaussian actions are clipped to ±1 N; "
    "the closed form matches sampling",
    expected="2Φ(-1/√5) = 0.6547; |z| < 4 against sampling at μ = 0, 1, 3",
    measured=[round(p_clipped(0.0, SIGMA), 4), *[round(z, 2) for z in z_scores.values()]],
    holds=abs(p_clipped(0.0, SIGMA) - 0.6547) < 1e-4 and all(abs(z) < 4 for z in z_scores.values()),
)
recent(1)

# %% [markdown]
# So at μ = 0 two thirds of the exploratory pushes are full ±1 N pushes. Now let us see what a few policies
# achieve. The untrained network starts with N(0, 1) weights (the lab's starter code); a hand-tuned linear
# feedback a = 0.5x + ẋ + 20θ + 3θ̇ shows that ±1 N *is* enough to balance the pole for all 500 steps.
# The last two rows add the lab's exploration noise N(0, 5) to that controller, at its gain and at 8× its gain.

# %%
untrained, _ = initial_policy(ReinforceConfig(), seed=0)
gains = np.array([0.5, 1.0, 20.0, 3.0])
reference_policies = {
    "zero force": lambda o, r: np.zeros(1),
    "uniform ±1": lambda o, r: r.uniform(-1, 1, size=1),
    "N(0, 5)": lambda o, r: SIGMA * r.standard_normal(1),
    "network, sampled": untrained.act,
    "network, mean": lambda o, r: untrained.act_deterministic(o),
    "linear": lambda o, r: np.array([gains @ o]),
    "linear + noise": lambda o, r: np.array([gains @ o]) + SIGMA * r.standard_normal(1),
    "8× linear + noise": lambda o, r: np.array([8 * gains @ o]) + SIGMA * r.standard_normal(1),
}
reference = pd.concat(
    rollouts(act, ROLLOUT_EPISODES, seed=0).assign(policy=name) for name, act in reference_policies.items()
)
bar_chart(
    reference,
    out / "reference_policies",
    title="Continuous cart-pole: returns of hand-written policies",
    x="policy",
    y="return",
    ylabel="episode return (steps survived, max 500)",
)
reference_table = reference.groupby("policy", sort=False)[
    ["return", "mean_abs_action", "clip_fraction"]
].mean()
reference_table.round(3)

# %%
ref = reference_table["return"]
failing = ["zero force", "uniform ±1", "N(0, 5)", "network, sampled"]
claims.check(
    "linear_feedback_balances",
    source="seed 001 §1.1 (the env); this lab",
    min_scale="smoke",
    statement="±1 N is enough: a linear feedback balances for 500 steps, while zero force, random actions and "
    "the untrained network fall within ~100 steps",
    expected="linear feedback 500; the other four < 100",
    measured={k: float(ref[k]) for k in ["linear", *failing]},
    holds=bool(ref["linear"] == 500 and ref[failing].max() < 100),
)
gaussian = reference[reference["policy"] == "N(0, 5)"]
steps = gaussian["length"].sum()
rollout_clip = float((gaussian["clip_fraction"] * gaussian["length"]).sum() / steps)
rollout_z = (rollout_clip - p_clipped(0.0, SIGMA)) / math.sqrt(
    p_clipped(0.0, SIGMA) * (1 - p_clipped(0.0, SIGMA)) / steps
)
claims.check(
    "rollout_clip_fraction",
    source="reference lab_setups §1.2 (derived)",
    min_scale="smoke",
    statement="in the env, the share of N(0, 5) actions beyond ±1 equals the closed form of Exercise 1",
    expected="|z| < 4 against 0.6547 (binomial error over the steps)",
    measured=[round(rollout_clip, 4), round(rollout_z, 2)],
    holds=abs(rollout_z) < 4,
)
recent(2)

# %% [markdown]
# Notice the last two rows: with the lab's fixed noise (σ² = 5) the good controller falls early, but a
# controller with 8× the gain survives much longer: a mean far beyond ±1 saturates the clip and drowns the
# noise. Keep this in mind for Part 4.
#
# ## Part 2. Returns-to-go
# REINFORCE (seed 002, eq. 1) updates once per episode of length T with
# θ ← θ + α (1/T) Σ_t ∇ log π(a_t|s_t) · v_t, where v_t = r_t + γ r_{t+1} + γ² r_{t+2} + … is the
# discounted return-to-go (γ = 0.98). The variants replace v_t by v_t − B (constant baseline, eq. 3),
# by (v_t − mean v)/std v over the episode (standardized returns, eq. 2) or by v_t − V(s_t) with a learned
# value network V (eq. 4).
#
# ### Exercise 2: compute v_t and the standardized returns
# Write `returns_to_go(rewards, gamma)` with a single backward loop (O(T)), and `standardized(v, eps)`.


# %%
def returns_to_go(rewards, gamma: float) -> np.ndarray:
    """v_t = r_t + γ r_{t+1} + γ² r_{t+2} + ..., one entry per reward."""
    ### BEGIN SOLUTION Exercise 2: one backward loop, v_t = r_t + gamma * v_{t+1}, returning an array like rewards
    out, running = np.zeros(len(rewards)), 0.0
    for t in reversed(range(len(rewards))):
        running = rewards[t] + gamma * running
        out[t] = running
    return out
    ### END SOLUTION


def standardized(v: np.ndarray, eps: float = 1e-8) -> np.ndarray:
    """(v - mean v) / (std v + eps) over one episode (seed 002 eq. 2)."""
    ### BEGIN SOLUTION Exercise 2: return (v - mean v) / (std v + eps), population std
    return (v - v.mean()) / (v.std() + eps)
    ### END SOLUTION


check.exercise_2(returns_to_go, standardized)
### BEGIN HIDDEN TESTS
long_episode = np.arange(500)  # graders: the cart-pole's 500 rewards of +1, against the closed form
assert np.allclose(returns_to_go(np.ones(500), 0.98), (1 - 0.98 ** (500 - long_episode)) / (1 - 0.98))
### END HIDDEN TESTS

# %% [markdown]
# Check against pglab's own functions on random rewards, and against the closed form for the cart-pole's
# constant +1 reward: v_t = (1 − γ^(T−t)) / (1 − γ), which never exceeds 1/(1 − γ) = 50.

# %%
gamma = ReinforceConfig().gamma
random_rewards = np.random.default_rng(1).normal(size=300)
T = 500
closed_form = (1 - gamma ** (T - np.arange(T))) / (1 - gamma)
errors = {
    "vs discounted_returns": np.abs(
        returns_to_go(random_rewards, gamma) - discounted_returns(random_rewards, gamma)
    ).max(),
    "vs standardize": np.abs(standardized(random_rewards) - standardize(random_rewards, 1e-8)).max(),
    "vs closed form (+1 reward, T = 500)": np.abs(returns_to_go(np.ones(T), gamma) - closed_form).max(),
}
print({k: f"{v:.1e}" for k, v in errors.items()}, f"  max v_t = {returns_to_go(np.ones(T), gamma).max():.3f}")
claims.check(
    "returns_to_go",
    source="seed 002 eq. 1-2; Sutton & Barto §13.3",
    min_scale="smoke",
    statement="the exercise's returns-to-go and standardized returns equal pglab's and the closed form "
    "(1-γ^(T-t))/(1-γ); with γ = 0.98 no return-to-go exceeds 50",
    expected="max abs difference < 1e-9; max v_t < 50",
    measured=[float(e) for e in errors.values()] + [float(closed_form.max())],
    holds=max(errors.values()) < 1e-9 and closed_form.max() < 50,
)
recent(1)

# %% [markdown]
# Two consequences for the baselines of Task 1: a typical v_t at the start of training (episodes of
# 20–50 steps) is around 10–20, and a constant baseline of 80 (seed 002's best) is larger than *every*
# return-to-go, so every weight v_t − 80 is negative.
#
# ## Part 3 (Task 1). Four REINFORCE variants
# The configs below are the lab's starter agent: Gaussian policy with variance 5, one hidden layer of 64, Adam
# with lr 5e-3, γ = 0.98, one update per episode with the loss averaged over the episode's steps. "B = …" are
# constant baselines: seed 001's B = 20 and seed 002's larger B = 50 and 80; "learned V(s)" fits a 4-64-1 value
# network to the returns-to-go (its own Adam, lr 1e-2) and uses v_t − V(s_t).

# %%
base = ReinforceConfig(episodes=EPISODES, test_episodes=TEST_EPISODES)
variants = {
    "no baseline": base,
    "B = 20": replace(base, baseline="constant", baseline_value=20.0),
    "B = 50": replace(base, baseline="constant", baseline_value=50.0),
    "B = 80": replace(base, baseline="constant", baseline_value=80.0),
    "standardized": replace(base, baseline="standardized"),
    "learned V(s)": replace(base, baseline="learned"),
}
start = time.perf_counter()
task1 = run_sweep(variants, seeds=range(N_RUNS), workers=WORKERS)
print(f"Task 1: {len(task1.runs)} runs ({task1.trained} trained now) in {time.perf_counter() - start:.0f} s")
learning_curve(
    task1.episodes,
    out / "task1_learning_curves",
    window=WINDOW,
    max_return=500,
    title="seed 002 Fig. 1: REINFORCE variants on the continuous cart-pole",
    ylabel="training episode return",
)

# %%
bar_chart(
    task1.scalars,
    out / "task1_test_returns",
    x="variant",
    y="test_mean_return",
    title=f"REINFORCE after {EPISODES} episodes: deterministic test return ({TEST_EPISODES} episodes)",
    ylabel="mean test return (mean action)",
    order=list(variants),
)
# the batched engine trains many runs at once: its compute per run is the batch's time / runs in the batch
task1_scalars = task1.scalars.assign(
    train_s=task1.scalars.get("amortized_train_wall_s", task1.scalars["train_wall_s"]).fillna(
        task1.scalars["train_wall_s"]
    )
)
summary = task1_scalars.groupby("variant", sort=False).agg(
    test_return=("test_mean_return", "mean"),
    test_return_sd=("test_mean_return", "std"),
    train_s_per_run=("train_s", "mean"),
)
summary["train_return_last_window"] = (
    task1.episodes[task1.episodes["episode"] >= EPISODES - WINDOW]
    .groupby("variant", sort=False)["return"]
    .mean()
)
summary["env_steps_per_run"] = task1.episodes.groupby("variant", sort=False)["length"].sum() / N_RUNS
summary.round(1)

# %% [markdown]
# Training returns (sampled actions, σ² = 5) stay far below test returns (mean action): the exploration
# noise itself knocks the pole over, as the hand-written controller showed in Part 1.
#
# ## Questions 1.1 and 1.2: how to choose B, and why a baseline helps
# For a *fixed* policy the update direction from one episode is a random vector. A baseline is supposed to
# leave its mean alone (E[∇ log π(a|s)] = 0, so E[B ∇ log π] = 0) and shrink its variance. We measure both at
# the untrained policy: sample many episodes, record each episode's gradient estimate
# ĝ_B = (1/T) Σ_t (v_t − B) ∇ log π(a_t|s_t) for a grid of B (one pass gives all B, since ĝ_B is linear in B),
# and compute the total variance tr Cov(ĝ_B) over episodes.
#
# ### Exercise 3: the variance-optimal constant baseline
# Per episode, ĝ_B = w − B p with w = (1/T) Σ_t v_t ∇ log π and p = (1/T) Σ_t ∇ log π (vectors over the
# policy's parameters), so tr Cov(ĝ_B) is a parabola in B. Write `best_baseline(samples)` returning its
# minimiser B*, where `samples.weighted` holds w and `samples.plain` holds p, one row per episode.


# %%
def best_baseline(samples: ScoreSamples) -> float:
    """The constant B minimising tr Cov(weighted - B * plain) over episodes."""
    ### BEGIN SOLUTION Exercise 3: set d/dB tr Cov(w - B p) = 0 and return the minimising B as a float
    w = samples.weighted - samples.weighted.mean(axis=0)
    p = samples.plain - samples.plain.mean(axis=0)
    return float((w * p).sum() / (p * p).sum())
    ### END SOLUTION


check.exercise_3(best_baseline)

# %%
grad_samples = {seed: score_samples(base, seed, GRAD_EPISODES) for seed in range(GRAD_SEEDS)}
b_grid = np.array([0, 5, 10, 15, 20, 25, 30, 40, 50, 65, 80])
variance = pd.DataFrame(
    [
        {"B": b, "total variance": total_variance(s.weighted - b * s.plain), "initial policy": f"run {seed}"}
        for seed, s in grad_samples.items()
        for b in b_grid
    ]
)
best_b = {seed: best_baseline(s) for seed, s in grad_samples.items()}
mean_v = {
    seed: float((s.return_mean * s.lengths).sum() / s.lengths.sum()) for seed, s in grad_samples.items()
}
line_plot(
    variance,
    out / "q1_gradient_variance_vs_B",
    hue="initial policy",
    logy=True,
    title="Q1.1: variance of one episode's REINFORCE gradient at the untrained policy",
    x="B",
    y="total variance",
    xlabel="constant baseline B",
    ylabel="tr Cov(ĝ_B) (log scale)",
    vlines=[(best_b[0], f"best B = {best_b[0]:.1f}"), (mean_v[0], f"mean v_t = {mean_v[0]:.1f}")],
)
relative = variance.pivot(index="B", columns="initial policy", values="total variance")
relative = relative / relative.loc[0]
print("variance relative to B = 0:\n", relative.loc[[10, 20, 50, 80]].round(2))
print(
    "variance-optimal B:",
    {k: round(v, 1) for k, v in best_b.items()},
    " step-weighted mean v_t:",
    {k: round(v, 1) for k, v in mean_v.items()},
)

# %%
cut = 1 / relative.loc[[10, 20]]  # how many times smaller than at B = 0
grow = relative.loc[[50, 80]]  # how many times larger than at B = 0
markdown(
    "**Answer to Q1.2 (why a baseline helps).** At the untrained policy a constant B of 10–20 cuts the variance "
    f"of the per-episode gradient by a factor of {cut.min().min():.1f}–{cut.max().max():.1f} (table above), "
    "without changing its mean (but see below), so each update points more reliably uphill and the same learning "
    "rate makes steadier progress (Task 1 tests whether baselines beat no baseline). The intuition: with +1 "
    "rewards every v_t is positive, so *without* a baseline every action taken gets reinforced and only the "
    "*amount* differs; with v_t − B, actions followed by shorter-than-typical survival are pushed down and "
    "longer-than-typical ones up.\n\n"
    "**Answer to Q1.1 (how to choose B).** The variance is a parabola in B with its minimum at "
    "B* = tr Cov(ĝ_0, ĝ_1') / tr Var(ĝ_1') (Exercise 3; ĝ_1' = (1/T) Σ ∇ log π), here "
    f"{min(best_b.values()):.1f}–{max(best_b.values()):.1f}, somewhat below the step-averaged return-to-go of the "
    f"current policy ({min(mean_v.values()):.1f}–{max(mean_v.values()):.1f}; both lines in the figure). So choose B "
    "of the size of a typical v_t *under the current policy*: small at the start, approaching 1/(1 − γ) = 50 once "
    "the pole is balanced for 500 steps, which means a good constant B goes stale as the policy improves. This is "
    "exactly what the learned baseline V(s) does, per state and tracking the policy. Standardized returns are a "
    "third kind: the episode's own mean of v_t acts as a per-episode baseline and the division by the episode's "
    "std rescales every step (an adaptive step size).\n\n"
    "But then why would B = 50 and B = 80 learn well although they *multiply* the initial gradient variance by "
    f"{grow.min().min():.1f}–{grow.max().max():.1f}? A likely part of the answer is the 1/T. Since T depends on "
    "the actions, the score-function identity gives E[(1/T) Σ_t ∇ log π(a_t|s_t)] = ∇ E[1/T] ≠ 0, so with the "
    "lab's per-step mean a constant baseline adds the term −B ∇ E[1/T] to the expected update: a push towards "
    "**longer episodes**, an extra survival bonus of strength B. With the plain sum over steps (Sutton & Barto's "
    "REINFORCE) the mean is exactly zero. We test this on the same samples: the mean of (1/T) Σ ∇ log π along a "
    "direction estimated from the other half of the episodes, as a z-score (≈ N(0, 1) if the mean is 0). "
    "(Whether this bonus is what makes large B learn well is a hypothesis; see the Discussion.)"
)

# %%
bias_z = pd.DataFrame(
    [
        {
            "initial policy": f"run {seed}",
            "per-step mean (lab, 1/T)": split_half_z(s.plain),
            "sum over steps": split_half_z(s.plain * s.lengths[:, None]),
        }
        for seed, s in grad_samples.items()
    ]
).set_index("initial policy")
bias_z.round(2)

# %%
v20 = [relative.loc[20, c] for c in relative.columns]
v80 = [relative.loc[80, c] for c in relative.columns]
claims.check(
    "baseline_reduces_variance",
    min_scale="default",
    n=GRAD_SEEDS,
    figure="q1_gradient_variance_vs_B",
    source="seed 002 §2; Sutton & Barto §13.4",
    statement="at the untrained policy a constant baseline B = 20 reduces the variance of the per-episode "
    "REINFORCE gradient",
    expected="tr Cov(ĝ_20) / tr Cov(ĝ_0) < 1 for every initial policy",
    measured=[round(v, 3) for v in v20],
    holds=max(v20) < 1,
)
claims.check(
    "best_B_near_mean_return",
    min_scale="default",
    n=GRAD_SEEDS,
    figure="q1_gradient_variance_vs_B",
    source="seed 001 §2.4 (B ≈ mean return)",
    statement="the variance-optimal constant baseline lies between 5 and 30, near the mean return-to-go "
    "of the current (untrained) policy, far below seed 002's best B = 80",
    expected="5 < B* < 30",
    measured={f"B* run {k}": round(v, 1) for k, v in best_b.items()}
    | {f"mean v run {k}": round(v, 1) for k, v in mean_v.items()},
    holds=all(5 < b < 30 for b in best_b.values()),
)
# %%
claims.check(
    "large_B_increases_variance",
    min_scale="default",
    n=GRAD_SEEDS,
    figure="q1_gradient_variance_vs_B",
    source="seed 002 §2 (B = 80 plateau); this lab",
    statement="B = 80 (above every return-to-go) increases the gradient variance at the untrained policy",
    expected="tr Cov(ĝ_80) / tr Cov(ĝ_0) > 2",
    measured=[round(v, 2) for v in v80],
    holds=min(v80) > 2,
)
claims.check(
    "per_step_mean_bias",
    min_scale="default",
    n=GRAD_SEEDS,
    figure="q1_gradient_variance_vs_B",
    source="this lab (seed 002 eq. 3 with the starter's per-step mean)",
    statement="with the per-step mean loss a constant baseline is not neutral: E[(1/T) Σ ∇ log π] ≠ 0, "
    "while the sum over steps has mean 0",
    expected="split-half z > 3 for the per-step mean, |z| < 3 for the sum, every initial policy",
    measured=bias_z.round(2).to_dict(orient="list"),
    holds=bool((bias_z["per-step mean (lab, 1/T)"] > 3).all() and (bias_z["sum over steps"].abs() < 3).all()),
)
recent(4)

# %% [markdown]
# And the learning outcomes of Task 1, against the two reports (seed 002: the naive version is the worst,
# standardizing helps a little, constant baselines help more, increasingly with B up to a plateau near 80).

# %% [markdown]
# Each claim below declares its rule before looking at the numbers: A beats B when the 95% interval of mean
# test return(A) − mean test return(B) (BCa bootstrap ∪ Welch's t), over the N_RUNS independent runs of each
# arm, lies above 0 (`pglab.stats.Ordering`); below 0 is "not reproduced", an interval containing 0 is
# "inconclusive".

# %%
test = summary["test_return"]
test_runs = task1.scalars.set_index(["variant", "seed"])["test_mean_return"]
higher = Ordering()


def beats(a: str, b: str):
    """The Ordering decision "variant a has a higher mean test return than variant b"."""
    return higher.decide(runs_of(test_runs, a), runs_of(test_runs, b), names=(a, b))


others = [v for v in variants if v != "no baseline"]
claims.reproduction(
    "no_baseline_worst",
    source="seed 002 Fig. 1; seed 001 §5.1",
    statement="REINFORCE without a baseline has the lowest test return of the variants",
    decision=all_of(
        [beats(v, "no baseline") for v in others],
        "for every other variant V: " + higher.describe("V", "no baseline"),
    ),
    measured=test.round(1).to_dict(),
    figure="task1_test_returns",
)
claims.reproduction(
    "constant_beats_none",
    source="seed 001 §5.2; seed 002 Fig. 1",
    statement="a constant baseline B = 20 beats no baseline",
    decision=beats("B = 20", "no baseline"),
    figure="task1_test_returns",
)
recent(2)

# %%
claims.reproduction(
    "standardized_vs_constant",
    source="seed 002 Fig. 1",
    statement="standardizing returns helps, but less than a constant baseline: no baseline < standardized < B = 20",
    decision=all_of([beats("standardized", "no baseline"), beats("B = 20", "standardized")]),
    measured=[round(test[k], 1) for k in ("no baseline", "standardized", "B = 20")],
    figure="task1_test_returns",
)
claims.reproduction(
    "larger_B_better",
    source="seed 002 Fig. 1 (B in {20, 50, 80}, plateau near 80)",
    statement=f"a larger constant baseline gives a better test return: B = 80 above B = 20 after {EPISODES} "
    "episodes (replications/robot_learning_002 tests the same on seed 002's own 30 × 50,000-episode protocol)",
    decision=beats("B = 80", "B = 20"),
    measured=[round(test[f"B = {b}"], 1) for b in (20, 50, 80)],
    figure="task1_test_returns",
)
claims.reproduction(
    "learned_baseline_best",
    source="seed 002 eq. 4 (state-dependent baseline); Sutton & Barto §13.4",
    statement="a learned state-value baseline beats every constant baseline and no baseline",
    decision=all_of(
        [beats("learned V(s)", v) for v in variants if v != "learned V(s)"],
        "for every other variant V: " + higher.describe("learned V(s)", "V"),
    ),
    measured=round(test["learned V(s)"], 1),
    figure="task1_test_returns",
)
recent(3)

# %% [markdown]
# ## Questions 2.1 and 2.2: an unbounded action space with a +1 survival reward
# Imagine the clip removed (`action_bound=None`: the force is whatever the policy samples). The reward still
# only says "+1, you survived". Take the linear feedback of Part 1, scale its gains by c, add the lab's
# exploration noise, and measure return and mean |force| (a cheap stand-in for the family of policies REINFORCE
# moves through; Part 1 showed that the fixed noise rewards large gains). The third setting adds the
# **action penalty** of Q2.2 to the reward: r = 1 − 0.01 a² per step (`action_penalty=0.01`).

# %%
scales = (0.5, 1, 2, 4, 8, 16, 32)
settings = {
    "±1 N clip, +1 reward": {},
    "unbounded, +1 reward": {"action_bound": None},
    "unbounded, reward 1 - 0.01 a²": {"action_bound": None, "action_penalty": 0.01},
}
gain_rows = []
for c in scales:
    noisy = lambda o, r, c=c: np.array([c * gains @ o]) + SIGMA * r.standard_normal(1)  # noqa: E731
    for name, kwargs in settings.items():
        episodes = rollouts(noisy, GAIN_EPISODES, seed=0, **kwargs)
        gain_rows.append(
            {
                "gain scale c": c,
                "setting": name,
                "return": episodes["return"].mean(),
                "length": episodes["length"].mean(),
                "mean |action|": episodes["mean_abs_action"].mean(),
            }
        )
# %%
gain = pd.DataFrame(gain_rows)
line_plot(
    gain,
    out / "q2_return_vs_gain",
    title="Q2.1: return of c × linear feedback + N(0, 5) noise",
    x="gain scale c",
    y="return",
    hue="setting",
    logx=True,
    xlabel="gain scale c (log)",
    ylabel="mean episode return",
    ylim=(-200, 520),
)
line_plot(
    gain[gain["setting"] == "unbounded, +1 reward"],
    out / "q2_force_vs_gain",
    title="Q2.1: the force those policies apply without a clip",
    x="gain scale c",
    y="mean |action|",
    logx=True,
    logy=True,
    xlabel="gain scale c (log)",
    ylabel="mean |force| per step (N, log)",
    hlines=[(1.0, "the lab's clip: 1 N")],
)
gain.pivot(index="gain scale c", columns="setting", values="return").assign(
    **{
        "mean |force| unbounded (N)": gain[gain["setting"] == "unbounded, +1 reward"].set_index(
            "gain scale c"
        )["mean |action|"]
    }
).round(1)

# %% [markdown]
# (The penalised return at c = 32 is far below the plot's axis, see the table. The penalty changes the *score*
# of these fixed policies, not their forces, so the force plot shows the unbounded setting only.)
#
# **Answer to Q2.1.** With +1 per step the return only measures survival: in the unbounded setting a controller
# that pushes with ~2 N and one that slams the cart with over a hundred newtons on average get the *same* return
# of 500 (at c = 32 the high gain makes the 50 Hz control loop chatter: the force flips sign every step with
# growing amplitude while the cart and pole barely move).
# Nothing in the objective prefers the gentle one, and the fixed exploration noise actively rewards larger gains
# (Part 1). A Gaussian policy also has no upper limit: a rarely visited state can produce an arbitrarily large
# mean. On a physical cart that means currents and forces beyond what motors, gears and the track can take,
# violent oscillation, and damage that, unlike a simulated episode, is not undone by `reset()`.
#
# **Answer to Q2.2.** Make large actions cost something: the penalty r = 1 − k a² turns "survive" into "survive
# gently". Above, with k = 0.01, the return peaks at moderate gains and collapses for the violent controller, so
# a learner now has a reason to keep forces small. Other soft limits (seed 002): squash the output
# (e.g. a = F_max tanh(μ) or a logarithmic transform), learn or lower the variance (less noise to overpower), or
# add a regulariser on |μ(s)| to the loss. None of them puts a hard clip on the action.

# %%
g = gain.set_index(["setting", "gain scale c"])
plain, penal = "unbounded, +1 reward", "unbounded, reward 1 - 0.01 a²"
claims.check(
    "survival_reward_blind_to_force",
    source="seed 002 §2.1 (Q2.1)",
    min_scale="smoke",
    statement="without a clip, the +1 survival reward gives (almost) the same return to a controller with "
    "≥ 20× the mean force",
    expected="unbounded: return(c=32) ≥ 0.95 return(c=2) and mean |a|(c=32) ≥ 20 mean |a|(c=2)",
    measured=[round(g.loc[(plain, c), k], 1) for c in (2, 32) for k in ("return", "mean |action|")],
    holds=bool(
        g.loc[(plain, 32), "return"] >= 0.95 * g.loc[(plain, 2), "return"]
        and g.loc[(plain, 32), "mean |action|"] >= 20 * g.loc[(plain, 2), "mean |action|"]
    ),
)
claims.check(
    "action_penalty_prefers_gentle",
    source="seed 002 §2.1 (Q2.2: penalty in the reward)",
    min_scale="smoke",
    statement="with the action penalty 1 - 0.01 a², the violent controller scores far below the gentle one",
    expected="penalised return(c=32) < penalised return(c=2)",
    measured=[round(g.loc[(penal, c), "return"], 1) for c in (2, 32)],
    holds=bool(g.loc[(penal, 32), "return"] < g.loc[(penal, 2), "return"]),
)
recent(2)

# %% [markdown]
# ## Question 3: discrete actions
# Policy gradients need only log π(a|s) and its gradient, so a categorical policy (softmax over action logits)
# drops in for the Gaussian; the rest of REINFORCE is unchanged. `ReinforceConfig` builds one automatically for a
# `Discrete` action space. We train it on gymnasium's CartPole-v1 (two actions: push left or right with 10 N).

# %%
discrete_base = ReinforceConfig(
    env_id="CartPole-v1", episodes=DISCRETE_EPISODES, test_episodes=DISCRETE_TEST_EPISODES
)
discrete = {
    "B = 20": replace(discrete_base, baseline="constant"),
    "learned V(s)": replace(discrete_base, baseline="learned"),
}
start = time.perf_counter()
q3 = run_sweep(discrete, seeds=range(DISCRETE_RUNS), workers=WORKERS)
print(f"Q3: {len(q3.runs)} runs ({q3.trained} trained now) in {time.perf_counter() - start:.0f} s")
learning_curve(
    q3.episodes,
    out / "q3_discrete_learning_curves",
    window=max(WINDOW // 4, 1),
    max_return=500,
    title="Q3: REINFORCE with a categorical policy on CartPole-v1",
    ylabel="training episode return",
)
q3.scalars.groupby("variant")[["test_mean_return", "train_wall_s"]].mean().round(1)

# %% [markdown]
# **Answer to Q3.** Yes: nothing in the derivation of the policy gradient needs continuous actions. What changes
# or becomes a problem: (i) the output layer and the sampling step (one logit per action; `Categorical` instead of
# `Normal`); (ii) exploration is no longer a tunable σ but the softmax's own probabilities, which can collapse
# to a near-deterministic choice early and stop exploring (an entropy bonus counters this); (iii) a large action
# set needs many logits and many samples before the good actions are tried, and discretising a continuous force
# throws away its ordering (a 9.9 N push is as "different" from 10 N as −10 N is); (iv) small parameter changes
# can flip which action is most probable, so the behaviour can change abruptly. Here, with two actions and
# ±10 N pushes, the curves and test returns above show how far REINFORCE gets in its budget.

# %%
block = max(DISCRETE_EPISODES // 6, 1)  # 50 of the default 300 episodes
q3_runs = q3.episodes.groupby(["variant", "seed"])
q3_first = q3_runs.apply(lambda run: run.nsmallest(block, "episode")["return"].mean())
q3_last = q3_runs.apply(lambda run: run.nlargest(block, "episode")["return"].mean())
learned_more = Ordering(paired=True)
claims.reproduction(
    "discrete_reinforce_learns",
    source="seed 002 §2.1 (Q3); Sutton & Barto §13.3",
    statement=f"REINFORCE with a categorical policy learns CartPole-v1: in each variant the mean return of the "
    f"last {block} training episodes is above that of the first {block}",
    decision=all_of(
        [
            learned_more.decide(
                runs_of(q3_last, v), runs_of(q3_first, v), names=(f"last {block}", f"first {block}")
            )
            for v in discrete
        ]
    ),
    measured={v: [round(q3_first[v].mean(), 1), round(q3_last[v].mean(), 1)] for v in discrete},
    figure="q3_discrete_learning_curves",
)
recent(1)

# %% [markdown]
# ## Task 4: PPO with Stable-Baselines3
# PPO (SB3 defaults, seed 002 Table 1) on the same continuous cart-pole for 50,000 env steps. PPO learns the
# variance of its Gaussian (std 1 at the start) and uses a critic with GAE(λ) instead of Monte-Carlo returns.

# %%
start = time.perf_counter()
ppo = run_sweep(
    {"SB3 PPO": SB3PPOConfig(total_timesteps=PPO_STEPS, test_episodes=PPO_TEST_EPISODES)},
    seeds=range(PPO_RUNS),
    workers=WORKERS,
)
print(f"Task 4: {len(ppo.runs)} runs ({ppo.trained} trained now) in {time.perf_counter() - start:.0f} s")
comparison = pd.concat(
    [
        summary[["test_return", "train_s_per_run", "env_steps_per_run"]],
        pd.DataFrame(
            {
                "test_return": ppo.scalars["test_mean_return"].mean(),
                "train_s_per_run": ppo.scalars["train_wall_s"].mean(),
                "env_steps_per_run": ppo.scalars["env_steps"].mean(),
            },
            index=["SB3 PPO"],
        ),
    ]
)
bar_chart(
    pd.concat([task1.scalars, ppo.scalars]),
    out / "task4_ppo_vs_reinforce",
    x="variant",
    y="test_mean_return",
    title="seed 002 Fig. 2: test return, REINFORCE variants vs PPO",
    ylabel="mean test return (mean action)",
    order=[*variants, "SB3 PPO"],
)
comparison.round(1)

# %% [markdown]
# **Question 4 (compare reward and time with REINFORCE).** Read the table above. PPO reaches (nearly) the maximum
# test return from a fraction of the env steps REINFORCE consumes, and its learning curve is far steadier: it
# reuses each batch of 2048 steps for 10 epochs of minibatch updates, its critic gives a low-variance advantage
# per step (instead of one noisy Monte-Carlo return per episode), and the clipped objective prevents
# destructive updates. Wall-clock time is a different story here: pglab trains all REINFORCE runs of a sweep
# together in one vectorised numpy engine, so a REINFORCE run costs only seconds of compute, while SB3 steps one
# env through torch. Which method is "faster" in seconds depends on the implementation; in samples it does not.

# %% [markdown]
# "Fewer samples" needs a return to reach: we take the env's own `reward_threshold` (475, as for gymnasium's
# CartPole-v1) and count, per run, the env steps until the mean training return of 10 consecutive episodes
# first reaches it. (Gymnasium's "solved" averages 100 episodes; at 500 steps each that would be PPO's whole
# budget.) Both methods get the same horizon, PPO's budget: a run that has not reached 475 within it counts as
# the whole budget, whichever method it belongs to. The competitor is the REINFORCE variant with the fewest
# median steps; the rule compares medians (robust to the capped runs).

# %%
threshold = gym.spec("pglab/ContinuousCartPole-v0").reward_threshold
to_threshold = steps_to_return(
    pd.concat([task1.episodes, ppo.episodes]), threshold=threshold, window=10, cap=PPO_STEPS
)
reinforce_steps = to_threshold.drop("SB3 PPO", level="variant").groupby("variant").median()
fastest_reinforce = reinforce_steps.idxmin()
best_reinforce = summary["test_return"].idxmax()
test_runs = pd.concat([test_runs, ppo.scalars.set_index(["variant", "seed"])["test_mean_return"]])
claims.reproduction(
    "ppo_beats_reinforce",
    source="seed 002 Fig. 2; seed 001 §5.4",
    statement=f"PPO with SB3 defaults ({PPO_STEPS} env steps) reaches a higher test return than the best "
    f"REINFORCE variant ({best_reinforce}) after {EPISODES} episodes",
    decision=beats("SB3 PPO", best_reinforce),
    measured={
        "SB3 PPO": round(test_runs["SB3 PPO"].mean(), 1),
        best_reinforce: round(test[best_reinforce], 1),
    },
    figure="task4_ppo_vs_reinforce",
)
# %%
claims.reproduction(
    "ppo_fewer_samples",
    source="seed 002 Fig. 2-3 (actor-critic methods need far fewer episodes); threshold: the env's reward_threshold",
    statement=f"PPO needs fewer env steps than REINFORCE ({fastest_reinforce}, the fastest variant) until the "
    f"mean training return of 10 consecutive episodes reaches {threshold:g}; runs that do not reach it within "
    f"{PPO_STEPS} steps count as {PPO_STEPS}",
    decision=Ordering(higher_is_better=False, statistic="median").decide(
        runs_of(to_threshold, "SB3 PPO"),
        runs_of(to_threshold, fastest_reinforce),
        names=("PPO", fastest_reinforce),
    ),
    measured={
        variant: {
            "median steps": float(to_threshold[variant].median()),
            "runs reaching it": f"{int((to_threshold[variant] < PPO_STEPS).sum())}/{len(to_threshold[variant])}",
        }
        for variant in ("SB3 PPO", fastest_reinforce)
    },
    figure="task4_ppo_vs_reinforce",
)
recent(2)

# %% [markdown]
# ## Claims

# %%
print(f"whole notebook: {time.perf_counter() - notebook_start:.0f} s")
claims.write(out)
claims  # noqa: B018  (display the table)

# %% [markdown]
# ## Discussion
# **What agrees with the sources.** The environment facts are exact: the lab's variance-5 Gaussian sends
# 2Φ(−1/√5) ≈ 65% of its actions into the ±1 N clip at μ = 0 (confirmed by sampling and in the env), and ±1 N
# is enough to balance the pole (a linear feedback survives all 500 steps), so the task is hard for the
# learner, not for the actuator. Task 1 tests the ordering of seed 002 Fig. 1 and seed 001 §5 (no baseline
# worst, standardized returns a little better, constant baselines better still, larger B better up to a
# plateau) and the learned value baseline that seed 002 only discusses (eq. 4); Task 4 tests PPO against the
# best REINFORCE variant in test return and in env steps until the env's reward threshold. Each of those is a
# reproduction decided by the 95% interval of a difference over independent runs (the claims table above has
# n, the interval and the verdict; the numbers are rendered below). The larger-B claim is also tested on seed
# 002's own protocol (30 runs × 50,000 episodes) in `replications/robot_learning_002`; the two can disagree,
# because this lab stops after a few thousand episodes, where seed 002's curves still rise.
#
# **Where we differ or add.** (1) Budgets: seed 002 used 30 runs × 50,000 episodes (window 500), seed 001 one
# run of 1,000 episodes; this lab runs `N_RUNS` runs × `EPISODES` episodes (their values at this scale are in
# the numbers below; `paper` runs seed 002's protocol).
# (2) Seed 002 explains the gain from large B by variance reduction. Our measurement at the untrained policy
# disagrees: the variance-optimal constant is far below 80, and B = 80 multiplies the gradient variance many
# times over. With the starter's per-step mean loss, a constant baseline is not neutral (E[(1/T) Σ ∇ log π] ≠ 0,
# while the sum over steps has mean 0): it adds −B ∇E[1/T], a survival bonus. That this bonus, not variance,
# explains any large-B gain is our hypothesis; we did not train a sum-over-steps variant to test it
# (`ReinforceConfig` has no such option). (3) Q2 is answered with hand-written controllers under the lab's
# noise, not with trained REINFORCE policies: the +1 reward cannot tell a gentle controller from a chattering
# one with many times its mean force, and the action penalty can. (4) Seed 002 reports actor-critic methods
# reaching higher reward "in a fraction of the time"; in env steps that is the claim tested here, in wall-clock
# pglab's batched numpy REINFORCE engine and SB3's torch PPO differ too much as implementations for the
# comparison to say much about the algorithms.

# %%
verdict = {c.id: c.verdict for c in claims.items}
test_text = ", ".join(f"{k} {v:.0f}" for k, v in test.items())
ppo_median, reinforce_median = to_threshold["SB3 PPO"].median(), reinforce_steps[fastest_reinforce]
z_step, z_sum = bias_z.iloc[:, 0], bias_z.iloc[:, 1]
markdown(
    f"**The numbers behind the discussion** ({claims.scale} scale, {N_RUNS} runs × {EPISODES} episodes per "
    f"REINFORCE variant, {PPO_RUNS} PPO runs × {PPO_STEPS} steps). Mean test returns: {test_text}; SB3 PPO "
    f"{test_runs['SB3 PPO'].mean():.0f}. No baseline ends at a training return of "
    f"{summary.loc['no baseline', 'train_return_last_window']:.0f} (last {WINDOW} episodes).\n\n"
    f"Verdicts: no baseline worst *{verdict['no_baseline_worst']}*; B = 20 above none "
    f"*{verdict['constant_beats_none']}*; none < standardized < B = 20 *{verdict['standardized_vs_constant']}*; "
    f"B = 80 above B = 20 *{verdict['larger_B_better']}*; learned V(s) best *{verdict['learned_baseline_best']}*; "
    f"PPO above {best_reinforce} *{verdict['ppo_beats_reinforce']}*; PPO fewer steps to {threshold:g} "
    f"*{verdict['ppo_fewer_samples']}* (median {ppo_median:.0f} vs {reinforce_median:.0f} for "
    f"{fastest_reinforce}, capped at {PPO_STEPS}).\n\n"
    f"At the untrained policy the variance-optimal B* is {min(best_b.values()):.1f}–{max(best_b.values()):.1f}, "
    f"B = 80 multiplies the gradient variance by {min(v80):.1f}–{max(v80):.1f}, and the split-half z of the "
    f"per-step mean is {z_step.min():.1f}–{z_step.max():.1f} (sum over steps: {z_sum.min():.1f}–{z_sum.max():.1f})."
)
