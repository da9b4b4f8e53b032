"""The warehouse IO manager and the DuckDB view file, exercised through real Dagster runs."""

import hashlib
from pathlib import Path

import dagster as dg
import duckdb
import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from upath import UPath

from assets.io_manager import ParquetWarehouseIOManager
from assets.storage import views as warehouse_views
from assets.storage.files import partition_folder

PARTS = dg.DynamicPartitionsDefinition(name="measurement")


@dg.asset(io_manager_key="warehouse_io")
def plain() -> pl.DataFrame:
    return pl.DataFrame({"x": [1.0, 2.0, 3.0], "name": ["a", "b", "c"]})


@dg.asset(io_manager_key="warehouse_io")
def doubled(plain: pl.DataFrame) -> pl.DataFrame:
    return plain.with_columns(x=pl.col("x") * 2)


@dg.asset(
    io_manager_key="warehouse_io",
    partitions_def=PARTS,
    backfill_policy=dg.BackfillPolicy.single_run(),
)
def per_measurement(context: dg.AssetExecutionContext) -> dict[str, pl.DataFrame]:
    out = {}
    for key in context.partition_keys:
        campaign, measurement = key.split("/")
        out[key] = pl.DataFrame(
            {
                "campaign": [campaign],
                "measurement": [measurement],
                "value": [float(len(measurement))],
            }
        )
    return out


@dg.asset(io_manager_key="warehouse_io", partitions_def=PARTS)
def per_measurement_copy(per_measurement: pl.DataFrame) -> pl.DataFrame:
    return per_measurement


def _run(tmp_path: Path, selection, instance, **kw) -> dg.ExecuteInProcessResult:
    return dg.materialize(
        [plain, doubled, per_measurement, per_measurement_copy],
        selection=selection,
        instance=instance,
        resources={"warehouse_io": ParquetWarehouseIOManager(base_path=UPath(tmp_path))},
        **kw,
    )


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_unpartitioned_layout_roundtrip_and_idempotent_bytes(tmp_path: Path) -> None:
    inst = dg.DagsterInstance.ephemeral()
    assert _run(tmp_path, ["plain", "doubled"], inst).success
    f = tmp_path / "doubled" / "data.parquet"
    assert pl.read_parquet(f)["x"].to_list() == [2.0, 4.0, 6.0]
    meta = pq.ParquetFile(f).metadata
    assert meta.row_group(0).column(0).compression == "ZSTD"
    assert meta.row_group(0).column(0).statistics.has_min_max
    first = sha(f)
    assert _run(tmp_path, ["plain", "doubled"], inst).success
    assert sha(f) == first, "same inputs must give the same bytes"
    assert not list(tmp_path.rglob("*.tmp")), "no temporary file left behind"


def test_partition_range_run_writes_hive_folders_and_views(tmp_path: Path) -> None:
    inst = dg.DagsterInstance.ephemeral()
    keys = ["camp-a/p1_DF100", "camp-a/p1_DF90", "camp.b/motored_1315"]
    inst.add_dynamic_partitions("measurement", keys)
    res = _run(
        tmp_path,
        ["per_measurement"],
        inst,
        tags={
            "dagster/asset_partition_range_start": keys[0],
            "dagster/asset_partition_range_end": keys[-1],
        },
    )
    assert res.success
    for key in keys:
        assert (tmp_path / "per_measurement" / partition_folder(key) / "data.parquet").is_file()
    assert partition_folder("camp-a/p1_DF90") == "campaign=camp-a/measurement=p1_DF90"
    # a single-partition downstream run loads exactly its partition
    assert _run(tmp_path, ["per_measurement_copy"], inst, partition_key=keys[2]).success
    con = warehouse_views.connect_read_only(tmp_path)
    rows = con.execute(
        "SELECT campaign, measurement, value FROM per_measurement ORDER BY 1, 2"
    ).fetchall()
    assert rows == [
        ("camp-a", "p1_DF100", 8.0),
        ("camp-a", "p1_DF90", 7.0),
        ("camp.b", "motored_1315", 12.0),
    ]
    assert con.execute("SELECT count(*) FROM per_measurement_copy").fetchall() == [(1,)]


