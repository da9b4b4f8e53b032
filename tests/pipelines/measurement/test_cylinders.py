"""Every cylinder: the campaign's firing order and TDC offsets, the readers' extra
``pressure_<k>`` channels and the per-cylinder analysis against a synthetic bench whose cylinders
are the indicated one's mean cycle, phase-shifted by their firing offsets and scaled by known IMEP
factors (truth: IMEP is linear in pressure, pipelines/synthetic/cylinders.py)."""

from __future__ import annotations

import tomllib
from datetime import datetime
from pathlib import Path

import duckdb
import numpy as np
import polars as pl
import pytest

from assets.storage.views import QUESTION_MACROS
from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.contract import read_campaign, read_measurement
from pipelines.bench.cylinder_layout import default_offsets_deg
from pipelines.bench.readers import TimeDomainCapture, read_pressure_capture
from pipelines.core.errors import BenchDataError
from pipelines.measurement.cylinders import cylinder_metric_rows, cylinder_pressure_cycles
from pipelines.synthetic.campaign import load_bench_template, template_geometry
from pipelines.synthetic.cylinders import add_cylinders, mean_cycle_pressure_pa
from pipelines.synthetic.engine_model import (
    CRANK_STEP_DEG,
    GasExchange,
    full_cycle_grid_deg,
    indicated_mean_effective_pressure_pa,
)
from pipelines.synthetic.operating_point import (
    exhaust_manifold_pressure_pa,
    intake_manifold_pressure_pa,
    solve_operating_point,
)
from pipelines.synthetic.signals import synthesize_capture
from pipelines.synthetic.writers import write_pressure_file

SPEED, TORQUE, INDEX_TO_TDC = 1690.0, 71.0, 120.0
FACTORS = {3: 0.95, 4: 1.04, 2: 0.90}
ORDER = [1, 3, 4, 2]


def _campaign_toml(extra_engine: str = "", extra: str = "") -> str:
    eng = load_bench_template()["engine"]
    return f"""
[engine]
name = "test"
cylinders = 4
bore_mm = {eng["bore_mm"]}
stroke_mm = {eng["stroke_mm"]}
conrod_mm = {eng["conrod_mm"]}
compression_ratio = {eng["compression_ratio"]}
indicated_cylinder = 1
{extra_engine}
[encoder]
pulses_per_rev = 120
index_to_tdc_deg = {INDEX_TO_TDC}
[pressure_sensor]
unit = "bar"
[fuels.DF100]
diesel_energy_share = 1.0
{extra}"""


def _campaign(tmp_path: Path, extra_engine: str = "", extra: str = "") -> Path:
    camp = tmp_path / "landing" / "camp"
    camp.mkdir(parents=True, exist_ok=True)
    (camp / "campaign.toml").write_text(_campaign_toml(extra_engine, extra))
    return camp


@pytest.fixture(scope="module")
def bench() -> tuple:
    """A 30-cycle fired capture (40 kHz, 120 pulses per revolution) with cylinders 3, 4, 2
    added; and the truth: IMEP of the noiseless mean cycle."""
    geometry = template_geometry(load_bench_template())
    p_int = intake_manifold_pressure_pa(SPEED, TORQUE)
    gx = GasExchange(p_int, exhaust_manifold_pressure_pa(SPEED, TORQUE, p_int), 310.0)
    sol = solve_operating_point(geometry, 4, SPEED, TORQUE, 0.0, gx)
    cap = synthesize_capture(
        geometry, sol, gx, speed_rpm=SPEED, torque_nm=TORQUE, sampling_frequency_hz=40e3,
        n_cycles=30, index_to_tdc_deg=INDEX_TO_TDC, pulses_per_rev=120,
        rng=np.random.default_rng(5),
    )  # fmt: skip
    offsets = default_offsets_deg(tuple(ORDER), 1)
    add_cylinders(cap, offsets, FACTORS, np.random.default_rng(6))
    phi = full_cycle_grid_deg(CRANK_STEP_DEG)
    imep_pa = indicated_mean_effective_pressure_pa(geometry, phi, mean_cycle_pressure_pa(cap))
    imep_mean_bar = float(np.ravel(imep_pa)[0]) / 1e5
    return cap, p_int, imep_mean_bar


def _measurement(camp: Path, cap, p_int: float, fmt: str):
    mdir = camp / "P1_DF100"
    mdir.mkdir(exist_ok=True)
    write_pressure_file(
        cap, mdir, fmt, unit="bar", recorded_at=datetime(2026, 1, 1), rng=np.random.default_rng(0)
    )
    (mdir / "measurement.toml").write_text(
        f'op = "P1"\nfuel = "DF100"\nmode = "fired"\nspeed_rpm = {SPEED}\n'
        f"torque_nm = {TORQUE}\nintake_manifold_pressure_bar = {p_int / 1e5:.5f}\n"
        "intake_air_temperature_c = 37.0\nambient_pressure_bar = 1.0\n"
        "recorded_at = 2026-01-01T10:00:00\n"
    )
    campaign = read_campaign(camp)
    return campaign, read_measurement(mdir, campaign, require_logs=False)


