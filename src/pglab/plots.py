"""Figures: one seaborn style, tidy DataFrames in, a PNG plus the CSV behind it out.

Plots know nothing of algorithms. Learning curves smooth each run with a sliding window, then show the mean
across runs with a 95% bootstrap band (resampling runs), so the band says how sure we are of the mean. Below
:data:`MIN_BAND_RUNS` runs a bootstrap band under-covers badly (reference ``statistics.md``), so the
individual runs are drawn instead.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib

if not os.environ.get("DISPLAY") and "MPLBACKEND" not in os.environ:
    matplotlib.use("Agg")  # headless runs (CI, workers); notebook kernels set their own inline backend

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402

PALETTE = "colorblind"
#: Fewer runs than this: learning curves show each run instead of a bootstrap band (DESIGN.md, Figures).
MIN_BAND_RUNS = 5
#: Fewer points than this: no covariance ellipse (a bivariate normal fitted to a handful of runs is noise).
MIN_ELLIPSE_POINTS = 10


def use_style() -> None:
    """The package's one figure style."""
    sns.set_theme(context="notebook", style="whitegrid", palette=PALETTE)
    plt.rcParams.update({"figure.dpi": 100, "savefig.dpi": 130, "savefig.bbox": "tight"})


def save(fig: plt.Figure, path: str | os.PathLike, data: pd.DataFrame) -> Path:
    """Save ``fig`` as ``<path>.png`` and the data behind it as ``<path>.csv``; return the PNG path."""
    path = Path(path).with_suffix("")
    path.parent.mkdir(parents=True, exist_ok=True)
    png = path.with_suffix(".png")
    fig.savefig(png)
    data.to_csv(path.with_suffix(".csv"), index=False)
    return png


