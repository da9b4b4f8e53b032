"""The synthetic bench's own fuel data: a small reader of the package's fuel registry file
(``pipelines/data/fuels.toml``) that takes only what a fuel *is* (a gas's species and their
shares, a liquid's elemental composition and LHV) and derives the rest itself from Cantera's
``nasa_gas.yaml`` species (atoms, molar masses, formation enthalpies; :mod:`.thermo`). It shares
no code with the analysis's fuel objects.

- A gas's LHV: per species the registry's stated ``lhv_mj_per_kg`` where it gives one (a
  published value), else the enthalpy of its complete reaction to CO2, H2O (vapour) and N2 at
  298.15 K from the NASA Glenn formation enthalpies (McBride, Zehe, Gordon, NASA
  TP-2002-211556).
- Stoichiometric air: O2 of the atoms, dry air 20.95 % O2 by mole, 28.9647 g/mol (ISO 2533).
"""

from __future__ import annotations

import functools
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from pipelines.core.errors import ConfigError
from pipelines.synthetic.thermo import species_atoms, species_formation_enthalpy_j_per_mol

FUELS_TOML = Path(str(resources.files("pipelines") / "data" / "fuels.toml"))
M_C_G_PER_MOL = 12.0107
M_H_G_PER_MOL = 1.00794
M_O_G_PER_MOL = 15.9994
M_N_G_PER_MOL = 14.0067
"""Standard atomic weights (IUPAC 2005)."""
M_AIR_G_PER_MOL = 28.9647
"""Dry air (ISO 2533)."""
X_O2_AIR = 0.2095
"""O2 mole fraction of dry air (40 CFR 1065.655's 0.209445 rounded as emission practice does)."""
M_CO_G_PER_MOL = 28.010
M_CO2_G_PER_MOL = 44.009
M_NO2_G_PER_MOL = 46.0055
"""NOx is reported as NO2 (40 CFR 1065.650)."""


@dataclass(frozen=True)
class BenchFuel:
    """A fuel as the bench burns it: atoms per carbon, carbon mass fraction, LHV, AFR and (for a
    gas) its Cantera species by mass fraction."""

    name: str
    kind: str
    h_to_c: float
    o_to_c: float
    n_to_c: float
    carbon_mass_fraction: float
    lhv_j_per_kg: float
    species_mass_fractions: dict[str, float] = field(default_factory=dict)

    @property
    def afr_stoich(self) -> float:
        """kg of dry air per kg of fuel for complete combustion to CO2 and H2O."""
        if self.carbon_mass_fraction > 0.0:
            mol_c = self.carbon_mass_fraction / M_C_G_PER_MOL  # per g of fuel
            o2 = mol_c * (1.0 + 0.25 * self.h_to_c - 0.5 * self.o_to_c)
        else:  # carbon-free (hydrogen): from the species directly
            o2 = sum(
                y / _molar_mass(s) * 0.25 * species_atoms(s).get("H", 0.0)
                for s, y in self.species_mass_fractions.items()
            )
        return o2 / X_O2_AIR * M_AIR_G_PER_MOL


def _molar_mass(species: str) -> float:
    a = species_atoms(species)
    return (
        a.get("C", 0.0) * M_C_G_PER_MOL
        + a.get("H", 0.0) * M_H_G_PER_MOL
        + a.get("O", 0.0) * M_O_G_PER_MOL
        + a.get("N", 0.0) * M_N_G_PER_MOL
    )


@functools.cache
def _registry() -> dict[str, Any]:
    with FUELS_TOML.open("rb") as fh:
        return tomllib.load(fh)


def _species_name(key: str) -> str:
    """The Cantera species of a registry species name or alias."""
    reg = _registry()["species"]
    k = key.strip().lower()
    for name, tab in reg.items():
        if k == name or k in [a.lower() for a in tab.get("aliases", [])]:
            return str(tab["cantera"])
    raise ConfigError(FUELS_TOML, "species", f"species {key!r} is not in the registry")


def _stated_lhv_j_per_kg(species: str) -> float | None:
    for tab in _registry()["species"].values():
        if tab["cantera"] == species and "lhv_mj_per_kg" in tab:
            return float(tab["lhv_mj_per_kg"]) * 1e6
    return None


def _gas_lhv_j_per_kg(y: dict[str, float]) -> float:
    """LHV of a gas of Cantera species mass fractions ``y`` (module docstring)."""
    h_co2 = species_formation_enthalpy_j_per_mol("CO2")
    h_h2o = species_formation_enthalpy_j_per_mol("H2O")
    total = 0.0
    for s, ys in y.items():
        a = species_atoms(s)
        dh = (
            species_formation_enthalpy_j_per_mol(s)
            - a.get("C", 0.0) * h_co2
            - 0.5 * a.get("H", 0.0) * h_h2o
        )
        if a.get("C", 0.0) == 0.0 and a.get("H", 0.0) == 0.0:
            dh = 0.0  # an inert (N2, CO2)
        stated = _stated_lhv_j_per_kg(s)
        total += ys * (stated if stated is not None else dh / (_molar_mass(s) * 1e-3))
    return total


