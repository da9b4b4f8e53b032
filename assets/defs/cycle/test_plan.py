"""``test_plan``: the bench points that cover the cycle, the grid OPs plus idle and high-power
points (docs/method.md §7.7, :mod:`pipelines.cycle.bench_plan`)."""

import dagster as dg
import polars as pl

from assets.figures import markdown_table
from assets.resources import CyclebenchSettings
from assets.storage.vehicles import rows_of_vehicle
from pipelines.cycle.bench_plan import (
    DEFAULT_BUDGET_POINTS,
    DEFAULT_FILL_POINTS,
    DEFAULT_TARGET_WORK_PCT,
    plan_test_points,
    with_sampling_frequency,
)
from pipelines.cycle.vehicle import load_vehicle


class PlanConfig(dg.Config):
    """``budget_points``: at most this many points beyond the grid OPs (idle and fill points
    included); ``target_work_pct``: the share of the positive engine work the measured points
    must hold; ``fill_points``: then this many points where the estimate's model variance falls
    most; ``target_u_pct``: then more fill points while the expected NOx model u on the prior is
    above it (None: no more), within the budget."""

    budget_points: int = DEFAULT_BUDGET_POINTS
    fill_points: int = DEFAULT_FILL_POINTS
    target_work_pct: float = DEFAULT_TARGET_WORK_PCT
    target_u_pct: float | None = None


@dg.asset(
    group_name="drive_cycle",
    io_manager_key="warehouse_io",
    kinds={"polars", "parquet"},
    description="The test plan: the grid OPs p1..pN (the paper's Table 4 role), an idle point and "
    "high-power points of the cycle until the measured cells and the hull of the measured points "
    f"hold `target_work_pct` of the positive engine work (default {DEFAULT_TARGET_WORK_PCT:g} %), "
    "then fill points where the estimate's model variance of the cycle falls most (more while "
    "the NOx model u expected on a prior is above `target_u_pct`, if given); per point its cycle "
    "seconds, its weight in the "
    "g/km estimate and its expected share of the instrument variance; keyed by the vehicle.",
)
def test_plan(
    context: dg.AssetExecutionContext,
    config: PlanConfig,
    settings: CyclebenchSettings,
    engine_trace: pl.DataFrame,
    operating_points: pl.DataFrame,
) -> pl.DataFrame:
    vehicle = load_vehicle(settings.vehicle_path)
    plan = plan_test_points(  # the tables hold every vehicle's: this vehicle's rows
        rows_of_vehicle(engine_trace, vehicle.name),
        rows_of_vehicle(operating_points, vehicle.name),
        vehicle.engine.idle_speed_rpm,
        target_work_pct=config.target_work_pct,
        budget_points=config.budget_points,
        fill_points=config.fill_points,
        target_u_pct=config.target_u_pct,
        max_torque_nm=vehicle.engine.max_torque_nm,
    )
    plan = with_sampling_frequency(plan, vehicle.bench.crank_resolution_deg).with_columns(
        vehicle=pl.lit(vehicle.name, dtype=pl.String)
    )
    context.add_output_metadata(
        {
            "points": plan.height,
            "held_work_pct": float(plan["held_work_pct"][-1]),
            "expected_nox_model_u_pct": float(plan["expected_nox_model_u_pct"][-1]),
            "table": markdown_table(plan.drop("vehicle")),
        }
    )
    return plan
