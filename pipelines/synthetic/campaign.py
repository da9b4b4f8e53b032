"""The synthetic bench's campaign: a complete campaign in the contract of docs/bench_data.md, with
a ground-truth file beside it that the pipeline never reads.

For every operating point (OP) x fuel it solves the OP's mean cycle
(``pipelines.synthetic.operating_point``: a double Wiebe heat release whose total heat is
iterated until the indicated work of the forward model matches the OP's torque plus friction),
samples the cycles in time (``pipelines.synthetic.signals``) and writes the pressure file, the
emissions and scale logs from the same fuel and air flows by an atom balance
(``pipelines.synthetic.writers``). Motored recordings (one per distinct OP speed) come from the
same model without combustion; their thermodynamic loss angle is measured on the noiseless model
trace.

The campaign template (``pipelines/data/bench/synthetic_bench.toml``) gives the engine of the
paper's Table 5, the encoder, the pressure sensor, the fuel plan and the paper's Table 4 OPs.

Campaign choices (assumed):
- Index-to-TDC drawn per campaign from 115-140 deg (away from the nodes of the crank-speed
  ripple); ambient 1.013 bar +- 300 Pa and 22 +- 1 deg C.
- Fired: intake air 2 K above ambient plus 25 K per bar of boost; head, piston and liner at the
  load's temperatures (:func:`pipelines.synthetic.cylinder.wall_temperatures`), T_IVC from the
  bench's residual model (:func:`pipelines.synthetic.operating_point.bench_gas_exchange`).
- Motored: intake 0.01 bar below ambient, exhaust 0.02 bar above, the motored walls.
- Recordings 6 minutes apart from 2021-07-13 08:00, motored first.
- Injection (the optional injector-current channel): the pilot and main pulses of
  :mod:`pipelines.synthetic.injector`. Motored: the channel is the clamp noise only.
- Truth: the bench's own thermodynamic loss angle of each motored recording (``loss_angle_deg``)
  and their mean (``[campaign] loss_angle_true_deg``); per fired recording the first and the
  main start of combustion (``soc_truth_deg``, ``soc_main_truth_deg``), the burn, the unburned
  shares, the wall and blow-by losses and the emissions the logs were written from.
"""

from __future__ import annotations

import re
import shutil
import tomllib
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from datetime import datetime, timedelta
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import polars as pl

from pipelines.core.geometry import CylinderGeometry
from pipelines.core.units import PA_PER_BAR, ZERO_CELSIUS_K
from pipelines.synthetic import engine_model as cm
from pipelines.synthetic.bench_fuels import BenchFuel, bench_fuel
from pipelines.synthetic.cylinder import wall_temperatures
from pipelines.synthetic.cylinders import add_cylinders, firing_offsets_deg
from pipelines.synthetic.engine_model import CRANK_STEP_DEG
from pipelines.synthetic.fuel_plan import DEFAULT_GAS, with_gas
from pipelines.synthetic.helpers import run_tasks
from pipelines.synthetic.injector import SOI_THRESHOLD_FRACTION, injection_plan
from pipelines.synthetic.operating_point import (
    OperatingPointSolution,
    bench_gas_exchange,
    exhaust_manifold_pressure_pa,
    fuel_and_exhaust_flows,
    intake_manifold_pressure_pa,
    motored_loss_angle_deg,
    solve_operating_point,
)
from pipelines.synthetic.sensors import IDEAL_SENSOR, SensorErrors, draw_sensor_errors
from pipelines.synthetic.signals import (
    Capture,
    injection_on_cycle_grid,
    injection_signal,
    injector_current_crossings_s,
    synthesize_capture,
)
from pipelines.synthetic.writers import (
    PRESSURE_FORMATS,
    write_logs,
    write_pressure_file,
    write_toml,
)

FloatArray = npt.NDArray[np.float64]

TEMPLATE_PATH = Path(str(resources.files("pipelines") / "data" / "bench" / "synthetic_bench.toml"))
_NAME = re.compile(r"[A-Za-z0-9._-]+")
FIRST_RECORDING = datetime(2021, 7, 13, 8, 0, 0)
"""``recorded_at`` of the first measurement; the others follow 6 minutes apart."""
_CAMPAIGN_TOML_COMMENT = (
    "Synthetic bench campaign written by cyclebench (pipelines/synthetic/bench.py)"
)
"""First line of ``campaign.toml``. It still names the module that wrote campaigns before the
synthetic bench was split into modules (this one writes them now): kept so that written
campaigns stay byte-identical."""
_TRUTH_TOML_COMMENT = (
    "Ground truth of the synthetic campaign: never read by the pipeline, only by tests."
)


# ------------------------------------------------------------------------------------------
# Template and truth
# ------------------------------------------------------------------------------------------
def load_bench_template(path: Path | None = None) -> dict[str, Any]:
    """The campaign template (engine of Table 5, encoder, sensor, fuel plan, Table 4 OPs)."""
    with (path or TEMPLATE_PATH).open("rb") as fh:
        return tomllib.load(fh)


