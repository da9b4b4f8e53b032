"""Forward cylinder model: Wiebe identities, conservation laws, and consistency with the shared
gas-property models (Brunt gamma, Woschni) it is meant to share with the heat-release analysis."""

from __future__ import annotations

import numpy as np
import pytest

from pipelines.core.geometry import (
    CylinderGeometry,
    cylinder_volume_derivative_m3_per_deg,
    cylinder_volume_m3,
)
from pipelines.core.thermodynamics import (
    combustion_chamber_area_m2,
    mean_piston_speed_m_per_s,
    ratio_of_specific_heats_brunt,
    woschni_heat_transfer_coefficient_w_per_m2k,
)
from pipelines.synthetic import engine_model as cm

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)
W = cm.DoubleWiebe(
    start_deg=-4.0,
    premixed_fraction=0.25,
    premixed_duration_deg=8.0,
    premixed_shape=2.0,
    diffusion_duration_deg=50.0,
    diffusion_shape=1.0,
)
CLOSED = np.round(np.arange(-146.0, 134.0 + 1e-9, 0.1), 10)


def test_wiebe_end_of_duration_is_one_minus_exp_minus_a() -> None:
    for a in (5.0, 6.908):
        x = cm.wiebe_burn_fraction(np.array([10.0 + 40.0]), 10.0, 40.0, 1.5, a)
        assert x[0] == pytest.approx(1.0 - np.exp(-a), rel=1e-12)
    x0 = cm.wiebe_burn_fraction(np.array([-20.0, 10.0]), 10.0, 40.0, 1.5)
    assert np.all(x0 == 0.0)
    # double Wiebe: each part 1 - exp(-a) at its own end; the mix at the later end
    w = W
    xe = cm.double_wiebe_burn_fraction(np.array([w.start_deg + w.diffusion_duration_deg]), w)
    xp_end = 1.0 - np.exp(-w.efficiency_parameter * (50.0 / 8.0) ** 3)
    expected = w.premixed_fraction * xp_end + (1 - w.premixed_fraction) * (1 - np.exp(-6.908))
    assert xe[0] == pytest.approx(expected, rel=1e-12)


def test_wiebe_rate_is_the_derivative_and_integrates_to_the_total() -> None:
    phi = np.arange(-30.0, 200.0, 0.01)
    hrr = cm.double_wiebe_hrr_j_per_deg(phi, W, 800.0)
    xb = cm.double_wiebe_burn_fraction(phi, W)
    assert np.trapezoid(hrr, phi) == pytest.approx(800.0, rel=1e-5)
    np.testing.assert_allclose(np.gradient(xb, phi) * 800.0, hrr, atol=0.05)
    assert np.all(np.diff(xb) >= 0.0)


def test_adiabatic_constant_gamma_no_burn_is_isentropic() -> None:
    r = cm.simulate_closed_cycle_pressure_pa(
        AJM, CLOSED, 1.1e5, 330.0, np.zeros_like(CLOSED), 1500.0, gamma=1.35, wall_heat=None
    )
    pv_gamma = r.pressure_pa * cylinder_volume_m3(AJM, CLOSED) ** 1.35
    np.testing.assert_allclose(pv_gamma / pv_gamma[0], 1.0, rtol=1e-7)
    assert cm.thermodynamic_loss_angle_deg(CLOSED, r.pressure_pa) == pytest.approx(0.0, abs=1e-3)


def test_adiabatic_burn_obeys_the_integrated_first_law() -> None:
    gamma, q_total = 1.33, 900.0
    hrr = cm.double_wiebe_hrr_j_per_deg(CLOSED, W, q_total)
    r = cm.simulate_closed_cycle_pressure_pa(
        AJM, CLOSED, 1.2e5, 340.0, hrr, 1800.0, gamma=gamma, wall_heat=None
    )
    p, v = r.pressure_pa, cylinder_volume_m3(AJM, CLOSED)
    # Q = delta(U) + W, U = p V / (gamma - 1) for constant gamma
    work = np.trapezoid(p, v)
    du = (p[-1] * v[-1] - p[0] * v[0]) / (gamma - 1.0)
    q_in = np.trapezoid(hrr, CLOSED)
    assert du + work == pytest.approx(q_in, rel=2e-4)
    assert q_in == pytest.approx(q_total, rel=1e-5)  # the Wiebe is complete by EVO


