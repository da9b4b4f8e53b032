"""The 125 GTR 15 gear-shift verification cases (UNECE tool, HORIBA MATLAB port): every second's
gear, the clutch rules the reference applies, and the ``case_result.txt`` quantities."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import polars as pl
import pytest
from shared_data import SHARED_DATA

from pipelines.core.errors import BenchDataError
from pipelines.cycle.downscaling import DOWNSCALING_PARAMETERS, round_half_up
from pipelines.cycle.gearshift.model import GearshiftResult
from pipelines.cycle.gearshift.suite import (
    SuiteCase,
    expected_gears,
    expected_summary,
    load_suite,
    read_table,
    run_case,
)

SUITE = SHARED_DATA / "gearshift_reference"
pytestmark = pytest.mark.skipif(not SUITE.is_dir(), reason="verification suite not available")

# case_result.txt prints each figure with a fixed number of decimals: compare to half a unit of
# the last printed digit (plus float noise).
PRINTED_TOLERANCE = {
    "r_max": 5e-4,
    "v_sum": 0.05,
    "v_max": 0.05,
    "d_cycle": 0.05,
    "g_avg": 5e-5,
    "v_x_g_sum": 0.05,
    "n_max1": 5e-3,
    "n_max2": 5e-3,
    "n_max3": 5e-3,
    "n_max": 5e-3,
    "v_max_c": 0.05,
    "v_max_v": 0.05,
    "g_v_max": 0.0,
    "n_min1": 5e-3,
    "n_min12": 5e-3,
    "n_min2d": 5e-3,
    "n_min2": 5e-3,
    "n_min3": 5e-3,
}


@pytest.fixture(scope="module")
def suite() -> list[SuiteCase]:
    return load_suite(SUITE)


@pytest.fixture(scope="module")
def results(suite: list[SuiteCase]) -> dict[int, GearshiftResult]:
    return {c.case: run_case(c) for c in suite}


def test_all_125_cases_every_second(results: dict[int, GearshiftResult]) -> None:
    matched_cases = 0
    matched_s = 0
    total_s = 0
    failures = []
    for case, r in results.items():
        exp = expected_gears(SUITE, case, r.gear.size)
        same = exp == r.gear
        matched_s += int(same.sum())
        total_s += same.size
        if same.all():
            matched_cases += 1
        else:
            failures.append((case, np.flatnonzero(~same)[:5].tolist()))
    print(f"cases matched: {matched_cases}/{len(results)}, seconds matched: {matched_s}/{total_s}")
    assert len(results) == 125
    assert matched_cases == 125, failures


def test_case_result_quantities(results: dict[int, GearshiftResult]) -> None:
    exp = expected_summary(SUITE)
    cases = exp["case"].to_numpy().astype(int)
    bad = []
    for col, tol in PRINTED_TOLERANCE.items():
        ours = np.array([results[c].summary[col] for c in cases])
        ref = exp[col].to_numpy()
        off = np.flatnonzero(np.abs(ours - ref) > tol + 1e-9)
        bad += [(col, int(cases[i]), ours[i], ref[i]) for i in off]
    assert not bad


def test_f_dsc_column_is_the_reference_quirk(results: dict[int, GearshiftResult]) -> None:
    """The reference prints f_dsc = 0 for every case: its class switch expects 'CLASS_3B' while the
    suite says 'class 3b', so it never computes the factor. We report the GTR value instead and
    check it against Annex 1 §8.3 applied to the reference's own r_max."""
    exp = expected_summary(SUITE)
    assert (exp["f_dsc"].to_numpy() == 0).all()
    case_tab = read_table(SUITE / "case.txt")
    cls = dict(zip(case_tab["case"].cast(int), case_tab["class"], strict=True))
    n_nonzero = 0
    for case, r_ref in zip(exp["case"].cast(int), exp["r_max"], strict=True):
        label = cls[case].split()[-1]
        _, _, _, r0, a1, b1 = DOWNSCALING_PARAMETERS[label]
        f_raw = a1 * r_ref + b1 if r_ref >= r0 else 0.0
        ours = results[case].summary["f_dsc"]
        # r_max is printed to 3 decimals: a1 * 0.0005 < 0.0004 of slack on f; near the 0.01
        # threshold (§8.3: not applied) the printed r_max cannot decide, either side is right
        near_threshold = abs(f_raw - 0.01) < 1e-3
        if f_raw > 0.01 or near_threshold:
            assert abs(ours - float(round_half_up(f_raw, 3))) <= 1.01e-3 or (
                near_threshold and ours == 0
            )
        else:
            assert ours == 0
        n_nonzero += f_raw > 0.01
    assert n_nonzero >= 30  # the suite exercises downscaling in many cases


