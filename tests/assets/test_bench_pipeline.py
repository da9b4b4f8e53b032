"""The bench half end to end: the shared synthetic campaign (tests/conftest.py: 2 OPs x 2 fuels +
motored) through `cyclebench run`, recovered against the synthetic bench's truth file; then bad
measurements land beside it (in a copy) and are set aside with their reason while the warehouse
keeps every good row."""

import shutil

import polars as pl
import pytest
from campaigns import ProcessedCampaign
from pipeline_cli import cli, query
from polars.testing import assert_frame_equal

# one xdist worker for every user of processed_campaign: one `cyclebench run` for all of them
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("processed_campaign")]


@pytest.fixture(scope="module")
def run(processed_campaign: ProcessedCampaign) -> dict:
    return {
        "wh": processed_campaign.wh,
        "truth": processed_campaign.truth,
        "stdout": processed_campaign.stdout,
    }


def test_every_artefact_has_its_view_and_columns(run: dict) -> None:
    required = {
        "pressure_cycles": "campaign, measurement, op, fuel, mode, crank_deg, pressure_bar, "
        "pressure_std_bar, n_cycles",
        "heat_release": "campaign, measurement, op, fuel, crank_deg, hrr_j_per_deg, cumulative_hr_j",
        "combustion_metrics": "campaign, measurement, op, fuel, imep_net_bar, imep_gross_bar, "
        "pmep_bar, cov_imep_pct, pmax_bar, pmax_deg, dpdphi_max_bar_per_deg, "
        "soc_deg, ca10_deg, ca50_deg, ca90_deg, burn_duration_deg, total_hr_j",
        "emissions": "campaign, measurement, op, fuel, nox_ppm, co_ppm, co2_pct, o2_pct, lambda_o2, "
        "lambda_brettschneider, nox_g_per_kwh, co_g_per_kwh, co2_g_per_kwh",
        "substitution_ratio": "campaign, measurement, op, fuel, diesel_g_per_s, gas_g_per_s, "
        "sr_pct, sr_nominal_pct, bsfc_g_per_kwh, brake_efficiency_pct",
        "raw_captures": "campaign, measurement, op, fuel, mode, pressure_bar",
        "cycle_weighted_emissions": "campaign, fuel, nox_g_per_kwh, cycle_share_covered_pct",
        "cycle_weighted_by_fuel": "fuel, counted_seconds_covered_pct, cycle_time_covered_pct, "
        "positive_work_covered_pct, weighting",
        "cycle_results_by_fuel": "campaign, fuel, nox_g_per_km, co2_g_per_km, diesel_l_per_100km, "
        "gas_l_per_100km, nox_covered_g_per_km, nox_uncovered_g_per_km, uncovered_map",
        "rejected_measurements": "campaign, measurement, rule, reason",
    }
    for view, columns in required.items():
        frame = query(run["wh"], f"SELECT {columns} FROM {view} LIMIT 1")
        assert frame.width == len(columns.split(",")), view
    # 2 OPs x 2 fuels fired + 2 motored speeds
    n = query(
        run["wh"],
        "SELECT mode, count(DISTINCT measurement) AS n FROM pressure_cycles "
        "GROUP BY mode ORDER BY mode",
    )
    assert n.rows() == [("fired", 4), ("motored", 2)]
    assert "Report for golf4-ajm-synthetic" in run["stdout"]
    assert (
        "Asset checks:" in run["stdout"]
        and "failed" not in run["stdout"].split("Asset checks:")[1].splitlines()[0]
    )


def test_tdc_and_pegging_recovered(run: dict) -> None:
    truth = run["truth"]
    offset = query(run["wh"], "SELECT DISTINCT tdc_offset_deg FROM pressure_cycles")[
        "tdc_offset_deg"
    ]
    assert offset.len() == 1
    assert abs(offset[0] - truth["campaign"]["index_to_tdc_deg"]) < 0.1
    # which TDC was used, per measurement: the motored recordings (no [tdc], no index angle)
    source = query(
        run["wh"],
        "SELECT DISTINCT tdc_source, tdc_source_note, isnan(tdc_uncertainty_deg) AS no_u "
        "FROM pressure_cycles",
    )
    assert source.height == 1 and source["tdc_source"][0] == "motored"
    assert "2 motored recording(s)" in source["tdc_source_note"][0] and source["no_u"][0]
    bdc = query(
        run["wh"],
        "SELECT measurement, avg(pressure_bar) AS p FROM pressure_cycles "
        "WHERE crank_deg BETWEEN -185 AND -175 GROUP BY 1",
    )
    for name, p in bdc.rows():
        assert abs(p - truth["measurements"][name]["intake_manifold_pressure_bar_true"]) < 0.05


