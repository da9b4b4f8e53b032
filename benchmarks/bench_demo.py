"""Benchmark of the whole demo: `cyclebench demo` wall time, split into Dagster overhead and
compute, against calling the same pipelines/ functions directly in one process; and the latency of
the DuckDB cross-fuel queries.

    .venv/bin/python benchmarks/bench_demo.py [--out benchmarks/out] [--repeats 5] [--warmup]

Writes a JSON next to a Markdown summary (machine, date, figures) into --out. Run on demand; this is
not a test. The synthetic campaign is written once (outside the timing of the pipeline phases) and
reused, as `cyclebench demo` does on a second run. ``demo_first_run_s`` / ``jobs_first_run_s``: the
first run into an empty warehouse, which draws every figure of the report; ``demo_wall_s`` /
``jobs_s``: the second run on the same inputs, whose report keeps every figure (none changed).
The figure settings of the environment (:data:`FIGURE_SETTINGS`) are passed on to the demo (no
other ``CYCLEBENCH_*`` variable is) and recorded in the JSON, with the load average at the end:
``CYCLEBENCH_FIGURE_FORMATS=png,svg,pdf CYCLEBENCH_CYCLE_FIGURES=1`` measures the figures the demo
drew by default before. ``--warmup`` runs ``cyclebench warmup`` first (what ``make env`` does
after installing; ``warmup_s`` in the JSON), so that ``demo_first_run_s`` is the first demo of an
installed checkout; without it the first demo compiles whatever numba has not cached yet (clear
the caches for the cold figure).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
FIGURE_SETTINGS = ("CYCLEBENCH_FIGURE_DPI", "CYCLEBENCH_FIGURE_FORMATS", "CYCLEBENCH_CYCLE_FIGURES")
"""The settings passed on to the demo from the environment (every other ``CYCLEBENCH_*`` is not)."""


def machine() -> dict[str, str]:
    return {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "cpu": next(
            (
                line.split(":", 1)[1].strip()
                for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")
            ),
            platform.processor(),
        ),
        "cores": str(os.cpu_count()),
        "python": platform.python_version(),
    }


def run_cli(args: list[str], env: dict[str, str]) -> tuple[float, str]:
    started = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "cyclebench.cli", *args],
        env=env,
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    )
    return time.perf_counter() - started, out.stdout


def direct_compute(landing: Path) -> dict[str, float]:
    """The same science, called directly in one process: no Dagster, no Parquet, no figures.

    The drive-cycle half calls what the ``drive_cycle`` job's assets call (gear shifts, engine
    trace, grid OPs, the OP-selection sweep at ``OpSelectionConfig``'s defaults and the k-medoids
    points); the bench half what every ``bench_job`` asset calls for each measurement: reading
    the capture, the motored TDC and the campaign's reference, the cycles, the exhaust rows and
    their uncertainty budgets, the averaged cycle's heat release and fuel burn and the
    measurement's combustion analysis (:mod:`pipelines.measurement.analysis`, the function
    the assets call), and every cylinder's metrics. Not on this side: the cross-fuel job (SQL
    views over the warehouse, the report), which the warm demo runs in about 1 s."""
    import numpy as np

    from assets.defs.cycle.op_selection import OpSelectionConfig
    from pipelines.bench.config import CrankAngleConfig
    from pipelines.bench.contract import discover_measurements, read_campaign, read_measurement
    from pipelines.bench.crank_angle import pressure_cycles_from_capture
    from pipelines.bench.readers import (
        read_emissions_log,
        read_fuel_scales_log,
        read_pressure_capture,
    )
    from pipelines.bench.tdc import campaign_tdc_reference, tdc_from_motored_capture
    from pipelines.combustion.heat_release import HeatReleaseConfig
    from pipelines.core.accuracy import uncertainty_spec
    from pipelines.core.engine_map import load_engine_map
    from pipelines.core.units import PA_PER_BAR
    from pipelines.cycle.clustering import select_operating_points, trace_grid_cells
    from pipelines.cycle.engine_trace import vehicle_engine_trace
    from pipelines.cycle.op_selection import (
        map_engine_of,
        op_selection_error,
        optimised_operating_points,
        whole_cycle_shares_pct,
    )
    from pipelines.cycle.vehicle import load_vehicle
    from pipelines.exhaust.emissions import fired_measurement_rows
    from pipelines.exhaust.uncertainty import measurement_uncertainty_rows
    from pipelines.measurement.analysis import (
        analyse_measurement,
        analysis_charge,
        analysis_trapped_charge,
        calibrated_config,
        exhaust_inputs,
        mean_cycle_heat_release,
        motored_wall_heat_calibration,
    )
    from pipelines.measurement.cylinders import cylinder_metric_rows, cylinder_pressure_cycles

    t: dict[str, float] = {}
    s = time.perf_counter()
    v = load_vehicle()
    trace = vehicle_engine_trace(v)
    cells = trace_grid_cells(
        trace,
        v.bench.grid_speed_step_rpm,
        v.bench.grid_torque_step_nm,
        speed_origin_rpm=v.bench.grid_speed_origin_rpm,
        torque_origin_nm=v.bench.grid_torque_origin_nm,
    )
    select_operating_points(cells, v.bench.n_operating_points)
    opt, emap, engine = OpSelectionConfig(), load_engine_map(), map_engine_of(v.engine)
    op_selection_error(
        trace,
        emap,
        v.bench.grid_speed_step_rpm,
        v.bench.grid_torque_step_nm,
        engine=engine,
        n_range=range(opt.n_min, opt.n_max + 1),
        grid_factors=[float(f) for f in opt.grid_factors.split(",")],
        weightings=opt.weightings.split(","),
        speed_origin_rpm=v.bench.grid_speed_origin_rpm,
        torque_origin_nm=v.bench.grid_torque_origin_nm,
    )
    optimised_operating_points(
        trace,
        v.bench.n_operating_points,
        v.bench.grid_speed_step_rpm,
        v.bench.grid_torque_step_nm,
        weighting=opt.weighting,
        resolution_deg=v.bench.crank_resolution_deg,
        chain_from=opt.n_min,
    )
    whole_cycle_shares_pct(trace, emap, engine)
    t["cycle_half_s"] = time.perf_counter() - s
    s = time.perf_counter()
    captures, samples = {}, 0
    for cdir, mdir in discover_measurements(landing):
        campaign = read_campaign(cdir)
        m = read_measurement(mdir, campaign)
        captures[mdir.name] = (campaign, m, read_pressure_capture(m, campaign))
        samples += captures[mdir.name][2].n_samples
    t["read_s"] = time.perf_counter() - s
    s = time.perf_counter()
    ca_cfg, hr_cfg = CrankAngleConfig(), HeatReleaseConfig()
    estimates = [
        tdc_from_motored_capture(cap, m, c, config=ca_cfg)
        for c, m, cap in captures.values()
        if m.mode == "motored"
    ]
    calibrations: dict[str, list] = {}  # the motored wall-heat calibration, as the assets
    # motored recordings first: the fired ones take their wall-heat scale
    for c, m, cap in sorted(captures.values(), key=lambda x: x[1].mode != "motored"):
        tdc = campaign_tdc_reference(c, "time", estimates)
        pc = pressure_cycles_from_capture(cap, m, c, index_to_tdc_deg=tdc.deg, config=ca_cfg)
        em_row = sr_row = None
        if m.mode == "fired":
            f, spec = c.fuels[m.fuel], uncertainty_spec(c.raw, c.path / "campaign.toml")
            em_log = read_emissions_log(m.emissions_file, channels=c.mdf4_channels)
            scales_log = read_fuel_scales_log(m.fuel_scales_file, channels=c.mdf4_channels)
            em_row, sr_row = fired_measurement_rows(
                em_log,
                scales_log,
                speed_rpm=m.speed_rpm,
                torque_nm=m.torque_nm,
                diesel_energy_share=f.diesel_energy_share,
                gas=f.gas_fuel,
                intake_h2o_mol_per_mol=c.intake_h2o_mol_per_mol,
            )
            em_u, sr_u = measurement_uncertainty_rows(
                em_log,
                scales_log,
                sr_row,
                gas=f.gas_fuel,
                spec=spec,
            )
            em_row, sr_row = {**em_row, **em_u}, {**sr_row, **sr_u}
        exhaust = exhaust_inputs(em_row, sr_row)
        cals = calibrations.setdefault(c.name, [])
        if m.mode == "motored":
            try:
                cals.append(
                    motored_wall_heat_calibration(pc.crank_deg, pc.mean_bar, c, m, exhaust, hr_cfg)
                )
            except ValueError:
                pass  # left out, as the assets leave it out
        mean_cycle_heat_release(pc.crank_deg, pc.mean_bar, c, m, exhaust, hr_cfg, cals)
        valid = pc.cycles_bar[pc.valid]
        injection = pc.injection_cycles[pc.valid] if pc.injection_cycles is not None else None
        analyse_measurement(
            pc.crank_deg,
            valid.astype(np.float32).astype(np.float64) * PA_PER_BAR,  # as the traces store it
            pc.mean_bar,
            c,
            m,
            exhaust,
            hr_cfg,
            uncertainty_spec(c.raw, c.path / "campaign.toml"),
            injection=injection,
            calibrations=cals,
        )
        cylinders = cylinder_pressure_cycles(cap, m, c, index_to_tdc_deg=tdc.deg, config=ca_cfg)
        charge, _ = analysis_charge(c, m, exhaust)
        t_ivc = {
            k: analysis_trapped_charge(
                c, m, exhaust, cyc.crank_deg, cyc.cycles_bar[cyc.valid] * PA_PER_BAR, charge, hr_cfg
            ).t_ivc_k
            for k, cyc in cylinders.items()
        }
        hr_m, _ = calibrated_config(hr_cfg, m.speed_rpm, cals)
        cylinder_metric_rows(cylinders, m, c, config=hr_m, charge=charge, ivc_temperature_k=t_ivc)
    t["bench_compute_s"] = time.perf_counter() - s
    t["samples"] = samples
    t["measurements"] = len(captures)
    return t


BODY_END_EVENTS = {
    "STEP_OUTPUT",
    "ASSET_MATERIALIZATION",
    "ASSET_CHECK_EVALUATION",
    "STEP_SUCCESS",
    "STEP_FAILURE",
}


def run_accounting(dagster_home: Path, n_runs: int) -> dict[str, dict[str, float]]:
    """Where each of the last ``n_runs`` runs' wall time went, from the run's own event log:

    - ``user_code_s``: inside the asset and check functions (from STEP_START to the first event
      the step emits after its function returned: an output, materialisation or check result;
      log lines do not count) plus inside the IO manager (STEP_OUTPUT to HANDLED_OUTPUT). This is
      the pipeline's work: the science, reading the bench files, writing the Parquet artefacts,
      reading back what an upstream step wrote, plotting.
    - ``dagster_s``: the rest of the run (run start, planning, per-step set-up and events, the
      event log, run end) = run wall - user code.
    """
    import dagster as dg

    out: dict[str, dict[str, float]] = {}
    with dg.DagsterInstance.from_config(str(dagster_home)) as instance:
        for run in instance.get_runs(limit=n_runs):
            entries = instance.all_logs(run.run_id)
            events = [e for e in entries if e.dagster_event is not None]
            t0, t1 = entries[0].timestamp, entries[-1].timestamp
            started: dict[str, float] = {}
            body_done: set[str] = set()
            pending_output: dict[tuple[str, str], float] = {}
            user = 0.0
            for e in events:
                kind, step = e.dagster_event.event_type_value, e.step_key
                if step is None:
                    continue
                if kind == "STEP_START":
                    started[step] = e.timestamp
                elif kind in BODY_END_EVENTS and step in started and step not in body_done:
                    user += e.timestamp - started[step]
                    body_done.add(step)
                if kind == "STEP_OUTPUT":
                    name = e.dagster_event.step_output_data.output_name
                    pending_output[(step, name)] = e.timestamp
                elif kind == "HANDLED_OUTPUT":
                    name = e.dagster_event.event_specific_data.output_name
                    if (step, name) in pending_output:
                        user += e.timestamp - pending_output.pop((step, name))
            out[run.job_name] = {
                "run_wall_s": t1 - t0,
                "user_code_s": user,
                "dagster_s": (t1 - t0) - user,
                "steps": len(started),
                "events": len(entries),
            }
    return out


QUERIES = [
    "change_vs_df100",
    "substitution_ratio_table",
    "cycle_weighted_by_fuel",
    "sr_measured_vs_nominal",
    "emissions_by_op_and_fuel",
    "combustion_by_op_and_fuel",
    "lambda_agreement",
]


def job_times(stdout: str) -> dict[str, float]:
    """``{job: seconds}`` from the ``<job>: ok (12.3 s)`` lines ``cyclebench demo`` prints."""
    return {
        line.split("]")[1].split(":")[0].strip(): float(line.rsplit("(", 1)[1].split(" s")[0])
        for line in stdout.splitlines()
        if "_job:" in line
    }


def query_latency_ms(warehouse: Path, repeats: int, fetch: str = "arrow") -> dict[str, float]:
    """Median latency of each cross-fuel question, from the SQL text to its whole result in
    memory: as an Arrow table (``fetch="arrow"``, what ``.pl()``/``.df()`` and ``cyclebench sql``
    build on), or as Python tuples (``fetch="fetchall"``, which adds the conversion of every
    value to a Python object: 100 ms for change_vs_df100's 61,600 rows at 3,500 measurements)."""
    import duckdb

    out = {}
    with duckdb.connect(str(warehouse / "warehouse.duckdb"), read_only=True) as con:
        for q in QUERIES:
            sql = (REPO / "sql" / f"{q}.sql").read_text()
            times = []
            for _ in range(repeats):
                s = time.perf_counter()
                getattr(con.sql(sql), fetch)()
                times.append(1e3 * (time.perf_counter() - s))
            out[q] = statistics.median(times)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "out"))
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument(
        "--warmup", action="store_true", help="run `cyclebench warmup` before the first demo"
    )
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        env = {  # the figure settings pass (what the demo draws), no other cyclebench setting
            k: v
            for k, v in os.environ.items()
            if k in FIGURE_SETTINGS or not k.startswith(("CYCLEBENCH_", "DAGSTER_HOME"))
        }
        wh, landing = root / "warehouse", root / "landing"
        base = ["--warehouse", str(wh), "--landing", str(landing)]
        warmup_s = run_cli(["warmup"], env)[0] if args.warmup else None
        first, first_stdout = run_cli(["demo", *base], env)  # writes the synthetic campaign
        second, stdout = run_cli(["demo", *base], env)  # campaign reused: the pipeline alone
        first_phases, phases = job_times(first_stdout), job_times(stdout)
        accounting = run_accounting(wh / ".dagster", n_runs=3)
        direct = direct_compute(landing)
        latency = query_latency_ms(wh, args.repeats)
        latency_tuples = query_latency_ms(wh, args.repeats, fetch="fetchall")
    compute = direct["cycle_half_s"] + direct["read_s"] + direct["bench_compute_s"]
    user_code = sum(r["user_code_s"] for r in accounting.values())
    dagster_in_runs = sum(r["dagster_s"] for r in accounting.values())
    outside = second - sum(r["run_wall_s"] for r in accounting.values())
    from assets import environment

    result = {
        "machine": machine(),
        "load_avg": list(os.getloadavg()),
        # what the demo draws (assets/figures.py): the formats and the per-measurement figures
        "figure_settings": {name: environment.value(name) for name in FIGURE_SETTINGS},
        "warmup_s": warmup_s,  # `cyclebench warmup` before the first demo (--warmup)
        "demo_first_run_s": first,
        "demo_wall_s": second,
        # the first run draws every report figure; the second, on the same inputs, keeps them
        # all (assets/figures.py: a figure is drawn again only when its data changed)
        "jobs_first_run_s": first_phases,
        "jobs_s": phases,
        "direct_compute_s": compute,
        "direct": direct,
        # where the demo's wall time went, from the runs' event logs (see run_accounting):
        # the pipeline's own code (science + Parquet + figures) inside the runs, Dagster's
        # share of the runs, and the time outside the runs (process start and imports, code
        # load, registering the measurements, views, the printed summary)
        "runs": accounting,
        "user_code_in_runs_s": user_code,
        "dagster_in_runs_s": dagster_in_runs,
        "outside_runs_s": outside,
        "dagster_overhead_s": dagster_in_runs + outside,
        "dagster_overhead_share": (dagster_in_runs + outside) / second,
        # the cruder split of earlier reports: everything that is not the bare science
        "wall_minus_direct_science_s": second - compute,
        "jobs_total_s": sum(phases.values()),
        "outside_jobs_s": second - sum(phases.values()),
        "query_latency_ms": latency,
        "query_latency_fetchall_ms": latency_tuples,
    }
    (out / "bench_demo.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
