"""Fuel mass flows from the electronic scales, the substitution ratio (Eq. 19), BSFC and brake
thermal efficiency (docs/method.md §7).

The scales log cumulative mass (it falls as fuel is drawn). The mass flow is minus the
least-squares slope of mass over time; its standard error is the ordinary-least-squares one,
SE(b) = sqrt(s^2 / S_tt) with s^2 = sum(residual^2) / (n - 2), S_tt = sum((t - mean t)^2)
(e.g. Montgomery & Runger, Applied Statistics, Eq. 11-21). It is honest for white scale noise;
correlated noise (slow vibration, sloshing) makes it optimistic. The reported standard error is
therefore inflated by the lag-1 autocorrelation rho of the residuals (AR(1) effective sample
size, n_eff = n (1 - rho) / (1 + rho); e.g. Wilks, Statistical Methods in the Atmospheric
Sciences, Eq. 5.12): SE = SE_OLS sqrt((1 + rho) / (1 - rho)) for rho > 0; the plain OLS value is
kept beside it. The halves' slopes of the drift check use the same correction.

Steadiness checks (a flagged result; :func:`raise_if_unsteady` turns a flag into a
``BenchDataError``):
- refill: a positive step between consecutive readings larger than ``jump_k`` robust standard
  deviations of the detrended reading-to-reading differences (the scale can only fall);
- drift: the slopes fitted to the two halves differ by more than ``drift_k`` combined standard
  errors *and* by more than ``min_relative_drift`` of the whole-log flow.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import polars as pl

from pipelines.core.accuracy import SR_TOLERANCE_PCT
from pipelines.core.errors import BenchDataError


@dataclass(frozen=True)
class FuelFlow:
    """Result of one scale log channel: flow (g/s, positive when consumed) and its diagnostics."""

    flow_g_per_s: float
    standard_error_g_per_s: float
    """OLS standard error inflated for the residuals' lag-1 autocorrelation (module docstring)."""
    ols_standard_error_g_per_s: float
    residual_lag1_autocorrelation: float
    n_samples: int
    duration_s: float
    residual_std_g: float
    first_half_g_per_s: float
    second_half_g_per_s: float
    drift_z: float
    """|b1 - b2| / sqrt(SE1^2 + SE2^2) of the two halves' flows."""
    max_step_up_g: float
    """Largest detrended rise between consecutive readings (0 if none)."""
    refill_detected: bool
    drift_detected: bool

    @property
    def steady(self) -> bool:
        """True when neither a refill jump nor a drift between the halves was detected."""
        return not (self.refill_detected or self.drift_detected)


