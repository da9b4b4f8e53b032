"""Every fuel by its composition, from the fuel registry (``pipelines/data/fuels.toml``), the
paper's Table 6 beside, and the blends of diesel and gas burnt at the measured flows.

Every number carries its source. Three kinds of value live here:

- the paper's Table 6 (Kneba, Stepanenko, Rudnicki, refs [11, 14] there): diesel LHV 42.91 MJ/kg,
  stoichiometric AFR 14.6, molecular weight 96 g/mol; LPG (60 % butane, 40 % propane) LHV ~46 MJ/kg,
  AFR ~15.2, ~52.5 g/mol. They are kept verbatim in :data:`PAPER_TABLE_6`.
- the registry: gases as mixtures of species whose atoms and formation enthalpies come from
  Cantera's NASA data (:mod:`pipelines.core.species`; LHV mass-weighted, elemental fractions,
  molar mass, density and stoichiometric AFR by atom balance), liquids by their stated elemental
  composition and LHV (:func:`fuel_properties`, :func:`gas_properties`). Each fuel is evaluated
  once (cached), never per sample; a campaign resolves its gas once when it is read.
- blends of diesel and gas from the measured mass flows (:func:`blend_properties`), by elemental
  mass fractions, so that a carbon-free gas (hydrogen) is exact.

Air for the stoichiometric AFR is dry air with 20.95 % O2 by volume (mole fraction 0.2095, the
ISO 2533 / US Standard Atmosphere composition rounded as the Brettschneider equation uses it) and
a molar mass of 28.9647 g/mol (ISO 2533). This gives 23.14 % O2 by mass.

Diesel elemental composition is not in the paper: H/C = 1.80 (molar) and carbon mass fraction
0.869 are the default values for No. 2 diesel in 40 CFR 1065.655 (Table 2, "default values of
atomic hydrogen-to-carbon ratio ... and carbon mass fraction"). By atom balance CH1.80 needs
14.50 kg air/kg, 0.7 % below Table 6's 14.6. Every lambda and the exhaust flow use the atom
balance (``pipelines.exhaust.emissions.AFR_BASIS``); ``afr_stoich`` keeps Table 6's value, shown
beside as a sensitivity (``lambda_flow_table6_afr``).
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import polars as pl

from pipelines.core.errors import ConfigError
from pipelines.core.species import SPECIES_FILE, lower_heating_value_j_per_mol, species_data

# Atomic masses, g/mol (IUPAC 2007 conventional values, as in 40 CFR 1065.1005 Table 2).
M_C_G_PER_MOL = 12.0107
M_H_G_PER_MOL = 1.00794
M_O_G_PER_MOL = 15.9994
M_O2_G_PER_MOL = 2.0 * M_O_G_PER_MOL
M_AIR_G_PER_MOL = 28.9647
"""Molar mass of dry air, ISO 2533."""
X_O2_AIR = 0.2095
"""Mole (volume) fraction of O2 in dry air, the 20.95 % used throughout (Eq. 20 uses 21)."""


@dataclass(frozen=True)
class FuelProperties:
    """Properties of one fuel (or blend) used by the emissions, fuel-flow and heat-release
    calculations, all from its composition (:func:`fuel_properties`).

    The elemental mass fractions (``carbon_mass_fraction``, ``hydrogen_mass_fraction``,
    ``oxygen_mass_fraction``; the rest is inert nitrogen) carry the composition, so a carbon-free
    fuel (hydrogen) is exact: its H/C is infinite, and a blend with diesel sums atoms, not ratios.
    ``afr_stoich`` is kg dry air per kg fuel; ``molar_mass_g_per_mol`` the molecular weight (of
    the mixture for a blend of molecules, NaN when not known); ``density_kg_per_m3`` at 15 degC
    (gases: ideal gas at 101.325 kPa); ``species`` the mole fractions of a gas's components
    (Cantera names, for the unburned charge); ``lhv_formation_j_per_kg`` the LHV from the
    formation enthalpies (NaN for a liquid); ``source`` says where each value comes from.
    """

    name: str
    lhv_j_per_kg: float
    afr_stoich: float
    carbon_mass_fraction: float
    hydrogen_mass_fraction: float
    oxygen_mass_fraction: float
    molar_mass_g_per_mol: float
    source: str
    kind: str = "gas"
    density_kg_per_m3: float = float("nan")
    species: tuple[tuple[str, float], ...] = ()
    lhv_formation_j_per_kg: float = float("nan")
    inert_mass_fraction: float = 0.0
    """Mass fraction of inert nitrogen (N2 of a natural gas); it needs no air."""

    @property
    def afr_stoich_atom_balance(self) -> float:
        """Stoichiometric AFR by the atom balance: :func:`stoichiometric_afr` of the H/C and O/C
        per unit mass of CH_a O_b, times the share of the fuel that is not inert; from the
        elemental fractions (:func:`stoichiometric_afr_from_mass_fractions`) without carbon."""
        if self.carbon_mass_fraction == 0.0:
            return float(
                stoichiometric_afr_from_mass_fractions(
                    0.0, self.hydrogen_mass_fraction, self.oxygen_mass_fraction
                )
            )
        afr = float(stoichiometric_afr(self.h_to_c, self.o_to_c))
        return afr * (1.0 - self.inert_mass_fraction) if self.inert_mass_fraction else afr

    @property
    def carbon_mol_per_kg(self) -> float:
        """Moles of carbon per kg of fuel, w_C / M_C."""
        return self.carbon_mass_fraction / M_C_G_PER_MOL * 1e3

    @property
    def h_to_c(self) -> float:
        """Molar H/C, (w_H / M_H) / (w_C / M_C); infinite for a carbon-free fuel."""
        if self.carbon_mass_fraction == 0.0:
            return float("inf") if self.hydrogen_mass_fraction > 0.0 else float("nan")
        return (self.hydrogen_mass_fraction / M_H_G_PER_MOL) / (
            self.carbon_mass_fraction / M_C_G_PER_MOL
        )

    @property
    def o_to_c(self) -> float:
        """Molar O/C, (w_O / M_O) / (w_C / M_C); 0 without oxygen, infinite for a carbon-free
        oxygenate."""
        if self.oxygen_mass_fraction == 0.0:
            return 0.0
        if self.carbon_mass_fraction == 0.0:
            return float("inf")
        return (self.oxygen_mass_fraction / M_O_G_PER_MOL) / (
            self.carbon_mass_fraction / M_C_G_PER_MOL
        )

    @property
    def is_carbon_free(self) -> bool:
        """No carbon in the fuel (hydrogen): no CO2, no carbon balance of its own."""
        return self.carbon_mass_fraction == 0.0


def stoichiometric_afr(h_to_c: npt.ArrayLike, o_to_c: npt.ArrayLike = 0.0) -> np.ndarray:
    """Stoichiometric air-fuel ratio (kg dry air / kg fuel) of CH_alpha O_beta by atom balance.

    CH_a O_b + (1 + a/4 - b/2) O2 -> CO2 + a/2 H2O, air = O2 / 0.2095 at M_air = 28.9647 g/mol:
    AFR = (1 + a/4 - b/2) / 0.2095 * M_air / (M_C + a M_H + b M_O)   (Heywood, 2nd ed., Eq. 3.3
    with the air composition stated in the module docstring).
    """
    a = np.asarray(h_to_c, dtype=np.float64)
    b = np.asarray(o_to_c, dtype=np.float64)
    o2_mol = 1.0 + a / 4.0 - b / 2.0
    fuel_g = M_C_G_PER_MOL + a * M_H_G_PER_MOL + b * M_O_G_PER_MOL
    return o2_mol / X_O2_AIR * M_AIR_G_PER_MOL / fuel_g


# --- the registry ------------------------------------------------------------------------

M_N_G_PER_MOL = 14.0067
"""Atomic mass of nitrogen, g/mol (IUPAC 2007 conventional value)."""
ATOMIC_MASS_G_PER_MOL = {
    "C": M_C_G_PER_MOL,
    "H": M_H_G_PER_MOL,
    "O": M_O_G_PER_MOL,
    "N": M_N_G_PER_MOL,
}
R_UNIVERSAL_J_PER_MOLK = 8.314462618
"""Molar gas constant (CODATA 2018)."""
T_DENSITY_K = 288.15
P_DENSITY_PA = 101325.0
"""Reference state of a gas's density: 15 degC, 101.325 kPa (ISO 13443)."""
REGISTRY_PATH = Path(str(resources.files("pipelines") / "data" / "fuels.toml"))
"""The fuel registry bundled with the package."""
KINDS = ("gas", "liquid")
BASES = ("mass", "mole")