def test_default_offsets_follow_the_firing_order() -> None:
    assert default_offsets_deg((1, 3, 4, 2), 1) == {1: 0.0, 3: 180.0, 4: 360.0, 2: 540.0}
    # indicated cylinder 3: 4 fires 180 deg after it, then 2, then 1
    assert default_offsets_deg((1, 3, 4, 2), 3) == {3: 0.0, 4: 180.0, 2: 360.0, 1: 540.0}
    assert default_offsets_deg((1, 5, 3, 6, 2, 4), 1)[6] == 360.0


@pytest.mark.parametrize(
    ("engine", "extra", "rule"),
    [
        ("firing_order = [1, 3, 3, 2]", "", "invalid-firing-order"),
        ("firing_order = [1, 3, 4]", "", "invalid-firing-order"),
        ("firing_order = [1, 3, 4, 5]", "", "invalid-firing-order"),
        ("", '[cylinders]\ntdc_offset_deg = {"3" = 180.0}\n', "invalid-firing-order"),
        ("firing_order = [1, 3, 4, 2]", '[cylinders]\ntdc_offset_deg = {"3" = 720.0}\n',
         "invalid-tdc-offset"),
        ("firing_order = [1, 3, 4, 2]", '[cylinders]\ntdc_offset_deg = {"3" = -1.0}\n',
         "invalid-tdc-offset"),
        ("firing_order = [1, 3, 4, 2]", '[cylinders]\ntdc_offset_deg = {"5" = 90.0}\n',
         "invalid-tdc-offset"),
        ("firing_order = [1, 3, 4, 2]", '[cylinders]\ntdc_offset_deg = {"1" = 10.0}\n',
         "invalid-tdc-offset"),
        ("firing_order = [1, 3, 4, 2]", "[cylinders]\ntypo = 1\n", "unknown-key"),
    ],
)  # fmt: skip
def test_bad_layouts_are_refused_with_their_rule(
    tmp_path: Path, engine: str, extra: str, rule: str
) -> None:
    with pytest.raises(BenchDataError) as err:
        read_campaign(_campaign(tmp_path, engine, extra))
    assert err.value.rule == rule


def test_stated_offsets_override_the_default(tmp_path: Path) -> None:
    camp = _campaign(
        tmp_path, "firing_order = [1, 3, 4, 2]", '[cylinders]\ntdc_offset_deg = {"3" = 175.5}\n'
    )
    layout = read_campaign(camp).cylinder_layout
    assert layout is not None
    assert layout.tdc_offset_deg == {1: 0.0, 3: 175.5, 4: 360.0, 2: 540.0}
    assert read_campaign(_campaign(tmp_path / "b")).cylinder_layout is None


def test_without_a_firing_order_extra_channels_are_ignored(tmp_path: Path, bench) -> None:
    cap, p_int, _ = bench
    campaign, m = _measurement(_campaign(tmp_path), cap, p_int, "parquet")
    assert read_pressure_capture(m, campaign).cylinder_pressure_bar == {}  # type: ignore[union-attr]


def test_a_channel_of_an_unknown_cylinder_is_refused(tmp_path: Path, bench) -> None:
    cap, p_int, _ = bench
    camp = _campaign(tmp_path, "firing_order = [1, 3, 4, 2]")
    cap5 = type(cap)(**{**cap.__dict__, "cylinder_pressure": {5: cap.cylinder_pressure[3]}})
    campaign, m = _measurement(camp, cap5, p_int, "parquet")
    with pytest.raises(BenchDataError) as err:
        read_pressure_capture(m, campaign)
    assert err.value.rule == "unknown-cylinder-channel"
    assert "pressure_5" in str(err.value)


