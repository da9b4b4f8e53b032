"""Scale benchmark: a synthetic lab of N campaigns (each the demo's 7 OPs x 4 fuels + 7 motored =
35 measurements, written by the synthetic bench at a reduced cycle count) processed by
`cyclebench run`, then the cross-fuel queries timed over the whole warehouse.

    .venv/bin/python benchmarks/bench_scale.py --campaigns 1,2,4 --cycles 20 [--out DIR]
    .venv/bin/python benchmarks/bench_scale.py --campaigns 100 --cycles 20   # a 100-campaign lab

For each lab size: seconds to write the landing (not part of the pipeline), `cyclebench run` wall
time and its jobs, measurements processed, warehouse size on disk (Parquet + view file, without the
Dagster instance), and the median latency of each query in sql/ that benchmarks/bench_demo.py
times. The lab grows: one landing folder (the pool) gets campaigns lab-000, lab-001, ... (campaign
i is always the same data, seed i); each size n is processed into a fresh warehouse from a landing
that holds the pool's first n campaigns as hard links (symlinked campaign folders are refused by
the landing checks). Writes scale.json into --out; ``--work DIR`` keeps the warehouses.
Run on demand; not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from bench_demo import machine, query_latency_ms  # noqa: E402


def folder_bytes(root: Path, skip: str = ".dagster") -> int:
    total = 0
    for path in root.rglob("*"):
        if skip in path.parts or not path.is_file():
            continue
        total += path.stat().st_size
    return total


def write_pool(pool: Path, n: int, n_cycles: int) -> float:
    """Campaigns lab-000 ... lab-(n-1) in ``pool`` (those already there are kept)."""
    staging = pool.parent / f".{pool.name}.staging"
    from pipelines.synthetic.campaign import paper_operating_points, write_synthetic_campaign

    ops = paper_operating_points()
    started = time.perf_counter()
    for i in range(n):
        name = f"lab-{i:03d}"
        if (pool / name).is_dir():
            continue
        write_synthetic_campaign(
            staging,
            ops,
            campaign_name=name,
            seed=i,
            n_cycles=n_cycles,
            log_duration_s=30,
        )
        (staging / name).rename(pool / name)
    return time.perf_counter() - started


def landing_subset(pool: Path, n: int, root: Path) -> Path:
    """A landing folder holding the first ``n`` campaigns of ``pool`` as hard links (no copy of
    the data; a symlinked folder would be refused by the landing checks)."""
    subset = root / f"landing_{n}"
    for i in range(n):
        src = pool / f"lab-{i:03d}"
        for path in sorted(src.rglob("*")):
            dst = subset / path.relative_to(pool)
            if path.is_dir():
                dst.mkdir(parents=True, exist_ok=True)
            elif not dst.exists():
                dst.parent.mkdir(parents=True, exist_ok=True)
                os.link(path, dst)
    return subset


def run_size(root: Path, landing: Path, n: int, n_cycles: int, repeats: int) -> dict:
    wh = root / f"wh_{n}"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CYCLEBENCH_", "DAGSTER_"))}
    started = time.perf_counter()
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "cyclebench.cli",
            "run",
            "--warehouse",
            str(wh),
            "--landing",
            str(landing),
            "--min-cycles",
            str(n_cycles - 6),
        ],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    wall = time.perf_counter() - started
    if out.returncode != 0:
        raise SystemExit(out.stdout[-3000:] + out.stderr[-3000:])
    jobs = {
        line.split("]")[1].split(":")[0].strip(): float(line.rsplit("(", 1)[1].split(" s")[0])
        for line in out.stdout.splitlines()
        if "_job:" in line
    }
    n_meas = sum(1 for _ in (wh / "pressure_cycles").glob("campaign=*/measurement=*"))
    set_aside = sum(1 for _ in (wh / ".rejections").glob("*.json"))
    return {
        "campaigns": n,
        "measurements": n_meas,
        "run_wall_s": wall,
        "jobs_s": jobs,
        "s_per_measurement": wall / max(n_meas, 1),
        "_set_aside": set_aside,
        "warehouse_mb": folder_bytes(wh) / 1e6,
        "raw_captures_mb": folder_bytes(wh / "raw_captures") / 1e6,
        "query_latency_ms": query_latency_ms(wh, repeats),
        "query_latency_fetchall_ms": query_latency_ms(wh, repeats, fetch="fetchall"),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--campaigns", default="1,2,4", help="lab sizes, comma-separated")
    ap.add_argument("--cycles", type=int, default=20, help="cycles per capture (synthetic)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "out"))
    ap.add_argument("--landing", default=None, help="keep the synthetic lab here for reuse")
    ap.add_argument(
        "--work", default=None, help="keep the warehouses here (default: a temporary folder)"
    )
    args = ap.parse_args()
    sizes = sorted(int(s) for s in args.campaigns.split(","))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(args.work) if args.work else Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        pool = Path(args.landing) if args.landing else root / "landing"
        pool.mkdir(parents=True, exist_ok=True)
        rows, write_s = [], 0.0
        for n in sizes:
            write_s += write_pool(pool, n, args.cycles)
            landing = landing_subset(pool, n, root)
            row = run_size(root, landing, n, args.cycles, args.repeats)
            n_set_aside = row.pop("_set_aside")
            if n_set_aside:
                raise SystemExit(f"{n_set_aside} measurements set aside at size {n}")
            print(json.dumps(row), flush=True)
            rows.append(row)
    result = {
        "machine": machine(),
        "cycles": args.cycles,
        "landing_write_s": write_s,
        "sizes": rows,
    }
    (out / "scale.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
