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
order, a fired one for the motored heat release) gets no evaluation either, so the UI counts it
under "Skipped", not "Passed" (Dagster's public way: an evaluation not emitted, or in a run of
that one measurement a check result not yielded, resolves to SKIPPED once the run has finished);
why it was not judged is in the run's verdict. (The price: the UI's check list sums a check up
from its partitions, so one that passed every measurement it applies to reads "Skipped" beside a
recording of the other mode; Dagster has no "not applicable".) The verdict also carries
``measurements_table``, a Markdown table of every measurement of the run (its numbers with their
units, the check's limit and its outcome: passed, failed, or not applicable and why), which the
UI shows as a table
rather than as numbers plotted against the run's time."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import dagster as dg
import numpy as np
import polars as pl

from assets.dagster_internals import emit_check_evaluations, target_materializations
from assets.storage.landing import load_measurement
from pipelines.core.errors import BenchDataError
from pipelines.core.quantities import format_number, quantity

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
    not of the ``mode`` ("fired", "motored") a check applies to: they get no evaluation (the UI
    shows them skipped) and are named with ``why`` in the run's verdict. The others left out (set
    aside, nothing written) get no evaluation either and are not named."""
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


def _cell(name: str, value: Any) -> str:
    """A number of a check's table to the decimals of its quantity in the report's registry (4
    significant digits without an entry); anything else as text."""
    value = _metadata_value(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value).replace("|", "\\|")
    if isinstance(value, int):
        return str(value)
    q = quantity(name)
    return format_number(value, q.decimals) if q is not None else f"{value:.4g}"


def _column(name: str) -> str:
    """A column of a check's table: the registry's label and unit, then the metadata name."""
    q = quantity(name)
    return f"{q.header} ({name})" if q is not None else name


def outcome_table(
    results: Sequence[MeasurementResult],
    skipped: Mapping[str, str] | None = None,
    limit: str = "",
    severity: dg.AssetCheckSeverity = dg.AssetCheckSeverity.ERROR,
) -> dg.MetadataValue:
    """The run's measurements as one Markdown table: measurement, each of its numbers (a column
    per name, headed by label and unit), the check's ``limit`` and the outcome (``passed``,
    ``FAILED`` or, for a WARN check, ``warning``; ``not applicable: <why>`` for the
    ``skipped``); the failed ones first, then by measurement."""
    names: list[str] = []
    for _, _, numbers in results:
        names += [n for n in numbers if n not in names]
    bad = "warning" if severity == dg.AssetCheckSeverity.WARN else "**FAILED**"
    rows = sorted(results, key=lambda r: (r[1], r[0]))
    lines = [
        "| " + " | ".join(["measurement", *map(_column, names), "limit", "outcome"]) + " |",
        "|" + "---|" * (len(names) + 3),
    ]
    for key, passed, numbers in rows:
        cells = [_cell(n, numbers[n]) if n in numbers else "" for n in names]
        lines.append(
            f"| {key} | " + " | ".join([*cells, limit, "passed" if passed else bad]) + " |"
        )
    for key, why in sorted((skipped or {}).items()):
        cells = ["" for _ in names]
        lines.append(f"| {key} | " + " | ".join([*cells, limit, f"not applicable: {why}"]) + " |")
    return dg.MetadataValue.md("\n".join(lines))


def record_per_measurement(
    context: dg.AssetCheckExecutionContext,
    results: Sequence[MeasurementResult],
    skipped: Mapping[str, str] | None = None,
    severity: dg.AssetCheckSeverity = dg.AssetCheckSeverity.ERROR,
    spec: dg.AssetCheckSpec | None = None,
    limit: str = "",
) -> dict[str, Any]:
    """Record each judged measurement's own evaluation of the running check (one Dagster
    ``AssetCheckEvaluation`` per partition, its numbers and the check's ``limit`` as metadata;
    the ``skipped`` ones, which
    the check does not apply to, get none, so the UI shows them skipped) and return the metadata
    the run's verdict carries for them: ``per_measurement`` (the judged ones), ``measurements_table``
    (:func:`outcome_table` with the check's ``limit``), ``not_applicable`` (``{key: why}`` of the
    skipped ones) and, in a single-partition run (whose verdict Dagster files under that
    partition itself, so no second evaluation is logged), the measurement's numbers too.
    ``spec``: the running check's (by default the context's one check spec; a step that
    evaluates several names it)."""
    metadata: dict[str, Any] = {
        "per_measurement": per_key((k, p) for k, p, _ in results),
        "measurements_table": outcome_table(results, skipped, limit, severity),
    }
    if skipped:
        metadata["not_applicable"] = dg.MetadataValue.json(dict(skipped))
    own = {"limit": limit} if limit else {}  # beside each measurement's numbers, as text
    if context.has_partition_key:
        for key, _, numbers in results:
            if key == context.partition_key:
                metadata.update({k: _metadata_value(v) for k, v in numbers.items()} | own)
        return metadata
    if spec is None:
        (spec,) = context.check_specs
    targets = _target_materializations(context.instance, spec.asset_key, [k for k, _, _ in results])
    emit_evaluations(
        context,
        [
            dg.AssetCheckEvaluation(
                asset_key=spec.asset_key,
                check_name=spec.name,
                passed=bool(passed),
                partition=key,
                metadata={k: _metadata_value(v) for k, v in numbers.items()} | own,
                target_materialization_data=targets.get(key),
                severity=severity,
                blocking=spec.blocking,
            )
            for key, passed, numbers in results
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
    limit: str = "",
    **counts: int,
) -> dg.AssetCheckResult:
    """The result of a check whose run holds nothing it applies to (a run without a motored
    recording for a motored check, a run whose every measurement was set aside, ...): passed,
    with ``skipped`` saying why, so a repeat or a fix never turns the asset red for nothing.
    With ``context``, the ``skipped`` measurements (of another mode) are named in its table as
    not applicable, as :func:`record_per_measurement` does. (A run of one such measurement
    yields no result at all: :class:`assets.per_measurement.Check`.)"""
    metadata: dict[str, Any] = {"per_measurement": dg.MetadataValue.json({})}
    if context is not None and skipped:
        metadata.update(record_per_measurement(context, [], skipped, spec=spec, limit=limit))
    return dg.AssetCheckResult(passed=True, metadata={**metadata, "skipped": reason, **counts})
