"""Heat release and combustion metrics on pressure data that nobody on this project generated, and on
a crank-angle data set of our own making for an engine unlike the demo one, end to end through
the readers (``pressure_ca.csv`` -> TDC correction from the motored trace -> metrics).

Real data: ``../shared/data/external/depcik_yanmarL100V_18Nm_DME18ESR_raw.txt`` (C. Depcik,
University of Kansas, github.com/depcik/heat-release; see the README beside it): a Yanmar L100V
single-cylinder DI diesel, 1799.9 rpm, 18.0 N m, diesel + 18 % DME fumigation, 60 measured cycles at
0.2 deg, angle reference as recorded (not TDC-corrected).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from shared_data import SHARED_DATA

from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.contract import read_campaign, read_measurement
from pipelines.bench.crank_angle import pressure_cycles_from_ca_capture
from pipelines.bench.readers import read_pressure_capture
from pipelines.bench.tdc import ca_tdc_shift_from_motored
from pipelines.combustion.heat_release import HeatReleaseConfig
from pipelines.combustion.metrics import (
    analyse_cycles,
    bmep_bar,
    check_burn_order,
    check_fmep_plausible,
    cycle_metrics,
    fmep_bar,
    fuel_energy_per_cycle_j,
    imep_bar,
    imep_from_samples_bar,
)
from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3
from pipelines.core.thermodynamics import R_AIR_J_PER_KGK
from pipelines.synthetic import engine_model as cm

DEPCIK = SHARED_DATA / "external" / "depcik_yanmarL100V_18Nm_DME18ESR_raw.txt"

# Yanmar L100V and the operating point, from the README (Depcik's HR2022.m)
YANMAR = CylinderGeometry.from_mm(86.0, 75.0, 118.0, 21.2)
SPEED_RPM = 1799.9
TORQUE_NM = 18.0
IVC_DEG, EVO_DEG = -122.0, 144.0
AIR_G_PER_S, DIESEL_G_PER_S, DME_G_PER_S = 5.815, 0.1933, 0.0650
# Lower heating values used by the data's authors (depcik/heat-release fuelspecs.m): diesel
# 43.0 MJ/kg; DME 28.882 MJ/kg after Semelsberger et al., J. Power Sources 156 (2006) 497.
LHV_J_PER_KG = {"diesel": 43.0e6, "dme": 28.882e6}
# README: the companion motored trace peaks at -2.6 deg (recorded); the authors' thermodynamic
# loss angle is 0.4 deg, so true TDC lies at recorded -2.6 + 0.4 = -2.2 deg.
TRUE_TDC_AT_RECORDED_DEG = -2.2


@pytest.fixture(scope="module")
def depcik() -> dict:
    data = np.loadtxt(DEPCIK)
    phi, p_bar = data[:, 0], data[:, 1:].T
    assert p_bar.shape == (60, 3600)
    return {"phi": phi, "p_pa": p_bar * 1e5}


def _shift_to_true_tdc(phi: np.ndarray, p_pa: np.ndarray, tdc_at_recorded_deg: float) -> np.ndarray:
    """p_true(phi) = p_recorded(phi + shift), periodic over the 720 deg cycle."""
    return np.stack([np.interp(phi + tdc_at_recorded_deg, phi, row, period=720.0) for row in p_pa])


def _depcik_config(p_pa: np.ndarray, phi: np.ndarray) -> HeatReleaseConfig:
    """Brunt gamma(T) and Woschni, the IVC temperature from the measured air flow: the ideal gas at
    IVC holds the air (and DME) inducted per cycle, T_ivc = p V / (m R)."""
    m_cycle = (AIR_G_PER_S + DME_G_PER_S) * 1e-3 / (SPEED_RPM / 120.0)
    p_ivc = float(np.interp(IVC_DEG, phi, p_pa.mean(axis=0)))
    t_ivc = p_ivc * float(cylinder_volume_m3(YANMAR, IVC_DEG)) / (m_cycle * R_AIR_J_PER_KGK)
    return HeatReleaseConfig(
        gamma_model="brunt", wall_heat="woschni", ivc_deg=IVC_DEG, evo_deg=EVO_DEG,
        ivc_temperature_k=t_ivc,
    )  # fmt: skip


def test_depcik_imep_with_the_recorded_reference(depcik: dict) -> None:
    phi, p = depcik["phi"], depcik["p_pa"]
    mean = p.mean(axis=0)
    # README: net IMEP of the mean cycle ~ 4.77 bar with the recorded angle reference
    on_grid = float(imep_bar(phi, mean, YANMAR))
    assert on_grid == pytest.approx(4.77, abs=0.02)
    # the p dV sum on the raw samples agrees (trapezoid in volume vs analytic dV/dphi)
    assert float(imep_from_samples_bar(phi, mean, YANMAR)) == pytest.approx(on_grid, rel=2e-3)
    # the kernel on every cycle: the mean of the cycles' IMEP is the IMEP of the mean cycle
    m = cycle_metrics(phi, p, YANMAR, speed_rpm=SPEED_RPM, config=HeatReleaseConfig(
        ivc_deg=IVC_DEG, evo_deg=EVO_DEG))  # fmt: skip
    assert float(np.mean(m["imep_net_bar"])) == pytest.approx(on_grid, rel=1e-9)
    # and it is below the measured BMEP: impossible (FMEP < 0), hence the TDC correction
    assert on_grid < float(bmep_bar(TORQUE_NM, YANMAR.displacement_m3))


def test_depcik_tdc_correction_raises_imep_above_bmep(depcik: dict) -> None:
    phi, p = depcik["phi"], depcik["p_pa"]
    bmep = float(bmep_bar(TORQUE_NM, YANMAR.displacement_m3))
    assert bmep == pytest.approx(5.19, abs=0.01)
    imeps = [
        float(imep_bar(phi, _shift_to_true_tdc(phi, p, s).mean(axis=0), YANMAR))
        for s in (0.0, -1.0, TRUE_TDC_AT_RECORDED_DEG)
    ]
    # IMEP rises monotonically as the reference moves to true TDC (about 0.5 bar per degree,
    # docs/method.md §5: "a 1 deg CA error moves IMEP up to ~10 %")
    assert imeps[0] < imeps[1] < imeps[2]
    assert (imeps[2] - imeps[0]) / abs(TRUE_TDC_AT_RECORDED_DEG) == pytest.approx(0.5, abs=0.2)
    fmep = float(fmep_bar(imeps[2], TORQUE_NM, YANMAR.displacement_m3))
    assert imeps[2] > bmep
    assert bool(check_fmep_plausible(fmep)), fmep  # ~0.9 bar for a small single at 1800 rpm


def test_depcik_combustion_metrics_are_plausible(depcik: dict) -> None:
    phi = depcik["phi"]
    p = _shift_to_true_tdc(phi, depcik["p_pa"], TRUE_TDC_AT_RECORDED_DEG)
    cfg = _depcik_config(p, phi)
    # (the metered air and the recorded pressure at IVC imply T_ivc ~ 490 K: the file's absolute
    # level at IVC reads some 0.3-0.5 bar high, or IVC is earlier than -122 deg; the mass is the
    # measured one, so the mean gas temperature follows from it)
    assert cfg.ivc_temperature_k is not None and cfg.ivc_temperature_k > 298.15
    res = analyse_cycles(phi, p, YANMAR, speed_rpm=SPEED_RPM, config=cfg)
    row, per = res.summary_row(), res.per_cycle
    # single injection at 9.6 deg BTDC, light load: combustion phased a little after TDC
    assert 5.0 < row["ca50_deg"] < 20.0
    assert -40.0 < row["soc_deg"] < row["ca10_deg"] < row["ca50_deg"] < row["ca90_deg"] < 60.0
    assert np.all(check_burn_order(per["ca10_deg"], per["ca50_deg"], per["ca90_deg"]))
    # a stable diesel: COV of IMEP of a few per cent at most, LNV close to 1
    assert 0.2 < row["cov_imep_pct"] < 3.0
    assert row["lnv_imep"] > 0.9
    assert 40.0 < row["pmax_bar"] < 90.0 and 0.0 < row["pmax_deg"] < 20.0
    # the filter's effect on the peak is reported: the raw peak is noisier, hence higher
    assert row["peak_hrr_unfiltered_j_per_deg"] > row["peak_hrr_j_per_deg"] > 10.0


def test_depcik_energy_closure_against_the_published_fuel_flows(depcik: dict) -> None:
    phi = depcik["phi"]
    p = _shift_to_true_tdc(phi, depcik["p_pa"], TRUE_TDC_AT_RECORDED_DEG)
    fuel_j = fuel_energy_per_cycle_j(
        {"diesel": DIESEL_G_PER_S, "dme": DME_G_PER_S}, LHV_J_PER_KG, SPEED_RPM, 1
    )
    assert fuel_j == pytest.approx(679.3, abs=0.5)  # 10189 W over 15.0 cycles/s
    res = analyse_cycles(phi, p, YANMAR, speed_rpm=SPEED_RPM, config=_depcik_config(p, phi))
    net = res.mean_cycle["total_hr_net_j"] / fuel_j
    gross = res.mean_cycle["total_gross_hr_j"] / fuel_j
    burn = res.mean_cycle["total_hr_j"] / fuel_j  # the fuel burn (composition-aware, gross)
    # apparent efficiencies: below 1, the gross (wall heat added back) above the net, and the
    # indicated work a fraction of the heat released
    assert 0.55 < net < gross < 1.0, (net, gross)
    assert net < burn < 1.0, (net, burn)
    work_j = res.mean_cycle["imep_net_bar"] * 1e5 * YANMAR.displacement_m3
    assert 0.25 < work_j / fuel_j < 0.45  # indicated efficiency of a small DI diesel


def test_depcik_through_the_readers_crank_angle_path(depcik: dict, tmp_path: Path) -> None:
    """The measured file, as a bench would deliver it (pressure_ca.csv, whitespace-separated),
    through read_pressure_capture, the TDC shift and pegging of pipelines.bench.crank_angle."""
    data = np.loadtxt(DEPCIK)
    camp = _write_campaign(tmp_path, "yanmar-l100v-depcik", YANMAR, cylinders=1, ppr=360)
    header = "crank_deg\t" + "\t".join(f"cycle_{k}" for k in range(1, 61))
    m_dir = _write_measurement(camp, "p1-dme18", "fired", SPEED_RPM, TORQUE_NM, 1.01325, 25.0)
    np.savetxt(m_dir / "pressure_ca.csv", data, fmt="%.6f", delimiter="\t", header=header,
               comments="")  # fmt: skip
    campaign = read_campaign(camp)
    meas = read_measurement(m_dir, campaign, require_logs=False)
    capture = read_pressure_capture(meas, campaign)
    cfg_ca = CrankAngleConfig(resolution_deg=0.2, min_cycles=60)
    cycles = pressure_cycles_from_ca_capture(
        capture, meas, campaign, tdc_shift_deg=TRUE_TDC_AT_RECORDED_DEG, config=cfg_ca
    )
    p = cycles.cycles_bar * 1e5
    res = analyse_cycles(
        cycles.crank_deg, p, YANMAR, speed_rpm=SPEED_RPM, config=_depcik_config(p, cycles.crank_deg)
    )
    direct = float(
        imep_bar(
            phi := depcik["phi"], _shift_to_true_tdc(phi, depcik["p_pa"], -2.2).mean(0), YANMAR
        )
    )
    # pegging adds a constant (no p dV work over a closed cycle): same IMEP as the direct shift
    assert res.mean_cycle["imep_net_bar"] == pytest.approx(direct, rel=2e-3)
    assert 5.0 < res.mean_cycle["ca50_deg"] < 20.0


# --------------------------------------------------------------------------- our own data set
# A single-cylinder research diesel that differs in every parameter from the demo AJM engine
# (79.5 x 95.5 mm, 144 mm rod, r_c 18, 4 cylinders, 0.1 deg, [-360, 360) grid, comma-free):
RESEARCH = CylinderGeometry.from_mm(112.0, 128.0, 231.0, 16.3)
R_SPEED_RPM = 1210.0
R_STEP_DEG = 0.25
R_CYCLES = 40
R_OFFSET_DEG = 1.6  # true firing TDC lies at recorded +1.6 deg (the reference is off by 1.6 deg)
R_GX = cm.GasExchange(
    intake_pressure_pa=1.65e5, exhaust_pressure_pa=1.85e5, intake_temperature_k=318.0,
    ivc_deg=-152.0, evo_deg=121.0, residual_heating_k=18.0,
)  # fmt: skip
R_WALL_K = 480.0
R_HEAT_J = 2350.0
R_WIEBE = cm.DoubleWiebe(-7.5, 0.12, 6.0, 2.5, 62.0, 0.7)


def _write_campaign(
    root: Path, name: str, g: CylinderGeometry, *, cylinders: int, ppr: int,
    loss_angle_deg: float | None = None,
) -> Path:  # fmt: skip
    camp = root / name
    camp.mkdir(parents=True)
    loss = f"loss_angle_deg = {loss_angle_deg}\n" if loss_angle_deg is not None else ""
    (camp / "campaign.toml").write_text(
        f"""[engine]
