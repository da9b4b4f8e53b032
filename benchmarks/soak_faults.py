"""Soak test of the fault handling: kill -9 the pipeline at random moments, recover, and compare
the warehouse with a clean build of the same landing.

    .venv/bin/python benchmarks/soak_faults.py [--kills 6] [--seed 1] [--cycles 40] [--out DIR]

A synthetic campaign (``cyclebench synth``, ``--cycles`` per capture to keep a run short) is
built once into a clean warehouse with ``cyclebench run`` (timed). Then, into a second
warehouse, ``--kills`` times: ``cyclebench run`` is started in a process group of its own and
killed with SIGKILL after a random moment between 5 % and 95 % of the clean run's duration (any
step: the drive-cycle half, the bench steps, the cross-fuel tables, the views), with a damaged
Parquet file planted among the warehouse's files before every second run (cut to half its size:
the disk fault a run must heal). After the last kill one ``cyclebench pending`` (the sensor's view)
and one ``cyclebench run`` recover. Printed at the end:

- faults injected (kills, damaged files), how many damaged files a later run set aside;
- runs left STARTED in the instance (must be 0: a run whose process died is marked failed);
- the differences from the clean build (``scripts/compare_warehouses.py``: same files, same
  rows, numbers to 1e-12) and the rows lost (clean rows minus recovered rows, over every
  artefact; must be 0).

Run on demand; this is not a test. Exit status 0 when nothing is lost and nothing differs.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "scripts"))
sys.path.insert(0, str(REPO))


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CYCLEBENCH_", "DAGSTER_"))}
    env["CYCLEBENCH_MIN_CYCLES"] = "20"  # the short captures of --cycles
    return env


def _cli(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    done = subprocess.run(
        [sys.executable, "-m", "cyclebench.cli", *args],
        cwd=REPO,
        env=_env(),
        capture_output=True,
        text=True,
    )
    if check and done.returncode != 0:
        raise SystemExit(
            f"cyclebench {' '.join(args)} failed:\n{done.stdout[-2000:]}{done.stderr[-3000:]}"
        )
    return done


def _run_and_kill(warehouse: Path, landing: Path, after_s: float) -> int | None:
    """``cyclebench run`` killed with SIGKILL after ``after_s`` (None if it ended before)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "cyclebench.cli", "run", "--warehouse", str(warehouse),
         "--landing", str(landing)],
        cwd=REPO, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True,
    )  # fmt: skip
    try:
        proc.wait(timeout=after_s)
        return proc.returncode
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        return None


def _damage_one(warehouse: Path, rng: random.Random) -> Path | None:
    """Cut one of the warehouse's Parquet files (outside hidden folders) to half its size."""
    from assets.storage.health import parquet_files

    files = list(parquet_files(warehouse))
    if not files:
        return None
    target = rng.choice(files)
    data = target.read_bytes()
    target.write_bytes(data[: len(data) // 2])
    return target


def _rows(warehouse: Path) -> dict[str, int]:
    import pyarrow.parquet as pq

    from assets.storage.health import parquet_files

    out: dict[str, int] = {}
    for path in parquet_files(warehouse):
        if path.name in ("campaign.parquet", "all_campaigns.parquet"):
            continue  # compact copies of the per-measurement files
        artefact = path.relative_to(warehouse).parts[0]
        try:
            out[artefact] = out.get(artefact, 0) + pq.read_metadata(path).num_rows
        except Exception:
            continue
    return out


def _runs_left_started(warehouse: Path) -> int:
    import dagster as dg

    with dg.DagsterInstance.from_config(str(warehouse / ".dagster")) as instance:
        return len(
            instance.get_run_records(
                dg.RunsFilter(statuses=[dg.DagsterRunStatus.STARTED, dg.DagsterRunStatus.STARTING])
            )
        )


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--kills", type=int, default=6)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--cycles", type=int, default=40)
    ap.add_argument("--out", default=None, help="working folder (default: a temporary one)")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(args.out) if args.out else Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        landing, clean, faulted = root / "landing", root / "clean", root / "faulted"
        _cli("synth", "--out", str(landing), "--seed", str(args.seed), "--cycles", str(args.cycles),
             "--quiet")  # fmt: skip
        started = time.perf_counter()
        _cli("run", "--warehouse", str(clean), "--landing", str(landing))
        clean_s = time.perf_counter() - started
        print(f"clean build: {clean_s:.1f} s")
        kills, damaged = 0, 0
        for i in range(args.kills):
            if i % 2 == 1 and (hit := _damage_one(faulted, rng)) is not None:
                damaged += 1
                print(f"  damaged {hit.relative_to(faulted)}")
            after = rng.uniform(0.05, 0.95) * clean_s
            ended = _run_and_kill(faulted, landing, after)
            kills += ended is None
            print(
                f"  run {i + 1}: {'killed' if ended is None else f'ended ({ended})'} at {after:.1f} s"
            )
        pending = _cli("pending", "--warehouse", str(faulted), "--landing", str(landing))
        print("pending before the recovery:", " | ".join(pending.stdout.strip().splitlines()[:4]))
        _cli("run", "--warehouse", str(faulted), "--landing", str(landing))  # the recovery
        # a damaged file is set aside by the next run that starts (often one killed later)
        repaired = sum(1 for _ in (faulted / ".damaged").rglob("*.parquet"))
        from compare_warehouses import compare_warehouses

        differences = compare_warehouses(clean, faulted)
        clean_rows, got_rows = _rows(clean), _rows(faulted)
        lost = sum(max(0, n - got_rows.get(a, 0)) for a, n in clean_rows.items())
        left = _runs_left_started(faulted)
        print(
            f"faults injected: {kills} kills, {damaged} damaged files; damaged files set aside and "
            f"written again by a later run: {repaired}; runs left STARTED: {left}; differences from the clean "
            f"build: {len(differences)}; rows lost: {lost} of {sum(clean_rows.values())}"
        )
        for line in differences[:20]:
            print("  ", line)
        return 0 if not differences and lost == 0 and left == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
