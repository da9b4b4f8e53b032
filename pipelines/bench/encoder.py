"""Encoder decoding: from the TTL channels A (pulses) and Z (index) to an unwrapped crank angle for
every A edge and for every sample (docs/method.md §5).

1. :func:`encoder_edge_positions`: rising edges of a TTL channel with sub-sample timing, the
   threshold crossing linearly interpolated between the two samples that straddle it.
2. :func:`decode_encoder`: index pulses (channel Z) split the A edges into revolutions; each gap
   between index pulses must hold ``pulses_per_rev`` edges. A gap that does not is flagged; the
   faulty interval is located from the edge timing (an interval about twice or half the mean of its
   revolution), edges before it are counted forward from the preceding index pulse and edges after
   it backward from the following one, so nothing downstream is shifted. Every A edge gets an
   unwrapped crank angle (0 = first index pulse).
3. :func:`sample_crank_angle_deg`: an angle for every sample by linear interpolation between the
   edges (never from an assumed constant speed; the crank speed ripples with firing).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import numpy.typing as npt

from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.rules import fail

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class EncoderDecode:
    """Decoded encoder: every A edge with its sample position and unwrapped crank angle."""

    edge_pos: FloatArray
    """Fractional sample index of every A edge."""
    edge_angle_deg: FloatArray
    """Unwrapped crank angle of each edge; 0 = the first index pulse (edges before it are
    negative); strictly increasing."""
    n_revolutions: int
    """Whole revolutions between the first and the last index pulse."""
    bad_ranges_deg: FloatArray
    """[k, 2] unwrapped angle ranges with a missing or extra pulse (excluded from cycles)."""
    bad_reasons: tuple[str, ...]
    pulses_per_rev: int
    index_phase_pulses: float
    """Fraction of an A period from the A edge before each index pulse to the index pulse."""

    @property
    def end_angle_deg(self) -> float:
        return float(self.edge_angle_deg[-1])


# ----------------------------------------------------------------------------- edges


@numba.njit(cache=True, nogil=True)
def _rising_edges_kernel(x, lo, mid, hi, out):  # pragma: no cover - jitted
    """Schmitt trigger: a rising edge when the signal reaches ``hi`` after having been below
    ``lo``; its position is the last crossing of ``mid`` before that, interpolated linearly.
    Fills ``out`` (size >= number of edges: at most one per two samples); returns the count."""
    n = 0
    high = x[0] >= mid
    below = -1  # last sample under mid
    for i in range(x.size):
        v = x[i]
        if v < mid:
            below = i
        if high:
            if v < lo:
                high = False
        elif v >= hi:
            high = True
            if below >= 0:
                x0 = np.float64(x[below])
                out[n] = below + (mid - x0) / (np.float64(x[below + 1]) - x0)
                n += 1
    return n


def encoder_edge_positions(
    signal: npt.ArrayLike, threshold: float, hysteresis: float = 0.0
) -> FloatArray:
    """Rising threshold crossings as fractional sample indices.

    Edge between samples i and i+1 with x_i < thr <= x_(i+1) at i + (thr - x_i)/(x_(i+1) - x_i):
    linear interpolation of the crossing, sub-sample timing. With ``hysteresis`` h > 0 an edge
    counts only once the signal has gone below thr - h and then reached thr + h (a Schmitt
    trigger: noise on a slow edge does not make extra pulses). One pass of a compiled loop into a
    buffer of half the signal's length (4 bytes per sample), trimmed to the edges found.
    """
    x = np.ascontiguousarray(signal)
    if x.size < 2:
        return np.empty(0, dtype=np.float64)
    thr, h = float(threshold), abs(float(hysteresis))
    buf = np.empty(x.size // 2 + 1, dtype=np.float64)
    n = _rising_edges_kernel(x, thr - h, thr, thr + h, buf)
    return buf[:n].copy()


def _edges(x: np.ndarray, cfg: CrankAngleConfig) -> FloatArray:
    lo, hi = float(x.min()), float(x.max())
    thr = cfg.encoder_threshold_v if cfg.encoder_threshold_v is not None else 0.5 * (lo + hi)
    return encoder_edge_positions(x, thr, cfg.encoder_hysteresis_fraction * (hi - lo))


# ----------------------------------------------------------------------------- revolutions


@dataclass(frozen=True)
class _Revolutions:
    """The index pulses in A-edge units and the revolutions between consecutive ones."""

    base: IntArray
    """A-edge number of each kept index pulse (rounded after removing the phase)."""
    phase: float
    """Fraction of an A period from the A edge before each index pulse to the index pulse."""
    diff: IntArray
    """A edges counted between consecutive index pulses (one per gap)."""
    revs: IntArray
    """Whole revolutions each gap stands for (>= 1; more than one where index pulses are lost)."""
    bad_gap: BoolArray
    """Gaps whose count is not ``revs * pulses_per_rev``."""
    k_start: IntArray
    """Revolution number at each index pulse (0 at the first)."""


def _index_pulses(
    a_pos: FloatArray, z_pos: FloatArray, ppr: int, source: str
) -> tuple[IntArray, float]:
    """(A-edge number of every distinct index pulse inside the A edges, index phase): the index
    pulses in A-edge units, their common phase as the circular mean of their fractional parts,
    and spurious index pulses (closer than half a revolution to the one before) dropped."""
    z_pos = z_pos[(z_pos > a_pos[0]) & (z_pos < a_pos[-1])]
    if z_pos.size < 2:
        raise fail(
            source,
            "missing-index-pulse",
            f"{z_pos.size} index pulses on encoder_z inside the A edges; at least 2 needed",
        )
    count = np.arange(a_pos.size, dtype=np.float64)
    zc = np.interp(z_pos, a_pos, count)  # index pulses in A-edge units
    frac = zc - np.floor(zc)
    phase = float(np.angle(np.mean(np.exp(2j * np.pi * frac))) / (2 * np.pi)) % 1.0
    base = np.rint(zc - phase).astype(np.int64)
    # drop spurious index pulses (closer than half a revolution to the previous kept one)
    keep = [0]
    for j in range(1, base.size):
        if base[j] - base[keep[-1]] >= ppr // 2:
            keep.append(j)
    base = base[keep]
    if base.size < 2:
        raise fail(source, "missing-index-pulse", "fewer than 2 distinct index pulses")
    return base, phase


def _revolutions(base: IntArray, phase: float, ppr: int, source: str) -> _Revolutions:
    """The revolutions between the index pulses; refuses an encoder whose pulse count per
    revolution is not ``ppr`` in most revolutions (``encoder-pulse-count``)."""
    diff = np.diff(base)
    median = float(np.median(diff))
    if median != ppr:
        raise fail(
            source,
            "encoder-pulse-count",
            f"encoder gives {median:g} A pulses per index revolution, campaign.toml says "
            f"pulses_per_rev = {ppr}; fix [encoder] or the encoder wiring",
        )
    revs = np.maximum(np.rint(diff / ppr).astype(np.int64), 1)
    bad_gap = diff != revs * ppr
    if np.count_nonzero(bad_gap) > 0.5 * diff.size:
        raise fail(
            source,
            "encoder-pulse-count",
            f"{np.count_nonzero(bad_gap)} of {diff.size} revolutions do not hold {ppr} pulses",
        )
    k_start = np.concatenate(([0], np.cumsum(revs)))  # revolution number at each index pulse
    return _Revolutions(base, phase, diff, revs, bad_gap, k_start)


def _counted_angles(
    n_edges: int, rev: _Revolutions, ppr: int
) -> tuple[IntArray, FloatArray, FloatArray]:
    """(gap of every A edge, its angle counted forward from the index pulse before it, counted
    backward from the index pulse after it); edges before the first / after the last index pulse
    belong to the first / last gap."""
    dpp = 360.0 / ppr
    base, phase, k_start = rev.base, rev.phase, rev.k_start
    i = np.arange(n_edges)
    gap = np.clip(np.searchsorted(base, i, side="right") - 1, 0, rev.diff.size - 1)
    fwd = 360.0 * k_start[gap] + (i - base[gap] - phase) * dpp
    bwd = 360.0 * k_start[gap + 1] + (i - base[gap + 1] - phase) * dpp
    return gap, fwd, bwd


# ----------------------------------------------------------------------------- faults


def _odd_intervals(
    a_pos: FloatArray, rev: _Revolutions, gap: IntArray, ppr: int, tol: float
) -> tuple[IntArray, FloatArray]:
    """(intervals j, between edges j and j+1, outside (1 -/+ tol) x the mean interval of their
    revolution; that mean interval per gap, in samples)."""
    base = rev.base
    span = a_pos[base[1:]] - a_pos[base[:-1]]
    mean_interval = span / (rev.revs * ppr)
    d = np.diff(a_pos)
    ref = mean_interval[gap[:-1]]
    odd = (d > (1.0 + tol) * ref) | (d < (1.0 - tol) * ref)
    return np.flatnonzero(odd), mean_interval


def _flag_outer_faults(
    angle: FloatArray,
    odd_idx: IntArray,
    first: int,
    last: int,
    bad_ranges: list[tuple[float, float]],
    reasons: list[str],
) -> None:
    """Odd intervals before the first / after the last index pulse: they cannot be re-anchored,
    so everything from the start to the fault / from the fault to the end is suspect."""
    lead, trail = odd_idx[odd_idx < first], odd_idx[odd_idx >= last]
    if lead.size:
        bad_ranges.append((float(angle[0]), float(angle[int(lead[-1]) + 1])))
        reasons.append("odd encoder interval before the first index pulse")
    if trail.size:
        bad_ranges.append((float(angle[int(trail[0])]), float(angle[-1])))
        reasons.append("odd encoder interval after the last index pulse")


def _flag_gap_faults(
    angle: FloatArray,
    fwd: FloatArray,
    bwd: FloatArray,
    odd_idx: IntArray,
    gap: IntArray,
    rev: _Revolutions,
    ppr: int,
    bad_ranges: list[tuple[float, float]],
    reasons: list[str],
) -> None:
    """Revolutions with a wrong pulse count or an odd interval between two index pulses: the
    edges after a located fault are re-anchored (counted backward from the next index pulse) and
    the fault's stretch bridged linearly; a wrong count not located by the timing makes the
    whole revolution suspect (its angles spread linearly between the two index pulses)."""
    base, diff, revs, bad_gap, k_start = rev.base, rev.diff, rev.revs, rev.bad_gap, rev.k_start
    first, last = int(base[0]), int(base[-1])
    inner = odd_idx[(odd_idx >= first) & (odd_idx < last)]
    for g in np.unique(np.concatenate((np.flatnonzero(bad_gap), gap[inner]))):
        lo_i, hi_i = int(base[g]), int(base[g + 1])
        in_gap = inner[(inner >= lo_i) & (inner < hi_i)]
        n_diff = int(diff[g] - revs[g] * ppr)
        what = "missing pulse" if n_diff < 0 else ("extra pulse" if n_diff > 0 else "odd interval")
        if in_gap.size:
            e0, e1 = int(in_gap[0]), int(in_gap[-1]) + 1
            if n_diff > 0 and e1 - e0 <= n_diff:  # an extra edge next to the odd interval(s)
                e0 = max(lo_i, e1 - n_diff - 1)
            if bad_gap[g]:
                angle[e1 : hi_i + 1] = bwd[e1 : hi_i + 1]
                if e1 - e0 > 1:
                    angle[e0 : e1 + 1] = np.linspace(angle[e0], angle[e1], e1 - e0 + 1)
            bad_ranges.append((float(angle[e0]), float(angle[e1])))
        else:  # count is wrong but the interval is not located: the whole revolution is suspect
            angle[lo_i : hi_i + 1] = np.linspace(fwd[lo_i], bwd[hi_i], hi_i - lo_i + 1)
            bad_ranges.append((float(angle[lo_i]), float(angle[hi_i])))
        reasons.append(f"{what} ({abs(n_diff) or 'timing'}) in revolution {int(k_start[g])}")


def _bridge_non_increasing(
    angle: FloatArray, source: str, bad_ranges: list[tuple[float, float]], reasons: list[str]
) -> None:
    """Several faults in one revolution can leave the edge angles non-increasing: bridge that
    stretch linearly and leave it out (the angle map must be monotonic)."""
    viol = np.flatnonzero(np.diff(angle) <= 0.0)
    if viol.size:
        lo, hi = max(int(viol[0]) - 1, 0), int(viol[-1]) + 1
        while hi < angle.size - 1 and angle[hi] <= angle[lo]:
            hi += 1
        if not angle[hi] > angle[lo]:
            raise fail(source, "encoder-pulse-count", "encoder angles do not increase")
        angle[lo : hi + 1] = np.linspace(angle[lo], angle[hi], hi - lo + 1)
        bad_ranges.append((float(angle[lo]), float(angle[hi])))
        reasons.append("encoder angles not increasing (several faults)")


# ----------------------------------------------------------------------------- decode


def decode_encoder(
    encoder_a: npt.ArrayLike,
    encoder_z: npt.ArrayLike,
    pulses_per_rev: int,
    *,
    source: str = "<capture>",
    config: CrankAngleConfig | None = None,
) -> EncoderDecode:
    """Decode A/Z encoder channels into edge positions and unwrapped crank angles.

    Refuses (BenchDataError) a capture with fewer than two index pulses (``missing-index-pulse``),
    a pulse count per revolution that differs from ``pulses_per_rev`` in most revolutions
    (``encoder-pulse-count``: a wrong encoder or a wrong campaign.toml), or too few samples per
    encoder period (``sampling-rate-too-low``). Individual revolutions with a missing or extra pulse
    are kept as ``bad_ranges_deg`` so that only the cycles holding them are left out.

    Steps: edges of both channels, the index pulses and the revolutions between them, every A edge
    counted from the index pulse before it (after the last one: backward from it), faults located
    and re-anchored, non-increasing stretches bridged, the sampling rate checked.
    """
    if config is None:  # imported here: crank_angle (which defines the config) imports this module
        config = CrankAngleConfig()
    a_pos = _edges(np.asarray(encoder_a), config)
    z_pos = _edges(np.asarray(encoder_z), config)
    ppr = int(pulses_per_rev)
    if a_pos.size < 2 * ppr:
        raise fail(
            source,
            "encoder-pulse-count",
            f"only {a_pos.size} encoder A edges; fewer than two revolutions of {ppr} pulses",
        )
    base, phase = _index_pulses(a_pos, z_pos, ppr, source)
    rev = _revolutions(base, phase, ppr, source)
    gap, fwd, bwd = _counted_angles(a_pos.size, rev, ppr)
    first, last = int(base[0]), int(base[-1])
    angle = fwd.copy()
    angle[last:] = bwd[last:]
    odd_idx, mean_interval = _odd_intervals(a_pos, rev, gap, ppr, config.pulse_interval_tolerance)
    bad_ranges: list[tuple[float, float]] = []
    reasons: list[str] = []
    _flag_outer_faults(angle, odd_idx, first, last, bad_ranges, reasons)
    _flag_gap_faults(angle, fwd, bwd, odd_idx, gap, rev, ppr, bad_ranges, reasons)
    _bridge_non_increasing(angle, source, bad_ranges, reasons)
    samples_per_pulse = float(mean_interval.min())
    if samples_per_pulse < config.min_samples_per_pulse:
        raise fail(
            source,
            "sampling-rate-too-low",
            f"{samples_per_pulse:.2f} samples per encoder period at the fastest revolution; at "
            f"least {config.min_samples_per_pulse} needed to see every edge",
        )
    return EncoderDecode(
        edge_pos=a_pos,
        edge_angle_deg=angle,
        n_revolutions=int(rev.k_start[-1]),
        bad_ranges_deg=np.asarray(bad_ranges, dtype=np.float64).reshape(-1, 2),
        bad_reasons=tuple(reasons),
        pulses_per_rev=ppr,
        index_phase_pulses=phase,
    )


def sample_crank_angle_deg(decode: EncoderDecode, n_samples: int) -> FloatArray:
    """Unwrapped crank angle of every sample, linear between the encoder edges (NaN outside the
    first..last edge)."""
    s = np.arange(n_samples, dtype=np.float64)
    return np.interp(s, decode.edge_pos, decode.edge_angle_deg, left=np.nan, right=np.nan)
