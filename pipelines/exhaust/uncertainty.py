"""Measurement uncertainty of the fuel flows, the substitution ratio and the brake-specific
emissions: the GUM budgets (docs/method.md §11) of one measurement and of the cycle weighting,
built with the tools of :mod:`pipelines.core.gum` from the instrument accuracies a campaign
states (:class:`pipelines.core.accuracy.UncertaintySpec`, campaign.toml ``[uncertainty]``).

Random and systematic parts. Each budget is split into the part that is independent between
measurements (Type A: the scatter of the window means, the fitted slope's standard error) and the
part shared by every measurement of a campaign (Type B: instrument calibration, analyzer and
torque accuracy). A difference between two fuels at one OP on the same bench carries the random
parts of both, the systematic ones cancelling to first order (GUM 5.2, correlated inputs with
r = 1: u^2(y1 - y2) = u_A^2(y1) + u_A^2(y2) + (u_B,rel (y1 - y2))^2,
:func:`pipelines.core.gum.difference_uncertainty`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import polars as pl

# The GUM tools, the [uncertainty] table and the report's significance sentences moved to
# pipelines.core.gum, .accuracy and .significance; they are imported here under their names
# as well (the package's export table and the report still import them from this module).
from pipelines.core.accuracy import ANALYZER_CHANNELS, UncertaintySpec
from pipelines.core.fuels import FuelProperties
from pipelines.core.gum import SQRT3, sensitivity_coefficients, weighted_sum_uncertainty
from pipelines.exhaust.fuel_flow import FuelFlow, fuel_flows_from_log

# --- fuel flows and SR ------------------------------------------------------------------------


@dataclass(frozen=True)
class FlowUncertainty:
    """Standard uncertainty of one scale's mass flow (g/s) and its contributions."""

    noise_g_per_s: float
    """Type A: the slope's standard error, AR(1)-inflated for the residuals' correlation, never
    below the resolution's share (res / sqrt(12)) / sqrt(S_tt)."""
    calibration_g_per_s: float
    """Type B: the scale's gain limit, rectangular."""
    drift_g_per_s: float
    """Type B: the excess of the halves' slope difference over its noise, sqrt(max(0, d^2 -
    SE_1^2 - SE_2^2)), read as a rectangular half-width d/2: u = d / (2 sqrt(3))."""

    @property
    def total_g_per_s(self) -> float:
        return math.sqrt(
            self.noise_g_per_s**2 + self.calibration_g_per_s**2 + self.drift_g_per_s**2
        )


_STEPS = tuple(m * 10.0**e for e in range(1, -7, -1) for m in (5.0, 2.0, 1.0))


def readout_step(y: npt.ArrayLike) -> float:
    """The coarsest 1-2-5 readout step of which every reading is a multiple (0.01 for a log
    written to 0.01 g); 0 when none down to 1e-6 fits (an unquantised log)."""
    v = np.asarray(y, dtype=np.float64)
    for step in _STEPS:
        q = v / step
        if np.all(np.abs(q - np.round(q)) < 1e-6):
            return step
    return 0.0


def flow_uncertainty(
    flow: FuelFlow,
    time_s: npt.ArrayLike,
    mass_g: npt.ArrayLike,
    spec: UncertaintySpec,
) -> FlowUncertainty:
    """:class:`FlowUncertainty` of a flow fitted by :func:`pipelines.exhaust.fuel_flow.
    mass_flow_from_scale` to the log (``time_s``, ``mass_g``). A frozen scale (no flow) has none."""
    t = np.asarray(time_s, dtype=np.float64)
    m = np.asarray(mass_g, dtype=np.float64)
    if flow.flow_g_per_s == 0.0 and flow.standard_error_g_per_s == 0.0:
        return FlowUncertainty(0.0, 0.0, 0.0)
    s_tt = float(((t - t.mean()) ** 2).sum())
    res = spec.scale_resolution_g if spec.scale_resolution_g is not None else readout_step(m)
    rho = flow.residual_lag1_autocorrelation
    inflate = math.sqrt((1.0 + rho) / (1.0 - rho))
    u_res = res / math.sqrt(12.0) / math.sqrt(s_tt) * inflate
    noise = max(flow.standard_error_g_per_s, u_res)
    cal = abs(flow.flow_g_per_s) * spec.scale_calibration_pct / 100.0 / SQRT3
    d = flow.first_half_g_per_s - flow.second_half_g_per_s
    # the halves' combined SE, as the drift check computed it (drift_z = |d| / SE_12)
    z = flow.drift_z
    se12_sq = (d / z) ** 2 if z > 0.0 and math.isfinite(z) else 0.0
    drift = math.sqrt(max(0.0, d * d - se12_sq)) / (2.0 * SQRT3)
    return FlowUncertainty(noise, cal, drift)


