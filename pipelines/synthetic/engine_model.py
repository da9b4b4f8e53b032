"""Forward single-zone cylinder model with the *analysis's own laws* (double Wiebe heat release,
Woschni wall heat, Brunt gamma(T) or a caller's NASA-coefficient charge), the smooth gas-exchange
model of the open part of the cycle, the crank-angle grid, IMEP and the loss angle.

The synthetic bench's campaigns do not burn this model: they burn
:mod:`pipelines.synthetic.cylinder` (Cantera tables, Hohenberg, blow-by, a burn of pilot, main
and gas of its own). This one stays the analysis-consistent forward model the tests use as a
further truth, the counterpart of the analysis in ``pipelines/combustion/heat_release.py``: the
closed cycle integrates

    dp/dphi = [(gamma - 1) (dQ_gross/dphi - dQ_wall/dphi) - gamma p dV/dphi] / V

which is the paper's Eq. 17 (Heywood, ch. 9, single-zone heat release) solved for dp with the
*gross* heat (net heat plus wall heat), so that Eq. 17 applied to the simulated trace with the same
gamma and wall-heat models returns the injected heat release.

Sources:
- Wiebe, "Brennverlauf und Kreisprozess von Verbrennungsmotoren" (1970), as in Heywood ch. 9:
  x_b = 1 - exp(-a ((phi - phi_0)/dphi)^(m+1)); a = 6.908 gives 99.9 % burnt at phi_0 + dphi.
- Double Wiebe (premixed + diffusion): Miyamoto et al., SAE 850107 (1985).
- gamma(T): Brunt et al., SAE 981052, Eq. 7.
- Wall heat: Woschni, SAE 670931, with the combustion term
  referenced to the motored pressure of the same cycle; per crank degree h A (T - T_w) / (6 N).
- Indicated mean effective pressure: IMEP = W_i / V_d (Heywood, ch. 2).

Crank angle convention as ``pipelines.core.geometry``: 0 = firing TDC, -180 = intake BDC,
+180 = expansion BDC, +-360 = gas-exchange TDC. A full cycle is the half-open range [-360, 360).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
import numpy.typing as npt

from pipelines.core.geometry import (
    CylinderGeometry,
    cylinder_volume_derivative_m3_per_deg,
    cylinder_volume_m3,
)

FloatArray = npt.NDArray[np.float64]
ChargeProperties = Any
"""A charge of NASA coefficients: an object with ``kernel_arrays()`` (cp coefficients (2, 2, 6)
per kg, R_u, R_b), ``enthalpy_arrays()`` (h coefficients (2, 2, 6), h at 298.15 K (2,)) and
``unburned.gas_constant_j_per_kgk``; the tests pass the analysis's charge."""

R_AIR_J_PER_KGK = 287.05
"""Specific gas constant of dry air (ISO 2533)."""
T_REFERENCE_K = 298.15
T_MID_K = 1000.0
"""The NASA 7-coefficient ranges meet at 1000 K."""

WOSCHNI_C1_CLOSED = 2.28
"""Woschni C1 for compression, combustion and expansion (Woschni, SAE 670931)."""
WOSCHNI_C2_M_PER_SK = 3.24e-3
"""Woschni C2 for combustion and expansion, m/(s K), DI engines (Woschni, SAE 670931)."""
CRANK_STEP_DEG = 0.1
"""Step of the synthetic bench's simulated cycles (the pressure between steps is interpolated
linearly)."""


# --------------------------------------------------------------------------------------------
# Heat release: double Wiebe
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DoubleWiebe:
    """Premixed + diffusion heat release (Miyamoto et al., SAE 850107).

    Both Wiebe functions start at ``start_deg``; the premixed one carries
    ``premixed_fraction`` of the heat. ``efficiency_parameter`` is Wiebe's a
    (6.908: 99.9 % burnt at the end of each duration).
    """

    start_deg: float
    premixed_fraction: float
    premixed_duration_deg: float
    premixed_shape: float
    diffusion_duration_deg: float
    diffusion_shape: float
    efficiency_parameter: float = 6.908

    def __post_init__(self) -> None:
        if not 0.0 <= self.premixed_fraction <= 1.0:
            raise ValueError("premixed_fraction must lie in [0, 1]")
        if not (self.premixed_duration_deg > 0 and self.diffusion_duration_deg > 0):
            raise ValueError("Wiebe durations must be positive")
        if not (self.premixed_shape > -1 and self.diffusion_shape > -1):
            raise ValueError("Wiebe shape factors m must exceed -1")
        if not self.efficiency_parameter > 0:
            raise ValueError("Wiebe efficiency parameter a must be positive")


