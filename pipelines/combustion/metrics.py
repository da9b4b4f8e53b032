"""Combustion metrics of an indicating system, per cycle and for the mean cycle
(docs/method.md §6).

Definitions (all angles in deg from firing TDC, pressures in Pa inside and bar in the outputs):

- Net IMEP: closed integral of p dV over the 720 deg cycle divided by the swept volume
  (Heywood Eq. 2.19-2.20). On the uniform grid the periodic trapezoid rule in angle,
  W = h sum_i p_i (dV/dphi)_i, with the analytic slider-crank dV/dphi.
- Gross IMEP: the same integral over compression and expansion only, -180..180 deg (trapezoid).
- PMEP = IMEP_gross - IMEP_net (Heywood §2.7: positive when the pumping loop takes work from the
  piston, as in a naturally aspirated engine; negative with a favourable boost-to-back-pressure).
- pmax and its angle, max dp/dphi and its angle: from the analysed (zero-phase filtered) pressure
  over the closed part [IVC, EVO]; dp/dphi by the central difference of
  ``pipelines.combustion.heat_release``.
- Burn points: the cumulative heat release Q (gross when a wall-heat model is configured, else the
  apparent net of Eq. 17) over [IVC, EVO] is normalised between its value at the start of
  combustion (SOC below, the first event's start) and its maximum: x = (Q - Q(SOC))/(Q_max -
  Q(SOC)), the mass fraction burned counted from the start of combustion (Heywood ch. 9-10: the
  mass fraction burned runs from 0 at the start of combustion to 1 at its end; Brunt & Platts,
  SAE 1999-01-0187, heat release of DI diesels between the start and the end of combustion). CA10, CA50, CA90 are the first
  angles after SOC where x reaches 0.1, 0.5, 0.9 (linear interpolation between grid points);
  burn duration = CA90 - CA10. Before, the baseline was Q_min (the cumulative's minimum at or
  before Q_max, still the fallback when there is no SOC): it kept the heat an analysis reads
  between Q_min and SOC (a pressure drift, the residual of the wall heat) in the burned fraction,
  which on a pilot of 9-10 % of the heat moves CA10 onto the flat between pilot and main.
- Start of combustion (SOC, ``soc_deg`` of the fuel burn, ``soc_net_deg`` of the net analysis):
  the start of the first combustion event (:mod:`pipelines.combustion.events`: the pilot's or a
  low-temperature heat release's where there is one), where the rate rises through
  ``soc_rate_threshold_fraction`` (2 %) of its peak for the last time before that event's peak,
  searched from ``soc_search_start_deg``; ``soc_main_deg`` the main combustion's start,
  ``n_combustion_events`` and the events' heats beside it; the angle of Q_min is the fallback.
  With one event this is :func:`soc_from_rate_threshold_deg` (the rule before events, which
  skipped a pilot); before the rate threshold SOC was Q_min's angle, 10-12 deg early on the
  forward models where the fuel burn's cumulative is flat before SOC. The total heat keeps Q_min
  as its baseline (``total_hr_net_j`` the net heat it always was); the burn angles take Q(SOC).
- Total heat released: Q_max - Q_min of the net (``total_hr_j``) and of the gross
  (``total_gross_hr_j``) cumulative heat release.
- Over the cycles: mean, standard deviation (ddof = 1), COV of IMEP = std/mean x 100 %, lowest
  normalised value LNV = min(IMEP)/mean(IMEP).

Two implementations give the same numbers (a test holds them together): the plain numpy reference
:func:`cycle_metrics_reference` (through :func:`pipelines.combustion.heat_release.heat_release`)
and :func:`cycle_metrics`, the fused numba kernel of :mod:`pipelines.combustion._kernels` (one pass
per quantity over the closed window, in cache), used on every cycle of every measurement.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
import polars as pl

from pipelines.combustion._kernels import KernelArrays, KernelParams, metrics_kernel
from pipelines.combustion.events import EVENT_HEAT_COLUMNS, combustion_events_deg
from pipelines.combustion.heat_release import (
    CYCLE_DEG,
    HeatReleaseConfig,
    default_charge,
    fuel_burn_heat_release,
    grid_step_deg,
    heat_release,
    is_full_cycle,
    lowpass_sos,
    pressure_derivative_per_deg,
    window_indices,
    wrap_to_grid_deg,
)
from pipelines.core.fuels import DIESEL, FuelProperties
from pipelines.core.gas_properties import ChargeProperties
from pipelines.core.geometry import (
    CylinderGeometry,
    cylinder_volume_derivative_m3_per_deg,
    cylinder_volume_m3,
)
from pipelines.core.thermodynamics import (
    combustion_chamber_area_m2,
    mean_piston_speed_m_per_s,
)
from pipelines.core.units import PA_PER_BAR

FloatArray = npt.NDArray[np.float64]

METRIC_COLUMNS: tuple[str, ...] = (
    "imep_net_bar",
    "imep_gross_bar",
    "pmep_bar",
    "pmax_bar",
    "pmax_deg",
    "dpdphi_max_bar_per_deg",
    "dpdphi_max_deg",
    "peak_hrr_j_per_deg",
    "peak_hrr_deg",
    "peak_hrr_unfiltered_j_per_deg",
    "soc_deg",
    "ca10_deg",
    "ca50_deg",
    "ca90_deg",
    "burn_duration_deg",
    "total_hr_j",
    "total_gross_hr_j",
    "soc_net_deg",
    "ca10_net_deg",
    "ca50_net_deg",
    "ca90_net_deg",
    "burn_duration_net_deg",
    "total_hr_net_j",
    "soc_main_deg",
    "n_combustion_events",
    *EVENT_HEAT_COLUMNS,
)
"""The per-cycle metrics, in the order of the kernel's output columns. With
``HeatReleaseConfig.fuel_burn`` (the default) ``soc_deg``, ``ca10/50/90_deg``,
``burn_duration_deg`` and ``total_hr_j`` are those of the fuel burn (gas properties from the
charge composition, wall heat added back); the ``*_net_*`` columns are the paper's Eq. 17
apparent net analysis with ``gamma_model``; ``peak_hrr_*`` are of the net rate;
``total_gross_hr_j`` is the net heat plus the configured ``wall_heat`` (the net heat without
one)."""

BURN_ANGLE_COLUMNS: tuple[str, ...] = (
    "soc_deg",
    "ca10_deg",
    "ca50_deg",
    "ca90_deg",
    "burn_duration_deg",
    "soc_net_deg",
    "ca10_net_deg",
    "ca50_net_deg",
    "ca90_net_deg",
    "burn_duration_net_deg",
    "soc_main_deg",
    *EVENT_HEAT_COLUMNS,
)
"""The burn angles and the events' heats: NaN on motored rows (nothing burns; the analysis would find a minimum and
a maximum of noise)."""

_N_MET = len(METRIC_COLUMNS)
KERNEL_SETTLING_PERIODS = 6.0
"""Cut-off periods of real pressure the kernel filters either side of [IVC, EVO] to settle."""
_COL = {name: k for k, name in enumerate(METRIC_COLUMNS)}


# ------------------------------------------------------------------------------------------------
# IMEP (two independent quadratures)
# ------------------------------------------------------------------------------------------------
def imep_bar(
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    geometry: CylinderGeometry,
    *,
    gross: bool = False,
) -> FloatArray:
    """IMEP = integral p dV / V_d [bar] on a uniform grid (Heywood Eq. 2.19-2.20).

    Net (default): the periodic trapezoid rule over a full 720 deg cycle, h sum p_i (dV/dphi)_i with
    the analytic dV/dphi. Gross: the trapezoid rule over -180..180 deg.
    """
    phi = np.asarray(crank_deg, dtype=np.float64)
    p = np.asarray(pressure_pa, dtype=np.float64)
    h = grid_step_deg(phi)
    f = p * cylinder_volume_derivative_m3_per_deg(geometry, phi)
    if gross:
        i0, i1 = window_indices(phi, -180.0, 180.0)
        seg = f[..., i0 : i1 + 1]
        work = h * (np.sum(seg, axis=-1) - 0.5 * (seg[..., 0] + seg[..., -1]))
    else:
        if not is_full_cycle(phi):
            raise ValueError("net IMEP needs a grid of one full 720 deg cycle")
        work = h * np.sum(f, axis=-1)
    return work / geometry.displacement_m3 / PA_PER_BAR


def imep_from_samples_bar(
    crank_deg: npt.ArrayLike, pressure_pa: npt.ArrayLike, geometry: CylinderGeometry
) -> FloatArray:
    """Net IMEP [bar] from raw (possibly non-uniform) angle samples of one closed 720 deg cycle.

    W = sum_i (p_i + p_(i+1))/2 (V_(i+1) - V_i), closed by joining the last sample to the first
    (the trapezoid rule in volume, independent of any angle grid or of dV/dphi).
    """
    phi = np.asarray(crank_deg, dtype=np.float64)
    p = np.asarray(pressure_pa, dtype=np.float64)
    v = cylinder_volume_m3(geometry, phi)
    v_next = np.roll(v, -1)
    p_next = np.roll(p, -1, axis=-1)
    work = np.sum(0.5 * (p + p_next) * (v_next - v), axis=-1)
    return work / geometry.displacement_m3 / PA_PER_BAR


# ------------------------------------------------------------------------------------------------
# Burn points from a cumulative heat release (numpy reference)
# ------------------------------------------------------------------------------------------------
def burn_points_deg(
    crank_deg: npt.ArrayLike,
    cumulative_hr_j: npt.ArrayLike,
    fractions: tuple[float, ...] = (0.1, 0.5, 0.9),
    *,
    search_start_deg: float | None = None,
    baseline_deg: npt.ArrayLike | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(angle of Q_min, Q_max - Q_min, burn angles (..., len(fractions)), angle of Q_max).

    Q is NaN outside its window (as ``cumulative_heat_release_j`` returns it). Q_min is the minimum
    at or before the angle of Q_max, searched from ``search_start_deg`` on when given (SOC in a
    window around TDC, ``HeatReleaseConfig.soc_search_start_deg``; from the window's start when
    Q_max comes before that angle); each burn angle is the first crossing of
    Q_b + f (Q_max - Q_b) after the baseline's angle, linearly interpolated. The baseline Q_b is
    Q_min, or with ``baseline_deg`` (per row: the start of combustion) Q at that angle (linear
    between the grid points) where it lies at or after Q_min's angle and before Q_max's (Q_min
    elsewhere, NaN included). The heat returned is Q_max - Q_min either way.
    """
    phi = np.asarray(crank_deg, dtype=np.float64)
    q = np.atleast_2d(np.asarray(cumulative_hr_j, dtype=np.float64))
    qf = np.where(np.isnan(q), -np.inf, q)
    imax = np.argmax(qf, axis=-1)
    idx = np.arange(phi.size)
    before = (idx[None, :] <= imax[:, None]) & ~np.isnan(q)
    if search_start_deg is not None:
        s0 = int(np.searchsorted(phi, wrap_to_grid_deg(search_start_deg, phi) - 1e-9))
        lo = np.where(imax >= s0, s0, 0)
        before &= idx[None, :] >= lo[:, None]
    imin = np.argmin(np.where(before, q, np.inf), axis=-1)
    rows = np.arange(q.shape[0])
    qmin, qmax = q[rows, imin], q[rows, imax]
    span = qmax - qmin
    ib, qb = imin, qmin
    if baseline_deg is not None:
        b = np.broadcast_to(np.asarray(baseline_deg, dtype=np.float64), np.shape(q)[:-1]).ravel()
        with np.errstate(invalid="ignore"):
            s = (b - phi[0]) / grid_step_deg(phi)
            use = (s >= imin) & (s < imax)
        ib = np.where(use, np.floor(np.where(use, s, 0.0)).astype(np.int64), imin)
        t = np.where(use, s - ib, 0.0)
        qb = q[rows, ib] + t * (q[rows, np.minimum(ib + 1, phi.size - 1)] - q[rows, ib])
    out = np.empty((q.shape[0], len(fractions)))
    after = idx[None, :] >= ib[:, None]
    for k, frac in enumerate(fractions):
        level = qb + frac * (qmax - qb)
        hit = after & (q >= level[:, None])
        j = np.argmax(hit, axis=-1)
        jm = np.maximum(j - 1, 0)
        q0, q1 = q[rows, jm], q[rows, j]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(j > ib, (level - q0) / (q1 - q0), 0.0)
        out[:, k] = np.where(j > ib, phi[jm] + t * (phi[j] - phi[jm]), phi[j])
    shape = np.shape(cumulative_hr_j)[:-1]
    return (
        phi[imin].reshape(shape),
        span.reshape(shape),
        out.reshape((*shape, len(fractions))),
        phi[imax].reshape(shape),
    )


