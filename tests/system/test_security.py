"""Security: servers bind 127.0.0.1 unless configured; ``cyclebench sql`` opens the
warehouse read-only and can neither write nor read or attach files elsewhere; names from the
landing folder never become paths outside it; symlinks out of it are refused."""

import os
import subprocess
import sys
from pathlib import Path

import duckdb
import polars as pl
import pytest
from upath import UPath

from assets.storage import landing as bench_landing
from assets.storage import views as warehouse_views
from assets.storage.files import write_parquet_atomic
from cyclebench import cli
from pipelines.bench import contract as bc
from pipelines.core.errors import BenchDataError

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture()
def warehouse(tmp_path: Path) -> Path:
    wh = tmp_path / "wh"
    write_parquet_atomic(
        pl.DataFrame({"x": [1.0, 2.0, 3.0]}).to_arrow(), UPath(str(wh / "plain" / "data.parquet"))
    )
    warehouse_views.rebuild_views(wh, sql_dir=tmp_path / "no-questions")
    (tmp_path / "secret.csv").write_text("a\n42\n")
    return wh


def sql(warehouse: Path, query: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("CYCLEBENCH_")}
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "cyclebench.cli",
            "sql",
            query,
            "--warehouse",
            str(warehouse),
            "--format",
            "csv",
        ],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_ui_binds_localhost_unless_configured(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    launched: list[list[str]] = []
    monkeypatch.setattr(os, "execvpe", lambda f, argv, env: launched.append(argv))
    monkeypatch.setenv("DAGSTER_HOME", str(tmp_path / "home"))
    for argv, host in (
        (["ui", "--warehouse", str(tmp_path)], "127.0.0.1"),
        (["ui", "--warehouse", str(tmp_path), "--host", "0.0.0.0", "--allow-remote"], "0.0.0.0"),
    ):
        launched.clear()
        assert cli.main(argv) == 0
        (cmd,) = launched
        assert cmd[cmd.index("-h") + 1] == host
    assert cli.build_parser().parse_args(["ui"]).host == "127.0.0.1"
    # another address without --allow-remote: refused before anything starts
    launched.clear()
    assert cli.main(["ui", "--warehouse", str(tmp_path), "--host", "0.0.0.0"]) == 2
    assert launched == []


def test_cli_sql_reads_but_cannot_write_attach_or_read_elsewhere(warehouse: Path) -> None:
    ok = sql(warehouse, "SELECT sum(x) AS s FROM plain")
    assert ok.returncode == 0 and ok.stdout.split() == ["s", "6.0"], ok.stderr
    outside = warehouse.parent
    refused = (
        "CREATE TABLE t AS SELECT 1",
        "DROP VIEW plain",
        "INSERT INTO plain VALUES (4.0)",
        f"COPY (SELECT 1) TO '{outside / 'out.csv'}'",
        f"EXPORT DATABASE '{outside / 'dump'}'",
        f"ATTACH '{outside / 'other.duckdb'}' AS o",
        "SET enable_external_access = true",
        "INSTALL httpfs",
        f"SELECT * FROM read_csv('{outside / 'secret.csv'}')",
        f"SELECT * FROM read_csv('{warehouse / '..' / 'secret.csv'}')",
        "SELECT * FROM read_text('/etc/passwd')",
        "SELECT 1; DROP VIEW plain",
    )
    # through the command once, then through the same functions it calls (no process per query)
    result = sql(warehouse, refused[3])
    assert result.returncode != 0 and "refused" in result.stderr
    con = warehouse_views.connect_read_only(warehouse)
    try:
        for statement in refused:
            with pytest.raises(duckdb.Error):
                warehouse_views.query_frame(con, statement)
    finally:
        con.close()
    assert not (outside / "out.csv").exists() and not (outside / "dump").exists()
    assert not (outside / "other.duckdb").exists()
    assert sql(warehouse, "SELECT count(*) AS n FROM plain").stdout.split() == ["n", "3"]


@pytest.mark.parametrize(
    "key",
    [
        "../etc/passwd",
        "camp/../../x",
        "camp/a/b",
        "/abs/m",
        "camp/..",
        "camp/m x",
        "..%2f/m",
        "camp/p1\\..\\x",
        "camp/",
    ],
)
def test_partition_keys_never_become_paths_outside(tmp_path: Path, key: str) -> None:
    landing, wh = tmp_path / "landing", tmp_path / "wh"
    (wh / "raw_captures").mkdir(parents=True)
    with pytest.raises((BenchDataError, ValueError)):
        bench_landing.measurement_dir(landing, key)
    assert bench_landing.purge_measurement(str(wh), key) == []


def test_landing_names_and_symlinks_out_are_refused(tmp_path: Path) -> None:
    landing = tmp_path / "landing"
    outside = tmp_path / "outside"
    (outside / "campaign").mkdir(parents=True)
    (outside / "campaign" / "campaign.toml").write_text("[engine]\n")
    (landing / "good").mkdir(parents=True)
    (landing / "good" / "campaign.toml").write_text("[engine]\n")
    for name in ("m1", "bad name", "a..b"):
        mdir = landing / "good" / name
        mdir.mkdir()
        (mdir / "measurement.toml").write_text("op = 'p1'\n")
        (mdir / "pressure.csv").write_text("x\n")
    (landing / "linked").symlink_to(outside / "campaign", target_is_directory=True)
    (outside / "campaign" / "m2").mkdir()
    (outside / "campaign" / "m2" / "measurement.toml").write_text("op = 'p1'\n")
    (outside / "campaign" / "m2" / "pressure.csv").write_text("x\n")
    keys, refused = bench_landing.landing_keys(landing)
    assert keys == ["good/m1", "linked/m2"]
    assert sorted(label for label, _ in refused) == ["good/a..b", "good/bad name"]
    # the symlinked campaign is registered by name but refused on reading, before any file
    with pytest.raises(BenchDataError) as err:
        bench_landing.load_measurement(landing, "linked/m2")
    assert err.value.rule == "symlink-escape"
    with pytest.raises(BenchDataError) as err:
        bc.check_inside(landing / "linked" / "m2" / "pressure.csv", landing)
    assert err.value.rule == "symlink-escape"
    frame = bench_landing.landing_refusals(landing)
    assert frame["rule"].to_list() == ["invalid-name", "invalid-name"]
    assert frame.equals(bench_landing.landing_refusals(landing)), "deterministic rows"
