"""Energy balance of a fired measurement (docs/method.md §6, "Energy balance"): the combustion
efficiency from the exhaust, the apparent one from the pressure analysis, and where the fuel's
energy goes, per cylinder and cycle.

- Combustion efficiency from the exhaust (Heywood, *Internal Combustion Engine Fundamentals*,
  1988, Eq. 4.69):

      eta_c = 1 - sum_i x_i Q_LHV,i / ([m_f / (m_a + m_f)] Q_LHV,f)
            = 1 - sum_i m_dot_i Q_LHV,i / sum_f m_dot_f Q_LHV,f

  (the mass fractions x_i of the exhaust times the exhaust flow m_a + m_f are the mass rates),
  i = CO, H2 and the unburned hydrocarbons. Heating values: CO and H2 from the formation
  enthalpies of Cantera's ``nasa_gas.yaml`` (:func:`pipelines.core.species.lower_heating_value_j_per_mol`:
  283.0 kJ/mol CO = 10.10 MJ/kg, 241.8 kJ/mol H2 = 119.9 MJ/kg, the 10.1 and 120 MJ/kg
  Heywood uses with Eq. 4.69); the hydrocarbons (an FID's ppm C1, the exhaust stage's ``hc_g_per_h`` as
  CH1.85) at the heating value of the burned blend per mole of carbon, LHV_blend / (w_C / M_C)
  (Heywood §4.9: the unburned hydrocarbons at the fuel's heating value; the blend's, since the
  FID does not tell the diesel's from the gas's: per carbon the LPG's is 15 % above the
  diesel's, so at DF70's light load, where the HC is mostly gas, eta_c reads up to a few tenths
  of a %-point high). H2, which an exhaust analyzer rarely measures, from the water-gas
  equilibrium K = [CO][H2O] / ([CO2][H2]) = 3.5 (the constant of Brettschneider's lambda,
  :data:`pipelines.exhaust.emissions.WATER_GAS_K`) with the hydrogen of the fuel shared between
  H2O and H2 (Brettschneider's hydrogen balance):

      [H2] / [CO] = (alpha / 2) ([CO] + [CO2]) / ([CO] + K [CO2]),   alpha = H/C of the blend;

  a measured H2 mass rate replaces it (``h2_basis`` says which).
- Apparent combustion efficiency from the pressure: the fuel burn's heat (``total_hr_j``, the
  heat release with the wall heat added back, gas properties from the charge) over the fuel
  energy the scales fed, 100 Q_fb / E_fuel. The net heat (Eq. 17, wall loss not added back)
  over the same energy is ``net_heat_fraction_pct``, the figure
  ``apparent_combustion_efficiency_pct`` was before.
- Agreement of the two: within :data:`EFFICIENCY_AGREEMENT_BAND_PCT_POINTS` (4 %-points). The
  pressure-based figure carries the wall-heat model: the wall-heat correlations are uncertain by
  some 30 % (Heywood ch. 12: Woschni's and Hohenberg's fluxes differ by that much at one
  point), and a +-30 % wall heat moves the fuel burn's heat by -3.6/+4.6 % on an independent
  cylinder model (NASA properties, Hohenberg wall heat); the scales and the LHV add about 1 %
  each. 4 %-points is
  that budget's 1-sigma sum; a larger gap is an analysis (wall heat, TDC, gain) or a fuel-flow
  fault, not a combustion loss.
- Where the fuel energy goes, per cylinder and cycle [J], from the pressure analysis and the
  exhaust (:func:`energy_balance_j`): brake work (BMEP V_d), friction and pumping (the closed
  part's work less the brake work), the wall heat of the fuel burn over [IVC, EVO], the
  exhaust's sensible energy (the charge's sensible energy at EVO above IVC by the closed part's
  first law, Q_fb - W_closed - Q_wall: the exhaust temperature is not measured, so not its
  enthalpy from it), the unburned chemical energy from the exhaust (1 - eta_c) E_fuel, and what
  the two analyses leave unaccounted, E_fuel - Q_fb - (1 - eta_c) E_fuel = (eta_c - eta_app)
  E_fuel (negative when the pressure analysis finds more heat than the exhaust allows).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from pipelines.core.fuels import FuelProperties
from pipelines.core.species import lower_heating_value_j_per_mol
from pipelines.exhaust.emissions import M_CO_G_PER_MOL, M_HC_C1_G_PER_MOL, WATER_GAS_K

FloatArray = npt.NDArray[np.float64]

M_H2_G_PER_MOL = 2.01588
"""Molar mass of H2 (40 CFR 1065.1005 Table 2)."""
EFFICIENCY_AGREEMENT_BAND_PCT_POINTS = 4.0
"""Band of |apparent - exhaust| combustion efficiency [%-points] (module docstring)."""
H2_ESTIMATED = f"water-gas equilibrium estimate (K = {WATER_GAS_K:g})"
H2_MEASURED = "measured"
"""Values of ``exhaust_h2_basis``: where the H2 of the exhaust efficiency came from."""
ENERGY_BALANCE_COLUMNS: tuple[str, ...] = (
    "energy_brake_work_j",
    "energy_friction_pumping_j",
    "energy_wall_heat_j",
    "energy_exhaust_sensible_j",
    "energy_unburned_j",
    "energy_unaccounted_j",
)
"""The parts of the fuel energy per cylinder and cycle, in the order they are stacked; they sum
to ``fuel_energy_per_cycle_j``."""


def heating_value_j_per_mol(species: str) -> float:
    """LHV of CO or H2 per mole [J/mol] from the formation enthalpies (module docstring)."""
    return lower_heating_value_j_per_mol(species)


def hc_heating_value_j_per_mol_c1(fuel: FuelProperties) -> float:
    """Heating value of the unburned hydrocarbons per mole of carbon [J/mol C]: the burned
    blend's, LHV / (w_C / M_C) (module docstring)."""
    return fuel.lhv_j_per_kg / fuel.carbon_mol_per_kg


