"""Engine-level models of the synthetic bench at one operating point (OP) x fuel: the mean
effective pressures and manifolds, the residual gas and the IVC state, the charge and its Cantera
tables, the solver that iterates the fuel energy until the simulated indicated work matches the
torque plus friction, the loss angle of the motored cycle, and the engine-out exhaust (thermal NO
from the burned-gas temperature, CO and HC from what the burn left) with the flows it comes from.

The cycles come from the bench's own cylinder model (:mod:`pipelines.synthetic.cylinder`), the
burn from :mod:`pipelines.synthetic.burn`; nothing of the analysis is used.

Model choices and their sources (assumed = chosen to be plausible for a light-duty DI diesel):
- BMEP = 4 pi T / V_D (four-stroke; Heywood ch. 2, mean effective pressure).
- FMEP in the form of Millington & Hartles (SAE 680590): a compression-ratio term, a speed term
  and a mean-piston-speed-squared term, FMEP = 0.059 (r_c - 4) + 0.12 N/1000 + 0.45 (S_p/10)^2
  bar (constants assumed: 1.1-2.0 bar over 1,000-4,000 rpm for r_c 19.5, the range measured on
  small automotive diesels). Net IMEP target = BMEP + FMEP (pumping is in the simulated cycle).
- Boost: p_int = p_amb + 0.65 bar (T / 145 Nm)^1.5 (N / 2280 rpm); exhaust back-pressure
  p_int + 0.05 bar + 0.25 bar (T/145)(N/2280) (assumed).
- Residual gas: the clearance volume full of exhaust at the exhaust pressure and at
  T_res = 650 K + 250 K T/145 at exhaust TDC (the estimate of Heywood §6.4), over the trapped
  mass; cooled EGR 0.20 (1 - T/120 Nm) in the intake (assumed); T_IVC the mass-weighted mix of
  the intake charge 8 K warmer than the manifold (wall pick-up, assumed) and the residual.
- The charge: the fresh part (air and the premixed gas) unburned, residual and EGR burned gas
  (complete lean products of the OP's blend); trapped mass p V / (R T) at IVC.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3
from pipelines.synthetic import engine_model as cm
from pipelines.synthetic import thermo as th
from pipelines.synthetic.bench_fuels import (
    DIESEL,
    M_AIR_G_PER_MOL,
    M_C_G_PER_MOL,
    X_O2_AIR,
    BenchFuel,
    Blend,
    blend,
)
from pipelines.synthetic.burn import BurnPlan, burn_plan
from pipelines.synthetic.cylinder import (
    WallTemperatures,
    simulate_bench_closed_cycle,
    simulate_bench_full_cycle,
    wall_temperatures,
)
from pipelines.synthetic.engine_model import CRANK_STEP_DEG
from pipelines.synthetic.nox import thermal_no_mol_per_cycle

CO_LHV_J_PER_MOL = 283.0e3
"""CO + 1/2 O2 -> CO2, 283.0 kJ/mol (NIST WebBook, standard enthalpy of reaction)."""
FULL_LOAD_BMEP_PA = 18.0e5
"""BMEP of the wall temperatures' full load (the AJM's peak torque, about 285 N m)."""


def brake_mean_effective_pressure_pa(torque_nm: float, displacement_total_m3: float) -> float:
    """BMEP = 2 pi n_R T / V_D with n_R = 2 revolutions per cycle (Heywood ch. 2)."""
    return 4.0 * math.pi * torque_nm / displacement_total_m3


def intake_manifold_pressure_pa(
    speed_rpm: float, torque_nm: float, ambient_pa: float = 1.013e5
) -> float:
    """Boost pressure model (assumed): p_int = p_amb + 0.65 bar (T/145)^1.5 (N/2280)."""
    t = max(torque_nm, 0.0)
    return ambient_pa + 0.65e5 * (t / 145.0) ** 1.5 * (speed_rpm / 2280.0)


def exhaust_manifold_pressure_pa(speed_rpm: float, torque_nm: float, intake_pa: float) -> float:
    """Exhaust back-pressure (assumed): p_exh = p_int + 0.05 bar + 0.25 bar (T/145)(N/2280)."""
    t = max(torque_nm, 0.0)
    return intake_pa + 0.05e5 + 0.25e5 * (t / 145.0) * (speed_rpm / 2280.0)


def double_wiebe_for_operating_point(
    speed_rpm: float, torque_nm: float, lpg_energy_share: float
) -> cm.DoubleWiebe:
    """Heat-release shape of an OP and fuel (assumed laws following the paper's Section 5.1).

    start = -2 - 3 (N - 1300)/1000 - 1.5 T/145 + 3 SR [deg]; premixed share
    (0.30 - 0.12 T/145)(1 - 1.5 SR); premixed duration 7 + 4 SR deg (m = 2); diffusion duration
    (35 + 25 T/145 + 8 (N - 1300)/1000)(1 + 0.6 SR) deg (m = 1).
    """
    s = float(np.clip(lpg_energy_share, 0.0, 0.6))
    load = max(torque_nm, 0.0) / 145.0
    dn = (speed_rpm - 1300.0) / 1000.0
    return cm.DoubleWiebe(
        start_deg=-2.0 - 3.0 * dn - 1.5 * load + 3.0 * s,
        premixed_fraction=float(np.clip(0.30 - 0.12 * load, 0.08, 0.5) * (1.0 - 1.5 * s)),
        premixed_duration_deg=7.0 + 4.0 * s,
        premixed_shape=2.0,
        diffusion_duration_deg=(35.0 + 25.0 * load + 8.0 * dn) * (1.0 + 0.6 * s),
        diffusion_shape=1.0,
    )


def friction_mean_effective_pressure_pa(
    speed_rpm: float, stroke_m: float, compression_ratio: float
) -> float:
    """FMEP [Pa] in the form of Millington & Hartles (module docstring)."""
    sp = 2.0 * stroke_m * speed_rpm / 60.0
    bar = 0.059 * (compression_ratio - 4.0) + 0.12 * speed_rpm / 1000.0 + 0.45 * (sp / 10.0) ** 2
    return bar * 1e5


def residual_state(
    geometry: CylinderGeometry, exhaust_pa: float, intake_k: float, torque_nm: float,
    p_ivc_pa: float, ivc_deg: float,
) -> tuple[float, float, float]:  # fmt: skip
    """(residual mass fraction, residual temperature [K], T_IVC [K]) (module docstring)."""
    t_res = 650.0 + 250.0 * max(torque_nm, 0.0) / 145.0
    r_gas = 288.0
    v_c = geometry.clearance_volume_m3
    m_res = exhaust_pa * v_c / (r_gas * t_res)
    t_fresh = intake_k + 8.0
    v_ivc = float(cylinder_volume_m3(geometry, ivc_deg))
    x = 0.03
    for _ in range(4):  # T_IVC and the trapped mass depend on each other
        t_ivc = (1.0 - x) * t_fresh + x * t_res
        x = m_res / (p_ivc_pa * v_ivc / (r_gas * t_ivc))
    return x, t_res, (1.0 - x) * t_fresh + x * t_res


def bench_gas_exchange(
    geometry: CylinderGeometry, intake_pa: float, exhaust_pa: float, intake_k: float,
    torque_nm: float,
) -> cm.GasExchange:  # fmt: skip
    """The gas exchange of an OP with the bench's own T_IVC (:func:`residual_state`): the
    difference to the manifold temperature is the gas exchange's ``residual_heating_k``."""
    gx = cm.GasExchange(intake_pa, exhaust_pa, intake_k)
    p_ivc = cm.ivc_pressure_pa(geometry, gx)
    _, _, t_ivc = residual_state(geometry, exhaust_pa, intake_k, torque_nm, p_ivc, gx.ivc_deg)
    return cm.GasExchange(intake_pa, exhaust_pa, intake_k, residual_heating_k=t_ivc - intake_k)


@dataclass(frozen=True)
class BenchCharge:
    """The trapped charge of a fired OP per cycle and cylinder."""

    tables: th.CaloricTables
    trapped_mass_kg: float
    air_kg: float
    diesel_kg: float
    gas_kg: float
    residual_fraction: float
    egr_fraction: float
    blend: Blend
    air_ratio: float
    phi_diesel: float
    phi_gas: float


def _fuel_atoms_mol(m_d: float, m_g: float, gas: BenchFuel | None) -> dict[str, float]:
    c = m_d * DIESEL.carbon_mass_fraction / (M_C_G_PER_MOL * 1e-3)
    atoms = {"C": c, "H": c * DIESEL.h_to_c, "O": c * DIESEL.o_to_c, "N": 0.0}
    if gas is not None and m_g > 0.0:
        for s, y in gas.species_mass_fractions.items():
            if s in ("N2", "CO2"):
                continue
            n = m_g * y / th.species_molar_mass_kg_per_mol(s)
            for el, k in th.species_atoms(s).items():
                atoms[el] = atoms.get(el, 0.0) + n * k
    return atoms


def _inerts_kg(m_g: float, gas: BenchFuel | None) -> dict[str, float]:
    if gas is None:
        return {}
    return {s: m_g * y for s, y in gas.species_mass_fractions.items() if s in ("N2", "CO2")}


def bench_charge(
    fuel_energy_j: float,
    trapped_mass_kg: float,
    residual_fraction: float,
    torque_nm: float,
    sr: float,
    gas: BenchFuel | None,
) -> BenchCharge:
    """The charge of a fired OP burning ``fuel_energy_j`` per cycle (diesel and gas by the
    energy share ``sr``) in ``trapped_mass_kg`` (module docstring)."""
    sr_g = sr if gas is not None else 0.0
    m_d = (1.0 - sr_g) * fuel_energy_j / DIESEL.lhv_j_per_kg
    m_g = sr_g * fuel_energy_j / gas.lhv_j_per_kg if gas is not None and sr_g > 0 else 0.0
    egr = egr_fraction(torque_nm)
    x_ivc = residual_fraction + egr
    m_air = trapped_mass_kg * (1.0 - x_ivc) - m_g
    air = th.air_mass_fractions()
    unb: dict[str, float] = {k: m_air * y for k, y in air.items()}
    if gas is not None and m_g > 0.0:
        for s, y in gas.species_mass_fractions.items():
            unb[s] = unb.get(s, 0.0) + m_g * y
    prod = th.lean_products_mass_fractions(
        m_air, _fuel_atoms_mol(m_d, m_g, gas), _inerts_kg(m_g, gas)
    )
    b = blend(m_d, m_g, DIESEL, gas)
    afr_g = gas.afr_stoich if gas is not None else 1.0
    return BenchCharge(
        tables=th.CaloricTables(th.mixture_table(unb), th.mixture_table(prod), x_ivc),
        trapped_mass_kg=trapped_mass_kg,
        air_kg=m_air,
        diesel_kg=m_d,
        gas_kg=m_g,
        residual_fraction=residual_fraction,
        egr_fraction=egr,
        blend=b,
        air_ratio=m_air / ((m_d + m_g) * b.afr_stoich),
        phi_diesel=m_d * DIESEL.afr_stoich / m_air,
        phi_gas=m_g * afr_g / m_air,
    )


@dataclass(frozen=True)
class OperatingPointSolution:
    """The mean cycle of an OP x fuel: its burn, charge, heat and the IMEP balance."""

    burn: BurnPlan
    charge: BenchCharge
    gross_heat_j: float
    """Heat the fuel releases per cycle (the fuel energy times the combustion efficiency)."""
    fuel_energy_j: float
    gas_exchange: cm.GasExchange
    walls: WallTemperatures
    bmep_pa: float
    fmep_pa: float
    imep_net_pa: float
    imep_gross_pa: float
    peak_pressure_pa: float
    trapped_mass_kg: float
    iterations: int
    wall_heat_j: float
    blowby_fraction: float
    nox_mol_per_cycle: float
    flame_temperature_k: float

    @property
    def wall_temperature_k(self) -> float:
        """The head's temperature (the truth's single wall figure; all three are in ``walls``)."""
        return self.walls.head_k


def solve_operating_point(
    geometry: CylinderGeometry,
    cylinders: int,
    speed_rpm: float,
    torque_nm: float,
    lpg_energy_share: float,
    gas_exchange: cm.GasExchange,
    *,
    gas: BenchFuel | None = None,
    tolerance: float = 1e-4,
    max_iterations: int = 8,
) -> OperatingPointSolution:
    """Secant on the fuel energy per cycle until the simulated net IMEP equals BMEP + FMEP; the
    charge, the burn (its delays and unburned shares) and the cycle are rebuilt at every step."""
    phi = cm.full_cycle_grid_deg(CRANK_STEP_DEG)
    bmep = brake_mean_effective_pressure_pa(torque_nm, cylinders * geometry.displacement_m3)
    fmep = friction_mean_effective_pressure_pa(
        speed_rpm, geometry.stroke_m, geometry.compression_ratio
    )
    target = bmep + fmep
    walls = wall_temperatures(bmep / FULL_LOAD_BMEP_PA)
    gx = gas_exchange
    p_ivc, t_ivc = cm.ivc_pressure_pa(geometry, gx), gx.ivc_temperature_k
    x_res, _, _ = residual_state(
        geometry, gx.exhaust_pressure_pa, gx.intake_temperature_k, torque_nm, p_ivc, gx.ivc_deg
    )
    v_ivc = float(cylinder_volume_m3(geometry, gx.ivc_deg))
    state: dict[str, Any] = {"mass": p_ivc * v_ivc / (288.0 * t_ivc)}

    def run(e: float) -> float:
        # the trapped mass p V / (R T) with R of this charge (twice: R moves with the gas)
        for _ in range(2):
            ch = bench_charge(e, state["mass"], x_res, torque_nm, lpg_energy_share, gas)
            t = ch.tables
            r0 = t.unburned.r_j_per_kgk + t.x_ivc * (t.burned.r_j_per_kgk - t.unburned.r_j_per_kgk)
            state["mass"] = p_ivc * v_ivc / (r0 * t_ivc)
        plan = burn_plan(
            geometry, speed_rpm, torque_nm, lpg_energy_share, ivc_deg=gx.ivc_deg,
            p_ivc_pa=p_ivc, t_ivc_k=t_ivc, phi_diesel=ch.phi_diesel, phi_gas=ch.phi_gas,
            dilution=ch.tables.x_ivc, gas=gas,
        )  # fmt: skip
        q = e * plan.combustion_efficiency
        r = simulate_bench_full_cycle(
            geometry, speed_rpm, gx, q * plan.unit_hrr_per_deg(phi), ch.tables, walls,
            charge_fuel_energy_j=e,
        )  # fmt: skip
        state.update(mass=float(r.closed.trapped_mass_kg[0]), charge=ch, plan=plan, q=q, r=r)
        return float(cm.indicated_mean_effective_pressure_pa(geometry, phi, r.pressure_pa[0]))

    vd = geometry.displacement_m3
    e = target * vd / 0.40
    err = target - run(e)
    derr = -0.42 / vd
    it = 1
    while abs(err) > tolerance * target and it < max_iterations:
        e_new = min(max(e - err / derr, 0.5 * e), 2.0 * e)  # a secant step within x0.5-x2
        err_new = target - run(e_new)
        if e_new != e and err_new != err:
            derr = (err_new - err) / (e_new - e)
        e, err = e_new, err_new
        it += 1
    r, ch, plan = state["r"], state["charge"], state["plan"]
    p = r.pressure_pa[0]
    c = r.closed
    nox, t_flame = _thermal_no(c, ch, plan, state["q"], speed_rpm, gas)
    return OperatingPointSolution(
        burn=plan,
        charge=ch,
        gross_heat_j=state["q"],
        fuel_energy_j=e,
        gas_exchange=gx,
        walls=walls,
        bmep_pa=bmep,
        fmep_pa=fmep,
        imep_net_pa=target - err,
        imep_gross_pa=float(cm.indicated_mean_effective_pressure_pa(geometry, phi, p, gross=True)),
        peak_pressure_pa=float(p.max()),
        trapped_mass_kg=float(c.trapped_mass_kg[0]),
        iterations=it,
        wall_heat_j=float(np.trapezoid(c.wall_heat_j_per_deg[0], dx=CRANK_STEP_DEG)),
        blowby_fraction=float(1.0 - c.mass_kg[0, -1] / c.mass_kg[0, 0]),
        nox_mol_per_cycle=nox,
        flame_temperature_k=t_flame,
    )


def _thermal_no(
    c: Any, ch: BenchCharge, plan: BurnPlan, q: float, speed: float, gas: Any
) -> tuple[float, float]:
    """Thermal NO of the mean cycle (:mod:`pipelines.synthetic.nox`): the stoichiometric zone of
    air with the charge's burned-gas diluent."""
    air = th.air_mass_fractions()
    x = ch.tables.x_ivc
    prod_lean = ch.tables.burned.mass_fractions
    reac = {k: (1.0 - x) * y for k, y in air.items()}
    for k, y in prod_lean.items():
        reac[k] = reac.get(k, 0.0) + x * y
    afr = ch.blend.afr_stoich
    m_f = 1.0
    stoich = th.lean_products_mass_fractions(
        afr * m_f, _fuel_atoms_mol(m_f * (ch.diesel_kg / (ch.diesel_kg + ch.gas_kg)),
                                   m_f * (ch.gas_kg / (ch.diesel_kg + ch.gas_kg)), gas),
    )  # fmt: skip
    w_st = afr * m_f + m_f
    w_dil = afr * m_f * x / (1.0 - x)
    zone = {k: y * w_st for k, y in stoich.items()}
    for k, y in prod_lean.items():
        zone[k] = zone.get(k, 0.0) + y * w_dil
    phi = c.crank_deg
    burn = plan.unit_hrr_per_deg(phi) * q / ch.blend.lhv_j_per_kg
    moles = {k: v / th.species_molar_mass_kg_per_mol(k) for k, v in prod_lean.items()}
    x_o2 = moles.get("O2", 0.0) / sum(moles.values())
    return thermal_no_mol_per_cycle(
        phi, c.pressure_pa[0], c.temperature_k[0], burn, speed_rpm=speed,
        soc_deg=plan.soc_pilot_deg, reactants=th.mixture_table(reac),
        products=th.mixture_table(zone), afr_stoich=afr / (1.0 - x),
        lhv_j_per_kg=ch.blend.lhv_j_per_kg, x_o2_lean=x_o2,
    )  # fmt: skip


def motored_loss_angle_deg(
    geometry: CylinderGeometry,
    speed_rpm: float,
    gas_exchange: cm.GasExchange,
    *,
    step_deg: float = 0.01,
) -> float:
    """Thermodynamic loss angle of the bench's noiseless motored cycle at a fine step [deg]
    (air, the motored walls of :func:`~pipelines.synthetic.cylinder.wall_temperatures`)."""
    tables = th.air_tables()
    walls = wall_temperatures(0.0, motored=True)
    coarse = np.round(np.arange(gas_exchange.ivc_deg, -60.0 + 1e-9, CRANK_STEP_DEG), 10)
    p_ivc = cm.ivc_pressure_pa(geometry, gas_exchange)
    r0 = simulate_bench_closed_cycle(
        geometry, coarse, p_ivc, gas_exchange.ivc_temperature_k, np.zeros_like(coarse),
        speed_rpm, tables, walls,
    )  # fmt: skip
    fine = np.round(np.arange(-60.0, 60.0 + step_deg / 2, step_deg), 10)
    r1 = simulate_bench_closed_cycle(
        geometry, fine, float(r0.pressure_pa[0, -1]), float(r0.temperature_k[0, -1]),
        np.zeros_like(fine), speed_rpm, tables, walls,
    )  # fmt: skip
    return cm.thermodynamic_loss_angle_deg(fine, r1.pressure_pa[0])


# ------------------------------------------------------------------------------------------
# Engine-out exhaust, fuel and air flows
# ------------------------------------------------------------------------------------------
def egr_fraction(torque_nm: float) -> float:
    """Cooled-EGR mass fraction of the trapped charge (assumed; the AJM recirculates exhaust at
    part load): 0.20 (1 - T/120 Nm), clipped to 0-0.20. It displaces fresh air only."""
    return float(np.clip(0.20 * (1.0 - max(torque_nm, 0.0) / 120.0), 0.0, 0.20))


def dry_exhaust_composition(
    air_g_per_s: float,
    fuel_g_per_s: float,
    fuel: Any,
    nox_ppm: float,
    co_ppm: float,
    hc_ppm: float,
) -> dict[str, float]:
    """Dry exhaust by an atom balance (C, H, O, N) of fuel CH_a O_b burnt in dry air.

    Dry products CO2, CO, HC (C1 with the fuel's H/C), NO, O2 and N2(+Ar); water removed.
    C: n_C = CO2 + CO + HC; H: n_H = 2 H2O + a HC; O: 2 O2_air + n_O = 2 CO2 + CO + H2O + NO
    + 2 O2; N: inert_air = inert + NO/2. CO, HC and NO are given as dry mole fractions, so the
    dry total is solved by a (fast-converging) fixed point. Returns co2_pct, o2_pct, the ppm
    (unchanged) and ``dry_mol_per_s``.
    """
    n_air = air_g_per_s / M_AIR_G_PER_MOL
    o2_air, inert_air = X_O2_AIR * n_air, (1.0 - X_O2_AIR) * n_air
    n_c = fuel_g_per_s * fuel.carbon_mass_fraction / M_C_G_PER_MOL
    n_h, n_o = fuel.h_to_c * n_c, fuel.o_to_c * n_c
    x_co, x_hc, x_no = co_ppm * 1e-6, hc_ppm * 1e-6, nox_ppm * 1e-6
    n_dry = n_air
    for _ in range(20):
        co, hc, no = x_co * n_dry, x_hc * n_dry, x_no * n_dry
        co2 = n_c - co - hc
        h2o = 0.5 * (n_h - fuel.h_to_c * hc)
        o2 = 0.5 * (2.0 * o2_air + n_o - 2.0 * co2 - co - h2o - no)
        inert = inert_air - 0.5 * no
        new = co2 + co + hc + no + o2 + inert
        if abs(new - n_dry) < 1e-14 * n_dry:
            n_dry = new
            break
        n_dry = new
    return {
        "co2_pct": 100.0 * co2 / n_dry,
        "o2_pct": 100.0 * o2 / n_dry,
        "nox_ppm": nox_ppm,
        "co_ppm": co_ppm,
        "hc_ppm": hc_ppm,
        "dry_mol_per_s": n_dry,
    }


def fuel_and_exhaust_flows(
    sol: OperatingPointSolution,
    q_cycle: float,
    geometry: CylinderGeometry,
    cylinders: int,
    speed_rpm: float,
    torque_nm: float,
    sr: float,
    gas: BenchFuel | None,
) -> dict[str, Any]:
    """Fuel flows from the heat per cycle over the combustion efficiency, air from the charge,
    NO from the mean cycle's thermal NO, CO and HC from the burn's unburned shares, the dry
    exhaust by atom balance.

    ``q_cycle``: the heat per cycle and cylinder [J] (the mean over the complete cycles of the
    capture); ``sr``: the gas energy share; ``gas`` the gas of the blend (None for diesel
    only). Returns the flows, efficiencies and the engine-out exhaust the logs are written from.
    """
    cycles_per_s = speed_rpm / 120.0 * cylinders
    plan, ch = sol.burn, sol.charge
    eta_c = plan.combustion_efficiency
    fuel_power = q_cycle / eta_c * cycles_per_s
    scale = q_cycle / sol.gross_heat_j
    m_d = ch.diesel_kg * scale * cycles_per_s * 1e3
    m_g = ch.gas_kg * scale * cycles_per_s * 1e3
    air = ch.air_kg * cycles_per_s * 1e3
    b = blend(m_d, m_g, DIESEL, gas)
    # carbon leaving as CO and as HC (C1): the burn's energy shares back to fuel mass
    e_s = fuel_power  # W = J/s
    n_co = (
        e_s
        * plan.diesel_co_share
        / DIESEL.lhv_j_per_kg
        * DIESEL.carbon_mass_fraction
        / (M_C_G_PER_MOL * 1e-3)
    )
    n_hc = (
        e_s
        * plan.diesel_hc_share
        / DIESEL.lhv_j_per_kg
        * DIESEL.carbon_mass_fraction
        / (M_C_G_PER_MOL * 1e-3)
    )
    if gas is not None and gas.carbon_mass_fraction > 0.0:
        per = gas.carbon_mass_fraction / (M_C_G_PER_MOL * 1e-3) / gas.lhv_j_per_kg
        n_co += e_s * plan.gas_co_share * per
        n_hc += e_s * plan.gas_hc_share * per
    n_no = sol.nox_mol_per_cycle * scale * cycles_per_s
    ex = exhaust_from_species(air, m_d + m_g, b, n_co, n_hc, n_no)
    afr = air / (m_d + m_g)
    egr = ch.egr_fraction
    return {
        "diesel_g_per_s": m_d,
        "gas_g_per_s": m_g,
        "air_g_per_s": air,
        "fuel_power_w": fuel_power,
        "combustion_efficiency": eta_c,
        "sr_pct": 100.0 * (m_g * (gas.lhv_j_per_kg if gas else 0.0)) / (fuel_power * 1e3),
        "afr": afr,
        "egr_fraction": egr,
        "egr_pct": 100.0 * egr / (1.0 - ch.residual_fraction),
        "residual_fraction": ch.residual_fraction,
        "lambda": afr / b.afr_stoich,
        "afr_stoich_blend": b.afr_stoich,
        "blend_h_to_c": b.h_to_c,
        "blend_carbon_mass_fraction": b.carbon_mass_fraction,
        "indicated_efficiency_net": sol.imep_net_pa * geometry.displacement_m3 / (q_cycle / eta_c),
        "indicated_efficiency_gross": sol.imep_gross_pa
        * geometry.displacement_m3
        / (q_cycle / eta_c),
        "brake_efficiency": 4.0 * math.pi * torque_nm * speed_rpm / 120.0 / fuel_power,
        "bsfc_g_per_kwh": (m_d + m_g) * 3.6e6 / (4.0 * math.pi * torque_nm * speed_rpm / 120.0)
        if torque_nm > 0
        else float("nan"),
        **ex,
    }


def exhaust_from_species(
    air_g_per_s: float, fuel_g_per_s: float, fuel: Any, n_co: float, n_hc: float, n_no: float
) -> dict[str, Any]:
    """Dry exhaust from the mol/s of CO, HC (C1) and NO by an atom balance of the fuel
    CH_a O_b burnt in dry air (as :func:`dry_exhaust_composition`, from amounts instead of
    mole fractions): co2_pct, o2_pct, nox/co/hc ppm and ``exhaust_dry_mol_per_s``."""
    n_air = air_g_per_s / M_AIR_G_PER_MOL
    o2_air, inert_air = X_O2_AIR * n_air, (1.0 - X_O2_AIR) * n_air
    n_c = fuel_g_per_s * fuel.carbon_mass_fraction / M_C_G_PER_MOL
    n_h, n_o = fuel.h_to_c * n_c, fuel.o_to_c * n_c
    co2 = n_c - n_co - n_hc
    h2o = 0.5 * (n_h - fuel.h_to_c * n_hc)
    o2 = 0.5 * (2.0 * o2_air + n_o - 2.0 * co2 - n_co - h2o - n_no)
    inert = inert_air - 0.5 * n_no
    n_dry = co2 + n_co + n_hc + n_no + o2 + inert
    return {
        "co2_pct": 100.0 * co2 / n_dry,
        "o2_pct": 100.0 * o2 / n_dry,
        "nox_ppm": 1e6 * n_no / n_dry,
        "co_ppm": 1e6 * n_co / n_dry,
        "hc_ppm": 1e6 * n_hc / n_dry,
        "exhaust_dry_mol_per_s": n_dry,
    }
