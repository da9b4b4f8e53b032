"""Sensor-driven and scheduled reprocessing. One switch: ``landing_sensor``.

- ``landing_sensor`` (off by default): watches ``CYCLEBENCH_LANDING`` every
  ``CYCLEBENCH_SENSOR_INTERVAL_S`` seconds (default 3: Dagster's sensor daemon looks every 5 s
  and ticks when the interval has passed since the last tick, so an interval of 5 ticked every
  5 or 10 s and one below 5 ticks on every look; a new measurement waits for two ticks on its way
  to the report). A measurement is
  complete when its ``measurement.toml`` and pressure file exist and none of its files changed for
  ``CYCLEBENCH_SETTLE_S`` seconds (default 10). What is already processed is known from the
  warehouse (:mod:`assets.storage.processed`: a bench run, whoever launched it, records the
  fingerprint and content hashes of the files it took once every step wrote its results), so
  switching the sensor on over a warehouse built by
  ``cyclebench run`` / ``demo`` starts nothing for it. New measurements get a dynamic partition and
  one ``landing_job`` run over the new (contiguous) partition range (``bench_job`` while the
  drive cycle is not in the warehouse yet), ahead of the changed ones in the run queue (``dagster/priority``), so motored recordings are processed before the fired ones
  that need their TDC; that run refreshes the cross-fuel tables and the report after its bench
  steps (one run, one launch: a new measurement reaches the report without waiting for another
  tick). A changed measurement runs again on its own (``bench_job``), and so does, once a motored
  recording added, changed or removed is committed, every measurement of its campaign computed
  from the motored recordings as they were (their TDC and wall-heat scale:
  :func:`assets.storage.processed.motored_state`). Run keys are content-derived, so the
  same files never run twice. A measurement taken by a run that ended without committing it
  (killed, interrupted, failed), or whose results lost a partition, is asked for again on its
  own, once per occasion. A run whose process died is marked failed first
  (:mod:`assets.run_health`), so it blocks nothing. A measurement folder deleted from a campaign folder that is still
  there loses its rows and partition; a campaign folder that is gone keeps everything.
  The same sensor keeps the cross-fuel tables and the report up to date: whenever a ``bench_job``
  run (the sensor's, a launch from the UI, the schedule's; succeeded or failed, since a set-aside
  measurement fails its run) or a failed ``landing_job`` run finished after the newest refresh
  (a ``cross_fuel_job`` run, or a ``landing_job`` run that succeeded) started, and no refresh is
  queued or running, it requests a ``cross_fuel_job`` run (a ``cross_fuel_job`` run whose
  process died does not count as done). That compares run history, not
  events seen while it was on, so switched on later it catches up at its first tick.
  ``cyclebench pending`` prints what a tick would start (a dry run).
- ``nightly_reprocessing`` (off by default; cron from ``CYCLEBENCH_REPROCESS_CRON``, default
  ``0 2 * * *``): reprocess every known measurement, for when the method's code or configuration
  changed.

Why not Dagster's declarative automation (``AutomationCondition.eager()`` on the cross-fuel assets
and the automation-condition sensor): a measurement set aside in a run of its own fails the run
before any bench asset is materialised, so no condition on materialisations sees it, while the
set-aside list and the report must follow it; and ``eager()`` waits while any upstream partition
is missing, which a set-aside measurement's partitions stay for good.
"""

import hashlib
import json
import time
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime

import dagster as dg
from upath import UPath

from assets import environment
from assets.defs.jobs import bench_job, cross_fuel_job, landing_job
from assets.partitions import MEASUREMENT_PARTITIONS_NAME, log_removal, measurement_partitions
from assets.resources import CyclebenchSettings
from assets.run_health import DIED_TAG, fail_dead_runs
from assets.storage.files import PARQUET_FILE
from assets.storage.landing import forget_measurement
from assets.storage.processed import forget_taking, measurement_fingerprint, plan_tick

__all__ = [
    "cross_fuel_request",
    "landing_sensor",
    "measurement_fingerprint",
    "nightly_reprocessing",
]

NEW_PRIORITY, CHANGED_PRIORITY = "10", "0"
"""``dagster/priority`` of the runs the sensor requests: the run queue starts new measurements
before changed ones (a lab waits for the new one; a re-run of a fixed file can wait)."""
IN_FLIGHT = [
    dg.DagsterRunStatus.QUEUED,
    dg.DagsterRunStatus.NOT_STARTED,
    dg.DagsterRunStatus.STARTING,
    dg.DagsterRunStatus.STARTED,
]
FINISHED = [dg.DagsterRunStatus.SUCCESS, dg.DagsterRunStatus.FAILURE]


