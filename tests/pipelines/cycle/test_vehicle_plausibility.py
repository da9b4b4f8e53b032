"""The vehicle TOML refuses unknown keys (typos) and implausible values with the file and the key;
the bundled vehicles still load."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

import pytest

from pipelines.core.errors import ConfigError
from pipelines.cycle.vehicle import default_vehicle_path, load_vehicle, parse_vehicle

VEHICLES = sorted((Path(default_vehicle_path()).parent).glob("*.toml"))


def _doc() -> dict[str, Any]:
    return tomllib.loads(default_vehicle_path().read_text(encoding="utf-8"))


@pytest.mark.parametrize("path", VEHICLES, ids=[p.name for p in VEHICLES])
def test_bundled_vehicles_load(path: Path) -> None:
    assert load_vehicle(path).engine.rated_power_kw > 0


@pytest.mark.parametrize(
    ("table", "key", "value", "where"),
    [
        ("transmission", "gear_ratio", [3.0, 2.0], "transmission.gear_ratio"),
        ("vehicle", "v_max_kph", 190.0, "vehicle.v_max_kph"),
        ("engine", "rated_power_hp", 115.0, "engine.rated_power_hp"),
        ("bench", "n_operating_point", 7, "bench.n_operating_point"),
        ("tyre", "widht_mm", 195.0, "tyre.widht_mm"),
        ("road_load", "drag_coeff", 0.3, "road_load.drag_coeff"),
        (None, "tyres", {"width_mm": 195.0}, "vehicle TOML.tyres"),
    ],
)
def test_unknown_key_is_refused_with_file_and_key(
    table: str | None, key: str, value: Any, where: str
) -> None:
    doc = copy.deepcopy(_doc())
    (doc[table] if table else doc)[key] = value
    with pytest.raises(ConfigError) as info:
        parse_vehicle(doc, Path("typo.toml"))
    assert info.value.key == where
    assert "typo.toml" in str(info.value) and "unknown keys" in str(info.value)


def test_documentation_keys_are_allowed() -> None:
    doc = copy.deepcopy(_doc())
    doc["engine"]["notes"] = "bench engine, serial 42"
    doc["transmission"]["gear_ratios_note"] = "measured"
    assert parse_vehicle(doc, Path("ok.toml")).n_gears == 6


@pytest.mark.parametrize(
    ("table", "key", "value"),
    [
        ("vehicle", "mass_running_order_kg", 1.237),  # t for kg
        ("vehicle", "v_max_kmh", 1950.0),
        ("tyre", "rim_in", 381.0),  # mm for inches
        ("transmission", "final_drive_ratio", 33.89),
        ("transmission", "driveline_efficiency", 0.092),
    ],
)
def test_implausible_value_is_refused_with_file_and_key(table: str, key: str, value: Any) -> None:
    doc = copy.deepcopy(_doc())
    doc[table][key] = value
    if key == "mass_running_order_kg":
        doc["vehicle"]["max_laden_mass_kg"] = 1.78
    with pytest.raises(ConfigError) as info:
        parse_vehicle(doc, Path("odd.toml"))
    assert info.value.key == f"{table}.{key}"
    assert "outside" in str(info.value) and "odd.toml" in str(info.value)
