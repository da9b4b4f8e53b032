"""Per-measurement bench artefacts (docs/method.md §5), one dynamic partition per measurement:

``raw_captures`` (validated samples) -> ``motored_tdc`` (index-to-TDC from motored recordings)
-> ``pressure_cycles`` (pegged, TDC-referenced mean cycle) + ``pressure_cycle_traces`` (every cycle).

A run may cover one measurement or a range of them (``BackfillPolicy.single_run``); each
measurement is streamed through on its own, and one that breaks the bench data contract is set
aside with its reason (``rejected_measurements``) while the others carry on. A run of a single
measurement fails with the reader's message instead.
"""

import functools
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import dagster as dg
import numpy as np
import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq

from assets.checks import nothing_to_check, record_per_measurement
from assets.dagster_internals import partition_metadata_adder
from assets.io_manager import arrow_table_schema
from assets.partitions import measurement_partitions
from assets.resources import CyclebenchSettings
from assets.storage.compaction import COMPACTED, refresh_compacted
from assets.storage.files import (
    partition_path,
    read_artefact,
    read_campaign_partitions,
    read_partition,
    write_partition,
)
from assets.storage.landing import (
    clear_rejection,
    load_measurement,
    purge_measurement,
    read_rejection,
    record_rejection,
)
from assets.storage.processed import record_processed_folder
from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.contract import (
    Campaign,
    Measurement,
    check_operating_point,
    operating_points_of_vehicle,
    read_campaign,
)
from pipelines.bench.crank_angle import (
    pressure_cycles_from_ca_capture,
    pressure_cycles_from_capture,
)
from pipelines.bench.plausibility import OP_CELL_MARGIN
from pipelines.bench.readers import (
    DEFAULT_MAX_BYTES,
    CrankAngleCapture,
    TimeDomainCapture,
    read_pressure_capture,
)
from pipelines.bench.rules import fail
from pipelines.bench.tdc import (
    TdcEstimate,
    TdcReference,
    ca_tdc_shift_from_motored,
    campaign_tdc_reference,
    tdc_from_motored_capture,
)
from pipelines.errors import BenchDataError

GROUP = "bench"
SINGLE_RUN = dg.BackfillPolicy.single_run()


class CaptureConfig(dg.Config):
    """Crank-angle conversion settings (defaults: ``pipelines.bench.crank_angle.CrankAngleConfig``)."""

    resolution_deg: float = 0.1
    min_cycles: int = 0
    """Fewest valid cycles; 0 = the settings' ``min_cycles`` (``CYCLEBENCH_MIN_CYCLES``)."""
    pegging: str = "manifold"
    max_capture_mb: float = DEFAULT_MAX_BYTES / 1024**2
    op_cell_margin_cells: float = OP_CELL_MARGIN
    """``op-set-point-mismatch``: how many grid cells a set point may lie outside its OP's cell
    (``raw_captures``): 2 by default (campaigns planned on the paper's OPs pass), 0 for the
    strict check (a fired set point in its OP's cell, a motored speed in its speed range)."""

    def crank_angle(self, settings: CyclebenchSettings) -> CrankAngleConfig:
        return CrankAngleConfig(
            resolution_deg=self.resolution_deg,
            min_cycles=self.min_cycles or settings.min_cycles,
            pegging=self.pegging,
        )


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
    frame: pl.DataFrame, measurement: Measurement, constants: dict[str, object] | None = None
) -> pa.Table:
    """``frame`` led by the measurement's identity columns (and any per-measurement constants)."""
    columns = {**identity(measurement), **(constants or {})}
    table = frame.to_arrow()
    lead = [constant_column(v, table.num_rows) for v in columns.values()]
    return pa.Table.from_arrays([*lead, *table.columns], names=[*columns, *table.column_names])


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
                    own[key] = (
                        dict(outcome)
                        if outcome is not None
                        else {"set_aside": set_aside_earlier(settings.warehouse, key)}
                    )
                    if len(keys) > 1 and (i % 5 == 0 or i == len(keys)):
                        context.log.info(f"{stage}: {i}/{len(keys)} measurements")
                    continue
                record_rejection(settings.warehouse, key, stage, err)
                purged = purge_measurement(settings.warehouse, key)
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
    return dg.MaterializeResult(
        metadata={
            "measurements": len(done),
            "set_aside": dg.MetadataValue.json(set_aside),
            "skipped_upstream_missing": dg.MetadataValue.json(skipped),
        }
    )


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
    add = _partition_metadata_adder(context)
    for key, values in own.items():
        for asset_key in context.selected_asset_keys:
            files = partition_file_metadata(settings.warehouse, asset_key.path[-1], key)
            add({k: v for k, v in {**values, **files}.items() if _shown(v)}, asset_key, key)


