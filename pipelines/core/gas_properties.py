"""Caloric properties of the cylinder charge from its composition (docs/method.md §6, "Gas
properties"): fresh charge (dry air plus residual gas) and burned products of the fuel at the
measured lambda, mixed by the burned fraction of the fuel.

Sources:
- NASA 7-coefficient polynomials, cp/R = a1 + a2 T + a3 T^2 + a4 T^3 + a5 T^4,
  h/(R T) = a1 + a2 T/2 + a3 T^2/3 + a4 T^3/4 + a5 T^4/5 + a6/T (McBride, Gordon, Reno, NASA
  TM-4513, 1993; the format of NASA TP-2002-211556, McBride, Zehe, Gordon). The coefficients of
  N2, O2, CO2, H2O and Ar are those of the GRI-Mech 3.0 thermodynamic data file ``thermo30.dat``
  (Smith, Golden, Frenklach et al., 1999), two ranges 200-1000 K and 1000-3500 K (N2: 300-5000 K).
- Dry air: N2 78.084 %, O2 20.946 %, Ar 0.934 %, CO2 0.036 % by volume (the 20.95 % O2 of
  :data:`pipelines.core.fuels.X_O2_AIR`), molar mass 28.96 g/mol.
- Burned products: complete lean combustion of CH_y O_z at lambda >= 1 (Heywood 2nd ed. §4.2,
  Eq. 4.9): per mole of fuel carbon 1 CO2 + y/2 H2O + (lambda - 1) A O2 + the air's N2, Ar and
  CO2, with A = 1 + y/4 - z/2 moles of O2 per mole of carbon; no dissociation (below about 2200 K
  it changes u by well under 1 %, Heywood Fig. 4-8).
- Justi's internal energy of combustion gas of a hydrocarbon fuel at air ratio lambda (Justi,
  "Spezifische Waerme, Enthalpie, Entropie und Dissoziation technischer Gase", Springer 1938), in
  the form quoted by Pischinger, Klell, Sams, "Thermodynamik der Verbrennungskraftmaschine",
  3rd ed. (2009), the caloric law of AVL/Kistler practice:
  u = 0.1445 [1356.8 + (489.6 + 46.4/lambda^0.93)(T - T_0) 1e-2 + (7.768 + 3.36/lambda^0.8)
  (T - T_0)^2 1e-4 - (0.0975 + 0.0485/lambda^0.75)(T - T_0)^3 1e-6] kJ/kg, T_0 = 273.15 K.
  Used here by the forward model of the tests and as an independent check of the NASA mixture
  (tests/pipelines/core/test_gas_properties.py: within 2.5 % of it for air and products).
- Residual gas fraction default 3 % by mass, a typical value of a naturally aspirated or
  turbocharged diesel with little valve overlap (Heywood §6.4, Fig. 6-19: 2-4 % for diesels).
- Lambda default 2.0 where neither the flows nor the exhaust analysis give one (a part-load
  diesel). Lambda matters: analysed with lambda 1.5 or 4 instead of the true 2, CA10 stays
  within 0.1 deg but CA90 moves by 1.8 deg (tests/pipelines/combustion/test_fuel_burn.py).

All energies are sensible: u_s(T) = h(T) - h(298.15 K) - R (T - 298.15 K) per kg of the mixture,
so that the fuel's chemical energy stays in the heat release (its lower heating value).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import numpy.typing as npt

from pipelines.core.fuels import ATOMIC_MASS_G_PER_MOL, FuelProperties

FloatArray = npt.NDArray[np.float64]

R_UNIVERSAL_J_PER_MOLK = 8.314462618
"""Molar gas constant (CODATA 2018, exact since the 2019 SI)."""

T_REFERENCE_K = 298.15
"""Reference temperature of the sensible energies (the NASA polynomials' standard state)."""

T_MID_K = 1000.0
"""Common temperature of the two NASA ranges."""

SPECIES: tuple[str, ...] = ("N2", "O2", "CO2", "H2O", "AR")

MOLAR_MASS_G_PER_MOL = {
    "N2": 28.0134,
    "O2": 31.9988,
    "CO2": 44.0095,
    "H2O": 18.01528,
    "AR": 39.948,
}
"""Molar masses (IUPAC conventional atomic weights)."""

# GRI-Mech 3.0 thermo30.dat: (a1..a7 of 200-1000 K, a1..a7 of 1000-3500 K)
NASA7: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "N2": (
        (3.298677, 1.4082404e-03, -3.963222e-06, 5.641515e-09, -2.444854e-12, -1020.8999, 3.950372),
        (2.92664, 1.4879768e-03, -5.68476e-07, 1.0097038e-10, -6.753351e-15, -922.7977, 5.980528),
    ),
    "O2": (
        (3.78245636, -2.99673416e-03, 9.84730201e-06, -9.68129509e-09, 3.24372837e-12,
         -1063.94356, 3.65767573),
        (3.28253784, 1.48308754e-03, -7.57966669e-07, 2.09470555e-10, -2.16717794e-14,
         -1088.45772, 5.45323129),
    ),
    "CO2": (
        (2.35677352, 8.98459677e-03, -7.12356269e-06, 2.45919022e-09, -1.43699548e-13,
         -48371.9697, 9.90105222),
        (3.85746029, 4.41437026e-03, -2.21481404e-06, 5.23490188e-10, -4.72084164e-14,
         -48759.166, 2.27163806),
    ),
    "H2O": (
        (4.19864056, -2.0364341e-03, 6.52040211e-06, -5.48797062e-09, 1.77197817e-12,
         -30293.7267, -0.849032208),
        (3.03399249, 2.17691804e-03, -1.64072518e-07, -9.7041987e-11, 1.68200992e-14,
         -30004.2971, 4.9667701),
    ),
    "AR": (
        (2.5, 0.0, 0.0, 0.0, 0.0, -745.375, 4.366),
        (2.5, 0.0, 0.0, 0.0, 0.0, -745.375, 4.366),
    ),
}  # fmt: skip