def soc_from_rate_threshold_deg(
    crank_deg: npt.ArrayLike,
    hrr_j_per_deg: npt.ArrayLike,
    cumulative_hr_j: npt.ArrayLike,
    *,
    fraction: float,
    search_start_deg: float,
) -> FloatArray:
    """Start of combustion [deg] by a threshold of the heat release rate (numpy reference of the
    kernel's SOC; docs/method.md §6.4):

    over the closed window (where ``cumulative_hr_j`` is finite), with Q_max the first maximum
    of the cumulative and the search from ``search_start_deg`` on, the rate's first maximum
    q_pk between the search start and Q_max; SOC is the last upward crossing of
    ``fraction`` q_pk before that peak (walking back from the peak to the first sample below the
    threshold, linearly interpolated between it and the next). The rate turning positive for
    good is the start of combustion (Heywood §10.3, §10.5: ignition delay to the start of the
    rise of the heat release rate); a threshold of the peak keeps the crossing clear of the
    residual of the analysis before SOC (about +-0.1 J/deg of the fuel burn on the forward models
    and the filtered noise of the bench), walking back from the peak keeps it clear of noise
    earlier in the compression. Fallback, the angle of Q_min (the first minimum of the cumulative
    at or before Q_max from the search start, the baseline of the burn angles): when the peak
    rate is not positive or the rate stays above the threshold back to the search start. NaN
    when Q_max comes before the search start (nothing burns in the search window; never IVC).
    """
    phi = np.asarray(crank_deg, dtype=np.float64)
    q_all = np.atleast_2d(np.asarray(hrr_j_per_deg, dtype=np.float64))
    cum_all = np.atleast_2d(np.asarray(cumulative_hr_j, dtype=np.float64))
    h = grid_step_deg(phi)
    s0 = int(np.searchsorted(phi, wrap_to_grid_deg(search_start_deg, phi) - 1e-9))
    out = np.full(cum_all.shape[0], np.nan)
    for r in range(cum_all.shape[0]):
        (win,) = np.nonzero(np.isfinite(cum_all[r]))
        w0 = int(win[0])
        cum = cum_all[r, w0 : int(win[-1]) + 1]
        q = q_all[r, w0 : int(win[-1]) + 1]
        lo = max(s0 - w0, 0)
        imax = int(np.argmax(cum))
        if imax < lo:
            continue
        imin = lo + int(np.argmin(cum[lo : imax + 1]))
        ipk = lo + int(np.argmax(q[lo : imax + 1]))
        soc = float(imin)
        if q[ipk] > 0.0:
            thr = fraction * q[ipk]
            k = ipk
            while k > lo and q[k - 1] >= thr:
                k -= 1
            if k > lo:
                soc = k - 1 + (thr - q[k - 1]) / (q[k] - q[k - 1])
        out[r] = phi[w0] + soc * h
    return out.reshape(np.shape(cumulative_hr_j)[:-1])


