"""Firing TDC from motored recordings (docs/method.md §5): the peak of the mean motored cycle
(a least-squares parabola, sub-step) plus the thermodynamic loss angle (configured
``[encoder] loss_angle_deg``, else the recording's own estimate by
:func:`pipelines.bench.loss_angle.estimate_loss_angle`, heat-release shaping).

- time domain (:func:`tdc_from_motored_capture`): the index-to-TDC angle of one recording;
  several recordings are combined by :func:`combine_tdc_estimates` (circular mean);
- crank-angle domain (:func:`ca_tdc_shift_from_motored`): the recorded angle of true TDC, the shift
  that :func:`pipelines.bench.crank_angle.pressure_cycles_from_ca_capture` applies.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pipelines.bench import plausibility
from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.contract import Campaign, Measurement
from pipelines.bench.cycles import _check_rate, _flag_cycles, _pressure_at_angles, resample_cycles
from pipelines.bench.encoder import decode_encoder
from pipelines.bench.loss_angle import LOSS_ANGLE_METHOD, estimate_loss_angle
from pipelines.bench.readers import CrankAngleCapture, TimeDomainCapture
from pipelines.bench.rules import fail
from pipelines.core.geometry import cylinder_volume_m3
from pipelines.core.thermodynamics import trapped_mass_kg
from pipelines.core.units import PA_PER_BAR, ZERO_CELSIUS_K

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class TdcEstimate:
    """Index-to-TDC angle from one motored recording (peak plus thermodynamic loss angle)."""

    index_to_tdc_deg: float
    peak_after_index_deg: float
    loss_angle_deg: float
    loss_angle_method: str
    speed_rpm: float
    n_cycles: int
    peak_pressure_bar: float
    loss_angle_source: str = "campaign"
    """One of :data:`LOSS_ANGLE_SOURCES`."""
    loss_angle_estimated_deg: float = float("nan")
    """The recording's own estimate (:func:`pipelines.bench.loss_angle.estimate_loss_angle`),
    made also when the campaign gives the loss angle; NaN when it failed."""


def _parabola_peak(x: FloatArray, y: FloatArray, half_width: float) -> tuple[float, float, float]:
    """Vertex of the least-squares parabola through y(x) within +-half_width of the maximum,
    iterated once about the vertex. Returns (x_peak, y_peak, curvature d2y/dx2)."""
    xc = float(x[int(np.argmax(y))])
    for _ in range(2):
        sel = np.abs(x - xc) <= half_width
        c2, c1, c0 = np.polyfit(x[sel] - xc, y[sel], 2)
        if not c2 < 0:
            break
        xv = -c1 / (2 * c2)
        xc = xc + float(np.clip(xv, -half_width, half_width))
    sel = np.abs(x - xc) <= half_width
    c2, c1, c0 = np.polyfit(x[sel] - xc, y[sel], 2)
    xv = -c1 / (2 * c2)
    return xc + float(xv), float(c0 - c1 * c1 / (4 * c2)), float(2 * c2)


LOSS_ANGLE_SOURCES: tuple[str, ...] = ("campaign", "estimated")
"""Where a motored recording's loss angle came from (``motored_tdc.loss_angle_source``): the
campaign's ``[encoder] loss_angle_deg``, or :func:`pipelines.bench.loss_angle.
estimate_loss_angle` on the recording itself."""

ESTIMATE_SPAN_DEG = 40.0
"""The mean motored cycle handed to the estimate: +- this about its peak [deg] (its fit window is
+-30 deg)."""


def _loss_angle(
    source: str,
    campaign: Campaign,
    measurement: Measurement,
    speed_rpm: float,
    crank_deg: FloatArray,
    pressure_bar: FloatArray,
    peak_deg: float,
    cfg: CrankAngleConfig,
) -> tuple[float, str, str, float]:
    """(loss angle used, its method, its source, the estimate): the estimate of
    :func:`pipelines.bench.loss_angle.estimate_loss_angle` on the pegged mean motored cycle
    (``crank_deg`` ascending, ``pressure_bar`` absolute) with the charge of the measurement's
    intake state at BDC, always made; the loss angle used is ``[encoder] loss_angle_deg`` when the
    campaign gives it, else the estimate. Without the campaign's value an estimate that fails is
    refused as ``loss-angle-not-found`` (the recording is set aside); with it the estimate is NaN."""
    near = np.abs(crank_deg - peak_deg) <= ESTIMATE_SPAN_DEG
    mass = trapped_mass_kg(
        measurement.intake_manifold_pressure_bar * PA_PER_BAR,
        float(cylinder_volume_m3(campaign.geometry, -180.0)),
        measurement.intake_air_temperature_c + ZERO_CELSIUS_K,
    )
    try:
        est = estimate_loss_angle(
            crank_deg[near],
            pressure_bar[near] * PA_PER_BAR,
            campaign.geometry,
            speed_rpm=speed_rpm,
            trapped_mass_kg=mass,
            wall_temperature_k=cfg.wall_temperature_k,
        ).loss_angle_deg
    except ValueError as err:
        if campaign.loss_angle_deg is None:
            raise fail(
                source,
                "loss-angle-not-found",
                f"no thermodynamic loss angle from this motored recording ({err}) and none in "
                "campaign.toml: give [encoder] loss_angle_deg, [tdc] measured_deg or "
                "[encoder] index_to_tdc_deg, or check the recording",
            ) from err
        est = float("nan")
    if campaign.loss_angle_deg is not None:
        return (
            campaign.loss_angle_deg,
            "configured [encoder] loss_angle_deg",
            "campaign",
            est,
        )
    return est, LOSS_ANGLE_METHOD, "estimated", est


def tdc_from_motored_capture(
    capture: TimeDomainCapture,
    measurement: Measurement,
    campaign: Campaign,
    *,
    config: CrankAngleConfig | None = None,
) -> TdcEstimate:
    """Index-to-TDC angle from a motored capture: peak of the mean motored cycle (least-squares
    parabola, sub-step) plus the thermodynamic loss angle: ``[encoder] loss_angle_deg`` when the
    campaign gives it, else the recording's own estimate (:func:`_loss_angle`, docs/method.md §5)."""
    cfg = config or CrankAngleConfig()
    source = str(capture.source)
    decode = decode_encoder(
        capture.encoder_a, capture.encoder_z, campaign.pulses_per_rev, source=source, config=cfg
    )
    diag = _check_rate(source, decode, capture.sample_interval_s, cfg)
    # fold from the first index pulse with a 720 degree period (parity does not matter here)
    starts = np.arange(0.0, decode.end_angle_deg - 720.0 + 1e-9, 720.0)
    valid, _ = _flag_cycles(starts, decode)
    starts = starts[valid]
    if starts.size < 1:
        raise fail(source, "too-few-cycles", "no complete unflagged motored cycle")
    grid = np.arange(0.0, 720.0, cfg.resolution_deg)
    mean = resample_cycles(capture.pressure_bar, decode, starts, grid).mean(axis=0)
    # extend periodically so that a peak near 0/720 is fitted whole
    ext = np.concatenate((grid - 720.0, grid, grid + 720.0))
    peak_deg, peak_rel_bar, _ = _parabola_peak(ext, np.tile(mean, 3), cfg.peak_fit_half_width_deg)
    peak_deg %= 720.0
    lo = peak_deg - 180.0 - 5.0
    bdc = _pressure_at_angles(
        capture.pressure_bar, decode, starts[:, None] + np.linspace(lo, lo + 10.0, 21) % 720.0
    ).mean()
    peg = measurement.intake_manifold_pressure_bar - float(bdc)
    d = plausibility.MOTORED_SYMMETRY_DEG
    around = np.interp(peak_deg + np.array([-d, d]), grid, mean, period=720.0) + peg
    plausibility.check_motored_capture(
        source,
        peak_bar=float(peak_rel_bar + peg),
        before_bar=float(around[0]),
        after_bar=float(around[1]),
        geometry=campaign.geometry,
        intake_manifold_pressure_bar=measurement.intake_manifold_pressure_bar,
        measured_rpm=float(diag["speed_rpm_measured"]),
        set_point_rpm=measurement.speed_rpm,
    )
    near = np.abs(ext - peak_deg) <= ESTIMATE_SPAN_DEG + 1.0
    loss, method, loss_source, loss_est = _loss_angle(
        source, campaign, measurement, diag["speed_rpm_measured"], ext[near],
        np.tile(mean, 3)[near] + peg, peak_deg, cfg,
    )  # fmt: skip
    return TdcEstimate(
        index_to_tdc_deg=float((peak_deg + loss) % 360.0),
        peak_after_index_deg=float(peak_deg % 360.0),
        loss_angle_deg=float(loss),
        loss_angle_method=method,
        speed_rpm=float(diag["speed_rpm_measured"]),
        n_cycles=int(starts.size),
        peak_pressure_bar=float(peak_rel_bar + peg),
        loss_angle_source=loss_source,
        loss_angle_estimated_deg=float(loss_est),
    )


def combine_tdc_estimates(estimates: Sequence[TdcEstimate]) -> float:
    """One index-to-TDC angle from several motored recordings: circular mean (mod 360)."""
    if not estimates:
        raise ValueError("no TDC estimates")
    ang = np.deg2rad([e.index_to_tdc_deg for e in estimates])
    return float(np.rad2deg(np.angle(np.mean(np.exp(1j * ang)))) % 360.0)


def ca_tdc_shift_from_motored(
    capture: CrankAngleCapture,
    measurement: Measurement,
    campaign: Campaign,
    *,
    config: CrankAngleConfig | None = None,
) -> TdcEstimate:
    """TDC correction of a crank-angle-domain motored capture: recorded angle of true TDC
    (= peak + loss angle, as :func:`tdc_from_motored_capture`); ``index_to_tdc_deg`` holds the shift
    in (-360, 360]."""
    cfg = config or CrankAngleConfig()
    crank = capture.crank_deg
    mean = capture.pressure_bar.mean(axis=0)
    step = float(crank[1] - crank[0])
    ext: FloatArray = np.concatenate((crank - 720.0, crank, crank + 720.0)).astype(np.float64)
    peak_deg, peak_rel, _ = _parabola_peak(
        ext, np.tile(mean, 3), max(cfg.peak_fit_half_width_deg, 3 * step)
    )
    bdc = float(np.interp(peak_deg - 180.0, ext, np.tile(mean, 3)))
    peg = measurement.intake_manifold_pressure_bar - bdc
    d = plausibility.MOTORED_SYMMETRY_DEG
    around = np.interp(peak_deg + np.array([-d, d]), ext, np.tile(mean, 3)) + peg
    plausibility.check_motored_capture(
        str(capture.source),
        peak_bar=float(peak_rel + peg),
        before_bar=float(around[0]),
        after_bar=float(around[1]),
        geometry=campaign.geometry,
        intake_manifold_pressure_bar=measurement.intake_manifold_pressure_bar,
        measured_rpm=measurement.speed_rpm,  # no time base in the crank-angle domain
        set_point_rpm=measurement.speed_rpm,
    )
    near = np.abs(ext - peak_deg) <= ESTIMATE_SPAN_DEG + 1.0
    loss, method, loss_source, loss_est = _loss_angle(
        str(capture.source), campaign, measurement, measurement.speed_rpm, ext[near],
        np.tile(mean, 3)[near] + peg, peak_deg, cfg,
    )  # fmt: skip
    shift = (peak_deg + loss + 360.0) % 720.0 - 360.0
    return TdcEstimate(
        index_to_tdc_deg=float(shift),
        peak_after_index_deg=float(peak_deg),
        loss_angle_deg=float(loss),
        loss_angle_method=method,
        speed_rpm=measurement.speed_rpm,
        n_cycles=capture.n_cycles,
        peak_pressure_bar=float(peak_rel + peg),
        loss_angle_source=loss_source,
        loss_angle_estimated_deg=float(loss_est),
    )


TDC_SOURCES: tuple[str, ...] = ("measured", "configured", "motored", "recorded")
"""Where a measurement's TDC came from (``pressure_cycles.tdc_source``): ``campaign.toml [tdc]``
(a probe), ``[encoder] index_to_tdc_deg``, the motored recordings (peak + loss angle), or the
crank-angle file as recorded (no correction)."""


@dataclass(frozen=True)
class TdcReference:
    """The TDC a campaign's measurements are referenced to: ``deg`` is the index-to-TDC angle
    (time domain) or the recorded angle of true TDC (crank-angle domain); ``source`` one of
    :data:`TDC_SOURCES`; ``uncertainty_deg`` the stated standard uncertainty (NaN when none is
    stated: the motored estimate's is not this module's)."""

    deg: float
    source: str
    note: str
    uncertainty_deg: float = float("nan")


def campaign_tdc_reference(
    campaign: Campaign, domain: str, motored: Sequence[TdcEstimate]
) -> TdcReference:
    """The TDC of a campaign's ``domain`` ("time" or "crank") captures, in this order of
    preference (docs/bench_data.md, [tdc]; docs/method.md §5):

    1. ``[tdc] measured_deg``: a TDC measured on the engine (capacitive probe), with its stated
       uncertainty;
    2. time domain: ``[encoder] index_to_tdc_deg``;
    3. the motored recordings of that domain, ``motored`` (peak + loss angle each):
       :func:`combine_tdc_estimates` (circular mean) in the time domain, the mean shift in the
       crank-angle domain;
    4. crank-angle domain: 0, the file as recorded (its ``crank_deg`` is 0 at firing TDC by the
       contract).

    A time-domain campaign with none of 1-3 is refused (``tdc-not-found``)."""
    if domain not in ("time", "crank"):
        raise ValueError(f"domain {domain!r} must be 'time' or 'crank'")
    measured = campaign.measured_tdc
    if measured is not None:
        u = measured.uncertainty_deg
        return TdcReference(
            float(measured.measured_deg),
            "measured",
            measured.source,
            float("nan") if u is None else float(u),
        )
    if domain == "time" and campaign.index_to_tdc_deg is not None:
        return TdcReference(
            float(campaign.index_to_tdc_deg), "configured", "[encoder] index_to_tdc_deg"
        )
    if motored:
        methods = sorted({e.loss_angle_method for e in motored})
        note = f"peak of {len(motored)} motored recording(s) + loss angle ({'; '.join(methods)})"
        if domain == "crank":
            deg = float(np.mean([e.index_to_tdc_deg for e in motored]))
        else:
            deg = combine_tdc_estimates(motored)
        return TdcReference(deg, "motored", note)
    if domain == "crank":
        return TdcReference(0.0, "recorded", "crank_deg as recorded (no motored recording)")
    raise fail(
        campaign.path / "campaign.toml",
        "tdc-not-found",
        "no [tdc] measured_deg, no [encoder] index_to_tdc_deg and no processed motored recording "
        'in this campaign; add one of them or a motored measurement (mode = "motored")',
    )
