"""Benchmark: heat release and combustion metrics for every cycle of every demo measurement.

    .venv/bin/python benchmarks/bench_heat_release.py               # demo-like set, 150 cycles
    .venv/bin/python benchmarks/bench_heat_release.py --cycles 40   # a quicker look
    .venv/bin/python benchmarks/bench_heat_release.py --campaign DIR  # an existing (synthetic or
                                                                      # real) time-domain campaign

The demo-like set is made in the crank-angle domain by the synthetic bench's forward model (so the
benchmark times the analysis, not the capture conversion, which benchmarks/bench_captures.py times):
the 7 paper OPs x 4 fuels (0/10/20/30 % LPG by energy) solved to their torque by
``pipelines.synthetic.solve_operating_point`` plus 7 motored, 150 cycles each with +-2 % cycle-to-cycle
heat and 0.03 bar sensor noise, 0.1 deg (7200 points per cycle). With ``--campaign`` the cycles come
from the readers (``pressure_cycles_from_capture`` with TDC from the motored recordings).

Reports cycles per second per core (cycles / process CPU seconds; the kernels are single-threaded)
for:
- constant gamma (1.35), no filter: net IMEP, gross IMEP, PMEP, pmax, max dp/dphi, NHRR, SOC,
  CA10/50/90, total heat (``combustion_metrics.cycle_metrics``, fused numba kernel);
- the full analysis: Brunt gamma(T), Woschni wall heat, Butterworth zero-phase filter (same kernel);
- the composition-aware full analysis (the default): the fuel burn with the charge's
  NASA caloric data, ``burn_iterations`` + 1 passes on the burned fraction (2 by default, env
  BURN_ITERATIONS), Woschni, filter, SOC by the rate threshold, beside the Eq. 17 net
  analysis (same kernel);
- the plain multi-pass numpy reference (``cycle_metrics_reference``) for each, on a subset.
The first two run with ``fuel_burn=False`` (the kernel without the fuel burn).
Goal: 50,000 cycles/s/core for the constant-gamma metrics, the full one within 5x;
the composition-aware full analysis within 5x of the constant-gamma kernel.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipelines.combustion.heat_release import HeatReleaseConfig  # noqa: E402
from pipelines.combustion.metrics import cycle_metrics, cycle_metrics_reference  # noqa: E402
from pipelines.core.geometry import CylinderGeometry  # noqa: E402
from pipelines.synthetic import engine_model as cm  # noqa: E402

BURN_ITERATIONS = int(os.environ.get("BURN_ITERATIONS", HeatReleaseConfig().burn_iterations))
"""Passes of the fuel burn after the first (env BURN_ITERATIONS; default: the config's)."""
AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)
SUB = 10
"""Cycles per measurement timed through the numpy reference (it is slow)."""


def demo_like_cycles(n_cycles: int, seed: int = 0) -> list[dict]:
    """Crank-angle cycles of the 7 paper OPs x 4 fuels + 7 motored (see the module docstring)."""
    from pipelines.synthetic.campaign import paper_operating_points
    from pipelines.synthetic.operating_point import (
        double_wiebe_for_operating_point,
        exhaust_manifold_pressure_pa,
        intake_manifold_pressure_pa,
    )

    rng = np.random.default_rng(seed)
    phi = cm.full_cycle_grid_deg(0.1)
    out = []
    for op in paper_operating_points().iter_rows(named=True):
        speed, torque = float(op["engine_speed_rpm"]), float(op["engine_torque_nm"])
        p_int = intake_manifold_pressure_pa(speed, torque)
        gx = cm.GasExchange(p_int, exhaust_manifold_pressure_pa(speed, torque, p_int), 303.15)
        for sr in (0.0, 0.1, 0.2, 0.3, None):
            if sr is None:  # motored
                hrr = np.zeros((n_cycles, phi.size))
            else:
                # the analysis-consistent forward model: one double Wiebe of the OP's shape
                w = double_wiebe_for_operating_point(speed, torque, sr)
                unit = cm.double_wiebe_hrr_j_per_deg(phi, w, 200.0 + 6.0 * torque)
                hrr = unit[None, :] * (1.0 + 0.02 * rng.standard_normal((n_cycles, 1)))
            sim = cm.simulate_full_cycle_pressure_pa(AJM, speed, gx, hrr)
            p = np.atleast_2d(sim.pressure_pa) + 0.03e5 * rng.standard_normal((n_cycles, phi.size))
            out.append({"name": f"{op['op']}-{'motored' if sr is None else f'SR{sr:.1f}'}",
                        "speed_rpm": speed, "crank_deg": phi, "pressure_pa": p, "gx": gx})  # fmt: skip
    return out


