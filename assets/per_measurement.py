"""The per-measurement framework: how a step over measurement partitions runs, and how its assets
and checks are declared.

- :func:`per_measurement_asset` builds the Dagster definition of a per-measurement step: its
  assets (one or several outputs, one dynamic partition per measurement, ``single_run`` backfill,
  one group) with its checks as ``check_specs``, evaluated in the step itself once the assets
  are written. The step's function says what one measurement's work is; the factory runs it over
  the run's partitions (:func:`for_each_measurement`) and evaluates each selected check
  (:class:`CheckRun`, the opening lines every check shares). A check selected without its assets
  (the UI's "execute check") judges what is stored.
- :func:`for_each_measurement` runs the work of every partition of the run, setting aside a
  measurement that breaks the bench data contract with its reason while the others carry on; a
  run of a single measurement fails with the reader's message instead.
- :func:`identity` / :func:`with_identity` / :func:`constant_column`: the columns every
  per-measurement artefact starts with.
- :func:`measurement_of` / :func:`uncertainty_of`: the measurement's parsed metadata, read once
  (:func:`assets.storage.landing.load_measurement` keeps it while its files are unchanged).
"""

import functools
import threading
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import dagster as dg
import numpy as np
import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq

from assets.checks import nothing_to_check, other_modes, record_per_measurement, row_keys
from assets.dagster_internals import partition_metadata_adder
from assets.io_manager import arrow_table_schema
from assets.partitions import measurement_partitions
from assets.resources import CyclebenchSettings
from assets.storage.compaction import COMPACTED, refresh_compacted
from assets.storage.files import partition_path, read_partition
from assets.storage.landing import (
    load_measurement,
    purge_measurement,
    read_rejection,
    record_rejection,
)
from assets.storage.processed import step_done
from pipelines.bench.contract import Campaign, Measurement
from pipelines.bench.rules import fail
from pipelines.core.accuracy import UncertaintySpec, uncertainty_spec
from pipelines.core.errors import BenchDataError
from pipelines.core.quantities import format_number, quantity

GROUP = "bench"
SINGLE_RUN = dg.BackfillPolicy.single_run()
STAGES: list[str] = []
"""The stage of every per-measurement step defined (what
:data:`assets.storage.processed.BENCH_STEPS` must name)."""
Work = Callable[[str], dict[str, Any] | None]
"""One measurement's work: its partition key in, its own figures out (its partition page's
metadata); None when its upstream artefact is missing (set aside earlier)."""


def measurement_of(settings: CyclebenchSettings, key: str) -> tuple[Campaign, Measurement]:
    """The parsed ``campaign.toml`` and ``measurement.toml`` of ``key`` (parsed once while the
    files are unchanged: :func:`assets.storage.landing.load_measurement`)."""
    return load_measurement(settings.landing_path, key)


_UNCERTAINTY: dict[int, tuple[Campaign, UncertaintySpec]] = {}
_UNCERTAINTY_LOCK = threading.Lock()


def uncertainty_of(campaign: Campaign) -> UncertaintySpec:
    """The campaign's ``[uncertainty]`` spec, parsed once per parsed campaign (the parsed
    campaign is itself kept while its file is unchanged)."""
    with _UNCERTAINTY_LOCK:
        held = _UNCERTAINTY.get(id(campaign))
        if held is not None and held[0] is campaign:
            return held[1]
    spec = uncertainty_spec(campaign.raw, campaign.path / "campaign.toml")
    with _UNCERTAINTY_LOCK:
        if len(_UNCERTAINTY) > 256:
            _UNCERTAINTY.clear()
        _UNCERTAINTY[id(campaign)] = (campaign, spec)  # the campaign held: its id stays its own
    return spec


def identity(measurement: Measurement) -> dict[str, object]:
    """The columns every per-measurement artefact starts with."""
    return {
        "campaign": measurement.campaign,
        "measurement": measurement.name,
        "op": measurement.op,
        "fuel": measurement.fuel if measurement.mode == "fired" else None,
        "mode": measurement.mode,
    }


@functools.lru_cache(maxsize=8)
def _zero_indices(n_rows: int) -> pa.Array:
    """One all-zero index array per table length, shared by that table's constant columns."""
    return pa.array(np.zeros(n_rows, dtype=np.int32))


