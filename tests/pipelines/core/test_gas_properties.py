"""Caloric data of the charge: the NASA mixture against published property values, against
Justi's independent correlation, the products' atom balance, lambda's precedence and the
trapped state from the air flow."""

from __future__ import annotations

import numpy as np
import pytest

from pipelines.core import gas_properties as gp

T = np.array([300.0, 600.0, 1000.0, 1500.0, 2000.0, 2500.0])


def test_air_matches_the_published_table_values() -> None:
    air = gp.air()
    # ideal-gas air, Moran & Shapiro Table A-22 / Incropera Table A.4: cp 1.005 kJ/(kg K) at
    # 300 K, 1.142 at 1000 K; R = 8.314/28.96
    assert air.gas_constant_j_per_kgk == pytest.approx(287.05, abs=0.1)
    assert float(air.cp_j_per_kgk(300.0)) == pytest.approx(1005.0, rel=0.003)
    assert float(air.cp_j_per_kgk(1000.0)) == pytest.approx(1142.0, rel=0.005)
    assert float(air.sensible_internal_energy_j_per_kg(gp.T_REFERENCE_K)) == pytest.approx(0.0)


@pytest.mark.parametrize("lam", [1.0, 1.5, 4.0, np.inf])
def test_nasa_mixture_agrees_with_justi_within_two_and_a_half_percent(lam: float) -> None:
    mix = gp.air() if np.isinf(lam) else gp.charge_properties(lam, 1.8, 0.0, 0.0).burned
    np.testing.assert_allclose(mix.cv_j_per_kgk(T), gp.justi_cv_j_per_kgk(T, lam), rtol=0.025)
    du_nasa = mix.sensible_internal_energy_j_per_kg(T) - mix.sensible_internal_energy_j_per_kg(
        300.0
    )
    du_justi = gp.justi_internal_energy_j_per_kg(T, lam) - gp.justi_internal_energy_j_per_kg(
        300.0, lam
    )
    np.testing.assert_allclose(du_nasa[1:], du_justi[1:], rtol=0.025)


def test_products_conserve_the_atoms_and_sum_to_one() -> None:
    lam, y, z = 1.7, 1.9, 0.05
    x = gp.burned_products_mole_fractions(lam, y, z)
    assert sum(x.values()) == pytest.approx(1.0)
    # per mole of carbon: C and H from the fuel, O2 left = (lambda - 1) A
    c_per = x["CO2"] - x["N2"] * gp.AIR_MOLE_FRACTIONS["CO2"] / gp.AIR_MOLE_FRACTIONS["N2"]
    assert x["H2O"] / c_per == pytest.approx(y / 2.0)
    assert x["O2"] / c_per == pytest.approx((lam - 1.0) * (1 + y / 4 - z / 2))
    with pytest.raises(ValueError, match="rich"):
        gp.burned_products_mole_fractions(0.9, y)


def test_charge_mixes_linearly_by_mass() -> None:
    ch = gp.charge_properties(2.0, 1.8, residual_fraction=0.05)
    mid = ch.at_burned_fraction(0.5)
    assert mid.gas_constant_j_per_kgk == pytest.approx(
        0.5 * (ch.unburned.gas_constant_j_per_kgk + ch.burned.gas_constant_j_per_kgk)
    )
    assert float(mid.cv_j_per_kgk(1500.0)) == pytest.approx(
        0.5 * float(ch.unburned.cv_j_per_kgk(1500.0) + ch.burned.cv_j_per_kgk(1500.0))
    )
    # the residual moves the unburned gas constant 5 % of the way to the products'
    r_air = gp.air().gas_constant_j_per_kgk
    assert ch.unburned.gas_constant_j_per_kgk == pytest.approx(
        0.95 * r_air + 0.05 * ch.burned.gas_constant_j_per_kgk
    )


def test_lambda_precedence_flows_then_exhaust_then_default() -> None:
    assert gp.lambda_for_measurement(
        air_g_per_s=30.0, fuel_g_per_s=1.0, afr_stoich=15.0, exhaust_lambda=1.8
    ) == (2.0, "flows")
    assert gp.lambda_for_measurement(exhaust_lambda=1.8) == (1.8, "exhaust")
    assert gp.lambda_for_measurement(exhaust_lambda=float("nan")) == (gp.DEFAULT_LAMBDA, "default")
    assert gp.lambda_for_measurement(air_g_per_s=10.0, fuel_g_per_s=1.0, afr_stoich=15.0)[1] == (
        "default"
    )
    assert gp.lambda_for_measurement(lambda_flow=2.2, exhaust_lambda=1.8) == (2.2, "flows")


