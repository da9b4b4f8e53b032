"""Cycles of a decoded capture: splitting into 720 degree cycles, resampling to the uniform grid,
flags, pegging and the mean over the valid cycles (docs/method.md §5).

- Cycle splitting: firing TDC is told from gas-exchange TDC by the pressure near the two candidate
  TDCs (:func:`_firing_parity`); every complete 720 degree cycle from firing TDC - 360 is kept
  (:func:`_complete_cycle_starts`), and a cycle holding an encoder fault is flagged
  (:func:`_flag_cycles`).
- Resampling (:func:`resample_cycles`): the edge map is inverted (grid angle -> fractional sample
  position -> linear interpolation of pressure), which is the same piecewise-linear angle(t) map
  as :func:`pipelines.bench.encoder.sample_crank_angle_deg` evaluated where it is needed, at
  O(grid points) instead of O(samples).
- Pegging (:func:`peg_offsets_bar`): to the intake manifold pressure near intake BDC (default), or
  the polytropic two-point method (p V^n constant on compression, n = 1.37).
- Drift compensation (:func:`peg_drift_bar_per_cycle`, :func:`drift_ramp_bar`): the pegging
  offsets' trend along the capture is the sensor's zero drift; within each cycle it is taken out
  as a ramp through the pegging angle, not only its level once per cycle.
"""

from __future__ import annotations

import numba
import numpy as np
import numpy.typing as npt

from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.encoder import EncoderDecode
from pipelines.bench.rules import fail
from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


# ----------------------------------------------------------------------------- sampling rate


def required_sampling_rate_hz(speed_rpm: npt.ArrayLike, deg_per_sample: float) -> FloatArray:
    """Sampling rate that gives one sample every ``deg_per_sample`` at ``speed_rpm``.

    f = 6 N / dtheta (N in rpm, 6 N = crank degrees per second). Table 4 of the paper samples at
    about 0.11 deg per sample (e.g. 1315 rpm -> 72 kHz).
    """
    return 6.0 * np.asarray(speed_rpm, dtype=np.float64) / deg_per_sample


def _check_rate(
    source: str, decode: EncoderDecode, sample_interval_s: float, config: CrankAngleConfig
) -> dict[str, float]:
    rev_pos = np.interp(
        360.0 * np.arange(decode.n_revolutions + 1), decode.edge_angle_deg, decode.edge_pos
    )
    samples_per_rev = np.diff(rev_pos)
    deg_per_sample_max = float(360.0 / samples_per_rev.min())
    speed_rpm = float(60.0 / (samples_per_rev.mean() * sample_interval_s))
    limit = config.deg_per_sample_limit
    if deg_per_sample_max > limit:
        need = deg_per_sample_max / limit / sample_interval_s
        raise fail(
            source,
            "sampling-rate-too-low",
            f"{deg_per_sample_max:.4f} deg per sample at the fastest revolution exceeds "
            f"{limit:g} deg for a {config.resolution_deg:g} deg grid; sample at >= {need:.0f} Hz "
            "or choose a coarser resolution",
        )
    return {"speed_rpm_measured": speed_rpm, "deg_per_sample_max": deg_per_sample_max}


# ----------------------------------------------------------------------------- resampling


@numba.njit(cache=True, nogil=True)
def _resample_kernel(pressure, edge_angle, edge_pos, starts, grid, out):  # pragma: no cover
    """out[c, g] = pressure at unwrapped angle starts[c] + grid[g]: the edge interval by a merge
    walk (binary search only when the targets step back), fractional sample position linear
    between the two edges, pressure linear between the two neighbouring samples."""
    n_e = edge_angle.size
    n_p = pressure.size
    j = 0
    for c in range(starts.size):
        for g in range(grid.size):
            a = starts[c] + grid[g]
            if a < edge_angle[j]:
                j = max(np.searchsorted(edge_angle, a, side="right") - 1, 0)
            while j < n_e - 2 and edge_angle[j + 1] <= a:
                j += 1
            s = edge_pos[j] + (a - edge_angle[j]) * (edge_pos[j + 1] - edge_pos[j]) / (
                edge_angle[j + 1] - edge_angle[j]
            )
            i0 = int(s)
            if i0 < 0:
                i0 = 0
            elif i0 > n_p - 2:
                i0 = n_p - 2
            f = s - i0
            p0 = np.float64(pressure[i0])
            out[c, g] = p0 + f * (np.float64(pressure[i0 + 1]) - p0)