def _partition_metadata_adder(
    context: dg.AssetExecutionContext,
) -> Callable[[dict[str, object], dg.AssetKey, str], None]:
    """``context.add_asset_metadata(metadata, asset_key, partition_key)`` without its per-call
    partition check (:func:`assets.dagster_internals.partition_metadata_adder`)."""
    return partition_metadata_adder(context)


def _shown(value: object) -> bool:
    """Not a NaN (a motored recording has no CA50): Dagster shows no empty figure."""
    return not (isinstance(value, float) and not np.isfinite(value))


# ------------------------------------------------------------------------------ raw_captures


def capture_frame(capture: TimeDomainCapture | CrankAngleCapture) -> pl.DataFrame:
    """Samples as stored: float32 where it loses nothing the sensor resolves (a 0.01 bar sensor on
    float32 keeps 1e-5 bar at 100 bar)."""
    if isinstance(capture, TimeDomainCapture):
        n = capture.n_samples
        return pl.DataFrame(
            {
                "sample": np.arange(n, dtype=np.int32),
                "pressure_bar": capture.pressure_bar.astype(np.float32),
                "encoder_a": capture.encoder_a.astype(np.float32),
                "encoder_z": capture.encoder_z.astype(np.float32),
                **_injection_column(capture.injection),
            }
        )
    n_cycles, n_points = capture.pressure_bar.shape
    return pl.DataFrame(
        {
            "cycle": np.repeat(np.arange(1, n_cycles + 1, dtype=np.int32), n_points),
            "crank_deg": np.tile(capture.crank_deg, n_cycles),
            "pressure_bar": capture.pressure_bar.reshape(-1).astype(np.float32),
            **_injection_column(capture.injection),
        }
    )


def _injection_column(injection: np.ndarray | None) -> dict[str, np.ndarray]:
    """The optional ``injection`` column (float32, as the pressure), absent without a channel."""
    return {} if injection is None else {"injection": injection.reshape(-1).astype(np.float32)}


def _injection_of(frame: pl.DataFrame) -> np.ndarray | None:
    return (
        frame["injection"].to_numpy().astype(np.float64) if "injection" in frame.columns else None
    )


def capture_constants(capture: TimeDomainCapture | CrankAngleCapture) -> dict[str, object]:
    """What is the same for every sample of a capture: its domain and its time base."""
    if isinstance(capture, TimeDomainCapture):
        return {
            "domain": "time",
            "sample_interval_s": capture.sample_interval_s,
            "start_offset_s": capture.start_offset_s,
        }
    return {"domain": "crank"}


def capture_from_frame(frame: pl.DataFrame, source: Path) -> TimeDomainCapture | CrankAngleCapture:
    if frame["domain"][0] == "time":
        return TimeDomainCapture(
            source=source,
            sample_interval_s=float(frame["sample_interval_s"][0]),
            start_offset_s=float(frame["start_offset_s"][0]),
            pressure_bar=frame["pressure_bar"].to_numpy().astype(np.float64),
            encoder_a=frame["encoder_a"].to_numpy().astype(np.float64),
            encoder_z=frame["encoder_z"].to_numpy().astype(np.float64),
            injection=_injection_of(frame),
        )
    n_cycles = int(frame["cycle"].max())
    pressure = frame["pressure_bar"].to_numpy().astype(np.float64).reshape(n_cycles, -1)
    crank = frame["crank_deg"].to_numpy()[: pressure.shape[1]].astype(np.float64)
    inj = _injection_of(frame)
    return CrankAngleCapture(
        source=source,
        crank_deg=crank,
        pressure_bar=pressure,
        injection=None if inj is None else inj.reshape(n_cycles, -1),
    )


