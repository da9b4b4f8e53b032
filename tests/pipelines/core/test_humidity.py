"""NOx intake-humidity correction (pipelines/core/humidity.py): 40 CFR 1065.670 against ISO
8178-1's diesel k_h, and its use in the emissions row and campaign.toml."""

from pathlib import Path

import numpy as np
import polars as pl
import pytest
from signals import write_campaign

from pipelines.bench import contract as bc
from pipelines.core.errors import BenchDataError
from pipelines.core.fuels import DIESEL
from pipelines.core.humidity import (
    NO_HUMIDITY,
    h2o_mol_per_mol_from_g_per_kg_dry_air,
    nox_humidity_correction_factor,
)
from pipelines.exhaust.emissions import measurement_emissions


def _iso8178_khd(humidity_g_per_kg: np.ndarray) -> np.ndarray:
    """ISO 8178-1 diesel NOx humidity factor, k_h,D = 1 / (1 - 0.0182 (H_a - 10.71))."""
    return 1.0 / (1.0 - 0.0182 * (humidity_g_per_kg - 10.71))


def test_1065_670_agrees_with_iso_8178_khd() -> None:
    h = np.linspace(5.0, 15.0, 11)
    k = nox_humidity_correction_factor(h2o_mol_per_mol_from_g_per_kg_dry_air(h))
    np.testing.assert_allclose(k, _iso8178_khd(h), rtol=0.02)
    # both are 1 at the common reference, 10.71 g/kg dry air
    ref = float(nox_humidity_correction_factor(h2o_mol_per_mol_from_g_per_kg_dry_air(10.71)))
    assert ref == pytest.approx(1.0, abs=1e-3)
    assert float(h2o_mol_per_mol_from_g_per_kg_dry_air(10.71)) == pytest.approx(0.01694, abs=1e-4)


def _log(**extra: float) -> pl.DataFrame:
    t = np.arange(60.0)
    cols = {"time_s": t, "nox_ppm": 400.0, "co_ppm": 300.0, "co2_pct": 6.0, "o2_pct": 12.0}
    return pl.DataFrame(
        {k: np.full(t.size, v) if k != "time_s" else v for k, v in (cols | extra).items()}
    )


def test_row_corrects_nox_only_when_humidity_is_logged_or_given() -> None:
    args = (0.5, 0.0, 1690.0, 71.0, DIESEL, None)
    none = measurement_emissions(_log(), *args)
    assert (
        none["nox_humidity_correction"] == NO_HUMIDITY and none["intake_humidity_source"] == "none"
    )
    assert np.isnan(none["nox_humidity_corrected_g_per_kwh"])
    given = measurement_emissions(_log(), *args, intake_h2o_mol_per_mol=0.01)
    assert given["intake_humidity_source"] == "campaign"
    k = 9.953 * 0.01 + 0.832
    assert given["nox_humidity_correction_factor"] == pytest.approx(k)
    assert given["nox_humidity_corrected_g_per_kwh"] == pytest.approx(given["nox_g_per_kwh"] * k)
    # the intake water also enters the exhaust balance: more water, a wetter exhaust
    assert given["x_h2o_exhaust"] > none["x_h2o_exhaust"]
    logged = measurement_emissions(
        _log(intake_h2o_mol_per_mol=0.02), *args, intake_h2o_mol_per_mol=0.01
    )
    assert logged["intake_humidity_source"] == "logged"  # the log wins over campaign.toml
    assert logged["nox_humidity_correction_factor"] == pytest.approx(9.953 * 0.02 + 0.832)
    with pytest.raises(BenchDataError) as err:  # 45 % RH logged in the mole-fraction column
        measurement_emissions(_log(intake_h2o_mol_per_mol=45.0), *args, path="m/emissions.csv")
    assert err.value.rule == "implausible-concentration" and "45" in str(err.value)


def test_campaign_toml_ambient_humidity(tmp_path: Path) -> None:
    cdir = write_campaign(tmp_path / "landing" / "c1")
    assert bc.read_campaign(cdir).intake_h2o_mol_per_mol is None
    toml = cdir / "campaign.toml"
    toml.write_text(toml.read_text() + "\n[ambient]\nintake_h2o_mol_per_mol = 0.012\n")
    assert bc.read_campaign(cdir).intake_h2o_mol_per_mol == 0.012
    toml.write_text(toml.read_text().replace("= 0.012", "= 12.0"))  # g/kg, not mol/mol
    with pytest.raises(BenchDataError) as err:
        bc.read_campaign(cdir)
    assert err.value.rule == "invalid-value" and "intake_h2o_mol_per_mol" in str(err.value)
