"""Exhaust analysis: steady-window means, lambda three ways, exhaust flow and brake-specific
emissions (docs/method.md §7); their cycle weighting is :mod:`pipelines.exhaust.cycle_weighting`.

Conventions. Analyzer concentrations are dry (docs/bench_data.md): NOx, CO, HC in ppm (umol/mol;
HC as ppm C1, i.e. an FID's total carbon), CO2 and O2 in % (cmol/mol). NOx is counted as NO in
Brettschneider's oxygen balance and as NO2 for its mass (40 CFR 1065.650(c)(1)).

Sources:
- Eq. 20 of the paper, corrected (docs/method.md §7): lambda = 21 / (21 - O2[%]).
- Brettschneider, J., "Berechnung des Luftverhaeltnisses lambda von Luft-Kraftstoff-Gemischen
  und des Einflusses von Messfehlern auf lambda", Bosch Techn. Berichte 6 (1979) 177-186, in the
  standard form with the water-gas equilibrium constant K = 3.5:
  lambda = {CO2 + CO/2 + O2 + NO/2 + [H/C/4 * K/(K + CO/CO2) - O/C/2] (CO2 + CO)}
           / {(1 + H/C/4 - O/C/2) (CO2 + CO + HC)}, all in % by volume, dry.
- 40 CFR 1065.650 (brake-specific emissions: e = m / W, for a steady-state mode the mass rate
  over the power), 1065.655 (chemical balance for the exhaust flow and its water) and 1065.659
  (removed water: x_wet = x_dry (1 - x_H2O)).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import polars as pl

from pipelines.core import humidity
from pipelines.core.errors import BenchDataError
from pipelines.core.fuels import (
    DIESEL,
    M_AIR_G_PER_MOL,
    M_C_G_PER_MOL,
    X_O2_AIR,
    FuelProperties,
    blend_properties,
    carbon_ratio_to_diesel,
)
from pipelines.exhaust import plausibility
from pipelines.exhaust.fuel_flow import (
    brake_power_kw,
    fuel_flow_row,
    fuel_flows_from_log,
    raise_if_not_consuming,
    substitution_ratio_table,
)
from pipelines.exhaust.rules import EMISSIONS_RULES as EMISSIONS_RULES

M_NO2_G_PER_MOL = 46.0055
M_CO_G_PER_MOL = 28.0101
M_CO2_G_PER_MOL = 44.0095
"""Molar masses of 40 CFR 1065.1005 Table 2 (NOx as NO2)."""
M_HC_C1_G_PER_MOL = 13.875389
"""Molar mass of THC per C1 (CH1.85) by 40 CFR 1065.1005; used only for the HC mass rate."""
WATER_GAS_K = 3.5
"""Water-gas equilibrium constant K = [CO][H2O]/([CO2][H2]) in Brettschneider's equation."""

REQUIRED_CHANNELS = ("nox_ppm", "co_ppm", "co2_pct", "o2_pct")
GAS_CHANNELS = ("nox_ppm", "co_ppm", "co2_pct", "o2_pct", "hc_ppm")
"""Channels that are mole fractions of the exhaust (dry or wet basis)."""
OPTIONAL_CHANNELS = ("hc_ppm", "air_g_per_s", "intake_h2o_mol_per_mol", "egr_pct")


# --- steady window --------------------------------------------------------------------------