@dg.asset(
    group_name=GROUP,
    partitions_def=measurement_partitions,
    backfill_policy=SINGLE_RUN,
    deps=["operating_points"],  # the unknown-op / op-set-point-mismatch gate reads it
    kinds={"numpy", "parquet"},
    description="Validated samples of each measurement's pressure file (TDMS, CSV, Parquet or "
    "crank-angle CSV), pressure in bar (not yet pegged), encoder channels in volts.",
)
def raw_captures(
    context: dg.AssetExecutionContext, config: CaptureConfig, settings: CyclebenchSettings
) -> dg.MaterializeResult:
    planned = read_artefact(settings.warehouse, "operating_points")
    # per vehicle, each OP with its grid cell and planned point, for the op-set-point-mismatch
    # gate (names only from a table written before the cells were stored; vehicle None from one
    # written before the OPs carried their vehicle)
    cell = ("speed_low_rpm", "speed_high_rpm", "torque_low_nm", "torque_high_nm")
    point = ("engine_speed_rpm", "engine_torque_nm")
    by_vehicle: dict[str | None, set[str] | dict[str, tuple]] = {}
    if planned is not None:
        cols = [*cell, *point] if set(cell) | set(point) <= set(planned.columns) else []
        cols = cols or ([*cell] if set(cell) <= set(planned.columns) else [])
        if "vehicle" in planned.columns:
            parts = planned.partition_by("vehicle", as_dict=True, maintain_order=True)
            groups = {str(k[0]): part for k, part in parts.items()}
        else:
            groups = {None: planned}
        for vehicle, ops in groups.items():
            by_vehicle[vehicle] = (
                {r[0]: r[1:] for r in ops.select("op", *cols).iter_rows()}
                if cols
                else set(ops["op"].to_list())
            )

    def work(key: str) -> dict[str, float]:
        # the files as taken now are processed, whatever becomes of them (landing_sensor and
        # `cyclebench pending` never start them again; a set-aside one waits for a change)
        record_processed_folder(settings.warehouse, settings.landing_path, key)
        clear_rejection(settings.warehouse, key)
        campaign, measurement = load_measurement(settings.landing_path, key)
        if by_vehicle:
            check_operating_point(
                measurement,
                operating_points_of_vehicle(campaign, by_vehicle),
                margin_cells=config.op_cell_margin_cells,
            )
        capture = read_pressure_capture(
            measurement, campaign, max_bytes=int(config.max_capture_mb * 1024**2)
        )
        rows = write_partition(
            settings.warehouse,
            "raw_captures",
            key,
            with_identity(capture_frame(capture), measurement, capture_constants(capture)),
        )
        return {"rows": rows}

    return for_each_measurement(context, settings, "raw_captures", work)


def load_capture(
    settings: CyclebenchSettings, key: str
) -> tuple[Campaign, Measurement, TimeDomainCapture | CrankAngleCapture] | None:
    frame = read_partition(settings.warehouse, "raw_captures", key)
    if frame is None:
        return None
    campaign, measurement = load_measurement(settings.landing_path, key)
    return campaign, measurement, capture_from_frame(frame, measurement.pressure_file)


# ------------------------------------------------------------------------------ motored_tdc

TDC_SCHEMA = {
    "campaign": pl.Utf8,
    "measurement": pl.Utf8,
    "op": pl.Utf8,
    "fuel": pl.Utf8,
    "mode": pl.Utf8,
    "domain": pl.Utf8,
    "index_to_tdc_deg": pl.Float64,
    "peak_after_index_deg": pl.Float64,
    "loss_angle_deg": pl.Float64,
    "loss_angle_method": pl.Utf8,
    "speed_rpm": pl.Float64,
    "n_cycles": pl.Int64,
    "peak_pressure_bar": pl.Float64,
}


