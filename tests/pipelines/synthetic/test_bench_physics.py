"""The synthetic bench's own physics, checked against what does not share its assumptions: its
independence of the analysis (the import graph), its Cantera grid against Cantera called directly,
the first law of its cylinder model closed by its own outputs, thermal NO against the burned-gas
temperature, the unburned gas of light-load dual fuel, and BSFC against published ranges for a
1.9 l DI diesel."""

from __future__ import annotations

import configparser
import math
from pathlib import Path

import cantera as ct
import grimp
import numpy as np
import pytest

from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3
from pipelines.synthetic import thermo as th
from pipelines.synthetic.bench_fuels import bench_fuel
from pipelines.synthetic.cylinder import (
    blowby_enthalpy_j_per_deg,
    simulate_bench_closed_cycle,
    wall_temperatures,
)
from pipelines.synthetic.engine_model import wiebe_rate_per_deg
from pipelines.synthetic.operating_point import (
    bench_gas_exchange,
    brake_mean_effective_pressure_pa,
    exhaust_manifold_pressure_pa,
    fuel_and_exhaust_flows,
    intake_manifold_pressure_pa,
    solve_operating_point,
)

REPO = Path(__file__).resolve().parents[3]
AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 19.5)
LPG = bench_fuel("lpg")
ANALYSIS = (
    "pipelines.core.gas_properties",
    "pipelines.core.thermodynamics",
    "pipelines.core.friction",
    "pipelines.combustion.heat_release",
    "pipelines.combustion.metrics",
    "pipelines.combustion._kernels",
    "pipelines.exhaust",
)


def test_the_bench_imports_nothing_of_the_analysis() -> None:
    config = configparser.ConfigParser()
    config.read(REPO / ".importlinter")
    contract = config["importlinter:contract:bench-independent"]
    forbidden = contract["forbidden_modules"].split()
    assert contract["type"] == "forbidden"
    covered = {m for m in ANALYSIS if any(m == f or m.startswith(f + ".") for f in forbidden)}
    assert covered == set(ANALYSIS)
    graph = grimp.build_graph("pipelines", cache_dir=None)
    for module in forbidden:
        assert not graph.chain_exists("pipelines.synthetic", module, as_packages=True), module
    # the check can fail: the analysis of a measurement does import them
    assert graph.chain_exists("pipelines.measurement", "pipelines.combustion.heat_release", True)


def _cantera_mixture(y: dict[str, float]) -> ct.Solution:
    names = sorted(y)
    gas = ct.Solution(thermo="ideal-gas", species=[th._species(n) for n in names])
    return gas


@pytest.mark.parametrize("case", ["air", "products", "air+lpg"])
def test_cantera_grid_matches_cantera_within_0_1_pct(case: str) -> None:
    air = th.air_mass_fractions()
    if case == "air":
        y = air
    elif case == "products":
        atoms = {"C": 0.03, "H": 0.054, "O": 0.0, "N": 0.0}
        y = th.lean_products_mass_fractions(1.0, atoms)
    else:
        y = {k: 0.96 * v for k, v in air.items()} | {
            s: 0.04 * f for s, f in LPG.species_mass_fractions.items()
        }
    table = th.mixture_table(y)
    gas = _cantera_mixture(y)
    for t in (320.0, 612.5, 987.0, 1433.0, 2218.0, 2890.0):
        gas.TPY = th.T_REF_K, 1e5, y
        u_ref = gas.int_energy_mass
        gas.TPY = t, 1e5, y
        u_s = gas.int_energy_mass - u_ref
        assert float(table.u_s(t)) == pytest.approx(u_s, rel=1e-3)
        assert float(table.cv(t)) == pytest.approx(gas.cv_mass, rel=1e-3)
        assert table.r_j_per_kgk == pytest.approx(ct.gas_constant / gas.mean_molecular_weight, 1e-6)


def test_first_law_of_the_bench_cylinder_closes() -> None:
    """Fuel heat = change of the charge's sensible energy + piston work + wall heat + the
    enthalpy the blow-by carries out, with the energies of the end states from Cantera itself."""
    atoms = {"C": 0.0022, "H": 0.0040, "O": 0.0, "N": 0.0}  # about 30 mg of diesel per g of air
    prod = th.lean_products_mass_fractions(1.0, atoms)
    tables = th.CaloricTables(
        th.mixture_table(th.air_mass_fractions()), th.mixture_table(prod), 0.1
    )
    phi = np.round(np.arange(-146.0, 134.0001, 0.1), 10)
    hrr = 900.0 * (
        0.1 * wiebe_rate_per_deg(phi, -12.0, 7.0, 2.0) + 0.9 * wiebe_rate_per_deg(phi, -3, 50, 1.0)
    )
    r = simulate_bench_closed_cycle(
        AJM, phi, 1.6e5, 340.0, hrr, 2000.0, tables, wall_temperatures(0.6),
        charge_fuel_energy_j=920.0,
    )  # fmt: skip
    v = cylinder_volume_m3(AJM, phi)
    p = r.pressure_pa[0]
    work = float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(v)))
    wall = float(np.trapezoid(r.wall_heat_j_per_deg[0], dx=0.1))
    blowby = float(np.trapezoid(blowby_enthalpy_j_per_deg(r, tables)[0], dx=0.1))

    def u_cantera(i: int) -> float:
        x = float(r.burned_fraction[0, i])
        y: dict[str, float] = {}
        for k, yk in tables.unburned.mass_fractions.items():
            y[k] = (1 - x) * yk
        for k, yk in prod.items():
            y[k] = y.get(k, 0.0) + x * yk
        gas = _cantera_mixture(y)
        gas.TPY = th.T_REF_K, 1e5, y
        u0 = gas.int_energy_mass
        gas.TPY = float(r.temperature_k[0, i]), 1e5, y
        return float(r.mass_kg[0, i]) * (gas.int_energy_mass - u0)

    heat = float(np.trapezoid(hrr, dx=0.1))
    balance = u_cantera(-1) - u_cantera(0) + work + wall + blowby
    assert balance == pytest.approx(heat, rel=2e-3)
    # every term is there: wall heat 10-30 % of the heat, blow-by 0.2-1.5 % of the charge
    assert 0.10 < wall / heat < 0.30
    assert 0.002 < 1.0 - r.mass_kg[0, -1] / r.mass_kg[0, 0] < 0.015
    assert blowby > 0.0 and work > 0.3 * heat