def _gas(name: str, composition: dict[str, float], basis: str) -> BenchFuel:
    species = {_species_name(k): float(v) for k, v in composition.items()}
    if basis == "mole":
        mass = {s: x * _molar_mass(s) for s, x in species.items()}
    else:
        mass = species
    tot = sum(mass.values())
    if not tot > 0.0:
        raise ConfigError(FUELS_TOML, f"fuels.{name}", "the gas has no composition")
    y = {s: v / tot for s, v in mass.items()}
    atoms = {"C": 0.0, "H": 0.0, "O": 0.0, "N": 0.0}
    for s, ys in y.items():
        for el in atoms:
            atoms[el] += ys / _molar_mass(s) * species_atoms(s).get(el, 0.0)  # mol per g
    c = atoms["C"]
    return BenchFuel(
        name=name,
        kind="gas",
        h_to_c=atoms["H"] / c if c > 0 else 0.0,
        o_to_c=atoms["O"] / c if c > 0 else 0.0,
        n_to_c=atoms["N"] / c if c > 0 else 0.0,
        carbon_mass_fraction=c * M_C_G_PER_MOL,
        lhv_j_per_kg=_gas_lhv_j_per_kg(y),
        species_mass_fractions=y,
    )


def bench_fuel(name: str, gas_composition: dict[str, float] | None = None) -> BenchFuel:
    """The registry fuel ``name`` (or an alias); ``gas_composition`` (mass fractions of registry
    species) replaces a gas's own. ConfigError naming the file and the fuel otherwise."""
    fuels = _registry()["fuels"]
    k = name.strip().lower()
    key = next(
        (
            n
            for n, t in fuels.items()
            if k == n or k == str(t.get("label", "")).lower() or k in t.get("aliases", [])
        ),
        None,
    )
    if key is None:
        raise ConfigError(FUELS_TOML, "fuels", f"fuel {name!r} is not in the registry")
    tab = fuels[key]
    if tab["kind"] == "gas":
        comp = gas_composition or tab["composition"]
        basis = "mass" if gas_composition else tab.get("basis", "mass")
        return _gas(str(tab.get("label", key)), comp, basis)
    wc = float(tab["carbon_mass_fraction"])
    if "h_to_c" in tab:
        hc = float(tab["h_to_c"])
        wo = 0.0
    else:
        hc = float(tab["hydrogen_mass_fraction"]) / M_H_G_PER_MOL / (wc / M_C_G_PER_MOL)
        wo = float(tab.get("oxygen_mass_fraction", 0.0))
    return BenchFuel(
        name=str(tab.get("label", key)),
        kind="liquid",
        h_to_c=hc,
        o_to_c=wo / M_O_G_PER_MOL / (wc / M_C_G_PER_MOL),
        n_to_c=0.0,
        carbon_mass_fraction=wc,
        lhv_j_per_kg=float(tab["lhv_mj_per_kg"]) * 1e6,
    )


@dataclass(frozen=True)
class Blend:
    """Diesel + gas by mass: the atoms per carbon and the stoichiometric AFR of the mixture."""

    h_to_c: float
    o_to_c: float
    carbon_mass_fraction: float
    afr_stoich: float
    lhv_j_per_kg: float


def blend(m_diesel: float, m_gas: float, diesel: BenchFuel, gas: BenchFuel | None) -> Blend:
    """The blend of ``m_diesel`` and ``m_gas`` (any mass unit)."""
    parts = [(m_diesel, diesel)] + ([(m_gas, gas)] if gas is not None and m_gas > 0 else [])
    mtot = sum(m for m, _ in parts)
    c = sum(m * f.carbon_mass_fraction / M_C_G_PER_MOL for m, f in parts)
    h = sum(m * f.carbon_mass_fraction / M_C_G_PER_MOL * f.h_to_c for m, f in parts)
    o = sum(m * f.carbon_mass_fraction / M_C_G_PER_MOL * f.o_to_c for m, f in parts)
    if gas is not None and gas.carbon_mass_fraction == 0.0 and m_gas > 0:
        h += m_gas * sum(
            y / _molar_mass(s) * species_atoms(s).get("H", 0.0)
            for s, y in gas.species_mass_fractions.items()
        )
    return Blend(
        h_to_c=h / c,
        o_to_c=o / c,
        carbon_mass_fraction=c * M_C_G_PER_MOL / mtot,
        afr_stoich=sum(m * f.afr_stoich for m, f in parts) / mtot,
        lhv_j_per_kg=sum(m * f.lhv_j_per_kg for m, f in parts) / mtot,
    )


DIESEL = bench_fuel("diesel")
"""The registry's diesel (its LHV, H/C and carbon fraction)."""
