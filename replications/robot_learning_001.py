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
# # REINFORCE with and without a baseline: reward histories and test returns (seed 001 Figs. 3–5)
# Source: seed 001 (Figs. 3–5: reward history with a 100-episode average of REINFORCE without baseline, with a
# constant baseline b = 20 and with returns normalized to zero mean and unit variance; the test returns of
# 100 deterministic episodes it reports: 158.4 for b = 20 and 193.6, 134.6, 186.0 for three normalized runs),
# on the lab's continuous cart-pole (`pglab/ContinuousCartPole-v0`: CartPole-v1 dynamics, one real action
# clipped to ±1 N, at most 500 steps, +1 per step).
#
# The algorithm is the lab's REINFORCE (`pglab.algos.reinforce.ReinforceConfig`: Gaussian policy with fixed
# variance 5, 4-64-1 ReLU mean network, Adam lr 5e-3, γ = 0.98, one update per episode), trained with the
# starter's 1,000 episodes at default scale and seed 001's longer 10,000-episode runs at paper scale. Seed 001
# shows one run per variant; here several seeds are trained so that the comparison has error bars. Beside
# the figures' numbers, the notebook decides what seed 001's text reads off them: the plateaus near episodes
# 300 and 700 (§5.1–5.2) and "normalization stabilises training" (§5.3).

# %% tags=["parameters"]
from pglab.experiment import scaled

RUNS = scaled(smoke=2, default=30, paper=30)  # runs per variant (seed 001: 1 to 3; 30 as seed 002's figures)
EPISODES = scaled(smoke=30, default=1_000, paper=10_000)  # training episodes (seed 001: 1,000 and 10,000)
AVG_WINDOW = scaled(smoke=10, default=100, paper=100)  # the figures' moving average (seed 001: 100 episodes)
PLATEAU_AT = scaled(
    smoke=(10, 30), default=(300, 700), paper=(300, 700)
)  # seed 001 §5.1–5.2's plateau episodes
CONTROL_AT = scaled(
    smoke=20, default=500, paper=500
)  # a control episode between them (b = 20: "steady progress")
PLATEAU_REACH = scaled(
    smoke=3, default=100, paper=100
)  # "near episode e": a window centred within ± this of e
WORKERS = scaled(smoke=1, default=None, paper=None)  # training processes (None: PGLAB_WORKERS or all cores)
# Seed 001's numbers for this budget (reference lab_setups.md §1.6): mean training reward per variant, test returns
REF_TRAIN = scaled(
    smoke={"no baseline": 31.15, "b = 20": 102.38, "normalized": 62.19},
    default={"no baseline": 31.15, "b = 20": 102.38, "normalized": 62.19},
    paper={"no baseline": 37.30, "b = 20": 123.60, "normalized": 53.03},
)
REF_TEST = scaled(
    smoke={"b = 20": [158.4], "normalized": [193.6, 134.6, 186.0]},
    default={"b = 20": [158.4], "normalized": [193.6, 134.6, 186.0]},
    paper={"b = 20": [276.9], "normalized": [68.3]},
)

# %%
import time
from dataclasses import replace
from functools import partial

import pandas as pd

from pglab.algos.reinforce import ReinforceConfig
from pglab.analysis.robot_learning_001 import plateau_profile, plateau_table
from pglab.analysis.stability import deviation_from_median, return_noise
from pglab.claims import (
    ClaimSpec,
    Comparison,
    claims_table,
    interval_text,
    record,
    verdict_of,
)
from pglab.notebook import markdown, start_notebook
from pglab.plots import bar_chart, learning_curve, line_plot, strip_box
from pglab.stats import Equivalence, Ordering, Threshold, final_performance
from pglab.sweep import run_sweep

nb = start_notebook("robot_learning_001")
out = nb.out
base = ReinforceConfig(episodes=EPISODES, test_episodes=100)
variants = {
    "no baseline": base,
    "b = 20": replace(base, baseline="constant", baseline_value=20.0),
    "normalized": replace(base, baseline="standardized"),
}
ORDER = list(variants)
SLUG = {label: label.replace(" ", "").replace("=", "") for label in ORDER}

