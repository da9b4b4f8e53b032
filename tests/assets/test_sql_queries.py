"""The cross-fuel SQL files (sql/*.sql) run against small hand-made warehouse views.

Each test registers tiny tables under the artefact names in an in-memory DuckDB, creates each
question's view as the warehouse does (``CREATE VIEW <stem> AS <file>``) and checks the answer
against values computed by hand. The files are also checked for the house form: a leading ``--``
line saying what they answer and a single read-only SELECT statement.
"""

from __future__ import annotations

from pathlib import Path

import duckdb
import polars as pl
import pytest

from assets.storage.views import QUESTION_MACROS

SQL_DIR = Path(__file__).resolve().parents[2] / "sql"
QUESTIONS = (  # a question another reads first
    "metrics_by_op_and_fuel", "change_vs_df100", "change_vs_campaign", "substitution_ratio_table", "cycle_weighted_by_fuel",
    "sr_measured_vs_nominal", "emissions_by_op_and_fuel", "lambda_agreement",
    "cycle_results_by_fuel",
)  # fmt: skip
FILES = [SQL_DIR / f"{q}.sql" for q in QUESTIONS]  # the cross-fuel questions tested here
FUELS = ["DF100", "DF90", "DF80", "DF70"]


def _emissions() -> pl.DataFrame:
    rows = []
    for op, base_nox in (("p1", 300.0), ("p10", 900.0), ("p2", 500.0)):
        for k, fuel in enumerate(FUELS):
            rows.append(
                {
                    "campaign": "c1",
                    "measurement": f"{op}_{fuel}",
                    "op": op,
                    "fuel": fuel,
                    "nox_ppm": base_nox - 20.0 * k,
                    "co_ppm": 100.0 + 50.0 * k,
                    "co2_pct": 5.0,
                    "o2_pct": 13.0,
                    "nox_ppm_std": 4.0,
                    "co_ppm_std": 2.0,
                    "co2_pct_std": 0.02,
                    "o2_pct_std": 0.05,
                    "lambda_o2": 21.0 / 8.0,
                    "lambda_brettschneider": 2.5 + 0.01 * k,
                    "lambda_o2_balance": 2.52,
                    "lambda_flow": float("nan") if op == "p2" else 2.5,
                    "lambda_spread_pct": 1.0 + k + (5.0 if op == "p10" else 0.0),
                    "nox_g_per_kwh": 10.0 - k,
                    "co_g_per_kwh": 1.0 + k,
                    "co2_g_per_kwh": 800.0,
                }
            )
    # a repeat of p1 DF80 with NOx 10 ppm higher: the average is 270 + 5 ppm
    rep = dict(
        rows[2], measurement="p1_DF80_repeat", nox_ppm=rows[2]["nox_ppm"] + 10.0, nox_ppm_std=6.0
    )
    rows.append(rep)
    rows.append(dict(rows[0], measurement="motored_p1", fuel=None))
    return pl.DataFrame(rows)


def _combustion_metrics() -> pl.DataFrame:
    cols = [
        "imep_net_bar", "imep_gross_bar", "pmep_bar", "cov_imep_pct", "pmax_bar", "pmax_deg",
        "dpdphi_max_bar_per_deg", "soc_deg", "ca10_deg", "ca50_deg", "ca90_deg",
        "burn_duration_deg", "total_hr_j",
    ]  # fmt: skip
    rows = []
    for op in ("p1", "p2", "p10"):
        for k, fuel in enumerate(FUELS):
            row = {"campaign": "c1", "measurement": f"{op}_{fuel}", "op": op, "fuel": fuel}
            row.update({c: 10.0 for c in cols})
            row["pmax_bar"] = 60.0 - 2.0 * k
            row["ca50_deg"] = 8.0 + k
            row["soc_deg"] = 0.0  # a zero reference: change_pct must be NULL, not inf
            rows.append(row)
    return pl.DataFrame(rows)


def _substitution_ratio() -> pl.DataFrame:
    rows = []
    for op, dev in (("p1", 0.4), ("p2", -1.2)):
        for k, fuel in enumerate(FUELS):
            nominal = 10.0 * k
            rows.append(
                {
                    "campaign": "c1",
                    "measurement": f"{op}_{fuel}",
                    "op": op,
                    "fuel": fuel,
                    "diesel_g_per_s": 0.5 - 0.05 * k,
                    "gas_g_per_s": 0.05 * k,
                    "sr_pct": nominal + (dev if k else 0.0),
                    "sr_nominal_pct": nominal,
                    "bsfc_g_per_kwh": 250.0 + k,
                    "brake_efficiency_pct": 33.0 - 0.5 * k,
                }
            )
    return pl.DataFrame(rows)


