"""Wall heat calibrated on the motored cycle (docs/method.md §6, "Wall heat calibrated on the
motored recording"): :func:`motored_wall_heat_scale` and :func:`wall_heat_scale_at_speed`.

A motored cycle releases no heat, so its gross heat release must close: the first law of the
closed part gives Q_net(EVO) = -Q_wall - Q_blow-by, and with the wall heat of the analysis
scaled by s the cumulative gross heat release at EVO is N + s W = 0 (N the cumulative of the
first law without wall heat, W the wall heat of the unscaled correlation, both from IVC to EVO),

    s = -N / W.

This is the customary calibration of a heat-transfer correlation's coefficient on motored data
(Heywood, *Internal Combustion Engine Fundamentals*, §12.4: Woschni's C1 itself was fitted on
motored energy balances; Chang et al., SAE 2004-01-2996, scale Woschni's coefficient so the
measured heat flux closes; Tunestål 2011, the loss angle of :mod:`.loss_angle`, fits the same
heat-loss scale on the motored trace). The scale carries what the correlation misses in
this engine: the chamber's real area (a bowl in the piston), the coefficient, and the
blow-by (an energy loss the single-zone analysis cannot tell from wall heat). The wall
temperature stays the configured one: a motored engine's walls are cooler than a fired one's
(Heywood §12.6), so only the coefficient is carried from the motored point to the fired ones.
The fired points take the scale of the motored recordings at their speed, linearly interpolated
between the recorded speeds and held constant beyond them (Woschni's and Hohenberg's velocity
terms already carry the speed; the scale's change with speed is what is interpolated).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pipelines.combustion.heat_release import (
    HeatReleaseConfig,
    fuel_burn_heat_release,
    grid_step_deg,
    window_indices,
)
from pipelines.core.gas_properties import ChargeProperties
from pipelines.core.geometry import CylinderGeometry

FloatArray = npt.NDArray[np.float64]

SCALE_BAND: tuple[float, float] = (0.25, 4.0)
"""The calibrated scales accepted: a correlation off by more than a factor of four says the
motored recording (its pegging, its TDC, its gain) is wrong, not the correlation (Heywood §12.4:
the published correlations agree within some +-50 % on one engine)."""

WALL_TEMPERATURE_BAND_K: tuple[float, float] = (300.0, 600.0)
"""The fitted motored wall temperatures accepted [K]: between the coolant's cold start and a
fired piston crown (Heywood §12.6); outside it the fit has taken up a pressure error."""

T_WALL_A_K, T_WALL_B_K = 400.0, 500.0
"""The two wall temperatures the correlation is evaluated at to split it into a - T_w b [K]
(any two distinct values give the same split)."""


@dataclass(frozen=True)
class WallHeatCalibration:
    """The wall heat of one motored cycle (:func:`motored_wall_heat_scale`): ``scale`` C, the
    multiple of the configured correlation, and ``wall_temperature_k`` T_w of the motored walls
    fitted together; ``net_heat_j`` N(EVO) (the first law without wall heat, IVC to EVO,
    negative for a real engine), ``wall_heat_j`` the fitted wall heat IVC to EVO,
    ``rms_residual_j`` the fit's residual of the cumulative gross heat release, ``speed_rpm``
    the recording's speed."""

    scale: float
    wall_temperature_k: float
    net_heat_j: float
    wall_heat_j: float
    rms_residual_j: float
    speed_rpm: float


def _cumulative_j(q: FloatArray, step_deg: float) -> FloatArray:
    """Trapezoid cumulative from the first point (0 there)."""
    return np.concatenate([[0.0], np.cumsum(0.5 * step_deg * (q[1:] + q[:-1]))])