def cycle_metrics_reference(
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    geometry: CylinderGeometry,
    *,
    speed_rpm: float,
    intake_temperature_k: float = 303.15,
    config: HeatReleaseConfig | None = None,
    motored_pressure_pa: npt.ArrayLike | None = None,
    charge: ChargeProperties | None = None,
) -> dict[str, FloatArray]:
    """All metrics of :data:`METRIC_COLUMNS` by plain multi-pass numpy (the reference).

    IMEP from the unfiltered pressure; everything else from the analysis of
    :func:`pipelines.combustion.heat_release.heat_release` (filtered pressure).
    """
    cfg = config or HeatReleaseConfig()
    phi = np.asarray(crank_deg, dtype=np.float64)
    p_raw = np.asarray(pressure_pa, dtype=np.float64)
    hr = heat_release(
        phi, p_raw, geometry, speed_rpm=speed_rpm, intake_temperature_k=intake_temperature_k,
        config=cfg, motored_pressure_pa=motored_pressure_pa,
    )  # fmt: skip
    i0, i1 = window_indices(phi, cfg.ivc_deg, cfg.evo_deg)
    w = slice(i0, i1 + 1)
    pw = hr.pressure_pa[..., w]
    dpw = pressure_derivative_per_deg(phi, hr.pressure_pa)[..., w]
    qn = hr.net_hrr_j_per_deg[..., w]
    phw = phi[w]
    net = imep_bar(phi, p_raw, geometry)
    gross = imep_bar(phi, p_raw, geometry, gross=True)
    s0 = cfg.soc_search_start_deg
    soc_kw = {"fraction": cfg.soc_rate_threshold_fraction, "search_start_deg": s0}
    ev_n = combustion_events_deg(phi, hr.net_hrr_j_per_deg, hr.cumulative_net_hr_j, **soc_kw)
    soc_n = ev_n["soc_deg"]
    bp_kw = {"search_start_deg": s0, "baseline_deg": soc_n}
    _, total_net, ca_n, _ = burn_points_deg(phi, hr.cumulative_net_hr_j, **bp_kw)
    _, total_gross, ca_g, _ = burn_points_deg(phi, hr.cumulative_gross_hr_j, **bp_kw)
    if cfg.fuel_burn:
        fb = fuel_burn_heat_release(
            phi, p_raw, geometry, speed_rpm=speed_rpm, charge=charge,
            intake_temperature_k=intake_temperature_k, config=cfg,
            motored_pressure_pa=motored_pressure_pa,
        )  # fmt: skip
        ev = combustion_events_deg(phi, fb.hrr_j_per_deg, fb.cumulative_j, **soc_kw)
        _, total, ca, _ = burn_points_deg(
            phi, fb.cumulative_j, search_start_deg=s0, baseline_deg=ev["soc_deg"]
        )
    else:
        ev, total = ev_n, total_net
        ca = ca_g if cfg.wall_heat is not None else ca_n
    soc = ev["soc_deg"]
    res = {
        "imep_net_bar": net,
        "imep_gross_bar": gross,
        "pmep_bar": gross - net,
        "pmax_bar": np.max(pw, axis=-1) / PA_PER_BAR,
        "pmax_deg": phw[np.argmax(pw, axis=-1)],
        "dpdphi_max_bar_per_deg": np.max(dpw, axis=-1) / PA_PER_BAR,
        "dpdphi_max_deg": phw[np.argmax(dpw, axis=-1)],
        "peak_hrr_j_per_deg": np.max(qn, axis=-1),
        "peak_hrr_deg": phw[np.argmax(qn, axis=-1)],
        "peak_hrr_unfiltered_j_per_deg": hr.peak_net_hrr_unfiltered_j_per_deg,
        "soc_deg": soc,
        "ca10_deg": ca[..., 0],
        "ca50_deg": ca[..., 1],
        "ca90_deg": ca[..., 2],
        "burn_duration_deg": ca[..., 2] - ca[..., 0],
        "total_hr_j": total,
        "total_gross_hr_j": total_gross,
        "soc_net_deg": soc_n,
        "ca10_net_deg": ca_n[..., 0],
        "ca50_net_deg": ca_n[..., 1],
        "ca90_net_deg": ca_n[..., 2],
        "burn_duration_net_deg": ca_n[..., 2] - ca_n[..., 0],
        "total_hr_net_j": total_net,
        **{k: ev[k] for k in ("soc_main_deg", "n_combustion_events", *EVENT_HEAT_COLUMNS)},
    }
    return {k: np.asarray(res[k], dtype=np.float64) for k in METRIC_COLUMNS}


