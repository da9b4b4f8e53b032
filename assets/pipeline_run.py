"""The whole pipeline in one call, as ``cyclebench demo`` / ``cyclebench run`` drive it: the same
jobs of the same ``Definitions`` that the Dagster UI shows, executed in process on the shared
instance (so the runs appear in ``cyclebench ui``)."""

from __future__ import annotations

import errno
import functools
import re
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import dagster as dg
import polars as pl

from assets.demo import synthesize_demo_campaign
from assets.partitions import register_measurements
from assets.resources import landing_root, warehouse_root
from assets.run_health import fail_dead_runs, process_tags
from assets.sqlite_event_log import ensure_dagster_home
from assets.storage import views as warehouse_views
from assets.storage.handover import HAND_OVER
from assets.storage.health import heal

# INFO shows the steps' own progress lines ("pressure_cycles: 15/35 measurements"); Dagster's
# engine events are DEBUG and stay hidden.
PROGRESS_LEVEL = "INFO"


def _progress_config(log_level: str) -> dict[str, object]:
    return {"loggers": {"console": {"config": {"log_level": log_level}}}}


@dataclass
class PipelineResult:
    warehouse: Path
    success: bool = True
    timings_s: dict[str, float] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
    measurements: list[str] = field(default_factory=list)
    checks: dict[str, bool] = field(default_factory=dict)
    warned_checks: set[str] = field(default_factory=set)
    """Checks of severity WARN that did not pass (a finding to read, not a failure)."""
    warning_texts: dict[str, str] = field(default_factory=dict)
    """What each warned check found, in words: its ``summary`` metadata, else its description."""


def _execute(
    defs: dg.Definitions,
    job_name: str,
    instance: dg.DagsterInstance,
    result: PipelineResult,
    progress: Callable[[str], None],
    log_level: str = PROGRESS_LEVEL,
    **kwargs,
) -> bool:
    job = defs.resolve_job_def(job_name)
    started = time.perf_counter()
    try:
        # the run names this process, so that a kill leaves no run STARTED for ever
        # (assets.run_health)
        tags = {**process_tags(), **kwargs.pop("tags", {})}
        run = job.execute_in_process(
            instance=instance,
            raise_on_error=False,
            run_config=_progress_config(log_level),
            tags=tags,
            **kwargs,
        )
    finally:
        HAND_OVER.clear()  # what one run's steps handed over is not kept for the next run
    result.timings_s[job_name] = time.perf_counter() - started
    evaluations = run.get_asset_check_evaluations()
    # a per-measurement check evaluates each measurement (partition) of a batched run beside the
    # run's verdict, which Dagster files under no partition: the summary counts the verdicts
    # (one per check, as before; a single-partition run's verdict is its one evaluation)
    verdicts = {(e.asset_key, e.check_name) for e in evaluations if e.partition is None}
    for evaluation in evaluations:
        if evaluation.partition is not None and (
            (evaluation.asset_key, evaluation.check_name) in verdicts
        ):
            continue
        name = f"{evaluation.asset_key.to_user_string()}:{evaluation.check_name}"
        result.checks[name] = result.checks.get(name, True) and evaluation.passed
        if not evaluation.passed and evaluation.severity == dg.AssetCheckSeverity.WARN:
            result.warned_checks.add(name)
            summary = evaluation.metadata.get("summary")
            text = getattr(summary, "value", None) if summary is not None else None
            result.warning_texts[name] = str(text or evaluation.description or "see its metadata")
    if interrupted(run.all_events):
        progress(
            f"{job_name}: interrupted ({result.timings_s[job_name]:.1f} s); nothing after it starts"
        )
        raise KeyboardInterrupt(job_name)
    environment_error = None
    if not run.success:
        result.success = False
        for event in run.all_events:
            if event.is_step_failure and event.step_failure_data:
                err = event.step_failure_data.error
                msg = err.message.strip() if err else "failed"
                result.failures.append(f"{event.step_key}: {msg}")
                environment_error = environment_error or write_failure(err)
    progress(
        f"{job_name}: {'ok' if run.success else 'FAILED'} ({result.timings_s[job_name]:.1f} s)"
    )
    if environment_error is not None:
        raise environment_error  # a full or read-only disk: the caller says what to do
    return run.success


INTERRUPTS = {"DagsterExecutionInterruptedError", "KeyboardInterrupt"}
"""What an interrupted step or run fails with: Dagster catches the SIGINT (Ctrl-C) of an
in-process run, fails the run and returns."""


def interrupted(events: Iterable[dg.DagsterEvent]) -> bool:
    """Whether a run ended because it was interrupted (SIGINT): one of its failures, or the
    cause of one, is an interrupt (:data:`INTERRUPTS`)."""
    for event in events:
        if not (event.is_step_failure or event.is_run_failure):
            continue
        err = getattr(event.event_specific_data, "error", None)
        for _ in range(20):
            if err is None:
                break
            if err.cls_name in INTERRUPTS:
                return True
            err = err.cause or err.context
    return False


