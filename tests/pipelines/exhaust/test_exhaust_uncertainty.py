"""GUM uncertainty of the fuel flows, SR and g/kWh (pipelines.exhaust.uncertainty).

Against hand computations (the relative uncertainties of a product and quotient in quadrature,
the rectangular a / sqrt(3), Eq. 19's derivatives), against Monte Carlo per JCGM 101 (the
propagated u of SR and of the g/kWh of the project's own emissions analysis), and the scale
noise model of the synthetic bench by Monte Carlo (the SR finding of docs/method.md §9).
"""

from __future__ import annotations

import math

import numpy as np
import polars as pl
import pytest

from pipelines.core.accuracy import Accuracy, AnalyzerAccuracy, UncertaintySpec, uncertainty_spec
from pipelines.core.errors import BenchDataError
from pipelines.core.fuels import DIESEL, fuel_properties
from pipelines.core.gum import (
    difference_uncertainty,
    limit_to_standard,
    monte_carlo,
    propagate,
    weighted_sum_uncertainty,
)
from pipelines.exhaust.emissions import measurement_emissions
from pipelines.exhaust.fuel_flow import (
    fuel_flows_from_log,
    mass_flow_from_scale,
    substitution_ratio_pct,
)
from pipelines.exhaust.significance import insignificant_changes
from pipelines.exhaust.uncertainty import (
    flow_uncertainty,
    measurement_uncertainty_rows,
    readout_step,
    sr_sensitivities,
)

LHV_D, LHV_G = 42.91e6, 46.0e6


def test_propagation_of_a_product_and_quotient_by_hand() -> None:
    # y = a b / c: u_rel^2 = sum of the inputs' u_rel^2 (GUM 5.1.6)
    x = {"a": 2.0, "b": 5.0, "c": 4.0}
    u = {"a": 0.02, "b": 0.1, "c": 0.02}
    b = propagate(lambda v: v["a"] * v["b"] / v["c"], x, u)
    assert b.value == pytest.approx(2.5)
    assert b.u == pytest.approx(2.5 * math.sqrt(0.01**2 + 0.02**2 + 0.005**2), rel=1e-6)
    assert b.contributions["b"] == pytest.approx(2.5 * 0.02, rel=1e-6)


def test_rectangular_limit_and_the_larger_of_reading_and_full_scale() -> None:
    assert float(limit_to_standard(100.0, 2.0)) == pytest.approx(2.0 / math.sqrt(3.0))
    # 2 % of 100 ppm = 2 ppm < 1 % of 1000 ppm = 10 ppm
    assert Accuracy(2.0, 1.0, 1000.0).standard(100.0) == pytest.approx(10.0 / math.sqrt(3.0))


def test_sr_sensitivities_by_hand_and_against_monte_carlo() -> None:
    m_d, m_g, u_d, u_g = 0.40, 0.10, 0.004, 0.002
    c_d, c_g = sr_sensitivities(m_d, m_g, LHV_D, LHV_G)
    e_d, e_g = m_d * LHV_D, m_g * LHV_G
    assert c_g == pytest.approx(100.0 * e_d * LHV_G / (e_d + e_g) ** 2)
    assert c_d == pytest.approx(-100.0 * e_g * LHV_D / (e_d + e_g) ** 2)
    u_analytic = math.hypot(c_d * u_d, c_g * u_g)

    def sr(v):
        return float(substitution_ratio_pct(v["d"], v["g"], LHV_D, LHV_G))

    _, u_mc = monte_carlo(sr, {"d": m_d, "g": m_g}, {"d": u_d, "g": u_g}, n=5000, seed=3)
    assert u_mc == pytest.approx(u_analytic, rel=0.05)


def _scale_log(rng, flow, noise_g, n=121, start=4000.0, res=0.01):
    t = np.arange(n, dtype=np.float64)
    return t, np.round((start - flow * t + noise_g * rng.standard_normal(n)) / res) * res


