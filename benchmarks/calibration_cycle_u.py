"""Is the cycle's model u calibrated? Error over u on variants of the demo car and the van.

    .venv/bin/python benchmarks/calibration_cycle_u.py [--vehicles demo,van,...] [--rounds]

Per vehicle (the bundled Golf IV and van, and variants of them in mass, drag, gearing and
v_max, written to a temporary folder as ``accuracy_cycle_truth.variant`` does): the default test
plan, its points' rates from the forward model (noise-free, instrument u 1.7 % of reading with a
30 % random share, about the demo warehouse's), the cycle's NOx, CO2 and CO g/km against the
truth (``benchmarks/accuracy_cycle_truth.py``), printed as error, u, its model part and
error / u_model (the rates are noise-free, so the error is the model's), with theta of ln NOx
and each point's standardised leave-one-out residual of ln NOx (DF100). ``--rounds``: the plan
extended one fill point at a time while the stated NOx u is above 5 %, at most 14 points beyond
the grid (docs/operating_points.md). Not a test; the figures are in docs/operating_points.md.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
import polars as pl

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT.parent))
sys.path.insert(0, str(ROOT))

import accuracy_cycle_truth as truth  # noqa: E402

from pipelines.core.cycle_estimate import _leave_one_out, _scaled  # noqa: E402
from pipelines.cycle.bench_plan import plan_test_points  # noqa: E402
from pipelines.cycle.clustering import bench_grid_operating_points  # noqa: E402
from pipelines.cycle.engine_trace import vehicle_engine_trace  # noqa: E402

GOLF, VAN = truth.BUNDLED, truth.VAN
VARIANTS: dict[str, tuple[Path, dict[str, object]]] = {
    "demo": (GOLF, {}),
    "estate": (GOLF, {"mass_running_order_kg": 1487.0, "max_laden_mass_kg": 2030.0}),
    "van": (VAN, {}),
    "light": (GOLF, {"mass_running_order_kg": 1087.0, "max_laden_mass_kg": 1630.0}),
    "cd040": (GOLF, {"drag_coefficient": 0.40}),
    "cd026": (GOLF, {"drag_coefficient": 0.26}),
    "fd39": (GOLF, {"final_drive_ratio": 3.9}),
    "fd29": (GOLF, {"final_drive_ratio": 2.9}),
    "c3a": (GOLF, {"v_max_kmh": 115.0}),
    "van2800": (VAN, {"mass_running_order_kg": 2800.0, "max_laden_mass_kg": 3450.0}),
    "vanfd39": (VAN, {"final_drive_ratio": 3.9}),
    "vancd030": (VAN, {"drag_coefficient": 0.30}),
}
FUELS = ["DF100", "DF70"]
REL_U = {s: (0.017, 0.3) for s in truth.SPECIES}


def loo_z_ln_nox(measured: pl.DataFrame) -> tuple[list[str], np.ndarray]:
    """Each point's leave-one-out residual of ln NOx over its standard deviation (theta = 1)."""
    m = measured.filter(pl.col("fuel") == "DF100")
    x, _ = _scaled(m["speed_rpm"], m["power_kw"], [], [])
    lr = np.log(m["nox_g_per_h"].to_numpy())
    z = []
    for j, (h_j, q_j) in enumerate(_leave_one_out(x, "interpolation")):
        keep = np.arange(lr.size) != j
        z.append((lr[j] - float(h_j @ lr[keep])) / np.sqrt(q_j) if q_j > 0 else np.nan)
    return m["op"].to_list(), np.asarray(z)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", default=",".join(VARIANTS))
    ap.add_argument("--rounds", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.vehicles.split(","):
            base, values = VARIANTS[name]
            v = truth.variant(name, values, Path(tmp), base=base)
            trace = vehicle_engine_trace(v)
            ops = bench_grid_operating_points(trace, v.bench)
            plan = plan_test_points(
                trace, ops, v.engine.idle_speed_rpm, max_torque_nm=v.engine.max_torque_nm
            )
            fills, budget = int((plan["role"] == "fill").sum()), plan.height - ops.height
            while True:
                measured = truth.forward_measurements(plan, FUELS, REL_U)
                rows = truth.table_rows(name, trace, ops, measured, FUELS)
                ops_z, z = loo_z_ln_nox(measured)
                print(
                    f"{name} [{v.wltc_class}] {plan.height} points, theta(ln NOx) "
                    f"{np.nanmean(z**2):.2f}, expected u on the prior "
                    f"{plan['expected_nox_model_u_pct'][-1]:.2f} %"
                )
                print(
                    "  LOO z: " + " ".join(f"{o}:{q:+.2f}" for o, q in zip(ops_z, z, strict=True))
                )
                for r in rows:
                    print(
                        f"  {r['fuel']} {str(r['species']).upper():4s} error {r['error_pct']:+.2f} % "
                        f"u {r['u_pct']:.2f} (model {r['u_model_pct']:.2f}) % "
                        f"error/u_model {float(r['error_pct']) / float(r['u_model_pct']):+.2f}",
                        flush=True,
                    )
                if not args.rounds or truth.nox_u_pct(rows) <= 5.0 or budget >= 14:
                    break
                fills, budget = fills + 1, budget + 1
                plan = plan_test_points(
                    trace,
                    ops,
                    v.engine.idle_speed_rpm,
                    budget_points=budget,
                    fill_points=fills,
                    max_torque_nm=v.engine.max_torque_nm,
                )


if __name__ == "__main__":
    main()
