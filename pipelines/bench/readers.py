"""Strict readers for every file form of the bench data contract (docs/bench_data.md).

- time domain: ``pressure.tdms`` (npTDMS; group ``capture``, channels ``pressure``, ``encoder_a``,
  ``encoder_z`` with waveform properties ``wf_increment`` / ``wf_start_offset``), ``pressure.csv``
  and ``pressure.parquet`` (columns ``time_s, pressure, encoder_a, encoder_z``);
- crank-angle domain: ``pressure_ca.csv`` (``crank_deg`` then ``cycle_1, cycle_2, ...``, whitespace-
  or comma-separated);
- ``emissions.csv`` and ``fuel_scales.csv``;
- ASAM MDF4: ``pressure.mf4``, ``emissions.mf4``, ``fuel_scales.mf4`` (the channels read by
  :mod:`pipelines.bench.mdf4`, then checked here as every other form).
- the optional injection channel (``injection`` beside the pressure in the time-domain forms,
  ``injection_ca.csv`` of the layout of ``pressure_ca.csv`` in the crank-angle form; its rules in
  :mod:`pipelines.bench.injection_channel`).

Every refusal is a :class:`pipelines.core.errors.BenchDataError` with a rule id of
:data:`pipelines.bench.contract.RULES`. The time-domain pressure is converted from the sensor's unit
to bar but NOT pegged (its zero is arbitrary; ``pipelines.bench.crank_angle`` pegs it). Extra columns are
ignored (the contract may be extended, never narrowed).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numba
import numpy as np
import numpy.typing as npt
import polars as pl

from pipelines.bench import injection_channel, mdf4
from pipelines.bench.contract import Campaign, Measurement, check_file
from pipelines.bench.cylinder_layout import (
    CYLINDER_CHANNELS,
    check_cylinder_channels,
    cylinder_of_channel,
)
from pipelines.bench.rules import fail

FloatArray = npt.NDArray[np.floating]

DEFAULT_MAX_BYTES = 4 * 1024**3
"""Default size limit of one pressure file (4 GiB: 150 cycles at 124 kHz need ~25 MB)."""

TIME_DOMAIN_COLUMNS: tuple[str, ...] = ("time_s", "pressure", "encoder_a", "encoder_z")
TDMS_GROUP = "capture"
TDMS_CHANNELS: tuple[str, ...] = ("pressure", "encoder_a", "encoder_z")
EMISSIONS_COLUMNS: tuple[str, ...] = ("time_s", "nox_ppm", "co_ppm", "co2_pct", "o2_pct")
EMISSIONS_OPTIONAL: tuple[str, ...] = (
    "hc_ppm",
    "air_g_per_s",
    "intake_h2o_mol_per_mol",
    "egr_pct",
)
FUEL_SCALES_COLUMNS: tuple[str, ...] = ("time_s", "diesel_g")
FUEL_SCALES_OPTIONAL: tuple[str, ...] = ("gas_g",)

SATURATION_RUN_SAMPLES = 8
"""A run of this many consecutive samples at the channel's extreme value counts as clipping."""
SAMPLE_INTERVAL_TOLERANCE = 0.01
"""CSV/Parquet time steps may deviate from their mean by this fraction (timestamp rounding)."""
MIN_ENCODER_SWING_V = 1.0
"""Encoder channels are TTL (about 0/5 V): a smaller peak-to-peak swing is a flat channel."""


@dataclass(frozen=True)
class TimeDomainCapture:
    """A validated time-domain capture; ``pressure_bar`` is in bar but not yet pegged."""

    source: Path
    sample_interval_s: float
    start_offset_s: float
    pressure_bar: FloatArray
    encoder_a: FloatArray
    encoder_z: FloatArray
    injection: FloatArray | None = None
    """The optional injection channel (A or mm, as ``[injection] signal`` says), or None."""
    cylinder_pressure_bar: dict[int, FloatArray] = field(default_factory=dict)
    """Every cylinder (extension): cylinder number -> its ``pressure_<k>`` channel in bar, not
    pegged; empty unless ``[engine] firing_order`` is given and the file carries such channels."""

    @property
    def n_samples(self) -> int:
        return int(self.pressure_bar.shape[0])

    @property
    def sampling_rate_hz(self) -> float:
        return 1.0 / self.sample_interval_s

    @property
    def duration_s(self) -> float:
        return self.n_samples * self.sample_interval_s


