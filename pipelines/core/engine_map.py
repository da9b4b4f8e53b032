"""A tabulated engine map: mass rates of fuel, CO2, NOx and CO on a speed x torque grid, evaluated
at any (speed, torque) arrays by bilinear interpolation; and the mapping of another engine's
operating points onto the map's engine by normalised speed and torque.

The bundled maps (``pipelines/data/engine_map/synthetic_<fuel>.csv``) are the synthetic bench's
forward model (``pipelines.synthetic.engine_map``: the heat input solved to the torque, the flows
and the engine-out exhaust by atom balance) for each fuel of its template (DF100 ... DF70),
tabulated by
``scripts/tabulate_engine_map.py``. It is the *truth* against which :mod:`pipelines.cycle.op_selection`
measures how well a few operating points stand for the cycle, and against which the tests and
``benchmarks/accuracy_cycle_truth.py`` judge the cycle's g/km; the analysis never reads it.

Bilinear interpolation on a rectangular grid (e.g. Press et al., *Numerical Recipes*, 3rd ed.,
§3.6.1); outside the grid the value at the nearest edge is held. Normalised engine coordinates
follow the usual normalised-map convention (as in the WHTC's denormalisation, UN GTR 4 §7.4.2):
n* = (n - n_idle) / (n_rated - n_idle), T* = T / T_max; the mass rate of the other engine is the
map's at the same (n*, T*) times P_rated / P_rated,map (a constant, so relative errors of a cycle
integral do not depend on it).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import numpy.typing as npt
import polars as pl

FloatArray = npt.NDArray[np.float64]

SPECIES: tuple[str, ...] = ("fuel", "co2", "nox", "co")
"""The mass rates a map carries, as ``<species>_g_per_s`` columns."""
MAP_COLUMNS: tuple[str, ...] = ("speed_rpm", "torque_nm", *(f"{s}_g_per_s" for s in SPECIES))

BUNDLED_MAP_DIR = Path(str(resources.files("pipelines") / "data" / "engine_map"))
BUNDLED_MAP_PATH = BUNDLED_MAP_DIR / "synthetic_df100.csv"


def bundled_map_path(fuel: str = "DF100") -> Path:
    """The bundled map of a fuel of the synthetic bench's template
    (``synthetic_<fuel>.csv``; DF100, DF90, DF80, DF70)."""
    return BUNDLED_MAP_DIR / f"synthetic_{fuel.lower()}.csv"


@dataclass(frozen=True)
class ReferenceEngine:
    """The engine a map belongs to: idle and rated speed, maximum torque, rated power."""

    idle_speed_rpm: float
    rated_speed_rpm: float
    max_torque_nm: float
    rated_power_kw: float


SYNTHETIC_BENCH_ENGINE = ReferenceEngine(
    idle_speed_rpm=900.0, rated_speed_rpm=4000.0, max_torque_nm=285.0, rated_power_kw=85.0
)
"""The synthetic bench's engine, the VW AJM 1.9 TDI: rated 85 kW at 4000 rpm and 285 N m (paper
Table 5); idle 900 rpm (the bundled vehicle TOML, assumed there)."""


@dataclass(frozen=True)
class EngineMap:
    """Mass rates [g/s] per species on the grid ``speed_rpm`` x ``torque_nm`` (both ascending)."""

    speed_rpm: FloatArray
    torque_nm: FloatArray
    rates_g_per_s: dict[str, FloatArray]
    engine: ReferenceEngine = SYNTHETIC_BENCH_ENGINE

    def __post_init__(self) -> None:
        shape = (self.speed_rpm.size, self.torque_nm.size)
        if self.speed_rpm.size < 2 or self.torque_nm.size < 2:
            raise ValueError("an engine map needs at least two speeds and two torques")
        if np.any(np.diff(self.speed_rpm) <= 0) or np.any(np.diff(self.torque_nm) <= 0):
            raise ValueError("engine-map axes must be strictly ascending")
        for s, v in self.rates_g_per_s.items():
            if v.shape != shape:
                raise ValueError(f"{s}: rates of shape {v.shape}, grid is {shape}")


def engine_map_from_frame(
    frame: pl.DataFrame, engine: ReferenceEngine = SYNTHETIC_BENCH_ENGINE
) -> EngineMap:
    """An :class:`EngineMap` from a long table (:data:`MAP_COLUMNS`, one row per grid node, every
    node of the speed x torque product present once)."""
    missing = [c for c in MAP_COLUMNS if c not in frame.columns]
    if missing:
        raise ValueError(f"engine-map table lacks columns {missing}")
    df = frame.sort("speed_rpm", "torque_nm")
    speeds = np.unique(df["speed_rpm"].to_numpy().astype(np.float64))
    torques = np.unique(df["torque_nm"].to_numpy().astype(np.float64))
    if df.height != speeds.size * torques.size:
        raise ValueError(
            f"engine-map table has {df.height} rows, the grid {speeds.size} x {torques.size} nodes"
        )
    rates = {
        s: df[f"{s}_g_per_s"].to_numpy().astype(np.float64).reshape(speeds.size, torques.size)
        for s in SPECIES
    }
    return EngineMap(speeds, torques, rates, engine)


def load_engine_map(path: Path | None = None) -> EngineMap:
    """The bundled synthetic-bench DF100 map, or a table of :data:`MAP_COLUMNS` at ``path``."""
    return engine_map_from_frame(pl.read_csv(path or BUNDLED_MAP_PATH, comment_prefix="#"))


def _bracket(axis: FloatArray, x: FloatArray) -> tuple[npt.NDArray[np.intp], FloatArray]:
    """Lower node index and fractional position of ``x`` on ``axis`` (held at the edges)."""
    xc = np.clip(x, axis[0], axis[-1])
    i = np.clip(np.searchsorted(axis, xc, side="right") - 1, 0, axis.size - 2)
    return i, (xc - axis[i]) / (axis[i + 1] - axis[i])


def mass_rate_g_per_s(
    emap: EngineMap, speed_rpm: npt.ArrayLike, torque_nm: npt.ArrayLike
) -> dict[str, FloatArray]:
    """Bilinear interpolation of every species' mass rate at the points (``speed_rpm``,
    ``torque_nm``) [g/s], same shape as the inputs; NaN where an input is NaN; held at the grid's
    edges outside it. f = (1-u)(1-v) f00 + u(1-v) f10 + (1-u) v f01 + u v f11."""
    n = np.asarray(speed_rpm, dtype=np.float64)
    t = np.asarray(torque_nm, dtype=np.float64)
    n, t = np.broadcast_arrays(n, t)
    bad = ~(np.isfinite(n) & np.isfinite(t))
    i, u = _bracket(emap.speed_rpm, np.where(bad, emap.speed_rpm[0], n))
    j, v = _bracket(emap.torque_nm, np.where(bad, emap.torque_nm[0], t))
    out: dict[str, FloatArray] = {}
    for s, f in emap.rates_g_per_s.items():
        val = (
            (1 - u) * (1 - v) * f[i, j]
            + u * (1 - v) * f[i + 1, j]
            + (1 - u) * v * f[i, j + 1]
            + u * v * f[i + 1, j + 1]
        )
        out[s] = np.where(bad, np.nan, val)
    return out


def on_map_engine(
    speed_rpm: npt.ArrayLike,
    torque_nm: npt.ArrayLike,
    engine: ReferenceEngine,
    map_engine: ReferenceEngine = SYNTHETIC_BENCH_ENGINE,
) -> tuple[FloatArray, FloatArray, float]:
    """Operating points of ``engine`` placed on the map's engine at equal normalised speed
    n* = (n - n_idle)/(n_rated - n_idle) and normalised torque T* = T / T_max (the normalised-map
    convention of UN GTR 4 §7.4.2). Returns the map's speed and torque and the factor
    P_rated / P_rated,map by which the map's mass rates are scaled to ``engine``."""
    n = np.asarray(speed_rpm, dtype=np.float64)
    t = np.asarray(torque_nm, dtype=np.float64)
    n_star = (n - engine.idle_speed_rpm) / (engine.rated_speed_rpm - engine.idle_speed_rpm)
    n_map = map_engine.idle_speed_rpm + n_star * (
        map_engine.rated_speed_rpm - map_engine.idle_speed_rpm
    )
    t_map = t / engine.max_torque_nm * map_engine.max_torque_nm
    return n_map, t_map, engine.rated_power_kw / map_engine.rated_power_kw


def vehicle_mass_rate_g_per_s(
    emap: EngineMap,
    speed_rpm: npt.ArrayLike,
    torque_nm: npt.ArrayLike,
    engine: ReferenceEngine | None = None,
) -> dict[str, FloatArray]:
    """Mass rates of an engine's points [g/s]: the map itself when ``engine`` is None or the map's
    own engine, else the map at the normalised point (:func:`on_map_engine`) times the power
    ratio."""
    if engine is None or engine == emap.engine:
        return mass_rate_g_per_s(emap, speed_rpm, torque_nm)
    n_map, t_map, scale = on_map_engine(speed_rpm, torque_nm, engine, emap.engine)
    return {s: scale * v for s, v in mass_rate_g_per_s(emap, n_map, t_map).items()}
