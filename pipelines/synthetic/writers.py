"""The synthetic bench's file writers, in the forms of docs/bench_data.md: the pressure capture as
TDMS (as NI logging writes it), ASAM MDF4 (as test-bed automation writes it), CSV, Parquet or a
crank-angle CSV (an indicating system's export),
the 1 Hz emissions and fuel-scale logs, and TOML documents (``campaign.toml``,
``measurement.toml``, ``truth.toml``) written without a TOML library.
"""

from __future__ import annotations

import math
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import polars as pl

from pipelines.core.units import PA_PER_BAR
from pipelines.synthetic import engine_model as cm
from pipelines.synthetic.engine_model import CRANK_STEP_DEG
from pipelines.synthetic.signals import INJECTOR_NOISE_A, Capture

FloatArray = npt.NDArray[np.float64]

PRESSURE_FORMATS = ("tdms", "csv", "parquet", "ca_csv", "mf4")


# ------------------------------------------------------------------------------------------
# TOML
# ------------------------------------------------------------------------------------------
def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | np.integer):
        return str(int(v))
    if isinstance(v, float | np.floating):
        f = float(v)
        if not math.isfinite(f):
            raise ValueError(f"cannot write {f} to TOML")
        return repr(f)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, datetime):
        return v.isoformat(timespec="seconds")
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML form for {type(v).__name__}")


def toml_document(tables: dict[str, dict[str, Any]], top: dict[str, Any] | None = None) -> str:
    """A TOML document: the ``top`` keys, then one ``[name]`` table per entry of ``tables``
    (dotted names for nested tables), each after a blank line."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in (top or {}).items()]
    for name, table in tables.items():
        lines.append("")
        lines.append(f"[{name}]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in table.items())
    return "\n".join(lines) + "\n"


def write_toml(
    path: Path,
    tables: dict[str, dict[str, Any]],
    *,
    top: dict[str, Any] | None = None,
    comment: str | None = None,
) -> Path:
    """Write :func:`toml_document` of ``top`` and ``tables`` to ``path``, after a one-line
    ``# comment`` when given; returns the file."""
    text = toml_document(tables, top)
    if comment is not None:
        text = f"# {comment}\n" + text.lstrip("\n")
    path.write_text(text)
    return path


# ------------------------------------------------------------------------------------------
# Pressure captures
# ------------------------------------------------------------------------------------------
def write_pressure_file(
    capture: Capture,
    measurement_dir: Path,
    pressure_format: str,
    *,
    unit: str,
    recorded_at: datetime,
    rng: np.random.Generator,
) -> Path:
    """Write the capture in one form of the contract; returns the file."""
    if pressure_format == "tdms":
        return _write_tdms(capture, measurement_dir / "pressure.tdms", unit, recorded_at)
    if pressure_format in ("csv", "parquet"):
        frame = pl.DataFrame(
            {
                "time_s": capture.time_s,
                "pressure": capture.pressure,
                "encoder_a": capture.encoder_a_v,
                "encoder_z": capture.encoder_z_v,
                **{f"pressure_{k}": v for k, v in capture.cylinder_pressure.items()},
                **({} if capture.injection_a is None else {"injection": capture.injection_a}),
            }
        )
        if pressure_format == "csv":
            path = measurement_dir / "pressure.csv"
            # float32 encoder volts written as their exact float64 values, everything in the
            # shortest round-trip repr: a float64 reader gets the same numbers as from TDMS
            f32 = [c for c in ("encoder_a", "encoder_z", "injection") if c in frame.columns]
            frame.with_columns(pl.col(*f32).cast(pl.Float64)).write_csv(path)
        else:
            path = measurement_dir / "pressure.parquet"
            frame.write_parquet(path)
        return path
    if pressure_format == "ca_csv":
        return _write_ca_csv(capture, measurement_dir / "pressure_ca.csv", rng)
    if pressure_format == "mf4":
        return _write_mf4(capture, measurement_dir / "pressure.mf4", unit, recorded_at)
    raise ValueError(f"unknown pressure format {pressure_format!r}; use one of {PRESSURE_FORMATS}")