AIR_MOLE_FRACTIONS = {"N2": 0.78084, "O2": 0.20946, "AR": 0.00934, "CO2": 0.00036, "H2O": 0.0}
"""Dry air by volume (US Standard Atmosphere 1976 rounded; sums to 1)."""

DEFAULT_RESIDUAL_FRACTION = 0.03
"""Residual gas mass fraction of the trapped charge when no better value is given (Heywood
§6.4: 2-4 % for diesels)."""

DEFAULT_LAMBDA = 2.0
"""Air ratio used when neither the air and fuel flows nor the exhaust analysis give one."""


@dataclass(frozen=True)
class GasMixture:
    """Caloric data of one gas mixture per kg: ``coefficients`` (2, 6) are the NASA a1..a6 of
    the two ranges times R_u / M (J/(kg K) and J/kg), ``gas_constant_j_per_kgk`` R = R_u / M,
    ``mole_fractions`` for the record."""

    coefficients: FloatArray
    gas_constant_j_per_kgk: float
    mole_fractions: dict[str, float]

    def cp_j_per_kgk(self, temperature_k: npt.ArrayLike) -> FloatArray:
        """cp(T) = R (a1 + a2 T + a3 T^2 + a4 T^3 + a5 T^4) per kg [J/(kg K)]."""
        return cp_from_coefficients(self.coefficients, temperature_k)

    def cv_j_per_kgk(self, temperature_k: npt.ArrayLike) -> FloatArray:
        """cv = cp - R [J/(kg K)]."""
        return self.cp_j_per_kgk(temperature_k) - self.gas_constant_j_per_kgk

    def sensible_internal_energy_j_per_kg(self, temperature_k: npt.ArrayLike) -> FloatArray:
        """u_s(T) = h(T) - h(298.15) - R (T - 298.15) [J/kg]."""
        return sensible_u_from_coefficients(
            self.coefficients, self.gas_constant_j_per_kgk, temperature_k
        )


