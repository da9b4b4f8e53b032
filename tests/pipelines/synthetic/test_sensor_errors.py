"""The synthetic bench's pressure-sensor errors (pipelines.synthetic.sensors) and what each does to
the analysis: one OP (p7, the demo's highest load, DF100) written once per error alone, all other
draws the same (the errors have a random stream of their own), through the pipeline's decoding,
pegging and heat release; each error's effect on IMEP, CA50 and the total heat is measured against
the ideal sensor's run, bounded, and detected where the analysis has a check for it (the
polytropic sensor diagnostics of pipelines.combustion.diagnostics)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl
import pytest

from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.contract import read_campaign, read_measurement
from pipelines.bench.crank_angle import pressure_cycles_from_capture
from pipelines.bench.readers import read_pressure_capture
from pipelines.combustion.diagnostics import EXPANSION_BAND, polytropic_diagnostics
from pipelines.combustion.heat_release import HeatReleaseConfig
from pipelines.combustion.metrics import analyse_cycles, imep_bar
from pipelines.core.geometry import CylinderGeometry
from pipelines.synthetic import campaign as synthetic_campaign
from pipelines.synthetic.campaign import (
    paper_operating_points,
    read_truth,
    write_synthetic_campaign,
)
from pipelines.synthetic.sensors import (
    IDEAL_SENSOR,
    THERMAL_SHOCK_BAR_PER_KW,
    THERMAL_SHOCK_TIME_CONSTANT_S,
    SensorErrors,
    draw_sensor_errors,
    thermal_shock_bar,
)

N_CYCLES = 12
GEOMETRY = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)
OP = paper_operating_points().filter(pl.col("op") == "p7")
ERRORS = {
    "ideal": IDEAL_SENSOR,
    "gain": SensorErrors(0.003, 0.0, THERMAL_SHOCK_TIME_CONSTANT_S, 0.0),
    "thermal_shock": SensorErrors(
        0.0, THERMAL_SHOCK_BAR_PER_KW, THERMAL_SHOCK_TIME_CONSTANT_S, 0.0
    ),
    "uncooled_thermal_shock": SensorErrors(
        0.0, 8.0 * THERMAL_SHOCK_BAR_PER_KW, THERMAL_SHOCK_TIME_CONSTANT_S, 0.0
    ),
    "drift": SensorErrors(0.0, 0.0, THERMAL_SHOCK_TIME_CONSTANT_S, 0.1),
}


def _run(tmp: Path, errors: SensorErrors, monkeypatch: pytest.MonkeyPatch) -> dict:
    monkeypatch.setattr(synthetic_campaign, "draw_sensor_errors", lambda _rng: errors)
    camp_dir = write_synthetic_campaign(
        tmp, OP, fuels=("DF100",), seed=11, n_cycles=N_CYCLES, motored=False,
        write_index_to_tdc=True, injection=False,
    )  # fmt: skip
    camp = read_campaign(camp_dir)
    m = read_measurement(camp_dir / "p7_DF100", camp)
    pc = pressure_cycles_from_capture(
        read_pressure_capture(m, camp), m, camp, config=CrankAngleConfig(min_cycles=N_CYCLES)
    )
    truth = read_truth(camp_dir)["measurements"]["p7_DF100"]
    cfg = HeatReleaseConfig(ivc_temperature_k=float(truth.get("ivc_temperature_k", 340.0)))
    p_pa = pc.cycles_bar[pc.valid] * 1e5
    res = analyse_cycles(
        pc.crank_deg, p_pa, camp.geometry, speed_rpm=m.speed_rpm, config=cfg
    ).mean_cycle
    diag = polytropic_diagnostics(pc.crank_deg, p_pa.mean(axis=0), camp.geometry)
    return {
        "imep": res["imep_net_bar"],
        "ca50": res["ca50_deg"],
        "heat": res["total_hr_net_j"],
        "n_exp": float(diag["n_expansion"]),
        "n_comp": float(diag["n_compression"]),
        "peg_spread": float(np.ptp(pc.peg_offsets_bar)),
        "truth": truth,
        "truth_cycles": pl.read_parquet(camp_dir / "truth_cycles.parquet").filter(
            pl.col("measurement") == "p7_DF100"
        ),
    }


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    out = {}
    with pytest.MonkeyPatch.context() as mp:
        for name, err in ERRORS.items():
            out[name] = _run(tmp_path_factory.mktemp(name), err, mp)
    base = out["ideal"]
    for name, r in out.items():
        print(
            f"{name:24s} IMEP {100 * (r['imep'] / base['imep'] - 1):+.2f} %, "
            f"CA50 {r['ca50'] - base['ca50']:+.3f} deg, heat {100 * (r['heat'] / base['heat'] - 1):+.2f} %, "
            f"n_exp {r['n_exp']:.3f}, n_comp {r['n_comp']:.3f}, peg spread {r['peg_spread']:.3f} bar"
        )
    return out


def test_the_errors_are_drawn_per_measurement_and_written_as_truth(tmp_path: Path) -> None:
    ops = paper_operating_points().filter(pl.col("op").is_in(["p1", "p7"]))
    camp = write_synthetic_campaign(tmp_path, ops, fuels=("DF100",), seed=3, n_cycles=2)
    t = read_truth(camp)["measurements"]
    gains = {m: e["sensor_gain_error_pct"] for m, e in t.items()}
    assert len(set(gains.values())) == len(gains)  # one draw per measurement
    assert all(abs(g) < 1.5 for g in gains.values())  # N(0, 0.3 %): 5 sigma
    assert t["motored_1315"]["thermal_shock_peak_bar"] == 0.0  # no combustion, no shock
    # a few tenths of a bar at the highest load, less at light load
    assert -0.45 < t["p7_DF100"]["thermal_shock_peak_bar"] < -0.15
    assert t["p7_DF100"]["thermal_shock_peak_bar"] < t["p1_DF100"]["thermal_shock_peak_bar"] < 0
    again = read_truth(
        write_synthetic_campaign(tmp_path / "b", ops, fuels=("DF100",), seed=3, n_cycles=2)
    )
    assert again["measurements"]["p7_DF100"]["sensor_gain_error_pct"] == gains["p7_DF100"]
    cyc = pl.read_parquet(camp / "truth_cycles.parquet")
    assert "sensor_thermal_shock_bar" in cyc.columns


def test_thermal_shock_follows_the_heat_release_and_relaxes() -> None:
    """The lag of one heat-release pulse: zero before it, its minimum after the pulse's peak,
    back below 1 % of the minimum 5 time constants after the pulse, and k times the lagged heat
    flux in kW (its integral over time is k x the pulse's energy in kJ)."""
    step, rpm = 0.1, 2000.0
    phi = np.arange(-360.0, 1800.0, step)
    hrr = 50.0 * np.exp(-(((phi - 10.0) / 8.0) ** 2))
    err = draw_sensor_errors(np.random.default_rng(0))
    e = thermal_shock_bar(hrr, step, rpm, err)[0]
    tau_deg = 6 * rpm * THERMAL_SHOCK_TIME_CONSTANT_S
    assert np.all(e <= 0.0) and abs(e[phi < -40.0]).max() < 1e-9
    assert 10.0 < phi[np.argmin(e)] < 10.0 + tau_deg
    assert abs(e[phi > 40.0 + 5 * tau_deg]).max() < 0.01 * abs(e.min())
    seconds_per_deg = 1.0 / (6 * rpm)
    integral = e.sum() * step * seconds_per_deg  # bar s
    energy_kj = hrr.sum() * step / 1e3
    assert integral == pytest.approx(-err.thermal_shock_bar_per_kw * energy_kj, rel=1e-3)
    assert not np.any(thermal_shock_bar(hrr, step, rpm, IDEAL_SENSOR))


def test_gain_error_scales_imep_and_heat_and_leaves_ca50(runs: dict) -> None:
    """Pegged at BDC, a gain error g scales p - p_BDC: IMEP and the heat by g, CA50 unmoved; no
    check can see it from the pressure alone, the uncertainty budget's 0.5 % gain covers it."""
    base, r = runs["ideal"], runs["gain"]
    assert r["imep"] / base["imep"] - 1 == pytest.approx(0.003, abs=0.0005)
    assert r["heat"] / base["heat"] - 1 == pytest.approx(0.003, abs=0.001)
    assert r["ca50"] == pytest.approx(base["ca50"], abs=0.05)  # gamma(T) moves with p: 0.02


def test_thermal_shock_costs_imep_and_is_seen_on_expansion(runs: dict) -> None:
    """The nominal shock (about 0.2 bar at p7) lowers IMEP by about 1 % and the heat by about
    1.6 %, moves CA50 early by about 0.2 deg (the lost heat is late heat) and raises the expansion
    exponent, which no filter or pegging undoes; eight times it (an uncooled sensor, 1.6 bar)
    takes the exponent out of the diagnostics' band, which the nominal one stays in."""
    base, r, hot = runs["ideal"], runs["thermal_shock"], runs["uncooled_thermal_shock"]
    assert -0.02 < r["imep"] / base["imep"] - 1 < -0.003
    assert -0.03 < r["heat"] / base["heat"] - 1 < -0.005
    assert -0.4 < r["ca50"] - base["ca50"] < 0.0
    assert base["n_exp"] + 0.005 < r["n_exp"] < hot["n_exp"]
    assert EXPANSION_BAND[0] <= base["n_exp"] <= EXPANSION_BAND[1]
    assert hot["n_exp"] > EXPANSION_BAND[1]
    assert r["n_comp"] == pytest.approx(base["n_comp"], abs=0.002)  # before combustion: none


def test_charge_amplifier_drift_is_pegged_out(runs: dict) -> None:
    """A drift of 0.1 bar/s (twice the assumed sd) moves the per-cycle pegging offsets along the
    capture (their spread is the drift over it); the offsets' trend is taken out within each
    cycle (pipelines.bench.cycles.drift_ramp_bar), so IMEP, CA50 and heat are nearly unmoved."""
    base, r = runs["ideal"], runs["drift"]
    duration_s = (N_CYCLES + 2) * 120.0 / 2280.0
    assert r["peg_spread"] == pytest.approx(base["peg_spread"] + 0.1 * duration_s, abs=0.03)
    # the ramp within each cycle taken out by the drift compensation: 2.7e-4 of IMEP with each
    # cycle's pegging level alone (drift_compensation = "none"), 0.7e-5 with it
    assert abs(r["imep"] / base["imep"] - 1) < 5e-5
    assert abs(r["ca50"] - base["ca50"]) < 0.02
    assert abs(r["heat"] / base["heat"] - 1) < 0.003


def test_the_imep_error_is_the_sum_of_the_sensor_errors(runs: dict) -> None:
    """Against the bench's truth IMEP (the closed integral of its mean cylinder pressure over the
    same complete cycles, after blow-by: what the sensor sees), with the TDC written: the ideal
    sensor within 0.1 % (the crank-angle resampling, noise, ADC); with a gain error g, g; with a
    thermal shock (nominal or eight times it), the closed integral of the bench's own mean shock
    (truth_cycles) over dV; a drift adds nothing, its ramp within each cycle taken out by the
    drift compensation (with each cycle's level alone, the ramp's own integral): the net IMEP is
    linear in the reading and blind to its pegging, so each error adds exactly
    (benchmarks/accuracy_imep.py decomposes the demo so)."""
    errors = {}
    for name in ("ideal", "gain", "thermal_shock", "uncooled_thermal_shock", "drift"):
        r, t = runs[name], runs[name]["truth"]
        truth = float(t["imep_net_bar"])
        cyc = r["truth_cycles"].sort("crank_deg")
        phi = cyc["crank_deg"].to_numpy()
        shock = float(imep_bar(phi, cyc["sensor_thermal_shock_bar"].to_numpy() * 1e5, GEOMETRY))
        expected = truth * (1.0 + float(t["sensor_gain_error_pct"]) / 100.0) + shock
        assert r["imep"] / expected - 1.0 == pytest.approx(0.0, abs=0.001), name
        errors[name] = r["imep"] / truth - 1.0
    assert errors["uncooled_thermal_shock"] < -0.05  # -8 % of IMEP, still the sum within 0.1 %