@dataclass(frozen=True)
class CrankAngleCapture:
    """A validated crank-angle-domain capture: one row of ``pressure_bar`` per 720 deg cycle.

    ``crank_deg`` is uniform and spans 720 deg (0 = firing TDC *as recorded*, still subject to TDC
    correction and pegging).
    """

    source: Path
    crank_deg: FloatArray
    pressure_bar: FloatArray  # [n_cycles, n_points]
    injection: FloatArray | None = None
    """The optional injection channel of ``injection_ca.csv``, [n_cycles, n_points], or None."""

    @property
    def n_cycles(self) -> int:
        return int(self.pressure_bar.shape[0])


# ----------------------------------------------------------------------------- channel checks


@numba.njit(cache=True, nogil=True)
def _stats_kernel(x):  # pragma: no cover - jitted
    """One pass: minimum and maximum of the finite samples, number of NaN/inf samples."""
    lo, hi, bad = np.inf, -np.inf, 0
    for i in range(x.size):
        v = x[i]
        if np.isfinite(v):
            if v < lo:
                lo = v
            if v > hi:
                hi = v
        else:
            bad += 1
    return np.float64(lo), np.float64(hi), bad


@numba.njit(cache=True, nogil=True)
def _extreme_runs_kernel(x, lo, hi):  # pragma: no cover - jitted
    """One pass: longest runs of consecutive samples equal to ``lo`` and to ``hi``."""
    run_lo = run_hi = best_lo = best_hi = 0
    for i in range(x.size):
        v = x[i]
        run_lo = run_lo + 1 if v == lo else 0
        run_hi = run_hi + 1 if v == hi else 0
        best_lo = max(best_lo, run_lo)
        best_hi = max(best_hi, run_hi)
    return best_lo, best_hi


def channel_stats(path: Path, name: str, x: np.ndarray) -> tuple[float, float]:
    """(min, max) of a channel, refusing NaN or inf anywhere in it (rule ``non-finite-value``)."""
    lo, hi, bad = _stats_kernel(np.ascontiguousarray(x))
    if bad:
        first = int(np.flatnonzero(~np.isfinite(x))[0])
        raise fail(
            path,
            "non-finite-value",
            f"channel {name!r} holds {bad} NaN/inf samples (first at index {first}); "
            "re-record or cut the capture",
        )
    return float(lo), float(hi)


def check_finite(path: Path, name: str, x: np.ndarray) -> None:
    """Refuse NaN or inf anywhere in a channel (rule ``non-finite-value``)."""
    channel_stats(path, name, np.ravel(x))


def check_pressure_channel(
    path: Path,
    x: np.ndarray,
    *,
    run: int = SATURATION_RUN_SAMPLES,
    bounds: tuple[float, float] | None = None,
) -> None:
    """Refuse a flat pressure channel or one clipped at its extreme values (a run of ``run``
    consecutive samples at the minimum or the maximum)."""
    lo, hi = bounds if bounds is not None else (float(x.min()), float(x.max()))
    if not hi - lo > 1e-9 * max(1.0, abs(hi)):
        raise fail(path, "flat-channel", f"pressure is constant ({lo}); is the sensor connected?")
    run_lo, run_hi = _extreme_runs_kernel(
        np.ascontiguousarray(x), x.dtype.type(lo), x.dtype.type(hi)
    )
    for longest, value, label in ((run_hi, hi, "maximum"), (run_lo, lo, "minimum")):
        if longest >= run:
            raise fail(
                path,
                "saturated-channel",
                f"pressure sits at its {label} {value} for {longest} consecutive samples "
                "(clipped); widen the sensor or amplifier range",
            )