def _ols_slope(t: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least-squares slope, its (OLS) standard error and the residual standard deviation."""
    n = t.size
    tc = t - t.mean()
    s_tt = float(tc @ tc)
    if n < 3 or s_tt == 0.0:
        raise ValueError("need at least 3 readings at distinct times for a slope")
    if np.ptp(y) == 0.0:  # an idle scale (DF100 gas): exactly no flow, no scatter
        return 0.0, 0.0, 0.0
    slope = float(tc @ (y - y.mean())) / s_tt
    resid = y - y.mean() - slope * tc
    s2 = float(resid @ resid) / (n - 2)
    return slope, math.sqrt(s2 / s_tt), math.sqrt(s2)


def _slope_with_honest_se(t: np.ndarray, y: np.ndarray) -> tuple[float, float, float, float, float]:
    """Slope, AR(1)-inflated SE, OLS SE, residual std and the residuals' lag-1 autocorrelation
    (clipped to [0, 0.95]: negative correlation is not credited, and the factor stays finite)."""
    slope, se, resid_std = _ols_slope(t, y)
    if se == 0.0:
        return slope, 0.0, 0.0, resid_std, 0.0
    tc = t - t.mean()
    resid = y - y.mean() - slope * tc
    rho = float(resid[:-1] @ resid[1:]) / float(resid @ resid)
    rho = min(max(rho, 0.0), 0.95)
    return slope, se * math.sqrt((1.0 + rho) / (1.0 - rho)), se, resid_std, rho


def mass_flow_from_scale(
    time_s: npt.ArrayLike,
    mass_g: npt.ArrayLike,
    *,
    jump_k: float = 8.0,
    drift_k: float = 4.0,
    min_relative_drift: float = 0.01,
) -> FuelFlow:
    """Mass flow = -d(mass)/dt by least squares over the whole log, with the steadiness checks
    described in the module docstring. A constant log (idle scale, DF100 gas) gives flow 0."""
    t = np.asarray(time_s, dtype=np.float64)
    m = np.asarray(mass_g, dtype=np.float64)
    if t.shape != m.shape or t.ndim != 1:
        raise ValueError("time_s and mass_g must be 1-D arrays of equal length")
    if t.size < 6:
        raise ValueError(f"need at least 6 scale readings, got {t.size}")
    if not np.all(np.isfinite(t)) or not np.all(np.isfinite(m)):
        raise ValueError("scale log contains non-finite values")
    slope, se, se_ols, resid_std, rho = _slope_with_honest_se(t, m)

    half = t.size // 2
    b1, se1, *_ = _slope_with_honest_se(t[:half], m[:half])
    b2, se2, *_ = _slope_with_honest_se(t[half:], m[half:])
    se12 = math.hypot(se1, se2)
    diff = abs(b1 - b2)
    drift_z = diff / se12 if se12 > 0.0 else (0.0 if diff == 0.0 else math.inf)
    drift = drift_z > drift_k and diff > min_relative_drift * abs(slope)

    # Refill: detrended reading-to-reading steps, robust scale by the median absolute deviation;
    # a floor at the smallest non-zero step keeps a quantised scale (MAD = 0) from flagging noise.
    dt = np.diff(t)
    steps = np.diff(m) - np.median(np.diff(m) / dt) * dt
    mad = 1.4826 * float(np.median(np.abs(steps - np.median(steps))))
    nonzero = np.abs(steps[np.abs(steps) > 1e-12])
    floor = float(nonzero.min()) if nonzero.size else 0.0
    sigma = max(mad, floor)
    max_up = float(max(steps.max(), 0.0))
    refill = sigma > 0.0 and max_up > jump_k * sigma
    return FuelFlow(
        flow_g_per_s=-slope + 0.0,
        standard_error_g_per_s=se,
        ols_standard_error_g_per_s=se_ols,
        residual_lag1_autocorrelation=rho,
        n_samples=int(t.size),
        duration_s=float(t[-1] - t[0]),
        residual_std_g=resid_std,
        first_half_g_per_s=-b1,
        second_half_g_per_s=-b2,
        drift_z=drift_z,
        max_step_up_g=max_up,
        refill_detected=bool(refill),
        drift_detected=bool(drift),
    )


def raise_if_unsteady(flow: FuelFlow, path: str | Path, channel: str) -> None:
    """Raise ``BenchDataError`` (rules ``scale-refill``, ``scale-drift``) for an unsteady log."""
    if flow.refill_detected:
        raise BenchDataError(
            path,
            "scale-refill",
            f"{channel}: the scale reading rises by {flow.max_step_up_g:.3g} g between two "
            "readings (a refill or a knock on the scale); record the steady window again without "
            "refilling, or cut the log to the part after the refill",
        )
    if flow.drift_detected:
        raise BenchDataError(
            path,
            "scale-drift",
            f"{channel}: flow {flow.first_half_g_per_s:.4g} g/s in the first half and "
            f"{flow.second_half_g_per_s:.4g} g/s in the second ({flow.drift_z:.1f} standard "
            "errors apart): the operating point was not steady; let it settle and record again",
        )


def raise_if_not_consuming(flows: dict[str, FuelFlow], path: str | Path, *, uses_gas: bool) -> None:
    """Refuse scale logs that do not show fuel being drawn, which no flow, SR or emission could
    be computed from honestly: a scale of the fuel burnt whose reading rises over the window
    (``scale-refill`` when a jump was found in it, else ``scale-not-consuming``: the log's sign
    or channels are wrong), or no fuel drawn at all (``scale-not-consuming``: both scales frozen).
    The gas scale is judged only when the fuel has a gas (for DF100 it is absent or constant)."""
    judged = {"diesel": flows["diesel"], **({"gas": flows["gas"]} if uses_gas else {})}
    for name, flow in judged.items():
        if flow.flow_g_per_s < 0.0:
            if flow.refill_detected:
                raise_if_unsteady(flow, path, f"{name}_g")
            raise BenchDataError(
                path,
                "scale-not-consuming",
                f"{name}_g rises by {-flow.flow_g_per_s:.4g} g/s over the steady window; a scale "
                "of a fuel being burnt can only fall (cumulative mass on the scale): check the "
                "channel's sign and that the scale was not being filled",
            )
    if sum(flow.flow_g_per_s for flow in judged.values()) <= 0.0:
        raise BenchDataError(
            path,
            "scale-not-consuming",
            f"{' and '.join(f'{n}_g' for n in judged)} do not fall over the steady window (no "
            "fuel drawn): the scales were frozen, disconnected or not logging",
        )


def fuel_flows_from_log(
    scales: pl.DataFrame, path: str | Path = "fuel_scales.csv", *, strict: bool = False
) -> dict[str, FuelFlow]:
    """Diesel and gas flows from a ``fuel_scales.csv`` frame (``time_s, diesel_g[, gas_g]``).

    Returns ``{"diesel": FuelFlow, "gas": FuelFlow}``; a missing ``gas_g`` column gives a zero
    gas flow. With ``strict`` an unsteady channel raises ``BenchDataError``.
    """
    for col in ("time_s", "diesel_g"):
        if col not in scales.columns:
            raise BenchDataError(
                path, "missing-channel", f"column {col!r} missing; have {scales.columns}"
            )
    t = scales["time_s"].to_numpy().astype(np.float64)
    flows = {"diesel": mass_flow_from_scale(t, scales["diesel_g"].to_numpy())}
    if "gas_g" in scales.columns:
        flows["gas"] = mass_flow_from_scale(t, scales["gas_g"].to_numpy())
    else:
        flows["gas"] = mass_flow_from_scale(t, np.zeros_like(t))
    if strict:
        for name, flow in flows.items():
            raise_if_unsteady(flow, path, f"{name}_g")
    return flows


# --- Eq. 19, BSFC, efficiency --------------------------------------------------------------


def substitution_ratio_pct(
    diesel_g_per_s: npt.ArrayLike,
    gas_g_per_s: npt.ArrayLike,
    lhv_diesel_j_per_kg: float,
    lhv_gas_j_per_kg: float,
) -> np.ndarray:
    """Eq. 19: SR = m_G LHV_G / (m_D LHV_D + m_G LHV_G) x 100 %."""
    e_d = np.asarray(diesel_g_per_s, dtype=np.float64) * lhv_diesel_j_per_kg
    e_g = np.asarray(gas_g_per_s, dtype=np.float64) * lhv_gas_j_per_kg
    return 100.0 * e_g / (e_d + e_g)


def substitution_ratio_se_pct(
    diesel_g_per_s: npt.ArrayLike,
    gas_g_per_s: npt.ArrayLike,
    diesel_se_g_per_s: npt.ArrayLike,
    gas_se_g_per_s: npt.ArrayLike,
    lhv_diesel_j_per_kg: float,
    lhv_gas_j_per_kg: float,
) -> np.ndarray:
    """Standard error of Eq. 19 by first-order propagation of the two independent flow errors:
    dSR/dm_G = 100 E_D LHV_G / E^2, dSR/dm_D = -100 E_G LHV_D / E^2 (E = E_D + E_G)."""
    e_d = np.asarray(diesel_g_per_s, dtype=np.float64) * lhv_diesel_j_per_kg
    e_g = np.asarray(gas_g_per_s, dtype=np.float64) * lhv_gas_j_per_kg
    e2 = (e_d + e_g) ** 2
    d_g = 100.0 * e_d * lhv_gas_j_per_kg / e2
    d_d = -100.0 * e_g * lhv_diesel_j_per_kg / e2
    return np.hypot(d_g * np.asarray(gas_se_g_per_s), d_d * np.asarray(diesel_se_g_per_s))


def brake_power_kw(torque_nm: npt.ArrayLike, speed_rpm: npt.ArrayLike) -> np.ndarray:
    """P = T omega = T 2 pi n / 60, in kW."""
    return np.asarray(torque_nm, dtype=np.float64) * np.asarray(speed_rpm) * np.pi / 30.0 / 1e3


def bsfc_g_per_kwh(fuel_g_per_s: npt.ArrayLike, power_kw: npt.ArrayLike) -> np.ndarray:
    """Brake-specific fuel consumption, BSFC = m_f / P (Heywood Eq. 2.23), g/kWh: total fuel
    mass (diesel + gas) when given their sum. NaN where the power is not positive."""
    p = np.asarray(power_kw, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(p > 0.0, np.asarray(fuel_g_per_s) * 3600.0 / p, np.nan)


def bsfc_diesel_equivalent_g_per_kwh(
    diesel_g_per_s: npt.ArrayLike,
    gas_g_per_s: npt.ArrayLike,
    lhv_diesel_j_per_kg: float,
    lhv_gas_j_per_kg: float,
    power_kw: npt.ArrayLike,
) -> np.ndarray:
    """BSFC in diesel-equivalent mass: the gas counted as the diesel mass of equal energy,
    m_eq = m_D + m_G LHV_G / LHV_D, over brake power (g/kWh)."""
    m_eq = np.asarray(diesel_g_per_s) + np.asarray(gas_g_per_s) * (
        lhv_gas_j_per_kg / lhv_diesel_j_per_kg
    )
    return bsfc_g_per_kwh(m_eq, power_kw)


def brake_thermal_efficiency_pct(
    diesel_g_per_s: npt.ArrayLike,
    gas_g_per_s: npt.ArrayLike,
    lhv_diesel_j_per_kg: float,
    lhv_gas_j_per_kg: float,
    power_kw: npt.ArrayLike,
) -> np.ndarray:
    """Brake thermal (fuel conversion) efficiency, eta = P / (m_D LHV_D + m_G LHV_G) x 100 %
    (Heywood Eq. 2.24 with the fuel energy of both fuels)."""
    fuel_w = (
        np.asarray(diesel_g_per_s) * lhv_diesel_j_per_kg
        + np.asarray(gas_g_per_s) * lhv_gas_j_per_kg
    ) / 1e3
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(fuel_w > 0.0, 100.0 * np.asarray(power_kw) * 1e3 / fuel_w, np.nan)


def substitution_ratio_table(
    flows: pl.DataFrame, lhv_diesel_j_per_kg: float, lhv_gas_j_per_kg: float
) -> pl.DataFrame:
    """The ``substitution_ratio`` artefact from one row per measurement.

    Input columns: ``campaign, measurement, op, fuel, speed_rpm, torque_nm, diesel_g_per_s,
    gas_g_per_s, diesel_se_g_per_s, gas_se_g_per_s, diesel_energy_share`` (nominal, from
    campaign.toml). Adds ``sr_pct`` (Eq. 19), ``sr_se_pct``, ``sr_nominal_pct`` (= 100 (1 -
    diesel_energy_share)), ``sr_error_pct`` (measured - nominal, points of %), ``power_kw``,
    ``fuel_g_per_s``, ``bsfc_g_per_kwh`` (total mass), ``bsfc_diesel_eq_g_per_kwh`` and
    ``brake_efficiency_pct``.
    """
    m_d = flows["diesel_g_per_s"].to_numpy().astype(np.float64)
    m_g = flows["gas_g_per_s"].to_numpy().astype(np.float64)
    power = brake_power_kw(flows["torque_nm"].to_numpy(), flows["speed_rpm"].to_numpy())
    sr = substitution_ratio_pct(m_d, m_g, lhv_diesel_j_per_kg, lhv_gas_j_per_kg)
    sr_se = substitution_ratio_se_pct(
        m_d,
        m_g,
        flows["diesel_se_g_per_s"].to_numpy(),
        flows["gas_se_g_per_s"].to_numpy(),
        lhv_diesel_j_per_kg,
        lhv_gas_j_per_kg,
    )
    nominal = 100.0 * (1.0 - flows["diesel_energy_share"].to_numpy().astype(np.float64))
    return flows.with_columns(
        sr_pct=pl.Series(sr),
        sr_se_pct=pl.Series(sr_se),
        sr_nominal_pct=pl.Series(nominal),
        sr_error_pct=pl.Series(sr - nominal),
        power_kw=pl.Series(power),
        fuel_g_per_s=pl.Series(m_d + m_g),
        bsfc_g_per_kwh=pl.Series(bsfc_g_per_kwh(m_d + m_g, power)),
        bsfc_diesel_eq_g_per_kwh=pl.Series(
            bsfc_diesel_equivalent_g_per_kwh(m_d, m_g, lhv_diesel_j_per_kg, lhv_gas_j_per_kg, power)
        ),
        brake_efficiency_pct=pl.Series(
            brake_thermal_efficiency_pct(m_d, m_g, lhv_diesel_j_per_kg, lhv_gas_j_per_kg, power)
        ),
    )


def fuel_flow_row(flows: dict[str, FuelFlow]) -> dict[str, float | bool]:
    """Flatten :func:`fuel_flows_from_log`'s result into the columns the ``substitution_ratio``
    artefact carries: ``diesel_g_per_s, gas_g_per_s, diesel_se_g_per_s, gas_se_g_per_s,
    diesel_steady, gas_steady, diesel_drift_z, gas_drift_z, scale_window_s``."""
    row: dict[str, float | bool] = {}
    for name in ("diesel", "gas"):
        f = flows[name]
        row[f"{name}_g_per_s"] = f.flow_g_per_s
        row[f"{name}_se_g_per_s"] = f.standard_error_g_per_s
        row[f"{name}_steady"] = f.steady
        row[f"{name}_drift_z"] = f.drift_z
    row["scale_window_s"] = flows["diesel"].duration_s
    return row


def check_sr_within_tolerance(
    sr_table: pl.DataFrame, tolerance_pct: float = SR_TOLERANCE_PCT
) -> pl.DataFrame:
    """Asset check: one row per measurement with ``sr_error_pct`` and ``passed`` =
    |SR - SR_nominal| <= tolerance (percentage points)."""
    return sr_table.select(
        "measurement",
        "op",
        "fuel",
        "sr_pct",
        "sr_nominal_pct",
        (pl.col("sr_pct") - pl.col("sr_nominal_pct")).alias("sr_error_pct"),
        ((pl.col("sr_pct") - pl.col("sr_nominal_pct")).abs() <= tolerance_pct).alias("passed"),
    )
