"""Summaries and figures of the seed 000 off-policy replication (notebook ``gac_offpolicy_000``).

Functions here turn :class:`pglab.sweep.SweepResult` tables (the ``trace`` tables and scalars of
:mod:`pglab.algos.offpolicy`) and the exact tools of :mod:`pglab.mdp` into tidy DataFrames, and draw the
figures that :mod:`pglab.plots` has no shape for: run-median curves with an interquartile band (reference
§6.6: online runs near lambda = 1 have heavy tails, so medians and failure counts are reported) and the
fixed-point / bias panels of F2. No algorithm code: learning lives in :mod:`pglab.algos.offpolicy`.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns

from pglab.envs.corridor import corridor_fixed_points, corridor_policy, corridor_score, short_corridor_mdp
from pglab.envs.counterexamples import imani_mdp
from pglab.mdp import (
    behaviour_distribution,
    evaluate_policy,
    excursion_objective,
    expected_actor_update,
    td_fixed_point,
    uniform_policy,
)
from pglab.plots import PALETTE, save, use_style
from pglab.stats import confidence_interval, final_performance, runs_of

KINDS = {"gac": "GAC(λ)", "offpac": "Off-PAC(λ) (Degris)"}
"""Labels of the two actor traces (``variant`` argument of :func:`pglab.envs.corridor.corridor_fixed_points`)."""

ABSORBED = 0.02
"""A corridor run counts as absorbed when its final Pr(right) is below ABSORBED or above 1 - ABSORBED
(the softmax gradient vanishes there, reference §6.7)."""


# --------------------------------------------------------------------------------------------------
# Short corridor (F1, F2)
# --------------------------------------------------------------------------------------------------


def corridor_start_value(p: float, gamma: float = 1.0) -> float:
    """v_p(S0) of the policy going right with probability p (-inf if the goal is never reached)."""
    if gamma == 1.0 and (p <= 0.0 or p >= 1.0):
        return -math.inf  # with gamma = 1 the value of never reaching the goal diverges
    return float(evaluate_policy(short_corridor_mdp(gamma), corridor_policy(p)).V[0])


def corridor_optimum(gamma: float = 1.0) -> tuple[float, float]:
    """(argmax_p v_p(S0), max v_p(S0)) by golden-section search on the exact values (2 - sqrt(2) at gamma 1)."""
    lo, hi = 1e-6, 1 - 1e-6
    ratio = (math.sqrt(5) - 1) / 2
    while hi - lo > 1e-12:
        a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
        if corridor_start_value(a, gamma) < corridor_start_value(b, gamma):
            lo = a
        else:
            hi = b
    p = 0.5 * (lo + hi)
    return p, corridor_start_value(p, gamma)


def relative_loss(p: float, gamma: float = 1.0) -> float:
    """(v* - v_p(S0)) / |v*|: the share of the optimal start value lost by going right with probability p."""
    _, v_star = corridor_optimum(gamma)
    return (v_star - corridor_start_value(p, gamma)) / abs(v_star)


@functools.lru_cache(maxsize=1024)
def analytic_fixed_point(lam: float, gamma: float = 1.0, variant: str = "gac") -> float:
    """The stable fixed point of Pr(right) of the exact expected update with a TD(lambda) critic
    (:func:`pglab.envs.corridor.corridor_fixed_points`); 1.0 when the update drives p all the way to 1."""
    points = corridor_fixed_points(lam, gamma, variant)
    if len(points) != 1:
        raise ValueError(f"expected one stable fixed point at lam={lam}, gamma={gamma}, got {points}")
    return 1.0 if points[0].boundary and points[0].x > 0.5 else points[0].x


def decreasing_crossing(func, level: float, lo: float, hi: float, tol: float = 1e-6) -> float:
    """The x in [lo, hi] where a decreasing ``func`` crosses ``level`` (bisection; func(lo) > level > func(hi))."""
    f_lo, f_hi = func(lo), func(hi)
    if not f_lo > level > f_hi:
        raise ValueError(f"level {level} is not crossed on [{lo}, {hi}]: func gives {f_lo} and {f_hi}")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if func(mid) > level else (lo, mid)
    return 0.5 * (lo + hi)


def bias_boundary_lambda(level: float, lo: float = 0.0, hi: float = 0.99, gamma: float = 1.0) -> float:
    """The lambda at which GAC(lambda)'s analytic fixed point of Pr(right) falls to ``level`` (it decreases
    in lambda): below it the fixed point lies above ``level``."""
    return decreasing_crossing(lambda lam: analytic_fixed_point(round(lam, 9), gamma), level, lo, hi)


def tail_means(frame: pd.DataFrame, value: str, x: str, fraction: float = 0.1) -> pd.Series:
    """Per (variant, seed): the mean of ``value`` over the last ``fraction`` of its rows ordered by ``x``
    (:func:`pglab.stats.final_performance` on a trace or evaluation table instead of episodes)."""
    return final_performance(frame.rename(columns={x: "episode"}), fraction=fraction, value=value)


def corridor_pr_right(trace: pd.DataFrame, state: str = "S0") -> pd.DataFrame:
    """Pr(right) of the target policy per (variant, seed, env_steps) from a corridor sweep's ``trace`` table.

    All corridor cells share one feature, so the policy is the same in every cell; ``state`` picks the row.
    """
    rows = trace[trace["state"] == state]
    return rows[["variant", "seed", "env_steps", "pi_right"]].rename(columns={"pi_right": "pr_right"})


def corridor_summary(scalars: pd.DataFrame, lam_of: Mapping[str, tuple[float, str]]) -> pd.DataFrame:
    """One row per corridor variant: median and quartiles over runs of the last-20% average of Pr(right)
    (reference §5), absorbed runs, the analytic fixed point and the relative loss in v(S0) at the median.

    ``lam_of`` maps a variant label to (lambda, ``"gac"`` or ``"offpac"``) for the analytic fixed point.
    """
    rows = []
    for variant, (lam, kind) in lam_of.items():
        part = scalars[scalars["variant"] == variant]
        tail, final = part["tail_pi_right_S0"], part["final_pi_right_S0"]
        median = float(tail.median())
        fixed = analytic_fixed_point(lam, 1.0, kind)
        rows.append(
            {
                "variant": variant,
                "kind": kind,
                "lambda": lam,
                "runs": len(part),
                "median_pr_right": median,
                "q25": float(tail.quantile(0.25)),
                "q75": float(tail.quantile(0.75)),
                "mean_pr_right": float(tail.mean()),
                "min_final_pr_right": float(final.min()),
                "max_final_pr_right": float(final.max()),
                "absorbed_at_0": int((final < ABSORBED).sum()),
                "absorbed_at_1": int((final > 1 - ABSORBED).sum()),
                "diverged": int(part["diverged"].sum()),
                "analytic_fixed_point": fixed,
                "median_minus_analytic": median - fixed if fixed < 1 else math.nan,
                "v_S0_at_median": corridor_start_value(median),
                "relative_loss_at_median": relative_loss(median),
                "relative_loss_analytic": relative_loss(fixed) if fixed < 1 else math.inf,
            }
        )
    return pd.DataFrame(rows)


def fixed_point_curve(lams: Sequence[float], gamma: float = 1.0) -> pd.DataFrame:
    """Analytic stable fixed points of Pr(right) against lambda for GAC(lambda) and Degris' Off-PAC(lambda)
    (TD(lambda) critic at its fixed point), with v(S0) there and its relative loss (inf when p -> 1)."""
    rows = []
    for kind in KINDS:
        for lam in lams:
            p = analytic_fixed_point(float(lam), gamma, kind)
            rows.append(
                {
                    "kind": kind,
                    "lambda": float(lam),
                    "pr_right": p,
                    "v_S0": corridor_start_value(p, gamma),
                    "relative_loss": relative_loss(p, gamma) if p < 1 else math.inf,
                }
            )
    return pd.DataFrame(rows)


def bias_vs_epsilon(epsilons: Sequence[float], gammas: Sequence[float]) -> pd.DataFrame:
    """Bias |p_lambda - p_1| of GAC(1 - eps)'s fixed point, where p_1 = GAC(1)'s fixed point = argmax J_b,
    beside the deck's bound shape gamma eps / (1 - gamma)^2 (constant 1; infinite at gamma = 1)."""
    rows = []
    for gamma in gammas:
        p_one = analytic_fixed_point(1.0, gamma)
        for eps in epsilons:
            p = analytic_fixed_point(1.0 - float(eps), gamma)
            rows.append(
                {
                    "gamma": float(gamma),
                    "epsilon": float(eps),
                    "pr_right": p,
                    "argmax_J_b": p_one,
                    "bias": abs(p - p_one),
                    "bound_shape": gamma * eps / (1 - gamma) ** 2 if gamma < 1 else math.inf,
                }
            )
    return pd.DataFrame(rows)


