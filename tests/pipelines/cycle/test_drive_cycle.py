"""WLTC class selection, trace loading and distances against GTR 15 and pipelines/data/README.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pipelines.core.errors import ConfigError
from pipelines.cycle.wltc import (
    WLTC_DISTANCE_KM,
    acceleration_mps2,
    cycle_distance_km,
    load_wltc_cycle,
    phase_summary,
    power_to_mass_ratio_w_per_kg,
    with_driven_speed,
    wltc_class,
)

# pipelines/data/README.md: per-phase distance [km] and v_max [km/h] (independent check table).
README_PHASES = {
    "3b": [
        ("low", 589, 3.0945, 56.5),
        ("medium", 433, 4.7559, 76.6),
        ("high", 455, 7.1617, 97.4),
        ("extra_high", 323, 8.2541, 131.3),
    ],
    "3a": [
        ("low", 589, 3.0945, 56.5),
        ("medium", 433, 4.7210, 76.6),
        ("high", 455, 7.1239, 97.4),
        ("extra_high", 323, 8.2541, 131.3),
    ],
    "2": [
        ("low", 589, 3.1006, 51.4),
        ("medium", 433, 4.7373, 74.7),
        ("high", 455, 6.7918, 85.2),
        ("extra_high", 323, 8.0194, 123.1),
    ],
    "1": [("low", 589, 3.3301, 49.1), ("medium", 433, 4.7674, 64.4), ("low", 589, 3.3301, 49.1)],
}
README_TOTAL_KM = {"3b": 23.2663, "3a": 23.1936, "2": 22.6491, "1": 11.4277}
# Speed sums kept as checksums by JRCSTU/wltp (README): sum of v in km/h over the trace.
WLTP_SPEED_SUMS = {"3b": 83758.6, "3a": 83496.9, "2": 81536.9, "1": 41139.6}
ROWS = {"1": 1612, "2": 1801, "3a": 1801, "3b": 1801}


@pytest.mark.parametrize(
    ("pmr", "v_max", "expected"),
    [
        (10.0, 100.0, "1"),
        (22.0, 150.0, "1"),  # boundary belongs to class 1 (PMR <= 22)
        (22.01, 150.0, "2"),
        (34.0, 150.0, "2"),  # boundary belongs to class 2 (PMR <= 34)
        (34.01, 150.0, "3b"),
        (34.01, 119.9, "3a"),
        (68.7, 119.99, "3a"),
        (68.7, 120.0, "3b"),  # v_max >= 120 km/h -> 3b
        (68.7, 195.0, "3b"),  # the paper's Golf IV
    ],
)
def test_wltc_class_boundaries(pmr: float, v_max: float, expected: str) -> None:
    assert wltc_class(pmr, v_max) == expected


def test_golf_pmr_and_class() -> None:
    pmr = power_to_mass_ratio_w_per_kg(85.0, 1237.0)
    assert pmr == pytest.approx(68.7, abs=0.05)  # docs/method.md §1: 68.7 W/kg
    assert wltc_class(pmr, 195.0) == "3b"


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_wltc_class_rejects_bad_input(bad: float) -> None:
    with pytest.raises(ValueError):
        wltc_class(bad, 150.0)
    with pytest.raises(ValueError):
        wltc_class(50.0, bad)


def test_acceleration_forward_difference_by_hand() -> None:
    a = acceleration_mps2([0.0, 3.6, 10.8, 10.8])
    np.testing.assert_allclose(a, [1.0, 2.0, 0.0, 0.0])


@pytest.mark.parametrize("cls", ["1", "2", "3a", "3b"])
def test_trace_phases_distances_and_maxima(cls: str) -> None:
    cyc = load_wltc_cycle(cls)
    assert cyc.columns == ["wltc_class", "time_s", "speed_kmh", "accel_mps2", "phase"]
    assert cyc.height == ROWS[cls]
    assert set(cyc["wltc_class"].unique()) == {cls}
    v = cyc["speed_kmh"].to_numpy()
    assert v.sum() == pytest.approx(WLTP_SPEED_SUMS[cls], abs=0.05)
    assert cycle_distance_km(v) == pytest.approx(README_TOTAL_KM[cls], abs=5e-5)
    # trapezoid rule agrees because the trace starts and ends at standstill
    assert np.trapezoid(v, dx=1.0) / 3600 == pytest.approx(cycle_distance_km(v), rel=1e-12)
    # acceleration integrates back to the speed trace
    np.testing.assert_allclose(
        v[0] + 3.6 * np.cumsum(cyc["accel_mps2"].to_numpy())[:-1], v[1:], atol=1e-9
    )
    summary = phase_summary(cyc)
    phases = summary.filter(summary["phase"] != "total")
    expected = README_PHASES[cls]
    assert phases.height == len(expected)
    for row, (name, dur, dist, vmax) in zip(phases.iter_rows(named=True), expected, strict=True):
        assert row["phase"] == name
        assert row["duration_s"] == dur
        assert row["distance_km"] == pytest.approx(dist, abs=5e-5)
        assert row["v_max_kmh"] == pytest.approx(vmax)
    total = summary.filter(summary["phase"] == "total").row(0, named=True)
    assert total["duration_s"] == ROWS[cls] - 1
    assert total["distance_km"] == pytest.approx(README_TOTAL_KM[cls], abs=5e-5)


def test_unknown_class_and_bad_file(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown WLTC class"):
        load_wltc_cycle("4")
    bad = tmp_path / "cycles.csv"
    bad.write_text("class,time_s,speed_kmh\n3b,0,0.0\n")
    with pytest.raises(ConfigError) as info:
        load_wltc_cycle("3b", path=bad)
    assert info.value.key == "wltc-columns"
    gap = tmp_path / "gap.csv"
    gap.write_text("class,time_s,speed_kmh,phase\n3b,0,0.0,low\n3b,2,0.0,low\n")
    with pytest.raises(ConfigError) as info:
        load_wltc_cycle("3b", path=gap)
    assert info.value.key == "wltc-sampling"
    with pytest.raises(ConfigError) as info:
        load_wltc_cycle("2", path=gap)
    assert info.value.key == "wltc-class"


def test_distance_constants_and_driven_speed() -> None:
    for cls, km in README_TOTAL_KM.items():
        assert WLTC_DISTANCE_KM[cls] == km
        assert cycle_distance_km(load_wltc_cycle(cls)["speed_kmh"].to_numpy()) == pytest.approx(
            km, abs=5e-5
        )
    cyc = load_wltc_cycle("3b")
    scaled = with_driven_speed(cyc, cyc["speed_kmh"].to_numpy() * 0.9)
    np.testing.assert_allclose(scaled["accel_mps2"].to_numpy(), 0.9 * cyc["accel_mps2"].to_numpy())
    assert scaled.columns == cyc.columns
    with pytest.raises(ValueError):
        with_driven_speed(cyc, np.zeros(3))