def steady_window_stats(
    log: pl.DataFrame,
    path: str | Path = "emissions.csv",
    *,
    settle_s: float = 0.0,
) -> dict[str, float]:
    """Mean and standard deviation (ddof = 1) of every analyzer channel over the steady window.

    The bench logs only the steady window (docs/bench_data.md); ``settle_s`` drops the first seconds
    when the analyzer still lags. Returns ``{channel: mean, channel + "_std": std, ...}`` plus
    ``n_samples`` and ``window_s``; optional channels absent from the log are absent here. For
    the four analyzer gases also ``<channel>_drift_pct``: the least-squares trend across the
    window in % of the mean (slope x window / mean), the steadiness of the window.
    """
    missing = [c for c in ("time_s", *REQUIRED_CHANNELS) if c not in log.columns]
    if missing:
        raise BenchDataError(
            path, "missing-channel", f"columns {missing} missing; the log has {log.columns}"
        )
    window = log.filter(pl.col("time_s") >= pl.col("time_s").min() + settle_s)
    if window.height < 2:
        raise BenchDataError(
            path, "too-few-samples", f"{window.height} analyzer samples in the steady window"
        )
    channels = [c for c in (*REQUIRED_CHANNELS, *OPTIONAL_CHANNELS) if c in log.columns]
    stats = window.select(
        *[pl.col(c).cast(pl.Float64).mean().alias(c) for c in channels],
        *[pl.col(c).cast(pl.Float64).std().alias(f"{c}_std") for c in channels],
        *[
            (
                100.0
                * pl.cov("time_s", c)
                / pl.col("time_s").var()
                * (pl.col("time_s").max() - pl.col("time_s").min())
                / pl.col(c).mean()
            ).alias(f"{c}_drift_pct")
            for c in REQUIRED_CHANNELS
        ],
    ).row(0, named=True)
    t = window["time_s"]
    stats["n_samples"] = float(window.height)
    stats["window_s"] = float(t.max() - t.min())
    return stats


# --- lambda ---------------------------------------------------------------------------------


def lambda_from_o2(o2_pct: npt.ArrayLike) -> np.ndarray:
    """Eq. 20 corrected: lambda = 21 / (21 - O2[%]). Exact for carbon burnt in air with dry
    analysis; for diesel (H/C 1.8) it overstates lambda by a few % at lambda ~ 2."""
    o2 = np.asarray(o2_pct, dtype=np.float64)
    return 21.0 / (21.0 - o2)


def lambda_from_o2_balance(o2_pct: npt.ArrayLike, h_to_c: float, o_to_c: float = 0.0) -> np.ndarray:
    """lambda from dry O2 alone by the complete-combustion balance of CH_a O_b in dry air
    (20.95 % O2): per mole of C the dry exhaust is 1 CO2 + (lambda - 1) A O2 + k lambda A inerts,
    A = 1 + a/4 - b/2, k = 0.7905/0.2095; solving x_O2 = (lambda - 1) A / n_dry for lambda:
    lambda = (A + x (1 - A)) / (A (1 - x (1 + k))). For a = b = 0 it is 20.95 / (20.95 - O2),
    the exact form of Eq. 20; it removes Eq. 20's bias for hydrogen-bearing fuels."""
    x = np.asarray(o2_pct, dtype=np.float64) / 100.0
    a = 1.0 + h_to_c / 4.0 - o_to_c / 2.0
    k = (1.0 - X_O2_AIR) / X_O2_AIR
    return (a + x * (1.0 - a)) / (a * (1.0 - x * (1.0 + k)))


def lambda_brettschneider(
    co2_pct: npt.ArrayLike,
    o2_pct: npt.ArrayLike,
    co_ppm: npt.ArrayLike,
    hc_ppm: npt.ArrayLike,
    nox_ppm: npt.ArrayLike,
    h_to_c: float,
    o_to_c: float = 0.0,
    *,
    water_gas_k: float = WATER_GAS_K,
) -> np.ndarray:
    """Brettschneider (1979) lambda from the dry exhaust analysis (formula in module docstring).

    ``hc_ppm`` is ppm C1 (FID); pass 0 when HC is not measured. ppm are converted to % (x 1e-4).
    """
    co2 = np.asarray(co2_pct, dtype=np.float64)
    o2 = np.asarray(o2_pct, dtype=np.float64)
    co = np.asarray(co_ppm, dtype=np.float64) * 1e-4
    hc = np.asarray(hc_ppm, dtype=np.float64) * 1e-4
    no = np.asarray(nox_ppm, dtype=np.float64) * 1e-4
    h4 = h_to_c / 4.0
    o2_term = o_to_c / 2.0
    water_gas = h4 * water_gas_k / (water_gas_k + co / co2) - o2_term
    numerator = co2 + co / 2.0 + o2 + no / 2.0 + water_gas * (co2 + co)
    denominator = (1.0 + h4 - o2_term) * (co2 + co + hc)
    return numerator / denominator


