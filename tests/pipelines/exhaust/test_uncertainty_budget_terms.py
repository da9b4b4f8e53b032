"""The budget terms a metrologist asks for (docs/method.md §11), each by hand against its GUM
formula and against an independent computation:

- torque accuracy as an offset plus a gain term (the issue's 0.5 N m at 25 N m = 2 %), and the
  power part of a g/kWh budget carrying it;
- analyzer accuracy per channel from its type in campaign.toml, refused when the type does not
  measure the channel;
- the heating values' term of u(SR) (1 % of the diesel LHV at SR 30 % = 0.21 %-pt), against the
  project's own Eq. 19 re-evaluated with a changed LHV;
- the TDC contribution from both one-sided shifts, against a Monte Carlo (JCGM 101) of a
  forward model whose response to TDC is known and curved.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import polars as pl
import pytest
from signals import write_campaign

from pipelines.bench import contract as bc
from pipelines.combustion.uncertainty import combustion_uncertainty_columns, shift_tdc
from pipelines.core.accuracy import Accuracy, UncertaintySpec, uncertainty_spec
from pipelines.core.errors import BenchDataError
from pipelines.core.gum import limit_to_standard, one_sided_contribution
from pipelines.exhaust.fuel_flow import fuel_flows_from_log, substitution_ratio_pct
from pipelines.exhaust.uncertainty import (
    emissions_uncertainty_columns,
    sr_heating_value_uncertainty,
    sr_uncertainty_columns,
)

SQRT3 = math.sqrt(3.0)
LHV_D, LHV_G = 42.91e6, 46.0e6


# --- torque: offset plus gain ----------------------------------------------------------------


def test_torque_offset_and_gain_by_hand() -> None:
    # the issue's figure: a +-0.5 N m load cell is 2 % of p1's 25 N m
    assert Accuracy(0.0, absolute=0.5).standard(25.0) * SQRT3 / 25.0 == pytest.approx(0.02)
    # offset and gain independent, each rectangular (GUM 4.3.7), in quadrature (GUM Eq. (10))
    u = Accuracy(1.0, absolute=0.5).standard(25.0)
    assert u == pytest.approx(math.sqrt((0.5 / SQRT3) ** 2 + (0.25 / SQRT3) ** 2), rel=1e-12)
    assert float(limit_to_standard(25.0, 1.0, absolute=0.5)) == pytest.approx(u, rel=1e-12)
    # the default carries the offset: at low load it dominates, at high load the gain does
    spec = UncertaintySpec()
    assert spec.torque.standard(25.0) / 25.0 > 2.0 * spec.torque.standard(250.0) / 250.0
    assert spec.torque.standard(25.0) / 25.0 > 0.02 / SQRT3  # at least the offset's 2 %
    # a campaign may state its own load cell, or none (absolute = 0: the former default)
    stated = uncertainty_spec({"uncertainty": {"torque": {"absolute": 0.1}}})
    assert stated.torque == Accuracy(1.0, absolute=0.1)
    assert uncertainty_spec({"uncertainty": {"torque": {"absolute": 0.0}}}).torque.standard(
        25.0
    ) == pytest.approx(0.25 / SQRT3)


def test_power_part_of_a_g_per_kwh_budget_carries_the_offset() -> None:
    """e = m_dot / (2 pi T n / 60): the power contribution is e sqrt((u_T/T)^2 + (u_n/n)^2)."""

    def analyse(x):
        power_kw = 2.0 * math.pi * x["torque_nm"] * x["speed_rpm"] / 60.0 / 1000.0
        return {"nox_g_per_kwh": 3600.0 * x["nox_g_per_s"] / power_kw}

    inputs = {"nox_g_per_s": 0.002, "torque_nm": 25.0, "speed_rpm": 1400.0}
    spec = UncertaintySpec()
    out = emissions_uncertainty_columns(
        analyse, pl.DataFrame({"time_s": [0.0]}), inputs, {}, {}, spec
    )
    e = analyse(inputs)["nox_g_per_kwh"]
    u_t = math.hypot(0.5, 0.25) / SQRT3
    u_n = 0.005 * 1400.0 / SQRT3
    expected = e * math.hypot(u_t / 25.0, u_n / 1400.0)
    assert out["u_nox_g_per_kwh_power"] == pytest.approx(expected, rel=1e-5)
    # the former 1 % of reading alone: about half of it at this load
    assert out["u_nox_g_per_kwh_power"] > 2.0 * e * math.hypot(0.01 / SQRT3, 0.005 / SQRT3)


# --- analyzer accuracy from its type ---------------------------------------------------------


def test_analyzer_type_sets_the_default_and_stated_numbers_win() -> None:
    spec = uncertainty_spec(
        {
            "uncertainty": {
                "analyzer": {
                    "nox_ppm": {"type": "electrochemical", "source": "portable analyzer"},
                    "co_ppm": {"type": "NDIR"},
                    "o2_pct": {"type": "electrochemical", "pct_of_reading": 3.0},
                    "hc_ppm": {"type": "FID", "absolute": 2.0},
                }
            }
        }
    )
    assert spec.analyzer["nox_ppm"].standard(400.0) == pytest.approx(0.05 * 400.0 / SQRT3)
    assert spec.analyzer["co_ppm"].standard(400.0) == pytest.approx(0.02 * 400.0 / SQRT3)
    assert spec.analyzer["o2_pct"].standard(10.0) == pytest.approx(0.03 * 10.0 / SQRT3)
    assert spec.analyzer["hc_ppm"].standard(50.0) == pytest.approx(math.hypot(1.0, 2.0) / SQRT3)
    assert spec.analyzer["co2_pct"].type is None  # not stated: the untyped 2 %
    assert spec.analyzer["co2_pct"].standard(6.0) == pytest.approx(0.02 * 6.0 / SQRT3)
    # a file without the table (or without types): every channel the untyped 2 % of reading
    old = uncertainty_spec({}).analyzer
    assert {c: (a.pct_of_reading, a.type, a.absolute) for c, a in old.items()} == dict.fromkeys(
        ("nox_ppm", "co_ppm", "co2_pct", "o2_pct", "hc_ppm"), (2.0, None, 0.0)
    )


def _with_table(tmp_path: Path, table: str) -> Path:
    cdir = write_campaign(tmp_path / "landing" / "golf4-ajm-2021")
    with (cdir / "campaign.toml").open("a") as fh:
        fh.write("\n" + table)
    return cdir


@pytest.mark.parametrize(
    ("table", "named"),
    [
        ('[uncertainty.analyzer.co2_pct]\ntype = "electrochemical"\n', "'electrochemical'"),
        ('[uncertainty.analyzer.nox_ppm]\ntype = "CLDX"\n', "'CLDX'"),
        ("[uncertainty.analyzer.nox_ppm]\ntype = 3\n", "3"),
        ("[uncertainty.torque]\nabsolute = -0.5\n", "absolute"),
        ("[uncertainty]\nlhv_diesel_pct = -1\n", "lhv_diesel_pct"),
    ],
)
def test_bad_types_and_values_are_refused_naming_file_value_and_rule(
    tmp_path: Path, table: str, named: str
) -> None:
    cdir = _with_table(tmp_path, table)
    with pytest.raises(BenchDataError) as err:
        bc.read_campaign(cdir)
    assert err.value.rule == "invalid-value" and named in str(err.value)
    assert err.value.path.endswith("campaign.toml")


def test_typed_table_read_with_the_campaign(tmp_path: Path) -> None:
    cdir = _with_table(
        tmp_path,
        '[uncertainty.analyzer.nox_ppm]\ntype = "CLD"\n[uncertainty.analyzer.co_ppm]\n'
        'type = "electrochemical"\n',
    )
    spec = bc.read_campaign(cdir).uncertainty
    assert spec.analyzer["nox_ppm"].pct_of_reading == 2.0
    assert spec.analyzer["co_ppm"].pct_of_reading == 5.0


# --- heating values in u(SR) -----------------------------------------------------------------


def test_heating_value_term_by_hand_and_against_eq_19() -> None:
    # the figure: 1 % on the diesel LHV at SR 30 % gives 0.21 %-pt
    assert sr_heating_value_uncertainty(30.0, 1.0, 0.0) == pytest.approx(0.21, rel=1e-12)
    assert sr_heating_value_uncertainty(0.0, 1.0, 1.0) == 0.0  # DF100 has no gas energy
    # against Eq. 19 itself: the flows of SR 30 %, LHV_D changed by -+1 % (central difference)
    m_d = 0.7 / LHV_D
    m_g = 0.3 / LHV_G
    sr0 = float(substitution_ratio_pct(m_d, m_g, LHV_D, LHV_G))
    assert sr0 == pytest.approx(30.0)
    hi = float(substitution_ratio_pct(m_d, m_g, LHV_D * 1.001, LHV_G))
    lo = float(substitution_ratio_pct(m_d, m_g, LHV_D * 0.999, LHV_G))
    assert abs(hi - lo) / 2.0 * 10.0 == pytest.approx(0.21, rel=1e-5)
    # the two LHVs independent: in quadrature; the same error on both cancels in Eq. 19
    assert sr_heating_value_uncertainty(30.0, 1.0, 0.5) == pytest.approx(0.21 * math.hypot(1, 0.5))
    both = float(substitution_ratio_pct(m_d, m_g, LHV_D * 1.01, LHV_G * 1.01))
    assert both == pytest.approx(sr0, rel=1e-12)


def _scale_log(n: int = 121) -> pl.DataFrame:
    rng = np.random.default_rng(5)
    t = np.arange(n, dtype=np.float64)
    return pl.DataFrame(
        {
            "time_s": t,
            "diesel_g": np.round((4000.0 - 0.35 * t + 0.02 * rng.standard_normal(n)) / 0.01) * 0.01,
            "gas_g": np.round((8000.0 - 0.14 * t + 0.02 * rng.standard_normal(n)) / 0.01) * 0.01,
        }
    )


def test_heating_value_term_joins_u_sr_in_quadrature() -> None:
    scales = _scale_log()
    flows = fuel_flows_from_log(scales)
    sr = float(
        substitution_ratio_pct(flows["diesel"].flow_g_per_s, flows["gas"].flow_g_per_s, LHV_D,
                               LHV_G)
    )  # fmt: skip
    row = {"sr_pct": sr, "sr_nominal_pct": 30.0, "torque_nm": 80.0, "speed_rpm": 1800.0,
           "bsfc_g_per_kwh": 240.0}  # fmt: skip
    spec = UncertaintySpec()
    out = sr_uncertainty_columns(scales, flows, row, LHV_D, LHV_G, spec, uses_gas=True)
    # the defaults: +-1 % and +-0.5 % rectangular
    expected = sr * (100.0 - sr) / 100.0 * math.hypot(1.0, 0.5) / SQRT3 / 100.0
    assert out["u_sr_pct_heating_value"] == pytest.approx(expected, rel=1e-12)
    parts = ("scale_noise", "scale_calibration", "scale_drift", "heating_value")
    assert out["u_sr_pct"] == pytest.approx(
        math.sqrt(sum(out[f"u_sr_pct_{p}"] ** 2 for p in parts)), rel=1e-12
    )
    # a systematic part: not in the random part of a comparison
    assert out["u_sr_pct_random"] == out["u_sr_pct_scale_noise"]
    # stated zero: the former budget
    none = UncertaintySpec(lhv_diesel_pct=0.0, lhv_gas_pct=0.0)
    assert (
        sr_uncertainty_columns(scales, flows, row, LHV_D, LHV_G, none, uses_gas=True)[
            "u_sr_pct_heating_value"
        ]
        == 0.0
    )


# --- TDC from both sides ---------------------------------------------------------------------


def test_one_sided_contribution_by_hand() -> None:
    # linear: the central difference
    assert float(one_sided_contribution(0.3, -0.3)) == pytest.approx(0.3)
    # the p3 figures: +0.001 deg for +0.2 deg of TDC, +0.014 deg for -0.2 deg
    u = float(one_sided_contribution(0.001, 0.014))
    assert u == pytest.approx(math.sqrt(0.0065**2 + 0.015**2 / 2.0), rel=1e-12)
    assert u > 0.0065 * 1.9  # the central difference's 0.0065 hid most of it
    # pure curvature: the central difference is zero, the normal input's sd sqrt(2) |s|
    assert float(one_sided_contribution(0.01, 0.01)) == pytest.approx(math.sqrt(2.0) * 0.01)


PHI = np.arange(-360.0, 360.0, 0.1)


def _bump(phi: np.ndarray) -> np.ndarray:
    return 1.0e5 + 40e5 * np.exp(-(((phi - 12.0) / 18.0) ** 2))


def _curved(phi: np.ndarray, p: np.ndarray) -> dict[str, float]:
    """A forward model of known truth: the bump's centroid says how far the trace was shifted
    (d = 12 - centroid), and the 'metric' responds to it as 5 + 0.03 d + 0.19 d^2 (a slope
    small against the curvature, as the issue's p3 CA50)."""
    w = p - p.min()
    d = 12.0 - float(np.sum(phi * w) / np.sum(w))
    return {"ca50_deg": 5.0 + 0.03 * d + 0.19 * d * d}


def test_asymmetric_tdc_response_against_monte_carlo() -> None:
    p = _bump(PHI)
    u_tdc = 0.2
    out = combustion_uncertainty_columns(
        _curved, PHI, p, u_tdc_deg=u_tdc, u_gain_rel=0.0, u_pegging_pa=0.0
    )
    y0 = _curved(PHI, p)["ca50_deg"]
    # the one-sided shifts as reported: the trace read at TDC + delta is p(theta + delta), its
    # centroid at 12 - delta, so d = +-0.2 and the shifts are 0.03 d + 0.19 d^2
    s_plus = 0.03 * 0.2 + 0.19 * 0.04
    s_minus = -0.03 * 0.2 + 0.19 * 0.04
    assert out["shift_ca50_deg_tdc_plus"] == pytest.approx(s_plus, rel=1e-3)
    assert out["shift_ca50_deg_tdc_minus"] == pytest.approx(s_minus, rel=1e-3)
    assert out["u_ca50_deg_tdc"] == pytest.approx(
        float(one_sided_contribution(s_plus, s_minus)), rel=1e-3
    )
    # JCGM 101: TDC drawn from N(0, u^2), the analysis re-run on each shifted trace
    rng = np.random.default_rng(11)
    draws = np.array(
        [_curved(PHI, shift_tdc(PHI, p, d))["ca50_deg"] for d in u_tdc * rng.standard_normal(4000)]
    )
    u_mc = float(draws.std(ddof=1))
    # 4000 draws: the MC sd itself uncertain by about 1/sqrt(2 n) = 1.1 %
    assert out["u_ca50_deg_tdc"] == pytest.approx(u_mc, rel=0.05)
    central = abs(s_plus - s_minus) / 2.0
    assert central < 0.6 * u_mc  # what the central difference reported
    # the larger side alone is no standard deviation: 10 % high here (slope and curvature
    # comparable, up to 22 %), 1/sqrt(2) low for pure curvature (test_one_sided_..._by_hand)
    assert max(abs(s_plus), abs(s_minus)) > 1.05 * u_mc
    assert float(draws.mean()) - y0 == pytest.approx((s_plus + s_minus) / 2.0, rel=0.1)
