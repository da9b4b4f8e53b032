"""Coverage of the operating points (pipelines/cycle/coverage.py), by hand on a toy trace."""

import math

import polars as pl
import pytest

from pipelines.cycle.coverage import (
    coverage_summary,
    operating_point_coverage,
    seconds_per_operating_point,
)

NAN = math.nan
# second: (speed rpm, torque N m, in traction, below min torque, power kW, speed km/h)
TOY = [
    (800.0, NAN, False, False, NAN, 0.0),  # 0 standstill
    (1100.0, 20.0, True, False, 2.0, 36.0),  # 1 cell A
    (1200.0, 30.0, True, False, 3.0, 36.0),  # 2 cell A
    (1400.0, 50.0, True, False, 7.0, 36.0),  # 3 cell B
    (1300.0, 40.0, True, False, 5.0, 36.0),  # 4 cell B: both lower bounds inclusive
    (1600.0, 50.0, True, False, 8.0, 36.0),  # 5 counted, outside: B's upper speed bound excluded
    (1100.0, 5.0, True, True, 0.5, 36.0),  # 6 below the bench minimum: not counted, has work
    (2000.0, 100.0, True, False, 20.0, 36.0),  # 7 counted, in no OP cell
    (1500.0, NAN, False, False, NAN, 36.0),  # 8 braking
    (800.0, NAN, False, False, NAN, 0.0),  # 9 standstill
]
OPS = pl.DataFrame(
    {
        "op": ["pA", "pB"],
        "speed_low_rpm": [1000.0, 1300.0],
        "speed_high_rpm": [1300.0, 1600.0],
        "torque_low_nm": [0.0, 40.0],
        "torque_high_nm": [40.0, 80.0],
    }
)


def _trace() -> pl.DataFrame:
    cols = ("engine_speed_rpm", "engine_torque_nm", "in_traction", "below_min_torque")
    cols += ("engine_power_kw", "speed_kmh")
    return pl.DataFrame([dict(zip(cols, r, strict=True)) for r in TOY])


def test_seconds_fall_in_the_cells_by_hand() -> None:
    labels = seconds_per_operating_point(_trace(), OPS).to_list()
    assert labels == [None, "pA", "pA", "pB", "pB", None, None, None, None, None]


def test_three_coverages_by_hand() -> None:
    cov = operating_point_coverage(_trace(), OPS)
    assert cov["op"].to_list() == ["pA", "pB"]
    assert cov["covered_seconds"].to_list() == [2, 2]
    assert cov["positive_work_kwh"].to_list() == pytest.approx([5.0 / 3600, 12.0 / 3600])
    row = cov.row(0, named=True)
    assert (row["counted_seconds"], row["cycle_seconds"]) == (6, 10)  # seconds 1-5 and 7
    # positive work: every second with P > 0, counted or not (2+3+7+5+8+0.5+20 kW s)
    assert row["cycle_positive_work_kwh"] == pytest.approx(45.5 / 3600)
    assert row["cycle_distance_km"] == pytest.approx(8 * 36.0 / 3600)
    summary = coverage_summary(cov)
    assert summary["counted_seconds_covered_pct"] == pytest.approx(100 * 4 / 6)
    assert summary["cycle_time_covered_pct"] == pytest.approx(40.0)
    assert summary["positive_work_covered_pct"] == pytest.approx(100 * 17 / 45.5)
    only_b = coverage_summary(cov, ["pB"])
    assert only_b["covered_seconds"] == 2
    assert only_b["positive_work_covered_pct"] == pytest.approx(100 * 12 / 45.5)


def _mode_trace() -> pl.DataFrame:
    """Six seconds: standstill, pulling, braking in gear, clutch open, neutral rolling, pulling
    below the bench minimum (still powered)."""
    return pl.DataFrame(
        {
            "gear": [0, 2, 3, 2, 0, 1],
            "clutch_disengaged": [False, False, False, True, False, False],
            "speed_kmh": [0.0, 30.0, 40.0, 20.0, 10.0, 8.0],
            "in_traction": [False, True, False, False, False, True],
            "engine_power_kw": [NAN, 10.0, NAN, NAN, NAN, 0.4],
        }
    )


def test_every_second_has_one_mode() -> None:
    from pipelines.cycle.coverage import second_modes

    modes = second_modes(_mode_trace()).to_list()
    assert modes == ["idle", "powered", "overrun", "idle", "idle", "powered"]


def test_whole_cycle_truth_by_hand_on_a_toy_map() -> None:
    """Idle at the map's zero-torque rate, overrun at nothing, powered at the map's rate."""
    import numpy as np

    from pipelines.core.engine_map import EngineMap
    from pipelines.cycle.op_selection import whole_cycle_mass_g

    speed = np.array([500.0, 3000.0])
    torque = np.array([0.0, 100.0])
    # fuel = 0.1 + 0.001 T g/s at any speed: bilinear is exact
    fuel = np.array([[0.1, 0.2], [0.1, 0.2]])
    emap = EngineMap(speed, torque, {"fuel": fuel})
    trace = _mode_trace().with_columns(
        engine_speed_rpm=pl.Series([800.0, 1500.0, 1500.0, 800.0, 800.0, 1000.0]),
        engine_torque_nm=pl.Series([NAN, 50.0, NAN, NAN, NAN, 4.0]),
    )
    # three idle seconds at 0.1, the pull at 0.15, the pull below the minimum at 0.104
    assert whole_cycle_mass_g(trace, emap)["fuel"] == pytest.approx(3 * 0.1 + 0.15 + 0.104)
    # without fuel cut-off the overrun second runs at zero torque too
    assert whole_cycle_mass_g(trace, emap, overrun="idle")["fuel"] == pytest.approx(0.654)
