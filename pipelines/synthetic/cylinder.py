"""The synthetic bench's own cylinder model: the first law of the closed cycle with Cantera
caloric tables (:mod:`.thermo`), Hohenberg wall heat to three walls of their own temperatures,
and blow-by through the rings, integrated in temperature and mass (RK4, fixed crank step).

First law of the cylinder charge, sensible energies referred to 298.15 K (the fuel's chemical
energy enters as the heat release dQ; a mass dm_bb leaves with its enthalpy):

    m c_v dT = dQ - p dV - dQ_w - R T dm_bb - m (u_s,b - u_s,u) dx,     dm = -dm_bb

with u_s, c_v and R mixed by the burned mass fraction x (x_IVC = residual + EGR, rising with the
heat released towards 1 for complete combustion), p = m R T / V. The fuel mass injected is not
added to the charge (2-6 % of it; a stated simplification of this bench).

- Wall heat: Hohenberg, SAE 790825: h = 130 V^-0.06 (p/bar)^0.8 T^-0.4 (S_p + 1.4)^0.8
  [W/(m^2 K)], V in m^3; dQ_w/dphi = h sum_i A_i (T - T_i) / (6 N) over the head (bore area), the
  piston (bore area x 1.3 for the bowl, assumed) and the liner (4 V / B).
- Blow-by: compressible flow through an effective ring-gap area (Heywood, *Internal Combustion
  Engine Fundamentals*, App. C, orifice flow; ring-pack flow after Namazian & Heywood, SAE
  820088) into a crankcase at 1.0 bar. :data:`BLOWBY_AREA_M2` gives about 0.5 % of the trapped
  mass per cycle at full load, within the 0.5-1 % Heywood §8.6 gives for engines in service.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import numpy.typing as npt

from pipelines.core.geometry import (
    CylinderGeometry,
    cylinder_volume_derivative_m3_per_deg,
    cylinder_volume_m3,
)
from pipelines.synthetic import engine_model as cm
from pipelines.synthetic.thermo import DT_K, T0_K, CaloricTables

FloatArray = npt.NDArray[np.float64]

BLOWBY_AREA_M2 = 0.07e-6
"""Effective blow-by area, discharge coefficient included (assumed, 0.07 mm^2)."""
CRANKCASE_PA = 1.0e5
BLOWBY_GAMMA = 1.35
"""Ratio of specific heats of the blow-by flow (its mass is 0.5 % of the charge: a fixed value
moves the energy it carries by well under 1e-4 of the fuel heat)."""
_CRIT = (2.0 / (BLOWBY_GAMMA + 1.0)) ** (BLOWBY_GAMMA / (BLOWBY_GAMMA - 1.0))
_CHOKED = np.sqrt(BLOWBY_GAMMA) * (2.0 / (BLOWBY_GAMMA + 1.0)) ** (
    (BLOWBY_GAMMA + 1.0) / (2.0 * (BLOWBY_GAMMA - 1.0))
)
HOHENBERG_C = 130.0
PISTON_AREA_FACTOR = 1.3
"""Piston crown area over the bore area (a re-entrant bowl; assumed)."""


@dataclass(frozen=True)
class WallTemperatures:
    """Head, piston and liner temperatures [K]."""

    head_k: float
    piston_k: float
    liner_k: float


def wall_temperatures(load_fraction: float, *, motored: bool = False) -> WallTemperatures:
    """Component temperatures rising with load (assumed within the measured ranges Heywood §12.6
    reports for water-cooled diesels: piston crown 480-600 K, fire deck 450-520 K, liner top
    390-440 K): head 455 + 55 L, piston 490 + 100 L, liner 395 + 40 L with L = BMEP / 18 bar
    clipped to 0-1; motored: 400, 410, 380 K."""
    if motored:
        return WallTemperatures(400.0, 410.0, 380.0)
    load = float(np.clip(load_fraction, 0.0, 1.0))
    return WallTemperatures(455.0 + 55.0 * load, 490.0 + 100.0 * load, 395.0 + 40.0 * load)


@numba.njit(cache=True, fastmath=True)
def _rhs(t, m, v, vfac, dv, q, x, dx, tab, r_u, r_b, area_end, bore, walls, hoh, s_per_deg, a_bb):  # type: ignore[no-untyped-def]
    r = r_u + x * (r_b - r_u)
    p = m * r * t / v
    f = (t - T0_K) / DT_K
    i = int(f)
    if i < 0:
        i = 0
    elif i > tab.shape[1] - 2:
        i = tab.shape[1] - 2
    w = f - i
    us_u = tab[0, i] + w * (tab[0, i + 1] - tab[0, i])
    cv_u = tab[1, i] + w * (tab[1, i + 1] - tab[1, i])
    us_b = tab[2, i] + w * (tab[2, i + 1] - tab[2, i])
    cv_b = tab[3, i] + w * (tab[3, i + 1] - tab[3, i])
    cv = cv_u + x * (cv_b - cv_u)
    h = hoh * vfac * np.exp(0.8 * np.log(p * 1e-5) - 0.4 * np.log(t))
    a_liner = 4.0 * v / bore
    qw = (
        h
        * (
            area_end * (t - walls[0])
            + PISTON_AREA_FACTOR * area_end * (t - walls[1])
            + a_liner * (t - walls[2])
        )
        * s_per_deg
    )
    # compressible orifice flow into the crankcase (Heywood App. C), gamma BLOWBY_GAMMA
    g = BLOWBY_GAMMA
    pr = CRANKCASE_PA / p
    if pr >= 1.0:
        mdot = 0.0
    elif pr <= _CRIT:
        mdot = a_bb * p / np.sqrt(r * t) * _CHOKED
    else:
        mdot = (
            a_bb
            * p
            / np.sqrt(r * t)
            * pr ** (1.0 / g)
            * np.sqrt(2.0 * g / (g - 1.0) * (1.0 - pr ** ((g - 1.0) / g)))
        )
    mbb = mdot * s_per_deg
    dt = (q - p * dv - qw - r * t * mbb - m * (us_b - us_u) * dx) / (m * cv)
    return dt, -mbb, qw, p


@numba.njit(cache=True, fastmath=True)
def _rk4(
    t0,
    m0,
    v,
    vf,
    dv,
    vm,
    vfm,
    dvm,
    hrr,
    xb,
    dxb,
    h,
    tab,
    r_u,
    r_b,
    area_end,
    bore,
    walls,
    hoh,
    s_per_deg,
    a_bb,
):  # type: ignore[no-untyped-def]
    n_cyc, n = hrr.shape
    p_out = np.empty((n_cyc, n))
    t_out = np.empty((n_cyc, n))
    m_out = np.empty((n_cyc, n))
    qw_out = np.empty((n_cyc, n))
    bb_out = np.empty((n_cyc, n))
    for c in range(n_cyc):
        t = t0[c]
        m = m0[c]
        for i in range(n):
            k1t, k1m, qw, p = _rhs(
                t, m, v[i], vf[i], dv[i], hrr[c, i], xb[c, i], dxb[c, i], tab, r_u, r_b, area_end,
                bore, walls, hoh, s_per_deg, a_bb,
            )  # fmt: skip
            p_out[c, i] = p
            t_out[c, i] = t
            m_out[c, i] = m
            qw_out[c, i] = qw
            bb_out[c, i] = -k1m
            if i == n - 1:
                break
            qq = 0.5 * (hrr[c, i] + hrr[c, i + 1])
            xx = 0.5 * (xb[c, i] + xb[c, i + 1])
            dd = 0.5 * (dxb[c, i] + dxb[c, i + 1])
            k2t, k2m, _, _ = _rhs(
                t + 0.5 * h * k1t, m + 0.5 * h * k1m, vm[i], vfm[i], dvm[i], qq, xx, dd, tab, r_u, r_b,
                area_end, bore, walls, hoh, s_per_deg, a_bb,
            )  # fmt: skip
            k3t, k3m, _, _ = _rhs(
                t + 0.5 * h * k2t, m + 0.5 * h * k2m, vm[i], vfm[i], dvm[i], qq, xx, dd, tab, r_u, r_b,
                area_end, bore, walls, hoh, s_per_deg, a_bb,
            )  # fmt: skip
            k4t, k4m, _, _ = _rhs(
                t + h * k3t, m + h * k3m, v[i + 1], vf[i + 1], dv[i + 1], hrr[c, i + 1], xb[c, i + 1],
                dxb[c, i + 1], tab, r_u, r_b, area_end, bore, walls, hoh, s_per_deg, a_bb,
            )  # fmt: skip
            t = t + h / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
            m = m + h / 6.0 * (k1m + 2.0 * k2m + 2.0 * k3m + k4m)
    return p_out, t_out, m_out, qw_out, bb_out


@dataclass(frozen=True)
class BenchCycleResult:
    """The closed cycle of :func:`simulate_bench_closed_cycle`, arrays (cycles x angles)."""

    crank_deg: FloatArray
    pressure_pa: FloatArray
    temperature_k: FloatArray
    mass_kg: FloatArray
    burned_fraction: FloatArray
    wall_heat_j_per_deg: FloatArray
    blowby_kg_per_deg: FloatArray
    trapped_mass_kg: FloatArray


def simulate_bench_closed_cycle(
    geometry: CylinderGeometry,
    crank_deg: FloatArray,
    p_ivc_pa: npt.ArrayLike,
    t_ivc_k: npt.ArrayLike,
    fuel_hrr_j_per_deg: npt.ArrayLike,
    speed_rpm: float,
    tables: CaloricTables,
    walls: WallTemperatures,
    *,
    charge_fuel_energy_j: npt.ArrayLike = 1.0,
    blowby_area_m2: float = BLOWBY_AREA_M2,
) -> BenchCycleResult:
    """Integrate the closed cycle (uniform ``crank_deg`` from IVC) for every row of
    ``fuel_hrr_j_per_deg`` (the heat the fuel releases, J/deg; (k, n) or (n,)).

    ``charge_fuel_energy_j``: the chemical energy of all fuel of each cycle (x = x_IVC + (1 -
    x_IVC) Q(phi)/E, so a cycle that burns a share of its fuel ends with that share of
    unburned charge). The trapped mass is p V / (R_u T) at IVC."""
    phi = np.asarray(crank_deg, dtype=np.float64)
    h = float(phi[1] - phi[0])
    hrr = np.atleast_2d(np.asarray(fuel_hrr_j_per_deg, dtype=np.float64))
    k = hrr.shape[0]
    p0 = np.broadcast_to(np.asarray(p_ivc_pa, dtype=np.float64), (k,))
    t0 = np.broadcast_to(np.asarray(t_ivc_k, dtype=np.float64), (k,)).copy()
    energy = np.broadcast_to(np.asarray(charge_fuel_energy_j, dtype=np.float64), (k,))
    v = cylinder_volume_m3(geometry, phi)
    dv = cylinder_volume_derivative_m3_per_deg(geometry, phi)
    mid = phi[:-1] + 0.5 * h
    vm = np.append(cylinder_volume_m3(geometry, mid), 0.0)
    dvm = np.append(cylinder_volume_derivative_m3_per_deg(geometry, mid), 0.0)
    tab, r_u, r_b = tables.kernel_arrays()
    x0 = tables.x_ivc
    r0 = r_u + x0 * (r_b - r_u)
    m0 = p0 * v[0] / (r0 * t0)
    cum = np.concatenate(
        [np.zeros((k, 1)), np.cumsum(0.5 * h * (hrr[:, 1:] + hrr[:, :-1]), axis=1)], axis=1
    )
    scale = np.where(energy > 0.0, (1.0 - x0) / np.where(energy > 0, energy, 1.0), 0.0)[:, None]
    xb = np.minimum(x0 + cum * scale, 1.0)
    dxb = hrr * scale
    sp = 2.0 * geometry.stroke_m * speed_rpm / 60.0
    hoh = HOHENBERG_C * (sp + 1.4) ** 0.8
    area_end = 0.25 * np.pi * geometry.bore_m**2
    w = np.array([walls.head_k, walls.piston_k, walls.liner_k])
    vm[-1] = v[-1]
    vf, vfm = v**-0.06, vm**-0.06
    tail = (h, tab, r_u, r_b, area_end, geometry.bore_m, w, hoh, 1.0 / (6.0 * speed_rpm))
    # the cycles share their compression until the first heat when they share the IVC state:
    # integrate that part once (the same arithmetic, so the same numbers) and go on from there
    fired = np.flatnonzero(np.any(hrr != 0.0, axis=0))
    i_s = int(fired[0]) if fired.size else phi.size - 1
    if k > 1 and i_s > 0 and np.all(p0 == p0[0]) and np.all(t0 == t0[0]):
        c = np.ascontiguousarray
        j = i_s + 1
        head = _rk4(
            t0[:1], m0[:1], v[:j], vf[:j], dv[:j], vm[:j], vfm[:j], dvm[:j], c(hrr[:1, :j]),
            c(xb[:1, :j]), c(dxb[:1, :j]), *tail, blowby_area_m2,
        )  # fmt: skip
        rest = _rk4(
            np.full(k, head[1][0, -1]), np.full(k, head[2][0, -1]), v[i_s:], vf[i_s:], dv[i_s:],
            vm[i_s:], vfm[i_s:], dvm[i_s:], c(hrr[:, i_s:]), c(xb[:, i_s:]), c(dxb[:, i_s:]),
            *tail, blowby_area_m2,
        )  # fmt: skip
        p, t, m, qw, bb = (
            np.concatenate([np.repeat(a[:, :-1], k, axis=0), b], axis=1)
            for a, b in zip(head, rest, strict=True)
        )
    else:
        p, t, m, qw, bb = _rk4(t0, m0, v, vf, dv, vm, vfm, dvm, hrr, xb, dxb, *tail, blowby_area_m2)
    return BenchCycleResult(phi, p, t, m, xb, qw, bb, m0)


def blowby_enthalpy_j_per_deg(r: BenchCycleResult, tables: CaloricTables) -> FloatArray:
    """Enthalpy carried out by the blow-by [J/deg]: (u_s + R T) dm_bb/dphi, the enthalpy u + p v
    in the frame of the sensible energies (u_s = 0 at 298.15 K)."""
    x = r.burned_fraction
    t = r.temperature_k
    us = (1.0 - x) * tables.unburned.u_s(t) + x * tables.burned.u_s(t)
    rr = (1.0 - x) * tables.unburned.r_j_per_kgk + x * tables.burned.r_j_per_kgk
    return (us + rr * t) * r.blowby_kg_per_deg


def sensible_energy_j(r: BenchCycleResult, tables: CaloricTables) -> FloatArray:
    """U_s = m u_s(T, x) of the charge [J] at every angle."""
    x = r.burned_fraction
    us = (1.0 - x) * tables.unburned.u_s(r.temperature_k) + x * tables.burned.u_s(r.temperature_k)
    return r.mass_kg * us


@dataclass(frozen=True)
class BenchFullCycle:
    """A complete cycle on :func:`~pipelines.synthetic.engine_model.full_cycle_grid_deg`:
    the closed part from :func:`simulate_bench_closed_cycle`, the open part from the smooth
    gas-exchange model; ``pressure_pa`` (cycles x angles)."""

    crank_deg: FloatArray
    pressure_pa: FloatArray
    closed: BenchCycleResult
    ivc_index: int
    evo_index: int


def simulate_bench_full_cycle(
    geometry: CylinderGeometry,
    speed_rpm: float,
    gx: cm.GasExchange,
    fuel_hrr_j_per_deg: npt.ArrayLike,
    tables: CaloricTables,
    walls: WallTemperatures,
    *,
    charge_fuel_energy_j: npt.ArrayLike = 1.0,
    step_deg: float = cm.CRANK_STEP_DEG,
) -> BenchFullCycle:
    """The bench's closed cycle (IVC..EVO) joined to the gas exchange of ``gx`` (the IVC state
    is ``gx``'s: :func:`~pipelines.synthetic.engine_model.ivc_pressure_pa` and its IVC
    temperature); ``fuel_hrr_j_per_deg`` on the full-cycle grid, (n,) or (k, n)."""
    phi = cm.full_cycle_grid_deg(step_deg)
    hrr = np.atleast_2d(np.asarray(fuel_hrr_j_per_deg, dtype=np.float64))
    i_ivc = round((gx.ivc_deg + 360.0) / step_deg)
    i_evo = round((gx.evo_deg + 360.0) / step_deg)
    closed = simulate_bench_closed_cycle(
        geometry, phi[i_ivc : i_evo + 1], cm.ivc_pressure_pa(geometry, gx),
        gx.ivc_temperature_k, hrr[:, i_ivc : i_evo + 1], speed_rpm, tables, walls,
        charge_fuel_energy_j=charge_fuel_energy_j,
    )  # fmt: skip
    p = np.empty((hrr.shape[0], phi.size))
    open_mask = (phi < gx.ivc_deg) | (phi > gx.evo_deg)
    p[:, open_mask] = cm.gas_exchange_pressure_pa(
        geometry, phi[open_mask], gx, closed.pressure_pa[:, -1]
    )
    p[:, i_ivc : i_evo + 1] = closed.pressure_pa
    return BenchFullCycle(phi, p, closed, i_ivc, i_evo)
