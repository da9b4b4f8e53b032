"""Cross-fuel artefacts over every measurement in the warehouse (docs/method.md §7-8): the fuel
properties, cycle-weighted emissions per fuel, the measurements set aside with their reason, and
the campaign report with the paper's figures. The comparisons themselves are the DuckDB views of
``sql/`` (one question per file), which the report reads back."""

from pathlib import Path

import dagster as dg
import duckdb
import polars as pl
from upath import UPath

from assets.environment import value
from assets.figures import (
    apply_figure_settings,
    cycle_figures_enabled,
    figure_metadata,
    markdown_table,
    refresh_report_figures,
)
from assets.resources import CyclebenchSettings
from assets.storage import views as warehouse_views
from assets.storage.compaction import read_compacted
from assets.storage.files import write_files_atomic
from assets.storage.landing import load_campaign, rejections_frame
from assets.storage.vehicles import (
    VEHICLE,
    campaign_vehicle_names,
    campaigns_by_vehicle,
    rows_of_vehicle,
)
from pipelines.core.fuels import fuel_properties as registry_fuel
from pipelines.core.fuels import fuel_properties_table
from pipelines.core.ordering import op_order
from pipelines.cycle.clustering import counted_mask
from pipelines.cycle.coverage import (
    operating_point_coverage,
    positive_power_kw,
    second_modes,
    seconds_per_operating_point,
)
from pipelines.exhaust.cycle_results import CELL_MODES, OVERRUN_MODES, cycle_results_by_fuel
from pipelines.exhaust.cycle_weighting import WEIGHTINGS
from pipelines.exhaust.cycle_weighting import cycle_weighted_emissions as weight_by_cycle_share
from pipelines.exhaust.significance import HEADLINE_METRICS, insignificant_changes
from pipelines.exhaust.uncertainty import cycle_weighted_uncertainty
from pipelines.report.comparison import campaign_comparison_blocks
from pipelines.report.content import campaign_report_blocks, figure_formats_of
from pipelines.report.document import Heading
from pipelines.report.figure_cache import FigureSpec
from pipelines.report.figure_inputs import nearest_motored_trace
from pipelines.report.render import report_files

GROUP = "cross_fuel"
PER_MEASUREMENT = ["emissions", "substitution_ratio", "combustion_metrics", "heat_release"]
PLOTS = "pipelines.report.figures"
"""The plot modules (``..._cycle``, ``_combustion``, ``_emissions``): named, imported by the runs
that draw (matplotlib)."""
FIG10_CRANK_RANGE_DEG = (-40.0, 80.0)
"""Crank-angle window of Fig. 10 (:func:`pipelines.report.figures_combustion.plot_pressure_and_hrr`)."""


@dg.asset(
    group_name=GROUP,
    io_manager_key="warehouse_io",
    kinds={"polars", "parquet"},
    deps=["substitution_ratio"],
    description="Per campaign, diesel and each gas the campaign burns (its registry entry and "
    "its own gas_composition): the paper's Table 6 beside the values computed from composition "
    "(LHV, stoichiometric AFR, H/C, O/C, elemental fractions, density), each with its source.",
)
def fuel_properties(settings: CyclebenchSettings) -> pl.DataFrame:
    flows = read_compacted(settings.warehouse, "substitution_ratio")
    return campaign_fuel_properties(settings.landing_path, flows)


def campaign_fuel_properties(landing: Path, flows: pl.DataFrame | None) -> pl.DataFrame:
    """The ``fuel_properties`` rows of every campaign in ``flows`` (the substitution_ratio
    rows): the gases its ``campaign.toml`` resolves (once, :func:`load_campaign`); a campaign
    whose folder is gone keeps the gases its rows name, from the registry's own composition.
    Without a campaign, diesel and the paper's LPG (campaign null)."""
    campaigns = (
        sorted(flows["campaign"].unique().to_list())
        if flows is not None and flows.height and "campaign" in flows.columns
        else []
    )
    tables = []
    for name in campaigns:
        try:
            gases = [f.gas_fuel for f in load_campaign(landing / name).fuels.values() if f.gas_fuel]
        except (OSError, ValueError):  # folder gone or no longer valid: the names the rows hold
            named = flows.filter(pl.col("campaign") == name)  # type: ignore[union-attr]
            gas_names = (
                named["gas"].drop_nulls().unique().to_list() if "gas" in named.columns else []
            )
            gases = [registry_fuel(g) for g in sorted(gas_names)]
        tables.append(fuel_properties_table(gases).with_columns(campaign=pl.lit(name)))
    if not tables:
        tables.append(fuel_properties_table().with_columns(campaign=pl.lit(None, pl.Utf8)))
    table = pl.concat(tables, how="diagonal_relaxed")
    return table.select("campaign", *(c for c in table.columns if c != "campaign"))