name = "{name}"
cylinders = {cylinders}
bore_mm = {g.bore_m * 1e3}
stroke_mm = {g.stroke_m * 1e3}
conrod_mm = {g.conrod_m * 1e3}
compression_ratio = {g.compression_ratio}
indicated_cylinder = 1

[encoder]
pulses_per_rev = {ppr}
{loss}
[pressure_sensor]
unit = "bar"
bar_per_volt = 1.0

[fuels.D100]
diesel_energy_share = 1.0
""",
        encoding="utf-8",
    )
    return camp


def _write_measurement(
    camp: Path, name: str, mode: str, speed: float, torque: float, p_int_bar: float, t_c: float
) -> Path:
    m = camp / name
    m.mkdir()
    fuel = 'fuel = "D100"\n' if mode == "fired" else ""
    (m / "measurement.toml").write_text(
        f"""op = "rp1"
{fuel}mode = "{mode}"
speed_rpm = {speed}
torque_nm = {torque}
intake_manifold_pressure_bar = {p_int_bar}
intake_air_temperature_c = {t_c}
ambient_pressure_bar = 0.987
recorded_at = 2026-11-30T09:40:00
""",
        encoding="utf-8",
    )
    return m


def _model_loss_angle_deg(geometry, speed_rpm, gx, wall_k, charge, step_deg=0.01) -> float:  # type: ignore[no-untyped-def]
    """Loss angle of this forward model's noiseless motored trace (Woschni walls at ``wall_k``):
    IVC to -60 at 0.1 deg, then through TDC at ``step_deg``."""
    coarse = np.round(np.arange(gx.ivc_deg, -60.0 + 1e-9, 0.1), 10)
    r0 = cm.simulate_closed_cycle_pressure_pa(
        geometry, coarse, cm.ivc_pressure_pa(geometry, gx), gx.ivc_temperature_k,
        np.zeros_like(coarse), speed_rpm, wall_temperature_k=wall_k, charge=charge,
    )  # fmt: skip
    fine = np.round(np.arange(-60.0, 60.0 + step_deg / 2, step_deg), 10)
    r1 = cm.simulate_closed_cycle_pressure_pa(
        geometry, fine, float(r0.pressure_pa[-1]), float(r0.temperature_k[-1]),
        np.zeros_like(fine), speed_rpm, wall_temperature_k=wall_k, charge=charge,
    )  # fmt: skip
    return cm.thermodynamic_loss_angle_deg(fine, r1.pressure_pa)


@pytest.fixture(scope="module")
def research_set(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Forward model (the charge composition of the analysis's default charge, Woschni) ->
    comma-separated pressure_ca.csv on a -180..540 grid at 0.25 deg with the reference off by
    1.6 deg, sensor offset and noise, fired + motored (air)."""
    from pipelines.combustion.heat_release import default_charge
    from pipelines.core.fuels import DIESEL
    from pipelines.core.gas_properties import DEFAULT_LAMBDA, charge_properties

    motored_charge = charge_properties(DEFAULT_LAMBDA, DIESEL.h_to_c, DIESEL.o_to_c, 0.0)  # air

    rng = np.random.default_rng(4242)
    grid = cm.full_cycle_grid_deg(R_STEP_DEG)
    hrr = np.stack([
        cm.double_wiebe_hrr_j_per_deg(
            grid, dataclasses.replace(R_WIEBE, start_deg=R_WIEBE.start_deg + rng.normal(0, 0.3)),
            R_HEAT_J * (1 + 0.01 * rng.normal()),
        )
        for _ in range(R_CYCLES)
    ])  # fmt: skip
    fired = cm.simulate_full_cycle_pressure_pa(
        RESEARCH, R_SPEED_RPM, R_GX, hrr, step_deg=R_STEP_DEG, wall_temperature_k=R_WALL_K,
        charge=default_charge(),
    )  # fmt: skip
    motored = cm.simulate_full_cycle_pressure_pa(
        RESEARCH, R_SPEED_RPM, R_GX, np.zeros((R_CYCLES, grid.size)), step_deg=R_STEP_DEG,
        wall_temperature_k=R_WALL_K, charge=motored_charge,
    )  # fmt: skip
    recorded = -180.0 + R_STEP_DEG * np.arange(grid.size)  # as the indicating system writes it
    root = tmp_path_factory.mktemp("landing")
    loss = _model_loss_angle_deg(RESEARCH, R_SPEED_RPM, R_GX, R_WALL_K, motored_charge)
    camp = _write_campaign(root, "research-sc-diesel", RESEARCH, cylinders=1, ppr=720,
                           loss_angle_deg=round(loss, 3))  # fmt: skip
    out = {}
    for name, sim, mode, torque in (("rp1-fired", fired, "fired", 96.0),
                                    ("rp1-motored", motored, "motored", 0.0)):  # fmt: skip
        # recorded angle a shows the true angle a - offset (true TDC at recorded +1.6)
        rows = np.stack([
            np.interp(recorded - R_OFFSET_DEG, grid, p, period=720.0) for p in sim.pressure_pa
        ]) / 1e5 - 0.35 + 0.04 * rng.standard_normal((R_CYCLES, grid.size))  # fmt: skip
        m_dir = _write_measurement(camp, name, mode, R_SPEED_RPM, torque, 1.65, 318.0 - 273.15)
        cols = ",".join(f"cycle_{k}" for k in range(1, R_CYCLES + 1))
        np.savetxt(m_dir / "pressure_ca.csv", np.column_stack([recorded, rows.T]), fmt="%.5f",
                   delimiter=",", header="crank_deg," + cols, comments="")  # fmt: skip
        out[mode] = m_dir
    fine = np.arange(-60.0, 160.0, 0.001)
    xb = cm.double_wiebe_burn_fraction(fine, R_WIEBE)
    truth = {f"ca{int(f * 100)}": float(np.interp(f, xb, fine)) for f in (0.1, 0.5, 0.9)}
    truth["imep_bar"] = float(np.mean(
        cm.indicated_mean_effective_pressure_pa(RESEARCH, grid, fired.pressure_pa)
    )) / 1e5  # fmt: skip
    size = sum(f.stat().st_size for f in camp.rglob("*.csv"))
    return {"campaign": camp, "dirs": out, "truth": truth, "loss": loss, "size": size}