def test_views_include_question_files_and_skip_unready(tmp_path: Path) -> None:
    sql_dir = tmp_path / "sql"
    sql_dir.mkdir()
    (sql_dir / "total_x.sql").write_text("-- sum of x\nSELECT sum(x) AS total FROM plain;\n")
    (sql_dir / "needs_missing.sql").write_text("SELECT * FROM not_there")
    # a question reading another that sorts after it: built once the other is
    (sql_dir / "a_twice.sql").write_text("-- twice the total\nSELECT 2 * total AS t FROM total_x")
    wh = tmp_path / "wh"
    inst = dg.DagsterInstance.ephemeral()
    assert _run(wh, ["plain"], inst).success
    report = warehouse_views.rebuild_views(wh, sql_dir=sql_dir)
    assert report["artefacts"] == ["plain"]
    assert report["questions"] == ["total_x", "a_twice"]
    assert report["skipped"] and report["skipped"][0].startswith("needs_missing.sql")
    with duckdb.connect(str(wh / "warehouse.duckdb"), read_only=True) as con:
        assert con.execute("SELECT total FROM total_x").fetchall() == [(6.0,)]
        assert con.execute("SELECT t FROM a_twice").fetchall() == [(12.0,)]
        tables = con.execute("SELECT count(*) FROM duckdb_tables()").fetchone()
        assert tables == (0,), "the DuckDB file holds views only"


def test_views_deferred_makes_the_new_views_once_at_the_end(tmp_path: Path, monkeypatch) -> None:
    """Within views_deferred the IO manager's ensure_view rebuilds nothing; at the block's end
    the view file is rebuilt once and holds every artefact written in it, also when the block
    is left by an exception."""
    calls: list[object] = []
    rebuild = warehouse_views.rebuild_views
    monkeypatch.setattr(
        warehouse_views, "rebuild_views", lambda root, *a, **k: calls.append(root) or rebuild(root)
    )
    inst = dg.DagsterInstance.ephemeral()
    with warehouse_views.views_deferred():
        assert _run(tmp_path, ["plain", "doubled"], inst).success
        assert calls == [] and not (tmp_path / "warehouse.duckdb").exists()
    assert len(calls) == 1
    with duckdb.connect(str(tmp_path / "warehouse.duckdb"), read_only=True) as con:
        assert con.execute("SELECT sum(x) FROM doubled").fetchall() == [(12.0,)]
    other = tmp_path / "other"
    with pytest.raises(RuntimeError), warehouse_views.views_deferred():
        assert _run(other, ["plain"], inst).success
        raise RuntimeError("a failure after the write")
    assert len(calls) == 2
    assert "plain" in warehouse_views.existing_views(other / "warehouse.duckdb")
    # outside the block, ensure_view rebuilds at once, as before
    assert _run(tmp_path / "third", ["plain"], inst).success
    assert len(calls) == 3


def test_read_only_connection_cannot_write_or_read_elsewhere(tmp_path: Path) -> None:
    inst = dg.DagsterInstance.ephemeral()
    assert _run(tmp_path, ["plain"], inst).success
    con = warehouse_views.connect_read_only(tmp_path)
    assert con.execute("SELECT count(*) FROM plain").fetchall() == [(3,)]
    assert warehouse_views.read_only_query(con, "SELECT sum(x) FROM plain").fetchall() == [(6.0,)]
    for statement in (
        "CREATE TABLE t AS SELECT 1",
        f"COPY (SELECT 1) TO '{tmp_path / 'out.csv'}'",
        "SELECT * FROM read_csv('/etc/passwd')",
        f"ATTACH '{tmp_path / 'other.duckdb'}' AS o",
        "SET enable_external_access = true",
        "SELECT 1; SELECT 2",
    ):
        with pytest.raises(duckdb.Error):
            warehouse_views.read_only_query(con, statement)
    assert not (tmp_path / "out.csv").exists()
    assert not (tmp_path / "other.duckdb").exists()


def test_missing_warehouse_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="cyclebench demo"):
        warehouse_views.connect_read_only(tmp_path / "nowhere")


def test_files_are_readable_by_others_as_the_umask_allows(tmp_path: Path) -> None:
    import os

    umask = os.umask(0)
    os.umask(umask)
    inst = dg.DagsterInstance.ephemeral()
    assert _run(tmp_path, ["plain"], inst).success
    mode = (tmp_path / "plain" / "data.parquet").stat().st_mode & 0o777
    assert mode == 0o666 & ~umask


def _identity_table(n: int, value: float) -> pa.Table:
    import numpy as np

    from assets.per_measurement import constant_column

    return pa.table(
        {
            "campaign": constant_column("c1", n),
            "measurement": constant_column("m1", n),
            "fuel": constant_column(None, n),
            "sample": pa.array(np.arange(n, dtype=np.int32)),
            "pressure_bar": pa.array(np.full(n, value, dtype=np.float32)),
        }
    )