def sr_sensitivities(
    diesel_g_per_s: float, gas_g_per_s: float, lhv_diesel_j_per_kg: float, lhv_gas_j_per_kg: float
) -> tuple[float, float]:
    """dSR/dm_D and dSR/dm_G of Eq. 19 (%-points per g/s): -100 E_G LHV_D / E^2 and
    100 E_D LHV_G / E^2 (E = E_D + E_G)."""
    e_d = diesel_g_per_s * lhv_diesel_j_per_kg
    e_g = gas_g_per_s * lhv_gas_j_per_kg
    e2 = (e_d + e_g) ** 2
    return -100.0 * e_g * lhv_diesel_j_per_kg / e2, 100.0 * e_d * lhv_gas_j_per_kg / e2


def sr_heating_value_uncertainty(
    sr_pct: float, lhv_diesel_rel_pct: float, lhv_gas_rel_pct: float
) -> float:
    """The heating values' term of u(SR), %-points: Eq. 19's SR = 100 E_G / (E_D + E_G),
    E = m LHV, has LHV_D dSR/dLHV_D = -SR (100 - SR) / 100 and LHV_G dSR/dLHV_G = +SR (100 - SR)
    / 100, so the two LHVs' relative standard uncertainties (%, independent: GUM Eq. (10)) give
    u = SR (100 - SR) / 100 sqrt(u_D^2 + u_G^2) / 100 (1 % on LHV_D at SR 30 %: 0.21 %-pt). A
    common error of both LHVs cancels (SR depends on their ratio only)."""
    return (
        abs(sr_pct * (100.0 - sr_pct)) / 100.0 * math.hypot(lhv_diesel_rel_pct, lhv_gas_rel_pct)
        / 100.0
    )  # fmt: skip


