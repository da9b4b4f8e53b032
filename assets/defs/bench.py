"""Per-measurement bench artefacts (docs/method.md §5), one dynamic partition per measurement:

``raw_captures`` (validated samples) -> ``motored_tdc`` (index-to-TDC from motored recordings)
-> ``pressure_cycles`` (pegged, TDC-referenced mean cycle) + ``pressure_cycle_traces`` (every cycle).

A run may cover one measurement or a range of them (``BackfillPolicy.single_run``); each
measurement is streamed through on its own, and one that breaks the bench data contract is set
aside with its reason (``rejected_measurements``) while the others carry on. A run of a single
measurement fails with the reader's message instead (:mod:`assets.per_measurement`).
"""

import threading
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import dagster as dg
import numpy as np
import polars as pl
import pyarrow as pa

from assets.per_measurement import (
    CheckRun,
    Step,
    Work,
    check,
    identity,
    measurement_of,
    nulls_declared,
    per_measurement_asset,
    with_identity,
)
from assets.resources import CyclebenchSettings
from assets.storage.files import (
    partition_path,
    read_artefact,
    read_campaign_partitions,
    read_partition,
    write_partition,
)
from assets.storage.landing import clear_rejection, load_campaign, read_rejection
from assets.storage.processed import take_measurement
from assets.storage.vehicles import campaign_vehicle_names
from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.contract import (
    Campaign,
    Measurement,
    check_operating_point,
    operating_points_of_vehicle,
)
from pipelines.bench.crank_angle import (
    PressureCycles,
    pressure_cycles_from_ca_capture,
    pressure_cycles_from_capture,
)
from pipelines.bench.crosschecks import check_tdc_probe_against_motored, motored_tdc_set_aside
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
from pipelines.core.errors import BenchDataError


class CaptureConfig(dg.Config):
    """Crank-angle conversion settings (defaults: ``pipelines.bench.crank_angle.CrankAngleConfig``)."""

    resolution_deg: float = 0.1
    min_cycles: int = 0
    """Fewest valid cycles; 0 = the settings' ``min_cycles`` (``CYCLEBENCH_MIN_CYCLES``)."""
    pegging: str = "manifold"
    drift_compensation: str = "linear"
    """``linear`` (the sensor zero's drift along the capture taken out within each cycle) or
    ``none`` (each cycle's pegging level alone)."""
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
            drift_compensation=self.drift_compensation,
        )


# ------------------------------------------------------------------------------ raw_captures


def add_planned_points(
    by_vehicle: dict[str | None, set[str] | dict[str, tuple]],
    plan: pl.DataFrame | None,
    grid: pl.DataFrame,
) -> None:
    """The test plan's points beside the grid OPs (``test_plan``: idle, high-power), so the
    unknown-op and op-set-point-mismatch gates accept them: each with a cell of one grid step
    centred on its planned point (the grid's steps: its cells' widths) and that point."""
    if plan is None or plan.height == 0 or "role" not in plan.columns:
        return
    widths = ("speed_low_rpm", "speed_high_rpm", "torque_low_nm", "torque_high_nm")
    dn, dt = (
        (
            float((grid["speed_high_rpm"] - grid["speed_low_rpm"]).median()),  # type: ignore[arg-type]
            float((grid["torque_high_nm"] - grid["torque_low_nm"]).median()),  # type: ignore[arg-type]
        )
        if set(widths) <= set(grid.columns)
        else (0.0, 0.0)
    )
    for r in plan.filter(pl.col("role") != "grid").iter_rows(named=True):
        vehicle = r.get("vehicle") if None not in by_vehicle else None
        ops = by_vehicle.get(vehicle)
        if ops is None:
            continue
        n, t = float(r["engine_speed_rpm"]), float(r["engine_torque_nm"])
        if isinstance(ops, dict):
            ops[str(r["op"])] = (n - dn / 2, n + dn / 2, t - dt / 2, t + dt / 2, n, t)
        else:
            ops.add(str(r["op"]))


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


# ------------------------------------------------------------------------------ checks