@pytest.mark.parametrize("fmt", ["parquet", "tdms", "mf4"])
def test_every_cylinder_imep_matches_truth(tmp_path: Path, bench, fmt: str) -> None:
    cap, p_int, imep_mean_bar = bench
    campaign, m = _measurement(_campaign(tmp_path, "firing_order = [1, 3, 4, 2]"), cap, p_int, fmt)
    capture = read_pressure_capture(m, campaign)
    assert sorted(capture.cylinder_pressure_bar) == [2, 3, 4]  # type: ignore[union-attr]
    cycles = cylinder_pressure_cycles(
        capture,  # type: ignore[arg-type]
        m,
        campaign,
        index_to_tdc_deg=INDEX_TO_TDC,
        config=CrankAngleConfig(resolution_deg=0.5, min_cycles=20),
    )
    rows = {r["cylinder"]: r for r in cylinder_metric_rows(cycles, m, campaign)}
    assert sorted(rows) == [1, 2, 3, 4]
    assert rows[1]["indicated"] and not rows[3]["indicated"]
    assert [rows[k]["cylinder_tdc_offset_deg"] for k in (1, 3, 4, 2)] == [0.0, 180.0, 360.0, 540.0]
    for k, f in FACTORS.items():
        assert rows[k]["imep_net_bar"] == pytest.approx(f * imep_mean_bar, rel=1e-3), k
        # the scaled cycle peaks at the same angle after its own TDC (so the TDC is its own);
        # scaling is not a heat-release model, so CA50 moves a little (the p dV term)
        assert rows[k]["pmax_deg"] == pytest.approx(rows[1]["pmax_deg"], abs=0.5)
        assert rows[k]["ca50_deg"] == pytest.approx(rows[1]["ca50_deg"], abs=1.0)
    assert rows[1]["imep_net_bar"] == pytest.approx(imep_mean_bar, rel=1e-3)
    if fmt == "parquet":  # the balance view on these rows: spread, std and COV of the truth
        truth = np.array([imep_mean_bar * FACTORS.get(k, 1.0) for k in (1, 2, 3, 4)])
        out = _balance(
            pl.DataFrame(
                [{"campaign": "camp", "measurement": m.name, "op": "P1", "fuel": "DF100",
                  "mode": "fired", **rows[k]} for k in (1, 2, 3, 4)]
            )
        ).row(0, named=True)  # fmt: skip
        assert out["n_cylinders"] == 4
        assert out["imep_net_spread_bar"] == pytest.approx(np.ptp(truth), abs=0.01)
        assert out["imep_net_std_bar"] == pytest.approx(truth.std(ddof=1), abs=0.005)
        assert out["imep_net_cov_pct"] == pytest.approx(
            100 * truth.std(ddof=1) / truth.mean(), abs=0.1
        )
        assert (out["weakest_cylinder"], out["strongest_cylinder"]) == (2, 4)


def _balance(cylinder_metrics: pl.DataFrame) -> pl.DataFrame:
    """``sql/cylinder_balance.sql`` as the warehouse creates it, over ``cylinder_metrics``."""
    sql = (Path(__file__).resolve().parents[3] / "sql" / "cylinder_balance.sql").read_text()
    with duckdb.connect(":memory:") as con:
        con.register("cylinder_metrics_frame", cylinder_metrics.to_arrow())
        con.execute("CREATE VIEW cylinder_metrics AS SELECT * FROM cylinder_metrics_frame")
        for macro in QUESTION_MACROS:
            con.execute(macro)
        con.execute(f"CREATE VIEW cylinder_balance AS {sql.strip().rstrip(';')}")
        return con.sql("SELECT * FROM cylinder_balance").pl()


def test_balance_view_by_hand() -> None:
    text = (Path(__file__).resolve().parents[3] / "sql" / "cylinder_balance.sql").read_text()
    assert text.startswith("-- ") and len(duckdb.extract_statements(text)) == 1
    frame = pl.DataFrame(
        {
            "campaign": ["c"] * 5,
            "measurement": ["m1"] * 4 + ["m2"],
            "op": ["P1"] * 5,
            "fuel": ["DF100"] * 5,
            "mode": ["fired"] * 5,
            "cylinder": [1, 2, 3, 4, 1],
            "imep_net_bar": [8.0, 7.0, 9.0, 8.0, 6.0],
            "pmax_bar": [80.0, 75.0, 85.0, 80.0, 60.0],
            "ca50_deg": [10.0, 11.0, 9.5, 10.0, 8.0],
        }
    )
    out = _balance(frame)
    m1, m2 = out.row(0, named=True), out.row(1, named=True)
    # IMEP 8, 7, 9, 8: mean 8, spread 2, sample std sqrt(2/3), COV 100 sqrt(2/3) / 8
    assert (m1["n_cylinders"], m1["imep_net_mean_bar"], m1["imep_net_spread_bar"]) == (4, 8.0, 2.0)
    assert m1["imep_net_std_bar"] == pytest.approx((2 / 3) ** 0.5)
    assert m1["imep_net_cov_pct"] == pytest.approx(100 * (2 / 3) ** 0.5 / 8)
    assert (m1["weakest_cylinder"], m1["strongest_cylinder"]) == (2, 3)
    assert (m1["pmax_spread_bar"], m1["ca50_spread_deg"]) == (10.0, 1.5)
    # one indicated cylinder: no spread
    assert (m2["n_cylinders"], m2["imep_net_spread_bar"], m2["imep_net_cov_pct"]) == (1, 0.0, 0.0)
    # a motored recording: IMEP a small loss (-0.36 bar), no combustion whose stability a COV
    # could state: its spread is kept, its COV is NULL (it was 100 std / 0.36)
    motored = frame.with_columns(
        pl.lit("motored").alias("mode"),
        pl.lit(None, dtype=pl.String).alias("fuel"),
        (pl.col("imep_net_bar") / 20.0 - 0.76).alias("imep_net_bar"),
    )
    m1 = _balance(motored).row(0, named=True)
    assert m1["imep_net_spread_bar"] == pytest.approx(0.1) and m1["imep_net_cov_pct"] is None