def sr_uncertainty_columns(
    scales: pl.DataFrame,
    flows: Mapping[str, FuelFlow],
    sr_row: Mapping[str, Any],
    lhv_diesel_j_per_kg: float,
    lhv_gas_j_per_kg: float,
    spec: UncertaintySpec,
    *,
    uses_gas: bool,
) -> dict[str, float]:
    """The ``u_*`` columns of a ``substitution_ratio`` row: the flows' standard uncertainties
    (and their random parts, ``u_<fuel>_g_per_s_random``: the scale noise), SR's (GUM Eq. (10)
    with the analytic Eq. 19 sensitivities; the two scales' gain errors with
    correlation ``scale_gain_correlation``, GUM Eq. (13); the heating values,
    :func:`sr_heating_value_uncertainty`) and its contributions, the random part
    (scale noise only), BSFC's, and the SR deviation from nominal as a z-score against
    sqrt(u_SR^2 + u_setpoint^2)."""
    t = scales["time_s"].to_numpy().astype(np.float64)
    u_flow = {
        name: flow_uncertainty(
            flows[name],
            t,
            scales[f"{name}_g"].to_numpy() if f"{name}_g" in scales.columns else np.zeros_like(t),
            spec,
        )
        for name in ("diesel", "gas")
    }
    if not uses_gas:
        u_flow["gas"] = FlowUncertainty(0.0, 0.0, 0.0)
    m_d, m_g = flows["diesel"].flow_g_per_s, flows["gas"].flow_g_per_s
    c_d, c_g = sr_sensitivities(m_d, m_g, lhv_diesel_j_per_kg, lhv_gas_j_per_kg)
    ud, ug = u_flow["diesel"], u_flow["gas"]
    noise = math.hypot(c_d * ud.noise_g_per_s, c_g * ug.noise_g_per_s)
    r = spec.scale_gain_correlation
    cal_sq = (
        (c_d * ud.calibration_g_per_s) ** 2
        + (c_g * ug.calibration_g_per_s) ** 2
        + 2.0 * r * c_d * c_g * ud.calibration_g_per_s * ug.calibration_g_per_s
    )
    cal = math.sqrt(max(cal_sq, 0.0))
    drift = math.hypot(c_d * ud.drift_g_per_s, c_g * ug.drift_g_per_s)
    sr = float(sr_row["sr_pct"])
    heating = (
        sr_heating_value_uncertainty(sr, spec.lhv_diesel_pct, spec.lhv_gas_pct) if uses_gas else 0.0
    )
    u_sr = math.sqrt(noise**2 + cal**2 + drift**2 + heating**2)
    u_vs_nominal = math.hypot(u_sr, spec.sr_setpoint_pct) if uses_gas else u_sr
    error = sr - float(sr_row["sr_nominal_pct"])
    # BSFC = (m_D + m_G) / P: relative uncertainties in quadrature (power from torque and speed)
    power_rel = math.hypot(
        spec.torque.standard(float(sr_row["torque_nm"]))
        / max(abs(float(sr_row["torque_nm"])), 1e-12),
        spec.speed.standard(float(sr_row["speed_rpm"])) / float(sr_row["speed_rpm"]),
    )
    m = m_d + m_g
    u_m = math.hypot(ud.total_g_per_s, ug.total_g_per_s)
    bsfc = float(sr_row["bsfc_g_per_kwh"])
    u_bsfc = abs(bsfc) * math.hypot(u_m / m if m > 0 else 0.0, power_rel)
    return {
        "u_diesel_g_per_s": ud.total_g_per_s,
        "u_gas_g_per_s": ug.total_g_per_s,
        "u_diesel_g_per_s_random": ud.noise_g_per_s,
        "u_gas_g_per_s_random": ug.noise_g_per_s,
        "u_sr_pct": u_sr,
        "u_sr_pct_scale_noise": noise,
        "u_sr_pct_scale_calibration": cal,
        "u_sr_pct_scale_drift": drift,
        "u_sr_pct_heating_value": heating,
        "u_sr_pct_random": noise,
        "u_sr_setpoint_pct": spec.sr_setpoint_pct if uses_gas else 0.0,
        "sr_z_vs_nominal": error / u_vs_nominal if u_vs_nominal > 0.0 else 0.0,
        "u_bsfc_g_per_kwh": u_bsfc,
    }


# --- brake-specific emissions -----------------------------------------------------------------

SPECIES = ("nox", "co", "co2", "hc")
GROUPS = {
    "analyzer": ANALYZER_CHANNELS,
    "exhaust_flow": ("diesel_g_per_s", "gas_g_per_s", "air_g_per_s"),
    "power": ("torque_nm", "speed_rpm"),
}
"""The contributions reported per species, each the root sum of squares of its inputs'."""


def _lag1(y: np.ndarray) -> float:
    yc = y - y.mean()
    den = float(yc @ yc)
    return 0.0 if den == 0.0 else min(max(float(yc[:-1] @ yc[1:]) / den, 0.0), 0.95)