def _range_request(
    keys: list[str],
    run_key: str,
    priority: str = CHANGED_PRIORITY,
    job_name: str = bench_job.name,
) -> dg.RunRequest:
    tags = {"dagster/priority": priority}
    if len(keys) == 1:
        return dg.RunRequest(partition_key=keys[0], run_key=run_key, job_name=job_name, tags=tags)
    return dg.RunRequest(
        run_key=run_key,
        job_name=job_name,
        tags={
            **tags,
            "dagster/asset_partition_range_start": keys[0],
            "dagster/asset_partition_range_end": keys[-1],
        },
    )


def _started_at(record: dg.RunRecord) -> float:
    """When a run started (its creation time if it never started), in epoch seconds."""
    return record.start_time or record.create_timestamp.timestamp()


def _ended_at(record: dg.RunRecord) -> float:
    return record.end_time or record.update_timestamp.timestamp()


CYCLE_INPUTS = ("operating_points", "engine_trace")
"""The drive-cycle artefacts the cross-fuel steps load (``cycle_weighted_emissions``,
``cycle_results``): without them a ``landing_job`` run would fail after its bench steps."""


def new_measurements_job(warehouse: str) -> str:
    """The job the sensor starts for new measurements: ``landing_job`` (bench and cross-fuel in
    one run) once the drive cycle is in the warehouse, else ``bench_job`` (the cross-fuel tables
    follow as after any bench run, and fail there, with their own message, until the drive
    cycle is materialised)."""
    root = UPath(warehouse)
    if all((root / name / PARQUET_FILE).exists() for name in CYCLE_INPUTS):
        return landing_job.name
    return bench_job.name


def bench_runs_in_flight(instance: dg.DagsterInstance) -> list[str]:
    """The ids of the ``bench_job`` and ``landing_job`` runs queued, starting or running: a
    measurement one of them took is left to it (:func:`assets.storage.processed.plan_tick`)."""
    return [
        r.dagster_run.run_id
        for job in (bench_job, landing_job)
        for r in instance.get_run_records(dg.RunsFilter(job_name=job.name, statuses=IN_FLIGHT))
    ]


def _covered(record: dg.RunRecord, order: Mapping[str, int], known: Sequence[str]) -> list[str]:
    """The measurements a ``bench_job`` run covers: its partition, or the range of the dynamic
    partitions ``known`` (in their order) its tags name; every one when it names neither."""
    tags = record.dagster_run.tags
    if "dagster/partition" in tags:
        return [tags["dagster/partition"]]
    start = order.get(tags.get("dagster/asset_partition_range_start", ""))
    end = order.get(tags.get("dagster/asset_partition_range_end", ""))
    if start is None or end is None:
        return list(known)
    return list(known[start : end + 1])


def bench_keys_in_flight(instance: dg.DagsterInstance, known: Sequence[str]) -> set[str]:
    """The measurements the ``bench_job`` runs queued, starting or running cover."""
    order = {k: i for i, k in enumerate(known)}
    records = instance.get_run_records(dg.RunsFilter(job_name=bench_job.name, statuses=IN_FLIGHT))
    return {key for r in records for key in _covered(r, order, known)}


ENDED_RUNS_LOOKED_AT = 500
"""How many of the newest ended ``bench_job`` runs :func:`bench_keys_ended` reads."""


def bench_keys_ended(instance: dg.DagsterInstance, known: Sequence[str]) -> dict[str, str]:
    """Each measurement covered by one of the newest ended (succeeded, failed, canceled)
    ``bench_job`` runs, with the id of the newest such run."""
    order = {k: i for i, k in enumerate(known)}
    ended = [*FINISHED, dg.DagsterRunStatus.CANCELED]
    out: dict[str, str] = {}
    for record in instance.get_run_records(
        dg.RunsFilter(job_name=bench_job.name, statuses=ended), limit=ENDED_RUNS_LOOKED_AT
    ):  # newest first
        for key in _covered(record, order, known):
            out.setdefault(key, record.dagster_run.run_id)
    return out


def again_run_key(key: str, fingerprint: str, why: str) -> str:
    """The run key of a measurement asked for again: one per occasion (the run that did not
    commit it, the record whose results went missing), so the same occasion runs once."""
    return f"{key}:{fingerprint}:again:{hashlib.sha256(why.encode()).hexdigest()[:12]}"


