"""The fused numba kernel of :func:`pipelines.combustion.metrics.cycle_metrics` (private: the
public functions and the definitions are in :mod:`pipelines.combustion.metrics`, docs/method.md
§6; the building blocks in :mod:`pipelines.combustion._kernel_tools`).

One call of :func:`metrics_kernel` analyses every cycle of a measurement into one row of
:data:`pipelines.combustion.metrics.METRIC_COLUMNS` per cycle. Blocks of :data:`LANES` cycles
are filtered together, forward and backward; then :func:`one_cycle` runs its steps over the
closed window of each cycle while it is in the cache:

1. :func:`imep_bar`: net and gross IMEP from the raw pressure (Heywood Eq. 2.19-2.20);
2. :func:`eq17_rate`: the apparent net heat release rate, Eq. 17 with constant or Brunt gamma
   (Eq. 18), and :func:`unfiltered_peak_rate`, its peak on the unfiltered pressure;
3. :func:`woschni_wall_heat` or :func:`hohenberg_wall_heat`: the wall heat, gross = net + wall;
4. :func:`cumulative_extrema`: the cumulative heat release, its first maximum and the minimum
   before it (searched from the SOC search start), then pmax, max dp/dphi, the peak rate, the
   combustion events (:mod:`pipelines.combustion.events`: SOC, the main SOC, the events'
   heats) and CA10/50/90 (the burned fraction's baseline at SOC);
5. with ``fuel_burn``, :func:`fuel_burn`: the first law with the charge's NASA caloric data
   (:func:`pipelines.combustion.heat_release.fuel_burn_rate_j_per_deg`) iterated
   ``burn_iterations`` times on the burned fraction (:func:`burned_fraction`).

Every step is a loop (or a few) of its own over window slices, written so that LLVM vectorises
it. The inputs come as two records: :class:`KernelArrays` (the grid's arrays, the filter, the
charge's coefficients) and :class:`KernelParams` (the scalars).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
import numpy.typing as npt

from pipelines.combustion._kernel_tools import (
    burn_angles_from_soc,
    cumulative_trapezoid,
    first_argmax,
    first_argmax_diff,
    fmax,
    fmin,
    pow08_newton,
    sosfiltfilt_lanes,
    windowed_first_argmin,
    wrap_copy,
)
from pipelines.combustion.events import MAX_EVENTS, WORK_SIZE, combustion_events, event_summary

FloatArray = npt.NDArray[np.float64]

LANES = 16
"""Cycles filtered together by the kernel (the recursive filter is latency-bound along the
samples; independent cycles side by side fill the vector lanes: 16 lanes filter as fast as 32,
8.5 against 8.1 us per cycle, 8 lanes take 12.5, and the smaller block stays in L2)."""


class KernelArrays(NamedTuple):
    """The arrays the kernel shares between the cycles of a measurement (on the analysis grid of
    n points unless said)."""

    v: FloatArray
    """Cylinder volume V [m3]."""
    dv: FloatArray
    """dV/dphi [m3/deg]."""
    lnv: FloatArray
    """ln V."""
    area: FloatArray
    """Combustion chamber area [m2]."""
    v_pow: FloatArray
    """V^-0.06 (Hohenberg)."""
    v_m055: FloatArray
    """V^-0.55 (Woschni)."""
    p_mot_shape: FloatArray
    """Woschni's motored pressure [Pa], or per unit IVC pressure when ``p_mot_scaled``."""
    sos: FloatArray
    """The low-pass filter's second-order sections (sections, 6); unused without a filter."""
    zi: FloatArray
    """Their steady state per unit input, ``sosfilt_zi`` (sections, 2)."""
    fb_coef: FloatArray
    """The charge's NASA coefficients for the fuel burn, (2 ranges, 16):
    :meth:`pipelines.core.gas_properties.ChargeProperties.difference_arrays`."""


