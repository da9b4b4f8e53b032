"""The statements of a report computed from the data, never written by hand: the trends with the
gas share ("NOx falls with the LPG share at every OP", :func:`trend_findings`), the change
versus DF100 in compact form, and how well N operating points stand for the cycle.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import pairwise

import polars as pl

from pipelines.core import quantities as units
from pipelines.core.ordering import fuel_order, op_order
from pipelines.report.document import Table


def trend_by_op(
    frame: pl.DataFrame, column: str, direction: str, *, min_relative: float = 0.0
) -> pl.DataFrame:
    """Per OP, whether ``column`` moves monotonically in ``direction`` ("falls" / "rises") as
    the gas share grows (fuels ordered DF100, DF90, ...; repeats averaged). ``min_relative``:
    each step must move by at least that fraction of the DF100 value. Columns ``op,
    monotonic, values``."""
    if direction not in {"falls", "rises"}:
        raise ValueError("direction must be 'falls' or 'rises'")
    fired = frame.filter(pl.col("fuel").is_not_null())
    means = fired.group_by("op", "fuel").agg(pl.col(column).mean())
    order = fuel_order(means["fuel"].to_list())
    rows = []
    for op in op_order(means["op"].unique().to_list()):
        sub = means.filter(pl.col("op") == op)
        lookup = dict(zip(sub["fuel"].to_list(), sub[column].to_list(), strict=True))
        values = [lookup[f] for f in order if f in lookup]
        sign = -1.0 if direction == "falls" else 1.0
        tol = min_relative * abs(values[0]) if values else 0.0
        ok = len(values) >= 2 and all(sign * (b - a) > tol for a, b in pairwise(values))
        rows.append({"op": op, "monotonic": ok, "values": values})
    return pl.DataFrame(
        rows, schema={"op": pl.String, "monotonic": pl.Boolean, "values": pl.List(pl.Float64)}
    )


def trend_findings(emissions_by_op: pl.DataFrame, gas: str = "gas") -> list[str]:
    """The paper's §5.2 statements tested on the data: NOx falls and CO rises with the share of
    the gas (``gas``: its name, "LPG" in the paper) at every OP (Figs. 11-12); CO2 and O2 stay level (Figs. 13-14, spread across fuels per OP)."""
    out = []
    for column, direction, label in (("nox_ppm", "falls", "NOx"), ("co_ppm", "rises", "CO")):
        if column not in emissions_by_op.columns:
            continue
        t = trend_by_op(emissions_by_op, column, direction)
        bad = t.filter(~pl.col("monotonic"))["op"].to_list()
        verdict = "at every OP" if not bad else f"except at {', '.join(bad)}"
        out.append(
            f"{label} {direction} with the {gas} share {verdict} "
            f"({t.height - len(bad)} of {t.height} OPs)."
        )
    for column, label in (("co2_pct", "CO2"), ("o2_pct", "O2")):
        if column not in emissions_by_op.columns:
            continue
        spread = (
            emissions_by_op.filter(pl.col("fuel").is_not_null())
            .group_by("op", "fuel")
            .agg(pl.col(column).mean())
            .group_by("op")
            .agg(((pl.col(column).max() - pl.col(column).min()) / pl.col(column).mean()).alias("r"))
        )
        worst = float(spread["r"].max()) * 100.0 if spread.height else float("nan")
        out.append(f"{label} varies across fuels by at most {worst:.1f} % of its mean at any OP.")
    return out


CHANGE_SUMMARY_METRICS = (
    "nox_ppm", "co_ppm", "co2_pct", "o2_pct", "nox_g_per_kwh", "co_g_per_kwh", "co2_g_per_kwh",
    "imep_net_bar", "pmax_bar", "dpdphi_max_bar_per_deg", "soc_deg", "ca10_deg", "ca50_deg",
    "burn_duration_deg",
)  # fmt: skip


def change_summary(
    change_vs_df100: pl.DataFrame, metrics: Sequence[str] = CHANGE_SUMMARY_METRICS
) -> pl.DataFrame:
    """Compact form of ``sql/change_vs_df100.sql`` (long: ``op, fuel, metric, change_abs,
    change_pct``) for print: one row per metric and dual-fuel blend, one column per OP; crank
    angles (``Quantity.angle`` in the units table) as the absolute change in °CA (a % of an angle
    means nothing), the rest in % of the DF100 value. The ``change`` column says which; the
    ``metric`` column holds the column name (its label: :func:`change_summary_table`)."""
    frame = change_vs_df100.filter(
        pl.col("metric").is_in(list(metrics)) & (pl.col("fuel") != "DF100")
    )
    if frame.height == 0:
        return pl.DataFrame()
    angles = [m for m in metrics if units.change_unit(m) != "%"]
    is_angle = pl.col("metric").is_in(angles)
    frame = frame.with_columns(
        pl.when(is_angle).then(pl.col("change_abs")).otherwise(pl.col("change_pct")).alias("v"),
        pl.col("metric")
        .replace_strict(list(metrics), [units.change_unit(m) for m in metrics], default="%")
        .alias("change"),
    )
    ops = op_order(frame["op"].unique().to_list())
    fuels = fuel_order(frame["fuel"].to_list())
    present = [m for m in metrics if m in set(frame["metric"].to_list())]
    wide = frame.pivot(
        on="op", index=["metric", "fuel", "change"], values="v", aggregate_function="mean"
    )
    return (
        wide.with_columns(
            pl.col("metric").replace_strict(present, list(range(len(present)))).alias("_m"),
            pl.col("fuel").replace_strict(fuels, list(range(len(fuels)))).alias("_f"),
        )
        .sort("_m", "_f")
        .select("metric", "fuel", "change", *ops)
    )


def change_summary_table(summary: pl.DataFrame) -> Table:
    """:func:`change_summary` for print: the quantity's header in ``metric``, each row rounded as
    its change (0.1 % or the angle's decimals)."""
    if summary.height == 0:
        return Table(summary)
    metrics = summary["metric"].to_list()
    labels = [units.header(m) for m in metrics]  # "NOx [ppm]" and "NOx [g/kWh]" apart
    labelled = summary.with_columns(pl.Series("metric", labels))
    return Table(
        labelled,
        "Change versus DF100 at each OP: % of the DF100 value, crank angles in °CA",
        row_decimals=tuple(units.change_decimals(m) for m in metrics),
    )


def op_selection_summary(errors: pl.DataFrame) -> pl.DataFrame:
    """Per N: the largest |error| over the species of the paper-grid set (the grid at the
    vehicle's step, the step the k-medoids rows carry as their scales) and of each k-medoids set
    (``op_selection_error``), columns ``n_ops, <selection>...``."""
    pam = errors.filter(pl.col("method").str.starts_with("pam"))
    if pam.height == 0:
        return pl.DataFrame()
    dn, dt = float(pam["speed_step_rpm"][0]), float(pam["torque_step_nm"][0])
    paper = errors.filter(
        (pl.col("method") == "grid")
        & ((pl.col("speed_step_rpm") - dn).abs() < 1e-9)
        & ((pl.col("torque_step_nm") - dt).abs() < 1e-9)
    )
    worst = (
        pl.concat([paper, pam])
        .group_by("selection", "n_ops")
        .agg(pl.col("abs_error_pct").max().alias("max_abs_error_pct"))
    )
    wide = worst.pivot(on="selection", index="n_ops", values="max_abs_error_pct").sort("n_ops")
    grids = sorted(c for c in wide.columns if c.startswith("grid"))
    return wide.select("n_ops", *grids, *sorted(c for c in wide.columns if c.startswith("pam")))
