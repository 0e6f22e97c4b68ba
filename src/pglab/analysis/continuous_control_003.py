"""Helpers of ``replications/continuous_control_003.py`` (seed 003): the DPG-vs-stochastic-PG bandit of slide 33,
the env steps each learner needs to reach a return threshold, and the per-run summaries its claims are decided
on (one number per run, :mod:`pglab.stats`). Nothing here trains a learner."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
import torch
from torch import nn

from pglab.algos.ddpg import dpg_objective
from pglab.stats import (
    Decision,
    Equivalence,
    Ordering,
    Threshold,
    final_performance,
    runs_of,
    time_to_threshold,
    valid_only_if,
)
from pglab.validation import check_choice, check_real


def steps_to_threshold(eval_table: pd.DataFrame, threshold: float) -> pd.DataFrame:
    """Per run (``variant``, ``seed``): the first evaluated env step whose ``eval_return`` >= ``threshold``.

    Columns: variant, seed, steps (NaN if never reached), budget (the run's last evaluated env step), reached,
    steps_or_budget (steps, or the budget for runs that never reached it: a lower bound, censored).
    """
    rows = []
    for (variant, seed), run in eval_table.groupby(["variant", "seed"], sort=False):
        run = run.sort_values("env_steps")
        hits = run.loc[run["eval_return"] >= threshold, "env_steps"]
        budget = float(run["env_steps"].max())
        steps = float(hits.iloc[0]) if len(hits) else math.nan
        rows.append(
            {
                "variant": variant,
                "seed": seed,
                "steps": steps,
                "budget": budget,
                "reached": bool(len(hits)),
                "steps_or_budget": steps if len(hits) else budget,
            }
        )
    return pd.DataFrame(rows)


def cosine_bandit(
    sigmas,
    *,
    theta: float = 0.4,
    k: float = 1.3,
    c: float = 2.0,
    states: tuple[float, ...] = (-1.5, -0.4, 0.3, 0.9, 2.0),
    n_samples: int = 200_000,
    seed: int = 0,
) -> pd.DataFrame:
    """Stochastic and deterministic policy gradients on a one-step bandit with a closed form.

    Reward r(s, a) = -(a - k s)^2 + c cos(a), states uniform on ``states``, policy a ~ N(theta s, sigma^2):
    exact stochastic PG  d/dtheta E[r] = mean_s[-2 (theta - k) s^2 - c exp(-sigma^2 / 2) s sin(theta s)]
    (E cos a = exp(-sigma^2/2) cos(theta s)); DPG = d/dtheta mean_s r(s, theta s), by :func:`dpg_objective` and
    autograd with the reward as a known critic. Per sigma, also the Monte Carlo mean, standard error and
    per-sample std of the likelihood-ratio estimator (a - theta s) s / sigma^2 r(s, a) and of the reparameterised
    (SVG) estimator s dr/da(s, a), both unbiased for the stochastic PG.
    """
    s = np.asarray(states, dtype=np.float64)
    actor = nn.Linear(1, 1, bias=False).double()
    with torch.no_grad():
        actor.weight.fill_(theta)

    def reward(obs, action):
        return -((action - k * obs) ** 2) + c * torch.cos(action)

    (dpg,) = torch.autograd.grad(dpg_objective(actor, reward, torch.as_tensor(s[:, None])), actor.weight)
    rng = np.random.default_rng(seed)
    rows = []
    for sigma in sigmas:
        states_mc = rng.choice(s, n_samples)
        a = theta * states_mc + sigma * rng.standard_normal(n_samples)
        r = -((a - k * states_mc) ** 2) + c * np.cos(a)
        likelihood_ratio = (a - theta * states_mc) * states_mc / sigma**2 * r
        reparameterised = states_mc * (-2 * (a - k * states_mc) - c * np.sin(a))
        exact = np.mean(-2 * (theta - k) * s**2 - c * np.exp(-(sigma**2) / 2) * s * np.sin(theta * s))
        row = {"sigma": sigma, "stochastic_pg": exact, "dpg": dpg.item(), "gap": abs(exact - dpg.item())}
        for name, samples in (("lr", likelihood_ratio), ("reparam", reparameterised)):
            row |= {
                f"{name}_mean": samples.mean(),
                f"{name}_se": samples.std() / math.sqrt(n_samples),
                f"{name}_sample_std": samples.std(),
            }
        rows.append(row)
    return pd.DataFrame(rows)


def censored_steps(reach: pd.DataFrame, budget: float) -> pd.Series:
    """Per (variant, seed): env steps to the threshold, a run that never reached it counted as ``budget``.

    ``reach`` is the table of ``steps_to_threshold`` (columns variant, seed, steps, reached). Counting every
    failure at one common budget (the largest of all arms) gives no arm credit for a short budget.
    """
    if (reach.loc[reach["reached"], "steps"] > budget).any():
        raise ValueError(
            f"budget {budget} is below a reached run's steps; pass the largest budget of all arms"
        )
    steps = reach["steps"].where(reach["reached"], budget)
    return pd.Series(steps.to_numpy(dtype=float), index=pd.MultiIndex.from_frame(reach[["variant", "seed"]]))


def per_run_mean(table: pd.DataFrame, column: str) -> pd.Series:
    """Per (variant, seed): the mean of ``column`` over a run's rows (e.g. the area under its eval curve)."""
    return table.groupby(["variant", "seed"])[column].mean()


def full_step_share(updates: pd.DataFrame) -> pd.Series:
    """Per variant: the share of TRPO updates whose first trial, the full natural-gradient step scaled to the
    KL boundary by the quadratic model, was accepted (``step_fraction`` 1 and ``accepted``)."""
    first = (updates["step_fraction"] == 1.0) & (updates["accepted"] == 1.0)
    return first.groupby(updates["variant"]).mean()


# --- Bias of approximate critics (seed 003 slides 25, 27, 35)
#
# The cosine bandit of :func:`cosine_bandit` with a critic Q_w fitted by least squares to sampled rewards, and
# three estimators of dJ/dtheta built from it: REINFORCE (the true reward), actor-critic (Q_w in place of the
# reward) and the value gradient (dQ_w/da da/dtheta at a = theta s + sigma eps, SVG(0)-style).

#: Estimators of dJ/dtheta; REINFORCE uses the true reward, the other two the fitted critic.
ESTIMATORS = ("REINFORCE", "actor-critic", "value gradient")
#: Critic families (features of (s, a)) fitted by least squares; the true reward is in none of them. All but
#: the off-policy one are fitted on samples of the policy itself.
CRITIC_FAMILIES = {
    "linear in a": "Q_w = w0 + w1 s + w2 s² + w3 a",
    "quadratic": "Q_w = w0 + w1 s + w2 s² + w3 a + w4 s a + w5 a² (no cos term)",
    "compatible": "Q_w = w ∇θ log π(a|s) = w (a − θ s) s / σ² (Sutton et al. 2000)",
    "quadratic, off-policy": "the quadratic family fitted on a behaviour policy a ~ N(0, 1) (a replay buffer)",
}
OFF_POLICY = ", off-policy"
#: The behaviour policy a ~ N(BEHAVIOUR_THETA s, BEHAVIOUR_SIGMA^2) off-policy critics are fitted on.
BEHAVIOUR_THETA, BEHAVIOUR_SIGMA = 0.0, 1.0
#: Gauss-Hermite nodes for expectations over a ~ N(theta s, sigma^2): exact for polynomials of degree < 80.
QUADRATURE_NODES = 40


@dataclass(frozen=True)
class CosineBandit:
    """r(s, a) = -(a - k s)^2 + c cos a, s uniform on ``states``, policy a ~ N(theta s, sigma^2).

    The defaults are :func:`cosine_bandit`'s. ``sigma`` is an argument of each method, ``theta`` is fixed.
    """

    theta: float = 0.4
    k: float = 1.3
    c: float = 2.0
    states: tuple[float, ...] = (-1.5, -0.4, 0.3, 0.9, 2.0)

    def reward(self, s: np.ndarray, a: np.ndarray) -> np.ndarray:
        return -((a - self.k * s) ** 2) + self.c * np.cos(a)

    def gradient(self, sigma: float) -> float:
        """The exact dJ/dtheta: mean_s[-2 (theta - k) s^2 - c exp(-sigma^2 / 2) s sin(theta s)]."""
        s = np.asarray(self.states)
        decay = math.exp(-(_sigma(sigma) ** 2) / 2)
        return float(np.mean(-2 * (self.theta - self.k) * s**2 - self.c * decay * s * np.sin(self.theta * s)))

    def score(self, s: np.ndarray, a: np.ndarray, sigma: float) -> np.ndarray:
        """d/dtheta log pi(a | s) = (a - theta s) s / sigma^2."""
        return (a - self.theta * s) * s / sigma**2

    def sample(self, n: int, sigma: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """``n`` on-policy pairs (s, a): s uniform on the states, a = theta s + sigma eps."""
        s = rng.choice(np.asarray(self.states), n)
        return s, self.theta * s + _sigma(sigma) * rng.standard_normal(n)

    def expect(self, f, sigma: float) -> np.ndarray:
        """E over s and a ~ N(theta s, sigma^2) of ``f(s, a)`` (arrays of shape (m,) or (m, p)), by
        Gauss-Hermite quadrature in a per state (exact for polynomials in a of degree < 2 QUADRATURE_NODES)."""
        nodes, weights = np.polynomial.hermite_e.hermegauss(QUADRATURE_NODES)
        s = np.repeat(np.asarray(self.states, dtype=float), len(nodes))
        a = self.theta * s + _sigma(sigma) * np.tile(nodes, len(self.states))
        w = np.tile(weights / math.sqrt(2 * math.pi), len(self.states)) / len(self.states)
        values = np.asarray(f(s, a), dtype=float)
        return np.tensordot(w, values, axes=(0, 0))


def _sigma(sigma: float) -> float:
    return check_real("CosineBandit", "sigma", sigma, 0.0, low_open=True)


def critic_features(
    family: str, s: np.ndarray, a: np.ndarray, bandit: CosineBandit, sigma: float
) -> tuple[np.ndarray, np.ndarray]:
    """The features phi(s, a) of a critic family (rows) and their action derivatives d phi / da."""
    check_choice("critic", "family", family, tuple(CRITIC_FAMILIES))
    family = family.removesuffix(OFF_POLICY)
    one, zero = np.ones_like(s), np.zeros_like(s)
    if family == "compatible":
        return bandit.score(s, a, sigma)[:, None], (s / sigma**2)[:, None]
    features = [one, s, s**2, a]
    slopes = [zero, zero, zero, one]
    if family == "quadratic":
        features += [s * a, a**2]
        slopes += [s, 2 * a]
    return np.stack(features, axis=1), np.stack(slopes, axis=1)


def fit_critic(features: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Least-squares weights w minimising |features w - targets|^2 (QR; ``features`` of full column rank)."""
    q, r = np.linalg.qr(features)
    return np.linalg.solve(r, q.T @ targets)


def fit_distribution(family: str, bandit: CosineBandit, sigma: float) -> tuple[CosineBandit, float]:
    """The policy (as a bandit with its theta) and sigma whose samples the critic family is fitted on."""
    if family.endswith(OFF_POLICY):
        return replace(bandit, theta=BEHAVIOUR_THETA), BEHAVIOUR_SIGMA
    return bandit, sigma


def population_critic(family: str, bandit: CosineBandit, sigma: float) -> np.ndarray:
    """The critic an infinite sample of its fit distribution fits: w* = E[phi phi^T]^-1 E[phi r] (quadrature)."""

    def moments(s, a):
        phi = critic_features(family, s, a, bandit, sigma)[0]
        return np.concatenate(
            [phi[:, :, None] * phi[:, None, :], (phi * bandit.reward(s, a)[:, None])[:, :, None]], 2
        )

    behaviour, behaviour_sigma = fit_distribution(family, bandit, sigma)
    m = behaviour.expect(moments, behaviour_sigma)
    return np.linalg.solve(m[:, :-1], m[:, -1])


def gradient_samples(
    family: str, w: np.ndarray, s: np.ndarray, a: np.ndarray, bandit: CosineBandit, sigma: float
) -> dict[str, np.ndarray]:
    """Per sample (s, a), each estimator of dJ/dtheta with the critic (family, w): REINFORCE score * r,
    actor-critic score * Q_w(s, a), value gradient dQ_w/da(s, a) * da/dtheta (= s)."""
    phi, slopes = critic_features(family, s, a, bandit, sigma)
    score = bandit.score(s, a, sigma)
    return {
        "REINFORCE": score * bandit.reward(s, a),
        "actor-critic": score * (phi @ w),
        "value gradient": s * (slopes @ w),
    }


def estimator_means(family: str, w: np.ndarray, bandit: CosineBandit, sigma: float) -> dict[str, float]:
    """The exact expectation of each estimator of :func:`gradient_samples` for a given critic (quadrature)."""

    def stacked(s, a):
        return np.stack(list(gradient_samples(family, w, s, a, bandit, sigma).values()), axis=1)

    return dict(zip(ESTIMATORS, bandit.expect(stacked, sigma).tolist(), strict=True))


def critic_bias_study(
    bandit: CosineBandit,
    sigmas,
    seeds,
    *,
    n_fit: int,
    n_batch: int,
    replications: int,
) -> pd.DataFrame:
    """Repeat the whole procedure: fit every critic family on ``n_fit`` samples of its fit distribution (the
    policy, or the behaviour policy), then estimate the gradient on ``n_batch`` fresh on-policy samples,
    ``replications`` times per (sigma, seed).

    One row per (sigma, seed, replication, family, estimator): ``estimate`` (the batch mean), ``sample_std``
    (the per-sample std in the batch), ``given_critic`` (the estimator's exact mean for that fitted critic) and
    ``exact`` (dJ/dtheta). REINFORCE does not use the critic: it appears once, with family "true reward".
    """
    rows = []
    for i, sigma in enumerate(sigmas):
        exact = bandit.gradient(sigma)
        for seed in seeds:
            rng = np.random.default_rng([seed, i])
            for rep in range(replications):
                # one fit sample per fit distribution (the policy, the behaviour policy), shared by its families
                distributions = dict.fromkeys(fit_distribution(f, bandit, sigma) for f in CRITIC_FAMILIES)
                fit_data = {d: d[0].sample(n_fit, d[1], rng) for d in distributions}
                s, a = bandit.sample(n_batch, sigma, rng)
                for family in CRITIC_FAMILIES:
                    s_fit, a_fit = fit_data[fit_distribution(family, bandit, sigma)]
                    w = fit_critic(
                        critic_features(family, s_fit, a_fit, bandit, sigma)[0], bandit.reward(s_fit, a_fit)
                    )
                    means = estimator_means(family, w, bandit, sigma)
                    for name, values in gradient_samples(family, w, s, a, bandit, sigma).items():
                        if name == "REINFORCE" and family != next(iter(CRITIC_FAMILIES)):
                            continue  # the same REINFORCE batch for every family: record it once
                        rows.append(
                            {
                                "sigma": sigma,
                                "seed": seed,
                                "replication": rep,
                                "family": "true reward" if name == "REINFORCE" else family,
                                "estimator": name,
                                "estimate": values.mean(),
                                "sample_std": values.std(ddof=1),
                                "given_critic": means[name],
                                "exact": exact,
                            }
                        )
    return pd.DataFrame(rows)


def per_seed_bias(study: pd.DataFrame) -> pd.DataFrame:
    """Per (sigma, family, estimator, seed), over its replications: the mean estimate, its relative bias
    (mean / exact - 1), the mean per-sample std and the spread (std across replications of the estimate)."""
    keys = ["sigma", "family", "estimator", "seed"]
    g = study.groupby(keys, sort=False)
    out = g.agg(
        estimate=("estimate", "mean"),
        sample_std=("sample_std", "mean"),
        spread=("estimate", "std"),
        given_critic=("given_critic", "mean"),
        exact=("exact", "first"),
    ).reset_index()
    out["relative_bias"] = out["estimate"] / out["exact"] - 1
    return out


# --- A3C (seed 003 slide 40): wall-clock to a return threshold


# ------------------------------------------------------------------------------------------------
# Section 7: A3C's three claims (seed 003 slide 40), the same on every env
# ------------------------------------------------------------------------------------------------

#: The arms of the A3C claims, as the sweeps label them.
A3C_2, A3C_1, A2C = "A3C, 2 workers", "A3C, 1 worker", "SB3 A2C"
A3C_CLAIMS = ("a3c_learns_without_replay", "a3c_two_workers_faster", "a3c_data_efficiency_like_a2c")


def a3c_claim_ids(suffix: str = "") -> tuple[str, str, str]:
    """The ids of the three A3C claims on one env: learns, two workers faster, like A2C (``suffix`` appended)."""
    return tuple(f"{claim}{suffix}" for claim in A3C_CLAIMS)


def a3c_claims(
    env_id: str,
    bar: float,
    bar_source: str,
    margin: float,
    margin_source: str,
    window: int,
    suffix: str = "",
) -> dict[str, tuple[str, str, Threshold | Ordering | Equivalence]]:
    """Seed 003 slide 40's three A3C claims on ``env_id``, as ``{id: (source, statement, rule)}``, declared before
    any run: the 2-worker test return is above ``bar`` (from ``bar_source``); the median wall-clock to a
    ``window``-episode moving training return of ``bar`` is lower with 2 workers than with 1; the 2-worker final
    training return is within ±``margin`` (from ``margin_source``) of SB3 A2C's."""
    if window < 1:
        raise ValueError(f"a3c_claims: window must be an int >= 1, got {window!r}")
    learns, faster, like_a2c = a3c_claim_ids(suffix)
    return {
        learns: (
            "seed 003 slide 40; Mnih et al. 2016 (A3C)",
            f"asynchronous actor-learners (A3C, 2 workers) learn {env_id} without a replay buffer"
            " (mean test return above the bar)",
            Threshold(bar, bar_source),
        ),
        faster: (
            "seed 003 slide 40; Mnih et al. 2016 (speed-up with the number of actor-learners)",
            f"on {env_id}, wall-clock to a {window}-episode moving training return of the bar drops from 1 to 2"
            " workers (this machine: 2 cores)",
            Ordering(higher_is_better=False, statistic="median"),
        ),
        like_a2c: (
            "seed 003 slide 40; Mnih et al. 2016 vs SB3's synchronous A2C",
            f"A3C (2 workers) is as data-efficient as A2C on {env_id} at matched env steps (final training return)",
            Equivalence(margin, margin_source),
        ),
    }


def best_trial(scalars: pd.DataFrame, value: str = "test_mean_return") -> tuple[pd.DataFrame, str]:
    """The tuning table (``value`` per trial and seed, and its mean over seeds) and the trial with the highest
    mean (the first listed on a tie)."""
    table = scalars.pivot(index="variant", columns="seed", values=value)
    table = table.reindex(pd.unique(scalars["variant"]))
    table["mean"] = table.mean(axis=1)
    return table, str(table["mean"].idxmax())


@dataclass(frozen=True)
class A3CMeasurements:
    """The per-run numbers the A3C claims are decided on, indexed by (variant, seed)."""

    test: pd.Series
    """Mean deterministic test return."""
    wall: pd.DataFrame
    """:func:`pglab.stats.time_to_threshold` of the runs (one row per run), censored at each run's training time."""
    censored: pd.Series
    """Wall-clock seconds to the bar, or the run's training time if it never got there."""
    final: pd.Series
    """Final training return (:func:`pglab.stats.final_performance`)."""
    load: pd.Series
    """1-minute load average at the run's start."""


def a3c_measurements(
    episodes: pd.DataFrame, scalars: pd.DataFrame, bar: float, window: int
) -> A3CMeasurements:
    """Per-run summaries of an A3C-vs-A2C sweep (``scalars`` indexed by variant and seed)."""
    wall = time_to_threshold(episodes, bar, window, scalars["train_wall_s"])
    return A3CMeasurements(
        test=scalars["test_mean_return"],
        wall=wall,
        censored=wall.set_index(["variant", "seed"])["wall_or_budget"],
        final=final_performance(episodes),
        load=scalars["load_average_1min"],
    )


def decide_a3c_claims(
    planned: dict, m: A3CMeasurements, cores: int, suffix: str = ""
) -> list[tuple[str, Decision, dict[str, float]]]:
    """(id, decision, measured) of the three A3C claims with ``suffix`` from their declared rules in
    ``planned``: the test return of 2 workers against the bar, the median wall-clock of 2 against 1 worker
    (inconclusive unless the runs' median 1-minute load at start is at most ``cores``: a busy machine's
    wall-clock measures the load), and the final training return of 2 workers against SB3 A2C."""
    learns, faster, like_a2c = a3c_claim_ids(suffix)
    arms = pd.unique(m.test.index.get_level_values("variant"))
    reached = m.wall.groupby("variant")["reached"].sum()
    timing = planned[faster][2].decide(
        runs_of(m.censored, A3C_2), runs_of(m.censored, A3C_1), names=(A3C_2, A3C_1)
    )
    return [
        (
            learns,
            planned[learns][2].decide(runs_of(m.test, A3C_2), name=A3C_2),
            {arm: float(runs_of(m.test, arm).mean()) for arm in arms},
        ),
        (
            faster,
            valid_only_if(
                timing,
                bool(m.load.median() <= cores),
                f"the median 1-min load average at the runs' start is at most the {cores} cores",
            ),
            {
                **{f"median s, {arm}": float(np.median(runs_of(m.censored, arm))) for arm in (A3C_1, A3C_2)},
                **{f"reached, {arm}": int(reached.loc[arm]) for arm in (A3C_1, A3C_2)},
                "mean 1-min load at start": float(m.load.mean()),
            },
        ),
        (
            like_a2c,
            planned[like_a2c][2].decide(runs_of(m.final, A3C_2), b=runs_of(m.final, A2C), names=(A3C_2, A2C)),
            {arm: float(runs_of(m.final, arm).mean()) for arm in arms},
        ),
    ]