def test_flow_noise_part_is_the_scatter_of_the_slope_over_many_logs() -> None:
    # the synthetic bench's scale model: 0.02 g white noise, 0.01 g readout, 1 Hz (writers.py)
    rng = np.random.default_rng(11)
    spec = UncertaintySpec(scale_calibration_pct=0.0)
    flows, noise = [], []
    for _ in range(300):
        t, m = _scale_log(rng, 0.3, 0.02)
        f = mass_flow_from_scale(t, m)
        flows.append(f.flow_g_per_s)
        noise.append(flow_uncertainty(f, t, m, spec).noise_g_per_s)
    assert np.std(flows, ddof=1) == pytest.approx(np.mean(noise), rel=0.2)


def test_resolution_floor_of_a_quantised_scale() -> None:
    # noise far below the readout: the residual scatter is the rounding, u_res = res/sqrt(12)/sqrt(S_tt)
    t = np.arange(121, dtype=np.float64)
    m = np.round((4000.0 - 0.3 * t) / 0.1) * 0.1
    assert readout_step(m) == pytest.approx(0.1)
    f = mass_flow_from_scale(t, m)
    u = flow_uncertainty(f, t, m, UncertaintySpec(scale_calibration_pct=0.0))
    s_tt = float(((t - t.mean()) ** 2).sum())
    assert u.noise_g_per_s >= 0.1 / math.sqrt(12.0) / math.sqrt(s_tt) * 0.999
    assert u.calibration_g_per_s == 0.0


def test_calibration_part_by_hand() -> None:
    rng = np.random.default_rng(2)
    t, m = _scale_log(rng, 0.5, 0.02)
    f = mass_flow_from_scale(t, m)
    u = flow_uncertainty(f, t, m, UncertaintySpec(scale_calibration_pct=0.5))
    assert u.calibration_g_per_s == pytest.approx(f.flow_g_per_s * 0.005 / math.sqrt(3.0))


def test_drift_adds_only_beyond_the_noise() -> None:
    rng = np.random.default_rng(5)
    t = np.arange(121, dtype=np.float64)
    steady = 4000.0 - 0.3 * t + 0.02 * rng.standard_normal(t.size)
    drifting = 4000.0 - (0.3 * t + 0.5e-3 * t**2) + 0.02 * rng.standard_normal(t.size)
    spec = UncertaintySpec(scale_calibration_pct=0.0)
    u_steady = flow_uncertainty(mass_flow_from_scale(t, steady), t, steady, spec)
    f = mass_flow_from_scale(t, drifting)
    u_drift = flow_uncertainty(f, t, drifting, spec)
    d = f.first_half_g_per_s - f.second_half_g_per_s
    assert u_steady.drift_g_per_s < 0.2 * u_steady.noise_g_per_s
    assert u_drift.drift_g_per_s == pytest.approx(abs(d) / (2 * math.sqrt(3.0)), rel=0.05)


def _fired_logs(rng, n=121):
    t = np.arange(n, dtype=np.float64)
    em = pl.DataFrame(
        {
            "time_s": t,
            "nox_ppm": 300.0 * (1 + 0.02 * rng.standard_normal(n)),
            "co_ppm": 200.0 * (1 + 0.03 * rng.standard_normal(n)),
            "co2_pct": 6.0 + 0.03 * rng.standard_normal(n),
            "o2_pct": 12.0 + 0.05 * rng.standard_normal(n),
            "hc_ppm": 80.0 * (1 + 0.04 * rng.standard_normal(n)),
        }
    )
    scales = pl.DataFrame(
        {
            "time_s": t,
            "diesel_g": 4000.0 - 0.5 * t + 0.02 * rng.standard_normal(n),
            "gas_g": 8000.0 - 0.1 * t + 0.02 * rng.standard_normal(n),
        }
    )
    return em, scales