@dataclass(frozen=True)
class Species:
    """A gas component of the registry: its Cantera species, atoms, molar mass and LHV (the
    stated one where the registry gives it, else the formation-enthalpy one)."""

    name: str
    cantera: str
    atoms: dict[str, float]
    molar_mass_g_per_mol: float
    lhv_j_per_kg: float
    lhv_formation_j_per_kg: float
    lhv_source: str


@dataclass(frozen=True)
class FuelRegistry:
    """The parsed registry: species and fuels by name, and every alias to its name."""

    path: Path
    species: dict[str, Species]
    fuels: dict[str, dict[str, Any]]
    aliases: dict[str, str]
    species_aliases: dict[str, str]

    def fuel_key(self, name: str) -> str:
        """The registry key of a fuel name or alias (case-insensitive); ConfigError if none."""
        key = name.strip().lower()
        if key in self.fuels:
            return key
        if key in self.aliases:
            return self.aliases[key]
        raise ConfigError(
            "[fuels]",
            name,
            f"unknown fuel {name!r}; the fuel registry {self.path.name} knows: "
            f"{', '.join(sorted(self.fuels))}",
        )

    def species_key(self, name: str) -> str | None:
        key = name.strip().lower()
        if key in self.species:
            return key
        return self.species_aliases.get(key)