def wiebe_burn_fraction(
    crank_deg: npt.ArrayLike, start_deg: float, duration_deg: float, shape: float, a: float = 6.908
) -> FloatArray:
    """Single Wiebe mass fraction burnt, x = 1 - exp(-a ((phi - phi0)/dphi)^(m+1)), 0 before phi0.

    Wiebe (1970).
    """
    tau = np.clip((np.asarray(crank_deg, dtype=np.float64) - start_deg) / duration_deg, 0.0, None)
    return -np.expm1(-a * tau ** (shape + 1.0))


def wiebe_rate_per_deg(
    crank_deg: npt.ArrayLike, start_deg: float, duration_deg: float, shape: float, a: float = 6.908
) -> FloatArray:
    """dx/dphi of the single Wiebe function [1/deg]: a (m+1)/dphi tau^m exp(-a tau^(m+1))."""
    tau = np.clip((np.asarray(crank_deg, dtype=np.float64) - start_deg) / duration_deg, 0.0, None)
    with np.errstate(divide="ignore", invalid="ignore"):
        rate = a * (shape + 1.0) / duration_deg * tau**shape * np.exp(-a * tau ** (shape + 1.0))
    return np.where(tau > 0.0, rate, 0.0)


def double_wiebe_burn_fraction(crank_deg: npt.ArrayLike, w: DoubleWiebe) -> FloatArray:
    """Cumulative fraction of the heat released, 0..1: f x_premixed + (1 - f) x_diffusion."""
    a = w.efficiency_parameter
    xp = wiebe_burn_fraction(crank_deg, w.start_deg, w.premixed_duration_deg, w.premixed_shape, a)
    xd = wiebe_burn_fraction(crank_deg, w.start_deg, w.diffusion_duration_deg, w.diffusion_shape, a)
    return w.premixed_fraction * xp + (1.0 - w.premixed_fraction) * xd


def double_wiebe_hrr_j_per_deg(
    crank_deg: npt.ArrayLike, w: DoubleWiebe, total_heat_j: float
) -> FloatArray:
    """Heat-release rate dQ/dphi [J/deg] of the double Wiebe carrying ``total_heat_j`` in all."""
    a = w.efficiency_parameter
    rp = wiebe_rate_per_deg(crank_deg, w.start_deg, w.premixed_duration_deg, w.premixed_shape, a)
    rd = wiebe_rate_per_deg(crank_deg, w.start_deg, w.diffusion_duration_deg, w.diffusion_shape, a)
    return total_heat_j * (w.premixed_fraction * rp + (1.0 - w.premixed_fraction) * rd)


# --------------------------------------------------------------------------------------------
# Closed cycle: first law, RK4 at a fixed crank-angle step (numba kernel, all cycles at once)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ClosedCycleResult:
    """Result of :func:`simulate_closed_cycle_pressure_pa`; arrays have the shape of the heat input.

    ``motored_pressure_pa`` is the same cycle without combustion (the Woschni reference).
    """

    crank_deg: FloatArray
    pressure_pa: FloatArray
    temperature_k: FloatArray
    wall_heat_j_per_deg: FloatArray
    trapped_mass_kg: FloatArray | float
    motored_pressure_pa: FloatArray
    gamma_model: str
    wall_heat_model: str


@numba.njit(cache=True, fastmath=True, inline="always")
def _nasa_cv_and_du(
    t: float, cp_coef: FloatArray, h_coef: FloatArray, h_ref: FloatArray, r_u: float, r_b: float
) -> tuple[float, float, float]:
    """(c_v unburned, c_v burned, u_s burned - u_s unburned) at T from per-kg NASA
    coefficients: cp = a0 + a1 T + ... + a4 T^4, h = T (b0 + b1 T + ...) + b5, u_s = h - h_ref
    - R (T - 298.15); the low range below :data:`T_MID_K`."""
    lo = 0 if t < T_MID_K else 1
    cu = cp_coef[0, lo]
    cb = cp_coef[1, lo]
    cv_u = cu[0] + t * (cu[1] + t * (cu[2] + t * (cu[3] + t * cu[4]))) - r_u
    cv_b = cb[0] + t * (cb[1] + t * (cb[2] + t * (cb[3] + t * cb[4]))) - r_b
    a = h_coef[0, lo]
    b = h_coef[1, lo]
    hu = t * (a[0] + t * (a[1] + t * (a[2] + t * (a[3] + t * a[4])))) + a[5]
    hb = t * (b[0] + t * (b[1] + t * (b[2] + t * (b[3] + t * b[4])))) + b[5]
    du = (hb - h_ref[1] - r_b * (t - T_REFERENCE_K)) - (hu - h_ref[0] - r_u * (t - T_REFERENCE_K))
    return cv_u, cv_b, du


