"""The synthetic bench's injector: when it is energised and for how long, for the optional
injector-current channel of a fired measurement (the current itself:
:func:`pipelines.synthetic.signals.injection_signal`).

The start of combustion of the solved mean cycle (the Wiebe start) minus the ignition delay of
Hardenberg and Hase (SAE 790493; Heywood Eq. 10.37, cetane number 51, the EN 590 minimum, TDC
state by a polytrope of n 1.35 from the manifold) minus an injector opening delay of 0.15 ms gives
the start of energising; its duration is the opening delay plus the diesel mass per cycle over the
orifice flow Cd A sqrt(2 rho dp) (Heywood Eq. 10.2; 5 holes of 0.13 mm, Cd 0.7, diesel 830 kg/m^3,
800 bar across the nozzle). Motored: the channel is the clamp noise only.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pipelines.synthetic.signals import injector_current_crossings_s
from pipelines.units import PA_PER_BAR

CETANE_NUMBER = 51.0
"""Cetane number of the diesel (EN 590 minimum)."""
INJECTOR_OPENING_DELAY_S = 0.15e-3
NOZZLE_HOLES = 5
NOZZLE_HOLE_DIAMETER_M = 0.13e-3
NOZZLE_DISCHARGE_COEFFICIENT = 0.7
DIESEL_DENSITY_KG_PER_M3 = 830.0
NOZZLE_PRESSURE_DROP_PA = 800e5
SOI_THRESHOLD_FRACTION = 0.10
"""The threshold of ``pipelines.combustion.injection``'s default, for the truth's SOI and EOI."""


def hardenberg_hase_delay_deg(
    speed_rpm: float, stroke_m: float, manifold_pa: float, manifold_k: float, cr: float
) -> float:
    """Ignition delay [crank deg] of Hardenberg and Hase (SAE 790493; Heywood Eq. 10.37):
    (0.36 + 0.22 Sp) exp[E_A (1/(R T) - 1/17190) (21.2 / (p - 12.4))^0.63], E_A = 618840 /
    (CN + 25) J/mol, R = 8.3143 J/(mol K), T = T_im rc^(n-1) [K], p = p_im rc^n [bar], n 1.35."""
    sp = 2.0 * stroke_m * speed_rpm / 60.0
    n = 1.35
    t = manifold_k * cr ** (n - 1.0)
    p = manifold_pa / PA_PER_BAR * cr**n
    ea = 618840.0 / (CETANE_NUMBER + 25.0)
    return float(
        (0.36 + 0.22 * sp)
        * np.exp(ea * (1.0 / (8.3143 * t) - 1.0 / 17190.0) * (21.2 / (p - 12.4)) ** 0.63)
    )


def injection_plan(
    *,
    speed_rpm: float,
    stroke_m: float,
    compression_ratio: float,
    cylinders: int,
    intake_pa: float,
    intake_temperature_k: float,
    wiebe_start_deg: float,
    diesel_g_per_s: float,
) -> tuple[float, float, dict[str, Any]]:
    """(start of energising [deg], energising time [s], truth entries) of a fired measurement
    whose mean cycle starts to burn at ``wiebe_start_deg`` (module docstring)."""
    deg_per_s = 6.0 * speed_rpm
    delay_deg = hardenberg_hase_delay_deg(
        speed_rpm, stroke_m, intake_pa, intake_temperature_k, compression_ratio
    )
    command_deg = wiebe_start_deg - delay_deg - INJECTOR_OPENING_DELAY_S * deg_per_s
    area = NOZZLE_HOLES * np.pi / 4.0 * NOZZLE_HOLE_DIAMETER_M**2
    mdot = (
        NOZZLE_DISCHARGE_COEFFICIENT
        * area
        * np.sqrt(2.0 * DIESEL_DENSITY_KG_PER_M3 * NOZZLE_PRESSURE_DROP_PA)
    )
    mass_kg = diesel_g_per_s * 1e-3 / (cylinders * speed_rpm / 120.0)
    energising = INJECTOR_OPENING_DELAY_S + mass_kg / mdot
    t_soi, t_eoi = injector_current_crossings_s(energising, SOI_THRESHOLD_FRACTION)
    return (
        command_deg,
        energising,
        {
            "injection_signal": "current",
            "injection_command_soi_deg": command_deg,
            "injection_energising_ms": energising * 1e3,
            "injector_opening_delay_ms": INJECTOR_OPENING_DELAY_S * 1e3,
            "ignition_delay_hardenberg_hase_deg": delay_deg,
            "diesel_mass_per_cycle_mg": mass_kg * 1e6,
            # the threshold method's answers at the set speed; the campaign writer replaces
            # them by those of the true crank motion
            "soi_deg": command_deg + t_soi * deg_per_s,
            "eoi_deg": command_deg + t_eoi * deg_per_s,
            "injection_duration_deg": (t_eoi - t_soi) * deg_per_s,
            "injection_duration_ms": (t_eoi - t_soi) * 1e3,
        },
    )