@numba.njit(cache=True, fastmath=True, inline="always")
def nasa_cv_and_du(
    t: float,
    cp_coef: FloatArray,
    h_coef: FloatArray,
    h_ref: FloatArray,
    r_u: float,
    r_b: float,
) -> tuple[float, float, float]:
    """(c_v unburned, c_v burned [J/(kg K)], u_s burned - u_s unburned [J/kg]) at T from the
    arrays of :meth:`ChargeProperties.kernel_arrays` and :meth:`ChargeProperties.enthalpy_arrays`
    (numba, for the forward model of the synthetic bench)."""
    lo = 0 if t < T_MID_K else 1
    cu = cp_coef[0, lo]
    cb = cp_coef[1, lo]
    cv_u = cu[0] + t * (cu[1] + t * (cu[2] + t * (cu[3] + t * cu[4]))) - r_u
    cv_b = cb[0] + t * (cb[1] + t * (cb[2] + t * (cb[3] + t * cb[4]))) - r_b
    hu_c = h_coef[0, lo]
    hb_c = h_coef[1, lo]
    hu = t * (hu_c[0] + t * (hu_c[1] + t * (hu_c[2] + t * (hu_c[3] + t * hu_c[4])))) + hu_c[5]
    hb = t * (hb_c[0] + t * (hb_c[1] + t * (hb_c[2] + t * (hb_c[3] + t * hb_c[4])))) + hb_c[5]
    du = (hb - h_ref[1] - r_b * (t - T_REFERENCE_K)) - (hu - h_ref[0] - r_u * (t - T_REFERENCE_K))
    return cv_u, cv_b, du


def _range_coefficients(coefficients: FloatArray, t: FloatArray) -> FloatArray:
    """The six coefficients valid at each T (low range below 1000 K): shape (..., 6)."""
    return np.where((t < T_MID_K)[..., None], coefficients[0], coefficients[1])


def cp_from_coefficients(coefficients: FloatArray, temperature_k: npt.ArrayLike) -> FloatArray:
    """cp(T) [J/(kg K)] from per-kg NASA coefficients (2, 6) (see :class:`GasMixture`)."""
    t = np.asarray(temperature_k, dtype=np.float64)
    c = _range_coefficients(np.asarray(coefficients), t)
    return c[..., 0] + t * (c[..., 1] + t * (c[..., 2] + t * (c[..., 3] + t * c[..., 4])))


def _enthalpy(coefficients: FloatArray, t: FloatArray) -> FloatArray:
    c = _range_coefficients(np.asarray(coefficients), t)
    return (
        t * (c[..., 0] + t * (c[..., 1] / 2 + t * (c[..., 2] / 3 + t * (c[..., 3] / 4 + t * c[..., 4] / 5))))
        + c[..., 5]
    )  # fmt: skip


def sensible_u_from_coefficients(
    coefficients: FloatArray, gas_constant_j_per_kgk: float, temperature_k: npt.ArrayLike
) -> FloatArray:
    """u_s(T) = h(T) - h(298.15 K) - R (T - 298.15 K) [J/kg] from per-kg NASA coefficients."""
    t = np.asarray(temperature_k, dtype=np.float64)
    h_ref = _enthalpy(coefficients, np.asarray(T_REFERENCE_K))
    return _enthalpy(coefficients, t) - h_ref - gas_constant_j_per_kgk * (t - T_REFERENCE_K)