@numba.njit(cache=True)
def _gamma_brunt(t: float) -> float:
    # Brunt et al., SAE 981052, Eq. 7 (same as thermodynamics.ratio_of_specific_heats_brunt)
    return 1.338 - 6.0e-5 * t + 1.0e-8 * t * t


@numba.njit(cache=True, fastmath=True)
def _rhs(
    p: float,
    v: float,
    dv: float,
    q: float,
    p_mot: float,
    mass: float,
    gas_r: float,
    gamma_const: float,
    wall: int,
    bore: float,
    sp: float,
    tw: float,
    s_per_deg: float,
    comb_coef: float,
    comp: bool,
    x: float,
    dx: float,
    cp_coef: FloatArray,
    h_coef: FloatArray,
    h_ref: FloatArray,
    r_u: float,
    r_b: float,
) -> tuple[float, float]:
    if comp:  # the charge's composition: R of the burned fraction x (mass mixing)
        rr = r_u + x * (r_b - r_u)
        t = p * v / (mass * rr)
        g = 0.0
    else:
        rr = gas_r
        t = p * v / (mass * gas_r)
        g = gamma_const if gamma_const > 0.0 else _gamma_brunt(t)
    qw = 0.0
    if wall == 1:
        dp_comb = p - p_mot
        if dp_comb < 0.0:
            dp_comb = 0.0
        w = WOSCHNI_C1_CLOSED * sp + comb_coef * dp_comb
        # h = 3.26 B^-0.2 (p/kPa)^0.8 T^-0.55 w^0.8, two powers instead of four
        h = 3.26 * bore**-0.2 * (p * 1e-3 * w) ** 0.8 / t**0.55
        area = 0.5 * np.pi * bore * bore + 4.0 * v / bore
        qw = h * area * (t - tw) * s_per_deg
    if comp:
        # pipelines.combustion.heat_release.fuel_burn_rate_j_per_deg solved for dp/dphi
        cv_u, cv_b, du = _nasa_cv_and_du(t, cp_coef, h_coef, h_ref, r_u, r_b)
        k = (cv_u + x * (cv_b - cv_u)) / rr
        pdv = p * dv
        return ((q - qw - pdv - mass * dx * (du - k * t * (r_b - r_u))) / k - pdv) / v, qw
    return ((g - 1.0) * (q - qw) - g * p * dv) / v, qw


@numba.njit(cache=True, fastmath=True)
def _rk4_closed(
    p0: FloatArray,
    mass: FloatArray,
    comb_coef: FloatArray,
    v: FloatArray,
    dv: FloatArray,
    v_mid: FloatArray,
    dv_mid: FloatArray,
    hrr: FloatArray,
    p_mot: FloatArray,
    h: float,
    gas_r: float,
    gamma_const: float,
    wall: int,
    bore: float,
    sp: float,
    tw: float,
    s_per_deg: float,
    double_step: bool,
    xb: FloatArray,
    dxb: FloatArray,
    comp: bool,
    cp_coef: FloatArray,
    h_coef: FloatArray,
    h_ref: FloatArray,
    r_u: float,
    r_b: float,
) -> tuple[FloatArray, FloatArray]:
    """Classic RK4. ``double_step``: steps of 2h with the odd grid points as the midpoints (the
    heat input is then taken exactly at grid points), the odd points filled by cubic Hermite
    interpolation from p and dp/dphi at their neighbours; else steps of h with midpoint values
    interpolated linearly (heat, motored pressure) or analytic (V, dV). One call site of the
    right-hand side inside the stage loop keeps the compiled code small.

    Long (about 80 lines) on purpose: moving the Hermite fill of the skipped points into a
    second njit function runs as fast (84 vs 85 ms for 162 cycles x 2801 angles) but, under
    fastmath, changes the wall heat at those points by up to 1 ulp, so the synthetic campaign's
    truth_cycles.parquet would no longer be byte-identical to the one written before."""
    n_cyc, n = hrr.shape
    p_out = np.empty((n_cyc, n))
    qw_out = np.empty((n_cyc, n))
    deriv = np.empty(n)
    filled = np.zeros(n, dtype=np.bool_)
    for c in range(n_cyc):
        m = mass[c]
        cc = comb_coef[c]
        filled[:] = False
        p = p0[c]
        i = 0
        while True:
            # states of the 4 stages of one step from grid point i (the last point: stage 0 only)
            last = i >= n - 1
            two = double_step and i + 2 <= n - 1
            k_end = i + 2 if two else i + 1
            hh = 2.0 * h if two else h
            acc = 0.0
            k_prev = 0.0
            for stage in range(1 if last else 4):
                if stage == 0:
                    pp, vv, dvv, qq, pm = p, v[i], dv[i], hrr[c, i], p_mot[c, i]
                    xx, dxx = xb[c, i], dxb[c, i]
                elif stage < 3:
                    pp = p + 0.5 * hh * k_prev
                    if two:
                        vv, dvv, qq, pm = v[i + 1], dv[i + 1], hrr[c, i + 1], p_mot[c, i + 1]
                        xx, dxx = xb[c, i + 1], dxb[c, i + 1]
                    else:
                        vv, dvv = v_mid[i], dv_mid[i]
                        qq = 0.5 * (hrr[c, i] + hrr[c, i + 1])
                        pm = 0.5 * (p_mot[c, i] + p_mot[c, i + 1])
                        xx = 0.5 * (xb[c, i] + xb[c, i + 1])
                        dxx = 0.5 * (dxb[c, i] + dxb[c, i + 1])
                else:
                    pp = p + hh * k_prev
                    vv, dvv, qq, pm = v[k_end], dv[k_end], hrr[c, k_end], p_mot[c, k_end]
                    xx, dxx = xb[c, k_end], dxb[c, k_end]
                k_prev, qw = _rhs(
                    pp, vv, dvv, qq, pm, m, gas_r, gamma_const, wall, bore, sp, tw, s_per_deg, cc,
                    comp, xx, dxx, cp_coef, h_coef, h_ref, r_u, r_b,
                )  # fmt: skip
                if stage == 0:
                    p_out[c, i] = p
                    qw_out[c, i] = qw
                    deriv[i] = k_prev
                    filled[i] = True
                acc += k_prev if (stage == 0 or stage == 3) else 2.0 * k_prev
            if last:
                break
            p = p + hh / 6.0 * acc
            i = k_end
        for j in range(1, n - 1):
            if not filled[j]:
                # cubic Hermite at the midpoint of [j-1, j+1] (spacing 2h)
                pj = 0.5 * (p_out[c, j - 1] + p_out[c, j + 1]) + 0.25 * h * (
                    deriv[j - 1] - deriv[j + 1]
                )
                p_out[c, j] = pj
                _, qwj = _rhs(
                    pj, v[j], dv[j], hrr[c, j], p_mot[c, j], m, gas_r, gamma_const, wall, bore,
                    sp, tw, s_per_deg, cc, comp, xb[c, j], dxb[c, j], cp_coef, h_coef, h_ref,
                    r_u, r_b,
                )  # fmt: skip
                qw_out[c, j] = qwj
    return p_out, qw_out


