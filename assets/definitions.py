"""The one Dagster ``Definitions`` of cyclebench (``dagster dev`` / ``dg dev`` load it from the repo
root through ``[tool.dagster]`` / ``[tool.dg]`` in pyproject.toml).

The assets, checks, jobs, sensors and schedules are found by Dagster's own loading
(:func:`dagster.load_from_defs_folder`, through ``[tool.dg.project]`` in pyproject.toml; an installed
wheel, which has no pyproject.toml, loads the same package with :func:`dagster.load_defs`) in the
package :mod:`assets.defs`, one module per asset group
(``cycle/``, ``bench``, ``combustion``, ``exhaust``, ``cross_fuel``) plus ``jobs`` and
``automation``: a new module there is picked up without a list to keep. They are merged here with
the shared resources, the warehouse IO manager (Parquet under ``$CYCLEBENCH_WAREHOUSE``, a local
folder or an ``s3://bucket/prefix`` URI) and the settings, and with the executor chosen by
``$CYCLEBENCH_EXECUTOR`` (:mod:`assets.executors`).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import dagster as dg
from upath import UPath

from assets.environment import check_all
from assets.executors import executor_from_env
from assets.io_manager import ParquetWarehouseIOManager
from assets.resources import CyclebenchSettings

PROJECT_ROOT = Path(__file__).resolve().parent.parent


def load_asset_definitions() -> dg.Definitions:
    """Everything under :mod:`assets.defs`, found by Dagster's loader (no hand-kept list)."""
    if (PROJECT_ROOT / "pyproject.toml").is_file():
        return dg.load_from_defs_folder(path_within_project=PROJECT_ROOT)
    import assets.defs

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return dg.load_defs(assets.defs)


def build_definitions() -> dg.Definitions:
    """The project's definitions; every environment variable is checked first
    (:func:`assets.environment.check_all`), so a bad value fails the load with one line naming it."""
    check_all()
    settings = CyclebenchSettings.from_env()
    resources = dg.Definitions(
        resources={
            "warehouse_io": ParquetWarehouseIOManager(base_path=UPath(settings.warehouse)),
            "settings": settings,
        },
        executor=executor_from_env(),
    )
    return dg.Definitions.merge(load_asset_definitions(), resources)


defs = build_definitions()
