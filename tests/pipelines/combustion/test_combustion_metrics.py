"""Combustion metrics: IMEP of known p-V loops and by two quadratures, burn points of a known
burn law, the fused numba kernel against the plain numpy reference, statistics, BMEP/FMEP and the
energy closure."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from pipelines.combustion.heat_release import HeatReleaseConfig
from pipelines.combustion.metrics import (
    METRIC_COLUMNS,
    analyse_cycles,
    apparent_combustion_efficiency,
    bmep_bar,
    burn_points_deg,
    check_burn_order,
    check_fmep_plausible,
    check_motored_heat_release,
    cycle_metrics,
    cycle_metrics_reference,
    fmep_bar,
    fuel_energy_closure,
    fuel_energy_per_cycle_j,
    imep_bar,
    imep_from_samples_bar,
    summarise_cycles,
)
from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3
from pipelines.synthetic import engine_model as cm

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)
YANMAR = CylinderGeometry.from_mm(86.0, 75.0, 118.0, 21.2)  # Yanmar L100V (Depcik, HR2022.m)
PHI = cm.full_cycle_grid_deg(0.1)


# --------------------------------------------------------------------------- IMEP
def _ideal_cycle_pa(
    geometry: CylinderGeometry, phi: np.ndarray, p_in: float, p_ex: float, n: float, r: float
) -> tuple[np.ndarray, dict[str, float]]:
    """Intake at p_in, polytropic compression, constant-volume pressure rise x r at TDC, polytropic
    expansion, blow-down at BDC, exhaust at p_ex: a p-V loop with closed-form work."""
    v = cylinder_volume_m3(geometry, phi)
    vc, vb = geometry.clearance_volume_m3, geometry.clearance_volume_m3 + geometry.displacement_m3
    p2 = p_in * (vb / vc) ** n
    p3 = r * p2
    a = (phi + 360.0) % 720.0 - 360.0
    p = np.where(a < -180.0, p_in, 0.0)
    p = np.where((a >= -180.0) & (a < 0.0), p_in * (vb / v) ** n, p)
    p = np.where((a >= 0.0) & (a <= 180.0), p3 * (vc / v) ** n, p)
    p = np.where(a > 180.0, p_ex, p)
    p4 = p3 * (vc / vb) ** n
    w_comp = (p2 * vc - p_in * vb) / (1.0 - n)
    w_exp = (p4 * vb - p3 * vc) / (1.0 - n)
    w_gx = (p_in - p_ex) * (vb - vc)
    vd = geometry.displacement_m3
    return p, {
        "net": (w_comp + w_exp + w_gx) / vd / 1e5,
        "gross": (w_comp + w_exp) / vd / 1e5,
        "pmep": (p_ex - p_in) / 1e5,
    }


def test_imep_of_a_known_pv_loop_on_the_grid_on_raw_samples_and_in_the_kernel() -> None:
    p, exact = _ideal_cycle_pa(AJM, PHI, 1.1e5, 1.4e5, 1.33, 2.2)
    assert exact["net"] > 5.0
    assert float(imep_bar(PHI, p, AJM)) == pytest.approx(exact["net"], rel=2e-5)
    assert float(imep_bar(PHI, p, AJM, gross=True)) == pytest.approx(exact["gross"], rel=2e-5)
    # raw, non-uniform samples (an irregular encoder): trapezoid in volume
    rng = np.random.default_rng(7)
    raw_phi = np.sort(rng.uniform(-360.0, 360.0, 20000))
    p_raw, _ = _ideal_cycle_pa(AJM, raw_phi, 1.1e5, 1.4e5, 1.33, 2.2)
    assert float(imep_from_samples_bar(raw_phi, p_raw, AJM)) == pytest.approx(
        exact["net"], rel=2e-4
    )
    m = cycle_metrics(PHI, p, AJM, speed_rpm=2000.0, config=HeatReleaseConfig(filter_kind="none"))
    assert float(m["imep_net_bar"]) == pytest.approx(exact["net"], rel=2e-5)
    assert float(m["pmep_bar"]) == pytest.approx(exact["pmep"], abs=2e-4)


def test_imep_two_ways_agree_on_a_simulated_cycle_with_irregular_samples() -> None:
    w = cm.DoubleWiebe(-5.0, 0.2, 8.0, 2.0, 50.0, 1.0)
    gx = cm.GasExchange(1.3e5, 1.4e5, 310.0)
    fine = cm.full_cycle_grid_deg(0.05)
    sim = cm.simulate_full_cycle_pressure_pa(
        AJM, 2200.0, gx, cm.double_wiebe_hrr_j_per_deg(fine, w, 800.0), step_deg=0.05
    )
    spline = CubicSpline(
        np.append(fine, 360.0), np.append(sim.pressure_pa, sim.pressure_pa[0]), bc_type="periodic"
    )
    # the uniform 0.1 deg grid, and raw samples at a rippling crank speed (+-3 % per firing)
    theta = np.linspace(-360.0, 360.0, 6500, endpoint=False)
    raw_phi = theta + 720.0 / 6500 * 8.0 * np.sin(np.deg2rad(theta) * 2.0) / (2 * np.pi)
    on_grid = float(imep_bar(PHI, spline(PHI), AJM))
    on_raw = float(imep_from_samples_bar(raw_phi, spline(raw_phi), AJM))
    assert on_grid > 6.0
    assert on_raw == pytest.approx(on_grid, rel=1e-3)
    # and both against the synth's own quadrature on its grid
    ref = float(cm.indicated_mean_effective_pressure_pa(AJM, fine, sim.pressure_pa)) / 1e5
    assert on_grid == pytest.approx(ref, rel=1e-3)


# --------------------------------------------------------------------------- burn points
def test_burn_points_of_a_wiebe_law_match_its_closed_form() -> None:
    start, dur, m, a = -4.0, 45.0, 1.5, 6.908
    x = 1.0 - np.exp(-a * np.clip((PHI - start) / dur, 0.0, None) ** (m + 1.0))
    # a net cumulative: dips by 12 J (wall loss before SOC) then releases 700 J
    q = np.where(PHI < start, -12.0 * (PHI + 140.0) / (start + 140.0), -12.0) + 700.0 * x
    q = np.where((PHI >= -140.0) & (PHI <= 130.0), q, np.nan)
    soc, total, ca, at_max = burn_points_deg(PHI, q)
    for f, got in zip((0.1, 0.5, 0.9), ca, strict=True):
        expected = start + dur * (-np.log(1.0 - f) / a) ** (1.0 / (m + 1.0))
        assert got == pytest.approx(expected, abs=0.02)
    assert float(soc) == pytest.approx(start, abs=0.1)
    assert float(total) == pytest.approx(700.0 * x[PHI <= 130.0][-1], rel=1e-9)
    assert float(at_max) <= 130.0


# --------------------------------------------------------------------------- kernel = reference
def _noisy_cycles(phi: np.ndarray, geometry: CylinderGeometry, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    out = []
    step = float(phi[1] - phi[0])
    grid = cm.full_cycle_grid_deg(step)
    for _ in range(n):
        w = cm.DoubleWiebe(-4.0 + rng.normal(0, 1), 0.2, 8.0, 2.0, 50.0, 1.0)
        q = cm.double_wiebe_hrr_j_per_deg(grid, w, 700.0 * (1 + 0.03 * rng.normal()))
        sim = cm.simulate_full_cycle_pressure_pa(
            geometry, 1800.0, cm.GasExchange(1.2e5, 1.3e5, 305.0), q, step_deg=step
        )
        # onto the requested grid (which may start elsewhere), periodic
        p = np.interp((phi + 360.0) % 720.0 - 360.0, grid, sim.pressure_pa, period=720.0)
        out.append(p + 0.03e5 * rng.standard_normal(phi.size))
    return np.array(out)


CONFIGS = {
    "constant-raw": HeatReleaseConfig(filter_kind="none"),
    "constant-filtered": HeatReleaseConfig(),
    "brunt-woschni": HeatReleaseConfig(gamma_model="brunt", wall_heat="woschni"),
    "brunt-hohenberg": HeatReleaseConfig(
        gamma_model="brunt", wall_heat="hohenberg", wall_heat_scale=1.2, filter_order=6
    ),
    "constant-woschni-no-fuel-burn": HeatReleaseConfig(wall_heat="woschni", fuel_burn=False),
}


@pytest.mark.parametrize("name", list(CONFIGS))
def test_numba_kernel_agrees_with_numpy_reference(name: str) -> None:
    cfg = CONFIGS[name]
    p = _noisy_cycles(PHI, AJM, 5, seed=3)
    kw = {"speed_rpm": 1800.0, "intake_temperature_k": 305.0, "config": cfg}
    fast = cycle_metrics(PHI, p, AJM, **kw)
    ref = cycle_metrics_reference(PHI, p, AJM, **kw)
    assert set(fast) == set(METRIC_COLUMNS) == set(ref)
    for k in METRIC_COLUMNS:
        scale = max(1.0, float(np.max(np.abs(ref[k]))))
        np.testing.assert_allclose(fast[k], ref[k], rtol=0, atol=1e-6 * scale, err_msg=k)
    assert np.all(check_burn_order(fast["ca10_deg"], fast["ca50_deg"], fast["ca90_deg"]))
    if cfg.wall_heat is not None:
        assert np.all(fast["total_gross_hr_j"] > fast["total_hr_net_j"])
    if not cfg.fuel_burn:  # the reported burn is then the Eq. 17 analysis's
        np.testing.assert_array_equal(fast["total_hr_j"], fast["total_hr_net_j"])


def test_kernel_wraps_a_window_across_the_end_of_a_shifted_grid() -> None:
    # a grid like the Depcik file (-180 .. 539.8 at 0.2 deg); IVC at -165 deg with a 0.25
    # cycle/deg filter needs settling samples from before -180 deg, i.e. from the end of the grid
    phi = -180.0 + 0.2 * np.arange(3600)
    p = _noisy_cycles(phi, AJM, 3, seed=5)
    cfg = HeatReleaseConfig(
        gamma_model="brunt", wall_heat="woschni", ivc_deg=-165.0, filter_cutoff_per_deg=0.25
    )
    kw = {"speed_rpm": 1800.0, "intake_temperature_k": 305.0, "config": cfg}
    fast = cycle_metrics(phi, p, AJM, **kw)
    ref = cycle_metrics_reference(phi, p, AJM, **kw)
    for k in METRIC_COLUMNS:
        scale = max(1.0, float(np.max(np.abs(ref[k]))))
        np.testing.assert_allclose(fast[k], ref[k], rtol=0, atol=1e-6 * scale, err_msg=k)


def test_unfiltered_kernel_wraps_a_window_that_starts_the_grid() -> None:
    # a full cycle whose grid starts at IVC: the unfiltered kernel's one-sample margin before the
    # window comes from the end of the row (copied), elsewhere the window is read in place
    phi = -180.0 + 0.1 * np.arange(7200)
    p = _noisy_cycles(phi, AJM, 3, seed=7)
    for cfg in (
        HeatReleaseConfig(filter_kind="none", ivc_deg=-180.0),
        HeatReleaseConfig(
            filter_kind="none", ivc_deg=-180.0, gamma_model="brunt", wall_heat="woschni"
        ),
    ):
        kw = {"speed_rpm": 1800.0, "intake_temperature_k": 305.0, "config": cfg}
        fast = cycle_metrics(phi, p, AJM, **kw)
        ref = cycle_metrics_reference(phi, p, AJM, **kw)
        for k in METRIC_COLUMNS:
            scale = max(1.0, float(np.max(np.abs(ref[k]))))
            np.testing.assert_allclose(fast[k], ref[k], rtol=0, atol=1e-6 * scale, err_msg=k)


def test_motored_pressure_reference_is_used_by_both_implementations() -> None:
    p = _noisy_cycles(PHI, AJM, 3, seed=11)
    cfg = HeatReleaseConfig(gamma_model="brunt", wall_heat="woschni")
    v = cylinder_volume_m3(AJM, PHI)
    p_mot = 1.2e5 * (v.max() / v) ** 1.30
    kw = {"speed_rpm": 1800.0, "intake_temperature_k": 305.0, "config": cfg}
    fast = cycle_metrics(PHI, p, AJM, motored_pressure_pa=p_mot, **kw)
    ref = cycle_metrics_reference(PHI, p, AJM, motored_pressure_pa=p_mot, **kw)
    np.testing.assert_allclose(fast["total_gross_hr_j"], ref["total_gross_hr_j"], rtol=1e-8)
    plain = cycle_metrics(PHI, p, AJM, **kw)
    # a lower motored reference means a larger combustion term, more wall heat, more gross heat
    assert np.all(fast["total_gross_hr_j"] > plain["total_gross_hr_j"])


def test_kernel_refuses_a_partial_grid_that_cannot_hold_the_window() -> None:
    phi = np.arange(-185.0, 185.0, 0.1)
    p = np.full((1, phi.size), 1e6)
    with pytest.raises(ValueError, match="settling margin"):
        cycle_metrics(
            phi, p, AJM, speed_rpm=2000.0, config=HeatReleaseConfig(filter_cutoff_per_deg=0.1)
        )
    with pytest.raises(ValueError, match="straddles"):
        cycle_metrics(phi[100:-100], p[:, 100:-100], AJM, speed_rpm=2000.0)


# --------------------------------------------------------------------------- per measurement
def test_analyse_cycles_gives_per_cycle_mean_cycle_and_statistics() -> None:
    p = _noisy_cycles(PHI, AJM, 6, seed=13)
    res = analyse_cycles(PHI, p, AJM, speed_rpm=1800.0, intake_temperature_k=305.0)
    assert res.per_cycle.height == 6
    assert res.per_cycle.columns == ["cycle", *METRIC_COLUMNS]
    mean = cycle_metrics(PHI, p.mean(axis=0), AJM, speed_rpm=1800.0, intake_temperature_k=305.0)
    assert res.mean_cycle["ca50_deg"] == pytest.approx(float(mean["ca50_deg"]))
    # IMEP is linear in p: the IMEP of the mean cycle is the mean of the cycles' IMEP
    assert res.mean_cycle["imep_net_bar"] == pytest.approx(
        res.statistics["imep_net_bar_mean"], rel=1e-12
    )
    row = res.summary_row()
    for k in ("imep_net_bar", "cov_imep_pct", "lnv_imep", "n_cycles", "ca90_deg"):
        assert k in row
    assert 0.0 < row["cov_imep_pct"] < 10.0
    assert 0.8 < row["lnv_imep"] <= 1.0


def test_statistics_over_cycles_on_known_values() -> None:
    s = summarise_cycles({"imep_net_bar": [9.0, 10.0, 11.0], "ca50_deg": [8.0, 10.0, 12.0]})
    assert s["imep_net_bar_mean"] == pytest.approx(10.0)
    assert s["imep_net_bar_std"] == pytest.approx(1.0)  # ddof = 1
    assert s["cov_imep_pct"] == pytest.approx(10.0)
    assert s["lnv_imep"] == pytest.approx(0.9)
    assert s["ca50_deg_std"] == pytest.approx(2.0)
    assert s["n_cycles"] == 3


# --------------------------------------------------------------------------- brake side, energy
def test_bmep_of_the_yanmar_matches_the_published_figure() -> None:
    # Depcik's README: 18.0 N m on the Yanmar L100V (435 cm3), BMEP ~ 5.19 bar
    assert YANMAR.displacement_m3 * 1e6 == pytest.approx(435.6, abs=0.1)
    assert float(bmep_bar(18.0, YANMAR.displacement_m3)) == pytest.approx(5.19, abs=0.01)
    # AJM, 4 cylinders, 71 N m (the paper's OP at 1690 rpm): 4 pi 71 / 1.896e-3 m3 = 4.70 bar
    assert float(bmep_bar(71.0, 4 * AJM.displacement_m3)) == pytest.approx(4.70, abs=0.01)
    assert float(fmep_bar(6.0, 71.0, 4 * AJM.displacement_m3)) == pytest.approx(1.30, abs=0.01)


def test_fuel_energy_per_cycle_and_apparent_combustion_efficiency() -> None:
    # by hand: 0.1933 g/s x 42.91 MJ/kg + 0.0650 g/s x 28.8 MJ/kg = 8294.6 + 1872.0 = 10166.6 W;
    # one cylinder at 1799.9 rpm runs 15.0 cycles/s -> 677.8 J per cycle
    e = fuel_energy_per_cycle_j(
        {"diesel": 0.1933, "dme": 0.0650}, {"diesel": 42.91e6, "dme": 28.8e6}, 1799.9, 1
    )
    assert e == pytest.approx(677.8, abs=0.1)
    # four cylinders share the flow: a quarter each
    assert fuel_energy_per_cycle_j({"d": 1.0}, {"d": 42.91e6}, 1200.0, 4) == pytest.approx(
        42910.0 / 40.0
    )
    assert float(apparent_combustion_efficiency(610.0, e)) == pytest.approx(0.9, abs=1e-3)
    with pytest.raises(KeyError, match="LHV"):
        fuel_energy_per_cycle_j({"lpg": 0.1}, {"diesel": 42.91e6}, 1800.0, 1)


def test_fuel_energy_closure_of_a_measurement() -> None:
    """The closure of the combustion_metrics artefact: diesel at Table 6's LHV plus the gas at the
    LHV of its composition, per cylinder and cycle, and 100 Q / E_fuel."""
    from pipelines.core.fuels import DIESEL, fuel_properties

    mix = {"propane": 0.3, "butane": 0.7}
    lpg = fuel_properties("LPG", mix).lhv_j_per_kg
    out = fuel_energy_closure(
        610.0, 0.1933, 1799.9, 4, gas=fuel_properties("LPG", mix), gas_g_per_s=0.0650
    )
    e = fuel_energy_per_cycle_j(
        {"diesel": 0.1933, "gas": 0.0650}, {"diesel": DIESEL.lhv_j_per_kg, "gas": lpg}, 1799.9, 4
    )
    assert out == {
        "fuel_energy_per_cycle_j": e,
        "apparent_combustion_efficiency_pct": 100.0
        * float(apparent_combustion_efficiency(610.0, e)),
    }
    # by hand: (0.1933 g/s x 42.91 MJ/kg + 0.0650 g/s x LHV_LPG) / (4 x 1799.9 / 120 cycles/s)
    by_hand = (0.1933e-3 * DIESEL.lhv_j_per_kg + 0.0650e-3 * lpg) / (4 * 1799.9 / 120.0)
    assert out["fuel_energy_per_cycle_j"] == pytest.approx(by_hand, rel=1e-12)
    # diesel alone: a gas flow without a gas does not count
    alone = fuel_energy_closure(610.0, 0.1933, 1799.9, 4, gas=None, gas_g_per_s=0.0650)
    assert alone["fuel_energy_per_cycle_j"] == pytest.approx(
        0.1933e-3 * DIESEL.lhv_j_per_kg / (4 * 1799.9 / 120.0), rel=1e-12
    )


def test_checks_flag_what_they_should() -> None:
    ok = check_burn_order([1.0, 5.0, np.nan], [5.0, 4.0, 8.0], [20.0, 30.0, 25.0])
    assert ok.tolist() == [True, False, False]
    assert check_fmep_plausible([1.2, -0.4, 6.0]).tolist() == [True, False, False]
    assert check_motored_heat_release(-3.0, 1.0, 400.0)
    assert not check_motored_heat_release(60.0, 80.0, 400.0)


def test_motored_cycle_passes_the_motored_check_and_a_fired_one_fails_it() -> None:
    gx = cm.GasExchange(1.2e5, 1.3e5, 305.0)
    cfg = dataclasses.replace(
        HeatReleaseConfig(gamma_model="brunt", wall_heat="woschni"),
        ivc_deg=gx.ivc_deg, evo_deg=gx.evo_deg, ivc_temperature_k=gx.ivc_temperature_k,
    )  # fmt: skip
    motored = cm.simulate_full_cycle_pressure_pa(AJM, 1800.0, gx, np.zeros_like(PHI)).pressure_pa
    fired = _noisy_cycles(PHI, AJM, 1, seed=2)[0]
    v = cylinder_volume_m3(AJM, PHI)
    comp = (PHI >= -180.0) & (PHI <= 0.0)
    work = -np.trapezoid(motored[comp], v[comp])  # compression work, J
    assert work > 100.0
    for p, expected in ((motored, True), (fired, False)):
        m = cycle_metrics(PHI, p, AJM, speed_rpm=1800.0, config=cfg)
        got = check_motored_heat_release(
            float(m["total_hr_net_j"]), float(m["total_gross_hr_j"]), work
        )
        assert got is expected


def test_non_positive_pressure_samples_stay_finite_and_agree() -> None:
    # real piezo data hold negative readings (Depcik's file: down to -2.9 bar during intake)
    p = _noisy_cycles(PHI, AJM, 2, seed=17)
    p[0, 2500:2510] = -2.0e5  # inside the closed window
    cfg = HeatReleaseConfig(gamma_model="brunt", wall_heat="woschni", filter_kind="none")
    kw = {"speed_rpm": 1800.0, "intake_temperature_k": 305.0, "config": cfg}
    fast = cycle_metrics(PHI, p, AJM, **kw)
    ref = cycle_metrics_reference(PHI, p, AJM, **kw)
    for k in METRIC_COLUMNS:
        assert np.all(np.isfinite(fast[k])), k
        np.testing.assert_allclose(fast[k], ref[k], rtol=1e-9, atol=1e-9, err_msg=k)
