"""Thermodynamic loss angle of a motored cycle, estimated from the motored pressure alone
(docs/method.md §5.2): :func:`estimate_loss_angle` and its result :class:`LossAngleEstimate`.

The method is Tunestål's heat-release shaping (P. Tunestål, "TDC offset estimation from motored
cylinder pressure data based on heat release shaping", Oil & Gas Science and Technology 66 (2011)
705-716): TDC is the angle at which the apparent heat release of the motored cycle looks most like
a wall heat loss. Tunestål takes the heat-loss power as constant in a narrow window about TDC; here
its shape is Hohenberg's correlation (SAE 790825) with a fitted scale, because on the tests'
forward models the constant shape underestimates the loss angle by about 40 %: near TDC a constant
heat loss and a TDC offset change the apparent heat release alike, and only the shape over the
window tells them apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pipelines.core.gas_properties import air
from pipelines.core.geometry import (
    CylinderGeometry,
    cylinder_volume_derivative_m3_per_deg,
    cylinder_volume_m3,
)
from pipelines.core.thermodynamics import (
    combustion_chamber_area_m2,
    hohenberg_heat_transfer_coefficient_w_per_m2k,
    mean_piston_speed_m_per_s,
)

FloatArray = npt.NDArray[np.float64]

LOSS_ANGLE_METHOD = "heat-release shaping (Tunestal 2011) with Hohenberg's heat-loss shape"
"""The name the warehouse records for :func:`estimate_loss_angle` (``loss_angle_method``)."""

HALF_WIDTH_DEG = 30.0
"""Half width of the fitted window about the motored peak [deg]: wide enough for the heat loss's
shape to separate it from a TDC offset, narrow enough to stay clear of the valve events (the
tests' forward models give the same angle within 0.01 deg at 30 and 60 deg)."""

SEARCH_DEG: tuple[float, float] = (-1.0, 4.0)
"""The TDC searched between the peak + these bounds [deg]; an optimum at a bound is refused."""

SMOOTHING_DEG = 4.0
"""Width of the Savitzky-Golay filter (cubic) that smooths the pressure and gives its derivative
[deg] (a motored trace is smooth over degrees; on the synthetic bench's 6-cycle mean the raw
difference quotient biased the estimate by +0.1 deg)."""

MIN_LOSS_ANGLE_DEG = -0.1
"""The least loss angle accepted [deg]: heat loss and blow-by delay nothing, so TDC lies at or
after the peak; -0.1 leaves room for the noise of a flat peak."""

WALL_TEMPERATURE_K = 420.0
"""Wall temperature of the heat-loss shape [K]. Only the shape depends on it (the scale is
fitted): 400 K or 450 K moves the forward models' estimate by 0.01-0.02 deg."""


@dataclass(frozen=True)
class LossAngleEstimate:
    """TDC of a motored cycle by :func:`estimate_loss_angle`: ``loss_angle_deg`` = TDC - peak
    [deg, positive: the peak precedes TDC], ``tdc_deg`` and ``peak_deg`` in the input's angle
    frame; ``heat_loss_scale`` the fitted multiple of Hohenberg's wall heat, ``gamma_shift`` the
    gas's fitted ratio of specific heats less dry air's (first order), ``rms_residual_j_per_deg`` the fit's
    residual."""

    loss_angle_deg: float
    tdc_deg: float
    peak_deg: float
    heat_loss_scale: float
    gamma_shift: float
    rms_residual_j_per_deg: float


def _peak_deg(phi: FloatArray, p: FloatArray, half_width_deg: float = 2.0) -> float:
    """Vertex of the least-squares parabola within +-half_width_deg of the largest sample."""
    i = int(np.argmax(p))
    sel = np.abs(phi - phi[i]) <= half_width_deg
    c2, c1, _ = np.polyfit(phi[sel] - phi[i], p[sel], 2)
    return float(phi[i] - c1 / (2.0 * c2))


def estimate_loss_angle(
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    geometry: CylinderGeometry,
    *,
    speed_rpm: float,
    trapped_mass_kg: float,
    half_width_deg: float = HALF_WIDTH_DEG,
    wall_temperature_k: float = WALL_TEMPERATURE_K,
) -> LossAngleEstimate:
    """TDC of a motored cycle (pegged absolute ``pressure_pa`` on an ascending ``crank_deg`` grid
    whose reference is arbitrary, the peak anywhere inside it) by heat-release shaping.

    For a trial TDC angle t the volume is V(phi - t), the temperature T = p V / (m R) of the
    ``trapped_mass_kg`` m of air, gamma(T) = cp/cv of dry air (NASA polynomials, gas_properties),
    and the apparent heat release rate (Eq. 17)
    dQ/dphi = gamma/(gamma-1) p dV/dphi + 1/(gamma-1) V dp/dphi. Over +-``half_width_deg`` about the
    peak it is fitted by linear least squares as -C s(phi) + g d(pV)/dphi / (gamma-1)^2 with
    s = h A (T - T_w) / (6 N) Hohenberg's wall heat per degree (h by Hohenberg, SAE 790825, A the
    chamber area, T_w = ``wall_temperature_k``): C scales the heat loss, g is a shift of gamma
    (first order). The TDC is the t of the least residual (searched over the peak + SEARCH_DEG at
    0.01 deg, refined by a parabola), after Tunestål (2011), whose heat loss is constant in the
    window. Raises ValueError when the optimum lies at a bound of the search or the loss angle is
    below MIN_LOSS_ANGLE_DEG (TDC before the peak). A trace without heat loss (a pure polytropic)
    gives C ~ 0 and its TDC at its peak.
    """
    phi: FloatArray = np.asarray(crank_deg, dtype=np.float64)
    p: FloatArray = np.asarray(pressure_pa, dtype=np.float64)
    if phi.ndim != 1 or phi.shape != p.shape or phi.size < 10:
        raise ValueError("crank_deg and pressure_pa must be one-dimensional and of one length")
    peak = _peak_deg(phi, p)
    step = float(np.median(np.diff(phi)))
    if not np.allclose(np.diff(phi), step, rtol=1e-6, atol=1e-9):
        raise ValueError("crank_deg must be a uniform grid")
    # smoothed pressure and its derivative (noise in dp/dphi would bias the fit)
    n_win = 2 * round(0.5 * SMOOTHING_DEG / step) + 1
    if n_win > 4:
        from scipy.signal import savgol_filter  # (~1.6 s to import: only where it is used)

        dp: FloatArray = np.asarray(savgol_filter(p, n_win, 3, deriv=1, delta=step), np.float64)
        p = np.asarray(savgol_filter(p, n_win, 3), dtype=np.float64)
    else:
        dp = np.asarray(np.gradient(p, phi), dtype=np.float64)
    sel = np.abs(phi - peak) <= half_width_deg
    if phi[sel].size < 20 or phi[0] > peak - half_width_deg or phi[-1] < peak + half_width_deg:
        raise ValueError(f"the grid does not cover +-{half_width_deg:g} deg about the peak")
    idx = np.flatnonzero(sel)
    ps = np.asarray(p[idx], dtype=np.float64)
    dps = np.asarray(dp[idx], dtype=np.float64)
    ph = np.asarray(phi[idx], dtype=np.float64)
    gas = air()
    r_gas = gas.gas_constant_j_per_kgk
    piston_speed = mean_piston_speed_m_per_s(geometry.stroke_m, speed_rpm)

    def fit(tdc: float) -> tuple[float, FloatArray]:
        v = np.asarray(cylinder_volume_m3(geometry, ph - tdc), dtype=np.float64)
        dv = np.asarray(cylinder_volume_derivative_m3_per_deg(geometry, ph - tdc), dtype=np.float64)
        t: FloatArray = ps * v / (trapped_mass_kg * r_gas)
        cp = np.asarray(gas.cp_j_per_kgk(t), dtype=np.float64)
        g = cp / (cp - r_gas)
        dq = g / (g - 1.0) * ps * dv + v * dps / (g - 1.0)
        h = hohenberg_heat_transfer_coefficient_w_per_m2k(ps, t, v, piston_speed)
        shape = h * combustion_chamber_area_m2(geometry.bore_m, v) * (t - wall_temperature_k)
        a = np.stack(
            [-shape / (6.0 * speed_rpm), -(ps * dv + v * dps) / (g - 1.0) ** 2], axis=1
        ).astype(np.float64)
        coef: FloatArray = np.asarray(
            np.linalg.lstsq(a, np.asarray(dq, dtype=np.float64), rcond=None)[0], dtype=np.float64
        )
        res = dq - a @ coef
        return float(res @ res), coef

    trials = peak + np.arange(SEARCH_DEG[0], SEARCH_DEG[1] + 1e-9, 0.01)
    cost = np.array([fit(float(t))[0] for t in trials])
    k = int(np.argmin(cost))
    if k == 0 or k == trials.size - 1:
        raise ValueError(
            f"no TDC within {SEARCH_DEG[0]:+g}..{SEARCH_DEG[1]:+g} deg of the motored peak: the "
            "apparent heat release is not a heat loss there"
        )
    y0, y1, y2 = cost[k - 1 : k + 2]
    tdc = float(trials[k] + 0.005 * (y0 - y2) / (y0 - 2.0 * y1 + y2))
    best, coef = fit(tdc)
    if tdc - peak < MIN_LOSS_ANGLE_DEG:
        raise ValueError(
            f"TDC {peak - tdc:.2f} deg before the motored peak (below {MIN_LOSS_ANGLE_DEG:g} "
            "deg): heat loss and blow-by put the peak before TDC, never after"
        )
    return LossAngleEstimate(
        loss_angle_deg=tdc - peak,
        tdc_deg=tdc,
        peak_deg=peak,
        heat_loss_scale=float(coef[0]),
        gamma_shift=float(-coef[1]),
        rms_residual_j_per_deg=float(np.sqrt(best / float(idx.size))),
    )