def lambda_from_flows(
    air_g_per_s: npt.ArrayLike, fuel_g_per_s: npt.ArrayLike, afr_stoich: float
) -> np.ndarray:
    """lambda = (m_air / m_fuel) / AFR_stoich, with the blend's stoichiometric AFR."""
    return np.asarray(air_g_per_s, dtype=np.float64) / np.asarray(fuel_g_per_s) / afr_stoich


def lambda_spread_pct(*lambdas: npt.ArrayLike) -> np.ndarray:
    """Disagreement of several lambda estimates: (max - min) / mean x 100 %, ignoring NaN."""
    stack = np.vstack([np.asarray(x, dtype=np.float64) for x in lambdas])
    return 100.0 * (np.nanmax(stack, axis=0) - np.nanmin(stack, axis=0)) / np.nanmean(stack, axis=0)


# --- exhaust flow and brake-specific emissions ----------------------------------------------


@dataclass(frozen=True)
class ExhaustFlow:
    """Raw exhaust molar flow, wet and dry, and its water mole fraction (wet basis)."""

    wet_mol_per_s: float
    dry_mol_per_s: float
    x_h2o: float


def fuel_atom_flows_mol_per_s(fuel_g_per_s: float, fuel: FuelProperties) -> tuple[float, ...]:
    """Carbon, hydrogen and oxygen atom flows (mol/s) of a fuel mass flow of composition
    CH_a O_b: n_C = m w_C / M_C, n_H = a n_C, n_O = b n_C."""
    n_c = fuel_g_per_s * fuel.carbon_mass_fraction / M_C_G_PER_MOL
    return n_c, fuel.h_to_c * n_c, fuel.o_to_c * n_c


def exhaust_flow_from_air(
    air_g_per_s: float,
    fuel_g_per_s: float,
    fuel: FuelProperties,
    intake_h2o_mol_per_mol_dry_air: float = 0.0,
) -> ExhaustFlow:
    """Raw exhaust flow by the chemical balance of 40 CFR 1065.655, for complete combustion
    (CO, HC and NOx at ppm level change the mole count by < 0.1 %, neglected):
    CH_a O_b + (1 + a/4 - b/2) O2 -> CO2 + a/2 H2O, so per mole of fuel carbon the dry gas
    changes by -(a/4 - b/2) and water a/2 is formed; n_dry = n_air - n_C (a/4 - b/2),
    n_H2O = n_C a/2 + h n_air, n_wet = n_dry + n_H2O. ``air_g_per_s`` is dry air."""
    n_air = air_g_per_s / M_AIR_G_PER_MOL
    _, n_h, n_o = fuel_atom_flows_mol_per_s(fuel_g_per_s, fuel)
    n_dry = n_air - (n_h / 4.0 - n_o / 2.0)
    n_h2o = n_h / 2.0 + intake_h2o_mol_per_mol_dry_air * n_air
    n_wet = n_dry + n_h2o
    return ExhaustFlow(wet_mol_per_s=n_wet, dry_mol_per_s=n_dry, x_h2o=n_h2o / n_wet)


def dry_to_wet(x_dry: npt.ArrayLike, x_h2o: float) -> np.ndarray:
    """40 CFR 1065.659: x_wet = x_dry (1 - x_H2O), x_H2O the wet water mole fraction."""
    return np.asarray(x_dry, dtype=np.float64) * (1.0 - x_h2o)


def brake_specific_emission_g_per_kwh(mass_g: npt.ArrayLike, work_kwh: npt.ArrayLike) -> np.ndarray:
    """40 CFR 1065.650(a): e = m / W (total mass over the test interval over its work)."""
    return np.asarray(mass_g, dtype=np.float64) / np.asarray(work_kwh, dtype=np.float64)


def emission_mass_rate_g_per_s(
    x_wet_mol_per_mol: npt.ArrayLike, exhaust_wet_mol_per_s: float, molar_mass_g_per_mol: float
) -> np.ndarray:
    """Mass rate of a constituent in raw exhaust, m_dot = M x_wet n_dot_exh (1065.650(c))."""
    return molar_mass_g_per_mol * np.asarray(x_wet_mol_per_mol) * exhaust_wet_mol_per_s