def _write_tdms(capture: Capture, path: Path, unit: str, recorded_at: datetime) -> Path:
    """As NI logging writes it: file/group/channel properties in the first segment, waveform
    properties on each channel, data appended in further segments of one DAQ read each."""
    from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

    n = capture.time_s.size
    start = np.datetime64(recorded_at.replace(tzinfo=None), "us")

    def props(unit_string: str) -> dict[str, Any]:
        return {
            "wf_increment": capture.sample_interval_s,
            "wf_start_offset": 0.0,
            "wf_start_time": start,
            "wf_samples": n,
            "unit_string": unit_string,
            "NI_UnitDescription": unit_string,
        }

    chunk = 1 << 17
    with TdmsWriter(path) as writer:
        for i, s in enumerate(range(0, n, chunk)):
            e = min(s + chunk, n)
            data = (
                capture.pressure[s:e],
                capture.encoder_a_v[s:e],
                capture.encoder_z_v[s:e],
            )
            cylinders = [(f"pressure_{k}", v[s:e]) for k, v in capture.cylinder_pressure.items()]
            inj = capture.injection_a
            if i == 0:
                objects: list[Any] = [
                    RootObject({"name": path.parent.name, "author": "cyclebench synthetic bench"}),
                    GroupObject("capture", {"description": "cylinder pressure and shaft encoder"}),
                    ChannelObject("capture", "pressure", data[0], props(unit)),
                    ChannelObject("capture", "encoder_a", data[1], props("V")),
                    ChannelObject("capture", "encoder_z", data[2], props("V")),
                    *(ChannelObject("capture", n, v, props(unit)) for n, v in cylinders),
                ]
                if inj is not None:
                    objects.append(ChannelObject("capture", "injection", inj[s:e], props("A")))
            else:
                objects = [
                    ChannelObject("capture", "pressure", data[0]),
                    ChannelObject("capture", "encoder_a", data[1]),
                    ChannelObject("capture", "encoder_z", data[2]),
                    *(ChannelObject("capture", n, v) for n, v in cylinders),
                ]
                if inj is not None:
                    objects.append(ChannelObject("capture", "injection", inj[s:e]))
            writer.write_segment(objects)
    return path


def _write_mf4(capture: Capture, path: Path, unit: str, recorded_at: datetime) -> Path:
    """ASAM MDF 4.10 (asammdf): one channel group, its time master ``time`` [s] and the channels
    ``pressure`` [sensor unit], ``encoder_a`` and ``encoder_z`` [V] (and ``injection`` [A] and
    ``pressure_<k>`` when the capture has them), the same samples as the TDMS
    form (time = sample index x interval, as TDMS's wf_increment gives it)."""
    from asammdf import MDF, Signal

    t = np.arange(capture.time_s.size, dtype=np.float64) * capture.sample_interval_s
    mdf = MDF(version="4.10")
    mdf.header.start_time = recorded_at
    signals = [
        Signal(capture.pressure, t, name="pressure", unit=unit),
        Signal(capture.encoder_a_v, t, name="encoder_a", unit="V"),
        Signal(capture.encoder_z_v, t, name="encoder_z", unit="V"),
    ]
    if capture.injection_a is not None:
        signals.append(Signal(capture.injection_a, t, name="injection", unit="A"))
    signals += [  # every cylinder (optional): pressure_<k>
        Signal(v, t, name=f"pressure_{k}", unit=unit) for k, v in capture.cylinder_pressure.items()
    ]
    mdf.append(
        signals,
        acq_name="capture",
        comment="cylinder pressure and shaft encoder (cyclebench synthetic bench)",
        common_timebase=True,
    )
    mdf.save(path, overwrite=True)
    mdf.close()
    return path


def _write_ca_csv(capture: Capture, path: Path, rng: np.random.Generator) -> Path:
    """Crank-angle domain (an indicating system's export): crank_deg -360..359.9 and one column
    per complete cycle, pressure in bar, absolute (pegged by the indicating system, which takes
    the charge amplifier's drift out with each cycle's offset), with the sensor's gain error,
    thermal shock and noise, rounded to 1e-5 bar."""
    phi = cm.full_cycle_grid_deg(CRANK_STEP_DEG)
    cols: dict[str, Any] = {"crank_deg": np.round(phi, 6)}
    noise = float(capture.truth["sensor_noise_bar"])
    gain = 1.0 + float(capture.truth.get("sensor_gain_error_pct", 0.0)) / 100.0
    shock = capture.truth.get("thermal_shock_bar")
    for i, row in enumerate(capture.complete_rows, start=1):
        p = gain * capture.cycle_pressure_pa[row] / PA_PER_BAR + noise * rng.standard_normal(
            phi.size
        )
        if shock is not None:
            p = p + shock[row]
        cols[f"cycle_{i}"] = p
    pl.DataFrame(cols).write_csv(path, float_precision=5)
    if capture.injection_ca_a is not None:  # after the pressure's draws: those stay as they were
        inj: dict[str, Any] = {"crank_deg": cols["crank_deg"]}
        for i, row in enumerate(capture.injection_ca_a, start=1):
            inj[f"cycle_{i}"] = row + INJECTOR_NOISE_A * rng.standard_normal(phi.size)
        pl.DataFrame(inj).write_csv(path.parent / "injection_ca.csv", float_precision=4)
    return path


