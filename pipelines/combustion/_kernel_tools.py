"""The building blocks of the combustion kernels (numba, private: used by
:mod:`pipelines.combustion._kernels`): the forward-backward filter of a block of cycles side by
side, the LLVM maximum/minimum that vectorise, first-argmax/argmin reductions, the running
trapezoid rule, r^0.8 by Newton's method, and the searches for SOC and CA10/50/90.

Each is written so that LLVM vectorises its loops (views indexed from 0, reductions through
``llvm.maxnum``/``llvm.minnum``); docs/benchmarks.md has the measured effect of each choice.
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


@numba.njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def sos_sample(y: FloatArray, z0: FloatArray, z1: FloatArray, sos: FloatArray) -> None:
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
def sosfiltfilt_lanes(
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
        sos_sample(y, z0, z1, sos)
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
        sos_sample(y, z0, z1, sos)
        for m in range(nr):
            dst[m, j] = y[m]


@numba.njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def pow08_newton(r: float) -> float:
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


@numba.njit(cache=True)
def wrap_copy(row: FloatArray, start: int, dst: FloatArray) -> None:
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


def llvm_binary_double(name: str):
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
fmax = cast("Callable[[float, float], float]", llvm_binary_double("llvm.maxnum.f64"))
fmin = cast("Callable[[float, float], float]", llvm_binary_double("llvm.minnum.f64"))

BLOCK = 128
"""Samples per block of the first-argmax/argmin reductions (long enough that LLVM vectorises
the loop over a block rather than unrolling it into a chain of scalar maxima)."""


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def first_argmax(x: FloatArray) -> tuple[float, int]:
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
            mb = fmax(mb, xb[j])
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
def first_argmax_diff(x: FloatArray, y: FloatArray) -> tuple[float, int]:
    """:func:`first_argmax` of x - y, without storing the difference (a loop that writes it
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
            mb = fmax(mb, xb[j] - yb[j])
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
def first_argmin(x: FloatArray) -> tuple[float, int]:
    """(min x, the first index k with x[k] = min x), as ``np.argmin``: see :func:`first_argmax`."""
    n = x.size
    nfull = n // BLOCK
    best = x[0]
    ib = 0
    for b in range(nfull):
        xb = x[b * BLOCK : (b + 1) * BLOCK]
        mb = xb[0]
        for j in range(BLOCK):
            mb = fmin(mb, xb[j])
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
def cumulative_trapezoid(q: FloatArray, hh: float, cum: FloatArray) -> None:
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
def windowed_first_argmin(cum: FloatArray, start: int, imax: int) -> tuple[float, int]:
    """The first minimum of cum[lo : imax + 1], lo = ``start`` (SOC searched from there) or 0
    when the maximum precedes it, as (value, index into cum)."""
    lo = start if imax >= start else 0
    best, k = first_argmin(cum[lo : imax + 1])
    return best, lo + k


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def burn_angles(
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
def burn_angles_from_soc(
    cum: FloatArray,
    soc: float,
    imin: int,
    imax: int,
    qmin: float,
    qmax: float,
    i0: int,
    h: float,
    phi0: float,
    ca: FloatArray,
) -> None:
    """CA10/50/90 into ``ca`` with the burned fraction's baseline at the start of combustion:
    x = (Q - Q(SOC))/(Q_max - Q(SOC)), Q(SOC) linearly interpolated at the fractional window
    index ``soc`` (the first event's start), the crossings searched from SOC on (as
    :func:`pipelines.combustion.metrics.burn_points_deg` with ``baseline_deg``). The baseline
    falls back to Q_min (``imin``, ``qmin``) when ``soc`` is NaN or outside [imin, imax)."""
    if soc >= imin and soc < imax:
        ib = int(soc)
        q0 = cum[ib] + (soc - ib) * (cum[ib + 1] - cum[ib])
        burn_angles(cum, ib, imax, q0, qmax - q0, i0, h, phi0, ca)
    else:
        burn_angles(cum, imin, imax, qmin, qmax - qmin, i0, h, phi0, ca)