def carbon_balance_ratio(
    fuel_carbon_mol_per_s: float,
    exhaust_dry_mol_per_s: float,
    co2_pct: float,
    co_ppm: float,
    hc_ppm: float = 0.0,
) -> float:
    """Carbon out over carbon in: n_dry (x_CO2 + x_CO + x_HC) / n_C,fuel (dry fractions; HC as
    C1). 1 when the analyzer, the fuel flows and the air flow (or lambda) are consistent."""
    x_c = co2_pct * 1e-2 + co_ppm * 1e-6 + hc_ppm * 1e-6
    return exhaust_dry_mol_per_s * x_c / fuel_carbon_mol_per_s


def measurement_emissions(
    log: pl.DataFrame,
    diesel_g_per_s: float,
    gas_g_per_s: float,
    speed_rpm: float,
    torque_nm: float,
    diesel: FuelProperties,
    gas: FuelProperties | None,
    *,
    path: str | Path = "emissions.csv",
    settle_s: float = 0.0,
    intake_h2o_mol_per_mol_dry_air: float = 0.0,
    analyzer_basis: str = "dry",
    intake_h2o_mol_per_mol: float | None = None,
) -> dict[str, float | str]:
    """One row of the ``emissions`` artefact for a fired measurement.

    Means and std over the steady window; lambda by O2 (Eq. 20 corrected), by Brettschneider
    (blend H/C, O/C from the measured flows) and from air/fuel flows when ``air_g_per_s`` is
    logged; the exhaust flow from the logged air flow, else from the air implied by the
    Brettschneider lambda (``exhaust_flow_method`` says which); the dry analysis converted to wet
    and the brake-specific NOx (as NO2), CO, CO2 (and HC when logged) in g/kWh; the carbon
    balance (carbon out / carbon in).

    ``analyzer_basis="wet"`` for an analyzer that measures the raw, wet gas (docs/bench_data.md:
    dry unless the campaign says otherwise): the concentrations are put on the dry basis with the
    balance's water, and the row reports them dry (``analyzer_basis`` says what was logged).

    Intake humidity (:mod:`pipelines.core.humidity`): the logged ``intake_h2o_mol_per_mol``
    channel's mean, else the given ``intake_h2o_mol_per_mol`` (campaign.toml): it enters the
    exhaust balance's water and corrects NOx by 40 CFR 1065.670 (``nox_humidity_corrected_*``
    columns); without either, nothing is corrected and ``nox_humidity_correction`` says so.

    Steps: :func:`_exhaust_window` (the steady window of a fired engine's exhaust),
    :func:`_exhaust_balance` (dry basis, Brettschneider lambda, air and exhaust flow),
    :func:`_lambda_columns`, :func:`_mass_rates_g_per_s`, then the row in g/h and g/kWh.
    """
    if analyzer_basis not in ("dry", "wet"):
        raise ValueError(f"analyzer_basis must be 'dry' or 'wet', got {analyzer_basis!r}")
    measured = _exhaust_window(log, path, settle_s)
    x_intake, humidity_source = _intake_humidity(measured, intake_h2o_mol_per_mol, path)
    if x_intake is not None:
        intake_h2o_mol_per_mol_dry_air = x_intake / (1.0 - x_intake)
    fuel_g = diesel_g_per_s + gas_g_per_s
    blend = blend_properties(diesel_g_per_s, gas_g_per_s, diesel, gas)
    bal = _exhaust_balance(measured, fuel_g, blend, intake_h2o_mol_per_mol_dry_air, analyzer_basis)
    s, exh = bal.dry, bal.exhaust
    lambdas = _lambda_columns(bal, fuel_g, blend)
    power = float(brake_power_kw(torque_nm, speed_rpm))
    rates = _mass_rates_g_per_s(bal)
    n_c, _, _ = fuel_atom_flows_mol_per_s(fuel_g, blend)
    row: dict[str, float | str] = dict(s)
    row.update(
        **lambdas,
        analyzer_basis=analyzer_basis,
        blend_h_to_c=blend.h_to_c,
        blend_afr_stoich=blend.afr_stoich,
        air_g_per_s_used=bal.air_g_per_s,
        exhaust_flow_method=bal.method,
        exhaust_wet_mol_per_s=exh.wet_mol_per_s,
        x_h2o_exhaust=exh.x_h2o,
        power_kw=power,
        carbon_balance_ratio=carbon_balance_ratio(
            n_c, exh.dry_mol_per_s, s["co2_pct"], s["co_ppm"], bal.hc_ppm
        ),
    )
    for species, rate in rates.items():
        g_per_h = float(rate) * 3600.0
        row[f"{species}_g_per_h"] = g_per_h
        row[f"{species}_g_per_kwh"] = g_per_h / power if power > 0.0 else float("nan")
    k_h = (
        float(humidity.nox_humidity_correction_factor(x_intake))
        if x_intake is not None
        else float("nan")
    )
    row.update(
        intake_h2o_mol_per_mol=x_intake if x_intake is not None else float("nan"),
        intake_humidity_source=humidity_source,
        nox_humidity_correction=(
            humidity.NOX_HUMIDITY_CORRECTION if x_intake is not None else humidity.NO_HUMIDITY
        ),
        nox_humidity_correction_factor=k_h,
        nox_humidity_corrected_g_per_h=float(row["nox_g_per_h"]) * k_h,
        nox_humidity_corrected_g_per_kwh=float(row["nox_g_per_kwh"]) * k_h,
    )
    return row


