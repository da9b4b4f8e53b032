"""Each plausibility gate of pipelines.exhaust.plausibility trips on implausible analyzer or scale
data with its rule and the allowed range, and lets plausible data through."""

from __future__ import annotations

import numpy as np
import polars as pl
import pytest

from pipelines.core.errors import BenchDataError
from pipelines.exhaust import plausibility as ep


def log(n: int = 60, **over: object) -> pl.DataFrame:
    """A diesel at p1 of the synthetic bench: lambda ~ 4.5, dry basis."""
    rng = np.random.default_rng(1)
    base = {
        "time_s": np.arange(n, dtype=float),
        "nox_ppm": 205.0 + rng.normal(0, 3, n),
        "co_ppm": 220.0 + rng.normal(0, 5, n),
        "co2_pct": 3.3 + rng.normal(0, 0.03, n),
        "o2_pct": 16.45 + rng.normal(0, 0.05, n),
        "hc_ppm": 80.0 + rng.normal(0, 2, n),
    }
    frame = pl.DataFrame(base)
    return frame.with_columns(**{k: v for k, v in over.items()})


def rule_of(call, *args) -> str:
    with pytest.raises(BenchDataError) as err:
        call(*args)
    assert "outside" in str(err.value)
    return err.value.rule


def test_plausible_analyzer_logs_pass() -> None:
    ep.check_analyzer_concentrations(log(), "emissions.csv")
    # full load near lambda 1.3: CO2 12 %, O2 5 %, NOx 1,500 ppm, CO 3,000 ppm
    rich = log(co2_pct=pl.lit(12.0), o2_pct=pl.lit(5.0), nox_ppm=pl.lit(1500.0),
               co_ppm=pl.lit(3000.0))  # fmt: skip
    ep.check_analyzer_concentrations(rich, "emissions.csv")
    # one spike in 200 samples (a range switch) is tolerated
    spike = log(n=200).with_columns(
        o2_pct=pl.when(pl.int_range(pl.len()) == 5).then(22.0).otherwise(pl.col("o2_pct"))
    )
    ep.check_analyzer_concentrations(spike, "emissions.csv")


@pytest.mark.parametrize(
    ("name", "over"),
    [
        ("CO2 148.8 %", {"co2_pct": pl.col("co2_pct") * 45}),
        ("CO2 as a fraction", {"co2_pct": pl.col("co2_pct") / 100}),
        ("O2 above air in a third of the samples",
         {"o2_pct": pl.when(pl.int_range(pl.len()) % 3 == 0).then(21.6)
          .otherwise(pl.col("o2_pct"))}),
        ("NOx logged in %", {"nox_ppm": pl.col("nox_ppm") / 1e4}),
        ("NOx 10,000 ppm", {"nox_ppm": pl.col("nox_ppm") * 50}),
        ("CO in ppm x 1000", {"co_ppm": pl.col("co_ppm") * 1000}),
        ("HC in ppb", {"hc_ppm": pl.col("hc_ppm") * 1000}),
    ],
)  # fmt: skip
def test_implausible_analyzer_logs_are_refused(name: str, over: dict) -> None:
    bad = log(**over)
    assert rule_of(ep.check_analyzer_concentrations, bad, "emissions.csv") == (
        "implausible-concentration"
    )


def test_carbon_balance_gate() -> None:
    for ok in (1.0, 0.95, 1.2):
        ep.check_carbon_balance_ratio(ok, "emissions.csv")
    for bad in (2.0, 0.5, 1000.0, float("nan")):
        assert rule_of(ep.check_carbon_balance_ratio, bad, "emissions.csv") == "carbon-balance"


def test_brake_efficiency_gate() -> None:
    for ok in (26.3, 38.3, 0.0, float("nan")):
        ep.check_brake_efficiency_pct(ok, "fuel_scales.csv")
    for bad in (91_352.0, 60.3, -5.0):
        assert rule_of(ep.check_brake_efficiency_pct, bad, "fuel_scales.csv") == (
            "implausible-fuel-flow"
        )


def test_sr_gate() -> None:
    ep.check_sr_pct(19.8, 20.0, "DF80", "fuel_scales.csv")
    ep.check_sr_pct(0.0, 0.0, "DF100", "fuel_scales.csv")
    ep.check_sr_pct(33.5, 30.0, "DF70", "fuel_scales.csv")
    for sr, nominal in ((19.0, 0.0), (0.0, 20.0), (float("nan"), 20.0)):
        assert rule_of(ep.check_sr_pct, sr, nominal, "DF100", "fuel_scales.csv") == "sr-mismatch"


def test_live_analyzer_channels_pass_the_flat_channel_gate() -> None:
    ep.check_analyzer_channels_vary(log(), "emissions.csv")
    # logged at the analyzer's steps: CO toggling between two counts still moves one step
    steps = log().with_columns(
        co_ppm=pl.when(pl.int_range(pl.len()) % 7 == 0).then(221.0).otherwise(220.0),
        co2_pct=(pl.col("co2_pct") * 100).round() / 100,
    )
    ep.check_analyzer_channels_vary(steps, "emissions.csv")
    # fewer than FLAT_MIN_SAMPLES readings are not judged; an absent HC channel neither
    short = log(n=ep.FLAT_MIN_SAMPLES - 1, o2_pct=pl.lit(14.2))
    ep.check_analyzer_channels_vary(short, "emissions.csv")
    ep.check_analyzer_channels_vary(log().drop("hc_ppm"), "emissions.csv")


@pytest.mark.parametrize(
    ("channel", "value"),
    [("nox_ppm", 318.0), ("co_ppm", 140.0), ("co2_pct", 7.85), ("o2_pct", 11.4),
     ("hc_ppm", 46.0)],
)  # fmt: skip
def test_a_frozen_analyzer_channel_is_refused(channel: str, value: float) -> None:
    frozen = log(n=45, **{channel: pl.lit(value)})
    with pytest.raises(BenchDataError) as err:
        ep.check_analyzer_channels_vary(frozen, "emissions.csv")
    assert err.value.rule == "flat-analyzer-channel"
    assert channel in err.value.detail and "outside" in err.value.detail
    # below one step of change (float jitter of a held value) is as flat
    jitter = log(n=45, **{channel: pl.lit(value) + pl.int_range(pl.len()) * 1e-6})
    with pytest.raises(BenchDataError):
        ep.check_analyzer_channels_vary(jitter, "emissions.csv")