@dg.asset(
    group_name=GROUP,
    partitions_def=measurement_partitions,
    backfill_policy=SINGLE_RUN,
    deps=[raw_captures],
    kinds={"numpy", "parquet"},
    description="For each motored recording: the angle from the encoder index to firing TDC "
    "(peak of the motored cycle plus the thermodynamic loss angle). Fired recordings write nothing.",
)
def motored_tdc(
    context: dg.AssetExecutionContext, config: CaptureConfig, settings: CyclebenchSettings
) -> dg.MaterializeResult:
    cfg = config.crank_angle(settings)

    def work(key: str) -> dict[str, float] | None:
        if not partition_path(settings.warehouse, "raw_captures", key).exists():
            return None
        if load_measurement(settings.landing_path, key)[1].mode != "motored":
            return {}  # fired: nothing to read here
        campaign, measurement, capture = load_capture(settings, key)
        if isinstance(capture, TimeDomainCapture):
            est: TdcEstimate = tdc_from_motored_capture(capture, measurement, campaign, config=cfg)
            domain = "time"
        else:
            est = ca_tdc_shift_from_motored(capture, measurement, campaign, config=cfg)
            domain = "crank"
        row = {**identity(measurement), "domain": domain, **est.__dict__}
        write_partition(
            settings.warehouse, "motored_tdc", key, pl.DataFrame([row], schema=TDC_SCHEMA)
        )
        return {"index_to_tdc_deg": est.index_to_tdc_deg}

    return for_each_measurement(context, settings, "motored_tdc", work)


def campaign_tdc(settings: CyclebenchSettings, campaign: Campaign, domain: str) -> TdcReference:
    """The campaign's TDC for its ``domain`` captures and where it came from
    (:func:`pipelines.bench.tdc.campaign_tdc_reference`: ``[tdc]`` measured, ``[encoder]
    index_to_tdc_deg``, the motored recordings of that domain in the warehouse, or as recorded)."""
    estimates: list[TdcEstimate] = []
    if campaign.measured_tdc is None and not (
        domain == "time" and campaign.index_to_tdc_deg is not None
    ):
        rows = read_campaign_partitions(settings.warehouse, "motored_tdc", campaign.name)
        if rows is not None:
            estimates = [
                TdcEstimate(**{k: r[k] for k in TdcEstimate.__dataclass_fields__})
                for r in rows.filter(pl.col("domain") == domain).iter_rows(named=True)
            ]
    return campaign_tdc_reference(campaign, domain, estimates)


def campaign_tdc_deg(settings: CyclebenchSettings, campaign: Campaign, domain: str) -> float:
    """The campaign's index-to-TDC angle (time domain) or TDC shift (crank-angle domain):
    :func:`campaign_tdc`'s angle."""
    return campaign_tdc(settings, campaign, domain).deg


# ------------------------------------------------------------------------------ pressure_cycles


