"""Fuel mass flow from scale logs, steadiness checks, Eq. 19, BSFC and brake efficiency.

Round trips: synthetic scale logs with a known flow and white noise (seeded) are analysed and
the flow recovered within its stated standard error; the standard error itself is checked
against the scatter of the estimates over many seeds. Eq. 19 and the brake figures against
hand calculations from flows chosen by hand.
"""

from __future__ import annotations

import numpy as np
import polars as pl
import pytest

from pipelines.core.errors import BenchDataError
from pipelines.exhaust.fuel_flow import (
    brake_power_kw,
    brake_thermal_efficiency_pct,
    bsfc_diesel_equivalent_g_per_kwh,
    bsfc_g_per_kwh,
    check_sr_within_tolerance,
    fuel_flow_row,
    fuel_flows_from_log,
    mass_flow_from_scale,
    raise_if_unsteady,
    substitution_ratio_pct,
    substitution_ratio_se_pct,
    substitution_ratio_table,
)

LHV_D, LHV_G = 42.91e6, 46.0e6


def _scale_log(rng, flow=0.5, noise_g=0.05, duration_s=120.0, rate_hz=10.0, start_g=4000.0):
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    return t, start_g - flow * t + rng.normal(0.0, noise_g, t.size)


def test_slope_recovered_within_three_standard_errors() -> None:
    rng = np.random.default_rng(20210713)
    t, m = _scale_log(rng)
    flow = mass_flow_from_scale(t, m)
    assert abs(flow.flow_g_per_s - 0.5) < 3 * flow.standard_error_g_per_s
    # OLS SE for white noise: sigma / sqrt(S_tt)
    expected_se = 0.05 / np.sqrt(np.sum((t - t.mean()) ** 2))
    assert flow.standard_error_g_per_s == pytest.approx(expected_se, rel=0.1)
    assert flow.residual_std_g == pytest.approx(0.05, rel=0.1)
    assert flow.steady and flow.n_samples == t.size


def test_standard_error_is_honest_over_many_seeds() -> None:
    rng = np.random.default_rng(7)
    results = [mass_flow_from_scale(*_scale_log(rng, noise_g=0.2)) for _ in range(300)]
    estimates = np.array([r.flow_g_per_s for r in results])
    mean_se = np.mean([r.standard_error_g_per_s for r in results])
    assert np.std(estimates, ddof=1) == pytest.approx(mean_se, rel=0.15)
    z = np.abs(estimates - 0.5) / np.array([r.standard_error_g_per_s for r in results])
    assert 0.90 < np.mean(z < 2.0) < 0.99  # ~95 % for a normal estimate
    # no false alarms from white noise at these thresholds
    assert not any(r.refill_detected or r.drift_detected for r in results)


def test_refill_jump_detected_and_raised() -> None:
    rng = np.random.default_rng(1)
    t, m = _scale_log(rng)
    m[t >= 60.0] += 250.0  # operator tops the tank up
    flow = mass_flow_from_scale(t, m)
    assert flow.refill_detected and not flow.steady
    assert flow.max_step_up_g == pytest.approx(250.0, abs=1.0)
    with pytest.raises(BenchDataError) as err:
        raise_if_unsteady(flow, "m1/fuel_scales.csv", "diesel_g")
    assert err.value.rule == "scale-refill" and "m1/fuel_scales.csv" in str(err.value)


def test_drift_between_halves_detected() -> None:
    rng = np.random.default_rng(2)
    t = np.arange(0.0, 120.0, 0.1)
    rate = np.where(t < 60.0, 0.5, 0.56)  # the OP moved: 12 % more fuel in the second half
    m = 4000.0 - np.concatenate([[0.0], np.cumsum(rate[:-1] * 0.1)]) + rng.normal(0, 0.05, t.size)
    flow = mass_flow_from_scale(t, m)
    assert flow.drift_detected and not flow.refill_detected
    assert flow.first_half_g_per_s == pytest.approx(0.5, rel=0.01)
    assert flow.second_half_g_per_s == pytest.approx(0.56, rel=0.01)
    with pytest.raises(BenchDataError) as err:
        raise_if_unsteady(flow, "fuel_scales.csv", "diesel_g")
    assert err.value.rule == "scale-drift"


