"""The optional injection channel of the contract: read from every form, carried through the
crank-angle conversion to known SOI/EOI, and its refusals (flat, inverted, out of range,
mismatched crank-angle file). Files without it stay valid (the other reader tests)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl
import pytest
from signals import (
    KnownCapture,
    known_capture,
    write_ca_csv,
    write_campaign,
    write_logs,
    write_measurement_toml,
)

from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.contract import read_campaign, read_measurement
from pipelines.bench.crank_angle import (
    pressure_cycles_from_ca_capture,
    pressure_cycles_from_capture,
)
from pipelines.bench.readers import read_pressure_capture
from pipelines.combustion.injection import injection_timing
from pipelines.core.errors import BenchDataError

SMALL = CrankAngleConfig(min_cycles=4)
# a trapezoid in crank angle: 0 -> 20 A over -12..-11 deg, flat to -4, down to 0 at -2 deg; the
# 10 % level (2 A) is crossed at -11.9 and -2.2 deg
KNOTS_DEG = [-12.0, -11.0, -4.0, -2.0]
SOI_DEG, EOI_DEG = -11.9, -2.2


def current_a(cap: KnownCapture, *, peak: float = 20.0, sign: float = 1.0) -> np.ndarray:
    theta = (cap.psi_deg + 360.0) % 720.0 - 360.0
    return sign * np.interp(theta, KNOTS_DEG, [0.0, peak, peak, 0.0], left=0.0, right=0.0)


@pytest.fixture(scope="module")
def cap() -> KnownCapture:
    return known_capture(n_cycles=6.5)


def _write(mdir: Path, cap: KnownCapture, form: str, injection: np.ndarray | None) -> None:
    t = cap.start_offset_s + np.arange(cap.pressure.size) * cap.sample_interval_s
    cols = {"pressure": cap.pressure, "encoder_a": cap.encoder_a, "encoder_z": cap.encoder_z}
    if injection is not None:
        cols["injection"] = injection
    if form == "tdms":
        from nptdms import ChannelObject, GroupObject, TdmsWriter

        props = {
            "wf_increment": cap.sample_interval_s,
            "wf_start_offset": cap.start_offset_s,
            "wf_samples": cap.pressure.size,
        }
        with TdmsWriter(mdir / "pressure.tdms") as w:
            w.write_segment(
                [GroupObject("capture")]
                + [ChannelObject("capture", k, v, props) for k, v in cols.items()]
            )
    else:
        frame = pl.DataFrame({"time_s": t, **cols})
        frame.write_csv(mdir / "pressure.csv") if form == "csv" else frame.write_parquet(
            mdir / "pressure.parquet"
        )


def _setup(tmp_path: Path, cap: KnownCapture, form: str, injection, *, mode="fired", table=""):
    cdir = write_campaign(tmp_path / "landing" / "c1")
    if table:
        with (cdir / "campaign.toml").open("a") as fh:
            fh.write("\n" + table)
    mdir = write_measurement_toml(cdir / "m1", mode=mode)
    write_logs(mdir)
    _write(mdir, cap, form, injection)
    campaign = read_campaign(cdir)
    return read_measurement(mdir, campaign), campaign


@pytest.mark.parametrize("form", ["tdms", "csv", "parquet"])
def test_time_domain_channel_gives_known_soi_and_eoi(tmp_path: Path, cap: KnownCapture, form):
    m, c = _setup(tmp_path, cap, form, current_a(cap))
    capture = read_pressure_capture(m, c)
    assert capture.injection is not None and capture.injection.shape == capture.pressure_bar.shape
    cycles = pressure_cycles_from_capture(capture, m, c, index_to_tdc_deg=87.3, config=SMALL)
    assert cycles.injection_cycles is not None
    r = injection_timing(cycles.crank_deg, cycles.injection_cycles, speed_rpm=m.speed_rpm)
    # linear between samples 0.11 deg apart and resampled to the 0.1 deg grid: kinks cost little
    np.testing.assert_allclose(r["soi_deg"], SOI_DEG, atol=0.01)
    np.testing.assert_allclose(r["eoi_deg"], EOI_DEG, atol=0.01)
    np.testing.assert_allclose(r["injection_duration_ms"], 9.7 / (6 * 1690.0) * 1e3, rtol=2e-3)


def test_without_the_channel_nothing_changes(tmp_path: Path, cap: KnownCapture) -> None:
    m, c = _setup(tmp_path, cap, "tdms", None)
    capture = read_pressure_capture(m, c)
    assert capture.injection is None
    cycles = pressure_cycles_from_capture(capture, m, c, index_to_tdc_deg=87.3, config=SMALL)
    assert cycles.injection_cycles is None
    assert c.injection_signal == "current" and c.injection_threshold_fraction == 0.10


def test_motored_flat_channel_is_accepted_fired_is_refused(tmp_path: Path, cap) -> None:
    flat = 0.02 * np.sin(np.arange(cap.pressure.size))
    m, c = _setup(tmp_path / "a", cap, "csv", flat, mode="motored")
    assert read_pressure_capture(m, c).injection is not None
    m, c = _setup(tmp_path / "b", cap, "csv", flat)
    with pytest.raises(BenchDataError) as err:
        read_pressure_capture(m, c)
    assert err.value.rule == "flat-channel" and "injection" in str(err.value)


@pytest.mark.parametrize(
    ("kw", "rule"),
    [({"sign": -1.0}, "inverted-channel"), ({"peak": 200.0}, "channel-out-of-range")],
)
def test_inverted_and_out_of_range_channels_are_refused(tmp_path: Path, cap, kw, rule) -> None:
    m, c = _setup(tmp_path, cap, "tdms", current_a(cap, **kw))
    with pytest.raises(BenchDataError) as err:
        read_pressure_capture(m, c)
    assert err.value.rule == rule
    assert Path(err.value.path) == m.pressure_file


def test_needle_lift_table_and_its_range(tmp_path: Path, cap: KnownCapture) -> None:
    lift = current_a(cap, peak=0.25)  # 0.25 mm: a needle lift
    table = '[injection]\nsignal = "needle_lift"\nthreshold_fraction = 0.2\n'
    m, c = _setup(tmp_path / "a", cap, "csv", lift, table=table)
    assert c.injection_signal == "needle_lift" and c.injection_threshold_fraction == 0.2
    assert read_pressure_capture(m, c).injection is not None
    m, c = _setup(tmp_path / "b", cap, "csv", current_a(cap), table=table)  # 20 "mm"
    with pytest.raises(BenchDataError) as err:
        read_pressure_capture(m, c)
    assert err.value.rule == "channel-out-of-range"
    with pytest.raises(BenchDataError) as err:
        _setup(tmp_path / "c", cap, "csv", lift, table='[injection]\nsignal = "voltage"\n')
    assert err.value.rule == "invalid-value"


def test_crank_angle_form_and_its_grid_check(tmp_path: Path) -> None:
    cdir = write_campaign(tmp_path / "landing" / "c1")
    mdir = write_measurement_toml(cdir / "m1")
    write_logs(mdir)
    phi = -360.0 + 0.5 * np.arange(1440)
    from signals import cycle_pressure_bar

    p = np.stack([cycle_pressure_bar(phi) for _ in range(5)])
    write_ca_csv(mdir / "pressure_ca.csv", phi, p)
    inj = np.stack([np.interp(phi, KNOTS_DEG, [0.0, 20.0, 20.0, 0.0]) for _ in range(5)])
    write_ca_csv(mdir / "injection_ca.csv", phi, inj)
    c = read_campaign(cdir)
    m = read_measurement(mdir, c)
    capture = read_pressure_capture(m, c)
    cycles = pressure_cycles_from_ca_capture(capture, m, c, tdc_shift_deg=0.0, config=SMALL)
    r = injection_timing(cycles.crank_deg, cycles.injection_cycles, speed_rpm=m.speed_rpm)
    np.testing.assert_allclose(r["soi_deg"], SOI_DEG, atol=1e-6)
    np.testing.assert_allclose(r["eoi_deg"], EOI_DEG, atol=1e-6)
    write_ca_csv(mdir / "injection_ca.csv", phi, inj[:4])  # one cycle short
    with pytest.raises(BenchDataError) as err:
        read_pressure_capture(m, c)
    assert err.value.rule == "channel-length-mismatch"
    assert Path(err.value.path).name == "injection_ca.csv"


def test_median_of_finite_equals_numpy_median():
    """The one-partition median is np.median to the bit: odd and even lengths, float64 and
    float32, ties (a quantised channel), a constant run and infinities."""
    from pipelines.bench.injection_channel import median_of_finite

    rng = np.random.default_rng(7)
    for n in (1, 2, 3, 4, 1001, 1002, 200_001):
        for dtype in (np.float64, np.float32):
            x = np.round(rng.standard_normal(n) * 3.0, 2).astype(dtype)  # many ties
            assert median_of_finite(x) == float(np.median(x)), (n, dtype)
    flat = np.full(10, 0.25)
    assert median_of_finite(flat) == 0.25
    with_inf = np.array([np.inf, 1.0, -np.inf, 2.0, 3.0, 4.0])
    assert median_of_finite(with_inf) == float(np.median(with_inf)) == 2.5
    cycles = np.round(rng.standard_normal((40, 721)), 1)  # the crank-angle form: cycles x points
    assert median_of_finite(cycles) == float(np.median(cycles))
