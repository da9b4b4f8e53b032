"""The fuel registry (pipelines/data/fuels.toml): every fuel from its composition, checked against
published values, a fuel added by one entry, carbon-free and oxygenated fuels in a blend.

Independent references: the published LHVs and stoichiometric AFRs of the project brief
(hydrogen 119.96 MJ/kg and 34.3, methane 50.0 and 17.2, DME 28.8 and 9.0, propane 46.35,
n-butane 45.75; Heywood, Internal Combustion Engine Fundamentals, App. D gives the same AFRs),
hand atom counts, and the conservation of atoms and of stoichiometric air in a blend.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from pipelines.core.errors import ConfigError
from pipelines.core.fuels import (
    DIESEL,
    REGISTRY_PATH,
    blend_properties,
    carbon_ratio_to_diesel,
    fuel_properties,
    fuel_properties_table,
    load_registry,
)

PUBLISHED = {
    # fuel: (LHV MJ/kg, stoichiometric AFR or None)
    "hydrogen": (119.96, 34.3),
    "methane": (50.0, 17.2),
    "dme": (28.8, 9.0),
    "propane": (46.35, 15.67),
    "n-butane": (45.75, 15.45),
}
M_C, M_H, M_O = 12.0107, 1.00794, 15.9994
M_AIR, X_O2 = 28.9647, 0.2095


@pytest.mark.parametrize("name", sorted(PUBLISHED))
def test_registry_against_published_values(name: str) -> None:
    lhv, afr = PUBLISHED[name]
    fuel = fuel_properties(name)
    assert fuel.lhv_j_per_kg / 1e6 == pytest.approx(lhv, rel=0.01)
    assert fuel.afr_stoich == pytest.approx(afr, rel=0.01)
    # the formation-enthalpy LHV (Cantera's NASA data) is within 0.2 % of the published one
    assert fuel.lhv_formation_j_per_kg / 1e6 == pytest.approx(lhv, rel=2e-3)


def test_species_atoms_by_hand() -> None:
    h2 = fuel_properties("hydrogen")
    assert (h2.carbon_mass_fraction, h2.hydrogen_mass_fraction) == (0.0, pytest.approx(1.0))
    assert h2.h_to_c == float("inf") and h2.is_carbon_free
    assert h2.molar_mass_g_per_mol == pytest.approx(2 * M_H)
    dme = fuel_properties("DME")  # CH3OCH3: C2H6O
    m = 2 * M_C + 6 * M_H + M_O
    assert dme.molar_mass_g_per_mol == pytest.approx(m)
    assert dme.carbon_mass_fraction == pytest.approx(2 * M_C / m)
    assert (dme.h_to_c, dme.o_to_c) == (pytest.approx(3.0), pytest.approx(0.5))
    # ideal-gas density at 15 degC, 101.325 kPa: p M / (R T)
    assert fuel_properties("methane").density_kg_per_m3 == pytest.approx(
        101325 * (M_C + 4 * M_H) * 1e-3 / (8.314462618 * 288.15), rel=1e-9
    )


def test_mole_basis_composition_by_hand() -> None:
    cng = fuel_properties("cng")  # EN 437 G25: 86 % CH4, 14 % N2 by volume
    m_mix = 0.86 * (M_C + 4 * M_H) + 0.14 * 28.0134
    assert cng.molar_mass_g_per_mol == pytest.approx(m_mix, rel=1e-4)
    assert cng.carbon_mass_fraction == pytest.approx(0.86 * M_C / m_mix, rel=1e-4)
    o2_per_mol = 0.86 * 2.0
    assert cng.afr_stoich == pytest.approx(o2_per_mol / X_O2 * M_AIR / m_mix, rel=1e-4)
    assert cng.afr_stoich_atom_balance == pytest.approx(cng.afr_stoich, rel=1e-12)  # N2 inert


def test_a_fuel_is_one_registry_entry(tmp_path: Path) -> None:
    """A fuel the code never names: biogas, 60 % CH4 and 40 % CO2 by volume, one [fuels.*] entry
    appended to a copy of the bundled registry."""
    path = tmp_path / "fuels.toml"
    path.write_text(
        REGISTRY_PATH.read_text(encoding="utf-8")
        + '\n[fuels.biogas]\nkind = "gas"\nlabel = "biogas"\n'
        'composition = { methane = 0.6, co2 = 0.4 }\nbasis = "mole"\n',
        encoding="utf-8",
    )
    reg = load_registry(path)
    biogas = fuel_properties("BioGas", registry=reg)
    m_mix = 0.6 * (M_C + 4 * M_H) + 0.4 * (M_C + 2 * M_O)
    w_ch4 = 0.6 * (M_C + 4 * M_H) / m_mix
    assert biogas.name == "biogas"
    assert biogas.lhv_j_per_kg / 1e6 == pytest.approx(w_ch4 * 50.0, rel=0.01)  # CO2 is inert
    assert biogas.carbon_mass_fraction == pytest.approx(M_C / m_mix, rel=1e-6)
    assert biogas.afr_stoich == pytest.approx(0.6 * 2 / X_O2 * M_AIR / m_mix, rel=1e-6)
    # and it blends and tabulates like any other gas
    blend = blend_properties(0.3, 0.2, DIESEL, biogas)
    assert blend.lhv_j_per_kg * 0.5 == pytest.approx(
        0.3 * DIESEL.lhv_j_per_kg + 0.2 * biogas.lhv_j_per_kg
    )
    assert fuel_properties_table([biogas])["fuel"].to_list() == ["diesel", "biogas"]
    with pytest.raises(ConfigError, match="unknown fuel"):
        fuel_properties("biogas")  # the bundled registry does not know it


def test_bad_registry_entry_names_the_file_and_entry(tmp_path: Path) -> None:
    path = tmp_path / "fuels.toml"
    path.write_text('[species.unobtainium]\ncantera = "XY7"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match=r"fuels.toml.*species.unobtainium.*XY7"):
        load_registry(path)
    path.write_text('[fuels.x]\nkind = "plasma"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match=r"fuels.x.kind"):
        load_registry(path)


def test_hydrogen_blend_conserves_atoms_and_air() -> None:
    h2 = fuel_properties("hydrogen")
    m_d, m_g = 0.40, 0.05  # g/s
    blend = blend_properties(m_d, m_g, DIESEL, h2)
    n_c = m_d * DIESEL.carbon_mass_fraction / M_C
    n_h = m_d * DIESEL.hydrogen_mass_fraction / M_H + m_g / M_H
    assert blend.h_to_c == pytest.approx(n_h / n_c, rel=1e-12)  # hydrogen's water counted
    assert blend.carbon_mass_fraction * (m_d + m_g) == pytest.approx(
        m_d * DIESEL.carbon_mass_fraction
    )
    assert blend.afr_stoich * (m_d + m_g) == pytest.approx(
        m_d * DIESEL.afr_stoich + m_g * h2.afr_stoich, rel=1e-12
    )
    # the CO2 gate's carbon ratio: 0 for hydrogen, about 0.9 for LPG, 1 for diesel
    assert carbon_ratio_to_diesel(h2) == 0.0
    assert carbon_ratio_to_diesel(DIESEL) == pytest.approx(1.0)
    assert 0.85 < carbon_ratio_to_diesel(fuel_properties("LPG")) < 0.95
    table = fuel_properties_table([h2])
    assert table["h_to_c"].to_list()[1] is None  # carbon-free: no H/C


def test_liquids_from_elemental_composition() -> None:
    for name in ("hvo", "fame"):
        f = fuel_properties(name)
        assert f.kind == "liquid"
        assert f.carbon_mass_fraction + f.hydrogen_mass_fraction + f.oxygen_mass_fraction == (
            pytest.approx(1.0, abs=5e-3)
        )
        assert 12.0 < f.afr_stoich < 15.5 and len(f.source) > 40
    # methyl oleate C19H36O2 by hand: (19 + 9 - 1) O2 per mole
    fame = fuel_properties("biodiesel")
    m = 19 * M_C + 36 * M_H + 2 * M_O
    assert fame.afr_stoich == pytest.approx(27.0 / X_O2 * M_AIR / m, rel=2e-3)


def test_co2_gate_lets_a_hydrogen_blend_through() -> None:
    """80 % of the energy from hydrogen at lambda 8 (a lean idle): the dry CO2 counted by hand is
    below diesel's 0.5 % limit; the gate scaled by the blend's carbon passes it, and still refuses
    a CO2 logged as a fraction."""
    import numpy as np
    import polars as pl

    from pipelines.core.errors import BenchDataError
    from pipelines.exhaust.plausibility import check_analyzer_concentrations

    h2 = fuel_properties("hydrogen")
    m_d = 0.1  # g/s
    m_h = m_d * DIESEL.lhv_j_per_kg * 4.0 / h2.lhv_j_per_kg
    air_mol = 8.0 * (m_d * 14.50 + m_h * 34.29) / M_AIR
    n_c = m_d * 0.869 / M_C
    n_h = m_d * 0.869 * 1.80 / M_C + m_h / M_H
    co2_pct = 100.0 * n_c / (air_mol - n_h / 4.0)  # dry: O2 used by H leaves as water
    assert 0.2 < co2_pct < 0.5
    o2_pct = 100.0 * (X_O2 * air_mol - n_c - n_h / 4.0) / (air_mol - n_h / 4.0)
    n = 60
    log = pl.DataFrame(
        {
            "time_s": np.arange(n, dtype=float),
            "nox_ppm": np.full(n, 40.0),
            "co_ppm": np.full(n, 150.0),
            "co2_pct": np.full(n, co2_pct),
            "o2_pct": np.full(n, o2_pct),
        }
    )
    blend = blend_properties(m_d, m_h, DIESEL, h2)
    check_analyzer_concentrations(log, "e.csv", carbon_ratio=carbon_ratio_to_diesel(blend))
    with pytest.raises(BenchDataError, match="co2_pct"):
        check_analyzer_concentrations(log, "e.csv")  # diesel's limit
    as_fraction = log.with_columns(pl.col("co2_pct") / 100.0)
    with pytest.raises(BenchDataError, match="co2_pct"):
        check_analyzer_concentrations(
            as_fraction, "e.csv", carbon_ratio=carbon_ratio_to_diesel(blend)
        )
