"""Physical plausibility gates of the exhaust analyzer and fuel scale logs: a
fired measurement whose analyzer readings or fuel flows cannot come from a running diesel or
diesel/LPG engine is refused (``BenchDataError`` with a rule of the plausibility block at the end
of :data:`pipelines.exhaust.emissions.EMISSIONS_RULES`) before its ``emissions`` and
``substitution_ratio`` rows are written. The ranges are the module constants, each with its
reasoning; docs/operations.md lists them. They catch unit mix-ups (% for ppm, kg for g), channels
swapped or scaled and mislabelled fuels; the asset checks keep the tight bands (lambda spread 5 %,
carbon balance 5 %, SR 2 %-points) as the second line.

Called by :func:`pipelines.exhaust.emissions.fired_measurement_rows`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from pipelines.core.errors import BenchDataError
from pipelines.exhaust.rules import EMISSIONS_RULES

O2_PCT_MAX = 20.95
"""Dry O2 cannot exceed that of dry air, 20.95 % (ISO 2533 / 40 CFR 1065.655 x_O2,air)."""
CO2_PCT_MAX = 20.0
"""Dry CO2 of any hydrocarbon burnt in air stays below ~15.5 % (diesel at lambda 1: 15.3 %, LPG
13.8 %); even pure carbon gives 20.95 %. 20 % is the stated ceiling."""
ANALYZER_TOLERANCE_PCT = 0.3
"""Allowance above those limits for analyzer span and zero error (about 1-2 % of a 0-25 % range)."""
MAX_SAMPLES_OUTSIDE = 0.01
"""Share of analyzer samples allowed beyond a physical limit (spikes at a range switch): 1 %."""
PPM_RANGES: dict[str, tuple[float, float]] = {
    "nox_ppm": (5.0, 5_000.0),
    "co_ppm": (0.0, 50_000.0),
    "hc_ppm": (0.0, 30_000.0),
}
"""Steady-window means of the ppm channels for a fired diesel or dual-fuel engine: NOx between
5 ppm (heavy EGR at idle) and 5,000 ppm (the hottest diesel combustion, ~3,000 typical peak); CO up
to 5 % (a smoking rich limit) and HC up to 3 % C1 (dual fuel at light load slips gas). A NOx
channel logged in % reads ~0.01-0.5: far below 5 ppm."""
CO2_PCT_MEAN_MIN = 0.5
"""Mean dry CO2 of a fired diesel engine: at the leanest idle (lambda ~ 10) diesel still gives
~1.5 %; CO2 logged as a fraction (0.05 for 5 %) falls below 0.5. For a blend whose fuel holds less
carbon per mole of O2 it burns (hydrogen), the limit is scaled by that carbon ratio relative to
diesel (``carbon_ratio`` of :func:`check_analyzer_concentrations`): at the same air ratio the dry
CO2 is proportional to it."""
CARBON_BALANCE_RANGE: tuple[float, float] = (0.7, 1.3)
"""Carbon out (CO2 + CO + HC at the computed exhaust flow) over carbon in (the scales' fuel
flows): 1 within the asset check's 5 %; +-30 % still passes a poor analyzer or air-flow meter but
refuses the factor errors of a unit mix-up (kg for g is 1000 x)."""
BRAKE_EFFICIENCY_PCT_RANGE: tuple[float, float] = (0.0, 55.0)
"""Brake thermal efficiency from the scales' fuel energy: the best two-stroke marine diesels reach
~52-55 %, automotive diesels ~42 %. Scales logged in kg (flows 1000 x too small) read 10,000s %."""
SR_TOLERANCE_PCT_POINTS = 5.0
"""Measured SR (Eq. 19) within 5 %-points of the fuel label's nominal gas share (1 - diesel
energy share): 2.5 x the asset check's 2 points (EGCU calibration); a DF80 capture labelled
DF100 (SR ~ 20 vs 0) is refused."""

ANALYZER_RESOLUTION: dict[str, float] = {
    "nox_ppm": 1.0,
    "co_ppm": 1.0,
    "hc_ppm": 1.0,
    "co2_pct": 0.01,
    "o2_pct": 0.01,
}
"""Logging resolution of a raw-exhaust analyzer bench's gas channels: 1 ppm for NOx (CLD), CO
(NDIR) and HC (FID, C1), 0.01 vol-% for CO2 (NDIR) and O2 (paramagnetic), the step of the
synthetic bench's logs; an analyzer that logs finer steps makes the rule no stricter (a frozen
reading spans 0). 40 CFR 1065.305 asks a raw analyzer's noise to be verified at all: a live
channel shows it."""
FLAT_MIN_SAMPLES = 30
"""A gas channel is judged flat over at least 30 samples (30 s at the usual 1 Hz): a live analyzer
on a running engine's exhaust shows noise and drift of several resolution steps within seconds
(the synthetic bench: NOx 13-67 ppm, O2 0.18-0.29 % max - min over 91 s); fewer samples of a quiet
channel may stay within one step."""


def _fail(path: str | Path, rule: str, detail: str) -> BenchDataError:
    if rule not in {r for r, _ in EMISSIONS_RULES}:  # a programming error, not a data error
        raise AssertionError(f"rule {rule!r} is not listed in EMISSIONS_RULES")
    return BenchDataError(path, rule, detail)


def _mean(series: pl.Series) -> float:
    """The mean of a numeric channel (nulls left out, as polars does); NaN when there is none."""
    value = series.mean()
    return float(value) if isinstance(value, int | float) else float("nan")


def check_analyzer_concentrations(
    log: pl.DataFrame, path: str | Path, *, carbon_ratio: float = 1.0
) -> None:
    """``implausible-concentration``: per sample, dry O2 <= :data:`O2_PCT_MAX` and CO2 <=
    :data:`CO2_PCT_MAX` (plus :data:`ANALYZER_TOLERANCE_PCT`, in all but
    :data:`MAX_SAMPLES_OUTSIDE` of the samples); the means of the ppm channels within
    :data:`PPM_RANGES` and mean CO2 >= :data:`CO2_PCT_MEAN_MIN` times ``carbon_ratio`` (the
    blend's carbon per mole of stoichiometric O2 over diesel's, at most 1:
    :func:`pipelines.core.fuels.carbon_ratio_to_diesel`)."""
    n = max(log.height, 1)
    for channel, limit in (("o2_pct", O2_PCT_MAX), ("co2_pct", CO2_PCT_MAX)):
        x = log.get_column(channel).to_numpy()
        over = int(np.count_nonzero(x > limit + ANALYZER_TOLERANCE_PCT))
        if over > MAX_SAMPLES_OUTSIDE * n:
            raise _fail(
                path,
                "implausible-concentration",
                f"{channel} above {limit:g} % (+{ANALYZER_TOLERANCE_PCT:g}) in {over} of {n} "
                f"samples (max {float(x.max()):.4g} %), outside [0, {limit:g}] %: dry exhaust "
                "cannot hold more; check the analyzer span, unit and channel order",
            )
    means = {c: _mean(log.get_column(c)) for c in log.columns if c in PPM_RANGES}
    means["co2_pct"] = _mean(log.get_column("co2_pct"))
    co2_min = CO2_PCT_MEAN_MIN * min(1.0, max(float(carbon_ratio), 0.0))
    ranges = {**PPM_RANGES, "co2_pct": (co2_min, CO2_PCT_MAX)}
    for channel, mean in means.items():
        lo, hi = ranges[channel]
        if not (np.isfinite(mean) and lo <= mean <= hi):
            unit = "%" if channel.endswith("_pct") else "ppm"
            raise _fail(
                path,
                "implausible-concentration",
                f"mean {channel} {mean:.4g} {unit} outside [{lo:g}, {hi:g}] {unit} for a fired "
                "engine: check the channel's unit (ppm vs %) and scaling",
            )


def check_carbon_balance_ratio(ratio: float, path: str | Path) -> None:
    """``carbon-balance``: carbon out over carbon in within :data:`CARBON_BALANCE_RANGE`."""
    lo, hi = CARBON_BALANCE_RANGE
    if not (np.isfinite(ratio) and lo <= ratio <= hi):
        raise _fail(
            path,
            "carbon-balance",
            f"carbon balance (exhaust C / fuel C) {ratio:.4g} outside [{lo:g}, {hi:g}]: check the "
            "units of the fuel scales (g) and of the analyzer channels, and air_g_per_s",
        )


def check_brake_efficiency_pct(efficiency_pct: float, path: str | Path) -> None:
    """``implausible-fuel-flow``: brake thermal efficiency from the scales within
    :data:`BRAKE_EFFICIENCY_PCT_RANGE` (NaN, at zero torque, is not judged)."""
    lo, hi = BRAKE_EFFICIENCY_PCT_RANGE
    if np.isnan(efficiency_pct):
        return
    if not (lo <= efficiency_pct <= hi):
        raise _fail(
            path,
            "implausible-fuel-flow",
            f"brake thermal efficiency {efficiency_pct:.4g} % outside [{lo:g}, {hi:g}] %: the "
            "scales' fuel flow does not fit the power; check that they log grams (not kg) and "
            "the torque and speed set points",
        )


def check_sr_pct(sr_pct: float, nominal_sr_pct: float, fuel: str | None, path: str | Path) -> None:
    """``sr-mismatch``: measured SR within :data:`SR_TOLERANCE_PCT_POINTS` of the nominal."""
    tol = SR_TOLERANCE_PCT_POINTS
    if not (np.isfinite(sr_pct) and abs(sr_pct - nominal_sr_pct) <= tol):
        label = f"fuel {fuel!r}" if fuel else "the fuel label"
        raise _fail(
            path,
            "sr-mismatch",
            f"measured SR {sr_pct:.3g} % outside {nominal_sr_pct:.3g} +- {tol:g} %-points, the "
            f"nominal gas share of {label}: label the measurement with the fuel it was run on, or "
            "check the gas scale",
        )


def check_analyzer_channels_vary(log: pl.DataFrame, path: str | Path) -> None:
    """``flat-analyzer-channel``: every gas channel present (:data:`ANALYZER_RESOLUTION`: NOx,
    CO, HC, CO2, O2) changes by at least one resolution step, max - min >=
    :data:`ANALYZER_RESOLUTION`, when the window holds :data:`FLAT_MIN_SAMPLES` or more readings. A
    reading that does not move at all over the log is a frozen analyzer (a held value after a
    communication fault, a channel not sampling, a constant written in its place), not exhaust: its
    mean would enter the emissions and the means over fuels as if it were measured."""
    for channel, step in ANALYZER_RESOLUTION.items():
        if channel not in log.columns:
            continue
        x = log.get_column(channel).drop_nulls().to_numpy().astype(np.float64)
        x = x[np.isfinite(x)]
        if x.size < FLAT_MIN_SAMPLES:
            continue
        spread = float(x.max() - x.min())
        if spread < step:
            unit = "%" if channel.endswith("_pct") else "ppm"
            raise _fail(
                path,
                "flat-analyzer-channel",
                f"{channel} spans {spread:.3g} {unit} (max - min) over {x.size} samples, at "
                f"{float(x.mean()):.4g} {unit}, outside [{step:g}, inf) {unit}, one resolution "
                "step: the analyzer reading is frozen; check the analyzer's link and that the "
                "channel is sampled",
            )