# %% [markdown]
# ## The claims and their rules, declared before any run
# Each claim is decided on one number per run (defined below): its reward **noise** (and noise relative to
# its reward level), its **training mean** (mean reward over all its training episodes: the number seed 001
# reports) or its **test return** (100 deterministic episodes). The variants run on the same seeds, each seed
# driving the same initial policy and env stream in every variant, so orderings are **paired by seed**.
# Seed 001 reports a single run per variant (three for the normalized test) and no ±, so "matches seed 001"
# is an equivalence with a margin of ±50% of its number, stated as such: a single run's spread is unknown.
# Nothing is tuned: every hyperparameter is the lab's starter's.

# %%
PAIRED, LOWER = Ordering(paired=True), Ordering(paired=True, higher_is_better=False)
NEAR_SEED = Equivalence(0.5, "±50% of seed 001's single-run number (it reports no ±)", relative=True)
spec = partial(ClaimSpec, source="seed 001 Sec. 5 (reference §1.6)")
ORDER_SPECS = [
    spec(
        "baseline_less_noisy",
        source="seed 001 Fig. 4 vs Fig. 3",
        quantity="noise",
        statement="the b = 20 reward curve is less noisy than the no-baseline one",
        parts=(Comparison(LOWER, "b = 20", "no baseline"),),
        figure="noise",
    ),
    spec(
        "baseline_less_noisy_relative",
        source="seed 001 Fig. 4 vs Fig. 3",
        quantity="relative noise",
        statement="... also relative to the reward level",
        parts=(Comparison(LOWER, "b = 20", "no baseline"),),
    ),
    spec(
        "train_ordering",
        quantity="training mean",
        statement="mean training reward: b = 20 > normalized > no baseline",
        parts=(Comparison(PAIRED, "b = 20", "normalized"), Comparison(PAIRED, "normalized", "no baseline")),
        figure="all_runs_average",
    ),
    spec(
        "test_baselines_beat_none",
        source="seed 001 Sec. 5",
        quantity="test return",
        statement="both baselines test better than no baseline",
        figure="test_returns",
        parts=(Comparison(PAIRED, "b = 20", "no baseline"), Comparison(PAIRED, "normalized", "no baseline")),
    ),
]

# %% [markdown]
# ### Seed 001 §5.1–5.2: plateaus, and §5.3: "normalization stabilises training"
# Seed 001 sees "plateaus (e.g., between episodes 300-700)" in the no-baseline average and "little plateaus
# near the 300 episodes and near 700 episodes" in the otherwise "steady progress" of b = 20, each in one run.
# Per run, on `AVG_WINDOW`-episode blocks (`pglab.analysis.robot_learning_001`): the local slope at episode c is
# the change from the block before c to the block from c on, per episode; a **plateau near e** is a centre
# within ±`PLATEAU_REACH` episodes of e whose local slope is at most `PLATEAU_FRACTION` of the run's overall
# slope (first block to last block); a plateau **between** 300 and 700 is such a slope from the block at 300
# to the block ending at 700. A run without overall progress has no plateau. "Shows a plateau" is read as
# "more than half the runs show it" (seed 001 shows one run; the bar is this project's reading). Because noise
# alone makes some window look flat, the b = 20 plateaus must also be more frequent near 300/700 than near
# the control episode `CONTROL_AT` (paired by run).
#
# "Normalization stabilises training": standardized returns against none, within a run (reward **noise** and
# relative noise, as above, paired by seed) and across runs (**spread**: each run's absolute deviation of its
# final return, the mean of its last 10% of episodes, from its variant's median; unpaired, as spread belongs
# to a variant; the bootstrap keeps the median fixed, so its interval is slightly too narrow).

