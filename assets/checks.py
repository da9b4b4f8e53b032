"""What the asset checks share: each per-measurement check records one evaluation per measurement
(its partition), with that measurement's own numbers, beside the run's verdict, so a run over
many measurements still says which of them broke it.

Where it shows: the checks are partitioned like their assets (``partitions_def`` on the check,
a Dagster preview feature), so the UI's check page colours each measurement partition passed or
failed and a partition's page lists its own evaluation. The run's verdict (every measurement
passed) is the check's result as before, with ``per_measurement`` = ``{"<campaign>/<measurement>":
passed}`` in its metadata; in a run over many partitions Dagster files it under no partition.
Measurements set aside (or never written) get no evaluation: Dagster shows them as skipped once
the run has finished. A recording of the mode a check does not judge (a motored one for the burn
order, a fired one for the motored heat release) passes it with ``skipped`` saying why, as a run
with nothing to check does, so the UI does not call a check that judged every measurement it
applies to "skipped" (it calls a check skipped when any of its partitions is)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import dagster as dg
import numpy as np
import polars as pl

from assets.dagster_internals import emit_check_evaluations, target_materializations
from assets.storage.landing import load_measurement
from pipelines.errors import BenchDataError

MeasurementResult = tuple[str, bool, Mapping[str, Any]]
"""(``"<campaign>/<measurement>"``, passed, that measurement's numbers for the check)."""


def per_measurement(rows: pl.DataFrame, ok: object) -> dg.MetadataValue:
    """``{"<campaign>/<measurement>": passed}`` for the checked ``rows`` (one per measurement,
    with ``campaign`` and ``measurement`` columns) and their results ``ok`` in the same order."""
    if rows.height == 0:
        return dg.MetadataValue.json({})
    keys = [f"{c}/{m}" for c, m in zip(rows["campaign"], rows["measurement"], strict=True)]
    return dg.MetadataValue.json(
        {k: bool(v) for k, v in zip(keys, np.asarray(ok, dtype=bool), strict=True)}
    )


def per_key(results: Iterable[tuple[str, bool]]) -> dg.MetadataValue:
    """``{"<campaign>/<measurement>": passed}`` from (key, passed) pairs."""
    return dg.MetadataValue.json({k: bool(v) for k, v in results})


def row_keys(rows: pl.DataFrame) -> list[str]:
    """``"<campaign>/<measurement>"`` of each row (``campaign`` and ``measurement`` columns)."""
    if rows.height == 0:
        return []
    return [f"{c}/{m}" for c, m in zip(rows["campaign"], rows["measurement"], strict=True)]


def row_results(rows: pl.DataFrame, ok: object, columns: Sequence[str]) -> list[MeasurementResult]:
    """One :data:`MeasurementResult` per row of ``rows`` (``campaign``, ``measurement`` and
    ``columns``; one row per measurement) with its result from ``ok`` (same order)."""
    passed = np.asarray(ok, dtype=bool)
    return [
        (f"{row['campaign']}/{row['measurement']}", bool(p), {c: row[c] for c in columns})
        for row, p in zip(rows.iter_rows(named=True), passed, strict=True)
    ]


def _metadata_value(value: Any) -> Any:
    """A JSON-safe metadata value: numpy scalars as Python numbers, NaN/inf as text."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return str(value)
    return value


def _target_materializations(
    instance: dg.DagsterInstance, asset_key: dg.AssetKey, keys: Sequence[str]
) -> dict[str, Any]:
    """The latest materialization of each partition ``keys`` of ``asset_key`` (two queries): an
    evaluation names the one it checked, so the UI counts it current until the partition is
    materialised again (Dagster's private type: :mod:`assets.dagster_internals`)."""
    return target_materializations(instance, asset_key, keys)


def other_modes(
    landing: Path, keys: Iterable[str], judged: Iterable[str], mode: str
) -> dict[str, str]:
    """``{key: why}`` for the measurements among ``keys`` outside ``judged`` whose recording is
    not of the ``mode`` ("fired", "motored") a check applies to: they pass it with ``skipped``
    saying so. The others left out (set aside, nothing written) get no evaluation at all."""
    done, out = set(judged), {}
    for key in keys:
        if key in done:
            continue
        try:
            _, measurement = load_measurement(landing, key)
        except (BenchDataError, OSError, ValueError):
            continue  # set aside with its own rule: not this check's to judge
        if measurement.mode != mode:
            out[key] = f"a {measurement.mode} recording: the check applies to {mode} ones"
    return out


def record_per_measurement(
    context: dg.AssetCheckExecutionContext,
    results: Sequence[MeasurementResult],
    skipped: Mapping[str, str] | None = None,
    severity: dg.AssetCheckSeverity = dg.AssetCheckSeverity.ERROR,
    spec: dg.AssetCheckSpec | None = None,
) -> dict[str, Any]:
    """Record each measurement's own evaluation of the running check (one Dagster
    ``AssetCheckEvaluation`` per partition, its numbers as metadata; the ``skipped`` ones, which
    the check does not apply to, passed with ``skipped`` saying why) and return the metadata the
    run's verdict carries for them: ``per_measurement`` (the judged ones), and in a
    single-partition run (whose verdict Dagster files under that partition itself, so no second
    evaluation is logged) the measurement's numbers too. ``spec``: the running check's (by
    default the context's one check spec; a step that evaluates several names it)."""
    metadata: dict[str, Any] = {"per_measurement": per_key((k, p) for k, p, _ in results)}
    everything = [*results, *((k, True, {"skipped": why}) for k, why in (skipped or {}).items())]
    if context.has_partition_key:
        for key, _, numbers in everything:
            if key == context.partition_key:
                metadata.update({k: _metadata_value(v) for k, v in numbers.items()})
        return metadata
    if spec is None:
        (spec,) = context.check_specs
    targets = _target_materializations(
        context.instance, spec.asset_key, [k for k, _, _ in everything]
    )
    emit_evaluations(
        context,
        [
            dg.AssetCheckEvaluation(
                asset_key=spec.asset_key,
                check_name=spec.name,
                passed=bool(passed),
                partition=key,
                metadata={k: _metadata_value(v) for k, v in numbers.items()},
                target_materialization_data=targets.get(key),
                severity=severity,
                blocking=spec.blocking,
            )
            for key, passed, numbers in everything
        ],
    )
    return metadata


def emit_evaluations(
    context: dg.AssetCheckExecutionContext, evaluations: Sequence[dg.AssetCheckEvaluation]
) -> None:
    """Log ``evaluations`` as the step's events, as ``context.log_event`` does, handed to the
    event log as one batch (:func:`assets.dagster_internals.emit_check_evaluations`)."""
    emit_check_evaluations(context, evaluations)


def nothing_to_check(
    reason: str,
    context: dg.AssetCheckExecutionContext | None = None,
    skipped: Mapping[str, str] | None = None,
    spec: dg.AssetCheckSpec | None = None,
    **counts: int,
) -> dg.AssetCheckResult:
    """The result of a check whose run holds nothing it applies to (a run without a motored
    recording for a motored check, a run whose every measurement was set aside, ...): passed,
    with ``skipped`` saying why, so a repeat or a fix never turns the asset red for nothing.
    With ``context``, the ``skipped`` measurements (of another mode) are recorded as passed with
    their own reason, as :func:`record_per_measurement` does."""
    metadata: dict[str, Any] = {"per_measurement": dg.MetadataValue.json({})}
    if context is not None and skipped:
        metadata.update(record_per_measurement(context, [], skipped, spec=spec))
    return dg.AssetCheckResult(passed=True, metadata={**metadata, "skipped": reason, **counts})