class KernelParams(NamedTuple):
    """The kernel's scalars (angles as grid indices; SI units)."""

    h: float
    """Grid step [deg]."""
    full: bool
    """The grid is one full 720 deg cycle (net IMEP defined)."""
    ig0: int
    """First index of the gross-IMEP range (-180 deg)."""
    ig1: int
    """Last index of the gross-IMEP range (+180 deg)."""
    i0: int
    """IVC index: the first of the closed window."""
    i1: int
    """EVO index: the last of the closed window."""
    pad: int
    """Samples either side of the window filtered with it (the filter's settling)."""
    do_filter: bool
    """Filter the pressure (``KernelArrays.sos``) before the analysis."""
    gamma_const: float
    """The constant gamma of Eq. 17."""
    brunt: bool
    """Brunt gamma(T) (Eq. 18) instead of the constant."""
    wall: int
    """Wall-heat model: 0 none, 1 Woschni, 2 Hohenberg."""
    p_mot_scaled: bool
    """``KernelArrays.p_mot_shape`` is per unit IVC pressure (polytropic)."""
    t_ivc: float
    """Gas temperature at IVC [K] (trapped mass m R = p V / T)."""
    t_wall: float
    """Wall temperature [K]."""
    wall_const: float
    """The wall-heat correlation's constant with its scale (see ``cycle_metrics``)."""
    c1sp: float
    """Woschni's C1 times the mean piston speed [m/s]."""
    c2vd: float
    """Woschni's C2 times the displacement [m4/(s K)]."""
    s_per_deg: float
    """Seconds per crank degree."""
    vd: float
    """Displacement [m3]."""
    phi0: float
    """Angle of the grid's first point [deg]."""
    legacy_gross: bool
    """A wall-heat model is configured: the gross cumulative has its own extrema."""
    fuel_burn: bool
    """Compute the fuel burn and report its burn angles and heat."""
    dh_ref: float
    """Burned minus unburned enthalpy at the reference temperature [J/kg]."""
    r_u: float
    """Gas constant of the unburned charge [J/(kg K)]."""
    r_b: float
    """Gas constant of the burned gas [J/(kg K)]."""
    burn_iterations: int
    """Passes of the fuel burn after the first."""
    soc_start: int
    """Index into the window where SOC and the cumulative minimum are searched from."""
    soc_fraction: float
    """SOC's threshold as a fraction of the peak rate."""


class Scratch(NamedTuple):
    """Per-cycle work arrays of the window's length (allocated once per call)."""

    qn: FloatArray
    qg: FloatArray
    qw: FloatArray
    cum_n: FloatArray
    cum_g: FloatArray
    qf: FloatArray
    cum_f: FloatArray
    xb: FloatArray
    dxb: FloatArray
    f_scr: FloatArray
    """(4, window): the pass-invariant terms of the fuel burn and its pass-0 rate."""
    ev: FloatArray
    """(MAX_EVENTS, 2): the combustion events' starts and heats."""
    ev_sum: FloatArray
    """(6,): their summary (:func:`pipelines.combustion.events.event_summary`)."""
    ev_work: npt.NDArray[np.int64]
    """The events' integer scratch (:data:`pipelines.combustion.events.WORK_SIZE`)."""


