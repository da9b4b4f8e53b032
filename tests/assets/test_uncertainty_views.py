"""Uncertainty in the warehouse: the significance of a fuel change in sql/change_vs_df100.sql by
hand on a tiny table, and on the shared processed campaign the u_* columns and the SR z-scores
(measured SR against the bench's true SR and against the nominal set point: O(1), where the
bare scale standard error against nominal gave z of 20-65 on the demo; docs/method.md,
"Measurement uncertainty")."""

from __future__ import annotations

import math
from pathlib import Path

import duckdb
import polars as pl
import pytest
from campaigns import ProcessedCampaign

from assets.storage.views import QUESTION_MACROS
from pipelines.core.quantities import CRANK_ANGLE_POSITIONS

SQL_DIR = Path(__file__).resolve().parents[2] / "sql"
SQL = SQL_DIR / "change_vs_df100.sql"
EM_COLS = ("nox_ppm", "co_ppm", "co2_pct", "o2_pct", "lambda_o2", "lambda_brettschneider",
           "nox_g_per_kwh", "co_g_per_kwh", "co2_g_per_kwh")  # fmt: skip
CM_COLS = ("imep_net_bar", "imep_gross_bar", "pmep_bar", "cov_imep_pct", "pmax_bar", "pmax_deg",
           "dpdphi_max_bar_per_deg", "soc_deg", "ca10_deg", "ca50_deg", "ca90_deg",
           "burn_duration_deg", "total_hr_j")  # fmt: skip


def _change(
    nox: tuple[float, float], u: tuple[float, float] | None, r: tuple[float, float] = (0.0, 0.0)
) -> pl.DataFrame:
    em = pl.DataFrame(
        [
            {"campaign": "c", "op": "p1", "fuel": fuel, **{c: 1.0 for c in EM_COLS},
             "nox_g_per_kwh": nox[k],
             **({"u_nox_g_per_kwh": u[k], "u_nox_g_per_kwh_random": r[k]} if u else {})}
            for k, fuel in enumerate(("DF100", "DF80"))
        ]
    )  # fmt: skip
    cm = pl.DataFrame(
        [
            {"campaign": "c", "op": "p1", "fuel": f, **{c: 1.0 for c in CM_COLS}}
            for f in ("DF100", "DF80")
        ]
    )
    return _query(em, cm, "change_vs_df100").filter(pl.col("metric") == "nox_g_per_kwh")


def _query(em: pl.DataFrame, cm: pl.DataFrame, view: str) -> pl.DataFrame:
    """``view`` (a file of sql/) over ``em`` as emissions and ``cm`` as combustion_metrics."""
    con = duckdb.connect()
    for macro in QUESTION_MACROS:  # as the warehouse makes them before its questions
        con.execute(macro)
    con.register("em", em.to_arrow())
    con.register("cm", cm.to_arrow())
    con.execute("CREATE VIEW emissions AS SELECT * FROM em")
    con.execute("CREATE VIEW combustion_metrics AS SELECT * FROM cm")
    for name in ("metrics_by_op_and_fuel", view):
        query = (SQL_DIR / f"{name}.sql").read_text().strip().rstrip(";")
        con.execute(f"CREATE OR REPLACE VIEW {name} AS {query}")
    out = con.sql(f"SELECT * FROM {view}").pl()
    con.close()
    return out


def test_change_uncertainty_and_significance_by_hand() -> None:
    # DF100 10.0 (u 0.2, of which random 0.05), DF80 9.0 (u 0.18, random 0.04)
    rows = _change((10.0, 9.0), (0.2, 0.18), (0.05, 0.04))
    df80 = rows.filter(pl.col("fuel") == "DF80").row(0, named=True)
    u_sys_rel = math.sqrt(0.2**2 - 0.05**2) / 10.0
    expected = math.sqrt(0.05**2 + 0.04**2 + (1.0 * u_sys_rel) ** 2)
    assert df80["u_change_abs"] == pytest.approx(expected)
    assert df80["u_value"] == pytest.approx(0.18) and df80["u_df100_value"] == pytest.approx(0.2)
    assert df80["change_significant"] is True
    # the same change with a large random scatter is inside 2 u
    rows = _change((10.0, 9.0), (0.8, 0.8), (0.6, 0.6))
    assert rows.filter(pl.col("fuel") == "DF80")["change_significant"].to_list() == [False]
    # a warehouse without uncertainty (written before it): the view still answers, nothing judged
    old = _change((10.0, 9.0), None)
    assert old["change_abs"].to_list() == [0.0, -1.0]
    assert old["change_significant"].is_null().all() and old["u_change_abs"].is_null().all()


# the case, CA10 at p1 of the demo: DF100 0.0099 deg (u 0.131, random 0.022), DF70
# 1.858 deg (u 0.059, random 0.023); the old rule divided the systematic part by 0.0099 deg
ANGLES_WITH_U = {"ca10_deg", "ca50_deg", "ca90_deg"}  # u_* of combustion_metrics (method.md §11)
ANGLE_CASE = {"DF100": (0.0099, 0.131, 0.022), "DF70": (1.858, 0.059, 0.023)}


