"""The cycle's g/km against the engine's truth, second by second, on three vehicles.

    .venv/bin/python benchmarks/accuracy_cycle_truth.py [--warehouse DIR] [--fuels DF100,DF70]
        [--wanted-u-pct 5] [--max-budget-points 14]

Truth: the synthetic bench's forward model tabulated per fuel
(``pipelines/data/engine_map/synthetic_<fuel>.csv``) integrated over every second of the vehicle's
engine trace (:func:`pipelines.cycle.op_selection.whole_cycle_mass_g`: powered seconds at their
speed and torque, idle at zero torque, overrun as fuel cut-off), over the trace's distance.

Measured points, two sets per vehicle: the vehicle's grid OPs alone (its clustering, as the
``operating_points`` asset), and the grid OPs plus the points the test plan adds
(:func:`pipelines.cycle.bench_plan.plan_test_points`: idle and high-power points). Their mass rates come from the forward model
itself, solved at each point (``engine_map_point_g_per_s``, not the tabulated map: the estimate
never reads a map), with the demo warehouse's instrument uncertainty (``--warehouse``: the
median relative u of each species over its fired measurements; without it 2 % of reading, all
systematic). With ``--warehouse`` the demo vehicle's rates are the warehouse's measured ones: the grid
OPs', and the plan's added points' too when the demo measured them (``cyclebench demo`` measures
its ``test_plan``).

A second round where the stated u asks for it (the lab's step after measuring the plan): when a
vehicle's NOx u (k = 1, as the estimate states it, never the truth) is above ``--wanted-u-pct``
on any fuel, the plan is extended by one fill point at a time (the plan with one more fill point
and one more in the budget: its first points are the same, so the measured ones stay) until the
stated u is within it or ``--max-budget-points`` is reached; those rows are labelled
``plan + N fill``. Not with a warehouse's own measurements (the demo's added points would need
measuring).

Printed per vehicle and fuel and species: truth, headline (``cycle_results_by_fuel``), its
error, u (k = 1) with its instrument and model parts, the paper's time-share estimate and its
error. Not a test (the tests hold the parts by hand on toy cycles).

Vehicles: the bundled Golf IV 1.9 TDI (WLTC class 3b); the same car as a heavier estate (mass in
running order and maximum laden mass +250 kg); and a van of WLTC class 2 on the same engine
(mass in running order 2600 kg, maximum laden 3300 kg, C_d 0.35, 1.9 m x 1.9 m; PMR 33 W/kg).
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import polars as pl

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipelines.cycle.bench_plan import plan_test_points  # noqa: E402
from pipelines.cycle.clustering import (  # noqa: E402
    bench_grid_operating_points,
    counted_mask,
)
from pipelines.cycle.coverage import (  # noqa: E402
    operating_point_coverage,
    positive_power_kw,
    second_modes,
    seconds_per_operating_point,
)
from pipelines.cycle.engine_trace import vehicle_engine_trace  # noqa: E402
from pipelines.cycle.op_selection import whole_cycle_mass_g  # noqa: E402
from pipelines.cycle.vehicle import Vehicle, load_vehicle  # noqa: E402
from pipelines.exhaust.cycle_results import cycle_results_by_fuel  # noqa: E402
from pipelines.synthetic.engine_map import (  # noqa: E402
    engine_map_point_g_per_s,
    synthetic_engine_map,
)

SPECIES = ("nox", "co2", "co")
BUNDLED = ROOT / "pipelines" / "data" / "vehicles" / "golf4_19tdi_ajm.toml"
VAN = ROOT / "pipelines" / "data" / "vehicles" / "van_class2_ajm.toml"


def variant(name: str, values: dict[str, object], folder: Path, base: Path = BUNDLED) -> Vehicle:
    """The vehicle TOML ``base`` (the bundled one) with the lines ``key = ...`` of ``values``
    replaced (each key once in the file), written to ``folder`` and loaded (validated) as any
    vehicle TOML."""
    text = base.read_text(encoding="utf-8")
    for key, value in {"name": name, **values}.items():
        literal = f'"{value}"' if isinstance(value, str) else repr(value)
        text, n = re.subn(rf"(?m)^{key} = .*$", f"{key} = {literal}", text, count=1)
        if n != 1:
            raise KeyError(f"{key} not in {base}")
    path = folder / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return load_vehicle(path)


def vehicles(folder: Path) -> dict[str, Vehicle]:
    golf = load_vehicle(BUNDLED)
    return {
        "demo (Golf IV, 3b)": golf,
        "estate (+250 kg)": variant(
            "estate",
            {
                "mass_running_order_kg": golf.mass_running_order_kg + 250.0,
                "max_laden_mass_kg": golf.max_laden_mass_kg + 250.0,
            },
            folder,
        ),
        # the bundled second vehicle (promoted from this benchmark's variant of the demo car)
        "van (class 2)": load_vehicle(VAN),
    }


def seconds_of(trace: pl.DataFrame, ops: pl.DataFrame) -> pl.DataFrame:
    torque = trace["engine_torque_nm"].cast(pl.Float64).fill_null(float("nan")).to_numpy()
    return pl.DataFrame(
        {
            "op": seconds_per_operating_point(trace, ops),
            "mode": second_modes(trace),
            "engine_speed_rpm": trace["engine_speed_rpm"].cast(pl.Float64),
            "positive_power_kw": positive_power_kw(trace),
            "counted": counted_mask(trace["in_traction"], trace["below_min_torque"], torque),
        }
    )


def relative_u_of(warehouse: Path | None) -> dict[str, tuple[float, float]]:
    """Per species (relative u, random share of u) of the warehouse's fired measurements."""
    out = {s: (0.02, 0.0) for s in SPECIES}
    if warehouse is None:
        return out
    em = pl.read_parquet(
        warehouse / "emissions" / "**" / "*.parquet",
        hive_partitioning=True,
        missing_columns="insert",
    )
    em = em.filter(pl.col("fuel").is_not_null())
    for s in SPECIES:
        if f"u_{s}_g_per_h" in em.columns:
            rel = (em[f"u_{s}_g_per_h"] / em[f"{s}_g_per_h"]).median()
            ran = (
                (em[f"u_{s}_g_per_h_random"] / em[f"u_{s}_g_per_h"]).median()
                if f"u_{s}_g_per_h_random" in em.columns
                else 0.0
            )
            out[s] = (float(rel), float(ran))  # type: ignore[arg-type]
    return out


