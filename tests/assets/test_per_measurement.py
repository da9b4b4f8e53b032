"""The per-measurement framework (assets/per_measurement.py): a step's assets and its checks come
from one definition; a measurement's TOML files are parsed once while they are unchanged, its
``[uncertainty]`` once per parsed campaign; ``cylinder_metrics`` takes the capture
``raw_captures`` read in the same run instead of reading the pressure file again."""

from __future__ import annotations

import shutil
from pathlib import Path

import dagster as dg
import pytest
from campaigns import Campaign

from assets.definitions import defs
from assets.partitions import measurement_partitions
from assets.per_measurement import uncertainty_of
from assets.storage.landing import load_campaign, load_measurement
from pipelines.core.errors import BenchDataError

STEPS = {
    # op -> (its assets, its checks)
    "raw_captures": ({"raw_captures"}, set()),
    "motored_tdc": ({"motored_tdc"}, {"tdc_found"}),
    "pressure_cycles": (
        {"pressure_cycles", "pressure_cycle_traces"},
        {"enough_valid_cycles", "pegged_at_manifold_pressure"},
    ),
    "measurement_emissions": (
        {"emissions", "substitution_ratio"},
        {"sr_within_tolerance", "lambdas_and_carbon_balance"},
    ),
    "heat_release": ({"heat_release"}, set()),
    "combustion_metrics": (
        {"combustion_metrics", "combustion_metrics_per_cycle"},
        {
            "burn_order",
            "imep_consistent_with_torque",
            "motored_heat_release_near_zero",
            "combustion_efficiency_agreement",
        },
    ),
    "cylinder_metrics": ({"cylinder_metrics"}, set()),
}


def test_each_step_declares_its_assets_and_checks_together() -> None:
    graph = defs.resolve_asset_graph()
    by_op = {a.node_def.name: a for a in graph.assets_defs if a.node_def is not None}
    for op, (assets, checks) in STEPS.items():
        step = by_op[op]
        assert {k.to_user_string() for k in step.keys} == assets, op
        assert {k.name for k in step.check_keys} == checks, op
        assert step.can_subset, op  # a check can run without its assets (the UI's execute)
        assert step.backfill_policy == dg.BackfillPolicy.single_run(), op
        for key in step.keys:
            assert step.specs_by_key[key].partitions_def == measurement_partitions
            assert step.specs_by_key[key].group_name == "bench"
        for spec in step.check_specs:
            assert spec.partitions_def == measurement_partitions, spec.name
    # no per-measurement check is left as an op of its own
    ops = {n.name for n in defs.resolve_job_def("bench_job").graph.node_defs}
    assert ops == set(STEPS)


@pytest.fixture()
def landing(tmp_path: Path, small_campaign: Campaign) -> Path:
    shutil.copytree(small_campaign.landing, tmp_path / "landing")
    return tmp_path / "landing"


def _a_key(landing: Path) -> tuple[str, Path]:
    campaign = next(p for p in landing.iterdir() if p.is_dir())
    mdir = sorted(p.parent for p in campaign.glob("*/measurement.toml"))[0]
    return f"{campaign.name}/{mdir.name}", mdir


def test_a_measurement_is_parsed_once_until_its_files_change(landing: Path) -> None:
    key, mdir = _a_key(landing)
    campaign, measurement = load_measurement(landing, key)
    again = load_measurement(landing, key)
    assert again[0] is campaign and again[1] is measurement
    assert load_campaign(mdir.parent) is campaign
    # measurement.toml edited: parsed again, with the edit (the campaign stays)
    toml = mdir / "measurement.toml"
    toml.write_text(toml.read_text() + "\n# edited\n")
    edited = load_measurement(landing, key)
    assert edited[1] is not measurement and edited[1] == measurement
    assert edited[0] is campaign
    # campaign.toml edited: both parsed again
    ctoml = mdir.parent / "campaign.toml"
    ctoml.write_text(ctoml.read_text() + "\n# edited\n")
    fresh = load_measurement(landing, key)
    assert fresh[0] is not campaign and fresh[1] is not edited[1]
    # a refusal is raised each time, never kept; once repaired the file parses
    good = toml.read_text()
    toml.write_text("this is = = not toml")
    for _ in range(2):
        with pytest.raises(BenchDataError):
            load_measurement(landing, key)
    toml.write_text(good)
    assert load_measurement(landing, key)[1] == measurement


def test_uncertainty_spec_is_parsed_once_per_campaign(landing: Path) -> None:
    key, mdir = _a_key(landing)
    campaign, _ = load_measurement(landing, key)
    spec = uncertainty_of(campaign)
    assert uncertainty_of(campaign) is spec
    ctoml = mdir.parent / "campaign.toml"
    ctoml.write_text(ctoml.read_text() + "\n# edited\n")
    other, _ = load_measurement(landing, key)
    assert other is not campaign and uncertainty_of(other) == spec


def test_nulls_declared_marks_only_columns_without_nulls(tmp_path):
    """A column without nulls is declared non-nullable (no definition levels in Parquet), one
    with a null stays nullable; the Parquet file reads back to the same values and types."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from assets.per_measurement import constant_column, nulls_declared

    table = pa.table(
        {
            "fuel": constant_column(None, 3),
            "op": constant_column("p1", 3),
            "x": pa.array([1.0, None, 3.0]),
            "y": pa.array([1.5, 2.5, 3.5], pa.float32()),
        }
    )
    declared = nulls_declared(table)
    assert {f.name: f.nullable for f in declared.schema} == {
        "fuel": True,
        "op": False,
        "x": True,
        "y": False,
    }
    assert nulls_declared(declared) is declared  # nothing left to declare
    pq.write_table(table, tmp_path / "a.parquet")
    pq.write_table(declared, tmp_path / "b.parquet")
    a, b = pq.read_table(tmp_path / "a.parquet"), pq.read_table(tmp_path / "b.parquet")
    assert a.column_names == b.column_names
    for name in a.column_names:
        assert a.column(name).type == b.column(name).type
        assert a.column(name).to_pylist() == b.column(name).to_pylist()