def test_clutch_states_the_reference_applies(
    suite: list[SuiteCase], results: dict[int, GearshiftResult]
) -> None:
    """1st gear before moving off is shown as gear 1 with the clutch disengaged; gear 1 or 2 at
    standstill or below idle speed when stopping is driven with the clutch disengaged."""
    for c in suite:
        r = results[c.case]
        v = r.speed_kmh
        moving_off = (r.gear == 1) & (v < 1)
        assert moving_off.any()
        assert r.clutch_disengaged[moving_off].all(), c.case
        # neutral at standstill everywhere else
        still = (v < 1) & ~moving_off
        assert (r.gear[still] == 0).all(), c.case
        # every start from standstill engages 1st at least one second before the speed rises
        starts = np.flatnonzero((v[1:] >= 1) & (v[:-1] < 1)) + 1
        for s in starts:
            assert r.gear[s - 1] == 1 and r.clutch_disengaged[s - 1], (c.case, s)
        # 2nd gear below n_idle in a deceleration: clutch disengaged (Annex 2 §4(e))
        dec = np.append(np.diff(v) < 0, False)
        idle = round(c.vehicle.idle_speed_rpm / 10) * 10
        low2 = dec & (r.gear == 2) & (v * c.vehicle.ndv_rpm_per_kmh[1] < 0.9 * idle) & (v >= 1)
        assert r.clutch_disengaged[low2].all(), c.case


def test_downscaling_switches_exercised(suite: list[SuiteCase]) -> None:
    """The suite covers: f_dsc <= 0.01 given (not applied), f_dsc just above 0.01, capping with
    distance compensation in every class, and a case with downscaling switched off."""
    given = {c.case: c.options for c in suite}
    assert given[82].f_dsc == 0.01 and given[82].do_dsc
    assert given[7].f_dsc == 0.012 and given[7].do_dsc
    capped = [c for c in suite if c.options.do_cap and c.options.do_cmp]
    assert {c.vehicle.wltc_class for c in capped} == {"1", "2", "3a", "3b"}
    assert not given[122].do_dsc and given[122].f_dsc > 0 and given[122].supp0
    # n_min_drive overrides: set, up/down and start-phase values up to t = 390 s
    o = given[124]
    assert (o.n_min3a_rpm, o.n_min3d_rpm, o.n_min3as_rpm, o.n_min3ds_rpm) == (
        1350,
        1300,
        1450,
        1450,
    )
    assert o.t_start_phase_s == 390 and given[125].n_min3ds_rpm == 0


def test_not_applied_at_one_percent(results: dict[int, GearshiftResult], suite) -> None:
    """Annex 1 §8.3: f_dsc = 0.010 leaves the trace unchanged, 0.012 changes it."""
    trace = {c.case: c.speed_kmh for c in suite}
    assert np.array_equal(results[82].speed_kmh, trace[82])
    assert not np.array_equal(results[7].speed_kmh, trace[7])
    assert results[7].summary["f_dsc_applied"] == pytest.approx(0.012)


def test_cli_writes_both_tables(tmp_path: Path) -> None:
    from cyclebench import cmd_gearshift

    parser = argparse.ArgumentParser()
    cmd_gearshift.register(parser.add_subparsers())
    out = tmp_path / "gears.parquet"
    args = parser.parse_args(
        ["gearshift", "--suite", str(SUITE), "--out", str(out), "--cases", "1,122"]
    )
    assert args.func(args) == 0
    per_s = pl.read_parquet(out)
    assert per_s.columns == [
        "case",
        "time_s",
        "speed_kmh",
        "gear",
        "clutch_disengaged",
        "engine_speed_rpm",
    ]
    assert sorted(per_s["case"].unique().to_list()) == [1, 122]
    summ = pl.read_parquet(tmp_path / "gears.summary.parquet")
    assert summ.height == 2 and "g_avg" in summ.columns
    g1 = per_s.filter(pl.col("case") == 1)["gear"].to_numpy()
    assert np.array_equal(g1, expected_gears(SUITE, 1, g1.size))
    bad = parser.parse_args(
        ["gearshift", "--suite", str(SUITE), "--out", str(out), "--cases", "999"]
    )
    assert bad.func(bad) == 2


def test_inconsistent_vehicle_is_refused_with_the_case(suite: list[SuiteCase]) -> None:
    from dataclasses import replace

    c = suite[0]
    bad = replace(c, vehicle=replace(c.vehicle, ndv_rpm_per_kmh=c.vehicle.ndv_rpm_per_kmh[::-1]))
    with pytest.raises(BenchDataError) as err:
        run_case(bad)
    assert err.value.rule == "invalid-case" and "case 1" in str(err.value)


def test_reader_refuses_broken_tables(tmp_path: Path) -> None:
    with pytest.raises(BenchDataError) as err:
        load_suite(tmp_path)
    assert err.value.rule == "missing-table"
    (tmp_path / "case.txt").write_text("case, veh\n 1, 1\n")
    with pytest.raises(BenchDataError) as err:
        load_suite(tmp_path)
    assert err.value.rule == "missing-column"
