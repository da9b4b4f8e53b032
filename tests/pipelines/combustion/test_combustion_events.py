"""Combustion events (pipelines.combustion.events): the first event's start (``soc_deg``), the main
combustion's (``soc_main_deg``), the number of events and their heats, against truths the
analysis does not share:

- the two independent forward models of tests/pipelines/combustion/forward_models.py with a
  single Wiebe and with a pilot (8, 9.5 and 12 % of the fuel, 9.5 deg before the main): the burn
  angles, the heat, the gross IMEP (the forward model's own p dV) and both SOCs; with a pressure
  drift before SOC: the burn angles' baseline at SOC;
- hand-made rates whose events are known by construction;
- a synthesized injector current with a pilot and a main pulse: the ignition delays of each;
- the measured Yanmar L100V trace with DME fumigated into the intake
  (``../shared/data/external``), TDC from its motored recording's peak: an early event (the
  DME's low-temperature heat release) before -12 deg and the main combustion from 0 to +3 deg.
"""

from __future__ import annotations

import numpy as np
import pytest
from shared_data import SHARED_DATA

from pipelines.combustion.events import EVENT_HEAT_COLUMNS, combustion_events_deg
from pipelines.combustion.heat_release import HeatReleaseConfig, fuel_burn_heat_release
from pipelines.combustion.injection import ignition_delay, injection_timing
from pipelines.combustion.metrics import (
    burn_points_deg,
    cycle_metrics,
    soc_from_rate_threshold_deg,
)
from pipelines.core.fuels import DIESEL, blend_properties, fuel_properties
from pipelines.core.gas_properties import charge_properties, measurement_charge
from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3
from pipelines.core.thermodynamics import R_AIR_J_PER_KGK
from tests.pipelines.combustion import forward_models as fm

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)
WALL = {"justi-hohenberg": "hohenberg", "shomate-woschni": "woschni"}
GRID = [(1.3, 1000.0), (2.5, 2500.0), (4.0, 4000.0)]


def _forward_metrics(c: fm.Case, *, noise_bar: float = 0.0, cycles: int = 1) -> tuple:
    run = fm.simulate(AJM, c)
    i = int(np.searchsorted(run.crank_deg, -140.0))
    cfg = HeatReleaseConfig(wall_heat=WALL[c.model], ivc_temperature_k=float(run.temperature_k[i]))
    rng = np.random.default_rng(7)
    p = run.pressure_pa + noise_bar * 1e5 * rng.standard_normal((cycles, run.crank_deg.size))
    kw = {
        "speed_rpm": c.speed_rpm, "config": cfg, "motored_pressure_pa": run.motored_pressure_pa,
        "charge": charge_properties(c.air_ratio, c.h_to_c, 0.0, c.residual_fraction),
    }  # fmt: skip
    return run, cycle_metrics(run.crank_deg, p, AJM, **kw), kw


def _gross_imep_truth_bar(run: fm.Run) -> float:
    """The forward model's own gross work, the trapezoid of p dV over its samples."""
    v = cylinder_volume_m3(AJM, run.crank_deg)
    return float(np.trapezoid(run.pressure_pa, v)) / AJM.displacement_m3 / 1e5


@pytest.mark.parametrize("pilot", [0.0, 0.08, 0.095, 0.12])
@pytest.mark.parametrize("model", list(WALL))
@pytest.mark.parametrize(("lam", "rpm"), GRID)
def test_events_burn_angles_heat_and_imep_meet_the_goals(
    model: str, lam: float, rpm: float, pilot: float
) -> None:
    c = fm.Case(model, lam, rpm, pilot_fraction=pilot)
    run, m, _ = _forward_metrics(c)
    err = [float(m[f"ca{k}_deg"][0]) - c.truth_deg(k / 100) for k in (10, 50, 90)]
    assert abs(err[0]) < 1.0 and abs(err[1]) < 0.5 and abs(err[2]) < 1.5, err
    assert float(m["total_hr_j"][0]) == pytest.approx(run.burned_heat_j, rel=0.03)
    assert float(m["imep_gross_bar"][0]) == pytest.approx(_gross_imep_truth_bar(run), rel=0.005)
    # both SOCs within -0.5/+1.5 deg of their truths: the pilot's (or the only) start, the main's
    assert -0.5 <= float(m["soc_deg"][0]) - c.first_start_deg <= 1.5
    assert -0.5 <= float(m["soc_main_deg"][0]) - c.start_deg <= 1.5
    assert float(m["n_combustion_events"][0]) == (2.0 if pilot else 1.0)
    heats = np.array([float(m[k][0]) for k in EVENT_HEAT_COLUMNS])
    assert heats.sum() == pytest.approx(float(m["total_hr_j"][0]), rel=1e-9)
    # the first event's heat is the pilot's share of the fuel (its truth, f_p Q_total)
    first_truth = (pilot or 1.0) * run.burned_heat_j
    assert heats[0] == pytest.approx(first_truth, rel=0.05)