@check(
    "pressure_cycles",
    "Every averaged measurement has at least the configured number of complete, unflagged "
    "cycles, and no flagged cycle in its mean.",
    limit="valid cycles >= min_cycles (CYCLEBENCH_MIN_CYCLES)",
)
def enough_valid_cycles(run: CheckRun) -> dg.AssetCheckResult:
    frames = run.frames("pressure_cycles")
    if not frames:
        return run.nothing("no averaged measurement in this run", measurements=0)
    min_cycles = run.settings.min_cycles
    fewest = min((int(f["n_cycles"][0]) for f in frames), default=0)
    results = [
        (
            f"{f['campaign'][0]}/{f['measurement'][0]}",
            int(f["n_cycles"][0]) >= min_cycles,
            {"valid_cycles": int(f["n_cycles"][0]), "min_cycles": min_cycles},
        )
        for f in frames
    ]
    return dg.AssetCheckResult(
        passed=fewest >= min_cycles,
        metadata={"measurements": len(frames), "fewest_cycles": fewest, **run.record(results)},
    )


@check(
    "pressure_cycles",
    "Pegged pressure at intake BDC within 0.05 bar of the intake manifold pressure.",
    limit="|pegged BDC pressure - manifold pressure| <= 0.05 bar",
)
def pegged_at_manifold_pressure(run: CheckRun) -> dg.AssetCheckResult:
    worst = 0.0
    lo, hi = CrankAngleConfig().peg_window_deg  # the window pressure_cycles pegs (not a setting)
    frames = run.frames("pressure_cycles")
    if not frames:
        return run.nothing("no averaged measurement in this run", measurements=0)
    results = []
    for f in frames:
        key = f"{f['campaign'][0]}/{f['measurement'][0]}"
        _, measurement = measurement_of(run.settings, key)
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
        metadata={"max_error_bar": worst, "measurements": len(frames), **run.record(results)},
    )


@check(
    "motored_tdc",
    "A TDC reference exists for every campaign of the run ([tdc] measured_deg or "
    "index_to_tdc_deg in campaign.toml, or a processed motored recording).",
    limit="a TDC reference: campaign.toml or a motored recording",
)
def tdc_found(run: CheckRun) -> dg.AssetCheckResult:
    campaigns = sorted({k.partition("/")[0] for k in run.keys})
    missing, sources = [], {}
    for name in campaigns:
        try:
            campaign = load_campaign(run.settings.landing_path / name)
        except BenchDataError:
            continue  # set aside with its reason; not a TDC matter
        rows = read_campaign_partitions(run.settings.warehouse, "motored_tdc", name)
        given = campaign.index_to_tdc_deg is not None or campaign.measured_tdc is not None
        motored = rows is not None and rows.height > 0
        sources[name] = "campaign.toml" if given else "motored recording" if motored else "none"
        if not given and not motored:
            missing.append(name)
    results = [  # each measurement by its campaign's reference
        (key, sources[c] != "none", {"campaign": c, "tdc_reference": sources[c]})
        for key in run.keys
        if (c := key.partition("/")[0]) in sources
    ]
    return dg.AssetCheckResult(
        passed=not missing,
        metadata={
            "campaigns": len(campaigns),
            "without_tdc": dg.MetadataValue.json(missing),
            **run.record(results),
        },
    )