def _registry_error(path: Path, entry: str, detail: str) -> ConfigError:
    return ConfigError(path, entry, detail)


def _species_entry(path: Path, name: str, entry: dict[str, Any]) -> Species:
    cantera_name = entry.get("cantera")
    if not isinstance(cantera_name, str):
        raise _registry_error(path, f"species.{name}", 'needs cantera = "<species name>"')
    try:
        data = species_data(cantera_name)
    except (KeyError, ValueError) as exc:
        raise _registry_error(path, f"species.{name}.cantera", str(exc)) from None
    atoms = data.atoms
    molar_mass = sum(atoms[e] * ATOMIC_MASS_G_PER_MOL[e] for e in atoms)
    lhv_formation = lower_heating_value_j_per_mol(cantera_name) / (molar_mass * 1e-3)
    stated = entry.get("lhv_mj_per_kg")
    return Species(
        name=name,
        cantera=cantera_name,
        atoms=atoms,
        molar_mass_g_per_mol=molar_mass,
        lhv_j_per_kg=float(stated) * 1e6 if stated is not None else lhv_formation,
        lhv_formation_j_per_kg=lhv_formation,
        lhv_source=(
            str(entry.get("lhv_source", "stated"))
            if stated is not None
            else f"formation enthalpies of Cantera {SPECIES_FILE}"
        ),
    )


