"""How the synthetic bench's fuel burns: a pilot and a main injection, each ignited after its own
delay, and the fumigated gas burnt by the diesel's flames and by flame propagation, with the
share it leaves unburnt.

- Injection (assumed ECU map of a pump-injector engine): main start -4 - 4 (N - 1300)/1000
  - 1.5 T/145 deg; pilot 10 + (N - 1300)/1000 deg (8-12) before it with 11 - 3 T/145 % (8-12 %)
  of the diesel.
- Ignition delay: Hardenberg & Hase (SAE 790493; Heywood Eq. 10.37) at the cylinder state of
  each crank angle after the start of injection (polytrope n 1.35 from IVC), integrated by
  Livengood & Wu (1955) until the integral of dphi/tau reaches 1. The main delay is shortened by the pilot's
  products to :data:`PILOT_MAIN_DELAY_FACTOR` of it (assumed). The gas lengthens both delays by
  (1 + SR) (assumed; the admitted gas lengthens the pilot's delay, Karim, J. Eng. Gas Turbines
  Power 125 (2003) 827).
- Burn: pilot Wiebe (7 deg, m 2); main premixed Wiebe (6 deg, m 2, 10 % of the main diesel) and
  diffusion Wiebe ((35 + 25 T/145 + 8 (N - 1300)/1000) deg, m 1) (Wiebe 1970; double Wiebe of
  Miyamoto et al., SAE 850107); the gas in the diesel's reaction zone burns with the main
  diesel, the rest by a flame of its own (Wiebe, m 1.5, duration (B/2)/S_T at S_T = S_L + u',
  u' = 0.5 S_p; Heywood §8.4, §9.3; 20-80 deg).
- Unburned gas: u = c_q + (1 - c_q)(1 - f_zone)(1 - eta_flame) with the crevice share c_q 1.5 %
  (Heywood §11.4.3, assumed value), the diesel's zone f_zone = 1 - exp(-12 phi_diesel) (assumed)
  and bulk burning eta_flame = S_L^2 / (S_L^2 + S_lim^2), S_lim 0.15 m/s (a flame slower than
  that quenches in the engine's turbulence: bulk quenching at lean mixtures; assumed value).
  S_L by Gülder (SAE 841000): S_L0 = W phi^eta exp(-xi (phi - 1.075)^2), S_L = S_L0 (T/300)^alpha
  (p/1 atm)^beta (1 - 2.1 Y_dil) (the dilution term of Metghalchi & Keck, Combust. Flame 48
  (1982) 191).
- Diesel's own incomplete combustion (overlean spray edges, assumed): 0.3 % + 1.2 % exp(-phi/0.12)
  of the diesel, 60 % of it leaving as CO, 40 % as HC; of the gas left unburnt, 25 % leaves
  partly oxidised as CO (assumed; CO of the quench layers, Heywood §11.3-11.4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3
from pipelines.core.units import PA_PER_BAR
from pipelines.synthetic.bench_fuels import DIESEL, BenchFuel
from pipelines.synthetic.engine_model import wiebe_rate_per_deg

FloatArray = npt.NDArray[np.float64]

CETANE_NUMBER = 51.0
"""Cetane number of the diesel (EN 590 minimum)."""
PILOT_MAIN_DELAY_FACTOR = 0.5
CREVICE_SHARE = 0.015
ZONE_CONSTANT = 12.0
LIMIT_FLAME_SPEED_M_PER_S = 0.15
GAS_CO_SHARE = 0.25
DIESEL_CO_SHARE = 0.6
GULDER = {
    # W [m/s], eta, xi, alpha, beta (Gülder, SAE 841000, Table 1)
    "C3H8": (0.446, 0.12, 4.95, 1.77, -0.20),
    "CH4": (0.422, 0.15, 5.18, 2.00, -0.50),
}
"""Gülder's constants; other species take propane's (butane, DME: assumed alike) except
hydrogen (W 2.0 m/s, assumed: about 6x propane's speed)."""


def _gulder(species: str) -> tuple[float, float, float, float, float]:
    if species == "H2":
        return (2.0, 0.12, 1.5, 1.77, -0.20)
    return GULDER.get(species, GULDER["C3H8"])


def laminar_flame_speed_m_per_s(
    gas: BenchFuel, phi: float, t_k: float, p_pa: float, dilution: float
) -> float:
    """Gülder's S_L of the gas (its species mass-weighted) at phi, T, p and burned-gas dilution."""
    if not phi > 0.0:
        return 0.0
    s = 0.0
    for sp, y in gas.species_mass_fractions.items():
        if sp in ("N2", "CO2"):
            continue
        w, eta, xi, a, b = _gulder(sp)
        s0 = w * phi**eta * math.exp(-xi * (phi - 1.075) ** 2)
        s += y * s0 * (t_k / 300.0) ** a * (p_pa / 101325.0) ** b
    return max(s * (1.0 - 2.1 * dilution), 0.0)


def hardenberg_hase_delay_deg(speed_rpm: float, stroke_m: float, p_pa: float, t_k: float) -> float:
    """Ignition delay [crank deg] of Hardenberg and Hase (SAE 790493; Heywood Eq. 10.37) at the
    cylinder state p, T: (0.36 + 0.22 Sp) exp[E_A (1/(R T) - 1/17190) (21.2/(p - 12.4))^0.63],
    E_A = 618840/(CN + 25) J/mol, p in bar."""
    sp = 2.0 * stroke_m * speed_rpm / 60.0
    ea = 618840.0 / (CETANE_NUMBER + 25.0)
    p_bar = max(p_pa / PA_PER_BAR, 13.0)
    return float(
        (0.36 + 0.22 * sp)
        * np.exp(ea * (1.0 / (8.3143 * t_k) - 1.0 / 17190.0) * (21.2 / (p_bar - 12.4)) ** 0.63)
    )


@dataclass(frozen=True)
class Wiebe:
    start_deg: float
    duration_deg: float
    shape: float
    share: float
    """Share of the cycle's released heat."""


@dataclass(frozen=True)
class BurnPlan:
    """The combustion of one operating point x fuel (module docstring)."""

    soi_pilot_deg: float
    soi_main_deg: float
    pilot_fuel_fraction: float
    soc_pilot_deg: float
    soc_main_deg: float
    events: tuple[Wiebe, ...]
    """pilot, main premixed, main diffusion, gas flame."""
    diesel_unburned_share: float
    gas_unburned_share: float
    gas_zone_share: float
    gas_flame_burned_share: float
    laminar_flame_speed_m_per_s: float
    co_energy_share: float
    """Fuel energy left as CO (of all the fuel's energy)."""
    hc_energy_share: float
    diesel_co_share: float
    """Share of all the fuel's energy that was diesel turned into CO (its carbon leaves as CO)."""
    diesel_hc_share: float
    gas_co_share: float
    gas_hc_share: float
    combustion_efficiency: float
    lpg_energy_share: float

    @property
    def start_deg(self) -> float:
        return self.soc_pilot_deg

    def unit_hrr_per_deg(self, crank_deg: npt.ArrayLike) -> FloatArray:
        """dQ/dphi of a cycle releasing 1 J in all [1/deg]."""
        phi = np.asarray(crank_deg, dtype=np.float64)
        out = np.zeros(np.broadcast(phi).shape)
        for w in self.events:
            if w.share > 0.0:
                out = out + w.share * wiebe_rate_per_deg(phi, w.start_deg, w.duration_deg, w.shape)
        return out


def _livengood_wu_delay_deg(
    geometry: CylinderGeometry, speed_rpm: float, ivc_deg: float, p_ivc: float, t_ivc: float,
    soi_deg: float, factor: float,
) -> float:  # fmt: skip
    """Ignition delay from ``soi_deg`` by the Livengood-Wu integral (Livengood & Wu, 5th Symp.
    (Int.) on Combustion, 1955): ignition where the integral of dphi / tau(p, T) from SOI reaches
    1, tau = ``factor`` x Hardenberg-Hase at the polytrope state of each angle (0.1 deg steps),
    so that an early injection into a colder charge waits for the compression."""
    phi = soi_deg + 0.1 * np.arange(1, 601)
    r = cylinder_volume_m3(geometry, ivc_deg) / cylinder_volume_m3(geometry, phi)
    p, t = p_ivc * r**1.35, t_ivc * r**0.35
    tau = (
        np.array(
            [
                hardenberg_hase_delay_deg(speed_rpm, geometry.stroke_m, pi, ti)
                for pi, ti in zip(p, t, strict=True)
            ]
        )
        * factor
    )
    integral = np.cumsum(0.1 / tau)
    i = int(np.searchsorted(integral, 1.0))
    return float(phi[min(i, phi.size - 1)] - soi_deg)


def _polytrope_state(
    geometry: CylinderGeometry, ivc_deg: float, p_ivc: float, t_ivc: float, at_deg: float
) -> tuple[float, float]:
    r = float(cylinder_volume_m3(geometry, ivc_deg) / cylinder_volume_m3(geometry, at_deg))
    return p_ivc * r**1.35, t_ivc * r**0.35


def burn_plan(
    geometry: CylinderGeometry,
    speed_rpm: float,
    torque_nm: float,
    sr: float,
    *,
    ivc_deg: float,
    p_ivc_pa: float,
    t_ivc_k: float,
    phi_diesel: float,
    phi_gas: float,
    dilution: float,
    gas: BenchFuel | None,
) -> BurnPlan:
    """The injections, delays, burn events and unburned shares of an OP (module docstring).
    ``phi_diesel``, ``phi_gas``: each fuel's equivalence ratio against the trapped air."""
    load = max(torque_nm, 0.0) / 145.0
    dn = (speed_rpm - 1300.0) / 1000.0
    soi_main = -4.0 - 4.0 * dn - 1.5 * load
    dwell = float(np.clip(10.0 + dn, 8.0, 12.0))
    soi_pilot = soi_main - dwell
    pilot_frac = float(np.clip(0.11 - 0.03 * load, 0.08, 0.12))
    gas_factor = 1.0 + (sr if gas is not None else 0.0)
    id_pilot = _livengood_wu_delay_deg(
        geometry, speed_rpm, ivc_deg, p_ivc_pa, t_ivc_k, soi_pilot, gas_factor
    )
    id_main = _livengood_wu_delay_deg(
        geometry, speed_rpm, ivc_deg, p_ivc_pa, t_ivc_k, soi_main,
        gas_factor * PILOT_MAIN_DELAY_FACTOR,
    )  # fmt: skip
    soc_pilot = soi_pilot + id_pilot
    soc_main = max(soi_main + id_main, soc_pilot + 3.0)
    # unburned shares and the energy left as CO and HC
    u_d = 0.003 + 0.012 * math.exp(-(phi_diesel + phi_gas) / 0.12)
    s_l = 0.0
    u_g = 0.0
    f_zone = 1.0
    eta_flame = 0.0
    if gas is not None and sr > 0.0:
        p_s, t_s = _polytrope_state(geometry, ivc_deg, p_ivc_pa, t_ivc_k, soc_main)
        s_l = laminar_flame_speed_m_per_s(gas, phi_gas, t_s, p_s, dilution)
        eta_flame = s_l**2 / (s_l**2 + LIMIT_FLAME_SPEED_M_PER_S**2)
        f_zone = 1.0 - math.exp(-ZONE_CONSTANT * phi_diesel)
        u_g = CREVICE_SHARE + (1.0 - CREVICE_SHARE) * (1.0 - f_zone) * (1.0 - eta_flame)
    sr_g = sr if gas is not None else 0.0
    # a gas carbon-free (hydrogen) leaves H2, no CO
    gas_co = GAS_CO_SHARE if gas is not None and gas.carbon_mass_fraction > 0.0 else 0.0
    co_d = (1.0 - sr_g) * u_d * DIESEL_CO_SHARE
    hc_d = (1.0 - sr_g) * u_d * (1.0 - DIESEL_CO_SHARE)
    co_g = sr_g * u_g * gas_co
    hc_g = sr_g * u_g * (1.0 - gas_co)
    # energy still in the CO: 283 kJ/mol CO over the fuel's LHV per mol of carbon
    co_left = 0.0
    if co_d > 0:
        co_left += co_d * _co_energy_fraction_diesel()
    if co_g > 0 and gas is not None:
        co_left += co_g * 283.0e3 / (gas.lhv_j_per_kg * 12.011e-3 / gas.carbon_mass_fraction)
    lost = co_left + hc_d + hc_g
    eta_c = 1.0 - lost
    # heat shares of the events
    q_d = (1.0 - sr_g) * (1.0 - u_d)
    q_g = sr_g * (1.0 - u_g) if sr_g > 0 else 0.0
    burnt = q_d + q_g
    q_g_zone = q_g * (f_zone / max(f_zone + (1.0 - f_zone) * eta_flame, 1e-12)) if q_g else 0.0
    q_g_flame = q_g - q_g_zone
    main = q_d * (1.0 - pilot_frac) + q_g_zone
    sp = 2.0 * geometry.stroke_m * speed_rpm / 60.0
    s_t = s_l + 0.5 * sp
    flame_deg = float(np.clip(6.0 * speed_rpm * 0.5 * geometry.bore_m / s_t, 20.0, 80.0))
    events = (
        Wiebe(soc_pilot, 7.0, 2.0, q_d * pilot_frac / burnt),
        Wiebe(soc_main, 6.0, 2.0, 0.10 * main / burnt),
        Wiebe(soc_main, 35.0 + 25.0 * load + 8.0 * dn, 1.0, 0.90 * main / burnt),
        Wiebe(soc_main, flame_deg, 1.5, q_g_flame / burnt),
    )
    return BurnPlan(
        soi_pilot_deg=soi_pilot,
        soi_main_deg=soi_main,
        pilot_fuel_fraction=pilot_frac,
        soc_pilot_deg=soc_pilot,
        soc_main_deg=soc_main,
        events=events,
        diesel_unburned_share=u_d,
        gas_unburned_share=u_g,
        gas_zone_share=f_zone,
        gas_flame_burned_share=eta_flame,
        laminar_flame_speed_m_per_s=s_l,
        co_energy_share=co_left,
        hc_energy_share=hc_d + hc_g,
        diesel_co_share=co_d,
        diesel_hc_share=hc_d,
        gas_co_share=co_g,
        gas_hc_share=hc_g,
        combustion_efficiency=eta_c,
        lpg_energy_share=sr,
    )


def _co_energy_fraction_diesel() -> float:
    """283 kJ/mol CO over diesel's LHV per mol of carbon (42.91 MJ/kg, w_C 0.869)."""
    return 283.0e3 / (DIESEL.lhv_j_per_kg * 12.011e-3 / DIESEL.carbon_mass_fraction)