def test_g_per_kwh_propagation_agrees_with_monte_carlo_of_the_analysis() -> None:
    """JCGM 101 against JCGM 100 on the project's emissions analysis itself: every input of
    the budget drawn from its Gaussian, the g/kWh scatter against the propagated u."""
    rng = np.random.default_rng(8)
    em, scales = _fired_logs(rng)
    spec = UncertaintySpec()
    sr_row = {"sr_pct": 20.0, "sr_nominal_pct": 20.0, "torque_nm": 80.0, "speed_rpm": 1800.0,
              "bsfc_g_per_kwh": 240.0}  # fmt: skip
    lpg = fuel_properties("LPG", {"propane": 0.4, "butane": 0.6})
    em_u, sr_u = measurement_uncertainty_rows(
        em, scales, sr_row, gas=fuel_properties("LPG", {"propane": 0.4, "butane": 0.6}), spec=spec
    )
    flows = fuel_flows_from_log(scales)
    x = {c: float(em[c].mean()) for c in ("nox_ppm", "co_ppm", "co2_pct", "o2_pct", "hc_ppm")}  # type: ignore[arg-type]
    x |= {"d": flows["diesel"].flow_g_per_s, "g": flows["gas"].flow_g_per_s, "T": 80.0, "n": 1800.0}
    u = {c: math.hypot(float(em[c].std()) / math.sqrt(em.height), spec.analyzer[c].standard(x[c]))  # type: ignore[arg-type]
         for c in ("nox_ppm", "co_ppm", "co2_pct", "o2_pct", "hc_ppm")}  # fmt: skip
    u |= {"d": sr_u["u_diesel_g_per_s"], "g": sr_u["u_gas_g_per_s"],
          "T": spec.torque.standard(80.0), "n": spec.speed.standard(1800.0)}  # fmt: skip

    def nox(v):
        log = pl.DataFrame(
            {"time_s": [0.0, 1.0], **{c: [v[c], v[c]] for c in u if c.endswith(("ppm", "pct"))}}
        )
        row = measurement_emissions(log, v["d"], v["g"], v["n"], v["T"], DIESEL, lpg)
        return float(row["nox_g_per_kwh"])

    _, u_mc = monte_carlo(nox, x, u, n=200, seed=1)
    # the MC standard deviation of 200 draws is itself uncertain by ~ 1/sqrt(2 n) = 5 %
    assert u_mc == pytest.approx(em_u["u_nox_g_per_kwh"], rel=0.2)
    assert em_u["u_nox_g_per_kwh_random"] < em_u["u_nox_g_per_kwh"]
    parts = [em_u[f"u_nox_g_per_kwh_{g}"] for g in ("analyzer", "exhaust_flow", "power")]
    assert math.sqrt(sum(p * p for p in parts)) == pytest.approx(em_u["u_nox_g_per_kwh"], rel=1e-6)


def test_weighted_sum_and_difference_by_hand() -> None:
    # random parts add in quadrature, systematic ones linearly (r = 1)
    assert weighted_sum_uncertainty([0.5, 0.5], [2.0, 2.0], [1.0, 3.0]) == pytest.approx(
        math.sqrt(0.25 * 4 + 0.25 * 4 + 2.0**2)
    )
    assert float(difference_uncertainty(0.3, 0.4, 10.0, 0.01)) == pytest.approx(
        math.sqrt(0.09 + 0.16 + 0.01)
    )