def _uniform_step_deg(crank_deg: FloatArray) -> float:
    if crank_deg.ndim != 1 or crank_deg.size < 2:
        raise ValueError("crank_deg must be a 1-D grid of at least two angles")
    d = np.diff(crank_deg)
    h = float(d.mean())
    if not (h > 0 and np.allclose(d, h, rtol=1e-6, atol=1e-9)):
        raise ValueError("crank_deg must be uniform and increasing (fixed-step RK4)")
    return h


def _first_index(inverse: npt.NDArray[np.intp], n_unique: int) -> npt.NDArray[np.intp]:
    first = np.full(n_unique, -1, dtype=np.intp)
    first[inverse[::-1]] = np.arange(inverse.size)[::-1]
    return first


@dataclass(frozen=True)
class _ClosedCycleInputs:
    """The checked inputs of :func:`simulate_closed_cycle_pressure_pa`, heat as (k, n)."""

    crank_deg: FloatArray
    step_deg: float
    hrr: FloatArray
    p0: FloatArray
    t0: FloatArray
    squeeze: bool
    """The heat input was 1-D: return arrays of one cycle."""


def _closed_cycle_inputs(
    crank_deg: npt.ArrayLike,
    p_ivc_pa: float | npt.ArrayLike,
    t_ivc_k: float | npt.ArrayLike,
    gross_hrr_j_per_deg: npt.ArrayLike,
    gamma: float | None,
    wall_heat: str | None,
) -> _ClosedCycleInputs:
    """Check the arguments of :func:`simulate_closed_cycle_pressure_pa` and bring the heat input
    to (cycles x angles) and the IVC state to one value per cycle."""
    phi = np.asarray(crank_deg, dtype=np.float64)
    h = _uniform_step_deg(phi)
    hrr_in = np.asarray(gross_hrr_j_per_deg, dtype=np.float64)
    if hrr_in.shape[-1] != phi.size:
        raise ValueError("gross_hrr_j_per_deg must have one value per crank angle")
    hrr = np.atleast_2d(hrr_in)
    if hrr.ndim != 2:
        raise ValueError("gross_hrr_j_per_deg must be 1-D or 2-D (cycles x angles)")
    n_cyc = hrr.shape[0]
    p0 = np.broadcast_to(np.asarray(p_ivc_pa, dtype=np.float64), (n_cyc,)).copy()
    t0 = np.broadcast_to(np.asarray(t_ivc_k, dtype=np.float64), (n_cyc,)).copy()
    if not (np.all(p0 > 0) and np.all(t0 > 0)):
        raise ValueError("IVC pressure and temperature must be positive")
    if wall_heat not in (None, "woschni"):
        raise ValueError(f"unknown wall-heat model {wall_heat!r} (use 'woschni' or None)")
    if gamma is not None and not gamma > 1.0:
        raise ValueError("a constant gamma must exceed 1")
    return _ClosedCycleInputs(phi, h, hrr, p0, t0, hrr_in.ndim == 1)