def test_hand_over_serves_what_was_written_and_nothing_stale(tmp_path: Path) -> None:
    import os

    from assets.storage import files
    from assets.storage.handover import HAND_OVER

    HAND_OVER.clear()
    wh, key = str(tmp_path), "c1/m1"
    files.write_partition(wh, "raw_captures", key, _identity_table(1000, 1.5))
    hits = HAND_OVER.hits
    cached = files.read_partition(wh, "raw_captures", key)
    assert HAND_OVER.hits == hits + 1
    HAND_OVER.clear()
    from_file = files.read_partition(wh, "raw_captures", key)
    # the same frame, types included, from memory and from the Parquet file
    assert cached is not None and from_file is not None
    assert cached.schema == from_file.schema and cached.equals(from_file)
    # a file replaced by somebody else (another process) is read from disk, not from memory
    files.write_partition(wh, "raw_captures", key, _identity_table(1000, 1.5))
    path = Path(files.partition_path(wh, "raw_captures", key).path)
    other = tmp_path / "other.parquet"
    files.write_parquet_atomic(_identity_table(1000, 7.0), UPath(other))
    os.replace(other, path)
    again = files.read_partition(wh, "raw_captures", key)
    assert again is not None and again["pressure_bar"][0] == pytest.approx(7.0)
    # and a removed file is gone, not served from memory
    files.write_partition(wh, "raw_captures", key, _identity_table(1000, 1.5))
    path.unlink()
    assert files.read_partition(wh, "raw_captures", key) is None


def test_hand_over_is_bounded_least_recently_used_first_out(tmp_path: Path) -> None:
    from assets.storage.files import write_parquet_atomic
    from assets.storage.handover import HandOverCache, table_bytes

    tables = [_identity_table(10_000, float(i)) for i in range(4)]
    size = table_bytes(tables[0])
    # campaign and measurement share one index buffer: counted once (4 buffers of 4 bytes a
    # row: shared indices, the null fuel's indices, sample, pressure; pyarrow backs a null
    # array's validity and values with one zeroed buffer)
    assert size == pytest.approx(10_000 * 4 * 4, rel=0.01)
    cache = HandOverCache(max_bytes=int(2.5 * size))
    paths = [tmp_path / f"t{i}.parquet" for i in range(4)]
    for path, table in zip(paths[:2], tables[:2], strict=True):
        write_parquet_atomic(table, UPath(path))
        cache.put(path, table)
    assert cache.get(paths[0]) is tables[0]  # t0 now the most recently used
    write_parquet_atomic(tables[2], UPath(paths[2]))
    cache.put(paths[2], tables[2])  # over the bound: t1 goes
    assert cache.get(paths[1]) is None
    assert cache.get(paths[0]) is tables[0] and cache.get(paths[2]) is tables[2]
    huge = HandOverCache(max_bytes=size // 2)
    write_parquet_atomic(tables[3], UPath(paths[3]))
    huge.put(paths[3], tables[3])  # larger than the whole cache: not kept
    assert huge.get(paths[3]) is None


def test_a_file_that_holds_the_table_already_is_kept(tmp_path: Path) -> None:
    from assets.storage.files import DIGEST_KEY, table_digest, write_parquet_atomic

    path = tmp_path / "raw_captures" / "data.parquet"
    keep = {"keep_unchanged": True}
    assert write_parquet_atomic(_identity_table(1000, 2.0), UPath(path), **keep) is True
    before = path.stat()
    # the same table built again: the file is not written (same inode, same time, same bytes)
    assert write_parquet_atomic(_identity_table(1000, 2.0), UPath(path), **keep) is False
    after = path.stat()
    assert (after.st_ino, after.st_mtime_ns) == (before.st_ino, before.st_mtime_ns)
    # the file's digest is its own table's: read back, it hashes to what the footer says
    stored = pq.read_metadata(path).metadata[DIGEST_KEY].decode()
    assert stored == table_digest(_identity_table(1000, 2.0))
    # one value changed, one row more, another column order: written
    for changed in (
        _identity_table(1000, 2.5),
        _identity_table(1001, 2.0),
        _identity_table(1000, 2.0).select(["pressure_bar", "sample", "campaign"]),
    ):
        assert write_parquet_atomic(changed, UPath(path), **keep) is True
        assert pl.read_parquet(path).equals(pl.from_arrow(changed))
    # a file without a digest (written before digests, or by another writer) is written again
    pq.write_table(_identity_table(1000, 2.0), path)
    assert write_parquet_atomic(_identity_table(1000, 2.0), UPath(path), **keep) is True
    assert pq.read_metadata(path).metadata[DIGEST_KEY].decode() == stored
    # without keep_unchanged (an unpartitioned artefact): written whatever it held
    assert write_parquet_atomic(_identity_table(1000, 2.0), UPath(path)) is True
    assert path.stat().st_ino != before.st_ino
