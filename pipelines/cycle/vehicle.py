"""Vehicle, engine and bench set-up: a TOML file validated into frozen dataclasses (docs/method.md §1-4).

The bundled default ``pipelines/data/vehicles/golf4_19tdi_ajm.toml`` is the paper's VW Golf IV
1.9 TDI (engine AJM, Tables 2 and 5); every number in it carries a sibling ``<key>_source`` string
naming where it comes from, or "assumed".

Layout (units in the key names)::

    [vehicle]       name, v_max_kmh, mass_running_order_kg, max_laden_mass_kg,
                    [test_mass_kg], [grade_pct]
    [tyre]          width_mm, aspect_pct, rim_in
    [transmission]  gear_ratios (1..N), final_drive_ratio, driveline_efficiency
    [road_load]     kind = "physical": drag_coefficient, height_m, width_m, rolling_coefficient,
                    air_density_kg_per_m3;  kind = "coastdown": f0_n, f1_n_per_kmh, f2_n_per_kmh2
    [inertia]       optional: wheels_kg_m2 (sum of J_w), powertrain_kg_m2 (J_p) (both or none),
                    rotating_mass_model = "paper" (default) | "gtr15" (:data:`ROTATING_MASS_MODELS`)
    [engine]        name, rated_power_kw, rated_speed_rpm, max_torque_nm, max_torque_speed_rpm,
                    idle_speed_rpm, max_speed_rpm, full_load_speed_rpm[], full_load_torque_nm[]
    [bench]         min_torque_speed_rpm[], min_torque_nm[], grid_speed_step_rpm,
                    grid_torque_step_nm, [grid_speed_origin_rpm], [grid_torque_origin_nm],
                    n_operating_points, crank_resolution_deg

Any invalid entry raises :class:`pipelines.core.errors.ConfigError` naming the file and the key.
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from pipelines.core import toml_values
from pipelines.core.errors import ConfigError
from pipelines.core.toml_values import TomlValueError
from pipelines.cycle.dynamics import (
    dynamic_tyre_radius_m,
    frontal_area_m2,
    mass_factor,
    physical_to_coastdown,
)
from pipelines.cycle.wltc import power_to_mass_ratio_w_per_kg, wltc_class

if TYPE_CHECKING:  # pragma: no cover
    from pipelines.cycle.gearshift.model import GearshiftVehicle

FloatArray = npt.NDArray[np.float64]
DEFAULT_VEHICLE = "golf4_19tdi_ajm.toml"
GTR15_REPRESENTATIVE_LOAD_FRACTION_M1 = 0.15
GTR15_ADDED_MASS_KG = 25.0
GTR15_KR = 1.03
"""GTR 15's kr = 1.03 (the required power of Annex 1 §8 and the power check of Annex 2): the
drivetrain's inertial resistance during acceleration, the same in every gear. The gear shift
always uses it."""
ROTATING_MASS_MODELS: dict[str, str] = {
    "paper": "the paper's Eq. 10-12 with [inertia] moments, else Eq. 13: "
    "delta = 1.04 + 0.0025 (i_0 i_g)^2 (1.45 in 1st, 1.16 in 2nd for the Golf)",
    "gtr15": "GTR 15 Annex 2's kr = 1.03 in every gear, as the gear shift",
}
"""``[inertia] rotating_mass_model``: the mass factor delta of the dynamics back-calculation
(docs/method.md §2.2). Default ``"paper"``, the behaviour before the key existed."""


def default_vehicle_path() -> Path:
    """The bundled default vehicle TOML (the paper's Golf IV 1.9 TDI AJM)."""
    return Path(str(resources.files("pipelines") / "data" / "vehicles" / DEFAULT_VEHICLE))


def gtr15_test_mass_kg(
    mass_running_order_kg: float,
    max_laden_mass_kg: float,
    optional_equipment_kg: float = 0.0,
    load_fraction: float = GTR15_REPRESENTATIVE_LOAD_FRACTION_M1,
) -> float:
    """WLTP test mass TM = MRO + m_opt + 25 kg + f (TPMLM - MRO - m_opt - 25 kg), f = 0.15 for M1.

    UN GTR 15 §3.2 (mass definitions) and Annex 4 (vehicle load representative of 15 % of the maximum
    vehicle load for category M). MRO already includes the 75 kg driver (EU definition). Golf IV:
    1237 + 25 + 0.15 (1780 - 1237 - 25) = 1339.7 kg.
    """
    max_load = (
        max_laden_mass_kg - mass_running_order_kg - optional_equipment_kg - GTR15_ADDED_MASS_KG
    )
    return (
        mass_running_order_kg
        + optional_equipment_kg
        + GTR15_ADDED_MASS_KG
        + load_fraction * max(max_load, 0.0)
    )


@dataclass(frozen=True)
class SpeedCurve:
    """A torque-versus-engine-speed curve (full-load or bench minimum), linearly interpolated and held
    constant outside its speed range."""

    speed_rpm: tuple[float, ...]
    torque_nm: tuple[float, ...]

    def torque_at_nm(self, speed_rpm: npt.ArrayLike) -> FloatArray:
        return np.interp(np.asarray(speed_rpm, dtype=np.float64), self.speed_rpm, self.torque_nm)

    @property
    def power_kw(self) -> FloatArray:
        """P = T 2 pi n / 60 at the curve's own speeds [kW]."""
        return np.asarray(self.torque_nm) * np.asarray(self.speed_rpm) * np.pi / 30.0 / 1e3


@dataclass(frozen=True)
class Tyre:
    width_mm: float
    aspect_pct: float
    rim_in: float

    @property
    def dynamic_radius_m(self) -> float:
        """Eq. 16: r_d = 0.97 (h + r)."""
        return dynamic_tyre_radius_m(self.width_mm, self.aspect_pct, self.rim_in)

    @property
    def label(self) -> str:
        return f"{self.width_mm:g}/{self.aspect_pct:g} R{self.rim_in:g}"


@dataclass(frozen=True)
class PhysicalRoadLoad:
    """Eq. 3-5: C_d, H, B (A_f = 0.9 H B), C_rr, air density."""

    drag_coefficient: float
    height_m: float
    width_m: float
    rolling_coefficient: float
    air_density_kg_per_m3: float
    kind: Literal["physical"] = "physical"

    @property
    def frontal_area_m2(self) -> float:
        return frontal_area_m2(self.height_m, self.width_m)


@dataclass(frozen=True)
class CoastdownRoadLoad:
    """WLTP road-load coefficients: F = f0 + f1 v + f2 v^2, v in km/h (GTR 15 Annex 4)."""

    f0_n: float
    f1_n_per_kmh: float
    f2_n_per_kmh2: float
    kind: Literal["coastdown"] = "coastdown"


@dataclass(frozen=True)
class Engine:
    name: str
    rated_power_kw: float
    rated_speed_rpm: float
    max_torque_nm: float
    max_torque_speed_rpm: float
    idle_speed_rpm: float
    max_speed_rpm: float
    full_load: SpeedCurve

    def full_load_torque_nm(self, speed_rpm: npt.ArrayLike) -> FloatArray:
        return self.full_load.torque_at_nm(speed_rpm)


@dataclass(frozen=True)
class BenchSetup:
    """The dynamometer's minimum-torque curve (hydraulic brake, paper Fig. 7 blue line) and the
    clustering / capture settings of docs/method.md §4."""

    min_torque: SpeedCurve
    grid_speed_step_rpm: float
    grid_torque_step_nm: float
    grid_speed_origin_rpm: float
    grid_torque_origin_nm: float
    n_operating_points: int
    crank_resolution_deg: float

    def min_torque_nm(self, speed_rpm: npt.ArrayLike) -> FloatArray:
        return self.min_torque.torque_at_nm(speed_rpm)


@dataclass(frozen=True)
class Vehicle:
    name: str
    v_max_kmh: float
    mass_running_order_kg: float
    max_laden_mass_kg: float
    test_mass_kg: float
    grade_pct: float
    tyre: Tyre
    gear_ratios: tuple[float, ...]
    final_drive_ratio: float
    driveline_efficiency: float
    road_load: PhysicalRoadLoad | CoastdownRoadLoad
    wheel_inertia_kg_m2: float | None
    powertrain_inertia_kg_m2: float | None
    engine: Engine
    bench: BenchSetup
    source_path: str = ""
    rotating_mass_model: str = "paper"
    """:data:`ROTATING_MASS_MODELS` key: how the dynamics take the rotating masses."""

    @property
    def n_gears(self) -> int:
        return len(self.gear_ratios)

    @property
    def dynamic_radius_m(self) -> float:
        return self.tyre.dynamic_radius_m

    @property
    def pmr_w_per_kg(self) -> float:
        return power_to_mass_ratio_w_per_kg(self.engine.rated_power_kw, self.mass_running_order_kg)

    @property
    def wltc_class(self) -> str:
        return wltc_class(self.pmr_w_per_kg, self.v_max_kmh)

    @property
    def ndv_rpm_per_kmh(self) -> FloatArray:
        """n/v per gear 1..N: 60 i_g i_0 / (2 pi r_d 3.6) [rpm per km/h] (Eq. 14)."""
        i_tot = np.asarray(self.gear_ratios) * self.final_drive_ratio
        return 60.0 * i_tot / (2.0 * np.pi * self.dynamic_radius_m * 3.6)

    def mass_factor_per_gear(self) -> FloatArray:
        """delta for gears 1..N (:attr:`rotating_mass_model`: Eq. 10-12 with inertias, else
        Eq. 13; or GTR 15's kr)."""
        i_g = np.asarray(self.gear_ratios, dtype=np.float64)
        return self.mass_factor(i_g)

    def mass_factor(self, gear_ratio: npt.ArrayLike) -> FloatArray:
        """delta per second for the gear ratios i_g (0 in neutral) by :attr:`rotating_mass_model`:
        ``"paper"``, Eq. 10-12 with the [inertia] moments, else Eq. 13; ``"gtr15"``, kr = 1.03."""
        i_g = np.asarray(gear_ratio, dtype=np.float64)
        if self.rotating_mass_model == "gtr15":
            return np.full(i_g.shape, GTR15_KR)
        return mass_factor(
            i_g * self.final_drive_ratio,
            i_g,
            self.final_drive_ratio,
            mass_kg=self.test_mass_kg,
            dynamic_radius_m=self.dynamic_radius_m,
            driveline_efficiency=self.driveline_efficiency,
            wheel_inertia_kg_m2=self.wheel_inertia_kg_m2,
            powertrain_inertia_kg_m2=self.powertrain_inertia_kg_m2,
        )

    def road_load_coefficients(self) -> tuple[float, float, float]:
        """(f0 [N], f1 [N/(km/h)], f2 [N/(km/h)^2]) of the road load, converted when physical."""
        rl = self.road_load
        if isinstance(rl, CoastdownRoadLoad):
            return rl.f0_n, rl.f1_n_per_kmh, rl.f2_n_per_kmh2
        grade_rad = float(np.arctan(self.grade_pct / 100.0))
        f0, f1, f2 = physical_to_coastdown(
            self.test_mass_kg,
            rl.rolling_coefficient,
            rl.drag_coefficient,
            rl.frontal_area_m2,
            rl.air_density_kg_per_m3,
        )
        return f0 * float(np.cos(grade_rad)), f1, f2


# ----------------------------------------------------------------------------------------------
# validation helpers


@contextmanager
def _config_key(path: Path) -> Iterator[None]:
    """A broken TOML value rule (:mod:`pipelines.core.toml_values`) as a ConfigError naming the key."""
    try:
        yield
    except TomlValueError as exc:
        raise ConfigError(path, exc.key, exc.detail) from None


TABLE_KEYS: dict[str, frozenset[str]] = {
    "vehicle": frozenset(
        {"name", "v_max_kmh", "mass_running_order_kg", "max_laden_mass_kg", "test_mass_kg",
         "grade_pct"}
    ),
    "tyre": frozenset({"width_mm", "aspect_pct", "rim_in"}),
    "transmission": frozenset({"gear_ratios", "final_drive_ratio", "driveline_efficiency"}),
    "inertia": frozenset({"wheels_kg_m2", "powertrain_kg_m2", "rotating_mass_model"}),
    "engine": frozenset(
        {"name", "rated_power_kw", "rated_speed_rpm", "max_torque_nm", "max_torque_speed_rpm",
         "idle_speed_rpm", "max_speed_rpm", "full_load_speed_rpm", "full_load_torque_nm"}
    ),
    "bench": frozenset(
        {"min_torque_speed_rpm", "min_torque_nm", "grid_speed_step_rpm", "grid_torque_step_nm",
         "grid_speed_origin_rpm", "grid_torque_origin_nm", "n_operating_points",
         "crank_resolution_deg"}
    ),
}  # fmt: skip
"""The keys each table of a vehicle TOML may hold (besides documentation keys: ``source``,
``notes``, ``description``, ``*_source``, ``*_note``); any other key is refused (a typo such as
``gear_ratio`` would otherwise be silently ignored and a default used)."""
ROAD_LOAD_KEYS: dict[str, frozenset[str]] = {
    "physical": frozenset(
        {"kind", "drag_coefficient", "height_m", "width_m", "rolling_coefficient",
         "air_density_kg_per_m3"}
    ),
    "coastdown": frozenset({"kind", "f0_n", "f1_n_per_kmh", "f2_n_per_kmh2"}),
}  # fmt: skip
PLAUSIBLE_RANGES: dict[str, tuple[float, float]] = {
    "vehicle.v_max_kmh": (20.0, 450.0),
    "vehicle.mass_running_order_kg": (100.0, 60_000.0),
    "vehicle.max_laden_mass_kg": (100.0, 60_000.0),
    "vehicle.test_mass_kg": (100.0, 60_000.0),
    "tyre.width_mm": (50.0, 600.0),
    "tyre.aspect_pct": (20.0, 100.0),
    "tyre.rim_in": (8.0, 30.0),
    "transmission.gear_ratios": (0.2, 20.0),
    "transmission.final_drive_ratio": (1.0, 15.0),
    "transmission.driveline_efficiency": (0.5, 1.0),
    "engine.rated_power_kw": (1.0, 2_000.0),
    "engine.rated_speed_rpm": (500.0, 10_000.0),
    "engine.max_speed_rpm": (500.0, 12_000.0),
    "engine.idle_speed_rpm": (300.0, 2_000.0),
    "engine.max_torque_nm": (5.0, 10_000.0),
    "bench.crank_resolution_deg": (0.01, 2.0),
}
"""Vehicle- and engine-like ranges (vehicles of WLTP classes 1-3 up to heavy goods vehicles):
masses 100 kg (a quadricycle) to 60 t; v_max 20-450 km/h; tyres 50-600 mm wide, aspect 20-100 %,
rims 8-30 in; gear ratios 0.2-20, final drive 1-15, driveline efficiency 50-100 %; engines 1 kW to
2 MW, rated speed 500-10,000 rpm, governed speed up to 12,000 rpm, idle 300-2,000 rpm, torque
5 N m to 10 kN m; crank-angle resolution 0.01-2 deg (an indicating system's range). A value
outside is a unit or typing error (kg for t, rpm for krpm) and is refused with its key."""


def _check_table_keys(t: dict[str, Any], section: str, path: Path, allowed: frozenset[str]) -> None:
    with _config_key(path):
        toml_values.check_keys(t, section, (), allowed)


def _check_plausible(path: Path, key: str, value: float | tuple[float, ...]) -> None:
    lo, hi = PLAUSIBLE_RANGES[key]
    for v in value if isinstance(value, tuple) else (value,):
        if not (lo <= float(v) <= hi):
            raise ConfigError(
                path, key, f"{v:g} outside [{lo:g}, {hi:g}], the plausible range; check its unit"
            )


def _table(doc: dict[str, Any], name: str, path: Path, *, required: bool = True) -> dict[str, Any]:
    with _config_key(path):
        t = toml_values.table(doc, name, required=required)
    if name in TABLE_KEYS:
        _check_table_keys(t, name, path, TABLE_KEYS[name])
    return t


def _number(
    t: dict[str, Any],
    section: str,
    key: str,
    path: Path,
    *,
    positive: bool = True,
    default: float | None = None,
    upper: float | None = None,
) -> float:
    with _config_key(path):
        return toml_values.number(t, key, section, positive=positive, hi=upper, default=default)


def _string(t: dict[str, Any], section: str, key: str, path: Path) -> str:
    with _config_key(path):
        return toml_values.string(t, key, section)


def _array(
    t: dict[str, Any], section: str, key: str, path: Path, *, min_len: int = 2
) -> tuple[float, ...]:
    with _config_key(path):
        return toml_values.numbers(t, key, section, min_len=min_len)


def _curve(
    t: dict[str, Any], section: str, speed_key: str, torque_key: str, path: Path
) -> SpeedCurve:
    speed = _array(t, section, speed_key, path)
    torque = _array(t, section, torque_key, path)
    if len(speed) != len(torque):
        raise ConfigError(
            path,
            f"{section}.{torque_key}",
            f"has {len(torque)} values but {speed_key} has {len(speed)}",
        )
    if not np.all(np.diff(speed) > 0):
        raise ConfigError(path, f"{section}.{speed_key}", "speeds must be strictly increasing")
    if speed[0] <= 0:
        raise ConfigError(path, f"{section}.{speed_key}", "speeds must be positive")
    if min(torque) < 0:
        raise ConfigError(path, f"{section}.{torque_key}", "torques must not be negative")
    return SpeedCurve(speed, torque)


def _parse_engine(doc: dict[str, Any], path: Path) -> Engine:
    t = _table(doc, "engine", path)
    s = "engine"
    eng = Engine(
        name=_string(t, s, "name", path),
        rated_power_kw=_number(t, s, "rated_power_kw", path),
        rated_speed_rpm=_number(t, s, "rated_speed_rpm", path),
        max_torque_nm=_number(t, s, "max_torque_nm", path),
        max_torque_speed_rpm=_number(t, s, "max_torque_speed_rpm", path),
        idle_speed_rpm=_number(t, s, "idle_speed_rpm", path),
        max_speed_rpm=_number(t, s, "max_speed_rpm", path),
        full_load=_curve(t, s, "full_load_speed_rpm", "full_load_torque_nm", path),
    )
    if not eng.idle_speed_rpm < eng.rated_speed_rpm <= eng.max_speed_rpm:
        raise ConfigError(
            path, "engine.rated_speed_rpm", "need idle_speed_rpm < rated_speed_rpm <= max_speed_rpm"
        )
    fl = eng.full_load
    if fl.speed_rpm[0] > eng.idle_speed_rpm or fl.speed_rpm[-1] < eng.rated_speed_rpm:
        raise ConfigError(
            path, "engine.full_load_speed_rpm", "the full-load curve must span idle to rated speed"
        )
    # The curve must agree with the declared figures (paper Table 5): max torque within 1 %, the
    # power at rated speed within 2 %, and no more power elsewhere than at rated speed (+2 %).
    t_max = max(fl.torque_nm)
    if abs(t_max - eng.max_torque_nm) > 0.01 * eng.max_torque_nm:
        raise ConfigError(
            path,
            "engine.full_load_torque_nm",
            f"curve maximum {t_max:g} N m differs from max_torque_nm {eng.max_torque_nm:g}",
        )
    dense = np.linspace(fl.speed_rpm[0], fl.speed_rpm[-1], 2001)
    p_dense = fl.torque_at_nm(dense) * dense * np.pi / 30e3
    p_rated = float(fl.torque_at_nm(eng.rated_speed_rpm)) * eng.rated_speed_rpm * np.pi / 30e3
    if (
        abs(p_rated - eng.rated_power_kw) > 0.02 * eng.rated_power_kw
        or p_dense.max() > 1.02 * eng.rated_power_kw
    ):
        raise ConfigError(
            path,
            "engine.full_load_torque_nm",
            f"curve power at rated speed {p_rated:.1f} kW (max {p_dense.max():.1f} kW) "
            f"differs from rated_power_kw {eng.rated_power_kw:g} by more than 2 %",
        )
    return eng


def _parse_bench(doc: dict[str, Any], path: Path) -> BenchSetup:
    t = _table(doc, "bench", path)
    s = "bench"
    n_ops = t.get("n_operating_points")
    if isinstance(n_ops, bool) or not isinstance(n_ops, int) or n_ops < 1:
        raise ConfigError(
            path, "bench.n_operating_points", f"must be a positive integer, got {n_ops!r}"
        )
    return BenchSetup(
        min_torque=_curve(t, s, "min_torque_speed_rpm", "min_torque_nm", path),
        grid_speed_step_rpm=_number(t, s, "grid_speed_step_rpm", path),
        grid_torque_step_nm=_number(t, s, "grid_torque_step_nm", path),
        grid_speed_origin_rpm=_number(
            t, s, "grid_speed_origin_rpm", path, positive=False, default=0.0
        ),
        grid_torque_origin_nm=_number(
            t, s, "grid_torque_origin_nm", path, positive=False, default=0.0
        ),
        n_operating_points=n_ops,
        crank_resolution_deg=_number(t, s, "crank_resolution_deg", path, upper=720.0),
    )


def _parse_road_load(doc: dict[str, Any], path: Path) -> PhysicalRoadLoad | CoastdownRoadLoad:
    t = _table(doc, "road_load", path)
    s = "road_load"
    kind = t.get("kind")
    if kind in ROAD_LOAD_KEYS:
        _check_table_keys(t, s, path, ROAD_LOAD_KEYS[kind])
    if kind == "physical":
        return PhysicalRoadLoad(
            drag_coefficient=_number(t, s, "drag_coefficient", path, upper=2.0),
            height_m=_number(t, s, "height_m", path, upper=5.0),
            width_m=_number(t, s, "width_m", path, upper=5.0),
            rolling_coefficient=_number(t, s, "rolling_coefficient", path, upper=0.1),
            air_density_kg_per_m3=_number(t, s, "air_density_kg_per_m3", path, upper=2.0),
        )
    if kind == "coastdown":
        return CoastdownRoadLoad(
            f0_n=_number(t, s, "f0_n", path),
            f1_n_per_kmh=_number(t, s, "f1_n_per_kmh", path, positive=False),
            f2_n_per_kmh2=_number(t, s, "f2_n_per_kmh2", path),
        )
    raise ConfigError(path, "road_load.kind", f'must be "physical" or "coastdown", got {kind!r}')


def parse_vehicle(doc: dict[str, Any], path: Path) -> Vehicle:
    """Validate a parsed TOML document into a :class:`Vehicle` (``path`` names it in errors)."""
    v = _table(doc, "vehicle", path)
    s = "vehicle"
    mro = _number(v, s, "mass_running_order_kg", path)
    tpmlm = _number(v, s, "max_laden_mass_kg", path)
    if tpmlm < mro:
        raise ConfigError(
            path, "vehicle.max_laden_mass_kg", "must not be below mass_running_order_kg"
        )
    test_mass = _number(v, s, "test_mass_kg", path, default=gtr15_test_mass_kg(mro, tpmlm))
    grade_pct = _number(v, s, "grade_pct", path, positive=False, default=0.0)
    if abs(grade_pct) > 30:
        raise ConfigError(path, "vehicle.grade_pct", f"must be within +-30 %, got {grade_pct}")

    ty = _table(doc, "tyre", path)
    tyre = Tyre(
        width_mm=_number(ty, "tyre", "width_mm", path),
        aspect_pct=_number(ty, "tyre", "aspect_pct", path, upper=100.0),
        rim_in=_number(ty, "tyre", "rim_in", path),
    )
    tr = _table(doc, "transmission", path)
    ratios = _array(tr, "transmission", "gear_ratios", path, min_len=1)
    if min(ratios) <= 0 or not np.all(np.diff(ratios) < 0):
        raise ConfigError(
            path,
            "transmission.gear_ratios",
            "ratios must be positive and strictly decreasing (gear 1 first)",
        )
    final_drive = _number(tr, "transmission", "final_drive_ratio", path)
    eta = _number(tr, "transmission", "driveline_efficiency", path, upper=1.0)

    inertia = _table(doc, "inertia", path, required=False)
    moments = bool(inertia) and bool({"wheels_kg_m2", "powertrain_kg_m2"} & set(inertia))
    j_w = _number(inertia, "inertia", "wheels_kg_m2", path) if moments else None
    j_p = _number(inertia, "inertia", "powertrain_kg_m2", path) if moments else None
    model = (
        _string(inertia, "inertia", "rotating_mass_model", path)
        if inertia and "rotating_mass_model" in inertia
        else "paper"
    )
    if model not in ROTATING_MASS_MODELS:
        raise ConfigError(
            path,
            "inertia.rotating_mass_model",
            f"must be one of {sorted(ROTATING_MASS_MODELS)}, got {model!r}",
        )

    with _config_key(path):
        toml_values.check_keys(doc, "vehicle TOML", (), {*TABLE_KEYS, "road_load"})
    vehicle = Vehicle(
        name=_string(v, s, "name", path),
        v_max_kmh=_number(v, s, "v_max_kmh", path),
        mass_running_order_kg=mro,
        max_laden_mass_kg=tpmlm,
        test_mass_kg=test_mass,
        grade_pct=grade_pct,
        tyre=tyre,
        gear_ratios=ratios,
        final_drive_ratio=final_drive,
        driveline_efficiency=eta,
        road_load=_parse_road_load(doc, path),
        wheel_inertia_kg_m2=j_w,
        powertrain_inertia_kg_m2=j_p,
        engine=_parse_engine(doc, path),
        bench=_parse_bench(doc, path),
        source_path=str(path),
        rotating_mass_model=model,
    )
    e = vehicle.engine
    for key, value in {
        "vehicle.v_max_kmh": vehicle.v_max_kmh,
        "vehicle.mass_running_order_kg": mro,
        "vehicle.max_laden_mass_kg": tpmlm,
        "vehicle.test_mass_kg": test_mass,
        "tyre.width_mm": tyre.width_mm,
        "tyre.aspect_pct": tyre.aspect_pct,
        "tyre.rim_in": tyre.rim_in,
        "transmission.gear_ratios": ratios,
        "transmission.final_drive_ratio": final_drive,
        "transmission.driveline_efficiency": eta,
        "engine.rated_power_kw": e.rated_power_kw,
        "engine.rated_speed_rpm": e.rated_speed_rpm,
        "engine.max_speed_rpm": e.max_speed_rpm,
        "engine.idle_speed_rpm": e.idle_speed_rpm,
        "engine.max_torque_nm": e.max_torque_nm,
        "bench.crank_resolution_deg": vehicle.bench.crank_resolution_deg,
    }.items():
        _check_plausible(path, key, value)
    return vehicle


def load_vehicle(path: Path | None = None) -> Vehicle:
    """Read and validate a vehicle TOML; ``None`` loads the bundled Golf IV 1.9 TDI (AJM)."""
    src = Path(path) if path is not None else default_vehicle_path()
    try:
        text = src.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(src, "file", f"cannot read vehicle file: {exc}") from exc
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(src, "toml-syntax", f"not valid TOML: {exc}") from exc
    return parse_vehicle(doc, src)


def to_gearshift_vehicle(v: Vehicle) -> GearshiftVehicle:
    """The inputs of the GTR 15 Annex 2 gear-shift calculation (``pipelines.cycle.gearshift.calculation``).

    ndv per gear from Eq. 14; road load as f0/f1/f2 (converted when physical); the full-load power
    curve P = T n pi / 30 at the curve's speeds; n_lim = the engine's maximum speed.
    """
    from pipelines.cycle.gearshift.model import GearshiftVehicle

    f0, f1, f2 = v.road_load_coefficients()
    return GearshiftVehicle(
        wltc_class=v.wltc_class,
        rated_power_kw=v.engine.rated_power_kw,
        rated_speed_rpm=v.engine.rated_speed_rpm,
        idle_speed_rpm=v.engine.idle_speed_rpm,
        ndv_rpm_per_kmh=v.ndv_rpm_per_kmh,
        test_mass_kg=v.test_mass_kg,
        mass_running_order_kg=v.mass_running_order_kg,
        f0_n=f0,
        f1_n_per_kmh=f1,
        f2_n_per_kmh2=f2,
        full_load_speed_rpm=np.asarray(v.engine.full_load.speed_rpm, dtype=np.float64),
        full_load_power_kw=v.engine.full_load.power_kw,
        n_lim_rpm=v.engine.max_speed_rpm,
    )