def paper_operating_points(path: Path | None = None) -> pl.DataFrame:
    """The paper's Table 4 as an ``operating_points`` frame (op, engine_speed_rpm,
    engine_torque_nm, sampling_frequency_khz, share_pct)."""
    return pl.DataFrame(load_bench_template(path)["operating_points"])


def template_geometry(template: dict[str, Any]) -> CylinderGeometry:
    """The cylinder geometry of a campaign template's ``[engine]`` table."""
    e = template["engine"]
    return CylinderGeometry.from_mm(
        e["bore_mm"], e["stroke_mm"], e["conrod_mm"], e["compression_ratio"]
    )


def read_truth(campaign_dir: Path) -> dict[str, Any]:
    """``truth.toml`` of a synthetic campaign (tests only; the pipeline never reads it)."""
    with (Path(campaign_dir) / "truth.toml").open("rb") as fh:
        return tomllib.load(fh)


# ------------------------------------------------------------------------------------------
# What the measurements of a campaign share
# ------------------------------------------------------------------------------------------
def _sub_rng(seed: int, name: str) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, zlib.crc32(name.encode())]))


SR_SETPOINT_SD = 0.003
"""Standard deviation of the true LPG energy share about the nominal one (a fraction: 0.3
%-points of SR): the engine control holds the set point only so well. Measured SR sits at the
true share within its scale uncertainty, and at the nominal one within both (the SR z-scores
against nominal use this, written to campaign.toml as ``[uncertainty] sr_setpoint_pct``)."""


def _lpg_share(template: dict[str, Any], fuel: str) -> float:
    return 1.0 - float(template["fuels"][fuel]["diesel_energy_share"])


@dataclass(frozen=True)
class _Campaign:
    """One campaign being written: its folder, template, engine and sensors, the campaign's
    own random draws, and the options of :func:`write_synthetic_campaign`."""

    folder: Path
    name: str
    template: dict[str, Any]
    geometry: CylinderGeometry
    cylinders: int
    pulses_per_rev: int
    bar_per_volt: float
    index_to_tdc_deg: float
    ambient_pa: float
    ambient_c: float
    seed: int
    n_cycles: int
    pressure_format: str
    pressure_unit: str
    log_duration_s: int
    write_index_to_tdc: bool
    write_loss_angle: bool
    injection: bool = True
    sensor_errors: bool = True
    cylinder_imep_factors: dict[int, float] = field(default_factory=dict)
    """Every cylinder (optional): extra cylinder -> its IMEP factor (empty: one cylinder)."""

    @property
    def firing_order(self) -> tuple[int, ...]:
        """1-3-4-2 for the four-cylinder template (the usual inline-four order), else 1..n."""
        return (1, 3, 4, 2) if self.cylinders == 4 else tuple(range(1, self.cylinders + 1))


@dataclass(frozen=True)
class _MotoredSetup:
    """One motored recording per distinct OP speed (whole rpm: the bench's set point), its gas
    exchange and the loss angle of its noiseless model trace."""

    speeds: list[float]
    gas_exchange: dict[float, cm.GasExchange]
    loss_angle_deg: dict[float, float]

    @property
    def loss_angle_written_deg(self) -> float:
        """The loss angle written into ``campaign.toml``: the mean over the speeds."""
        return round(float(np.mean(list(self.loss_angle_deg.values()))), 3)


@dataclass
class _Truth:
    """The truth gathered measurement by measurement: the ``truth.toml`` table of each, the
    mean cycles for ``truth_cycles.parquet``, and the slot of the next recording."""

    measurements: dict[str, dict[str, Any]] = field(default_factory=dict)
    cycles: list[pl.DataFrame] = field(default_factory=list)
    slot: int = 0

    def recorded_at(self) -> datetime:
        return FIRST_RECORDING + timedelta(minutes=6 * self.slot)


def _check_arguments(
    operating_points: pl.DataFrame, pressure_format: str, pressure_unit: str, n_cycles: int
) -> None:
    """Refuse arguments :func:`write_synthetic_campaign` cannot write a campaign from."""
    if pressure_format not in PRESSURE_FORMATS:
        raise ValueError(f"pressure_format must be one of {PRESSURE_FORMATS}")
    if pressure_unit not in ("bar", "V"):
        raise ValueError("pressure_unit must be 'bar' or 'V'")
    if n_cycles < 1:
        raise ValueError("n_cycles must be positive")
    need = {"op", "engine_speed_rpm", "engine_torque_nm", "sampling_frequency_khz"}
    missing = need - set(operating_points.columns)
    if missing:
        raise ValueError(f"operating_points lacks columns {sorted(missing)}")
    bad = [str(o) for o in operating_points["op"].to_list() if not _NAME.fullmatch(str(o))]
    if bad or operating_points["op"].n_unique() != operating_points.height:
        raise ValueError(
            f"op ids must be unique and match [A-Za-z0-9._-]+; got {bad or 'duplicates'}"
        )
    if not (
        (operating_points["engine_speed_rpm"] > 0).all()
        and (operating_points["sampling_frequency_khz"] > 0).all()
    ):
        raise ValueError("engine speeds and sampling frequencies must be positive")


