"""The lab server's instance on PostgreSQL (docs/deploy.md): ``cyclebench ui`` with
``$CYCLEBENCH_POSTGRES_URL`` set keeps its runs, event log and sensor state in that database.

Against a throwaway database created in the server ``$CYCLEBENCH_TEST_POSTGRES_URL`` names
(``.ci/run`` starts Debian's postgresql and sets it; without it these tests skip, unless
``$CYCLEBENCH_EXPECT_POSTGRES=1`` says a server was expected, and then they fail). One UI server
over the small campaign's landing and an empty warehouse: ``landing_sensor`` switched on through
GraphQL must start one ``bench_job`` run for the three new measurements; a ``drive_cycle_job``
run launched meanwhile (the queued run coordinator allows two at once) must run at the same time,
and both succeed; and the runs the UI lists must be rows of the database's ``runs`` table.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import urlsplit, urlunsplit

import dagster as dg
import pytest
from campaigns import SMALL_N_CYCLES, Campaign
from test_ui_server import LAUNCH, graphql, launch_ui, stop_process_group, wait_until

from assets.instance import POSTGRES_URL_VARIABLE, dagster_yaml, ensure_dagster_home

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("postgres_instance")]
REPO = Path(__file__).resolve().parents[2]
SERVER_URL = os.environ.get("CYCLEBENCH_TEST_POSTGRES_URL", "").strip()
EXPECTED = os.environ.get("CYCLEBENCH_EXPECT_POSTGRES", "") == "1"

RUNS = """{ runsOrError(limit: 100) { ... on Runs { results {
  runId jobName status startTime endTime tags { key value } } } } }"""
START_SENSOR = """mutation($s: SensorSelector!) { startSensor(sensorSelector: $s) {
  __typename ... on Sensor { id sensorState { status } } ... on PythonError { message } } }"""
TICKS = """query($s: SensorSelector!) { sensorOrError(sensorSelector: $s) { ... on Sensor {
  sensorState { ticks(limit: 20) { status runIds error { message } } } } } }"""


@pytest.fixture(scope="module")
def postgres_url() -> Iterator[str]:
    """A fresh database on the test server, dropped afterwards."""
    if not SERVER_URL:
        message = "no $CYCLEBENCH_TEST_POSTGRES_URL (.ci/run starts a PostgreSQL server)"
        if EXPECTED:
            pytest.fail(message + " although $CYCLEBENCH_EXPECT_POSTGRES=1")
        pytest.skip(message)
    import psycopg2

    name = f"cyclebench_test_{uuid.uuid4().hex[:12]}"
    admin = psycopg2.connect(SERVER_URL)
    admin.autocommit = True
    try:
        with admin.cursor() as cur:
            cur.execute(f'CREATE DATABASE "{name}"')
        parts = urlsplit(SERVER_URL)
        yield urlunsplit(parts._replace(path=f"/{name}"))
        with admin.cursor() as cur:
            cur.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
    finally:
        admin.close()


def test_the_yaml_names_the_variable_and_the_instance_is_postgres(
    tmp_path: Path, postgres_url: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(POSTGRES_URL_VARIABLE, postgres_url)  # restored after the test
    monkeypatch.setenv("DAGSTER_HOME", str(tmp_path / "home"))
    monkeypatch.delenv("DAGSTER_EVENT_BATCH_SIZE", raising=False)
    home = ensure_dagster_home(tmp_path / "wh")
    text = (home / "dagster.yaml").read_text()
    assert text == dagster_yaml(home, postgres=True)
    assert f"env: {POSTGRES_URL_VARIABLE}" in text
    assert postgres_url not in text and urlsplit(postgres_url).netloc not in text
    with dg.DagsterInstance.from_config(str(home)) as instance:
        for storage in (instance.run_storage, instance.event_log_storage):
            assert type(storage).__module__.startswith("dagster_postgres"), type(storage)
        assert type(instance.run_coordinator).__name__ == "QueuedRunCoordinator"


@pytest.fixture(scope="module")
def server(
    tmp_path_factory: pytest.TempPathFactory, small_campaign: Campaign, postgres_url: str
) -> Iterator[dict]:
    """``cyclebench ui`` on the PostgreSQL instance: the sensor's run and a second one beside it."""
    root = tmp_path_factory.mktemp("postgres_instance")
    wh, log = root / "wh", root / "ui.log"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CYCLEBENCH_", "DAGSTER_"))}
    env |= {
        POSTGRES_URL_VARIABLE: postgres_url,
        "CYCLEBENCH_MIN_CYCLES": str(SMALL_N_CYCLES - 6),  # as tests/system/test_ui_server.py
        "CYCLEBENCH_SETTLE_S": "0",
        "CYCLEBENCH_SENSOR_INTERVAL_S": "1",
        "CYCLEBENCH_CYCLE_FIGURES": "0",
    }
    proc, url, repo = launch_ui(wh, small_campaign.landing, env, log)
    try:
        info = {"location": repo["location"]["name"], "repository": repo["name"], "log": log}
        selector = {
            "repositoryLocationName": info["location"],
            "repositoryName": info["repository"],
            "sensorName": "landing_sensor",
        }
        started = graphql(url, START_SENSOR, {"s": selector})["startSensor"]
        assert started["__typename"] == "Sensor", started

        def sensor_run() -> str | None:
            ticks = graphql(url, TICKS, {"s": selector})["sensorOrError"]["sensorState"]["ticks"]
            assert all(t["status"] != "FAILURE" for t in ticks), ticks
            return next((t["runIds"][0] for t in ticks if t["runIds"]), None)

        sensor_run_id = wait_until("a tick that starts a run", sensor_run, log)
        # a second run while the sensor's runs: drive_cycle_job, which shares no partition with it
        params = {
            "selector": {
                "repositoryLocationName": info["location"],
                "repositoryName": info["repository"],
                "jobName": "drive_cycle_job",
            },
            "runConfigData": {},
        }
        launched = graphql(url, LAUNCH, {"params": params})["launchRun"]
        assert launched["__typename"] == "LaunchRunSuccess", launched
        other_run_id = launched["run"]["runId"]

        def finished(run_id: str) -> dict | None:
            run = next((r for r in graphql(url, RUNS)["runsOrError"]["results"]
                        if r["runId"] == run_id), None)  # fmt: skip
            return run if run and run["status"] in ("SUCCESS", "FAILURE", "CANCELED") else None

        sensor_run = wait_until("the sensor's run", lambda: finished(sensor_run_id), log)
        other_run = wait_until("the drive-cycle run", lambda: finished(other_run_id), log)
        yield {
            "url": url, "log": log, "sensor_run": sensor_run, "other_run": other_run,
            "runs": graphql(url, RUNS)["runsOrError"]["results"], "postgres_url": postgres_url,
        }  # fmt: skip
    finally:
        stop_process_group(proc)


