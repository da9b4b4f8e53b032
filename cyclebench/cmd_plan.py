"""``cyclebench plan``: the test plan for a vehicle, before any bench test.

    cyclebench plan --vehicle FILE [--budget-points N] [--fill-points N] [--target-work-pct X]
                    [--target-u-pct X] [--out FILE.toml]

The vehicle's WLTC, gear shift, engine trace and grid OPs (as ``cyclebench run`` does them),
then :func:`pipelines.cycle.bench_plan.plan_test_points`: the grid OPs p1..pN, an idle point and
high-power points until the measured points hold ``--target-work-pct`` of the positive engine work
(default 90) or ``--budget-points`` points are added (default 10), then ``--fill-points`` fill
points where the estimate's model variance falls most (default 4, within the budget), and with
``--target-u-pct`` more fill points while the expected NOx model u on a prior (a Willans fuel line
and Zeldovich NO: the module's docstring) is above it, within the budget. The plan is a sequence:
with more fill points its first points are the same, so points added after measuring (when the
measured u is above what is wanted) extend the measured plan. Prints the plan; with ``--out``
writes it as a campaign template (the synthetic bench's template with the plan's
``[[operating_points]]``), which ``cyclebench synth --template FILE.toml`` measures and a real bench
reads the same way.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from assets.environment import Integer, Number
from cyclebench.cli import option


def cmd_plan(args: argparse.Namespace) -> int:
    import polars as pl

    from pipelines.core.errors import ConfigError
    from pipelines.cycle.bench_plan import (
        plan_as_template,
        plan_test_points,
        with_sampling_frequency,
    )
    from pipelines.cycle.clustering import bench_grid_operating_points
    from pipelines.cycle.engine_trace import vehicle_engine_trace
    from pipelines.cycle.vehicle import load_vehicle
    from pipelines.synthetic.campaign import TEMPLATE_PATH

    out = Path(args.out) if args.out else None
    if out is not None and not out.parent.is_dir():
        print(f"cyclebench plan: --out {out}: no such folder {out.parent}", file=sys.stderr)
        return 2
    try:
        v = load_vehicle(Path(args.vehicle))
    except (ConfigError, OSError) as exc:
        print(f"cyclebench plan: {exc}", file=sys.stderr)
        return 2
    trace = vehicle_engine_trace(v)
    ops = bench_grid_operating_points(trace, v.bench)
    try:
        plan = plan_test_points(
            trace,
            ops,
            v.engine.idle_speed_rpm,
            target_work_pct=args.target_work_pct,
            budget_points=args.budget_points,
            fill_points=args.fill_points,
            target_u_pct=args.target_u_pct,
            max_torque_nm=v.engine.max_torque_nm,
        )
    except ValueError as exc:  # an option outside its rule (--target-work-pct above 100)
        print(f"cyclebench plan: {exc}", file=sys.stderr)
        return 2
    plan = with_sampling_frequency(plan, v.bench.crank_resolution_deg)
    with pl.Config(tbl_rows=100, tbl_cols=20, tbl_width_chars=200, float_precision=2):
        print(f"{v.name}: WLTC {v.wltc_class}, {plan.height} points")
        print(plan)
    held = float(plan["held_work_pct"][-1])
    print(f"the measured points hold {held:.1f} % of the positive engine work")
    expected = float(plan["expected_nox_model_u_pct"][-1])
    if expected == expected:  # not NaN: enough points for a model u
        print(f"expected NOx model u on the prior: {expected:.1f} % (an expectation, not a bound)")
    else:
        print("expected NOx model u on the prior: none (too few points for a model u)")
    if out is not None:
        from assets.storage.files import atomic_path

        text = plan_as_template(plan, TEMPLATE_PATH.read_text(encoding="utf-8"))
        with atomic_path(out) as tmp:
            Path(tmp).write_text(text, encoding="utf-8")
        print(f"campaign template -> {out} (cyclebench synth --template {out})")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser(
        "plan", help="the bench points that cover the vehicle's cycle (grid OPs, idle, high power)"
    )
    p.add_argument("--vehicle", required=True, help="vehicle TOML")
    p.add_argument(
        "--budget-points",
        type=option(Integer(0, 50)),
        default=10,
        help="at most this many points beyond the grid OPs, idle and fill included (default 10)",
    )
    p.add_argument(
        "--fill-points",
        type=option(Integer(0, 50)),
        default=4,
        help="fill points after the target, where the model variance falls most (default 4)",
    )
    p.add_argument(
        "--target-work-pct",
        type=option(Number(0.0, strict=True)),
        default=90.0,
        help="share of the positive engine work the measured points must hold (default 90)",
    )
    p.add_argument(
        "--target-u-pct",
        type=option(Number(0.0, strict=True)),
        default=None,
        help="then more fill points while the prior's expected NOx model u is above this "
        "(within the budget; default: none)",
    )
    p.add_argument("--out", default=None, help="write the plan as a campaign template TOML")
    p.set_defaults(func=cmd_plan)
