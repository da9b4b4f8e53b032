"""The drive-cycle half as Dagster assets, in process, and `cyclebench run` end to end."""

import os
import subprocess
import sys
from pathlib import Path

import duckdb
import polars as pl
import pytest
from drive_cycle_group import materialize_drive_cycle

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def warehouse(tmp_path_factory: pytest.TempPathFactory) -> Path:
    wh = tmp_path_factory.mktemp("cycle_wh")
    result = materialize_drive_cycle(wh)
    assert result.success
    checks = {e.check_name: e.passed for e in result.get_asset_check_evaluations()}
    assert checks == {
        "drive_cycle_distance": True,
        "torque_within_full_load": True,
        "force_balance": True,
        "cell_shares_sum_to_100": True,
        "operating_points_in_their_cells": True,
    }
    return wh


def test_drive_cycle_artefact_is_class_3b_with_published_distance(warehouse: Path) -> None:
    cycle = pl.read_parquet(warehouse / "drive_cycle" / "data.parquet")
    assert set(cycle.columns) >= {"wltc_class", "time_s", "speed_kmh", "accel_mps2", "phase"}
    assert cycle["wltc_class"].unique().to_list() == ["3b"]  # 85 kW / 1237 kg = 68.7 W/kg, 195 km/h
    assert cycle.height == 1801
    assert cycle["speed_kmh"].sum() / 3600 == pytest.approx(23.2663, abs=5e-5)


def test_engine_trace_columns_and_marking(warehouse: Path) -> None:
    trace = pl.read_parquet(warehouse / "engine_trace" / "data.parquet")
    required = {
        "time_s",
        "speed_kmh",
        "accel_mps2",
        "gear",
        "engine_speed_rpm",
        "engine_torque_nm",
        "engine_power_kw",
        "force_aero_n",
        "force_rolling_n",
        "force_grade_n",
        "force_inertia_n",
        "traction_force_n",
        "mass_factor",
        "in_traction",
        "below_min_torque",
    }
    assert required <= set(trace.columns)
    standstill = trace.filter(pl.col("speed_kmh") == 0)
    assert standstill["in_traction"].sum() == 0
    assert (
        standstill["engine_torque_nm"].is_nan().all()
        or standstill["engine_torque_nm"].is_null().all()
    )
    braking = trace.filter((pl.col("accel_mps2") < -0.5) & (pl.col("speed_kmh") > 10))
    assert braking.height > 50 and braking["in_traction"].sum() == 0


def test_operating_points_shares_and_figures(warehouse: Path) -> None:
    ops = pl.read_parquet(warehouse / "operating_points" / "data.parquet")
    cells = pl.read_parquet(warehouse / "operating_point_cells" / "data.parquet")
    assert ops["op"].to_list() == [f"p{i}" for i in range(1, 8)]
    assert cells["share_pct"].sum() == pytest.approx(100.0)
    # each OP's share equals its cell's count over all counted points
    assert (ops["share_pct"] - 100 * ops["n_points"] / cells["n_points"].sum()).abs().max() < 1e-9
    for name in ("fig06_gear_vs_time", "fig07_torque_vs_speed", "fig08_operating_points"):
        png = (warehouse / "figures" / f"{name}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_coverage_counts_each_ops_cell_as_the_clustering_did(warehouse: Path) -> None:
    from pipelines.cycle.coverage import coverage_summary, operating_point_coverage

    trace = pl.read_parquet(warehouse / "engine_trace" / "data.parquet")
    ops = pl.read_parquet(warehouse / "operating_points" / "data.parquet")
    cov = operating_point_coverage(trace, ops)
    # the cells counted again from their bounds give the clustering's floor-quantised counts
    assert cov["covered_seconds"].to_list() == ops["n_points"].to_list()
    s = coverage_summary(cov)
    assert s["cycle_seconds"] == trace.height == 1801
    assert s["counted_seconds_covered_pct"] == pytest.approx(float(ops["share_pct"].sum()))
    # positive work: the integral of max(P, 0) over the trace, the OPs' part strictly inside it
    work = trace["engine_power_kw"].fill_nan(None).fill_null(0.0).clip(0.0).sum() / 3600
    assert s["cycle_positive_work_kwh"] == pytest.approx(work)
    assert 0.0 < s["covered_positive_work_kwh"] < s["cycle_positive_work_kwh"]
    assert cov["cycle_distance_km"][0] == pytest.approx(trace["speed_kmh"].sum() / 3600)


def test_op_selection_artefacts(warehouse: Path) -> None:
    """The OP-selection study: the error table (paper grid at four steps and k-medoids,
    N = 3..15, four species), the figure, and the optimised OPs covering every counted second."""
    err = pl.read_parquet(warehouse / "op_selection_error" / "data.parquet")
    assert set(err["species"].unique()) == {"fuel", "co2", "nox", "co"}
    assert set(err["method"].unique()) == {"grid", "pam_time"}
    assert sorted(err["n_ops"].unique().to_list()) == list(range(3, 16))
    at7 = err.filter(
        (pl.col("n_ops") == 7) & (pl.col("selection").is_in(["grid 300x40", "pam_time"]))
    )
    worst = dict(at7.group_by("selection").agg(pl.col("abs_error_pct").max()).iter_rows())
    assert worst["pam_time"] < worst["grid 300x40"]
    ops = pl.read_parquet(warehouse / "optimised_operating_points" / "data.parquet")
    assert ops.height == 7 and float(ops["share_pct"].sum()) == pytest.approx(100.0)
    assert (warehouse / "figures" / "fig_op_selection_error.png").stat().st_size > 10_000


def test_grid_steps_are_asset_config(tmp_path: Path) -> None:
    config = {
        "ops": {
            "operating_points": {
                "config": {"speed_step_rpm": 500.0, "torque_step_nm": 50.0, "n_operating_points": 3}
            }
        }
    }
    assert materialize_drive_cycle(tmp_path, run_config=config).success
    ops = pl.read_parquet(tmp_path / "operating_points" / "data.parquet")
    assert ops.height == 3
    assert (ops["speed_high_rpm"] - ops["speed_low_rpm"]).unique().to_list() == [500.0]


@pytest.mark.slow
def test_cyclebench_run_end_to_end_then_sql(tmp_path: Path) -> None:
    wh = tmp_path / "wh"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CYCLEBENCH_", "DAGSTER_HOME"))}
    exe = [sys.executable, "-m", "cyclebench.cli"]
    run = subprocess.run(
        [*exe, "run", "--warehouse", str(wh)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert "WLTC class 3b" in run.stdout
    # from another working directory, read-only, through the views
    with duckdb.connect(str(wh / "warehouse.duckdb"), read_only=True) as con:
        n_ops = con.execute("SELECT count(*) FROM operating_points").fetchall()
        share = con.execute("SELECT sum(share_pct) FROM operating_point_cells").fetchall()
    assert n_ops == [(7,)]
    assert share[0][0] == pytest.approx(100.0)
    q = subprocess.run(
        [
            *exe,
            "sql",
            "--warehouse",
            str(wh),
            "--format",
            "csv",
            "SELECT wltc_class, count(*) AS n FROM drive_cycle GROUP BY 1",
        ],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert q.returncode == 0, q.stderr
    assert q.stdout.splitlines() == ["wltc_class,n", "3b,1801"]
    bad = subprocess.run(
        [*exe, "sql", "--warehouse", str(wh), "DROP VIEW drive_cycle"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode != 0 and "refused" in bad.stderr
