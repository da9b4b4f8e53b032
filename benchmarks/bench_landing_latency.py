"""How long a new measurement takes from the landing to the report, with the one switch on.

    .venv/bin/python benchmarks/bench_landing_latency.py --warehouse DIR --landing DIR

over a warehouse that ``cyclebench demo`` (or ``run``) built from that landing. Starts
``cyclebench ui`` on a free loopback port with the environment's settings (defaults: settle 10 s,
sensor every 10 s), switches on ``landing_sensor`` through GraphQL (as docs/operations.md says, and
nothing else), waits for its first tick (which must start no run: everything is processed), then
copies one fired measurement of the landing as ``<name>_latency<unix time>`` (its files' times
kept; a new name each run, so the benchmark can be repeated on one warehouse) and
waits until the sensor's ``landing_job`` run for it has ended (its bench steps and then the
cross-fuel tables and the report; when that run failed or was a ``bench_job`` run, until the
``cross_fuel_job`` run after it has ended). Prints the latency
from the copy to the refreshed report with the parts it is made of, and its budget
(settle + the bench run + the cross-fuel run + 30 s, each run start to end as Dagster records it).
The copied folder, its rows and its partition are removed afterwards.
Run on demand; this is not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
RUNS = """{ runsOrError(limit: 200) { ... on Runs { results {
  runId jobName status creationTime startTime endTime tags { key value } } } } }"""
ENDED_AFTER = """query($after: Float!) { runsOrError(filter: {createdAfter: $after,
  statuses: [SUCCESS, FAILURE]}, limit: 20) { ... on Runs { results {
  runId jobName status creationTime startTime endTime } } } }"""
POLL_S = 1.0
"""How often the benchmark asks the webserver while a run goes on: each question costs the
webserver CPU on the two cores the run needs (the figures are Dagster's own run times, so the
interval changes when the benchmark sees the end, not the latency it prints)."""
START = """mutation($s: SensorSelector!) { startSensor(sensorSelector: $s) { __typename } }"""
TICKS = """query($s: SensorSelector!) { sensorOrError(sensorSelector: $s) { ... on Sensor {
  sensorState { ticks(limit: 5) { status runIds timestamp } } } } }"""


def graphql(url: str, query: str, variables: dict | None = None) -> dict:
    body = json.dumps({"query": query, "variables": variables or {}}).encode()
    req = urllib.request.Request(
        f"{url}/graphql", data=body, headers={"Content-Type": "application/json"}
    )
    with urllib.request.urlopen(req, timeout=30) as response:
        payload = json.loads(response.read())
    if "errors" in payload:
        raise RuntimeError(payload["errors"])
    return payload["data"]


def wait(what: str, until, timeout_s: float = 600):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            if value := until():
                return value
        except OSError:
            pass
        time.sleep(POLL_S)
    raise SystemExit(f"{what}: not within {timeout_s} s")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--warehouse", required=True)
    parser.add_argument("--landing", required=True)
    args = parser.parse_args()
    wh, landing = Path(args.warehouse).resolve(), Path(args.landing).resolve()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {k: v for k, v in os.environ.items() if k != "DAGSTER_HOME"}
    settle = float(env.get("CYCLEBENCH_SETTLE_S") or 10)
    log = tempfile.NamedTemporaryFile("w", prefix="latency_ui_", suffix=".log", delete=False)
    proc = subprocess.Popen(
        [sys.executable, "-m", "cyclebench.cli", "ui", "--warehouse", str(wh),
         "--landing", str(landing), "--port", str(port)],
        cwd=REPO, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
    )  # fmt: skip
    url, copy = f"http://127.0.0.1:{port}", None
    try:
        repo = wait(
            "the UI",
            lambda: (graphql(url, "{ repositoriesOrError { ... on RepositoryConnection { nodes "
                     "{ name location { name } } } } }")["repositoriesOrError"]["nodes"] or [None])[0],
        )  # fmt: skip
        sensor = {
            "repositoryLocationName": repo["location"]["name"],
            "repositoryName": repo["name"],
            "sensorName": "landing_sensor",
        }
        before = {r["runId"] for r in graphql(url, RUNS)["runsOrError"]["results"]}
        switched_on = time.time()
        graphql(url, START, {"s": sensor})
        wait(
            "a first tick",
            lambda: [
                t
                for t in graphql(url, TICKS, {"s": sensor})["sensorOrError"]["sensorState"]["ticks"]
                if t["status"] != "STARTED" and t["timestamp"] >= switched_on - 1
            ],  # a tick of this run, not one left from an earlier run of the benchmark
        )
        first_tick = time.time() - switched_on
        started = [
            r for r in graphql(url, RUNS)["runsOrError"]["results"] if r["runId"] not in before
        ]
        source = next(
            p for campaign in sorted(landing.iterdir()) if campaign.is_dir()
            for p in sorted(campaign.iterdir()) if "DF100" in p.name
        )  # fmt: skip
        # a new name every run: the sensor's cursor and Dagster's run keys remember the last one
        copy = source.with_name(f"{source.name}_latency{int(time.time())}")
        copied_at = time.time()
        shutil.copytree(source, copy, copy_function=shutil.copy2)
        # a repeat, not a copy (an unchanged one is set aside as identical-capture): the
        # pressure file's last float32 (a synthetic TDMS's injection channel) one ulp off
        pressure = copy / "pressure.tdms"
        data = bytearray(pressure.read_bytes())
        data[-4] ^= 1
        pressure.write_bytes(bytes(data))
        shutil.copystat(source / "pressure.tdms", pressure)  # its time kept, as the others'

        def finished(job: str, after: float):
            ended = graphql(url, ENDED_AFTER, {"after": after - 1})["runsOrError"]["results"]
            for run in ended:  # the runs ended since, newest first: one question, few rows
                if (
                    run["jobName"] == job
                    and run["runId"] not in before
                    and run["creationTime"] >= after
                ):
                    return run
            return None

        bench = wait(
            "the landing_job run",
            lambda: finished("landing_job", copied_at) or finished("bench_job", copied_at),
        )
        own = bench["endTime"] - bench["startTime"]
        if bench["jobName"] == "landing_job" and bench["status"] == "SUCCESS":
            cross = None  # the cross-fuel tables and the report were refreshed in the same run
            latency, cf = bench["endTime"] - copied_at, 0.0
        else:  # a bench run alone, or one that failed: the sensor's cross_fuel_job follows
            cross = wait(
                "the cross_fuel_job run", lambda: finished("cross_fuel_job", bench["endTime"] - 1)
            )
            latency = cross["endTime"] - copied_at
            cf = cross["endTime"] - cross["startTime"]
        load = os.getloadavg()
        print(
            f"runs started by switching the sensor on over the processed warehouse: {len(started)} "
            f"(first tick {first_tick:.1f} s after)"
        )
        print(
            f"new measurement -> report: {latency:.1f} s; budget settle {settle:g} s + "
            f"{bench['jobName']} run {own:.1f} s + cross-fuel run {cf:.1f} s + 30 s = "
            f"{settle + own + cf + 30:.1f} s"
        )
        print("from the copy: {} run created {:.1f} s, started {:.1f}, ended {:.1f}; {}load {:.1f} "
              "{:.1f} {:.1f}".format(
                  bench["jobName"], bench["creationTime"] - copied_at,
                  bench["startTime"] - copied_at, bench["endTime"] - copied_at,
                  "" if cross is None else "cross-fuel created {:.1f} s, started {:.1f}, ended "
                  "{:.1f}; ".format(cross["creationTime"] - copied_at,
                                    cross["startTime"] - copied_at, cross["endTime"] - copied_at),
                  *load))  # fmt: skip
        print(f"the UI server's log: {log.name}")
        return 0
    finally:
        if proc.poll() is None:
            os.killpg(os.getpgid(proc.pid), signal.SIGTERM)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(os.getpgid(proc.pid), signal.SIGKILL)
        if copy is not None and copy.exists():
            shutil.rmtree(copy)
            import dagster as dg

            from assets.storage.landing import forget_measurement

            key = f"{copy.parent.name}/{copy.name}"
            forget_measurement(str(wh), key)
            os.environ["DAGSTER_HOME"] = str(wh / ".dagster")
            with dg.DagsterInstance.get() as instance:
                instance.delete_dynamic_partition("measurement", key)


if __name__ == "__main__":
    sys.path.insert(0, str(REPO))
    sys.exit(main())