# %%
PLATEAU_FRACTION = 0.25  # a plateau: progress at most a quarter of the run's average rate
MOST_RUNS = Threshold(0.5, "more than half the runs (seed 001 shows one run; this project's bar)")
FIRST, LAST = PLATEAU_AT
NEAR = {e: f"b = 20 near {e}" for e in (FIRST, LAST, CONTROL_AT)}
BOTH, BETWEEN = f"b = 20 near {FIRST}/{LAST}", f"no baseline {FIRST}–{LAST}"
STABILITY_SPECS = [
    spec("none_plateau_300_700", source="seed 001 §5.1", quantity="plateau", figure="plateau_profile",
         statement=f"the no-baseline average plateaus between episodes {FIRST} and {LAST}",
         parts=(Comparison(MOST_RUNS, BETWEEN),)),
    spec("b20_plateaus_300_700", source="seed 001 §5.2", quantity="plateau", figure="plateau_profile",
         statement=f"the b = 20 average has little plateaus near episodes {FIRST} and {LAST}",
         parts=(Comparison(MOST_RUNS, NEAR[FIRST]), Comparison(MOST_RUNS, NEAR[LAST]))),
    spec("b20_plateaus_located", source="seed 001 §5.2", quantity="plateau", figure="plateau_profile",
         statement=f"... located there: more frequent near {FIRST}/{LAST} than near {CONTROL_AT} (steady progress)",
         parts=(Comparison(PAIRED, BOTH, NEAR[CONTROL_AT]),)),
    spec("normalized_less_noisy", source="seed 001 §5.3", quantity="noise", figure="normalization_noise",
         statement="normalization stabilises training: a less noisy reward curve than no baseline",
         parts=(Comparison(LOWER, "normalized", "no baseline"),)),
    spec("normalized_less_noisy_relative", source="seed 001 §5.3", quantity="relative noise",
         statement="... also relative to the reward level", parts=(Comparison(LOWER, "normalized", "no baseline"),)),
    spec("normalized_smaller_spread", source="seed 001 §5.3", quantity="spread", figure="final_return_spread",
         statement="normalization stabilises training: a smaller spread of final returns across runs",
         parts=(Comparison(Ordering(higher_is_better=False), "normalized", "no baseline"),)),
]  # fmt: skip

# %%
CLAIM_SPECS = [
    *ORDER_SPECS,
    *STABILITY_SPECS,
    *(
        spec(
            f"train_mean_{SLUG[label]}",
            quantity="training mean",
            figure="all_runs_average",
            statement=f"mean training reward of {label} matches seed 001's run ({ref})",
            parts=(Comparison(NEAR_SEED, label, target=ref),),
        )
        for label, ref in REF_TRAIN.items()
    ),
    *(
        spec(
            f"test_{SLUG[label]}",
            source="seed 001 Sec. 5.2–5.3",
            quantity="test return",
            figure="test_returns",
            statement=f"test return of {label} (100 deterministic episodes) matches seed 001's {refs}",
            parts=(Comparison(NEAR_SEED, label, target=sum(refs) / len(refs)),),
        )
        for label, refs in REF_TEST.items()
    ),
]
claims_table(CLAIM_SPECS)

# %%
t0 = time.perf_counter()
sweep = run_sweep(variants, range(RUNS), workers=WORKERS, desc="REINFORCE 001")
nb.record_runs("REINFORCE 001", sweep)
print(f"{len(sweep.runs)} runs, {sweep.trained} trained now, sweep took {time.perf_counter() - t0:.0f} s")
episodes = sweep.episodes.copy()
episodes["average"] = episodes.groupby(["variant", "seed"])["return"].transform(
    lambda r: r.rolling(AVG_WINDOW, min_periods=1).mean()
)

# %% [markdown]
# ## Figs. 3–5: reward history of one run per variant (seed 0)
# Raw episode reward and its trailing `AVG_WINDOW`-episode average, as in seed 001's figures.

# %%
for number, label in zip((3, 4, 5), ORDER, strict=True):
    run = episodes[(episodes["variant"] == label) & (episodes["seed"] == 0)]
    history = pd.concat(
        [
            run[["episode", "return"]].rename(columns={"return": "reward"}).assign(curve="episode reward"),
            run[["episode", "average"]]
            .rename(columns={"average": "reward"})
            .assign(curve=f"{AVG_WINDOW}-episode average"),
        ]
    )
    line_plot(
        history,
        out / f"fig{number}_history_{SLUG[label]}",
        title=f"seed 001 Fig. {number}: reward history, REINFORCE {label} (seed 0)",
        x="episode",
        y="reward",
        hue="curve",
        xlabel="episode",
        ylabel="total reward per episode",
        hlines=[(500, "maximum (500)")],
    )
