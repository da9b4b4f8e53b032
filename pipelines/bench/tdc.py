"""Firing TDC from motored recordings (docs/method.md §5): the peak of the mean motored cycle
(a least-squares parabola, sub-step) plus the thermodynamic loss angle (configured
``[encoder] loss_angle_deg``, else :func:`loss_angle_first_law_deg`).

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
from pipelines.bench.readers import CrankAngleCapture, TimeDomainCapture
from pipelines.bench.rules import fail
from pipelines.combustion.geometry import CylinderGeometry, cylinder_volume_m3
from pipelines.combustion.thermodynamics import (
    R_AIR_J_PER_KGK,
    combustion_chamber_area_m2,
    mean_piston_speed_m_per_s,
    ratio_of_specific_heats_brunt,
    trapped_mass_kg,
    woschni_heat_transfer_coefficient_w_per_m2k,
)
from pipelines.units import PA_PER_BAR, ZERO_CELSIUS_K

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


def loss_angle_first_law_deg(
    geometry: CylinderGeometry,
    speed_rpm: float,
    peak_pressure_pa: float,
    curvature_pa_per_deg2: float,
    intake_pressure_pa: float,
    intake_temperature_k: float,
    *,
    wall_temperature_k: float = 400.0,
) -> float:
    """Thermodynamic loss angle of a motored cycle from the first law at TDC [deg before TDC].

    At TDC dV = 0, so the first law (Eq. 17 with the wall heat as the only heat) gives
    dp/dphi = -(gamma - 1) dQ_wall/dphi / V_c; with p(phi) ~ p_max + p''/2 (phi - phi_peak)^2 near
    the peak the peak precedes TDC by delta = -dp/dphi|TDC / p'' = (gamma - 1) dQ_wall/dphi /
    (V_c |p''|). dQ_wall/dphi = h A (T - T_w) / (6 N) with the Woschni (1967) motored coefficient
    (C1 = 2.28, no combustion term), T = p V_c / (m R), m from the intake state at BDC, gamma by
    Brunt (SAE 981052), A the chamber area at V_c. Blow-by is neglected (it would add to delta).
    This is the heat-loss part of the loss angle, the dominant one for a tight engine
    (Hohenberg; Staś, SAE 960610, report 0.4-1.3 deg).
    """
    v_c = geometry.clearance_volume_m3
    v_bdc = float(cylinder_volume_m3(geometry, -180.0))
    mass = trapped_mass_kg(intake_pressure_pa, v_bdc, intake_temperature_k)
    t_tdc = peak_pressure_pa * v_c / (mass * R_AIR_J_PER_KGK)
    sp = mean_piston_speed_m_per_s(geometry.stroke_m, speed_rpm)
    h = float(
        woschni_heat_transfer_coefficient_w_per_m2k(peak_pressure_pa, t_tdc, geometry.bore_m, sp)
    )
    area = float(combustion_chamber_area_m2(geometry.bore_m, v_c))
    q_wall_per_deg = h * area * (t_tdc - wall_temperature_k) / (6.0 * speed_rpm)
    gamma = float(ratio_of_specific_heats_brunt(t_tdc))
    return (gamma - 1.0) * q_wall_per_deg / (v_c * abs(curvature_pa_per_deg2))


def _loss_angle(
    campaign: Campaign,
    measurement: Measurement,
    speed_rpm: float,
    peak_pressure_bar: float,
    curvature_bar_per_deg2: float,
    cfg: CrankAngleConfig,
) -> tuple[float, str]:
    """(loss angle, how it was found): ``[encoder] loss_angle_deg`` when the campaign gives it,
    else :func:`loss_angle_first_law_deg` at the motored peak and the measurement's intake."""
    if campaign.loss_angle_deg is not None:
        return campaign.loss_angle_deg, "configured [encoder] loss_angle_deg"
    loss = loss_angle_first_law_deg(
        campaign.geometry,
        speed_rpm,
        peak_pressure_bar * PA_PER_BAR,
        curvature_bar_per_deg2 * PA_PER_BAR,
        measurement.intake_manifold_pressure_bar * PA_PER_BAR,
        measurement.intake_air_temperature_c + ZERO_CELSIUS_K,
        wall_temperature_k=cfg.wall_temperature_k,
    )
    return loss, "first law at TDC with Woschni wall heat"


def tdc_from_motored_capture(
    capture: TimeDomainCapture,
    measurement: Measurement,
    campaign: Campaign,
    *,
    config: CrankAngleConfig | None = None,
) -> TdcEstimate:
    """Index-to-TDC angle from a motored capture: peak of the mean motored cycle (least-squares
    parabola, sub-step) plus the thermodynamic loss angle: ``[encoder] loss_angle_deg`` when the
    campaign gives it, else :func:`loss_angle_first_law_deg` (docs/method.md §5)."""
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
    peak_deg, peak_rel_bar, curv = _parabola_peak(
        ext, np.tile(mean, 3), cfg.peak_fit_half_width_deg
    )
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
    loss, method = _loss_angle(
        campaign, measurement, diag["speed_rpm_measured"], peak_rel_bar + peg, curv, cfg
    )
    return TdcEstimate(
        index_to_tdc_deg=float((peak_deg + loss) % 360.0),
        peak_after_index_deg=float(peak_deg % 360.0),
        loss_angle_deg=float(loss),
        loss_angle_method=method,
        speed_rpm=float(diag["speed_rpm_measured"]),
        n_cycles=int(starts.size),
        peak_pressure_bar=float(peak_rel_bar + peg),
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
    ext = np.concatenate((crank - 720.0, crank, crank + 720.0))
    peak_deg, peak_rel, curv = _parabola_peak(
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
    loss, method = _loss_angle(
        campaign, measurement, measurement.speed_rpm, peak_rel + peg, curv, cfg
    )
    shift = (peak_deg + loss + 360.0) % 720.0 - 360.0
    return TdcEstimate(
        index_to_tdc_deg=float(shift),
        peak_after_index_deg=float(peak_deg),
        loss_angle_deg=float(loss),
        loss_angle_method=method,
        speed_rpm=measurement.speed_rpm,
        n_cycles=capture.n_cycles,
        peak_pressure_bar=float(peak_rel + peg),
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