def bootstrap_mean_ci(
    samples: np.ndarray, n_boot: int = 1000, level: float = 0.95, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over axis 0 of ``samples`` (runs × points) and its percentile-bootstrap interval."""
    samples = np.asarray(samples, dtype=float)
    if samples.ndim == 1:
        samples = samples[:, None]
    n = samples.shape[0]
    mean = samples.mean(axis=0)
    if n < 2:
        return mean, mean.copy(), mean.copy()
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=(n_boot, n))
    boot = samples[idx].mean(axis=1)
    alpha = (1 - level) / 2
    low, high = np.quantile(boot, [alpha, 1 - alpha], axis=0)
    return mean, low, high


def smoothed_runs(
    df: pd.DataFrame, *, x: str, y: str, unit: str, window: int, max_points: int
) -> tuple[np.ndarray, np.ndarray]:
    """Each run's sliding-window mean of ``y``, interpolated onto a common grid of ``x``.

    Returns (grid, curves[runs, points]); the grid spans the ``x`` range every run covers.
    """
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    runs = []
    for _, run in df.groupby(unit, sort=True):
        run = run.sort_values(x)
        smooth = run[y].rolling(window, min_periods=1).mean().to_numpy()
        runs.append((run[x].to_numpy(dtype=float), smooth))
    lo = max(r[0][0] for r in runs)
    hi = min(r[0][-1] for r in runs)
    if hi < lo:
        raise ValueError(f"runs share no common {x} range to average over")
    n_points = int(min(max_points, max(len(r[0]) for r in runs)))
    grid = np.linspace(lo, hi, max(n_points, 2))
    curves = np.stack([np.interp(grid, rx, ry) for rx, ry in runs])
    return grid, curves


def learning_curve(
    df: pd.DataFrame,
    path: str | os.PathLike,
    *,
    title: str,
    x: str = "episode",
    y: str = "return",
    hue: str = "variant",
    unit: str = "seed",
    window: int = 1,
    max_return: float | None = None,
    max_label: str = "maximum",
    mark_best: bool = True,
    xlabel: str | None = None,
    ylabel: str | None = None,
    hue_order: Sequence[str] | None = None,
    n_boot: int = 1000,
    max_points: int = 600,
    ax: plt.Axes | None = None,
) -> Path | plt.Axes:
    """Mean learning curve per ``hue`` with a 95% bootstrap band over runs (``unit``).

    Each run is smoothed with a sliding window of ``window`` points first. With fewer than
    :data:`MIN_BAND_RUNS` runs a hue shows its individual runs (thin lines, CSV columns ``run_<unit>``) beside
    the mean instead of a band (``ci_low``/``ci_high`` are then empty). A marker shows where each mean curve
    peaks; a dotted line marks ``max_return`` (legend: ``max_label``, e.g. "solved" for a threshold).
    Saves PNG + CSV at ``path`` unless ``ax`` is given.
    """
    for column in (x, y, hue, unit):
        if column not in df.columns:
            raise ValueError(f"learning_curve: column {column!r} not in the table (has {list(df.columns)})")
    use_style()
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(8, 4.8))
    order = list(hue_order) if hue_order is not None else list(dict.fromkeys(df[hue]))
    colors = dict(zip(order, sns.color_palette(PALETTE, len(order)), strict=True))
    rows = []
    for label in order:
        part = df[df[hue] == label]
        if part.empty:
            continue
        grid, curves = smoothed_runs(part, x=x, y=y, unit=unit, window=window, max_points=max_points)
        n_runs = curves.shape[0]
        table = pd.DataFrame({hue: label, x: grid, "runs": n_runs})
        if n_runs >= MIN_BAND_RUNS:
            mean, low, high = bootstrap_mean_ci(curves, n_boot=n_boot)
            ax.fill_between(grid, low, high, color=colors[label], alpha=0.2, lw=0)
            legend = f"{label} ({n_runs} runs, 95% CI)"
        else:
            mean, low, high = curves.mean(axis=0), np.full(len(grid), np.nan), np.full(len(grid), np.nan)
            for run_id, curve in zip(sorted(part[unit].unique()), curves, strict=True):
                ax.plot(grid, curve, color=colors[label], lw=0.8, alpha=0.45)
                table[f"run_{run_id}"] = curve
            legend = f"{label} (mean and each of {n_runs} runs)"
        ax.plot(grid, mean, color=colors[label], label=legend, lw=1.6)
        if mark_best:
            best = int(np.argmax(mean))
            ax.plot(grid[best], mean[best], marker="*", ms=12, color=colors[label], mec="black", mew=0.6)
        rows.append(table.assign(mean=mean, ci_low=low, ci_high=high))
    if max_return is not None:
        ax.axhline(max_return, ls=":", color="black", lw=1.2, label=f"{max_label} ({max_return:g})")
    ax.set_xlabel(xlabel or x.replace("_", " "))
    ylab = ylabel or y.replace("_", " ")
    ax.set_ylabel(f"{ylab} (sliding window {window})" if window > 1 else ylab)
    ax.set_title(title)
    ax.legend(fontsize="small", loc="best")
    data = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame()
    if not own:
        return ax
    png = save(fig, path, data)
    plt.close(fig)
    return png


def bar_chart(
    df: pd.DataFrame,
    path: str | os.PathLike,
    *,
    title: str,
    x: str,
    y: str,
    ylabel: str,
    order: Sequence[str] | None = None,
    log: bool = False,
    n_boot: int = 1000,
) -> Path:
    """Mean of ``y`` per ``x`` across runs, with 95% bootstrap error bars; one bar per category."""
    use_style()
    order = list(order) if order is not None else list(dict.fromkeys(df[x]))
    rows = []
    for label in order:
        values = df.loc[df[x] == label, y].to_numpy(dtype=float)
        if values.size == 0:
            continue
        mean, low, high = bootstrap_mean_ci(values[:, None], n_boot=n_boot)
        rows.append({x: label, "mean": mean[0], "ci_low": low[0], "ci_high": high[0], "runs": values.size})
    data = pd.DataFrame(rows)
    fig, ax = plt.subplots(figsize=(max(5, 1.2 * len(rows)), 4.2))
    colors = sns.color_palette(PALETTE, len(rows))
    err = np.vstack([data["mean"] - data["ci_low"], data["ci_high"] - data["mean"]])
    ax.bar(data[x], data["mean"], yerr=err, color=colors, capsize=4)
    for i, value in enumerate(data["mean"]):
        ax.annotate(
            f"{value:.3g}",
            (i, value),
            ha="center",
            va="bottom",
            fontsize="small",
            xytext=(0, 3),
            textcoords="offset points",
        )
    if log:
        ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.tick_params(axis="x", rotation=20)
    png = save(fig, path, data)
    plt.close(fig)
    return png


def line_plot(
    df: pd.DataFrame,
    path: str | os.PathLike,
    *,
    title: str,
    x: str,
    y: str,
    hue: str | None = None,
    xlabel: str | None = None,
    ylabel: str | None = None,
    hlines: Sequence[tuple[float, str]] = (),
    vlines: Sequence[tuple[float, str]] = (),
    points: Sequence[tuple[float, float, str]] = (),
    logx: bool = False,
    logy: bool = False,
    ylim: tuple[float, float] | None = None,
) -> Path:
    """Plain curves of given values (no aggregation), with labelled reference lines and points."""
    use_style()
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    sns.lineplot(data=df, x=x, y=y, hue=hue, ax=ax, errorbar=None, marker=None)
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    if ylim is not None:
        ax.set_ylim(*ylim)
    for value, label in hlines:
        ax.axhline(value, ls=":", color="gray", lw=1.2)
        ax.annotate(
            label,
            (ax.get_xlim()[0], value),
            fontsize="small",
            va="bottom",
            xytext=(4, 2),
            textcoords="offset points",
        )
    for value, label in vlines:
        ax.axvline(value, ls="--", color="gray", lw=1.0)
        ax.annotate(
            label,
            (value, ax.get_ylim()[0]),
            fontsize="small",
            rotation=90,
            va="bottom",
            xytext=(3, 4),
            textcoords="offset points",
        )
    for px, py, label in points:
        ax.plot(px, py, marker="o", color="black", ms=6)
        ax.annotate(label, (px, py), fontsize="small", xytext=(6, -12), textcoords="offset points")
    ax.set_xlabel(xlabel or x)
    ax.set_ylabel(ylabel or y)
    ax.set_title(title)
    png = save(fig, path, df)
    plt.close(fig)
    return png


CHI2_2DOF_95 = 5.991464547107979
"""95% quantile of the chi-square distribution with 2 degrees of freedom (covariance-ellipse scale)."""


def covariance_ellipse(
    points: np.ndarray, coverage_chi2: float = CHI2_2DOF_95
) -> tuple[np.ndarray, float, float, float]:
    """Centre, width, height and angle (degrees) of the ellipse covering 95% of a bivariate normal fit."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2 or points.shape[0] < 3:
        raise ValueError(f"covariance_ellipse needs at least 3 points of shape (n, 2), got {points.shape}")
    centre = points.mean(axis=0)
    eigvals, eigvecs = np.linalg.eigh(np.cov(points, rowvar=False))
    eigvals = np.clip(eigvals, 0.0, None)
    width, height = 2 * np.sqrt(coverage_chi2 * eigvals[::-1])
    angle = float(np.degrees(np.arctan2(eigvecs[1, -1], eigvecs[0, -1])))
    return centre, float(width), float(height), angle


def ellipse_outline(
    centre: np.ndarray, width: float, height: float, angle: float, n_points: int = 200
) -> np.ndarray:
    """Points (n_points, 2) on the outline of the ellipse of :func:`covariance_ellipse`."""
    t = np.linspace(0, 2 * np.pi, n_points)
    a = np.radians(angle)
    ex = centre[0] + width / 2 * np.cos(t) * np.cos(a) - height / 2 * np.sin(t) * np.sin(a)
    ey = centre[1] + width / 2 * np.cos(t) * np.sin(a) + height / 2 * np.sin(t) * np.cos(a)
    return np.column_stack([ex, ey])


def scatter_ellipses(
    df: pd.DataFrame,
    path: str | os.PathLike,
    *,
    title: str,
    x: str,
    y: str,
    hue: str,
    style: str | None = None,
    xlabel: str | None = None,
    ylabel: str | None = None,
    logx: bool = False,
    y_range: tuple[float, float] | None = None,
    min_points: int = MIN_ELLIPSE_POINTS,
) -> Path:
    """One point per run, coloured by ``hue``, with the 95% covariance ellipse of each group of at least
    ``min_points`` runs (fewer: points only). ``y_range`` is the feasible range of ``y`` (e.g. returns in
    [0, 500]); an ellipse is clipped to it, since a normal fit knows no bounds."""
    if min_points < 3:
        raise ValueError(f"scatter_ellipses: min_points must be >= 3, got {min_points!r}")
    use_style()
    fig, ax = plt.subplots(figsize=(7.5, 5))
    groups = list(dict.fromkeys(df[hue]))
    colors = dict(zip(groups, sns.color_palette(PALETTE, len(groups)), strict=True))
    sns.scatterplot(data=df, x=x, y=y, hue=hue, style=style, palette=colors, ax=ax, s=40, alpha=0.8)
    for group in groups:
        part = df.loc[df[hue] == group, [x, y]].to_numpy(dtype=float)
        if logx:
            part = np.column_stack([np.log10(part[:, 0]), part[:, 1]])
        if len(part) < min_points:
            continue
        outline = ellipse_outline(*covariance_ellipse(part))
        if y_range is not None:
            outline[:, 1] = np.clip(outline[:, 1], *y_range)
        ax.plot(10 ** outline[:, 0] if logx else outline[:, 0], outline[:, 1], color=colors[group], lw=1.5)
    if logx:
        ax.set_xscale("log")
    ax.set_xlabel(xlabel or x)
    ax.set_ylabel(ylabel or y)
    ax.set_title(f"{title}\n(95% covariance ellipse for groups of ≥ {min_points} runs)")
    ax.legend(fontsize="small")
    png = save(fig, path, df)
    plt.close(fig)
    return png


def censored_medians(
    df: pd.DataFrame, *, x: str, y: str, reached: str, budget: str, order: Sequence[str] | None = None
) -> pd.DataFrame:
    """Per ``x``: the median of ``y`` over all runs, a run that never reached the goal counted at its
    ``budget`` (it needs at least that much: right-censored). Columns: ``x``, median, solved, runs, and
    ``lower_bound`` (True when half or more of the runs failed, so the median is only "≥ median")."""
    for column in (x, y, reached, budget):
        if column not in df.columns:
            raise ValueError(f"censored_medians: column {column!r} not in the table (has {list(df.columns)})")
    order = list(order) if order is not None else list(dict.fromkeys(df[x]))
    rows = []
    for label in order:
        part = df[df[x] == label]
        if part.empty:
            continue
        solved = part[reached].astype(bool).to_numpy()
        values = np.where(solved, part[y].to_numpy(dtype=float), part[budget].to_numpy(dtype=float))
        rows.append(
            {
                x: label,
                "median": float(np.median(values)),
                "solved": int(solved.sum()),
                "runs": len(values),
                "lower_bound": bool(solved.sum() <= len(values) / 2),
            }
        )
    return pd.DataFrame(rows)


def censored_bar_chart(
    df: pd.DataFrame,
    path: str | os.PathLike,
    *,
    title: str,
    x: str,
    y: str,
    reached: str,
    budget: str,
    ylabel: str,
    order: Sequence[str] | None = None,
) -> Path:
    """Time-to-goal bars that count failures: the median per ``x`` of :func:`censored_medians`, labelled
    "k/n solved" (hatched and "≥" when the median is only a lower bound), with every run as a point (open
    markers at the budget for runs that never reached the goal)."""
    use_style()
    data = censored_medians(df, x=x, y=y, reached=reached, budget=budget, order=order)
    fig, ax = plt.subplots(figsize=(max(5, 1.4 * len(data)), 4.2))
    colors = sns.color_palette(PALETTE, len(data))
    for i, row in data.iterrows():
        ax.bar(i, row["median"], color=colors[i], alpha=0.6, hatch="//" if row["lower_bound"] else None)
        part = df[df[x] == row[x]]
        solved = part[reached].astype(bool).to_numpy()
        jitter = np.linspace(-0.25, 0.25, len(part)) if len(part) > 1 else np.zeros(1)
        ax.scatter(i + jitter[solved], part.loc[solved, y], color="black", s=14, zorder=3)
        ax.scatter(
            i + jitter[~solved],
            part.loc[~solved, budget],
            facecolors="none",
            edgecolors="black",
            s=22,
            zorder=3,
        )
        prefix = "≥ " if row["lower_bound"] else ""
        ax.annotate(
            f"{prefix}{row['median']:.3g}\n{row['solved']}/{row['runs']} solved",
            (i, row["median"]),
            ha="center",
            va="bottom",
            fontsize="small",
            xytext=(0, 3),
            textcoords="offset points",
        )
    ax.set_xticks(range(len(data)), data[x])
    ax.set_ylim(0, 1.2 * ax.get_ylim()[1])  # room for the labels above the bars
    ax.set_ylabel(f"{ylabel} (median;\nfailures at budget, open circles)")
    ax.set_title(title)
    ax.tick_params(axis="x", rotation=20)
    png = save(fig, path, data)
    plt.close(fig)
    return png


def strip_box(
    df: pd.DataFrame,
    path: str | os.PathLike,
    *,
    title: str,
    x: str,
    y: str,
    ylabel: str,
    order: Sequence[str] | None = None,
    log: bool = False,
) -> Path:
    """One box per ``x`` category (median, quartiles, whiskers at 1.5 IQR) with every run drawn as a point, so
    the spread across runs is visible, and n per category under its label."""
    use_style()
    order = [label for label in (order or dict.fromkeys(df[x])) if (df[x] == label).any()]
    data = df[df[x].isin(order)][[x, y]]
    counts = data[x].value_counts()
    fig, ax = plt.subplots(figsize=(max(5, 1.2 * len(order)), 4.4))
    groups = [data.loc[data[x] == label, y].to_numpy(dtype=float) for label in order]
    ax.boxplot(
        groups, positions=range(len(order)), widths=0.6, showfliers=False, medianprops={"color": "black"}
    )
    colors = sns.color_palette(PALETTE, len(order))
    for i, values in enumerate(
        groups
    ):  # evenly spread, not randomly jittered: a rebuild draws the same figure
        jitter = np.linspace(-0.2, 0.2, len(values)) if len(values) > 1 else np.zeros(len(values))
        ax.scatter(i + jitter, values, color=colors[i], s=16, alpha=0.7, zorder=3)
    ax.set_xticks(range(len(order)), [f"{label}\n(n = {counts[label]})" for label in order])
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.tick_params(axis="x", rotation=20)
    png = save(fig, path, data)
    plt.close(fig)
    return png