def check_encoder_channel(
    path: Path, name: str, x: np.ndarray, *, bounds: tuple[float, float] | None = None
) -> None:
    """Refuse an encoder channel without a TTL swing."""
    lo, hi = bounds if bounds is not None else (float(x.min()), float(x.max()))
    if not hi - lo >= MIN_ENCODER_SWING_V:
        raise fail(
            path,
            "flat-channel",
            f"encoder channel {name!r} swings less than {MIN_ENCODER_SWING_V} V; "
            "is the encoder connected?",
        )


def _to_bar(x: np.ndarray, campaign: Campaign) -> np.ndarray:
    if campaign.pressure_unit == "V":
        return x * campaign.bar_per_volt
    return x


def _validate_time_domain(
    path: Path,
    pressure: np.ndarray,
    enc_a: np.ndarray,
    enc_z: np.ndarray,
    sample_interval_s: float,
    start_offset_s: float,
    campaign: Campaign,
    injection: np.ndarray | None = None,
) -> TimeDomainCapture:
    n = {"pressure": pressure.size, "encoder_a": enc_a.size, "encoder_z": enc_z.size}
    if injection is not None:
        n[injection_channel.CHANNEL] = injection.size
    if len(set(n.values())) != 1:
        raise fail(path, "channel-length-mismatch", f"channel lengths differ: {n}")
    if pressure.size < 2:
        raise fail(path, "truncated-file", f"only {pressure.size} samples")
    if not (np.isfinite(sample_interval_s) and sample_interval_s > 0):
        raise fail(
            path,
            "invalid-sample-interval",
            f"sample interval {sample_interval_s!r} s must be a positive finite number",
        )
    if not np.isfinite(start_offset_s):
        raise fail(path, "invalid-sample-interval", f"start offset {start_offset_s!r} not finite")
    b_p = channel_stats(path, "pressure", pressure)
    b_a = channel_stats(path, "encoder_a", enc_a)
    b_z = channel_stats(path, "encoder_z", enc_z)
    check_pressure_channel(path, pressure, bounds=b_p)
    check_encoder_channel(path, "encoder_a", enc_a, bounds=b_a)
    check_encoder_channel(path, "encoder_z", enc_z, bounds=b_z)
    if injection is not None:
        channel_stats(path, injection_channel.CHANNEL, injection)
    return TimeDomainCapture(
        source=path,
        sample_interval_s=float(sample_interval_s),
        start_offset_s=float(start_offset_s),
        pressure_bar=_to_bar(pressure, campaign),
        encoder_a=enc_a,
        encoder_z=enc_z,
        injection=None if injection is None else np.asarray(injection, dtype=np.float64),
    )


def _with_cylinders(
    capture: TimeDomainCapture, channels: Mapping[str, np.ndarray], campaign: Campaign
) -> TimeDomainCapture:
    """The capture with its per-cylinder channels ``pressure_<k>``, checked as ``pressure`` is
    (same length, finite, not flat, not clipped) and converted to bar."""
    if not channels:
        return capture
    path = capture.source
    cylinders: dict[int, FloatArray] = {}
    for name, x in channels.items():
        if x.size != capture.n_samples:
            raise fail(
                path,
                "channel-length-mismatch",
                f"channel {name!r} holds {x.size} samples, pressure {capture.n_samples}",
            )
        bounds = channel_stats(path, name, x)
        check_pressure_channel(path, x, bounds=bounds)
        cylinders[cylinder_of_channel(name) or 0] = _to_bar(x, campaign)
    return replace(capture, cylinder_pressure_bar=cylinders)


# ----------------------------------------------------------------------------- TDMS