def test_measured_tdc_replaces_the_motored_one(processed_campaign: ProcessedCampaign) -> None:
    """The pressure_cycles step's TDC (assets.defs.bench.campaign_tdc) on the processed
    warehouse: the motored recordings' circular mean, unless campaign.toml gives [tdc]."""
    from dataclasses import replace

    from assets.defs.bench import campaign_tdc
    from assets.resources import CyclebenchSettings
    from pipelines.bench.contract import MeasuredTdc, read_campaign
    from pipelines.bench.tdc import TdcEstimate, combine_tdc_estimates
    from pipelines.core.errors import BenchDataError

    settings = CyclebenchSettings(
        warehouse=str(processed_campaign.wh), landing=str(processed_campaign.landing)
    )
    campaign = read_campaign(processed_campaign.folder)
    rows = query(processed_campaign.wh, "SELECT * FROM motored_tdc WHERE domain = 'time'")
    assert rows.height == 2
    estimates = [
        TdcEstimate(**{k: r[k] for k in TdcEstimate.__dataclass_fields__})
        for r in rows.iter_rows(named=True)
    ]
    ref = campaign_tdc(settings, campaign, "time")
    assert ref.source == "motored" and ref.deg == combine_tdc_estimates(estimates)
    probe = replace(campaign, measured_tdc=MeasuredTdc(ref.deg + 0.3, "capacitive probe", 0.05))
    ref = campaign_tdc(settings, probe, "time")
    assert (ref.source, ref.note, ref.uncertainty_deg) == ("measured", "capacitive probe", 0.05)
    assert ref.deg == pytest.approx(combine_tdc_estimates(estimates) + 0.3)
    # a probe 2 deg from the motored recordings: every measurement referenced to it is refused
    off = replace(campaign, measured_tdc=MeasuredTdc(ref.deg + 1.7, "capacitive probe", 0.05))
    with pytest.raises(BenchDataError) as err:
        campaign_tdc(settings, off, "time")
    assert err.value.rule == "tdc-probe-disagrees" and "+2.00 deg" in err.value.detail


def test_imep_sr_and_flows_recovered(run: dict) -> None:
    truth = run["truth"]["measurements"]
    rows = query(
        run["wh"],
        "SELECT c.measurement, c.imep_net_bar, s.sr_pct, s.diesel_g_per_s, "
        "s.gas_g_per_s FROM combustion_metrics c JOIN substitution_ratio s "
        "USING (campaign, measurement)",
    )
    assert rows.height == 4
    for name, imep, sr, diesel, gas in rows.rows():
        t = truth[name]
        # the bench's pressure sensor reads with a thermal shock the analysis does not correct
        # (IMEP -1.0 % at p7, -2.1 % at p1, measured) and a gain error N(0, 0.3 %)
        assert imep == pytest.approx(t["imep_net_bar"], rel=0.03)
        assert sr == pytest.approx(t["sr_pct"], abs=0.5)
        assert diesel == pytest.approx(t["diesel_g_per_s"], rel=0.02)
        assert gas == pytest.approx(t["gas_g_per_s"], rel=0.03, abs=1e-4)


def test_fuel_burn_columns_and_motored_rows(run: dict) -> None:
    """The fuel burn beside the net analysis in both views, lambda from the logged
    flows, and NaN burn angles and FMEP on motored rows (per measurement and per cycle)."""
    wh = run["wh"]
    rows = query(
        wh,
        "SELECT mode, ca10_deg, ca50_deg, ca90_deg, soc_deg, total_hr_j, ca50_net_deg, "
        "total_hr_net_j, total_gross_hr_j, fmep_bar, lambda_analysis, lambda_analysis_source "
        "FROM combustion_metrics ORDER BY measurement",
    )
    fired = rows.filter(pl.col("mode") == "fired")
    motored = rows.filter(pl.col("mode") == "motored")
    assert fired.height == 4 and motored.height == 2
    assert (fired["lambda_analysis_source"] == "flows").all()
    assert ((fired["lambda_analysis"] > 1.0) & (fired["lambda_analysis"] < 6.0)).all()
    # the fuel burn adds the wall heat back: more heat than the apparent net analysis
    assert (fired["total_hr_j"] > fired["total_hr_net_j"]).all()
    assert ((fired["soc_deg"] > -50.0) & (fired["soc_deg"] < fired["ca10_deg"])).all()
    assert fired["fmep_bar"].is_nan().sum() == 0
    for col in ("ca10_deg", "ca50_deg", "ca90_deg", "soc_deg", "ca50_net_deg", "fmep_bar"):
        assert motored[col].is_nan().all(), col
    per = query(wh, "SELECT mode, ca50_deg, ca50_net_deg FROM combustion_metrics_per_cycle")
    per_m, per_f = per.filter(pl.col("mode") == "motored"), per.filter(pl.col("mode") == "fired")
    assert per_m.height > 0 and per_m["ca50_deg"].is_nan().all()
    assert per_m["ca50_net_deg"].is_nan().all()
    assert per_f.height > 0 and not per_f["ca50_deg"].is_nan().any()
    hr = query(
        wh,
        "SELECT max(fuel_burn_hrr_j_per_deg) AS fb, max(hrr_j_per_deg) AS net FROM heat_release "
        "WHERE mode = 'fired'",
    )
    assert hr["fb"][0] > hr["net"][0] > 0.0


