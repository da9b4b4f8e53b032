"""Eq. 2-16 against hand calculations, the physical/coast-down equivalence and round trips."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl
import pytest

from pipelines.cycle.dynamics import (
    G_MPS2,
    dynamic_tyre_radius_m,
    engine_speed_rpm,
    frontal_area_m2,
    mass_factor,
    physical_to_coastdown,
)
from pipelines.cycle.engine_trace import (
    back_calculate_engine_trace,
    force_balance_residual_n,
    torque_above_full_load,
)
from pipelines.cycle.vehicle import Vehicle, default_vehicle_path, load_vehicle, parse_vehicle
from pipelines.cycle.wltc import load_wltc_cycle

R_D = 0.97 * (0.19500 * 0.65 + 15 * 0.0254 / 2)  # 195/65 R15, Eq. 16


def hand_doc() -> dict[str, Any]:
    """A vehicle with round numbers: m = 1000 kg, gears 2.0/1.0, i_0 = 4, eta = 0.9, C_d A_f = 0.6."""
    doc = tomllib.loads(default_vehicle_path().read_text())
    doc["vehicle"].update(test_mass_kg=1000.0, grade_pct=0.0)
    doc["transmission"] = {
        "gear_ratios": [2.0, 1.0],
        "final_drive_ratio": 4.0,
        "driveline_efficiency": 0.9,
    }
    doc["road_load"] = {
        "kind": "physical",
        "drag_coefficient": 0.3,
        "height_m": 1.0,
        "width_m": 2.0 / 0.9,
        "rolling_coefficient": 0.01,
        "air_density_kg_per_m3": 1.2,
    }
    doc["engine"].update(
        rated_power_kw=200 * 4000 * np.pi / 30e3,
        rated_speed_rpm=4000.0,
        max_torque_nm=200.0,
        max_torque_speed_rpm=2000.0,
        idle_speed_rpm=800.0,
        max_speed_rpm=5000.0,
        full_load_speed_rpm=[500.0, 2000.0, 4000.0, 5000.0],
        full_load_torque_nm=[100.0, 200.0, 200.0, 150.0],
    )
    doc["bench"].update(min_torque_speed_rpm=[500.0, 5000.0], min_torque_nm=[10.0, 10.0])
    return doc


def hand_vehicle() -> Vehicle:
    return parse_vehicle(hand_doc(), Path("hand.toml"))


def test_dynamic_radius_eq16() -> None:
    assert dynamic_tyre_radius_m(195, 65, 15) == pytest.approx(0.3077, abs=5e-5)
    assert dynamic_tyre_radius_m(195, 65, 15) == pytest.approx(0.97 * (0.12675 + 0.1905))
    with pytest.raises(ValueError):
        dynamic_tyre_radius_m(0, 65, 15)


def test_frontal_area_eq4() -> None:
    assert frontal_area_m2(1.444, 1.735) == pytest.approx(0.9 * 1.444 * 1.735)


def test_mass_factor_by_hand() -> None:
    # Eq. 10-12 fixed: d1 = 1 + 2.4/(0.3^2 1000) = 1.026667, d2 = 0.2 0.9 16/90 = 0.032; i_g = 2
    d = mass_factor(
        8.0,
        2.0,
        4.0,
        mass_kg=1000,
        dynamic_radius_m=0.3,
        driveline_efficiency=0.9,
        wheel_inertia_kg_m2=2.4,
        powertrain_inertia_kg_m2=0.2,
    )
    assert float(d) == pytest.approx(1.0 + 2.4 / 90 + 0.032 * 4)
    # Eq. 13 is the paper's 1.04 + 0.024 i_g^2 when i_0^2 = 0.024/0.0025
    i_0 = np.sqrt(0.024 / 0.0025)
    i_g = np.array([3.5, 2.0, 1.0])
    d13 = mass_factor(
        i_g * i_0, i_g, i_0, mass_kg=1000, dynamic_radius_m=0.3, driveline_efficiency=0.9
    )
    np.testing.assert_allclose(d13, 1.04 + 0.024 * i_g**2)


def test_engine_speed_eq14_round_trip() -> None:
    v_mps = np.linspace(1, 50, 20)
    n = engine_speed_rpm(v_mps, 8.0, R_D)
    np.testing.assert_allclose(np.pi * n * R_D / (30 * 8.0), v_mps)  # Eq. 14 as printed: V(N)


def _hand_cycle() -> pl.DataFrame:
    return pl.DataFrame(
        {
            "time_s": [0, 1, 2, 3, 4],
            "speed_kmh": [0.0, 72.0, 72.0, 36.0, 36.0],
            "accel_mps2": [0.0, 0.5, -2.0, 0.0, 0.0],
            "phase": ["low"] * 5,
        }
    )


def test_hand_computed_force_balance_and_marking() -> None:
    veh = hand_vehicle()
    gear = np.array([0, 2, 2, 2, 1])
    clutch = np.array([True, False, False, True, False])
    tr = back_calculate_engine_trace(_hand_cycle(), veh, gear, clutch)
    r1 = tr.row(1, named=True)
    # 72 km/h = 20 m/s, a = 0.5 m/s^2, gear 2 (i_g = 1, i_0 = 4): delta = 1.04 + 0.0025 * 16 = 1.08
    assert r1["mass_factor"] == pytest.approx(1.08)
    assert r1["force_aero_n"] == pytest.approx(0.5 * 1.2 * 0.3 * 2.0 * 20**2)  # 144 N
    assert r1["force_rolling_n"] == pytest.approx(1000 * G_MPS2 * 0.01)  # 98.07 N
    assert r1["force_grade_n"] == 0.0
    assert r1["force_inertia_n"] == pytest.approx(1.08 * 1000 * 0.5)  # 540 N
    f_tr = 144 + 1000 * G_MPS2 * 0.01 + 540
    assert r1["traction_force_n"] == pytest.approx(f_tr)
    assert r1["engine_speed_rpm"] == pytest.approx(30 * 20 * 4 / (np.pi * R_D))
    assert r1["engine_torque_nm"] == pytest.approx(f_tr * R_D / (4 * 0.9))
    assert r1["engine_power_kw"] == pytest.approx(
        r1["engine_torque_nm"] * r1["engine_speed_rpm"] * np.pi / 30e3
    )
    assert r1["in_traction"] and not r1["below_min_torque"]
    # P_engine eta = F_tr V: power conservation through the driveline
    assert r1["engine_power_kw"] * 1e3 * 0.9 == pytest.approx(f_tr * 20.0)
    # standstill: idle, no torque
    r0 = tr.row(0, named=True)
    assert (
        r0["engine_speed_rpm"] == 800.0
        and not r0["in_traction"]
        and np.isnan(r0["engine_torque_nm"])
    )
    # braking: negative traction force, torque not invented
    r2 = tr.row(2, named=True)
    assert r2["traction_force_n"] < 0 and not r2["in_traction"] and np.isnan(r2["engine_torque_nm"])
    # clutch open: idle, marked
    r3 = tr.row(3, named=True)
    assert r3["engine_speed_rpm"] == 800.0 and not r3["in_traction"] and r3["clutch_disengaged"]
    # cruising at 36 km/h in 1st: T = (36 + 98.07) r_d / (8 * 0.9) ~ 5.7 N m < 10 N m bench minimum
    r4 = tr.row(4, named=True)
    assert r4["engine_torque_nm"] == pytest.approx(
        (0.5 * 1.2 * 0.6 * 100 + 1000 * G_MPS2 * 0.01) * R_D / 7.2
    )
    assert r4["in_traction"] and r4["below_min_torque"]
    assert r4["min_torque_nm"] == 10.0
    assert r4["full_load_torque_nm"] == pytest.approx(
        float(veh.engine.full_load_torque_nm(r4["engine_speed_rpm"]))
    )
    for col in (
        "time_s",
        "speed_kmh",
        "accel_mps2",
        "gear",
        "engine_speed_rpm",
        "engine_torque_nm",
        "engine_power_kw",
        "force_aero_n",
        "force_rolling_n",
        "force_grade_n",
        "force_inertia_n",
        "traction_force_n",
        "mass_factor",
        "in_traction",
        "below_min_torque",
        "phase",
    ):
        assert col in tr.columns


def test_grade_forces_eq5_eq7() -> None:
    doc = hand_doc()
    doc["vehicle"]["grade_pct"] = 5.0
    veh = parse_vehicle(doc, Path("hill.toml"))
    tr = back_calculate_engine_trace(
        _hand_cycle(), veh, np.array([0, 2, 2, 2, 1]), np.zeros(5, bool)
    )
    alpha = np.arctan(0.05)
    assert tr["force_grade_n"][1] == pytest.approx(1000 * G_MPS2 * np.sin(alpha))
    assert tr["force_rolling_n"][1] == pytest.approx(1000 * G_MPS2 * 0.01 * np.cos(alpha))


def _simple_gears(speed_kmh: np.ndarray, veh: Vehicle, n_target_rpm: float = 1500.0) -> np.ndarray:
    """Highest gear keeping the engine above n_target (a stand-in for the GTR gear selection)."""
    n = speed_kmh[:, None] * veh.ndv_rpm_per_kmh[None, :]
    ok = n >= n_target_rpm
    gear = np.where(ok.any(axis=1), veh.n_gears - np.argmax(ok[:, ::-1], axis=1), 1)
    return np.where(speed_kmh > 0, gear, 0)


def test_physical_and_coastdown_road_load_agree() -> None:
    cyc = load_wltc_cycle("3b")
    phys = load_vehicle()
    f0, f1, f2 = physical_to_coastdown(
        phys.test_mass_kg,
        phys.road_load.rolling_coefficient,  # type: ignore[union-attr]
        phys.road_load.drag_coefficient,  # type: ignore[union-attr]
        phys.road_load.frontal_area_m2,  # type: ignore[union-attr]
        phys.road_load.air_density_kg_per_m3,  # type: ignore[union-attr]
    )
    doc = tomllib.loads(default_vehicle_path().read_text())
    doc["road_load"] = {"kind": "coastdown", "f0_n": f0, "f1_n_per_kmh": f1, "f2_n_per_kmh2": f2}
    coast = parse_vehicle(doc, Path("coast.toml"))
    v = cyc["speed_kmh"].to_numpy()
    gear = _simple_gears(v, phys)
    clutch = v == 0
    a = back_calculate_engine_trace(cyc, phys, gear, clutch)
    b = back_calculate_engine_trace(cyc, coast, gear, clutch)
    for col in (
        "force_aero_n",
        "force_rolling_n",
        "traction_force_n",
        "engine_torque_nm",
        "engine_power_kw",
    ):
        np.testing.assert_allclose(a[col].to_numpy(), b[col].to_numpy(), rtol=1e-12, atol=1e-9)
    # and the road load equals f0 + f2 v^2 at 100 km/h by hand
    assert f0 + f2 * 100**2 == pytest.approx(
        phys.test_mass_kg * G_MPS2 * 0.010
        + 0.5 * 1.2 * 0.31 * 0.9 * 1.444 * 1.735 * (100 / 3.6) ** 2
    )


def test_asset_check_functions_can_fail() -> None:
    cyc = load_wltc_cycle("3b")
    veh = load_vehicle()
    v = cyc["speed_kmh"].to_numpy()
    tr = back_calculate_engine_trace(cyc, veh, _simple_gears(v, veh), v == 0)
    res = force_balance_residual_n(tr, veh)
    assert np.max(np.abs(res)) < 1e-6
    assert not torque_above_full_load(tr).any()
    # wheel-energy conservation: engine work x eta equals the traction work in traction seconds
    # (those above idle: below it the clutch slips and the engine turns at idle, Eq. 14 does not hold)
    trac = tr.filter(
        pl.col("in_traction") & (pl.col("engine_speed_rpm") > veh.engine.idle_speed_rpm)
    )
    assert trac.height > 500
    e_engine = float((trac["engine_power_kw"] * 1e3).sum()) * veh.driveline_efficiency
    e_wheel = float((trac["traction_force_n"] * trac["speed_kmh"] / 3.6).sum())
    assert e_engine == pytest.approx(e_wheel, rel=1e-9)
    # corrupt the torque by 5 %: the residual shows it
    bad = tr.with_columns(pl.col("engine_torque_nm") * 1.05)
    assert np.nanmax(np.abs(force_balance_residual_n(bad, veh))) > 10.0
    # a torque above the curve is found
    worse = tr.with_columns(pl.col("full_load_torque_nm") * 0.2)
    assert torque_above_full_load(worse).sum() > 0


def test_bad_gear_array() -> None:
    veh = hand_vehicle()
    with pytest.raises(ValueError):
        back_calculate_engine_trace(_hand_cycle(), veh, np.array([0, 1, 2]), np.zeros(3, bool))
    with pytest.raises(ValueError):
        back_calculate_engine_trace(
            _hand_cycle(), veh, np.array([0, 1, 2, 3, 1]), np.zeros(5, bool)
        )


@pytest.mark.slow  # first call compiles the gear shift's numba kernels (cached afterwards)
def test_default_vehicle_end_to_end_lands_in_the_papers_region() -> None:
    """Golf IV through the GTR 15 gear shift, Eq. 2-16 and the grid clustering: physically plausible
    and in the region and order of the paper's Table 4 (docs/method.md §4), not its digits."""
    from pipelines.cycle.clustering import counted_mask, grid_cells, select_operating_points
    from pipelines.cycle.gearshift.calculation import calculate_gearshift
    from pipelines.cycle.vehicle import to_gearshift_vehicle

    veh = load_vehicle()
    cyc = load_wltc_cycle(veh.wltc_class)
    res = calculate_gearshift(to_gearshift_vehicle(veh), cyc["speed_kmh"].to_numpy())
    np.testing.assert_array_equal(
        res.speed_kmh, cyc["speed_kmh"].to_numpy()
    )  # no downscaling at 68.7 W/kg
    tr = back_calculate_engine_trace(cyc, veh, res.gear, res.clutch_disengaged)
    assert not torque_above_full_load(tr).any()
    assert np.max(np.abs(force_balance_residual_n(tr, veh))) < 1e-6
    # engine speed agrees with the gear-shift stage wherever the clutch is closed
    closed = ~res.clutch_disengaged & (res.gear > 0)
    np.testing.assert_allclose(
        tr["engine_speed_rpm"].to_numpy()[closed], res.engine_speed_rpm[closed], rtol=1e-9
    )
    assert float(tr["engine_speed_rpm"].max()) <= veh.engine.max_speed_rpm
    b = veh.bench
    m = counted_mask(tr["in_traction"], tr["below_min_torque"], tr["engine_torque_nm"])
    cells = grid_cells(
        tr["engine_speed_rpm"].to_numpy(),
        tr["engine_torque_nm"].to_numpy(),
        b.grid_speed_step_rpm,
        b.grid_torque_step_nm,
        counted=m,
    )
    assert cells["share_pct"].sum() == pytest.approx(100.0)
    assert int(cells["n_points"].sum()) == int(m.sum())
    ops = select_operating_points(cells, b.n_operating_points, b.crank_resolution_deg)
    assert ops["op"].to_list() == [f"p{k}" for k in range(1, 8)]
    # paper Table 4 region: 1300-2300 rpm, 20-145 N m, 72-124 kHz; three OPs per low-speed column
    speed = ops["engine_speed_rpm"].to_numpy()
    torque = ops["engine_torque_nm"].to_numpy()
    assert np.all((speed > 1200) & (speed < 2400))
    assert np.all((torque > 10) & (torque < 160))
    assert np.all(np.diff(ops["cell_speed_index"].to_numpy()) >= 0)
    assert np.all((speed[:3] < 1500) & (speed[3:6] >= 1500) & (speed[3:6] < 1800))
    assert np.all(np.diff(torque[:3]) > 0) and np.all(np.diff(torque[3:6]) > 0)
    assert (
        torque[0] < 40 and torque[3] < 40
    )  # the low-load row of p1 and p4 (22, 23 N m in the paper)
    assert 50 < float(ops["cell_share_covered_pct"][0]) < 100
    assert np.all(
        (ops["sampling_frequency_khz"].to_numpy() > 60)
        & (ops["sampling_frequency_khz"].to_numpy() < 140)
    )