def test_quantised_scale_and_constant_gas_channel() -> None:
    rng = np.random.default_rng(3)
    t, m = _scale_log(rng, noise_g=0.02)
    quantised = np.round(m, 1)  # a 0.1 g scale
    flow = mass_flow_from_scale(t, quantised)
    assert flow.steady
    assert abs(flow.flow_g_per_s - 0.5) < 3 * flow.standard_error_g_per_s
    frame = pl.DataFrame({"time_s": t, "diesel_g": m, "gas_g": np.full(t.size, 812.4)})
    flows = fuel_flows_from_log(frame, strict=True)
    assert flows["gas"].flow_g_per_s == 0.0 and flows["gas"].steady
    assert fuel_flows_from_log(frame.drop("gas_g"))["gas"].flow_g_per_s == 0.0
    with pytest.raises(BenchDataError) as err:
        fuel_flows_from_log(frame.drop("diesel_g"), "x/fuel_scales.csv")
    assert err.value.rule == "missing-channel"


def test_substitution_ratio_by_hand() -> None:
    # equal masses: SR = 46 / (42.91 + 46)
    assert float(substitution_ratio_pct(1.0, 1.0, LHV_D, LHV_G)) == pytest.approx(
        100 * 46 / 88.91, rel=1e-12
    )
    # gas chosen for exactly 20 % of the energy: E_G = 0.25 E_D
    m_d = 0.5
    m_g = 0.25 * m_d * 42.91 / 46.0
    assert float(substitution_ratio_pct(m_d, m_g, LHV_D, LHV_G)) == pytest.approx(20.0, 1e-12)
    assert float(substitution_ratio_pct(0.5, 0.0, LHV_D, LHV_G)) == 0.0


def test_substitution_ratio_se_by_monte_carlo() -> None:
    rng = np.random.default_rng(4)
    m_d, m_g, se_d, se_g = 0.45, 0.09, 0.004, 0.003
    samples = substitution_ratio_pct(
        rng.normal(m_d, se_d, 200_000), rng.normal(m_g, se_g, 200_000), LHV_D, LHV_G
    )
    se = float(substitution_ratio_se_pct(m_d, m_g, se_d, se_g, LHV_D, LHV_G))
    assert se == pytest.approx(np.std(samples), rel=0.03)


def test_brake_power_bsfc_efficiency_by_hand() -> None:
    power = float(brake_power_kw(71.0, 1690.0))  # OP p5 of the paper
    assert power == pytest.approx(71.0 * 1690.0 * 2 * np.pi / 60 / 1000, rel=1e-12)
    assert power == pytest.approx(12.5653, abs=1e-4)
    bsfc = float(bsfc_g_per_kwh(0.8, power))
    assert bsfc == pytest.approx(0.8 * 3600 / 12.56531, rel=1e-5)
    eta = float(brake_thermal_efficiency_pct(0.8, 0.0, LHV_D, LHV_G, power))
    # energy conservation: eta = 3.6e6 J/kWh / (BSFC [kg/kWh] * LHV)
    assert eta == pytest.approx(100 * 3.6e6 / (bsfc * 1e-3 * LHV_D), rel=1e-12)
    # dual fuel: diesel-equivalent BSFC carries the gas at its energy
    eq = float(bsfc_diesel_equivalent_g_per_kwh(0.6, 0.2, LHV_D, LHV_G, power))
    assert eq == pytest.approx((0.6 + 0.2 * 46 / 42.91) * 3600 / power, rel=1e-12)
    eta_df = float(brake_thermal_efficiency_pct(0.6, 0.2, LHV_D, LHV_G, power))
    assert eta_df == pytest.approx(100 * 3.6e6 / (eq * 1e-3 * LHV_D), rel=1e-12)
    assert np.isnan(bsfc_g_per_kwh(0.1, 0.0))


