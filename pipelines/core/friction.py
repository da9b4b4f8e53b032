"""Engine friction: the Chen-Flynn correlation of friction mean effective pressure.

FMEP = A + B p_max + C S_p + D S_p^2 (Chen & Flynn, SAE 650733, 1965), p_max the peak cylinder
pressure in bar, S_p the mean piston speed in m/s (Heywood Eq. 2.2: S_p = 2 S N). The constants
are those of a small automotive DI diesel: 1.0-1.6 bar over S_p = 4-7 m/s and about 2.2 bar at
12.7 m/s (4,000 rpm of a 95.5 mm stroke), the band Heywood (*Internal Combustion Engine
Fundamentals*, the chapter on engine friction) gives for automotive diesels, about 1 bar at
1,000 rpm rising to about 2.5 bar at 4,000 rpm. The synthetic bench's friction and the analysis's
FMEP plausibility gate (which allows twice it) both use them.
"""

from __future__ import annotations

from pipelines.core.units import PA_PER_BAR

CHEN_FLYNN_A_BAR = 0.40
CHEN_FLYNN_B = 0.005
CHEN_FLYNN_C_BAR_S_PER_M = 0.09
CHEN_FLYNN_D_BAR_S2_PER_M2 = 9.0e-4


def chen_flynn_fmep_pa(peak_pressure_pa: float, mean_piston_speed_m_per_s: float) -> float:
    """FMEP = A + B p_max + C S_p + D S_p^2 (Chen & Flynn, SAE 650733; the constants of this
    module, p_max in bar, S_p in m/s), from and to Pa."""
    sp = mean_piston_speed_m_per_s
    fmep_bar = (
        CHEN_FLYNN_A_BAR
        + CHEN_FLYNN_B * peak_pressure_pa / PA_PER_BAR
        + CHEN_FLYNN_C_BAR_S_PER_M * sp
        + CHEN_FLYNN_D_BAR_S2_PER_M2 * sp * sp
    )
    return fmep_bar * PA_PER_BAR