def loglog_slope(frame: pd.DataFrame, x: str, y: str) -> float:
    """Least-squares slope of log y against log x (1 means y proportional to x)."""
    return float(np.polyfit(np.log(frame[x].to_numpy()), np.log(frame[y].to_numpy()), 1)[0])


def _corridor_excursion_objective(mdp, d, theta: np.ndarray) -> float:
    """J_b of the corridor softmax policy with logits theta = (theta_left, theta_right)."""
    p = 1.0 / (1.0 + math.exp(theta[0] - theta[1]))
    return excursion_objective(mdp, corridor_policy(p), d)


def gac_gradient_check(ps: Sequence[float], gammas: Sequence[float], h: float = 1e-6) -> pd.DataFrame:
    """Expected GAC(lambda = 1) actor update against central finite differences of J_b(theta) on the corridor.

    theta = (theta_left, theta_right) of the softmax on the shared feature; J_b = d_b . V^pi under uniform
    behaviour. Three critics per point: the TD(0) and TD(1) fixed points and a deliberately wrong constant
    (V-hat = -3), since at lambda = 1 the critic is only a control variate (reference §3.4, T1).
    """
    rows = []
    for gamma in gammas:
        mdp = short_corridor_mdp(gamma)
        d = behaviour_distribution(mdp, uniform_policy(mdp))

        for p in ps:
            theta = np.array([0.0, math.log(p / (1 - p))])
            step = [h * e for e in np.eye(2)]
            fd = np.array(
                [
                    _corridor_excursion_objective(mdp, d, theta + dt)
                    - _corridor_excursion_objective(mdp, d, theta - dt)
                    for dt in step
                ]
            ) / (2 * h)
            pi, score = corridor_policy(p), corridor_score(p)
            critics = {
                "TD(0) fixed point": mdp.features @ td_fixed_point(mdp, pi, d, 0.0).w,
                "TD(1) fixed point": mdp.features @ td_fixed_point(mdp, pi, d, 1.0).w,
                "wrong constant -3": np.full(mdp.n_states, -3.0),
            }
            for name, values in critics.items():
                update = expected_actor_update(mdp, pi, score, d, 1.0, values, variant="gac")
                rows.append(
                    {
                        "gamma": gamma,
                        "p": p,
                        "critic": name,
                        "fd_dJ_dtheta_right": fd[1],
                        "gac_update_right": update[1],
                        "max_abs_error": float(np.max(np.abs(update - fd))),
                    }
                )
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------------------------------
# theta -> 2 theta (F3) and the Imani counterexample (F4)
# --------------------------------------------------------------------------------------------------