def _intake_humidity(
    measured: dict[str, float], given: float | None, path: str | Path
) -> tuple[float | None, str]:
    """The intake water [mol/mol] and where it comes from: the logged channel's mean ("logged"),
    else ``given`` ("campaign"), else None ("none"). A logged mean outside 0 to
    :data:`pipelines.core.humidity.INTAKE_H2O_MAX_MOL_PER_MOL` is refused
    (``implausible-concentration``)."""
    if "intake_h2o_mol_per_mol" in measured:
        x = float(measured["intake_h2o_mol_per_mol"])
        if not 0.0 <= x <= humidity.INTAKE_H2O_MAX_MOL_PER_MOL:
            raise BenchDataError(
                path,
                "implausible-concentration",
                f"mean intake_h2o_mol_per_mol {x:.4g} is outside 0-"
                f"{humidity.INTAKE_H2O_MAX_MOL_PER_MOL} mol/mol (saturated air at 40 degC holds "
                "0.073): check the unit (a mole fraction, not % RH or g/kg)",
            )
        return x, "logged"
    if given is not None:
        return float(given), "campaign"
    return None, "none"


def _exhaust_window(log: pl.DataFrame, path: str | Path, settle_s: float) -> dict[str, float]:
    """:func:`steady_window_stats`, refusing (``implausible-exhaust``) a window whose mean CO2
    and O2 are not the exhaust of a fired engine."""
    measured = steady_window_stats(log, path, settle_s=settle_s)
    if not (measured["co2_pct"] > 0.0 and measured["o2_pct"] < 100.0 * X_O2_AIR):
        raise BenchDataError(
            path,
            "implausible-exhaust",
            f"mean CO2 {measured['co2_pct']:.3g} % and O2 {measured['o2_pct']:.3g} % are not the "
            "exhaust of a fired engine (CO2 > 0, O2 < 20.95 %): check that the analyzer probe "
            "sampled the exhaust and the channels are not swapped or zeroed",
        )
    return measured


@dataclass(frozen=True)
class _Balance:
    """The analysis on the dry basis and the exhaust flow that goes with it."""

    dry: dict[str, float]
    """The steady-window statistics, gas channels on the dry basis."""
    hc_ppm: float
    """Dry HC (ppm C1), 0 when not logged."""
    lambda_brettschneider: float
    air_g_per_s: float
    """The logged air flow, else the air of the Brettschneider lambda."""
    method: str
    """``exhaust_flow_method``: "air-flow" or "brettschneider-lambda"."""
    exhaust: ExhaustFlow


