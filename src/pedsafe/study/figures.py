"""Figures of the chapter 9 report (matplotlib, Agg, no pyplot state).

Every function builds and returns a new :class:`matplotlib.figure.Figure` from the tables of
:mod:`pedsafe.study.analysis`; nothing global is touched (no ``pyplot``, no rcParams changes), so
figures can be made in threads or tests without leaking state. :func:`save_png` writes one.
Error bars are the Monte Carlo standard errors carried by the tables (1 se).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..errors import InputError
from ..metrics import METRICS

__all__ = [
    "save_png",
    "lyl_per_design",
    "lyl_ranges",
    "wbfci_vs_niss",
    "binned_variables_figure",
    "bin_histogram",
    "omission_figure",
    "sensitivity_figure",
]

#: Resolution of the PNG figures (dots per inch); 100 dpi keeps the embedded report small.
DPI = 100
_LYL_STYLE = {"LYLF": ("tab:red", "o"), "LYLD": ("tab:blue", "s"), "LYLC": ("k", "^")}
_LYL_LABEL = {"LYLF": "LYLF (fatal)", "LYLD": "LYLD (disabling)", "LYLC": "LYLC (cumulative)"}


def _figure(width: float = 7.0, height: float = 4.0, ncols: int = 1, nrows: int = 1):
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def save_png(fig: Figure, path, dpi: int = DPI) -> Path:
    """Write ``fig`` as PNG to ``path`` and return the path."""
    path = Path(path)
    fig.savefig(path, format="png", dpi=dpi)
    return path


def _metric_label(name: str) -> str:
    spec = METRICS.get(name)
    if name in ("femur_moment_max", "tibia_moment_max"):
        return f"{name} (N m)"
    if spec is None or spec.unit == "1":
        return name
    return f"{name} ({spec.unit})"


def lyl_per_design(frame: pd.DataFrame, title: str, metrics=("LYLF", "LYLD", "LYLC")) -> Figure:
    """Life years lost of every design, mean +- MC se (seed Figs 9.3, 9.4, 9.13, 9.27).

    Parameters
    ----------
    frame : pandas.DataFrame
        Index ``design_id``; ``<metric>`` and ``<metric>_se`` columns (years).
    title : str
        Figure title (speed or scenario).
    """
    fig, ax = _figure(8.0, 4.0)
    ax = ax[0, 0]
    x = np.arange(len(frame))
    for m in metrics:
        color, marker = _LYL_STYLE.get(m, ("gray", "."))
        ax.errorbar(x, frame[m], yerr=frame[f"{m}_se"], fmt=marker, ms=3, color=color, ecolor=color,
                    elinewidth=0.8, capsize=0, label=_LYL_LABEL.get(m, m), alpha=0.85)
    ax.set_xlabel(f"design (ordered by design id; {len(frame)} designs)")
    ax.set_ylabel("life years lost (years)")
    ax.set_title(title)
    if len(frame) <= 30:
        ax.set_xticks(x, [str(d) for d in frame.index], rotation=90, fontsize=7)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def lyl_ranges(losses: pd.DataFrame, metrics=("LYLF", "LYLD", "LYLC")) -> Figure:
    """Box plots of each loss over the designs, per speed (seed Fig 9.5)."""
    speeds = sorted(set(losses["speed_kph"]))
    fig, axes = _figure(3.2 * len(speeds) + 1.0, 4.0, ncols=len(speeds))
    for ax, speed in zip(axes[0], speeds, strict=True):
        sub = losses[losses["speed_kph"] == speed]
        ax.boxplot([sub[m].to_numpy(float) for m in metrics], tick_labels=list(metrics), whis=1.5)
        ax.set_title(f"{speed:g} km/h ({len(sub)} runs)")
        ax.set_ylabel("life years lost (years)")
        ax.grid(alpha=0.3)
    return fig


def wbfci_vs_niss(frames: Mapping[str, pd.DataFrame]) -> Figure:
    """Whole-body FCI against NISS per design, +- MC se (seed Figs 9.6 / 9.14).

    Parameters
    ----------
    frames : mapping label -> DataFrame
        With ``NISS, NISS_se, WBFCI, WBFCI_se`` (one frame per speed or the weighted case).
    """
    fig, ax = _figure(6.0, 4.5)
    ax = ax[0, 0]
    for (label, f), color in zip(frames.items(), ("tab:red", "tab:blue", "tab:green", "k"), strict=False):
        ax.errorbar(f["NISS"], f["WBFCI"], xerr=f["NISS_se"], yerr=f["WBFCI_se"], fmt="o", ms=3,
                    color=color, elinewidth=0.6, alpha=0.8, label=f"{label} (n = {len(f)})")
    ax.set_xlabel("expected NISS")
    ax.set_ylabel("expected whole-body FCI")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def binned_variables_figure(table: pd.DataFrame, title: str) -> Figure:
    """Median normalized design variable in each LYLC bin, as a heat map (seed Figs 9.7 / 9.8 / 9.15).

    The seed shows one box plot per bin; the same medians are drawn here as one grid (rows: bins
    with their number of designs, columns: v1..v21), each cell annotated with its median, which
    makes the seed's observation (medians near 0.5 in the middle bins, towards 0 or 1 in the
    tails) readable at a glance. Quartiles are in the CSV table.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`pedsafe.study.analysis.binned_variables` output.
    """
    bins = list(dict.fromkeys(table["bin"]))
    symbols = list(dict.fromkeys(table["symbol"]))
    grid = table.pivot(index="bin", columns="symbol", values="median").reindex(index=bins, columns=symbols)
    n = table.groupby("bin", sort=False)["n_designs"].first().reindex(bins)
    fig, ax = _figure(10.0, 0.45 * len(bins) + 1.6)
    ax = ax[0, 0]
    im = ax.imshow(grid.to_numpy(float), cmap="coolwarm", vmin=0.0, vmax=1.0, aspect="auto")
    for (i, j), v in np.ndenumerate(grid.to_numpy(float)):
        if np.isfinite(v):
            ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=6)
    ax.set_xticks(np.arange(len(symbols)), symbols, fontsize=7)
    ax.set_yticks(np.arange(len(bins)), [f"{b} ({int(k)})" for b, k in zip(bins, n, strict=True)], fontsize=7)
    ax.set_ylabel("LYLC bin, years (designs)")
    ax.set_title(f"{title}: median normalized design variable per LYLC bin", fontsize=10)
    fig.colorbar(im, ax=ax, shrink=0.8, label="median (0 = lower, 1 = upper bound)")
    return fig


def bin_histogram(counts: pd.DataFrame, title: str) -> Figure:
    """Number of designs per LYLC bin (seed Figs 9.9 / 9.16)."""
    fig, ax = _figure(6.0, 3.5)
    ax = ax[0, 0]
    ax.bar(np.arange(len(counts)), counts["n_designs"], color="tab:gray", edgecolor="k")
    ax.set_xticks(np.arange(len(counts)), list(counts["bin"]))
    ax.set_xlabel("LYLC (years)")
    ax.set_ylabel("number of designs")
    ax.set_title(f"{title} ({int(counts['n_designs'].sum())} designs)")
    ax.grid(alpha=0.3, axis="y")
    return fig


def omission_figure(table: pd.DataFrame, metric: str) -> Figure:
    """Ratio mean(all) / mean(region omitted) per body region and speed (seed Figs 9.10-9.12)."""
    sub = table[table["metric"] == metric]
    if sub.empty:
        raise InputError("metric", metric, "a metric present in the ranking table")
    speeds = sorted(set(sub["speed_kph"]))
    fig, axes = _figure(3.6 * len(speeds) + 0.8, 5.0, ncols=len(speeds))
    for ax, speed in zip(axes[0], speeds, strict=True):
        s = sub[sub["speed_kph"] == speed]
        y = np.arange(len(s))
        ratio = s["ratio"].replace(np.inf, np.nan)
        ax.barh(y, ratio, xerr=s["ratio_se"], color="tab:orange", edgecolor="k", lw=0.5)
        ax.axvline(1.0, color="k", lw=0.8)
        ax.set_yticks(y, list(s["region"]), fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel(f"{metric}: mean(all) / mean(omitted)")
        ax.set_title(f"{speed:g} km/h ({int(s['n_runs'].max())} runs)")
        ax.grid(alpha=0.3, axis="x")
    return fig


def sensitivity_figure(runs: pd.DataFrame, designs: pd.DataFrame, metric: str, variable: str | None,
                       figure: str = "") -> Figure:
    """Injury metric against one normalized design variable, per speed (seed Figs 9.17-9.26).

    Parameters
    ----------
    runs : pandas.DataFrame
        Ok runs with ``design_id, speed_kph`` and the metric column (SI).
    designs : pandas.DataFrame
        Indexed by ``design_id`` with ``u_<variable>``.
    metric : str
        Metric column.
    variable : str or None
        Design variable name; None plots the sorted values (the range of the metric, Fig 9.21).
    figure : str
        Seed figure number for the title.
    """
    speeds = sorted(set(runs["speed_kph"]))
    fig, axes = _figure(3.4 * len(speeds) + 0.6, 3.3, ncols=len(speeds))
    for ax, speed in zip(axes[0], speeds, strict=True):
        sub = runs[(runs["speed_kph"] == speed)]
        y = sub[metric].to_numpy(float) if metric in sub else np.full(len(sub), np.nan)
        ok = np.isfinite(y)
        if variable is None:
            ax.plot(np.arange(ok.sum()), np.sort(y[ok]), "o", ms=3, color="tab:purple")
            ax.set_xlabel("designs, sorted by value")
        else:
            u = designs.reindex(sub["design_id"])[f"u_{variable}"].to_numpy(float)
            ax.plot(u[ok], y[ok], "o", ms=3, color="tab:purple")
            ax.set_xlim(-0.03, 1.03)
            ax.set_xlabel(f"normalized {variable}")
        ax.set_ylabel(_metric_label(metric))
        ax.set_title(f"{speed:g} km/h ({int(ok.sum())} runs)", fontsize=9)
        ax.grid(alpha=0.3)
    fig.suptitle(f"Fig {figure}: {metric}" + (f" vs {variable}" if variable else " range"), fontsize=10)
    return fig