def theta_two_theta_frame(trace: pd.DataFrame) -> pd.DataFrame:
    """Per (variant, seed, env_steps): pi(a1|s1), pi(a1|s2) and |w| (the critic is (w, 2w); v_hat(s1) = w)."""
    wide = trace.pivot_table(
        index=["variant", "seed", "env_steps"], columns="state", values=["pi_a1", "v_hat"]
    )
    return pd.DataFrame(
        {
            "pi_a1_s1": wide[("pi_a1", "s1")],
            "pi_a1_s2": wide[("pi_a1", "s2")],
            "abs_w": wide[("v_hat", "s1")].abs(),
        }
    ).reset_index()


def theta_two_theta_summary(scalars: pd.DataFrame, gamma: float) -> pd.DataFrame:
    """One row per variant: medians of the last-20% averages of pi(a1|s), runs near the optimum (both > 0.99),
    the final |w| (median and max) and runs whose critic left [-1e6, 1e6] or stopped being finite."""
    rows = []
    for variant, part in scalars.groupby("variant", sort=False):
        final_w = part["final_v_hat_s1"].abs()
        rows.append(
            {
                "variant": variant,
                "runs": len(part),
                "median_pi_a1_s1": float(part["tail_pi_a1_s1"].median()),
                "median_pi_a1_s2": float(part["tail_pi_a1_s2"].median()),
                "runs_optimal": int(
                    ((part["final_pi_a1_s1"] > 0.99) & (part["final_pi_a1_s2"] > 0.99)).sum()
                ),
                "median_final_w": float(part["final_v_hat_s1"].median()),
                "max_abs_final_w": float(final_w.max()),
                "critic_blew_up": int(((final_w > 1e6) | part["diverged"].astype(bool)).sum()),
                "optimal_V": 1.0 / (1.0 - gamma),
            }
        )
    return pd.DataFrame(rows)


