"""ASAM MDF4 forms of the contract (pipelines.bench.mdf4): captures and logs written with asammdf
read exactly as their TDMS / CSV twins, every refusal with its rule, and the two real CAN/GNSS
logger files of shared/data/external (no pressure in them: robustness and errors)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import polars as pl
import pytest
from asammdf import MDF, Signal
from shared_data import SHARED_DATA
from signals import (
    KnownCapture,
    known_capture,
    write_campaign,
    write_logs,
    write_measurement_toml,
    write_tdms,
)

from pipelines.bench import injection_channel, mdf4
from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.contract import Campaign, Measurement, read_campaign, read_measurement
from pipelines.bench.crank_angle import pressure_cycles_from_capture
from pipelines.bench.cylinder_layout import CYLINDER_CHANNELS
from pipelines.bench.readers import (
    EMISSIONS_COLUMNS,
    EMISSIONS_OPTIONAL,
    FUEL_SCALES_COLUMNS,
    FUEL_SCALES_OPTIONAL,
    TDMS_CHANNELS,
    TimeDomainCapture,
    read_emissions_log,
    read_fuel_scales_log,
    read_pressure_capture,
)
from pipelines.core.errors import BenchDataError

CSS = SHARED_DATA / "external" / "css_canedge_mdf4"
CAN_FILE = CSS / "j1939_truck_idle_raw_can_00000001.MF4"
GNSS_FILE = CSS / "gnss_imu_decoded_00000001-60FE3F04.mf4"
SMALL = CrankAngleConfig(min_cycles=4)


@pytest.fixture(scope="module")
def cap() -> KnownCapture:
    return known_capture(n_cycles=6.5)


def _times(cap: KnownCapture) -> np.ndarray:
    return cap.start_offset_s + np.arange(cap.pressure.size) * cap.sample_interval_s


def write_mf4(
    path: Path,
    cap: KnownCapture,
    *,
    names: tuple[str, str, str] = ("pressure", "encoder_a", "encoder_z"),
    units: tuple[str, str, str] = ("bar", "V", "V"),
    arrays: dict[str, np.ndarray] | None = None,
    invalid: np.ndarray | None = None,
    split_z: np.ndarray | None = None,
) -> Path:
    """The capture in one channel group (time master ``time`` [s]); ``split_z``: encoder_z in a
    second group on these times instead."""
    t = _times(cap)
    data = {"pressure": cap.pressure, "encoder_a": cap.encoder_a, "encoder_z": cap.encoder_z}
    data.update(arrays or {})
    sigs = [
        Signal(
            data[key],
            t,
            name=name,
            unit=unit,
            invalidation_bits=invalid if key == "pressure" else None,
        )
        for key, name, unit in zip(data, names, units, strict=True)
    ]
    mdf = MDF(version="4.10")
    if split_z is None:
        mdf.append(sigs, acq_name="capture", common_timebase=True)
    else:
        mdf.append(sigs[:2], common_timebase=True)
        mdf.append([Signal(sigs[2].samples, split_z, name=names[2], unit="V")])
    mdf.save(path, overwrite=True)
    mdf.close()
    return path


def _setup(
    tmp_path: Path, cap: KnownCapture, mapping: str = "", **write_kw
) -> tuple[Measurement, Campaign]:
    cdir = write_campaign(tmp_path / "landing" / "c1")
    if mapping:
        with (cdir / "campaign.toml").open("a") as fh:
            fh.write(f"\n[mdf4.channels]\n{mapping}\n")
    mdir = write_measurement_toml(cdir / "m1")
    write_logs(mdir)
    write_mf4(mdir / "pressure.mf4", cap, **write_kw)
    campaign = read_campaign(cdir)
    return read_measurement(mdir, campaign), campaign


def _refused(m: Measurement, c: Campaign) -> BenchDataError:
    with pytest.raises(BenchDataError) as err:
        read_pressure_capture(m, c)
    assert Path(err.value.path) == m.pressure_file
    assert "\n" not in str(err.value)  # one line: file, value, rule
    return err.value


# ----------------------------------------------------------------------------- the capture


def test_mdf4_capture_reads_exactly(tmp_path: Path, cap: KnownCapture) -> None:
    m, c = _setup(tmp_path, cap)
    assert m.pressure_file.name == "pressure.mf4"
    tc = read_pressure_capture(m, c)
    assert isinstance(tc, TimeDomainCapture)
    np.testing.assert_array_equal(tc.pressure_bar, cap.pressure)
    np.testing.assert_array_equal(tc.encoder_a, cap.encoder_a)
    np.testing.assert_array_equal(tc.encoder_z, cap.encoder_z)
    assert tc.sample_interval_s == pytest.approx(cap.sample_interval_s, rel=1e-12)
    assert tc.start_offset_s == cap.start_offset_s


@pytest.mark.parametrize(("version", "compression"), [("4.10", 2), ("3.30", 0)])
def test_compressed_and_mdf3_files(
    tmp_path: Path, cap: KnownCapture, version: str, compression: int
) -> None:
    """Transposed + deflate-compressed data blocks (DZ, MDF 4.1) and an MDF 3.30 file."""
    m, c = _setup(tmp_path, cap)
    mdf = MDF(m.pressure_file)
    out = mdf.convert(version)
    mdf.close()
    out.save(m.pressure_file, overwrite=True, compression=compression)
    out.close()
    tc = read_pressure_capture(m, c)
    np.testing.assert_array_equal(tc.pressure_bar, cap.pressure)
    np.testing.assert_array_equal(tc.encoder_z, cap.encoder_z)
    assert tc.sample_interval_s == pytest.approx(cap.sample_interval_s, rel=1e-12)


def test_same_capture_as_tdms_and_mdf4_gives_the_same_cycles(
    tmp_path: Path, cap: KnownCapture
) -> None:
    m, c = _setup(tmp_path / "mf4", cap)
    tdms_dir = write_measurement_toml(c.path / "m2")
    write_logs(tdms_dir)
    write_tdms(tdms_dir / "pressure.tdms", cap)
    m_tdms = read_measurement(tdms_dir, c)
    a = pressure_cycles_from_capture(read_pressure_capture(m_tdms, c), m_tdms, c, config=SMALL)
    b = pressure_cycles_from_capture(read_pressure_capture(m, c), m, c, config=SMALL)
    assert a.n_cycles >= 5 and b.flag_reasons == a.flag_reasons
    np.testing.assert_allclose(b.cycles_bar, a.cycles_bar, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.mean_bar, a.mean_bar, rtol=0, atol=1e-9)


def test_synthetic_bench_tdms_and_mdf4_give_the_same_metrics(tmp_path: Path) -> None:
    """The synthetic bench's capture (p7, DF100, seed 5) written in both forms: the same decoded
    crank-angle pressure and the same IMEP, pmax, CA50 (the analysis of the fired mean cycle)."""
    from pipelines.combustion.metrics import analyse_cycles
    from pipelines.core.units import PA_PER_BAR, ZERO_CELSIUS_K
    from pipelines.synthetic.campaign import paper_operating_points, write_synthetic_campaign

    one = paper_operating_points().filter(pl.col("op") == "p7")
    rows = {}
    injections = {}
    for fmt in ("tdms", "mf4"):
        camp = write_synthetic_campaign(
            tmp_path / fmt, one, fuels=("DF100",), n_cycles=6, motored=False, seed=5,
            pressure_format=fmt, write_index_to_tdc=True,
        )  # fmt: skip
        c = read_campaign(camp)
        m = read_measurement(camp / "p7_DF100", c)
        assert m.pressure_file.suffix == f".{fmt}"
        capture = read_pressure_capture(m, c)
        injections[fmt] = capture.injection
        cyc = pressure_cycles_from_capture(
            capture, m, c, index_to_tdc_deg=c.index_to_tdc_deg, config=SMALL
        )
        analysis = analyse_cycles(
            cyc.crank_deg,
            cyc.cycles_bar[cyc.valid] * PA_PER_BAR,
            c.geometry,
            speed_rpm=m.speed_rpm,
            intake_temperature_k=m.intake_air_temperature_c + ZERO_CELSIUS_K,
        )
        rows[fmt] = (cyc, analysis.summary_row())
        if fmt == "mf4":  # a test bed writing MDF4 writes its logs in MDF4: the same samples
            assert m.emissions_file == camp / "p7_DF100" / "emissions.mf4"
            logs_mf4 = (
                read_emissions_log(m.emissions_file),
                read_fuel_scales_log(m.fuel_scales_file),
            )
        else:
            logs_csv = (
                read_emissions_log(m.emissions_file),
                read_fuel_scales_log(m.fuel_scales_file),
            )
    for a, b in zip(logs_mf4, logs_csv, strict=True):
        assert a.columns == b.columns and a.height == b.height > 10
        for col in a.columns:
            np.testing.assert_allclose(
                a[col].to_numpy(), b[col].to_numpy(), rtol=1e-12, err_msg=col
            )
    assert injections["tdms"] is not None and injections["mf4"] is not None
    np.testing.assert_array_equal(injections["mf4"], injections["tdms"])  # the injector channel
    (ct, rt), (cm, rm) = rows["tdms"], rows["mf4"]
    assert ct.n_cycles >= 4
    np.testing.assert_array_equal(cm.mean_bar, ct.mean_bar)
    for key in ("imep_net_bar", "pmax_bar", "ca50_deg", "total_hr_j"):
        assert rm[key] == rt[key], key
    assert 2.0 < rt["imep_net_bar"] < 30.0  # a fired cycle, not two equal failures


def test_mapped_channel_names_and_groups(tmp_path: Path, cap: KnownCapture) -> None:
    names = ("Cyl1_P", "ENC_A", "ENC_Z")
    mapping = 'pressure = "Cyl1_P"\nencoder_a = { name = "ENC_A", group = 0 }\nencoder_z = "ENC_Z"'
    m, c = _setup(tmp_path, cap, mapping, names=names)
    assert c.mdf4_channels["encoder_a"] == mdf4.ChannelRef("ENC_A", 0)
    np.testing.assert_array_equal(read_pressure_capture(m, c).pressure_bar, cap.pressure)
    # without the mapping the contract names are looked for, and the refusal says so
    m2, c2 = _setup(tmp_path / "plain", cap, names=names)
    err = _refused(m2, c2)
    assert err.rule == "missing-channel"
    assert "'pressure' absent" in err.detail and "Cyl1_P" in err.detail


def test_volt_sensor_and_units(tmp_path: Path, cap: KnownCapture) -> None:
    cdir = write_campaign(tmp_path / "landing" / "c1", unit="V", bar_per_volt=20.0)
    mdir = write_measurement_toml(cdir / "m1")
    write_logs(mdir)
    volts = {"pressure": cap.pressure / 20.0}
    write_mf4(mdir / "pressure.mf4", cap, units=("V", "V", "V"), arrays=volts)
    c = read_campaign(cdir)
    m = read_measurement(mdir, c)
    np.testing.assert_allclose(read_pressure_capture(m, c).pressure_bar, cap.pressure, rtol=1e-15)
    write_mf4(mdir / "pressure.mf4", cap, units=("bar", "V", "V"), arrays=volts)
    err = _refused(m, c)
    assert err.rule == "unit-mismatch" and "'bar'" in err.detail
    # no unit stated: the campaign's is taken
    write_mf4(mdir / "pressure.mf4", cap, units=("", "", ""), arrays=volts)
    assert read_pressure_capture(m, c).n_samples == cap.pressure.size


@pytest.mark.parametrize(
    ("kw", "rule", "needle"),
    [
        ({"units": ("Pa", "V", "V")}, "unit-mismatch", "'Pa'"),
        ({"units": ("bar", "mV", "V")}, "unit-mismatch", "encoder_a"),
        ({"names": ("pressure", "encoder_a", "enc_z")}, "missing-channel", "'encoder_z'"),
        ({"nan_at": 1000}, "non-finite-value", "first at index 1000"),  # as every form
    ],
)
def test_capture_refusals(
    tmp_path: Path, cap: KnownCapture, kw: dict, rule: str, needle: str
) -> None:
    if "nan_at" in kw:
        p = cap.pressure.copy()
        p[kw.pop("nan_at") :][:40] = np.nan
        kw["arrays"] = {"pressure": p}
    m, c = _setup(tmp_path, cap, **kw)
    err = _refused(m, c)
    assert err.rule == rule and needle in err.detail


def test_invalidation_bits_and_time_bases(tmp_path: Path, cap: KnownCapture) -> None:
    bits = np.zeros(cap.pressure.size, dtype=bool)
    bits[321] = True
    m, c = _setup(tmp_path / "inv", cap, invalid=bits)
    err = _refused(m, c)
    assert err.rule == "invalid-samples" and "first at index 321" in err.detail
    # encoder_z in a second channel group on the same times: accepted
    t = _times(cap)
    m, c = _setup(tmp_path / "same", cap, split_z=t.copy())
    np.testing.assert_array_equal(read_pressure_capture(m, c).encoder_z, cap.encoder_z)
    # ... on other times: refused
    m, c = _setup(tmp_path / "other", cap, split_z=t + 0.5 * cap.sample_interval_s)
    assert _refused(m, c).rule == "inconsistent-sample-interval"
    # a jittered master: not the contract's fixed sampling rate
    jitter = t.copy()
    jitter[100::200] += 0.3 * cap.sample_interval_s
    m, c = _setup(tmp_path / "jit", cap)
    mdf = MDF(version="4.10")
    mdf.append(
        [
            Signal(cap.pressure, jitter, name="pressure"),
            Signal(cap.encoder_a, jitter, name="encoder_a"),
            Signal(cap.encoder_z, jitter, name="encoder_z"),
        ],
        common_timebase=True,
    )
    mdf.save(m.pressure_file, overwrite=True)
    mdf.close()
    err = _refused(m, c)
    assert err.rule == "inconsistent-sample-interval" and "fixed sampling rate" in err.detail


def test_an_angle_master_is_no_time_master(tmp_path: Path, cap: KnownCapture) -> None:
    """An indicating system's crank-angle-based group (sync type angle) is not the time domain."""
    m, c = _setup(tmp_path, cap)
    mdf = MDF(m.pressure_file)
    out = MDF(version="4.10")
    out.append([mdf.get(n) for n in ("pressure", "encoder_a", "encoder_z")], common_timebase=True)
    mdf.close()
    out.groups[0].channels[0].sync_type = 2  # angle
    out.groups[0].channels[0].unit = "deg"
    out.save(m.pressure_file, overwrite=True)
    out.close()
    err = _refused(m, c)
    assert err.rule == "no-time-master" and "angle master" in err.detail