@pytest.mark.parametrize("model", list(WALL))
def test_events_per_cycle_with_sensor_noise(model: str) -> None:
    """0.03 bar of noise on every sample (the bench's): every cycle finds the pilot and the
    main combustion within the goals, and the events of the numpy fuel burn give the kernel's."""
    c = fm.Case(model, 2.0, 2000.0, pilot_fraction=0.10)
    run, m, kw = _forward_metrics(c, noise_bar=0.03, cycles=12)
    assert np.all(m["n_combustion_events"] == 2.0), m["n_combustion_events"]
    d_first = m["soc_deg"] - c.first_start_deg
    d_main = m["soc_main_deg"] - c.start_deg
    assert np.all((d_first >= -0.5) & (d_first <= 1.5)), d_first
    assert np.all((d_main >= -0.5) & (d_main <= 1.5)), d_main
    p = run.pressure_pa + 0.03e5 * np.random.default_rng(7).standard_normal(run.crank_deg.size)
    fb = fuel_burn_heat_release(run.crank_deg, p, AJM, **kw)
    ref = combustion_events_deg(
        run.crank_deg, fb.hrr_j_per_deg, fb.cumulative_j, fraction=0.02, search_start_deg=-50.0
    )
    ker = cycle_metrics(run.crank_deg, p, AJM, **kw)
    for col in ("soc_deg", "soc_main_deg", "n_combustion_events", *EVENT_HEAT_COLUMNS):
        assert float(ker[col]) == pytest.approx(float(ref[col]), rel=1e-8, abs=1e-6), col


@pytest.mark.parametrize("model", list(WALL))
def test_burn_angles_baseline_at_soc_takes_out_a_pre_soc_drift(model: str) -> None:
    """A pilot of 9.5 % of the fuel (the truth's 10 % early in the main burn, 2 deg per
    %-point of the burned fraction there) and a pressure gain drifting by 2 % from -60 deg to
    1 deg before the pilot (a heat release below the 2 % SOC threshold, 0.5-0.7 % of the heat
    between the cumulative's minimum and SOC): with the burned fraction's baseline at SOC, CA10
    stays within 1.0 deg of the truth; the old baseline, the cumulative's minimum, keeps the
    drift's heat and puts CA10 on the pilot, more than 3 deg early."""
    c = fm.Case(model, 2.0, 2000.0, pilot_fraction=0.095)
    run = fm.simulate(AJM, c)
    phi = run.crank_deg
    drift = 0.02 * np.clip((phi + 60.0) / (c.first_start_deg - 1.0 + 60.0), 0.0, 1.0)
    p = run.pressure_pa * (1.0 + drift)
    _, _, kw = _forward_metrics(c)
    m = cycle_metrics(phi, p, AJM, **kw)
    truth = c.truth_deg(0.1)
    assert abs(float(m["ca10_deg"]) - truth) < 1.0, float(m["ca10_deg"]) - truth
    assert abs(float(m["ca50_deg"]) - c.truth_deg(0.5)) < 0.5
    fb = fuel_burn_heat_release(phi, p, AJM, **kw)
    _, _, ca_min, _ = burn_points_deg(phi, fb.cumulative_j, search_start_deg=-50.0)
    assert float(ca_min[0]) - truth < -3.0, float(ca_min[0]) - truth
    _, _, ca_soc, _ = burn_points_deg(
        phi, fb.cumulative_j, search_start_deg=-50.0, baseline_deg=m["soc_deg"]
    )
    assert float(ca_soc[0]) == pytest.approx(float(m["ca10_deg"]), abs=0.05)


def test_without_the_events_the_pilot_would_be_skipped() -> None:
    """The rule before events (the last upward crossing of 2 % of the peak before the peak):
    on an 8 % pilot it lands about 10 deg late, the measured failure the events fix."""
    c = fm.Case("shomate-woschni", 2.0, 2000.0, pilot_fraction=0.08)
    run, m, kw = _forward_metrics(c)
    fb = fuel_burn_heat_release(run.crank_deg, run.pressure_pa, AJM, **kw)
    old = soc_from_rate_threshold_deg(
        run.crank_deg, fb.hrr_j_per_deg, fb.cumulative_j, fraction=0.02, search_start_deg=-50.0
    )
    assert float(old) - c.first_start_deg > 8.0
    assert abs(float(m["soc_deg"][0]) - c.first_start_deg) < 1.0


# --------------------------------------------------------------------------- hand-made rates
PHI = np.round(np.arange(-140.0, 130.0 + 1e-9, 0.2), 10)


