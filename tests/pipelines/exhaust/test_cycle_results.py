"""g/km over a cycle of known distance (pipelines/exhaust/cycle_results.py) and the cycle
weighting's coverage columns and work-share weighting (pipelines/exhaust/cycle_weighting.py)."""

import polars as pl
import pytest

from pipelines.exhaust.cycle_results import (
    LPG_DENSITY_KG_PER_L,
    cycle_results_by_fuel,
)
from pipelines.exhaust.cycle_weighting import cycle_weighted_emissions


def _measurements(rate: float = 1.0) -> pl.DataFrame:
    """Two OPs whose NOx and fuel follow exact lines in power (the truth the estimate must
    recover): NOx 10 + 4 P g/h, diesel 0.05 + 0.06 P g/s; a repeat of p1 averages to the line."""
    p = [2.0, 2.0, 6.0]
    return pl.DataFrame(
        {
            "campaign": ["c"] * 3,
            "fuel": ["DF80"] * 3,
            "op": ["p1", "p1", "p2"],
            "speed_rpm": [1500.0] * 3,
            "power_kw": p,
            "nox_g_per_h": [10 + 4 * p[0] - 1.0, 10 + 4 * p[1] + 1.0, 10 + 4 * p[2]],
            "co2_g_per_h": [rate * 3600 * (0.1 + 0.2 * x) for x in p],
            "diesel_g_per_s": [0.05 + 0.06 * x for x in p],
            "gas_g_per_s": [0.02] * 3,
        }
    )


def _as_co(m: pl.DataFrame) -> pl.DataFrame:
    """The toy's NOx rates as CO, for the linear estimate's figures by hand: NOx is estimated
    in log space (pipelines/core/cycle_estimate.py)."""
    return m.rename({c: c.replace("nox", "co") for c in m.columns if "nox" in c})


def _seconds() -> pl.DataFrame:
    """A 20 s cycle of 250 m: 5 s at p1, 3 s at p2, 4 s outside with 10 kW, 8 s of overrun
    (fuel cut-off: nothing)."""
    op = ["p1"] * 5 + ["p2"] * 3 + [None] * 4 + [None] * 8
    power = [2.0] * 5 + [6.0] * 3 + [10.0] * 4 + [0.0] * 8
    mode = ["powered"] * 12 + ["overrun"] * 8
    return pl.DataFrame(
        {"op": op, "mode": mode, "engine_speed_rpm": [1500.0] * 20, "positive_power_kw": power}
    )


def test_g_per_km_on_a_cycle_of_known_distance() -> None:
    """The linear estimate (CO; NOx is estimated in log space: test_cycle_every_second.py)."""
    out = cycle_results_by_fuel(_as_co(_measurements()), _seconds(), 0.25)
    row = out.row(0, named=True)
    assert (row["covered_seconds"], row["uncovered_seconds_with_power"]) == (8, 4)
    assert row["seconds_without_power"] == 8
    # by hand: NOx covered = (5 s * 18 g/h + 3 s * 34 g/h) / 3600, over 0.25 km
    nox_cov = (5 * 18.0 + 3 * 34.0) / 3600
    assert row["co_covered_g_per_km"] == pytest.approx(nox_cov / 0.25)
    # the line (two points) through p1 (2 kW, 18 g/h) and p2 (6 kW, 34 g/h) gives 50 g/h at 10 kW
    assert row["co_uncovered_g_per_km"] == pytest.approx(4 * 50.0 / 3600 / 0.25)
    assert row["co_g_per_km"] == pytest.approx((nox_cov + 4 * 50.0 / 3600) / 0.25)
    # CO2 is a line in power too: total over the 12 powered seconds
    co2 = sum(0.1 + 0.2 * p for p in [2.0] * 5 + [6.0] * 3 + [10.0] * 4)
    assert row["co2_g_per_km"] == pytest.approx(co2 / 0.25)
    diesel = sum(0.05 + 0.06 * p for p in [2.0] * 5 + [6.0] * 3 + [10.0] * 4)
    assert row["diesel_l_per_100km"] == pytest.approx(100 * diesel / 0.25 / 1000 / 0.835)
    gas_cov = 8 * 0.02
    assert row["gas_covered_l_per_100km"] == pytest.approx(
        100 * gas_cov / 0.25 / 1000 / LPG_DENSITY_KG_PER_L
    )
    assert row["max_uncovered_power_kw"] == 10.0 and row["max_measured_power_kw"] == 6.0
    assert "interpolation" in row["uncovered_map"] and row["overrun"] == "fuel_cut"
    assert row["co_overrun_g_per_km"] == 0.0 and row["overrun_seconds"] == 8
    with pytest.raises(ValueError, match="distance"):
        cycle_results_by_fuel(_measurements(), _seconds(), 0.0)