def test_campaign_keys_and_their_errors(tmp_path) -> None:
    assert uncertainty_spec({}) == UncertaintySpec()
    spec = uncertainty_spec(
        {
            "uncertainty": {
                "sr_setpoint_pct": 0.3,
                "tdc_deg": 0.05,
                "torque": {"pct_of_reading": 0.1, "source": "flange data sheet"},
                "analyzer": {
                    "nox_ppm": {
                        "pct_of_reading": 1.0,
                        "pct_of_full_scale": 0.5,
                        "full_scale": 2000.0,
                    }
                },
            }
        }
    )
    assert spec.sr_setpoint_pct == 0.3 and spec.tdc_deg == 0.05
    # a stated table keeps the default of the keys it leaves out: torque's 0.5 N m offset
    assert spec.torque == Accuracy(0.1, absolute=0.5)
    assert spec.analyzer["nox_ppm"] == AnalyzerAccuracy(1.0, 0.5, 2000.0)
    assert spec.analyzer["co_ppm"] == AnalyzerAccuracy(2.0)
    with pytest.raises(BenchDataError, match=r"unknown keys"):
        uncertainty_spec({"uncertainty": {"tdc": 0.1}}, tmp_path / "campaign.toml")
    with pytest.raises(BenchDataError, match="must be a number >= 0"):
        uncertainty_spec({"uncertainty": {"pegging_bar": -1.0}}, tmp_path / "campaign.toml")


def test_insignificant_changes_pass_when_there_is_nothing_to_compare() -> None:
    assert insignificant_changes(pl.DataFrame()).height == 0
    change = pl.DataFrame(
        {
            "op": ["p1"] * 4,
            "fuel": ["DF100", "DF80", "DF80", "DF80"],
            "metric": ["nox_g_per_kwh", "nox_g_per_kwh", "ca50_deg", "nox_ppm"],
            "change_abs": [0.0, -0.01, 1.0, 0.0],
            "u_change_abs": [0.0, 0.05, 0.1, 1.0],
            "change_significant": [False, False, True, False],
        }
    )
    inside = insignificant_changes(change)
    assert inside["metric"].to_list() == ["nox_g_per_kwh"] and inside["fuel"].to_list() == ["DF80"]
    assert insignificant_changes(change.clear()).height == 0


def test_significance_sentence_by_hand() -> None:
    from pipelines.exhaust.significance import significance_sentence

    change = pl.DataFrame(
        {
            "op": ["p1", "p1", "p1"],
            "fuel": ["DF100", "DF80", "DF80"],
            "metric": ["nox_g_per_kwh", "nox_g_per_kwh", "imep_net_bar"],
            "change_abs": [0.0, -1.0, -0.003],
            "u_change_abs": [0.0, 0.05, 0.004],
            "change_significant": [False, True, False],
        }
    )
    text = significance_sentence(change)
    assert text is not None and text.startswith("Of 2 changes") and "1 lie inside" in text
    assert "p1 DF80 imep_net_bar -0.003 (u 0.004)" in text
    assert significance_sentence(change.drop("change_significant")) is None


def test_cycle_weighted_uncertainty_by_hand() -> None:
    from pipelines.exhaust.uncertainty import cycle_weighted_uncertainty

    em = pl.DataFrame(
        {
            "campaign": ["c", "c"], "fuel": ["DF100", "DF100"], "op": ["p1", "p2"],
            "power_kw": [10.0, 30.0], "nox_g_per_kwh": [5.0, 7.0],
            "u_nox_g_per_kwh": [0.5, 0.5], "u_nox_g_per_kwh_random": [0.3, 0.4],
        }
    )  # fmt: skip
    ops = pl.DataFrame({"op": ["p1", "p2", "p3"], "share_pct": [50.0, 25.0, 25.0]})
    out = cycle_weighted_uncertainty(em, ops).row(0, named=True)
    a = np.array([0.5 * 10.0, 0.25 * 30.0]) / (0.5 * 10.0 + 0.25 * 30.0)  # 0.4, 0.6
    ua, ub = np.array([0.3, 0.4]), np.array([0.4, 0.3])
    expected = math.sqrt(float(np.sum((a * ua) ** 2)) + float(np.sum(a * ub)) ** 2)
    assert out["u_nox_g_per_kwh"] == pytest.approx(expected)
    assert out["u_nox_g_per_kwh_random"] == pytest.approx(math.sqrt(float(np.sum((a * ua) ** 2))))