def _cycle_weighted() -> pl.DataFrame:
    return pl.DataFrame(
        {
            "campaign": ["c1"] * 4,
            "fuel": FUELS,
            "nox_g_per_kwh": [8.0, 7.0, 6.0, 4.0],
            "co_g_per_kwh": [1.0, 1.5, 2.0, 3.0],
            "co2_g_per_kwh": [800.0, 800.0, 808.0, 792.0],
            "cycle_share_covered_pct": [82.4, 82.4, 82.4, 60.0],
            "counted_seconds_covered_pct": [73.8, 73.8, 73.8, 50.0],
            "cycle_time_covered_pct": [38.9, 38.9, 38.9, 30.0],
            "positive_work_covered_pct": [53.4, 53.4, 53.4, 40.0],
            "weighting": ["time_share"] * 4,
        }
    )


def _cycle_results() -> pl.DataFrame:
    part = {
        f"{q}_{p}{u}": v
        for q, u, base in (
            ("nox", "g_per_km", 0.4),
            ("co", "g_per_km", 0.2),
            ("co2", "g_per_km", 150.0),
        )
        for p, v in (("covered_", base), ("uncovered_", base), ("", 2 * base))
    } | {
        f"{q}_{p}l_per_100km": v
        for q in ("diesel", "gas")
        for p, v in (("covered_", 2.0), ("uncovered_", 1.0), ("", 3.0))
    }
    rows = []
    for k, fuel in enumerate(FUELS):
        row = {"campaign": "c1", "fuel": fuel, "cycle_distance_km": 23.27, **part}
        row["nox_g_per_km"] = 0.8 - 0.1 * k  # DF70: 0.5, -37.5 % vs DF100
        row |= {
            "ops_measured": "p1,p2",
            "covered_seconds": 700,
            "uncovered_seconds_with_power": 300,
            "seconds_without_power": 800,
            "covered_positive_work_kwh": 1.76,
            "uncovered_positive_work_kwh": 1.5,
            "max_measured_power_kw": 15.0,
            "max_uncovered_power_kw": 42.0,
            "uncovered_map": "Willans line",
        }
        rows.append(row)
    return pl.DataFrame(rows)


@pytest.fixture()
def con() -> duckdb.DuckDBPyConnection:
    c = duckdb.connect(":memory:")
    tables = {
        "emissions": _emissions(),
        "combustion_metrics": _combustion_metrics(),
        "substitution_ratio": _substitution_ratio(),
        "cycle_weighted_emissions": _cycle_weighted(),
        "cycle_results": _cycle_results(),
        "operating_points": pl.DataFrame({"op": ["p1", "p2"], "share_pct": [60.0, 40.0]}),
    }
    for name, frame in tables.items():
        c.register(f"{name}_frame", frame.to_arrow())
        c.execute(f"CREATE VIEW {name} AS SELECT * FROM {name}_frame")
    for macro in QUESTION_MACROS:  # as the warehouse does: its macros, then a view per file
        c.execute(macro)
    for path in FILES:  # named after its stem
        c.execute(f"CREATE VIEW {path.stem} AS {path.read_text().strip().rstrip(';')}")
    yield c
    c.close()


def _q(con: duckdb.DuckDBPyConnection, sql: str) -> pl.DataFrame:
    return con.sql(sql).pl()


def test_files_have_a_question_and_one_select() -> None:
    for path in FILES:
        text = path.read_text()
        assert text.startswith("-- ") and len(text.splitlines()[0]) > 30, path.name
        statements = duckdb.extract_statements(text)
        assert len(statements) == 1 and statements[0].type.name == "SELECT", path.name


def test_emissions_by_op_and_fuel(con: duckdb.DuckDBPyConnection) -> None:
    out = _q(con, "SELECT * FROM emissions_by_op_and_fuel")
    assert out.height == 12  # 3 OPs x 4 fuels, the motored row left out
    # natural order of OPs (p1, p2, p10) and fuels by diesel share (DF100 .. DF70)
    assert out["op"].to_list()[::4] == ["p1", "p2", "p10"]
    assert out["fuel"].to_list()[:4] == FUELS
    p1_df80 = out.filter((pl.col("op") == "p1") & (pl.col("fuel") == "DF80")).row(0, named=True)
    assert p1_df80["n_measurements"] == 2
    assert p1_df80["nox_ppm"] == pytest.approx(265.0)  # (260 + 270) / 2
    assert p1_df80["nox_ppm_std"] == pytest.approx(5.0)  # window std (4 and 6) averaged