def forward_measurements(
    points: pl.DataFrame, fuels: list[str], rel_u: dict[str, tuple[float, float]]
) -> pl.DataFrame:
    """One noise-free measurement per point and fuel from the forward model, with the stated u."""
    rows = []
    for fuel in fuels:
        for r in points.iter_rows(named=True):
            n, t = float(r["engine_speed_rpm"]), float(r["engine_torque_nm"])
            m = engine_map_point_g_per_s(n, t, fuel)
            row: dict[str, object] = {
                "campaign": "bench",
                "fuel": fuel,
                "op": r["op"],
                "speed_rpm": n,
                "power_kw": n * t * np.pi / 30.0 / 1e3,
            }
            for s in SPECIES:
                g_per_h = m[f"{s}_g_per_s"] * 3600.0
                rel, ran = rel_u[s]
                row |= {
                    f"{s}_g_per_h": g_per_h,
                    f"u_{s}_g_per_h": rel * g_per_h,
                    f"u_{s}_g_per_h_random": ran * rel * g_per_h,
                }
            rows.append(row)
    return pl.DataFrame(rows)


def warehouse_measurements(warehouse: Path, fuels: list[str]) -> pl.DataFrame:
    em = pl.read_parquet(
        warehouse / "emissions" / "**" / "*.parquet",
        hive_partitioning=True,
        missing_columns="insert",
    )
    sr = pl.read_parquet(
        warehouse / "substitution_ratio" / "**" / "*.parquet", hive_partitioning=True
    )
    keys = ["campaign", "measurement"]
    return (
        em.filter(pl.col("fuel").is_in(fuels))
        .join(sr.select(*keys, "speed_rpm"), on=keys)
        .with_columns(pl.col("op").cast(pl.String))
    )


def table_rows(
    label: str, trace: pl.DataFrame, ops: pl.DataFrame, measured: pl.DataFrame, fuels: list[str]
) -> list[dict[str, object]]:
    seconds = seconds_of(trace, ops)
    d = float(operating_point_coverage(trace, ops)["cycle_distance_km"][0])
    res = cycle_results_by_fuel(measured, seconds, d, paper_shares=ops.select("op", "share_pct"))
    out = []
    for fuel in fuels:
        truth = whole_cycle_mass_g(trace, synthetic_engine_map(fuel))
        row = res.filter(pl.col("fuel") == fuel).row(0, named=True)
        for s in SPECIES:
            t = truth[s] / d
            h = row[f"{s}_g_per_km"]
            paper = row.get(f"{s}_paper_g_per_km")
            out.append(
                {
                    "vehicle": label,
                    "fuel": fuel,
                    "species": s,
                    "truth_g_per_km": t,
                    "headline_g_per_km": h,
                    "error_pct": 100 * (h / t - 1),
                    "u_pct": 100 * row[f"u_{s}_g_per_km"] / h,
                    "u_instrument_pct": 100 * row[f"u_{s}_instrument_g_per_km"] / h,
                    "u_model_pct": 100 * row[f"u_{s}_model_g_per_km"] / h,
                    "error_over_u": (h - t) / row[f"u_{s}_g_per_km"],
                    "paper_g_per_km": paper,
                    "paper_error_pct": 100 * (paper / t - 1) if paper else None,
                    "work_beyond_measured_pct": row["work_beyond_measured_pct"],
                    "max_measured_power_kw": row["max_measured_power_kw"],
                    "max_uncovered_power_kw": row["max_uncovered_power_kw"],
                }
            )
    return out