@per_measurement_asset(
    name="raw_captures",
    config=CaptureConfig,
    specs=[
        dg.AssetSpec(
            "raw_captures",
            deps=[
                "operating_points",
                "test_plan",
            ],  # the unknown-op / op-set-point-mismatch gate reads them
            kinds={"numpy", "parquet"},
            description="Validated samples of each measurement's pressure file (TDMS, CSV, "
            "Parquet or crank-angle CSV), pressure in bar (not yet pegged), encoder channels in "
            "volts.",
        )
    ],
)
def raw_captures(step: Step, config: CaptureConfig) -> Work:
    settings = step.settings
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
        add_planned_points(by_vehicle, read_artefact(settings.warehouse, "test_plan"), planned)
    recorded = campaign_vehicle_names(settings.warehouse)  # campaigns of a sole vehicle then
    run_keys = set(step.context.partition_keys)  # their motored recordings are written first

    def work(key: str) -> dict[str, float]:
        # taken: processed once every step of the run is done with it (the last one commits
        # it); until then landing_sensor and `cyclebench pending` ask for it again once this
        # run is no longer in flight (assets.storage.processed)
        take_measurement(
            settings.warehouse, settings.landing_path, key, step.context.run.run_id, run_keys
        )
        clear_rejection(settings.warehouse, key)
        campaign, measurement = measurement_of(settings, key)
        if by_vehicle:
            check_operating_point(
                measurement,
                operating_points_of_vehicle(campaign, by_vehicle, recorded.get(campaign.name)),
                margin_cells=config.op_cell_margin_cells,
            )
        capture = read_pressure_capture(
            measurement, campaign, max_bytes=int(config.max_capture_mb * 1024**2)
        )
        rows = write_partition(
            settings.warehouse,
            "raw_captures",
            key,
            nulls_declared(
                with_identity(capture_frame(capture), measurement, capture_constants(capture))
            ),
        )
        return {"rows": rows}

    return work


def load_capture(
    settings: CyclebenchSettings, key: str
) -> tuple[Campaign, Measurement, TimeDomainCapture | CrankAngleCapture] | None:
    frame = read_partition(settings.warehouse, "raw_captures", key)
    if frame is None:
        return None
    campaign, measurement = measurement_of(settings, key)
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
    "loss_angle_source": pl.Utf8,
    "loss_angle_estimated_deg": pl.Float64,
}


@per_measurement_asset(
    name="motored_tdc",
    config=CaptureConfig,
    specs=[
        dg.AssetSpec(
            "motored_tdc",
            deps=["raw_captures"],
            kinds={"numpy", "parquet"},
            description="For each motored recording: the angle from the encoder index to firing "
            "TDC (peak of the motored cycle plus the thermodynamic loss angle). Fired recordings "
            "write nothing.",
        )
    ],
    checks=[tdc_found],
)
def motored_tdc(step: Step, config: CaptureConfig) -> Work:
    settings = step.settings
    cfg = config.crank_angle(settings)

    def work(key: str) -> dict[str, float] | None:
        if not partition_path(settings.warehouse, "raw_captures", key).exists():
            return None
        if measurement_of(settings, key)[1].mode != "motored":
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

    return work


def _motored_estimates(
    settings: CyclebenchSettings, campaign: Campaign, domain: str
) -> tuple[list[TdcEstimate], list[str]]:
    """The campaign's motored recordings of ``domain`` in the warehouse (``motored_tdc``): their
    estimates and their names."""
    rows = read_campaign_partitions(settings.warehouse, "motored_tdc", campaign.name)
    if rows is None:
        return [], []
    rows = rows.filter(pl.col("domain") == domain)
    estimates = [
        TdcEstimate(**{k: r[k] for k in TdcEstimate.__dataclass_fields__})
        for r in rows.iter_rows(named=True)
    ]
    return estimates, [str(m) for m in rows["measurement"]]


def _set_aside_motored(
    settings: CyclebenchSettings, campaign: Campaign, domain: str
) -> list[tuple[str, str, str]]:
    """The campaign's motored recordings of ``domain`` that were set aside: (name, rule, reason)
    each."""
    out: list[tuple[str, str, str]] = []
    try:
        folders = sorted(p for p in campaign.path.iterdir() if (p / "measurement.toml").is_file())
    except OSError:
        return out
    for folder in folders:
        key = f"{campaign.name}/{folder.name}"
        record = read_rejection(settings.warehouse, key)
        if record is None:
            continue
        try:
            measurement = measurement_of(settings, key)[1]
        except BenchDataError:
            continue  # its measurement.toml cannot be read: not known to be motored
        crank = measurement.pressure_file.name == "pressure_ca.csv"
        if measurement.mode == "motored" and (domain == "crank") == crank:
            out.append((folder.name, str(record.get("rule", "?")), str(record.get("reason", ""))))
    return out


