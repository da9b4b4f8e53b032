"""NOx intake-humidity correction (docs/method.md §7.5): NOx formation falls with the water in
the intake air, so a NOx figure is put on a common humidity basis before fuels or days are
compared.

40 CFR 1065.670(a), compression-ignition engines:

    x_NOx,cor = x_NOx,uncor (9.953 x_H2O + 0.832)

x_H2O [mol/mol] the amount of water in the intake air (per mole of moist air). The factor is 1 at
x_H2O = 0.01688, i.e. the 10.71 g water per kg dry air that is also the reference of ISO 8178-1's
diesel k_h,D = 1 / (1 - 0.0182 (H_a - 10.71)) (H_a in g/kg dry air), which the tests use as the
independent check.

Applied only when the intake humidity is logged (``emissions.csv`` column
``intake_h2o_mol_per_mol``) or given (``campaign.toml [ambient] intake_h2o_mol_per_mol``); without
it nothing is corrected and the row says so (docs/bench_data.md).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

INTAKE_H2O_MAX_MOL_PER_MOL = 0.08
"""Ceiling of intake water: saturated air at 40 °C and 1 bar holds 7.4 kPa / 101.3 kPa = 0.073
mol/mol (Magnus / 40 CFR 1065.645 vapour pressure); a relative humidity in % or a g/kg figure
logged in this column reads far above it."""
NOX_HUMIDITY_CORRECTION = "40 CFR 1065.670(a) (compression ignition)"
NO_HUMIDITY = "none: no intake humidity logged or given"
M_H2O_G_PER_MOL = 18.01528
M_DRY_AIR_G_PER_MOL = 28.9647


def nox_humidity_correction_factor(x_h2o_intake_mol_per_mol: npt.ArrayLike) -> np.ndarray:
    """k = 9.953 x_H2O + 0.832 (40 CFR 1065.670(a)); x_H2O mol water per mol moist intake air."""
    return 9.953 * np.asarray(x_h2o_intake_mol_per_mol, dtype=np.float64) + 0.832


def h2o_mol_per_mol_from_g_per_kg_dry_air(humidity_g_per_kg: npt.ArrayLike) -> np.ndarray:
    """Mole fraction of water in moist air from the absolute humidity H [g water/kg dry air]:
    x = h / (1 + h), h = H/1000 * M_air / M_H2O (mol water per mol dry air)."""
    h = np.asarray(humidity_g_per_kg, dtype=np.float64) / 1000.0
    h = h * M_DRY_AIR_G_PER_MOL / M_H2O_G_PER_MOL
    return h / (1.0 + h)