def mixture(mole_fractions: dict[str, float]) -> GasMixture:
    """The :class:`GasMixture` of the given mole fractions (normalised to 1)."""
    unknown = set(mole_fractions) - set(SPECIES)
    if unknown:
        raise ValueError(f"no caloric data for {sorted(unknown)}; known: {SPECIES}")
    total = sum(mole_fractions.values())
    if not total > 0:
        raise ValueError("mole fractions must sum to a positive number")
    x = {k: v / total for k, v in mole_fractions.items()}
    molar_mass = sum(x[k] * MOLAR_MASS_G_PER_MOL[k] for k in x) * 1e-3  # kg/mol
    r = R_UNIVERSAL_J_PER_MOLK / molar_mass
    coef = np.zeros((2, 6))
    for k, xk in x.items():
        for rng in (0, 1):
            coef[rng] += xk * np.asarray(NASA7[k][rng][:6])
    return GasMixture(coefficients=coef * r, gas_constant_j_per_kgk=r, mole_fractions=x)


def mass_mix(a: GasMixture, b: GasMixture, mass_fraction_b: float) -> GasMixture:
    """Mixture of mass fraction ``mass_fraction_b`` of b in a: per-kg properties are linear in
    the mass fractions (cp, u, R)."""
    y = float(mass_fraction_b)
    moles_a = (1.0 - y) / (R_UNIVERSAL_J_PER_MOLK / a.gas_constant_j_per_kgk)
    moles_b = y / (R_UNIVERSAL_J_PER_MOLK / b.gas_constant_j_per_kgk)
    n = moles_a + moles_b
    names = dict.fromkeys([*SPECIES, *a.mole_fractions, *b.mole_fractions])
    x = {
        k: (moles_a * a.mole_fractions.get(k, 0.0) + moles_b * b.mole_fractions.get(k, 0.0)) / n
        for k in names
    }
    return GasMixture(
        coefficients=(1.0 - y) * a.coefficients + y * b.coefficients,
        gas_constant_j_per_kgk=(1.0 - y) * a.gas_constant_j_per_kgk + y * b.gas_constant_j_per_kgk,
        mole_fractions=x,
    )


def gas_fuel_mixture(gas: FuelProperties) -> GasMixture:
    """The premixed gas of a dual-fuel charge as a :class:`GasMixture`: the mole fractions of
    its species (``FuelProperties.species``, Cantera names) with the NASA 7-coefficient
    polynomials of Cantera's ``nasa_gas.yaml`` (:func:`pipelines.core.species.species_data`,
    NASA TP-2002-211556, both ranges meeting at 1000 K as :data:`T_MID_K`), mixed per mole as
    :func:`mixture` mixes the air's. Raises ValueError for a gas without species or with a
    species whose ranges meet elsewhere."""
    from pipelines.core.species import species_data

    if not gas.species:
        raise ValueError(f"gas {gas.name!r} has no species: its caloric data are not known")
    total = sum(x for _, x in gas.species)
    coef = np.zeros((2, 6))
    molar_mass = 0.0
    for name, x_k in gas.species:
        data = species_data(name)
        if data.t_mid_k != T_MID_K:
            raise ValueError(f"species {name!r}: NASA ranges meet at {data.t_mid_k} K, not 1000 K")
        coef[0] += x_k / total * np.asarray(data.low[:6])
        coef[1] += x_k / total * np.asarray(data.high[:6])
        m_k = sum(n * ATOMIC_MASS_G_PER_MOL[e] for e, n in data.atoms.items())
        molar_mass += x_k / total * m_k * 1e-3
    r = R_UNIVERSAL_J_PER_MOLK / molar_mass
    return GasMixture(
        coefficients=coef * r,
        gas_constant_j_per_kgk=r,
        mole_fractions={name: x_k / total for name, x_k in gas.species},
    )


def air() -> GasMixture:
    """Dry air (:data:`AIR_MOLE_FRACTIONS`)."""
    return mixture(AIR_MOLE_FRACTIONS)