def constant_column(value: object, n_rows: int) -> pa.Array:
    """A column holding one value on every row, as a one-entry dictionary: no per-row copy in
    memory, one dictionary page in Parquet (readers see a plain string or number column)."""
    if value is None:  # a string label that is unset (the fuel of a motored measurement)
        return pa.DictionaryArray.from_arrays(
            pa.nulls(n_rows, pa.int32()), pa.array([], pa.string())
        )
    kind = pa.string() if isinstance(value, str) else None
    return pa.DictionaryArray.from_arrays(_zero_indices(n_rows), pa.array([value], type=kind))


def with_identity(
    frame: pl.DataFrame | pa.Table,
    measurement: Measurement,
    constants: dict[str, object] | None = None,
) -> pa.Table:
    """``frame`` (a polars frame or an Arrow table) led by the measurement's identity columns
    (and any per-measurement constants)."""
    columns = {**identity(measurement), **(constants or {})}
    table = frame if isinstance(frame, pa.Table) else frame.to_arrow()
    lead = [constant_column(v, table.num_rows) for v in columns.values()]
    return pa.Table.from_arrays([*lead, *table.columns], names=[*columns, *table.column_names])


def nulls_declared(table: pa.Table) -> pa.Table:
    """``table`` with every column that holds no null declared non-nullable, so that Parquet
    writes no definition level per row for it (a quarter of the write time of a 1 M-row raw
    capture); readers see the same columns, types and values (the fuel of a motored recording,
    all null, stays nullable)."""
    fields = [
        f.with_nullable(False) if f.nullable and column.null_count == 0 else f
        for f, column in zip(table.schema, table.columns, strict=True)
    ]
    schema = pa.schema(fields, metadata=table.schema.metadata)
    return (
        table if schema.equals(table.schema) else pa.Table.from_arrays(table.columns, schema=schema)
    )


def internal_error(
    settings: CyclebenchSettings, key: str, stage: str, exc: Exception
) -> BenchDataError:
    """An exception no rule foresaw, as the rejection ``internal-error`` of that measurement:
    the file is the one the exception names when it is in the measurement's folder (an
    ``OSError``), else the measurement folder; the reason holds the exception's type and text
    (the traceback goes to the run's log). The original exception is kept as the cause."""
    folder = settings.landing_path / key
    path: Path = folder
    named = getattr(exc, "filename", None)
    if isinstance(named, str | Path) and Path(named).is_relative_to(folder):
        path = Path(named)
    text = str(exc)
    if len(text) > 2000:  # a numba typing error runs to pages; the log keeps all of it
        text = text[:2000] + " [...]"
    err = fail(
        path,
        "internal-error",
        f"{type(exc).__name__}: {text} (at {stage}; no rule of the bench data contract foresaw "
        "this: report it with this message, the run's log holds the traceback)",
    )
    err.__cause__ = exc
    return err


def for_each_measurement(
    context: dg.AssetExecutionContext,
    settings: CyclebenchSettings,
    stage: str,
    work: Callable[[str], dict[str, float] | None],
) -> dg.MaterializeResult:
    """Run ``work(key)`` for every partition of this run, setting aside each measurement whose
    work fails: with its rule when it breaks the contract (``BenchDataError``), as
    ``internal-error`` with the exception text for any other exception; the others carry on."""
    keys = list(context.partition_keys)
    done, set_aside, skipped = [], [], []
    own: dict[str, dict[str, object]] = {}  # each measurement's own metadata, for its partition

    def attempt(key: str) -> tuple[dict[str, float] | None, BenchDataError | None]:
        try:
            return work(key), None
        except BenchDataError as err:
            return None, err
        except Exception as exc:  # one measurement's failure, whatever it is, is its own
            context.log.error(
                f"{stage}: unexpected error for {key}:\n" + "".join(traceback.format_exception(exc))
            )
            return None, internal_error(settings, key, stage, exc)

    # Measurements are independent: overlap them on the machine's cores (the readers, numba
    # kernels and Parquet codecs release the GIL for most of their time).
    workers = max(1, min(settings.measurement_workers, len(keys)))
    try:
        with ThreadPoolExecutor(max_workers=workers, thread_name_prefix=stage) as pool:
            outcomes = pool.map(attempt, keys)
            for i, (key, (outcome, err)) in enumerate(zip(keys, outcomes, strict=True), start=1):
                if err is None:
                    (skipped if outcome is None else done).append(key)
                    # its partitions of this step are written: the last step commits it
                    step_done(settings.warehouse, key, stage, context.run.run_id)
                    own[key] = (
                        dict(outcome)
                        if outcome is not None
                        else {"set_aside": set_aside_earlier(settings.warehouse, key)}
                    )
                    if len(keys) > 1 and (i % 5 == 0 or i == len(keys)):
                        context.log.info(f"{stage}: {i}/{len(keys)} measurements")
                    continue
                record_rejection(settings.warehouse, key, stage, err)
                observe_set_aside(context, key, stage, err)
                purged = purge_measurement(settings.warehouse, key)
                # set aside: that is its result, committed now (not taken again until a change)
                step_done(settings.warehouse, key, stage, context.run.run_id, set_aside=True)
                context.log.error(
                    f"{stage}: set aside {key}: {err}"
                    + (f" (its partitions of {purged} removed)" if purged else "")
                )
                if len(keys) == 1:
                    raise dg.Failure(
                        description=f"{key} set aside at {stage}: {err}",
                        metadata={"rule": err.rule, "file": err.path},
                    ) from (err.__cause__ if err.rule == "internal-error" else err)
                set_aside.append(key)
                own[key] = {"set_aside": f"at {stage}: {err}", "rule": err.rule}
    finally:
        # the views read compacted copies of the summary artefacts: bring those this step wrote
        # up to date for the campaigns touched, also when a single-measurement run fails (a
        # purge refreshes its own campaign)
        written = {key.path[-1] for key in context.selected_asset_keys}.intersection(COMPACTED)
        if written:
            refresh_compacted(
                settings.warehouse,
                campaigns={k.partition("/")[0] for k in keys},
                artefacts=sorted(written),
            )
    add_partition_metadata(context, settings, own)
    if len(keys) == 1 and skipped:
        raise dg.Failure(
            description=f"{keys[0]}: its upstream artefact is missing (set aside "
            "earlier; see rejected_measurements)"
        )
    # the run's counts, named as the run's: Dagster shows them on every partition's page too
    return dg.MaterializeResult(
        metadata={
            "run_measurements_written": len(done),
            "run_set_aside": dg.MetadataValue.json(set_aside),
            "run_skipped_upstream_missing": dg.MetadataValue.json(skipped),
        }
    )


