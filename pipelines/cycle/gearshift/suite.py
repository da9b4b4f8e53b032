"""Tables in the format of the GTR 15 gear-shift verification suite: read them, run many cases.

The suite (UNECE gear-shift calculation tool, HORIBA MATLAB port, 125 cases) keeps its inputs in
comma-separated tables with a header row and space padding: ``case.txt``, ``vehicle.txt``,
``engine.txt``, ``gearbox.txt``, ``trace.txt``, ``phase.txt``, ``scale.txt``. A user can describe
their own fleet in the same tables and run it the same way. Expected results, where present:
``case_result.txt`` (per case) and ``shift_condensed.txt`` (gear changes, forward-filled).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import polars as pl

from pipelines.core.errors import BenchDataError
from pipelines.cycle.gearshift.calculation import calculate_gearshift
from pipelines.cycle.gearshift.model import GearshiftOptions, GearshiftResult, GearshiftVehicle

_REQUIRED = {
    "case.txt": [
        "case",
        "veh",
        "do_dsc",
        "do_cap",
        "do_cmp",
        "calc_dsc",
        "f_dsc",
        "v_cap",
        "class",
    ],
    "vehicle.txt": ["veh", "p_rated", "n_rated", "n_idle", "m_test", "f0", "f1", "f2"],
    "engine.txt": ["veh", "n", "p"],
    "gearbox.txt": ["veh", "g", "ndv"],
    "trace.txt": ["class", "t", "v"],
}
_CLASS_LABELS = {"class 1": "1", "class 2": "2", "class 3a": "3a", "class 3b": "3b"}


def read_table(path: Path) -> pl.DataFrame:
    """One suite table: header row, comma-separated, values padded with spaces."""
    if not path.is_file():
        raise BenchDataError(
            path, "missing-table", "the suite folder has no such table; see README"
        )
    df = pl.read_csv(path, infer_schema=False, truncate_ragged_lines=True)
    df = df.rename({c: c.strip() for c in df.columns})
    df = df.with_columns(pl.all().str.strip_chars())
    need = _REQUIRED.get(path.name, [])
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise BenchDataError(path, "missing-column", f"columns {missing} are required")
    return df


def _num(df: pl.DataFrame, col: str, default: float = 0.0) -> np.ndarray:
    if col not in df.columns:
        return np.full(df.height, default)
    return df[col].cast(pl.Float64).fill_null(default).to_numpy()


def _class_id(label: str, path: Path) -> str:
    key = label.strip().lower()
    if key in _CLASS_LABELS:
        return _CLASS_LABELS[key]
    if key in {"1", "2", "3a", "3b"}:
        return key
    raise BenchDataError(path, "unknown-class", f"WLTC class {label!r}; use 'class 1'..'class 3b'")


@dataclass(frozen=True)
class SuiteCase:
    case: int
    vehicle: GearshiftVehicle
    options: GearshiftOptions
    speed_kmh: np.ndarray
    source: Path = Path("case.txt")  # the case table the case comes from


def load_suite(suite_dir: str | Path, cases: Iterable[int] | None = None) -> list[SuiteCase]:
    """Read the suite's input tables into vehicles, options and traces (one per case)."""
    d = Path(suite_dir)
    if not d.is_dir():
        raise BenchDataError(d, "missing-suite", "not a folder with the suite's tables")
    case_df = read_table(d / "case.txt")
    veh_df = read_table(d / "vehicle.txt")
    eng_df = read_table(d / "engine.txt")
    gb_df = read_table(d / "gearbox.txt")
    traces = _traces(read_table(d / "trace.txt"), d / "trace.txt")
    tables = _VehicleTables.of(veh_df, eng_df, gb_df)

    wanted = None if cases is None else {int(c) for c in cases}
    out: list[SuiteCase] = []
    vehicles: dict[int, GearshiftVehicle] = {}
    for row in case_df.iter_rows(named=True):
        cid = int(float(row["case"]))
        if wanted is not None and cid not in wanted:
            continue
        vid = int(float(row["veh"]))
        if vid not in tables.rows:
            raise BenchDataError(
                d / "vehicle.txt", "unknown-vehicle", f"case {cid} uses vehicle {vid}"
            )
        cls = _class_id(row["class"], d / "case.txt")
        if vid not in vehicles:
            vehicles[vid] = tables.vehicle(vid, cls, d)
        base = vehicles[vid]
        veh = base if base.wltc_class == cls else replace(base, wltc_class=cls)
        opts = _options(row)
        if cls not in traces:
            raise BenchDataError(d / "trace.txt", "missing-trace", f"no trace for class {cls}")
        out.append(SuiteCase(cid, veh, opts, traces[cls], d / "case.txt"))
    return out


