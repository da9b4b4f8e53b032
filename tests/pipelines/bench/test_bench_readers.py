"""Readers of every pressure-file form, the emissions and scale logs, and their refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl
import pytest
from signals import (
    KnownCapture,
    cycle_pressure_bar,
    known_capture,
    write_ca_csv,
    write_campaign,
    write_csv,
    write_logs,
    write_measurement_toml,
    write_parquet,
    write_tdms,
)

from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.contract import Campaign, Measurement, read_campaign, read_measurement
from pipelines.bench.crank_angle import pressure_cycles_from_capture
from pipelines.bench.readers import (
    CrankAngleCapture,
    TimeDomainCapture,
    read_emissions_log,
    read_fuel_scales_log,
    read_pressure_capture,
)
from pipelines.core.errors import BenchDataError

WRITERS = {"tdms": write_tdms, "csv": write_csv, "parquet": write_parquet}
SMALL = CrankAngleConfig(min_cycles=4)


@pytest.fixture(scope="module")
def cap() -> KnownCapture:
    return known_capture(n_cycles=6.5)


def _setup(
    tmp_path: Path, cap: KnownCapture, form: str, name: str = "m1", **campaign_kw
) -> tuple[Measurement, Campaign]:
    cdir = write_campaign(tmp_path / "landing" / "c1", **campaign_kw)
    mdir = write_measurement_toml(cdir / name)
    write_logs(mdir)
    WRITERS[form](mdir / f"pressure.{form}", cap)
    campaign = read_campaign(cdir)
    return read_measurement(mdir, campaign), campaign


def _refused(m: Measurement, c: Campaign, **kw) -> BenchDataError:
    with pytest.raises(BenchDataError) as err:
        read_pressure_capture(m, c, **kw)
    assert Path(err.value.path) == m.pressure_file
    return err.value


@pytest.mark.parametrize("form", ["tdms", "csv", "parquet"])
def test_time_domain_forms_read_exactly(tmp_path: Path, cap: KnownCapture, form: str) -> None:
    m, c = _setup(tmp_path, cap, form)
    tc = read_pressure_capture(m, c)
    assert isinstance(tc, TimeDomainCapture)
    np.testing.assert_array_equal(tc.pressure_bar, cap.pressure)
    np.testing.assert_array_equal(tc.encoder_a, cap.encoder_a)
    np.testing.assert_array_equal(tc.encoder_z, cap.encoder_z)
    assert tc.sample_interval_s == pytest.approx(cap.sample_interval_s, rel=1e-9)
    assert tc.sampling_rate_hz == pytest.approx(92_000.0, rel=1e-9)
    assert tc.start_offset_s == 0.0


def test_same_capture_in_three_forms_gives_identical_cycles(
    tmp_path: Path, cap: KnownCapture
) -> None:
    results = []
    for form in WRITERS:
        m, c = _setup(tmp_path / form, cap, form)
        results.append(
            pressure_cycles_from_capture(read_pressure_capture(m, c), m, c, config=SMALL)
        )
    first = results[0]
    assert first.n_cycles >= 5
    for other in results[1:]:
        np.testing.assert_array_equal(other.cycles_bar, first.cycles_bar)
        np.testing.assert_array_equal(other.mean_bar, first.mean_bar)
        assert other.flag_reasons == first.flag_reasons


def test_volt_sensor_is_scaled_to_bar(tmp_path: Path, cap: KnownCapture) -> None:
    volts = KnownCapture(**{**cap.__dict__, "pressure": cap.pressure / 20.0})
    m, c = _setup(tmp_path, volts, "tdms", unit="V", bar_per_volt=20.0)
    tc = read_pressure_capture(m, c)
    np.testing.assert_allclose(tc.pressure_bar, cap.pressure, rtol=1e-15)


def _variant(cap: KnownCapture, **arrays: np.ndarray) -> KnownCapture:
    return KnownCapture(**{**cap.__dict__, **arrays})


@pytest.mark.parametrize("form", ["tdms", "csv", "parquet"])
def test_nan_burst_is_refused(tmp_path: Path, cap: KnownCapture, form: str) -> None:
    p = cap.pressure.copy()
    p[1000:1040] = np.nan
    m, c = _setup(tmp_path, _variant(cap, pressure=p), form)
    err = _refused(m, c)
    assert err.rule == ("non-finite-value" if form != "csv" else err.rule)
    assert err.rule in ("non-finite-value", "truncated-file")  # CSV writes NaN as "NaN" or empty
    assert "pressure" in str(err)


def test_inf_in_encoder_is_refused(tmp_path: Path, cap: KnownCapture) -> None:
    a = cap.encoder_a.copy()
    a[500] = np.inf
    m, c = _setup(tmp_path, _variant(cap, encoder_a=a), "parquet")
    assert _refused(m, c).rule == "non-finite-value"


def test_saturated_and_flat_channels(tmp_path: Path, cap: KnownCapture) -> None:
    clipped = np.minimum(cap.pressure, np.quantile(cap.pressure, 0.99))
    m, c = _setup(tmp_path / "a", _variant(cap, pressure=clipped), "parquet")
    assert _refused(m, c).rule == "saturated-channel"
    m, c = _setup(tmp_path / "b", _variant(cap, pressure=np.full_like(cap.pressure, 2.0)), "tdms")
    assert _refused(m, c).rule == "flat-channel"
    m, c = _setup(tmp_path / "c", _variant(cap, encoder_z=np.zeros_like(cap.pressure)), "tdms")
    err = _refused(m, c)
    assert err.rule == "flat-channel" and "encoder_z" in str(err)
    # the unclipped capture has no run of equal extreme samples: accepted
    m, c = _setup(tmp_path / "d", cap, "parquet")
    assert read_pressure_capture(m, c).n_samples == cap.pressure.size


def test_truncated_tdms(tmp_path: Path, cap: KnownCapture) -> None:
    m, c = _setup(tmp_path, cap, "tdms")
    data = m.pressure_file.read_bytes()
    m.pressure_file.write_bytes(data[: len(data) * 2 // 3])
    assert _refused(m, c).rule == "truncated-file"
    m.pressure_file.write_bytes(data[:100])  # cut inside the metadata
    assert _refused(m, c).rule in ("truncated-file", "unreadable-file")


def test_truncated_csv_and_parquet(tmp_path: Path, cap: KnownCapture) -> None:
    m, c = _setup(tmp_path / "csv", cap, "csv")
    text = m.pressure_file.read_text()
    cut = text[: len(text) // 2]
    cut = cut[: cut.rfind(",")]  # the last row ends mid-way
    m.pressure_file.write_text(cut)
    assert _refused(m, c).rule == "truncated-file"
    m, c = _setup(tmp_path / "pq", cap, "parquet")
    data = m.pressure_file.read_bytes()
    m.pressure_file.write_bytes(data[: len(data) // 2])
    assert _refused(m, c).rule in ("truncated-file", "unreadable-file")


def test_tdms_structure_rules(tmp_path: Path, cap: KnownCapture) -> None:
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    m, c = _setup(tmp_path, cap, "tdms")

    def write(channels: dict[str, dict], group: str = "capture") -> None:
        with TdmsWriter(m.pressure_file) as w:
            w.write_segment(
                [GroupObject(group)]
                + [ChannelObject(group, n, cap.pressure[:1000], p) for n, p in channels.items()]
            )

    ok = {"wf_increment": 1e-5, "wf_start_offset": 0.0}
    write({"pressure": ok, "encoder_a": ok})
    err = _refused(m, c)
    assert err.rule == "missing-channel" and "encoder_z" in str(err)
    write({"pressure": ok, "encoder_a": ok, "encoder_z": ok}, group="Untitled")
    assert _refused(m, c).rule == "missing-channel"
    write({"pressure": {"wf_start_offset": 0.0}, "encoder_a": ok, "encoder_z": ok})
    assert _refused(m, c).rule == "missing-channel"
    bad = {"wf_increment": 0.0, "wf_start_offset": 0.0}
    write({"pressure": bad, "encoder_a": bad, "encoder_z": bad})
    assert _refused(m, c).rule == "invalid-sample-interval"
    other = {"wf_increment": 2e-5, "wf_start_offset": 0.0}
    write({"pressure": ok, "encoder_a": other, "encoder_z": ok})
    assert _refused(m, c).rule == "inconsistent-sample-interval"
    with TdmsWriter(m.pressure_file) as w:  # each channel complete, but of its own length
        w.write_segment(
            [GroupObject("capture")]
            + [
                ChannelObject("capture", n, cap.pressure[:k], {**ok, "wf_samples": k})
                for n, k in (("pressure", 1000), ("encoder_a", 1000), ("encoder_z", 950))
            ]
        )
    err = _refused(m, c)
    assert err.rule == "channel-length-mismatch" and "950" in str(err)
    m.pressure_file.write_bytes(b"not a tdms file at all" * 10)
    assert _refused(m, c).rule == "unreadable-file"
    m.pressure_file.write_bytes(b"")
    assert _refused(m, c).rule == "empty-file"


def test_table_structure_rules(tmp_path: Path, cap: KnownCapture) -> None:
    m, c = _setup(tmp_path, cap, "parquet")
    n = 2000
    t = np.arange(n) * 1e-5
    base = {
        "time_s": t,
        "pressure": cap.pressure[:n],
        "encoder_a": cap.encoder_a[:n],
        "encoder_z": cap.encoder_z[:n],
    }

    def write(**cols) -> None:
        pl.DataFrame({**base, **cols}).write_parquet(m.pressure_file)

    write()
    assert read_pressure_capture(m, c).sample_interval_s == pytest.approx(1e-5)
    pl.DataFrame({k: v for k, v in base.items() if k != "encoder_a"}).write_parquet(m.pressure_file)
    assert _refused(m, c).rule == "missing-channel"
    t2 = t.copy()
    t2[[10, 11]] = t2[[11, 10]]
    write(time_s=t2)
    assert _refused(m, c).rule == "non-monotonic-time"
    write(time_s=t + np.where(np.arange(n) % 2 == 0, 0.0, 3e-6))
    assert _refused(m, c).rule == "inconsistent-sample-interval"
    write(pressure=np.array(["1.0"] * n))
    assert _refused(m, c).rule == "non-numeric-column"
    write(time_s=np.zeros(n))
    assert _refused(m, c).rule == "non-monotonic-time"
    # extra columns are allowed (the contract may be extended)
    write(temperature_c=np.zeros(n))
    assert read_pressure_capture(m, c).n_samples == n


def test_csv_columns_are_read_as_float(tmp_path: Path, cap: KnownCapture) -> None:
    """Whole-number encoder levels in the first rows (0/5 V written as integers) must not make the
    column integer: the contract's columns are read as Float64."""
    m, c = _setup(tmp_path, cap, "csv")
    n = 12_000
    t = np.arange(n) * 1e-5
    enc = np.where(np.arange(n) < 11_000, 0.0, 4.95)
    lines = ["time_s,pressure,encoder_a,encoder_z"]
    rows = zip(t.tolist(), cap.pressure[:n].tolist(), enc.tolist(), strict=True)
    lines += [f"{ti!r},{p!r},{'0' if e == 0 else e},0" for ti, p, e in rows]
    m.pressure_file.write_text("\n".join(lines) + "\n")
    with pytest.raises(BenchDataError) as err:  # parsed fine; refused only for the flat Z channel
        read_pressure_capture(m, c)
    assert err.value.rule == "flat-channel" and "encoder_z" in str(err.value)
    lines[5] = lines[5].replace(lines[5].split(",")[1], "high")
    m.pressure_file.write_text("\n".join(lines) + "\n")
    assert _refused(m, c).rule == "non-numeric-column"
    lines[5] = "0.0,1.0,0,0,7"
    m.pressure_file.write_text("\n".join(lines) + "\n")
    assert _refused(m, c).rule == "unreadable-file"