def test_an_op_not_measured_for_a_fuel_counts_as_uncovered() -> None:
    only_p1 = _measurements().filter(pl.col("op") == "p1")
    row = cycle_results_by_fuel(only_p1, _seconds(), 0.25).row(0, named=True)
    assert (row["covered_seconds"], row["uncovered_seconds_with_power"]) == (5, 7)
    # one OP: the line through the origin and p1, NOx 9 g/h per kW
    assert row["nox_uncovered_g_per_km"] == pytest.approx(
        (3 * 9.0 * 6.0 + 4 * 9.0 * 10.0) / 3600 / 0.25
    )


OPS = pl.DataFrame({"op": ["p1", "p2", "p3"], "share_pct": [50.0, 30.0, 20.0]})
COVERAGE = pl.DataFrame(
    {
        "op": ["p1", "p2", "p3"],
        "covered_seconds": [50, 30, 20],
        "positive_work_kwh": [0.1, 0.3, 0.4],
        "counted_seconds": [200] * 3,
        "cycle_seconds": [400] * 3,
        "cycle_positive_work_kwh": [2.0] * 3,
    }
)
EM = pl.DataFrame(
    {
        "campaign": ["c"] * 2,
        "fuel": ["DF100"] * 2,
        "op": ["p1", "p2"],
        "power_kw": [3.0, 8.0],
        "nox_g_per_h": [30.0, 120.0],
        "co_g_per_h": [6.0, 8.0],
        "co2_g_per_h": [3000.0, 7000.0],
    }
)


def test_weighting_states_coverage_three_ways_without_renormalising() -> None:
    row = cycle_weighted_emissions(EM, OPS, coverage=COVERAGE).row(0, named=True)
    assert row["cycle_share_covered_pct"] == pytest.approx(80.0)  # its meaning kept
    assert row["counted_seconds_covered_pct"] == pytest.approx(100 * 80 / 200)
    assert row["cycle_time_covered_pct"] == pytest.approx(100 * 80 / 400)
    assert row["positive_work_covered_pct"] == pytest.approx(100 * 0.4 / 2.0)
    assert row["weighting"] == "time_share"
    assert row["nox_g_per_kwh"] == pytest.approx((0.5 * 30 + 0.3 * 120) / (0.5 * 3 + 0.3 * 8))


def test_work_share_weights_each_ops_specific_emission_by_its_work() -> None:
    row = cycle_weighted_emissions(EM, OPS, coverage=COVERAGE, weighting="work_share").row(
        0, named=True
    )
    assert row["weighting"] == "work_share"
    # e_i = 10 and 15 g/kWh, weighted by 0.1 and 0.3 kWh
    assert row["nox_g_per_kwh"] == pytest.approx((0.1 * 10 + 0.3 * 15) / 0.4)
    with pytest.raises(ValueError, match="coverage"):
        cycle_weighted_emissions(EM, OPS, weighting="work_share")
    with pytest.raises(ValueError, match="weighting"):
        cycle_weighted_emissions(EM, OPS, weighting="distance")


def _with_u(m: pl.DataFrame, random_share: float) -> pl.DataFrame:
    """The toy measurements with NOx and diesel uncertainties: NOx u = 3.6, 3.6, 7.2 g/h (0.001,
    0.001, 0.002 g/s), diesel u = 0.004 g/s each; the random part ``random_share`` of u."""
    return m.with_columns(
        u_nox_g_per_h=pl.Series([3.6, 3.6, 7.2]),
        u_nox_g_per_h_random=pl.Series([3.6, 3.6, 7.2]) * random_share,
        u_diesel_g_per_s=pl.lit(0.004),
        u_diesel_g_per_s_random=pl.lit(0.004 * random_share),
    )


