"""The exhaust's combustion efficiency (Heywood Eq. 4.69) against Hess's law on a toy exhaust of
known composition, the energy balance's closure, and the agreement check failing on a planted
disagreement (the Dagster check too, on planted rows)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import polars as pl
import pytest

from pipelines.core.fuels import fuel_properties
from pipelines.core.species import species_data
from pipelines.exhaust.emissions import M_CO_G_PER_MOL, M_HC_C1_G_PER_MOL, WATER_GAS_K
from pipelines.measurement import energy_balance as eb


def _h_f(name: str) -> float:
    return species_data(name).formation_enthalpy_j_per_mol


def test_exhaust_efficiency_conserves_the_fuel_energy_on_a_toy_exhaust() -> None:
    """Propane burned in air: 3 % of its carbon leaves as CO, 2 % as unburned propane, the
    rest as CO2; the hydrogen of the burned part shared between H2O and H2 by the water-gas
    equilibrium (K = 3.5, solved here numerically from K's definition, not by the closed form
    of the module). The heat the reaction releases at 298.15 K (Hess's law, the formation
    enthalpies of reactants and products) is the burned part; fuel energy = unburned + burned
    within 1e-9, and the exhaust efficiency is that burned part's share."""
    propane = fuel_properties("propane")
    n_fuel = 1e-3  # mol/s of C3H8
    n_c = 3 * n_fuel
    n_co, n_hc_c1 = 0.03 * n_c, 0.02 * n_c
    n_co2 = n_c - n_co - n_hc_c1
    n_h_burned = 8 * n_fuel * (1.0 - 0.02)  # the unburned propane keeps its own hydrogen
    # K = [CO][H2O] / ([CO2][H2]), H2O + H2 = n_h / 2: solve for H2 by bisection
    lo, hi = 0.0, n_h_burned / 2
    for _ in range(200):
        h2 = 0.5 * (lo + hi)
        k = n_co * (n_h_burned / 2 - h2) / (n_co2 * h2)
        lo, hi = (h2, hi) if k > WATER_GAS_K else (lo, h2)
    n_h2 = 0.5 * (lo + hi)
    n_h2o = n_h_burned / 2 - n_h2
    burned_w = (
        0.98 * n_fuel * _h_f("C3H8")
        - n_co2 * _h_f("CO2")
        - n_co * _h_f("CO")
        - n_h2o * _h_f("H2O")
        - n_h2 * _h_f("H2")
    )  # fmt: skip  (O2 and N2: h_f = 0)
    m_fuel_g = n_fuel * propane.molar_mass_g_per_mol
    fuel_w = m_fuel_g * 1e-3 * propane.lhv_formation_j_per_kg
    # the analyzer's view: dry ppm of CO and % CO2 in the same (dry) exhaust
    n_dry = n_co2 + n_co + n_hc_c1 / 3 + n_h2 + 0.5  # 0.5 mol/s of O2 + N2 + Ar
    co_ppm, co2_pct = 1e6 * n_co / n_dry, 100 * n_co2 / n_dry
    ratio = float(eb.h2_to_co_ratio(co_ppm, co2_pct, propane.h_to_c))
    assert ratio * n_co == pytest.approx(n_h2, rel=2e-2)  # the closed form on the toy
    # unburned energy: the species' heating values, the propane's per carbon its own
    unburned = eb.unburned_chemical_power_w(
        n_co * M_CO_G_PER_MOL, n_hc_c1 * M_HC_C1_G_PER_MOL, n_h2 * eb.M_H2_G_PER_MOL,
        eb.hc_heating_value_j_per_mol_c1(
            SimpleNamespace(lhv_j_per_kg=propane.lhv_formation_j_per_kg,
                            carbon_mol_per_kg=propane.carbon_mol_per_kg)  # type: ignore[arg-type]
        ),
    )  # fmt: skip
    assert unburned["total"] + burned_w == pytest.approx(fuel_w, rel=1e-9)
    eta = eb.combustion_efficiency_exhaust_pct(fuel_w, unburned["total"])
    assert eta == pytest.approx(100.0 * burned_w / fuel_w, rel=1e-9)
    assert 95.0 < eta < 97.0  # 2 % of the fuel unburned, 3 % of its carbon as CO