def _exhaust_balance(
    measured: dict[str, float],
    fuel_g: float,
    blend: FuelProperties,
    intake_h2o_mol_per_mol_dry_air: float,
    analyzer_basis: str,
) -> _Balance:
    """Brettschneider's lambda of the dry analysis, the air flow (logged, else from that lambda)
    and the exhaust flow of the chemical balance. A wet analysis is put on the dry basis by the
    water of the balance, x_dry = x_wet/(1 - x), which depends on lambda: a fixed point,
    converged to 1e-12 in a few steps (one pass for a dry analysis)."""
    afr_atoms = blend.afr_stoich_atom_balance
    x_h2o = 0.0
    for _ in range(20 if analyzer_basis == "wet" else 1):
        s = dict(measured)
        for k in (*GAS_CHANNELS, *[f"{c}_std" for c in GAS_CHANNELS]):
            if k in s:
                s[k] = measured[k] / (1.0 - x_h2o)
        hc = float(s.get("hc_ppm", 0.0))
        lam_b = float(
            lambda_brettschneider(
                s["co2_pct"], s["o2_pct"], s["co_ppm"], hc, s["nox_ppm"], blend.h_to_c,
                blend.o_to_c,
            )
        )  # fmt: skip
        if "air_g_per_s" in s:
            air = float(s["air_g_per_s"])
            method = "air-flow"
        else:  # Brettschneider's lambda is against the atom-balance stoichiometric air
            air = lam_b * afr_atoms * fuel_g
            method = "brettschneider-lambda"
        exh = exhaust_flow_from_air(air, fuel_g, blend, intake_h2o_mol_per_mol_dry_air)
        converged = abs(exh.x_h2o - x_h2o) < 1e-12
        x_h2o = exh.x_h2o
        if converged:
            break
    return _Balance(s, hc, lam_b, air, method, exh)


AFR_BASIS = "atom-balance"
"""The one stoichiometric AFR basis of every lambda and of the exhaust flow: the atom balance of
the burnt blend's H/C and O/C (:func:`pipelines.core.fuels.stoichiometric_afr`; diesel CH1.80
14.50, the paper's LPG 15.55). Brettschneider's lambda and the 40 CFR 1065.655 chemical balance are
written in the same H/C, so lambda from the flows on this basis is the same quantity, and the
lambda-agreement check does not absorb a built-in 0.7 % offset. Table 6's diesel 14.6 (a rounded
value that does not match the H/C 1.80 and w_C 0.869 the balance uses) is kept as a sensitivity:
``lambda_flow_table6_afr`` (docs/method.md §7.2)."""


def _lambda_columns(bal: _Balance, fuel_g: float, blend: FuelProperties) -> dict[str, float]:
    """The lambdas of the row (from O2 by Eq. 20 and by the dry balance, Brettschneider, from the
    flows when the air flow is logged, on :data:`AFR_BASIS`, and on Table 6's AFR beside), their
    spread and Eq. 20's bias against Brettschneider."""
    s, lam_b = bal.dry, bal.lambda_brettschneider
    lam_o2 = float(lambda_from_o2(s["o2_pct"]))
    lam_o2_bal = float(lambda_from_o2_balance(s["o2_pct"], blend.h_to_c, blend.o_to_c))
    # one stoichiometric basis (AFR_BASIS): the atom balance of the blend's H/C, O/C, as
    # Brettschneider and the exhaust flow; Table 6's (diesel 14.6) beside as a sensitivity
    afr_atoms = blend.afr_stoich_atom_balance
    flows = bal.method == "air-flow"
    lam_flow = float(lambda_from_flows(bal.air_g_per_s, fuel_g, afr_atoms)) if flows else np.nan
    lam_flow_t6 = (
        float(lambda_from_flows(bal.air_g_per_s, fuel_g, blend.afr_stoich)) if flows else np.nan
    )
    return {
        "lambda_o2": lam_o2,
        "lambda_o2_balance": lam_o2_bal,
        "lambda_brettschneider": lam_b,
        "lambda_flow": lam_flow,
        "lambda_flow_table6_afr": lam_flow_t6,
        "blend_afr_stoich_atom_balance": afr_atoms,
        "lambda_spread_pct": float(lambda_spread_pct([lam_o2_bal], [lam_b], [lam_flow])[0]),
        "lambda_o2_eq20_bias_pct": 100.0 * (lam_o2 / lam_b - 1.0),
    }