def test_change_vs_df100(con: duckdb.DuckDBPyConnection) -> None:
    out = _q(con, "SELECT * FROM change_vs_df100")
    # 3 OPs x 4 fuels x (9 emission + 13 combustion metrics)
    assert out.height == 3 * 4 * (9 + 13)
    nox = out.filter((pl.col("op") == "p1") & (pl.col("metric") == "nox_ppm"))
    assert nox["fuel"].to_list() == FUELS
    # DF80 at p1: NOx 265 (repeat averaged) against 300 -> -35 ppm, -11.667 %
    df80 = nox.filter(pl.col("fuel") == "DF80").row(0, named=True)
    assert df80["change_abs"] == pytest.approx(-35.0)
    assert df80["change_pct"] == pytest.approx(-100 * 35 / 300)
    assert nox.filter(pl.col("fuel") == "DF100")["change_abs"].item() == 0.0
    pmax = out.filter((pl.col("op") == "p10") & (pl.col("metric") == "pmax_bar"))
    assert pmax.filter(pl.col("fuel") == "DF70")["change_pct"].item() == pytest.approx(-10.0)
    soc = out.filter(pl.col("metric") == "soc_deg")
    assert soc["change_pct"].null_count() == soc.height  # relative to zero: not defined
    assert set(out["source"]) == {"emissions", "combustion_metrics"}


def test_substitution_ratio_table(con: duckdb.DuckDBPyConnection) -> None:
    out = _q(con, "SELECT * FROM substitution_ratio_table")
    assert out.height == 8
    assert out["Fuel"].to_list()[:4] == FUELS
    row = out.filter((pl.col("OP") == "p2") & (pl.col("Fuel") == "DF70")).row(0, named=True)
    assert row["SR nominal [%]"] == 30.0
    assert row["SR measured [%]"] == pytest.approx(28.8)
    assert row["SR deviation [%-pt]"] == pytest.approx(-1.2)
    assert row["Diesel [kg/h]"] == pytest.approx(0.35 * 3.6)
    assert row["Gas [kg/h]"] == pytest.approx(0.15 * 3.6)


def test_sr_measured_vs_nominal(con: duckdb.DuckDBPyConnection) -> None:
    out = _q(con, "SELECT * FROM sr_measured_vs_nominal")
    assert out["fuel"].to_list() == FUELS
    df90 = out.filter(pl.col("fuel") == "DF90").row(0, named=True)
    # p1 10.4, p2 8.8: mean 9.6, worst deviation 1.2 at p2
    assert df90["sr_measured_mean_pct"] == pytest.approx(9.6)
    assert df90["mean_deviation_pct"] == pytest.approx(-0.4)
    assert df90["max_abs_deviation_pct"] == pytest.approx(1.2)
    assert df90["worst_op"] == "p2" and df90["n_ops"] == 2
    assert df90["sr_measured_std_pct"] == pytest.approx(abs(10.4 - 8.8) / 2**0.5)


def test_cycle_weighted_by_fuel(con: duckdb.DuckDBPyConnection) -> None:
    out = _q(con, "SELECT * FROM cycle_weighted_by_fuel")
    assert out["fuel"].to_list() == FUELS
    df70 = out.filter(pl.col("fuel") == "DF70").row(0, named=True)
    assert df70["nox_change_vs_df100_pct"] == pytest.approx(-50.0)
    assert df70["co_change_vs_df100_pct"] == pytest.approx(200.0)
    assert df70["co2_change_vs_df100_pct"] == pytest.approx(-1.0)
    assert df70["cycle_share_covered_pct"] == 60.0 and not df70["same_coverage_as_df100"]


def test_cycle_weighted_by_fuel_states_three_coverages(con: duckdb.DuckDBPyConnection) -> None:
    out = _q(con, "SELECT * FROM cycle_weighted_by_fuel")
    df70 = out.filter(pl.col("fuel") == "DF70").row(0, named=True)
    assert (df70["counted_seconds_covered_pct"], df70["cycle_time_covered_pct"]) == (50.0, 30.0)
    assert df70["positive_work_covered_pct"] == 40.0 and df70["weighting"] == "time_share"


