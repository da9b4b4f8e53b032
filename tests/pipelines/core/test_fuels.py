"""Fuel properties: Table 6 as data, LPG from composition, blends from measured flows.

Independent references: standard enthalpies of formation (NIST WebBook / CODATA) for the LHVs,
hand atom counts for H/C and molar mass, published stoichiometric AFRs (Heywood, Internal
Combustion Engine Fundamentals, App. D: propane 15.67, n-butane 15.45), the paper's Table 6,
and mass conservation of stoichiometric air in a blend.
"""

from __future__ import annotations

import polars as pl
import pytest

from pipelines.core.errors import ConfigError
from pipelines.core.fuels import (
    DIESEL,
    PAPER_TABLE_6,
    blend_properties,
    default_registry,
    fuel_properties,
    fuel_properties_table,
    stoichiometric_afr,
)

# Standard enthalpies of formation at 298.15 K, kJ/mol (NIST WebBook, gas phase).
DHF_CO2 = -393.51
DHF_H2O_GAS = -241.826
DHF = {"propane": (-104.7, 3, 8, 44.0956), "n-butane": (-125.6, 4, 10, 58.1222)}


@pytest.mark.parametrize("name", ["propane", "n-butane"])
def test_component_lhv_matches_heat_of_formation(name: str) -> None:
    dhf, c, h, molar_mass = DHF[name]
    lhv_kj_per_mol = -(c * DHF_CO2 + h / 2 * DHF_H2O_GAS - dhf)
    lhv_j_per_kg = lhv_kj_per_mol * 1e3 / (molar_mass * 1e-3)
    species = default_registry().species[name]
    assert species.lhv_j_per_kg == pytest.approx(lhv_j_per_kg, rel=2e-3)
    # the stated (brief) value and Cantera's formation enthalpies agree within 0.1 %
    assert species.lhv_formation_j_per_kg == pytest.approx(lhv_j_per_kg, rel=1e-3)
    assert species.lhv_formation_j_per_kg == pytest.approx(species.lhv_j_per_kg, rel=1e-3)


def test_pure_component_afr_against_heywood() -> None:
    assert fuel_properties("propane").afr_stoich == pytest.approx(15.67, rel=3e-3)
    assert fuel_properties("butane").afr_stoich == pytest.approx(15.45, rel=3e-3)


def test_paper_lpg_against_table_6_and_hand_counts() -> None:
    lpg = fuel_properties("LPG")  # 40 % propane, 60 % butane by mass
    # hand count per kg: propane 0.4/44.0956 mol, butane 0.6/58.1222 mol
    n_p, n_b = 0.4 / 44.0956e-3, 0.6 / 58.1222e-3
    assert lpg.h_to_c == pytest.approx((8 * n_p + 10 * n_b) / (3 * n_p + 4 * n_b), rel=1e-6)
    assert lpg.molar_mass_g_per_mol == pytest.approx(1e3 / (n_p + n_b), rel=1e-6)
    assert lpg.carbon_mass_fraction == pytest.approx((3 * n_p + 4 * n_b) * 12.0107e-3, rel=1e-6)
    # Table 6: LHV ~46 MJ/kg, M ~52.5 g/mol, AFR ~15.2 (the atom balance gives 15.55: the
    # paper's value is ~2 % low; we keep both, see fuel_properties_table)
    assert lpg.lhv_j_per_kg == pytest.approx(PAPER_TABLE_6["LPG"]["lhv_j_per_kg"], rel=5e-3)
    assert lpg.molar_mass_g_per_mol == pytest.approx(52.5, rel=0.03)
    assert lpg.afr_stoich == pytest.approx(PAPER_TABLE_6["LPG"]["afr_stoich"], rel=0.03)
    assert lpg.afr_stoich == pytest.approx(0.4 * 15.67 + 0.6 * 15.45, rel=3e-3)