def test_file_size_limit(tmp_path: Path, cap: KnownCapture) -> None:
    m, c = _setup(tmp_path, cap, "tdms")
    size = m.pressure_file.stat().st_size
    assert read_pressure_capture(m, c, max_bytes=size).n_samples == cap.pressure.size
    assert _refused(m, c, max_bytes=size - 1).rule == "file-too-large"


# ----------------------------------------------------------------------------- crank-angle CSV


def _ca_setup(tmp_path: Path, sep: str = ",", step: float = 0.5, n: int = 5):
    cdir = write_campaign(tmp_path / "landing" / "c1")
    mdir = write_measurement_toml(cdir / "ca")
    write_logs(mdir)
    crank = -360.0 + step * np.arange(round(720 / step))
    cycles = np.stack([cycle_pressure_bar(crank) * (1 + 0.01 * i) for i in range(n)])
    write_ca_csv(mdir / "pressure_ca.csv", crank, cycles, sep=sep)
    campaign = read_campaign(cdir)
    return read_measurement(mdir, campaign), campaign, crank, cycles


@pytest.mark.parametrize("sep", [",", " ", "\t"])
def test_crank_angle_csv_forms(tmp_path: Path, sep: str) -> None:
    m, c, crank, cycles = _ca_setup(tmp_path, sep)
    ca = read_pressure_capture(m, c)
    assert isinstance(ca, CrankAngleCapture)
    assert ca.n_cycles == 5
    np.testing.assert_allclose(ca.crank_deg, crank)
    np.testing.assert_allclose(ca.pressure_bar, cycles, rtol=1e-9)


