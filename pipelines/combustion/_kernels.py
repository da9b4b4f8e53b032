"""The numba kernels of :func:`pipelines.combustion.metrics.cycle_metrics` (private: the public
functions and their definitions are in :mod:`pipelines.combustion.metrics`, docs/method.md §6).

One call of :func:`_metrics_kernel` analyses every cycle of a measurement: blocks of
:data:`LANES` cycles are filtered together, forward and backward (:func:`_sosfiltfilt_lanes`),
then :func:`_one_cycle` computes, over the closed window of each cycle while it is in the cache,
IMEP, Eq. 17 (constant or Brunt gamma), the wall heat (Woschni/Hohenberg), the cumulative heat
release (:func:`_cumulative_trapezoid`), its first maximum and the minimum before it (searched
from ``soc_start``), pmax, max dp/dphi and the peak rate (:func:`_first_argmax` and kin,
vectorised by LLVM through ``llvm.maxnum``/``llvm.minnum``), CA10/50/90 (:func:`_burn_angles`)
of the net analysis and, with ``fuel_burn``, of the fuel burn (the first law with the charge's
NASA caloric data, :func:`pipelines.combustion.heat_release.fuel_burn_rate_j_per_deg`, iterated
``burn_iterations`` times on the burned fraction), into one row of the output per cycle (the
columns of :data:`pipelines.combustion.metrics.METRIC_COLUMNS`). SOC is the rate threshold of
:func:`_soc_rate_threshold` (issue 14), the cumulative minimum the baseline of the burn angles.

Issue 14, speed of the composition-aware analysis against the constant-gamma kernel (interleaved
runs of ``benchmarks/bench_heat_release.py``'s 150-cycle set, both paths in the same process,
2026-12-22, load 5-7.5 on the 2 shared cores): 5.1-5.6x before, 3.7-4.0x after three changes
that keep the results to 5e-13 relative: pass 0 of the fuel burn (x = 0, dx/dphi = 0) evaluates
only the unburned charge's c_v (no division, no burned-gas or u polynomials) fused with the
pass-invariant sums; later passes reuse pass 0's rate before the baseline of the pass before
(x and dx/dphi are zero there) and compute only the rest; the burned-fraction clip and the
wall-heat clamps use ``llvm.maxnum``/``llvm.minnum`` (numba's ``min``/``max`` kept the clip loop
scalar: 12.4 -> 6.6 us per cycle for pass 1); and :data:`LANES` 16 instead of 32 (the filtered
block, 16 x 3,000 samples, stays in L2 beside the cycle's sweeps; the filter itself runs as fast).

:func:`_one_cycle` (about 180 lines) and :func:`_metrics_kernel` (about 80) stay whole: each sweep
is a loop of its own, written so that LLVM vectorises it, over window slices and per-cycle
constants that the sweeps share. With them whole the kernel runs 63,400 cycles/s/core with
constant gamma and 12,250 with the full analysis (Brunt gamma, Woschni, filter):
``benchmarks/bench_heat_release.py --cycles 40`` after the move to this module, 2026-12-16, load
7.3 on the 2 shared cores (docs/benchmarks.md has the quieter runs). A split into inlined
sub-kernels has not been measured; it must keep these figures and the results to the bit.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import numba
import numpy as np
import numpy.typing as npt
from llvmlite import ir as llvm_ir
from numba.core import cgutils
from numba.extending import intrinsic

FloatArray = npt.NDArray[np.float64]

LANES = 16
"""Cycles filtered together by the kernel (the recursive filter is latency-bound along the
samples; independent cycles side by side fill the vector lanes: 16 lanes filter as fast as 32,
8.5 against 8.1 us per cycle, 8 lanes take 12.5, and the smaller block stays in L2)."""


@numba.njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _sos_sample(y: FloatArray, z0: FloatArray, z1: FloatArray, sos: FloatArray) -> None:
    """One sample of every lane ``y`` through the second-order sections in place, direct form II
    transposed as ``scipy.signal.sosfilt`` (states ``z0``, ``z1``: (sections, lanes))."""
    for s in range(sos.shape[0]):
        b0 = sos[s, 0]
        b1 = sos[s, 1]
        b2 = sos[s, 2]
        a1 = sos[s, 4]
        a2 = sos[s, 5]
        for m in range(y.size):
            u = y[m]
            yy = b0 * u + z0[s, m]
            z0[s, m] = b1 * u - a1 * yy + z1[s, m]
            z1[s, m] = b2 * u - a2 * yy
            y[m] = yy


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def _sosfiltfilt_lanes(
    src: FloatArray,
    r0: int,
    nr: int,
    off: int,
    work: FloatArray,
    dst: FloatArray,
    sos: FloatArray,
    zi: FloatArray,
) -> None:
    """Forward-backward second-order-section filter of the rows
    ``src[r0 + min(m, nr - 1), off : off + n]`` (lane m; lanes from ``nr`` on repeat the last row)
    into ``dst[m, :n]`` for m < nr: each pass started in the steady state of its first sample
    (``sosfilt_zi`` times that sample), as ``sosfiltfilt`` with ``padtype=None``.

    The lanes side by side fill the vector units (the recursion is latency-bound along the
    samples); the forward pass reads the rows sample by sample into ``work`` (n, lanes), the
    backward pass writes them back the same way (no transposed copies of whole blocks).
    """
    n, lanes = work.shape
    z0 = np.empty((sos.shape[0], lanes))
    z1 = np.empty((sos.shape[0], lanes))
    y = np.empty(lanes)
    rows = np.empty(lanes, dtype=np.int64)
    for m in range(lanes):
        rows[m] = r0 + min(m, nr - 1)
    # forward, from the rows into work
    for m in range(lanes):
        y[m] = src[rows[m], off]
    for s in range(sos.shape[0]):
        for m in range(lanes):
            z0[s, m] = zi[s, 0] * y[m]
            z1[s, m] = zi[s, 1] * y[m]
    for j in range(n):
        for m in range(lanes):
            y[m] = src[rows[m], off + j]
        _sos_sample(y, z0, z1, sos)
        for m in range(lanes):
            work[j, m] = y[m]
    # backward, from work into the rows of dst
    for s in range(sos.shape[0]):
        for m in range(lanes):
            z0[s, m] = zi[s, 0] * work[n - 1, m]
            z1[s, m] = zi[s, 1] * work[n - 1, m]
    for j in range(n - 1, -1, -1):
        for m in range(lanes):
            y[m] = work[j, m]
        _sos_sample(y, z0, z1, sos)
        for m in range(nr):
            dst[m, j] = y[m]


@numba.njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _pow08_newton(r: float) -> float:
    """r^0.8 for 1 <= r <= 8 to about 1e-15: r z with z = r^-0.2 from the Pade start
    (1 + 0.4 x)/(1 + 0.6 x), x = r - 1 (error < 10 %), and five division-free Newton steps for the
    inverse fifth root, z <- z (6 - r z^5)/5 (error e -> 3 e^2)."""
    x = r - 1.0
    z = (1.0 + 0.4 * x) / (1.0 + 0.6 * x)
    rr = 0.2 * r
    # five steps written out (a counted loop here keeps LLVM from vectorising the caller)
    z2 = z * z
    z = z * (1.2 - rr * (z2 * z2 * z))
    z2 = z * z
    z = z * (1.2 - rr * (z2 * z2 * z))
    z2 = z * z
    z = z * (1.2 - rr * (z2 * z2 * z))
    z2 = z * z
    z = z * (1.2 - rr * (z2 * z2 * z))
    z2 = z * z
    z = z * (1.2 - rr * (z2 * z2 * z))
    return r * z


@numba.njit(cache=True, fastmath=True, error_model="numpy", nogil=True)
def _metrics_kernel(
    p: FloatArray,
    v: FloatArray,
    dv: FloatArray,
    lnv: FloatArray,
    h: float,
    full: bool,
    ig0: int,
    ig1: int,
    i0: int,
    i1: int,
    pad: int,
    sos: FloatArray,
    zi: FloatArray,
    do_filter: bool,
    gamma_const: float,
    brunt: bool,
    wall: int,
    p_mot_shape: FloatArray,
    p_mot_scaled: bool,
    area: FloatArray,
    v_pow: FloatArray,
    v_m055: FloatArray,
    t_ivc: float,
    gas_r: float,
    t_wall: float,
    wall_const: float,
    c1sp: float,
    c2vd: float,
    s_per_deg: float,
    vd: float,
    phi0: float,
    legacy_gross: bool,
    fuel_burn: bool,
    fb_coef: FloatArray,
    dh_ref: float,
    r_u: float,
    r_b: float,
    burn_iterations: int,
    soc_start: int,
    soc_fraction: float,
    out: FloatArray,
) -> None:
    # (nogil: the bench steps analyse several measurements at once in threads)
    n_cyc, n = p.shape
    nw = i1 - i0 + 1
    seg_len = nw + 2 * pad
    start = i0 - pad
    # the window plus its pad inside the row: every cycle's raw samples are a view of its row;
    # else (the pad wraps across the end of the grid) copied periodically, one row per lane into
    # `wrapped` when filtered, into `raw` otherwise
    inside = start >= 0 and start + seg_len <= n
    raw = np.empty(seg_len)
    qn = np.empty(nw)
    qg = np.empty(nw)
    qw = np.empty(nw)
    cum_n = np.empty(nw)
    cum_g = np.empty(nw)
    qf = np.empty(nw)
    cum_f = np.empty(nw)
    xb = np.empty(nw)
    dxb = np.empty(nw)
    f_scr = np.empty((4, nw))
    if do_filter:
        wrapped = np.empty((1 if inside else LANES, seg_len))
        blk = np.empty((seg_len, LANES))
        flt = np.empty((LANES, seg_len))
    for c0 in range(0, n_cyc, LANES):
        nb = min(LANES, n_cyc - c0)
        if do_filter:
            # the windows of a block of cycles side by side (unused lanes of the last block repeat
            # its last cycle), filtered together into `flt`, one contiguous row per cycle
            if inside:
                _sosfiltfilt_lanes(p, c0, nb, start, blk, flt, sos, zi)
            else:
                for m in range(nb):
                    _wrap_copy(p[c0 + m], start, wrapped[m])
                _sosfiltfilt_lanes(wrapped, 0, nb, 0, blk, flt, sos, zi)
        for m in range(nb):
            c = c0 + m
            if inside:
                raw_v = p[c, start : start + seg_len]
            elif do_filter:
                raw_v = wrapped[m]
            else:
                _wrap_copy(p[c], start, raw)
                raw_v = raw
            seg_v = flt[m] if do_filter else raw_v
            _one_cycle(
                p[c], raw_v, seg_v, qn, qg, qw, cum_n, cum_g, v, dv, lnv, h, full, ig0, ig1, i0,
                pad, do_filter, gamma_const, brunt, wall, p_mot_shape, p_mot_scaled, area, v_pow,
                v_m055, t_ivc, t_wall, wall_const, c1sp, c2vd, s_per_deg, vd, phi0, legacy_gross,
                fuel_burn, fb_coef, dh_ref, r_u, r_b, burn_iterations, soc_start, soc_fraction, qf,
                cum_f, xb, dxb, f_scr, out[c],
            )  # fmt: skip


@numba.njit(cache=True)
def _wrap_copy(row: FloatArray, start: int, dst: FloatArray) -> None:
    """dst[k] = row[(start + k) mod n], by at most three slice copies."""
    n = row.size
    m = dst.size
    k = 0
    j = start % n
    while k < m:
        take = min(m - k, n - j)
        dst[k : k + take] = row[j : j + take]
        k += take
        j = 0


def _llvm_binary_double(name: str):
    """A numba intrinsic f(a, b) -> float64 calling the LLVM intrinsic ``name`` with fast-math
    flags (LLVM vectorises loop reductions over ``llvm.maxnum``/``llvm.minnum``; numba's ``max``
    and ``a if a > b else b`` compile to NaN-aware compare-and-branch code that stays scalar)."""

    def impl(typingctx, a, b):
        sig = numba.types.float64(numba.types.float64, numba.types.float64)

        def codegen(context, builder, signature, args):
            dbl = llvm_ir.DoubleType()
            fn = cgutils.get_or_insert_function(
                builder.module, llvm_ir.FunctionType(dbl, [dbl, dbl]), name
            )
            return builder.call(fn, args, fastmath=("fast",))

        return sig, codegen

    return intrinsic(impl)


# (cast: the checker sees the intrinsic's typing function, numba the call f(a, b))
_fmax = cast("Callable[[float, float], float]", _llvm_binary_double("llvm.maxnum.f64"))
_fmin = cast("Callable[[float, float], float]", _llvm_binary_double("llvm.minnum.f64"))

BLOCK = 128
"""Samples per block of the first-argmax/argmin reductions (long enough that LLVM vectorises
the loop over a block rather than unrolling it into a chain of scalar maxima)."""


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def _first_argmax(x: FloatArray) -> tuple[float, int]:
    """(max x, the first index k with x[k] = max x), as ``np.argmax`` (x without NaN): the
    maximum of each block of BLOCK samples by a vectorised reduction, a strict comparison
    between blocks (the first maximal block), then that block scanned for the first sample equal
    to the maximum."""
    n = x.size
    nfull = n // BLOCK
    best = x[0]
    ib = 0
    for b in range(nfull):
        xb = x[b * BLOCK : (b + 1) * BLOCK]
        mb = xb[0]
        for j in range(BLOCK):
            mb = _fmax(mb, xb[j])
        if mb > best:
            best = mb
            ib = b
    ibest = -1
    for k in range(nfull * BLOCK, n):  # the tail, after every block
        if x[k] > best:
            best = x[k]
            ibest = k
    if ibest < 0:
        ibest = ib * BLOCK
        while ibest < n - 1 and x[ibest] != best:
            ibest += 1
    return best, ibest


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def _first_argmax_diff(x: FloatArray, y: FloatArray) -> tuple[float, int]:
    """:func:`_first_argmax` of x - y, without storing the difference (a loop that writes it
    besides the rate of Eq. 17 does not vectorise)."""
    n = x.size
    nfull = n // BLOCK
    best = x[0] - y[0]
    ib = 0
    for b in range(nfull):
        xb = x[b * BLOCK : (b + 1) * BLOCK]
        yb = y[b * BLOCK : (b + 1) * BLOCK]
        mb = xb[0] - yb[0]
        for j in range(BLOCK):
            mb = _fmax(mb, xb[j] - yb[j])
        if mb > best:
            best = mb
            ib = b
    ibest = -1
    for k in range(nfull * BLOCK, n):
        if x[k] - y[k] > best:
            best = x[k] - y[k]
            ibest = k
    if ibest < 0:
        ibest = ib * BLOCK
        while ibest < n - 1 and x[ibest] - y[ibest] != best:
            ibest += 1
    return best, ibest


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def _first_argmin(x: FloatArray) -> tuple[float, int]:
    """(min x, the first index k with x[k] = min x), as ``np.argmin``: see :func:`_first_argmax`."""
    n = x.size
    nfull = n // BLOCK
    best = x[0]
    ib = 0
    for b in range(nfull):
        xb = x[b * BLOCK : (b + 1) * BLOCK]
        mb = xb[0]
        for j in range(BLOCK):
            mb = _fmin(mb, xb[j])
        if mb < best:
            best = mb
            ib = b
    ibest = -1
    for k in range(nfull * BLOCK, n):
        if x[k] < best:
            best = x[k]
            ibest = k
    if ibest < 0:
        ibest = ib * BLOCK
        while ibest < n - 1 and x[ibest] != best:
            ibest += 1
    return best, ibest


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def _cumulative_trapezoid(q: FloatArray, hh: float, cum: FloatArray) -> None:
    """cum[0] = 0, cum[k] = cum[k - 1] + hh (q[k - 1] + q[k]) (the trapezoid rule, hh = h/2).

    The running sum is latency-bound (each addition waits for the one before): four stretches
    of the increments are summed side by side, then each stretch shifted by the totals of the
    stretches before it (a vectorised pass); the last few increments follow serially. The sums
    differ from the serial order by rounding only.
    """
    n = q.size
    ln = (n - 1) // 4  # increments per stretch: stretch s holds k = 1 + s ln .. (s + 1) ln
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    cum[0] = 0.0
    for j in range(1, ln + 1):
        k1 = j + ln
        k2 = k1 + ln
        k3 = k2 + ln
        s0 += hh * (q[j - 1] + q[j])
        s1 += hh * (q[k1 - 1] + q[k1])
        s2 += hh * (q[k2 - 1] + q[k2])
        s3 += hh * (q[k3 - 1] + q[k3])
        cum[j] = s0
        cum[k1] = s1
        cum[k2] = s2
        cum[k3] = s3
    off = s0
    c1 = cum[ln + 1 : 2 * ln + 1]
    for j in range(ln):
        c1[j] += off
    off += s1
    c2 = cum[2 * ln + 1 : 3 * ln + 1]
    for j in range(ln):
        c2[j] += off
    off += s2
    c3 = cum[3 * ln + 1 : 4 * ln + 1]
    for j in range(ln):
        c3[j] += off
    acc = off + s3
    for k in range(4 * ln + 1, n):
        acc += hh * (q[k - 1] + q[k])
        cum[k] = acc


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def _windowed_first_argmin(cum: FloatArray, start: int, imax: int) -> tuple[float, int]:
    """The first minimum of cum[lo : imax + 1], lo = ``start`` (SOC searched from there) or 0
    when the maximum precedes it, as (value, index into cum)."""
    lo = start if imax >= start else 0
    best, k = _first_argmin(cum[lo : imax + 1])
    return best, lo + k


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def _soc_rate_threshold(q: FloatArray, start: int, imax: int, imin: int, fraction: float) -> float:
    """SOC as a fractional index into the window (NaN when the cumulative's maximum ``imax``
    precedes the search start): the last upward crossing of ``fraction`` times the rate's first
    maximum over q[start : imax + 1] before that peak, linearly interpolated; ``imin`` (the
    cumulative minimum) when the peak is not positive or the rate stays above the threshold back
    to ``start`` (as :func:`pipelines.combustion.metrics.soc_from_rate_threshold_deg`)."""
    if imax < start:
        return np.nan
    qpk, k = _first_argmax(q[start : imax + 1])
    if not qpk > 0.0:
        return float(imin)
    thr = fraction * qpk
    k += start
    while k > start and q[k - 1] >= thr:
        k -= 1
    if k == start:
        return float(imin)
    return k - 1 + (thr - q[k - 1]) / (q[k] - q[k - 1])


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def _burn_angles(
    cum: FloatArray,
    imin: int,
    imax: int,
    qmin: float,
    span: float,
    i0: int,
    h: float,
    phi0: float,
    ca: FloatArray,
) -> None:
    """CA10/50/90 into ``ca``: the first crossings of qmin + f span after imin, linearly
    interpolated (as :func:`pipelines.combustion.metrics.burn_points_deg`)."""
    fr = (0.1, 0.5, 0.9)
    kk = imin
    for m in range(3):
        level = qmin + fr[m] * span
        while kk < imax and cum[kk] < level:
            kk += 1
        if kk > imin and cum[kk] >= level:
            q0 = cum[kk - 1]
            ca[m] = phi0 + (i0 + kk - 1 + (level - q0) / (cum[kk] - q0)) * h
        else:
            ca[m] = phi0 + (i0 + kk) * h


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def _one_cycle(
    row: FloatArray,
    raw: FloatArray,
    seg: FloatArray,
    qn: FloatArray,
    qg: FloatArray,
    qw: FloatArray,
    cum_n: FloatArray,
    cum_g: FloatArray,
    v: FloatArray,
    dv: FloatArray,
    lnv: FloatArray,
    h: float,
    full: bool,
    ig0: int,
    ig1: int,
    i0: int,
    pad: int,
    do_filter: bool,
    gamma_const: float,
    brunt: bool,
    wall: int,
    p_mot_shape: FloatArray,
    p_mot_scaled: bool,
    area: FloatArray,
    v_pow: FloatArray,
    v_m055: FloatArray,
    t_ivc: float,
    t_wall: float,
    wall_const: float,
    c1sp: float,
    c2vd: float,
    s_per_deg: float,
    vd: float,
    phi0: float,
    legacy_gross: bool,
    fuel_burn: bool,
    fb_coef: FloatArray,
    dh_ref: float,
    r_u: float,
    r_b: float,
    burn_iterations: int,
    soc_start: int,
    soc_fraction: float,
    qf: FloatArray,
    cum_f: FloatArray,
    xb: FloatArray,
    dxb: FloatArray,
    f_scr: FloatArray,
    o: FloatArray,
) -> None:
    """The metrics of one cycle into the output row ``o``: IMEP from the raw pressure (Heywood
    Eq. 2.19-2.20), Eq. 17 with constant or Brunt gamma (Eq. 18), the Woschni or Hohenberg wall
    heat, the cumulative heat release, pmax, max dp/dphi, the peak rate and CA10/50/90
    (docs/method.md §6; the columns of :data:`pipelines.combustion.metrics.METRIC_COLUMNS`).

    A numba kernel that stays whole (about 180 lines, issue 12): it is one fused pass per cycle.
    Every sweep runs over the closed-window slices of the 7,200-point arrays while they are in the
    cache and shares the per-cycle constants (trapped mass, gamma terms, Woschni's reference);
    splitting it into sub-kernels adds passes over those arrays (re-reading the row and the window,
    writing intermediates between steps). Whole, it gives 72,207 cycles/s/core with constant gamma
    and no filter, and 13,965 with the full analysis (Brunt gamma, Woschni, Butterworth filter):
    ``.venv/bin/python benchmarks/bench_heat_release.py`` (35 measurements, 5,250 cycles of 7,200
    points, best of 3), 2026-12-16 19:02 UTC, 2 cores shared with other jobs, ``uptime`` load
    average 7.07 at the start and 4.82 after the run (6.21 as the benchmark read it). No split has
    been measured; one would have to keep these figures and the results to the bit.
    """
    n = row.size
    nw = qn.size
    inv2h = 0.5 / h
    gc = gamma_const / (gamma_const - 1.0)
    gi = 1.0 / (gamma_const - 1.0)
    # --- IMEP from the raw pressure: one read of the row in three ranges
    # (slices as views: loops index from 0, which lets LLVM vectorise them)
    w_lo = 0.0
    r_lo, d_lo = row[:ig0], dv[:ig0]
    for i in range(ig0):
        w_lo += r_lo[i] * d_lo[i]
    w_mid = 0.0
    r_mid, d_mid = row[ig0 : ig1 + 1], dv[ig0 : ig1 + 1]
    for i in range(ig1 + 1 - ig0):
        w_mid += r_mid[i] * d_mid[i]
    w_hi = 0.0
    r_hi, d_hi = row[ig1 + 1 :], dv[ig1 + 1 :]
    for i in range(n - ig1 - 1):
        w_hi += r_hi[i] * d_hi[i]
    w_gross = w_mid - 0.5 * (row[ig0] * dv[ig0] + row[ig1] * dv[ig1])
    imep_net = h * (w_lo + w_mid + w_hi) / vd * 1e-5 if full else np.nan
    imep_gross = h * w_gross / vd * 1e-5
    # --- the closed window with `pad` samples either side: raw and (filtered) seg
    seg0, segp, segm = seg[pad : pad + nw], seg[pad + 1 : pad + 1 + nw], seg[pad - 1 : pad - 1 + nw]
    raw0, rawp, rawm = raw[pad : pad + nw], raw[pad + 1 : pad + 1 + nw], raw[pad - 1 : pad - 1 + nw]
    vw, dvw, lnvw, areaw = v[i0 : i0 + nw], dv[i0 : i0 + nw], lnv[i0 : i0 + nw], area[i0 : i0 + nw]
    vpw, vmw, pmw = v_pow[i0 : i0 + nw], v_m055[i0 : i0 + nw], p_mot_shape[i0 : i0 + nw]
    p_ivc = seg[pad]
    mass_r = p_ivc * v[i0] / t_ivc  # m R
    ln_mass_r = np.log(mass_r)
    inv_mass_r = 1.0 / mass_r
    comb_rel = c2vd * t_ivc / (p_ivc * v[i0]) / c1sp  # (w - w0)/w0 per Pa above motored
    # --- Eq. 17 (vectorisable sweep)
    if brunt:
        for k in range(nw):
            pk = seg0[k]
            t = pk * vw[k] / mass_r
            g = 1.338 - 6.0e-5 * t + 1.0e-8 * t * t
            gm1 = 1.0 / (g - 1.0)
            qn[k] = gm1 * (g * pk * dvw[k] + vw[k] * (segp[k] - segm[k]) * inv2h)
    else:
        for k in range(nw):
            qn[k] = gc * seg0[k] * dvw[k] + gi * vw[k] * (segp[k] - segm[k]) * inv2h
    # peak of the unfiltered rate with the same gas properties (the filter's effect)
    # (rates into cum_g as scratch, filled properly below; the maximum in a loop of its own so
    # that both loops vectorise)
    qpk_raw = -1e300
    if do_filter:
        if brunt:
            for k in range(nw):
                t = seg0[k] * vw[k] / mass_r
                g = 1.338 - 6.0e-5 * t + 1.0e-8 * t * t
                cum_g[k] = (g * raw0[k] * dvw[k] + vw[k] * (rawp[k] - rawm[k]) * inv2h) / (g - 1.0)
        else:
            for k in range(nw):
                cum_g[k] = gc * raw0[k] * dvw[k] + gi * vw[k] * (rawp[k] - rawm[k]) * inv2h
        for k in range(nw):
            qpk_raw = _fmax(qpk_raw, cum_g[k])
    # --- wall heat (gross = net + wall)
    if wall == 1:
        # Woschni, Heywood Eq. 12.19, h = 3.26 B^-0.2 (p/kPa)^0.8 T^-0.55 w^0.8, rearranged with
        # T = p V/(m R) into K (m R)^0.55 p^0.25 V^-0.55 (w/w0)^0.8 (the same number, no log/exp:
        # p^0.25 by two square roots, (w/w0)^0.8 = r r^-0.2 with r^-0.2 by Newton's method)
        k_cyc = wall_const * mass_r**0.55
        for k in range(nw):
            pk = _fmax(seg0[k], 1.0)
            pm = pmw[k] * p_ivc if p_mot_scaled else pmw[k]
            r = 1.0 + comb_rel * _fmax(pk - pm, 0.0)
            hk = k_cyc * np.sqrt(np.sqrt(pk)) * vmw[k] * _pow08_newton(r)
            qw[k] = hk * areaw[k] * (pk * vw[k] * inv_mass_r - t_wall) * s_per_deg
        # (the range check in its own loop: a max() reduction in the loop above stops LLVM
        # from vectorising it)
        d_max = 0.0
        for k in range(nw):
            d_max = _fmax(d_max, seg0[k] - (pmw[k] * p_ivc if p_mot_scaled else pmw[k]))
        r_max = 1.0 + comb_rel * d_max
        if r_max > 8.0:  # outside the range of the Newton start: the libm power there
            for k in range(nw):
                pk = _fmax(seg0[k], 1.0)
                pm = pmw[k] * p_ivc if p_mot_scaled else pmw[k]
                r = 1.0 + comb_rel * _fmax(pk - pm, 0.0)
                if r > 8.0:
                    hk = k_cyc * np.sqrt(np.sqrt(pk)) * vmw[k] * r**0.8
                    qw[k] = hk * areaw[k] * (pk * vw[k] * inv_mass_r - t_wall) * s_per_deg
        for k in range(nw):
            qg[k] = qn[k] + qw[k]
    elif wall == 2:  # Hohenberg, SAE 790825
        for k in range(nw):
            pk = _fmax(seg0[k], 1.0)
            ln_p = np.log(pk)
            ln_t = ln_p + lnvw[k] - ln_mass_r
            hk = wall_const * vpw[k] * np.exp(0.8 * (ln_p - 11.512925464970229) - 0.4 * ln_t)
            qw[k] = hk * areaw[k] * (pk * vw[k] * inv_mass_r - t_wall) * s_per_deg
        for k in range(nw):
            qg[k] = qn[k] + qw[k]
    # --- cumulative heat release (trapezoid; starts at 0 at IVC), its first maximum and the first
    # minimum at or before it; pmax, max dp/dphi, the peak rate: first maxima (as np.argmax), each
    # by a reduction of its own that vectorises
    hh = 0.5 * h
    _cumulative_trapezoid(qn, hh, cum_n)
    max_n, imax_n = _first_argmax(cum_n)
    min_n, imin_n = _windowed_first_argmin(cum_n, soc_start, imax_n)
    if wall != 0 and legacy_gross:
        _cumulative_trapezoid(qg, hh, cum_g)
        max_g, imax_g = _first_argmax(cum_g)
        min_g, imin_g = _windowed_first_argmin(cum_g, soc_start, imax_g)
        cum_b = cum_g
    else:
        max_g, imax_g, min_g, imin_g = max_n, imax_n, min_n, imin_n
        cum_b = cum_n
    pmax, ipmax = _first_argmax(seg0)
    dpmax, idpmax = _first_argmax_diff(segp, segm)
    qpk, iqpk = _first_argmax(qn)
    if not do_filter:
        qpk_raw = qpk
    ca = np.empty(3)
    _burn_angles(cum_n, imin_n, imax_n, min_n, max_n - min_n, i0, h, phi0, ca)
    o[17] = phi0 + (i0 + _soc_rate_threshold(qn, soc_start, imax_n, imin_n, soc_fraction)) * h
    o[18] = ca[0]
    o[19] = ca[1]
    o[20] = ca[2]
    o[21] = ca[2] - ca[0]
    o[22] = max_n - min_n
    o[16] = max_g - min_g
    if fuel_burn:
        # --- the fuel burn: the first law with the charge's caloric data, iterated on the burned
        # fraction (pipelines.combustion.heat_release.fuel_burn_rate_j_per_deg)
        d_r = r_b - r_u
        mass = mass_r / r_u
        max_f, imax_f, min_f, imin_f = 0.0, 0, 0.0, 0
        # the coefficients of both NASA ranges as scalars: a select per coefficient keeps the
        # sweep vectorised (gas_properties.ChargeProperties.difference_arrays)
        lo_c, hi_c = fb_coef[0], fb_coef[1]
        a0, a1, a2, a3, a4 = lo_c[0], lo_c[1], lo_c[2], lo_c[3], lo_c[4]
        b0, b1, b2, b3, b4 = hi_c[0], hi_c[1], hi_c[2], hi_c[3], hi_c[4]
        e0, e1, e2, e3, e4 = lo_c[5], lo_c[6], lo_c[7], lo_c[8], lo_c[9]
        f0, f1, f2, f3, f4 = hi_c[5], hi_c[6], hi_c[7], hi_c[8], hi_c[9]
        g0, g1, g2, g3, g4, g5 = lo_c[10], lo_c[11], lo_c[12], lo_c[13], lo_c[14], lo_c[15]
        j0, j1, j2, j3, j4, j5 = hi_c[10], hi_c[11], hi_c[12], hi_c[13], hi_c[14], hi_c[15]
        du0 = dh_ref - d_r * 298.15
        inv_mass = 1.0 / mass
        inv_ru = 1.0 / r_u
        # what does not change between the passes: V dp + p dV, p dV + the wall heat, p V / m;
        # pass 0 (x = 0, dx/dphi = 0: the unburned charge alone) needs only c_v of the unburned
        # charge, its rate q0 is kept: later passes reuse it before the SOC baseline of the pass
        # before (x and dx/dphi are zero there), and compute the rest
        fa, fb, fc, q0 = f_scr[0], f_scr[1], f_scr[2], f_scr[3]
        for k in range(nw):
            pk = seg0[k]
            pdv = pk * dvw[k]
            fak = vw[k] * (segp[k] - segm[k]) * inv2h + pdv
            fbk = pdv + qw[k]
            t = pk * vw[k] * inv_mass
            fa[k] = fak
            fb[k] = fbk
            fc[k] = t
            t = t * inv_ru
            low = t < 1000.0
            c0 = a0 if low else b0
            c1 = a1 if low else b1
            c2 = a2 if low else b2
            c3 = a3 if low else b3
            c4 = a4 if low else b4
            cv_u = c0 + t * (c1 + t * (c2 + t * (c3 + t * c4))) - r_u
            q = cv_u * inv_ru * fak + fbk
            q0[k] = q
            qf[k] = q
        for it in range(burn_iterations + 1):
            if it > 0:
                # x = 0 and dx/dphi = 0 before the baseline imin_f of the pass before
                ks = imin_f
                for k in range(ks):
                    qf[k] = q0[k]
                qf_s, xb_s, dxb_s = qf[ks:], xb[ks:], dxb[ks:]
                fa_s, fb_s, fc_s = fa[ks:], fb[ks:], fc[ks:]
                for k in range(nw - ks):
                    x = xb_s[k]
                    inv_r = 1.0 / (r_u + x * d_r)
                    t = fc_s[k] * inv_r
                    low = t < 1000.0
                    c0 = a0 if low else b0
                    c1 = a1 if low else b1
                    c2 = a2 if low else b2
                    c3 = a3 if low else b3
                    c4 = a4 if low else b4
                    d0 = e0 if low else f0
                    d1 = e1 if low else f1
                    d2 = e2 if low else f2
                    d3 = e3 if low else f3
                    d4 = e4 if low else f4
                    h0 = g0 if low else j0
                    h1 = g1 if low else j1
                    h2 = g2 if low else j2
                    h3 = g3 if low else j3
                    h4 = g4 if low else j4
                    h5 = g5 if low else j5
                    cv_u = c0 + t * (c1 + t * (c2 + t * (c3 + t * c4))) - r_u
                    dcv = d0 + t * (d1 + t * (d2 + t * (d3 + t * d4))) - d_r
                    du = t * (h0 + t * (h1 + t * (h2 + t * (h3 + t * h4)))) + h5 - du0 - d_r * t
                    kk = (cv_u + x * dcv) * inv_r
                    qf_s[k] = kk * fa_s[k] + fb_s[k] + mass * dxb_s[k] * (du - kk * t * d_r)
            _cumulative_trapezoid(qf, hh, cum_f)
            max_f, imax_f = _first_argmax(cum_f)
            min_f, imin_f = _windowed_first_argmin(cum_f, soc_start, imax_f)
            if it == burn_iterations:
                break
            span_f = max_f - min_f
            inv_span = 1.0 / span_f if span_f != 0.0 else 0.0
            for k in range(imin_f):
                xb[k] = 0.0
            # (the clip by llvm.maxnum/minnum: numba's min/max stay scalar)
            xb_s, cum_s = xb[imin_f : imax_f + 1], cum_f[imin_f : imax_f + 1]
            for k in range(imax_f + 1 - imin_f):
                xb_s[k] = _fmin(_fmax((cum_s[k] - min_f) * inv_span, 0.0), 1.0)
            for k in range(imax_f + 1, nw):
                xb[k] = 1.0
            dxb[0] = (xb[1] - xb[0]) / h
            dxb[nw - 1] = (xb[nw - 1] - xb[nw - 2]) / h
            for k in range(1, nw - 1):
                dxb[k] = (xb[k + 1] - xb[k - 1]) * inv2h
        _burn_angles(cum_f, imin_f, imax_f, min_f, max_f - min_f, i0, h, phi0, ca)
        o[10] = phi0 + (i0 + _soc_rate_threshold(qf, soc_start, imax_f, imin_f, soc_fraction)) * h
        o[15] = max_f - min_f
    else:
        _burn_angles(cum_b, imin_g, imax_g, min_g, max_g - min_g, i0, h, phi0, ca)
        o[10] = o[17]
        o[15] = o[22]
    o[0] = imep_net
    o[1] = imep_gross
    o[2] = imep_gross - imep_net
    o[3] = pmax * 1e-5
    o[4] = phi0 + (i0 + ipmax) * h
    o[5] = dpmax * inv2h * 1e-5
    o[6] = phi0 + (i0 + idpmax) * h
    o[7] = qpk
    o[8] = phi0 + (i0 + iqpk) * h
    o[9] = qpk_raw
    o[11] = ca[0]
    o[12] = ca[1]
    o[13] = ca[2]
    o[14] = ca[2] - ca[0]