class _WarningCatcher(logging.Handler):
    """npTDMS's warnings (truncation) for the file read by *this* thread: the logger is global,
    and captures may be read by several threads at once."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []
        self.thread = threading.get_ident()

    def emit(self, record: logging.LogRecord) -> None:
        if record.thread == self.thread:
            self.messages.append(record.getMessage())


def _read_tdms(path: Path, campaign: Campaign) -> TimeDomainCapture:
    from nptdms import TdmsFile

    catcher = _WarningCatcher()
    logger = logging.getLogger("nptdms")
    logger.addHandler(catcher)
    try:
        tdms = TdmsFile.read(path)
    except Exception as exc:  # npTDMS raises ValueError/EOFError/struct.error on bad files
        raise fail(path, "unreadable-file", f"not a readable TDMS file: {exc}") from exc
    finally:
        logger.removeHandler(catcher)
    truncation = [
        m for m in catcher.messages if any(w in m for w in ("less data", "chunk", "incomplete"))
    ]
    if truncation:
        raise fail(path, "truncated-file", f"TDMS data ends early ({truncation[0]}); re-copy it")
    groups = [g.name for g in tdms.groups()]
    if TDMS_GROUP not in groups:
        raise fail(path, "missing-channel", f"TDMS group {TDMS_GROUP!r} absent; found {groups}")
    group = tdms[TDMS_GROUP]
    names = [c.name for c in group.channels()]
    extra = check_cylinder_channels(path, names, campaign.cylinder_layout)
    data: dict[str, np.ndarray] = {}
    increments: dict[str, float] = {}
    offsets: dict[str, float] = {}
    optional = (injection_channel.CHANNEL,) if injection_channel.CHANNEL in names else ()
    for name in (*TDMS_CHANNELS, *optional, *extra):
        if name not in names:
            raise fail(
                path, "missing-channel", f"channel {TDMS_GROUP}/{name} absent; found {names}"
            )
        ch = group[name]
        for prop in ("wf_increment", "wf_start_offset"):
            if prop not in ch.properties:
                raise fail(path, "missing-channel", f"channel {name!r} lacks property {prop!r}")
        try:
            increments[name] = float(ch.properties["wf_increment"])
            offsets[name] = float(ch.properties["wf_start_offset"])
        except (TypeError, ValueError) as exc:
            raise fail(
                path, "invalid-sample-interval", f"{name!r} waveform properties: {exc}"
            ) from exc
        arr = ch[:]
        if not np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.complexfloating):
            raise fail(path, "non-numeric-column", f"channel {name!r} has dtype {arr.dtype}")
        if not np.issubdtype(arr.dtype, np.floating):  # raw integer counts: as float64
            arr = arr.astype(np.float64)
        expected = ch.properties.get("wf_samples")
        if expected is not None and int(expected) != arr.size:
            raise fail(
                path,
                "truncated-file",
                f"channel {name!r} holds {arr.size} samples, wf_samples says {int(expected)}",
            )
        data[name] = arr
    for name, dt in increments.items():
        if not (np.isfinite(dt) and dt > 0):
            raise fail(
                path, "invalid-sample-interval", f"{name!r} wf_increment {dt!r} must be positive"
            )
    ref = increments["pressure"]
    if any(abs(dt - ref) > 1e-9 * ref for dt in increments.values()):
        raise fail(
            path, "inconsistent-sample-interval", f"channels disagree on wf_increment: {increments}"
        )
    if len(set(offsets.values())) != 1:
        raise fail(
            path, "inconsistent-sample-interval", f"channels disagree on start offset: {offsets}"
        )
    lengths = {k: v.size for k, v in data.items()}
    if len(set(lengths.values())) != 1:
        raise fail(
            path,
            "channel-length-mismatch",
            f"channels hold different sample counts {lengths} (each matching its wf_samples); "
            "export the capture with every channel over the same window",
        )
    capture = _validate_time_domain(
        path,
        data["pressure"],
        data["encoder_a"],
        data["encoder_z"],
        ref,
        offsets["pressure"],
        campaign,
        data.get(injection_channel.CHANNEL),
    )
    return _with_cylinders(capture, {k: data[k] for k in extra}, campaign)


# ----------------------------------------------------------------------------- MDF4


def _read_mdf4(path: Path, campaign: Campaign) -> TimeDomainCapture:
    """``pressure.mf4``: the channels of :data:`TDMS_CHANNELS` (or their ``[mdf4.channels]``
    names) on one uniform time master (:func:`pipelines.bench.mdf4.read_channels`)."""
    p_units = mdf4.pressure_units(campaign.pressure_unit)
    units = {**mdf4.CHANNEL_UNITS, "pressure": p_units, **dict.fromkeys(CYLINDER_CHANNELS, p_units)}
    cylinders = CYLINDER_CHANNELS if campaign.cylinder_layout is not None else ()
    t, ch = mdf4.read_channels(
        path,
        TDMS_CHANNELS,
        (injection_channel.CHANNEL, *cylinders),
        channels=campaign.mdf4_channels,
        units=units,
    )
    dt, t0 = mdf4.check_uniform_time(path, t)
    extra = check_cylinder_channels(path, list(ch), campaign.cylinder_layout)
    capture = _validate_time_domain(
        path,
        ch["pressure"],
        ch["encoder_a"],
        ch["encoder_z"],
        dt,
        t0,
        campaign,
        ch.get(injection_channel.CHANNEL),
    )
    return _with_cylinders(capture, {k: ch[k] for k in extra}, campaign)


# ----------------------------------------------------------------------------- CSV / Parquet


def _frame_columns(
    path: Path,
    frame: pl.DataFrame,
    required: tuple[str, ...],
    optional: tuple[str, ...] = (),
    *,
    finite: tuple[str, ...] | None = None,
) -> dict[str, np.ndarray]:
    """Required (and present optional) columns as arrays, checked numeric and null-free, and
    finite (all columns, or only those in ``finite`` when the caller checks the rest itself)."""
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise fail(path, "missing-channel", f"columns {missing} absent; found {frame.columns[:12]}")
    out: dict[str, np.ndarray] = {}
    for name in (*required, *(c for c in optional if c in frame.columns)):
        s = frame.get_column(name)
        if not s.dtype.is_numeric():
            raise fail(path, "non-numeric-column", f"column {name!r} is {s.dtype}, not numeric")
        if s.null_count():
            first = int(s.is_null().arg_max() or 0)
            raise fail(
                path,
                "truncated-file",
                f"column {name!r} has {s.null_count()} empty cells (first at row {first}); "
                "a cut or ragged file?",
            )
        # numeric but not float64 (integers, Decimal from a database export, float32): the
        # kernels take float64, so the values are converted, not refused (an object array of
        # Decimals would fail deep inside numba instead)
        arr = (s if s.dtype == pl.Float64 else s.cast(pl.Float64)).to_numpy()
        if finite is None or name in finite:
            check_finite(path, name, arr)
        out[name] = arr
    return out


@numba.njit(cache=True, nogil=True)
def _time_steps_kernel(t, mean):  # pragma: no cover - jitted
    """One pass over the time column: smallest step and largest deviation of a step from mean."""
    lo, dev = np.inf, 0.0
    for i in range(1, t.size):
        d = t[i] - t[i - 1]
        if not d > 0.0:  # NaN counts as not increasing
            lo = min(lo, 0.0) if d == d else -1.0
        else:
            lo = min(lo, d)
        dev = max(dev, abs(d - mean))
    return lo, dev


def _check_time(path: Path, t: np.ndarray, *, uniform: bool) -> float:
    """Strictly increasing time; for a capture also uniform. Returns the mean step."""
    if t.size < 2:
        raise fail(path, "truncated-file", f"only {t.size} rows")
    mean = float((t[-1] - t[0]) / (t.size - 1))
    min_step, dev = _time_steps_kernel(np.ascontiguousarray(t, dtype=np.float64), mean)
    if not min_step > 0:
        dt = np.diff(t)
        i = int(np.argmin(dt > 0))
        raise fail(
            path,
            "non-monotonic-time",
            f"time_s does not increase at row {i + 1} ({t[i]} -> {t[i + 1]}); sort or re-export",
        )
    if uniform:
        if dev > SAMPLE_INTERVAL_TOLERANCE * mean:
            raise fail(
                path,
                "inconsistent-sample-interval",
                f"time steps vary by up to {dev:.3g} s around {mean:.6g} s; the contract "
                "needs a fixed sampling rate",
            )
    return mean


def _csv_header(path: Path) -> list[str]:
    with path.open("r", encoding="utf-8", errors="replace") as fh:
        return [h.strip() for h in fh.readline().rstrip("\r\n").split(",")]


def _read_table(path: Path, fmt: str, numeric: tuple[str, ...] | None = None) -> pl.DataFrame:
    """Parquet, or CSV with the contract's numeric columns read as Float64 (so that a column of
    whole numbers in its first rows is not inferred as integer); ``numeric=None``: all columns."""
    try:
        if fmt == "parquet":
            return pl.read_parquet(path)
        header = _csv_header(path)
        cols = header if numeric is None else [c for c in header if c in numeric]
        return pl.read_csv(
            path, schema_overrides={c: pl.Float64 for c in cols}, infer_schema_length=10_000
        )
    except pl.exceptions.ComputeError as exc:
        msg = str(exc)
        if "could not parse" in msg:
            raise fail(path, "non-numeric-column", msg.splitlines()[0]) from exc
        if "more fields" in msg:
            first = msg.splitlines()[0]
            raise fail(path, "unreadable-file", f"a row has extra fields: {first}") from exc
        raise fail(path, "truncated-file", f"{fmt} read failed (cut file?): {msg}") from exc
    except Exception as exc:  # polars/pyarrow raise several error types on corrupt files
        raise fail(path, "unreadable-file", f"not a readable {fmt} file: {exc}") from exc


def _read_time_table(path: Path, fmt: str, campaign: Campaign) -> TimeDomainCapture:
    optional = (injection_channel.CHANNEL,)
    frame = _read_table(path, fmt, (*TIME_DOMAIN_COLUMNS, *optional, *CYLINDER_CHANNELS))
    extra = tuple(check_cylinder_channels(path, frame.columns, campaign.cylinder_layout))
    cols = _frame_columns(path, frame, TIME_DOMAIN_COLUMNS, (*optional, *extra), finite=("time_s",))
    t = cols["time_s"]
    dt = _check_time(path, t, uniform=True)
    capture = _validate_time_domain(
        path, cols["pressure"], cols["encoder_a"], cols["encoder_z"], dt, float(t[0]), campaign,
        cols.get(injection_channel.CHANNEL),
    )  # fmt: skip
    return _with_cylinders(capture, {k: cols[k] for k in extra}, campaign)


# ----------------------------------------------------------------------------- crank-angle CSV


def _read_ca_csv(path: Path, *, allow_flat: bool = False) -> CrankAngleCapture:
    text = path.read_text(encoding="utf-8", errors="replace")
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if len(lines) < 3:
        raise fail(path, "truncated-file", f"only {len(lines)} non-empty lines")
    comma = "," in lines[0]
    header = [h.strip() for h in (lines[0].split(",") if comma else lines[0].split())]
    if header[0] != "crank_deg":
        raise fail(path, "missing-channel", f"first column must be 'crank_deg', got {header[0]!r}")
    cycles = header[1:]
    if not cycles:
        raise fail(path, "missing-channel", "no cycle columns after crank_deg")
    expected = [f"cycle_{i}" for i in range(1, len(cycles) + 1)]
    if cycles != expected:
        bad = [c for c, e in zip(cycles, expected, strict=True) if c != e]
        raise fail(
            path, "unknown-column", f"cycle columns must be cycle_1, cycle_2, ...; got {bad[:5]}"
        )
    ncol = len(header)
    if comma:
        frame = _read_table(path, "csv")
        if frame.width != ncol:
            raise fail(path, "truncated-file", f"{frame.width} columns, header has {ncol}")
        arr = np.column_stack(list(_frame_columns(path, frame, tuple(header)).values()))
    else:
        tokens = " ".join(lines[1:]).split()
        if len(tokens) % ncol or any(len(ln.split()) != ncol for ln in lines[1:]):
            raise fail(path, "truncated-file", f"rows do not all hold {ncol} values (cut file?)")
        try:
            arr = np.array(tokens, dtype=np.float64).reshape(-1, ncol)
        except ValueError as exc:
            raise fail(path, "non-numeric-column", f"non-numeric value: {exc}") from exc
        check_finite(path, "pressure_ca", arr)
    crank = arr[:, 0]
    step = np.diff(crank)
    if crank.size < 2 or not (step > 0).all():
        raise fail(path, "non-uniform-crank-grid", "crank_deg must strictly increase")
    mean_step = float(step.mean())
    if float(np.abs(step - mean_step).max()) > 1e-3 * mean_step:
        raise fail(
            path, "non-uniform-crank-grid", f"crank_deg steps vary around {mean_step:.6g} deg"
        )
    span = float(crank[-1] - crank[0])
    if abs(span - 720.0) <= 1e-3 * mean_step:  # both ends included: drop the repeated end point
        arr = arr[:-1]
        crank = crank[:-1]
    elif abs(span + mean_step - 720.0) > 1e-3 * mean_step:
        raise fail(
            path,
            "invalid-crank-range",
            f"crank_deg spans {span + mean_step:.6g} deg; one 720 degree cycle is required",
        )
    pressure = np.ascontiguousarray(arr[:, 1:].T)
    for i, row in enumerate(pressure):
        if not allow_flat and float(row.max() - row.min()) <= 0:
            raise fail(path, "flat-channel", f"cycle_{i + 1} is constant")
    return CrankAngleCapture(source=path, crank_deg=crank.copy(), pressure_bar=pressure)


# ----------------------------------------------------------------------------- public API


def read_pressure_capture(
    measurement: Measurement, campaign: Campaign, *, max_bytes: int = DEFAULT_MAX_BYTES
) -> TimeDomainCapture | CrankAngleCapture:
    """Read and validate the measurement's pressure file in whichever contract form it has.

    Time-domain forms return a :class:`TimeDomainCapture` (pressure converted to bar, not pegged);
    ``pressure_ca.csv`` returns a :class:`CrankAngleCapture`. Checks: file name/location/size,
    channels, waveform properties, sample interval, NaN/inf, flat or saturated channels,
    truncation. Encoder pulse counts, index pulses, sampling rate vs crank-angle resolution and the
    number of complete cycles are checked by :mod:`pipelines.bench.crank_angle`.
    """
    path = measurement.pressure_file
    landing = campaign.path.parent
    check_file(path, landing, max_bytes=max_bytes)
    name = path.name
    if name == "pressure.tdms":
        capture: TimeDomainCapture | CrankAngleCapture = _read_tdms(path, campaign)
    elif name == "pressure.csv":
        capture = _read_time_table(path, "csv", campaign)
    elif name == "pressure.parquet":
        capture = _read_time_table(path, "parquet", campaign)
    elif name == "pressure_ca.csv":
        capture = _with_ca_injection(_read_ca_csv(path), measurement, landing, max_bytes)
    elif name == mdf4.PRESSURE_MDF4:
        capture = _read_mdf4(path, campaign)
    else:
        raise fail(path, "invalid-name", f"{name!r} is not a pressure file name of the contract")
    if capture.injection is not None:
        injection_channel.check_injection_channel(
            capture.source
            if name != "pressure_ca.csv"
            else path.parent / injection_channel.CA_FILE_NAME,
            capture.injection,
            signal=campaign.injection_signal,
            mode=measurement.mode,
        )
    return capture


def _with_ca_injection(
    capture: CrankAngleCapture, measurement: Measurement, landing: Path, max_bytes: int
) -> CrankAngleCapture:
    """The crank-angle capture with ``injection_ca.csv`` when the measurement holds one: the same
    layout as ``pressure_ca.csv``, the same crank grid and number of cycles."""
    path = measurement.path / injection_channel.CA_FILE_NAME
    if not (path.exists() or path.is_symlink()):
        return capture
    check_file(path, landing, max_bytes=max_bytes)
    inj = _read_ca_csv(path, allow_flat=True)
    if inj.pressure_bar.shape != capture.pressure_bar.shape or not np.allclose(
        inj.crank_deg, capture.crank_deg
    ):
        raise fail(
            path,
            "channel-length-mismatch",
            f"{inj.pressure_bar.shape[0]} cycles of {inj.crank_deg.size} points from "
            f"{inj.crank_deg[0]:g} deg; pressure_ca.csv holds {capture.n_cycles} of "
            f"{capture.crank_deg.size} from {capture.crank_deg[0]:g} deg: write both on one grid",
        )
    return CrankAngleCapture(
        source=capture.source,
        crank_deg=capture.crank_deg,
        pressure_bar=capture.pressure_bar,
        injection=inj.pressure_bar,
    )


def _read_log(
    path: Path,
    required: tuple[str, ...],
    optional: tuple[str, ...],
    max_bytes: int,
    channels: Mapping[str, mdf4.ChannelRef] | None = None,
) -> pl.DataFrame:
    path = Path(path)
    if not path.exists():
        raise fail(path, "missing-file", "the log is absent")
    check_file(path, path.resolve().parent, max_bytes=max_bytes)  # location: read_measurement
    if path.suffix.lower() == ".mf4":  # time_s is the channel group's time master
        t, found = mdf4.read_channels(path, required[1:], optional, channels=channels)
        frame = pl.DataFrame({"time_s": t, **found})
    else:
        frame = _read_table(path, "csv", (*required, *optional))
    cols = _frame_columns(path, frame, required, optional)
    _check_time(path, cols["time_s"], uniform=False)
    return pl.DataFrame({k: pl.Series(k, v, dtype=pl.Float64) for k, v in cols.items()})


def read_emissions_log(
    path: Path,
    *,
    max_bytes: int = 256 * 1024**2,
    channels: Mapping[str, mdf4.ChannelRef] | None = None,
) -> pl.DataFrame:
    """``emissions.csv`` / ``emissions.mf4``: ``time_s, nox_ppm, co_ppm, co2_pct, o2_pct`` [+
    ``hc_ppm``, ``air_g_per_s``, ``intake_h2o_mol_per_mol``, ``egr_pct``], all float64, finite,
    non-negative, time strictly increasing at 1 Hz or faster (median step <= 1 s + 1 %;
    docs/bench_data.md). Extra columns are dropped.
    ``channels``: the campaign's ``[mdf4.channels]`` names (MDF4 only)."""
    frame = _read_log(path, EMISSIONS_COLUMNS, EMISSIONS_OPTIONAL, max_bytes, channels)
    step = float(frame.get_column("time_s").diff().median() or 0.0)
    if step > 1.01:
        raise fail(
            path,
            "sampling-rate-too-low",
            f"analyzer log every {step:g} s; the contract asks for 1 Hz or faster",
        )
    for c in frame.columns:
        if c != "time_s" and (frame.get_column(c) < 0).any():
            raise fail(path, "invalid-value", f"column {c!r} has negative concentrations")
    return frame


def read_fuel_scales_log(
    path: Path,
    *,
    max_bytes: int = 256 * 1024**2,
    channels: Mapping[str, mdf4.ChannelRef] | None = None,
) -> pl.DataFrame:
    """``fuel_scales.csv`` / ``fuel_scales.mf4``: ``time_s, diesel_g`` [+ ``gas_g``], float64,
    finite, time increasing; ``channels`` as :func:`read_emissions_log`."""
    return _read_log(path, FUEL_SCALES_COLUMNS, FUEL_SCALES_OPTIONAL, max_bytes, channels)