def test_crank_angle_csv_with_both_ends_drops_the_repeat(tmp_path: Path) -> None:
    m, c, crank, cycles = _ca_setup(tmp_path)
    full = np.append(crank, 360.0)
    write_ca_csv(m.pressure_file, full, np.column_stack([cycles, cycles[:, :1]]))
    ca = read_pressure_capture(m, c)
    assert ca.crank_deg.size == crank.size and ca.crank_deg[-1] == pytest.approx(359.5)


def test_crank_angle_csv_refusals(tmp_path: Path) -> None:
    m, c, crank, cycles = _ca_setup(tmp_path)
    f = m.pressure_file
    text = f.read_text()
    f.write_text(text.replace("cycle_2", "run_2", 1))
    assert _refused(m, c).rule == "unknown-column"
    f.write_text(text.replace("crank_deg", "angle", 1))
    assert _refused(m, c).rule == "missing-channel"
    write_ca_csv(f, crank[:-10], cycles[:, :-10])
    assert _refused(m, c).rule == "invalid-crank-range"
    bent = crank.copy()
    bent[100] += 0.2
    write_ca_csv(f, bent, cycles)
    assert _refused(m, c).rule == "non-uniform-crank-grid"
    write_ca_csv(f, crank, cycles, sep=" ")
    lines = f.read_text().splitlines()
    lines[-1] = " ".join(lines[-1].split()[:-2])
    f.write_text("\n".join(lines))
    assert _refused(m, c).rule == "truncated-file"
    bad = cycles.copy()
    bad[2, 40] = np.nan
    write_ca_csv(f, crank, bad, sep=" ")
    assert _refused(m, c).rule == "non-finite-value"


