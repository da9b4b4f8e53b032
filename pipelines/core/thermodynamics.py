"""In-cylinder gas properties and wall heat transfer shared by the heat-release analysis and the
synthetic bench's forward cylinder model.

Sources:
- gamma(T): Brunt, Rai, Emtage, "The calculation of heat release energy from engine cylinder
  pressure data", SAE 981052 (1998), Eq. 7: gamma = 1.338 - 6.0e-5 T + 1.0e-8 T^2 (T in K).
- Woschni, "A universally applicable equation for the instantaneous heat transfer coefficient in
  the internal combustion engine", SAE 670931 (1967); Heywood 2nd ed. Eq. 12.19.
- Hohenberg, "Advanced approaches for heat transfer calculations", SAE 790825 (1979).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from pipelines.core.units import PA_PER_BAR

if TYPE_CHECKING:
    from pipelines.core.geometry import CylinderGeometry

FloatArray = npt.NDArray[np.float64]

R_AIR_J_PER_KGK = 287.05
"""Specific gas constant of dry air (ISO 2533); used for the trapped charge."""

DEFAULT_GAMMA = 1.35
"""Constant ratio of specific heats for apparent net heat release of diesel engines.

1.35 is the customary single value for the closed part of a diesel cycle (Heywood §10.4.1 uses
1.3-1.35; Brunt's correlation gives 1.35 near 600 K, mid-compression to mid-expansion)."""


def ratio_of_specific_heats_brunt(temperature_k: npt.ArrayLike) -> FloatArray:
    """Temperature-dependent gamma = c_p/c_v (Eq. 18) by Brunt et al., SAE 981052, Eq. 7."""
    t = np.asarray(temperature_k, dtype=np.float64)
    return 1.338 - 6.0e-5 * t + 1.0e-8 * t * t


def mean_gas_temperature_k(
    pressure_pa: npt.ArrayLike,
    volume_m3: npt.ArrayLike,
    trapped_mass_kg: float,
    gas_constant_j_per_kgk: float = R_AIR_J_PER_KGK,
) -> FloatArray:
    """Single-zone mean gas temperature from the ideal-gas law, T = p V / (m R)."""
    return (
        np.asarray(pressure_pa) * np.asarray(volume_m3) / (trapped_mass_kg * gas_constant_j_per_kgk)
    )


def trapped_mass_kg(
    pressure_pa: float,
    volume_m3: float,
    temperature_k: float,
    gas_constant_j_per_kgk: float = R_AIR_J_PER_KGK,
) -> float:
    """Trapped charge mass at a reference state (usually inlet valve closing), m = p V / (R T)."""
    return pressure_pa * volume_m3 / (gas_constant_j_per_kgk * temperature_k)


def mean_piston_speed_m_per_s(stroke_m: float, speed_rpm: float) -> float:
    """S_p = 2 S N (Heywood Eq. 2.2), N in rev/s."""
    return 2.0 * stroke_m * speed_rpm / 60.0


def woschni_heat_transfer_coefficient_w_per_m2k(
    pressure_pa: npt.ArrayLike,
    temperature_k: npt.ArrayLike,
    bore_m: float,
    mean_piston_speed: float,
    *,
    motored_pressure_pa: npt.ArrayLike | None = None,
    displacement_m3: float | None = None,
    reference_pressure_pa: float | None = None,
    reference_volume_m3: float | None = None,
    reference_temperature_k: float | None = None,
    c1: float = 2.28,
    c2: float = 3.24e-3,
) -> FloatArray:
    """Woschni (1967) coefficient h = 3.26 B^-0.2 p^0.8 T^-0.55 w^0.8 [W/(m^2 K)], p in kPa, B in m.

    Characteristic gas velocity w = C1 S_p + C2 (V_d T_r / (p_r V_r)) (p - p_mot) [m/s];
    C1 = 2.28 (compression, combustion, expansion), C2 = 3.24e-3 m/(s K) during combustion and
    expansion (Heywood Eq. 12.19). Without ``motored_pressure_pa`` the combustion term is omitted
    (the motored/compression form).
    """
    p = np.asarray(pressure_pa, dtype=np.float64)
    t = np.asarray(temperature_k, dtype=np.float64)
    w = np.full_like(p, c1 * mean_piston_speed)
    if motored_pressure_pa is not None:
        if None in (
            displacement_m3,
            reference_pressure_pa,
            reference_volume_m3,
            reference_temperature_k,
        ):
            raise ValueError("the combustion term needs V_d and the reference state p_r, V_r, T_r")
        dp = np.clip(p - np.asarray(motored_pressure_pa, dtype=np.float64), 0.0, None)
        w = (
            w
            + c2
            * displacement_m3
            * reference_temperature_k
            / (reference_pressure_pa * reference_volume_m3)
            * dp
        )
    return 3.26 * bore_m**-0.2 * (p / 1e3) ** 0.8 * t**-0.55 * w**0.8


def hohenberg_heat_transfer_coefficient_w_per_m2k(
    pressure_pa: npt.ArrayLike,
    temperature_k: npt.ArrayLike,
    volume_m3: npt.ArrayLike,
    mean_piston_speed: float,
) -> FloatArray:
    """Hohenberg (1979): h = 130 V^-0.06 p^0.8 T^-0.4 (S_p + 1.4)^0.8, p in bar, V in m^3."""
    p_bar = np.asarray(pressure_pa, dtype=np.float64) / PA_PER_BAR
    return (
        130.0
        * np.asarray(volume_m3, dtype=np.float64) ** -0.06
        * p_bar**0.8
        * np.asarray(temperature_k, dtype=np.float64) ** -0.4
        * (mean_piston_speed + 1.4) ** 0.8
    )


def combustion_chamber_area_m2(bore_m: float, volume_m3: npt.ArrayLike) -> FloatArray:
    """Heat-transfer area of a flat-head cylinder: two end faces plus the liner exposed at V.

    A = 2 (pi B^2 / 4) + 4 V / B (liner area pi B x, with x = V / (pi B^2/4)).
    """
    return 2.0 * np.pi * bore_m**2 / 4.0 + 4.0 * np.asarray(volume_m3, dtype=np.float64) / bore_m


def compression_work_j(
    geometry: CylinderGeometry, crank_deg: npt.ArrayLike, pressure_pa: npt.ArrayLike
) -> float:
    """Work done on the charge during compression, W = -integral p dV from intake BDC (-180 deg)
    to firing TDC (0 deg) [J], trapezoid rule on the given samples (Heywood Eq. 2.19)."""
    from pipelines.core.geometry import cylinder_volume_m3

    phi = np.asarray(crank_deg, dtype=np.float64)
    sel = (phi >= -180.0) & (phi <= 0.0)
    v = cylinder_volume_m3(geometry, phi[sel])
    return float(-np.trapezoid(np.asarray(pressure_pa, dtype=np.float64)[sel], v))