def observe_set_aside(
    context: dg.AssetExecutionContext, key: str, stage: str, err: BenchDataError
) -> None:
    """The set-aside record on the measurement's own partition page of every asset of the step
    (an observation: a set-aside measurement writes no partition, and a failed run's page
    otherwise says only that it did not materialise): the rule, the message and the file."""
    metadata = {
        "set_aside": f"at {stage}",
        "rule": err.rule,
        "reason": str(err),
        "file": err.path or "",
        "fix": "fix or replace its files in the landing folder; the next run or sensor tick "
        "takes it again (docs/operations.md)",
    }
    for asset_key in context.selected_asset_keys:
        context.log_event(
            dg.AssetObservation(asset_key=asset_key, partition=key, metadata=metadata)
        )


def partition_value(name: str, value: object) -> object:
    """A measurement's figure as its partition page shows it: a float to the decimals of its
    quantity in the report's registry (:data:`pipelines.core.quantities.QUANTITIES`), one
    without an entry to 4 significant digits (a magnitude below 1e-12, floating-point noise of
    a difference of equal numbers, as 0); anything else unchanged."""
    if not isinstance(value, float):
        return value
    q = quantity(name)
    if q is not None:
        return float(format_number(value, q.decimals))
    return 0.0 if abs(value) < 1e-12 else float(f"{value:.4g}")


def set_aside_earlier(warehouse: str, key: str) -> str:
    """Why a measurement has no upstream partition: its set-aside record, if any."""
    record = read_rejection(warehouse, key)
    if record is None:
        return "upstream artefact missing"
    return f"earlier, at {record['stage']}: {record['rule']} ({record['file']})"


def partition_file_metadata(warehouse: str, asset: str, key: str) -> dict[str, object]:
    """``dagster/row_count`` and ``dagster/column_schema`` of one written partition, from its
    Parquet footer ({} when the measurement wrote none, e.g. a fired one in ``motored_tdc``)."""
    path = partition_path(warehouse, asset, key)
    try:
        with path.open("rb") as f:
            meta = pq.ParquetFile(f).metadata
    except FileNotFoundError:
        return {}
    return {
        "dagster/row_count": meta.num_rows,
        "dagster/column_schema": arrow_table_schema(meta.schema.to_arrow_schema()),
    }


def add_partition_metadata(
    context: dg.AssetExecutionContext,
    settings: CyclebenchSettings,
    own: dict[str, dict[str, object]],
) -> None:
    """Each measurement's own figures on its own partition page, per asset of the step, beside
    the run-wide counts: what ``work`` returned (IMEP, CA50, NOx, SR, valid cycles, ...), the
    rule of a set-aside one, and the written partition's row count and column schema."""
    add = partition_metadata_adder(context)  # without the per-call partition check
    for key, values in own.items():
        links = report_links(settings.warehouse, key)
        for asset_key in context.selected_asset_keys:
            files = partition_file_metadata(settings.warehouse, asset_key.path[-1], key)
            shown = {k: partition_value(k, v) for k, v in values.items() if _shown(v)}
            add({**shown, **files, **links}, asset_key, key)


