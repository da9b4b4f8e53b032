"""Each plausibility gate of pipelines.bench.plausibility trips on implausible data with its rule,
names the value and the allowed range, and lets plausible data through."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipelines.bench import plausibility as pb
from pipelines.core.errors import BenchDataError
from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)
VD_TOTAL = AJM.displacement_m3 * 4
P_MAN = 1.0
CRANK = np.arange(-360.0, 360.0, 0.5)


def cycle_bar(fired: bool, geometry: CylinderGeometry = AJM, n: float = 1.33) -> np.ndarray:
    """Polytropic compression and expansion about firing TDC, manifold pressure outside the
    closed part; fired: heat added after TDC (the pressure 1.6 x the motored one once burnt)."""
    v = cylinder_volume_m3(geometry, CRANK)
    p = P_MAN * (float(cylinder_volume_m3(geometry, -180.0)) / v) ** n
    p[np.abs(CRANK) > 180.0] = P_MAN
    if fired:  # heat added from ~0 to ~25 deg: the expansion stays above the compression
        p *= 1.0 + 0.6 * 0.5 * (1.0 + np.tanh((CRANK - 10.0) / 8.0)) * (np.abs(CRANK) <= 180)
    return p


def rule_of(call, *args, **kw) -> BenchDataError:
    with pytest.raises(BenchDataError) as err:
        call(*args, **kw)
    assert "outside" in str(err.value)
    return err.value


def pegged(p: np.ndarray, mode: str = "fired", geometry: CylinderGeometry = AJM) -> None:
    pb.check_pegged_cycle(
        Path("pressure.tdms"), CRANK, p, geometry, mode=mode, intake_manifold_pressure_bar=P_MAN
    )


# ----------------------------------------------------------------------------- engine


def test_engine_geometry_of_real_engines_passes() -> None:
    pb.check_engine_geometry("c.toml", 4, 79.5, 95.5, 144.0, 18.0)  # VW AJM
    pb.check_engine_geometry("c.toml", 1, 86.0, 75.0, 118.0, 21.2)  # Yanmar L100V
    pb.check_engine_geometry("c.toml", 1, 112.0, 128.0, 231.0, 16.3)  # research diesel


@pytest.mark.parametrize(
    "args",
    [
        (10**20, 79.5, 95.5, 144.0, 18.0),
        (4, 79.5, 95.5, 144.0, 1.05),
        (4, 79.5, 95.5, 144.0, 45.0),
        (4, 0.0795, 95.5, 144.0, 18.0),
        (4, 79.5, 0.0955, 144.0, 18.0),
        (4, 79.5, 95.5, 1440.0, 18.0),
    ],
)
def test_implausible_engine_is_refused(args: tuple) -> None:
    assert rule_of(pb.check_engine_geometry, "c.toml", *args).rule == "implausible-engine"


# ----------------------------------------------------------------------------- set points

GOOD_SET_POINT = {
    "speed_rpm": 1315.0,
    "torque_nm": 22.0,
    "intake_manifold_pressure_bar": 1.01,
    "intake_air_temperature_c": 23.0,
    "ambient_pressure_bar": 1.015,
}


def test_plausible_set_points_pass() -> None:
    pb.check_set_points("m.toml", mode="fired", total_displacement_m3=VD_TOTAL, **GOOD_SET_POINT)
    motored = {**GOOD_SET_POINT, "torque_nm": 0.0}
    pb.check_set_points("m.toml", mode="motored", total_displacement_m3=VD_TOTAL, **motored)
    idle = {**GOOD_SET_POINT, "speed_rpm": 800.0, "torque_nm": 0.0}
    pb.check_set_points("m.toml", mode="fired", total_displacement_m3=VD_TOTAL, **idle)


@pytest.mark.parametrize(
    ("mode", "key", "value"),
    [
        ("fired", "speed_rpm", 99_999.0),
        ("fired", "speed_rpm", 1e308),
        ("fired", "speed_rpm", float("inf")),
        ("fired", "torque_nm", -20.0),
        ("fired", "torque_nm", 2000.0),
        ("motored", "torque_nm", 71.0),
        ("fired", "intake_manifold_pressure_bar", 100.0),
        ("fired", "intake_manifold_pressure_bar", 0.05),
        ("fired", "intake_air_temperature_c", 5000.0),
        ("fired", "ambient_pressure_bar", 101.3),
    ],
)
def test_implausible_set_point_is_refused(mode: str, key: str, value: float) -> None:
    sp = {**GOOD_SET_POINT, key: value}
    err = rule_of(pb.check_set_points, "m.toml", mode=mode, total_displacement_m3=VD_TOTAL, **sp)
    assert err.rule == "implausible-set-point" and key in str(err)


CELL = (1200.0, 1500.0, 0.0, 40.0)


def test_set_point_near_its_op_passes() -> None:
    for speed, torque in ((1315.0, 22.0), (2100.0, 120.0), (600.0, 0.0)):
        pb.check_operating_point_set_point(
            "m.toml", "p1", mode="fired", speed_rpm=speed, torque_nm=torque, cell=CELL
        )
    pb.check_operating_point_set_point(  # motored: speed only
        "m.toml", "p1", mode="motored", speed_rpm=1315.0, torque_nm=-500.0, cell=CELL
    )


@pytest.mark.parametrize(("speed", "torque"), [(2280.0, 22.0), (1315.0, 145.0), (400.0, 22.0)])
def test_set_point_far_from_its_op_is_refused(speed: float, torque: float) -> None:
    err = rule_of(
        pb.check_operating_point_set_point,
        "m.toml",
        "p1",
        mode="fired",
        speed_rpm=speed,
        torque_nm=torque,
        cell=CELL,
    )
    assert err.rule == "op-set-point-mismatch" and "'p1'" in str(err)


def test_encoder_speed_gate() -> None:
    pb.check_encoder_speed_rpm("p.tdms", 1320.0, 1315.0)
    for measured in (1400.0, 657.5, 2630.0):
        assert rule_of(pb.check_encoder_speed_rpm, "p.tdms", measured, 1315.0).rule == (
            "speed-mismatch"
        )


# ----------------------------------------------------------------------------- pressure trace


def test_plausible_cycles_pass() -> None:
    pegged(cycle_bar(fired=True))
    pegged(cycle_bar(fired=False), mode="motored")
    pegged(cycle_bar(fired=False, n=1.27), mode="motored")  # heavy heat loss
    pegged(cycle_bar(fired=False, n=1.39), mode="motored")


@pytest.mark.parametrize(
    ("name", "transform"),
    [
        ("Pa", lambda p: p * 1e5),
        ("psi", lambda p: p * 14.5038),
        ("ADC counts", lambda p: np.round(p / 0.05) + 2048.0),
        ("inverted", lambda p: 2 * P_MAN - p),
    ],
)
def test_pressure_in_the_wrong_unit_or_sign_is_refused(name: str, transform) -> None:
    assert rule_of(pegged, transform(cycle_bar(fired=True))).rule == "implausible-pressure"


def test_no_compression_rise_is_refused() -> None:
    p = cycle_bar(fired=True)
    flat = np.where(CRANK < -10.0, P_MAN + 0.5, p)  # no compression before TDC
    assert rule_of(pegged, flat).rule == "no-compression-rise"
    mirrored = np.interp(-CRANK, CRANK, p, period=720.0)  # time-reversed: expansion first
    late = np.roll(mirrored, int(60 / 0.5))  # and referenced to the wrong angle
    assert rule_of(pegged, late).rule == "no-compression-rise"


def test_motored_peak_against_the_polytropic_estimate() -> None:
    p = cycle_bar(fired=False)
    assert rule_of(pegged, P_MAN + 2.5 * (p - P_MAN), mode="motored").rule == (
        "implausible-motored-peak"
    )
    # a fired capture labelled motored with an extreme peak
    assert rule_of(pegged, 2.0 * cycle_bar(fired=True), mode="motored").rule == (
        "implausible-motored-peak"
    )
    # a compression ratio declared 25 for an engine of 12: the peak is far too low
    cr12 = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 12.0)
    cr25 = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 25.0)
    pegged(cycle_bar(fired=False, geometry=cr12), mode="motored", geometry=cr12)
    assert rule_of(
        pegged, 0.5 * cycle_bar(fired=False, geometry=cr12), mode="motored", geometry=cr25
    ).rule in {"implausible-motored-peak", "no-compression-rise"}


def test_motored_capture_gate() -> None:
    kw = dict(
        geometry=AJM, intake_manifold_pressure_bar=P_MAN, measured_rpm=1315.0, set_point_rpm=1315.0
    )
    pb.check_motored_capture("m.tdms", peak_bar=45.0, before_bar=14.0, after_bar=13.0, **kw)
    err = rule_of(
        pb.check_motored_capture, "m.tdms", peak_bar=55.0, before_bar=14.0, after_bar=26.0, **kw
    )
    assert err.rule == "implausible-heat-release"
    err = rule_of(
        pb.check_motored_capture, "m.tdms", peak_bar=4.5e6, before_bar=1.4e6, after_bar=1.3e6, **kw
    )
    assert err.rule == "implausible-motored-peak"
    slow = {**kw, "measured_rpm": 1000.0}
    err = rule_of(
        pb.check_motored_capture, "m.tdms", peak_bar=45.0, before_bar=14.0, after_bar=13.0, **slow
    )
    assert err.rule == "speed-mismatch"


# ----------------------------------------------------------------------------- IMEP and heat


P1 = {"speed_rpm": 1391.0, "stroke_m": AJM.stroke_m, "pmax_bar": 56.9}
"""p1 of the synthetic bench: S_p 4.43 m/s, Chen-Flynn FMEP 1.10 bar, ceiling 2.70 bar."""


def test_fmep_gate() -> None:
    pb.check_fmep_bar("p.tdms", 2.74, 1.64, **P1)  # p1 of the synthetic bench, FMEP 1.1 bar
    pb.check_fmep_bar("p.tdms", 11.2, 9.6, speed_rpm=3000.0, stroke_m=AJM.stroke_m, pmax_bar=140.0)
    for imep, bmep in ((249_166.0, 1.46), (0.5, 1.46), (10.0, 1.46)):
        assert rule_of(pb.check_fmep_bar, "p.tdms", imep, bmep, **P1).rule == "implausible-imep"


def test_fmep_ceiling_rises_with_speed_as_the_chen_flynn_friction() -> None:
    lo, hi = pb.fmep_bar_range(4.43, 56.9)
    assert lo == -0.2 and hi == pytest.approx(2.70, abs=0.01)
    # Heywood's automotive diesels: ~1 bar at 1,000 rpm to ~2.5 bar at 4,000 rpm, all below it
    for rpm, fmep in ((1000.0, 1.0), (2500.0, 1.8), (4000.0, 2.5)):
        sp = 2 * AJM.stroke_m * rpm / 60
        assert pb.fmep_bar_range(sp, 60.0)[1] > fmep + 1.0
    highs = [pb.fmep_bar_range(2 * AJM.stroke_m * n / 60, 80.0)[1] for n in (1000, 2500, 4000)]
    assert highs == sorted(highs) and highs[-1] > 4.0  # the old flat 4 bar, now at 4,000 rpm
    # FMEP 3.2 bar: accepted at 4,000 rpm, refused at 1,600 rpm (a higher load's capture)
    fast = {"speed_rpm": 4000.0, "stroke_m": AJM.stroke_m, "pmax_bar": 90.0}
    pb.check_fmep_bar("p.tdms", 9.0, 5.8, **fast)
    slow = {**fast, "speed_rpm": 1600.0}
    err = rule_of(pb.check_fmep_bar, "p.tdms", 9.0, 5.8, **slow)
    assert err.rule == "implausible-imep" and "1600 rpm" in err.detail


def test_zero_torque_fired_gate() -> None:
    kw = {"mode": "fired", "planned_torque_nm": 58.4}
    pb.check_zero_torque_fired("m.toml", "p5", torque_nm=58.4, **kw)
    pb.check_zero_torque_fired("m.toml", "idle", mode="fired", torque_nm=0.0, planned_torque_nm=2.0)
    pb.check_zero_torque_fired(
        "m.toml", "p5", mode="motored", torque_nm=0.0, planned_torque_nm=58.4
    )
    pb.check_zero_torque_fired("m.toml", "p5", torque_nm=1.0, **kw)  # low, but recorded
    for zero in (0.0, 0.2, -0.3):
        err = rule_of(pb.check_zero_torque_fired, "m.toml", "p5", torque_nm=zero, **kw)
        assert err.rule == "zero-torque-fired" and "'p5'" in err.detail


def test_energy_balance_gate() -> None:
    for ok in (82.3, 60.0, 104.0, float("nan")):  # the synthetic bench, Yanmar-like, +4 %
        pb.check_apparent_combustion_efficiency_pct(
            "p.tdms", ok, heat_released_j=ok * 5.15, fuel_energy_j=515.0
        )
    for bad in (150.5, 112.0, 45.0, 0.0, float("inf")):
        err = rule_of(
            pb.check_apparent_combustion_efficiency_pct,
            "p.tdms",
            bad,
            heat_released_j=bad * 5.15,
            fuel_energy_j=515.0,
        )
        assert err.rule == "energy-balance" and "[50, 110] %" in err.detail
    pb.check_apparent_combustion_efficiency_pct(  # a stated band
        "p.tdms", 115.0, heat_released_j=592.0, fuel_energy_j=515.0, band_pct=(40.0, 120.0)
    )


def test_heat_release_gate() -> None:
    pb.check_heat_release_j("p.tdms", mode="fired", heat_released_j=240.0, compression_work_j=231.0)
    pb.check_heat_release_j("p.tdms", mode="motored", heat_released_j=0.6, compression_work_j=223.0)
    for mode, heat in (("fired", 5.0), ("motored", 240.0), ("motored", -240.0)):
        err = rule_of(
            pb.check_heat_release_j,
            "p.tdms",
            mode=mode,
            heat_released_j=heat,
            compression_work_j=231.0,
        )
        assert err.rule == "implausible-heat-release"


def test_fired_crank_angle_capture_labelled_motored_never_sets_tdc(tmp_path: Path) -> None:
    """ca_tdc_shift_from_motored runs the motored-capture gate: a fired capture under a motored
    measurement is refused before its peak becomes the campaign's TDC shift."""
    from signals import write_campaign, write_measurement_toml

    from pipelines.bench.contract import read_campaign, read_measurement
    from pipelines.bench.readers import CrankAngleCapture
    from pipelines.bench.tdc import ca_tdc_shift_from_motored

    cdir = write_campaign(tmp_path / "landing" / "c1", index_to_tdc_deg=None, loss_angle_deg=0.7)
    mdir = write_measurement_toml(cdir / "m1", mode="motored", speed_rpm=1315.0, manifold_bar=1.0)
    (mdir / "pressure_ca.csv").write_bytes(b"x")
    campaign = read_campaign(cdir)
    m = read_measurement(mdir, campaign, require_logs=False)
    motored = np.tile(cycle_bar(fired=False), (5, 1)) - 0.7
    est = ca_tdc_shift_from_motored(CrankAngleCapture(Path("m.csv"), CRANK, motored), m, campaign)
    assert abs(est.index_to_tdc_deg) < 1.0
    fired = np.tile(cycle_bar(fired=True), (5, 1)) - 0.7
    with pytest.raises(BenchDataError) as err:
        ca_tdc_shift_from_motored(CrankAngleCapture(Path("f.csv"), CRANK, fired), m, campaign)
    assert err.value.rule == "implausible-heat-release"


