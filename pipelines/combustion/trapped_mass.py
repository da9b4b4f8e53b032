"""Trapped mass and IVC temperature of one measurement (docs/method.md §6.3a, "Trapped mass").

The heat-release analysis needs the trapped mass m (single zone, ideal gas, T = p V / (m R)).
At IVC the cylinder holds the intake charge of the cycle plus the residual gas of the one before;
with a logged intake air mass flow (``emissions.csv`` ``air_g_per_s``) that mass follows from the
flows, and the IVC temperature from the ideal-gas law at IVC (Heywood, *Internal Combustion
Engine Fundamentals*, 2nd ed. 2018, §2.10 and §6.4; the "trapped mass from the air flow" of the
indicating systems):

- air per cylinder and cycle (four-stroke, one intake event per cylinder every 2 revolutions):
  m_air = m_dot_air / (z N / 120) [kg], N in rpm, z cylinders;
- the premixed fuel enters with the air and is trapped with it: the gas of a dual-fuel blend
  (port-injected or fumigated LPG), m_gas = m_dot_gas / (z N / 120); the diesel is injected
  directly after IVC and is *not* part of the trapped mass at IVC;
- external EGR, when logged (``emissions.csv`` ``egr_pct``, the EGR rate as Heywood ch. 4
  defines it: the EGR mass as a percentage of the intake mixture, m_egr / (m_air + m_gas + m_egr)):
  the intake mixture m_i = (m_air + m_gas) / (1 - egr);
- the residual gas x_r, a mass fraction of the trapped charge (the analysis's
  ``DEFAULT_RESIDUAL_FRACTION``, 3 %, Heywood §6.4): m = m_i / (1 - x_r);
- T_ivc = p_ivc V_ivc / (m R_u) with R_u the gas constant of the analysis's unburned charge
  (air, burned gas and the premixed gas, whose lower R takes about 0.8 % off R_u at 2 % LPG by
  mass; the heat-release kernel takes the trapped mass as p_ivc V_ivc / (R_u T_ivc) with the
  same R_u).

Without a logged air flow the trapped mass is p_ivc V_ivc / (R_u T_ivc) with T_ivc assumed (the
intake air temperature, or a configured IVC temperature).

Plausibility: :data:`pipelines.bench.plausibility.IVC_TEMPERATURE_BAND_K`. A naturally aspirated or turbocharged-intercooled
engine closes its inlet valve with the charge a little warmer than the manifold: the manifold air
(about ambient to 60 C after an intercooler, 280-335 K) heated by the hot walls and ports and mixed
with some 3-10 % of residual gas at 700-1000 K gives T_ivc about 300-400 K (Heywood §6.4,
residual fractions and charge temperatures; the synthetic bench's T_ivc is SYNTH_RANGE). A
value below 280 K (colder than any intake) or above 450 K (more than 100 K above a warm
intake: the air flow under-reads, EGR is recirculated but not logged, or the speed or cylinders
are wrong) is refused (rule ``implausible-ivc-temperature``,
:func:`pipelines.bench.plausibility.check_ivc_temperature_k`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pipelines.combustion.heat_release import window_indices
from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3
from pipelines.core.thermodynamics import trapped_mass_kg

SOURCE_AIR_FLOW = "air_flow"
"""``trapped_mass_source``: from the logged air flow (and gas flow, EGR) by the ideal-gas law."""
SOURCE_ASSUMED_T_IVC = "assumed_t_ivc"
"""``trapped_mass_source``: T_ivc assumed (the intake air temperature), m = p V / (R T_ivc)."""
SOURCE_CONFIGURED_T_IVC = "configured_t_ivc"
"""``trapped_mass_source``: T_ivc given by the analysis settings (``ivc_temperature_k``)."""


@dataclass(frozen=True)
class TrappedCharge:
    """The trapped charge of one measurement (per cylinder and cycle).

    ``trapped_mass_kg`` the charge at IVC, ``t_ivc_k`` its temperature, ``air_mass_kg`` /
    ``premixed_fuel_mass_kg`` / ``egr_mass_kg`` / ``residual_mass_kg`` its parts (NaN when not
    from the flows), ``source`` one of :data:`SOURCE_AIR_FLOW`, :data:`SOURCE_ASSUMED_T_IVC`,
    :data:`SOURCE_CONFIGURED_T_IVC`."""

    trapped_mass_kg: float
    t_ivc_k: float
    source: str
    air_mass_kg: float = math.nan
    premixed_fuel_mass_kg: float = math.nan
    egr_mass_kg: float = math.nan
    residual_mass_kg: float = math.nan


def per_cycle_mass_kg(mass_flow_g_per_s: float, speed_rpm: float, cylinders: int) -> float:
    """Mass per cylinder and cycle of a four-stroke [kg]: m_dot / (z N / 120), m_dot in g/s."""
    if not (speed_rpm > 0 and cylinders > 0):
        raise ValueError(f"speed {speed_rpm} rpm and cylinders {cylinders} must be positive")
    return mass_flow_g_per_s * 1e-3 / (cylinders * speed_rpm / 120.0)


def trapped_charge_from_air_flow(
    air_g_per_s: float,
    *,
    speed_rpm: float,
    cylinders: int,
    pressure_ivc_pa: float,
    volume_ivc_m3: float,
    gas_constant_j_per_kgk: float,
    residual_fraction: float,
    premixed_fuel_g_per_s: float = 0.0,
    egr_pct: float = 0.0,
) -> TrappedCharge:
    """Trapped mass and T_ivc from the logged flows (module docstring):
    m = (m_air + m_gas) / (1 - egr) / (1 - x_r), T_ivc = p_ivc V_ivc / (m R_u).

    ``premixed_fuel_g_per_s``: the fuel that enters with the air (the gas of a dual-fuel blend;
    never the directly injected diesel); ``egr_pct``: the EGR rate, % of the intake mixture;
    ``residual_fraction``: of the trapped charge. Raises ValueError for a non-positive air flow
    or an EGR rate or residual fraction outside [0, 1)."""
    if not (math.isfinite(air_g_per_s) and air_g_per_s > 0):
        raise ValueError(f"air flow {air_g_per_s} g/s must be positive and finite")
    if not (0.0 <= egr_pct < 100.0):
        raise ValueError(f"EGR rate {egr_pct} % must lie in [0, 100)")
    if not (0.0 <= residual_fraction < 1.0):
        raise ValueError(f"residual fraction {residual_fraction} must lie in [0, 1)")
    m_air = per_cycle_mass_kg(air_g_per_s, speed_rpm, cylinders)
    gas = premixed_fuel_g_per_s if math.isfinite(premixed_fuel_g_per_s) else 0.0
    m_gas = per_cycle_mass_kg(max(gas, 0.0), speed_rpm, cylinders)
    m_intake = (m_air + m_gas) / (1.0 - egr_pct / 100.0)
    mass = m_intake / (1.0 - residual_fraction)
    return TrappedCharge(
        trapped_mass_kg=mass,
        t_ivc_k=pressure_ivc_pa * volume_ivc_m3 / (mass * gas_constant_j_per_kgk),
        source=SOURCE_AIR_FLOW,
        air_mass_kg=m_air,
        premixed_fuel_mass_kg=m_gas,
        egr_mass_kg=m_intake - m_air - m_gas,
        residual_mass_kg=mass - m_intake,
    )


def trapped_charge_from_temperature(
    t_ivc_k: float,
    *,
    pressure_ivc_pa: float,
    volume_ivc_m3: float,
    gas_constant_j_per_kgk: float,
    source: str = SOURCE_ASSUMED_T_IVC,
) -> TrappedCharge:
    """The trapped mass m = p_ivc V_ivc / (R_u T_ivc) of an assumed (or configured) T_ivc."""
    return TrappedCharge(
        trapped_mass_kg=trapped_mass_kg(
            pressure_ivc_pa, volume_ivc_m3, t_ivc_k, gas_constant_j_per_kgk
        ),
        t_ivc_k=t_ivc_k,
        source=source,
    )


def burned_gas_fraction(residual_fraction: float, egr_pct: float) -> float:
    """Burned-gas mass fraction of the trapped charge: the residual plus the EGR of the intake
    mixture, x_r + (1 - x_r) egr (the composition of the unburned charge)."""
    return residual_fraction + (1.0 - residual_fraction) * egr_pct / 100.0


def ivc_state(
    crank_deg: npt.ArrayLike, pressure_pa: npt.ArrayLike, geometry: CylinderGeometry, ivc_deg: float
) -> tuple[float, float]:
    """(p_ivc [Pa], V_ivc [m^3]): the pressure at the analysis's IVC grid point (the one
    :func:`pipelines.combustion.heat_release.window_indices` gives the kernel), averaged over
    the cycles of ``pressure_pa`` ``(n,)`` or ``(cycles, n)``, and the volume there. The mean
    over cycles of the per-cycle trapped mass p_ivc V_ivc / (R T_ivc) is then the mass of the
    mean p_ivc."""
    phi = np.asarray(crank_deg, dtype=np.float64)
    i0, _ = window_indices(phi, ivc_deg, ivc_deg + 1.0)  # the IVC index of [IVC, EVO]
    p = np.atleast_2d(np.asarray(pressure_pa, dtype=np.float64))
    return float(np.mean(p[:, i0])), float(cylinder_volume_m3(geometry, phi[i0]))


def measurement_trapped_charge(
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    geometry: CylinderGeometry,
    *,
    speed_rpm: float,
    cylinders: int,
    intake_temperature_k: float,
    gas_constant_j_per_kgk: float,
    residual_fraction: float,
    ivc_deg: float,
    configured_t_ivc_k: float | None = None,
    air_g_per_s: float | None = None,
    premixed_fuel_g_per_s: float = 0.0,
    egr_pct: float = 0.0,
) -> TrappedCharge:
    """The trapped charge of one measurement: a configured T_ivc first (an explicit setting),
    else the logged air flow (:func:`trapped_charge_from_air_flow`), else the intake
    temperature as T_ivc (:data:`SOURCE_ASSUMED_T_IVC`). ``residual_fraction`` of the trapped
    charge, without the EGR (given apart as ``egr_pct``)."""
    p_ivc, v_ivc = ivc_state(crank_deg, pressure_pa, geometry, ivc_deg)
    if configured_t_ivc_k is not None:
        return trapped_charge_from_temperature(
            configured_t_ivc_k,
            pressure_ivc_pa=p_ivc,
            volume_ivc_m3=v_ivc,
            gas_constant_j_per_kgk=gas_constant_j_per_kgk,
            source=SOURCE_CONFIGURED_T_IVC,
        )
    if air_g_per_s is not None and math.isfinite(air_g_per_s):
        return trapped_charge_from_air_flow(
            air_g_per_s,
            speed_rpm=speed_rpm,
            cylinders=cylinders,
            pressure_ivc_pa=p_ivc,
            volume_ivc_m3=v_ivc,
            gas_constant_j_per_kgk=gas_constant_j_per_kgk,
            residual_fraction=residual_fraction,
            premixed_fuel_g_per_s=premixed_fuel_g_per_s,
            egr_pct=egr_pct,
        )
    return trapped_charge_from_temperature(
        intake_temperature_k,
        pressure_ivc_pa=p_ivc,
        volume_ivc_m3=v_ivc,
        gas_constant_j_per_kgk=gas_constant_j_per_kgk,
    )
