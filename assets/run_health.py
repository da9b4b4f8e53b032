"""Runs whose process died: marked failed, so they never block the automation.

Dagster's run monitoring (``run_monitoring`` in the instance's ``dagster.yaml``, done by the
daemon that ``cyclebench ui`` runs) fails a run stuck in STARTING and cancels one past its
maximum runtime, but it asks the run launcher whether a STARTED run's worker is alive, and the
default run launcher cannot tell (it supports no run worker health check). A run that
``cyclebench run`` / ``demo`` executes in its own process (``execute_in_process``) is not the
launcher's at all. So every run cyclebench executes in process carries its process id, host and
process start time as tags (:func:`process_tags`), and :func:`fail_dead_runs` (each
``landing_sensor`` tick, ``cyclebench pending``, the start of ``cyclebench run``) reports a
STARTING or STARTED run failed when that process is gone from this host (or its id now names
another process). Runs launched from the UI run in a subprocess of the code server, which
reports them failed itself when that subprocess dies.
"""

from __future__ import annotations

import os
import socket

import dagster as dg

PID_TAG = "cyclebench/pid"
HOST_TAG = "cyclebench/host"
PROCESS_START_TAG = "cyclebench/process_start"
DIED_TAG = "cyclebench/process_died"
"""Set on a run :func:`fail_dead_runs` failed: it did not fail of its own error, so its work is
still to do (``landing_sensor`` requests the cross-fuel job again after such a run)."""
ALIVE_STATUSES = [dg.DagsterRunStatus.STARTING, dg.DagsterRunStatus.STARTED]


def _process_start(pid: int) -> str:
    """The start time of process ``pid`` in clock ticks since boot (``/proc/<pid>/stat``), "" where
    there is no ``/proc`` (then the process id alone decides)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as f:
            text = f.read()
    except OSError:
        return ""
    return text.rpartition(")")[2].split()[19]  # field 22: starttime (after "pid (comm)")


def process_tags() -> dict[str, str]:
    """The tags that name this process, for a run executed in it."""
    pid = os.getpid()
    return {
        PID_TAG: str(pid),
        HOST_TAG: socket.gethostname(),
        PROCESS_START_TAG: _process_start(pid),
    }


def process_alive(pid: int, start: str = "") -> bool:
    """Whether process ``pid`` of this host is alive and is the one that started at ``start``
    (when known): a process id reused by a later process does not count."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # alive, another user's
    return not start or _process_start(pid) in ("", start)


def dead_runs(instance: dg.DagsterInstance) -> list[tuple[dg.DagsterRun, str]]:
    """The STARTING / STARTED runs executed in a process of this host that is gone, with why."""
    host = socket.gethostname()
    out = []
    for run in instance.get_runs(dg.RunsFilter(statuses=ALIVE_STATUSES)):
        pid, start = run.tags.get(PID_TAG, ""), run.tags.get(PROCESS_START_TAG, "")
        if not pid.isdigit() or run.tags.get(HOST_TAG) != host:
            continue  # not ours to judge: launched by Dagster, or on another machine
        if not process_alive(int(pid), start):
            out.append((run, f"its process {pid} on {host} is gone (killed?)"))
    return out


def fail_dead_runs(instance: dg.DagsterInstance) -> list[str]:
    """Report every run of :func:`dead_runs` failed (Dagster's public API); one line each."""
    lines = []
    for run, why in dead_runs(instance):
        fresh = instance.get_run_by_id(run.run_id)
        if fresh is None or fresh.status not in ALIVE_STATUSES:
            continue  # finished meanwhile
        message = f"Marked failed by cyclebench: {why}."
        instance.add_run_tags(run.run_id, {DIED_TAG: "1"})
        instance.report_run_failed(fresh, message)
        lines.append(f"run {run.run_id} of {run.job_name}: {why}; marked failed")
    return lines