def report_links(warehouse: str, key: str) -> dict[str, dg.MetadataValue]:
    """Where the measurement's campaign report and its figures are (written by
    ``campaign_report``, after the bench steps: the paths may not exist yet)."""
    folder = f"{str(warehouse).rstrip('/')}/reports/{key.partition('/')[0]}"
    return {
        "campaign_report": dg.MetadataValue.path(f"{folder}/report.html"),
        "report_figures": dg.MetadataValue.path(folder),
    }


def _shown(value: object) -> bool:
    """Not a NaN (a motored recording has no CA50): Dagster shows no empty figure."""
    return not (isinstance(value, float) and not np.isfinite(value))


def partition_frames(
    settings: CyclebenchSettings, keys: Sequence[str], asset: str
) -> list[pl.DataFrame]:
    """The written partitions of ``asset`` among ``keys`` (set-aside ones are simply absent)."""
    return [f for k in keys if (f := read_partition(settings.warehouse, asset, k)) is not None]


def partition_table(settings: CyclebenchSettings, keys: Sequence[str], asset: str) -> pl.DataFrame:
    """Those partitions as one frame (empty when none)."""
    frames = partition_frames(settings, keys, asset)
    return pl.concat(frames, how="diagonal_relaxed") if frames else pl.DataFrame()


# ------------------------------------------------------------------------------ checks


@dataclass
class CheckRun:
    """What a per-measurement check judges, and the lines every check opens with: the run's
    partitions, their stored rows, the measurements of the other mode (not applicable: no
    evaluation), and the per-measurement record of its evaluations."""

    context: Any
    """The step's context (``partition_keys``, ``has_partition_key``, ``instance``)."""
    settings: CyclebenchSettings
    spec: dg.AssetCheckSpec
    limit: str = ""
    """The check's limit in words, for the ``measurements_table`` of its verdict."""
    not_applicable: dict[str, str] = field(default_factory=dict)
    """``{key: why}`` of the run's measurements of the other mode, once asked for."""

    @property
    def keys(self) -> list[str]:
        return list(self.context.partition_keys)

    def frames(self, asset: str) -> list[pl.DataFrame]:
        return partition_frames(self.settings, self.keys, asset)

    def table(self, asset: str) -> pl.DataFrame:
        return partition_table(self.settings, self.keys, asset)

    def rows_of_mode(
        self, asset: str, mode: str, *, select: bool = True
    ) -> tuple[pl.DataFrame, dict[str, str]]:
        """The stored rows of ``asset`` for the run's ``mode`` ("fired", "motored")
        measurements (``select=False``: every stored row, for an artefact only that mode
        writes), and ``{key: why}`` of the measurements of another mode (not applicable)."""
        rows = self.table(asset)
        if select and rows.height:
            rows = rows.filter(pl.col("mode") == mode)
        others = other_modes(self.settings.landing_path, self.keys, row_keys(rows), mode)
        self.not_applicable.update(others)
        return rows, others

    def record(
        self,
        results: Sequence[tuple[str, bool, Mapping[str, Any]]],
        skipped: Mapping[str, str] | None = None,
        severity: dg.AssetCheckSeverity = dg.AssetCheckSeverity.ERROR,
    ) -> dict[str, Any]:
        """:func:`assets.checks.record_per_measurement` for this check."""
        return record_per_measurement(
            self.context, results, skipped, severity, spec=self.spec, limit=self.limit
        )

    def nothing(
        self, reason: str, skipped: Mapping[str, str] | None = None, **counts: int
    ) -> dg.AssetCheckResult:
        """:func:`assets.checks.nothing_to_check` for this check."""
        return nothing_to_check(
            reason, self.context, skipped, spec=self.spec, limit=self.limit, **counts
        )