def emissions_uncertainty_columns(
    analyse: Callable[[Mapping[str, float]], Mapping[str, float]],
    log: pl.DataFrame,
    inputs: Mapping[str, float],
    u_flow_random: Mapping[str, float],
    u_flow_systematic: Mapping[str, float],
    spec: UncertaintySpec,
) -> dict[str, float]:
    """``u_<species>_g_per_kwh`` (total), ``..._random`` and the ``..._analyzer``,
    ``..._exhaust_flow``, ``..._power`` contributions of an ``emissions`` row; the same for the
    mass rates ``u_<species>_g_per_h`` (for g/km over a cycle: :func:`weighted_sum_uncertainty`).

    ``analyse`` maps the inputs (the window means of the analyzer channels, the fuel flows, the
    air flow when logged, torque, speed) to the row's g/kWh values (``<species>_g_per_kwh``).
    Random inputs: the window means' standard errors (std / sqrt(n), inflated for the lag-1
    autocorrelation of the 1 Hz readings as for the scales), the flows' Type A parts; systematic:
    the accuracy limits of ``spec`` and the flows' Type B parts."""
    u_rand: dict[str, float] = {}
    u_sys: dict[str, float] = {}
    for name, value in inputs.items():
        if name in log.columns:
            y = log[name].cast(pl.Float64).to_numpy()
            rho = _lag1(y)
            u_rand[name] = (
                float(y.std(ddof=1)) / math.sqrt(y.size) * math.sqrt((1 + rho) / (1 - rho))
            )
            acc = spec.air_flow if name == "air_g_per_s" else spec.analyzer.get(name)
            u_sys[name] = acc.standard(value) if acc is not None else 0.0
        elif name in u_flow_random:
            u_rand[name] = float(u_flow_random[name])
            u_sys[name] = float(u_flow_systematic.get(name, 0.0))
        elif name == "torque_nm":
            u_rand[name], u_sys[name] = 0.0, spec.torque.standard(value)
        elif name == "speed_rpm":
            u_rand[name], u_sys[name] = 0.0, spec.speed.standard(value)
        else:
            u_rand[name], u_sys[name] = 0.0, 0.0
    u_tot = {k: math.hypot(u_rand[k], u_sys[k]) for k in inputs}
    out: dict[str, float] = {}
    for name in ANALYZER_CHANNELS:  # the window means themselves (Figs. 11-14)
        if name in inputs:
            out[f"u_{name}"] = u_tot[name]
            out[f"u_{name}_random"] = u_rand[name]
    base = analyse(inputs)
    keys = [
        f"{sp}_{unit}"
        for sp in SPECIES
        for unit in ("g_per_kwh", "g_per_h")
        if f"{sp}_{unit}" in base and math.isfinite(float(base[f"{sp}_{unit}"]))
    ]
    # one central difference per input serves every species and both budgets (the c_i are the
    # same; only the u_i differ): 1 + 2 n analyses instead of 4 n per species
    coeff = sensitivity_coefficients(analyse, inputs, u_tot, keys)
    for key in keys:
        tot = {n: abs(coeff[n][key]) * u_tot[n] for n in inputs}
        out[f"u_{key}"] = math.sqrt(sum(v * v for v in tot.values()))
        out[f"u_{key}_random"] = math.sqrt(sum((coeff[n][key] * u_rand[n]) ** 2 for n in inputs))
        for group, names in GROUPS.items():
            out[f"u_{key}_{group}"] = math.sqrt(sum(tot.get(n, 0.0) ** 2 for n in names))
    return out


def cycle_weighted_uncertainty(
    emissions: pl.DataFrame,
    operating_points: pl.DataFrame,
    *,
    share_column: str = "share_pct",
) -> pl.DataFrame:
    """``u_<species>_g_per_kwh`` (and ``..._random``) per campaign and fuel of the ISO 8178-4
    weighting of :func:`pipelines.exhaust.cycle_weighting.cycle_weighted_emissions`,
    e_w = sum w_i m_i / sum w_i P_i = sum a_i e_i with a_i = w_i P_i / sum w_j P_j (the power's
    own uncertainty, common to numerator and denominator, left out): each OP's random part
    independent, its systematic part (sqrt(u^2 - u_A^2)) fully correlated across the OPs
    (:func:`weighted_sum_uncertainty`). Repeats of an OP are averaged (their u too)."""
    species = [
        s for s in SPECIES if {f"{s}_g_per_kwh", f"u_{s}_g_per_kwh"} <= set(emissions.columns)
    ]
    if not species or share_column not in operating_points.columns:
        return pl.DataFrame(schema={"campaign": pl.String, "fuel": pl.String})
    shares = operating_points.select(
        pl.col("op").cast(pl.String), pl.col(share_column).cast(pl.Float64).alias("w")
    )
    cols = ["power_kw", *[f"u_{s}_g_per_kwh{r}" for s in species for r in ("", "_random")]]
    per_op = (
        emissions.filter(pl.col("fuel").is_not_null() & (pl.col("power_kw") > 0.0))
        .with_columns(pl.col("op").cast(pl.String))
        .group_by("campaign", "fuel", "op")
        .agg(pl.col(c).mean() for c in cols if c in emissions.columns)
        .join(shares, on="op", how="inner")
        .sort("campaign", "fuel", "op")
    )
    rows = []
    for (campaign, fuel), part in per_op.group_by("campaign", "fuel", maintain_order=True):
        wp = part["w"].to_numpy() * part["power_kw"].to_numpy()
        a = wp / wp.sum()
        row: dict[str, object] = {"campaign": campaign, "fuel": fuel}
        for s in species:
            u = part[f"u_{s}_g_per_kwh"].to_numpy()
            ua = (
                part[f"u_{s}_g_per_kwh_random"].to_numpy()
                if f"u_{s}_g_per_kwh_random" in part.columns
                else np.zeros_like(u)
            )
            ub = np.sqrt(np.maximum(u**2 - ua**2, 0.0))
            row[f"u_{s}_g_per_kwh"] = weighted_sum_uncertainty(a, ua, ub)
            row[f"u_{s}_g_per_kwh_random"] = weighted_sum_uncertainty(a, ua, np.zeros_like(u))
        rows.append(row)
    return (
        pl.DataFrame(rows)
        if rows
        else pl.DataFrame(schema={"campaign": pl.String, "fuel": pl.String})
    )