def campaign_tdc(settings: CyclebenchSettings, campaign: Campaign, domain: str) -> TdcReference:
    """The campaign's TDC for its ``domain`` captures and where it came from
    (:func:`pipelines.bench.tdc.campaign_tdc_reference`: ``[tdc]`` measured, ``[encoder]
    index_to_tdc_deg``, the motored recordings of that domain in the warehouse, or as recorded),
    cross-checked with the motored recordings (:mod:`pipelines.bench.crosschecks`): a probe that
    disagrees with them is refused (``tdc-probe-disagrees``), and a TDC that would come from
    motored recordings that were all set aside is refused with their rules
    (``motored-tdc-set-aside``): every measurement referenced to that TDC is set aside."""
    configured = domain == "time" and campaign.index_to_tdc_deg is not None
    estimates: list[TdcEstimate] = []
    if not configured:
        estimates, names = _motored_estimates(settings, campaign, domain)
        if campaign.measured_tdc is not None and estimates:
            motored = campaign_tdc_reference(
                replace(campaign, measured_tdc=None), domain, estimates
            )
            check_tdc_probe_against_motored(
                campaign.path / "campaign.toml",
                float(campaign.measured_tdc.measured_deg),
                motored.deg,
                domain=domain,
                motored=names,
            )
        if not estimates:
            set_aside = _set_aside_motored(settings, campaign, domain)
            if campaign.measured_tdc is None and set_aside:
                raise motored_tdc_set_aside(
                    campaign.path / "campaign.toml",
                    [(name, rule) for name, rule, _ in set_aside],
                    domain=domain,
                )
            # a motored recording set aside by an earlier run because it disagreed with the
            # probe left no estimate behind: the probe is still the one it disagreed with
            disagreed = [s for s in set_aside if s[1] == "tdc-probe-disagrees"]
            if campaign.measured_tdc is not None and disagreed:
                raise fail(
                    campaign.path / "campaign.toml",
                    "tdc-probe-disagrees",
                    f"the motored recording {disagreed[0][0]} was set aside as disagreeing with "
                    f"[tdc] measured_deg, and so is every measurement referenced to it: "
                    f"{disagreed[0][2]}",
                )
    return campaign_tdc_reference(campaign, domain, estimates)


def campaign_tdc_deg(settings: CyclebenchSettings, campaign: Campaign, domain: str) -> float:
    """The campaign's index-to-TDC angle (time domain) or TDC shift (crank-angle domain):
    :func:`campaign_tdc`'s angle."""
    return campaign_tdc(settings, campaign, domain).deg


def campaign_tdc_memo(settings: CyclebenchSettings) -> Callable[[Campaign, str], TdcReference]:
    """:func:`campaign_tdc` read once per campaign and domain for the step that calls this: the
    motored recordings' rows are upstream of the step and do not change while it runs (every
    measurement of a campaign asked for them again before)."""
    memo: dict[tuple[str, str], TdcReference | BenchDataError] = {}
    lock = threading.Lock()

    def lookup(campaign: Campaign, domain: str) -> TdcReference:
        # under the lock, refusals included: a measurement set aside by the refusal is purged
        # while the step runs (its motored_tdc row with it), and every measurement of the
        # campaign in this step must be judged against the same motored recordings
        key = (campaign.name, domain)
        with lock:
            found = memo.get(key)
            if found is None:
                try:
                    found = campaign_tdc(settings, campaign, domain)
                except BenchDataError as err:
                    found = err
                memo[key] = found
        if isinstance(found, BenchDataError):
            raise BenchDataError(found.path, found.rule, found.detail)
        return found

    return lookup


def _repeated_labels(labels: Sequence[str], times: int) -> pa.DictionaryArray:
    """Each of ``labels`` repeated ``times`` times, as a dictionary column (large-string values,
    uint32 indices: what a polars categorical column is in Arrow): the distinct labels gathered
    by integer codes (no Python string per row)."""
    distinct, codes = np.unique(np.asarray(labels, dtype=object), return_inverse=True)
    return pa.DictionaryArray.from_arrays(
        pa.array(np.repeat(codes.astype(np.uint32), times)),
        pa.array(distinct.tolist(), type=pa.large_string()),
    )