def _mass_rates_g_per_s(bal: _Balance) -> dict[str, np.ndarray]:
    """Mass rates of NOx (as NO2), CO, CO2 and (when logged) HC in the raw exhaust: the dry
    fractions put on the wet basis with the exhaust's water (40 CFR 1065.659, 1065.650(c))."""
    s, exh = bal.dry, bal.exhaust
    rates = {
        "nox": emission_mass_rate_g_per_s(
            dry_to_wet(s["nox_ppm"] * 1e-6, exh.x_h2o), exh.wet_mol_per_s, M_NO2_G_PER_MOL
        ),
        "co": emission_mass_rate_g_per_s(
            dry_to_wet(s["co_ppm"] * 1e-6, exh.x_h2o), exh.wet_mol_per_s, M_CO_G_PER_MOL
        ),
        "co2": emission_mass_rate_g_per_s(
            dry_to_wet(s["co2_pct"] * 1e-2, exh.x_h2o), exh.wet_mol_per_s, M_CO2_G_PER_MOL
        ),
    }
    if "hc_ppm" in s:
        rates["hc"] = emission_mass_rate_g_per_s(
            dry_to_wet(bal.hc_ppm * 1e-6, exh.x_h2o), exh.wet_mol_per_s, M_HC_C1_G_PER_MOL
        )
    return rates


# --- asset checks ---------------------------------------------------------------------------

LAMBDA_BAND_PCT = 5.0
"""Band for the spread of the three lambdas: from O2 (by the dry balance,
:func:`lambda_from_o2_balance`), Brettschneider, and air/fuel flows. An O2 reading error of
0.1 %-point alone moves lambda by ~2 % at lambda 4.4 (light load), and CO/HC/NO shift the O2 balance by up to ~1.5 %. Eq. 20 itself
(``lambda_o2``) reads 3-7 % high for diesel/LPG at lambda 1.5-4.5 (its dry-basis bias), so it is
reported beside (``lambda_o2_eq20_bias_pct``), not held to this band. The O2 term grows with
lambda (d lambda / lambda = lambda d O2 / 20.95 %, the air's O2 over what the exhaust lacks of
it), so above :data:`LAMBDA_BAND_REFERENCE` the band widens in proportion: 10 % at idle's lambda
of about 9 (the test plan's idle point, docs/method.md §7.7)."""
LAMBDA_BAND_REFERENCE = 4.4
"""The lambda at which :data:`LAMBDA_BAND_PCT` was set (the light-load OPs of the demo)."""
CARBON_BALANCE_TOLERANCE = 0.05
"""|carbon out / carbon in - 1| allowed: 5 % (analyzer span ~2 %, fuel and air flow ~2 %)."""


def check_lambda_agreement(
    emissions: pl.DataFrame, band_pct: float = LAMBDA_BAND_PCT
) -> pl.DataFrame:
    """Asset check: per measurement the spread of the available lambdas (from O2 by the dry
    balance, Brettschneider, air/fuel flows; NaN = not logged) and ``passed`` = spread <=
    ``band_pct`` (:data:`LAMBDA_BAND_PCT`) times max(1, mean lambda / :data:`LAMBDA_BAND_REFERENCE`)
    (the O2 term's sensitivity grows with lambda)."""
    names = ("lambda_o2_balance", "lambda_brettschneider", "lambda_flow")
    cols = [c for c in names if c in emissions.columns]
    lam = pl.concat_list(
        [pl.col(c).cast(pl.Float64).fill_nan(None) for c in cols]
    ).list.drop_nulls()
    return (
        emissions.select(
            "measurement",
            *cols,
            (100.0 * (lam.list.max() - lam.list.min()) / lam.list.mean()).alias(
                "lambda_spread_pct"
            ),
            (band_pct * pl.max_horizontal(lam.list.mean() / LAMBDA_BAND_REFERENCE, 1.0)).alias(
                "band"
            ),
        )
        .with_columns(passed=pl.col("lambda_spread_pct") <= pl.col("band"))
        .drop("band")
    )