def motored_wall_heat_scale(
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    geometry: CylinderGeometry,
    *,
    speed_rpm: float,
    intake_temperature_k: float,
    config: HeatReleaseConfig,
    charge: ChargeProperties | None = None,
) -> WallHeatCalibration:
    """The wall heat scale and wall temperature that close one motored cycle (``pressure_pa``
    ``(n,)``, pegged, on the TDC-referenced grid ``crank_deg``).

    The fuel burn's first law (:func:`pipelines.combustion.heat_release.fuel_burn_heat_release`,
    no burned fraction; Woschni's motored reference the trace itself, so without its
    combustion term) gives the cumulative N(phi) without wall heat; the correlation of
    ``config.fuel_burn_wall_heat`` at scale 1, dQ_w = h A (T - T_w) / (6 N) = a - T_w b, is
    linear in T_w (h does not depend on it). The cumulative gross heat release of a motored
    cycle is zero at every angle, N + C (A - T_w B) = 0 with A, B the cumulatives of a, b: C and
    D = C T_w by linear least squares over [IVC, EVO] (the identification of heat-transfer
    parameters from motored pressure by least squares, Eriksson, SAE 980626). Fitting T_w with
    C keeps the motored walls' lower temperature (Heywood §12.6) out of the scale: with T_w
    fixed at a fired engine's 450 K a motored cycle, much of it cooler than that, gives a scale
    several times the correlation's error.

    Raises ValueError when the fitted scale is outside :data:`SCALE_BAND` or the wall
    temperature outside :data:`WALL_TEMPERATURE_BAND_K`.
    """
    phi = np.asarray(crank_deg, dtype=np.float64)
    p = np.asarray(pressure_pa, dtype=np.float64)
    if p.ndim != 1:
        raise ValueError("the motored calibration takes one (mean) cycle")
    i0, i1 = window_indices(phi, config.ivc_deg, config.evo_deg)
    h = grid_step_deg(phi)
    w = slice(i0, i1 + 1)
    runs = []
    for t_wall in (T_WALL_A_K, T_WALL_B_K):
        cfg = dataclasses.replace(
            config, wall_heat_scale=1.0, burn_iterations=0, wall_temperature_k=t_wall
        )
        runs.append(
            fuel_burn_heat_release(
                phi,
                p,
                geometry,
                speed_rpm=speed_rpm,
                charge=charge,
                intake_temperature_k=intake_temperature_k,
                config=cfg,
                motored_pressure_pa=p,
            )
        )
    wall_a = runs[0].wall_heat_j_per_deg[w]
    b = (wall_a - runs[1].wall_heat_j_per_deg[w]) / (T_WALL_B_K - T_WALL_A_K)
    a = wall_a + T_WALL_A_K * b
    net = runs[0].cumulative_j[w] - _cumulative_j(wall_a, h)
    big_a, big_b = _cumulative_j(a, h), _cumulative_j(b, h)
    design = np.stack([big_a, -big_b], axis=1)
    (scale, d), *_ = np.linalg.lstsq(design, -net, rcond=None)
    scale, t_w = float(scale), float(d / scale) if scale != 0.0 else float("nan")
    residual = net + design @ np.array([scale, d])
    if not SCALE_BAND[0] <= scale <= SCALE_BAND[1]:
        raise ValueError(
            f"the motored cycle at {speed_rpm:g} rpm closes at a wall heat scale of {scale:.3g} "
            f"(net heat {net[-1]:.1f} J at EVO), outside {SCALE_BAND[0]:g}..{SCALE_BAND[1]:g}: "
            "check the motored recording's pegging, TDC and gain"
        )
    if not WALL_TEMPERATURE_BAND_K[0] <= t_w <= WALL_TEMPERATURE_BAND_K[1]:
        raise ValueError(
            f"the motored cycle at {speed_rpm:g} rpm closes at a wall temperature of {t_w:.0f} K, "
            f"outside {WALL_TEMPERATURE_BAND_K[0]:g}..{WALL_TEMPERATURE_BAND_K[1]:g} K: check the "
            "motored recording's pegging, TDC and gain"
        )
    return WallHeatCalibration(
        scale=scale,
        wall_temperature_k=t_w,
        net_heat_j=float(net[-1]),
        wall_heat_j=float(scale * (big_a[-1] - t_w * big_b[-1])),
        rms_residual_j=float(np.sqrt(np.mean(residual**2))),
        speed_rpm=float(speed_rpm),
    )


def wall_heat_scale_at_speed(
    speeds_rpm: npt.ArrayLike, scales: npt.ArrayLike, speed_rpm: float
) -> float:
    """The wall heat scale at ``speed_rpm`` from the motored recordings' (``speeds_rpm``,
    ``scales``): linear in speed between them, the nearest one's beyond them; recordings at one
    speed are averaged. Raises ValueError without a recording."""
    s = np.asarray(speeds_rpm, dtype=np.float64).ravel()
    c = np.asarray(scales, dtype=np.float64).ravel()
    ok = np.isfinite(s) & np.isfinite(c)
    if not ok.any():
        raise ValueError("no motored wall heat scale to interpolate")
    s, c = s[ok], c[ok]
    speeds = np.unique(s)
    means = np.array([np.mean(c[s == v]) for v in speeds])
    return float(np.interp(speed_rpm, speeds, means))
