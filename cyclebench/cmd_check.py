"""``cyclebench check``: verify every file and view of a warehouse, repair what it can.

    cyclebench check [--warehouse DIR]

Decodes every page of every Parquet file (:func:`assets.storage.health.check_warehouse`). A file
that cannot be read is moved to ``<warehouse>/.damaged/`` (kept, never removed) and its
measurement is no longer counted as processed, so the next ``cyclebench run`` or
``landing_sensor`` tick writes it again from the landing. Then the views are rebuilt and each
is queried. Prints one line per file set aside and per view that fails; exit status 0 when every
view answers (files set aside count as repaired), 1 when a view still fails, 2 for a warehouse
that is not there.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def _refused(message: str) -> int:
    print(f"cyclebench check: {message}", file=sys.stderr)
    return 2


def cmd_check(args: argparse.Namespace) -> int:
    given = args.warehouse or os.environ.get("CYCLEBENCH_WAREHOUSE") or "warehouse"
    if "://" in given and not given.startswith("file://"):
        return _refused(f"--warehouse {given}: check reads a local warehouse folder")
    warehouse = Path(given.removeprefix("file://"))
    if not warehouse.is_dir():
        return _refused(f"--warehouse {warehouse}: no such folder ({warehouse.absolute()})")
    from assets.storage.health import check_warehouse

    report = check_warehouse(warehouse.resolve(), progress=print)
    views_failed = report.views_failed
    for name, reason in views_failed.items():
        print(f"view {name} fails: {reason}", file=sys.stderr)
    n_aside = len(report.set_aside)
    print(
        f"checked {report.files} Parquet files and {len(report.views_ok) + len(views_failed)} "
        f"views of {warehouse}: {n_aside} file(s) set aside"
        + (
            " (run `cyclebench run` or let landing_sensor tick to write them again)"
            if n_aside
            else ""
        )
        + f", {len(views_failed)} view(s) failing"
    )
    return 0 if report.ok else 1


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser(
        "check",
        help="verify every file and view of a warehouse; set damaged files aside",
        description=__doc__.split("\n\n", 2)[2] if __doc__ else None,
    )
    p.add_argument(
        "--warehouse", default=None, help="default: $CYCLEBENCH_WAREHOUSE or ./warehouse"
    )
    p.set_defaults(func=cmd_check)
