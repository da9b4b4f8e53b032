"""The error-vs-N tables of docs/operating_points.md: how well N operating points stand for the
cycle on the bundled engine map, the paper grid against weighted k-medoids, for a vehicle TOML
and for cases of a GTR 15 gear-shift suite folder.

    .venv/bin/python scripts/op_selection_table.py [--vehicle FILE] [--suite DIR --cases 27,80,35]

Prints Markdown: per vehicle a header line and a table of the signed error [%] of fuel and NOx and
the largest |error| over fuel, CO2, NOx and CO, per N, for the grid at the vehicle's step and for
k-medoids weighted by time and by work.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import polars as pl

from pipelines.core.engine_map import EngineMap, ReferenceEngine, load_engine_map
from pipelines.cycle.engine_trace import back_calculate_engine_trace
from pipelines.cycle.gearshift.calculation import calculate_gearshift
from pipelines.cycle.gearshift.suite import load_suite
from pipelines.cycle.op_selection import (
    counted_trace,
    map_engine_of,
    op_selection_error,
    whole_cycle_shares_pct,
)
from pipelines.cycle.suite_vehicle import suite_engine_trace, vehicle_from_suite
from pipelines.cycle.vehicle import Vehicle, load_vehicle, to_gearshift_vehicle
from pipelines.cycle.wltc import load_wltc_cycle, with_driven_speed


def _table(
    name: str,
    wltc_class: str,
    trace: pl.DataFrame,
    vehicle: Vehicle,
    emap: EngineMap,
    engine: ReferenceEngine,
) -> str:
    b = vehicle.bench
    dn, dt = b.grid_speed_step_rpm, b.grid_torque_step_nm
    err = op_selection_error(trace, emap, dn, dt, engine=engine, grid_factors=(1.0,))
    share = whole_cycle_shares_pct(trace, emap, engine)
    counted = counted_trace(trace).speed_rpm.size
    lines = [
        f"**{name}** (WLTC class {wltc_class}; grid {dn:.0f} rpm x {dt:.1f} N m; {counted} counted "
        f"seconds holding {share['fuel']:.1f} % of the cycle's fuel and {share['nox']:.1f} % of "
        f"its NOx)",
        "",
        "| N | grid fuel | grid NOx | grid worst | grid covered | pam_time fuel | pam_time NOx "
        "| pam_time worst | pam_work worst |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for n in sorted(err["n_ops"].unique().to_list()):
        at = err.filter(pl.col("n_ops") == n)

        def val(method: str, species: str, at: pl.DataFrame = at) -> float:
            return float(
                at.filter((pl.col("method") == method) & (pl.col("species") == species))[
                    "error_pct"
                ][0]
            )

        def worst(method: str, at: pl.DataFrame = at) -> float:
            return float(at.filter(pl.col("method") == method)["abs_error_pct"].max())  # type: ignore[arg-type]

        cov = float(at.filter(pl.col("method") == "grid")["covered_seconds_pct"][0])
        lines.append(
            f"| {n} | {val('grid', 'fuel'):+.1f} | {val('grid', 'nox'):+.1f} | "
            f"{worst('grid'):.1f} | {cov:.0f} % | {val('pam_time', 'fuel'):+.1f} | "
            f"{val('pam_time', 'nox'):+.1f} | {worst('pam_time'):.1f} | {worst('pam_work'):.1f} |"
        )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", type=Path, default=None, help="vehicle TOML (default: bundled)")
    ap.add_argument("--suite", type=Path, default=None, help="GTR 15 suite folder")
    ap.add_argument("--cases", default="27,80,35", help="suite cases (default: 27,80,35)")
    args = ap.parse_args()
    emap = load_engine_map()
    v = load_vehicle(args.vehicle)
    cycle = load_wltc_cycle(v.wltc_class)
    shift = calculate_gearshift(to_gearshift_vehicle(v), cycle["speed_kmh"].to_numpy())
    tr = back_calculate_engine_trace(
        with_driven_speed(cycle, shift.speed_kmh), v, shift.gear, shift.clutch_disengaged
    )
    out = [_table(v.name, v.wltc_class, tr, v, emap, map_engine_of(v.engine))]
    if args.suite is not None:
        cases = [int(c) for c in args.cases.split(",") if c.strip()]
        for c in load_suite(args.suite, cases=cases):
            sv = vehicle_from_suite(c.vehicle, f"GTR 15 suite case {c.case}")
            label = (
                f"{sv.name}: {c.vehicle.rated_power_kw:g} kW at {c.vehicle.rated_speed_rpm:g} rpm, "
                f"{sv.engine.max_torque_nm:.0f} N m, {c.vehicle.test_mass_kg:g} kg"
            )
            trace = suite_engine_trace(c.vehicle, c.options, sv)
            out.append(
                _table(label, c.vehicle.wltc_class, trace, sv, emap, map_engine_of(sv.engine))
            )
    print("\n\n".join(out))


if __name__ == "__main__":
    main()