LOG10_NONFINITE = 308.0
"""log10 |w| recorded for a critic that overflowed (the largest float is about 1.8e308)."""


def theta_run_values(frame: pd.DataFrame, scalars: pd.DataFrame, fraction: float = 0.1) -> pd.DataFrame:
    """Per (variant, seed) of a theta -> 2 theta sweep: ``min_pi_a1``, the tail mean (last ``fraction`` of the
    snapshots of :func:`theta_two_theta_frame`) of min(pi(a1|s1), pi(a1|s2)), 1 only at the optimal policy;
    the tail means of pi(a1|s1), pi(a1|s2); and ``log10_abs_w`` of the final critic weight
    (:data:`LOG10_NONFINITE` if it overflowed)."""
    frame = frame.assign(min_pi_a1=frame[["pi_a1_s1", "pi_a1_s2"]].min(axis=1))
    out = pd.DataFrame({name: tail_means(frame, name, "env_steps", fraction) for name in
                        ("min_pi_a1", "pi_a1_s1", "pi_a1_s2")})  # fmt: skip
    final_w = scalars.set_index(["variant", "seed"])["final_v_hat_s1"].abs()
    finite = np.isfinite(final_w)
    log_w = np.log10(final_w.where(finite, 1.0).clip(lower=1e-300)).where(finite, LOG10_NONFINITE)
    out["log10_abs_w"] = log_w.reindex(out.index)
    return out


def imani_start_values(trace: pd.DataFrame) -> pd.DataFrame:
    """Exact v(s0) of every logged target policy of an Imani-counterexample sweep (linear solve in
    :mod:`pglab.mdp`), per (variant, seed, env_steps); every behaviour episode there lasts 2 steps."""
    mdp = imani_mdp()
    order = list(mdp.state_names)
    rows = []
    for (variant, seed, steps), part in trace.groupby(["variant", "seed", "env_steps"], sort=False):
        pi = part.set_index("state").loc[order, ["pi_a0", "pi_a1"]].to_numpy()
        rows.append(
            {
                "variant": variant,
                "seed": seed,
                "env_steps": steps,
                "behaviour_episodes": steps / 2,
                "v_s0": float(evaluate_policy(mdp, pi).V[0]),
                "pi_a0_s0": float(pi[0, 0]),
                "pi_a0_aliased": float(pi[1, 0]),
            }
        )
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------------


def lambda_colors(graded: Sequence[str], others: Sequence[str] = ()) -> dict[str, object]:
    """Colours for curves ordered by lambda: a sequential palette for ``graded`` (dark = small lambda;
    plasma without its pale yellow end) and black, grey, brown for up to three ``others``."""
    if len(others) > 3:
        raise ValueError(f"lambda_colors: at most 3 other labels, got {len(others)}")
    colors = dict(zip(graded, sns.color_palette("plasma", len(graded) + 1)[: len(graded)], strict=True))
    colors.update(zip(others, ("black", "tab:gray", "tab:brown"), strict=False))
    return colors


@dataclass(frozen=True)
class Panel:
    """One subplot of :func:`median_curves`: the column to draw and how to show it."""

    y: str
    ylabel: str
    title: str = ""
    ylim: tuple[float, float] | None = None
    logy: bool = False
    hlines: tuple[tuple[float, str], ...] = ()