def _check_fuels(template: dict[str, Any], fuels: tuple[str, ...]) -> None:
    unknown = [f for f in fuels if f not in template["fuels"]]
    if unknown:
        raise ValueError(f"unknown fuels {unknown}; the fuel plan has {sorted(template['fuels'])}")


def _fresh_campaign_folder(camp: Path) -> Path:
    """An empty campaign folder; an existing one is replaced only when it is itself a synthetic
    campaign (it holds ``truth.toml``)."""
    if camp.exists():
        if not (camp / "truth.toml").exists():
            raise FileExistsError(f"{camp} exists and is not a synthetic campaign; not replacing")
        shutil.rmtree(camp)
    camp.mkdir(parents=True)
    return camp


def _campaign_from_template(
    folder: Path, name: str, template: dict[str, Any], seed: int, **options: Any
) -> _Campaign:
    """The engine and sensors of the template and the campaign's own draws: the index angle
    (arbitrary mounting, drawn away from the nodes of the crank-speed ripple) and the ambient."""
    crng = _sub_rng(seed, "campaign")
    index_to_tdc = float(crng.uniform(115.0, 140.0))
    ambient_pa = 1.013e5 + float(crng.normal(0.0, 300.0))
    ambient_c = 22.0 + float(crng.normal(0.0, 1.0))
    return _Campaign(
        folder=folder,
        name=name,
        template=template,
        geometry=template_geometry(template),
        cylinders=int(template["engine"]["cylinders"]),
        pulses_per_rev=int(template["encoder"]["pulses_per_rev"]),
        bar_per_volt=float(template["pressure_sensor"]["bar_per_volt"]),
        index_to_tdc_deg=index_to_tdc,
        ambient_pa=ambient_pa,
        ambient_c=ambient_c,
        seed=seed,
        **options,
    )


def _motored_setup(c: _Campaign, ops: list[dict[str, Any]]) -> _MotoredSetup:
    """The motored recordings' speeds, gas exchange and loss angles (set up before any file is
    written: the loss angle goes into ``campaign.toml``)."""
    speeds = sorted({float(round(o["engine_speed_rpm"])) for o in ops})
    gas_exchange = {
        s: cm.GasExchange(
            intake_pressure_pa=c.ambient_pa - 1000.0,
            exhaust_pressure_pa=c.ambient_pa + 2000.0,
            intake_temperature_k=c.ambient_c + ZERO_CELSIUS_K + 2.0,
        )
        for s in speeds
    }
    loss = {s: motored_loss_angle_deg(c.geometry, s, gas_exchange[s]) for s in speeds}
    return _MotoredSetup(speeds, gas_exchange, loss)


def _write_campaign_toml(c: _Campaign, fuels: tuple[str, ...], loss_written: float) -> None:
    """``campaign.toml``: the engine, the encoder (index angle and loss angle when asked for),
    the pressure sensor and the fuel plan."""
    eng = c.template["engine"]
    encoder: dict[str, Any] = {"pulses_per_rev": c.pulses_per_rev}
    if c.write_index_to_tdc:
        encoder["index_to_tdc_deg"] = round(c.index_to_tdc_deg, 4)
    if c.write_loss_angle:
        encoder["loss_angle_deg"] = loss_written
        encoder["loss_angle_source"] = (
            "thermodynamic model of the motored cycle (Hohenberg wall heat)"
        )
    sensor: dict[str, Any] = {"unit": c.pressure_unit}
    if c.pressure_unit == "V" or c.bar_per_volt != 1.0:
        sensor["bar_per_volt"] = c.bar_per_volt
    engine_keys = (
        "name",
        "cylinders",
        "bore_mm",
        "stroke_mm",
        "conrod_mm",
        "compression_ratio",
        "indicated_cylinder",
    )
    engine = {k: eng[k] for k in engine_keys}
    if c.cylinder_imep_factors:  # every cylinder: the firing order places their TDCs
        engine["firing_order"] = list(c.firing_order)
    tables: dict[str, dict[str, Any]] = {
        "engine": engine
        | {"conrod_source": "not in the paper; commonly quoted for the VW EA188 family"},
        "encoder": encoder,
        "pressure_sensor": sensor,
    }
    if c.injection:
        tables["injection"] = {
            "signal": "current",
            "signal_note": "solenoid injector current, peak and hold (synthetic bench)",
        }
    for f in fuels:
        tables[f"fuels.{f}"] = dict(c.template["fuels"][f])
    tables["uncertainty"] = {  # the bench's own set-point scatter (docs/method.md §11)
        "sr_setpoint_pct": 100.0 * SR_SETPOINT_SD,
        "sr_setpoint_source": "synthetic bench: true LPG energy share = nominal + N(0, 0.3 %-pt)",
    }
    write_toml(c.folder / "campaign.toml", tables, comment=_CAMPAIGN_TOML_COMMENT)