def load_registry(path: Path | str = REGISTRY_PATH) -> FuelRegistry:
    """Read a fuel registry TOML (the module docstring of ``pipelines/data/fuels.toml`` says
    what an entry holds). Every fuel is checked when read: a gas's components must be species
    of the registry; a liquid needs its LHV and carbon fraction."""
    path = Path(path)
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    species = {
        str(k).lower(): _species_entry(path, str(k), v) for k, v in doc.get("species", {}).items()
    }
    species_aliases = {
        str(a).lower(): str(k).lower()
        for k, v in doc.get("species", {}).items()
        for a in v.get("aliases", [])
    }
    fuels = {str(k).lower(): dict(v) for k, v in doc.get("fuels", {}).items()}
    aliases = {str(a).lower(): k for k, v in fuels.items() for a in v.get("aliases", [])}
    reg = FuelRegistry(path, species, fuels, aliases, species_aliases)
    for key, entry in fuels.items():
        kind = entry.get("kind")
        if kind not in KINDS:
            raise _registry_error(path, f"fuels.{key}.kind", f"{kind!r}: must be one of {KINDS}")
        _fuel_from_entry(reg, key, None)  # every entry resolves
    return reg


@cache
def default_registry() -> FuelRegistry:
    """The bundled registry, read once per process."""
    return load_registry(REGISTRY_PATH)


def _mass_fractions(
    reg: FuelRegistry, composition: dict[str, float], basis: str, where: str
) -> dict[str, float]:
    """Mass fractions of the registry species of ``composition`` (names or aliases), renormalised;
    ConfigError naming ``where`` for an unknown species, a negative value or a sum off 1."""
    keys = {name: reg.species_key(name) for name in composition}
    unknown = sorted(name for name, k in keys.items() if k is None)
    if unknown:
        raise ConfigError(
            where,
            ",".join(unknown),
            f"unknown gas component(s) {unknown}; the registry's species: {sorted(reg.species)}",
        )
    values = {str(keys[n]): float(v) for n, v in composition.items()}
    total = sum(values.values())
    if any(v < 0.0 for v in values.values()) or not np.isclose(total, 1.0, atol=1e-3):
        raise ConfigError(
            where,
            f"{basis}-fractions",
            f"{basis} fractions must be >= 0 and sum to 1, got {values} (sum {total:.4f})",
        )
    if basis == "mole":
        values = {k: v * reg.species[k].molar_mass_g_per_mol for k, v in values.items()}
        total = sum(values.values())
    return {k: v / total for k, v in values.items()}


def gas_properties(
    name: str, mass_fractions: dict[str, float], reg: FuelRegistry, source: str
) -> FuelProperties:
    """A gas from the mass fractions of its species:

    - LHV: mass-weighted mean of the species LHVs (ideal mixture, LHV per unit mass);
    - elemental mass fractions: w_E = sum_i w_i n_E,i M_E / M_i (atom balance);
    - molar mass 1 / sum(w_i / M_i); density p M / (R T) at 15 degC, 101.325 kPa;
    - AFR by the atom balance of :func:`stoichiometric_afr_from_mass_fractions`.
    """
    sp = {k: reg.species[k] for k in mass_fractions}
    mol = {k: w / sp[k].molar_mass_g_per_mol for k, w in mass_fractions.items()}  # mol per g
    atoms_mol = {
        e: sum(mol[k] * sp[k].atoms[e] for k in mol) for e in ("C", "H", "O", "N")
    }  # mol of each element per g of gas
    mol_total = sum(mol.values())
    molar_mass = 1.0 / mol_total
    w_c = atoms_mol["C"] * M_C_G_PER_MOL
    w_h = atoms_mol["H"] * M_H_G_PER_MOL
    w_o = atoms_mol["O"] * M_O_G_PER_MOL
    label = ", ".join(f"{k} {100 * w:.1f} %" for k, w in sorted(mass_fractions.items()))
    lhv_sources = sorted({sp[k].lhv_source for k in sp})
    return FuelProperties(
        name=name,
        lhv_j_per_kg=sum(w * sp[k].lhv_j_per_kg for k, w in mass_fractions.items()),
        afr_stoich=float(stoichiometric_afr_from_mass_fractions(w_c, w_h, w_o)),
        carbon_mass_fraction=w_c,
        hydrogen_mass_fraction=w_h,
        oxygen_mass_fraction=w_o,
        molar_mass_g_per_mol=molar_mass,
        source=f"{source}; computed from composition ({label} by mass); species LHV: "
        + "; ".join(lhv_sources),
        kind="gas",
        density_kg_per_m3=P_DENSITY_PA * molar_mass * 1e-3 / (R_UNIVERSAL_J_PER_MOLK * T_DENSITY_K),
        species=tuple((sp[k].cantera, m / mol_total) for k, m in sorted(mol.items())),
        lhv_formation_j_per_kg=sum(
            w * sp[k].lhv_formation_j_per_kg for k, w in mass_fractions.items()
        ),
        inert_mass_fraction=atoms_mol["N"] * M_N_G_PER_MOL,
    )