def median_curves(
    df: pd.DataFrame,
    path: str | os.PathLike,
    *,
    title: str,
    panels: Sequence[Panel],
    x: str = "env_steps",
    xlabel: str = "behaviour steps",
    hue: str = "variant",
    unit: str = "seed",
    hue_order: Sequence[str] | None = None,
    dashed: Sequence[str] = (),
    colors: Mapping[str, object] | None = None,
    window: int = 1,
) -> Path:
    """Run-median curve per ``hue`` with the interquartile band over runs, one subplot per :class:`Panel`
    (same x). Each run is first smoothed with a sliding mean over ``window`` consecutive points; the
    ``dashed`` hue labels are drawn dashed; ``colors`` maps hue labels to colours (default: the package
    palette in ``hue_order``). Saves ``<path>.png`` and the medians and quartiles as ``<path>.csv``."""
    if window < 1:
        raise ValueError(f"median_curves: window must be >= 1, got {window}")
    use_style()
    order = list(hue_order) if hue_order is not None else list(dict.fromkeys(df[hue]))
    if colors is None:
        colors = dict(zip(order, sns.color_palette(PALETTE, len(order)), strict=True))
    fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 4.6), squeeze=False)
    rows = []
    for ax, panel in zip(axes[0], panels, strict=True):
        for label in order:
            part = df[df[hue] == label]
            if part.empty:
                continue
            wide = part.pivot_table(index=x, columns=unit, values=panel.y)
            wide = wide.rolling(window, min_periods=1).mean()
            median, q25, q75 = wide.median(axis=1), wide.quantile(0.25, axis=1), wide.quantile(0.75, axis=1)
            style = "--" if label in dashed else "-"
            ax.plot(
                wide.index,
                median,
                style,
                color=colors[label],
                lw=1.6,
                label=f"{label} ({wide.shape[1]} runs)",
            )
            ax.fill_between(wide.index, q25, q75, color=colors[label], alpha=0.2, lw=0)
            rows.append(
                pd.DataFrame(
                    {"panel": panel.y, hue: label, x: wide.index, "median": median, "q25": q25, "q75": q75}
                )
            )
        for i, (value, text) in enumerate(panel.hlines):  # labels alternate above / below their line
            ax.axhline(value, ls=":", color="black", lw=1.1)
            va = ("bottom", "top")[i % 2]
            ax.annotate(text, (ax.get_xlim()[1], value), fontsize="small", ha="right", va=va)
        if panel.logy:
            ax.set_yscale("log")
        if panel.ylim is not None:
            ax.set_ylim(*panel.ylim)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(panel.ylabel)
        ax.set_title(panel.title, fontsize="medium")
    fig.suptitle(title)
    fig.tight_layout()
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize="small", loc="center left", bbox_to_anchor=(1.0, 0.5))
    png = save(fig, path, pd.concat(rows, ignore_index=True) if rows else pd.DataFrame())
    plt.close(fig)
    return png


def fixed_point_figure(
    curve: pd.DataFrame,
    measured: pd.DataFrame,
    bias: pd.DataFrame,
    path: str | os.PathLike,
    *,
    title: str,
    references: Sequence[tuple[float, str]] = (),
) -> Path:
    """F2: (a) Pr(right) against lambda, analytic curves (:func:`fixed_point_curve`) and measured run-medians
    with interquartile bars (:func:`corridor_summary`); (b) relative loss in v(S0), same sources, log scale;
    (c) bias against eps = 1 - lambda, log-log, beside the bound shape (:func:`bias_vs_epsilon`)."""
    use_style()
    fig, (ax_p, ax_loss, ax_bias) = plt.subplots(1, 3, figsize=(18, 4.8))
    palette = sns.color_palette(PALETTE, 6)
    colors = dict(zip(KINDS, palette, strict=False))
    for kind, style in zip(KINDS, ("-", "--"), strict=True):
        part = curve[curve["kind"] == kind]
        label = f"{KINDS[kind]}, exact"
        ax_p.plot(part["lambda"], part["pr_right"], style, color=colors[kind], label=label)
        finite = part[np.isfinite(part["relative_loss"])]
        ax_loss.plot(finite["lambda"], 100 * finite["relative_loss"], style, color=colors[kind], label=label)
    for kind, part in measured.groupby("kind", sort=False):
        err = np.vstack([part["median_pr_right"] - part["q25"], part["q75"] - part["median_pr_right"]])
        label = f"{KINDS[kind]}, online (median, quartiles)"
        ax_p.errorbar(
            part["lambda"],
            part["median_pr_right"],
            yerr=err,
            fmt="o",
            color=colors[kind],
            capsize=3,
            label=label,
        )
        ax_loss.plot(
            part["lambda"], 100 * part["relative_loss_at_median"], "o", color=colors[kind], label=label
        )
    for i, (value, text) in enumerate(references):  # labels alternate above / below their line
        ax_p.axhline(value, ls=":", color="black", lw=1.0)
        ax_p.annotate(text, (0.0, value), fontsize="x-small", va=("bottom", "top")[i % 2])
    ax_p.set_xlabel("λ")
    ax_p.set_ylabel("Pr(right) at the end of learning")
    ax_p.set_title("(a) fixed point of Pr(right) against λ (γ = 1)", fontsize="medium")
    ax_p.legend(fontsize="x-small", loc="lower left", bbox_to_anchor=(0.0, 0.1))
    ax_loss.set_yscale("log")
    ax_loss.set_xlabel("λ")
    ax_loss.set_ylabel("relative loss in v(S0) vs v* = -11.657 (%)")
    ax_loss.set_title("(b) value lost by the biased fixed point (γ = 1)", fontsize="medium")
    ax_loss.legend(fontsize="x-small", loc="lower left")
    for i, (gamma, part) in enumerate(bias.groupby("gamma", sort=True)):
        label = f"|p_λ − argmax J_b|, γ = {gamma:g}"
        ax_bias.plot(part["epsilon"], part["bias"], "o-", color=palette[2 + i], ms=4, label=label)
        if gamma < 1:
            label = f"γε/(1−γ)², γ = {gamma:g}"
            ax_bias.plot(part["epsilon"], part["bound_shape"], ":", color=palette[2 + i], label=label)
    ax_bias.set_xscale("log")
    ax_bias.set_yscale("log")
    ax_bias.set_xlabel("ε = 1 − λ")
    ax_bias.set_ylabel("bias of the GAC(1 − ε) fixed point in Pr(right)")
    ax_bias.plot([], [], " ", label="γε/(1−γ)² at γ = 1: infinite (not drawn)")
    ax_bias.set_title("(c) bias against ε = 1 − λ (exact harness)", fontsize="medium")
    ax_bias.legend(fontsize="x-small", loc="lower right")
    fig.suptitle(title)
    fig.tight_layout()
    data = pd.concat(
        [curve.assign(source="analytic"), measured.assign(source="measured"), bias.assign(source="bias")],
        ignore_index=True,
    )
    png = save(fig, path, data)
    plt.close(fig)
    return png