def burned_products_mole_fractions(
    air_ratio: float, h_to_c: float, o_to_c: float = 0.0
) -> dict[str, float]:
    """Mole fractions of the complete lean combustion products of CH_y O_z in dry air at
    lambda (Heywood Eq. 4.9; module docstring). Raises ValueError for lambda < 1 (rich products
    hold CO and H2, not modelled)."""
    lam = float(air_ratio)
    if not lam >= 1.0:
        raise ValueError(f"lambda {lam} < 1: rich combustion products are not modelled")
    a_o2 = 1.0 + h_to_c / 4.0 - o_to_c / 2.0
    air_mol = lam * a_o2 / AIR_MOLE_FRACTIONS["O2"]
    moles = {k: air_mol * v for k, v in AIR_MOLE_FRACTIONS.items()}
    moles["CO2"] += 1.0
    moles["H2O"] += h_to_c / 2.0
    moles["O2"] -= a_o2
    total = sum(moles.values())
    return {k: v / total for k, v in moles.items()}


@dataclass(frozen=True)
class ChargeProperties:
    """The cylinder charge of one measurement: ``unburned`` (air, the residual gas and the
    premixed gas of a dual-fuel blend), ``burned`` (all the fuel burned: products at the global
    lambda), and the inputs; ``premixed_fuel_fraction`` is the gas's mass fraction of the
    trapped charge (0 for diesel alone)."""

    unburned: GasMixture
    burned: GasMixture
    air_ratio: float
    residual_fraction: float
    h_to_c: float
    o_to_c: float
    premixed_fuel_fraction: float = 0.0

    def at_burned_fraction(self, x: float) -> GasMixture:
        """The charge when the fraction x of the fuel has burned (mass mixing, constant mass)."""
        return mass_mix(self.unburned, self.burned, x)

    def enthalpy_arrays(self) -> tuple[FloatArray, FloatArray]:
        """``(coefficients (2, 2, 6), h_ref (2,))`` of the enthalpy per kg,
        h = T (c1 + T (c2 + T (c3 + T (c4 + T c5)))) + c6 with c_k = a_k / k (k = 1..5) and
        c6 = a6 (times R), and h(298.15 K) of each mixture: [0] unburned, [1] burned."""
        coef = self.kernel_arrays()[0]
        out = coef.copy()
        for j in range(1, 5):
            out[..., j] = coef[..., j] / (j + 1.0)
        t = T_REFERENCE_K
        h_ref = np.array(
            [t * (c[0, 0] + t * (c[0, 1] + t * (c[0, 2] + t * (c[0, 3] + t * c[0, 4])))) + c[0, 5]
             for c in out]
        )  # fmt: skip
        return np.ascontiguousarray(out), h_ref

    def difference_arrays(self) -> tuple[FloatArray, float]:
        """``(c (2, 16), dh_ref)`` for the analysis kernel, per range (low, high): the unburned
        cp coefficients a1..a5 (times R_u), the burned-minus-unburned cp coefficients, the
        burned-minus-unburned enthalpy coefficients c1..c5, c6 (as :meth:`enthalpy_arrays`), and
        h_b(298.15 K) - h_u(298.15 K): then c_v,u = poly(c[:5]) - R_u,
        c_v,b - c_v,u = poly(c[5:10]) - (R_b - R_u) and
        u_b - u_u = T poly(c[10:15]) + c[15] - dh_ref - (R_b - R_u)(T - 298.15)."""
        cp = self.kernel_arrays()[0]
        hh, h_ref = self.enthalpy_arrays()
        out = np.empty((2, 16))
        for rng in (0, 1):
            out[rng, :5] = cp[0, rng, :5]
            out[rng, 5:10] = cp[1, rng, :5] - cp[0, rng, :5]
            out[rng, 10:16] = hh[1, rng, :6] - hh[0, rng, :6]
        return np.ascontiguousarray(out), float(h_ref[1] - h_ref[0])

    def kernel_arrays(self) -> tuple[FloatArray, float, float]:
        """``(coefficients (2, 2, 6), R_unburned, R_burned)``: [0] unburned, [1] burned."""
        coef = np.ascontiguousarray(
            np.stack([self.unburned.coefficients, self.burned.coefficients])
        )
        return coef, self.unburned.gas_constant_j_per_kgk, self.burned.gas_constant_j_per_kgk


