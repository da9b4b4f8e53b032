"""Isolation: inputs that used to escape the contract's rules as unexpected exceptions
(numba typing errors, file-name-too-long, division by zero) are converted or refused by a rule."""

from __future__ import annotations

from decimal import Decimal
from pathlib import Path

import numpy as np
import polars as pl
import pytest
from signals import (
    KnownCapture,
    known_capture,
    write_campaign,
    write_logs,
    write_measurement_toml,
    write_parquet,
)

from pipelines.bench.contract import read_campaign, read_measurement
from pipelines.bench.readers import read_pressure_capture
from pipelines.core.errors import BenchDataError


@pytest.fixture(scope="module")
def cap() -> KnownCapture:
    return known_capture(n_cycles=6.5)


def _measurement(tmp_path: Path, cap: KnownCapture):
    cdir = write_campaign(tmp_path / "landing" / "c1")
    mdir = write_measurement_toml(cdir / "m1")
    write_logs(mdir)
    write_parquet(mdir / "pressure.parquet", cap)
    campaign = read_campaign(cdir)
    return read_measurement(mdir, campaign), campaign


def _columns(cap: KnownCapture) -> dict[str, np.ndarray]:
    n = cap.pressure.size
    return {
        "time_s": np.arange(n) * cap.sample_interval_s,
        "pressure": cap.pressure,
        "encoder_a": cap.encoder_a,
        "encoder_z": cap.encoder_z,
    }


def test_decimal_and_integer_columns_are_read_as_float(tmp_path: Path, cap: KnownCapture) -> None:
    """A Parquet export from a database may carry Decimal pressure and integer encoder levels:
    numeric by the contract, so converted to float64 (the numba kernels once failed on them)."""
    m, c = _measurement(tmp_path, cap)
    reference = read_pressure_capture(m, c)
    cols = _columns(cap)
    frame = pl.DataFrame(
        {
            **cols,
            "pressure": pl.Series(
                [Decimal(f"{x:.6f}") for x in cols["pressure"]], dtype=pl.Decimal(12, 6)
            ),
            "encoder_a": np.rint(cols["encoder_a"]).astype(np.int16),
            "encoder_z": np.rint(cols["encoder_z"]).astype(np.int64),
        }
    )
    assert frame["pressure"].dtype == pl.Decimal(12, 6)
    frame.write_parquet(m.pressure_file)
    capture = read_pressure_capture(m, c)
    assert capture.pressure_bar.dtype == np.float64
    np.testing.assert_allclose(capture.pressure_bar, reference.pressure_bar, atol=5e-7)
    np.testing.assert_array_equal(capture.encoder_a, np.rint(cols["encoder_a"]))


@pytest.mark.parametrize(
    "column",
    [
        pl.Series("pressure", ["1.0"], dtype=pl.Utf8),
        pl.Series("pressure", [True], dtype=pl.Boolean),
    ],
    ids=["string", "boolean"],
)
def test_non_numeric_parquet_columns_are_refused(
    tmp_path: Path, cap: KnownCapture, column: pl.Series
) -> None:
    m, c = _measurement(tmp_path, cap)
    cols = _columns(cap)
    values = pl.Series("pressure", np.resize(column.to_list(), cols["pressure"].size))
    pl.DataFrame({**cols, "pressure": values.cast(column.dtype)}).write_parquet(m.pressure_file)
    with pytest.raises(BenchDataError) as err:
        read_pressure_capture(m, c)
    assert err.value.rule == "non-numeric-column" and Path(err.value.path) == m.pressure_file


# ------------------------------------------------------------------------------ name length