def test_diesel_table_6_and_composition_consistent() -> None:
    assert DIESEL.lhv_j_per_kg == 42.91e6
    assert DIESEL.afr_stoich == 14.6
    # the CFR default composition CH1.80 with w_C 0.869 is self-consistent ...
    assert 12.0107 / (12.0107 + 1.80 * 1.00794) == pytest.approx(DIESEL.carbon_mass_fraction, 1e-3)
    # ... and its atom-balance AFR is within 1 % of Table 6's 14.6
    assert float(stoichiometric_afr(DIESEL.h_to_c)) == pytest.approx(14.6, rel=0.01)
    assert DIESEL.hydrogen_mass_fraction + DIESEL.carbon_mass_fraction == pytest.approx(1, 1e-3)


def test_afr_of_oxygenate_by_hand() -> None:
    # ethanol C2H5OH = CH3O0.5: 3 mol O2 per mol -> 3/0.2095 mol air per 46.068 g; about 8.95-9.0
    afr = float(stoichiometric_afr(3.0, 0.5))
    assert afr == pytest.approx(3 / 0.2095 * 28.9647 / 46.0684, rel=1e-4)
    assert 8.9 < afr < 9.1


def test_lpg_composition_variants_and_errors() -> None:
    assert fuel_properties("LPG", {"propane": 1.0}).h_to_c == pytest.approx(8 / 3)
    assert fuel_properties("LPG", {"butane": 1.0}).h_to_c == pytest.approx(2.5)
    propane_rich = fuel_properties("LPG", {"propane": 0.9, "butane": 0.1})
    assert propane_rich.lhv_j_per_kg > fuel_properties("LPG").lhv_j_per_kg
    with pytest.raises(ConfigError, match="mass fractions"):
        fuel_properties("LPG", {"propane": 0.5, "butane": 0.6})
    with pytest.raises(ConfigError, match="unknown gas component"):
        fuel_properties("LPG", {"propane": 0.5, "pentane": 0.5})
    with pytest.raises(ConfigError, match="unknown fuel"):
        fuel_properties("kerosene")


def test_blend_conserves_stoichiometric_air_energy_and_atoms() -> None:
    lpg = fuel_properties("LPG")
    m_d, m_g = 0.42, 0.13  # g/s, chosen by hand
    blend = blend_properties(m_d, m_g, DIESEL, lpg)
    total = m_d + m_g
    assert blend.afr_stoich * total == pytest.approx(
        DIESEL.afr_stoich * m_d + lpg.afr_stoich * m_g, rel=1e-12
    )
    assert blend.lhv_j_per_kg * total == pytest.approx(
        DIESEL.lhv_j_per_kg * m_d + lpg.lhv_j_per_kg * m_g, rel=1e-12
    )
    n_c = (m_d * DIESEL.carbon_mass_fraction + m_g * lpg.carbon_mass_fraction) / 12.0107
    n_h = m_d * DIESEL.hydrogen_mass_fraction / 1.00794 + m_g * lpg.hydrogen_mass_fraction / 1.00794
    assert blend.h_to_c == pytest.approx(n_h / n_c, rel=1e-12)
    assert DIESEL.h_to_c < blend.h_to_c < lpg.h_to_c
    assert blend_properties(0.5, 0.0, DIESEL, lpg) == DIESEL
    with pytest.raises(ValueError):
        blend_properties(-0.1, 0.2, DIESEL, lpg)


def test_fuel_properties_table() -> None:
    table = fuel_properties_table()
    assert isinstance(table, pl.DataFrame)
    assert table["fuel"].to_list() == ["diesel", "LPG"]
    assert table["kind"].to_list() == ["liquid", "gas"]
    assert table["source"].str.len_chars().min() > 20
    assert table.filter(pl.col("fuel") == "diesel")["lhv_mj_per_kg"].item() == 42.91
    assert table.filter(pl.col("fuel") == "LPG")["lhv_paper_mj_per_kg"].item() == 46.0
