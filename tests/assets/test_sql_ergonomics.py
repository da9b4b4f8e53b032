"""The query-ergonomics views: ``change_vs_df100_wide``, ``measurements`` and
``fuel_blends`` on small hand-made artefacts, checked against values computed by hand (as in
tests/assets/test_sql_queries.py); the view comments that explain the fuel labels; and the view
file written for other tools: ``warehouse.duckdb`` in a storage version the DuckDB 1.x command
line opens, ``views.sql`` runnable by it (the ``duckdb-cli`` 1.x release from PyPI, installed
into a venv of its own for the session; skipped with the reason when it cannot be had)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import duckdb
import polars as pl
import pytest
from upath import UPath

from assets.storage import views
from assets.storage.files import write_parquet_atomic

REPO = Path(__file__).resolve().parents[2]
SQL_DIR = REPO / "sql"
FUELS = ["DF100", "DF80"]
LHV_DIESEL, LHV_LPG = 42.91, 45.99  # MJ/kg, the fuel_properties rows below


def _artefacts() -> dict[str, pl.DataFrame]:
    """Two OPs x two fuels plus one motored recording; numbers chosen for hand computation."""
    keys = [(op, f) for op in ("p1", "p2") for f in FUELS]
    base = {
        "campaign": ["c1"] * 5,
        "measurement": [f"{op}_{f}" for op, f in keys] + ["motored_1"],
        "op": [op for op, _ in keys] + ["p1"],
        "fuel": pl.Series([f for _, f in keys] + [None], dtype=pl.String),
        "mode": ["fired"] * 4 + ["motored"],
    }
    zeros = [0.0] * 5
    emissions = pl.DataFrame(
        {
            **base,
            "nox_ppm": [400.0, 300.0, 800.0, 700.0, 0.0],
            "co_ppm": [100.0, 150.0, 200.0, 260.0, 0.0],
            "power_kw": [10.0, 10.0, 20.0, 20.0, 0.0],
            **{c: zeros for c in ("co2_pct", "o2_pct", "lambda_o2", "lambda_brettschneider")},
            **{c: zeros for c in ("nox_g_per_kwh", "co_g_per_kwh", "co2_g_per_kwh")},
        }
    ).filter(pl.col("mode") == "fired")
    metrics = (
        "imep_net_bar", "imep_gross_bar", "pmep_bar", "cov_imep_pct", "pmax_bar", "pmax_deg",
        "dpdphi_max_bar_per_deg", "soc_deg", "ca10_deg", "ca50_deg", "ca90_deg",
        "burn_duration_deg", "total_hr_j",
    )  # fmt: skip
    combustion = pl.DataFrame(
        {
            **base,
            **{c: [1.0] * 5 for c in metrics},
            "ca50_deg": [8.0, 10.5, 9.0, 11.0, 0.0],
            "speed_rpm": [1500.0] * 5,
            "torque_nm": [50.0] * 5,
        }
    )
    substitution = pl.DataFrame(
        {
            **base,
            "speed_rpm": [1500.0] * 5,
            "torque_nm": [50.0] * 5,
            "power_kw": [10.0] * 5,
            "diesel_energy_share": [1.0, 0.8, 1.0, 0.8, None],
            "sr_pct": [0.0, 19.5, 0.0, 20.5, None],
            "sr_nominal_pct": [0.0, 20.0, 0.0, 20.0, None],
        }
    ).filter(pl.col("mode") == "fired")
    fuel_properties = pl.DataFrame(
        {"fuel": ["diesel", "LPG"], "lhv_mj_per_kg": [LHV_DIESEL, LHV_LPG]}
    )
    return {
        "emissions": emissions,
        "combustion_metrics": combustion,
        "substitution_ratio": substitution,
        "fuel_properties": fuel_properties,
    }


@pytest.fixture(scope="module")
def warehouse(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A warehouse of those artefacts with the real sql/ questions, built as the pipeline does."""
    wh = tmp_path_factory.mktemp("ergonomics") / "wh"
    for name, frame in _artefacts().items():
        write_parquet_atomic(frame.to_arrow(), UPath(str(wh / name / "data.parquet")))
    report = views.rebuild_views(wh)
    for question in ("change_vs_df100", "change_vs_df100_wide", "measurements", "fuel_blends"):
        assert question in report["questions"], report["skipped"]
    return wh