def test_exhaust_efficiency_of_an_emissions_row() -> None:
    """From an emissions row: the H2 estimated (and said so), NaN without HC; a measured H2
    replaces the estimate."""
    diesel = fuel_properties("diesel")
    row = {"co_g_per_h": 36.0, "hc_g_per_h": 7.2, "co_ppm": 300.0, "co2_pct": 6.0}
    fuel_w = 20_000.0
    out = eb.exhaust_combustion_efficiency(row, fuel_power_w=fuel_w, blend=diesel)
    co_w = 0.01 / M_CO_G_PER_MOL * 282_980.0  # 36 g/h = 0.01 g/s at 283 kJ/mol
    assert out["unburned_co_w"] == pytest.approx(co_w, rel=2e-3)
    assert out["exhaust_h2_basis"] == eb.H2_ESTIMATED
    assert out["unburned_h2_w"] > 0.0
    total = out["unburned_co_w"] + out["unburned_hc_w"] + out["unburned_h2_w"]
    assert out["combustion_efficiency_exhaust_pct"] == pytest.approx(100 * (1 - total / fuel_w))
    measured = eb.exhaust_combustion_efficiency(
        row, fuel_power_w=fuel_w, blend=diesel, h2_g_per_s=0.0
    )
    assert measured["exhaust_h2_basis"] == eb.H2_MEASURED and measured["unburned_h2_w"] == 0.0
    no_hc = eb.exhaust_combustion_efficiency({**row, "hc_g_per_h": None}, fuel_power_w=fuel_w,
                                             blend=diesel)  # fmt: skip
    assert math.isnan(float(no_hc["combustion_efficiency_exhaust_pct"]))


def test_energy_balance_parts_sum_to_the_fuel_energy() -> None:
    parts = eb.energy_balance_j(
        fuel_energy_j=536.0, fuel_burn_heat_j=532.0, closed_work_j=250.0, brake_work_j=189.0,
        wall_heat_j=81.0, combustion_efficiency_exhaust_pct=99.0,
    )  # fmt: skip
    assert tuple(parts) == eb.ENERGY_BALANCE_COLUMNS
    assert sum(parts.values()) == pytest.approx(536.0)
    assert parts["energy_unburned_j"] == pytest.approx(5.36)
    assert parts["energy_exhaust_sensible_j"] == pytest.approx(532.0 - 250.0 - 81.0)
    assert parts["energy_unaccounted_j"] == pytest.approx(536.0 - 532.0 - 5.36)


def test_agreement_check_fails_on_a_planted_disagreement() -> None:
    ok = eb.check_combustion_efficiency_agreement(
        [99.3, 92.8, 99.5, float("nan")], [99.0, 90.3, 94.0, 97.0]
    )
    assert ok.tolist() == [True, True, False, True]


class _Run:
    """A CheckRun stand-in: the planted rows, no measurement of the other mode."""

    def __init__(self, rows: pl.DataFrame) -> None:
        self.rows = rows

    def rows_of_mode(self, asset: str, mode: str) -> tuple[pl.DataFrame, dict[str, str]]:
        return self.rows.filter(pl.col("mode") == mode), {}

    def record(self, results: list, skipped: dict | None = None, severity: object = None) -> dict:
        return {"per_measurement": {k: p for k, p, _ in results}}

    def nothing(self, reason: str, skipped: dict | None = None, **counts: int) -> object:
        raise AssertionError(reason)


def test_the_asset_check_names_the_planted_measurement() -> None:
    from assets.defs.combustion import combustion_efficiency_agreement

    rows = pl.DataFrame(
        {
            "campaign": ["c"] * 3,
            "measurement": ["p7_DF70", "idle_DF70", "motored_900"],
            "mode": ["fired", "fired", "motored"],
            "apparent_combustion_efficiency_pct": [99.3, 99.0, np.nan],
            "combustion_efficiency_exhaust_pct": [99.0, 90.3, np.nan],
        }
    )
    result = combustion_efficiency_agreement.evaluate(_Run(rows))  # type: ignore[arg-type]
    assert not result.passed
    assert result.metadata["disagree"].value == ["idle_DF70"]
    assert result.severity.name == "WARN"  # a finding to read: nothing is set aside by it
    assert result.metadata["summary"].value.startswith("1 of 2 fired measurements")
    assert result.metadata["per_measurement"].value == {"c/p7_DF70": True, "c/idle_DF70": False}
    good = rows.with_columns(pl.Series("combustion_efficiency_exhaust_pct", [99.0, 97.0, np.nan]))
    assert combustion_efficiency_agreement.evaluate(_Run(good)).passed  # type: ignore[arg-type]
