"""Speed of the OP-selection study: the forward model per point, the tabulated map on
a whole trace, weighted k-medoids, the ``op_selection_error`` table and its figure.

    .venv/bin/python benchmarks/bench_op_selection.py [--repeats 3]

Prints the median wall time of each step over ``--repeats`` runs (after one warm-up call that
loads the numba kernels from their cache).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from pipelines.core.engine_map import load_engine_map, mass_rate_g_per_s
from pipelines.cycle.engine_trace import back_calculate_engine_trace
from pipelines.cycle.gearshift.calculation import calculate_gearshift
from pipelines.cycle.op_selection import counted_trace, op_selection_error, weighted_k_medoids
from pipelines.cycle.vehicle import load_vehicle, to_gearshift_vehicle
from pipelines.cycle.wltc import load_wltc_cycle, with_driven_speed
from pipelines.report.figures_cycle import plot_op_selection_error
from pipelines.synthetic.engine_map import engine_map_point_g_per_s


def _median_s(fn: Callable[[], object], repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    r = ap.parse_args().repeats
    v = load_vehicle()
    cycle = load_wltc_cycle(v.wltc_class)
    shift = calculate_gearshift(to_gearshift_vehicle(v), cycle["speed_kmh"].to_numpy())
    tr = back_calculate_engine_trace(
        with_driven_speed(cycle, shift.speed_kmh), v, shift.gear, shift.clutch_disengaged
    )
    emap = load_engine_map()
    ct = counted_trace(tr)
    x = np.column_stack([ct.speed_rpm / 300.0, ct.torque_nm / 40.0])
    w = np.ones(x.shape[0])
    n_all = tr["engine_speed_rpm"].to_numpy()
    t_all = tr["engine_torque_nm"].fill_null(0.0).to_numpy()
    err = op_selection_error(tr, emap, 300.0, 40.0, weightings=("time",))
    steps: list[tuple[str, Callable[[], object]]] = [
        ("forward model, one point (1400 rpm, 60 N m)", lambda: engine_map_point_g_per_s(1400, 60)),
        (f"map interpolation, all {n_all.size} s", lambda: mass_rate_g_per_s(emap, n_all, t_all)),
        (f"PAM k = 7, {x.shape[0]} counted s (cold)", lambda: weighted_k_medoids(x, w, 7)),
        (f"PAM k = 15, {x.shape[0]} counted s (cold)", lambda: weighted_k_medoids(x, w, 15)),
        (
            "op_selection_error, asset default (4 grids + pam_time, N = 3..15)",
            lambda: op_selection_error(tr, emap, 300.0, 40.0, weightings=("time",)),
        ),
        (
            "op_selection_error, pam_time + pam_work",
            lambda: op_selection_error(tr, emap, 300.0, 40.0),
        ),
        ("figure fig_op_selection_error", lambda: plot_op_selection_error(err)),
    ]
    for name, fn in steps:
        print(f"| {name} | {1e3 * _median_s(fn, r):.1f} ms |")


if __name__ == "__main__":
    main()