def test_cycle_results_by_fuel(con: duckdb.DuckDBPyConnection) -> None:
    out = _q(con, "SELECT * FROM cycle_results_by_fuel")
    assert out["fuel"].to_list() == FUELS
    df70 = out.filter(pl.col("fuel") == "DF70").row(0, named=True)
    assert df70["nox_change_vs_df100_pct"] == pytest.approx(100 * (0.5 - 0.8) / 0.8)
    assert df70["co2_from_measured_ops_pct"] == pytest.approx(50.0)
    assert df70["nox_from_measured_ops_pct"] == pytest.approx(100 * 0.4 / 0.5)
    assert df70["diesel_l_per_100km"] == 3.0 and df70["max_uncovered_power_kw"] == 42.0


def test_cycle_results_by_fuel_passes_the_uncertainties_and_is_null_safe(
    con: duckdb.DuckDBPyConnection,
) -> None:
    # the fixture predates the u_* columns: NULL there
    old = _q(con, "SELECT u_nox_g_per_km, u_gas_covered_l_per_100km FROM cycle_results_by_fuel")
    assert old.null_count().row(0) == (4, 4)
    u = {f"u_{q}_g_per_km": 0.01 for q in ("nox", "co", "co2", "nox_covered", "co_covered")}
    u |= {"u_co2_covered_g_per_km": 0.5, "u_diesel_l_per_100km": 0.05}
    u |= {"u_gas_l_per_100km": 0.04, "u_diesel_covered_l_per_100km": 0.03}
    u |= {"u_gas_covered_l_per_100km": 0.02}
    con.register("cycle_results_u", _cycle_results().with_columns(**u).to_arrow())
    con.execute("CREATE OR REPLACE VIEW cycle_results AS SELECT * FROM cycle_results_u")
    text = (SQL_DIR / "cycle_results_by_fuel.sql").read_text().strip().rstrip(";")
    row = con.sql(text).pl().filter(pl.col("fuel") == "DF70").row(0, named=True)
    assert {k: row[k] for k in u} == u


def test_lambda_agreement(con: duckdb.DuckDBPyConnection) -> None:
    out = _q(con, "SELECT * FROM lambda_agreement")
    assert out.height == 13  # fired only
    worst = out.row(0, named=True)
    assert (worst["op"], worst["fuel"]) == ("p10", "DF70")  # spread 1 + 3 + 5 %
    assert worst["lambda_spread_pct"] == 9.0
    df100 = out.filter((pl.col("op") == "p1") & (pl.col("fuel") == "DF100")).row(0, named=True)
    assert df100["o2_vs_brettschneider_pct"] == pytest.approx(5.0)  # 2.625 against 2.50
    assert out.filter(pl.col("op") == "p2")["lambda_flow"].null_count() == 4  # NaN -> NULL


def test_combustion_views_read_a_warehouse_that_predates_their_newest_columns(
    con: duckdb.DuckDBPyConnection,
) -> None:
    """combustion_metrics as an older warehouse holds it (no events, no efficiencies, no energy
    balance, no relative noise): the views still answer, those columns NULL and no energy row."""
    old = _combustion_metrics().with_columns(mode=pl.lit("fired"))
    for c in ("bmep_bar", "fmep_bar", "peak_hrr_j_per_deg", "apparent_combustion_efficiency_pct"):
        old = old.with_columns(pl.lit(1.0).alias(c))
    for c in ("soi_deg", "injection_duration_deg", "injection_duration_ms", "ignition_delay_deg"):
        old = old.with_columns(pl.lit(1.0).alias(c))
    for c in ("ignition_delay_ms", "dpdt_max_bar_per_ms", "combustion_noise_db"):
        old = old.with_columns(pl.lit(1.0).alias(c))
    for c in ("ringing_intensity_mw_per_m2", "pmax_std_bar", "ca50_std_deg"):
        old = old.with_columns(pl.lit(1.0).alias(c))
    old = old.with_columns(n_misfires=pl.lit(0), n_partial_burns=pl.lit(0))
    con.register("old_cm", old.to_arrow())
    con.execute("CREATE OR REPLACE VIEW combustion_metrics AS SELECT * FROM old_cm")
    for view in ("combustion_by_op_and_fuel", "energy_balance_by_op_and_fuel"):
        con.execute(f"CREATE OR REPLACE VIEW {view} AS " + (SQL_DIR / f"{view}.sql").read_text())
    out = _q(con, "SELECT * FROM combustion_by_op_and_fuel")
    assert out.height == 12 and out["imep_net_bar"].to_list() == [10.0] * 12
    for c in ("soc_main_deg", "combustion_efficiency_exhaust_pct", "combustion_noise_rel_db"):
        assert out[c].null_count() == 12, c
    assert _q(con, "SELECT * FROM energy_balance_by_op_and_fuel").height == 0