def _lobe(phi: np.ndarray, start: float, width: float, heat: float) -> np.ndarray:
    """A sin^2 lobe of ``heat`` J over ``width`` deg from ``start``."""
    z = np.clip((phi - start) / width, 0.0, 1.0)
    return 2.0 * heat / width * np.sin(np.pi * z) ** 2


def _events(q: np.ndarray) -> dict[str, float]:
    cum = np.concatenate([[0.0], np.cumsum(0.5 * 0.2 * (q[1:] + q[:-1]))])
    ev = combustion_events_deg(PHI, q, cum, fraction=0.02, search_start_deg=-50.0)
    return {k: float(v) for k, v in ev.items()}


def test_three_events_their_starts_and_heats() -> None:
    q = (
        _lobe(PHI, -30.0, 6.0, 20.0)
        + _lobe(PHI, -15.0, 6.0, 40.0)
        + _lobe(PHI, -2.0, 40.0, 600.0)
        + _lobe(PHI, 45.0, 8.0, 30.0)
    )
    ev = _events(q)
    assert ev["n_combustion_events"] == 3.0  # the lobe after the main one counts with it
    # a sin^2 lobe of peak P reaches 2 % of the largest peak Q after asin(sqrt(0.02 Q/P))/pi
    # of its width
    q_pk = 2.0 * 600.0 / 40.0
    lead = 6.0 * np.arcsin(np.sqrt(0.02 * q_pk / (2.0 * 20.0 / 6.0))) / np.pi
    assert ev["soc_deg"] == pytest.approx(-30.0 + lead, abs=0.02)
    # the main lobe rises from a valley of zero: 2 % of its own peak
    assert ev["soc_main_deg"] == pytest.approx(
        -2.0 + 40.0 * np.arcsin(np.sqrt(0.02)) / np.pi, abs=0.02
    )
    assert ev["event1_heat_j"] == pytest.approx(20.0, rel=0.01)
    assert ev["event2_heat_j"] == pytest.approx(40.0, rel=0.01)
    assert ev["event3_heat_j"] == pytest.approx(630.0, rel=0.01)  # the main and the late one


def _wiebe_rate(phi: np.ndarray, start: float, duration: float, shape: float) -> np.ndarray:
    """dx/dphi of a Wiebe law (Heywood Eq. 9.23, a = 6.908) [1/deg]."""
    z = np.clip((phi - start) / duration, 0.0, None)
    return 6.908 * (shape + 1.0) * z**shape * np.exp(-6.908 * z ** (shape + 1.0)) / duration


@pytest.mark.parametrize(
    ("premixed", "dur_p", "dur_d"), [(0.28, 7.0, 38.9), (0.18, 7.0, 67.8), (0.10, 8.2, 80.1)]
)
def test_a_premixed_spike_and_its_diffusion_hump_are_one_event(
    premixed: float, dur_p: float, dur_d: float
) -> None:
    """The double Wiebe of a single injection (Miyamoto et al., SAE 850107: premixed shape 2,
    diffusion shape 1, the synthetic bench's spread of fractions and durations): the dip
    between the spike and the hump stays above a third of the lower peak, one event."""
    q = 600.0 * (
        premixed * _wiebe_rate(PHI, -4.0, dur_p, 2.0)
        + (1.0 - premixed) * _wiebe_rate(PHI, -4.0, dur_d, 1.0)
    )
    ev = _events(q)
    assert ev["n_combustion_events"] == 1.0
    assert ev["soc_deg"] == ev["soc_main_deg"]
    assert -4.0 <= ev["soc_deg"] < -3.0


def test_a_lobe_given_back_and_short_noise_are_no_events() -> None:
    """A pressure oscillation (a positive lobe and the same heat negative right after it) and a
    0.6 deg spike before the burn are no events; the burn's start stays where it is."""
    osc = _lobe(PHI, -32.0, 4.0, 10.0) - _lobe(PHI, -28.0, 8.0, 10.0)
    spike = _lobe(PHI, -20.0, 0.6, 1.5)
    burn = _lobe(PHI, -5.0, 40.0, 500.0)
    alone = _events(burn)
    ev = _events(osc + spike + burn)
    assert ev["n_combustion_events"] == 1.0
    assert ev["soc_deg"] == pytest.approx(alone["soc_deg"], abs=1e-9)


def test_nothing_burns_no_event_and_the_fallback() -> None:
    ev = _events(np.zeros_like(PHI) - 0.1)
    assert ev["n_combustion_events"] == 0.0
    assert np.isnan(ev["event1_heat_j"])