def test_eq17_with_brunt_gamma_and_woschni_recovers_the_gross_heat() -> None:
    """Eq. 17 applied to the simulated trace with the same models returns the injected heat."""
    q_total, speed = 700.0, 1690.0
    hrr = cm.double_wiebe_hrr_j_per_deg(CLOSED, W, q_total)
    r = cm.simulate_closed_cycle_pressure_pa(AJM, CLOSED, 1.15e5, 335.0, hrr, speed)
    assert r.gamma_model == "brunt" and r.wall_heat_model == "woschni"
    p, t = r.pressure_pa, r.temperature_k
    v = cylinder_volume_m3(AJM, CLOSED)
    dv = cylinder_volume_derivative_m3_per_deg(AJM, CLOSED)
    g = ratio_of_specific_heats_brunt(t)
    dp = np.gradient(p, CLOSED)
    net = g / (g - 1.0) * p * dv + v * dp / (g - 1.0)
    gross = net + r.wall_heat_j_per_deg
    core = slice(5, -5)
    np.testing.assert_allclose(gross[core], hrr[core], atol=0.02 * hrr.max())
    assert np.trapezoid(gross, CLOSED) == pytest.approx(q_total, rel=5e-3)
    # wall heat is a real loss of the right size (several % of the fuel heat)
    q_wall = np.trapezoid(r.wall_heat_j_per_deg, CLOSED)
    assert 0.03 * q_total < q_wall < 0.3 * q_total


def test_wall_heat_is_woschni_of_pipelines_thermodynamics() -> None:
    speed = 2280.0
    hrr = cm.double_wiebe_hrr_j_per_deg(CLOSED, W, 1200.0)
    r = cm.simulate_closed_cycle_pressure_pa(
        AJM, CLOSED, 1.6e5, 345.0, hrr, speed, wall_temperature_k=430.0
    )
    v = cylinder_volume_m3(AJM, CLOSED)
    h = woschni_heat_transfer_coefficient_w_per_m2k(
        r.pressure_pa,
        r.temperature_k,
        AJM.bore_m,
        mean_piston_speed_m_per_s(AJM.stroke_m, speed),
        motored_pressure_pa=r.motored_pressure_pa,
        displacement_m3=AJM.displacement_m3,
        reference_pressure_pa=1.6e5,
        reference_volume_m3=float(v[0]),
        reference_temperature_k=345.0,
    )
    expected = h * combustion_chamber_area_m2(AJM.bore_m, v) * (r.temperature_k - 430.0)
    np.testing.assert_allclose(r.wall_heat_j_per_deg, expected / (6.0 * speed), rtol=1e-9)


def test_batch_of_cycles_equals_cycles_one_by_one() -> None:
    scales = np.array([0.97, 1.0, 1.04])
    base = cm.double_wiebe_hrr_j_per_deg(CLOSED, W, 600.0)
    p_ivc = np.array([1.10e5, 1.12e5, 1.12e5])
    batch = cm.simulate_closed_cycle_pressure_pa(
        AJM, CLOSED, p_ivc, 330.0, scales[:, None] * base, 1500.0
    )
    for k in range(3):
        one = cm.simulate_closed_cycle_pressure_pa(
            AJM, CLOSED, p_ivc[k], 330.0, scales[k] * base, 1500.0
        )
        np.testing.assert_allclose(batch.pressure_pa[k], one.pressure_pa, rtol=1e-12)
        np.testing.assert_allclose(
            batch.motored_pressure_pa[k], one.motored_pressure_pa, rtol=1e-12
        )


