"""The drive-cycle group materialised in process, as the code location loads it: its assets and
the checks on them, over a warehouse folder (the tests of the cycle assets and of vehicles)."""

from __future__ import annotations

from pathlib import Path

import dagster as dg
from upath import UPath

from assets.definitions import load_asset_definitions
from assets.io_manager import ParquetWarehouseIOManager
from assets.resources import CyclebenchSettings


def materialize_drive_cycle(
    warehouse: Path, vehicle: Path | None = None, run_config: dict | None = None
) -> dg.ExecuteInProcessResult:
    """Materialise every asset of the ``drive_cycle`` group and its checks into ``warehouse``,
    for ``vehicle`` (a vehicle TOML; None: the bundled demo car)."""
    defs = load_asset_definitions()
    assets_ = [
        a for a in defs.assets or [] if set(a.group_names_by_key.values()) == {"drive_cycle"}
    ]
    keys = {k for a in assets_ for k in a.keys}
    checks = [c for c in defs.asset_checks or [] if {k.asset_key for k in c.check_keys} <= keys]
    return dg.materialize(
        assets_ + checks,
        instance=dg.DagsterInstance.ephemeral(),
        resources={
            "warehouse_io": ParquetWarehouseIOManager(base_path=UPath(warehouse)),
            "settings": CyclebenchSettings(
                warehouse=str(warehouse),
                landing=str(warehouse / "l"),
                vehicle_file=str(vehicle) if vehicle else "",
            ),
        },
        run_config=run_config,
    )