def check_carbon_balance(
    emissions: pl.DataFrame, tolerance: float = CARBON_BALANCE_TOLERANCE
) -> pl.DataFrame:
    """Asset check: per measurement ``carbon_balance_ratio`` (carbon in CO2 + CO + HC at the
    computed exhaust flow over carbon in the fuel flows) and ``passed`` = |ratio - 1| <= tol."""
    return emissions.select(
        "measurement",
        "carbon_balance_ratio",
        "exhaust_flow_method",
        ((pl.col("carbon_balance_ratio") - 1.0).abs() <= tolerance).alias("passed"),
    )


# --- one fired measurement, both artefacts ----------------------------------------------------


def fired_measurement_rows(
    emissions_log: pl.DataFrame,
    scales_log: pl.DataFrame,
    *,
    speed_rpm: float,
    torque_nm: float,
    diesel_energy_share: float,
    gas: FuelProperties | None = None,
    keys: dict[str, object] | None = None,
    emissions_path: str | Path = "emissions.csv",
    scales_path: str | Path = "fuel_scales.csv",
    strict_scales: bool = False,
    settle_s: float = 0.0,
    analyzer_basis: str = "dry",
    intake_h2o_mol_per_mol: float | None = None,
) -> tuple[dict[str, object], dict[str, object]]:
    """The ``emissions`` row and the ``substitution_ratio`` row of one fired measurement.

    Fuel flows from the scale log (:func:`pipelines.exhaust.fuel_flow.fuel_flows_from_log`; with
    ``strict_scales`` an unsteady log raises ``BenchDataError``, else the ``*_steady`` flags
    say so), then :func:`measurement_emissions` with those flows and the blend of diesel and
    ``gas`` (the campaign's gas as resolved from the registry,
    :func:`pipelines.core.fuels.fuel_properties`; None for diesel alone). ``keys`` (campaign,
    measurement, op, fuel ...) lead both rows.
    """
    gas_props = gas
    scale_flows = fuel_flows_from_log(scales_log, scales_path, strict=strict_scales)
    raise_if_not_consuming(scale_flows, scales_path, uses_gas=gas_props is not None)
    flows = fuel_flow_row(scale_flows)
    lead = dict(keys or {})
    em_row = measurement_emissions(
        emissions_log,
        float(flows["diesel_g_per_s"]),
        float(flows["gas_g_per_s"]),
        speed_rpm,
        torque_nm,
        DIESEL,
        gas_props,
        path=emissions_path,
        settle_s=settle_s,
        analyzer_basis=analyzer_basis,
        intake_h2o_mol_per_mol=intake_h2o_mol_per_mol,
    )
    lhv_gas = gas_props.lhv_j_per_kg if gas_props else DIESEL.lhv_j_per_kg
    sr_frame = substitution_ratio_table(
        pl.DataFrame(
            [
                {
                    **flows,
                    "speed_rpm": speed_rpm,
                    "torque_nm": torque_nm,
                    "diesel_energy_share": diesel_energy_share,
                }
            ]
        ),
        DIESEL.lhv_j_per_kg,
        lhv_gas,
    )
    sr_row = {**sr_frame.row(0, named=True), "gas": gas_props.name if gas_props else None}
    # plausibility gates: refusals before either row is written (the asset checks stay)
    window = emissions_log.filter(pl.col("time_s") >= pl.col("time_s").min() + settle_s)
    blend = blend_properties(
        float(flows["diesel_g_per_s"]), float(flows["gas_g_per_s"]), DIESEL, gas_props
    )
    plausibility.check_analyzer_concentrations(
        window, emissions_path, carbon_ratio=carbon_ratio_to_diesel(blend)
    )
    plausibility.check_analyzer_channels_vary(window, emissions_path)
    plausibility.check_brake_efficiency_pct(float(sr_row["brake_efficiency_pct"]), scales_path)
    plausibility.check_carbon_balance_ratio(float(em_row["carbon_balance_ratio"]), emissions_path)
    plausibility.check_sr_pct(
        float(sr_row["sr_pct"]),
        float(sr_row["sr_nominal_pct"]),
        str(lead["fuel"]) if lead.get("fuel") else None,
        scales_path,
    )
    return {**lead, **em_row}, {**lead, **sr_row}