def _liquid_properties(name: str, entry: dict[str, Any], where: str) -> FuelProperties:
    """A liquid from its elemental composition and stated LHV (and AFR and molar mass, when
    stated; the AFR otherwise by the atom balance)."""
    try:
        w_c = float(entry["carbon_mass_fraction"])
        lhv = float(entry["lhv_mj_per_kg"]) * 1e6
    except KeyError as exc:
        raise ConfigError(
            where, str(exc), "a liquid needs lhv_mj_per_kg and carbon_mass_fraction"
        ) from None
    if "h_to_c" in entry:
        w_h = w_c * float(entry["h_to_c"]) * M_H_G_PER_MOL / M_C_G_PER_MOL
        w_o = w_c * float(entry.get("o_to_c", 0.0)) * M_O_G_PER_MOL / M_C_G_PER_MOL
    else:
        w_h = float(entry.get("hydrogen_mass_fraction", 1.0 - w_c))
        w_o = float(entry.get("oxygen_mass_fraction", 0.0))
    if not (0.0 < w_c <= 1.0 and w_h >= 0.0 and w_o >= 0.0 and abs(w_c + w_h + w_o - 1.0) < 5e-3):
        raise ConfigError(
            where,
            "elemental-composition",
            f"mass fractions C {w_c}, H {w_h}, O {w_o} must be >= 0 and sum to 1 within 0.005",
        )
    afr = entry.get("afr_stoich")
    density = entry.get("density_kg_per_l")
    return FuelProperties(
        name=name,
        lhv_j_per_kg=lhv,
        afr_stoich=(
            float(afr)
            if afr is not None
            else float(stoichiometric_afr_from_mass_fractions(w_c, w_h, w_o))
        ),
        carbon_mass_fraction=w_c,
        hydrogen_mass_fraction=w_h,
        oxygen_mass_fraction=w_o,
        molar_mass_g_per_mol=float(entry.get("molar_mass_g_per_mol", float("nan"))),
        source=str(entry.get("source", "fuel registry")),
        kind="liquid",
        density_kg_per_m3=float(density) * 1e3 if density is not None else float("nan"),
    )


def _fuel_from_entry(
    reg: FuelRegistry, key: str, composition: dict[str, float] | None
) -> FuelProperties:
    entry = reg.fuels[key]
    name = str(entry.get("label", key))
    where = f"{reg.path.name} [fuels.{key}]"
    if entry["kind"] == "liquid":
        return _liquid_properties(name, entry, where)
    if composition:
        fractions = _mass_fractions(reg, composition, "mass", "[fuels] gas_composition")
        source = "the campaign's gas_composition"
    else:
        basis = str(entry.get("basis", "mass"))
        if basis not in BASES:
            raise ConfigError(where, "basis", f"{basis!r}: must be one of {BASES}")
        fractions = _mass_fractions(reg, dict(entry.get("composition", {})), basis, where)
        source = str(entry.get("source", f"fuel registry {reg.path.name}"))
    return gas_properties(name, fractions, reg, source)


def fuel_properties(
    name: str,
    composition: dict[str, float] | None = None,
    registry: FuelRegistry | None = None,
) -> FuelProperties:
    """Properties of a fuel of the registry by name or alias (case-insensitive): a liquid from
    its entry, a gas from ``composition`` (mass fractions of registry species, a campaign's
    ``gas_composition``) or, without one, the entry's own composition. ConfigError naming the
    fuel, the value and the rule for an unknown fuel or species or fractions that do not sum to
    1. Evaluated once per fuel and composition (cached for the bundled registry)."""
    if registry is None:
        return _cached_fuel(name.strip().lower(), tuple(sorted((composition or {}).items())))
    return _fuel_from_entry(registry, registry.fuel_key(name), composition)


