"""From a capture to pegged, TDC-referenced 720 degree pressure cycles (docs/method.md §5): the
two top-level paths and their settings.

- time domain (:func:`pressure_cycles_from_capture`): the encoder decoded
  (:func:`pipelines.bench.encoder.decode_encoder`), the sampling rate checked, cycles referenced
  to firing TDC (index pulse + ``index_to_tdc_deg``; the compression revolution is told from the
  exchange revolution by the pressure near the two candidate TDCs), resampled to a uniform grid
  and flagged (:mod:`pipelines.bench.cycles`), then pegged and averaged;
- crank-angle domain (:func:`pressure_cycles_from_ca_capture`): recorded cycles shifted to true
  TDC (:func:`pipelines.bench.tdc.ca_tdc_shift_from_motored`) and interpolated onto the grid, then
  pegged and averaged the same way.

TDC from motored recordings is :mod:`pipelines.bench.tdc`; :class:`CrankAngleConfig` holds the
settings of every step.

Crank-angle grid: half-open ``[-360, 360)`` with firing TDC = 0 and intake BDC = -180, as
``pipelines.core.geometry`` and ``pipelines.synthetic.engine_model``; default step 0.1 deg.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from pipelines.bench import plausibility
from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.contract import Campaign, Measurement
from pipelines.bench.cycles import (
    _check_rate,
    _complete_cycle_starts,
    _firing_parity,
    _flag_cycles,
    _mean_std_kernel,
    drift_ramp_bar,
    peg_drift_bar_per_cycle,
    peg_offsets_bar,
    peg_reference_deg,
    resample_cycles,
)
from pipelines.bench.encoder import decode_encoder
from pipelines.bench.readers import CrankAngleCapture, TimeDomainCapture
from pipelines.bench.rules import fail

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class PressureCycles:
    """Pegged, TDC-referenced pressure cycles of one measurement on a uniform grid."""

    crank_deg: FloatArray
    cycles_bar: FloatArray
    """[n, m] every complete cycle, flagged ones included (see ``valid``)."""
    valid: BoolArray
    flag_reasons: tuple[str, ...]
    """'' for a valid cycle, else why it was left out of the average."""
    mean_bar: FloatArray
    std_bar: FloatArray
    tdc_offset_deg: float
    """Index-to-TDC angle used (time domain) or TDC shift applied (crank-angle domain)."""
    peg_offset_bar: float
    """Mean pegging offset added to the sensor pressure over the valid cycles."""
    peg_offsets_bar: FloatArray
    diagnostics: dict[str, float | int | str] = field(default_factory=dict)
    injection_cycles: FloatArray | None = None
    """[n, m] the optional injection channel on the same grid and cycles (not pegged), or None."""

    @property
    def n_cycles(self) -> int:
        """Number of valid cycles in the average."""
        return int(np.count_nonzero(self.valid))


def _finish(
    source: str,
    crank: FloatArray,
    raw_cycles: FloatArray,
    valid: BoolArray,
    reasons: tuple[str, ...],
    measurement: Measurement,
    campaign: Campaign,
    config: CrankAngleConfig,
    tdc_offset_deg: float,
    diagnostics: dict[str, float | int | str],
    injection: FloatArray | None = None,
) -> PressureCycles:
    if config.max_cycles is not None:
        keep = np.flatnonzero(valid)[: config.max_cycles]
        last = int(keep[-1]) + 1 if keep.size else 0
        raw_cycles, valid, reasons = raw_cycles[:last], valid[:last], reasons[:last]
        injection = None if injection is None else injection[:last]
    n_valid = int(np.count_nonzero(valid))
    if n_valid < config.min_cycles:
        raise fail(
            source,
            "too-few-cycles",
            f"{n_valid} complete unflagged cycles ({len(reasons)} complete, "
            f"{len(reasons) - n_valid} flagged); at least {config.min_cycles} required",
        )
    offsets = peg_offsets_bar(
        crank, raw_cycles, measurement.intake_manifold_pressure_bar, campaign.geometry, config
    )
    cycles = raw_cycles  # pegged in place: no second copy of the cycle matrix
    cycles += offsets[:, None]
    drift = (
        peg_drift_bar_per_cycle(offsets, valid) if config.drift_compensation == "linear" else 0.0
    )
    if drift != 0.0:
        cycles += drift_ramp_bar(crank, peg_reference_deg(config), drift)[None, :]
    mean = np.empty(crank.size)
    std = np.empty(crank.size)
    _mean_std_kernel(cycles, valid, mean, std)
    plausibility.check_pegged_cycle(
        source,
        crank,
        mean,
        campaign.geometry,
        mode=measurement.mode,
        intake_manifold_pressure_bar=measurement.intake_manifold_pressure_bar,
    )
    lo, hi = config.peg_window_deg
    sel = (crank >= lo) & (crank <= hi)
    diagnostics = {
        **diagnostics,
        "n_cycles_complete": len(reasons),
        "n_cycles_flagged": len(reasons) - n_valid,
        "pegging": config.pegging,
        "peg_drift_bar_per_cycle": drift,
        "pegged_bdc_pressure_bar": float(mean[sel].mean()),
        "intake_manifold_pressure_bar": measurement.intake_manifold_pressure_bar,
        "peak_pressure_bar": float(mean.max()),
        "peak_pressure_deg": float(crank[int(np.argmax(mean))]),
    }
    return PressureCycles(
        crank_deg=crank,
        cycles_bar=cycles,
        valid=valid,
        flag_reasons=reasons,
        mean_bar=mean,
        std_bar=std,
        tdc_offset_deg=float(tdc_offset_deg),
        peg_offset_bar=float(offsets[valid].mean()),
        peg_offsets_bar=offsets,
        diagnostics=diagnostics,
        injection_cycles=injection,
    )


def pressure_cycles_from_capture(
    capture: TimeDomainCapture,
    measurement: Measurement,
    campaign: Campaign,
    *,
    index_to_tdc_deg: float | None = None,
    config: CrankAngleConfig | None = None,
) -> PressureCycles:
    """Time-domain capture -> pegged 720 degree cycles on the uniform grid, mean and std.

    ``index_to_tdc_deg``: angle from the index pulse to firing TDC; None -> the campaign's
    ``[encoder] index_to_tdc_deg`` (if neither, TDC must come from the motored recordings via
    :func:`pipelines.bench.tdc.tdc_from_motored_capture`, and ``tdc-not-found`` is raised here).
    """
    cfg = config or CrankAngleConfig()
    source = str(capture.source)
    offset = index_to_tdc_deg if index_to_tdc_deg is not None else campaign.index_to_tdc_deg
    if offset is None:
        raise fail(
            source,
            "tdc-not-found",
            "no index_to_tdc_deg in campaign.toml and none derived from motored recordings; "
            "add [encoder] index_to_tdc_deg or a motored measurement",
        )
    decode = decode_encoder(
        capture.encoder_a,
        capture.encoder_z,
        campaign.pulses_per_rev,
        source=source,
        config=cfg,
    )
    diag: dict[str, float | int | str] = dict(
        _check_rate(source, decode, capture.sample_interval_s, cfg)
    )
    plausibility.check_encoder_speed_rpm(
        source, float(diag["speed_rpm_measured"]), measurement.speed_rpm
    )
    tdc = float(offset) % 360.0
    parity = _firing_parity(capture.pressure_bar, decode, tdc, cfg.firing_window_deg)
    starts = _complete_cycle_starts(decode, tdc, parity)
    crank = cfg.grid_deg
    raw = resample_cycles(capture.pressure_bar, decode, starts, crank + 360.0)
    injection = (
        None
        if capture.injection is None
        else resample_cycles(capture.injection, decode, starts, crank + 360.0)
    )
    valid, reasons = _flag_cycles(starts, decode)
    diag.update(
        {
            "n_revolutions": decode.n_revolutions,
            "encoder_faults": len(decode.bad_reasons),
            "firing_parity": parity,
            "index_phase_pulses": decode.index_phase_pulses,
        }
    )
    return _finish(
        source, crank, raw, valid, reasons, measurement, campaign, cfg, tdc, diag, injection
    )


def pressure_cycles_from_ca_capture(
    capture: CrankAngleCapture,
    measurement: Measurement,
    campaign: Campaign,
    *,
    tdc_shift_deg: float = 0.0,
    config: CrankAngleConfig | None = None,
) -> PressureCycles:
    """Crank-angle-domain capture -> TDC-corrected, pegged cycles on the uniform grid.

    True firing TDC lies at recorded angle ``tdc_shift_deg`` (from
    :func:`pipelines.bench.tdc.ca_tdc_shift_from_motored` or known), so the cycle at grid angle g is
    read at recorded angle g + shift, periodically within the same recorded cycle (the wrap falls
    near gas-exchange TDC where pressure is nearly equal cycle to cycle). Linear interpolation onto
    the grid.
    """
    cfg = config or CrankAngleConfig()
    crank = cfg.grid_deg
    rec = capture.crank_deg
    # recorded angles to a [-360, 360) frame, then one periodic interpolation per cycle
    period_x = (rec + 360.0) % 720.0 - 360.0
    order = np.argsort(period_x)
    xs = period_x[order]
    target = (crank + tdc_shift_deg + 360.0) % 720.0 - 360.0
    raw = np.stack(
        [np.interp(target, xs, row[order], period=720.0) for row in capture.pressure_bar]
    )
    injection = (
        None
        if capture.injection is None
        else np.stack(
            [np.interp(target, xs, row[order], period=720.0) for row in capture.injection]
        )
    )
    valid = np.ones(raw.shape[0], dtype=bool)
    reasons = ("",) * raw.shape[0]
    diag: dict[str, float | int | str] = {"input_step_deg": float(rec[1] - rec[0])}
    return _finish(
        str(capture.source), crank, raw, valid, reasons, measurement, campaign, cfg,
        tdc_shift_deg, diag, injection,
    )  # fmt: skip