# ----------------------------------------------------------------------------- logs


def test_emissions_and_scale_logs(tmp_path: Path) -> None:
    mdir = tmp_path / "m"
    mdir.mkdir()
    write_logs(mdir, n=30)
    e = read_emissions_log(mdir / "emissions.csv")
    assert e.columns == ["time_s", "nox_ppm", "co_ppm", "co2_pct", "o2_pct"]
    assert e.height == 30 and all(dt == pl.Float64 for dt in e.dtypes)
    assert e["nox_ppm"][29] == pytest.approx(402.9)
    s = read_fuel_scales_log(mdir / "fuel_scales.csv")
    assert s.columns == ["time_s", "diesel_g", "gas_g"]
    # optional columns kept, unknown ones dropped
    e.with_columns(hc_ppm=pl.lit(10.0), air_g_per_s=pl.lit(20.0), probe=pl.lit(1.0)).write_csv(
        mdir / "emissions.csv"
    )
    e2 = read_emissions_log(mdir / "emissions.csv")
    assert e2.columns == [
        "time_s",
        "nox_ppm",
        "co_ppm",
        "co2_pct",
        "o2_pct",
        "hc_ppm",
        "air_g_per_s",
    ]
    s.drop("gas_g").write_csv(mdir / "fuel_scales.csv")
    assert read_fuel_scales_log(mdir / "fuel_scales.csv").columns == ["time_s", "diesel_g"]