def _angle_change(metric: str, offset_deg: float) -> dict:
    """``metric`` (a crank-angle position) of ANGLE_CASE with ``offset_deg`` added to both fuels'
    values (a TDC convention moved), the DF70 row of change_vs_df100."""
    em = pl.DataFrame(
        [{"campaign": "c", "op": "p1", "fuel": f, **{c: 1.0 for c in EM_COLS}} for f in ANGLE_CASE]
    )
    cm = pl.DataFrame(
        [
            {"campaign": "c", "op": "p1", "fuel": f, **{c: 1.0 for c in CM_COLS},
             metric: v + offset_deg, f"u_{metric}": u, f"u_{metric}_random": r}
            for f, (v, u, r) in ANGLE_CASE.items()
        ]
    )  # fmt: skip
    out = _query(em, cm, "change_vs_df100")
    return out.filter((pl.col("metric") == metric) & (pl.col("fuel") == "DF70")).row(0, named=True)


@pytest.mark.parametrize("metric", sorted(CRANK_ANGLE_POSITIONS & set(CM_COLS)))
def test_a_crank_angle_changes_by_degrees_whatever_its_zero(metric: str) -> None:
    """Every metric whose zero is not physical: the change is a difference of angles with the
    two u's in quadrature (0.144 deg here: 1.85 deg is significant), no % and nothing divided by
    the DF100 value, and the same whichever angle is called zero (an offset added to both)."""
    rows = [_angle_change(metric, offset) for offset in (0.0, 30.0, -200.0)]
    for row in rows:
        assert row["ratio_scale"] is False and row["change_pct"] is None
        assert row["change_abs"] == pytest.approx(1.858 - 0.0099)
        if metric in ANGLES_WITH_U:
            assert row["u_change_abs"] == pytest.approx(math.hypot(0.131, 0.059))
            assert row["change_significant"] is True
        else:  # combustion_metrics states no u of the peak's angle or of SOC: nothing judged
            assert row["u_change_abs"] is None and row["change_significant"] is None
    # the ratio-scale rule on the same numbers: the systematic part over 0.0099 deg, u ~24 deg
    u_sys_rel = math.sqrt(0.131**2 - 0.022**2) / 0.0099
    assert math.hypot(0.022, 0.023, 1.848 * u_sys_rel) > 20.0 * math.hypot(0.131, 0.059)


def test_the_interval_scale_metrics_are_the_registrys_crank_angle_positions() -> None:
    """sql/metrics_by_op_and_fuel.sql's list of non-ratio metrics is the units table's
    CRANK_ANGLE_POSITIONS (those it compares), and every other compared metric is on a ratio
    scale."""
    em = pl.DataFrame([{"campaign": "c", "op": "p1", "fuel": "DF100", **{c: 1.0 for c in EM_COLS}}])
    cm = pl.DataFrame([{"campaign": "c", "op": "p1", "fuel": "DF100", **{c: 1.0 for c in CM_COLS}}])
    out = _query(em, cm, "metrics_by_op_and_fuel")
    assert set(out["metric"]) == set(EM_COLS) | set(CM_COLS)
    compared_positions = CRANK_ANGLE_POSITIONS & set(CM_COLS)
    assert set(out.filter(~pl.col("ratio_scale"))["metric"]) == compared_positions
    assert len(compared_positions) == 5 and "burn_duration_deg" not in compared_positions


def test_u_columns_and_sr_z_scores_on_the_processed_campaign(
    processed_campaign: ProcessedCampaign,
) -> None:
    con = duckdb.connect(str(processed_campaign.wh / "warehouse.duckdb"), read_only=True)
    try:
        sr = con.sql("SELECT * FROM substitution_ratio WHERE fuel <> 'DF100'").pl()
        em = con.sql("SELECT * FROM emissions_by_op_and_fuel").pl()
        cm = con.sql("SELECT * FROM combustion_metrics WHERE mode = 'fired'").pl()
        change = con.sql("SELECT * FROM change_vs_df100 WHERE metric = 'nox_g_per_kwh'").pl()
        weighted = con.sql("SELECT * FROM cycle_weighted_by_fuel").pl()
    finally:
        con.close()
    truth = processed_campaign.truth["measurements"]
    assert sr.height >= 2
    for row in sr.iter_rows(named=True):
        true_sr = truth[row["measurement"]]["sr_pct"]
        # against the true SR the scale noise alone is the random error (Type A)
        assert abs(row["sr_pct"] - true_sr) < 4.0 * row["u_sr_pct_scale_noise"]
        assert abs(row["sr_pct"] - true_sr) < 2.0 * row["u_sr_pct"]
        # against nominal: z with the set point's stated 0.3 %-pt (campaign.toml [uncertainty])
        assert row["u_sr_setpoint_pct"] == pytest.approx(0.3)
        assert abs(row["sr_z_vs_nominal"]) < 4.0
    assert (em["u_nox_ppm"] > 0).all() and (em["u_nox_g_per_kwh"] > 0).all()
    assert (em["u_nox_g_per_kwh"] < 0.1 * em["nox_g_per_kwh"]).all()
    assert (cm["u_imep_net_bar"] > 0).all() and (cm["u_tdc_deg"] == 0.2).all()
    # IMEP falls by 5-25 % per degree of TDC error at these loads (Heywood §2.14: ~10 %)
    assert cm["imep_net_pct_per_deg_tdc"].is_between(-25.0, -5.0).all()
    assert (cm["total_hr_low_j"] < cm["total_hr_j"]).all()
    assert change.filter(pl.col("fuel") != "DF100")["change_significant"].is_not_null().all()
    # the weighted figure's u lies between its OPs' random part and their full u
    assert weighted.height >= 2
    assert (weighted["u_nox_g_per_kwh"] > 0).all()
    assert (weighted["u_nox_g_per_kwh"] < 0.05 * weighted["nox_g_per_kwh"]).all()
