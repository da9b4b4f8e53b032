"""``cyclebench gearshift``: WLTP gear selection (GTR 15 Annex 1 §8-9, Annex 2) for a fleet.

    cyclebench gearshift --suite DIR --out FILE.parquet [--cases 1,5,9]

``DIR`` holds tables in the format of the UNECE gear-shift verification suite (``case.txt``,
``vehicle.txt``, ``engine.txt``, ``gearbox.txt``, ``trace.txt``; see docs/gearshift.md), so a
user can run their own vehicles the same way as the 125 reference cases. Writes, for every case
and second, ``case, time_s, speed_kmh, gear, clutch_disengaged, engine_speed_rpm`` (gear 0 =
neutral) to FILE.parquet, and one row per case with the ``case_result.txt`` quantities to
FILE.summary.parquet beside it. Both are written beside the target and renamed into place.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def _atomic_parquet(frame: object, path: Path) -> None:
    from assets.storage.files import atomic_path

    with atomic_path(path) as tmp:
        frame.write_parquet(tmp)  # type: ignore[attr-defined]


def summary_path(out: Path) -> Path:
    """FILE.parquet -> FILE.summary.parquet (beside the per-second table)."""
    stem = out.name[: -len(".parquet")] if out.name.endswith(".parquet") else out.name
    return out.with_name(f"{stem}.summary.parquet")


def case_numbers(text: str) -> list[int]:
    """``--cases``: comma-separated case numbers, each an integer >= 1 (``"1,5,9"``); an
    ``argparse.ArgumentTypeError`` naming the value and the rule otherwise."""
    try:
        cases = [int(c) for c in text.split(",") if c.strip()]
    except ValueError:
        cases = []
    if not cases or min(cases) < 1:
        raise argparse.ArgumentTypeError(
            f"{text!r} must be comma-separated case numbers >= 1, e.g. 1,5,9"
        )
    return cases


def cmd_gearshift(args: argparse.Namespace) -> int:
    from pipelines.core.errors import BenchDataError
    from pipelines.cycle.gearshift.suite import load_suite, results_frame, run_case, summary_frame

    cases: list[int] | None = args.cases
    out = Path(args.out)
    if not out.parent.is_dir():
        print(f"cyclebench gearshift: --out {out}: no such folder {out.parent}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    try:
        suite = load_suite(args.suite, cases)
    except BenchDataError as exc:
        print(f"cyclebench gearshift: {exc}", file=sys.stderr)
        return 2
    if cases is not None:
        missing = sorted(set(cases) - {c.case for c in suite})
        if missing:
            print(
                f"cyclebench gearshift: --cases {missing}: not in {args.suite}/case.txt",
                file=sys.stderr,
            )
            return 2
    results = {}
    for case in suite:
        try:
            results[case.case] = run_case(case)
        except BenchDataError as exc:
            print(f"cyclebench gearshift: {exc}", file=sys.stderr)
            return 1
    _atomic_parquet(results_frame(results), out)
    _atomic_parquet(summary_frame(results), summary_path(out))
    print(
        f"{len(results)} cases in {time.perf_counter() - start:.2f} s -> {out} "
        f"and {summary_path(out)}"
    )
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser(
        "gearshift", help="WLTP gear selection (GTR 15 Annex 2) for tables in the suite's format"
    )
    p.add_argument("--suite", required=True, help="folder with case.txt, vehicle.txt, ... tables")
    p.add_argument("--out", required=True, help="per-second Parquet file to write")
    p.add_argument(
        "--cases",
        type=case_numbers,
        default=None,
        help="comma-separated case numbers >= 1 (default: all)",
    )
    p.set_defaults(func=cmd_gearshift)