def _trace_table(cycles: PressureCycles) -> pa.Table:
    """Every complete cycle of ``cycles`` on its grid, one row per cycle and angle: the
    ``pressure_cycle_traces`` columns after the identity, built as Arrow arrays straight from
    the numpy ones (the same column types a polars frame gave: int32, bool, dictionary, float32)."""
    m = cycles.crank_deg.size
    n = cycles.cycles_bar.shape[0]
    columns = {
        "cycle": pa.array(np.repeat(np.arange(1, n + 1, dtype=np.int32), m)),
        "valid": pa.array(np.repeat(np.asarray(cycles.valid, dtype=bool), m)),
        "flag_reason": _repeated_labels(cycles.flag_reasons, m),
        "crank_deg": pa.array(np.tile(cycles.crank_deg.astype(np.float32), n)),
        "pressure_bar": pa.array(cycles.cycles_bar.reshape(-1).astype(np.float32)),
        **{k: pa.array(v) for k, v in _injection_column(cycles.injection_cycles).items()},
    }
    return pa.Table.from_arrays(list(columns.values()), names=list(columns))


# ------------------------------------------------------------------------------ pressure_cycles


@per_measurement_asset(
    name="pressure_cycles",
    config=CaptureConfig,
    checks=[enough_valid_cycles, pegged_at_manifold_pressure],
    specs=[
        dg.AssetSpec(
            "pressure_cycles",
            deps=["raw_captures", "motored_tdc"],
            kinds={"numpy", "parquet"},
            description="Mean and standard deviation of pegged cylinder pressure per crank angle "
            "(uniform grid, 0 = firing TDC) over the valid cycles of each measurement, with the "
            "TDC used (tdc_source: measured, configured, motored or recorded).",
        ),
        dg.AssetSpec(
            "pressure_cycle_traces",
            deps=["raw_captures", "motored_tdc"],
            kinds={"numpy", "parquet"},
            description="Every complete cycle on the same grid, with its valid flag and reason.",
        ),
    ],
)
def pressure_cycles(step: Step, config: CaptureConfig) -> Work:
    settings = step.settings
    cfg = config.crank_angle(settings)
    stats: dict[str, list[float]] = {"peg_error_bar": [], "n_cycles": [], "flagged": []}
    tdc_of = campaign_tdc_memo(settings)

    def work(key: str) -> dict[str, float] | None:
        loaded = load_capture(settings, key)
        if loaded is None:
            return None
        campaign, measurement, capture = loaded
        if isinstance(capture, TimeDomainCapture):
            tdc = tdc_of(campaign, "time")
            cycles = pressure_cycles_from_capture(
                capture, measurement, campaign, index_to_tdc_deg=tdc.deg, config=cfg
            )
        else:
            tdc = tdc_of(campaign, "crank")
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
        traces = _trace_table(cycles)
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
            settings.warehouse,
            "pressure_cycle_traces",
            key,
            nulls_declared(with_identity(traces, measurement)),
        )
        d = cycles.diagnostics
        stats["peg_error_bar"].append(
            abs(float(d["pegged_bdc_pressure_bar"]) - measurement.intake_manifold_pressure_bar)
        )
        stats["n_cycles"].append(cycles.n_cycles)
        stats["flagged"].append(int(n - cycles.n_cycles))
        return {
            "valid_cycles": cycles.n_cycles,
            "flagged_cycles": int(n - cycles.n_cycles),
            "peg_drift_bar_per_cycle": float(d["peg_drift_bar_per_cycle"]),
        }

    step.finish = lambda: {
        "pressure_cycles": {
            "min_valid_cycles": int(min(stats["n_cycles"], default=0)),
            "flagged_cycles_left_out": int(sum(stats["flagged"])),
            "max_peg_error_bar": float(max(stats["peg_error_bar"], default=0.0)),
        }
    }
    return work