learning_curve(
    episodes,
    out / "all_runs_average",
    window=AVG_WINDOW,
    max_return=500,
    hue_order=ORDER,
    title=f"seed 001 Figs. 3–5 over {RUNS} runs: {AVG_WINDOW}-episode average reward",
    xlabel="episode",
    ylabel="total reward per episode",
)

# %% [markdown]
# ## Noise and test returns
# Noise of a run: the standard deviation of its episode rewards around their trailing `AVG_WINDOW`-episode
# average, over the second half of training (what makes the raw curve look "noisy"). Because the spread of
# returns grows with their level, the relative noise (that std divided by the mean reward of the same
# episodes) is reported too. Test return: mean of 100 deterministic (mean-action) episodes after training.

# %%
per_run = return_noise(episodes, AVG_WINDOW).set_index(["variant", "seed"])
per_run = per_run.join(episodes.groupby(["variant", "seed"])["return"].mean().rename("train_mean"))
per_run["final_return"] = final_performance(episodes)
per_run["spread"] = deviation_from_median(per_run["final_return"])
per_run = per_run.join(sweep.scalars.set_index(["variant", "seed"])["test_mean_return"]).reset_index()
table = (
    per_run.groupby("variant")[["train_mean", "test_mean_return", "noise", "relative_noise"]]
    .agg(["mean", "min", "max"])
    .loc[ORDER]
    .round(2)
)
table["seed 001 train mean"] = pd.Series(REF_TRAIN)
table["seed 001 test"] = pd.Series({k: ", ".join(map(str, v)) for k, v in REF_TEST.items()})
bar_chart(
    per_run,
    out / "test_returns",
    title="seed 001 test: mean return of 100 deterministic episodes per run",
    x="variant",
    y="test_mean_return",
    ylabel="mean test return",
    order=ORDER,
)
bar_chart(
    per_run,
    out / "noise",
    title="seed 001 Figs. 3–5: reward noise (2nd half of training)",
    x="variant",
    y="noise",
    ylabel=f"std around the {AVG_WINDOW}-episode average",
    order=ORDER,
)
table

# %% [markdown]
# ## Does normalization stabilise training? (seed 001 §5.3)
# Left: each run's reward noise (within-run volatility). Right: each run's final return (mean of its last 10%
# of episodes); the width of a box is the spread across runs that `normalized_smaller_spread` decides.

# %%
for name, column, ylabel in (
    ("normalization_noise", "noise", f"std around the {AVG_WINDOW}-episode average (2nd half)"),
    ("final_return_spread", "final_return", "final return (mean of the last 10% of episodes)"),
):
    strip_box(
        per_run,
        out / name,
        title=f"seed 001 §5.3: {column.replace('_', ' ')} per run, {RUNS} runs per variant",
        x="variant",
        y=column,
        ylabel=ylabel,
        order=ORDER,
    )
per_run.groupby("variant")[["noise", "relative_noise", "final_return", "spread"]].mean().loc[ORDER].round(3)

# %% [markdown]
# ## Plateaus near episodes 300 and 700 (seed 001 §5.1–5.2)
# The fraction of runs whose local slope at each episode is at most `PLATEAU_FRACTION` of their overall slope
# (the definition declared above). If the plateaus seed 001 saw were a property of the algorithm, the curve
# would peak near the dashed lines; noise alone gives a flat profile.

# %%
plateau_args = dict(width=AVG_WINDOW, fraction=PLATEAU_FRACTION)
profile = plateau_profile(episodes, **plateau_args)
line_plot(
    profile,
    out / "plateau_profile",
    title=f"seed 001 §5.1–5.2: runs in a plateau at each episode ({RUNS} runs per variant)",
    x="episode",
    y="plateau_fraction",
    hue="variant",
    xlabel=f"episode (centre of two {AVG_WINDOW}-episode blocks)",
    ylabel=f"fraction of runs with slope ≤ {PLATEAU_FRACTION:g} × overall",
    vlines=[(e, f"episode {e}") for e in PLATEAU_AT],
    ylim=(0, 1),
)
plateaus = plateau_table(
    episodes, near=(FIRST, LAST, CONTROL_AT), between=PLATEAU_AT, reach=PLATEAU_REACH, **plateau_args
)
plateaus["progress"] = (plateaus["overall_slope"] > 0).astype(float)  # runs with overall progress
plateau_means = plateaus.groupby("variant").mean(numeric_only=True).drop(columns="seed").loc[ORDER]
plateau_means.round(3)

