"""Errors a person can act on: each ends in one line naming the file or setting and
the fix, exit status 2, and no traceback.

The full disk and the read-only warehouse are simulated in the `cyclebench` process itself: the
tests run as root here (permissions are not enforced) and there is no tiny file system to fill,
so a small wrapper (``FAULT`` below) replaces ``os.replace`` as ``assets.storage.files`` sees it
(the rename that puts every artefact in place) by one that raises ``OSError(ENOSPC)`` or
``OSError(EROFS)``, then calls ``cyclebench.cli.main``. The fault thus happens inside a Dagster
step, where a real one would.
"""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from campaigns import ProcessedCampaign
from pipeline_cli import cli

from assets.storage.views import rebuild_views

REPO = Path(__file__).resolve().parents[2]

FAULT = """
import errno, os, sys, types
import assets.storage.files as files

def fail(src, dst, *a, **k):
    raise OSError(getattr(errno, sys.argv[1]), os.strerror(getattr(errno, sys.argv[1])), str(dst))

proxy = types.ModuleType("os_with_fault")
proxy.__dict__.update(os.__dict__)
proxy.replace = fail
files.os = proxy
from cyclebench.cli import main
sys.exit(main(sys.argv[2:]))
"""


def one_line_error(result: subprocess.CompletedProcess[str], *needles: str) -> str:
    assert result.returncode == 2, result.stdout[-2000:] + result.stderr[-3000:]
    assert "Traceback" not in result.stderr, result.stderr[-3000:]
    lines = [line for line in result.stderr.splitlines() if line.startswith("cyclebench")]
    assert len(lines) == 1, result.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def test_run_refuses_a_landing_that_does_not_exist(tmp_path: Path) -> None:
    missing = tmp_path / "not-mounted"
    result = cli(
        "run", "--warehouse", str(tmp_path / "wh"), "--landing", str(missing), cwd=tmp_path
    )
    one_line_error(result, str(missing), "--landing")
    assert not (tmp_path / "wh").exists()


def test_ui_refuses_a_landing_that_does_not_exist(tmp_path: Path) -> None:
    missing = tmp_path / "not-mounted"
    result = cli("ui", "--warehouse", str(tmp_path / "wh"), "--landing", str(missing), cwd=tmp_path)
    one_line_error(result, str(missing), "--landing")
    assert not (tmp_path / "wh").exists()  # refused before the instance is made


def test_run_refuses_a_landing_variable_that_does_not_exist(tmp_path: Path) -> None:
    missing = tmp_path / "gone"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CYCLEBENCH_", "DAGSTER"))}
    result = subprocess.run(
        [sys.executable, "-m", "cyclebench.cli", "run", "--warehouse", str(tmp_path / "wh")],
        cwd=tmp_path,
        env={**env, "CYCLEBENCH_LANDING": str(missing)},
        capture_output=True,
        text=True,
        timeout=300,
    )
    one_line_error(result, "CYCLEBENCH_LANDING", str(missing))


def test_a_vehicle_toml_error_on_a_fresh_warehouse(tmp_path: Path) -> None:
    vehicle = tmp_path / "car.toml"
    vehicle.write_text("[vehicle]\nmass_kg = \n")
    result = cli(
        "run", "--warehouse", str(tmp_path / "wh"), "--vehicle", str(vehicle), cwd=tmp_path
    )
    one_line_error(result, str(vehicle), "--vehicle")


def test_sql_file_that_does_not_exist(tmp_path: Path) -> None:
    rebuild_views(tmp_path)
    result = cli("sql", "--warehouse", str(tmp_path), "--file", "sql/nope.sql", cwd=tmp_path)
    one_line_error(result, "--file sql/nope.sql")


def test_sql_csv_with_a_binary_column(tmp_path: Path) -> None:
    rebuild_views(tmp_path)
    (tmp_path / "blob.bin").write_bytes(b"\x00\x01binary")
    query = f"SELECT * FROM read_blob('{tmp_path / 'blob.bin'}')"
    result = cli("sql", "--warehouse", str(tmp_path), "--format", "csv", query, cwd=tmp_path)
    one_line_error(result, "--format csv", "content", "hex(content)")
    as_json = cli("sql", "--warehouse", str(tmp_path), "--format", "json", query, cwd=tmp_path)
    one_line_error(as_json, "--format json", "content")
    table = cli("sql", "--warehouse", str(tmp_path), query, cwd=tmp_path)
    assert table.returncode == 0, table.stderr
    hexed = f"SELECT hex(content) AS h FROM read_blob('{tmp_path / 'blob.bin'}')"
    as_csv = cli("sql", "--warehouse", str(tmp_path), "--format", "csv", hexed, cwd=tmp_path)
    assert as_csv.stdout.splitlines() == ["h", b"\x00\x01binary".hex().upper()]