@numba.njit(cache=True, fastmath=True, error_model="numpy", nogil=True)
def metrics_kernel(p: FloatArray, arr: KernelArrays, prm: KernelParams, out: FloatArray) -> None:
    """The metrics of every cycle (rows of ``p``) into the rows of ``out``.

    (nogil: the bench steps analyse several measurements at once in threads)
    """
    n_cyc, n = p.shape
    pad = prm.pad
    nw = prm.i1 - prm.i0 + 1
    seg_len = nw + 2 * pad
    start = prm.i0 - pad
    # the window plus its pad inside the row: every cycle's raw samples are a view of its row;
    # else (the pad wraps across the end of the grid) copied periodically, one row per lane into
    # `wrapped` when filtered, into `raw` otherwise
    inside = start >= 0 and start + seg_len <= n
    raw = np.empty(seg_len)
    scr = Scratch(
        np.empty(nw), np.empty(nw), np.empty(nw), np.empty(nw), np.empty(nw), np.empty(nw),
        np.empty(nw), np.empty(nw), np.empty(nw), np.empty((4, nw)), np.zeros((MAX_EVENTS, 2)),
        np.empty(6), np.empty(WORK_SIZE, dtype=np.int64),
    )  # fmt: skip
    do_filter = prm.do_filter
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
                sosfiltfilt_lanes(p, c0, nb, start, blk, flt, arr.sos, arr.zi)
            else:
                for m in range(nb):
                    wrap_copy(p[c0 + m], start, wrapped[m])
                sosfiltfilt_lanes(wrapped, 0, nb, 0, blk, flt, arr.sos, arr.zi)
        for m in range(nb):
            c = c0 + m
            if inside:
                raw_v = p[c, start : start + seg_len]
            elif do_filter:
                raw_v = wrapped[m]
            else:
                wrap_copy(p[c], start, raw)
                raw_v = raw
            seg_v = flt[m] if do_filter else raw_v
            one_cycle(p[c], raw_v, seg_v, arr, prm, scr, out[c])


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def imep_bar(
    row: FloatArray, dv: FloatArray, ig0: int, ig1: int, h: float, vd: float, full: bool
) -> tuple[float, float]:
    """(net, gross) IMEP [bar] of one cycle's raw pressure ``row`` (Heywood Eq. 2.19-2.20): the
    periodic trapezoid rule over the whole cycle (NaN unless ``full``) and the trapezoid over
    ig0..ig1 (-180..180 deg), from one read of the row in three ranges (slices as views: loops
    index from 0, which lets LLVM vectorise them)."""
    n = row.size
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
    return imep_net, imep_gross


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def eq17_rate(
    p0: FloatArray,
    pp: FloatArray,
    pm: FloatArray,
    vw: FloatArray,
    dvw: FloatArray,
    mass_r: float,
    prm: KernelParams,
    q: FloatArray,
) -> None:
    """The apparent net heat release rate of Eq. 17 [J/deg] into ``q``,
    dQ/dphi = gamma/(gamma - 1) p dV/dphi + 1/(gamma - 1) V dp/dphi, over the window: p0, pp, pm
    the pressure at k, k + 1, k - 1 (central difference), gamma constant or Brunt's gamma(T),
    T = p V/(m R) (Eq. 18)."""
    inv2h = 0.5 / prm.h
    nw = q.size
    if prm.brunt:
        for k in range(nw):
            pk = p0[k]
            t = pk * vw[k] / mass_r
            g = 1.338 - 6.0e-5 * t + 1.0e-8 * t * t
            gm1 = 1.0 / (g - 1.0)
            q[k] = gm1 * (g * pk * dvw[k] + vw[k] * (pp[k] - pm[k]) * inv2h)
    else:
        gc = prm.gamma_const / (prm.gamma_const - 1.0)
        gi = 1.0 / (prm.gamma_const - 1.0)
        for k in range(nw):
            q[k] = gc * p0[k] * dvw[k] + gi * vw[k] * (pp[k] - pm[k]) * inv2h


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def unfiltered_peak_rate(
    raw0: FloatArray,
    rawp: FloatArray,
    rawm: FloatArray,
    seg0: FloatArray,
    vw: FloatArray,
    dvw: FloatArray,
    mass_r: float,
    prm: KernelParams,
    scratch: FloatArray,
) -> float:
    """The peak of :func:`eq17_rate` on the unfiltered pressure (raw0, rawp, rawm) with the gas
    properties of the filtered one (Brunt's T from ``seg0``): the filter's effect. The rates go
    to ``scratch``, the maximum is taken in a loop of its own (so that both loops vectorise)."""
    inv2h = 0.5 / prm.h
    nw = scratch.size
    if prm.brunt:
        for k in range(nw):
            t = seg0[k] * vw[k] / mass_r
            g = 1.338 - 6.0e-5 * t + 1.0e-8 * t * t
            scratch[k] = (g * raw0[k] * dvw[k] + vw[k] * (rawp[k] - rawm[k]) * inv2h) / (g - 1.0)
    else:
        gc = prm.gamma_const / (prm.gamma_const - 1.0)
        gi = 1.0 / (prm.gamma_const - 1.0)
        for k in range(nw):
            scratch[k] = gc * raw0[k] * dvw[k] + gi * vw[k] * (rawp[k] - rawm[k]) * inv2h
    qpk_raw = -1e300
    for k in range(nw):
        qpk_raw = fmax(qpk_raw, scratch[k])
    return qpk_raw


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def woschni_wall_heat(
    seg0: FloatArray,
    vw: FloatArray,
    areaw: FloatArray,
    vmw: FloatArray,
    pmw: FloatArray,
    p_ivc: float,
    mass_r: float,
    prm: KernelParams,
    qw: FloatArray,
) -> None:
    """Woschni's wall heat [J/deg] into ``qw``, Heywood Eq. 12.19,
    h = 3.26 B^-0.2 (p/kPa)^0.8 T^-0.55 w^0.8, rearranged with T = p V/(m R) into
    K (m R)^0.55 p^0.25 V^-0.55 (w/w0)^0.8 (the same number, no log/exp: p^0.25 by two square
    roots, (w/w0)^0.8 = r r^-0.2 with r^-0.2 by Newton's method); w/w0 - 1 is proportional to the
    pressure above the motored one ``pmw`` (times ``p_ivc`` when ``p_mot_scaled``)."""
    nw = qw.size
    inv_mass_r = 1.0 / mass_r
    t_wall, s_per_deg, scaled = prm.t_wall, prm.s_per_deg, prm.p_mot_scaled
    comb_rel = prm.c2vd * prm.t_ivc / (p_ivc * vw[0]) / prm.c1sp  # (w - w0)/w0 per Pa above motored
    k_cyc = prm.wall_const * mass_r**0.55
    for k in range(nw):
        pk = fmax(seg0[k], 1.0)
        pm = pmw[k] * p_ivc if scaled else pmw[k]
        r = 1.0 + comb_rel * fmax(pk - pm, 0.0)
        hk = k_cyc * np.sqrt(np.sqrt(pk)) * vmw[k] * pow08_newton(r)
        qw[k] = hk * areaw[k] * (pk * vw[k] * inv_mass_r - t_wall) * s_per_deg
    # (the range check in its own loop: a max() reduction in the loop above stops LLVM from
    # vectorising it)
    d_max = 0.0
    for k in range(nw):
        d_max = fmax(d_max, seg0[k] - (pmw[k] * p_ivc if scaled else pmw[k]))
    r_max = 1.0 + comb_rel * d_max
    if r_max > 8.0:  # outside the range of the Newton start: the libm power there
        for k in range(nw):
            pk = fmax(seg0[k], 1.0)
            pm = pmw[k] * p_ivc if scaled else pmw[k]
            r = 1.0 + comb_rel * fmax(pk - pm, 0.0)
            if r > 8.0:
                hk = k_cyc * np.sqrt(np.sqrt(pk)) * vmw[k] * r**0.8
                qw[k] = hk * areaw[k] * (pk * vw[k] * inv_mass_r - t_wall) * s_per_deg


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def hohenberg_wall_heat(
    seg0: FloatArray,
    vw: FloatArray,
    areaw: FloatArray,
    lnvw: FloatArray,
    vpw: FloatArray,
    mass_r: float,
    prm: KernelParams,
    qw: FloatArray,
) -> None:
    """Hohenberg's wall heat [J/deg] into ``qw`` (SAE 790825),
    h = C V^-0.06 (p/bar)^0.8 T^-0.4 (w + 1.4)^0.8, T = p V/(m R), in logarithms."""
    nw = qw.size
    ln_mass_r = np.log(mass_r)
    inv_mass_r = 1.0 / mass_r
    wall_const, t_wall, s_per_deg = prm.wall_const, prm.t_wall, prm.s_per_deg
    for k in range(nw):
        pk = fmax(seg0[k], 1.0)
        ln_p = np.log(pk)
        ln_t = ln_p + lnvw[k] - ln_mass_r
        hk = wall_const * vpw[k] * np.exp(0.8 * (ln_p - 11.512925464970229) - 0.4 * ln_t)
        qw[k] = hk * areaw[k] * (pk * vw[k] * inv_mass_r - t_wall) * s_per_deg


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def cumulative_extrema(
    q: FloatArray, h: float, soc_start: int, cum: FloatArray
) -> tuple[float, int, float, int]:
    """The cumulative heat release of the rate ``q`` into ``cum`` (trapezoid; 0 at IVC), and
    (its first maximum, its index, the first minimum at or before it searched from
    ``soc_start``, its index)."""
    cumulative_trapezoid(q, 0.5 * h, cum)
    q_max, i_max = first_argmax(cum)
    q_min, i_min = windowed_first_argmin(cum, soc_start, i_max)
    return q_max, i_max, q_min, i_min


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def fuel_burn_first_pass(
    seg0: FloatArray,
    segp: FloatArray,
    segm: FloatArray,
    vw: FloatArray,
    dvw: FloatArray,
    qw: FloatArray,
    mass: float,
    arr: KernelArrays,
    prm: KernelParams,
    f_scr: FloatArray,
    qf: FloatArray,
) -> None:
    """Pass 0 of the fuel burn (x = 0, dx/dphi = 0: the unburned charge alone) into ``qf``, and
    what does not change between the passes into ``f_scr``: V dp + p dV, p dV + the wall heat,
    p V/m, and this pass's rate (later passes reuse it before the SOC baseline of the pass before,
    where x and dx/dphi are zero). Only c_v of the unburned charge is evaluated: NASA
    polynomials, the range (below/above 1000 K) chosen per coefficient by a select, which keeps
    the sweep vectorised."""
    nw = qf.size
    inv2h = 0.5 / prm.h
    r_u = prm.r_u
    lo_c, hi_c = arr.fb_coef[0], arr.fb_coef[1]
    a0, a1, a2, a3, a4 = lo_c[0], lo_c[1], lo_c[2], lo_c[3], lo_c[4]
    b0, b1, b2, b3, b4 = hi_c[0], hi_c[1], hi_c[2], hi_c[3], hi_c[4]
    inv_mass = 1.0 / mass
    inv_ru = 1.0 / r_u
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


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def fuel_burn_later_pass(
    ks: int,
    mass: float,
    arr: KernelArrays,
    prm: KernelParams,
    f_scr: FloatArray,
    xb: FloatArray,
    dxb: FloatArray,
    qf: FloatArray,
) -> None:
    """A later pass of the fuel burn into ``qf`` with the burned fraction ``xb`` and its rate
    ``dxb`` of the pass before (the first law of the charge, unburned and burned gas mixed:
    c_v, the difference of c_v and of u between burned and unburned gas, NASA polynomials per
    range by selects); pass 0's rate before ``ks``, the baseline of the pass before."""
    nw = qf.size
    r_u = prm.r_u
    d_r = prm.r_b - r_u
    lo_c, hi_c = arr.fb_coef[0], arr.fb_coef[1]
    a0, a1, a2, a3, a4 = lo_c[0], lo_c[1], lo_c[2], lo_c[3], lo_c[4]
    b0, b1, b2, b3, b4 = hi_c[0], hi_c[1], hi_c[2], hi_c[3], hi_c[4]
    e0, e1, e2, e3, e4 = lo_c[5], lo_c[6], lo_c[7], lo_c[8], lo_c[9]
    f0, f1, f2, f3, f4 = hi_c[5], hi_c[6], hi_c[7], hi_c[8], hi_c[9]
    g0, g1, g2, g3, g4, g5 = lo_c[10], lo_c[11], lo_c[12], lo_c[13], lo_c[14], lo_c[15]
    j0, j1, j2, j3, j4, j5 = hi_c[10], hi_c[11], hi_c[12], hi_c[13], hi_c[14], hi_c[15]
    du0 = prm.dh_ref - d_r * 298.15
    q0 = f_scr[3]
    for k in range(ks):
        qf[k] = q0[k]
    qf_s, xb_s, dxb_s = qf[ks:], xb[ks:], dxb[ks:]
    fa_s, fb_s, fc_s = f_scr[0][ks:], f_scr[1][ks:], f_scr[2][ks:]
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


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def burned_fraction(
    cum: FloatArray,
    q_min: float,
    q_max: float,
    i_min: int,
    i_max: int,
    h: float,
    xb: FloatArray,
    dxb: FloatArray,
) -> None:
    """The burned fraction x = (Q - Q_min)/(Q_max - Q_min) clipped to [0, 1] (0 before i_min, 1
    after i_max) into ``xb`` and dx/dphi (central differences, one-sided at the ends) into
    ``dxb``."""
    nw = xb.size
    inv2h = 0.5 / h
    span = q_max - q_min
    inv_span = 1.0 / span if span != 0.0 else 0.0
    for k in range(i_min):
        xb[k] = 0.0
    # (the clip by llvm.maxnum/minnum: numba's min/max stay scalar)
    xb_s, cum_s = xb[i_min : i_max + 1], cum[i_min : i_max + 1]
    for k in range(i_max + 1 - i_min):
        xb_s[k] = fmin(fmax((cum_s[k] - q_min) * inv_span, 0.0), 1.0)
    for k in range(i_max + 1, nw):
        xb[k] = 1.0
    dxb[0] = (xb[1] - xb[0]) / h
    dxb[nw - 1] = (xb[nw - 1] - xb[nw - 2]) / h
    for k in range(1, nw - 1):
        dxb[k] = (xb[k + 1] - xb[k - 1]) * inv2h


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def fuel_burn(
    seg0: FloatArray,
    segp: FloatArray,
    segm: FloatArray,
    vw: FloatArray,
    dvw: FloatArray,
    mass_r: float,
    arr: KernelArrays,
    prm: KernelParams,
    scr: Scratch,
) -> tuple[float, int, float, int]:
    """The fuel burn's rate into ``scr.qf`` and its cumulative into ``scr.cum_f``: the first law
    with the charge's caloric data (:func:`pipelines.combustion.heat_release.fuel_burn_rate_j_per_deg`),
    iterated ``burn_iterations`` times on the burned fraction of the pass before; returns the
    last pass's :func:`cumulative_extrema`."""
    mass = mass_r / prm.r_u
    fuel_burn_first_pass(seg0, segp, segm, vw, dvw, scr.qw, mass, arr, prm, scr.f_scr, scr.qf)
    max_f, imax_f, min_f, imin_f = cumulative_extrema(scr.qf, prm.h, prm.soc_start, scr.cum_f)
    for _ in range(prm.burn_iterations):
        burned_fraction(scr.cum_f, min_f, max_f, imin_f, imax_f, prm.h, scr.xb, scr.dxb)
        # x = 0 and dx/dphi = 0 before the baseline imin_f of the pass before
        fuel_burn_later_pass(imin_f, mass, arr, prm, scr.f_scr, scr.xb, scr.dxb, scr.qf)
        max_f, imax_f, min_f, imin_f = cumulative_extrema(scr.qf, prm.h, prm.soc_start, scr.cum_f)
    return max_f, imax_f, min_f, imin_f