def campaign_cycles(camp_dir: Path) -> list[dict]:
    """Cycles of every measurement of an existing campaign, through the readers."""
    from pipelines.bench.config import CrankAngleConfig
    from pipelines.bench.contract import discover_measurements, read_campaign, read_measurement
    from pipelines.bench.crank_angle import pressure_cycles_from_capture
    from pipelines.bench.readers import read_pressure_capture
    from pipelines.bench.tdc import combine_tdc_estimates, tdc_from_motored_capture

    campaign = read_campaign(camp_dir)
    meas = [read_measurement(m, campaign) for c, m in discover_measurements(camp_dir.parent)
            if c == camp_dir]  # fmt: skip
    cfg = CrankAngleConfig(min_cycles=1)
    idx = campaign.index_to_tdc_deg
    if idx is None:
        ests = [tdc_from_motored_capture(read_pressure_capture(m, campaign), m, campaign,
                                         config=cfg) for m in meas if m.mode == "motored"]  # fmt: skip
        idx = combine_tdc_estimates(ests)
    out = []
    for m in meas:
        pc = pressure_cycles_from_capture(
            read_pressure_capture(m, campaign), m, campaign, index_to_tdc_deg=idx, config=cfg
        )
        out.append({"name": m.name, "speed_rpm": m.speed_rpm, "crank_deg": pc.crank_deg,
                    "pressure_pa": pc.cycles_bar[pc.valid] * 1e5, "gx": None})  # fmt: skip
    return out


def _cpu_best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        gc.collect()
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--campaign", type=Path, help="an existing campaign folder")
    ap.add_argument("--cycles", type=int, default=150, help="cycles per demo-like measurement")
    ap.add_argument("--repeat", type=int, default=3, help="best of N timings")
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    sets = campaign_cycles(args.campaign) if args.campaign else demo_like_cycles(args.cycles)
    n_total = sum(s["pressure_pa"].shape[0] for s in sets)
    n_points = sets[0]["crank_deg"].size
    print(f"{len(sets)} measurements, {n_total} cycles of {n_points} points "
          f"(prepared in {time.perf_counter() - t0:.1f} s wall)")  # fmt: skip
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")

    const = HeatReleaseConfig(filter_kind="none", fuel_burn=False)

    def full_for(s: dict, fuel_burn: bool = False) -> HeatReleaseConfig:
        cfg = (
            HeatReleaseConfig(wall_heat="woschni", burn_iterations=BURN_ITERATIONS)
            if fuel_burn
            else HeatReleaseConfig(gamma_model="brunt", wall_heat="woschni", fuel_burn=False)
        )
        gx = s["gx"]
        if gx is None:
            return cfg
        return dataclasses.replace(cfg, ivc_deg=gx.ivc_deg, evo_deg=gx.evo_deg,
                                   ivc_temperature_k=gx.ivc_temperature_k)  # fmt: skip

    def run(fn, cfg_of, subset: int | None = None) -> None:
        for s in sets:
            p = s["pressure_pa"] if subset is None else s["pressure_pa"][:subset]
            fn(s["crank_deg"], p, AJM, speed_rpm=s["speed_rpm"], intake_temperature_k=303.15,
               config=cfg_of(s))  # fmt: skip

    run(cycle_metrics, lambda s: const, subset=2)  # compile / load the numba cache
    run(cycle_metrics, full_for, subset=2)
    run(cycle_metrics, lambda s: full_for(s, True), subset=2)
    results = {}
    for label, cfg_of in (("constant gamma, no filter", lambda s: const),
                          ("full: Brunt gamma, Woschni, filter", full_for),
                          ("composition-aware fuel burn + net", lambda s: full_for(s, True)),
                          ):  # fmt: skip
        t = _cpu_best(lambda cfg_of=cfg_of: run(cycle_metrics, cfg_of), args.repeat)
        t_ref = _cpu_best(lambda cfg_of=cfg_of: run(cycle_metrics_reference, cfg_of, SUB), 1)
        results[label] = n_total / t
        print(f"{label:36s} kernel {n_total / t:9,.0f} cycles/s/core "
              f"({t * 1e3:7.1f} ms CPU); numpy reference {len(sets) * SUB / t_ref:7,.0f} "
              f"cycles/s/core")  # fmt: skip
    c, f, comp = results.values()
    print(f"full analysis is {c / f:.1f}x slower than the constant-gamma metrics "
          f"(goal: 50,000 cycles/s/core and within 5x)")  # fmt: skip
    print(f"composition-aware full analysis is {c / comp:.1f}x slower than the constant-gamma "
          f"metrics (goal: within 5x)")  # fmt: skip
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