def measurement_uncertainty_rows(
    emissions_log: pl.DataFrame,
    scales_log: pl.DataFrame,
    sr_row: Mapping[str, Any],
    *,
    gas: FuelProperties | None,
    spec: UncertaintySpec,
    settle_s: float = 0.0,
    analyzer_basis: str = "dry",
) -> tuple[dict[str, float], dict[str, float]]:
    """The ``u_*`` columns of one fired measurement's ``emissions`` and ``substitution_ratio``
    rows (as :func:`pipelines.exhaust.emissions.fired_measurement_rows` made them): the scale
    flows fitted again, SR by :func:`sr_uncertainty_columns`, the g/kWh values by
    :func:`emissions_uncertainty_columns` through
    :func:`pipelines.exhaust.emissions.measurement_emissions` itself on the window means."""
    from pipelines.core.fuels import DIESEL
    from pipelines.exhaust.emissions import measurement_emissions

    gas_props = gas
    flows = fuel_flows_from_log(scales_log)
    lhv_gas = gas_props.lhv_j_per_kg if gas_props else DIESEL.lhv_j_per_kg
    sr_u = sr_uncertainty_columns(
        scales_log,
        flows,
        sr_row,
        DIESEL.lhv_j_per_kg,
        lhv_gas,
        spec,
        uses_gas=gas_props is not None,
    )
    window = emissions_log.filter(pl.col("time_s") >= pl.col("time_s").min() + settle_s)
    channels = [c for c in (*ANALYZER_CHANNELS, "air_g_per_s") if c in window.columns]
    inputs: dict[str, float] = {c: float(window[c].cast(pl.Float64).mean()) for c in channels}  # type: ignore[arg-type]
    inputs.update(
        diesel_g_per_s=flows["diesel"].flow_g_per_s,
        gas_g_per_s=flows["gas"].flow_g_per_s,
        torque_nm=float(sr_row["torque_nm"]),
        speed_rpm=float(sr_row["speed_rpm"]),
    )
    t = scales_log["time_s"].to_numpy().astype(np.float64)
    u_random, u_systematic = {}, {}
    for name in ("diesel", "gas"):
        col = f"{name}_g"
        m = scales_log[col].to_numpy() if col in scales_log.columns else np.zeros_like(t)
        fu = flow_uncertainty(flows[name], t, m, spec)
        if name == "gas" and gas_props is None:
            fu = FlowUncertainty(0.0, 0.0, 0.0)
        u_random[f"{name}_g_per_s"] = fu.noise_g_per_s
        u_systematic[f"{name}_g_per_s"] = math.hypot(fu.calibration_g_per_s, fu.drift_g_per_s)

    def analyse(x: Mapping[str, float]) -> Mapping[str, float]:
        log = pl.DataFrame({"time_s": [0.0, 1.0], **{c: [x[c], x[c]] for c in channels}})
        row = measurement_emissions(
            log,
            x["diesel_g_per_s"],
            x["gas_g_per_s"],
            x["speed_rpm"],
            x["torque_nm"],
            DIESEL,
            gas_props,
            analyzer_basis=analyzer_basis,
        )
        return {k: float(v) for k, v in row.items() if k.endswith(("_g_per_kwh", "_g_per_h"))}  # type: ignore[arg-type]

    em_u = emissions_uncertainty_columns(analyse, window, inputs, u_random, u_systematic, spec)
    return em_u, sr_u