def test_measurement_charge_burns_the_blend_of_the_measured_flows() -> None:
    from pipelines.core.fuels import DIESEL, blend_properties, fuel_properties

    ch, src = gp.measurement_charge(
        lambda_flow=float("nan"), exhaust_lambda=2.4, diesel_g_per_s=0.3, gas_g_per_s=0.1,
        gas=fuel_properties("LPG"),
    )  # fmt: skip
    blend = blend_properties(0.3, 0.1, DIESEL, fuel_properties("LPG"))
    assert src == "exhaust" and ch.air_ratio == 2.4
    assert ch.h_to_c == pytest.approx(blend.h_to_c) and ch.h_to_c > DIESEL.h_to_c
    ch_d, src_d = gp.measurement_charge()
    assert (ch_d.h_to_c, ch_d.air_ratio, src_d) == (DIESEL.h_to_c, gp.DEFAULT_LAMBDA, "default")


def test_the_premixed_gas_is_in_the_unburned_charge_as_cantera_mixes_it() -> None:
    """The unburned charge of a DF70-like point (air, 3 % residual, the premixed LPG at its
    mass fraction from lambda and the flows) against Cantera's own ideal-gas mixture of the
    same species and mole fractions (nasa_gas.yaml, evaluated directly, not through the
    analysis's coefficients): c_v and u_s within 0.4 % (GRI-Mech's and NASA Glenn's air
    species differ by that much); without the gas c_v is 3-7 % lower, which the test sees."""
    import cantera as ct

    from pipelines.core.fuels import DIESEL, blend_properties, fuel_properties

    lpg = fuel_properties("LPG")
    diesel_g, gas_g, lam = 0.20, 0.25, 2.0
    ch, _ = gp.measurement_charge(
        lambda_flow=lam, diesel_g_per_s=diesel_g, gas_g_per_s=gas_g, gas=lpg
    )
    # the gas's mass fraction of the trapped charge by hand: air = lambda AFR_st (diesel + gas)
    afr = blend_properties(diesel_g, gas_g, DIESEL, lpg).afr_stoich_atom_balance
    y_hand = (1.0 - gp.DEFAULT_RESIDUAL_FRACTION) * gas_g / (lam * afr * (diesel_g + gas_g) + gas_g)
    assert ch.premixed_fuel_fraction == pytest.approx(y_hand, rel=1e-12)
    assert 0.015 < ch.premixed_fuel_fraction < 0.02
    names = {"N2", "O2", "CO2", "H2O", "Ar", *(n for n, _ in lpg.species)}
    species = [s for s in ct.Species.list_from_file("nasa_gas.yaml") if s.name in names]
    solution = ct.Solution(thermo="ideal-gas", species=species)
    x = {("Ar" if k == "AR" else k): v for k, v in ch.unburned.mole_fractions.items() if v > 0}
    no_gas = gp.charge_properties(lam, ch.h_to_c, 0.0, gp.DEFAULT_RESIDUAL_FRACTION).unburned
    for t in (400.0, 800.0, 1200.0):
        solution.TPX = t, 1e5, x
        assert float(ch.unburned.cv_j_per_kgk(t)) == pytest.approx(solution.cv_mass, rel=4e-3)
        assert float(no_gas.cv_j_per_kgk(t)) < 0.975 * solution.cv_mass
        u_ct = solution.int_energy_mass
        solution.TPX = gp.T_REFERENCE_K, 1e5, x
        u_ct -= solution.int_energy_mass  # the sensible energy above 298.15 K
        assert float(ch.unburned.sensible_internal_energy_j_per_kg(t)) == pytest.approx(
            u_ct, rel=4e-3
        )
    assert 8314.462618 / ch.unburned.gas_constant_j_per_kgk == pytest.approx(
        solution.mean_molecular_weight, rel=1e-4
    )
