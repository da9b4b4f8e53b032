"""Trapped mass and IVC temperature from the logged air flow (pipelines.combustion.trapped_mass):
a hand calculation, the inverse of the assumed-T_ivc form, the source order, the refusal rule,
and the synthetic bench's flows against the trapped mass its forward model burned."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipelines.bench.plausibility import IVC_TEMPERATURE_BAND_K, check_ivc_temperature_k
from pipelines.combustion.trapped_mass import (
    SOURCE_AIR_FLOW,
    SOURCE_ASSUMED_T_IVC,
    SOURCE_CONFIGURED_T_IVC,
    burned_gas_fraction,
    ivc_state,
    measurement_trapped_charge,
    trapped_charge_from_air_flow,
    trapped_charge_from_temperature,
)
from pipelines.core.errors import BenchDataError
from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)


def test_hand_calculation_air_gas_egr_residual() -> None:
    # 20 g/s of air into 4 cylinders at 2,000 rpm: 4 x 2000/120 = 66.67 intake events per s,
    # 0.3 g each; 0.4 g/s of LPG -> 6 mg; 10 % EGR of the intake: (300 + 6) / 0.9 = 340 mg;
    # 3 % residual: 340 / 0.97 = 350.515 mg; T = 1.5e5 Pa x 5e-4 m^3 / (350.515e-6 kg x 287)
    t = trapped_charge_from_air_flow(
        20.0, speed_rpm=2000.0, cylinders=4, pressure_ivc_pa=1.5e5, volume_ivc_m3=5e-4,
        gas_constant_j_per_kgk=287.0, residual_fraction=0.03, premixed_fuel_g_per_s=0.4,
        egr_pct=10.0,
    )  # fmt: skip
    assert t.source == SOURCE_AIR_FLOW
    assert t.air_mass_kg == pytest.approx(300e-6, rel=1e-12)
    assert t.premixed_fuel_mass_kg == pytest.approx(6e-6, rel=1e-12)
    assert t.egr_mass_kg == pytest.approx(34e-6, rel=1e-10)
    assert t.trapped_mass_kg == pytest.approx(350.5155e-6, rel=1e-6)
    assert t.residual_mass_kg == pytest.approx(350.5155e-6 - 340e-6, rel=1e-4)
    assert t.t_ivc_k == pytest.approx(75.0 / (350.5155e-6 * 287.0), rel=1e-6)  # 745.5 K
    # no gas, no EGR: m = m_air / (1 - x_r) only
    t0 = trapped_charge_from_air_flow(
        20.0, speed_rpm=2000.0, cylinders=4, pressure_ivc_pa=1.5e5, volume_ivc_m3=5e-4,
        gas_constant_j_per_kgk=287.0, residual_fraction=0.03,
    )  # fmt: skip
    assert t0.trapped_mass_kg == pytest.approx(300e-6 / 0.97, rel=1e-12)


def test_air_flow_form_inverts_the_assumed_temperature_form() -> None:
    p, v, r = 1.62e5, float(cylinder_volume_m3(AJM, -140.0)), 288.3
    m = trapped_charge_from_temperature(331.0, pressure_ivc_pa=p, volume_ivc_m3=v,
                                        gas_constant_j_per_kgk=r).trapped_mass_kg  # fmt: skip
    speed, z, x_r = 2300.0, 4, 0.05
    air = m * (1 - x_r) * z * speed / 120.0 * 1e3  # the air flow that fills it, g/s
    t = trapped_charge_from_air_flow(air, speed_rpm=speed, cylinders=z, pressure_ivc_pa=p,
                                     volume_ivc_m3=v, gas_constant_j_per_kgk=r,
                                     residual_fraction=x_r)  # fmt: skip
    assert t.trapped_mass_kg == pytest.approx(m, rel=1e-12)
    assert t.t_ivc_k == pytest.approx(331.0, rel=1e-12)


def test_source_order_configured_then_air_flow_then_assumed() -> None:
    phi = np.arange(-360.0, 360.0, 0.5)
    p = np.full((3, phi.size), 1.4e5) + np.arange(3)[:, None] * 1e3  # cycles 1.40, 1.41, 1.42 bar
    kw = dict(speed_rpm=1800.0, cylinders=4, intake_temperature_k=310.0,
              gas_constant_j_per_kgk=287.0, residual_fraction=0.03, ivc_deg=-140.0)  # fmt: skip
    p_ivc, v_ivc = ivc_state(phi, p, AJM, -140.0)
    assert p_ivc == pytest.approx(1.41e5) and v_ivc == pytest.approx(cylinder_volume_m3(AJM, -140))
    assumed = measurement_trapped_charge(phi, p, AJM, **kw)
    assert assumed.source == SOURCE_ASSUMED_T_IVC and assumed.t_ivc_k == 310.0
    assert assumed.trapped_mass_kg == pytest.approx(p_ivc * v_ivc / (287.0 * 310.0))
    assert math.isnan(assumed.air_mass_kg)
    flows = measurement_trapped_charge(phi, p, AJM, air_g_per_s=15.0, **kw)
    assert flows.source == SOURCE_AIR_FLOW
    assert flows.trapped_mass_kg == pytest.approx(15e-3 / (4 * 1800 / 120) / 0.97)
    nan_air = measurement_trapped_charge(phi, p, AJM, air_g_per_s=float("nan"), **kw)
    assert nan_air.source == SOURCE_ASSUMED_T_IVC
    conf = measurement_trapped_charge(phi, p, AJM, air_g_per_s=15.0, configured_t_ivc_k=340.0, **kw)
    assert conf.source == SOURCE_CONFIGURED_T_IVC and conf.t_ivc_k == 340.0


def test_bad_flows_raise() -> None:
    kw = dict(speed_rpm=2000.0, cylinders=4, pressure_ivc_pa=1.5e5, volume_ivc_m3=5e-4,
              gas_constant_j_per_kgk=287.0, residual_fraction=0.03)  # fmt: skip
    for air in (0.0, -1.0, float("inf")):
        with pytest.raises(ValueError, match="air flow"):
            trapped_charge_from_air_flow(air, **kw)
    with pytest.raises(ValueError, match="EGR"):
        trapped_charge_from_air_flow(20.0, egr_pct=100.0, **kw)


def test_burned_gas_fraction() -> None:
    assert burned_gas_fraction(0.03, 0.0) == 0.03
    assert burned_gas_fraction(0.03, 100.0 * 0.25 / 0.97) == pytest.approx(0.28)


def test_refusal_rule_names_file_value_and_band(tmp_path) -> None:
    path = tmp_path / "p1_DF100" / "emissions.csv"
    lo, hi = IVC_TEMPERATURE_BAND_K
    check_ivc_temperature_k(path, 330.0, air_g_per_s=20.0, trapped_mass_mg=500.0, egr_pct=0.0)
    for t in (lo - 1.0, hi + 1.0, float("nan"), -5.0):
        with pytest.raises(BenchDataError) as err:
            check_ivc_temperature_k(path, t, air_g_per_s=9.87, trapped_mass_mg=12.3, egr_pct=4.5)
        msg = str(err.value)
        assert err.value.rule == "implausible-ivc-temperature"
        assert "emissions.csv" in msg and "9.87 g/s" in msg and "EGR 4.5 %" in msg
        assert f"outside [{lo:g}, {hi:g}] K" in msg


def test_synthetic_bench_flows_give_its_trapped_mass_back() -> None:
    """The synthetic bench's logged air flow, gas flow and EGR rate (their noise-free values, as
    ``fuel_and_exhaust_flows`` writes them) give back the trapped mass its cylinder model
    burned, p_ivc V_ivc / (R T_ivc) with R of its IVC charge, and the IVC temperature of its own
    residual model, when the analysis is told that residual: the analysis's formula is the
    inverse of the bench's, for diesel and dual fuel, with and without EGR."""
    from pipelines.synthetic.bench_fuels import bench_fuel
    from pipelines.synthetic.engine_model import ivc_pressure_pa
    from pipelines.synthetic.operating_point import (
        bench_gas_exchange,
        exhaust_manifold_pressure_pa,
        fuel_and_exhaust_flows,
        intake_manifold_pressure_pa,
        solve_operating_point,
    )

    lpg = bench_fuel("LPG")
    for torque, sr, rpm in ((20.0, 0.0, 1300.0), (60.0, 0.3, 1800.0), (140.0, 0.5, 2400.0)):
        p_int = intake_manifold_pressure_pa(rpm, torque)
        p_exh = exhaust_manifold_pressure_pa(rpm, torque, p_int)
        gx = bench_gas_exchange(AJM, p_int, p_exh, 300.0 + torque / 10.0, torque)
        gas = lpg if sr > 0 else None
        sol = solve_operating_point(AJM, 4, rpm, torque, sr, gx, gas=gas)
        logs = fuel_and_exhaust_flows(sol, sol.gross_heat_j, AJM, 4, rpm, torque, sr, gas)
        tab = sol.charge.tables
        r_u = tab.unburned.r_j_per_kgk + tab.x_ivc * (
            tab.burned.r_j_per_kgk - tab.unburned.r_j_per_kgk
        )
        p_ivc, t_ivc = ivc_pressure_pa(AJM, gx), gx.ivc_temperature_k
        v_ivc = float(cylinder_volume_m3(AJM, gx.ivc_deg))
        residual = logs["residual_fraction"]
        got = trapped_charge_from_air_flow(
            logs["air_g_per_s"], speed_rpm=rpm, cylinders=4, pressure_ivc_pa=p_ivc,
            volume_ivc_m3=v_ivc, gas_constant_j_per_kgk=r_u, residual_fraction=residual,
            premixed_fuel_g_per_s=logs["gas_g_per_s"], egr_pct=logs["egr_pct"],
        )  # fmt: skip
        assert got.trapped_mass_kg == pytest.approx(sol.trapped_mass_kg, rel=1e-8), (torque, sr)
        assert got.t_ivc_k == pytest.approx(t_ivc, rel=1e-8)  # the bench's R in two passes: 2e-9
        assert burned_gas_fraction(residual, logs["egr_pct"]) == pytest.approx(tab.x_ivc, rel=1e-12)
        # the air flow alone (no gas, no EGR) would put T_ivc too high
        if sr > 0 or logs["egr_pct"] > 0:
            bare = trapped_charge_from_air_flow(
                logs["air_g_per_s"], speed_rpm=rpm, cylinders=4, pressure_ivc_pa=p_ivc,
                volume_ivc_m3=v_ivc, gas_constant_j_per_kgk=r_u,
                residual_fraction=residual,
            )  # fmt: skip
            assert bare.t_ivc_k > t_ivc * 1.005