class CycleWeightingConfig(dg.Config):
    """How the OPs are weighted over the cycle (:mod:`pipelines.exhaust.cycle_weighting`).

    ``weighting``: ``"time_share"`` (default: the paper's, whose Table 4 "share in test" is each
    cell's share of the counted seconds, as ISO 8178-4's weighting factors are time shares of the
    modes) or ``"work_share"`` (each OP's g/kWh weighted by the positive engine work of its cell)."""

    weighting: str = WEIGHTINGS[0]


@dg.asset(
    group_name=GROUP,
    io_manager_key="warehouse_io",
    kinds={"polars", "parquet"},
    deps=["emissions"],
    description="Brake-specific NOx, CO, CO2 per campaign and fuel, each OP weighted by its "
    "share of the drive cycle (time share, or work share by config); the coverage of the "
    "measured OPs stated beside: of the OPs' shares, of the counted seconds, of the cycle time "
    "and of the positive engine work.",
)
def cycle_weighted_emissions(
    context: dg.AssetExecutionContext,
    config: CycleWeightingConfig,
    settings: CyclebenchSettings,
    operating_points: pl.DataFrame,
    engine_trace: pl.DataFrame,
    campaign_vehicles: pl.DataFrame,
) -> pl.DataFrame:
    emissions = read_compacted(settings.warehouse, "emissions")
    if emissions is None or emissions.height == 0:
        context.log.warning("no fired measurement in the warehouse yet")
        return pl.DataFrame(
            schema={
                "campaign": pl.Utf8,
                "fuel": pl.Utf8,
                "nox_g_per_kwh": pl.Float64,
                "co_g_per_kwh": pl.Float64,
                "co2_g_per_kwh": pl.Float64,
                "cycle_share_covered_pct": pl.Float64,
                "counted_seconds_covered_pct": pl.Float64,
                "cycle_time_covered_pct": pl.Float64,
                "positive_work_covered_pct": pl.Float64,
                "weighting": pl.Utf8,
                VEHICLE: pl.Utf8,
            }
        )
    parts = []
    for vehicle, campaigns in campaigns_by_vehicle(campaign_vehicles).items():
        ops = rows_of_vehicle(operating_points, vehicle)  # each campaign its vehicle's OPs
        trace = rows_of_vehicle(engine_trace, vehicle)
        fired = emissions.filter(pl.col("fuel").is_not_null() & pl.col("campaign").is_in(campaigns))
        if fired.height == 0:
            continue
        part = weight_by_cycle_share(
            fired,
            ops,
            coverage=operating_point_coverage(trace, ops),
            weighting=config.weighting,
        )
        u = cycle_weighted_uncertainty(fired, ops)  # GUM, docs/method.md §11
        if u.width > 2:
            part = part.join(u, on=["campaign", "fuel"], how="left")
        parts.append(part.with_columns(pl.lit(vehicle, dtype=pl.Utf8).alias(VEHICLE)))
    table = (
        pl.concat(parts, how="diagonal_relaxed")
        if parts
        else pl.DataFrame(schema={"campaign": pl.Utf8, "fuel": pl.Utf8, VEHICLE: pl.Utf8})
    )
    context.add_output_metadata({"weighting": config.weighting, "table": markdown_table(table)})
    return table