# ------------------------------------------------------------------------------------------
# Emissions and fuel-scale logs
# ------------------------------------------------------------------------------------------
def _round_to(x: FloatArray, resolution: float) -> FloatArray:
    return np.round(x / resolution) * resolution


LOG_UNITS = {
    "nox_ppm": "ppm",
    "co_ppm": "ppm",
    "co2_pct": "%",
    "o2_pct": "%",
    "hc_ppm": "ppm",
    "air_g_per_s": "g/s",
    "egr_pct": "%",
    "diesel_g": "g",
    "gas_g": "g",
}
"""Units of the log channels in their MDF4 form (docs/bench_data.md)."""


def _write_log_mf4(path: Path, frame: pl.DataFrame) -> Path:
    """A log as ASAM MDF 4.10: one channel group, time master ``time`` [s] from ``time_s``, one
    channel per other column with its unit (:data:`LOG_UNITS`)."""
    from asammdf import MDF, Signal

    t = frame["time_s"].to_numpy()
    mdf = MDF(version="4.10")
    mdf.append(
        [
            Signal(frame[c].to_numpy(), t, name=c, unit=LOG_UNITS[c])
            for c in frame.columns
            if c != "time_s"
        ],
        acq_name=path.stem,
        common_timebase=True,
    )
    mdf.save(path, overwrite=True)
    mdf.close()
    return path


def write_logs(
    mdir: Path,
    logs: dict[str, Any],
    rng: np.random.Generator,
    duration_s: int,
    *,
    log_format: str = "csv",
) -> None:
    """emissions.csv (1 Hz, analyser noise and resolution) and fuel_scales.csv (cumulative grams
    falling at the mass flows, scale noise and resolution; the gas scale constant for DF100), or
    the same samples as emissions.mf4 / fuel_scales.mf4 (``log_format="mf4"``). emissions
    carries the EGR rate ``egr_pct`` (``logs["egr_pct"]``, 2 % relative noise, 0.01 %-point
    steps), drawn after every other channel so that their samples do not depend on it."""
    t = np.arange(duration_s + 1, dtype=np.float64)
    n = t.size

    def noisy(mean: float, rel: float, res: float) -> FloatArray:
        # relative noise plus an absolute floor of half a resolution step (assumed: analyzer data
        # sheets state their noise as a fraction of the range, so a reading near zero still moves)
        # (clipped at zero: the contract refuses negative concentrations)
        sd = np.hypot(rel * mean, 0.5 * res) if mean > 0.0 else 0.0
        return _round_to(np.maximum(mean + sd * rng.standard_normal(n), 0.0), res)

    em = pl.DataFrame(
        {
            "time_s": t,
            "nox_ppm": noisy(logs["nox_ppm"], 0.02, 1.0),
            "co_ppm": noisy(logs["co_ppm"], 0.03, 1.0),
            "co2_pct": _round_to(logs["co2_pct"] + 0.03 * rng.standard_normal(n), 0.01),
            "o2_pct": _round_to(logs["o2_pct"] + 0.05 * rng.standard_normal(n), 0.01),
            "hc_ppm": noisy(logs["hc_ppm"], 0.04, 1.0),
            "air_g_per_s": _round_to(
                logs["air_g_per_s"] * (1.0 + 0.01 * rng.standard_normal(n)), 0.01
            ),
        }
    )
    d0 = float(rng.uniform(3000.0, 5000.0))
    diesel = _round_to(d0 - logs["diesel_g_per_s"] * t + 0.02 * rng.standard_normal(n), 0.01)
    g0 = float(rng.uniform(6000.0, 9000.0))
    if logs["gas_g_per_s"] > 0.0:
        gas = _round_to(g0 - logs["gas_g_per_s"] * t + 0.02 * rng.standard_normal(n), 0.01)
    else:
        gas = np.full(n, round(g0, 2))
    scales = pl.DataFrame({"time_s": t, "diesel_g": diesel, "gas_g": gas})
    if "egr_pct" in logs:
        em = em.with_columns(egr_pct=noisy(float(logs["egr_pct"]), 0.02, 0.01))
    if log_format == "mf4":
        _write_log_mf4(mdir / "emissions.mf4", em)
    else:
        em.write_csv(mdir / "emissions.csv")
    if log_format == "mf4":
        _write_log_mf4(mdir / "fuel_scales.mf4", scales)
    else:
        scales.write_csv(mdir / "fuel_scales.csv")