@numba.njit(cache=True, fastmath=True, error_model="numpy")
def one_cycle(
    row: FloatArray,
    raw: FloatArray,
    seg: FloatArray,
    arr: KernelArrays,
    prm: KernelParams,
    scr: Scratch,
    o: FloatArray,
) -> None:
    """The metrics of one cycle into the output row ``o`` (the columns of
    :data:`pipelines.combustion.metrics.METRIC_COLUMNS`; docs/method.md §6): ``row`` the cycle's
    raw pressure on the grid, ``raw`` and ``seg`` the closed window with ``pad`` samples either
    side, unfiltered and filtered (the same array without a filter).

    The steps of the module docstring, each over the window's slices while they are in the
    cache; the per-cycle constants (the trapped mass m R from the IVC pressure) computed once.
    """
    h, i0, pad, phi0 = prm.h, prm.i0, prm.pad, prm.phi0
    nw = scr.qn.size
    inv2h = 0.5 / h
    imep_net, imep_gross = imep_bar(row, arr.dv, prm.ig0, prm.ig1, h, prm.vd, prm.full)
    # --- the closed window with `pad` samples either side: raw and (filtered) seg
    seg0, segp, segm = seg[pad : pad + nw], seg[pad + 1 : pad + 1 + nw], seg[pad - 1 : pad - 1 + nw]
    raw0, rawp, rawm = raw[pad : pad + nw], raw[pad + 1 : pad + 1 + nw], raw[pad - 1 : pad - 1 + nw]
    vw, dvw = arr.v[i0 : i0 + nw], arr.dv[i0 : i0 + nw]
    p_ivc = seg[pad]
    mass_r = p_ivc * arr.v[i0] / prm.t_ivc  # m R
    qn, qg, qw, cum_n, cum_g = scr.qn, scr.qg, scr.qw, scr.cum_n, scr.cum_g
    eq17_rate(seg0, segp, segm, vw, dvw, mass_r, prm, qn)
    # the peak of the unfiltered rate (cum_g as scratch, filled properly below)
    qpk_raw = -1e300
    if prm.do_filter:
        qpk_raw = unfiltered_peak_rate(raw0, rawp, rawm, seg0, vw, dvw, mass_r, prm, cum_g)
    # --- wall heat (gross = net + wall)
    wall = prm.wall
    if wall == 1:
        areaw, vmw = arr.area[i0 : i0 + nw], arr.v_m055[i0 : i0 + nw]
        pmw = arr.p_mot_shape[i0 : i0 + nw]
        woschni_wall_heat(seg0, vw, areaw, vmw, pmw, p_ivc, mass_r, prm, qw)
    elif wall == 2:
        areaw, lnvw, vpw = arr.area[i0 : i0 + nw], arr.lnv[i0 : i0 + nw], arr.v_pow[i0 : i0 + nw]
        hohenberg_wall_heat(seg0, vw, areaw, lnvw, vpw, mass_r, prm, qw)
    if wall != 0:
        for k in range(nw):
            qg[k] = qn[k] + qw[k]
    # --- the cumulative heat release, its first maximum and the first minimum at or before it;
    # pmax, max dp/dphi, the peak rate: first maxima (as np.argmax), each by a reduction of its
    # own that vectorises
    soc_start = prm.soc_start
    max_n, imax_n, min_n, imin_n = cumulative_extrema(qn, h, soc_start, cum_n)
    if wall != 0 and prm.legacy_gross:
        max_g, imax_g, min_g, imin_g = cumulative_extrema(qg, h, soc_start, cum_g)
        cum_b = cum_g
    else:
        max_g, imax_g, min_g, imin_g = max_n, imax_n, min_n, imin_n
        cum_b = cum_n
    pmax, ipmax = first_argmax(seg0)
    dpmax, idpmax = first_argmax_diff(segp, segm)
    qpk, iqpk = first_argmax(qn)
    if not prm.do_filter:
        qpk_raw = qpk
    ca = np.empty(3)
    ev, evs, frac = scr.ev, scr.ev_sum, prm.soc_fraction
    n_ev = combustion_events(qn, cum_n, soc_start, imax_n, imin_n, h, frac, ev, scr.ev_work)
    event_summary(ev, n_ev, imin_n, evs)
    soc_n = evs[0]
    burn_angles_from_soc(cum_n, soc_n, imin_n, imax_n, min_n, max_n, i0, h, phi0, ca)
    o[17] = phi0 + (i0 + evs[0]) * h
    o[18] = ca[0]
    o[19] = ca[1]
    o[20] = ca[2]
    o[21] = ca[2] - ca[0]
    o[22] = max_n - min_n
    o[16] = max_g - min_g
    if prm.fuel_burn:
        max_f, imax_f, min_f, imin_f = fuel_burn(seg0, segp, segm, vw, dvw, mass_r, arr, prm, scr)
        n_ev = combustion_events(
            scr.qf, scr.cum_f, soc_start, imax_f, imin_f, h, frac, ev, scr.ev_work
        )
        event_summary(ev, n_ev, imin_f, evs)
        burn_angles_from_soc(scr.cum_f, evs[0], imin_f, imax_f, min_f, max_f, i0, h, phi0, ca)
        o[15] = max_f - min_f
    else:
        burn_angles_from_soc(cum_b, soc_n, imin_g, imax_g, min_g, max_g, i0, h, phi0, ca)
        o[15] = o[22]
    # the events of the reported burn (the fuel burn's, else the net analysis's)
    o[10] = phi0 + (i0 + evs[0]) * h
    o[23] = phi0 + (i0 + evs[1]) * h
    for k in range(4):
        o[24 + k] = evs[2 + k]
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