def test_names_are_limited_so_every_derived_path_fits(tmp_path: Path) -> None:
    """100 characters is accepted; 101 (or the 244 that once failed in the hive partition path
    ``measurement=<name>`` with "file name too long") is refused with name-too-long, as a
    measurement folder, a campaign folder, an op and a fuel name."""
    from assets.storage.landing import landing_keys, measurement_dir, safe_name
    from pipelines.bench.campaign_schema import MAX_NAME_CHARS

    landing = tmp_path / "landing"
    cdir = write_campaign(landing / "c1")
    campaign = read_campaign(cdir)
    ok = "m" * MAX_NAME_CHARS
    for name in (ok, "m" * (MAX_NAME_CHARS + 1), "m" * 244):
        mdir = write_measurement_toml(cdir / name)
        write_logs(mdir)
        (mdir / "pressure.csv").write_text("time_s,pressure,encoder_a,encoder_z\n")
    assert read_measurement(cdir / ok, campaign).name == ok
    for n in (MAX_NAME_CHARS + 1, 244):
        with pytest.raises(BenchDataError) as err:
            read_measurement(cdir / ("m" * n), campaign)
        assert err.value.rule == "name-too-long" and f"{n} characters" in str(err.value)
        assert not safe_name("m" * n)
        with pytest.raises(BenchDataError) as err:
            measurement_dir(landing, f"c1/{'m' * n}")
        assert err.value.rule == "name-too-long"
    keys, refused = landing_keys(landing)
    assert keys == [f"c1/{ok}"]
    assert sorted(len(label) for label, _ in refused) == [3 + MAX_NAME_CHARS + 1, 3 + 244]
    assert all(reason.startswith("name-too-long: ") for _, reason in refused)

    long_campaign = write_campaign(landing / ("c" * (MAX_NAME_CHARS + 1)))
    with pytest.raises(BenchDataError) as err:
        read_campaign(long_campaign)
    assert err.value.rule == "name-too-long"

    toml = cdir / ok / "measurement.toml"
    toml.write_text(toml.read_text().replace('op = "p5"', f'op = "{"p" * 101}"'))
    with pytest.raises(BenchDataError) as err:
        read_measurement(cdir / ok, campaign)
    assert err.value.rule == "name-too-long" and Path(err.value.path) == toml

    ctoml = cdir / "campaign.toml"
    ctoml.write_text(ctoml.read_text().replace("[fuels.DF100]", f"[fuels.{'F' * 101}]"))
    with pytest.raises(BenchDataError) as err:
        read_campaign(cdir)
    assert err.value.rule == "name-too-long" and Path(err.value.path) == ctoml


# ------------------------------------------------------------------------------ unknown gas


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ('gas = "LPG"', 'gas = "kerosene"'),
        ("propane = 0.4, butane = 0.6", "propane = 0.4, pentane = 0.6"),
    ],
    ids=["kerosene", "pentane-in-lpg"],
)
def test_unknown_gas_is_refused_when_the_campaign_is_read(
    tmp_path: Path, old: str, new: str
) -> None:
    """Once a ConfigError in the emissions step, for every campaign of the run."""
    cdir = write_campaign(tmp_path / "landing" / "c1")
    toml = cdir / "campaign.toml"
    assert old in toml.read_text()
    toml.write_text(toml.read_text().replace(old, new))
    with pytest.raises(BenchDataError) as err:
        read_campaign(cdir)
    assert err.value.rule == "unknown-gas" and Path(err.value.path) == toml
    assert "[fuels.DF80]" in str(err.value)


@pytest.mark.parametrize("dtype", [np.int16, np.int32], ids=["int16", "int32"])
def test_integer_tdms_channels_are_read_as_float(
    tmp_path: Path, cap: KnownCapture, dtype: type
) -> None:
    """Raw ADC counts (integers) in a TDMS file: numeric, so converted to float64."""
    from signals import write_tdms

    scaled = KnownCapture(
        **{
            **cap.__dict__,
            "pressure": np.rint(cap.pressure * 100.0),
            "encoder_a": np.rint(cap.encoder_a),
            "encoder_z": np.rint(cap.encoder_z),
        }
    )
    m, c = _measurement(tmp_path, cap)
    m.pressure_file.unlink()
    tdms = m.pressure_file.with_name("pressure.tdms")
    write_tdms(tdms, scaled, dtype=dtype)
    m = read_measurement(m.path, c)
    capture = read_pressure_capture(m, c)
    assert capture.pressure_bar.dtype == np.float64
    np.testing.assert_array_equal(capture.pressure_bar, scaled.pressure)
    np.testing.assert_array_equal(capture.encoder_z, scaled.encoder_z)
