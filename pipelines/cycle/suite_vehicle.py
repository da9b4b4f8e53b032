"""A vehicle of the GTR 15 gear-shift suite's tables (``pipelines.cycle.gearshift.suite``) as a
pipeline :class:`~pipelines.cycle.vehicle.Vehicle`, and its engine trace, so that the tools that
work on a vehicle TOML's trace (clustering, OP selection) run on any suite case.

What the suite gives is used as given: rated power and speed, idle, test mass, f0/f1/f2, ndv per
gear, the full-load power curve (torque T = 30000 P / (pi n)), the case's gear-shift switches.
What it does not give is assumed and stated:
- overall ratio per gear from ndv and a nominal 195/65 R15 tyre (Eq. 14 inverted,
  i = 2 pi r_d 3.6 ndv / 60; final drive 1): torque from Eq. 15 does not depend on the radius
  (T = F r_d / (i eta) = F 60 / (2 pi 3.6 ndv eta));
- driveline efficiency 0.92 and the Eq. 13 mass factor, as in the bundled vehicle;
- bench: the bundled vehicle's minimum-torque curve and grid steps scaled to the engine (speed
  by (n_rated - n_idle) / (4000 - 900 rpm), torque by T_max / 285 N m), 7 OPs, 0.11 deg.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import polars as pl

from pipelines.cycle.engine_trace import back_calculate_engine_trace
from pipelines.cycle.gearshift.calculation import calculate_gearshift
from pipelines.cycle.gearshift.model import GearshiftOptions, GearshiftVehicle
from pipelines.cycle.vehicle import (
    CoastdownRoadLoad,
    Engine,
    SpeedCurve,
    Tyre,
    Vehicle,
    load_vehicle,
)
from pipelines.cycle.wltc import load_wltc_cycle, with_driven_speed

NOMINAL_TYRE = Tyre(195.0, 65.0, 15.0)
"""Any tyre would do: only ndv enters the trace (see the module docstring)."""
DRIVELINE_EFFICIENCY = 0.92
"""As the bundled vehicle (typical manual front-wheel-drive transaxle, assumed)."""


def vehicle_from_suite(
    gv: GearshiftVehicle, name: str, reference: Vehicle | None = None
) -> Vehicle:
    """The pipeline vehicle of a suite vehicle; ``reference`` (default: the bundled vehicle)
    lends its bench, scaled to the engine."""
    ref = reference or load_vehicle()
    r_d = NOMINAL_TYRE.dynamic_radius_m
    ratios = 2.0 * np.pi * r_d * 3.6 * np.asarray(gv.ndv_rpm_per_kmh, dtype=np.float64) / 60.0
    fl_n = np.asarray(gv.full_load_speed_rpm, dtype=np.float64)
    fl_t = 30000.0 * np.asarray(gv.full_load_power_kw, dtype=np.float64) / (np.pi * fl_n)
    i_max = int(np.argmax(fl_t))
    engine = Engine(
        name=f"{name} engine",
        rated_power_kw=float(gv.rated_power_kw),
        rated_speed_rpm=float(gv.rated_speed_rpm),
        max_torque_nm=float(fl_t[i_max]),
        max_torque_speed_rpm=float(fl_n[i_max]),
        idle_speed_rpm=float(gv.idle_speed_rpm),
        max_speed_rpm=float(gv.n_lim_rpm or fl_n.max()),
        full_load=SpeedCurve(tuple(fl_n.tolist()), tuple(fl_t.tolist())),
    )
    e0, b0 = ref.engine, ref.bench
    speed_scale = (engine.rated_speed_rpm - engine.idle_speed_rpm) / (
        e0.rated_speed_rpm - e0.idle_speed_rpm
    )
    torque_scale = engine.max_torque_nm / e0.max_torque_nm
    mt_n = engine.idle_speed_rpm + speed_scale * (
        np.asarray(b0.min_torque.speed_rpm) - e0.idle_speed_rpm
    )
    bench = replace(
        b0,
        min_torque=SpeedCurve(
            tuple(mt_n.tolist()),
            tuple((torque_scale * np.asarray(b0.min_torque.torque_nm)).tolist()),
        ),
        grid_speed_step_rpm=b0.grid_speed_step_rpm * speed_scale,
        grid_torque_step_nm=b0.grid_torque_step_nm * torque_scale,
    )
    mro = gv.mass_running_order_kg if gv.mass_running_order_kg > 0 else gv.test_mass_kg
    return Vehicle(
        name=name,
        v_max_kmh=200.0 if gv.wltc_class == "3b" else 110.0,
        mass_running_order_kg=float(mro),
        max_laden_mass_kg=float(gv.test_mass_kg),
        test_mass_kg=float(gv.test_mass_kg),
        grade_pct=0.0,
        tyre=NOMINAL_TYRE,
        gear_ratios=tuple(ratios.tolist()),
        final_drive_ratio=1.0,
        driveline_efficiency=DRIVELINE_EFFICIENCY,
        road_load=CoastdownRoadLoad(gv.f0_n, gv.f1_n_per_kmh, gv.f2_n_per_kmh2),
        wheel_inertia_kg_m2=None,
        powertrain_inertia_kg_m2=None,
        engine=engine,
        bench=bench,
    )


def suite_engine_trace(
    gv: GearshiftVehicle, options: GearshiftOptions, vehicle: Vehicle
) -> pl.DataFrame:
    """The engine trace of a suite case: the case's own gear shift (vehicle and switches as the
    suite gives them) on its class's WLTC, then Eq. 2-16 with ``vehicle``
    (:func:`vehicle_from_suite`)."""
    cycle = load_wltc_cycle(gv.wltc_class)
    shift = calculate_gearshift(gv, cycle["speed_kmh"].to_numpy(), options)
    driven = with_driven_speed(cycle, shift.speed_kmh)
    return back_calculate_engine_trace(driven, vehicle, shift.gear, shift.clutch_disengaged)