# ------------------------------------------------------------------------------------------
# One measurement
# ------------------------------------------------------------------------------------------
def _mean_cycle_truth(
    geometry: CylinderGeometry, capture: Capture
) -> tuple[dict[str, Any], dict[str, FloatArray]]:
    """The mean of the complete cycles of a capture: its IMEP, CoV and pressure figures for
    ``truth.toml``, and the mean pressure and heat release (gross, wall, net) on the full-cycle
    grid for ``truth_cycles.parquet``."""
    phi = cm.full_cycle_grid_deg(CRANK_STEP_DEG)
    rows = capture.complete_rows
    mean_p = capture.cycle_pressure_pa[rows].mean(axis=0)
    hrr = np.asarray(capture.truth["hrr_j_per_deg"])[rows].mean(axis=0)
    wall = np.zeros_like(phi)
    ivc = int(capture.truth["ivc_index"])
    wall_c = np.asarray(capture.truth["wall_heat_j_per_deg"])[rows].mean(axis=0)
    wall[ivc : ivc + wall_c.size] = wall_c
    imep_cycles = cm.indicated_mean_effective_pressure_pa(
        geometry, phi, capture.cycle_pressure_pa[rows]
    )
    imep_net = float(cm.indicated_mean_effective_pressure_pa(geometry, phi, mean_p))
    imep_gross = float(cm.indicated_mean_effective_pressure_pa(geometry, phi, mean_p, gross=True))
    figures = {
        "imep_net_bar": imep_net / PA_PER_BAR,
        "imep_gross_bar": imep_gross / PA_PER_BAR,
        "cov_imep_net_pct": float(100.0 * imep_cycles.std(ddof=1) / abs(imep_cycles.mean()))
        if rows.size > 1
        else 0.0,
        "pmax_bar": float(mean_p.max() / PA_PER_BAR),
        "pmax_crank_deg": float(phi[np.argmax(mean_p)]),
        "pressure_at_intake_bdc_bar": float(mean_p[np.argmin(np.abs(phi + 180.0))] / PA_PER_BAR),
    }
    cycles = {
        "crank_deg": phi,
        "pressure_bar": mean_p / PA_PER_BAR,
        "gross_hrr_j_per_deg": hrr,
        "wall_heat_j_per_deg": wall,
        "net_hrr_j_per_deg": hrr - wall,
    }
    if "thermal_shock_bar" in capture.truth:  # the sensor's error, not the cylinder's pressure
        cycles["sensor_thermal_shock_bar"] = np.asarray(capture.truth["thermal_shock_bar"])[
            rows
        ].mean(axis=0)
    return figures, cycles


def _sensor_errors(c: _Campaign, name: str) -> SensorErrors:
    """The measurement's sensor errors, from a stream of their own (the other draws stay as they
    were); none when the campaign is asked for an ideal sensor."""
    if not c.sensor_errors:
        return IDEAL_SENSOR
    return draw_sensor_errors(_sub_rng(c.seed, name + "/sensor"))


def _finish_measurement(
    c: _Campaign,
    truth: _Truth,
    name: str,
    capture: Capture,
    toml_doc: dict[str, Any],
    extra: dict[str, Any],
) -> None:
    """Write the pressure file, gather the measurement's truth, and write ``measurement.toml``
    last (a measurement is complete when it has one)."""
    mdir = c.folder / name
    rng_files = _sub_rng(c.seed, name + "/files")
    if c.cylinder_imep_factors:
        indicated = int(c.template["engine"]["indicated_cylinder"])
        add_cylinders(
            capture, firing_offsets_deg(c.firing_order, indicated), c.cylinder_imep_factors,
            _sub_rng(c.seed, name + "/cylinders"), bar_per_volt=c.bar_per_volt,
            pressure_unit=c.pressure_unit,
        )  # fmt: skip
    write_pressure_file(
        capture, mdir, c.pressure_format, unit=c.pressure_unit,
        recorded_at=toml_doc["recorded_at"], rng=rng_files,
    )  # fmt: skip
    figures, cycles = _mean_cycle_truth(c.geometry, capture)
    for k, f in c.cylinder_imep_factors.items():  # IMEP is linear in pressure: exact
        figures[f"cylinder_{k}_imep_factor"] = f
        figures[f"cylinder_{k}_imep_net_bar"] = f * figures["imep_net_bar"]
    t = capture.truth
    truth.measurements[name] = {
        "op": toml_doc["op"],
        "mode": toml_doc["mode"],
        "speed_set_rpm": float(toml_doc["speed_rpm"]),
        "speed_mean_rpm": t["speed_mean_rpm"],
        "torque_nm": float(toml_doc["torque_nm"]),
        "pressure_file": next(p.name for p in mdir.iterdir() if p.name.startswith("pressure")),
        "pressure_unit": c.pressure_unit,
        **figures,
        **{k: v for k, v in t.items() if np.isscalar(v)},
        **extra,
    }
    truth.cycles.append(pl.DataFrame({"measurement": [name] * cycles["crank_deg"].size, **cycles}))
    write_toml(mdir / "measurement.toml", {}, top=toml_doc)
    truth.slot += 1