def test_g_per_km_uncertainty_by_hand_on_two_ops_correlated_and_not() -> None:
    # covered weights t_i / (n_i d): p1's two repeats 5 s / 2 / 0.25 km = 10 each, p2 3 / 0.25 = 12
    u = {"p1a": 0.001, "p1b": 0.001, "p2": 0.002}  # g/s
    w = {"p1a": 10.0, "p1b": 10.0, "p2": 12.0}
    for share in (0.0, 0.6, 1.0):
        row = cycle_results_by_fuel(_as_co(_with_u(_measurements(), share)), _seconds(), 0.25).row(
            0, named=True
        )
        ua = {k: share * v for k, v in u.items()}
        ub = {k: (1 - share**2) ** 0.5 * v for k, v in u.items()}
        expected = (sum((w[k] * ua[k]) ** 2 for k in u) + sum(w[k] * ub[k] for k in u) ** 2) ** 0.5
        assert row["u_co_covered_g_per_km"] == pytest.approx(expected, rel=1e-12)
        # the limits: all systematic adds linearly (0.044), all random in quadrature
        if share == 0.0:
            assert row["u_co_covered_g_per_km"] == pytest.approx(0.044)
        if share == 1.0:
            assert row["u_co_covered_g_per_km"] == pytest.approx((2e-4 + 0.024**2) ** 0.5)
        # the total through the line in P (two points): at 10 kW the line through (2, r1) and (6, r2) is
        # 2 r2 - r1, so over 4 s: -4 r1 + 8 r2; weights (5 - 4) / 2 / 0.25 = 2 and (3 + 8) / 0.25
        w_tot = {"p1a": 2.0, "p1b": 2.0, "p2": 44.0}
        expected_tot = (
            sum((w_tot[k] * ua[k]) ** 2 for k in u) + sum(w_tot[k] * ub[k] for k in u) ** 2
        ) ** 0.5
        assert row["u_co_g_per_km"] == pytest.approx(expected_tot, rel=1e-12)
        # diesel: covered weights as NOx's, g/km -> l/100 km by / 10 / rho
        ud = 0.004 * (share**2 * (2 * 10**2 + 12**2) + (1 - share**2) * 32**2) ** 0.5
        assert row["u_diesel_covered_g_per_km"] == pytest.approx(ud, rel=1e-12)
        assert row["u_diesel_covered_l_per_100km"] == pytest.approx(ud / 10 / 0.835)


def test_g_per_km_uncertainty_agrees_with_monte_carlo() -> None:
    """JCGM 101 §7: each measurement's rate drawn with its independent random part and the
    campaign's shared systematic part (one normal deviate times u_B for all), the analysis re-run."""
    import numpy as np

    m = _with_u(_measurements(), 0.6)
    seconds = _seconds()
    row = cycle_results_by_fuel(m, seconds, 0.25).row(0, named=True)
    rng = np.random.default_rng(7)
    u = m["u_nox_g_per_h"].to_numpy()
    ua = m["u_nox_g_per_h_random"].to_numpy()
    ub = np.sqrt(u**2 - ua**2)
    base = m["nox_g_per_h"].to_numpy()
    draws = []
    for _ in range(300):
        nox = base + ua * rng.standard_normal(3) + ub * rng.standard_normal()
        out = cycle_results_by_fuel(m.with_columns(nox_g_per_h=pl.Series(nox)), seconds, 0.25)
        draws.append((out["nox_covered_g_per_km"][0], out["nox_g_per_km"][0]))
    sd = np.asarray(draws).std(axis=0, ddof=1)
    assert sd[0] == pytest.approx(
        row["u_nox_covered_g_per_km"], rel=0.12
    )  # 3 sigma of a 300-draw sd
    assert sd[1] == pytest.approx(row["u_nox_g_per_km"], rel=0.12)  # 3 sigma of a 300-draw sd


def test_no_instrument_uncertainty_columns_without_u_inputs() -> None:
    """Only the model part, which the estimate itself gives, without u of the rates."""
    out = cycle_results_by_fuel(_measurements(), _seconds(), 0.25)
    u_cols = [c for c in out.columns if c.startswith("u_")]
    assert u_cols and all("_model_" in c for c in u_cols)