@cache
def _cached_fuel(name: str, composition: tuple[tuple[str, float], ...]) -> FuelProperties:
    reg = default_registry()
    return _fuel_from_entry(reg, reg.fuel_key(name), dict(composition) or None)


def stoichiometric_afr_from_mass_fractions(
    w_c: npt.ArrayLike, w_h: npt.ArrayLike, w_o: npt.ArrayLike = 0.0
) -> np.ndarray:
    """Stoichiometric AFR (kg dry air / kg fuel) from the elemental mass fractions:
    O2 needed per kg = w_C / M_C + w_H / (4 M_H) - w_O / (2 M_O) (C -> CO2, H -> H2O, the
    fuel's O counted), air = O2 / 0.2095 at 28.9647 g/mol: the same atom balance as
    :func:`stoichiometric_afr`, valid also without carbon (hydrogen: 34.3) and with inerts."""
    c = np.asarray(w_c, dtype=np.float64)
    h = np.asarray(w_h, dtype=np.float64)
    o = np.asarray(w_o, dtype=np.float64)
    o2_mol_per_g = c / M_C_G_PER_MOL + h / (4.0 * M_H_G_PER_MOL) - o / (2.0 * M_O_G_PER_MOL)
    return o2_mol_per_g / X_O2_AIR * M_AIR_G_PER_MOL


PAPER_TABLE_6: dict[str, dict[str, float]] = {
    "diesel": {"lhv_j_per_kg": 42.91e6, "afr_stoich": 14.6, "molar_mass_g_per_mol": 96.0},
    "LPG": {"lhv_j_per_kg": 46.0e6, "afr_stoich": 15.2, "molar_mass_g_per_mol": 52.5},
}
"""Paper Table 6 verbatim (LPG = 60 % butane, 40 % propane); source: the paper, refs [11, 14]."""

PAPER_LPG_COMPOSITION: dict[str, float] = {"propane": 0.4, "butane": 0.6}
"""The paper's LPG (Table 6 heading): 40 % propane, 60 % butane (taken as mass fractions)."""

DIESEL = fuel_properties("diesel")
"""Diesel fuel: paper Table 6 plus the 40 CFR 1065.655 default elemental composition."""


def blend_properties(
    diesel_g_per_s: float,
    gas_g_per_s: float,
    diesel: FuelProperties = DIESEL,
    gas: FuelProperties | None = None,
) -> FuelProperties:
    """Properties of the fuel actually burnt, from the measured mass flows of diesel and gas.

    Mass-additive quantities are mass-weighted: LHV, stoichiometric AFR (stoichiometric air is
    additive) and the elemental mass fractions, so H/C and O/C are the atom ratios of the summed
    flows, also for a carbon-free gas (hydrogen adds H, no C). Molar mass is the mole-weighted
    mean, 1 / sum(y_i / M_i) with mass shares y_i.
    """
    if gas is None or gas_g_per_s == 0.0:
        return diesel
    m_d, m_g = float(diesel_g_per_s), float(gas_g_per_s)
    total = m_d + m_g
    if total <= 0.0 or m_d < 0.0 or m_g < 0.0:
        raise ValueError(f"fuel flows must be >= 0 with a positive sum, got {m_d}, {m_g}")
    y_d, y_g = m_d / total, m_g / total
    return FuelProperties(
        name=f"{diesel.name}+{gas.name}",
        lhv_j_per_kg=y_d * diesel.lhv_j_per_kg + y_g * gas.lhv_j_per_kg,
        afr_stoich=y_d * diesel.afr_stoich + y_g * gas.afr_stoich,
        carbon_mass_fraction=y_d * diesel.carbon_mass_fraction + y_g * gas.carbon_mass_fraction,
        hydrogen_mass_fraction=(
            y_d * diesel.hydrogen_mass_fraction + y_g * gas.hydrogen_mass_fraction
        ),
        oxygen_mass_fraction=y_d * diesel.oxygen_mass_fraction + y_g * gas.oxygen_mass_fraction,
        inert_mass_fraction=y_d * diesel.inert_mass_fraction + y_g * gas.inert_mass_fraction,
        molar_mass_g_per_mol=1.0
        / (y_d / diesel.molar_mass_g_per_mol + y_g / gas.molar_mass_g_per_mol),
        source=f"blend by measured mass flow ({100 * y_g:.2f} % gas by mass)",
        kind="blend",
    )


