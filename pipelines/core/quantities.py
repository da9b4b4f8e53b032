"""The quantity registry: for every column the warehouse, its views and the report show, its
human label, its unit, the decimals it is printed with, and what kind of quantity it is: a
per-cycle metric of the combustion kernel or a mean, a crank angle (and among those a position,
whose zero is TDC), with a standard uncertainty ``u_<name>`` or not, a headline figure or not.
One mapping, :data:`QUANTITIES`, read by :mod:`pipelines.report.render` for headers and
rounding, by the Dagster column schemas and partition pages, and by ``cyclebench sql``;
nothing is guessed from a column's name ending (``dpdphi_max_bar_per_deg`` is a pressure-rise
rate in bar/°CA, not an angle). The lists that must agree with it (the kernel's
``METRIC_COLUMNS``, the report's headline columns, the SQL views' metric and uncertainty lists,
the interval-scale angles of the change views) are held equal to it by
tests/pipelines/core/test_quantity_registry.py.

Decimals follow what each quantity is resolved to: analyzer ppm to 1 ppm and % to 0.01 %-points
(the analyzer's resolution, AVL/Horiba data sheets), crank angles to 0.1 °CA (the crank-angle
grid, docs/method.md §5), pressures to 0.01 bar, heat to 1 J, SR to 0.1 %-points (the paper's
Table 7), fuel flows to 1 g/h (0.001 kg/h), BSFC to 0.1 g/kWh.

A column added to a report table gets its entry here (tests/assets/test_report_tables.py checks
that every column of the report's tables has one). A header ``<label> [<unit>]``;
``Quantity.angle`` marks crank angles, whose change is given in °CA, not in %.

Adding a per-cycle combustion metric: its kernel function and column in
``pipelines/combustion/metrics.py``, one entry here (``per_cycle=True``), and, if it is to be
compared across fuels, its line in ``sql/metrics_by_op_and_fuel.sql``; the registry test names
whatever is left out.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass


@dataclass(frozen=True)
class Quantity:
    label: str
    unit: str = ""
    decimals: int = 3
    angle: bool = False
    """A crank angle: its change versus DF100 is stated in °CA (a % of an angle means nothing)."""
    position: bool = False
    """A crank-angle position (zero at TDC, a convention: an interval scale), not a duration."""
    per_cycle: bool = False
    """A per-cycle metric of the combustion kernel (averaged over the cycles of a measurement)."""
    uncertain: bool = False
    """The warehouse carries its standard uncertainty as ``u_<name>`` (GUM, docs/method.md §11)."""
    headline: bool = False
    """Shown in the report's headline (the cycle's g/km and l/100 km)."""

    @property
    def header(self) -> str:
        return f"{self.label} [{self.unit}]" if self.unit else self.label


def _q(
    label: str,
    unit: str = "",
    decimals: int = 3,
    *,
    angle: bool = False,
    position: bool = False,
    per_cycle: bool = False,
    uncertain: bool = False,
    headline: bool = False,
) -> Quantity:
    return Quantity(
        label, unit, decimals, angle or position, position, per_cycle, uncertain, headline
    )


def _metric(label: str, unit: str = "", decimals: int = 3, **kind: bool) -> Quantity:
    """A per-cycle metric of the combustion kernel (``METRIC_COLUMNS``)."""
    return _q(label, unit, decimals, per_cycle=True, **kind)


CA = "°CA"

_CYCLE_SPECIES = (("nox", "NOx", 3), ("co", "CO", 3), ("co2", "CO2", 1))
"""The cycle's g/km species: column stem, label, decimals."""
_CYCLE_FUELS = (("diesel", "Diesel"), ("gas", "Gas"))
"""The cycle's l/100 km fuels: column stem, label."""
_CYCLE_PARTS = (
    ("", ""),
    ("_covered", " covered"),
    ("_uncovered", " uncovered"),
    ("_idle", " idle"),
    ("_overrun", " overrun"),
    ("_paper", " paper's way"),
)
"""The parts of a cycle figure (pipelines.exhaust.cycle_results): column suffix, label suffix."""
_CYCLE_U_PARTS = (
    ("", ""),
    ("_covered", " covered"),
    ("_instrument", " instrument"),
    ("_model", " model"),
)
"""The parts of a cycle figure's standard uncertainty: column suffix, label suffix."""

