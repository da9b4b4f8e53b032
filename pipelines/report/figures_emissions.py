"""Figures of the emissions half as PNG bytes: NOx, CO, CO2 and O2 per operating point and fuel
as grouped bars (paper Figs. 11-14) and the measured against the nominal substitution ratio.

Drawn with the shared style of :mod:`pipelines.report.figures_cycle` (object API on the Agg canvas).
"""

from __future__ import annotations

import numpy as np
import polars as pl

from pipelines.core.ordering import fuel_order, op_order
from pipelines.report.figure_style import STYLE
from pipelines.report.figures_cycle import figure_png, legend_outside, new_figure, set_title

FIGURES_11_TO_14: dict[str, tuple[str, str]] = {
    "fig11_nox": ("nox_ppm", "NOx [ppm]"),
    "fig12_co": ("co_ppm", "CO [ppm]"),
    "fig13_co2": ("co2_pct", "CO2 [%]"),
    "fig14_o2": ("o2_pct", "O2 [%]"),
}
"""Figure key -> (column, axis label), the paper's Figs. 11-14."""
EXPANSION_K = 2.0
"""Coverage factor of the whiskers of Figs. 11-14 (expanded uncertainty U = k u)."""


def grouped_bar_table(
    frame: pl.DataFrame, column: str
) -> tuple[list[str], list[str], np.ndarray, np.ndarray]:
    """Mean and standard deviation of ``column`` per (op, fuel), as matrices [op, fuel].

    The whisker is the expanded uncertainty U = 2 u (k = 2, about 95 %; JCGM 100 §6) of the
    mean when ``u_<column>`` (the GUM standard uncertainty, docs/method.md §11) exists, the mean
    of the repeats' u; otherwise the spread of the repeats, or the mean of ``<column>_std`` (the
    steady-window std) when that column exists and there are no repeats. Missing combinations
    are NaN.
    """
    fired = frame.filter(pl.col("fuel").is_not_null())
    std_col = f"{column}_std"
    u_col = f"u_{column}"
    aggs = [pl.col(column).mean().alias("mean"), pl.col(column).std().alias("spread")]
    if std_col in fired.columns:
        aggs.append(pl.col(std_col).mean().alias("window_std"))
    if u_col in fired.columns:
        aggs.append((EXPANSION_K * pl.col(u_col).mean()).alias("expanded_u"))
    agg = fired.group_by("op", "fuel").agg(aggs)
    ops = op_order(agg["op"].unique().to_list())
    fuels = fuel_order(agg["fuel"].to_list())
    mean = np.full((len(ops), len(fuels)), np.nan)
    std = np.full_like(mean, np.nan)
    for row in agg.iter_rows(named=True):
        i, j = ops.index(row["op"]), fuels.index(row["fuel"])
        mean[i, j] = row["mean"]
        spread = row["spread"]
        if row.get("expanded_u") is not None:
            std[i, j] = row["expanded_u"]
        else:
            std[i, j] = spread if spread is not None else row.get("window_std", np.nan)
    return ops, fuels, mean, std


def plot_grouped_bars(frame: pl.DataFrame, column: str, ylabel: str, title: str = "") -> bytes:
    """Grouped bars of ``column`` per operating point (groups) and fuel (bars), with the
    whiskers of :func:`grouped_bar_table` (U = 2 u when the uncertainty is recorded)."""
    ops, fuels, mean, std = grouped_bar_table(frame, column)
    fig, ax = new_figure()
    x = np.arange(len(ops), dtype=np.float64)
    width = 0.8 / max(len(fuels), 1)
    colours = [STYLE["color_main"], STYLE["color_highlight"], "#2ca02c", "#9467bd", "#8c564b"]
    for j, fuel in enumerate(fuels):
        ax.bar(
            x + (j - (len(fuels) - 1) / 2) * width,
            np.nan_to_num(mean[:, j]),
            width,
            yerr=np.nan_to_num(std[:, j]),
            capsize=2,
            label=fuel,
            color=colours[j % len(colours)],
        )
    ax.set_xticks(x, ops)
    ax.set_xlabel("operating point", fontsize=STYLE["font_size"])
    ax.set_ylabel(ylabel, fontsize=STYLE["font_size"])
    set_title(ax, title)
    legend_outside(ax, title="fuel")
    fig.tight_layout()
    return figure_png(fig)