def _traces(tr_df: pl.DataFrame, path: Path) -> dict[str, np.ndarray]:
    """``trace.txt``: the 1 Hz speed trace of each class, by class id; t must be 0, 1, 2, ..."""
    traces: dict[str, np.ndarray] = {}
    t_all = _num(tr_df, "t")
    v_all = _num(tr_df, "v")
    cls_all = tr_df["class"].to_numpy()
    for label in np.unique(cls_all):
        m = cls_all == label
        t, v = t_all[m], v_all[m]
        order = np.argsort(t)
        t, v = t[order], v[order]
        if t[0] != 0 or np.any(np.diff(t) != 1):
            raise BenchDataError(path, "trace-not-1hz", f"{label}: t must be 0, 1, 2, ...")
        traces[_class_id(label, path)] = v
    return traces


@dataclass(frozen=True)
class _VehicleTables:
    """``vehicle.txt``, ``engine.txt`` and ``gearbox.txt`` as columns, to build vehicles from."""

    veh_df: pl.DataFrame
    rows: dict[int, int]  # vehicle id -> row of vehicle.txt
    eng_veh: np.ndarray
    eng_n: np.ndarray
    eng_p: np.ndarray
    eng_asm: np.ndarray | None  # the ASM column is optional (fraction per full-load point)
    gb_veh: np.ndarray
    gb_g: np.ndarray
    gb_ndv: np.ndarray

    @classmethod
    def of(cls, veh_df: pl.DataFrame, eng_df: pl.DataFrame, gb_df: pl.DataFrame) -> _VehicleTables:
        veh_ids = _num(veh_df, "veh").astype(int)
        return cls(
            veh_df=veh_df,
            rows={int(k): i for i, k in enumerate(veh_ids)},
            eng_veh=_num(eng_df, "veh").astype(int),
            eng_n=_num(eng_df, "n"),
            eng_p=_num(eng_df, "p"),
            eng_asm=_num(eng_df, "ASM") if "ASM" in eng_df.columns else None,
            gb_veh=_num(gb_df, "veh").astype(int),
            gb_g=_num(gb_df, "g"),
            gb_ndv=_num(gb_df, "ndv"),
        )

    def vehicle(self, vid: int, wltc_class: str, d: Path) -> GearshiftVehicle:
        """Vehicle ``vid`` (its gears sorted by number; SM, ASM as fractions in the tables)."""
        veh_df, r = self.veh_df, self.rows[vid]
        me = self.eng_veh == vid
        mg = self.gb_veh == vid
        if not me.any() or not mg.any():
            raise BenchDataError(
                d, "missing-vehicle-data", f"vehicle {vid}: no engine/gearbox rows"
            )
        order = np.argsort(self.gb_g[mg])
        sm = _num(veh_df, "SM", 0.1)[r]
        return GearshiftVehicle(
            wltc_class=wltc_class,
            rated_power_kw=float(_num(veh_df, "p_rated")[r]),
            rated_speed_rpm=float(_num(veh_df, "n_rated")[r]),
            idle_speed_rpm=float(_num(veh_df, "n_idle")[r]),
            ndv_rpm_per_kmh=self.gb_ndv[mg][order],
            test_mass_kg=float(_num(veh_df, "m_test")[r]),
            mass_running_order_kg=float(_num(veh_df, "m_ro")[r]),
            f0_n=float(_num(veh_df, "f0")[r]),
            f1_n_per_kmh=float(_num(veh_df, "f1")[r]),
            f2_n_per_kmh2=float(_num(veh_df, "f2")[r]),
            full_load_speed_rpm=self.eng_n[me],
            full_load_power_kw=self.eng_p[me],
            asm_pct=None if self.eng_asm is None else 100.0 * self.eng_asm[me],
            safety_margin_pct=100.0 * float(sm),
            n_lim_rpm=float(_num(veh_df, "n_lim")[r]) or None,
            n95_high_rpm=float(_num(veh_df, "n_max1")[r]) or None,
        )


