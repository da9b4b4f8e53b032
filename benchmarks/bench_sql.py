"""Benchmark of `cyclebench sql` start-up: the wall time of one cross-fuel question on a demo
warehouse, as a person types it, against the floor of starting Python and importing DuckDB.

    .venv/bin/python benchmarks/bench_sql.py [--warehouse warehouse] [--repeats 20] [--out benchmarks/out]

Needs a warehouse (`make demo` writes ./warehouse). Each run is a fresh process of the installed
`cyclebench` entry point (`.venv/bin/cyclebench sql ...`). Also checks which heavy modules the
query path imports (it should load DuckDB alone: no polars, pyarrow, dagster, matplotlib).
Writes a JSON next to a Markdown summary (machine, date, load, figures) into --out. Run on
demand; this is not a test. Goal: under 0.5 s for a cross-fuel question.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "benchmarks"))
from bench_demo import machine  # noqa: E402

QUESTION = (
    "SELECT fuel, nox_g_per_kwh, nox_change_vs_df100_pct, co_change_vs_df100_pct "
    "FROM cycle_weighted_by_fuel ORDER BY nox_g_per_kwh DESC"
)
HEAVY = ("polars", "pyarrow", "dagster", "matplotlib", "pandas", "upath", "numpy", "numba")
"""(The table's headers and decimals come from pipelines.core.quantities and pipelines.core.ordering,
standard library only: the only pipelines modules the query path imports.)"""


def timed(cmd: list[str], repeats: int) -> dict[str, float]:
    """Wall time and CPU time (user + system of the child: what the command itself costs,
    less sensitive to the load of a shared machine than the wall time)."""
    times, cpu = [], []
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        started = time.perf_counter()
        subprocess.run(cmd, cwd=REPO, capture_output=True, check=True)
        times.append(time.perf_counter() - started)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return {
        "median_s": statistics.median(times),
        "min_s": min(times),
        "max_s": max(times),
        "cpu_median_s": statistics.median(cpu),
        "n": len(times),
    }


def imported_heavy(warehouse: Path) -> list[str]:
    probe = (
        "import sys, contextlib, io\n"
        "from cyclebench import cli\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    cli.main(['sql', '--warehouse', {str(warehouse)!r}, {QUESTION!r}])\n"
        f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], cwd=REPO, capture_output=True, text=True, check=True
    )
    return [m for m in out.stdout.strip().split(",") if m]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--warehouse", default="warehouse")
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--out", default="benchmarks/out")
    parser.add_argument(
        "--compare",
        default=None,
        help="another checkout's cyclebench executable, timed alike (e.g. an older version)",
    )
    args = parser.parse_args()
    warehouse = Path(args.warehouse).resolve()
    if not (warehouse / "warehouse.duckdb").exists():
        print(f"bench_sql: {warehouse}: no warehouse (run `make demo` first)", file=sys.stderr)
        return 2
    exe = str(Path(sys.executable).with_name("cyclebench"))
    load_before = os.getloadavg()
    result = {
        **machine(),
        "load_before": [round(x, 2) for x in load_before],
        "warehouse": str(warehouse),
        "question": QUESTION,
        "python_start": timed([sys.executable, "-c", "pass"], args.repeats),
        "import_duckdb": timed([sys.executable, "-c", "import duckdb"], args.repeats),
        "cyclebench_sql": timed(
            [exe, "sql", "--warehouse", str(warehouse), QUESTION], args.repeats
        ),
        "cyclebench_sql_csv": timed(
            [exe, "sql", "--warehouse", str(warehouse), "--format", "csv", QUESTION],
            args.repeats,
        ),
        "heavy_modules_imported": imported_heavy(warehouse),
        **(
            {
                "compare": timed(
                    [args.compare, "sql", "--warehouse", str(warehouse), QUESTION], args.repeats
                )
            }
            if args.compare
            else {}
        ),
        "load_after": [round(x, 2) for x in os.getloadavg()],
    }
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_sql.json").write_text(json.dumps(result, indent=2) + "\n")
    lines = [
        f"# cyclebench sql start-up, {result['date']}",
        "",
        f"{result['cpu']}, {result['cores']} cores, Python {result['python']}; load "
        f"{result['load_before']} -> {result['load_after']}; {args.repeats} runs each (median, "
        "min-max)",
        "",
        "| command | median [s] | min-max [s] | CPU median [s] |",
        "|---|---|---|---|",
    ]
    for key in ("python_start", "import_duckdb", "cyclebench_sql", "cyclebench_sql_csv", "compare"):
        if key not in result:
            continue
        r = result[key]
        lines.append(
            f"| {key} | {r['median_s']:.3f} | {r['min_s']:.3f}-{r['max_s']:.3f} | "
            f"{r['cpu_median_s']:.3f} |"
        )
    lines += ["", f"heavy modules imported by the query path: {result['heavy_modules_imported']}"]
    (out / "bench_sql.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