@pytest.fixture()
def con(warehouse: Path) -> duckdb.DuckDBPyConnection:
    c = duckdb.connect(str(warehouse / views.DB_FILE), read_only=True)
    yield c
    c.close()


def _q(con: duckdb.DuckDBPyConnection, sql: str) -> pl.DataFrame:
    return con.sql(sql).pl()


def test_files_have_a_question_and_one_select() -> None:
    for stem in ("change_vs_df100_wide", "measurements", "fuel_blends"):
        text = (SQL_DIR / f"{stem}.sql").read_text()
        assert text.startswith("-- ") and len(text.splitlines()[0]) > 30, stem
        statements = duckdb.extract_statements(text)
        assert len(statements) == 1 and statements[0].type.name == "SELECT", stem


def test_change_vs_df100_wide(con: duckdb.DuckDBPyConnection) -> None:
    wide = _q(con, "SELECT * FROM change_vs_df100_wide")
    long = _q(con, "SELECT * FROM change_vs_df100")
    metrics = long["metric"].unique().to_list()
    assert wide.height == 4  # one row per OP and fuel
    assert wide.columns[:3] == ["campaign", "op", "fuel"]
    assert len(wide.columns) == 3 + 3 * len(metrics)
    assert wide.select("op", "fuel").rows() == [(o, f) for o in ("p1", "p2") for f in FUELS]
    p1 = wide.filter((pl.col("op") == "p1") & (pl.col("fuel") == "DF80")).row(0, named=True)
    assert p1["nox_ppm_value"] == 300.0
    assert p1["nox_ppm_change"] == -100.0  # 300 - 400 ppm
    assert p1["nox_ppm_change_pct"] == pytest.approx(-25.0)
    assert p1["ca50_deg_change"] == pytest.approx(2.5)  # 10.5 - 8.0 deg
    p2 = wide.filter((pl.col("op") == "p2") & (pl.col("fuel") == "DF80")).row(0, named=True)
    assert p2["co_ppm_change_pct"] == pytest.approx(30.0)  # 260 against 200
    # the same numbers as the long form, for every metric
    for row in long.iter_rows(named=True):
        w = wide.filter((pl.col("op") == row["op"]) & (pl.col("fuel") == row["fuel"]))
        assert w[f"{row['metric']}_change"].item() == pytest.approx(row["change_abs"])


def test_measurements_one_row_each_with_sr_and_exhaust(con: duckdb.DuckDBPyConnection) -> None:
    m = _q(con, "SELECT * FROM measurements")
    assert m.height == 5 and m["measurement"].n_unique() == 5
    assert m.columns.count("op") == 1 and m.columns.count("speed_rpm") == 1
    row = m.filter(pl.col("measurement") == "p2_DF80").row(0, named=True)
    assert (row["sr_pct"], row["nox_ppm"], row["ca50_deg"]) == (20.5, 700.0, 11.0)
    motored = m.filter(pl.col("mode") == "motored").row(0, named=True)
    assert motored["fuel"] is None and motored["sr_pct"] is None and motored["nox_ppm"] is None


def test_fuel_blends_join_fuel_properties(con: duckdb.DuckDBPyConnection) -> None:
    blends = _q(con, "SELECT * FROM fuel_blends")
    assert blends.select("fuel", "component").rows() == [
        ("DF100", "diesel"), ("DF100", "LPG"), ("DF80", "diesel"), ("DF80", "LPG"),
    ]  # fmt: skip
    df80 = blends.filter(pl.col("fuel") == "DF80")
    kg_d, kg_g = 80.0 / LHV_DIESEL, 20.0 / LHV_LPG  # kg per 100 MJ
    lpg = df80.filter(pl.col("component") == "LPG").row(0, named=True)
    assert lpg["energy_share_pct"] == pytest.approx(20.0)
    assert lpg["sr_nominal_pct"] == pytest.approx(20.0)
    assert lpg["mass_share_pct"] == pytest.approx(100.0 * kg_g / (kg_d + kg_g))
    assert lpg["blend_lhv_mj_per_kg"] == pytest.approx(100.0 / (kg_d + kg_g))
    assert df80["mass_share_pct"].sum() == pytest.approx(100.0)  # mass conserved
    joined = _q(
        con,
        "SELECT b.fuel, p.lhv_mj_per_kg FROM fuel_blends b JOIN fuel_properties p "
        "ON p.fuel = b.component WHERE b.fuel = 'DF80' ORDER BY p.lhv_mj_per_kg",
    )
    assert joined["lhv_mj_per_kg"].to_list() == [LHV_DIESEL, LHV_LPG]