def test_motored_peak_precedes_tdc_with_wall_heat() -> None:
    zero = np.zeros_like(CLOSED)
    lo = cm.simulate_closed_cycle_pressure_pa(AJM, CLOSED, 1.0e5, 320.0, zero, 1300.0)
    hi = cm.simulate_closed_cycle_pressure_pa(AJM, CLOSED, 1.0e5, 320.0, zero, 2300.0)
    loss_lo = cm.thermodynamic_loss_angle_deg(CLOSED, lo.pressure_pa)
    loss_hi = cm.thermodynamic_loss_angle_deg(CLOSED, hi.pressure_pa)
    assert 0.05 < loss_hi < loss_lo < 2.0  # more time per degree for heat loss at low speed


def test_full_cycle_is_continuous_and_pegs_to_the_manifold_at_bdc() -> None:
    gx = cm.GasExchange(
        intake_pressure_pa=1.12e5, exhaust_pressure_pa=1.25e5, intake_temperature_k=313.0
    )
    phi = cm.full_cycle_grid_deg(0.1)
    hrr = cm.double_wiebe_hrr_j_per_deg(phi, W, 700.0)
    r = cm.simulate_full_cycle_pressure_pa(AJM, 1690.0, gx, hrr)
    p = r.pressure_pa
    assert np.all(np.isfinite(p)) and np.all(p > 0.9e5)
    assert p[np.argmin(np.abs(phi + 180.0))] == pytest.approx(gx.intake_pressure_pa, rel=1e-12)
    assert p[r.ivc_index] == pytest.approx(cm.ivc_pressure_pa(AJM, gx), rel=1e-12)
    # no jump anywhere larger than the combustion pressure rise allows, none at the joins
    jumps = np.abs(np.diff(np.append(p, p[0])))
    outside = np.ones_like(jumps, dtype=bool)
    outside[r.ivc_index - 50 : r.evo_index + 1] = False
    assert jumps[outside].max() < 0.02e5
    for i in (r.ivc_index - 1, r.ivc_index, r.evo_index - 1, r.evo_index, phi.size - 1):
        assert jumps[i] < 0.05e5
    # exhaust stroke above intake stroke: a turbo-diesel at part load pumps (PMEP < 0)
    gross = cm.indicated_mean_effective_pressure_pa(AJM, phi, p, gross=True)
    net = cm.indicated_mean_effective_pressure_pa(AJM, phi, p)
    assert net < gross
    # 40-48 % gross indicated efficiency for a DI diesel at mid load
    assert 0.38 < gross * AJM.displacement_m3 / 700.0 < 0.48


def test_imep_of_an_analytic_cycle() -> None:
    gamma, c = 1.3, 50.0
    phi = cm.full_cycle_grid_deg(0.05)
    v = cylinder_volume_m3(AJM, phi)
    p = np.where(phi > 0.0, 2.0 * c, c) * v**-gamma
    p = np.where(np.abs(phi) > 180.0, c * v[0] ** -gamma, p)
    vc, vb = AJM.clearance_volume_m3, float(cylinder_volume_m3(AJM, 180.0))
    expected = c * (vc ** (1 - gamma) - vb ** (1 - gamma)) / (gamma - 1) / AJM.displacement_m3
    got = cm.indicated_mean_effective_pressure_pa(AJM, phi, p, gross=True)
    assert got == pytest.approx(expected, rel=2e-3)


def test_bad_inputs_are_refused() -> None:
    with pytest.raises(ValueError, match="uniform"):
        cm.simulate_closed_cycle_pressure_pa(
            AJM, np.array([0.0, 0.1, 0.3]), 1e5, 300.0, np.zeros(3), 1500.0
        )
    with pytest.raises(ValueError, match="premixed_fraction"):
        cm.DoubleWiebe(0.0, 1.5, 5.0, 2.0, 40.0, 1.0)
    with pytest.raises(ValueError, match="wall-heat"):
        cm.simulate_closed_cycle_pressure_pa(
            AJM, CLOSED, 1e5, 300.0, np.zeros_like(CLOSED), 1500.0, wall_heat="hohenberg?"
        )
