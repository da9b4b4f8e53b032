"""Paper Fig. 10 as PNG bytes: cylinder pressure and net heat release rate against crank angle for
one operating point, one curve per fuel plus the motored trace; with the fuel burn's (gross,
composition-aware, docs/method.md §6.3a) rate beside the net one when the frame carries it.

Input is a long frame, one row per (measurement, crank angle), as the ``pressure_cycles`` and
``heat_release`` artefacts give it joined on measurement and crank angle:
``op, fuel, crank_deg, pressure_bar, hrr_j_per_deg`` and optionally ``fuel_burn_hrr_j_per_deg``
(drawn dash-dotted in the fuel's colour, fired curves only); the motored trace is the row group
whose ``fuel`` is null (or ``"motored"``). Matplotlib's object API on the Agg canvas, in the project
style of :mod:`pipelines.report.figures_cycle`.
"""

from __future__ import annotations

import numpy as np
import polars as pl

from pipelines.core.ordering import fuel_order, op_order
from pipelines.report.figure_inputs import (  # moved there, still importable from here
    nearest_motored_trace as nearest_motored_trace,
)
from pipelines.report.figure_style import STYLE
from pipelines.report.figures_cycle import figure_png, legend_outside, set_title

from matplotlib.backends.backend_agg import FigureCanvasAgg  # isort: skip
from matplotlib.axes import Axes  # isort: skip
from matplotlib.figure import Figure  # isort: skip

FIG10_COLUMNS = ("op", "fuel", "crank_deg", "pressure_bar", "hrr_j_per_deg")
GROSS_COLUMN = "fuel_burn_hrr_j_per_deg"
MOTORED = "motored"


def plot_pressure_and_hrr(
    frame: pl.DataFrame,
    op: str,
    *,
    crank_range_deg: tuple[float, float] = (-40.0, 80.0),
    title: str = "",
) -> bytes:
    """Paper Fig. 10 for one OP: pressure [bar] (top) and NHRR [J/deg] (bottom) vs crank angle.

    One line per fuel (legend in DF100, DF90, ... order), the motored trace dashed grey. Raises
    ``ValueError`` when a column is missing or the OP has no rows.
    """
    missing = [c for c in FIG10_COLUMNS if c not in frame.columns]
    if missing:
        raise ValueError(f"Fig. 10 needs columns {FIG10_COLUMNS}; missing {missing}")
    lo, hi = crank_range_deg
    sub = frame.filter(
        (pl.col("op") == op) & (pl.col("crank_deg") >= lo) & (pl.col("crank_deg") <= hi)
    ).with_columns(pl.col("fuel").fill_null(MOTORED))
    if sub.height == 0:
        raise ValueError(f"no rows for operating point {op!r} in {lo}..{hi} deg")
    fig = Figure(figsize=(STYLE["figsize_in"][0], STYLE["figsize_in"][1] * 1.5), dpi=STYLE["dpi"])
    FigureCanvasAgg(fig)
    ax_p, ax_q = fig.subplots(2, 1, sharex=True)
    fuels = [f for f in sub["fuel"].unique().to_list() if f != MOTORED]
    gross = GROSS_COLUMN in sub.columns
    colours = [STYLE["color_main"], STYLE["color_highlight"], "#2ca02c", STYLE["color_full_load"],
               "#9467bd", "#8c564b"]  # fmt: skip
    for k, fuel in enumerate([*fuel_order(fuels), MOTORED]):
        part = sub.filter(pl.col("fuel") == fuel).sort("crank_deg")
        if part.height == 0:
            continue
        phi = part["crank_deg"].to_numpy()
        style = (
            {"color": STYLE["color_secondary"], "linestyle": "--", "linewidth": 1.0}
            if fuel == MOTORED
            else {"color": colours[k % len(colours)], "linewidth": 1.2}
        )
        ax_p.plot(phi, part["pressure_bar"].to_numpy(), label=fuel, **style)
        ax_q.plot(phi, part["hrr_j_per_deg"].to_numpy(), label=f"{fuel} net", **style)
        if gross and fuel != MOTORED and part[GROSS_COLUMN].is_not_null().any():
            ax_q.plot(phi, part[GROSS_COLUMN].to_numpy(), label=f"{fuel} fuel burn (gross)",
                      color=style["color"], linestyle="-.", linewidth=0.9)  # fmt: skip
    q_label = "heat release rate [J/°CA]" if gross else "net heat release rate [J/°CA]"
    for ax, label in ((ax_p, "cylinder pressure [bar]"), (ax_q, q_label)):
        ax.grid(True, alpha=STYLE["grid_alpha"])
        ax.tick_params(labelsize=STYLE["font_size"])
        ax.set_ylabel(label, fontsize=STYLE["font_size"])
    ax_q.axhline(0.0, color="black", linewidth=0.5)
    ax_q.set_xlabel("crank angle [°CA after firing TDC]", fontsize=STYLE["font_size"])
    ax_q.set_xlim(lo, hi)
    legend_outside(ax_p)
    if gross:
        legend_outside(ax_q)
    what = "net and gross HRR" if gross else "NHRR"
    set_title(ax_p, title or f"Operating point {op}: pressure and {what} (paper Fig. 10)")
    fig.tight_layout()
    return figure_png(fig)