class CycleResultsConfig(dg.Config):
    """How the seconds without power count (:mod:`pipelines.exhaust.cycle_results`).

    ``overrun``: ``"fuel_cut"`` (default: braking and coasting in gear burn no fuel) or
    ``"idle"`` (an engine that does not cut fuel: those seconds at the zero-load rate).
    ``cells``: ``"interpolated"`` (default: the seconds in a measured OP's cell at the estimate
    at their own speed and power, which passes through the OP) or ``"cell"`` (at the OP's
    measured rate, the paper's cell approximation)."""

    overrun: str = OVERRUN_MODES[0]
    cells: str = CELL_MODES[0]


FLOW_UNCERTAINTY_COLUMNS = tuple(
    f"u_{f}_g_per_s{part}" for f in ("diesel", "gas") for part in ("", "_random")
)


@dg.asset(
    group_name=GROUP,
    io_manager_key="warehouse_io",
    kinds={"polars", "parquet"},
    deps=["emissions", "substitution_ratio"],
    description="Per campaign and fuel: NOx, CO, CO2 in g/km and diesel and gas in l/100 km "
    "over every second of the cycle: every powered second interpolated between the measured "
    "points in speed and power (the measured OPs' cells too, or at the OPs' rates: "
    "config; a trend beyond them), idle at the zero-load estimate, overrun as fuel cut-off "
    "(config); the paper's time-share estimate beside; u_* the GUM standard uncertainty, "
    "instrument and model (error variance scaled by leave-one-out) parts apart and combined.",
)
def cycle_results(
    context: dg.AssetExecutionContext,
    config: CycleResultsConfig,
    settings: CyclebenchSettings,
    operating_points: pl.DataFrame,
    engine_trace: pl.DataFrame,
    campaign_vehicles: pl.DataFrame,
) -> pl.DataFrame:
    emissions = read_compacted(settings.warehouse, "emissions")
    flows = read_compacted(settings.warehouse, "substitution_ratio")
    if emissions is None or emissions.height == 0 or flows is None or flows.height == 0:
        context.log.warning("no fired measurement in the warehouse yet")
        return pl.DataFrame(
            schema={
                "campaign": pl.Utf8,
                "fuel": pl.Utf8,
                "cycle_distance_km": pl.Float64,
                VEHICLE: pl.Utf8,
            }
        )
    keys = ["campaign", "measurement"]
    measurements = emissions.filter(pl.col("fuel").is_not_null()).join(
        flows.select(
            *keys,
            "speed_rpm",  # where the point lies, for the estimate between the points
            "diesel_g_per_s",
            "gas_g_per_s",
            # GUM u of the flows (docs/method.md §11), absent on warehouses written before them
            *(c for c in FLOW_UNCERTAINTY_COLUMNS if c in flows.columns),
        ),
        on=keys,
        how="inner",
    )
    parts = []
    for vehicle, campaigns in campaigns_by_vehicle(campaign_vehicles).items():
        ops = rows_of_vehicle(operating_points, vehicle)  # each campaign its vehicle's cycle
        trace = rows_of_vehicle(engine_trace, vehicle)
        of_vehicle = measurements.filter(pl.col("campaign").is_in(campaigns))
        if of_vehicle.height == 0:
            continue
        part = cycle_results_by_fuel(
            of_vehicle,
            cycle_seconds(trace, ops),
            float(operating_point_coverage(trace, ops)["cycle_distance_km"][0]),
            overrun=config.overrun,
            cells=config.cells,
            paper_shares=ops.select("op", "share_pct"),
        )
        parts.append(part.with_columns(pl.lit(vehicle, dtype=pl.Utf8).alias(VEHICLE)))
    table = (
        pl.concat(parts, how="diagonal_relaxed")
        if parts
        else pl.DataFrame(schema={"campaign": pl.Utf8, "fuel": pl.Utf8, VEHICLE: pl.Utf8})
    )
    context.add_output_metadata({"table": markdown_table(table)})
    return table


def cycle_seconds(trace: pl.DataFrame, ops: pl.DataFrame) -> pl.DataFrame:
    """One vehicle's cycle seconds as :func:`cycle_results_by_fuel` takes them: each second's OP
    cell, mode, speed, positive power and whether it is counted."""
    torque = trace["engine_torque_nm"].cast(pl.Float64).fill_null(float("nan"))
    return pl.DataFrame(
        {
            "op": seconds_per_operating_point(trace, ops),
            "mode": second_modes(trace),
            "engine_speed_rpm": trace["engine_speed_rpm"].cast(pl.Float64),
            "positive_power_kw": positive_power_kw(trace),
            "counted": counted_mask(
                trace["in_traction"], trace["below_min_torque"], torque.to_numpy()
            ),
        }
    )