def _markdown(table: pl.DataFrame) -> str:
    """The docs table: one line per vehicle, points and fuel, the three species side by side."""
    lines = [
        "| vehicle, points | fuel | species | truth g/km | headline g/km | error % | u % (instr., "
        "model) | error / u | paper's way error % | work beyond points % |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in table.iter_rows(named=True):
        lines.append(
            f"| {r['vehicle']} | {r['fuel']} | {r['species'].upper()} | {r['truth_g_per_km']:.4g} "
            f"| {r['headline_g_per_km']:.4g} | {r['error_pct']:+.1f} | {r['u_pct']:.1f} "
            f"({r['u_instrument_pct']:.1f}, {r['u_model_pct']:.1f}) | {r['error_over_u']:+.2f} "
            f"| {r['paper_error_pct']:+.1f} | {r['work_beyond_measured_pct']:.1f} |"
        )
    return "\n".join(lines)


def nox_u_pct(rows: list[dict[str, object]]) -> float:
    """The largest NOx u (k = 1, %) the estimate states over the fuels of ``rows``."""
    return max(float(r["u_pct"]) for r in rows if r["species"] == "nox")  # type: ignore[arg-type]


def second_round(
    tag: str,
    v: Vehicle,
    trace: pl.DataFrame,
    ops: pl.DataFrame,
    plan: pl.DataFrame,
    plan_rows: list[dict[str, object]],
    grid: pl.DataFrame,
    fuels: list[str],
    rel_u: dict[str, tuple[float, float]],
    args: argparse.Namespace,
) -> list[dict[str, object]]:
    """The rows of the plan extended by fill points while the stated NOx u is above the wanted
    (module docstring); none when the plan's is within it."""
    fills = int((plan["role"] == "fill").sum())
    budget = plan.height - ops.height
    rows = plan_rows
    while nox_u_pct(rows) > args.wanted_u_pct and budget < args.max_budget_points:
        fills, budget = fills + 1, budget + 1
        more = plan_test_points(
            trace,
            ops,
            v.engine.idle_speed_rpm,
            budget_points=budget,
            fill_points=fills,
            max_torque_nm=v.engine.max_torque_nm,
        )
        if more["op"].to_list()[: plan.height] != plan["op"].to_list():
            raise RuntimeError("the extended plan does not begin with the measured plan")
        added = more.filter(pl.col("role") != "grid")
        rates = forward_measurements(added, fuels, rel_u).with_columns(
            campaign=pl.lit(grid["campaign"][0])
        )
        label = f"{tag}, plan + {budget - (plan.height - ops.height)} fill"
        rows = table_rows(
            label, trace, ops, pl.concat([grid, rates], how="diagonal_relaxed"), fuels
        )
        print(f"{v.name}: {more.height} points, stated NOx u {nox_u_pct(rows):.2f} %", flush=True)
    return [] if rows is plan_rows else rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warehouse", type=Path, default=None, help="a demo warehouse")
    ap.add_argument("--fuels", default="DF100,DF70")
    ap.add_argument("--wanted-u-pct", type=float, default=5.0, help="the second round's NOx u")
    ap.add_argument("--max-budget-points", type=int, default=14, help="the second round's budget")
    args = ap.parse_args()
    fuels = args.fuels.split(",")
    started = time.perf_counter()
    rel_u = relative_u_of(args.warehouse)
    rows: list[dict[str, object]] = []
    plans = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, v in vehicles(Path(tmp)).items():
            trace = vehicle_engine_trace(v)
            ops = bench_grid_operating_points(trace, v.bench)
            plan = plan_test_points(
                trace, ops, v.engine.idle_speed_rpm, max_torque_nm=v.engine.max_torque_nm
            )
            plans.append(plan.with_columns(vehicle=pl.lit(label)))
            added = plan.filter(pl.col("role") != "grid")
            measured_added = pl.DataFrame()
            if args.warehouse is not None and label.startswith("demo"):
                held = warehouse_measurements(args.warehouse, fuels)
                grid = held.filter(pl.col("op").is_in(ops["op"].to_list()))
                measured_added = held.filter(pl.col("op").is_in(added["op"].to_list()))
            else:
                grid = forward_measurements(ops, fuels, rel_u)
            tag = f"{label} [{v.wltc_class}]"
            rows += table_rows(f"{tag}, grid OPs", trace, ops, grid, fuels)
            if measured_added.height:  # the demo measured the plan: its own rates
                added_rates = measured_added
                tag += " (plan measured)"
            else:
                added_rates = forward_measurements(added, fuels, rel_u).with_columns(
                    campaign=pl.lit(grid["campaign"][0])  # one campaign: the grid's
                )
            with_plan = pl.concat([grid, added_rates], how="diagonal_relaxed")
            plan_rows = table_rows(f"{tag}, plan", trace, ops, with_plan, fuels)
            rows += plan_rows
            if not measured_added.height:
                rows += second_round(tag, v, trace, ops, plan, plan_rows, grid, fuels, rel_u, args)
    table = pl.DataFrame(rows)
    with pl.Config(tbl_rows=200, tbl_cols=30, tbl_width_chars=300, float_precision=3):
        print(pl.concat(plans).select("vehicle", pl.exclude("vehicle")))
        print(table)
        print(_markdown(table))
    print(f"{time.perf_counter() - started:.1f} s")


if __name__ == "__main__":
    main()
