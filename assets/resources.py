"""The settings resource: where the warehouse and the landing folder live, and the knobs of the steps.

Configured from the environment (:mod:`assets.environment`: ``CYCLEBENCH_WAREHOUSE``,
``CYCLEBENCH_LANDING``, ``CYCLEBENCH_VEHICLE``, ``CYCLEBENCH_MIN_CYCLES``, ...) when the code location
loads, with repo-local defaults (``./warehouse``, ``./landing``, the bundled vehicle). The ``cyclebench`` CLI sets the
variables from its options; in the Dagster UI they can be overridden per run in the launchpad.
"""

from __future__ import annotations

import os
from pathlib import Path

import dagster as dg

from assets import environment

REPO_ROOT = environment.REPO_ROOT
DEFAULT_WAREHOUSE = REPO_ROOT / "warehouse"
DEFAULT_LANDING = REPO_ROOT / "landing"


def warehouse_root() -> str:
    """The warehouse root: a local folder or an object-store URI (``s3://bucket/prefix``)."""
    return environment.value("CYCLEBENCH_WAREHOUSE")


def landing_root() -> str:
    """The landing folder the bench writes campaigns into (docs/bench_data.md layout)."""
    return environment.value("CYCLEBENCH_LANDING")


def vehicle_file() -> str:
    """A vehicle/engine/bench TOML; empty = the bundled VW Golf IV 1.9 TDI (AJM)."""
    return environment.value("CYCLEBENCH_VEHICLE")


class CyclebenchSettings(dg.ConfigurableResource):
    """Project settings shared by the assets and sensors, read from the environment once, when the
    code location loads (:mod:`assets.environment` lists every variable and its default); each can
    be overridden per run in the launchpad."""

    warehouse: str
    landing: str
    vehicle_file: str = ""
    min_cycles: int = 150
    workers: int = 0
    settle_s: float = 10.0

    @classmethod
    def from_env(cls) -> CyclebenchSettings:
        return cls(
            warehouse=warehouse_root(),
            landing=landing_root(),
            vehicle_file=vehicle_file(),
            min_cycles=environment.integer("CYCLEBENCH_MIN_CYCLES"),
            workers=environment.integer("CYCLEBENCH_WORKERS"),
            settle_s=environment.number("CYCLEBENCH_SETTLE_S"),
        )

    @property
    def vehicle_path(self) -> Path | None:
        return Path(self.vehicle_file) if self.vehicle_file else None

    @property
    def landing_path(self) -> Path:
        return Path(self.landing)

    @property
    def measurement_workers(self) -> int:
        """Measurements processed at once within a step (``workers``; 0 = the cores)."""
        return self.workers or (os.cpu_count() or 1)