def _motored_reference_pa(
    p0: FloatArray,
    t0: FloatArray,
    mass: FloatArray,
    volumes: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    tail: tuple[float, float, float, int, float, float, float, float, bool],
    comp_tail: tuple,  # type: ignore[type-arg]
) -> FloatArray:
    """The motored pressure of every cycle (the Woschni reference): one run per distinct IVC
    state, shared by the cycles that have it. ``volumes`` = (V, dV, V_mid, dV_mid), ``tail`` the
    trailing arguments of :func:`_rk4_closed` from the step on."""
    states, inverse = np.unique(np.stack([p0, t0]), axis=1, return_inverse=True)
    inverse = np.ravel(inverse)
    n_u = states.shape[1]
    zeros = np.zeros((n_u, volumes[0].size))
    first = _first_index(inverse, n_u)
    p_mot_u, _ = _rk4_closed(
        p0[first], mass[first], np.zeros(n_u), *volumes, zeros, zeros, *tail, zeros, zeros,
        *comp_tail,
    )  # fmt: skip
    return p_mot_u[inverse]


def _composition_inputs(
    charge: ChargeProperties | None, hrr: FloatArray, h: float
) -> tuple[tuple, FloatArray, FloatArray]:  # type: ignore[type-arg]
    """The kernel's composition arguments (flag, cp and enthalpy coefficients, h_ref, R_u, R_b)
    and the burned fraction x and dx/dphi of every cycle from its heat input: x = Q(phi)/Q_total
    (trapezoid), dx/dphi = (dQ/dphi)/Q_total; zeros for a motored cycle or without a charge."""
    xb = np.zeros_like(hrr)
    dxb = np.zeros_like(hrr)
    if charge is None:
        z = np.zeros((2, 2, 6))
        return (False, z, z, np.zeros(2), 0.0, 0.0), xb, dxb
    cum = np.concatenate(
        [np.zeros((hrr.shape[0], 1)), np.cumsum(0.5 * h * (hrr[:, 1:] + hrr[:, :-1]), axis=1)],
        axis=1,
    )
    total = cum[:, -1:]
    fired = total[:, 0] > 0.0
    xb[fired] = cum[fired] / total[fired]
    dxb[fired] = hrr[fired] / total[fired]
    cp_coef, r_u, r_b = charge.kernel_arrays()
    h_coef, h_ref = charge.enthalpy_arrays()
    return (True, cp_coef, h_coef, h_ref, r_u, r_b), xb, dxb


