"""Every environment variable cyclebench reads, with its default and meaning, in one place.

The Dagster layer turns them into the :class:`assets.resources.CyclebenchSettings` resource when
the code location loads; the CLI sets them from its options. No Dagster here (the storage layer
reads ``CYCLEBENCH_HANDOVER_MB`` through :func:`value` too). ``docs/operations.md`` lists them.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import NamedTuple

REPO_ROOT = Path(__file__).resolve().parent.parent


class Variable(NamedTuple):
    default: str
    meaning: str


VARIABLES: dict[str, Variable] = {
    "CYCLEBENCH_WAREHOUSE": Variable(
        str(REPO_ROOT / "warehouse"), "warehouse root: a folder or s3://bucket/prefix"
    ),
    "CYCLEBENCH_LANDING": Variable(
        str(REPO_ROOT / "landing"), "landing folder the bench writes campaigns into"
    ),
    "CYCLEBENCH_VEHICLE": Variable("", "vehicle TOML; empty = the bundled Golf IV 1.9 TDI (AJM)"),
    "CYCLEBENCH_MIN_CYCLES": Variable("150", "fewest valid cycles a fired capture must hold"),
    "CYCLEBENCH_WORKERS": Variable("0", "measurements analysed at once in a step; 0 = the cores"),
    "CYCLEBENCH_SETTLE_S": Variable(
        "10", "seconds a measurement's files must rest before the sensor"
    ),
    "CYCLEBENCH_SENSOR_INTERVAL_S": Variable(
        "5",
        "seconds between two landing_sensor ticks (read as the code location loads; Dagster's "
        "sensor daemon looks every 5 s, so less has no effect)",
    ),
    "CYCLEBENCH_REPROCESS_CRON": Variable("0 2 * * *", "cron of nightly_reprocessing"),
    "CYCLEBENCH_EXECUTOR": Variable("in_process", "in_process, multiprocess or dask"),
    "CYCLEBENCH_MAX_CONCURRENT": Variable("2", "steps at once with the multiprocess executor"),
    "CYCLEBENCH_DASK_ADDRESS": Variable("", "tcp://host:8786 of a Dask scheduler; empty = local"),
    "CYCLEBENCH_POSTGRES_URL": Variable(
        "", "postgresql://user:password@host:5432/db of a lab server's instance; empty = SQLite"
    ),
    "CYCLEBENCH_HANDOVER_MB": Variable("", "hand-over cache; empty = RAM/4, at most 4 GiB"),
    "CYCLEBENCH_FIGURE_DPI": Variable("300", "resolution of every figure's PNG, 50-1200 dpi"),
    "CYCLEBENCH_FIGURE_FORMATS": Variable(
        "png", "formats of every figure, comma-separated of png, svg, pdf (PNG always)"
    ),
    "CYCLEBENCH_CYCLE_FIGURES": Variable(
        "0", "1: the report draws each fired measurement's cycle-to-cycle figure; 0: skips them"
    ),
}


def value(name: str) -> str:
    """The variable's value, or its documented default when unset or blank."""
    return os.environ.get(name, "").strip() or VARIABLES[name].default


def number(name: str) -> float:
    """The variable as a number, with an error that names it when it is not one."""
    text = value(name)
    try:
        return float(text)
    except ValueError:
        from pipelines.errors import ConfigError

        raise ConfigError(f"${name}", name, f"{text!r} is not a number") from None