@dataclass(frozen=True)
class Check:
    """A per-measurement check: its name, the asset it judges, how (``evaluate``) and its limit
    in words (``limit``, a column of the table its verdict carries)."""

    name: str
    asset: str
    description: str
    evaluate: Callable[[CheckRun], dg.AssetCheckResult]
    limit: str = ""
    spec: dg.AssetCheckSpec = field(init=False, repr=False)
    """Its Dagster check spec, partitioned like its asset (so the UI shows each measurement's
    evaluation on its partition)."""

    def __post_init__(self) -> None:
        spec = dg.AssetCheckSpec(
            self.name,
            asset=self.asset,
            description=self.description,
            partitions_def=measurement_partitions,
        )
        object.__setattr__(self, "spec", spec)

    def __call__(self, context: Any, settings: CyclebenchSettings) -> dg.AssetCheckResult | None:
        """The check's result on the partitions of ``context``, filed under its own key; None
        in a run of one measurement the check does not apply to (a motored recording for a
        fired check): the step yields no result, and Dagster resolves the check's evaluation of
        that partition to SKIPPED once the run has finished."""
        run = CheckRun(context, settings, self.spec, self.limit)
        r = self.evaluate(run)
        if context.has_partition_key and context.partition_key in run.not_applicable:
            context.log.info(
                f"{self.name} not applicable to {context.partition_key}: "
                f"{run.not_applicable[context.partition_key]}"
            )
            return None
        return dg.AssetCheckResult(
            passed=r.passed,
            asset_key=self.asset,
            check_name=self.name,
            metadata=r.metadata,
            severity=r.severity,
            description=r.description,
        )


def check(
    asset: str, description: str, name: str | None = None, *, limit: str = ""
) -> Callable[[Callable[[CheckRun], dg.AssetCheckResult]], Check]:
    """Declare a per-measurement check of ``asset`` (named after the function) with its
    ``limit`` in words; it is passed to :func:`per_measurement_asset` as one of its step's
    ``checks``."""

    def declare(evaluate: Callable[[CheckRun], dg.AssetCheckResult]) -> Check:
        return Check(name or evaluate.__name__, asset, description, evaluate, limit)

    return declare


# ------------------------------------------------------------------------------ the factory


@dataclass
class Step:
    """One run of a per-measurement step, as its function sees it."""

    context: dg.AssetExecutionContext
    settings: CyclebenchSettings
    finish: Callable[[], Mapping[str, Mapping[str, Any]]] | None = None
    """Set by the step's function: the run-wide metadata of each asset (by name) once every
    measurement is done, beside the counts every step reports."""
    extra: dict[str, Any] = field(default_factory=dict)


def per_measurement_asset(
    *,
    name: str,
    specs: Sequence[dg.AssetSpec],
    config: type[dg.Config],
    checks: Sequence[Check] = (),
    stage: str | None = None,
) -> Callable[[Callable[..., Work]], dg.AssetsDefinition]:
    """The Dagster definition of a per-measurement step ``name`` (its op's name) writing
    ``specs``, configured by ``config``, with ``checks`` as the check specs of its assets.

    The decorated function ``fn(step: Step, config) -> Work`` returns one measurement's work;
    :func:`for_each_measurement` runs it over the run's partitions (``stage`` names the step in
    set-aside records, default: the first asset's name). Then each selected check is evaluated
    on what was written and yielded as the step's ``AssetCheckResult``. A run that selects some
    checks without the assets (the UI's "execute check") only evaluates them."""
    stage = stage or specs[0].key.path[-1]
    STAGES.append(stage)
    specs = [
        spec.replace_attributes(group_name=GROUP, partitions_def=measurement_partitions)
        for spec in specs
    ]

    def decorate(fn: Callable[..., Work]) -> dg.AssetsDefinition:
        config_type = config

        def compute(
            context: dg.AssetExecutionContext,
            config: config_type,  # type: ignore[valid-type]
            settings: CyclebenchSettings,
        ) -> Iterator[dg.MaterializeResult | dg.AssetCheckResult]:
            selected = context.selected_asset_keys
            if selected:
                step = Step(context, settings)
                result = for_each_measurement(context, settings, stage, fn(step, config))
                extra = step.finish() if step.finish is not None else {}
                for spec in specs:
                    if spec.key in selected:
                        yield dg.MaterializeResult(
                            asset_key=spec.key,
                            metadata={
                                **(result.metadata or {}),
                                **extra.get(spec.key.path[-1], {}),
                            },
                        )
            for c in checks:
                if (
                    dg.AssetCheckKey(dg.AssetKey(c.asset), c.name)
                    in context.selected_asset_check_keys
                    and (result := c(context, settings)) is not None
                ):
                    yield result

        compute.__name__ = name
        compute.__doc__ = fn.__doc__
        return dg.multi_asset(
            name=name,
            specs=specs,
            check_specs=[c.spec for c in checks],
            backfill_policy=SINGLE_RUN,
            can_subset=True,
        )(compute)

    return decorate
