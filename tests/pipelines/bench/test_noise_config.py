"""campaign.toml ``[noise]``: the combustion-noise meter's structure attenuation as a campaign key
(docs/bench_data.md, docs/method.md "Noise"), validated with errors naming the file, key and rule,
and used by the level."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from signals import cycle_pressure_bar, write_campaign

from pipelines.bench import contract as bc
from pipelines.combustion.noise import combustion_noise_db
from pipelines.core.errors import BenchDataError
from pipelines.core.structure_attenuation import (
    ATTENUATION_CAMPAIGN,
    ATTENUATION_DEFAULT,
    ATTENUATION_NONE,
    DEFAULT_STRUCTURE_ATTENUATION,
    validate_structure_attenuation,
)


def _campaign(tmp_path: Path, noise: str | None) -> Path:
    cdir = write_campaign(tmp_path / "landing" / "golf4-ajm-2021")
    if noise is not None:
        path = cdir / "campaign.toml"
        path.write_text(path.read_text() + "\n[noise]\n" + noise)
    return cdir


def test_default_is_the_assumed_table(tmp_path: Path) -> None:
    c = bc.read_campaign(_campaign(tmp_path, None))
    assert c.structure_attenuation == DEFAULT_STRUCTURE_ATTENUATION
    assert c.structure_attenuation_source == ATTENUATION_DEFAULT


def test_a_meters_table_and_none(tmp_path: Path) -> None:
    c = bc.read_campaign(
        _campaign(
            tmp_path,
            "structure_attenuation_hz = [50, 1000.0, 10000.0]\n"
            "structure_attenuation_db = [-120, -70.5, -85.0]\n"
            'source = "meter calibration sheet"\n',
        )
    )
    assert c.structure_attenuation == ((50.0, 1000.0, 10000.0), (-120.0, -70.5, -85.0))
    assert c.structure_attenuation_source == ATTENUATION_CAMPAIGN
    none = bc.read_campaign(
        _campaign(tmp_path / "b", "structure_attenuation_hz = []\nstructure_attenuation_db = []\n")
    )
    assert none.structure_attenuation is None
    assert none.structure_attenuation_source == ATTENUATION_NONE


@pytest.mark.parametrize(
    ("noise", "rule", "says"),
    [
        ("structure_attenuation_hz = [100.0, 1000.0]\n", "missing-key", "structure_attenuation_db"),
        (
            "structure_attenuation_hz = [100.0, 1000.0]\nstructure_attenuation_db = [-90.0]\n",
            "invalid-value",
            "has 2 values, structure_attenuation_db 1",
        ),
        (
            "structure_attenuation_hz = [100.0, 1000.0, 500.0]\n"
            "structure_attenuation_db = [-90.0, -70.0, -75.0]\n",
            "invalid-value",
            "must increase strictly: 500.0 Hz after 1000.0 Hz",
        ),
        (
            "structure_attenuation_hz = [0.0, 1000.0]\nstructure_attenuation_db = [-90.0, -70.0]\n",
            "invalid-value",
            "positive",
        ),
        (
            "structure_attenuation_hz = [100.0, 1000.0]\nstructure_attenuation_db = [-90.0, nan]\n",
            "invalid-value",
            "finite",
        ),
        (
            "structure_attenuation_hz = [100.0]\nstructure_attenuation_db = [-90.0]\n",
            "invalid-value",
            "at least 2 points",
        ),
        (
            'structure_attenuation_hz = "none"\nstructure_attenuation_db = []\n',
            "wrong-type",
            "[noise].structure_attenuation_hz",
        ),
        (
            "structure_attenuation_hz = []\nstructure_attenuation_db = []\nattenuation = 3\n",
            "unknown-key",
            "attenuation",
        ),
    ],
)
def test_bad_tables_are_refused_naming_file_key_and_rule(
    tmp_path: Path, noise: str, rule: str, says: str
) -> None:
    with pytest.raises(BenchDataError) as err:
        bc.read_campaign(_campaign(tmp_path, noise))
    assert err.value.rule == rule
    msg = str(err.value)
    assert "campaign.toml" in msg and says in msg
    if rule == "invalid-value":
        assert "[noise]" in msg


def test_validate_keeps_the_values() -> None:
    assert validate_structure_attenuation([], []) is None
    assert validate_structure_attenuation([1, 2], [3, 4]) == ((1.0, 2.0), (3.0, 4.0))


def test_the_campaign_table_sets_the_level() -> None:
    """A flat table of -60 dB is the A-weighted level minus 60 dB exactly (energy sum of the
    harmonics), and the default table differs from both."""
    phi = np.arange(-360.0, 360.0, 0.5)
    p = cycle_pressure_bar(phi, fired=True) * 1e5
    a_only = float(combustion_noise_db(phi, p, 2000.0, attenuation=None))
    flat = ((20.0, 20_000.0), (-60.0, -60.0))
    assert float(combustion_noise_db(phi, p, 2000.0, attenuation=flat)) == pytest.approx(
        a_only - 60.0, abs=1e-9
    )
    default = float(combustion_noise_db(phi, p, 2000.0))
    assert np.isfinite(default) and abs(default - (a_only - 60.0)) > 1.0