def plot_figure_10(
    frame: pl.DataFrame, *, crank_range_deg: tuple[float, float] = (-40.0, 80.0)
) -> dict[str, bytes]:
    """Fig. 10 for every OP of the frame: {op: PNG bytes}, OPs in natural order (p1, p2, ...)."""
    ops = op_order(frame["op"].unique().to_list())
    return {op: plot_pressure_and_hrr(frame, op, crank_range_deg=crank_range_deg) for op in ops}


def fig10_frame(
    op: str,
    fuel: str | None,
    crank_deg: np.ndarray,
    pressure_bar: np.ndarray,
    hrr_j_per_deg: np.ndarray,
    fuel_burn_hrr_j_per_deg: np.ndarray | None = None,
) -> pl.DataFrame:
    """One measurement's mean cycle as Fig. 10 rows (a helper for callers that hold arrays);
    with the fuel burn's rate when given."""
    n = np.asarray(crank_deg).size
    cols = {
        "op": [op] * n,
        "fuel": pl.Series([fuel] * n, dtype=pl.String),
        "crank_deg": np.asarray(crank_deg, dtype=np.float64),
        "pressure_bar": np.asarray(pressure_bar, dtype=np.float64),
        "hrr_j_per_deg": np.asarray(hrr_j_per_deg, dtype=np.float64),
    }
    if fuel_burn_hrr_j_per_deg is not None:
        cols[GROSS_COLUMN] = np.asarray(fuel_burn_hrr_j_per_deg, dtype=np.float64)
    return pl.DataFrame(cols)


# ------------------------------------------------------------------------------------------
# Per measurement: cycle-to-cycle variation
# ------------------------------------------------------------------------------------------
CYCLE_COLUMNS = ("cycle", "imep_net_bar", "pmax_bar", "ca50_deg")


def _return_map(ax: Axes, imep_bar: np.ndarray, flagged: np.ndarray | None) -> None:
    """IMEP of cycle n+1 against cycle n (Heywood §9.4: a return map shows whether a cycle's
    burn depends on the one before, e.g. through residual gas at lean or dilute limits)."""
    x, y = imep_bar[:-1], imep_bar[1:]
    ax.plot(x, y, "o", markersize=3.0, color=STYLE["color_main"], alpha=0.8, label="cycle pairs")
    if flagged is not None and flagged[:-1].any():
        f = flagged[:-1]
        ax.plot(x[f], y[f], "o", markersize=4.0, color=STYLE["color_full_load"],
                label="cycle n misfire / partial burn")  # fmt: skip
    lo = float(np.nanmin(imep_bar))
    hi = float(np.nanmax(imep_bar))
    pad = 0.05 * max(hi - lo, 1e-3)
    ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], color=STYLE["color_secondary"],
            linewidth=0.8, linestyle="--")  # fmt: skip
    ax.set_xlabel("IMEP net, cycle n [bar]", fontsize=STYLE["font_size"])
    ax.set_ylabel("IMEP net, cycle n+1 [bar]", fontsize=STYLE["font_size"])
    ax.set_aspect("equal", adjustable="datalim")