@dg.asset(
    group_name=GROUP,
    io_manager_key="warehouse_io",
    kinds={"polars", "parquet"},
    deps=PER_MEASUREMENT,
    description="Measurements set aside: the file, the broken rule, the message and when. "
    "Their files stay where they are; the cross-fuel tables carry on without them.",
)
def rejected_measurements(
    context: dg.AssetExecutionContext, settings: CyclebenchSettings
) -> pl.DataFrame:
    frame = rejections_frame(settings.warehouse, settings.landing_path)
    context.add_output_metadata(
        {
            "rejected": frame.height,
            "table": markdown_table(
                frame.select("campaign", "measurement", "stage", "rule", "file", "reason")
            ),
        }
    )
    return frame


def figure_10_specs(heat_release: pl.DataFrame, campaign: str) -> list[FigureSpec]:
    """Paper Fig. 10 for every OP, to draw: pressure, NHRR and the fuel burn's (gross) rate
    against crank angle, one curve per fuel and the motored trace recorded nearest the OP's speed."""
    fired = heat_release.filter(pl.col("mode") == "fired")
    motored = heat_release.filter(pl.col("mode") == "motored")
    out = []
    for op in op_order(fired["op"].unique().to_list()):
        curves = fired.filter(pl.col("op") == op)
        if motored.height:
            trace = nearest_motored_trace(motored, float(curves["speed_rpm"][0]), op)
            curves = pl.concat([curves, trace], how="diagonal_relaxed")
        out.append(
            FigureSpec(
                f"fig10_{op}",
                f"{PLOTS}_combustion:plot_pressure_and_hrr",
                (curves, op),
                {
                    "crank_range_deg": FIG10_CRANK_RANGE_DEG,
                    "title": f"Fig. 10: pressure, net and gross HRR at {op} ({campaign})",
                },
            )
        )
    return out


def figure_10_by_op(heat_release: pl.DataFrame, campaign: str) -> dict[str, bytes]:
    """:func:`figure_10_specs`, drawn."""
    return {s.name: f for s in figure_10_specs(heat_release, campaign) for f in s.render().values()}


def cycle_figure_specs(con: duckdb.DuckDBPyConnection, campaign: str) -> list[FigureSpec]:
    """Per fired measurement, to draw: its return map of IMEP and histograms of IMEP, pmax and
    CA50 over its cycles (:func:`pipelines.report.figures_combustion.plot_cycle_statistics`)."""
    cols = ", ".join(("measurement", "cycle", "imep_net_bar", "pmax_bar", "ca50_deg"))
    names = {c[0] for c in con.sql("DESCRIBE combustion_metrics_per_cycle").fetchall()}
    flags = ", misfire, partial_burn" if {"misfire", "partial_burn"} <= names else ""
    frame = con.sql(
        f"SELECT {cols}{flags} FROM combustion_metrics_per_cycle "
        "WHERE campaign = $campaign AND mode = 'fired' ORDER BY measurement, cycle",
        params={"campaign": campaign},
    ).pl()
    out = []
    for (name,), part in frame.group_by(["measurement"], maintain_order=True):
        if part.height >= 2:
            out.append(
                FigureSpec(
                    f"cycles_{name}",
                    f"{PLOTS}_combustion:plot_cycle_statistics",
                    (part,),
                    {"title": f"Cycle-to-cycle variation: {name} ({campaign})"},
                )
            )
    return out


def cycle_figures_by_measurement(con: duckdb.DuckDBPyConnection, campaign: str) -> dict[str, bytes]:
    """:func:`cycle_figure_specs`, drawn."""
    return {s.name: s.render()[s.name] for s in cycle_figure_specs(con, campaign)}