def test_wall_heat_calibrated_on_the_motored_recordings(run: dict) -> None:
    """Every row takes the wall heat scale of the campaign's motored recordings (their own fits
    on the motored rows, in the bands), and with it the fuel burn's combustion efficiency agrees
    with the exhaust's within the check's 4 %-points (an independent measurement: CO, HC and H2
    of the analyzer against the scales' fuel; with Woschni at 450 K light load read 5-13
    %-points low)."""
    rows = query(
        run["wh"],
        "SELECT mode, speed_rpm, wall_heat_scale, wall_heat_scale_source, "
        "motored_wall_heat_scale, motored_wall_temperature_k, "
        "apparent_combustion_efficiency_pct, combustion_efficiency_exhaust_pct "
        "FROM combustion_metrics",
    )
    assert (rows["wall_heat_scale_source"] == "motored").all()
    motored = rows.filter(pl.col("mode") == "motored")
    fired = rows.filter(pl.col("mode") == "fired")
    fits = motored["motored_wall_heat_scale"]
    assert fits.is_between(0.25, 4.0).all()
    assert motored["motored_wall_temperature_k"].is_between(300.0, 600.0).all()
    assert fired["motored_wall_heat_scale"].is_nan().all()
    assert fired["wall_heat_scale"].is_between(fits.min() - 1e-9, fits.max() + 1e-9).all()
    gap = fired["apparent_combustion_efficiency_pct"] - fired["combustion_efficiency_exhaust_pct"]
    assert gap.abs().max() < 4.0


def test_paper_trends_nox_down_co_up_with_lpg(run: dict) -> None:
    t = query(run["wh"], "SELECT op, fuel, nox_ppm, co_ppm FROM emissions ORDER BY op, fuel")
    for op in ("p1", "p7"):
        d = {r["fuel"]: r for r in t.filter(pl.col("op") == op).iter_rows(named=True)}
        assert d["DF70"]["nox_ppm"] < d["DF100"]["nox_ppm"]
        assert d["DF70"]["co_ppm"] > d["DF100"]["co_ppm"]


def test_bad_measurements_are_set_aside_and_good_rows_kept(
    processed_campaign_copy: ProcessedCampaign,
) -> None:
    run = processed_campaign_copy
    wh, folder = run.wh, run.folder
    before = query(wh, "SELECT * FROM combustion_metrics ORDER BY measurement")
    good = folder / "p1_DF100"
    truncated = folder / "p1_truncated"
    shutil.copytree(good, truncated)
    data = (truncated / "pressure.tdms").read_bytes()
    (truncated / "pressure.tdms").write_bytes(data[: len(data) // 3])
    unknown = folder / "p1_unknownfuel"
    shutil.copytree(good, unknown)
    toml = (unknown / "measurement.toml").read_text().replace('fuel = "DF100"', 'fuel = "DF55"')
    (unknown / "measurement.toml").write_text(toml)
    hostile = folder / "bad name"
    shutil.copytree(good, hostile)
    snapshot = {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}

    result = cli("run", "--warehouse", str(wh), "--landing", str(run.landing), cwd=run.root)
    assert result.returncode in (0, 1), result.stderr[-3000:]
    rejected = query(wh, "SELECT measurement, rule FROM rejected_measurements ORDER BY 1")
    assert ("p1_unknownfuel", "unknown-fuel") in rejected.rows()
    assert any(m == "p1_truncated" for m, _ in rejected.rows())
    assert "bad name" in result.stdout  # named when refused at registration
    after = query(wh, "SELECT * FROM combustion_metrics ORDER BY measurement")
    # the good measurements' rows are unchanged (floats to 1e-12: a numba kernel compiled in another
    # process may differ in the last bit under fastmath)
    assert_frame_equal(after, before, check_exact=False, rel_tol=1e-12, abs_tol=0.0)
    for p, content in snapshot.items():
        assert p.read_bytes() == content, f"{p} must never be altered"