def _attach_injection(
    c: _Campaign, cap: Capture, name: str, pulses: list[tuple[float, float]] | None
) -> dict[str, float]:
    """The injector current of the capture: every sample, and on the grid of each complete
    cycle for the crank-angle form (its own random stream: the other channels stay as they were).
    Returns the threshold method's exact SOI, EOI and duration of the first pulse and the SOI
    of the last (the main), averaged over the complete cycles, from the true crank motion
    (fired only)."""
    rng = _sub_rng(c.seed, name + "/injection")
    theta = cap.crank_angle_deg()
    cap.injection_a = injection_signal(
        cap.motion,
        cap.time_s,
        theta,
        pulses=pulses,
        rng=rng,
    ).astype(np.float32)  # float32 as the encoder channels: 1e-6 A resolution
    grid = cm.full_cycle_grid_deg(CRANK_STEP_DEG)
    if not pulses:
        if c.pressure_format == "ca_csv":
            cap.injection_ca_a = np.zeros((cap.complete_rows.size, grid.size))
        return {}
    ks = cap.first_cycle + cap.complete_rows
    if c.pressure_format == "ca_csv":  # only that form writes the grid (it costs a solve)
        cap.injection_ca_a = injection_on_cycle_grid(cap.motion, ks, grid, pulses=pulses)
    out: dict[str, float] = {}
    for key, (command_deg, energising_s) in (("", pulses[0]), ("_main", pulses[-1])):
        t0 = cap.motion.time_of_angle_s(720.0 * ks + command_deg)
        t_soi, t_eoi = injector_current_crossings_s(energising_s, SOI_THRESHOLD_FRACTION)
        soi = cap.motion.angle_deg(t0 + t_soi) - 720.0 * ks
        eoi = cap.motion.angle_deg(t0 + t_eoi) - 720.0 * ks
        out[f"soi{key}_deg"] = float(soi.mean())
        out[f"eoi{key}_deg"] = float(eoi.mean())
        if not key:
            out["injection_duration_deg"] = float((eoi - soi).mean())
            out["injection_duration_ms"] = (t_eoi - t_soi) * 1e3
    return out


def _write_motored(
    c: _Campaign, truth: _Truth, setup: _MotoredSetup, speed: float, ops: list[dict[str, Any]]
) -> None:
    """The motored recording ``motored_<rpm>`` at ``speed``, sampled at the sampling frequency
    of the first OP of that speed (whose id it carries)."""
    op_here = next(o for o in ops if round(o["engine_speed_rpm"]) == speed)
    name = f"motored_{round(speed)}"
    rng = _sub_rng(c.seed, name)
    gx = setup.gas_exchange[speed]
    (c.folder / name).mkdir()
    cap = synthesize_capture(
        c.geometry, None, gx, speed_rpm=speed, torque_nm=0.0,
        sampling_frequency_hz=float(op_here["sampling_frequency_khz"]) * 1e3,
        n_cycles=c.n_cycles, index_to_tdc_deg=c.index_to_tdc_deg,
        pulses_per_rev=c.pulses_per_rev, rng=rng,
        bar_per_volt=c.bar_per_volt, pressure_unit=c.pressure_unit,
        sensor_errors=_sensor_errors(c, name),
    )  # fmt: skip
    if c.injection:
        _attach_injection(c, cap, name, None)
    doc = {
        "op": str(op_here["op"]),
        "mode": "motored",
        "speed_rpm": round(speed),
        "torque_nm": 0,
        "intake_manifold_pressure_bar": round(gx.intake_pressure_pa / PA_PER_BAR, 4),
        "intake_air_temperature_c": round(gx.intake_temperature_k - ZERO_CELSIUS_K, 2),
        "ambient_pressure_bar": round(c.ambient_pa / PA_PER_BAR, 4),
        "recorded_at": truth.recorded_at(),
    }
    extra = {
        "loss_angle_deg": setup.loss_angle_deg[speed],
        "loss_angle_truth_deg": setup.loss_angle_deg[speed],
        "intake_manifold_pressure_bar_true": gx.intake_pressure_pa / PA_PER_BAR,
        "exhaust_pressure_bar": gx.exhaust_pressure_pa / PA_PER_BAR,
        **_walls_truth(wall_temperatures(0.0, motored=True)),
        "ivc_temperature_k": gx.ivc_temperature_k,
        "gross_heat_j_per_cycle": 0.0,
    }
    _finish_measurement(c, truth, name, cap, doc, extra)


@dataclass(frozen=True)
class _FiredSetting:
    """The set point, manifold state and wall temperature of one OP, shared by its fuels."""

    op: Any
    speed_rpm: float
    torque_nm: float
    sampling_frequency_hz: float
    intake_pa: float
    exhaust_pa: float
    intake_c: float
    gas_exchange: cm.GasExchange


def _fired_setting(c: _Campaign, o: dict[str, Any]) -> _FiredSetting:
    """Boost and back-pressure of the OP, intake air 2 K above ambient plus 25 K per bar of
    boost (assumed), T_IVC of the bench's residual model."""
    speed, torque = float(o["engine_speed_rpm"]), float(o["engine_torque_nm"])
    p_int = intake_manifold_pressure_pa(speed, torque, c.ambient_pa)
    p_exh = exhaust_manifold_pressure_pa(speed, torque, p_int)
    t_int_c = c.ambient_c + 2.0 + 25.0 * (p_int - c.ambient_pa) / PA_PER_BAR
    return _FiredSetting(
        op=o["op"],
        speed_rpm=speed,
        torque_nm=torque,
        sampling_frequency_hz=float(o["sampling_frequency_khz"]) * 1e3,
        intake_pa=p_int,
        exhaust_pa=p_exh,
        intake_c=t_int_c,
        gas_exchange=bench_gas_exchange(c.geometry, p_int, p_exh, t_int_c + ZERO_CELSIUS_K, torque),
    )