def test_own_data_set_end_to_end_through_the_crank_angle_path(research_set: dict) -> None:
    campaign = read_campaign(research_set["campaign"])
    assert campaign.geometry == RESEARCH and campaign.cylinders == 1
    fired = read_measurement(research_set["dirs"]["fired"], campaign, require_logs=False)
    motored = read_measurement(research_set["dirs"]["motored"], campaign)
    cap_f = read_pressure_capture(fired, campaign)
    cap_m = read_pressure_capture(motored, campaign)
    assert cap_f.pressure_bar.shape == (R_CYCLES, round(720 / R_STEP_DEG))
    # TDC from the motored trace: recorded angle of true TDC = +1.6 deg
    tdc = ca_tdc_shift_from_motored(cap_m, motored, campaign)
    assert tdc.index_to_tdc_deg == pytest.approx(R_OFFSET_DEG, abs=0.1)
    cfg_ca = CrankAngleConfig(resolution_deg=R_STEP_DEG, min_cycles=R_CYCLES)
    cycles = pressure_cycles_from_ca_capture(
        cap_f, fired, campaign, tdc_shift_deg=tdc.index_to_tdc_deg, config=cfg_ca
    )
    cfg = HeatReleaseConfig(
        gamma_model="brunt", wall_heat="woschni", wall_temperature_k=R_WALL_K,
        ivc_deg=R_GX.ivc_deg, evo_deg=R_GX.evo_deg, ivc_temperature_k=R_GX.ivc_temperature_k,
        motored_polytropic_n=1.33,
    )  # fmt: skip
    res = analyse_cycles(
        cycles.crank_deg, cycles.cycles_bar * 1e5, RESEARCH, speed_rpm=R_SPEED_RPM, config=cfg
    )
    t, mc = research_set["truth"], res.mean_cycle
    assert mc["ca50_deg"] == pytest.approx(t["ca50"], abs=0.5)
    assert mc["ca10_deg"] == pytest.approx(t["ca10"], abs=1.0)
    assert mc["ca90_deg"] == pytest.approx(t["ca90"], abs=1.0)
    assert mc["imep_net_bar"] == pytest.approx(t["imep_bar"], rel=0.01)
    assert mc["total_hr_j"] == pytest.approx(R_HEAT_J, rel=0.03)
    assert res.statistics["cov_imep_pct"] < 2.0
    # without the correction the analysis is wrong by about the offset
    raw = pressure_cycles_from_ca_capture(cap_f, fired, campaign, tdc_shift_deg=0.0,
                                          config=cfg_ca)  # fmt: skip
    m0 = cycle_metrics(raw.crank_deg, raw.cycles_bar.mean(0) * 1e5, RESEARCH,
                       speed_rpm=R_SPEED_RPM, config=cfg)  # fmt: skip
    assert abs(float(m0["ca50_deg"]) - t["ca50"]) > 0.5
    assert abs(float(m0["imep_net_bar"]) / t["imep_bar"] - 1.0) > 0.03