def simulate_closed_cycle_pressure_pa(
    geometry: CylinderGeometry,
    crank_deg: npt.ArrayLike,
    p_ivc_pa: float | npt.ArrayLike,
    t_ivc_k: float | npt.ArrayLike,
    gross_hrr_j_per_deg: npt.ArrayLike,
    speed_rpm: float,
    *,
    gamma: float | None = None,
    wall_heat: str | None = "woschni",
    wall_temperature_k: float = 450.0,
    gas_constant_j_per_kgk: float = R_AIR_J_PER_KGK,
    double_step: bool = True,
    charge: ChargeProperties | None = None,
) -> ClosedCycleResult:
    """Integrate the single-zone first law over the closed part of the cycle (IVC to EVO).

    dp/dphi = [(gamma - 1)(dQ_gross - dQ_wall) - gamma p dV] / V  (Eq. 17 solved for dp, Heywood
    ch. 9), classic RK4 at a fixed step. ``double_step`` (default): steps of twice the grid
    step with the odd grid points as RK4 midpoints (the heat input is used exactly where it is
    given), the odd points filled by cubic Hermite interpolation from p and dp/dphi; else steps
    of the grid step with linearly interpolated midpoint heat. V and dV/dphi are analytic.

    - ``crank_deg``: uniform grid starting at IVC and ending at EVO (or anywhere closed).
    - ``gross_hrr_j_per_deg``: shape (n,) or (k, n) for k cycles integrated at once; ``p_ivc_pa``
      and ``t_ivc_k`` scalars or shape (k,). The trapped mass is p V / (R T) at the first angle.
    - ``gamma``: None -> Brunt gamma(T) with T = p V / (m R); a number -> that constant.
    - ``wall_heat``: "woschni" (C1 = 2.28, C2 = 3.24e-3 with the motored pressure of the same
      cycle and the IVC state as reference) or None (adiabatic). Wall heat per degree
      h A (T - T_w) / (6 N), A = two end faces plus the exposed liner.
    - ``charge``: a charge of NASA coefficients (:data:`ChargeProperties`): then the
      first law of :func:`pipelines.combustion.heat_release.fuel_burn_rate_j_per_deg` with the
      NASA caloric data of the unburned charge and the lean products mixed by the burned
      fraction x = Q(phi)/Q_total of each cycle's heat input (dx/dphi = dQ/dphi / Q_total),
      R = (1 - x) R_u + x R_b, the trapped mass p V / (R_u T) (``gamma`` and
      ``gas_constant_j_per_kgk`` unused). The same law as the analysis's fuel burn.
    """
    inp = _closed_cycle_inputs(crank_deg, p_ivc_pa, t_ivc_k, gross_hrr_j_per_deg, gamma, wall_heat)
    phi, h, p0, t0 = inp.crank_deg, inp.step_deg, inp.p0, inp.t0
    v = cylinder_volume_m3(geometry, phi)
    dv = cylinder_volume_derivative_m3_per_deg(geometry, phi)
    mid = phi[:-1] + 0.5 * h
    v_mid = cylinder_volume_m3(geometry, mid)
    dv_mid = cylinder_volume_derivative_m3_per_deg(geometry, mid)
    r_mass = (
        charge.unburned.gas_constant_j_per_kgk if charge is not None else gas_constant_j_per_kgk
    )
    mass = np.array([pi * v[0] / (r_mass * ti) for pi, ti in zip(p0, t0, strict=True)])
    wall = 1 if wall_heat == "woschni" else 0
    sp = 2.0 * geometry.stroke_m * speed_rpm / 60.0
    s_per_deg = 1.0 / (6.0 * speed_rpm)
    # Woschni combustion term: C2 V_d T_r / (p_r V_r), reference state at IVC
    comb = WOSCHNI_C2_M_PER_SK * geometry.displacement_m3 * t0 / (p0 * v[0])
    g_const = -1.0 if gamma is None else float(gamma)
    volumes = (v, dv, v_mid, dv_mid)
    tail = (
        h, gas_constant_j_per_kgk, g_const, wall, geometry.bore_m, sp, wall_temperature_k,
        s_per_deg, double_step,
    )  # fmt: skip
    comp_tail, xb, dxb = _composition_inputs(charge, inp.hrr, h)
    p_mot = _motored_reference_pa(p0, t0, mass, volumes, tail, comp_tail)
    p, qw = _rk4_closed(p0, mass, comb, *volumes, inp.hrr, p_mot, *tail, xb, dxb, *comp_tail)
    if charge is None:
        temp = p * v / (mass[:, None] * gas_constant_j_per_kgk)
    else:
        r_u, r_b = comp_tail[4], comp_tail[5]
        temp = p * v / (mass[:, None] * (r_u + xb * (r_b - r_u)))
    squeeze = inp.squeeze
    return ClosedCycleResult(
        crank_deg=phi,
        pressure_pa=p[0] if squeeze else p,
        temperature_k=temp[0] if squeeze else temp,
        wall_heat_j_per_deg=qw[0] if squeeze else qw,
        trapped_mass_kg=float(mass[0]) if squeeze else mass,
        motored_pressure_pa=p_mot[0] if squeeze else p_mot,
        gamma_model="composition"
        if charge is not None
        else ("brunt" if gamma is None else f"constant {gamma:g}"),
        wall_heat_model=wall_heat or "none",
    )


# --------------------------------------------------------------------------------------------
# Open part of the cycle (gas exchange) and the full 720 degree cycle
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GasExchange:
    """Valve events and manifold state of the smooth gas-exchange model (assumed, typical of a
    2-valve turbo-diesel: IVC 34 deg ABDC, EVO 46 deg BBDC)."""

    intake_pressure_pa: float
    exhaust_pressure_pa: float
    intake_temperature_k: float
    ivc_deg: float = -146.0
    evo_deg: float = 134.0
    residual_heating_k: float = 25.0
    """Charge temperature rise from intake manifold to IVC (residual gas and wall heating)."""
    ivc_compression_exponent: float = 0.25
    """Pressure rise from BDC to IVC while the valve still admits flow, p ~ V^-k (k << n)."""
    intake_depression_fraction: float = 0.03
    """Peak intake-stroke depression, fraction of the manifold pressure (at peak piston speed)."""
    exhaust_push_fraction: float = 0.04
    """Peak exhaust-stroke over-pressure, fraction of the exhaust pressure."""
    blowdown_constant_deg: float = 14.0
    overlap_half_width_deg: float = 15.0

    @property
    def ivc_temperature_k(self) -> float:
        return self.intake_temperature_k + self.residual_heating_k