def _blend_gas(
    ftab: dict[str, Any], sr_nominal: float, cache: dict[str, BenchFuel]
) -> BenchFuel | None:
    """The gas of a fuel of the plan (None for diesel only), one per gas and composition."""
    if not sr_nominal > 0.0:
        return None
    key = repr((ftab.get("gas"), sorted(ftab.get("gas_composition", {}).items())))
    if key not in cache:
        cache[key] = bench_fuel(ftab.get("gas", "LPG"), ftab.get("gas_composition"))
    return cache[key]


def _walls_truth(w: Any) -> dict[str, float]:
    return {
        "wall_temperature_k": w.head_k,
        "wall_head_temperature_k": w.head_k,
        "wall_piston_temperature_k": w.piston_k,
        "wall_liner_temperature_k": w.liner_k,
    }


def _fired_truth(
    c: _Campaign,
    s: _FiredSetting,
    fuel: str,
    sol: OperatingPointSolution,
    q_cycle: float,
    sr_nominal: float,
    logs: dict[str, Any],
) -> dict[str, Any]:
    """The fired measurement's own ``truth.toml`` entries: the solved mean cycle, its burn, the
    manifold and IVC state, the losses, the flows and the exhaust."""
    b = sol.burn
    events = {}
    for label, w in zip(
        ("pilot", "main_premixed", "main_diffusion", "gas_flame"), b.events, strict=True
    ):
        events |= {
            f"burn_{label}_start_deg": w.start_deg,
            f"burn_{label}_duration_deg": w.duration_deg,
            f"burn_{label}_shape": w.shape,
            f"burn_{label}_heat_share": w.share,
        }
    return {
        "fuel": fuel,
        "gross_heat_j_per_cycle": q_cycle,
        "gross_heat_j_per_cycle_model": sol.gross_heat_j,
        "fuel_energy_j_per_cycle": q_cycle / b.combustion_efficiency,
        "soc_truth_deg": b.soc_pilot_deg,
        "soc_main_truth_deg": b.soc_main_deg,
        "n_combustion_events_truth": 2,
        "pilot_heat_j_per_cycle": q_cycle * b.events[0].share,
        "main_heat_j_per_cycle": q_cycle * (1.0 - b.events[0].share),
        **events,
        "diesel_unburned_share": b.diesel_unburned_share,
        "gas_unburned_share": b.gas_unburned_share,
        "gas_zone_share": b.gas_zone_share,
        "gas_laminar_flame_speed_m_per_s": b.laminar_flame_speed_m_per_s,
        "combustion_efficiency_truth_pct": 100.0 * b.combustion_efficiency,
        "bmep_bar": sol.bmep_pa / PA_PER_BAR,
        "fmep_bar": sol.fmep_pa / PA_PER_BAR,
        "imep_net_model_bar": sol.imep_net_pa / PA_PER_BAR,
        "imep_solver_iterations": sol.iterations,
        "intake_manifold_pressure_bar_true": s.intake_pa / PA_PER_BAR,
        "exhaust_pressure_bar": s.exhaust_pa / PA_PER_BAR,
        "ivc_pressure_bar": cm.ivc_pressure_pa(c.geometry, s.gas_exchange) / PA_PER_BAR,
        "ivc_temperature_k": s.gas_exchange.ivc_temperature_k,
        "trapped_mass_kg": sol.trapped_mass_kg,
        "air_ratio_truth": sol.charge.air_ratio,
        **_walls_truth(sol.walls),
        "wall_heat_j_per_cycle": sol.wall_heat_j,
        "blowby_mass_fraction": sol.blowby_fraction,
        "flame_temperature_k": sol.flame_temperature_k,
        "sr_nominal_pct": 100.0 * sr_nominal,
        **{k: v for k, v in logs.items() if np.isscalar(v)},
    }