def test_repeated_name_needs_a_group(tmp_path: Path, cap: KnownCapture) -> None:
    m, c = _setup(tmp_path, cap)
    t = _times(cap)
    mdf = MDF(version="4.10")
    mdf.append([Signal(cap.pressure, t, name="pressure", unit="bar")])
    mdf.append(
        [
            Signal(cap.pressure + 1.0, t, name="pressure", unit="bar"),
            Signal(cap.encoder_a, t, name="encoder_a", unit="V"),
            Signal(cap.encoder_z, t, name="encoder_z", unit="V"),
        ],
        common_timebase=True,
    )
    mdf.save(m.pressure_file, overwrite=True)
    mdf.close()
    err = _refused(m, c)
    assert err.rule == "ambiguous-channel" and "[0, 1]" in err.detail and "group = N" in err.detail
    (c.path / "campaign.toml").write_text(
        (c.path / "campaign.toml").read_text()
        + '\n[mdf4.channels]\npressure = { name = "pressure", group = 1 }\n'
    )
    c = read_campaign(c.path)
    np.testing.assert_array_equal(read_pressure_capture(m, c).pressure_bar, cap.pressure + 1.0)


def test_truncated_and_corrupt_files(tmp_path: Path, cap: KnownCapture) -> None:
    m, c = _setup(tmp_path, cap)
    data = m.pressure_file.read_bytes()
    for cut in (len(data) * 2 // 3, len(data) - 10, 200, 40):
        m.pressure_file.write_bytes(data[:cut])
        assert _refused(m, c).rule == "truncated-file", cut
    m.pressure_file.write_bytes(b"MDF     " + b"\xff" * 5000)
    assert _refused(m, c).rule in ("unreadable-file", "truncated-file")
    m.pressure_file.write_bytes(b"TDSm" + data[4:])  # another format under the name
    err = _refused(m, c)
    assert err.rule == "unreadable-file" and "not an ASAM MDF file" in err.detail


def test_failed_open_prints_nothing_beyond_the_refusal(
    tmp_path: Path, cap: KnownCapture, capfd: pytest.CaptureFixture[str]
) -> None:
    import gc

    m, c = _setup(tmp_path, cap)
    data = m.pressure_file.read_bytes()
    m.pressure_file.write_bytes(data[: len(data) // 2])
    _refused(m, c)
    gc.collect()
    assert "Traceback" not in capfd.readouterr().err


# ----------------------------------------------------------------------------- the logs


def _write_log_mf4(path: Path, frame: pl.DataFrame, units: dict[str, str]) -> Path:
    t = frame["time_s"].to_numpy()
    mdf = MDF(version="4.10")
    mdf.append(
        [
            Signal(frame[c].to_numpy(), t, name=c, unit=units.get(c, ""))
            for c in frame.columns
            if c != "time_s"
        ],
        common_timebase=True,
    )
    mdf.save(path, overwrite=True)
    mdf.close()
    return path


def test_logs_in_mdf4_read_as_their_csv_twins(tmp_path: Path) -> None:
    mdir = tmp_path / "m"
    mdir.mkdir()
    write_logs(mdir, n=30)
    em = pl.read_csv(mdir / "emissions.csv").with_columns(hc_ppm=pl.lit(12.0))
    em.write_csv(mdir / "emissions.csv")
    units = {"nox_ppm": "ppm", "co_ppm": "ppm", "co2_pct": "%", "o2_pct": "%", "hc_ppm": "ppm"}
    _write_log_mf4(mdir / "emissions.mf4", em, units)
    assert read_emissions_log(mdir / "emissions.mf4").equals(
        read_emissions_log(mdir / "emissions.csv")
    )
    fs = pl.read_csv(mdir / "fuel_scales.csv")
    _write_log_mf4(mdir / "fuel_scales.mf4", fs, {"diesel_g": "g", "gas_g": "g"})
    assert read_fuel_scales_log(mdir / "fuel_scales.mf4").equals(
        read_fuel_scales_log(mdir / "fuel_scales.csv")
    )
    # scales logged in kg: refused by the unit the file states
    _write_log_mf4(mdir / "fuel_scales.mf4", fs, {"diesel_g": "kg"})
    with pytest.raises(BenchDataError) as err:
        read_fuel_scales_log(mdir / "fuel_scales.mf4")
    assert err.value.rule == "unit-mismatch" and "'kg'" in err.value.detail
    # the log rules every form shares: negative concentrations
    _write_log_mf4(mdir / "emissions.mf4", em.with_columns(nox_ppm=-pl.col("nox_ppm")), units)
    with pytest.raises(BenchDataError) as err:
        read_emissions_log(mdir / "emissions.mf4")
    assert err.value.rule == "invalid-value"
    # renamed analyzer channels, mapped
    renamed = em.rename({"nox_ppm": "AVL_NOx", "o2_pct": "O2_dry"})
    _write_log_mf4(mdir / "emissions.mf4", renamed, {})
    with pytest.raises(BenchDataError) as err:
        read_emissions_log(mdir / "emissions.mf4")
    assert err.value.rule == "missing-channel" and "'nox_ppm'" in err.value.detail
    refs = {"nox_ppm": mdf4.ChannelRef("AVL_NOx"), "o2_pct": mdf4.ChannelRef("O2_dry")}
    assert read_emissions_log(mdir / "emissions.mf4", channels=refs).equals(
        read_emissions_log(mdir / "emissions.csv")
    )


def test_a_log_in_two_forms_is_ambiguous(tmp_path: Path) -> None:
    cdir = write_campaign(tmp_path / "landing" / "c1")
    mdir = write_measurement_toml(cdir / "m1")
    write_logs(mdir)
    write_tdms(mdir / "pressure.tdms", known_capture(n_cycles=1.0))
    c = read_campaign(cdir)
    assert read_measurement(mdir, c).emissions_file == mdir / "emissions.csv"
    shutil.copy(mdir / "emissions.csv", mdir / "emissions.mf4")
    with pytest.raises(BenchDataError) as err:
        read_measurement(mdir, c)
    assert err.value.rule == "ambiguous-log-file"
    (mdir / "emissions.csv").unlink()
    assert read_measurement(mdir, c).emissions_file == mdir / "emissions.mf4"


# ----------------------------------------------------------------------------- campaign.toml


@pytest.mark.parametrize(
    ("table", "rule"),
    [
        ('presure = "P"', "unknown-key"),
        ("pressure = 3", "wrong-type"),
        ('pressure = { name = "P", grp = 1 }', "unknown-key"),
        ('pressure = { name = "P", group = -1 }', "wrong-type"),
        ("pressure = { group = 1 }", "missing-key"),
        ('pressure = "  "', "invalid-value"),
        ('pressure = "P"\nencoder_a = "P"', "invalid-value"),
    ],
)
def test_channel_map_refusals(tmp_path: Path, table: str, rule: str) -> None:
    cdir = write_campaign(tmp_path / "landing" / "c1")
    with (cdir / "campaign.toml").open("a") as fh:
        fh.write(f"\n[mdf4.channels]\n{table}\n")
    with pytest.raises(BenchDataError) as err:
        read_campaign(cdir)
    assert err.value.rule == rule


def test_every_contract_channel_can_be_mapped() -> None:
    names = {*TDMS_CHANNELS, *EMISSIONS_COLUMNS, *EMISSIONS_OPTIONAL}
    names |= {*FUEL_SCALES_COLUMNS, *FUEL_SCALES_OPTIONAL, injection_channel.CHANNEL}
    names |= set(CYLINDER_CHANNELS)  # every cylinder: pressure_<k>
    assert names - {"time_s"} == set(mdf4.MAPPABLE_CHANNELS)


# ----------------------------------------------------------------------------- real logger files


def _real_capture(tmp_path: Path, source: Path, mapping: str = "") -> tuple[Measurement, Campaign]:
    cdir = write_campaign(tmp_path / "landing" / "c1")
    if mapping:
        with (cdir / "campaign.toml").open("a") as fh:
            fh.write(f"\n[mdf4.channels]\n{mapping}\n")
    mdir = write_measurement_toml(cdir / "m1")
    write_logs(mdir)
    shutil.copy(source, mdir / "pressure.mf4")
    c = read_campaign(cdir)
    return read_measurement(mdir, c), c


def test_real_gnss_logger_file(tmp_path: Path) -> None:
    """Decoded CAN signals, 9 channel groups each with its own ``time`` master (README)."""
    m, c = _real_capture(tmp_path / "a", GNSS_FILE)
    err = _refused(m, c)
    assert err.rule == "missing-channel" and "'pressure' absent" in err.detail
    assert "FixType" in err.detail  # it says what the file holds
    # the repeated master is no signal
    m, c = _real_capture(tmp_path / "b", GNSS_FILE, 'pressure = "time"')
    err = _refused(m, c)
    assert err.rule == "missing-channel" and "time master" in err.detail
    # mapped to real signals of one group: read, and refused by their unit (m/s^2 is no bar)
    imu = 'pressure = "AccelerationX"\nencoder_a = "AccelerationY"\nencoder_z = "AccelerationZ"'
    m, c = _real_capture(tmp_path / "c", GNSS_FILE, imu)
    err = _refused(m, c)
    assert err.rule == "unit-mismatch" and "'m/s^2'" in err.detail
    # a scale log mapped to two unit-less real channels of the 1 Hz GNSS group reads
    refs = {"diesel_g": mdf4.ChannelRef("Satellites"), "gas_g": mdf4.ChannelRef("FixType")}
    log = read_fuel_scales_log(GNSS_FILE, channels=refs)
    assert log.columns == ["time_s", "diesel_g", "gas_g"] and log.height == 510  # its cycles_nr
    assert 500.0 < log["time_s"][-1] - log["time_s"][0] < 530.0  # README: 529 s
    assert log["diesel_g"].min() >= 0 and log["diesel_g"].max() < 64  # a satellite count


def test_real_can_bus_logger_file(tmp_path: Path) -> None:
    """Raw CAN frames (an unfinalized 'UnFinMF' file, as the logger writes it)."""
    m, c = _real_capture(tmp_path / "a", CAN_FILE)
    err = _refused(m, c)
    assert err.rule == "missing-channel" and "CAN_DataFrame" in err.detail
    frames = 'pressure = "CAN_DataFrame.DataBytes"\nencoder_a = "CAN_DataFrame.ID"\n'
    frames += 'encoder_z = "CAN_DataFrame.DLC"'
    m, c = _real_capture(tmp_path / "b", CAN_FILE, frames)
    err = _refused(m, c)
    assert err.rule == "non-numeric-column" and "(8,)" in err.detail
    ids = 'pressure = "CAN_DataFrame.ID"\nencoder_a = "CAN_DataFrame.DLC"\n'
    ids += 'encoder_z = "CAN_DataFrame.DataLength"'
    m, c = _real_capture(tmp_path / "c", CAN_FILE, ids)
    err = _refused(m, c)  # bus frames come when they come: no fixed sampling rate
    assert err.rule == "inconsistent-sample-interval"
    m, c = _real_capture(tmp_path / "d", CAN_FILE, 'pressure = "Timestamp"')
    assert _refused(m, c).rule == "missing-channel"
    # the frames read as numbers where they are numbers: 57,849 frames over 127 s (README)
    refs = {"diesel_g": mdf4.ChannelRef("CAN_DataFrame.DLC")}
    log = read_fuel_scales_log(CAN_FILE, channels=refs)
    assert log.height == 57_849 and set(log["diesel_g"].unique()) <= set(range(9))
    assert 126.0 < log["time_s"][-1] - log["time_s"][0] < 128.0
    # cut by a power loss: an unfinalized file keeps the frames present
    cut = tmp_path / "cut.mf4"
    cut.write_bytes(CAN_FILE.read_bytes()[: CAN_FILE.stat().st_size // 2])
    assert 0 < read_fuel_scales_log(cut, channels=refs).height < 57_849