# --------------------------------------------------------------------------------------------------
# Variance against lambda (the deck's "lambda = 1 - eps for less variance")
# --------------------------------------------------------------------------------------------------


def within_run_volatility(
    frame: pd.DataFrame,
    value: str,
    x: str,
    start_fraction: float = 0.5,
    by: Sequence[str] = ("variant", "seed"),
) -> pd.Series:
    """Per run: the mean absolute change of ``value`` between consecutive rows (ordered by ``x``) over the
    last ``1 - start_fraction`` of its rows (rows ``floor(n * start_fraction)`` on), indexed by ``by``.

    A measure of how much one run moves around once it has had time to settle (the noise of its updates),
    as opposed to the spread across runs of where they end.
    """
    if not 0 <= start_fraction < 1:
        raise ValueError(f"start_fraction must be in [0, 1), got {start_fraction!r}")

    def volatility(group: pd.DataFrame) -> float:
        values = group.sort_values(x)[value].to_numpy(dtype=float)
        tail = values[math.floor(len(values) * start_fraction) :]
        if len(tail) < 2:
            raise ValueError(f"within_run_volatility: a run has {len(tail)} rows in its tail, needs >= 2")
        return float(np.abs(np.diff(tail)).mean())

    return frame.groupby(list(by))[[x, value]].apply(volatility)