def carbon_ratio_to_diesel(fuel: FuelProperties) -> float:
    """Moles of carbon per mole of stoichiometric O2 of ``fuel`` over those of diesel: the dry
    CO2 of its exhaust relative to diesel's at the same air ratio (about 0.9 for LPG, 0 for
    hydrogen). O2 per kg: w_C / M_C + w_H / (4 M_H) - w_O / (2 M_O)."""

    def per_o2(f: FuelProperties) -> float:
        o2 = (
            f.carbon_mass_fraction / M_C_G_PER_MOL
            + f.hydrogen_mass_fraction / (4.0 * M_H_G_PER_MOL)
            - f.oxygen_mass_fraction / (2.0 * M_O_G_PER_MOL)
        )
        return f.carbon_mass_fraction / M_C_G_PER_MOL / o2

    return per_o2(fuel) / per_o2(DIESEL)


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def fuel_properties_table(gases: Iterable[FuelProperties] | None = None) -> pl.DataFrame:
    """The ``fuel_properties`` artefact: one row for diesel and one per distinct gas (default the
    paper's LPG), with the paper's Table 6 value beside each computed value where the paper gives
    one (diesel and LPG), and the source of every value. H/C is null for a carbon-free fuel."""
    seen: dict[str, FuelProperties] = {}
    for gas in gases if gases is not None else [fuel_properties("LPG")]:
        seen.setdefault(gas.name, gas)
    rows = []
    for props in (DIESEL, *seen.values()):
        paper = PAPER_TABLE_6.get(props.name, {})
        rows.append(
            {
                "fuel": props.name,
                "lhv_mj_per_kg": props.lhv_j_per_kg / 1e6,
                "lhv_paper_mj_per_kg": _scaled(paper.get("lhv_j_per_kg"), 1e-6),
                "afr_stoich": props.afr_stoich,
                "afr_stoich_paper": paper.get("afr_stoich"),
                "afr_stoich_atom_balance": props.afr_stoich_atom_balance,
                "h_to_c": _finite_or_none(props.h_to_c),
                "o_to_c": _finite_or_none(props.o_to_c),
                "carbon_mass_fraction": props.carbon_mass_fraction,
                "molar_mass_g_per_mol": _finite_or_none(props.molar_mass_g_per_mol),
                "molar_mass_paper_g_per_mol": paper.get("molar_mass_g_per_mol"),
                "source": props.source,
                "hydrogen_mass_fraction": props.hydrogen_mass_fraction,
                "oxygen_mass_fraction": props.oxygen_mass_fraction,
                "lhv_formation_mj_per_kg": _finite_or_none(props.lhv_formation_j_per_kg / 1e6),
                "density_kg_per_m3": _finite_or_none(props.density_kg_per_m3),
                "kind": props.kind,
            }
        )
    return pl.DataFrame(rows, schema_overrides={c: pl.Float64 for c in _FLOAT_COLUMNS})


_FLOAT_COLUMNS = (
    "lhv_paper_mj_per_kg",
    "afr_stoich_paper",
    "h_to_c",
    "o_to_c",
    "molar_mass_g_per_mol",
    "molar_mass_paper_g_per_mol",
    "lhv_formation_mj_per_kg",
    "density_kg_per_m3",
)


def _scaled(x: float | None, factor: float) -> float | None:
    return None if x is None else x * factor
