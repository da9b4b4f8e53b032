"""The cost of recording each measurement's own check evaluation in a batched run: the eight
checks on the per-measurement assets executed alone (no asset is materialised) over every
measurement of a processed warehouse in one run, as ``bench_job`` runs them; the run's wall time
and each check step's own duration (Dagster's STEP_SUCCESS), once as defined ("per partition")
and once with :func:`assets.checks.record_per_measurement` and :func:`assets.checks.other_modes`
replaced by versions that log nothing ("verdict only": what the checks cost before, bar the
planned rows Dagster writes per partition in one insert), alternating on two copies of the
warehouse so both see the same load.

    .venv/bin/python benchmarks/bench_check_steps.py --warehouse W --landing L \\
        [--repeats 3] [--out benchmarks/out]

``W`` is a warehouse ``cyclebench demo`` or ``cyclebench run`` wrote (its Dagster instance in
``W/.dagster``). Run on demand; this is not a test. Prints a Markdown table and writes a JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
PER_MEASUREMENT_ASSETS = (
    "pressure_cycles",
    "motored_tdc",
    "combustion_metrics",
    "substitution_ratio",
    "emissions",
)

WORKER = """
import json, sys, time, warnings
warnings.filterwarnings("ignore")
import dagster as dg
if sys.argv[1] == "verdict-only":
    import assets.checks as checks
    import assets.defs.bench, assets.defs.combustion, assets.defs.exhaust, assets.per_measurement
    def verdict_only(context, results, skipped=None, severity=None, spec=None):
        return {"per_measurement": checks.per_key((k, p) for k, p, _ in results)}
    for module in (assets.per_measurement, assets.defs.bench, assets.defs.combustion,
                   assets.defs.exhaust, checks):
        if hasattr(module, "record_per_measurement"):
            module.record_per_measurement = verdict_only
        if hasattr(module, "other_modes"):
            module.other_modes = lambda *a, **k: {}
from pathlib import Path
from assets.sqlite_event_log import ensure_dagster_home
ensure_dagster_home(Path(sys.argv[2]))  # the instance as cyclebench run sets it up (batch writes)
from assets.definitions import defs
from assets.partitions import MEASUREMENT_PARTITIONS_NAME, measurement_partitions
graph = defs.resolve_asset_graph()
keys = [k for k in graph.asset_check_keys if k.asset_key.to_user_string() in sys.argv[3:]]
job = dg.define_asset_job(
    "per_measurement_checks",
    selection=dg.AssetSelection.checks(*keys),
    partitions_def=measurement_partitions,
)
run_defs = dg.Definitions.merge(defs, dg.Definitions(jobs=[job]))
instance = dg.DagsterInstance.get()
partitions = instance.get_dynamic_partitions(MEASUREMENT_PARTITIONS_NAME)
started = time.perf_counter()
result = run_defs.resolve_job_def("per_measurement_checks").execute_in_process(
    instance=instance,
    tags={"dagster/asset_partition_range_start": partitions[0],
          "dagster/asset_partition_range_end": partitions[-1]},
    raise_on_error=True,
)
wall = time.perf_counter() - started
steps = {e.step_key: e.event_specific_data.duration_ms / 1e3
         for e in result.all_events if e.event_type_value == "STEP_SUCCESS"}
print(json.dumps({"wall_s": wall, "steps_s": steps, "checks": len(keys),
                  "partitions": len(partitions),
                  "evaluations": len(result.get_asset_check_evaluations())}))
"""


def run_worker(mode: str, warehouse: Path, landing: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CYCLEBENCH_", "DAGSTER_"))}
    env.update(
        CYCLEBENCH_WAREHOUSE=str(warehouse),
        CYCLEBENCH_LANDING=str(landing),
        DAGSTER_HOME=str(warehouse / ".dagster"),
    )
    out = subprocess.run(
        [sys.executable, "-c", WORKER, mode, str(warehouse), *PER_MEASUREMENT_ASSETS],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
    )
    if out.returncode != 0:
        raise SystemExit(f"{mode}: the check run failed\n{out.stderr[-4000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def copy_warehouse(warehouse: Path, root: Path) -> Path:
    """The warehouse with its instance, the instance's dagster.yaml pointed at the copy."""
    from assets.sqlite_event_log import dagster_yaml

    target = root / "wh"
    shutil.copytree(warehouse, target, symlinks=True)
    home = target / ".dagster"
    (home / "dagster.yaml").write_text(dagster_yaml(home.resolve()))
    return target


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--warehouse", type=Path, required=True)
    parser.add_argument("--landing", type=Path, required=True)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks" / "out")
    args = parser.parse_args()
    sys.path.insert(0, str(REPO))
    modes = ("per-partition", "verdict-only")
    runs: dict[str, list[dict]] = {mode: [] for mode in modes}
    with tempfile.TemporaryDirectory(prefix="cyclebench-checks-") as tmp:
        warehouses = {}
        for mode in modes:
            (Path(tmp) / mode).mkdir()
            warehouses[mode] = copy_warehouse(args.warehouse.resolve(), Path(tmp) / mode)
        for i in range(args.repeats + 1):  # the first round warms caches (JIT, imports): dropped
            for mode in modes:
                run = run_worker(mode, warehouses[mode], args.landing.resolve())
                if i:
                    runs[mode].append(run)
    load = os.getloadavg()
    report = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "load_average_1_5_15": load,
        "runs": runs,
    }
    lines = [
        f"per-measurement checks over {runs['per-partition'][0]['partitions']} measurements, "
        f"{args.repeats} runs each, load average {load[0]:.1f}",
        "",
        "| mode | evaluations | run wall s (median) | check steps s (median of sum) |",
        "|---|---|---|---|",
    ]
    for name, rs in runs.items():
        wall = statistics.median(r["wall_s"] for r in rs)
        steps = statistics.median(sum(r["steps_s"].values()) for r in rs)
        lines.append(f"| {name} | {rs[0]['evaluations']} | {wall:.2f} | {steps:.2f} |")
    print("\n".join(lines))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_check_steps.json").write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