def h2_to_co_ratio(
    co_ppm: npt.ArrayLike,
    co2_pct: npt.ArrayLike,
    h_to_c: float,
    *,
    k: float = WATER_GAS_K,
) -> FloatArray:
    """Moles of H2 per mole of CO in the exhaust by the water-gas equilibrium (module
    docstring): (alpha / 2) (CO + CO2) / (CO + K CO2), concentrations on one basis."""
    co = np.asarray(co_ppm, dtype=np.float64) * 1e-6
    co2 = np.asarray(co2_pct, dtype=np.float64) * 1e-2
    return 0.5 * h_to_c * (co + co2) / (co + k * co2)


def unburned_chemical_power_w(
    co_g_per_s: float,
    hc_g_per_s: float,
    h2_g_per_s: float,
    hc_j_per_mol_c1: float,
) -> dict[str, float]:
    """Chemical power [W] of the exhaust's CO, HC (mass as CH1.85 per C1, as the exhaust stage
    gives it) and H2: n_dot_i Q_LHV,i, and their sum ``total``."""
    parts = {
        "co": co_g_per_s / M_CO_G_PER_MOL * heating_value_j_per_mol("CO"),
        "hc": hc_g_per_s / M_HC_C1_G_PER_MOL * hc_j_per_mol_c1,
        "h2": h2_g_per_s / M_H2_G_PER_MOL * heating_value_j_per_mol("H2"),
    }
    parts["total"] = parts["co"] + parts["hc"] + parts["h2"]
    return parts


def combustion_efficiency_exhaust_pct(fuel_power_w: float, unburned_power_w: float) -> float:
    """Heywood Eq. 4.69 in mass rates: 100 (1 - sum_i m_dot_i Q_LHV,i / sum_f m_dot_f Q_LHV,f)."""
    if not fuel_power_w > 0.0:
        return math.nan
    return 100.0 * (1.0 - unburned_power_w / fuel_power_w)


