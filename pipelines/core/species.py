"""Species data of the gas components of a fuel, from Cantera's NASA Glenn thermodynamic data.

Source: Cantera 3.2 (PyPI ``cantera``), data file ``nasa_gas.yaml``: the NASA Glenn coefficients
of McBride, Zehe and Gordon, "NASA Glenn Coefficients for Calculating Thermodynamic Properties
of Individual Species", NASA TP-2002-211556, as 7-coefficient polynomials in two ranges
(200-1000 K and 1000-6000 K). From each species this module takes its atoms and its standard
enthalpy of formation at 298.15 K (the polynomial's h at 298.15 K), and the lower heating value
of the reaction to CO2 and water vapour:

    LHV = -(n_C h_f,CO2 + n_H / 2 h_f,H2O(g) - h_f,fuel) / M_fuel,

O2 and N2 having h_f = 0 (the fuel's oxygen lowers the O2 needed; its nitrogen leaves as N2).
Molar masses are counted with the atomic masses of :mod:`pipelines.core.fuels` (40 CFR
1065.1005), the ones every atom balance of the pipeline uses.

The data file is read once per process (:func:`species_data` is cached): fuel properties are
evaluated once per fuel, never per sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

SPECIES_FILE = "nasa_gas.yaml"
"""The Cantera data file of the species (shipped with Cantera)."""
T_STANDARD_K = 298.15
"""Standard temperature of the formation enthalpies."""
ELEMENTS = ("C", "H", "O", "N")
"""Elements a fuel species may hold."""


@dataclass(frozen=True)
class SpeciesData:
    """One species: ``atoms`` (C, H, O, N counts), its standard enthalpy of formation
    [J/mol] at 298.15 K and its NASA 7-coefficient polynomials (``t_mid_k``; ``low`` and
    ``high`` a1..a7), all from Cantera's ``nasa_gas.yaml``."""

    name: str
    atoms: dict[str, float]
    formation_enthalpy_j_per_mol: float
    t_mid_k: float
    low: tuple[float, ...]
    high: tuple[float, ...]


@cache
def _all_species() -> dict[str, object]:
    import cantera as ct

    return {s.name: s for s in ct.Species.list_from_file(SPECIES_FILE)}


@cache
def species_data(cantera_name: str) -> SpeciesData:
    """The :class:`SpeciesData` of a species of ``nasa_gas.yaml`` (cached). Raises KeyError
    naming the species for one the file does not hold, ValueError for an element other than
    C, H, O, N."""
    table = _all_species()
    if cantera_name not in table:
        raise KeyError(f"species {cantera_name!r} is not in Cantera's {SPECIES_FILE}")
    sp = table[cantera_name]
    atoms = {k: float(v) for k, v in sp.composition.items()}  # type: ignore[attr-defined]
    other = sorted(set(atoms) - set(ELEMENTS))
    if other:
        raise ValueError(f"species {cantera_name!r} holds {other}; a fuel species holds {ELEMENTS}")
    thermo = sp.thermo  # type: ignore[attr-defined]
    coeffs = [float(c) for c in thermo.coeffs]  # NasaPoly2: T_mid, high a1..a7, low a1..a7
    return SpeciesData(
        name=cantera_name,
        atoms={e: atoms.get(e, 0.0) for e in ELEMENTS},
        formation_enthalpy_j_per_mol=float(thermo.h(T_STANDARD_K)) * 1e-3,  # J/kmol -> J/mol
        t_mid_k=coeffs[0],
        high=tuple(coeffs[1:8]),
        low=tuple(coeffs[8:15]),
    )


def lower_heating_value_j_per_mol(cantera_name: str) -> float:
    """LHV per mole [J/mol] from the formation enthalpies (module docstring): combustion to CO2
    and H2O vapour at 298.15 K; 0 for an inert (CO2, N2)."""
    fuel = species_data(cantera_name)
    co2 = species_data("CO2").formation_enthalpy_j_per_mol
    h2o = species_data("H2O").formation_enthalpy_j_per_mol
    products = fuel.atoms["C"] * co2 + fuel.atoms["H"] / 2.0 * h2o
    return -(products - fuel.formation_enthalpy_j_per_mol)
