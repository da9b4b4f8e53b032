"""The Dagster instance cyclebench writes: pooled SQLite event log (assets/instance.py)."""

import sqlite3
from pathlib import Path

import dagster as dg
import pytest

from assets import instance as cb_instance


@dg.asset(partitions_def=dg.StaticPartitionsDefinition([f"p{i}" for i in range(12)]))
def numbered(context: dg.AssetExecutionContext) -> dg.MaterializeResult:
    return dg.MaterializeResult(metadata={"partition": context.partition_key})


def test_instance_uses_the_pooled_event_log_and_keeps_dagsters_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("DAGSTER_HOME", "")  # restored after the test (ensure_dagster_home sets it)
    monkeypatch.delenv("DAGSTER_HOME")
    home = cb_instance.ensure_dagster_home(tmp_path / "wh")
    assert home == (tmp_path / "wh" / ".dagster").resolve()
    with dg.DagsterInstance.from_config(str(home)) as inst:
        storage = inst.event_log_storage
        assert isinstance(storage, cb_instance.PooledSqliteEventLogStorage)
        for key in numbered.partitions_def.get_partition_keys():
            assert dg.materialize([numbered], instance=inst, partition_key=key).success
        # one engine per recent database file, never more than the bound
        assert len(storage._engines) <= cb_instance.MAX_ENGINES
        with storage.index_connection() as conn:
            assert conn.exec_driver_sql("PRAGMA synchronous").scalar() == 1  # NORMAL
            assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        got = inst.fetch_materializations(numbered.key, limit=100).records
        assert sorted(r.partition_key for r in got) == sorted(
            numbered.partitions_def.get_partition_keys()
        )
    # the files are Dagster's own: the default storage reads what the pooled one wrote
    assert (home / "history" / "runs" / "index.db").exists()
    (home / "dagster.yaml").write_text("telemetry:\n  enabled: false\n")
    with dg.DagsterInstance.from_config(str(home)) as inst:
        assert type(inst.event_log_storage).__name__ == "SqliteEventLogStorage"
        got = inst.fetch_materializations(numbered.key, limit=100).records
        assert len(got) == 12
        assert {r.asset_materialization.metadata["partition"].value for r in got} == {
            f"p{i}" for i in range(12)
        }
    con = sqlite3.connect(home / "history" / "runs" / "index.db")
    assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


def test_an_old_cyclebench_yaml_is_updated_and_a_users_is_left_alone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("DAGSTER_HOME", "")  # restored after the test (ensure_dagster_home sets it)
    monkeypatch.delenv("DAGSTER_HOME")
    home = tmp_path / "wh" / ".dagster"
    home.mkdir(parents=True)
    (home / "dagster.yaml").write_text(
        "# written by cyclebench: old\ntelemetry:\n  enabled: false\n"
    )
    cb_instance.ensure_dagster_home(tmp_path / "wh")
    assert "PooledSqliteEventLogStorage" in (home / "dagster.yaml").read_text()
    mine = "# my own instance\ntelemetry:\n  enabled: false\n"
    (home / "dagster.yaml").write_text(mine)
    cb_instance.ensure_dagster_home(tmp_path / "wh")
    assert (home / "dagster.yaml").read_text() == mine