def vehicle_rows(frame: pl.DataFrame | None, vehicle: str | None) -> pl.DataFrame | None:
    """A vehicle-keyed table's rows of ``vehicle`` (all of it for a table without vehicle names
    or a campaign whose vehicle is not known: the warehouse's one)."""
    if frame is None or VEHICLE not in frame.columns:
        return frame
    if vehicle is None:
        held = frame[VEHICLE].drop_nulls().unique().to_list()
        return rows_of_vehicle(frame, held[0]) if len(held) == 1 else None
    return rows_of_vehicle(frame, vehicle)


def without_vehicle(frame: pl.DataFrame | None) -> pl.DataFrame | None:
    """A campaign's rows without the ``vehicle`` column (one value; the report names it in its
    comparison across vehicles)."""
    return frame.drop("vehicle", strict=False) if frame is not None else None


REPORT_VIEWS = (
    "emissions_by_op_and_fuel",
    "substitution_ratio",
    "fuel_properties",
    "substitution_ratio_table",
    "combustion_by_op_and_fuel",
    "energy_balance_by_op_and_fuel",
    "change_vs_df100",
    "cycle_weighted_by_fuel",
    "cycle_results_by_fuel",
    "cycle_results_by_vehicle",
)
"""The views the report tabulates or plots, each read once for every campaign."""


class ByCampaign:
    """One view's rows read once, handed out per campaign in the view's own order (a view
    without a ``campaign`` column is the same for every campaign; a missing view is None).

    The report used to run every view once per campaign and keep that campaign's rows, so each
    campaign cost a read of the whole warehouse: quadratic in the number of campaigns."""

    def __init__(self, con: duckdb.DuckDBPyConnection, view: str) -> None:
        try:
            self.frame: pl.DataFrame | None = con.sql(f"SELECT * FROM {view}").pl()
        except Exception:  # a view not there (yet): the report says so instead
            self.frame = None
        self.parts: dict[str, pl.DataFrame] = {}
        if self.frame is not None and "campaign" in self.frame.columns:
            self.parts = {
                key[0]: part
                for key, part in self.frame.partition_by(
                    "campaign", as_dict=True, maintain_order=True
                ).items()
            }

    def rows(self, campaign: str) -> pl.DataFrame | None:
        if self.frame is None or "campaign" not in self.frame.columns:
            return self.frame
        return self.parts.get(campaign, self.frame.clear())


def heat_release_with_speed(con: duckdb.DuckDBPyConnection, campaign: str) -> pl.DataFrame:
    """One campaign's mean-cycle heat release with the measurement's speed, for Fig. 10: only the
    rows and columns the figure uses (its crank-angle window), read by a filter on ``campaign``
    that DuckDB resolves from the compact files' statistics; in measurement and crank-angle order
    (a figure's key hashes its rows in order: :mod:`pipelines.report.figure_cache`)."""
    lo, hi = FIG10_CRANK_RANGE_DEG
    return con.sql(
        "SELECT h.*, m.speed_rpm FROM heat_release h JOIN combustion_metrics m "
        "ON h.campaign = m.campaign AND h.measurement = m.measurement "
        "WHERE h.campaign = $campaign AND m.campaign = $campaign "
        "AND h.crank_deg BETWEEN $lo AND $hi "
        # a join's rows come in no fixed order; the figures' keys hash the rows in order
        "ORDER BY h.measurement, h.crank_deg",
        params={"campaign": campaign, "lo": lo, "hi": hi},
    ).pl()