def _write_fired(
    c: _Campaign,
    truth: _Truth,
    s: _FiredSetting,
    fuel: str,
    gas_cache: dict[str, BenchFuel],
) -> None:
    """The fired recording ``<op>_<fuel>``: the true LPG share (the nominal one + N(0, 0.3 %-points), :data:`SR_SETPOINT_SD`), the
    solved mean cycle, the capture, the emissions and fuel-scale logs."""
    name = f"{s.op}_{fuel}"
    rng = _sub_rng(c.seed, name)
    sr_nominal = _lpg_share(c.template, fuel)
    sr_true = (
        0.0
        if sr_nominal == 0.0
        else float(np.clip(sr_nominal + rng.normal(0.0, SR_SETPOINT_SD), 0.0, 1.0))
    )
    gas = _blend_gas(c.template["fuels"][fuel], sr_nominal, gas_cache)
    sol = solve_operating_point(
        c.geometry, c.cylinders, s.speed_rpm, s.torque_nm, sr_true, s.gas_exchange, gas=gas,
    )  # fmt: skip
    (c.folder / name).mkdir()
    cap = synthesize_capture(
        c.geometry, sol, s.gas_exchange, speed_rpm=s.speed_rpm, torque_nm=s.torque_nm,
        sampling_frequency_hz=s.sampling_frequency_hz, n_cycles=c.n_cycles,
        index_to_tdc_deg=c.index_to_tdc_deg, pulses_per_rev=c.pulses_per_rev, rng=rng,
        lpg_energy_share=sr_true, bar_per_volt=c.bar_per_volt, pressure_unit=c.pressure_unit,
        sensor_errors=_sensor_errors(c, name),
    )  # fmt: skip
    q_cycle = float(np.mean(cap.truth["cycle_heat_j"][cap.complete_rows]))
    logs = fuel_and_exhaust_flows(
        sol, q_cycle, c.geometry, c.cylinders, s.speed_rpm, s.torque_nm, sr_true, gas
    )
    # a test bed that writes its capture as MDF4 writes its logs as MDF4 too
    log_format = "mf4" if c.pressure_format == "mf4" else "csv"
    write_logs(c.folder / name, logs, rng, c.log_duration_s, log_format=log_format)
    injection_truth: dict[str, Any] = {}
    if c.injection:
        pulses, injection_truth = injection_plan(
            speed_rpm=s.speed_rpm, cylinders=c.cylinders, burn=sol.burn,
            diesel_g_per_s=float(logs["diesel_g_per_s"]),
        )  # fmt: skip
        injection_truth |= _attach_injection(c, cap, name, pulses)
        # SOC - SOI of the mean cycle (the cycles' starts scatter by 0.3 deg): the first pulse
        # against the first event, the main against the main's
        injection_truth["ignition_delay_deg"] = sol.burn.soc_pilot_deg - injection_truth["soi_deg"]
        injection_truth["ignition_delay_main_deg"] = (
            sol.burn.soc_main_deg - injection_truth["soi_main_deg"]
        )
    doc = {
        "op": str(s.op),
        "fuel": fuel,
        "mode": "fired",
        "speed_rpm": round(s.speed_rpm),
        "torque_nm": round(s.torque_nm, 3),
        "intake_manifold_pressure_bar": round(s.intake_pa / PA_PER_BAR, 4),
        "intake_air_temperature_c": round(s.intake_c, 2),
        "ambient_pressure_bar": round(c.ambient_pa / PA_PER_BAR, 4),
        "recorded_at": truth.recorded_at(),
    }
    extra = _fired_truth(c, s, fuel, sol, q_cycle, sr_nominal, logs) | injection_truth
    # a figure without a value (the BSFC of an idle point) is left out of the truth
    extra = {k: v for k, v in extra.items() if not (isinstance(v, float) and not np.isfinite(v))}
    _finish_measurement(c, truth, name, cap, doc, extra)


_GAS_CACHE: dict[str, BenchFuel] = {}
"""The blends' gases of this process (:func:`_blend_gas`; the same properties for the same key)."""


def _measurement_task(c: _Campaign, kind: str, args: tuple[Any, ...], slot: int) -> _Truth:
    """Write one measurement of the plan (``kind`` "motored": ``(setup, speed, ops)``, "fired":
    ``(setting, fuel)``) recorded in ``slot``; its truth back (a task of :func:`run_tasks`)."""
    truth = _Truth(slot=slot)
    if kind == "motored":
        _write_motored(c, truth, *args)
    else:
        setting, fuel = args
        _write_fired(c, truth, setting, fuel, _GAS_CACHE)
    return truth


def _write_truth(c: _Campaign, truth: _Truth, loss_written: float, loss_true: float) -> None:
    """``truth_cycles.parquet`` (the mean cycles) and ``truth.toml`` (the campaign's draws and
    models, then one table per measurement)."""
    truth_campaign = {
        "seed": c.seed,
        "campaign": c.name,
        "index_to_tdc_deg": c.index_to_tdc_deg,
        "index_to_tdc_written": c.write_index_to_tdc,
        "loss_angle_deg_written": loss_written if c.write_loss_angle else -1.0,
        "loss_angle_truth_deg": loss_true,
        "pulses_per_rev": c.pulses_per_rev,
        "pressure_format": c.pressure_format,
        "gamma_model": "composition: Cantera nasa_gas.yaml caloric tables of air + premixed gas "
        "and of the lean products at the OP's lambda (residual and EGR burned), mixed by the "
        "burned fraction (pipelines.synthetic.thermo); motored: air",
        "wall_heat_model": "Hohenberg SAE 790825, head/piston/liner temperatures of their own",
        "loss_angle_true_deg": loss_true,
        "crank_step_deg": CRANK_STEP_DEG,
        "ambient_pressure_bar": c.ambient_pa / PA_PER_BAR,
        "ambient_temperature_c": c.ambient_c,
        "angle_convention": "theta = 720 k at firing TDC; index pulse at theta = -index_to_tdc_deg",
    }
    tables = {"campaign": truth_campaign}
    for name, entry in truth.measurements.items():
        tables[f"measurements.{name}"] = entry
    pl.concat(truth.cycles).write_parquet(c.folder / "truth_cycles.parquet")
    write_toml(c.folder / "truth.toml", tables, comment=_TRUTH_TOML_COMMENT)