def _std(values: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.std(values, axis=axis, ddof=1)


def variance_by_lambda(volatility: pd.Series, final: pd.Series, lam_of: Mapping[str, float]) -> pd.DataFrame:
    """One row per variant of ``lam_of`` (label -> lambda): the mean within-run volatility over runs and the
    standard deviation over runs (ddof = 1) of the final values, each with its 95% bootstrap interval over
    runs (:func:`pglab.stats.confidence_interval`). Both Series are indexed by (variant, seed)."""
    rows = []
    for variant, lam in lam_of.items():
        vol, fin = runs_of(volatility, variant), runs_of(final, variant)
        vol_ci = confidence_interval((vol,), lambda v, axis=-1: np.mean(v, axis=axis))
        std_ci = confidence_interval((fin,), _std)
        rows.append(
            {
                "variant": variant,
                "lambda": lam,
                "runs": len(vol),
                "volatility": float(vol.mean()),
                "volatility_low": vol_ci[0] if vol_ci else math.nan,
                "volatility_high": vol_ci[1] if vol_ci else math.nan,
                "spread": float(_std(fin)),
                "spread_low": std_ci[0] if std_ci else math.nan,
                "spread_high": std_ci[1] if std_ci else math.nan,
            }
        )
    return pd.DataFrame(rows)


def variance_figure(
    table: pd.DataFrame, path: str | os.PathLike, *, title: str, volatility_label: str
) -> Path:
    """Two panels against lambda from :func:`variance_by_lambda`: (a) the mean within-run volatility and
    (b) the spread over runs of the final value, each with its 95% bootstrap interval over runs."""
    use_style()
    fig, axes = plt.subplots(1, 2, figsize=(12.4, 4.6))
    color = sns.color_palette(PALETTE, 1)[0]
    n = int(table["runs"].min())
    for ax, column, ylabel, panel in (
        (axes[0], "volatility", volatility_label, "(a) within a run: mean over runs"),
        (axes[1], "spread", "std over runs of the final Pr(right)", "(b) across runs: std over runs"),
    ):
        err = np.vstack([table[column] - table[f"{column}_low"], table[f"{column}_high"] - table[column]])
        ax.errorbar(
            table["lambda"],
            table[column],
            yerr=err,
            fmt="o-",
            color=color,
            capsize=3,
            label=f"GAC(λ), n = {n}",
        )
        ax.set_xlabel("λ")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{panel}, 95% bootstrap interval", fontsize="medium")
        ax.legend(fontsize="small")
    fig.suptitle(title)
    fig.tight_layout()
    png = save(fig, path, table)
    plt.close(fig)
    return png


# --------------------------------------------------------------------------------------------------
# Mountain Car step-size grid
# --------------------------------------------------------------------------------------------------


def step_size_label(alpha: float, beta: float) -> str:
    """The variant label of one grid cell."""
    return f"α={alpha:.3g}, β={beta:.3g}"


def step_size_grid(base, alphas: Sequence[float], betas: Sequence[float]) -> dict:
    """Copies of the config ``base`` with every (alpha, beta) pair, keyed by :func:`step_size_label`
    (alphas outer, betas inner); nothing else changes."""
    return {step_size_label(a, b): replace(base, alpha=a, beta=b) for a in alphas for b in betas}


def grid_table(per_run: pd.Series, configs: Mapping[str, object]) -> pd.DataFrame:
    """One row per grid cell: alpha, beta, runs, the median over runs of ``per_run`` (indexed by
    (variant, seed)) and every run's value (``run_values``, ordered by seed)."""
    rows = []
    for label, config in configs.items():
        values = runs_of(per_run, label)
        rows.append(
            {
                "variant": label,
                "alpha": config.alpha,
                "beta": config.beta,
                "runs": len(values),
                "median": float(np.median(values)),
                "run_values": ", ".join(f"{v:.0f}" for v in values),
            }
        )
    return pd.DataFrame(rows)


def best_cell(table: pd.DataFrame, tie_break: pd.Series | None = None) -> str:
    """The variant of the :func:`grid_table` cell with the lowest ``median``; ties go to the lowest
    ``tie_break`` (a value per variant, e.g. the median over runs of each run's mean over all evaluations),
    then to the smaller alpha, then to the smaller beta."""
    order = table.assign(tie=0.0 if tie_break is None else table["variant"].map(tie_break))
    return str(order.sort_values(["median", "tie", "alpha", "beta"]).iloc[0]["variant"])


def grid_heatmap(table: pd.DataFrame, path: str | os.PathLike, *, title: str, value_label: str) -> Path:
    """Heat map of ``median`` over the (alpha, beta) grid of :func:`grid_table`, every cell annotated."""
    use_style()
    wide = table.pivot(index="alpha", columns="beta", values="median").sort_index(ascending=False)
    fig, ax = plt.subplots(figsize=(7.2, 5.4))
    sns.heatmap(
        wide,
        annot=True,
        fmt=".0f",
        cmap="viridis_r",
        ax=ax,
        cbar_kws={"label": value_label},
        xticklabels=[f"{b:.3g}" for b in wide.columns],
        yticklabels=[f"{a:.3g}" for a in wide.index],
    )
    ax.set_xlabel("actor step size β (before division by the active features)")
    ax.set_ylabel("critic step size α (before division)")
    ax.set_title(title, fontsize="medium")
    fig.tight_layout()
    png = save(fig, path, table)
    plt.close(fig)
    return png