@dg.asset(
    group_name=GROUP,
    io_manager_key="warehouse_io",
    kinds={"polars", "markdown"},
    deps=[
        *PER_MEASUREMENT,
        "cycle_weighted_emissions",
        "cycle_results",
        "campaign_vehicles",
        "fuel_properties",
        "rejected_measurements",
    ],
    description="Per campaign: a Markdown + HTML report with the tables and figures of the "
    "paper's results section (Fig. 10 per OP, Figs. 11-14, SR), under <warehouse>/reports/.",
)
def campaign_report(
    context: dg.AssetExecutionContext, settings: CyclebenchSettings
) -> pl.DataFrame:
    views = warehouse_views.rebuild_views(UPath(settings.warehouse))
    con = warehouse_views.connect_read_only(settings.warehouse)
    rows, meta = [], {}
    try:
        campaigns = [
            r[0]
            for r in con.execute(
                "SELECT DISTINCT campaign FROM pressure_cycles ORDER BY 1"
            ).fetchall()
        ]
        apply_figure_settings()
        rejected = rejections_frame(settings.warehouse, settings.landing_path)
        op_selection_all = (  # one table per vehicle, not per campaign
            con.sql("SELECT * FROM op_selection_error").pl()
            if "op_selection_error" in views["artefacts"]
            else None
        )
        vehicle_of = campaign_vehicle_names(settings.warehouse)
        compare = value("CYCLEBENCH_REPORT_COMPARE") == "1"
        tables = {
            view: ByCampaign(con, view)
            for view in (*REPORT_VIEWS, *(["change_vs_campaign"] if compare else []))
        }
        specs: dict[str, list[FigureSpec]] = {}
        for campaign in campaigns:  # what each figure draws, read first; drawn below if changed
            emissions = tables["emissions_by_op_and_fuel"].rows(campaign)
            sr = tables["substitution_ratio"].rows(campaign)
            hr = (
                heat_release_with_speed(con, campaign)
                if {"heat_release", "combustion_metrics"} <= set(views["artefacts"])
                else None
            )
            todo: list[FigureSpec] = []
            op_selection = vehicle_rows(op_selection_all, vehicle_of.get(campaign))
            if emissions is not None and emissions.height:
                todo.append(
                    FigureSpec(
                        "figs11_14",
                        f"{PLOTS}_emissions:plot_figures_11_to_14",
                        (emissions, campaign),
                    )
                )
            if sr is not None and sr.height:
                todo.append(
                    FigureSpec(
                        "sr_measured_vs_nominal",
                        f"{PLOTS}_emissions:plot_sr_measured_vs_nominal",
                        (sr, f"SR measured vs nominal ({campaign})"),
                    )
                )
            if hr is not None and hr.height:
                todo.extend(figure_10_specs(hr, campaign))
            balance = tables["energy_balance_by_op_and_fuel"].rows(campaign)
            if balance is not None and balance.height:
                todo.append(
                    FigureSpec(
                        "energy_balance",
                        f"{PLOTS}_combustion:plot_energy_balance",
                        (balance,),
                        {"title": f"Energy balance per OP and fuel ({campaign})"},
                    )
                )
            if op_selection is not None and op_selection.height:
                todo.append(
                    FigureSpec(
                        "fig_op_selection_error",
                        f"{PLOTS}_cycle:plot_op_selection_error",
                        (op_selection,),
                    )
                )
            if "combustion_metrics_per_cycle" in views["artefacts"] and cycle_figures_enabled():
                todo.extend(cycle_figure_specs(con, campaign))
            specs[campaign] = todo
        refreshed = refresh_report_figures(
            settings.warehouse,
            specs,
            workers=settings.measurement_workers,
            log=context.log.info,
        )
        for campaign in campaigns:
            emissions = tables["emissions_by_op_and_fuel"].rows(campaign)
            figures = refreshed.figures[campaign]
            names = {key: f"{key}.png" for key in figures}
            blocks = campaign_report_blocks(
                campaign,
                fuel_properties=tables["fuel_properties"].rows(campaign),
                substitution_ratio_table=tables["substitution_ratio_table"].rows(campaign),
                emissions_by_op=emissions,
                combustion_by_op=tables["combustion_by_op_and_fuel"].rows(campaign),
                energy_balance=tables["energy_balance_by_op_and_fuel"].rows(campaign),
                change_vs_df100=tables["change_vs_df100"].rows(campaign),
                cycle_weighted=without_vehicle(tables["cycle_weighted_by_fuel"].rows(campaign)),
                cycle_results=without_vehicle(tables["cycle_results_by_fuel"].rows(campaign)),
                vehicles=tables["cycle_results_by_vehicle"].frame,
                figures=names,
                set_aside=rejected.filter(pl.col("campaign") == campaign),
                op_selection_error=vehicle_rows(op_selection_all, vehicle_of.get(campaign)),
                figure_formats=figure_formats_of(figures.values()),
            )
            if compare:  # CYCLEBENCH_REPORT_COMPARE=1: against every other campaign
                at = next(
                    (
                        i
                        for i, b in enumerate(blocks)
                        if isinstance(b, Heading) and b.text == "Checks"
                    ),
                    len(blocks),
                )
                blocks[at:at] = campaign_comparison_blocks(
                    tables["change_vs_campaign"].rows(campaign), campaign
                )
            folder = UPath(settings.warehouse) / "reports" / campaign
            written = write_files_atomic(  # the figures are written (or kept) already
                folder,
                report_files(blocks, title=f"cyclebench campaign report: {campaign}"),
            )
            for key, png in figures.items():
                meta |= figure_metadata(settings.warehouse, f"{campaign}_{key}", png)
            md = written["report.md"]
            rows.append({"campaign": campaign, "report_path": str(md), "figures": len(figures)})
            meta[f"report_{campaign}"] = dg.MetadataValue.path(str(md))
        meta["figures_drawn"] = dg.MetadataValue.int(len(refreshed.drawn))
        meta["figures_kept"] = dg.MetadataValue.int(len(refreshed.kept))
    finally:
        con.close()
    context.add_output_metadata(meta)
    return pl.DataFrame(
        rows, schema={"campaign": pl.Utf8, "report_path": pl.Utf8, "figures": pl.Int64}
    )


