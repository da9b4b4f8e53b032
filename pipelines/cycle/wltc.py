"""The WLTC drive cycle: class selection, speed trace, acceleration, distances (docs/method.md §1).

UN GTR No. 15 Annex 1: the class follows from the power-to-mass ratio PMR = P_rated / m_ro
[W/kg] and the vehicle's maximum speed. The paper's Table 1 prints the boundaries inconsistently;
the corrected rule (GTR 15 Annex 1 §2) is

* class 1: PMR <= 22 W/kg
* class 2: 22 < PMR <= 34 W/kg
* class 3a: PMR > 34 W/kg and v_max < 120 km/h
* class 3b: PMR > 34 W/kg and v_max >= 120 km/h

The traces (1 Hz, km/h) are the GTR 15 Annex 1 tables, bundled as
``pipelines/data/wltc_cycles.csv`` (provenance in ``pipelines/data/README.md``).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
import numpy.typing as npt
import polars as pl

from pipelines.core.errors import ConfigError

WLTC_CLASSES: tuple[str, ...] = ("1", "2", "3a", "3b")
PMR_CLASS_1_MAX_W_PER_KG = 22.0
PMR_CLASS_2_MAX_W_PER_KG = 34.0
V_MAX_CLASS_3B_MIN_KMH = 120.0
PHASE_ORDER: tuple[str, ...] = ("low", "medium", "high", "extra_high")


def wltc_cycles_path() -> Path:
    """Path of the bundled WLTC trace file (classes 1, 2, 3a, 3b; columns class,time_s,speed_kmh,phase)."""
    return Path(str(resources.files("pipelines") / "data" / "wltc_cycles.csv"))


def power_to_mass_ratio_w_per_kg(rated_power_kw: float, mass_running_order_kg: float) -> float:
    """PMR = P_rated / m_ro in W/kg (GTR 15 §3.3.1; the paper calls m_ro the curb mass).

    Golf IV 1.9 TDI: 85 kW / 1237 kg = 68.7 W/kg.
    """
    if not rated_power_kw > 0:
        raise ValueError(f"rated power must be positive, got {rated_power_kw} kW")
    if not mass_running_order_kg > 0:
        raise ValueError(f"mass in running order must be positive, got {mass_running_order_kg} kg")
    return rated_power_kw * 1e3 / mass_running_order_kg


def wltc_class(pmr_w_per_kg: float, v_max_kmh: float) -> str:
    """WLTC class from PMR [W/kg] and v_max [km/h] (GTR 15 Annex 1 §2; paper Table 1, corrected).

    Returns ``"1"``, ``"2"``, ``"3a"`` or ``"3b"``. Boundaries: PMR <= 22 -> 1; 22 < PMR <= 34 -> 2;
    PMR > 34 -> 3a if v_max < 120 km/h else 3b.
    """
    if not (np.isfinite(pmr_w_per_kg) and pmr_w_per_kg > 0):
        raise ValueError(f"PMR must be a positive number, got {pmr_w_per_kg}")
    if not (np.isfinite(v_max_kmh) and v_max_kmh > 0):
        raise ValueError(f"v_max must be a positive number, got {v_max_kmh}")
    if pmr_w_per_kg <= PMR_CLASS_1_MAX_W_PER_KG:
        return "1"
    if pmr_w_per_kg <= PMR_CLASS_2_MAX_W_PER_KG:
        return "2"
    return "3b" if v_max_kmh >= V_MAX_CLASS_3B_MIN_KMH else "3a"


def acceleration_mps2(speed_kmh: npt.ArrayLike) -> np.ndarray:
    """GTR 15 forward-difference acceleration: a_i = (v_(i+1) - v_i) / 3.6 [m/s^2], last second 0.

    ``speed_kmh`` is a 1 Hz trace.
    """
    v = np.asarray(speed_kmh, dtype=np.float64)
    a = np.zeros_like(v)
    if v.size > 1:
        a[:-1] = np.diff(v) / 3.6
    return a


def load_wltc_cycle(wltc_class: str, path: Path | None = None) -> pl.DataFrame:
    """The WLTC trace of one class as a frame.

    Columns: ``wltc_class`` (str), ``time_s`` (i64), ``speed_kmh`` (f64), ``accel_mps2`` (f64, GTR
    forward difference, see :func:`acceleration_mps2`), ``phase`` (str). ``path`` defaults to the
    bundled file; a file without the class or the columns raises :class:`ConfigError`.
    """
    if wltc_class not in WLTC_CLASSES:
        raise ValueError(f"unknown WLTC class {wltc_class!r}; expected one of {WLTC_CLASSES}")
    src = path if path is not None else wltc_cycles_path()
    raw = pl.read_csv(src, schema_overrides={"class": pl.Utf8})
    needed = {"class", "time_s", "speed_kmh", "phase"}
    missing = needed - set(raw.columns)
    if missing:
        raise ConfigError(src, "wltc-columns", f"missing columns {sorted(missing)}")
    cyc = raw.filter(pl.col("class") == wltc_class).sort("time_s")
    if cyc.height == 0:
        raise ConfigError(src, "wltc-class", f"no rows for class {wltc_class!r}")
    t = cyc["time_s"].to_numpy()
    if not np.array_equal(t, np.arange(t[0], t[0] + t.size)):
        raise ConfigError(src, "wltc-sampling", "time_s must be a gap-free 1 Hz sequence")
    v = cyc["speed_kmh"].cast(pl.Float64).to_numpy()
    return pl.DataFrame(
        {
            "wltc_class": pl.Series([wltc_class] * cyc.height, dtype=pl.Utf8),
            "time_s": cyc["time_s"].cast(pl.Int64),
            "speed_kmh": v,
            "accel_mps2": acceleration_mps2(v),
            "phase": cyc["phase"].cast(pl.Utf8),
        }
    )


# Cycle distances [km] per class: GTR 15 Annex 1 traces, sum(v)/3600, as listed (with four
# independent copies cross-checked) in pipelines/data/README.md; 3b, 2 and 1 also equal the
# d_cycle results of the HORIBA/UNECE MATLAB reference cases (23266.3, 22649.1, 11427.7 m).
WLTC_DISTANCE_KM: dict[str, float] = {"1": 11.4277, "2": 22.6491, "3a": 23.1936, "3b": 23.2663}


def with_driven_speed(cycle: pl.DataFrame, speed_kmh: npt.ArrayLike) -> pl.DataFrame:
    """The cycle with the speed actually driven (e.g. after GTR 15 Annex 1 §8-9 downscaling, capping
    or compensation by the gear-shift stage) and its acceleration recomputed (GTR forward difference).
    """
    v = np.asarray(speed_kmh, dtype=np.float64)
    if v.shape != (cycle.height,):
        raise ValueError(f"need one speed per second ({cycle.height}), got shape {v.shape}")
    return cycle.with_columns(
        pl.Series("speed_kmh", v), pl.Series("accel_mps2", acceleration_mps2(v))
    )


def cycle_distance_km(speed_kmh: npt.ArrayLike, dt_s: float = 1.0) -> float:
    """Distance of a speed trace: sum(v) dt / 3600 [km].

    At 1 Hz this equals the trapezoid rule whenever the trace starts and ends at standstill, as every
    WLTC phase does (GTR 15 Annex 1; 3b: 23.266 km).
    """
    v = np.asarray(speed_kmh, dtype=np.float64)
    return float(v.sum() * dt_s / 3600.0)


def phase_summary(cycle: pl.DataFrame) -> pl.DataFrame:
    """Per phase (in cycle order): duration, distance [km], v_max [km/h], mean speed [km/h].

    Duration counts the phase's samples minus one (the GTR's phase durations: 589, 433, 455, 323 s for
    class 3; the split second at standstill belongs to the earlier phase in the bundled file, which
    leaves distances unchanged because v = 0 there). Includes a last row ``phase = "total"``.
    """
    # Phases are contiguous blocks; class 1 repeats "low": group consecutive runs instead.
    runs = (
        cycle.with_columns(
            (pl.col("phase") != pl.col("phase").shift(1)).fill_null(True).cum_sum().alias("_run")
        )
        .group_by("_run", maintain_order=True)
        .agg(
            pl.col("phase").first(),
            pl.len().alias("n"),
            (pl.col("speed_kmh").sum() / 3600.0).alias("distance_km"),
            pl.col("speed_kmh").max().alias("v_max_kmh"),
            pl.col("speed_kmh").mean().alias("mean_speed_kmh"),
        )
    )
    n = runs["n"].to_numpy()
    duration = n.copy()
    duration[0] = n[0] - 1  # the first phase starts at t = 0, so it spans n - 1 seconds
    out = runs.select(
        pl.col("phase"),
        pl.Series("duration_s", duration, dtype=pl.Int64),
        pl.col("distance_km"),
        pl.col("v_max_kmh"),
        pl.col("mean_speed_kmh"),
    )
    total = pl.DataFrame(
        {
            "phase": ["total"],
            "duration_s": [int(cycle.height - 1)],
            "distance_km": [cycle_distance_km(cycle["speed_kmh"].to_numpy())],
            "v_max_kmh": [float(cycle["speed_kmh"].max())],  # type: ignore[arg-type]
            "mean_speed_kmh": [float(cycle["speed_kmh"].mean())],  # type: ignore[arg-type]
        }
    )
    return pl.concat([out, total.cast(out.schema)])