def exhaust_combustion_efficiency(
    emissions: Mapping[str, float | None],
    *,
    fuel_power_w: float,
    blend: FuelProperties,
    h2_g_per_s: float | None = None,
) -> dict[str, float | str]:
    """The exhaust's combustion efficiency of one fired measurement from its ``emissions`` row
    (``co_g_per_h``, ``hc_g_per_h``, ``co_ppm``, ``co2_pct``; the HC not logged: NaN, nothing
    to judge) and the scales' fuel power: ``combustion_efficiency_exhaust_pct``,
    ``exhaust_h2_basis`` (:data:`H2_ESTIMATED` or :data:`H2_MEASURED` for a given
    ``h2_g_per_s``) and the unburned chemical power of each species [W]."""
    co = emissions.get("co_g_per_h")
    hc = emissions.get("hc_g_per_h")
    if co is None or hc is None or not (np.isfinite(co) and np.isfinite(hc)):
        return {
            "combustion_efficiency_exhaust_pct": math.nan,
            "exhaust_h2_basis": "",
            "unburned_co_w": math.nan,
            "unburned_hc_w": math.nan,
            "unburned_h2_w": math.nan,
        }
    co_g_per_s, hc_g_per_s = float(co) / 3600.0, float(hc) / 3600.0
    if h2_g_per_s is None:
        ratio = float(
            h2_to_co_ratio(float(emissions["co_ppm"] or 0.0), float(emissions["co2_pct"] or 0.0),
                           blend.h_to_c)
        )  # fmt: skip
        h2 = co_g_per_s / M_CO_G_PER_MOL * ratio * M_H2_G_PER_MOL
        basis = H2_ESTIMATED
    else:
        h2, basis = float(h2_g_per_s), H2_MEASURED
    power = unburned_chemical_power_w(
        co_g_per_s, hc_g_per_s, h2, hc_heating_value_j_per_mol_c1(blend)
    )
    return {
        "combustion_efficiency_exhaust_pct": combustion_efficiency_exhaust_pct(
            fuel_power_w, power["total"]
        ),
        "exhaust_h2_basis": basis,
        "unburned_co_w": power["co"],
        "unburned_hc_w": power["hc"],
        "unburned_h2_w": power["h2"],
    }


def energy_balance_j(
    *,
    fuel_energy_j: float,
    fuel_burn_heat_j: float,
    closed_work_j: float,
    brake_work_j: float,
    wall_heat_j: float,
    combustion_efficiency_exhaust_pct: float,
) -> dict[str, float]:
    """Where the fuel energy of one cylinder and cycle goes [J] (:data:`ENERGY_BALANCE_COLUMNS`,
    module docstring); the parts sum to ``fuel_energy_j`` by construction, the information is
    in their sizes and in ``energy_unaccounted_j``. The unburned part NaN (and with it the
    unaccounted) without the exhaust's efficiency."""
    unburned = fuel_energy_j * (1.0 - combustion_efficiency_exhaust_pct / 100.0)
    return {
        "energy_brake_work_j": brake_work_j,
        "energy_friction_pumping_j": closed_work_j - brake_work_j,
        "energy_wall_heat_j": wall_heat_j,
        "energy_exhaust_sensible_j": fuel_burn_heat_j - closed_work_j - wall_heat_j,
        "energy_unburned_j": unburned,
        "energy_unaccounted_j": fuel_energy_j - fuel_burn_heat_j - unburned,
    }


def check_combustion_efficiency_agreement(
    apparent_pct: npt.ArrayLike,
    exhaust_pct: npt.ArrayLike,
    band_pct_points: float = EFFICIENCY_AGREEMENT_BAND_PCT_POINTS,
) -> npt.NDArray[np.bool_]:
    """True where |apparent - exhaust| <= ``band_pct_points`` or either is not finite (no
    scales or no HC: nothing to compare)."""
    a = np.asarray(apparent_pct, dtype=np.float64)
    e = np.asarray(exhaust_pct, dtype=np.float64)
    finite = np.isfinite(a) & np.isfinite(e)
    return ~finite | (np.abs(a - e) <= band_pct_points)
