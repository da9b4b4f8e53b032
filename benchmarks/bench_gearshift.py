"""Benchmark: the whole GTR 15 gear-shift verification suite (125 cases), single core.

    .venv/bin/python benchmarks/bench_gearshift.py [--suite DIR] [--repeats 7]

Reports milliseconds per case (median over the repeats of the per-case mean; and the median and
95th percentile of single cases), the Python heap peak of one pass (tracemalloc) and the
process's maximum resident set size. The first call compiles (or loads from cache) the numba
kernels; it is timed separately and not part of the figure.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import platform  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402

import numpy as np  # noqa: E402

from pipelines.cycle.gearshift.suite import expected_gears, load_suite, run_case  # noqa: E402

DEFAULT_SUITE = str(Path(__file__).resolve().parents[2] / "shared" / "data" / "gearshift_reference")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", default=DEFAULT_SUITE)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # one core

    t0 = time.perf_counter()
    cases = load_suite(args.suite)
    t_load = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_case(cases[0])
    t_first = time.perf_counter() - t0

    per_case = np.zeros((args.repeats, len(cases)))
    for rep in range(args.repeats):
        for k, c in enumerate(cases):
            t0 = time.perf_counter()
            run_case(c)
            per_case[rep, k] = time.perf_counter() - t0
    mean_ms = per_case.mean(axis=1) * 1e3
    single_ms = np.median(per_case, axis=0) * 1e3

    tracemalloc.start()
    results = [run_case(c) for c in cases]
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

    matched = sum(
        bool(np.array_equal(r.gear, expected_gears(args.suite, c.case, r.gear.size)))
        for c, r in zip(cases, results, strict=True)
    )
    print(
        f"machine: {platform.machine()} {platform.processor() or ''} {os.cpu_count()} cpus, "
        f"python {platform.python_version()}, numpy {np.__version__}"
    )
    print(
        f"cases: {len(cases)} (matched {matched}/{len(cases)}), load {t_load:.2f} s, "
        f"first call (numba compile/cache load) {t_first:.2f} s"
    )
    print(
        f"ms per case, mean over the suite: median of {args.repeats} repeats "
        f"{statistics.median(mean_ms):.2f} (min {mean_ms.min():.2f}, max {mean_ms.max():.2f})"
    )
    print(
        f"single case: median {np.median(single_ms):.2f} ms, p95 {np.percentile(single_ms, 95):.2f} ms, "
        f"max {single_ms.max():.2f} ms"
    )
    print(
        f"peak Python heap (tracemalloc, one pass): {peak / 2**20:.1f} MiB; max RSS {rss_mb:.0f} MiB"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
