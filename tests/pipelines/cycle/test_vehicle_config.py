"""Vehicle TOML validation, the bundled Golf IV AJM default, derived quantities, bad input."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl
import pytest

from pipelines.core.errors import ConfigError
from pipelines.cycle.dynamics import engine_speed_rpm
from pipelines.cycle.vehicle import (
    CoastdownRoadLoad,
    default_vehicle_path,
    gtr15_test_mass_kg,
    load_vehicle,
    parse_vehicle,
    to_gearshift_vehicle,
)


def bundled_doc() -> dict[str, Any]:
    return tomllib.loads(default_vehicle_path().read_text())


def test_default_vehicle_is_the_papers_golf() -> None:
    v = load_vehicle()
    # paper Table 2 and Table 5
    assert v.v_max_kmh == 195.0
    assert v.mass_running_order_kg == 1237.0
    assert v.n_gears == 6
    assert v.tyre.label == "195/65 R15"
    assert v.engine.rated_power_kw == 85.0
    assert v.engine.rated_speed_rpm == 4000.0
    # full-load curve: 285 N m at 1900 rpm; power at 4000 rpm is the rated 85 kW (+-1 %)
    assert float(v.engine.full_load_torque_nm(1900.0)) == pytest.approx(285.0)
    assert max(v.engine.full_load.torque_nm) == pytest.approx(285.0)
    p_rated = float(v.engine.full_load_torque_nm(4000.0)) * 4000.0 * np.pi / 30e3
    assert p_rated == pytest.approx(85.0, rel=0.01)
    # Eq. 16 and docs/method.md §2
    assert v.dynamic_radius_m == pytest.approx(0.3077, abs=5e-5)
    assert v.pmr_w_per_kg == pytest.approx(68.7, abs=0.05)
    assert v.wltc_class == "3b"
    # GTR 15 test mass by hand: 1237 + 25 + 0.15 (1780 - 1237 - 25) = 1339.7
    assert v.test_mass_kg == pytest.approx(1339.7)
    assert v.bench.n_operating_points == 7
    # the bench minimum torque stays below full load everywhere on the curve's speeds
    speeds = np.asarray(v.engine.full_load.speed_rpm)
    assert np.all(v.bench.min_torque_nm(speeds) < v.engine.full_load_torque_nm(speeds))


def test_every_number_in_the_bundled_toml_has_a_source() -> None:
    missing: list[str] = []

    def walk(table: dict[str, Any], prefix: str) -> None:
        for key, val in table.items():
            if isinstance(val, dict):
                walk(val, f"{prefix}{key}.")
            elif (isinstance(val, int | float) and not isinstance(val, bool)) or (
                isinstance(val, list) and val and isinstance(val[0], int | float)
            ):
                src = table.get(f"{key}_source")
                if not (isinstance(src, str) and src.strip()):
                    missing.append(prefix + key)

    walk(bundled_doc(), "")
    assert missing == []


def test_gtr15_test_mass_rule() -> None:
    assert gtr15_test_mass_kg(1000.0, 1500.0) == pytest.approx(1000 + 25 + 0.15 * 475)
    assert gtr15_test_mass_kg(1000.0, 1500.0, optional_equipment_kg=20.0) == pytest.approx(
        1045 + 0.15 * 455
    )
    # explicit test mass wins
    doc = bundled_doc()
    doc["vehicle"]["test_mass_kg"] = 1400.0
    assert parse_vehicle(doc, Path("x.toml")).test_mass_kg == 1400.0


def test_ndv_is_eq14() -> None:
    v = load_vehicle()
    i_tot = np.asarray(v.gear_ratios) * v.final_drive_ratio
    n_at_1kmh = engine_speed_rpm(1.0 / 3.6, i_tot, v.dynamic_radius_m)
    np.testing.assert_allclose(v.ndv_rpm_per_kmh, n_at_1kmh, rtol=1e-12)
    # by hand for 1st gear: 60 * 3.778 * 3.389 / (2 pi 0.30773 * 3.6)
    assert v.ndv_rpm_per_kmh[0] == pytest.approx(60 * 3.778 * 3.389 / (2 * np.pi * 0.3077325 * 3.6))


def test_mass_factor_fallback_and_inertias() -> None:
    v = load_vehicle()
    i_tot = np.asarray(v.gear_ratios) * v.final_drive_ratio
    np.testing.assert_allclose(v.mass_factor_per_gear(), 1.04 + 0.0025 * i_tot**2)
    doc = bundled_doc()
    doc["inertia"] = {"wheels_kg_m2": 3.0, "powertrain_kg_m2": 0.25}
    vi = parse_vehicle(doc, Path("x.toml"))
    den = vi.dynamic_radius_m**2 * vi.test_mass_kg
    expected = 1 + 3.0 / den + 0.25 * 0.92 * 3.389**2 / den * np.asarray(vi.gear_ratios) ** 2
    np.testing.assert_allclose(vi.mass_factor_per_gear(), expected)


def test_coastdown_road_load_parses() -> None:
    doc = bundled_doc()
    doc["road_load"] = {
        "kind": "coastdown",
        "f0_n": 130.0,
        "f1_n_per_kmh": 0.2,
        "f2_n_per_kmh2": 0.033,
    }
    v = parse_vehicle(doc, Path("x.toml"))
    assert isinstance(v.road_load, CoastdownRoadLoad)
    assert v.road_load_coefficients() == (130.0, 0.2, 0.033)


def test_physical_to_coastdown_coefficients_by_hand() -> None:
    v = load_vehicle()
    f0, f1, f2 = v.road_load_coefficients()
    assert f0 == pytest.approx(1339.7 * 9.80665 * 0.010)
    assert f1 == 0.0
    assert f2 == pytest.approx(0.5 * 1.2 * 0.31 * 0.9 * 1.444 * 1.735 / 3.6**2)


def _mutate(path: str, value: Any) -> dict[str, Any]:
    doc = copy.deepcopy(bundled_doc())
    section, key = path.split(".")
    if value is _DELETE:
        del doc[section][key]
    else:
        doc[section][key] = value
    return doc


_DELETE = object()


@pytest.mark.parametrize(
    ("path", "value", "key", "detail"),
    [
        ("vehicle.mass_running_order_kg", _DELETE, "vehicle.mass_running_order_kg", "missing"),
        ("vehicle.mass_running_order_kg", -5.0, "vehicle.mass_running_order_kg", "positive"),
        ("vehicle.mass_running_order_kg", "heavy", "vehicle.mass_running_order_kg", "number"),
        ("vehicle.max_laden_mass_kg", 1000.0, "vehicle.max_laden_mass_kg", "below"),
        ("tyre.width_mm", 0, "tyre.width_mm", "positive"),
        ("transmission.gear_ratios", [3.7, 2.0, 2.5], "transmission.gear_ratios", "decreasing"),
        ("transmission.driveline_efficiency", 1.2, "transmission.driveline_efficiency", "at most"),
        ("road_load.kind", "magic", "road_load.kind", "physical"),
        (
            "engine.full_load_speed_rpm",
            [800.0, 700.0] + [1000.0] * 10,
            "engine.full_load_speed_rpm",
            "increasing",
        ),
        ("engine.full_load_torque_nm", [100.0, 200.0], "engine.full_load_torque_nm", "values"),
        ("engine.rated_power_kw", 120.0, "engine.full_load_torque_nm", "rated_power_kw"),
        ("engine.max_torque_nm", 320.0, "engine.full_load_torque_nm", "max_torque_nm"),
        ("engine.idle_speed_rpm", 5000.0, "engine.rated_speed_rpm", "idle"),
        ("bench.min_torque_nm", [-1.0] * 9, "bench.min_torque_nm", "negative"),
        ("bench.n_operating_points", 0, "bench.n_operating_points", "positive integer"),
        ("bench.grid_speed_step_rpm", 0.0, "bench.grid_speed_step_rpm", "positive"),
    ],
)
def test_bad_input_raises_config_error(path: str, value: Any, key: str, detail: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_vehicle(_mutate(path, value), Path("bad.toml"))
    assert info.value.key == key
    assert detail in str(info.value)
    assert "bad.toml" in str(info.value)


def test_missing_table_bad_syntax_missing_file(tmp_path: Path) -> None:
    doc = bundled_doc()
    del doc["engine"]
    with pytest.raises(ConfigError) as info:
        parse_vehicle(doc, Path("x.toml"))
    assert info.value.key == "engine"
    broken = tmp_path / "broken.toml"
    broken.write_text("[vehicle\nname = 1")
    with pytest.raises(ConfigError) as info:
        load_vehicle(broken)
    assert info.value.key == "toml-syntax"
    with pytest.raises(ConfigError) as info:
        load_vehicle(tmp_path / "nope.toml")
    assert info.value.key == "file"


def test_load_vehicle_from_a_user_file(tmp_path: Path) -> None:
    text = (
        default_vehicle_path()
        .read_text()
        .replace("mass_running_order_kg = 1237.0", "mass_running_order_kg = 1300.0")
    )
    p = tmp_path / "mine.toml"
    p.write_text(text)
    v = load_vehicle(p)
    assert v.mass_running_order_kg == 1300.0
    assert v.source_path == str(p)


def test_to_gearshift_vehicle() -> None:
    from pipelines.cycle.gearshift.model import GearshiftVehicle

    v = load_vehicle()
    gv = to_gearshift_vehicle(v)
    assert isinstance(gv, GearshiftVehicle)
    assert gv.wltc_class == "3b"
    assert (gv.rated_power_kw, gv.rated_speed_rpm, gv.idle_speed_rpm) == (85.0, 4000.0, 900.0)
    assert (gv.test_mass_kg, gv.mass_running_order_kg) == (pytest.approx(1339.7), 1237.0)
    np.testing.assert_allclose(gv.ndv_rpm_per_kmh, v.ndv_rpm_per_kmh)
    assert (gv.f0_n, gv.f1_n_per_kmh, gv.f2_n_per_kmh2) == v.road_load_coefficients()
    # P = T omega at the curve's speeds; the maximum is the rated power at the rated speed
    np.testing.assert_allclose(
        gv.full_load_power_kw,
        np.asarray(v.engine.full_load.torque_nm) * gv.full_load_speed_rpm * np.pi / 30e3,
    )
    assert gv.full_load_speed_rpm[np.argmax(gv.full_load_power_kw)] == 4000.0
    assert gv.n_lim_rpm == v.engine.max_speed_rpm


def test_rotating_mass_model_is_a_vehicle_key() -> None:
    from pipelines.cycle.engine_trace import back_calculate_engine_trace

    default = parse_vehicle(bundled_doc(), Path("v.toml"))
    assert default.rotating_mass_model == "paper"  # today's behaviour: Eq. 13
    i0, ig1 = default.final_drive_ratio, default.gear_ratios[0]
    assert default.mass_factor_per_gear()[0] == pytest.approx(1.04 + 0.0025 * (i0 * ig1) ** 2)
    doc = bundled_doc()
    doc["inertia"] = {"rotating_mass_model": "gtr15"}
    gtr = parse_vehicle(doc, Path("v.toml"))
    assert gtr.wheel_inertia_kg_m2 is None
    assert gtr.mass_factor_per_gear().tolist() == [1.03] * gtr.n_gears
    # the dynamics use it: inertia force = 1.03 m a in every gear, the rest unchanged
    cycle = {"time_s": [0.0, 1.0, 2.0], "speed_kmh": [10.0, 20.0, 30.0], "accel_mps2": [1.0] * 3}
    frame = pl.DataFrame(cycle)
    gears, clutch = [1, 2, 3], [False] * 3
    t_gtr = back_calculate_engine_trace(frame, gtr, gears, clutch)
    t_paper = back_calculate_engine_trace(frame, default, gears, clutch)
    assert t_gtr["force_inertia_n"].to_list() == pytest.approx([1.03 * gtr.test_mass_kg] * 3)
    assert t_gtr["force_aero_n"].to_list() == t_paper["force_aero_n"].to_list()
    assert t_paper["mass_factor"].to_list() == pytest.approx(default.mass_factor_per_gear()[:3])
    doc["inertia"] = {"rotating_mass_model": "1.03"}
    with pytest.raises(ConfigError, match=r"inertia\.rotating_mass_model"):
        parse_vehicle(doc, Path("v.toml"))