def charge_properties(
    air_ratio: float,
    h_to_c: float,
    o_to_c: float = 0.0,
    residual_fraction: float = DEFAULT_RESIDUAL_FRACTION,
    *,
    premixed_gas: FuelProperties | None = None,
    premixed_fuel_fraction: float = 0.0,
) -> ChargeProperties:
    """Unburned charge = (1 - x_r - y_g) air + x_r burned products + y_g premixed gas (by mass:
    x_r ``residual_fraction``, y_g ``premixed_fuel_fraction`` of ``premixed_gas``,
    :func:`gas_fuel_mixture`), burned = products of the fuel CH_y O_z at ``air_ratio``
    (:func:`burned_products_mole_fractions`)."""
    if not 0.0 <= residual_fraction < 1.0:
        raise ValueError(f"residual fraction {residual_fraction} outside [0, 1)")
    y_g = float(premixed_fuel_fraction) if premixed_gas is not None else 0.0
    if not 0.0 <= y_g < 1.0 - residual_fraction:
        raise ValueError(f"premixed fuel fraction {y_g} outside [0, 1 - residual fraction)")
    burned = mixture(burned_products_mole_fractions(air_ratio, h_to_c, o_to_c))
    fresh = mass_mix(air(), burned, residual_fraction / (1.0 - y_g))
    unburned = fresh
    if premixed_gas is not None and y_g > 0.0:
        unburned = mass_mix(fresh, gas_fuel_mixture(premixed_gas), y_g)
    return ChargeProperties(
        unburned, burned, float(air_ratio), residual_fraction, h_to_c, o_to_c, y_g
    )


def premixed_fuel_mass_fraction(
    air_ratio: float,
    afr_stoich: float,
    diesel_g_per_s: float,
    gas_g_per_s: float,
    residual_fraction: float,
) -> float:
    """Mass fraction of the premixed gas in the trapped charge: the air per unit of fuel
    burned is lambda AFR_st (the blend's, on the basis of the lambda), so with the flows
    m_air = lambda AFR_st (m_diesel + m_gas), and y_g = (1 - x_r) m_gas / (m_air + m_gas)
    (the diesel is injected after IVC and is not part of the trapped charge; Heywood §2.10)."""
    fuel = diesel_g_per_s + gas_g_per_s
    air_g = air_ratio * afr_stoich * fuel
    return (1.0 - residual_fraction) * gas_g_per_s / (air_g + gas_g_per_s)


def justi_internal_energy_j_per_kg(
    temperature_k: npt.ArrayLike, air_ratio: npt.ArrayLike
) -> FloatArray:
    """Justi's u(T, lambda) of combustion gas [J/kg] (module docstring; lambda = inf is air).

    u = 0.1445 [1356.8 + (489.6 + 46.4/lambda^0.93)(T - T_0) 1e-2 + (7.768 + 3.36/lambda^0.8)
    (T - T_0)^2 1e-4 - (0.0975 + 0.0485/lambda^0.75)(T - T_0)^3 1e-6] kJ/kg, T_0 = 273.15 K.
    """
    d = np.asarray(temperature_k, dtype=np.float64) - 273.15
    lam = np.asarray(air_ratio, dtype=np.float64)
    with np.errstate(divide="ignore"):
        inv = 1.0 / lam
    u_kj = 0.1445 * (
        1356.8
        + (489.6 + 46.4 * inv**0.93) * d * 1e-2
        + (7.768 + 3.36 * inv**0.8) * d * d * 1e-4
        - (0.0975 + 0.0485 * inv**0.75) * d**3 * 1e-6
    )
    return 1e3 * u_kj


def justi_cv_j_per_kgk(temperature_k: npt.ArrayLike, air_ratio: npt.ArrayLike) -> FloatArray:
    """du/dT of :func:`justi_internal_energy_j_per_kg` [J/(kg K)] (analytic)."""
    d = np.asarray(temperature_k, dtype=np.float64) - 273.15
    lam = np.asarray(air_ratio, dtype=np.float64)
    with np.errstate(divide="ignore"):
        inv = 1.0 / lam
    return 144.5 * (
        (489.6 + 46.4 * inv**0.93) * 1e-2
        + 2.0 * (7.768 + 3.36 * inv**0.8) * d * 1e-4
        - 3.0 * (0.0975 + 0.0485 * inv**0.75) * d * d * 1e-6
    )


