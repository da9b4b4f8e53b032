"""A campaign's fired results follow its motored recordings.

The campaign's TDC (``motored_tdc``, peak plus loss angle, averaged over its motored recordings)
and the wall-heat scale fitted on the motored cycles (``wall_heat_calibration = "motored"``) are
read from the other measurements of the campaign: a motored recording added, changed or removed
later changes every measurement's ``pressure_cycles`` and ``combustion_metrics`` (the motored
one's own too: its pressure is referenced to the campaign's TDC).

End to end: the small campaign (p5 x DF100, DF70 + motored) is processed by ``cyclebench run``;
the motored recording of another speed (the same synthetic bench, ``seed`` 7) lands beside it.
Driven by ``landing_sensor`` (each tick's run requests executed in process, as the daemon
would launch them), ``cyclebench pending`` first shows the new recording alone, then, once it
is committed, the measurements computed from the old motored state; after the runs the
warehouse equals a fresh build of the final landing (``scripts/compare_warehouses.py``) and
nothing is pending. The recording removed again, ``cyclebench run`` brings back the first
build's rows.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

import polars as pl
import pytest
from campaigns import CAMPAIGN, write_small_campaign
from pipeline_cli import cli, query

from pipelines.synthetic.campaign import paper_operating_points, write_synthetic_campaign

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
from compare_warehouses import compare_warehouses

pytestmark = [pytest.mark.slow]

DRIVER = """
import json, sys
from pathlib import Path
import dagster as dg
from assets.definitions import defs
from assets.defs.automation import landing_sensor
from assets.partitions import MEASUREMENT_PARTITIONS_NAME
from assets.resources import CyclebenchSettings
from assets.sqlite_event_log import ensure_dagster_home

settings = CyclebenchSettings.from_env()
ensure_dagster_home(Path(settings.warehouse))
state = Path(sys.argv[1])
cursor = state.read_text() if state.exists() else None
ran = []
with dg.DagsterInstance.get() as instance:
    for _ in range(int(sys.argv[2])):
        ctx = dg.build_sensor_context(
            instance=instance, cursor=cursor, resources={"settings": settings}
        )
        result = landing_sensor(ctx)
        cursor = result.cursor
        for req in result.dynamic_partitions_requests or []:
            if type(req).__name__.startswith("Add"):
                instance.add_dynamic_partitions(MEASUREMENT_PARTITIONS_NAME, list(req.partition_keys))
        if not result.run_requests:
            break
        for req in result.run_requests:
            job = defs.resolve_job_def(req.job_name)
            kw = {"partition_key": req.partition_key} if req.partition_key else {}
            run = job.execute_in_process(
                instance=instance, tags=dict(req.tags), raise_on_error=False, **kw
            )
            ran.append([req.job_name, req.partition_key, run.success])