@dg.multi_asset(
    group_name=GROUP,
    partitions_def=measurement_partitions,
    backfill_policy=SINGLE_RUN,
    specs=[
        dg.AssetSpec(
            "pressure_cycles",
            deps=[raw_captures, motored_tdc],
            kinds={"numpy", "parquet"},
            description="Mean and standard deviation of pegged cylinder pressure per crank angle "
            "(uniform grid, 0 = firing TDC) over the valid cycles of each measurement, with the "
            "TDC used (tdc_source: measured, configured, motored or recorded).",
        ),
        dg.AssetSpec(
            "pressure_cycle_traces",
            deps=[raw_captures, motored_tdc],
            kinds={"numpy", "parquet"},
            description="Every complete cycle on the same grid, with its valid flag and reason.",
        ),
    ],
)
def pressure_cycles(
    context: dg.AssetExecutionContext, config: CaptureConfig, settings: CyclebenchSettings
):
    cfg = config.crank_angle(settings)
    stats: dict[str, list[float]] = {"peg_error_bar": [], "n_cycles": [], "flagged": []}

    def work(key: str) -> dict[str, float] | None:
        loaded = load_capture(settings, key)
        if loaded is None:
            return None
        campaign, measurement, capture = loaded
        if isinstance(capture, TimeDomainCapture):
            tdc = campaign_tdc(settings, campaign, "time")
            cycles = pressure_cycles_from_capture(
                capture, measurement, campaign, index_to_tdc_deg=tdc.deg, config=cfg
            )
        else:
            tdc = campaign_tdc(settings, campaign, "crank")
            cycles = pressure_cycles_from_ca_capture(
                capture, measurement, campaign, tdc_shift_deg=tdc.deg, config=cfg
            )
        m = cycles.crank_deg.size
        mean = pl.DataFrame(
            {
                "crank_deg": cycles.crank_deg,
                "pressure_bar": cycles.mean_bar,
                "pressure_std_bar": cycles.std_bar,
                "n_cycles": np.full(m, cycles.n_cycles, dtype=np.int32),
                "tdc_offset_deg": np.full(m, cycles.tdc_offset_deg),
                "peg_offset_bar": np.full(m, cycles.peg_offset_bar),
            }
        )
        n = cycles.cycles_bar.shape[0]
        traces = pl.DataFrame(
            {
                "cycle": np.repeat(np.arange(1, n + 1, dtype=np.int32), m),
                "valid": np.repeat(cycles.valid, m),
                "flag_reason": pl.Series(
                    np.repeat(np.asarray(cycles.flag_reasons, dtype=object), m), dtype=pl.Utf8
                ).cast(pl.Categorical),
                "crank_deg": np.tile(cycles.crank_deg.astype(np.float32), n),
                "pressure_bar": cycles.cycles_bar.reshape(-1).astype(np.float32),
                **_injection_column(cycles.injection_cycles),
            }
        )
        tdc_columns = {
            "tdc_source": pl.lit(tdc.source, dtype=pl.Utf8),
            "tdc_source_note": pl.lit(tdc.note, dtype=pl.Utf8),
            "tdc_uncertainty_deg": pl.lit(tdc.uncertainty_deg, dtype=pl.Float64),
        }
        write_partition(
            settings.warehouse,
            "pressure_cycles",
            key,
            with_identity(mean.with_columns(**tdc_columns), measurement),
        )
        write_partition(
            settings.warehouse, "pressure_cycle_traces", key, with_identity(traces, measurement)
        )
        d = cycles.diagnostics
        stats["peg_error_bar"].append(
            abs(float(d["pegged_bdc_pressure_bar"]) - measurement.intake_manifold_pressure_bar)
        )
        stats["n_cycles"].append(cycles.n_cycles)
        stats["flagged"].append(int(n - cycles.n_cycles))
        return {"valid_cycles": cycles.n_cycles, "flagged_cycles": int(n - cycles.n_cycles)}

    result = for_each_measurement(context, settings, "pressure_cycles", work)
    meta = dict(result.metadata or {})
    meta["min_valid_cycles"] = int(min(stats["n_cycles"], default=0))
    meta["flagged_cycles_left_out"] = int(sum(stats["flagged"]))
    meta["max_peg_error_bar"] = float(max(stats["peg_error_bar"], default=0.0))
    yield dg.MaterializeResult(asset_key="pressure_cycles", metadata=meta)
    yield dg.MaterializeResult(
        asset_key="pressure_cycle_traces", metadata=dict(result.metadata or {})
    )


# ------------------------------------------------------------------------------ checks


def partition_frames(
    settings: CyclebenchSettings, keys: Sequence[str], asset: str
) -> list[pl.DataFrame]:
    """The written partitions of ``asset`` among ``keys`` (set-aside ones are simply absent)."""
    return [f for k in keys if (f := read_partition(settings.warehouse, asset, k)) is not None]


def partition_table(settings: CyclebenchSettings, keys: Sequence[str], asset: str) -> pl.DataFrame:
    """Those partitions as one frame (empty when none)."""
    frames = partition_frames(settings, keys, asset)
    return pl.concat(frames, how="diagonal_relaxed") if frames else pl.DataFrame()