def _records(
    instance: dg.DagsterInstance, jobs: list[str], **filters: object
) -> list[dg.RunRecord]:
    """The run records of ``jobs`` matching ``filters`` (a ``RunsFilter``'s), newest first."""
    records = [
        r
        for job in jobs
        for r in instance.get_run_records(dg.RunsFilter(job_name=job, **filters), limit=50)  # type: ignore[arg-type]
    ]
    return sorted(records, key=lambda r: r.create_timestamp, reverse=True)


def cross_fuel_request(instance: dg.DagsterInstance) -> dg.RunRequest | None:
    """A ``cross_fuel_job`` run when a bench run finished after the newest refresh of the
    cross-fuel tables started, and no refresh is queued or running; else None.

    A refresh is a ``cross_fuel_job`` run, or a ``landing_job`` run (bench and cross-fuel steps
    in one run); one whose process died or that was canceled does not count (it is asked for
    again), nor a ``landing_job`` run that failed (a measurement set aside in it skips its cross-fuel steps).
    A bench run is a ``bench_job`` run that ended (succeeded or failed) or a ``landing_job``
    run that failed. (The run storage keeps creation and update times to the second, the start
    and end times exactly: those decide.)"""
    refreshing = [cross_fuel_job.name, landing_job.name]
    if _records(instance, refreshing, statuses=IN_FLIGHT):
        return None
    recent = _records(instance, [cross_fuel_job.name])
    landed = _records(instance, [landing_job.name], statuses=[dg.DagsterRunStatus.SUCCESS])
    # one whose process died did not bring the tables up to date (assets.run_health), nor did
    # one canceled (by a person, or by Dagster's run monitoring past its maximum runtime: the
    # fate of a run whose process died on another host)
    done = sorted(
        (
            r
            for r in [*recent, *landed]
            if DIED_TAG not in r.dagster_run.tags
            and r.dagster_run.status != dg.DagsterRunStatus.CANCELED
        ),
        key=_started_at,
        reverse=True,
    )
    since = _started_at(done[0]) if done else 0.0
    after_time = datetime.fromtimestamp(max(since - 2.0, 0.0), UTC)
    ended = [
        *_records(instance, [bench_job.name], statuses=FINISHED, updated_after=after_time),
        *_records(
            instance,
            [landing_job.name],
            statuses=[dg.DagsterRunStatus.FAILURE],
            updated_after=after_time,
        ),
    ]
    finished = [r for r in ended if _ended_at(r) > since]
    if not finished:
        return None
    after = recent[0].dagster_run.run_id if recent else "none"
    newest = max(finished, key=_ended_at)
    return dg.RunRequest(
        run_key=f"cross-fuel:{after}->{newest.dagster_run.run_id}",
        job_name=cross_fuel_job.name,
        tags={"dagster/priority": NEW_PRIORITY},
    )


