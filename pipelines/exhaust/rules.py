"""Every rule the exhaust-analyzer and fuel-scale stage can break (docs/operations.md lists them),
in a module of its own so that emissions, fuel flow and the plausibility gates share it without
importing each other."""

from __future__ import annotations

__all__ = ["EMISSIONS_RULES"]

EMISSIONS_RULES: tuple[tuple[str, str], ...] = (
    ("missing-channel", "emissions.csv or fuel_scales.csv lacks a column the contract requires"),
    ("too-few-samples", "fewer than 2 analyzer samples in the steady window"),
    ("implausible-exhaust", "mean CO2 <= 0 or O2 >= 20.95 %: the analyzer did not sample exhaust"),
    ("scale-refill", "a fuel scale reading rises within the steady window (refill or knock)"),
    ("scale-drift", "the fuel flows of the two halves of the scale log differ (OP not steady)"),
    # --- isolation: failures that used to escape as unexpected exceptions
    (
        "scale-not-consuming",
        "the scale of a fuel burnt rises over the steady window, or no scale falls (frozen)",
    ),
    # --- physical plausibility gates (pipelines.exhaust.plausibility) ---
    (
        "implausible-concentration",
        "an analyzer channel outside its physical range (O2 <= 20.95 %, CO2 <= 20 % per sample; "
        "mean NOx 5-5,000 ppm, CO <= 50,000 ppm, HC <= 30,000 ppm, CO2 >= 0.5 %)",
    ),
    ("carbon-balance", "carbon out (CO2 + CO + HC) over carbon in (fuel flows) outside 0.7-1.3"),
    ("implausible-fuel-flow", "brake thermal efficiency from the scales' fuel flow outside 0-55 %"),
    ("sr-mismatch", "measured SR more than 5 %-points from the fuel label's nominal share"),
    # --- cross-checks inside a measurement ---
    (
        "flat-analyzer-channel",
        "a gas channel (NOx, CO, CO2, HC, O2) does not change by one resolution step (1 ppm, "
        "0.01 %) over 30 or more samples of the steady window (analyzer frozen or not sampling)",
    ),
)
"""(rule id, description) of every ``BenchDataError`` raised by this module and
:mod:`pipelines.exhaust.fuel_flow`, for the ``rejected_measurements`` artefact and the docs."""