@numba.njit(cache=True, nogil=True)
def _mean_std_kernel(cycles, valid, mean, std):  # pragma: no cover - jitted
    """Mean and sample standard deviation (ddof 1) per column over the valid rows, two passes,
    no temporary of the matrix size."""
    n, m = cycles.shape
    cnt = 0
    mean[:] = 0.0
    std[:] = 0.0
    for i in range(n):
        if valid[i]:
            cnt += 1
            for k in range(m):
                mean[k] += cycles[i, k]
    if cnt == 0:
        return
    for k in range(m):
        mean[k] /= cnt
    if cnt < 2:
        return
    for i in range(n):
        if valid[i]:
            for k in range(m):
                d = cycles[i, k] - mean[k]
                std[k] += d * d
    for k in range(m):
        std[k] = np.sqrt(std[k] / (cnt - 1))


def resample_cycles(
    pressure: np.ndarray, decode: EncoderDecode, starts_deg: FloatArray, grid_deg: FloatArray
) -> FloatArray:
    """[n_cycles, n_grid] pressure at unwrapped angles ``starts_deg[c] + grid_deg``."""
    out = np.empty((starts_deg.size, grid_deg.size), dtype=np.float64)
    _resample_kernel(
        np.ascontiguousarray(pressure),
        decode.edge_angle_deg,
        decode.edge_pos,
        np.ascontiguousarray(starts_deg, dtype=np.float64),
        np.ascontiguousarray(grid_deg, dtype=np.float64),
        out,
    )
    return out


def _pressure_at_angles(
    pressure: np.ndarray, decode: EncoderDecode, angles_deg: np.ndarray
) -> FloatArray:
    """Pressure at arbitrary unwrapped angles (any shape), as :func:`resample_cycles`."""
    flat = np.ascontiguousarray(angles_deg, dtype=np.float64).ravel()
    return resample_cycles(pressure, decode, flat, np.zeros(1)).reshape(np.shape(angles_deg))


# ----------------------------------------------------------------------------- pegging


def peg_offsets_bar(
    crank_deg: FloatArray,
    cycles_bar: FloatArray,
    intake_manifold_pressure_bar: float,
    geometry: CylinderGeometry,
    config: CrankAngleConfig,
) -> FloatArray:
    """Offset to add to each cycle so that its pressure is absolute.

    - "manifold": p(intake BDC window) = intake manifold pressure (docs/method.md §5).
    - "polytropic": two-point method, (p1 + d) V1^n = (p2 + d) V2^n on compression, i.e.
      d = (p2 - r p1)/(r - 1) with r = (V1/V2)^n (Randolph, SAE 900170; docs/method.md §5).
    """
    if config.pegging == "manifold":
        lo, hi = config.peg_window_deg
        sel = (crank_deg >= lo) & (crank_deg <= hi)
        return intake_manifold_pressure_bar - cycles_bar[:, sel].mean(axis=1)
    (a1, a2), w = config.polytropic_points_deg, config.polytropic_half_width_deg
    p1 = cycles_bar[:, np.abs(crank_deg - a1) <= w].mean(axis=1)
    p2 = cycles_bar[:, np.abs(crank_deg - a2) <= w].mean(axis=1)
    v1, v2 = cylinder_volume_m3(geometry, [a1, a2])
    r = (v1 / v2) ** config.polytropic_exponent
    return (p2 - r * p1) / (r - 1.0)