def test_sql_stops_a_query_after_the_timeout(tmp_path: Path) -> None:
    rebuild_views(tmp_path)
    slow = "SELECT count(*) FROM range(100000000) a, range(100000) b WHERE a.range + b.range < 0"
    result = cli("sql", "--warehouse", str(tmp_path), "--timeout", "1", slow, cwd=tmp_path)
    one_line_error(result, "--timeout", "1 s")
    assert "--timeout" in cli("sql", "--help", cwd=tmp_path).stdout


@pytest.mark.parametrize(
    ("fault", "needle"), [("ENOSPC", "no space left"), ("EROFS", "cannot write")]
)
def test_a_full_disk_or_a_read_only_warehouse(tmp_path: Path, fault: str, needle: str) -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CYCLEBENCH_", "DAGSTER"))}
    wh = tmp_path / "wh"
    result = subprocess.run(
        [sys.executable, "-c", FAULT, fault, "run", "--warehouse", str(wh)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    line = one_line_error(result, needle, str(wh))
    assert "--warehouse" in line


def small_warehouse(wh: Path) -> None:
    import polars as pl

    (wh / "fuel_properties").mkdir(parents=True)
    pl.DataFrame({"fuel": ["diesel", "lpg"]}).write_parquet(wh / "fuel_properties" / "data.parquet")
    rebuild_views(wh)


def test_a_moved_warehouse_stays_queryable(tmp_path: Path) -> None:
    small_warehouse(tmp_path / "wh")
    moved = tmp_path / "restored" / "wh"
    moved.parent.mkdir()
    (tmp_path / "wh").rename(moved)  # a backup restored elsewhere
    result = cli(
        "sql",
        "--warehouse",
        str(moved),
        "--format",
        "csv",
        "SELECT count(*) AS n FROM fuel_properties",
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == ["n", "2"]
    import duckdb

    with duckdb.connect(str(moved / "warehouse.duckdb"), read_only=True) as con:  # rebuilt in place
        assert con.execute("SELECT count(*) FROM fuel_properties").fetchall() == [(2,)]


def test_a_moved_read_only_copy_is_queried_from_memory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from assets.storage import views

    small_warehouse(tmp_path / "wh")
    copy = tmp_path / "copy"
    shutil.copytree(tmp_path / "wh", copy)
    db_bytes = (copy / "warehouse.duckdb").read_bytes()

    def read_only(_root: object) -> None:
        raise PermissionError(errno.EROFS, "Read-only file system", str(copy / "warehouse.duckdb"))

    monkeypatch.setattr(views, "rebuild_views", read_only)
    con = views.connect_read_only(copy)
    try:
        assert views.query_frame(con, "SELECT count(*) AS n FROM fuel_properties")[
            "n"
        ].to_list() == [2]
    finally:
        con.close()
    assert (copy / "warehouse.duckdb").read_bytes() == db_bytes


def test_help_describes_the_new_command_and_options(tmp_path: Path) -> None:
    run_help = " ".join(cli("run", "--help", cwd=tmp_path).stdout.split())
    assert "--prune" in run_help and "drive-cycle half" in run_help
    purge_help = " ".join(cli("purge", "--help", cwd=tmp_path).stdout.split())
    assert "--campaign" in purge_help and "landing folder is not touched" in purge_help


def test_a_prune_over_an_empty_landing_is_refused_and_removes_nothing(
    processed_campaign_copy: ProcessedCampaign, tmp_path: Path
) -> None:
    from assets.storage.landing import warehouse_keys

    wh = processed_campaign_copy.wh
    before = warehouse_keys(str(wh))
    assert before
    empty = tmp_path / "unmounted-share"
    empty.mkdir()
    result = cli("run", "--warehouse", str(wh), "--landing", str(empty), "--prune", cwd=tmp_path)
    one_line_error(result, "--prune", str(empty), "no complete measurement", "--force-prune")
    assert warehouse_keys(str(wh)) == before
    assert not (wh / "removals.jsonl").exists()
    alone = cli(
        "run", "--warehouse", str(wh), "--landing", str(empty), "--force-prune", cwd=tmp_path
    )
    one_line_error(alone, "--force-prune only goes with --prune")