def test_a_sensor_tick_starts_one_run_for_the_new_measurements(server: dict) -> None:
    run = server["sensor_run"]
    assert run["status"] == "SUCCESS", server["log"].read_text()[-4000:]
    tags = {t["key"]: t["value"] for t in run["tags"]}
    assert tags.get("dagster/asset_partition_range_start"), tags  # the three new ones at once


def test_two_runs_at_once_both_succeed(server: dict) -> None:
    a, b = server["sensor_run"], server["other_run"]
    assert a["status"] == b["status"] == "SUCCESS", server["log"].read_text()[-4000:]
    # each started before the other ended: they ran at the same time
    assert a["startTime"] < b["endTime"] and b["startTime"] < a["endTime"], (a, b)


def test_the_ui_lists_the_runs_of_the_postgres_database(server: dict) -> None:
    import psycopg2

    with psycopg2.connect(server["postgres_url"]) as con, con.cursor() as cur:
        cur.execute("SELECT run_id, status FROM runs")
        stored = dict(cur.fetchall())
        cur.execute(
            "SELECT count(*) FROM event_logs WHERE dagster_event_type = 'ASSET_CHECK_EVALUATION'"
        )
        (evaluations,) = cur.fetchone()
    listed = {r["runId"]: r["status"] for r in server["runs"]}
    assert set(listed) <= set(stored) and len(listed) >= 2  # (the sensor may have added one)
    for run in (server["sensor_run"], server["other_run"]):
        assert stored[run["runId"]] == run["status"]
    # the per-measurement check evaluations are in the PostgreSQL event log too
    assert evaluations > 0