def ivc_pressure_pa(geometry: CylinderGeometry, gx: GasExchange) -> float:
    """Pressure at IVC: intake pressure at BDC raised by the late-intake compression p ~ V^-k."""
    v_bdc = float(cylinder_volume_m3(geometry, -180.0))
    v_ivc = float(cylinder_volume_m3(geometry, gx.ivc_deg))
    return gx.intake_pressure_pa * (v_bdc / v_ivc) ** gx.ivc_compression_exponent


def _smoothstep(x: FloatArray) -> FloatArray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def gas_exchange_pressure_pa(
    geometry: CylinderGeometry,
    crank_deg: npt.ArrayLike,
    gx: GasExchange,
    evo_pressure_pa: float | npt.ArrayLike,
) -> FloatArray:
    """Smooth, plausible pressure of the open part of the cycle (outside [IVC, EVO]).

    - blowdown after EVO: p = p_stroke + (p_EVO - p_stroke(EVO)) exp(-(phi - EVO)/tau);
    - exhaust stroke: p_exh (1 + k_ex u^2), intake stroke: p_int (1 - k_in u^2), with u the piston
      velocity normalised to its peak (quasi-steady orifice flow, dp ~ velocity^2);
    - valve overlap: a smoothstep blend through (p_exh + p_int)/2 at gas-exchange TDC (+-360);
    - BDC to IVC: p_int (V_BDC / V)^k, continuous with :func:`ivc_pressure_pa`.
    Angles inside [IVC, EVO] get NaN (that is the closed cycle's part). ``evo_pressure_pa`` a
    scalar (result (n,)) or shape (k,) for k cycles (result (k, n)).
    """
    phi = np.asarray(crank_deg, dtype=np.float64)
    phi = (phi + 360.0) % 720.0 - 360.0  # into [-360, 360)
    p_evo = np.asarray(evo_pressure_pa, dtype=np.float64)[..., None]
    dv = cylinder_volume_derivative_m3_per_deg(geometry, phi)
    u2 = dv / np.max(np.abs(cylinder_volume_derivative_m3_per_deg(geometry, np.arange(0, 180.0))))
    u2 = u2 * u2
    p_int, p_exh = gx.intake_pressure_pa, gx.exhaust_pressure_pa
    p_mid = 0.5 * (p_int + p_exh)
    w = gx.overlap_half_width_deg
    # exhaust side (EVO .. 360)
    p_ex_stroke = p_exh * (1.0 + gx.exhaust_push_fraction * u2 * (phi > 180.0))
    s_ex = _smoothstep((phi - (360.0 - w)) / w)
    p_ex_stroke = p_ex_stroke * (1.0 - s_ex) + p_mid * s_ex
    p_at_evo = p_exh  # dv term at EVO lies in the expansion stroke: no push there
    blow = (p_evo - p_at_evo) * np.exp(
        -np.clip(phi - gx.evo_deg, 0.0, None) / gx.blowdown_constant_deg
    )
    p_exhaust_side = p_ex_stroke + blow
    # intake side (-360 .. IVC)
    p_in_stroke = p_int * (1.0 - gx.intake_depression_fraction * u2 * (phi < -180.0))
    s_in = _smoothstep((phi + 360.0) / w)
    p_in_stroke = p_mid * (1.0 - s_in) + p_in_stroke * s_in
    v_bdc = float(cylinder_volume_m3(geometry, -180.0))
    late = p_int * (v_bdc / cylinder_volume_m3(geometry, phi)) ** gx.ivc_compression_exponent
    p_intake_side = np.where(phi < -180.0, p_in_stroke, late)
    out = np.where(phi >= gx.evo_deg, p_exhaust_side, p_intake_side)
    out = np.where((phi > gx.ivc_deg) & (phi < gx.evo_deg), np.nan, out)
    return out[0] if np.ndim(evo_pressure_pa) == 0 else out


@dataclass(frozen=True)
class FullCycleResult:
    """A complete cycle on ``crank_deg`` = [-360, 360) at a uniform step; arrays (n,) or (k, n)."""

    crank_deg: FloatArray
    pressure_pa: FloatArray
    gross_hrr_j_per_deg: FloatArray
    closed: ClosedCycleResult
    gas_exchange: GasExchange
    ivc_index: int
    evo_index: int


def full_cycle_grid_deg(step_deg: float = 0.1) -> FloatArray:
    """The uniform grid [-360, 360) of one 720 degree cycle."""
    n = round(720.0 / step_deg)
    if not np.isclose(n * step_deg, 720.0):
        raise ValueError("the crank step must divide 720 degrees")
    return -360.0 + step_deg * np.arange(n)