OS_ERROR = re.compile(r"\[Errno (\d+)\] ([^:\n]+)(?:: '([^'\n]*)')?")
WRITE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM}


def write_failure(err: object) -> OSError | None:
    """The OSError of a full disk or an unwritable warehouse behind a step failure (its error, its
    cause or context chain, as Dagster serialised them), rebuilt for the caller; None otherwise."""
    seen = 0
    while err is not None and seen < 20:
        seen += 1
        match = OS_ERROR.search(getattr(err, "message", "") or "")
        if match and int(match.group(1)) in WRITE_ERRNOS:
            return OSError(int(match.group(1)), match.group(2), match.group(3))
        err = getattr(err, "cause", None) or getattr(err, "context", None)
    return None


def run_pipeline(
    *,
    synthesize: bool = False,
    progress: Callable[[str], None] = print,
    seed: int = 0,
    bench: bool = True,
    prune: bool = False,
    force_prune: bool = False,
    gas: str = "lpg",
    log_level: str = PROGRESS_LEVEL,
) -> PipelineResult:
    """The drive-cycle half, then (with ``bench``) the landing's measurements and the cross-fuel
    tables. The warehouse follows the landing (:func:`register_measurements`): measurements gone
    from a campaign folder lose their rows; with ``prune``, so do campaigns gone altogether (a
    prune that would empty the warehouse, or remove most of it, raises
    :class:`~assets.partitions.PruneRefused` before removing anything, unless ``force_prune``).

    A SIGINT (Ctrl-C) stops it: the job running fails as interrupted, and
    :class:`KeyboardInterrupt` is raised before any later job starts (a measurement the bench run
    took and did not commit is asked for again: :mod:`assets.storage.processed`). ``log_level``:
    the Dagster console's level (``WARNING`` hides the steps' progress lines)."""
    execute = functools.partial(_execute, log_level=log_level)
    warehouse = Path(warehouse_root())
    landing = Path(landing_root())
    result = PipelineResult(warehouse=warehouse)
    ensure_dagster_home(warehouse)
    # a Parquet file that cannot be read (its footer) is set aside and written again below
    heal(warehouse, progress=progress)
    instance = dg.DagsterInstance.get()
    from assets.definitions import defs

    for line in fail_dead_runs(instance):  # an earlier cyclebench killed: its runs end here
        progress(line)
    # each new artefact's view is made once, at the end (not one rebuild of every view per
    # artefact a first run writes): assets.storage.views.views_deferred
    with warehouse_views.views_deferred():
        progress(f"drive cycle -> engine trace -> operating points into {warehouse}")
        if not execute(defs, "drive_cycle_job", instance, result, progress):
            return result
        # no view rebuild here: nothing below reads a view before the one at the end (the campaign
        # report rebuilds them for itself)

        if synthesize:
            synthesize_demo_campaign(warehouse, landing, seed=seed, progress=progress, gas=gas)
        if bench and landing.is_dir():
            purged: list[str] = []
            keys = register_measurements(
                instance,
                landing,
                progress=progress,
                warehouse=str(warehouse),
                prune_campaigns=prune,
                force_prune=force_prune,
                purged=purged,
            )
            result.measurements = keys
            if not keys and purged:
                execute(defs, "cross_fuel_job", instance, result, progress)
            if keys:
                progress(f"bench: {len(keys)} measurements from {landing}")
                execute(
                    defs,
                    "bench_job",
                    instance,
                    result,
                    progress,
                    tags={
                        "dagster/asset_partition_range_start": keys[0],
                        "dagster/asset_partition_range_end": keys[-1],
                    },
                )
                execute(defs, "cross_fuel_job", instance, result, progress)
        report = warehouse_views.rebuild_views(warehouse)
        progress(
            f"warehouse views: {len(report['artefacts'])} artefacts, "
            f"{len(report['questions'])} questions"
        )
        return result


def purge_campaigns(
    campaigns: list[str], *, progress: Callable[[str], None] = print
) -> PipelineResult:
    """``cyclebench purge --campaign``: remove whole campaigns from the warehouse (never a landing
    file), drop their partitions, and refresh the cross-fuel tables, the report and the views."""
    from assets.partitions import MEASUREMENT_PARTITIONS_NAME, log_removal
    from assets.storage.landing import purge_campaign

    warehouse = Path(warehouse_root())
    result = PipelineResult(warehouse=warehouse)
    ensure_dagster_home(warehouse)
    instance = dg.DagsterInstance.get()
    from assets.definitions import defs

    for campaign in campaigns:
        keys = purge_campaign(str(warehouse), campaign)
        for key in keys:
            log_removal(str(warehouse), key, f"cyclebench purge --campaign {campaign}")
        for key in instance.get_dynamic_partitions(MEASUREMENT_PARTITIONS_NAME):
            if key.partition("/")[0] == campaign:
                instance.delete_dynamic_partition(MEASUREMENT_PARTITIONS_NAME, key)
        result.measurements += keys
        progress(f"campaign {campaign}: {len(keys)} measurement(s) removed from {warehouse}")
    if (warehouse / "operating_points").exists():
        _execute(defs, "cross_fuel_job", instance, result, progress)
    warehouse_views.rebuild_views(warehouse)
    return result


