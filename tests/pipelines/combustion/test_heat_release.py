"""Heat release (Eq. 17): analytic cases, the zero-phase filter, and the round trip through the
synthetic bench's forward cylinder model (pipelines.synthetic.engine_model)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import integrate

from pipelines.combustion.heat_release import (
    HeatReleaseConfig,
    cumulative_heat_release_j,
    fuel_burn_heat_release,
    heat_release,
    pressure_derivative_per_deg,
    window_indices,
    zero_phase_filter,
)
from pipelines.core.gas_properties import charge_properties
from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3
from pipelines.synthetic import engine_model as cm
from pipelines.synthetic.operating_point import double_wiebe_for_operating_point

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)  # docs/method.md §6, Table 5
PHI = cm.full_cycle_grid_deg(0.1)
NO_FILTER = HeatReleaseConfig(filter_kind="none")


def _polytropic_pa(geometry: CylinderGeometry, phi: np.ndarray, n: float) -> np.ndarray:
    v = cylinder_volume_m3(geometry, phi)
    return 1.0e5 * (v.max() / v) ** n


# --------------------------------------------------------------------------- analytic cases
@pytest.mark.parametrize("n", [1.30, 1.35, 1.38])
def test_motored_polytropic_cycle_gives_zero_nhrr_at_gamma_equal_n(n: float) -> None:
    p = _polytropic_pa(AJM, PHI, n)
    cfg = HeatReleaseConfig(gamma=n, filter_kind="none")
    r = heat_release(PHI, p, AJM, speed_rpm=2000.0, config=cfg)
    v = cylinder_volume_m3(AJM, PHI)
    # scale of each term of Eq. 17: gamma/(gamma-1) p dV/dphi peaks near 18 J/deg here
    term = np.max(np.abs(n / (n - 1) * p * np.gradient(v, PHI)))
    assert term > 10.0
    err = np.max(np.abs(r.net_hrr_j_per_deg))
    assert err < 5e-5 * term
    assert np.nanmax(np.abs(r.cumulative_net_hr_j)) < 0.01  # J, against ~ 1000 J of compression
    # what is left is the O(h^2) truncation of the central difference: halving h quarters it
    fine = cm.full_cycle_grid_deg(0.05)
    r2 = heat_release(fine, _polytropic_pa(AJM, fine, n), AJM, speed_rpm=2000.0, config=cfg)
    assert np.max(np.abs(r2.net_hrr_j_per_deg)) == pytest.approx(err / 4.0, rel=0.05)
    # the default zero-phase filter must not create heat release on a smooth trace either
    rf = heat_release(PHI, p, AJM, speed_rpm=2000.0, config=HeatReleaseConfig(gamma=n))
    assert np.max(np.abs(rf.net_hrr_j_per_deg)) < 5e-5 * term


def test_polytropic_cycle_at_other_gamma_follows_the_closed_form() -> None:
    # p V^n = C gives V dp = -n p dV, so Eq. 17 reduces to (gamma - n)/(gamma - 1) p dV/dphi
    n, gamma = 1.30, 1.36
    p = _polytropic_pa(AJM, PHI, n)
    r = heat_release(PHI, p, AJM, speed_rpm=2000.0, config=HeatReleaseConfig(gamma=gamma))
    from pipelines.core.geometry import cylinder_volume_derivative_m3_per_deg

    expected = (gamma - n) / (gamma - 1) * p * cylinder_volume_derivative_m3_per_deg(AJM, PHI)
    assert np.max(np.abs(expected)) > 0.5
    np.testing.assert_allclose(r.net_hrr_j_per_deg, expected, atol=2e-3 * np.abs(expected).max())


@pytest.mark.parametrize("config", [NO_FILTER, HeatReleaseConfig()], ids=["raw", "filtered"])
def test_constant_volume_step_of_known_energy_is_recovered(config: HeatReleaseConfig) -> None:
    # polytropic compression, then at TDC a pressure step at (nearly) fixed volume, then polytropic
    # expansion: Q = V dp / (gamma - 1). The step is spread over 0.6 deg where V changes by < 1e-4.
    gamma = 1.35
    v = cylinder_volume_m3(AJM, PHI)
    base = 1.0e5 * (v.max() / v) ** gamma
    step = 0.5 * (1.0 + np.tanh(PHI / 0.1))  # 0 -> 1 within about +-0.3 deg
    dp_tdc_pa = 40.0e5
    vc = AJM.clearance_volume_m3
    c_ratio = dp_tdc_pa / (1.0e5 * (v.max() / vc) ** gamma)
    p = base * (1.0 + c_ratio * step)
    q_expected = vc * dp_tdc_pa / (gamma - 1.0)
    r = heat_release(PHI, p, AJM, speed_rpm=2000.0, config=config)
    _, i1 = window_indices(PHI, config.ivc_deg, config.evo_deg)
    total = r.cumulative_net_hr_j[i1]
    assert q_expected > 200.0
    # unfiltered the analysis is exact to 0.1 %; the filter smears the discontinuity over a few
    # degrees where dV is no longer zero (Q_f - Q = 1/(gamma-1) int (p_f - p) dV): a few percent
    assert total == pytest.approx(q_expected, rel=2e-3 if config.filter_kind == "none" else 0.05)
    # released at TDC, nowhere else: 99 % of it within +-3 deg (+-15 deg once filtered)
    inside = np.abs(PHI) <= (3.0 if config.filter_kind == "none" else 15.0)
    assert np.trapezoid(r.net_hrr_j_per_deg[inside], PHI[inside]) == pytest.approx(total, rel=1e-2)


def test_cumulative_heat_release_is_the_trapezoid_integral_of_the_rate() -> None:
    q = np.exp(-0.5 * (PHI / 5.0) ** 2) * 30.0  # J/deg, integral 30 sqrt(2 pi) 5
    cum = cumulative_heat_release_j(PHI, q, -140.0, 130.0)
    i0, i1 = window_indices(PHI, -140.0, 130.0)
    ref = integrate.cumulative_trapezoid(q[i0 : i1 + 1], PHI[i0 : i1 + 1], initial=0.0)
    np.testing.assert_allclose(cum[i0 : i1 + 1], ref, rtol=1e-12, atol=1e-12)
    assert cum[i1] == pytest.approx(30.0 * np.sqrt(2 * np.pi) * 5.0, rel=1e-6)
    assert np.isnan(cum[:i0]).all() and np.isnan(cum[i1 + 1 :]).all()


def test_central_difference_is_second_order_and_periodic() -> None:
    x = np.sin(np.deg2rad(PHI) * 3.0)
    d = pressure_derivative_per_deg(PHI, x)
    exact = 3.0 * np.deg2rad(1.0) * np.cos(np.deg2rad(PHI) * 3.0)
    # error of the central difference: f''' h^2 / 6
    assert np.max(np.abs(d - exact)) < (3 * np.deg2rad(1.0)) ** 3 * 0.1**2 / 6 * 1.01
    assert d[0] == pytest.approx((x[1] - x[-1]) / 0.2, rel=1e-12)  # the wrap-around is central


# --------------------------------------------------------------------------- filter
def test_zero_phase_filter_halves_amplitude_at_cutoff_and_keeps_phase() -> None:
    cfg = HeatReleaseConfig()
    fc = cfg.filter_cutoff_per_deg
    # a periodic sinusoid at the cut-off (an integer number of periods in 720 deg)
    k = round(fc * 720.0)
    f = k / 720.0
    x = np.cos(2 * np.pi * f * PHI)
    y = zero_phase_filter(PHI, x, cfg)
    # Butterworth |H(fc)|^2 = 1/2 for the forward-backward pair (bilinear: exact at the design
    # frequency); no phase shift: y is a scaled copy of x
    amp = np.max(np.abs(y))
    assert amp == pytest.approx(0.5, abs=0.02 * (abs(f - fc) / fc * 8 + 1))
    np.testing.assert_allclose(y, amp * x, atol=1e-3)
    # a low frequency passes, a high one is removed
    low = np.cos(2 * np.pi * (2 / 720.0) * PHI)
    high = np.cos(2 * np.pi * 2.0 * PHI)
    np.testing.assert_allclose(zero_phase_filter(PHI, low, cfg), low, atol=1e-9)
    assert np.max(np.abs(zero_phase_filter(PHI, high, cfg))) < 1e-6


def test_filter_effect_on_peak_is_reported_and_bad_cutoff_refused() -> None:
    q = cm.double_wiebe_hrr_j_per_deg(PHI, cm.DoubleWiebe(-3.0, 0.4, 5.0, 2.0, 40.0, 1.0), 600.0)
    gx = cm.GasExchange(1.2e5, 1.3e5, 303.0)
    p = cm.simulate_full_cycle_pressure_pa(AJM, 2000.0, gx, q, gamma=1.35, wall_heat=None)
    cfg = HeatReleaseConfig(ivc_deg=gx.ivc_deg, evo_deg=gx.evo_deg)
    r = heat_release(PHI, p.pressure_pa, AJM, speed_rpm=2000.0, config=cfg)
    # noise-free: unfiltered peak = injected peak; filtered a little lower, both reported
    assert r.peak_net_hrr_unfiltered_j_per_deg == pytest.approx(q.max(), rel=2e-3)
    assert r.peak_net_hrr_j_per_deg < r.peak_net_hrr_unfiltered_j_per_deg
    assert r.peak_net_hrr_j_per_deg > 0.95 * q.max()
    with pytest.raises(ValueError, match="Nyquist"):
        heat_release(
            PHI, p.pressure_pa, AJM, speed_rpm=2000.0,
            config=HeatReleaseConfig(filter_cutoff_per_deg=6.0),
        )  # fmt: skip


def test_bad_inputs_are_refused() -> None:
    p = _polytropic_pa(AJM, PHI, 1.35)
    with pytest.raises(ValueError, match="uniform"):
        heat_release(PHI**1.0 * np.linspace(1, 1.01, PHI.size), p, AJM, speed_rpm=2000.0)
    with pytest.raises(ValueError, match="points per cycle"):
        heat_release(PHI, p[:-1], AJM, speed_rpm=2000.0)
    with pytest.raises(ValueError, match="gamma_model"):
        HeatReleaseConfig(gamma_model="ideal")  # type: ignore[arg-type]
    for fraction in (0.0, 1.0, 2.0):  # a percentage given as a fraction's place, or none at all
        with pytest.raises(ValueError, match="soc_rate_threshold_fraction"):
            HeatReleaseConfig(soc_rate_threshold_fraction=fraction)
    with pytest.raises(ValueError, match="straddles"):
        heat_release(PHI, p, AJM, speed_rpm=2000.0, config=HeatReleaseConfig(ivc_deg=300.0,
                     evo_deg=400.0))  # fmt: skip


# --------------------------------------------------------------------------- round trip
OP = {"speed_rpm": 1690.0, "torque_nm": 71.0, "sr": 0.2}
TOTAL_HEAT_J = 720.0
CHARGE = charge_properties(2.2, 1.9, 0.0, 0.08)  # a DF80-like blend with residual and EGR


@pytest.fixture(scope="module")
def bench_cycle() -> dict:
    """One demo-like operating point through the forward model, Woschni wall heat, the synthetic
    bench's double Wiebe law, 20 cycles with 0.03 bar sensor noise (as the bench): with Brunt
    gamma(T) (``sim``, the Eq. 17 analysis's law) and with the charge's composition (``comp``,
    the fuel burn's law, as the synthetic bench)."""
    w = double_wiebe_for_operating_point(OP["speed_rpm"], OP["torque_nm"], OP["sr"])
    gx = cm.GasExchange(1.12e5, 1.20e5, 303.15)
    q = cm.double_wiebe_hrr_j_per_deg(PHI, w, TOTAL_HEAT_J)
    sim = cm.simulate_full_cycle_pressure_pa(AJM, OP["speed_rpm"], gx, q, wall_temperature_k=450.0)
    comp = cm.simulate_full_cycle_pressure_pa(
        AJM, OP["speed_rpm"], gx, q, wall_temperature_k=450.0, charge=CHARGE
    )
    rng = np.random.default_rng(20211)
    noise = 0.03e5 * rng.standard_normal((20, PHI.size))
    noisy = comp.pressure_pa + noise
    fine = np.arange(-60.0, 140.0, 0.001)
    xb = cm.double_wiebe_burn_fraction(fine, w)
    truth = {f"ca{int(f * 100)}": float(np.interp(f, xb, fine)) for f in (0.1, 0.5, 0.9)}
    truth["peak"] = float(q.max())
    truth["imep_bar"] = float(cm.indicated_mean_effective_pressure_pa(AJM, PHI, sim.pressure_pa))
    truth["imep_bar"] /= 1e5
    truth["imep_comp_bar"] = float(
        cm.indicated_mean_effective_pressure_pa(AJM, PHI, comp.pressure_pa)
    )
    truth["imep_comp_bar"] /= 1e5
    cfg = HeatReleaseConfig(
        gamma_model="brunt", wall_heat="woschni", wall_temperature_k=450.0,
        ivc_deg=gx.ivc_deg, evo_deg=gx.evo_deg, ivc_temperature_k=gx.ivc_temperature_k,
    )  # fmt: skip
    # the bench's Woschni term uses the motored pressure of the same cycle (its own model)
    p_mot = np.full(PHI.size, np.nan)
    p_mot[sim.ivc_index : sim.evo_index + 1] = sim.closed.motored_pressure_pa
    p_mot_comp = np.full(PHI.size, np.nan)
    p_mot_comp[comp.ivc_index : comp.evo_index + 1] = comp.closed.motored_pressure_pa
    return {
        "sim": sim, "noisy": noisy, "truth": truth, "config": cfg, "gx": gx, "q": q,
        "p_mot": p_mot, "comp": comp, "p_mot_comp": p_mot_comp,
    }  # fmt: skip


def test_round_trip_recovers_injected_heat_release(bench_cycle: dict) -> None:
    from pipelines.combustion.metrics import cycle_metrics, imep_bar

    t, cfg = bench_cycle["truth"], bench_cycle["config"]
    noisy = bench_cycle["noisy"]
    kw = {
        "speed_rpm": OP["speed_rpm"], "intake_temperature_k": 303.15, "config": cfg,
        "motored_pressure_pa": bench_cycle["p_mot_comp"],
    }  # fmt: skip
    for label, p in (("mean cycle", noisy.mean(axis=0)), ("per cycle", noisy)):
        m = cycle_metrics(PHI, p, AJM, charge=CHARGE, **kw)  # type: ignore[arg-type]
        assert np.all(np.abs(m["ca50_deg"] - t["ca50"]) < 0.5), (label, m["ca50_deg"], t)
        assert np.all(np.abs(m["ca10_deg"] - t["ca10"]) < 1.0), (label, m["ca10_deg"], t)
        assert np.all(np.abs(m["ca90_deg"] - t["ca90"]) < 1.0), (label, m["ca90_deg"], t)
        np.testing.assert_allclose(m["total_hr_j"], TOTAL_HEAT_J, rtol=0.02, err_msg=label)
        np.testing.assert_allclose(m["imep_net_bar"], t["imep_comp_bar"], rtol=0.01, err_msg=label)
        fb = fuel_burn_heat_release(PHI, p, AJM, charge=CHARGE, **kw)  # type: ignore[arg-type]
        peak = np.max(fb.hrr_j_per_deg, axis=-1)
        np.testing.assert_allclose(peak, t["peak"], rtol=0.05, err_msg=label)
    # the IMEP function is independent of the synth's (trapezoid in angle vs in volume)
    assert float(imep_bar(PHI, bench_cycle["sim"].pressure_pa, AJM)) == pytest.approx(
        t["imep_bar"], rel=1e-4
    )


def test_round_trip_rate_matches_injected_rate_pointwise(bench_cycle: dict) -> None:
    cfg = bench_cycle["config"]
    sim = bench_cycle["sim"]
    r = heat_release(
        PHI, sim.pressure_pa, AJM, speed_rpm=OP["speed_rpm"],
        config=dataclasses.replace(cfg, filter_kind="none"),
        motored_pressure_pa=bench_cycle["p_mot"],
    )  # fmt: skip
    i0, i1 = window_indices(PHI, cfg.ivc_deg, cfg.evo_deg)
    w = slice(i0 + 2, i1 - 1)
    q = bench_cycle["q"]
    # noise-free and unfiltered, the inversion is exact up to the discretisation
    assert np.max(np.abs(r.gross_hrr_j_per_deg[w] - q[w])) < 0.01 * q.max()
    assert r.cumulative_gross_hr_j[i1] == pytest.approx(TOTAL_HEAT_J, rel=3e-3)
    # wall loss: the net heat is the gross minus the Woschni loss of the forward model
    wall_fwd = np.zeros_like(q)
    wall_fwd[sim.ivc_index : sim.evo_index + 1] = sim.closed.wall_heat_j_per_deg
    np.testing.assert_allclose(
        r.wall_heat_j_per_deg[w], wall_fwd[w], atol=0.01 * np.abs(wall_fwd).max()
    )


def test_motored_cycle_net_heat_is_only_the_wall_loss(bench_cycle: dict) -> None:
    gx, cfg = bench_cycle["gx"], bench_cycle["config"]
    sim = cm.simulate_full_cycle_pressure_pa(AJM, 1690.0, gx, np.zeros_like(PHI))
    r = heat_release(PHI, sim.pressure_pa, AJM, speed_rpm=1690.0, config=cfg)
    _, i1 = window_indices(PHI, cfg.ivc_deg, cfg.evo_deg)
    wall_loss = np.trapezoid(sim.closed.wall_heat_j_per_deg, dx=0.1)
    assert wall_loss > 5.0  # J: the motored cycle does lose heat
    assert r.cumulative_net_hr_j[i1] == pytest.approx(-wall_loss, rel=0.03)
    assert abs(r.cumulative_gross_hr_j[i1]) < 0.03 * wall_loss


# --------------------------------------------------------------------------- Fig. 10
def test_figure_10_png_per_op_with_fuels_and_motored(bench_cycle: dict) -> None:
    import polars as pl

    from pipelines.report.figure_style import STYLE
    from pipelines.report.figures_combustion import (
        fig10_frame,
        plot_figure_10,
        plot_pressure_and_hrr,
    )

    cfg = bench_cycle["config"]
    sim = bench_cycle["sim"]
    motored = cm.simulate_full_cycle_pressure_pa(AJM, 1690.0, bench_cycle["gx"], np.zeros_like(PHI))
    parts = []
    for fuel, p in (("DF100", sim.pressure_pa), ("DF80", sim.pressure_pa * 0.98),
                    (None, motored.pressure_pa)):  # fmt: skip
        r = heat_release(PHI, p, AJM, speed_rpm=1690.0, config=cfg)
        parts.append(fig10_frame("p5", fuel, PHI, p / 1e5, r.net_hrr_j_per_deg))
    frame = pl.concat(parts)
    png = plot_pressure_and_hrr(frame, "p5")
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    width = int.from_bytes(png[16:20], "big")
    height = int.from_bytes(png[20:24], "big")
    assert (width, height) == (
        round(STYLE["figsize_in"][0] * STYLE["dpi"]),
        round(STYLE["figsize_in"][1] * 1.5 * STYLE["dpi"]),
    )
    # with the fuel burn's rate: the gross curves are drawn too (a different picture)
    gross = pl.concat([
        fig10_frame("p5", "DF100", PHI, sim.pressure_pa / 1e5, r.net_hrr_j_per_deg,
                    1.2 * r.net_hrr_j_per_deg),
        fig10_frame("p5", None, PHI, motored.pressure_pa / 1e5, r.net_hrr_j_per_deg),
    ], how="diagonal_relaxed")  # fmt: skip
    png_gross = plot_pressure_and_hrr(gross, "p5")
    png_net = plot_pressure_and_hrr(gross.drop("fuel_burn_hrr_j_per_deg"), "p5")
    assert png_gross[:8] == b"\x89PNG\r\n\x1a\n" and png_gross != png_net
    both = plot_figure_10(pl.concat([frame, frame.with_columns(pl.lit("p10").alias("op"))]))
    assert list(both) == ["p5", "p10"]
    with pytest.raises(ValueError, match="no rows"):
        plot_pressure_and_hrr(frame, "p7")
    with pytest.raises(ValueError, match="missing"):
        plot_pressure_and_hrr(frame.drop("pressure_bar"), "p5")