def inside_table(inside: pl.DataFrame) -> dg.MetadataValue:
    """The fuel differences inside their uncertainty as a Markdown table: campaign, OP, fuel,
    metric, change versus DF100, its expanded uncertainty and the outcome (``warning``)."""
    lines = [
        "| campaign | op | fuel | metric | change vs DF100 | limit: U (k = 2) | outcome |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {r['campaign']} | {r['op']} | {r['fuel']} | {r['metric']} | {r['change_abs']:.4g} "
        f"| {r['u_change_abs']:.2g} | warning: inside U |"
        for r in inside.iter_rows(named=True)
    ]
    return dg.MetadataValue.md("\n".join(lines))


@dg.asset_check(
    asset="campaign_report",
    description="A warning (severity WARN), never a failure: the results stand; the Dagster UI "
    "still labels a WARN check that did not pass 'Failed', with a yellow mark. Each fuel "
    "comparison of a headline metric (g/kWh, IMEP, CA50, heat released: change_vs_df100) is "
    "larger than its expanded uncertainty (k = 2); the warning lists those inside it, which the "
    "data cannot tell from no change. Passes when there is nothing to compare.",
)
def fuel_differences_beyond_uncertainty(settings: CyclebenchSettings) -> dg.AssetCheckResult:
    con = warehouse_views.connect_read_only(settings.warehouse)
    try:
        change = con.sql("SELECT * FROM change_vs_df100").pl()
    except duckdb.Error:  # no view yet (no fired measurement): nothing to compare
        change = pl.DataFrame()
    finally:
        con.close()
    inside = insignificant_changes(change)
    judged = (
        change.filter(
            pl.col("metric").is_in(list(HEADLINE_METRICS))
            & (pl.col("fuel") != "DF100")
            & pl.col("change_significant").is_not_null()
        ).height
        if {"metric", "fuel", "change_significant"} <= set(change.columns)
        else 0
    )
    listed = [
        f"{r['campaign']} {r['op']} {r['fuel']} {r['metric']}: {r['change_abs']:.4g} "
        f"(u {r['u_change_abs']:.2g})"
        for r in inside.iter_rows(named=True)
    ]
    return dg.AssetCheckResult(
        passed=inside.height == 0,
        severity=dg.AssetCheckSeverity.WARN,
        metadata={
            "severity": "WARN: a finding to read, not a failure; the results stand"
            if inside.height
            else "WARN check: passed",
            "summary": f"{inside.height} of {judged} fuel differences lie inside their expanded "
            "uncertainty (k = 2): the data cannot tell them from no change (the check's `list` "
            "metadata names them)",
            "comparisons": judged,
            "inside_uncertainty": inside.height,
            "list": dg.MetadataValue.json(listed[:200]),
            "inside_table": inside_table(inside.head(200)),
        },
    )