state.write_text(cursor or "")
print(json.dumps(ran))
"""
ENV = {"CYCLEBENCH_SETTLE_S": "0"}


def scales(wh: Path) -> dict[str, tuple[float, float]]:
    """measurement -> (wall_heat_scale, CA50) of the fired rows."""
    rows = query(
        wh,
        "SELECT measurement, wall_heat_scale, ca50_deg FROM combustion_metrics "
        "WHERE mode = 'fired' ORDER BY ALL",
    ).rows()
    return {m: (s, ca50) for m, s, ca50 in rows}


def tdc(wh: Path) -> dict[str, str]:
    rows = query(wh, "SELECT DISTINCT measurement, tdc_source FROM pressure_cycles").rows()
    return dict(rows)


def run(wh: Path, landing: Path, root: Path) -> str:
    result = cli("run", "--warehouse", str(wh), "--landing", str(landing), cwd=root)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return result.stdout


def pending(wh: Path, landing: Path, root: Path) -> str:
    args = ("pending", "--warehouse", str(wh), "--landing", str(landing))
    result = cli(*args, cwd=root, extra_env=ENV)
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout


def ticks(wh: Path, landing: Path, root: Path, n: int) -> list[list]:
    env = {**ENV, "CYCLEBENCH_WAREHOUSE": str(wh), "CYCLEBENCH_LANDING": str(landing)}
    env["DAGSTER_HOME"] = str((wh / ".dagster").resolve())
    result = cli_python(DRIVER, str(root / "cursor.json"), str(n), cwd=root, extra_env=env)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return json.loads(result.stdout.strip().splitlines()[-1])


def cli_python(code: str, *args: str, cwd: Path, extra_env: dict[str, str]):
    import subprocess

    env = {k: v for k, v in os.environ.items() if not k.startswith(("CYCLEBENCH_", "DAGSTER_HOME"))}
    env.update({"CYCLEBENCH_MIN_CYCLES": "18", **extra_env})
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )


def line(text: str, start: str) -> str:
    return next(x for x in text.splitlines() if x.startswith(start))


@pytest.mark.skipif(
    not os.environ.get("CYCLEBENCH_LONG_TESTS"),
    reason="a long end-to-end run (four cyclebench runs and the sensor's runs: 2-9 min on the "
    "shared 2-core machine): make test-long (CYCLEBENCH_LONG_TESTS=1) runs it",
)
def test_a_motored_recording_added_later_reruns_its_campaign(tmp_path: Path) -> None:
    campaign = write_small_campaign(tmp_path)
    landing, wh = campaign.landing, tmp_path / "wh"
    ops = paper_operating_points().filter(pl.col("op") == "p1")
    other = write_synthetic_campaign(
        tmp_path / "other", ops, campaign_name=CAMPAIGN, seed=7, n_cycles=20, log_duration_s=40
    )
    motored = [p for p in other.iterdir() if p.name.startswith("motored_")]
    assert len(motored) == 1 and not (campaign.folder / motored[0].name).exists()
    (added,) = motored
    names = sorted(p.name for p in campaign.folder.iterdir() if (p / "measurement.toml").is_file())

    run(wh, landing, tmp_path)
    first = scales(wh)
    assert len(first) == 2 and tdc(wh) and set(tdc(wh).values()) == {"motored"}
    assert line(pending(wh, landing, tmp_path), "already processed").endswith(": 3")

    shutil.copytree(added, campaign.folder / added.name, copy_function=shutil.copy2)
    before = pending(wh, landing, tmp_path)
    assert line(before, "new:").endswith(f": {CAMPAIGN}/{added.name}")
    assert line(before, "motored recordings").startswith(
        "motored recordings of its campaign changed since: 0"
    )

    # one tick: the new recording (landing_job); its campaign's other measurements wait for it
    (first_run,) = ticks(wh, landing, tmp_path, 1)
    assert first_run[:2] == ["landing_job", f"{CAMPAIGN}/{added.name}"] and first_run[2]
    assert scales(wh) == first  # not re-run yet: computed from the motored state before
    waiting = line(pending(wh, landing, tmp_path), "motored recordings")
    for name in names:
        assert f"{CAMPAIGN}/{name}" in waiting, waiting
    assert waiting.startswith("motored recordings of its campaign changed since: 3")

    # the next ticks: one bench_job run each for them, then the cross-fuel tables; then quiet
    reruns = ticks(wh, landing, tmp_path, 5)
    bench = sorted(p for job, p, ok in reruns if job == "bench_job" and ok)
    assert bench == sorted(f"{CAMPAIGN}/{n}" for n in names), reruns
    assert "cross_fuel_job" in [job for job, _, _ in reruns]
    assert ticks(wh, landing, tmp_path, 1) == []
    after_pending = pending(wh, landing, tmp_path)
    assert line(after_pending, "motored recordings").startswith(
        "motored recordings of its campaign changed since: 0"
    )
    assert line(after_pending, "already processed").endswith(": 4")

    followed = scales(wh)
    for name, (scale, ca50) in first.items():
        assert followed[name][0] != pytest.approx(scale, rel=1e-9, abs=0.0), name
        assert followed[name][1] != ca50, name  # the TDC moved: the burn angles too
    fresh = tmp_path / "fresh"
    run(fresh, landing, tmp_path)
    assert compare_warehouses(fresh, wh) == []

    # removed again: `cyclebench run` gives back the first build's rows
    shutil.rmtree(campaign.folder / added.name)
    run(wh, landing, tmp_path)
    assert scales(wh) == first
    assert line(pending(wh, landing, tmp_path), "already processed").endswith(": 3")
