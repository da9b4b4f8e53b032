"""Emissions: lambda three ways, exhaust flow, brake-specific emissions, carbon balance and
cycle weighting.

The exhaust compositions here are computed by hand from the combustion equation of CH_a at a
chosen lambda (with CO and H2 in water-gas equilibrium K = 3.5, NO and unburnt fuel for the
incomplete case), so every lambda has a known answer; the exhaust flow is checked by mass and
atom conservation; g/kWh against 40 CFR 1065.650's worked example and the carbon/nitrogen
throughput of the generated exhaust; cycle weighting against a hand calculation.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import polars as pl
import pytest

from pipelines.core.errors import BenchDataError
from pipelines.core.fuels import DIESEL, FuelProperties, blend_properties, fuel_properties
from pipelines.core.fuels import stoichiometric_afr as afr_of
from pipelines.exhaust.cycle_weighting import cycle_weighted_emissions
from pipelines.exhaust.emissions import (
    M_CO2_G_PER_MOL,
    M_NO2_G_PER_MOL,
    brake_specific_emission_g_per_kwh,
    carbon_balance_ratio,
    check_carbon_balance,
    check_lambda_agreement,
    dry_to_wet,
    emission_mass_rate_g_per_s,
    exhaust_flow_from_air,
    fuel_atom_flows_mol_per_s,
    lambda_brettschneider,
    lambda_from_flows,
    lambda_from_o2,
    lambda_from_o2_balance,
    lambda_spread_pct,
    measurement_emissions,
    steady_window_stats,
)
from pipelines.exhaust.fuel_flow import brake_power_kw

INERT_PER_O2 = 0.7905 / 0.2095  # N2 + Ar per O2 in dry air (20.95 % O2 by volume)


def exhaust_per_mol_c(a: float, lam: float, co: float = 0.0, hc: float = 0.0, no: float = 0.0):
    """Products per mole of fuel carbon of CH_a burnt at lambda: returns (dry fractions in the
    analyzer's units, dry moles, water moles). ``co``/``hc`` = fraction of the carbon left as
    CO / unburnt fuel (C1), ``no`` = mol NO per mol C; H2 from the water-gas equilibrium."""
    o2_supplied = lam * (1.0 + a / 4.0)
    co2 = 1.0 - co - hc
    h_burnt = a * (1.0 - hc)
    h2o = h_burnt / 2.0 * 3.5 * co2 / (3.5 * co2 + co)
    h2 = h_burnt / 2.0 - h2o
    o2_left = (2.0 * o2_supplied - 2.0 * co2 - co - h2o - no) / 2.0
    inert = o2_supplied * INERT_PER_O2 - no / 2.0
    dry = co2 + co + h2 + no + o2_left + inert + hc
    fractions = {
        "co2_pct": 100 * co2 / dry,
        "o2_pct": 100 * o2_left / dry,
        "co_ppm": 1e6 * co / dry,
        "hc_ppm": 1e6 * hc / dry,
        "nox_ppm": 1e6 * no / dry,
    }
    return fractions, dry, h2o


def _brett(f: dict[str, float], a: float, o_to_c: float = 0.0) -> float:
    return float(
        lambda_brettschneider(
            f["co2_pct"], f["o2_pct"], f["co_ppm"], f["hc_ppm"], f["nox_ppm"], a, o_to_c
        )
    )


@pytest.mark.parametrize("lam", [1.0, 1.4, 2.0, 3.5])
@pytest.mark.parametrize("a", [0.0, 1.8, 2.566])
def test_complete_combustion_three_lambdas(a: float, lam: float) -> None:
    f, _, _ = exhaust_per_mol_c(a, lam)
    assert _brett(f, a) == pytest.approx(lam, rel=1e-12)
    fuel_g = 12.0107 + a * 1.00794  # per mol C
    air_g = lam * (1 + a / 4) / 0.2095 * 28.9647
    assert float(lambda_from_flows(air_g, fuel_g, float(afr_of(a)))) == pytest.approx(lam, 1e-12)
    lam_o2 = float(lambda_from_o2(f["o2_pct"]))
    if a == 0.0 or lam == 1.0:  # exact at stoichiometry (no O2 left); for carbon exact with
        # 20.95 instead of 21: 21/(21 - O2) is then < 1 % low up to lambda 3.5
        assert lam_o2 == pytest.approx(lam, rel=1e-2)
        assert float(20.95 / (20.95 - f["o2_pct"])) == pytest.approx(lam, rel=1e-12)
    else:  # dry analysis of a hydrocarbon: the O2 formula overstates lambda, by < 8 %
        assert lam < lam_o2 < 1.08 * lam
    # the dry-balance form of the O2 lambda is exact for complete combustion
    assert float(lambda_from_o2_balance(f["o2_pct"], a)) == pytest.approx(lam, rel=1e-12)


def test_stoichiometric_diesel_by_hand() -> None:
    # C1H1.8 at lambda = 1: dry products 1 CO2 + 1.45 * 3.7733 inerts -> CO2 15.45 %, O2 0
    f, _, _ = exhaust_per_mol_c(1.8, 1.0)
    assert f["co2_pct"] == pytest.approx(100 / (1 + 1.45 * INERT_PER_O2), rel=1e-12)
    assert f["co2_pct"] == pytest.approx(15.45, abs=0.01)
    assert _brett(f, 1.8) == pytest.approx(1.0, rel=1e-12)


def test_brettschneider_with_co_h2_no_and_unburnt_fuel() -> None:
    # CO, H2 in water-gas equilibrium, NO and unburnt fuel: the formula is exact for these
    for a, lam in [(1.8, 1.9), (2.2, 1.3), (2.566, 2.5)]:
        f, _, _ = exhaust_per_mol_c(a, lam, co=0.004, hc=0.002, no=0.003)
        assert _brett(f, a) == pytest.approx(lam, rel=1e-10)
        # ignoring CO, HC and NO biases it
        assert float(lambda_brettschneider(f["co2_pct"], f["o2_pct"], 0, 0, 0, a)) != (
            pytest.approx(lam, rel=1e-4)
        )


def test_brettschneider_oxygenated_fuel() -> None:
    # complete combustion of CH3O0.5 (ethanol) at lambda 1.7, done by hand
    a, b, lam = 3.0, 0.5, 1.7
    need = 1 + a / 4 - b / 2
    o2_left = (lam - 1) * need
    dry = 1.0 + o2_left + lam * need * INERT_PER_O2
    lam_b = float(lambda_brettschneider(100 / dry, 100 * o2_left / dry, 0, 0, 0, a, b))
    assert lam_b == pytest.approx(lam, rel=1e-12)


def test_lambda_spread() -> None:
    assert lambda_spread_pct([2.0], [2.1], [np.nan])[0] == pytest.approx(100 * 0.1 / 2.05)


def test_exhaust_flow_conserves_mass_and_atoms() -> None:
    fuel = fuel_properties("LPG")
    fuel_g, air_g, humidity = 0.3, 12.0, 0.01
    exh = exhaust_flow_from_air(air_g, fuel_g, fuel, humidity)
    n_c, n_h, _ = fuel_atom_flows_mol_per_s(fuel_g, fuel)
    n_air = air_g / 28.9647
    n_o2_left = 0.2095 * n_air - n_c * (1 + fuel.h_to_c / 4)
    species = {  # mol/s, molar mass g/mol
        "CO2": (n_c, 44.0095),
        "H2O": (n_h / 2 + humidity * n_air, 18.01528),
        "O2": (n_o2_left, 31.9988),
        "inert": (0.7905 * n_air, (28.9647 - 0.2095 * 31.9988) / 0.7905),
    }
    moles = sum(n for n, _ in species.values())
    mass = sum(n * m for n, m in species.values())
    assert exh.wet_mol_per_s == pytest.approx(moles, rel=1e-12)
    assert exh.dry_mol_per_s == pytest.approx(moles - species["H2O"][0], rel=1e-12)
    # mass out = air + water vapour + fuel (hydrogen atomic mass consistent to 1e-5)
    assert mass == pytest.approx(air_g + humidity * n_air * 18.01528 + fuel_g, rel=1e-5)
    assert exh.x_h2o == pytest.approx(species["H2O"][0] / moles, rel=1e-12)


def test_dry_to_wet_matches_the_wet_composition() -> None:
    f, dry, h2o = exhaust_per_mol_c(1.8, 2.0)
    x_co2_wet = (f["co2_pct"] / 100 * dry) / (dry + h2o)
    assert float(dry_to_wet(f["co2_pct"] / 100, h2o / (dry + h2o))) == pytest.approx(x_co2_wet)


def test_cfr_1065_650_worked_example() -> None:
    # 40 CFR 1065.650(a): 64.975 g NOx over 25.783 kWh = 2.520 g/kWh
    e = float(brake_specific_emission_g_per_kwh(64.975, 25.783))
    assert round(e, 3) == 2.520
    # the same test interval as a steady mode: mass rate over power gives the same figure
    duration_s = 1200.0
    rate_g_per_s = 64.975 / duration_s
    power_kw = 25.783 / (duration_s / 3600.0)
    assert rate_g_per_s * 3600 / power_kw == pytest.approx(e, rel=1e-12)
    # and the mass rate of NOx from its wet concentration: M x n
    assert float(emission_mass_rate_g_per_s(1e-4, 10.0, M_NO2_G_PER_MOL)) == pytest.approx(
        46.0055e-3
    )


def _blend_consistent(m_d: float, m_g: float) -> FuelProperties:
    """Diesel with its atom-balance AFR (14.50, not Table 6's 14.6) so that all three lambdas
    are the same quantity in the round trip."""
    diesel = dataclasses.replace(DIESEL, afr_stoich=float(afr_of(DIESEL.h_to_c)))
    return blend_properties(m_d, m_g, diesel, fuel_properties("LPG")), diesel


def _log(f: dict[str, float], air_g_per_s: float | None, n: int = 120, seed: int = 0):
    rng = np.random.default_rng(seed)
    cols: dict[str, np.ndarray] = {"time_s": np.arange(n, dtype=float)}
    for k, v in f.items():
        noise = rng.normal(0.0, 0.01 * v + 1e-9, n)
        cols[k] = v + noise - noise.mean()  # the mean is exact
    if air_g_per_s is not None:
        cols["air_g_per_s"] = np.full(n, air_g_per_s)
    return pl.DataFrame(cols)


@pytest.mark.parametrize("air_logged", [True, False])
def test_measurement_emissions_round_trip(air_logged: bool) -> None:
    m_d, m_g, lam = 0.40, 0.08, 2.1
    speed, torque = 1690.0, 71.0
    blend, diesel = _blend_consistent(m_d, m_g)
    f, dry_per_c, _ = exhaust_per_mol_c(blend.h_to_c, lam, co=0.002, hc=0.0005, no=0.0015)
    n_c = (m_d + m_g) * blend.carbon_mass_fraction / 12.0107
    air_g = lam * blend.afr_stoich * (m_d + m_g)
    log = _log(f, air_g if air_logged else None)
    row = measurement_emissions(
        log, m_d, m_g, speed, torque, diesel, fuel_properties("LPG"), path="p5/emissions.csv"
    )
    assert row["lambda_brettschneider"] == pytest.approx(lam, rel=1e-9)
    assert row["exhaust_flow_method"] == ("air-flow" if air_logged else "brettschneider-lambda")
    if air_logged:
        # lambda_flow is on the blend's atom-balance AFR; the test's air on the mass-weighted
        # atom-balance AFRs of the components, equal to 3e-6 (diesel's w_C 0.869 is CH1.80's 0.8688)
        assert row["lambda_flow"] == pytest.approx(lam, rel=1e-5)
        assert row["lambda_spread_pct"] < 2.0
    assert row["carbon_balance_ratio"] == pytest.approx(1.0, abs=2e-3)
    power = float(brake_power_kw(torque, speed))
    co2_g_per_h = (1 - 0.002 - 0.0005) * n_c * M_CO2_G_PER_MOL * 3600
    nox_g_per_h = 0.0015 * n_c * M_NO2_G_PER_MOL * 3600
    co_g_per_h = 0.002 * n_c * 28.0101 * 3600
    assert row["co2_g_per_kwh"] == pytest.approx(co2_g_per_h / power, rel=2e-3)
    assert row["nox_g_per_kwh"] == pytest.approx(nox_g_per_h / power, rel=2e-3)
    assert row["co_g_per_kwh"] == pytest.approx(co_g_per_h / power, rel=2e-3)
    assert row["nox_ppm"] == pytest.approx(f["nox_ppm"], rel=1e-9)
    assert row["nox_ppm_std"] == pytest.approx(0.01 * f["nox_ppm"], rel=0.2)
    assert row["n_samples"] == 120
    assert dry_per_c > 0


@pytest.mark.parametrize("air_logged", [True, False])
def test_wet_analyzer_basis_round_trip(air_logged: bool) -> None:
    m_d, m_g, lam = 0.40, 0.08, 1.6
    blend, diesel = _blend_consistent(m_d, m_g)
    f, dry, h2o = exhaust_per_mol_c(blend.h_to_c, lam, co=0.002, hc=0.0005, no=0.0015)
    wet = {k: v * dry / (dry + h2o) for k, v in f.items()}  # what a hot, wet analyzer reads
    air_g = lam * blend.afr_stoich * (m_d + m_g)
    row = measurement_emissions(
        _log(wet, air_g if air_logged else None), m_d, m_g, 1690.0, 71.0, diesel,
        fuel_properties("LPG"), analyzer_basis="wet",
    )  # fmt: skip
    dry_row = measurement_emissions(
        _log(f, air_g if air_logged else None), m_d, m_g, 1690.0, 71.0, diesel,
        fuel_properties("LPG"),
    )  # fmt: skip
    # CO, H2 and HC hydrogen not in the water: the balance's water is ~0.2 % off the truth
    assert row["lambda_brettschneider"] == pytest.approx(lam, rel=1e-9)
    assert row["nox_ppm"] == pytest.approx(f["nox_ppm"], rel=2e-3)  # reported dry
    assert row["x_h2o_exhaust"] == pytest.approx(h2o / (dry + h2o), rel=2e-2)
    for key in ("nox_g_per_kwh", "co_g_per_kwh", "co2_g_per_kwh", "carbon_balance_ratio"):
        assert row[key] == pytest.approx(dry_row[key], rel=3e-3), key
    assert row["analyzer_basis"] == "wet" and dry_row["analyzer_basis"] == "dry"
    with pytest.raises(ValueError):
        measurement_emissions(
            _log(f, None), m_d, m_g, 1690.0, 71.0, diesel, None, analyzer_basis="moist"
        )


def test_carbon_balance_exposes_an_analyzer_span_error() -> None:
    m_d, m_g, lam = 0.40, 0.08, 2.1
    blend, diesel = _blend_consistent(m_d, m_g)
    f, _, _ = exhaust_per_mol_c(blend.h_to_c, lam)
    f["co2_pct"] *= 1.05  # CO2 analyzer reads 5 % high
    air_g = lam * blend.afr_stoich * (m_d + m_g)
    row = measurement_emissions(
        _log(f, air_g), m_d, m_g, 1690.0, 71.0, diesel, fuel_properties("LPG")
    )
    assert row["carbon_balance_ratio"] == pytest.approx(1.05, abs=3e-3)
    # the direct function agrees with a hand count
    assert carbon_balance_ratio(1.0, 10.0, 9.0, 1000.0, 500.0) == pytest.approx(0.915)


def test_steady_window_stats_and_bad_log() -> None:
    rng = np.random.default_rng(5)
    log = pl.DataFrame(
        {
            "time_s": np.arange(30.0),
            "nox_ppm": rng.normal(400, 5, 30),
            "co_ppm": rng.normal(200, 3, 30),
            "co2_pct": rng.normal(6, 0.05, 30),
            "o2_pct": rng.normal(12, 0.05, 30),
        }
    )
    stats = steady_window_stats(log, settle_s=10.0)
    tail = log["nox_ppm"].to_numpy()[10:]
    assert stats["nox_ppm"] == pytest.approx(tail.mean())
    assert stats["nox_ppm_std"] == pytest.approx(tail.std(ddof=1))
    assert stats["n_samples"] == 20 and stats["window_s"] == 19.0
    ramp = log.with_columns(nox_ppm=400.0 + 40.0 * pl.col("time_s") / 29.0)  # +10 % over 29 s
    assert steady_window_stats(ramp)["nox_ppm_drift_pct"] == pytest.approx(100 * 40 / 420)
    assert abs(stats["co2_pct_drift_pct"]) < 2.0  # noise only
    assert "hc_ppm" not in stats
    with pytest.raises(BenchDataError) as err:
        steady_window_stats(log.drop("o2_pct"), "m/emissions.csv")
    assert err.value.rule == "missing-channel" and "o2_pct" in str(err.value)
    ambient = log.with_columns(co2_pct=pl.lit(0.04), o2_pct=pl.lit(20.95))  # probe in room air
    with pytest.raises(BenchDataError) as err:
        measurement_emissions(ambient, 0.5, 0.0, 1690, 71, DIESEL, None, path="m/emissions.csv")
    assert err.value.rule == "implausible-exhaust" and "m/emissions.csv" in str(err.value)


def test_cycle_weighting_by_hand() -> None:
    ops = pl.DataFrame({"op": ["p1", "p2", "p3"], "share_pct": [50.0, 30.0, 20.0]})
    em = pl.DataFrame(
        {
            "campaign": ["c"] * 5,
            "fuel": ["DF100", "DF100", "DF100", "DF80", "DF80"],
            "op": ["p1", "p2", "p2", "p1", "p3"],
            "power_kw": [3.0, 8.0, 8.0, 3.0, 20.0],
            "nox_g_per_h": [30.0, 100.0, 120.0, 24.0, 300.0],
            "co_g_per_h": [6.0, 8.0, 8.0, 9.0, 20.0],
            "co2_g_per_h": [3000.0, 7000.0, 7000.0, 3100.0, 15000.0],
            "fuel_g_per_s": [0.3, 0.6, 0.6, 0.31, 1.3],
        }
    )
    motored = em.head(1).with_columns(fuel=pl.lit(None, pl.String), power_kw=pl.lit(0.0))
    out = cycle_weighted_emissions(pl.concat([em, motored]), ops)
    assert out.height == 2 and "hc_g_per_kwh" not in out.columns
    df100 = out.filter(pl.col("fuel") == "DF100").row(0, named=True)
    # DF100: p1 (w .5) and p2 (w .3, repeats averaged: NOx 110 g/h)
    assert df100["nox_g_per_kwh"] == pytest.approx((0.5 * 30 + 0.3 * 110) / (0.5 * 3 + 0.3 * 8))
    assert df100["bsfc_g_per_kwh"] == pytest.approx(
        (0.5 * 0.3 + 0.3 * 0.6) * 3600 / (0.5 * 3 + 0.3 * 8)
    )
    assert df100["cycle_share_covered_pct"] == pytest.approx(80.0)
    assert df100["ops_measured"] == "p1,p2" and df100["n_ops_in_cycle"] == 3
    df80 = out.filter(pl.col("fuel") == "DF80").row(0, named=True)
    assert df80["co_g_per_kwh"] == pytest.approx((0.5 * 9 + 0.2 * 20) / (0.5 * 3 + 0.2 * 20))
    assert df80["cycle_share_covered_pct"] == pytest.approx(70.0)
    with pytest.raises(KeyError):
        cycle_weighted_emissions(em, ops.rename({"share_pct": "weight"}))


def test_o2_balance_lambda_with_oxygenate() -> None:
    a, b, lam = 3.0, 0.5, 1.7
    need = 1 + a / 4 - b / 2
    o2_left = (lam - 1) * need
    dry = 1.0 + o2_left + lam * need * INERT_PER_O2
    assert float(lambda_from_o2_balance(100 * o2_left / dry, a, b)) == pytest.approx(lam, 1e-12)


def test_asset_checks_pass_and_fail() -> None:
    em = pl.DataFrame(
        {
            "measurement": ["a", "b", "c"],
            "lambda_o2_balance": [2.10, 2.10, 2.10],
            "lambda_brettschneider": [2.02, 2.02, 1.80],
            "lambda_flow": [2.00, float("nan"), 2.00],
            "carbon_balance_ratio": [1.01, 0.90, 1.049],
            "exhaust_flow_method": ["air-flow", "brettschneider-lambda", "air-flow"],
        }
    )
    lam = check_lambda_agreement(em)
    assert lam["lambda_spread_pct"].to_list() == pytest.approx(
        [100 * 0.10 / (6.12 / 3), 100 * 0.08 / 2.06, 100 * 0.30 / (5.9 / 3)]
    )  # NaN (no air flow logged) is left out
    assert lam["passed"].to_list() == [True, True, False]
    assert check_carbon_balance(em)["passed"].to_list() == [True, False, True]
    # at idle's lambda of about 9 the O2 term doubles (d lambda / lambda = lambda dO2 / 20.95):
    # a 7 % spread passes there (band 5 % x 8.8 / 4.4 = 10 %), not at light load's lambda 4.4
    lean = pl.DataFrame(
        {
            "measurement": ["idle", "p1"],
            "lambda_o2_balance": [9.1, 4.55],
            "lambda_brettschneider": [8.48, 4.24],
            "lambda_flow": [8.8, 4.4],
        }
    )
    assert check_lambda_agreement(lean)["passed"].to_list() == [True, False]


def test_fired_measurement_rows_from_logs() -> None:
    from pipelines.exhaust.emissions import fired_measurement_rows

    m_d, m_g, lam = 0.40, 0.08, 2.1
    lpg = fuel_properties("LPG")
    blend = blend_properties(m_d, m_g, DIESEL, lpg)
    f, _, _ = exhaust_per_mol_c(blend.h_to_c, lam, co=0.002, hc=0.0005, no=0.0015)
    t = np.arange(91.0)
    scales = pl.DataFrame({"time_s": t, "diesel_g": 4000 - m_d * t, "gas_g": 7000 - m_g * t})
    # true air by the atom balance, the pipeline's one AFR basis; on Table 6's diesel AFR 14.6
    # (0.7 % above the atom balance of CH1.80) the sensitivity column reads ~0.5 % low here
    air_g = lam * float(afr_of(blend.h_to_c)) * (m_d + m_g)
    em_row, sr_row = fired_measurement_rows(
        _log(f, air_g, n=91),
        scales,
        speed_rpm=1690.0,
        torque_nm=50.0,  # 8.8 kW from 20.8 kW of fuel: 42 % (71 N m would be an implausible 60 %)
        diesel_energy_share=0.8,
        gas=fuel_properties("LPG", {"propane": 0.4, "butane": 0.6}),
        keys={"campaign": "c", "measurement": "p5_DF80", "op": "p5", "fuel": "DF80"},
    )
    assert list(em_row)[:4] == ["campaign", "measurement", "op", "fuel"]
    sr_hand = 100 * m_g * 45.99 / (m_d * 42.91 + m_g * 45.99)
    assert sr_row["sr_pct"] == pytest.approx(sr_hand, rel=1e-6)
    assert sr_row["sr_nominal_pct"] == pytest.approx(20.0)
    assert sr_row["diesel_g_per_s"] == pytest.approx(m_d, rel=1e-9)
    assert em_row["lambda_flow"] == pytest.approx(lam, rel=1e-9)
    assert em_row["blend_afr_stoich_atom_balance"] == pytest.approx(float(afr_of(blend.h_to_c)))
    assert em_row["lambda_flow_table6_afr"] == pytest.approx(
        lam * float(afr_of(blend.h_to_c)) / blend.afr_stoich
    )
    assert 0.990 < em_row["lambda_flow_table6_afr"] / lam < 0.999
    assert em_row["lambda_brettschneider"] == pytest.approx(lam, rel=1e-9)
    assert em_row["carbon_balance_ratio"] == pytest.approx(1.0, abs=2e-3)


# --- the synthetic bench's truth recovered (pipelines/synthetic/) ---------------------


@pytest.fixture(scope="module")
def synthetic_rows(tmp_path_factory: pytest.TempPathFactory):
    """All 7 paper OPs x 4 fuels from the synthetic bench (one cycle each: only the logs are
    analysed here), read back through the readers' contract and log readers."""
    import tomllib

    from pipelines.bench.contract import read_campaign, read_measurement
    from pipelines.bench.readers import read_emissions_log, read_fuel_scales_log
    from pipelines.exhaust.emissions import fired_measurement_rows
    from pipelines.synthetic.campaign import paper_operating_points, write_synthetic_campaign

    ops = paper_operating_points()
    camp_dir = write_synthetic_campaign(
        tmp_path_factory.mktemp("landing"), ops, n_cycles=1, pressure_format="ca_csv",
        motored=False, seed=11,
    )  # fmt: skip
    truth = tomllib.loads((camp_dir / "truth.toml").read_text())["measurements"]
    campaign = read_campaign(camp_dir)
    em_rows, sr_rows = [], []
    for mdir in sorted(p for p in camp_dir.iterdir() if (p / "measurement.toml").exists()):
        m = read_measurement(mdir, campaign)
        spec = campaign.fuels[m.fuel]
        em, sr = fired_measurement_rows(
            read_emissions_log(m.emissions_file),
            read_fuel_scales_log(m.fuel_scales_file),
            speed_rpm=m.speed_rpm,
            torque_nm=m.torque_nm,
            diesel_energy_share=spec.diesel_energy_share,
            gas=spec.gas_fuel,
            keys={"campaign": campaign.name, "measurement": m.name, "op": m.op, "fuel": m.fuel},
            emissions_path=m.emissions_file,
            scales_path=m.fuel_scales_file,
            strict_scales=True,
        )
        em_rows.append(em)
        sr_rows.append(sr)
    return pl.DataFrame(em_rows), pl.DataFrame(sr_rows), truth, ops


def test_synthetic_truth_fuel_flows_and_sr(synthetic_rows) -> None:
    _, sr, truth, _ = synthetic_rows
    assert sr.height == 28
    for row in sr.iter_rows(named=True):
        t = truth[row["measurement"]]
        for fuel in ("diesel", "gas"):
            se = row[f"{fuel}_se_g_per_s"]
            assert abs(row[f"{fuel}_g_per_s"] - t[f"{fuel}_g_per_s"]) <= 4 * se + 1e-12, row
        assert abs(row["sr_pct"] - t["sr_pct"]) <= 4 * row["sr_se_pct"] + 1e-9, row
        assert row["sr_nominal_pct"] == pytest.approx(t["sr_nominal_pct"])
        assert row["brake_efficiency_pct"] == pytest.approx(100 * t["brake_efficiency"], rel=5e-3)
    # the SE is the scale noise's: synthetic scale 0.02 g white noise, 0.01 g resolution, 1 Hz
    n = 91
    expected_se = np.hypot(0.02, 0.01 / np.sqrt(12)) / np.sqrt(n * (n * n - 1) / 12)
    assert sr["diesel_se_g_per_s"].median() == pytest.approx(expected_se, rel=0.25)


def test_synthetic_truth_lambda_and_exhaust(synthetic_rows) -> None:
    em, _, truth, _ = synthetic_rows
    for row in em.iter_rows(named=True):
        t = truth[row["measurement"]]
        assert row["lambda_flow"] == pytest.approx(t["lambda"], rel=0.01)
        # Brettschneider's lambda is against the atom-balance AFR (diesel 14.50, Table 6 14.6)
        assert row["lambda_brettschneider"] == pytest.approx(t["lambda"], rel=0.02)
        assert row["carbon_balance_ratio"] == pytest.approx(1.0, abs=0.02)
        nox_g_per_h = t["nox_ppm"] * 1e-6 * t["exhaust_dry_mol_per_s"] * M_NO2_G_PER_MOL * 3600
        assert row["nox_g_per_h"] == pytest.approx(nox_g_per_h, rel=0.03)
    checks = check_lambda_agreement(em)
    assert checks["passed"].all(), checks.filter(~pl.col("passed"))
    assert check_carbon_balance(em)["passed"].all()


def test_synthetic_trends_of_figs_11_to_14(synthetic_rows) -> None:
    from pipelines.report.findings import trend_by_op

    em, sr, _, ops = synthetic_rows
    nox = trend_by_op(em, "nox_ppm", "falls")
    co = trend_by_op(em, "co_ppm", "rises")
    assert nox.height == 7 and nox["monotonic"].all(), nox
    assert co.height == 7 and co["monotonic"].all(), co
    # cycle weighting over all 7 OPs covers the OPs' whole share; NOx g/kWh falls with LPG
    cw = cycle_weighted_emissions(
        em.join(sr.select("measurement", "fuel_g_per_s"), on="measurement"), ops
    )
    assert cw["cycle_share_covered_pct"].to_list() == pytest.approx([100.0] * 4)
    by_fuel = dict(zip(cw["fuel"], cw["nox_g_per_kwh"], strict=True))
    assert by_fuel["DF100"] > by_fuel["DF90"] > by_fuel["DF80"] > by_fuel["DF70"]


def test_every_rule_raised_is_listed() -> None:
    import re
    from pathlib import Path

    from pipelines.exhaust import emissions, fuel_flow, plausibility
    from pipelines.exhaust.rules import EMISSIONS_RULES

    raised: set[str] = set()
    for mod in (emissions, fuel_flow, plausibility):
        text = Path(mod.__file__).read_text()
        raised |= set(re.findall(r'(?:BenchDataError|_fail)\(\s*[\w.]+,\s*"([a-z-]+)"', text))
    listed = {rule for rule, _ in EMISSIONS_RULES}
    assert raised == listed and len(raised) == 11
