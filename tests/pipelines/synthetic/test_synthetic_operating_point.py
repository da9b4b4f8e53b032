"""Synthetic bench, engine-level models: the dry exhaust by atom balance against the textbook
CO2_max at stoichiometry and the O2 left at lambda = 2."""

from __future__ import annotations

import pytest

from pipelines.core.fuels import DIESEL
from pipelines.synthetic.operating_point import dry_exhaust_composition


def test_dry_exhaust_at_stoichiometry_is_the_textbook_co2_max() -> None:
    """CH_a burnt with exactly stoichiometric dry air: O2 = 0 and CO2_max = 1 / (1 + (a/4 + 1)
    x 0.7905/0.2095) (dry); here with the AFR of pipelines.core.fuels (independent atom balance)."""
    import dataclasses

    from pipelines.core.fuels import M_C_G_PER_MOL, M_H_G_PER_MOL, stoichiometric_afr

    # pure CH_1.8 (40 CFR 1065's w_C = 0.869 is that rounded)
    w_c = M_C_G_PER_MOL / (M_C_G_PER_MOL + DIESEL.h_to_c * M_H_G_PER_MOL)
    fuel = dataclasses.replace(DIESEL, carbon_mass_fraction=w_c, hydrogen_mass_fraction=1.0 - w_c)
    fuel_g = 1.0
    air_g = float(stoichiometric_afr(DIESEL.h_to_c)) * fuel_g
    ex = dry_exhaust_composition(air_g, fuel_g, fuel, 0.0, 0.0, 0.0)
    assert ex["o2_pct"] == pytest.approx(0.0, abs=1e-9)
    co2_max = 100.0 / (1.0 + (1.0 + DIESEL.h_to_c / 4.0) * 0.7905 / 0.2095)
    assert ex["co2_pct"] == pytest.approx(co2_max, rel=1e-9)
    assert co2_max == pytest.approx(15.45, abs=0.02)  # textbook CO2_max of diesel, dry
    # lean: lambda = 2 leaves half the O2: O2 close to 21/2 % diluted by the products
    ex2 = dry_exhaust_composition(2 * air_g, fuel_g, fuel, 0.0, 0.0, 0.0)
    assert float(ex2["o2_pct"]) == pytest.approx(
        100 * 0.5 * 0.2095 * 2 * air_g / 28.9647 / ex2["dry_mol_per_s"], rel=1e-9
    )