def test_motored_polytropic_exponent_gate() -> None:
    """The declared geometry against the motored compression: a polytrope of n = 1.33 fits back
    to 1.33 with the geometry it was made with; declared with a compression ratio of 13 or 28 the
    fit leaves [1.20, 1.45] (the peak estimate p_man CR^n accepts CR 14 to 30 for this capture)."""
    p = cycle_bar(fired=False)
    assert pb.motored_polytropic_exponent(CRANK, p, AJM) == pytest.approx(1.33, abs=1e-6)
    pb.check_motored_exponent("m.tdms", CRANK, p, AJM)
    pb.check_motored_exponent("m.tdms", CRANK, cycle_bar(False, n=1.25), AJM)
    pb.check_motored_exponent("m.tdms", CRANK, cycle_bar(False, n=1.40), AJM)
    for cr in (13.0, 28.0):
        wrong = CylinderGeometry.from_mm(79.5, 95.5, 144.0, cr)
        err = rule_of(pb.check_motored_exponent, "m.tdms", CRANK, p, wrong)
        assert err.rule == "implausible-polytropic-exponent"
        assert f"compression_ratio {cr:g}" in err.detail
    # through the pegged-cycle gate of a motored capture; a fired one is not judged
    wrong = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 28.0)
    assert rule_of(pegged, p, "motored", wrong).rule == "implausible-polytropic-exponent"
    pegged(cycle_bar(fired=True), "fired", wrong)
    assert np.isnan(pb.motored_polytropic_exponent(CRANK, p, AJM, window_deg=(-60.0, -59.8)))