def test_synthetic_campaign_option_writes_every_cylinder(tmp_path: Path) -> None:
    """``write_synthetic_campaign(cylinder_imep_factors=...)``: campaign.toml gets the firing
    order, each capture the channels, truth.toml each cylinder's IMEP; the analysis finds it (an
    ideal sensor: the extra channels carry no gain error or thermal shock, the indicated one
    would)."""
    from pipelines.synthetic.campaign import paper_operating_points, write_synthetic_campaign

    ops = paper_operating_points().filter(pl.col("op") == "p5")
    camp = write_synthetic_campaign(
        tmp_path / "landing", ops, fuels=("DF100",), n_cycles=20, motored=False,
        write_index_to_tdc=True, log_duration_s=20, pressure_format="parquet",
        cylinder_imep_factors=FACTORS, sensor_errors=False,
    )  # fmt: skip
    truth = tomllib.loads((camp / "truth.toml").read_text())["measurements"]["p5_DF100"]
    campaign = read_campaign(camp)
    assert campaign.cylinder_layout is not None
    assert campaign.cylinder_layout.firing_order == tuple(ORDER)
    m = read_measurement(camp / "p5_DF100", campaign, require_logs=False)
    capture = read_pressure_capture(m, campaign)
    assert isinstance(capture, TimeDomainCapture)
    cycles = cylinder_pressure_cycles(
        capture, m, campaign, index_to_tdc_deg=campaign.index_to_tdc_deg or 0.0,
        config=CrankAngleConfig(min_cycles=15),
    )  # fmt: skip
    rows = {r["cylinder"]: r for r in cylinder_metric_rows(cycles, m, campaign)}
    assert rows[1]["imep_net_bar"] == pytest.approx(truth["imep_net_bar"], rel=3e-3)
    for k in FACTORS:
        assert rows[k]["imep_net_bar"] == pytest.approx(
            truth[f"cylinder_{k}_imep_net_bar"], rel=3e-3
        )


def test_default_demo_campaign_has_one_cylinder() -> None:
    """The demo's campaign is unchanged: no firing order, no extra channels by default."""
    import inspect

    from pipelines.synthetic.campaign import write_synthetic_campaign

    default = inspect.signature(write_synthetic_campaign).parameters["cylinder_imep_factors"]
    assert default.default is None


def test_synth_cli_cylinder_factors() -> None:
    from cyclebench.cmd_synth import parse_cylinder_factors

    assert parse_cylinder_factors("3=0.95, 4=1.04,2=0.9") == {3: 0.95, 4: 1.04, 2: 0.9}
    assert parse_cylinder_factors("") == {}
    for bad in ("3", "x=1.0", "3=abc", "3=0"):
        with pytest.raises(ValueError, match="--cylinders"):
            parse_cylinder_factors(bad)


def test_a_wrong_offset_shows_in_that_cylinder_only(tmp_path: Path, bench) -> None:
    """Cylinder 3 stated 2 deg late: its IMEP leaves the truth by far more than the 0.1 % the
    right offset gives (TDC errors cost several % of IMEP per degree); the others are unmoved."""
    cap, p_int, imep_mean_bar = bench
    camp = _campaign(
        tmp_path, "firing_order = [1, 3, 4, 2]", '[cylinders]\ntdc_offset_deg = {"3" = 182.0}\n'
    )
    campaign, m = _measurement(camp, cap, p_int, "parquet")
    capture = read_pressure_capture(m, campaign)
    assert isinstance(capture, TimeDomainCapture)
    cycles = cylinder_pressure_cycles(
        capture, m, campaign, index_to_tdc_deg=INDEX_TO_TDC,
        config=CrankAngleConfig(resolution_deg=0.5, min_cycles=20),
    )  # fmt: skip
    rows = {r["cylinder"]: r for r in cylinder_metric_rows(cycles, m, campaign)}
    assert abs(rows[3]["imep_net_bar"] / (FACTORS[3] * imep_mean_bar) - 1.0) > 0.02
    assert rows[4]["imep_net_bar"] == pytest.approx(FACTORS[4] * imep_mean_bar, rel=1e-3)