QUANTITIES: dict[str, Quantity] = {
    # keys
    "campaign": _q("Campaign"),
    "op": _q("OP"),
    "OP": _q("OP"),
    "fuel": _q("Fuel"),
    "Fuel": _q("Fuel"),
    "metric": _q("Quantity"),
    "change": _q("Change in"),
    "component": _q("Component"),
    # the measurements set aside (rejected_measurements)
    "measurement": _q("Measurement"),
    "stage": _q("Set aside at"),
    "rule": _q("Rule"),
    "file": _q("File"),
    "reason": _q("Reason"),
    "source": _q("Source"),
    "n_measurements": _q("Measurements", "", 0),
    "Measurements": _q("Measurements", "", 0),
    # exhaust (emissions, emissions_by_op_and_fuel; paper Figs. 11-14)
    "nox_ppm": _q("NOx", "ppm", 0, uncertain=True),
    "co_ppm": _q("CO", "ppm", 0, uncertain=True),
    "hc_ppm": _q("HC", "ppm", 0, uncertain=True),
    "co2_pct": _q("CO2", "%", 2, uncertain=True),
    "o2_pct": _q("O2", "%", 2, uncertain=True),
    "nox_ppm_std": _q("NOx std", "ppm", 1),
    "co_ppm_std": _q("CO std", "ppm", 1),
    "hc_ppm_std": _q("HC std", "ppm", 1),
    "co2_pct_std": _q("CO2 std", "%", 3),
    "o2_pct_std": _q("O2 std", "%", 3),
    "lambda_o2": _q("λ (O2)", "-", 2),
    "lambda_brettschneider": _q("λ (Brettschneider)", "-", 2),
    "lambda_flow": _q("λ (flows)", "-", 2),
    "lambda_o2_balance": _q("λ (O2 balance)", "-", 2),
    "lambda_spread_pct": _q("λ spread", "%", 1),
    "nox_g_per_kwh": _q("NOx", "g/kWh", 2, uncertain=True),
    "co_g_per_kwh": _q("CO", "g/kWh", 2, uncertain=True),
    "co2_g_per_kwh": _q("CO2", "g/kWh", 0, uncertain=True),
    "hc_g_per_kwh": _q("HC", "g/kWh", 2, uncertain=True),
    # substitution ratio (Eq. 19), fuel flows, BSFC, efficiency
    "diesel_g_per_s": _q("Diesel flow", "g/s", 3, uncertain=True),
    "gas_g_per_s": _q("Gas flow", "g/s", 3, uncertain=True),
    "sr_nominal_pct": _q("SR nominal", "%", 1),
    "sr_pct": _q("SR measured", "%", 1, uncertain=True),
    "sr_se_pct": _q("SR std error", "%-pt", 2),
    "sr_error_pct": _q("SR deviation", "%-pt", 1),
    "bsfc_g_per_kwh": _q("BSFC", "g/kWh", 1, uncertain=True),
    "bsfc_diesel_eq_g_per_kwh": _q("BSFC diesel-equivalent", "g/kWh", 1),
    "brake_efficiency_pct": _q("Brake efficiency", "%", 1),
    # the substitution_ratio_table view names its columns for print already
    "Diesel [kg/h]": _q("Diesel", "kg/h", 3),
    "Gas": _q("Gas"),
    "Gas [kg/h]": _q("Gas", "kg/h", 3),
    "SR nominal [%]": _q("SR nominal", "%", 1),
    "SR measured [%]": _q("SR measured", "%", 1),
    "SR deviation [%-pt]": _q("SR deviation", "%-pt", 1),
    "BSFC [g/kWh]": _q("BSFC", "g/kWh", 1),
    "Brake efficiency [%]": _q("Brake efficiency", "%", 1),
    # combustion (combustion_metrics, combustion_by_op_and_fuel; paper §5.1): the kernel's
    # per-cycle metrics (METRIC_COLUMNS), then the means of a measurement
    "imep_net_bar": _metric("IMEP net", "bar", 2, uncertain=True),
    "imep_gross_bar": _metric("IMEP gross", "bar", 2, uncertain=True),
    "pmep_bar": _metric("PMEP", "bar", 2),
    "pmax_bar": _metric("p max", "bar", 1, uncertain=True),
    "pmax_deg": _metric("p max at", CA, 1, position=True),
    "dpdphi_max_bar_per_deg": _metric("max dp/dφ", f"bar/{CA}", 2),
    "dpdphi_max_deg": _metric("max dp/dφ at", CA, 1, position=True),
    "peak_hrr_j_per_deg": _metric("peak HRR", f"J/{CA}", 1),
    "peak_hrr_deg": _metric("peak HRR at", CA, 1, position=True),
    "peak_hrr_unfiltered_j_per_deg": _metric("peak HRR unfiltered", f"J/{CA}", 1),
    "soc_deg": _metric("SOC", CA, 1, position=True),
    "ca10_deg": _metric("CA10", CA, 1, position=True, uncertain=True),
    "ca50_deg": _metric("CA50", CA, 1, position=True, uncertain=True),
    "ca90_deg": _metric("CA90", CA, 1, position=True, uncertain=True),
    "burn_duration_deg": _metric("Burn duration CA10-90", CA, 1, angle=True),
    "total_hr_j": _metric("Heat released", "J", 0, uncertain=True),
    "total_gross_hr_j": _metric("Gross heat released (net + wall)", "J", 0),
    "soc_net_deg": _metric("SOC (net)", CA, 1, position=True),
    "ca10_net_deg": _metric("CA10 (net)", CA, 1, position=True),
    "ca50_net_deg": _metric("CA50 (net)", CA, 1, position=True),
    "ca90_net_deg": _metric("CA90 (net)", CA, 1, position=True),
    "burn_duration_net_deg": _metric("Burn duration CA10-90 (net)", CA, 1, angle=True),
    "total_hr_net_j": _metric("Net heat released", "J", 0),
    "soc_main_deg": _metric("SOC of the main combustion", CA, 1, position=True),
    "n_combustion_events": _metric("Combustion events", "", 0),
    "event1_heat_j": _metric("Heat of event 1", "J", 1),
    "event2_heat_j": _metric("Heat of event 2", "J", 1),
    "event3_heat_j": _metric("Heat of events 3+", "J", 1),
    "bmep_bar": _q("BMEP", "bar", 2),
    "fmep_bar": _q("FMEP", "bar", 2),
    "cov_imep_pct": _q("COV of IMEP", "%", 2),
    "apparent_combustion_efficiency_pct": _q("Combustion efficiency (pressure)", "%", 1),
    "combustion_efficiency_exhaust_pct": _q("Combustion efficiency (exhaust)", "%", 1),
    "net_heat_fraction_pct": _q("Net heat / fuel energy", "%", 1),
    "fuel_energy_per_cycle_j": _q("Fuel energy", "J", 0),
    "closed_work_j": _q("Work IVC-EVO", "J", 0),
    "energy_brake_work_j": _q("Brake work", "J", 0),
    "energy_friction_pumping_j": _q("Friction and pumping", "J", 0),
    "energy_wall_heat_j": _q("Wall heat", "J", 0),
    "energy_exhaust_sensible_j": _q("Exhaust sensible", "J", 0),
    "energy_unburned_j": _q("Unburned chemical", "J", 0),
    "energy_unaccounted_j": _q("Unaccounted", "J", 0),
    # cycle weighting
    "nox_change_vs_df100_pct": _q("NOx vs DF100", "%", 1),
    "co_change_vs_df100_pct": _q("CO vs DF100", "%", 1),
    "co2_change_vs_df100_pct": _q("CO2 vs DF100", "%", 1),
    "cycle_share_covered_pct": _q("Cycle share covered", "%", 1),
    "same_coverage_as_df100": _q("Same coverage as DF100"),
    # fuel properties (paper Table 6)
    "lhv_mj_per_kg": _q("LHV", "MJ/kg", 2),
    "lhv_paper_mj_per_kg": _q("LHV (paper)", "MJ/kg", 2),
    "afr_stoich": _q("AFR stoich.", "kg/kg", 2),
    "afr_stoich_paper": _q("AFR stoich. (paper)", "kg/kg", 2),
    "afr_stoich_atom_balance": _q("AFR stoich. (atom balance)", "kg/kg", 2),
    "h_to_c": _q("H/C", "mol/mol", 3),
    "o_to_c": _q("O/C", "mol/mol", 3),
    "carbon_mass_fraction": _q("Carbon mass fraction", "kg/kg", 3),
    "molar_mass_g_per_mol": _q("Molar mass", "g/mol", 1),
    "molar_mass_paper_g_per_mol": _q("Molar mass (paper)", "g/mol", 1),
    "hydrogen_mass_fraction": _q("Hydrogen mass fraction", "kg/kg", 3),
    "oxygen_mass_fraction": _q("Oxygen mass fraction", "kg/kg", 3),
    "lhv_formation_mj_per_kg": _q("LHV (formation enthalpies)", "MJ/kg", 2),
    "density_kg_per_m3": _q("Density (15 °C)", "kg/m³", 3),
    "kind": _q("Kind"),
    # coverage and cycle results (cycle_weighted_emissions, cycle_results)
    "weighting": _q("Weighting"),
    "counted_seconds_covered_pct": _q("Counted seconds covered", "%", 1),
    "cycle_time_covered_pct": _q("Cycle time covered", "%", 1),
    "positive_work_covered_pct": _q("Positive work covered", "%", 1),
    "ops_measured": _q("OPs measured", "", 0),
    "covered_seconds": _q("Covered", "s", 0),
    "covered_positive_work_kwh": _q("Covered positive work", "kWh", 3),
    "uncovered_positive_work_kwh": _q("Uncovered positive work", "kWh", 3),
    "uncovered_seconds_with_power": _q("Uncovered powered", "s", 0),
    "seconds_without_power": _q("Without power", "s", 0),
    "max_measured_power_kw": _q("Max measured OP power", "kW", 1),
    "max_uncovered_power_kw": _q("Max uncovered power", "kW", 1),
    "uncovered_map": _q("Uncovered part estimated by"),
    "overrun": _q("Overrun"),
    "idle_seconds": _q("Idle", "s", 0),
    "overrun_seconds": _q("Overrun", "s", 0),
    "interpolated_seconds": _q("Interpolated", "s", 0),
    "beyond_measured_seconds": _q("Beyond the measured points", "s", 0),
    "work_beyond_measured_pct": _q("Work beyond the measured points", "%", 1),
    "cycle_distance_km": _q("Cycle distance", "km", 2),
    **{
        f"{s}{part}_g_per_km": _q(
            f"{label}{name}",
            "g/km",
            d,
            uncertain=part in ("", "_covered"),
            headline=part == "" or (s != "co" and part in ("_covered", "_paper")),
        )
        for s, label, d in _CYCLE_SPECIES
        for part, name in _CYCLE_PARTS
    },
    **{
        f"{f}{part}_l_per_100km": _q(
            f"{label}{name}",
            "l/100 km",
            2,
            uncertain=part in ("", "_covered"),
            headline=part == "",
        )
        for f, label in _CYCLE_FUELS
        for part, name in _CYCLE_PARTS
    },
    **{
        f"u_{s}{part}_g_per_km": _q(f"u({label}{name})", "g/km", d, headline=part == "")
        for s, label, d in _CYCLE_SPECIES
        for part, name in _CYCLE_U_PARTS
    },
    **{
        f"u_{f}{part}_l_per_100km": _q(f"u({label}{name})", "l/100 km", 2)
        for f, label in _CYCLE_FUELS
        for part, name in _CYCLE_U_PARTS
    },
    "nox_from_measured_ops_pct": _q("NOx from measured OPs", "%", 1),
    "co2_from_measured_ops_pct": _q("CO2 from measured OPs", "%", 1, headline=True),
    # standard uncertainties (GUM, docs/method.md §11)
    "u(SR) [%-pt]": _q("u(SR)", "%-pt", 2),
    "u_sr_pct": _q("u(SR)", "%-pt", 2),
    "u_nox_ppm": _q("u(NOx)", "ppm", 1),
    "u_co_ppm": _q("u(CO)", "ppm", 1),
    "u_hc_ppm": _q("u(HC)", "ppm", 1),
    "u_co2_pct": _q("u(CO2)", "%", 3),
    "u_o2_pct": _q("u(O2)", "%", 3),
    "u_nox_g_per_kwh": _q("u(NOx)", "g/kWh", 3),
    "u_co_g_per_kwh": _q("u(CO)", "g/kWh", 3),
    "u_hc_g_per_kwh": _q("u(HC)", "g/kWh", 3),
    "u_co2_g_per_kwh": _q("u(CO2)", "g/kWh", 1),
    # how well N OPs stand for the cycle (op_selection_error; selections are SELECTION_COLUMN)
    "n_ops": _q("N OPs", "", 0),
    # indicating (injection, noise, cycle statistics)
    "soi_deg": _q("SOI", CA, 1, position=True),
    "injection_duration_deg": _q("Injection duration", CA, 1, angle=True),
    "injection_duration_ms": _q("Injection duration", "ms", 3),
    "ignition_delay_deg": _q("Ignition delay", CA, 2, angle=True),
    "ignition_delay_ms": _q("Ignition delay", "ms", 3),
    "ignition_delay_main_deg": _q("Ignition delay main", CA, 2, angle=True),
    "soi_main_deg": _q("SOI main", CA, 1, position=True),
    "injection_duration_main_deg": _q("Injection duration main", CA, 1, angle=True),
    "dpdt_max_bar_per_ms": _q("max dp/dt", "bar/ms", 1),
    "combustion_noise_db": _q("Combustion noise (assumed attenuation)", "dB", 1),
    "combustion_noise_rel_db": _q("Combustion noise, relative", "dB", 1),
    "ringing_intensity_mw_per_m2": _q("Ringing intensity", "MW/m²", 2),
    "pmax_std_bar": _q("p max std", "bar", 2),
    "ca50_std_deg": _q("CA50 std", CA, 2, angle=True),
    "n_misfires": _q("Misfires", "", 0),
    "n_partial_burns": _q("Partial burns", "", 0),
    # a comparison (change_vs_campaign, change_vs_df100): each row in its metric's unit
    "reference_campaign": _q("Against campaign"),
    "value": _q("Value"),
    "reference_value": _q("Reference value"),
    "df100_value": _q("DF100 value"),
    "change_abs": _q("Change", uncertain=True),
    "change_pct": _q("Change", "%", 1),
    "u_change_abs": _q("u(change)"),
    "change_significant": _q("Beyond 2u"),
}
"""Column -> label, unit, decimals and kind, for every column the warehouse and the report show."""
QUANTITIES.update(
    {  # the standard uncertainty of each quantity that has one, one decimal finer
        f"u_{k}": _q(f"u({q.label})", q.unit, q.decimals + 1, angle=q.angle)
        for k, q in list(QUANTITIES.items())
        if q.uncertain and f"u_{k}" not in QUANTITIES
    }
)
CRANK_ANGLE_POSITIONS = frozenset(k for k, q in QUANTITIES.items() if q.position)
"""The crank-angle positions (``Quantity.position``): their zero is TDC, a convention, not "none
of it", so only their differences mean something (an interval scale, Stevens 1946, "On the
theory of scales of measurement", Science 103): no % change, no uncertainty relative to the
value (``ratio_scale`` false in sql/change_vs_df100.sql and sql/change_vs_campaign.sql). A
duration (burn duration, ignition delay) has a physical zero and is not one of them."""
OP_COLUMN = re.compile(r"^p\d+$")
"""Columns named after an operating point (the change table has one per OP); their values
are the quantity of their row, rounded as that quantity's change (:func:`change_decimals`)."""
SELECTION_COLUMN = re.compile(r"^(grid \d+(\.\d+)?x\d+(\.\d+)?|pam_[a-z]+)$")
"""Columns named after an OP selection (``grid 300x40``, ``pam_time``: the op-selection table,
one per selection); their values are the largest |error| in %, printed as their table says."""


def quantity(column: str) -> Quantity | None:
    """The units-table entry of ``column``; None for a column it does not hold (an OP column,
    or one a caller added without an entry: printed under its own name, 3 decimals)."""
    return QUANTITIES.get(column)


def header(column: str) -> str:
    q = QUANTITIES.get(column)
    return q.header if q is not None else column


def change_unit(metric: str) -> str:
    """What the change versus DF100 of ``metric`` is given in: the angle's own unit (°CA) for a
    crank angle, else % of the DF100 value."""
    q = QUANTITIES.get(metric)
    return q.unit if q is not None and q.angle else "%"


def change_decimals(metric: str) -> int:
    """Decimals of a change versus DF100: an angle as the angle, a % change to 0.1 %."""
    q = QUANTITIES.get(metric)
    return q.decimals if q is not None and q.angle else 1


def format_number(value: float, decimals: int) -> str:
    """``value`` to ``decimals`` decimals, a rounded-away sign dropped ("-0.000" is "0.000")."""
    if math.isnan(value):
        return "n/a"
    if math.isinf(value):
        return "∞" if value > 0 else "-∞"
    text = f"{value:.{decimals}f}"
    if text.startswith("-") and float(text) == 0.0:
        text = text[1:]
    return text