def test_own_data_set_is_small(research_set: dict) -> None:
    assert research_set["size"] < 2_000_000


def test_depcik_passes_the_cross_checks_inside_a_measurement(depcik: dict) -> None:
    """The measured Yanmar point is not set aside by the cross-checks: its apparent combustion
    efficiency against the published fuel flows (``energy-balance``), its FMEP from IMEP and the
    recorded torque at its speed (``implausible-imep``) and its recorded torque at a loaded OP
    (``zero-torque-fired``)."""
    from pipelines.bench import plausibility as pb

    phi = depcik["phi"]
    p = _shift_to_true_tdc(phi, depcik["p_pa"], TRUE_TDC_AT_RECORDED_DEG)
    fuel_j = fuel_energy_per_cycle_j(
        {"diesel": DIESEL_G_PER_S, "dme": DME_G_PER_S}, LHV_J_PER_KG, SPEED_RPM, 1
    )
    row = analyse_cycles(phi, p, YANMAR, speed_rpm=SPEED_RPM, config=_depcik_config(p, phi))
    heat_j = row.mean_cycle["total_hr_net_j"]
    eta_pct = 100.0 * heat_j / fuel_j
    assert 50.0 < eta_pct < 100.0, eta_pct
    pb.check_apparent_combustion_efficiency_pct(
        DEPCIK, eta_pct, heat_released_j=heat_j, fuel_energy_j=fuel_j
    )
    imep = row.mean_cycle["imep_net_bar"]
    bmep = float(bmep_bar(TORQUE_NM, YANMAR.displacement_m3))
    pb.check_fmep_bar(
        DEPCIK, imep, bmep, speed_rpm=SPEED_RPM, stroke_m=YANMAR.stroke_m,
        pmax_bar=row.mean_cycle["pmax_bar"],
    )  # fmt: skip
    pb.check_zero_torque_fired(
        DEPCIK, "p1", mode="fired", torque_nm=TORQUE_NM, planned_torque_nm=TORQUE_NM
    )
    print(f"Yanmar: eta_app {eta_pct:.1f} %, FMEP {imep - bmep:.2f} bar")


def test_depcik_motoring_passes_the_motored_exponent_gate() -> None:
    """The measured Yanmar motoring capture with its declared geometry (CR 21.2): polytropic
    exponent 1.27 over 60-10 deg before TDC, within [1.20, 1.45]; declared as CR 30, 1.13."""
    from pipelines.bench import plausibility as pb

    data = np.loadtxt(SHARED_DATA / "external" / "depcik_yanmarL100V_motoring_raw.txt")
    phi = data[:, 0] - TRUE_TDC_AT_RECORDED_DEG  # 0 = true TDC
    mean_bar = data[:, 1:].mean(axis=1)
    n = pb.motored_polytropic_exponent(phi, mean_bar, YANMAR)
    assert n == pytest.approx(1.27, abs=0.01)
    pb.check_motored_exponent(DEPCIK, phi, mean_bar, YANMAR)
    pb.check_pegged_cycle(
        DEPCIK, phi, mean_bar, YANMAR, mode="motored", intake_manifold_pressure_bar=1.0
    )
    wrong = dataclasses.replace(YANMAR, compression_ratio=30.0)
    assert pb.motored_polytropic_exponent(phi, mean_bar, wrong) < 1.20
