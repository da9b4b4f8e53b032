"""``op_selection_error`` and ``optimised_operating_points``: how well N operating points stand for
the cycle on the bundled engine map (the synthetic bench's forward model), the paper's grid against
weighted k-medoids (:mod:`pipelines.cycle.op_selection`)."""

import dagster as dg
import polars as pl

from assets.figures import markdown_table, save_figure_spec
from assets.resources import CyclebenchSettings
from assets.storage.vehicles import VEHICLE, rows_of_vehicle
from pipelines.core.engine_map import load_engine_map
from pipelines.cycle.op_selection import (
    map_engine_of,
    op_selection_error,
    optimised_operating_points,
    whole_cycle_shares_pct,
    worst_species_error,
)
from pipelines.cycle.vehicle import load_vehicle


class OpSelectionConfig(dg.Config):
    """N range, grid-step factors and k-medoids weightings compared; 0 = the vehicle file's N."""

    n_min: int = 3
    n_max: int = 15
    grid_factors: str = "0.5,1,1.5,2"
    weightings: str = "time"
    n_operating_points: int = 0
    weighting: str = "time"


@dg.multi_asset(
    group_name="drive_cycle",
    outs={
        "op_selection_error": dg.AssetOut(
            io_manager_key="warehouse_io",
            kinds={"polars", "parquet"},
            description="Per selection method, grid step, N and species (fuel, CO2, NOx, CO): the "
            "counted seconds' integral on the engine map against the N-OP estimate, error in %; "
            "keyed by vehicle.",
        ),
        "optimised_operating_points": dg.AssetOut(
            io_manager_key="warehouse_io",
            kinds={"polars", "parquet"},
            description="Weighted k-medoids (PAM) operating points p1..pN of the counted seconds, "
            "with their time shares from the assignment; keyed by vehicle.",
        ),
    },
)
def op_selection(
    context: dg.AssetExecutionContext,
    config: OpSelectionConfig,
    settings: CyclebenchSettings,
    engine_trace: pl.DataFrame,
):
    vehicle = load_vehicle(settings.vehicle_path)
    engine_trace = rows_of_vehicle(engine_trace, vehicle.name)  # the table holds every vehicle's
    bench = vehicle.bench
    n_ops = config.n_operating_points if config.n_operating_points > 0 else bench.n_operating_points
    emap = load_engine_map()
    engine = map_engine_of(vehicle.engine)
    errors = op_selection_error(
        engine_trace,
        emap,
        bench.grid_speed_step_rpm,
        bench.grid_torque_step_nm,
        engine=engine,
        n_range=range(config.n_min, config.n_max + 1),
        grid_factors=[float(f) for f in config.grid_factors.split(",") if f.strip()],
        weightings=[w.strip() for w in config.weightings.split(",") if w.strip()],
        speed_origin_rpm=bench.grid_speed_origin_rpm,
        torque_origin_nm=bench.grid_torque_origin_nm,
    )
    ops = optimised_operating_points(
        engine_trace,
        n_ops,
        bench.grid_speed_step_rpm,
        bench.grid_torque_step_nm,
        weighting=config.weighting,
        resolution_deg=bench.crank_resolution_deg,
        chain_from=config.n_min,
    )
    from pipelines.report.figure_cache import FigureSpec

    figure = save_figure_spec(  # drawn only when the figure's data changed
        settings.warehouse,
        FigureSpec(
            "fig_op_selection_error",
            "pipelines.report.figures_cycle:plot_op_selection_error",
            (errors,),
        ),
    )
    shares = whole_cycle_shares_pct(engine_trace, emap, engine)
    at_n = worst_species_error(errors).filter(pl.col("n_ops") == n_ops)
    keyed = pl.lit(vehicle.name, dtype=pl.String).alias(VEHICLE)
    yield dg.Output(
        errors.with_columns(keyed),
        output_name="op_selection_error",
        metadata={
            **figure,
            "n_operating_points": n_ops,
            **{f"counted_share_of_cycle_{s}_pct": round(v, 2) for s, v in shares.items()},
            "at_vehicle_n": markdown_table(at_n),
        },
    )
    yield dg.Output(
        ops.with_columns(keyed),
        output_name="optimised_operating_points",
        metadata={"method": f"pam_{config.weighting}", "table": markdown_table(ops)},
    )
