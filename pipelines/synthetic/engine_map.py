"""The synthetic bench's forward model as an engine map: fuel, CO2, NOx and CO mass rates [g/s] at
any engine speed and torque, for a fuel of the campaign template (DF100 by default).

One point: the OP's manifold pressures and intake temperature as the campaign sets them
(``campaign._fired_setting``: intake 2 K above a 22 degC / 1.013 bar ambient plus 25 K per bar of
boost; T_IVC of the bench's residual model), the fuel energy solved to the torque
(:func:`~pipelines.synthetic.operating_point.solve_operating_point`, its own friction), the
flows and the dry engine-out exhaust by atom balance
(:func:`~pipelines.synthetic.operating_point.fuel_and_exhaust_flows`). Mass rates from the dry
mole fractions and the dry molar exhaust flow: m_x = x_dry n_dry M_x with M_NO2 (NOx as NO2,
40 CFR 1065.650), M_CO, M_CO2 (``pipelines.synthetic.bench_fuels``). The model uses the mean cycle
(no cycle-to-cycle variation, no noise).

Speed: one point takes ~30 ms (a full-cycle simulation per secant step, 3 steps), so the ~1,800 s
of a trace would take ~25 s. The map is therefore tabulated once on a grid
(:func:`tabulate_engine_map`, ``scripts/tabulate_engine_map.py`` writes the bundled
``pipelines/data/engine_map/synthetic_df100.csv``) and evaluated by bilinear interpolation
(:func:`pipelines.core.engine_map.mass_rate_g_per_s`, microseconds for a whole trace);
:func:`engine_map_g_per_s` is that vectorised pure function.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
import polars as pl

from pipelines.core.engine_map import (
    MAP_COLUMNS,
    EngineMap,
    bundled_map_path,
    engine_map_from_frame,
    load_engine_map,
    mass_rate_g_per_s,
)
from pipelines.core.units import PA_PER_BAR, ZERO_CELSIUS_K
from pipelines.synthetic.bench_fuels import (
    M_CO2_G_PER_MOL,
    M_CO_G_PER_MOL,
    M_NO2_G_PER_MOL,
    bench_fuel,
)
from pipelines.synthetic.campaign import load_bench_template, template_geometry
from pipelines.synthetic.operating_point import (
    bench_gas_exchange,
    exhaust_manifold_pressure_pa,
    fuel_and_exhaust_flows,
    intake_manifold_pressure_pa,
    solve_operating_point,
)

FloatArray = npt.NDArray[np.float64]

AMBIENT_PA = 1.013e5
"""Nominal ambient pressure of the campaign (its draw is 1.013 bar +- 300 Pa)."""
AMBIENT_C = 22.0
"""Nominal ambient temperature of the campaign (its draw is 22 +- 1 degC)."""

DEFAULT_SPEED_AXIS_RPM: FloatArray = np.arange(700.0, 4601.0, 100.0)
"""Tabulation speeds: 700-4600 rpm every 100 rpm (idle to beyond the governed speed)."""
DEFAULT_TORQUE_AXIS_NM: FloatArray = np.concatenate(
    [np.arange(0.0, 20.0, 2.0), np.arange(20.0, 60.0, 5.0), np.arange(60.0, 320.1, 10.0)]
)
"""Tabulation torques: 0-20 N m every 2 (CO's 3000/(T + 8) is most curved there), 20-60 every
5, 60-320 every 10 N m."""


def engine_map_point_g_per_s(
    speed_rpm: float,
    torque_nm: float,
    fuel: str = "DF100",
    template: dict[str, Any] | None = None,
) -> dict[str, float]:
    """Fuel (diesel + gas), CO2, NOx (as NO2) and CO mass rates [g/s] of the forward model at one
    point, for ``fuel`` of the campaign template (its nominal LPG energy share)."""
    tpl = template or load_bench_template()
    if fuel not in tpl["fuels"]:
        raise ValueError(f"fuel {fuel!r} is not in the template's plan {sorted(tpl['fuels'])}")
    ftab = tpl["fuels"][fuel]
    sr = 1.0 - float(ftab["diesel_energy_share"])
    gas = bench_fuel(ftab.get("gas", "LPG"), ftab.get("gas_composition")) if sr > 0 else None
    geometry = template_geometry(tpl)
    cylinders = int(tpl["engine"]["cylinders"])
    n, t = float(speed_rpm), float(torque_nm)
    p_int = intake_manifold_pressure_pa(n, t, AMBIENT_PA)
    p_exh = exhaust_manifold_pressure_pa(n, t, p_int)
    t_int_k = AMBIENT_C + 2.0 + 25.0 * (p_int - AMBIENT_PA) / PA_PER_BAR + ZERO_CELSIUS_K
    gx = bench_gas_exchange(geometry, p_int, p_exh, t_int_k, t)
    sol = solve_operating_point(geometry, cylinders, n, t, sr, gx, gas=gas)
    f = fuel_and_exhaust_flows(sol, sol.gross_heat_j, geometry, cylinders, n, t, sr, gas)
    n_dry = float(f["exhaust_dry_mol_per_s"])
    return {
        "fuel_g_per_s": float(f["diesel_g_per_s"] + f["gas_g_per_s"]),
        "co2_g_per_s": float(f["co2_pct"]) * 1e-2 * n_dry * M_CO2_G_PER_MOL,
        "nox_g_per_s": float(f["nox_ppm"]) * 1e-6 * n_dry * M_NO2_G_PER_MOL,
        "co_g_per_s": float(f["co_ppm"]) * 1e-6 * n_dry * M_CO_G_PER_MOL,
    }


def tabulate_engine_map(
    speed_axis_rpm: npt.ArrayLike = DEFAULT_SPEED_AXIS_RPM,
    torque_axis_nm: npt.ArrayLike = DEFAULT_TORQUE_AXIS_NM,
    fuel: str = "DF100",
) -> pl.DataFrame:
    """The forward model on every node of ``speed_axis_rpm`` x ``torque_axis_nm``: a long table
    of :data:`~pipelines.core.engine_map.MAP_COLUMNS` (~13 ms per node)."""
    tpl = load_bench_template()
    rows: list[dict[str, float]] = []
    for n in np.asarray(speed_axis_rpm, dtype=np.float64):
        for t in np.asarray(torque_axis_nm, dtype=np.float64):
            rows.append(
                {
                    "speed_rpm": float(n),
                    "torque_nm": float(t),
                    **engine_map_point_g_per_s(float(n), float(t), fuel, tpl),
                }
            )
    return pl.DataFrame(rows).select(MAP_COLUMNS)


def synthetic_engine_map(fuel: str = "DF100") -> EngineMap:
    """The map of ``fuel``: its bundled table when there is one, else tabulated now (~23 s)."""
    path = bundled_map_path(fuel)
    if path.is_file():
        return load_engine_map(path)
    return engine_map_from_frame(tabulate_engine_map(fuel=fuel))


def engine_map_g_per_s(
    speed_rpm: npt.ArrayLike, torque_nm: npt.ArrayLike, emap: EngineMap | None = None
) -> dict[str, FloatArray]:
    """Vectorised: fuel, CO2, NOx, CO [g/s] at arrays of speed and torque, by bilinear
    interpolation of the tabulated forward model (the bundled DF100 map by default); keys
    ``fuel_g_per_s, co2_g_per_s, nox_g_per_s, co_g_per_s``."""
    rates = mass_rate_g_per_s(emap or load_engine_map(), speed_rpm, torque_nm)
    return {f"{s}_g_per_s": v for s, v in rates.items()}