# --------------------------------------------------------------------------- ignition delays
def test_ignition_delay_of_the_pilot_and_of_the_main_pulse() -> None:
    """A pilot pulse 1.5 deg long and a main pulse 7 deg long, each 6 deg before its burn starts
    on the forward model (a known ignition delay of 6 deg for both): the delays the analysis
    reports lie within the SOC goals of it."""
    c = fm.Case("justi-hohenberg", 2.0, 2000.0, pilot_fraction=0.10)
    run, m, _ = _forward_metrics(c)
    delay = 6.0
    soi_p, soi_m = c.first_start_deg - delay, c.start_deg - delay
    current = np.interp(
        run.crank_deg,
        [soi_p, soi_p + 0.5, soi_p + 1.5, soi_p + 2.0, soi_m, soi_m + 0.5, soi_m + 7, soi_m + 7.5],
        [0.0, 15.0, 15.0, 0.0, 0.0, 15.0, 15.0, 0.0],
    )  # 10 % of the swing 0.05 deg after each start; the 0.2 deg grid interpolates to 0.1 deg
    inj = injection_timing(run.crank_deg, current, speed_rpm=c.speed_rpm)
    assert float(inj["n_injections"]) == 2.0
    assert float(inj["soi_deg"]) == pytest.approx(soi_p + 0.05, abs=0.1)
    assert float(inj["soi_main_deg"]) == pytest.approx(soi_m + 0.05, abs=0.1)
    d = ignition_delay(
        inj["soi_deg"], m["soc_deg"], speed_rpm=c.speed_rpm,
        soi_main_deg=inj["soi_main_deg"], soc_main_deg=m["soc_main_deg"],
    )  # fmt: skip
    truth = np.array([c.first_start_deg, c.start_deg]) - [inj["soi_deg"], inj["soi_main_deg"]]
    assert -0.5 <= float(d["ignition_delay_deg"][0]) - truth[0] <= 1.5
    assert -0.5 <= float(d["ignition_delay_main_deg"][0]) - truth[1] <= 1.5


# --------------------------------------------------------------------------- measured trace
EXTERNAL = SHARED_DATA / "external"
YANMAR = CylinderGeometry.from_mm(86.0, 75.0, 118.0, 21.2)  # README beside the data
SPEED_RPM = 1799.9
AIR_G_PER_S, DIESEL_G_PER_S, DME_G_PER_S = 5.815, 0.1933, 0.0650


def test_yanmar_dme_trace_has_an_early_event_and_the_main_combustion_after_tdc() -> None:
    fired = np.loadtxt(EXTERNAL / "depcik_yanmarL100V_18Nm_DME18ESR_raw.txt")
    motored = np.loadtxt(EXTERNAL / "depcik_yanmarL100V_motoring_raw.txt")
    phi = fired[:, 0]
    tdc = float(phi[np.argmax(motored[:, 1:].mean(axis=1))])  # the motored peak, recorded angle
    assert tdc == pytest.approx(-2.6, abs=0.01)  # as the README says
    p = np.stack([np.interp(phi + tdc, phi, row, period=720.0) for row in fired[:, 1:].T]) * 1e5
    mean = p.mean(axis=0)
    m_cycle = (AIR_G_PER_S + DME_G_PER_S) * 1e-3 / (SPEED_RPM / 120.0)
    t_ivc = float(np.interp(-122.0, phi, mean)) * float(cylinder_volume_m3(YANMAR, -122.0))
    cfg = HeatReleaseConfig(
        gamma_model="brunt", wall_heat="woschni", ivc_deg=-122.0, evo_deg=144.0,
        ivc_temperature_k=t_ivc / (m_cycle * R_AIR_J_PER_KGK),
    )  # fmt: skip
    dme = fuel_properties("DME")
    blend = blend_properties(DIESEL_G_PER_S, DME_G_PER_S, DIESEL, dme)
    charge, _ = measurement_charge(
        lambda_flow=AIR_G_PER_S / (DIESEL_G_PER_S + DME_G_PER_S) / blend.afr_stoich,
        diesel_g_per_s=DIESEL_G_PER_S, gas_g_per_s=DME_G_PER_S, gas=dme,
    )  # fmt: skip
    m = cycle_metrics(phi, mean, YANMAR, speed_rpm=SPEED_RPM, config=cfg, charge=charge)
    # the low-temperature heat release (fuel burn and net rate), not the main start
    assert float(m["soc_deg"]) < -12.0 and float(m["soc_net_deg"]) < -12.0
    assert 0.0 <= float(m["soc_main_deg"]) <= 3.0
    assert float(m["n_combustion_events"]) == 2.0
    # the early event is a few per cent of the heat (the DME's first stage), the main the rest
    assert 0.01 < float(m["event1_heat_j"]) / float(m["total_hr_j"]) < 0.10
    assert float(m["ca10_deg"]) > float(m["soc_main_deg"])


def test_events_do_not_change_a_single_burn() -> None:
    """Without a pilot the first event is the main one: SOC equals the main SOC."""
    c = fm.Case("shomate-woschni", 1.5, 3000.0)
    _, m, _ = _forward_metrics(c)
    assert float(m["soc_deg"][0]) == float(m["soc_main_deg"][0])