def plot_return_map(per_cycle: pl.DataFrame, *, title: str = "") -> bytes:
    """Return map of one measurement: net IMEP of cycle n+1 against cycle n (cycles in order);
    misfire or partial-burn cycles (``misfire``/``partial_burn`` columns when present) in red."""
    fig = Figure(figsize=(STYLE["figsize_in"][1], STYLE["figsize_in"][1]), dpi=STYLE["dpi"])
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    part = per_cycle.sort("cycle")
    _return_map(ax, part["imep_net_bar"].to_numpy(), _flagged(part))
    ax.grid(True, alpha=STYLE["grid_alpha"])
    ax.set_title(title or "Return map", fontsize=STYLE["font_size"] + 1)
    fig.tight_layout()
    return figure_png(fig)


def _flagged(part: pl.DataFrame) -> np.ndarray | None:
    if not {"misfire", "partial_burn"} <= set(part.columns):
        return None
    return (part["misfire"].fill_null(False) | part["partial_burn"].fill_null(False)).to_numpy()


def plot_cycle_statistics(per_cycle: pl.DataFrame, *, title: str = "") -> bytes:
    """One measurement's cycle-to-cycle variation: the return map of net IMEP and histograms of
    net IMEP, pmax and CA50 over its cycles (mean and +-1 standard deviation marked). Needs the
    columns of :data:`CYCLE_COLUMNS`; raises ``ValueError`` without them or with < 2 cycles."""
    missing = [c for c in CYCLE_COLUMNS if c not in per_cycle.columns]
    if missing:
        raise ValueError(f"the cycle figure needs columns {CYCLE_COLUMNS}; missing {missing}")
    part = per_cycle.sort("cycle")
    if part.height < 2:
        raise ValueError(f"{part.height} cycle(s): a return map needs at least 2")
    fig = Figure(figsize=(STYLE["figsize_in"][0], STYLE["figsize_in"][0] * 0.75), dpi=STYLE["dpi"])
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2)
    _return_map(axes[0, 0], part["imep_net_bar"].to_numpy(), _flagged(part))
    for ax, col, label in (
        (axes[0, 1], "imep_net_bar", "IMEP net [bar]"),
        (axes[1, 0], "pmax_bar", "pmax [bar]"),
        (axes[1, 1], "ca50_deg", "CA50 [°CA after firing TDC]"),
    ):
        x = part[col].to_numpy().astype(np.float64)
        x = x[np.isfinite(x)]
        if x.size:
            ax.hist(x, bins=min(30, max(5, x.size // 4)), color=STYLE["color_main"], alpha=0.8)
            m, s = float(x.mean()), float(x.std(ddof=1)) if x.size > 1 else 0.0
            for v, ls in ((m, "-"), (m - s, ":"), (m + s, ":")):
                ax.axvline(v, color=STYLE["color_highlight"], linestyle=ls, linewidth=1.0)
        ax.set_xlabel(label, fontsize=STYLE["font_size"])
        ax.set_ylabel("cycles", fontsize=STYLE["font_size"])
    for ax in axes.ravel():
        ax.grid(True, alpha=STYLE["grid_alpha"])
        ax.tick_params(labelsize=STYLE["font_size"])
    fig.suptitle(title or "Cycle-to-cycle variation", fontsize=STYLE["font_size"] + 1)
    fig.tight_layout()
    return figure_png(fig)


ENERGY_PARTS: tuple[tuple[str, str], ...] = (
    ("energy_brake_work_j", "brake work"),
    ("energy_friction_pumping_j", "friction and pumping"),
    ("energy_wall_heat_j", "wall heat"),
    ("energy_exhaust_sensible_j", "exhaust, sensible (first law at EVO)"),
    ("energy_unburned_j", "unburned, chemical (exhaust CO, HC, H2)"),
    ("energy_unaccounted_j", "unaccounted (pressure vs exhaust)"),
)
"""The stacked parts of the energy-balance figure, bottom up, and their legend labels (the
columns of :data:`pipelines.measurement.energy_balance.ENERGY_BALANCE_COLUMNS`)."""


def plot_energy_balance(frame: pl.DataFrame, *, title: str = "") -> bytes:
    """Where the fuel energy goes, per OP and fuel: one stacked bar per (op, fuel) of
    :data:`ENERGY_PARTS` as a share of the fuel energy [%] (a negative unaccounted part drawn
    below zero), the fuel-burn heat release as a marker. Input: the
    ``energy_balance_by_op_and_fuel`` view (``op``, ``fuel``, ``fuel_energy_per_cycle_j``,
    ``total_hr_j`` and the parts). Raises ``ValueError`` on a missing column or no rows."""
    need = ("op", "fuel", "fuel_energy_per_cycle_j", "total_hr_j", *(c for c, _ in ENERGY_PARTS))
    missing = [c for c in need if c not in frame.columns]
    if missing:
        raise ValueError(f"the energy balance figure needs columns {need}; missing {missing}")
    if frame.height == 0:
        raise ValueError("no rows for the energy balance figure")
    ops = op_order(frame["op"].unique().to_list())
    fuels = fuel_order(frame["fuel"].unique().to_list())
    rows = [
        r
        for op in ops
        for f in fuels
        for r in frame.filter((pl.col("op") == op) & (pl.col("fuel") == f)).iter_rows(named=True)
    ]
    x = np.arange(len(rows), dtype=np.float64)
    fig = Figure(figsize=(max(STYLE["figsize_in"][0], 0.28 * len(rows) + 3.0),
                          STYLE["figsize_in"][1] * 1.2), dpi=STYLE["dpi"])  # fmt: skip
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    colours = ("#1f77b4", "#aec7e8", "#ff7f0e", "#d62728", "#2ca02c", "#7f7f7f")
    pos, neg = np.zeros(len(rows)), np.zeros(len(rows))
    for (col, label), colour in zip(ENERGY_PARTS, colours, strict=True):
        share = np.array(
            [100.0 * float(r[col]) / float(r["fuel_energy_per_cycle_j"]) for r in rows]
        )
        share = np.nan_to_num(share)
        base = np.where(share >= 0.0, pos, neg)
        ax.bar(x, share, bottom=base, color=colour, label=label, width=0.8)
        pos, neg = pos + np.maximum(share, 0.0), neg + np.minimum(share, 0.0)
    heat = [100.0 * float(r["total_hr_j"]) / float(r["fuel_energy_per_cycle_j"]) for r in rows]
    ax.plot(x, heat, linestyle="none", marker="_", markersize=12, color="black",
            label="heat release (fuel burn)")  # fmt: skip
    ax.axhline(0.0, color="black", linewidth=0.5)
    ax.set_xticks(x)
    ax.set_xticklabels([f"{r['op']} {r['fuel']}" for r in rows], rotation=90,
                       fontsize=STYLE["font_size"] - 1)  # fmt: skip
    ax.set_ylabel("share of the fuel energy [%]", fontsize=STYLE["font_size"])
    ax.tick_params(axis="y", labelsize=STYLE["font_size"])
    ax.grid(True, axis="y", alpha=STYLE["grid_alpha"])
    legend_outside(ax)
    set_title(ax, title or "Energy balance per operating point and fuel")
    fig.tight_layout()
    return figure_png(fig)