@dg.sensor(
    jobs=[bench_job, cross_fuel_job, landing_job],
    minimum_interval_seconds=environment.integer("CYCLEBENCH_SENSOR_INTERVAL_S"),
    default_status=dg.DefaultSensorStatus.STOPPED,
    description="The one switch for new data. New bench measurements in the landing folder "
    "(settled for CYCLEBENCH_SETTLE_S) -> one landing_job run (their bench steps, then the "
    "cross-fuel tables and the report), ahead of changed ones -> one bench_job run each; what the warehouse already processed is never started again. Measurement folders "
    "deleted from a campaign folder still there -> their rows removed. After any bench_job run "
    "(also one launched by hand, also a failed one) -> cross_fuel_job, so the cross-fuel tables "
    "and the report follow (it catches up when switched on later). Dry run: cyclebench pending.",
)
def landing_sensor(
    context: dg.SensorEvaluationContext, settings: CyclebenchSettings
) -> dg.SensorResult:
    landing = settings.landing_path
    # a run whose process died is failed first: it blocks nothing, and what it took is asked
    # for again below
    for line in fail_dead_runs(context.instance):
        context.log.warning(line)
    seen: dict[str, str] = json.loads(context.cursor) if context.cursor else {}
    known = context.instance.get_dynamic_partitions(MEASUREMENT_PARTITIONS_NAME)
    plan = plan_tick(
        landing, settings.warehouse, seen=seen, known=known, settle_s=settings.settle_s,
        running=bench_runs_in_flight(context.instance),
        running_keys=bench_keys_in_flight(context.instance, known),
        ended_keys=bench_keys_ended(context.instance, known), now=time.time(),
    )  # fmt: skip
    for label, reason in plan.refused:
        context.log.warning(f"not registered: {label}: {reason}")
    # measurement folders deleted (or renamed) while their campaign folder is still there: their
    # rows go now; a campaign folder that is gone (unmounted) keeps everything
    for key in plan.gone:
        forget_measurement(settings.warehouse, key)
        forget_taking(settings.warehouse, key)
        log_removal(settings.warehouse, key, "folder removed from the landing (landing_sensor)")
        context.log.info(f"{key}: folder removed from the landing; its rows are removed")
    requests = []
    if plan.new:
        new_keys = [k for k, _ in plan.new]
        digest = hashlib.sha256("|".join(f"{k}:{f}" for k, f in plan.new).encode()).hexdigest()
        requests.append(
            _range_request(
                new_keys,
                f"new:{digest[:20]}",
                NEW_PRIORITY,
                new_measurements_job(settings.warehouse),
            )
        )
    for key, fingerprint in [*plan.changed, *plan.motored]:
        requests.append(_range_request([key], f"{key}:{fingerprint}"))
    for key, fingerprint, why in plan.again:
        context.log.info(f"{key}: asked for again: {why}")
        requests.append(_range_request([key], again_run_key(key, fingerprint, why)))
    if plan.gone:
        digest = hashlib.sha256("|".join(plan.gone).encode()).hexdigest()[:20]
        requests.append(dg.RunRequest(run_key=f"removed:{digest}", job_name=cross_fuel_job.name))
    elif (follow := cross_fuel_request(context.instance)) is not None:
        requests.append(follow)
    partition_requests = []
    if plan.new:
        partition_requests.append(
            measurement_partitions.build_add_request([k for k, _ in plan.new])
        )
    stale = [k for k in plan.gone if k in set(known)]
    if stale:
        partition_requests.append(measurement_partitions.build_delete_request(stale))
    return dg.SensorResult(
        run_requests=requests,
        dynamic_partitions_requests=partition_requests,
        cursor=json.dumps(plan.cursor, sort_keys=True),
    )


def sensor_cursor(instance: dg.DagsterInstance) -> dict[str, str]:
    """The ``landing_sensor`` cursor stored in ``instance`` ({} when it never ticked)."""
    cursor: dict[str, str] = {}
    for state in instance.all_instigator_state():
        if state.name != landing_sensor.name or state.instigator_type.value != "SENSOR":
            continue
        text = getattr(state.instigator_data, "cursor", None)
        if text:
            cursor.update(json.loads(text))
    return cursor


def preview_tick(instance: dg.DagsterInstance, settings: CyclebenchSettings) -> list[str]:
    """What a ``landing_sensor`` tick would start now, for a person (``cyclebench pending``):
    the same decision the sensor takes, nothing started, nothing registered, no cursor moved
    (a run whose process died is marked failed, as the tick would: :mod:`assets.run_health`)."""
    dead = fail_dead_runs(instance)  # a fact put right, not a start
    known = instance.get_dynamic_partitions(MEASUREMENT_PARTITIONS_NAME)
    plan = plan_tick(
        settings.landing_path, settings.warehouse, seen=sensor_cursor(instance), known=known,
        settle_s=settings.settle_s, running=bench_runs_in_flight(instance),
        running_keys=bench_keys_in_flight(instance, known),
        ended_keys=bench_keys_ended(instance, known),
    )  # fmt: skip
    follow = None if plan.gone else cross_fuel_request(instance)
    cross = (
        "cross_fuel_job: yes (a bench_job run finished after the newest cross_fuel_job run)"
        if follow is not None
        else "cross_fuel_job: no (up to date, or one is queued or running)"
        if not plan.gone
        else "cross_fuel_job: yes (measurements removed)"
    )
    return [
        f"landing {settings.landing_path}, warehouse {settings.warehouse}",
        *dead,
        *plan.lines(),
        cross,
    ]


@dg.schedule(
    cron_schedule=environment.value("CYCLEBENCH_REPROCESS_CRON"),  # read as the location loads
    job=bench_job,
    default_status=dg.DefaultScheduleStatus.STOPPED,
    description="Reprocess every known measurement (method or configuration changed).",
)
def nightly_reprocessing(context: dg.ScheduleEvaluationContext) -> dg.RunRequest | dg.SkipReason:
    keys = context.instance.get_dynamic_partitions(MEASUREMENT_PARTITIONS_NAME)
    if not keys:
        return dg.SkipReason("no measurement registered yet")
    return _range_request(list(keys), f"reprocess:{context.scheduled_execution_time.isoformat()}")