@dg.asset_check(
    asset="pressure_cycles",
    description="Every averaged measurement has at least the "
    "configured number of complete, unflagged cycles, and no flagged cycle in its mean.",
    partitions_def=measurement_partitions,
)
def enough_valid_cycles(
    context: dg.AssetCheckExecutionContext, settings: CyclebenchSettings
) -> dg.AssetCheckResult:
    frames = partition_frames(settings, context.partition_keys, "pressure_cycles")
    if not frames:
        return nothing_to_check("no averaged measurement in this run", measurements=0)
    fewest = min((int(f["n_cycles"][0]) for f in frames), default=0)
    results = [
        (
            f"{f['campaign'][0]}/{f['measurement'][0]}",
            int(f["n_cycles"][0]) >= settings.min_cycles,
            {"valid_cycles": int(f["n_cycles"][0]), "min_cycles": settings.min_cycles},
        )
        for f in frames
    ]
    return dg.AssetCheckResult(
        passed=fewest >= settings.min_cycles,
        metadata={
            "measurements": len(frames),
            "fewest_cycles": fewest,
            **record_per_measurement(context, results),
        },
    )


@dg.asset_check(
    asset="pressure_cycles",
    description="Pegged pressure at intake BDC within 0.05 bar of the intake manifold pressure.",
    partitions_def=measurement_partitions,
)
def pegged_at_manifold_pressure(
    context: dg.AssetCheckExecutionContext, settings: CyclebenchSettings
) -> dg.AssetCheckResult:
    worst = 0.0
    lo, hi = CrankAngleConfig().peg_window_deg  # the window pressure_cycles pegs (not a setting)
    frames = partition_frames(settings, context.partition_keys, "pressure_cycles")
    if not frames:
        return nothing_to_check("no averaged measurement in this run", measurements=0)
    results = []
    for f in frames:
        key = f"{f['campaign'][0]}/{f['measurement'][0]}"
        _, measurement = load_measurement(settings.landing_path, key)
        bdc = f.filter(pl.col("crank_deg").is_between(lo, hi))["pressure_bar"].mean()
        error = abs(float(bdc) - measurement.intake_manifold_pressure_bar)
        worst = max(worst, error)
        numbers = {
            "pegged_bdc_pressure_bar": float(bdc),
            "intake_manifold_pressure_bar": measurement.intake_manifold_pressure_bar,
            "error_bar": error,
            "tolerance_bar": 0.05,
        }
        results.append((key, error <= 0.05, numbers))
    return dg.AssetCheckResult(
        passed=worst <= 0.05,
        metadata={
            "max_error_bar": worst,
            "measurements": len(frames),
            **record_per_measurement(context, results),
        },
    )


@dg.asset_check(
    asset="motored_tdc",
    description="A TDC reference exists for every campaign of the run ([tdc] measured_deg or "
    "index_to_tdc_deg in campaign.toml, or a processed motored recording).",
    partitions_def=measurement_partitions,
)
def tdc_found(
    context: dg.AssetCheckExecutionContext, settings: CyclebenchSettings
) -> dg.AssetCheckResult:
    campaigns = sorted({k.partition("/")[0] for k in context.partition_keys})
    missing, sources = [], {}
    for name in campaigns:
        try:
            campaign = read_campaign(settings.landing_path / name)
        except BenchDataError:
            continue  # set aside with its reason; not a TDC matter
        rows = read_campaign_partitions(settings.warehouse, "motored_tdc", name)
        given = campaign.index_to_tdc_deg is not None or campaign.measured_tdc is not None
        motored = rows is not None and rows.height > 0
        sources[name] = "campaign.toml" if given else "motored recording" if motored else "none"
        if not given and not motored:
            missing.append(name)
    results = [  # each measurement by its campaign's reference
        (key, sources[c] != "none", {"campaign": c, "tdc_reference": sources[c]})
        for key in context.partition_keys
        if (c := key.partition("/")[0]) in sources
    ]
    return dg.AssetCheckResult(
        passed=not missing,
        metadata={
            "campaigns": len(campaigns),
            "without_tdc": dg.MetadataValue.json(missing),
            **record_per_measurement(context, results),
        },
    )