def plot_figures_11_to_14(frame: pl.DataFrame, campaign: str = "") -> dict[str, bytes]:
    """Paper Figs. 11-14 from an ``emissions``-like frame (``op, fuel`` and the four channels)."""
    suffix = f" ({campaign})" if campaign else ""
    titles = {
        "fig11_nox": "Fig. 11: NOx emissions",
        "fig12_co": "Fig. 12: CO emissions",
        "fig13_co2": "Fig. 13: CO2 emissions",
        "fig14_o2": "Fig. 14: O2 in the exhaust",
    }
    return {
        key: plot_grouped_bars(frame, column, label, titles[key] + suffix)
        for key, (column, label) in FIGURES_11_TO_14.items()
        if column in frame.columns
    }


def plot_sr_measured_vs_nominal(frame: pl.DataFrame, title: str = "") -> bytes:
    """Left: measured SR (Eq. 19) against nominal per measurement with the identity line.
    Right: the deviation measured - nominal (points of %) per OP and nominal SR, magnified.
    Whiskers: the expanded uncertainty U = 2 u(SR) (k = 2, GUM; docs/method.md §11) when
    ``u_sr_pct`` is present, else 2 standard errors when ``sr_se_pct`` is; the figure says which."""
    fired = frame.filter(pl.col("fuel").is_not_null())
    fig, first = new_figure((10.0, 4.5))
    first.remove()
    ax = fig.add_subplot(1, 2, 1)
    dev_ax = fig.add_subplot(1, 2, 2)
    top = float(max(fired["sr_nominal_pct"].max() or 0.0, fired["sr_pct"].max() or 0.0)) + 5.0
    ax.plot(
        [0.0, top], [0.0, top], color=STYLE["color_secondary"], lw=0.8, label="measured = nominal"
    )
    dev_ax.axhline(0.0, color=STYLE["color_secondary"], lw=0.8)
    ops = op_order(fired["op"].unique().to_list())
    has_u = "u_sr_pct" in fired.columns and fired["u_sr_pct"].is_not_null().any()
    for k, op in enumerate(ops):
        sub = fired.filter(pl.col("op") == op)
        yerr = (
            EXPANSION_K * sub["u_sr_pct"].fill_null(float("nan")).to_numpy()
            if has_u
            else (2.0 * sub["sr_se_pct"].to_numpy() if "sr_se_pct" in sub.columns else None)
        )
        nominal = sub["sr_nominal_pct"].to_numpy()
        measured = sub["sr_pct"].to_numpy()
        style = {"fmt": "o", "ms": STYLE["marker_size"] - 2, "capsize": 2, "label": op}
        ax.errorbar(nominal, measured, yerr=yerr, **style)
        offset = (k - (len(ops) - 1) / 2) * 0.25  # spread the OPs around each nominal value
        dev_ax.errorbar(nominal + offset, measured - nominal, yerr=yerr, **style)
    for a in (ax, dev_ax):
        a.grid(True, alpha=STYLE["grid_alpha"])
        a.tick_params(labelsize=STYLE["font_size"])
        a.set_xlabel("nominal SR [%]", fontsize=STYLE["font_size"])
    ax.set_xlim(-1.0, top)
    ax.set_ylim(-1.0, top)
    ax.set_ylabel("measured SR, Eq. 19 [%]", fontsize=STYLE["font_size"])
    dev_ax.set_ylabel("measured - nominal [%-points]", fontsize=STYLE["font_size"])
    legend_outside(dev_ax, title="OP")
    set_title(fig, title or "Substitution ratio: measured vs nominal")
    fig.tight_layout()
    note = (
        "whiskers: expanded uncertainty U = 2u(SR), GUM (k = 2)"
        if has_u
        else "whiskers: 2 standard errors of the scale fit"
    )
    fig.text(0.99, 0.01, note, ha="right", va="bottom", fontsize=STYLE["font_size"] - 2)
    return figure_png(fig)