def lambda_for_measurement(
    *,
    lambda_flow: float | None = None,
    air_g_per_s: float | None = None,
    fuel_g_per_s: float | None = None,
    afr_stoich: float | None = None,
    exhaust_lambda: float | None = None,
) -> tuple[float, str]:
    """The measurement's air ratio and where it came from, in this order: the logged air and
    fuel flows, lambda = (m_air / m_fuel) / AFR_st (``"flows"``; ``lambda_flow`` when already
    computed, as the exhaust stage's ``lambda_flow`` column); the exhaust analysis
    (Brettschneider, ``"exhaust"``); else :data:`DEFAULT_LAMBDA` (``"default"``). A value below
    1 or not finite counts as absent (the caloric model needs lean products)."""

    def ok(x: float | None) -> bool:
        return x is not None and bool(np.isfinite(x)) and x >= 1.0

    if ok(lambda_flow):
        return float(lambda_flow), "flows"  # type: ignore[arg-type]
    if air_g_per_s and fuel_g_per_s and afr_stoich and fuel_g_per_s > 0:
        lam = air_g_per_s / fuel_g_per_s / afr_stoich
        if ok(lam):
            return float(lam), "flows"
    if ok(exhaust_lambda):
        return float(exhaust_lambda), "exhaust"  # type: ignore[arg-type]
    return DEFAULT_LAMBDA, "default"


def measurement_charge(
    *,
    lambda_flow: float | None = None,
    exhaust_lambda: float | None = None,
    diesel_g_per_s: float | None = None,
    gas_g_per_s: float | None = None,
    gas: FuelProperties | None = None,
    residual_fraction: float = DEFAULT_RESIDUAL_FRACTION,
) -> tuple[ChargeProperties, str]:
    """The charge of one measurement and the source of its lambda
    (:func:`lambda_for_measurement`): the fuel burned is the blend of the measured diesel and
    gas flows (:func:`pipelines.core.fuels.blend_properties`, H/C and O/C by atoms), diesel
    alone without flows or gas. The premixed gas is part of the unburned charge at its mass
    fraction of the trapped charge (:func:`premixed_fuel_mass_fraction`, from lambda and the
    flows; its caloric data :func:`gas_fuel_mixture`): propane and butane have about twice
    the c_v of air per kg, so at 1.75 % LPG by mass (a DF70 point at lambda 2) the unburned
    charge's c_v is 3 % (400 K) to 6 % (1200 K) above that of air and residual alone."""
    from pipelines.core.fuels import DIESEL, blend_properties

    lam, source = lambda_for_measurement(lambda_flow=lambda_flow, exhaust_lambda=exhaust_lambda)
    fuel = DIESEL
    y_gas = 0.0
    if gas is not None and diesel_g_per_s is not None and gas_g_per_s is not None:
        if (
            np.isfinite(diesel_g_per_s)
            and np.isfinite(gas_g_per_s)
            and diesel_g_per_s + gas_g_per_s > 0
        ):
            fuel = blend_properties(diesel_g_per_s, gas_g_per_s, DIESEL, gas)
            if gas_g_per_s > 0.0 and gas.species:
                y_gas = premixed_fuel_mass_fraction(
                    lam, fuel.afr_stoich_atom_balance, diesel_g_per_s, gas_g_per_s,
                    residual_fraction,
                )  # fmt: skip
    charge = charge_properties(
        lam, fuel.h_to_c, fuel.o_to_c, residual_fraction,
        premixed_gas=gas if y_gas > 0.0 else None, premixed_fuel_fraction=y_gas,
    )  # fmt: skip
    return charge, source