def _options(row: dict) -> GearshiftOptions:
    """The switches of one ``case.txt`` row (an empty or missing column is the default)."""

    def f(key: str, default: float = 0.0) -> float:
        val = row.get(key)
        return default if val in (None, "") else float(val)

    return GearshiftOptions(
        n_min1_rpm=f("n_min1"),
        n_min12_rpm=f("n_min12"),
        n_min2d_rpm=f("n_min2d"),
        n_min2_rpm=f("n_min2"),
        n_min3_rpm=f("n_min3"),
        n_min3a_rpm=f("n_min3a"),
        n_min3d_rpm=f("n_min3d"),
        n_min3as_rpm=f("n_min3as"),
        n_min3ds_rpm=f("n_min3ds"),
        t_start_phase_s=int(f("t_start", -1)),
        supp0=bool(f("supp0")),
        excl1=bool(f("excl1")),
        autom=bool(f("autom")),
        n_lim_rpm=f("n_lim"),
        do_dsc=bool(f("do_dsc")),
        do_cap=bool(f("do_cap")),
        do_cmp=bool(f("do_cmp")),
        calc_dsc=bool(f("calc_dsc")),
        f_dsc=f("f_dsc"),
        v_cap_kmh=f("v_cap"),
        asm_0_pct=f("asm_0"),
        n_asm_start_rpm=f("n_asm_s"),
        n_asm_end_rpm=f("n_asm_e"),
    )


def run_case(case: SuiteCase) -> GearshiftResult:
    """Gear shift of one suite case; inconsistent vehicle data is refused with the case named."""
    try:
        return calculate_gearshift(case.vehicle, case.speed_kmh, case.options)
    except ValueError as exc:
        raise BenchDataError(
            case.source, "invalid-case", f"case {case.case}: {exc}; fix the case's vehicle tables"
        ) from exc


def results_frame(results: dict[int, GearshiftResult]) -> pl.DataFrame:
    """Per case and second: case, time_s, speed_kmh, gear, clutch_disengaged, engine_speed_rpm."""
    frames = [
        pl.DataFrame(
            {
                "case": np.full(r.time_s.size, c, dtype=np.int32),
                "time_s": r.time_s.astype(np.int32),
                "speed_kmh": r.speed_kmh,
                "gear": r.gear.astype(np.int8),
                "clutch_disengaged": r.clutch_disengaged,
                "engine_speed_rpm": r.engine_speed_rpm,
            }
        )
        for c, r in results.items()
    ]
    return pl.concat(frames) if frames else pl.DataFrame()


def summary_frame(results: dict[int, GearshiftResult]) -> pl.DataFrame:
    """One row per case with the ``case_result.txt`` quantities."""
    rows = [{"case": c, **r.summary} for c, r in results.items()]
    return pl.DataFrame(rows)


def expected_gears(suite_dir: str | Path, case: int, n_seconds: int) -> np.ndarray:
    """Forward-filled gears of ``shift_condensed.txt`` for one case (MANUAL-NEUTRAL = 0)."""
    table = _condensed(Path(suite_dir))
    sub = table.filter(pl.col("case") == case)
    g = np.zeros(n_seconds, dtype=int)
    t = sub["t"].to_numpy()
    vals = sub["gear"].to_numpy()
    for k in range(t.size):
        g[t[k] :] = vals[k]
    return g


_CONDENSED_CACHE: dict[Path, pl.DataFrame] = {}


def _condensed(d: Path) -> pl.DataFrame:
    if d not in _CONDENSED_CACHE:
        df = read_table(d / "shift_condensed.txt")
        lab = df["gear_or_clutch"]
        gear = (
            lab.str.replace("MANUAL-NEUTRAL", "MANUAL-0").str.replace("MANUAL-", "").cast(pl.Int64)
        )
        _CONDENSED_CACHE[d] = pl.DataFrame(
            {"case": df["case"].cast(pl.Int64), "t": df["t"].cast(pl.Int64), "gear": gear}
        )
    return _CONDENSED_CACHE[d]


def expected_summary(suite_dir: str | Path) -> pl.DataFrame:
    """``case_result.txt`` as numbers."""
    df = read_table(Path(suite_dir) / "case_result.txt")
    return df.with_columns(pl.all().cast(pl.Float64))
