"""Unit conversions and physical constants used by more than one stage, defined once.

Names carry their units (``PA_PER_BAR``: pascals in one bar). Values are exact by definition
(SI Brochure, 9th ed., BIPM 2019) unless a source is given.
"""

from __future__ import annotations

PA_PER_BAR = 1.0e5
"""Pascals per bar (exact, by definition of the bar)."""

ZERO_CELSIUS_K = 273.15
"""0 deg C in kelvin (exact, SI definition of the Celsius scale)."""

S_PER_H = 3600.0
"""Seconds per hour."""

W_PER_KW = 1.0e3
"""Watts per kilowatt."""


def bar_from_pa(pressure_pa):  # type: ignore[no-untyped-def]
    """Pressure in bar from pascals (numbers or numpy arrays)."""
    return pressure_pa / PA_PER_BAR


def kelvin_from_celsius(temperature_c):  # type: ignore[no-untyped-def]
    """Temperature in kelvin from degrees Celsius (numbers or numpy arrays)."""
    return temperature_c + ZERO_CELSIUS_K
