"""``cyclebench plan``: the test plan of a vehicle as a campaign template that the synthetic bench
reads (cyclebench/cmd_plan.py); and the bench's OP gates accept the planned points
(assets/defs/bench.py, add_planned_points)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import polars as pl
import pytest

from assets.defs.bench import add_planned_points
from cyclebench.cli import main
from pipelines.cycle.vehicle import default_vehicle_path
from pipelines.synthetic.campaign import paper_operating_points


def test_plan_writes_a_template_the_synthetic_bench_reads(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "plan.toml"
    assert main(["plan", "--vehicle", str(default_vehicle_path()), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "hold" in printed and "% of the positive engine work" in printed
    assert "expected NOx model u on the prior" in printed
    doc = tomllib.loads(out.read_text(encoding="utf-8"))
    assert {"engine", "encoder", "pressure_sensor", "fuels"} <= set(doc)  # the template kept
    points = doc["operating_points"]
    assert [p["op"] for p in points[:7]] == [f"p{k}" for k in range(1, 8)]
    assert all(p["role"] == "grid" and p["share_pct"] > 0 for p in points[:7])
    assert points[7]["op"] == "idle" and points[7]["engine_torque_nm"] == 0.0
    assert points[-1]["held_work_pct"] >= 90.0
    ops = paper_operating_points(out)  # what `cyclebench synth --template` measures
    assert ops["op"].to_list() == [p["op"] for p in points]
    assert {"engine_speed_rpm", "engine_torque_nm", "sampling_frequency_khz"} <= set(ops.columns)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--budget-points", "-1"], "--budget-points"),
        (["--target-work-pct", "150"], "target_work_pct"),
        (["--target-u-pct", "0"], "--target-u-pct"),
        (["--out", "/no/such/folder/plan.toml"], "no such folder"),
    ],
)
def test_plan_refuses_a_bad_option_in_one_line(
    argv: list[str], needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    try:
        status = main(["plan", "--vehicle", str(default_vehicle_path()), *argv])
    except SystemExit as exc:
        status = exc.code
    err = capsys.readouterr().err
    assert status == 2 and needle in err and "Traceback" not in err


def test_the_op_gates_accept_the_planned_points() -> None:
    grid = pl.DataFrame(
        {
            "op": ["p1"],
            "speed_low_rpm": [1200.0],
            "speed_high_rpm": [1500.0],
            "torque_low_nm": [0.0],
            "torque_high_nm": [40.0],
        }
    )
    by_vehicle: dict[str | None, set[str] | dict[str, tuple]] = {
        "car": {"p1": (1200.0, 1500.0, 0.0, 40.0, 1390.0, 25.0)}
    }
    plan = pl.DataFrame(
        {
            "op": ["p1", "idle", "h1"],
            "role": ["grid", "idle", "high_power"],
            "engine_speed_rpm": [1390.0, 900.0, 2445.0],
            "engine_torque_nm": [25.0, 0.0, 129.0],
            "vehicle": ["car"] * 3,
        }
    )
    add_planned_points(by_vehicle, plan, grid)
    ops = by_vehicle["car"]
    assert isinstance(ops, dict)
    assert ops["p1"] == (1200.0, 1500.0, 0.0, 40.0, 1390.0, 25.0)  # the grid OP unchanged
    # one grid step (300 rpm x 40 N m) centred on each planned point, and the point itself
    assert ops["idle"] == (750.0, 1050.0, -20.0, 20.0, 900.0, 0.0)
    assert ops["h1"] == (2295.0, 2595.0, 109.0, 149.0, 2445.0, 129.0)
    names: dict[str | None, set[str] | dict[str, tuple]] = {"car": {"p1"}}
    add_planned_points(names, plan, grid)
    assert names["car"] == {"p1", "idle", "h1"}