def peg_reference_deg(config: CrankAngleConfig) -> float:
    """The cycle angle at which a pegging offset sets the level: the middle of the manifold
    window, or the middle of the two-point method's two angles."""
    lo, hi = config.peg_window_deg if config.pegging == "manifold" else config.polytropic_points_deg
    return 0.5 * (lo + hi)


def peg_drift_bar_per_cycle(offsets_bar: FloatArray, valid: BoolArray) -> float:
    """Least-squares slope of the per-cycle pegging offsets against the cycle's index over the
    valid cycles [bar per cycle]: minus the sensor zero's drift per 720 deg.

    Consecutive complete cycles are 720 deg apart (:func:`_complete_cycle_starts`), so the index
    is time in cycles. A charge amplifier's drift is close to linear over a capture of seconds
    (its input leakage and the insulation's drive a constant current into the range capacitor:
    Randolph, SAE 900171; Brunt and Pond, SAE 970036, on pegging and drift): the trend of the
    offsets is its rate, while a cycle's own offset also carries that cycle's scatter (noise,
    the intake's pulsation), which a trend over every valid cycle averages down. 0 with fewer
    than three valid cycles (no trend to tell from scatter)."""
    index = np.flatnonzero(valid)
    if index.size < 3:
        return 0.0
    slope, _ = np.polyfit(index.astype(np.float64), offsets_bar[index], 1)
    return float(slope)


def drift_ramp_bar(
    crank_deg: FloatArray, reference_deg: float, drift_bar_per_cycle: float
) -> FloatArray:
    """The drift's part within a cycle, added after the cycle's pegging offset [bar]:
    slope (phi - phi_ref) / 720, zero at the pegging angle phi_ref (so the pegged level there is
    unchanged), linear drift compensation between consecutive cycles' pegging points."""
    return drift_bar_per_cycle * (np.asarray(crank_deg, dtype=np.float64) - reference_deg) / 720.0


# ----------------------------------------------------------------------------- cycles


def _flag_cycles(
    starts_deg: FloatArray, decode: EncoderDecode
) -> tuple[BoolArray, tuple[str, ...]]:
    valid = np.ones(starts_deg.size, dtype=bool)
    reasons = [""] * starts_deg.size
    for (lo, hi), why in zip(decode.bad_ranges_deg, decode.bad_reasons, strict=True):
        hit = np.flatnonzero((starts_deg <= hi) & (starts_deg + 720.0 > lo))
        for c in hit:
            valid[c] = False
            reasons[c] = why if not reasons[c] else f"{reasons[c]}; {why}"
    return valid, tuple(reasons)


def _firing_parity(
    pressure: np.ndarray, decode: EncoderDecode, tdc_deg: float, window_deg: float
) -> int:
    """0 or 1: which revolutions hold firing TDC (the higher pressure around TDC)."""
    k = np.arange(-2, decode.n_revolutions + 3)
    cand = 360.0 * k + tdc_deg
    cand = cand[
        (cand - window_deg >= decode.edge_angle_deg[0])
        & (cand + window_deg <= decode.end_angle_deg)
    ]
    k = np.rint((cand - tdc_deg) / 360.0).astype(np.int64)
    offs = np.linspace(-window_deg, window_deg, 41)
    p = _pressure_at_angles(pressure, decode, cand[:, None] + offs[None, :]).mean(axis=1)
    even, odd = p[k % 2 == 0], p[k % 2 == 1]
    if even.size == 0 or odd.size == 0:
        return 0
    return 0 if float(np.median(even)) >= float(np.median(odd)) else 1


def _complete_cycle_starts(decode: EncoderDecode, tdc_deg: float, parity: int) -> FloatArray:
    """Unwrapped start angles (firing TDC - 360) of every complete 720 degree cycle."""
    k = np.arange(parity - 2, decode.n_revolutions + 3, 2)
    starts = 360.0 * k + tdc_deg - 360.0
    return starts[(starts >= decode.edge_angle_deg[0]) & (starts + 720.0 <= decode.end_angle_deg)]