def test_view_comments_explain_the_fuel_labels(con: duckdb.DuckDBPyConnection) -> None:
    comments = dict(
        con.execute("SELECT view_name, comment FROM duckdb_views() WHERE NOT internal").fetchall()
    )
    for name in ("emissions", "measurements", "change_vs_df100_wide", "fuel_blends"):
        assert "DF80 = 80 % diesel energy" in comments[name], name
        assert "SR = substitution ratio" in comments[name], name
    assert comments["measurements"].startswith("Every measurement in one row")
    assert "fuel_blends" in comments["fuel_properties"]
    assert views.FUEL_LABELS not in comments["fuel_properties"]  # its fuels are components


def _duckdb_1x_cli(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The DuckDB command line of the 1.x line from the PyPI mirror, in a venv of its own."""
    uv = REPO / ".bootstrap" / "bin" / "uv"
    uv_cmd = str(uv) if uv.exists() else shutil.which("uv")
    if uv_cmd is None:
        pytest.skip("uv not found: cannot install the duckdb-cli 1.x release")
    venv = tmp_path_factory.mktemp("duckdb-cli-1x")
    env = {**os.environ, "VIRTUAL_ENV": str(venv), "UV_PYTHON_DOWNLOADS": "never"}
    made = subprocess.run(
        [uv_cmd, "venv", "-q", str(venv)], capture_output=True, text=True, timeout=120, env=env
    )
    installed = made.returncode == 0 and (
        subprocess.run(
            [uv_cmd, "pip", "install", "-q", "duckdb-cli>=1.0,<2"],
            capture_output=True,
            text=True,
            timeout=300,
            env=env,
        ).returncode
        == 0
    )
    exe = venv / "bin" / "duckdb"
    if not installed or not exe.exists():
        pytest.skip("the duckdb-cli 1.x release could not be installed from the package index")
    return exe


def test_duckdb_1x_cli_opens_the_warehouse_and_runs_views_sql(
    warehouse: Path, tmp_path_factory: pytest.TempPathFactory
) -> None:
    exe = _duckdb_1x_cli(tmp_path_factory)
    version = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=60)
    assert version.stdout.startswith("v1."), version.stdout
    query = (
        "SELECT count(*) FROM measurements; SELECT nox_ppm_change FROM change_vs_df100_wide "
        "WHERE op = 'p1' AND fuel = 'DF80';"
    )
    opened = subprocess.run(
        [exe, "-readonly", "-csv", "-noheader", str(warehouse / views.DB_FILE), "-c", query],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert opened.returncode == 0, opened.stderr
    assert opened.stdout.split() == ["5", "-100.0"]
    script = (warehouse / views.VIEWS_SQL).read_text()
    assert script.startswith("-- ") and "COMMENT ON VIEW measurements" in script
    fresh = subprocess.run(
        [exe, "-csv", "-noheader", "-c", f".read {warehouse / views.VIEWS_SQL}", "-c",
         "SELECT count(*) FROM duckdb_views() WHERE NOT internal AND comment IS NOT NULL"],
        capture_output=True,
        text=True,
        timeout=120,
    )  # fmt: skip
    assert fresh.returncode == 0, fresh.stderr
    with duckdb.connect(str(warehouse / views.DB_FILE), read_only=True) as con:
        n_views = con.execute("SELECT count(*) FROM duckdb_views() WHERE NOT internal").fetchone()
    assert n_views is not None and fresh.stdout.split() == [str(n_views[0])]