def print_summary(result: PipelineResult) -> None:
    con = warehouse_views.connect_read_only(result.warehouse)
    try:
        keyed = {r[0] for r in con.execute("DESCRIBE drive_cycle").fetchall()} >= {"vehicle"}
        cycles = con.execute(  # one line per vehicle of the warehouse
            f"SELECT {'vehicle' if keyed else 'NULL'}, any_value(wltc_class),"
            " sum(speed_kmh) / 3600.0, count(*) - 1 FROM drive_cycle GROUP BY 1 ORDER BY 1"
        ).fetchall()
        several = len(cycles) > 1
        for name, cls, km, seconds in cycles:
            named = f" ({name})" if several else ""
            print(f"\nWLTC class {cls}: {km:.3f} km in {seconds} s{named}")
        ops = con.sql(
            f"SELECT {'vehicle, ' if several else ''}op, round(engine_speed_rpm) AS speed_rpm,"
            " round(engine_torque_nm, 1) AS torque_nm,"
            " round(share_pct, 2) AS share_pct, round(sampling_frequency_khz) AS fs_khz"
            " FROM operating_points"
            # p1, p2, ..., p10 (not p1, p10, p2): the natural order of pipelines/core/ordering.py
            f" ORDER BY {'vehicle, ' if several else ''}"
            "try_cast(regexp_extract(op, '(\\d+)$', 1) AS INTEGER) NULLS LAST, op"
        ).pl()
        with pl.Config(tbl_hide_column_data_types=True, tbl_hide_dataframe_shape=True):
            print("Representative operating points:")
            print(ops)
        views = {
            r[0]
            for r in con.execute(
                "SELECT view_name FROM duckdb_views() WHERE NOT internal"
            ).fetchall()
        }
        if {"emissions", "substitution_ratio", "combustion_metrics"} <= views:
            print("Fuels compared (per OP; SR by Eq. 19 from the scales):")
            table = con.sql(
                "SELECT e.op, e.fuel, round(s.sr_nominal_pct, 1) AS sr_nom_pct,"
                " round(s.sr_pct, 1) AS sr_pct, round(e.nox_ppm) AS nox_ppm,"
                " round(e.co_ppm) AS co_ppm, round(c.imep_net_bar, 2) AS imep_bar,"
                " round(c.ca50_deg, 1) AS ca50_deg, round(c.peak_hrr_j_per_deg, 1) AS nhrr_max"
                " FROM emissions e JOIN substitution_ratio s USING (campaign, measurement)"
                " JOIN combustion_metrics c USING (campaign, measurement)"
                " ORDER BY e.campaign,"
                " try_cast(regexp_extract(e.op, '(\\d+)$', 1) AS INTEGER) NULLS LAST, e.op,"
                " s.sr_nominal_pct, e.fuel"
            ).pl()
            with pl.Config(
                tbl_hide_column_data_types=True,
                tbl_hide_dataframe_shape=True,
                tbl_rows=100,
                tbl_cols=-1,
                tbl_width_chars=160,
            ):
                print(table)
        if "rejected_measurements" in views:
            n = con.execute("SELECT count(*) FROM rejected_measurements").fetchall()[0][0]
            if n:
                print(
                    f"{n} measurement(s) set aside: cyclebench sql "
                    '"SELECT * FROM rejected_measurements"'
                )
        if "campaign_report" in views:
            for campaign, path in con.execute(
                "SELECT campaign, report_path FROM campaign_report"
            ).fetchall():
                print(f"Report for {campaign}: {path}")
    finally:
        con.close()
    not_passed = [k for k, ok in result.checks.items() if not ok]
    failed_checks = sorted(k for k in not_passed if k not in result.warned_checks)
    warned = sorted(k for k in not_passed if k in result.warned_checks)
    print(
        f"Asset checks: {len(result.checks) - len(not_passed)}/{len(result.checks)} passed"
        + (f"; failed: {', '.join(failed_checks)}" if failed_checks else "")
        + (
            f"; {len(warned)} warning(s): a WARN check reports a finding to read, the results stand"
            if warned
            else ""
        )
    )
    for name in warned:
        print(f"WARN {name}: {result.warning_texts.get(name, 'see its metadata')}")
    for failure in result.failures:
        print(f"FAILED {failure}")
