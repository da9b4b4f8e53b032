"""Isolation: scale logs that once escaped as ValueError ("fuel flows must be >= 0") or
ZeroDivisionError (carbon balance of no fuel) are refused with a rule naming fuel_scales.csv."""

from __future__ import annotations

import numpy as np
import polars as pl
import pytest

from pipelines.core.errors import BenchDataError
from pipelines.core.fuels import fuel_properties
from pipelines.exhaust.emissions import fired_measurement_rows

T = np.arange(91.0)
_NOISE = np.random.default_rng(3).normal(0.0, 1.0, T.size)  # a live analyzer (not flat)
LOG = pl.DataFrame(
    {
        "time_s": T,
        "nox_ppm": 400.0 + 4.0 * _NOISE,
        "co_ppm": 150.0 + 3.0 * _NOISE,
        "co2_pct": 5.0 + 0.03 * _NOISE,
        "o2_pct": 13.0 + 0.05 * _NOISE,
    }
)
DF80 = {
    "diesel_energy_share": 0.8,
    "gas": fuel_properties("LPG", {"propane": 0.4, "butane": 0.6}),
}
DF100 = {"diesel_energy_share": 1.0}


def _rows(diesel_g: np.ndarray, gas_g: np.ndarray, fuel: dict, **kw):
    scales = pl.DataFrame({"time_s": T, "diesel_g": diesel_g, "gas_g": gas_g})
    return fired_measurement_rows(
        LOG, scales, speed_rpm=1690.0, torque_nm=40.0, scales_path="m/fuel_scales.csv", **fuel, **kw
    )


def _refused(*args, **kw) -> BenchDataError:
    with pytest.raises(BenchDataError) as err:
        _rows(*args, **kw)
    assert err.value.path == "m/fuel_scales.csv"
    return err.value


FALLING_D, FALLING_G = 4000.0 - 0.4 * T, 7000.0 - 0.08 * T
RISING = 7000.0 + 0.08 * T
FROZEN_D, FROZEN_G = np.full(T.size, 4000.0), np.full(T.size, 7000.0)


def test_rising_gas_scale_is_not_consuming() -> None:
    err = _refused(FALLING_D, RISING, DF80)
    assert err.rule == "scale-not-consuming" and "gas_g rises" in str(err)


def test_rising_diesel_scale_is_not_consuming_for_df100_too() -> None:
    assert _refused(4000.0 + 0.4 * T, FROZEN_G, DF100).rule == "scale-not-consuming"


@pytest.mark.parametrize("fuel", [DF80, DF100], ids=["DF80", "DF100"])
def test_frozen_scales_are_not_consuming(fuel: dict) -> None:
    err = _refused(FROZEN_D, FROZEN_G, fuel)
    assert err.rule == "scale-not-consuming" and "do not fall" in str(err)


def test_a_refill_that_makes_the_scale_rise_is_a_refill() -> None:
    """A refill jump large enough to turn the fitted slope positive: the jump is the cause."""
    gas = FALLING_G.copy()
    gas[45:] += 20.0
    rng = np.random.default_rng(1)
    gas = gas + rng.normal(0.0, 0.01, T.size)
    assert _refused(FALLING_D, gas, DF80).rule == "scale-refill"


def test_consuming_scales_and_a_constant_df100_gas_scale_still_pass() -> None:
    em, sr = _rows(FALLING_D, FALLING_G, DF80)
    assert sr["gas_g_per_s"] == pytest.approx(0.08)
    em, sr = _rows(FALLING_D, FROZEN_G, DF100)
    assert sr["gas_g_per_s"] == 0.0 and np.isfinite(em["carbon_balance_ratio"])
    # DF100 with a rising gas scale: not scale-not-consuming (the gas scale of a diesel-only
    # point is not judged for consumption), but its SR from the scales (-25 %) is impossible and
    # the plausibility gate refuses it, naming the gas scale
    err = _refused(FALLING_D, RISING, DF100)
    assert err.rule == "sr-mismatch" and "gas scale" in str(err)