# ------------------------------------------------------------------------------------------
# The campaign
# ------------------------------------------------------------------------------------------
def write_synthetic_campaign(
    out_dir: Path,
    operating_points: pl.DataFrame,
    *,
    campaign_name: str = "golf4-ajm-synthetic",
    fuels: tuple[str, ...] = ("DF100", "DF90", "DF80", "DF70"),
    seed: int = 0,
    n_cycles: int = 160,
    pressure_format: str = "tdms",
    progress: Callable[[str], None] | None = None,
    write_index_to_tdc: bool = False,
    write_loss_angle: bool = False,
    pressure_unit: str = "bar",
    motored: bool = True,
    log_duration_s: int = 90,
    template_path: Path | None = None,
    injection: bool = True,
    cylinder_imep_factors: Mapping[int, float] | None = None,
    gas: str = DEFAULT_GAS,
    workers: int = 1,
    sensor_errors: bool = True,
) -> Path:
    """Write a complete synthetic campaign; returns the campaign folder ``out_dir/campaign_name``.

    ``operating_points``: columns ``op, engine_speed_rpm, engine_torque_nm,
    sampling_frequency_khz``. For every OP x fuel a fired measurement ``<op>_<fuel>``, and per
    distinct OP speed a motored one ``motored_<rpm>``; each with ``measurement.toml`` (written
    last), the pressure file in ``pressure_format`` and, when fired, ``emissions.csv`` and
    ``fuel_scales.csv`` (``.mf4`` when ``pressure_format="mf4"``). ``truth.toml`` and ``truth_cycles.parquet`` go into the campaign folder
    (the pipeline never reads them). An existing folder of the same name is replaced only when it
    is itself a synthetic campaign (it holds ``truth.toml``). ``template_path``: another campaign
    template in the form of ``pipelines/data/bench/synthetic_bench.toml`` (engine, con-rod,
    encoder, sensor, fuel plan); its ``operating_points`` are not used here.
    ``cylinder_imep_factors``: every cylinder (off by default): extra cylinder -> IMEP factor; each
    capture then carries ``pressure_<k>``, the mean cycle phase-shifted by the firing order
    (``[engine] firing_order`` is written) and scaled (:func:`pipelines.synthetic.cylinders.add_cylinders`),
    and ``truth.toml`` its ``cylinder_<k>_imep_net_bar``.
    ``injection``:
    write the optional injector-current channel (``[injection] signal = "current"``).
    ``gas``: the gas of the dual-fuel blends, a fuel of the registry (``pipelines/data/fuels.toml``;
    default ``lpg``, the template's own LPG): another gas replaces the template's (its registry
    composition) in every blend, and the forward model burns it (its LHV, AFR, atoms).
    ``workers``: the measurements are written on up to that many processes at once
    (:func:`pipelines.synthetic.helpers.run_tasks`); the same files whichever writes each.
    ``sensor_errors``: the pressure sensor's gain error, thermal shock and charge-amplifier drift
    (``pipelines.synthetic.sensors``), drawn per measurement and written to ``truth.toml``
    (``sensor_gain_error_pct``, ``thermal_shock_peak_bar``, ...); False: an ideal sensor but for
    its offset, noise and ADC.
    """
    say = progress or (lambda _msg: None)
    _check_arguments(operating_points, pressure_format, pressure_unit, n_cycles)
    template = with_gas(load_bench_template(template_path), gas)
    _check_fuels(template, fuels)
    camp = _fresh_campaign_folder(Path(out_dir) / campaign_name)
    c = _campaign_from_template(
        camp, campaign_name, template, seed, n_cycles=n_cycles, pressure_format=pressure_format,
        pressure_unit=pressure_unit, log_duration_s=log_duration_s,
        write_index_to_tdc=write_index_to_tdc, write_loss_angle=write_loss_angle,
        cylinder_imep_factors=dict(cylinder_imep_factors or {}),
        injection=injection, sensor_errors=sensor_errors,
    )  # fmt: skip
    ops = operating_points.sort("op").to_dicts()
    setup = _motored_setup(c, ops)
    _write_campaign_toml(c, fuels, setup.loss_angle_written_deg)
    plan: list[tuple[str, tuple[Any, ...]]] = []
    if motored:
        plan += [("motored", (setup, s, ops)) for s in setup.speeds]
    for o in ops:
        setting = _fired_setting(c, o)
        plan += [("fired", (setting, f)) for f in fuels]
    tasks = [(_measurement_task, (c, kind, args, slot)) for slot, (kind, args) in enumerate(plan)]
    truth = _Truth(slot=len(plan))
    for part in run_tasks(
        tasks, workers, on_result=lambda _i, part: say(f"synth: {next(iter(part.measurements))}")
    ):  # in the plan's order, whichever process wrote each
        truth.measurements |= part.measurements
        truth.cycles += part.cycles
    _write_truth(
        c, truth, setup.loss_angle_written_deg, float(np.mean(list(setup.loss_angle_deg.values())))
    )
    say(f"synth: campaign written to {camp}")
    return camp
