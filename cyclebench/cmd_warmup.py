"""``cyclebench warmup``: compile and cache every numba kernel the demo and the bench runs use.

    cyclebench warmup

``make env`` runs it once after installing (so the first ``make demo`` / ``cyclebench demo`` does
not compile): the whole pipeline into a temporary warehouse on a small synthetic campaign (the
test plan's first point, DF100 and DF70 and its motored recording), which calls every kernel with
the argument types the demo calls it with; numba keeps what it compiled in the checkout's
``__pycache__`` folders (``cache=True``), where the demo finds it. Nothing is left behind but
those caches; a kernel whose source changes is compiled again on its next use.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

WARMUP_FUELS = ("DF100", "DF70")
"""The fuels of the warm-up campaign: diesel alone and a blend (the gas kernels)."""
WARMUP_VARIABLES = ("CYCLEBENCH_WAREHOUSE", "CYCLEBENCH_LANDING", "DAGSTER_HOME")


def _say(message: str) -> None:
    print(f"[cyclebench warmup {time.strftime('%H:%M:%S')}] {message}", flush=True)


def warm_up(folder: Path) -> bool:
    """Run the pipeline into ``folder`` (a warehouse and a landing there) on the warm-up
    campaign; True when every job succeeded."""
    import polars as pl

    from assets.pipeline_run import run_pipeline
    from pipelines.synthetic.campaign import write_synthetic_campaign

    warehouse, landing = folder / "warehouse", folder / "landing"
    landing.mkdir(parents=True)
    os.environ["CYCLEBENCH_WAREHOUSE"] = str(warehouse)
    os.environ["CYCLEBENCH_LANDING"] = str(landing)
    os.environ.pop("DAGSTER_HOME", None)  # the temporary warehouse's own instance
    quiet = lambda _message: None  # noqa: E731
    if not run_pipeline(bench=False, progress=quiet, log_level="WARNING").success:
        return False
    _say("drive-cycle kernels compiled")
    plan = pl.read_parquet(warehouse / "test_plan" / "data.parquet")
    write_synthetic_campaign(
        landing, plan.head(1), fuels=WARMUP_FUELS, campaign_name="warmup-synthetic", workers=1
    )
    _say("synthetic-bench kernels compiled")
    ok = run_pipeline(bench=True, progress=quiet, log_level="WARNING").success
    _say("bench kernels compiled")
    return ok


def cmd_warmup(args: argparse.Namespace) -> int:
    started = time.perf_counter()
    saved = {name: os.environ.get(name) for name in WARMUP_VARIABLES}
    try:
        with tempfile.TemporaryDirectory(prefix="cyclebench-warmup-") as tmp:
            ok = warm_up(Path(tmp))
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
    _say(f"{'done' if ok else 'FAILED'} in {time.perf_counter() - started:.1f} s")
    return 0 if ok else 1


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser(
        "warmup",
        help="compile and cache the numba kernels (make env runs it once after installing)",
        description=__doc__.split("\n\n", 2)[2] if __doc__ else None,
    )
    p.set_defaults(func=cmd_warmup)