def _op(speed: float, torque: float, sr: float, intake_k: float | None = None):  # type: ignore[no-untyped-def]
    p_int = intake_manifold_pressure_pa(speed, torque)
    p_exh = exhaust_manifold_pressure_pa(speed, torque, p_int)
    t_int = intake_k or 297.0 + 25.0 * (p_int - 1.013e5) / 1e5
    gx = bench_gas_exchange(AJM, p_int, p_exh, t_int, torque)
    gas = LPG if sr > 0 else None
    sol = solve_operating_point(AJM, 4, speed, torque, sr, gx, gas=gas)
    flows = fuel_and_exhaust_flows(sol, sol.gross_heat_j, AJM, 4, speed, torque, sr, gas)
    return sol, flows


def test_thermal_no_rises_with_the_burned_gas_temperature() -> None:
    rows = [_op(2000.0, 100.0, 0.0, t) for t in (290.0, 320.0, 350.0)]
    flame = [s.flame_temperature_k for s, _ in rows]
    nox = [s.nox_mol_per_cycle for s, _ in rows]
    assert flame[0] < flame[1] < flame[2]
    assert nox[0] < nox[1] < nox[2]
    # Zeldovich's activation: 69,090 K (Heywood Eq. 11.8): NO grows faster than T_ad
    assert nox[2] / nox[0] > (flame[2] / flame[0]) ** 4
    # NOx of a light-duty DI diesel with EGR: a few g/kWh at part and full load
    for speed, torque in ((2000.0, 100.0), (2280.0, 145.0)):
        _, f = _op(speed, torque, 0.0)
        kw = 2.0 * math.pi * torque * speed / 60.0 / 1e3
        g_per_kwh = f["nox_ppm"] * 1e-6 * f["exhaust_dry_mol_per_s"] * 46.0055 * 3600.0 / kw
        assert 1.0 < g_per_kwh < 10.0, (speed, torque, g_per_kwh)


def test_light_load_dual_fuel_leaves_more_unburned_gas() -> None:
    light_df100, _ = _op(1315.0, 22.0, 0.0)
    light_df70, f70 = _op(1315.0, 22.0, 0.3)
    high_df70, _ = _op(2280.0, 145.0, 0.3)
    assert light_df70.burn.combustion_efficiency < light_df100.burn.combustion_efficiency - 0.02
    assert light_df70.burn.gas_unburned_share > 2.0 * high_df70.burn.gas_unburned_share
    assert 0.90 < light_df70.burn.combustion_efficiency < 0.985  # several percent lost
    # the exhaust carries what the burn left: CO and HC energy = 1 - combustion efficiency
    kw = 2.0 * math.pi * 22.0 * 1315.0 / 60.0 / 1e3
    co_g_per_kwh = f70["co_ppm"] * 1e-6 * f70["exhaust_dry_mol_per_s"] * 28.01 * 3600.0 / kw
    assert 1.0 < co_g_per_kwh < 15.0


def test_bsfc_within_published_ranges_of_a_1_9_l_di_diesel() -> None:
    """Part load 1.6 bar BMEP: 330-350 g/kWh; best point 205-215 g/kWh (published figures of
    light-duty DI diesels of this class, as the bench's specification states them)."""
    vd = 4 * AJM.displacement_m3
    t16 = 1.6e5 * vd / (4.0 * math.pi)
    assert brake_mean_effective_pressure_pa(t16, vd) == pytest.approx(1.6e5)
    for speed in (1500.0, 2000.0):
        _, f = _op(speed, t16, 0.0)
        assert 330.0 <= f["bsfc_g_per_kwh"] <= 350.0, (speed, f["bsfc_g_per_kwh"])
    best = min(_op(n, t, 0.0)[1]["bsfc_g_per_kwh"] for n, t in ((1900, 200), (2200, 250)))
    assert 205.0 <= best <= 215.0
