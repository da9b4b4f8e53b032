"""The drive-cycle artefacts of several vehicles in one warehouse: the upsert keeps the other
vehicles' rows, the drive-cycle group run for a second vehicle leaves the first one's tables as
they were, and each campaign's vehicle is resolved by the documented rules."""

from pathlib import Path

import polars as pl
import pytest
from drive_cycle_group import materialize_drive_cycle

from assets.storage.vehicles import (
    VEHICLE_KEYED,
    resolve_campaign_vehicles,
    rows_of_vehicle,
    upsert_vehicle_rows,
)
from pipelines.cycle.vehicle import load_vehicle

REPO = Path(__file__).resolve().parents[2]
VAN = REPO / "pipelines" / "data" / "vehicles" / "van_class2_ajm.toml"
# GTR 15 Annex 1 cycle distances (pipelines/data/README.md), independent of the pipeline
CLASS_DISTANCE_KM = {"3b": 23.2663, "2": 22.6491}


def test_upsert_replaces_one_vehicle_and_keeps_the_others() -> None:
    a = pl.DataFrame({"op": ["p1", "p2"], "x": [1.0, 2.0], "vehicle": ["a", "a"]})
    b = pl.DataFrame({"op": ["p1"], "x": [5.0], "vehicle": ["b"]})
    both = upsert_vehicle_rows(a, b)
    assert both.rows() == [("p1", 1.0, "a"), ("p2", 2.0, "a"), ("p1", 5.0, "b")]
    again = upsert_vehicle_rows(both, a.with_columns(x=pl.col("x") * 10))
    assert again.rows() == [("p1", 10.0, "a"), ("p2", 20.0, "a"), ("p1", 5.0, "b")]
    # a table written before the rows carried their vehicle belongs to the OPs' vehicle then
    legacy = a.drop("vehicle")
    assert upsert_vehicle_rows(legacy, b, legacy_vehicle="a").rows() == both.rows()
    assert upsert_vehicle_rows(legacy, b).rows() == b.rows()  # unknown: not kept under a guess
    with pytest.raises(ValueError, match="one write holds one vehicle"):
        upsert_vehicle_rows(a, pl.concat([a, b]))
    assert rows_of_vehicle(both, "b").rows() == [("p1", 5.0)]


def test_campaign_vehicle_resolution_rules() -> None:
    held = ["golf", "van"]
    resolved, left_out = resolve_campaign_vehicles(
        ["c1", "c2", "c3", "c4", "c5"],
        {"c1": "van", "c2": None, "c3": "bus", "c4": None},  # c5: folder gone
        held,
        {"c2": "golf", "c5": "golf"},
    )
    assert resolved == {
        "c1": ("van", "campaign.toml"),
        "c2": ("golf", "recorded by an earlier run"),
        "c5": ("golf", "recorded by an earlier run"),
    }
    assert left_out["c3"].startswith("unknown-vehicle: vehicle = 'bus'")
    assert "no vehicle named" in left_out["c4"] and "'golf', 'van'" in left_out["c4"]
    only, none_left = resolve_campaign_vehicles(["c4"], {"c4": None}, ["golf"], {})
    assert only == {"c4": ("golf", "the warehouse's only vehicle")} and not none_left


def test_two_vehicles_in_one_warehouse(tmp_path: Path) -> None:
    first = materialize_drive_cycle(tmp_path, None)
    assert first.success
    golf = load_vehicle(None).name
    tables = {a: pl.read_parquet(tmp_path / a / "data.parquet") for a in VEHICLE_KEYED}
    assert all(t["vehicle"].unique().to_list() == [golf] for t in tables.values())

    second = materialize_drive_cycle(tmp_path, VAN)
    assert second.success
    checks = {e.check_name: e.passed for e in second.get_asset_check_evaluations()}
    assert checks and all(checks.values()), checks
    van = load_vehicle(VAN).name
    for asset, before in tables.items():
        after = pl.read_parquet(tmp_path / asset / "data.parquet")
        assert sorted(after["vehicle"].unique().to_list()) == sorted([golf, van]), asset
        kept = after.filter(pl.col("vehicle") == golf)
        assert kept.equals(before.select(kept.columns)), asset  # the first vehicle's rows kept
    cycle = pl.read_parquet(tmp_path / "drive_cycle" / "data.parquet")
    for name, part in cycle.partition_by("vehicle", as_dict=True).items():
        cls = part["wltc_class"][0]
        assert cls == ("3b" if name[0] == golf else "2")
        assert part["speed_kmh"].sum() / 3600 == pytest.approx(CLASS_DISTANCE_KM[cls], abs=5e-5)
    ops = pl.read_parquet(tmp_path / "operating_points" / "data.parquet")
    for _, part in ops.partition_by("vehicle", as_dict=True).items():  # p1..pN per vehicle
        assert part["op"].to_list() == [f"p{k + 1}" for k in range(part.height)]
        assert part["share_pct"].sum() <= 100.0 + 1e-9
    # the van's own run again: its rows replaced, not doubled
    assert materialize_drive_cycle(tmp_path, VAN).success
    again = pl.read_parquet(tmp_path / "operating_points" / "data.parquet")
    assert again.equals(ops)