# %%
by_variant = plateaus.set_index(["variant", "seed"])
b20 = by_variant.loc["b = 20"]
plateau_values = pd.concat(
    {
        BETWEEN: by_variant.loc["no baseline", f"between_{FIRST}_{LAST}"],
        **{label: b20[f"near_{e}"] for e, label in NEAR.items()},
        BOTH: (b20[f"near_{FIRST}"] + b20[f"near_{LAST}"]) / 2,
    }
)

# %% [markdown]
# ## Claims
# Every statement of seed 001 decided by its rule declared above, on the per-run values of the table.

# %%
per_run_values = per_run.set_index(["variant", "seed"])
quantities = {
    "noise": "noise",
    "relative noise": "relative_noise",
    "training mean": "train_mean",
    "test return": "test_mean_return",
    "spread": "spread",
}
claims = nb.claims
record(
    claims, CLAIM_SPECS, {"plateau": plateau_values} | {q: per_run_values[c] for q, c in quantities.items()}
)
nb.finish()
claims

# %% [markdown]
# ## Discussion


# %%
def said(claim_id: str) -> str:
    claim = verdict_of(claims, claim_id)
    return f"**{claim.verdict}** (`{claim_id}`: {claim.measured}, 95% CI {interval_text(claim)})"


markdown(
    f"""Measured at this build's scale: {RUNS} runs × {EPISODES:,} episodes per variant (seed 001: one run
each). Seed 001's numbers are single runs, so "matches" is an equivalence within ±50% of its number.

- Ordering of the mean training reward (b = 20 > normalized > no baseline): {said("train_ordering")}.
- Training means against seed 001's: {", ".join(f"{label} {said('train_mean_' + SLUG[label])}" for label in ORDER)}.
- Test returns against seed 001's: {", ".join(f"{label} {said('test_' + SLUG[label])}" for label in REF_TEST)}.
- Both baselines test better than none: {said("test_baselines_beat_none")}.
- "The baseline curve is less noisy": {said("baseline_less_noisy")}; relative to the reward level:
  {said("baseline_less_noisy_relative")}.
- Plateaus (seed 001 §5.1–5.2): no baseline between {FIRST} and {LAST} {said("none_plateau_300_700")};
  {plateau_means.loc["no baseline", "progress"]:.0%} of its runs make any overall progress (mean overall slope
  {plateau_means.loc["no baseline", "overall_slope"]:.3f} per episode), and a run without progress has no
  plateau by the reading declared above. b = 20 near {FIRST} and {LAST} {said("b20_plateaus_300_700")};
  more often there than near the control episode {CONTROL_AT} {said("b20_plateaus_located")} (the profile
  figure shows how often windows this flat occur anywhere in a run).
- "Normalization stabilises training" (§5.3): less noisy {said("normalized_less_noisy")}, relative to the
  reward level {said("normalized_less_noisy_relative")}; smaller spread of final returns across runs
  {said("normalized_smaller_spread")}."""
)

# %% [markdown]
# On noise: the spread of episode returns grows with the reward level. A policy that sometimes balances for
# 200 steps and sometimes falls after 40 has a noisier history than one that always falls after 30–60. What a
# baseline reduces is the variance of the gradient estimate, not the spread of episode returns, so a calmer
# curve is not what the theory predicts; the verdicts above say what these runs show.
#
# The reference (§1.6) quotes a second set of test returns for the same 1,000-episode runs (27 / 132.9 / 68
# for no baseline / b = 20 / normalized) that differs from the ones in seed 001's text (158.4 for b = 20;
# 193.6, 134.6, 186.0 normalized); the seed's text is used here (the normalized target is the mean of its
# three runs).
#
# Test returns are higher than training returns for the variants that learn: the deterministic test policy
# applies the mean action, while in training the policy's std √5 ≈ 2.24 makes about 65% of actions hit the
# env's ±1 N clip, so training episodes are much noisier than the policy's mean behaviour.