@pytest.mark.parametrize(
    ("mutate", "rule"),
    [
        (lambda f: f.drop("co_ppm"), "missing-channel"),
        (lambda f: f.with_columns(o2_pct=pl.lit(float("nan"))), "non-finite-value"),
        (lambda f: f.with_columns(time_s=-pl.col("time_s")), "non-monotonic-time"),
        (lambda f: f.with_columns(co_ppm=pl.lit("high")), "non-numeric-column"),
        (lambda f: f.with_columns(nox_ppm=-pl.col("nox_ppm")), "invalid-value"),
        (lambda f: f.head(1), "truncated-file"),
        (lambda f: f.with_columns(time_s=2.0 * pl.col("time_s")), "sampling-rate-too-low"),
    ],
)
def test_emissions_log_refusals(tmp_path: Path, mutate, rule: str) -> None:
    mdir = tmp_path / "m"
    mdir.mkdir()
    write_logs(mdir)
    path = mdir / "emissions.csv"
    mutate(pl.read_csv(path)).write_csv(path)
    with pytest.raises(BenchDataError) as err:
        read_emissions_log(path)
    assert err.value.rule == rule and Path(err.value.path) == path


def test_scale_log_refusals(tmp_path: Path) -> None:
    mdir = tmp_path / "m"
    mdir.mkdir()
    write_logs(mdir)
    path = mdir / "fuel_scales.csv"
    path.write_text("time_s,diesel_g\n0,1000\n1,999.5\n2,")
    with pytest.raises(BenchDataError) as err:
        read_fuel_scales_log(path)
    assert err.value.rule == "truncated-file"
    path.write_text("")
    with pytest.raises(BenchDataError) as err:
        read_fuel_scales_log(path)
    assert err.value.rule == "empty-file"
    with pytest.raises(BenchDataError) as err:
        read_fuel_scales_log(mdir / "absent.csv")
    assert err.value.rule == "missing-file"


def test_truncation_warning_of_one_thread_never_rejects_another_threads_file() -> None:
    """npTDMS reports truncation through a global logger; a good capture read while another
    thread reads a truncated one must not be refused (the bench steps read captures in threads)."""
    import logging
    import threading

    from pipelines.bench import readers as bench_readers

    catcher = bench_readers._WarningCatcher()
    logger = logging.getLogger("nptdms")
    logger.addHandler(catcher)
    try:
        other = threading.Thread(target=lambda: logger.warning("less data than expected"))
        other.start()
        other.join()
        logger.warning("incomplete segment in this thread")
    finally:
        logger.removeHandler(catcher)
    assert catcher.messages == ["incomplete segment in this thread"]