def test_substitution_ratio_table() -> None:
    m_g20 = 0.25 * 0.5 * 42.91 / 46.0
    flows = pl.DataFrame(
        {
            "campaign": ["c", "c"],
            "measurement": ["p5_DF100", "p5_DF80"],
            "op": ["p5", "p5"],
            "fuel": ["DF100", "DF80"],
            "speed_rpm": [1690.0, 1690.0],
            "torque_nm": [71.0, 71.0],
            "diesel_g_per_s": [0.6, 0.5],
            "gas_g_per_s": [0.0, m_g20],
            "diesel_se_g_per_s": [0.001, 0.001],
            "gas_se_g_per_s": [0.0, 0.001],
            "diesel_energy_share": [1.0, 0.8],
        }
    )
    table = substitution_ratio_table(flows, LHV_D, LHV_G)
    assert table["sr_pct"].to_list() == pytest.approx([0.0, 20.0], abs=1e-9)
    assert table["sr_nominal_pct"].to_list() == pytest.approx([0.0, 20.0])
    assert table["sr_error_pct"].to_list() == pytest.approx([0.0, 0.0], abs=1e-9)
    assert table["bsfc_g_per_kwh"][0] == pytest.approx(0.6 * 3600 / 12.56531, rel=1e-5)
    assert table["sr_se_pct"][1] > 0.0
    assert {"brake_efficiency_pct", "bsfc_diesel_eq_g_per_kwh", "power_kw"} <= set(table.columns)

    check = check_sr_within_tolerance(table.with_columns(sr_pct=pl.Series([0.0, 22.5])))
    assert check["passed"].to_list() == [True, False]
    assert check["sr_error_pct"][1] == pytest.approx(2.5)


def test_fuel_flow_row() -> None:
    rng = np.random.default_rng(9)
    t, m = _scale_log(rng)
    frame = pl.DataFrame({"time_s": t, "diesel_g": m, "gas_g": 900.0 - 0.1 * t})
    row = fuel_flow_row(fuel_flows_from_log(frame))
    assert row["gas_g_per_s"] == pytest.approx(0.1, rel=1e-9)
    assert row["diesel_g_per_s"] == pytest.approx(0.5, abs=3 * row["diesel_se_g_per_s"])
    assert row["diesel_steady"] and row["gas_steady"]
    assert row["scale_window_s"] == pytest.approx(t[-1])


def test_standard_error_stays_honest_for_correlated_scale_noise() -> None:
    rng = np.random.default_rng(11)
    rho, n_logs = 0.8, 150
    t = np.arange(0.0, 60.0, 0.1)
    # AR(1) noise (slow vibration of the scale), marginal std 0.05 g
    innov = rng.normal(0.0, 0.05 * np.sqrt(1 - rho**2), (n_logs, t.size))
    noise = np.empty_like(innov)
    noise[:, 0] = innov[:, 0] / np.sqrt(1 - rho**2)  # start in the stationary state
    for k in range(1, t.size):  # e_k = rho e_(k-1) + innovation, all logs at once
        noise[:, k] = rho * noise[:, k - 1] + innov[:, k]
    results = [mass_flow_from_scale(t, 4000.0 - 0.5 * t + e) for e in noise]
    scatter = np.std([r.flow_g_per_s for r in results], ddof=1)
    honest = np.mean([r.standard_error_g_per_s for r in results])
    ols = np.mean([r.ols_standard_error_g_per_s for r in results])
    assert ols < 0.5 * scatter  # the plain OLS error would claim 3x the real precision
    assert honest == pytest.approx(scatter, rel=0.25)
    assert np.mean([r.residual_lag1_autocorrelation for r in results]) == pytest.approx(
        rho, abs=0.05
    )
    assert np.mean([r.drift_detected for r in results]) < 0.02  # no drift alarm from the noise