def simulate_full_cycle_pressure_pa(
    geometry: CylinderGeometry,
    speed_rpm: float,
    gx: GasExchange,
    gross_hrr_j_per_deg: npt.ArrayLike,
    *,
    step_deg: float = 0.1,
    gamma: float | None = None,
    wall_heat: str | None = "woschni",
    wall_temperature_k: float = 450.0,
    charge: ChargeProperties | None = None,
) -> FullCycleResult:
    """Closed cycle (IVC..EVO, :func:`simulate_closed_cycle_pressure_pa`) joined to the gas-exchange
    model; ``gross_hrr_j_per_deg`` on :func:`full_cycle_grid_deg` (n,) or (k, n). Heat released
    outside IVC..EVO is ignored (keep the Wiebe functions inside it)."""
    phi = full_cycle_grid_deg(step_deg)
    hrr = np.asarray(gross_hrr_j_per_deg, dtype=np.float64)
    if hrr.shape[-1] != phi.size:
        raise ValueError("gross_hrr_j_per_deg must be on full_cycle_grid_deg(step_deg)")
    i_ivc = round((gx.ivc_deg + 360.0) / step_deg)
    i_evo = round((gx.evo_deg + 360.0) / step_deg)
    if not np.isclose(phi[i_ivc], gx.ivc_deg) or not np.isclose(phi[i_evo], gx.evo_deg):
        raise ValueError("IVC and EVO must lie on the crank grid")
    closed = simulate_closed_cycle_pressure_pa(
        geometry,
        phi[i_ivc : i_evo + 1],
        ivc_pressure_pa(geometry, gx),
        gx.ivc_temperature_k,
        hrr[..., i_ivc : i_evo + 1],
        speed_rpm,
        gamma=gamma,
        wall_heat=wall_heat,
        wall_temperature_k=wall_temperature_k,
        charge=charge,
    )
    p_closed = np.atleast_2d(closed.pressure_pa)
    n_cyc = p_closed.shape[0]
    p = np.empty((n_cyc, phi.size))
    open_mask = (phi < gx.ivc_deg) | (phi > gx.evo_deg)
    p[:, open_mask] = gas_exchange_pressure_pa(geometry, phi[open_mask], gx, p_closed[:, -1])
    p[:, i_ivc : i_evo + 1] = p_closed
    hrr_out = np.where(open_mask, 0.0, hrr)
    return FullCycleResult(
        crank_deg=phi,
        pressure_pa=p[0] if hrr.ndim == 1 else p,
        gross_hrr_j_per_deg=hrr_out,
        closed=closed,
        gas_exchange=gx,
        ivc_index=i_ivc,
        evo_index=i_evo,
    )


def indicated_mean_effective_pressure_pa(
    geometry: CylinderGeometry,
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    *,
    gross: bool = False,
) -> FloatArray:
    """IMEP = (closed integral of p dV) / V_d (Heywood ch. 2), trapezoid rule in V.

    Net: over the whole 720 degree grid (closed by joining the last sample to the first); gross:
    over -180..180 only (compression and expansion strokes). ``pressure_pa`` (n,) or (k, n).
    """
    phi = np.asarray(crank_deg, dtype=np.float64)
    p = np.asarray(pressure_pa, dtype=np.float64)
    if gross:
        sel = (phi >= -180.0 - 1e-9) & (phi <= 180.0 + 1e-9)
        phi, p = phi[sel], p[..., sel]
        v = cylinder_volume_m3(geometry, phi)
    else:
        v = cylinder_volume_m3(geometry, phi)
        v = np.append(v, v[0])
        p = np.concatenate([p, p[..., :1]], axis=-1)
    work = np.sum(0.5 * (p[..., 1:] + p[..., :-1]) * np.diff(v), axis=-1)
    return work / geometry.displacement_m3


def thermodynamic_loss_angle_deg(crank_deg: npt.ArrayLike, pressure_pa: npt.ArrayLike) -> float:
    """Angle by which the motored pressure peak precedes TDC [deg, positive = before TDC].

    The peak is located by a parabola through the largest sample and its neighbours (sub-step).
    """
    phi = np.asarray(crank_deg, dtype=np.float64)
    p = np.asarray(pressure_pa, dtype=np.float64)
    i = int(np.argmax(p))
    if i == 0 or i == p.size - 1:
        raise ValueError("the pressure peak lies at the edge of the grid")
    y0, y1, y2 = p[i - 1], p[i], p[i + 1]
    offset = 0.5 * (y0 - y2) / (y0 - 2.0 * y1 + y2)
    peak_deg = phi[i] + offset * (phi[i + 1] - phi[i])
    return float(-peak_deg)