@functools.lru_cache(maxsize=64)
def _grid_arrays(
    geometry: CylinderGeometry, phi0: float, h: float, n: int
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """V, dV/dphi, ln V, chamber area, V^-0.06, V^-0.55 on a uniform grid (cached: the same
    engine and grid serve every measurement of a campaign; internal, never handed out, so they
    stay writable and the kernel keeps a single compiled signature)."""
    phi = phi0 + h * np.arange(n)
    v = cylinder_volume_m3(geometry, phi)
    out = (
        v,
        cylinder_volume_derivative_m3_per_deg(geometry, phi),
        np.log(v),
        combustion_chamber_area_m2(geometry.bore_m, v),
        v**-0.06,
        v**-0.55,
    )
    return out


@functools.lru_cache(maxsize=64)
def _polytropic_shape(
    geometry: CylinderGeometry, phi0: float, h: float, n: int, i0: int, n_exp: float
) -> FloatArray:
    """(V_ivc / V)^n on the grid: the motored pressure per unit IVC pressure (cached)."""
    v = _grid_arrays(geometry, phi0, h, n)[0]
    return (v[i0] / v) ** n_exp


@functools.lru_cache(maxsize=64)
def _filter_sections(
    h: float, kind: Literal["butterworth", "none"], order: int, cutoff_per_deg: float
) -> tuple[FloatArray, FloatArray] | None:
    """The kernel's filter: the sections of :func:`pipelines.combustion.heat_release.lowpass_sos` and their
    steady state ``sosfilt_zi`` (None = no filter). Cached (internal, only read by the kernel):
    designing them takes about a millisecond, as long as filtering some fifty cycles."""
    cfg = HeatReleaseConfig(
        filter_kind=kind, filter_order=order, filter_cutoff_per_deg=cutoff_per_deg
    )
    sos = lowpass_sos(h, cfg)
    if sos is None:
        return None
    from scipy import (
        signal,
    )  # (as in pipelines.combustion.heat_release: only where a filter is made)

    return np.ascontiguousarray(sos), np.ascontiguousarray(signal.sosfilt_zi(sos))


def cycle_metrics(
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    geometry: CylinderGeometry,
    *,
    speed_rpm: float,
    intake_temperature_k: float = 303.15,
    config: HeatReleaseConfig | None = None,
    motored_pressure_pa: npt.ArrayLike | None = None,
    charge: ChargeProperties | None = None,
) -> dict[str, FloatArray]:
    """Every metric of :data:`METRIC_COLUMNS` for each cycle, by the fused numba kernel.

    Same definitions and numbers as :func:`cycle_metrics_reference` (a test holds them together):
    the kernel filters the closed window [IVC, EVO] plus :data:`KERNEL_SETTLING_PERIODS` cut-off
    periods either side (taken periodically from the same cycle) forward and backward with the
    same Butterworth sections, then, over the window of each cycle while it is in the cache,
    computes Eq. 17 (constant or Brunt gamma) and the wall heat (Woschni/Hohenberg) in vectorised
    loops, the cumulative heat release by a running sum, its first maximum and the minimum before
    it, pmax, max dp/dphi and the peak NHRR by vectorised reductions, and CA10/50/90 by a short
    search. ``pressure_pa``: ``(n,)`` or ``(cycles, n)``.
    ``motored_pressure_pa`` (n,) replaces the polytropic motored reference of Woschni's term.
    """
    cfg = config or HeatReleaseConfig()
    phi = np.asarray(crank_deg, dtype=np.float64)
    p_in = np.asarray(pressure_pa, dtype=np.float64)
    p2 = np.ascontiguousarray(np.atleast_2d(p_in))
    if p2.shape[-1] != phi.size:
        raise ValueError(f"pressure has {p2.shape[-1]} points per cycle, the grid {phi.size}")
    h = grid_step_deg(phi)
    full = abs(phi.size * h - CYCLE_DEG) < 1e-6 * CYCLE_DEG  # is_full_cycle, the grid checked once
    n = phi.size
    v, dv, lnv, area, v_m006, v_m055 = _grid_arrays(geometry, float(phi[0]), h, n)
    ig0, ig1 = window_indices(phi, -180.0, 180.0)
    i0, i1 = window_indices(phi, cfg.ivc_deg, cfg.evo_deg)
    sections = _filter_sections(h, cfg.filter_kind, cfg.filter_order, cfg.filter_cutoff_per_deg)
    if sections is None:
        pad, sos_arr, zi = 1, np.zeros((1, 6)), np.zeros((1, 2))
    else:
        pad = int(np.ceil(KERNEL_SETTLING_PERIODS / cfg.filter_cutoff_per_deg / h))
        sos_arr, zi = sections
    if i0 - pad < 0 or i1 + pad >= n:
        if not full or 2 * pad + (i1 - i0 + 1) > n:
            raise ValueError(
                "the closed window plus the filter's settling margin does not fit in the grid; "
                "give a full 720 deg cycle or widen the grid"
            )
    t_ivc = cfg.ivc_temperature_k if cfg.ivc_temperature_k is not None else intake_temperature_k
    sp = mean_piston_speed_m_per_s(geometry.stroke_m, speed_rpm)
    if motored_pressure_pa is None:
        p_mot_shape, scaled = _polytropic_shape(geometry, float(phi[0]), h, n, i0,
                                                cfg.motored_polytropic_n), True  # fmt: skip
    else:
        p_mot_shape = np.ascontiguousarray(np.asarray(motored_pressure_pa, dtype=np.float64))
        scaled = False
    # the wall heat of the fuel burn (Woschni when none is configured) or the configured one
    wall_model = cfg.fuel_burn_wall_heat if cfg.fuel_burn else cfg.wall_heat
    wall = {None: 0, "woschni": 1, "hohenberg": 2}[wall_model]
    chg = charge or default_charge()
    _, r_u, r_b = chg.kernel_arrays()
    fb_coef, dh_ref = chg.difference_arrays()
    s0 = int(np.searchsorted(phi, wrap_to_grid_deg(cfg.soc_search_start_deg, phi) - 1e-9)) - i0
    if wall == 1:  # Woschni: 3.26 B^-0.2 (1e-3 kPa/Pa)^0.8 w0^0.8 (see the kernel)
        wall_const = (
            cfg.wall_heat_scale * 3.26 * geometry.bore_m**-0.2 * 10.0**-2.4
            * (cfg.woschni_c1 * sp) ** 0.8
        )  # fmt: skip
    else:
        wall_const = cfg.wall_heat_scale * 130.0 * (sp + 1.4) ** 0.8
    arrays = KernelArrays(
        v=v,
        dv=dv,
        lnv=lnv,
        area=area,
        v_pow=v_m006,
        v_m055=v_m055,
        p_mot_shape=p_mot_shape,
        sos=sos_arr,
        zi=zi,
        fb_coef=fb_coef,
    )
    params = KernelParams(
        h=float(h),
        full=bool(full),
        ig0=int(ig0),
        ig1=int(ig1),
        i0=int(i0),
        i1=int(i1),
        pad=int(pad),
        do_filter=sections is not None,
        gamma_const=float(cfg.gamma),
        brunt=cfg.gamma_model == "brunt",
        wall=wall,
        p_mot_scaled=scaled,
        t_ivc=float(t_ivc),
        t_wall=float(cfg.wall_temperature_k),
        wall_const=float(wall_const),
        c1sp=float(cfg.woschni_c1 * sp),
        c2vd=float(cfg.woschni_c2 * geometry.displacement_m3),
        s_per_deg=1.0 / (6.0 * float(speed_rpm)),
        vd=float(geometry.displacement_m3),
        phi0=float(phi[0]),
        legacy_gross=cfg.wall_heat is not None,
        fuel_burn=bool(cfg.fuel_burn),
        dh_ref=float(dh_ref),
        r_u=float(r_u),
        r_b=float(r_b),
        burn_iterations=int(cfg.burn_iterations),
        soc_start=max(s0, 0),
        soc_fraction=float(cfg.soc_rate_threshold_fraction),
    )
    out = np.empty((p2.shape[0], _N_MET))
    metrics_kernel(p2, arrays, params, out)
    shape = p_in.shape[:-1]
    return {name: out[:, k].reshape(shape) for name, k in _COL.items()}


# ------------------------------------------------------------------------------------------------
# Per measurement: per cycle, mean cycle, statistics over the cycles
# ------------------------------------------------------------------------------------------------
def summarise_cycles(per_cycle: Mapping[str, npt.ArrayLike]) -> dict[str, float]:
    """Statistics over the cycles: ``<metric>_mean``/``_std`` (ddof 1) of every metric given,
    ``cov_imep_pct`` = 100 std/mean of the net IMEP, ``lnv_imep`` = min/mean of the net IMEP,
    ``n_cycles``."""
    out: dict[str, float] = {}
    imep = np.asarray(per_cycle["imep_net_bar"], dtype=np.float64)
    for name, values in per_cycle.items():
        x = np.asarray(values, dtype=np.float64)
        out[f"{name}_mean"] = float(np.mean(x))
        out[f"{name}_std"] = float(np.std(x, ddof=1)) if x.size > 1 else float("nan")
    mean = float(np.mean(imep))
    out["cov_imep_pct"] = 100.0 * out["imep_net_bar_std"] / abs(mean)
    out["lnv_imep"] = float(np.min(imep)) / mean
    out["n_cycles"] = float(imep.size)
    return out


@dataclass(frozen=True)
class CombustionAnalysis:
    """Metrics of one measurement: the mean cycle, every cycle, and the statistics over cycles."""

    mean_cycle: dict[str, float]
    per_cycle: pl.DataFrame
    statistics: dict[str, float]

    def summary_row(self) -> dict[str, float]:
        """One row for ``combustion_metrics``: the mean cycle's metrics plus COV, LNV, std."""
        row = dict(self.mean_cycle)
        row["cov_imep_pct"] = self.statistics["cov_imep_pct"]
        row["lnv_imep"] = self.statistics["lnv_imep"]
        row["imep_net_std_bar"] = self.statistics["imep_net_bar_std"]
        row["n_cycles"] = self.statistics["n_cycles"]
        return row


def analyse_cycles(
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    geometry: CylinderGeometry,
    *,
    speed_rpm: float,
    intake_temperature_k: float = 303.15,
    config: HeatReleaseConfig | None = None,
    motored_pressure_pa: npt.ArrayLike | None = None,
    charge: ChargeProperties | None = None,
) -> CombustionAnalysis:
    """Per-cycle metrics (``per_cycle`` has a ``cycle`` column, 1-based), the metrics of the
    ensemble-averaged cycle (the paper's analysis) and the statistics over the cycles."""
    p = np.atleast_2d(np.asarray(pressure_pa, dtype=np.float64))
    metrics = functools.partial(
        cycle_metrics,
        speed_rpm=speed_rpm,
        intake_temperature_k=intake_temperature_k,
        config=config,
        motored_pressure_pa=motored_pressure_pa,
        charge=charge,
    )
    per = metrics(crank_deg, p, geometry)
    mean = metrics(crank_deg, p.mean(axis=0), geometry)
    frame = pl.DataFrame({"cycle": np.arange(1, p.shape[0] + 1), **per})
    return CombustionAnalysis(
        mean_cycle={k: float(x) for k, x in mean.items()},
        per_cycle=frame,
        statistics=summarise_cycles(per),
    )


# ------------------------------------------------------------------------------------------------
# Brake side, energy closure and checks
# ------------------------------------------------------------------------------------------------
def bmep_bar(torque_nm: npt.ArrayLike, total_displacement_m3: float) -> FloatArray:
    """Brake mean effective pressure of a four-stroke engine, BMEP = 4 pi T / V_d,total [bar]
    (Heywood Eq. 2.21)."""
    return (
        4.0 * np.pi * np.asarray(torque_nm, dtype=np.float64) / total_displacement_m3 / PA_PER_BAR
    )


def fmep_bar(
    imep_net_bar: npt.ArrayLike, torque_nm: npt.ArrayLike, total_displacement_m3: float
) -> FloatArray:
    """Friction mean effective pressure FMEP = IMEP_net - BMEP [bar] (Heywood §13.1; includes
    the accessories driven by the engine)."""
    return np.asarray(imep_net_bar, dtype=np.float64) - bmep_bar(torque_nm, total_displacement_m3)


def fuel_energy_per_cycle_j(
    mass_flows_g_per_s: Mapping[str, float],
    lhv_j_per_kg: Mapping[str, float],
    speed_rpm: float,
    cylinders: int,
) -> float:
    """Fuel energy supplied to one cylinder per cycle [J]: sum_f m_dot_f LHV_f / (n_cyl N / 120).

    Four-stroke: each cylinder completes N/120 cycles per second at N rpm.
    """
    missing = set(mass_flows_g_per_s) - set(lhv_j_per_kg)
    if missing:
        raise KeyError(f"no LHV for fuel(s) {sorted(missing)}")
    power_w = sum(m * 1e-3 * lhv_j_per_kg[f] for f, m in mass_flows_g_per_s.items())
    return power_w / (cylinders * speed_rpm / 120.0)


def apparent_combustion_efficiency(
    heat_released_j_per_cycle: npt.ArrayLike, fuel_energy_j_per_cycle: float
) -> FloatArray:
    """Heat released per cycle over fuel energy per cycle (energy closure; 0..1 when plausible).

    With the net heat release this is an *apparent* efficiency (wall loss not included), lower
    than the true combustion efficiency; with the gross heat release it approaches it.
    """
    return np.asarray(heat_released_j_per_cycle, dtype=np.float64) / fuel_energy_j_per_cycle


def fuel_energy_closure(
    heat_released_j_per_cycle: float,
    diesel_g_per_s: float,
    speed_rpm: float,
    cylinders: int,
    *,
    gas: FuelProperties | None = None,
    gas_g_per_s: float | None = None,
) -> dict[str, float]:
    """Energy closure of one fired measurement: the fuel energy the scales supplied to one cylinder
    per cycle and the share of it the analysis found released,

        E_fuel = (m_dot_diesel LHV_diesel + m_dot_gas LHV_gas) / (n_cyl N / 120)   [J]
        eta_app = 100 Q / E_fuel                                                    [%]

    (:func:`fuel_energy_per_cycle_j`, :func:`apparent_combustion_efficiency`), Q the heat released
    per cycle (``total_hr_j``, net: an *apparent* efficiency, below the true one by the wall loss).
    LHV_diesel is :data:`pipelines.core.fuels.DIESEL`'s (Table 6), LHV_gas that of the
    campaign's resolved ``gas`` (:func:`pipelines.core.fuels.fuel_properties`);
    ``gas_g_per_s`` counts only with a ``gas`` (diesel alone otherwise).

    Returns ``fuel_energy_per_cycle_j`` and ``apparent_combustion_efficiency_pct`` (of the heat
    given: with the net heat, the ``combustion_metrics`` column ``net_heat_fraction_pct``; that
    table's ``apparent_combustion_efficiency_pct`` is the fuel burn's,
    :mod:`pipelines.measurement.energy_balance`).
    """
    lhv = {"diesel": DIESEL.lhv_j_per_kg}
    if gas is not None:
        lhv["gas"] = gas.lhv_j_per_kg
    flows = {"diesel": float(diesel_g_per_s)}
    if gas is not None:
        flows["gas"] = float(gas_g_per_s)  # type: ignore[arg-type]
    energy = fuel_energy_per_cycle_j(flows, lhv, speed_rpm, cylinders)
    return {
        "fuel_energy_per_cycle_j": energy,
        "apparent_combustion_efficiency_pct": 100.0
        * float(apparent_combustion_efficiency(heat_released_j_per_cycle, energy)),
    }


def check_burn_order(
    ca10_deg: npt.ArrayLike, ca50_deg: npt.ArrayLike, ca90_deg: npt.ArrayLike
) -> npt.NDArray[np.bool_]:
    """True where CA10 < CA50 < CA90 (and all are finite)."""
    a, b, c = (np.asarray(x, dtype=np.float64) for x in (ca10_deg, ca50_deg, ca90_deg))
    return np.isfinite(a) & np.isfinite(b) & np.isfinite(c) & (a < b) & (b < c)


def check_fmep_plausible(
    fmep: npt.ArrayLike, low_bar: float = 0.3, high_bar: float = 3.5
) -> npt.NDArray[np.bool_]:
    """True where FMEP lies in a plausible range (default 0.3-3.5 bar: Heywood Fig. 13-4 and
    §13.5 give about 1-2.5 bar for automotive diesels at 1000-4000 rpm, more for small
    single-cylinder engines at light load); IMEP > BMEP is the lower bound's first meaning."""
    f = np.asarray(fmep, dtype=np.float64)
    return np.isfinite(f) & (f > low_bar) & (f < high_bar)


def check_motored_heat_release(
    total_net_hr_j: float,
    total_gross_hr_j: float,
    reference_work_j: float,
    rel_tol: float = 0.05,
) -> bool:
    """A motored cycle releases no heat: the net heat "released" (max - min of the cumulative,
    which on a motored cycle measures noise and wall loss) and the gross value must be small
    against the compression work of the cycle ``reference_work_j`` (e.g. the integral of p dV
    over compression), within ``rel_tol``."""
    return bool(
        abs(total_net_hr_j) < rel_tol * reference_work_j
        and abs(total_gross_hr_j) < rel_tol * reference_work_j
    )
