"""Synthetic bench campaign: the files follow docs/bench_data.md, the data agree with the truth
file and with independent laws (Eq. 19, carbon balance, Brettschneider lambda, the encoder's pulse
count), the paper's trends hold, runs are deterministic by seed, and the crank-speed ripple makes
a constant-speed angle conversion measurably wrong."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import polars as pl
import pytest
from nptdms import TdmsFile

from pipelines.bench.contract import read_campaign, read_measurement
from pipelines.core.fuels import DIESEL, fuel_properties
from pipelines.exhaust.emissions import exhaust_flow_from_air, lambda_brettschneider
from pipelines.synthetic.campaign import (
    TEMPLATE_PATH,
    paper_operating_points,
    read_truth,
    write_synthetic_campaign,
)
from pipelines.synthetic.engine_model import thermodynamic_loss_angle_deg
from pipelines.synthetic.signals import crank_motion_from_truth

OPS = paper_operating_points().filter(pl.col("op").is_in(["p1", "p7"]))
FUELS = ("DF100", "DF70")
N_CYCLES = 6


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("landing")
    return write_synthetic_campaign(out, OPS, fuels=FUELS, seed=7, n_cycles=N_CYCLES)


@pytest.fixture(scope="module")
def truth(campaign: Path) -> dict:
    return read_truth(campaign)


def _rising_crossings_s(v: np.ndarray, dt: float, threshold: float = 2.5) -> np.ndarray:
    i = np.flatnonzero((v[:-1] < threshold) & (v[1:] >= threshold))
    return (i + (threshold - v[i]) / (v[i + 1] - v[i])) * dt


def _tdms(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    f = TdmsFile.read(path)
    g = f["capture"]
    dt = g["pressure"].properties["wf_increment"]
    return g["pressure"][:], g["encoder_a"][:], g["encoder_z"][:], dt


def test_layout_and_toml_follow_the_contract(campaign: Path, truth: dict) -> None:
    names = sorted(p.name for p in campaign.iterdir() if p.is_dir())
    assert names == sorted(
        [f"{o}_{f}" for o in ("p1", "p7") for f in FUELS] + ["motored_1315", "motored_2280"]
    )
    camp = read_campaign(campaign)
    assert camp.cylinders == 4 and camp.pulses_per_rev == 360
    assert camp.geometry.bore_m == pytest.approx(0.0795)
    assert camp.geometry.conrod_m == pytest.approx(0.144)
    assert camp.index_to_tdc_deg is None  # default: TDC from the motored recordings
    assert camp.loss_angle_deg is None  # default: the analysis estimates its own
    assert truth["campaign"]["loss_angle_deg_written"] == -1.0
    assert truth["campaign"]["loss_angle_truth_deg"] == pytest.approx(
        np.mean(
            [truth["measurements"][m]["loss_angle_deg"] for m in ("motored_1315", "motored_2280")]
        ),
        abs=1e-3,
    )
    assert set(camp.fuels) == set(FUELS)
    for name in names:
        m = read_measurement(campaign / name, camp)
        t = truth["measurements"][name]
        assert m.mode == t["mode"] and m.op == t["op"]
        if m.mode == "fired":
            assert m.fuel == name.split("_")[1]
            assert m.emissions_file is not None and m.fuel_scales_file is not None
            assert m.intake_manifold_pressure_bar == pytest.approx(
                t["intake_manifold_pressure_bar_true"], abs=1e-4
            )
        else:
            assert m.torque_nm == 0 and m.fuel is None
    # the truth file lives beside the campaign, never inside a measurement
    assert (campaign / "truth.toml").is_file() and (campaign / "truth_cycles.parquet").is_file()


def test_tdms_as_ni_writes_it_with_360_pulses_per_index(campaign: Path, truth: dict) -> None:
    for name in ("p7_DF100", "motored_1315"):
        f = TdmsFile.read(campaign / name / "pressure.tdms")
        g = f["capture"]
        # the contract's channels, and the optional injector current
        names = ["pressure", "encoder_a", "encoder_z", "injection"]
        assert [c.name for c in g.channels()] == names
        t = truth["measurements"][name]
        fs = 1.0 / t["sample_interval_s"]
        for ch in g.channels():
            assert ch.properties["wf_increment"] == pytest.approx(1.0 / fs, rel=1e-12)
            assert ch.properties["wf_start_offset"] == 0.0
            assert len(ch) == t["n_samples"]
        assert g["pressure"].properties["unit_string"] == "bar"
        p, a, z, dt = _tdms(campaign / name / "pressure.tdms")
        assert np.all(np.isfinite(p))
        assert 0.0 < a.min() < 0.3 and 4.7 < a.max() < 5.2  # TTL volts
        ra, rz = _rising_crossings_s(a, dt), _rising_crossings_s(z, dt)
        counts = np.diff(np.searchsorted(ra, rz))
        assert counts.size >= 2 * N_CYCLES and np.all(counts == 360)
        # enough complete cycles, and the capture lasts what the sampling rate says
        assert t["n_complete_cycles"] >= N_CYCLES + 1
        cycles = len(p) * dt * t["speed_mean_rpm"] / 120.0
        assert N_CYCLES + 1.5 < cycles < N_CYCLES + 2.5


def test_encoder_edges_and_pressure_follow_the_true_crank_motion(
    campaign: Path, truth: dict
) -> None:
    """Round trip: index edges at theta = -index_to_tdc (mod 360) on the true motion, and the
    intake-stroke pressure equals the truth minus the sensor offset within the sensor noise."""
    name = "p1_DF100"
    t = truth["measurements"][name]
    motion = crank_motion_from_truth(t)
    p, _a, z, dt = _tdms(campaign / name / "pressure.tdms")
    z_times = _rising_crossings_s(z, dt)
    theta_z = motion.angle_deg(z_times)
    expected = -truth["campaign"]["index_to_tdc_deg"]
    err = (theta_z - expected + 180.0) % 360.0 - 180.0
    # edges found by linear interpolation of the sampled tanh edge: well below a sample (0.11 deg)
    assert np.max(np.abs(err)) < 0.03
    theta = motion.angle_deg(np.arange(p.size) * dt)
    local = theta - 720.0 * np.floor((theta + 360.0) / 720.0)
    cyc = pl.read_parquet(campaign / "truth_cycles.parquet").filter(pl.col("measurement") == name)
    ref = np.interp(local, cyc["crank_deg"].to_numpy(), cyc["pressure_bar"].to_numpy())
    intake = (local > -330.0) & (local < -200.0)
    resid = p[intake] - t["sensor_offset_bar"] - ref[intake]
    assert abs(resid.mean()) < 0.005
    assert resid.std() == pytest.approx(t["sensor_noise_bar"], rel=0.15)


def test_constant_speed_conversion_is_measurably_wrong_near_tdc(
    campaign: Path, truth: dict
) -> None:
    """Angles by constant speed between index pulses miss firing TDC by > 0.1 deg (ripple)."""
    for name in ("p1_DF100", "p7_DF70", "motored_1315", "motored_2280"):
        t = truth["measurements"][name]
        motion = crank_motion_from_truth(t)
        _p, _a, z, dt = _tdms(campaign / name / "pressure.tdms")
        z_times = _rising_crossings_s(z, dt)
        z_theta = -truth["campaign"]["index_to_tdc_deg"] + 360.0 * np.round(
            (motion.angle_deg(z_times) + truth["campaign"]["index_to_tdc_deg"]) / 360.0
        )
        tdc = 720.0 * np.arange(math.ceil(z_theta[0] / 720.0), math.floor(z_theta[-1] / 720.0) + 1)
        tdc_times = motion.time_of_angle_s(tdc)
        j = np.searchsorted(z_times, tdc_times) - 1
        frac = (tdc_times - z_times[j]) / (z_times[j + 1] - z_times[j])
        theta_const = z_theta[j] + 360.0 * frac
        errors = np.abs(theta_const - tdc)
        assert errors.size >= N_CYCLES
        assert errors.mean() > 0.1, name
        # and the true motion itself reproduces the edges (it is the reference, not a fit)
        assert np.allclose(motion.angle_deg(tdc_times), tdc, atol=1e-9)


def test_fuel_flows_sr_and_scales_agree(campaign: Path, truth: dict) -> None:
    lpg = fuel_properties("LPG", {"propane": 0.4, "butane": 0.6})
    for name in ("p1_DF100", "p1_DF70", "p7_DF70"):
        t = truth["measurements"][name]
        m_d, m_g = t["diesel_g_per_s"], t["gas_g_per_s"]
        sr = 100 * m_g * lpg.lhv_j_per_kg / (m_d * DIESEL.lhv_j_per_kg + m_g * lpg.lhv_j_per_kg)
        assert sr == pytest.approx(t["sr_pct"], abs=1e-9)  # Eq. 19
        assert abs(t["sr_pct"] - t["sr_nominal_pct"]) < 1.5
        # fuel power = heat released / combustion efficiency
        power = t["gross_heat_j_per_cycle"] * 4 * t["speed_set_rpm"] / 120.0
        assert m_d * DIESEL.lhv_j_per_kg / 1e3 + m_g * lpg.lhv_j_per_kg / 1e3 == pytest.approx(
            power / t["combustion_efficiency"], rel=1e-9
        )
        scales = pl.read_csv(campaign / name / "fuel_scales.csv")
        assert scales.columns == ["time_s", "diesel_g", "gas_g"]
        ts = scales["time_s"].to_numpy()
        slope_d = -np.polyfit(ts, scales["diesel_g"].to_numpy(), 1)[0]
        slope_g = -np.polyfit(ts, scales["gas_g"].to_numpy(), 1)[0]
        assert slope_d == pytest.approx(m_d, rel=0.01)
        if name.endswith("DF100"):
            assert scales["gas_g"].n_unique() == 1
        else:
            assert slope_g == pytest.approx(m_g, rel=0.02)


def test_emissions_close_the_carbon_balance_and_lambda(campaign: Path, truth: dict) -> None:
    """Independent of the writer's atom balance: the emissions module's exhaust flow (40 CFR
    1065.655) and Brettschneider lambda from the logged concentrations."""
    lpg = fuel_properties("LPG", {"propane": 0.4, "butane": 0.6})
    for name in ("p1_DF100", "p1_DF70", "p7_DF100", "p7_DF70"):
        t = truth["measurements"][name]
        em = pl.read_csv(campaign / name / "emissions.csv")
        assert em.columns[:5] == ["time_s", "nox_ppm", "co_ppm", "co2_pct", "o2_pct"]
        mean = {c: float(em[c].mean()) for c in em.columns}
        m_d, m_g = t["diesel_g_per_s"], t["gas_g_per_s"]
        from pipelines.core.fuels import blend_properties

        blend = blend_properties(m_d, m_g, DIESEL, lpg if m_g > 0 else None)
        n_c_in = (m_d + m_g) * blend.carbon_mass_fraction / 12.0107
        exh = exhaust_flow_from_air(mean["air_g_per_s"], m_d + m_g, blend)
        x_c = mean["co2_pct"] * 1e-2 + (mean["co_ppm"] + mean["hc_ppm"]) * 1e-6
        assert exh.dry_mol_per_s * x_c / n_c_in == pytest.approx(1.0, abs=0.015)
        lam = lambda_brettschneider(
            mean["co2_pct"], mean["o2_pct"], mean["co_ppm"], mean["hc_ppm"], mean["nox_ppm"],
            blend.h_to_c, blend.o_to_c,
        )  # fmt: skip
        assert float(lam) == pytest.approx(t["lambda"], rel=0.03)
        assert 1.3 < t["lambda"] < 6.0


def test_paper_trends_with_lpg_and_load(campaign: Path, truth: dict) -> None:
    cyc = pl.read_parquet(campaign / "truth_cycles.parquet")

    def peak_nhrr(name: str) -> float:
        return float(cyc.filter(pl.col("measurement") == name)["net_hrr_j_per_deg"].max())

    def max_rise_bar_per_deg(name: str) -> float:
        c = cyc.filter(pl.col("measurement") == name)
        return float(np.max(np.diff(c["pressure_bar"].to_numpy()) / 0.1))

    def log_mean(name: str, col: str) -> float:
        return float(pl.read_csv(campaign / name / "emissions.csv")[col].mean())

    for op in ("p1", "p7"):
        d, g = f"{op}_DF100", f"{op}_DF70"
        assert log_mean(g, "nox_ppm") < 0.85 * log_mean(d, "nox_ppm")
        assert log_mean(g, "co_ppm") > 1.5 * log_mean(d, "co_ppm")
        assert log_mean(g, "co2_pct") == pytest.approx(log_mean(d, "co2_pct"), rel=0.08)
        assert log_mean(g, "o2_pct") == pytest.approx(log_mean(d, "o2_pct"), rel=0.05)
        # NOx and CO follow from the bench's physics (Zeldovich on a cooler, later flame; the
        # unburned gas), no longer imposed. The heat-release shape is no longer imposed either:
        # the gas burnt in the diesel's zone adds to the main event, so the paper's lower peak
        # NHRR with LPG (Section 5.1) need not hold (measured 13.8 vs 13.4 J/deg at one OP)
    # more load and speed: more NHRR and NOx
    assert peak_nhrr("p7_DF100") > 1.5 * peak_nhrr("p1_DF100")
    assert log_mean("p7_DF100", "nox_ppm") > 2 * log_mean("p1_DF100", "nox_ppm")
    # the averaged cycle's IMEP is what the torque needs: BMEP + FMEP
    for name in ("p1_DF100", "p7_DF70"):
        t = truth["measurements"][name]
        bmep = 4 * np.pi * t["torque_nm"] / (4 * 0.25 * np.pi * 0.0795**2 * 0.0955) / 1e5
        assert t["bmep_bar"] == pytest.approx(bmep, rel=1e-9)
        assert t["imep_net_model_bar"] == pytest.approx(t["bmep_bar"] + t["fmep_bar"], rel=1e-3)
        assert t["imep_net_bar"] == pytest.approx(t["imep_net_model_bar"], rel=0.03)
        assert 0.38 < t["indicated_efficiency_net"] < 0.47


def test_motored_truth_loss_angle_matches_its_trace(campaign: Path, truth: dict) -> None:
    cyc = pl.read_parquet(campaign / "truth_cycles.parquet")
    for name in ("motored_1315", "motored_2280"):
        t = truth["measurements"][name]
        c = cyc.filter(pl.col("measurement") == name)
        loss = thermodynamic_loss_angle_deg(c["crank_deg"].to_numpy(), c["pressure_bar"].to_numpy())
        assert loss == pytest.approx(t["loss_angle_deg"], abs=0.03)
        assert 0.05 < t["loss_angle_deg"] < 1.5
        assert t["pressure_at_intake_bdc_bar"] == pytest.approx(
            t["intake_manifold_pressure_bar_true"], abs=1e-9
        )


def test_deterministic_by_seed(tmp_path: Path) -> None:
    one = OPS.filter(pl.col("op") == "p1")
    kw = {"fuels": ("DF80",), "n_cycles": 2, "motored": False}
    a = write_synthetic_campaign(tmp_path / "a", one, seed=11, **kw)
    b = write_synthetic_campaign(tmp_path / "b", one, seed=11, **kw)
    c = write_synthetic_campaign(tmp_path / "c", one, seed=12, **kw)
    for rel in ("p1_DF80/pressure.tdms", "p1_DF80/emissions.csv", "p1_DF80/fuel_scales.csv"):
        assert (a / rel).read_bytes() == (b / rel).read_bytes()
        assert (a / rel).read_bytes() != (c / rel).read_bytes()
    assert (a / "truth.toml").read_text() == (b / "truth.toml").read_text()
    assert (a / "truth.toml").read_text() != (c / "truth.toml").read_text()


def test_every_pressure_form_holds_the_same_capture(tmp_path: Path) -> None:
    one = OPS.filter(pl.col("op") == "p7")
    kw = {"fuels": ("DF100",), "n_cycles": 2, "motored": False, "seed": 5}
    dirs = {
        fmt: write_synthetic_campaign(tmp_path / fmt, one, pressure_format=fmt, **kw)
        for fmt in ("tdms", "csv", "parquet", "ca_csv")
    }
    p, a, z, dt = _tdms(dirs["tdms"] / "p7_DF100" / "pressure.tdms")
    pq = pl.read_parquet(dirs["parquet"] / "p7_DF100" / "pressure.parquet")
    csv = pl.read_csv(dirs["csv"] / "p7_DF100" / "pressure.csv")
    injection = TdmsFile.read(dirs["tdms"] / "p7_DF100" / "pressure.tdms")["capture"]["injection"][
        :
    ]
    for frame in (pq, csv):  # the same numbers, bit for bit (CSV: shortest round-trip repr)
        assert frame.columns == ["time_s", "pressure", "encoder_a", "encoder_z", "injection"]
        np.testing.assert_array_equal(frame["injection"].to_numpy(), injection)
        np.testing.assert_allclose(np.diff(frame["time_s"].to_numpy()), dt, rtol=1e-6)
        np.testing.assert_array_equal(frame["pressure"].to_numpy(), p)
        np.testing.assert_array_equal(frame["encoder_a"].to_numpy().astype(a.dtype), a)
        np.testing.assert_array_equal(frame["encoder_z"].to_numpy().astype(z.dtype), z)
    ca = pl.read_csv(dirs["ca_csv"] / "p7_DF100" / "pressure_ca.csv")
    assert ca.columns[0] == "crank_deg" and ca.columns[1] == "cycle_1"
    phi = ca["crank_deg"].to_numpy()
    assert phi[0] == -360.0 and np.allclose(np.diff(phi), 0.1) and phi[-1] == pytest.approx(359.9)
    t = tomllib.loads((dirs["ca_csv"] / "truth.toml").read_text())["measurements"]["p7_DF100"]
    assert ca.width - 1 == t["n_complete_cycles"]
    mean = ca.drop("crank_deg").to_numpy().mean(axis=1)
    cyc = pl.read_parquet(dirs["ca_csv"] / "truth_cycles.parquet")
    # as the sensor reads it: the gain error and the thermal shock of its truth
    ref = (1.0 + t["sensor_gain_error_pct"] / 100.0) * cyc["pressure_bar"].to_numpy()
    ref = ref + cyc["sensor_thermal_shock_bar"].to_numpy()
    np.testing.assert_allclose(mean, ref, atol=5 * 0.03 / np.sqrt(ca.width - 1) + 1e-4)


def test_volt_unit_and_written_index_offset(tmp_path: Path) -> None:
    one = OPS.filter(pl.col("op") == "p1")
    camp = write_synthetic_campaign(
        tmp_path, one, fuels=("DF100",), n_cycles=1, motored=False, pressure_unit="V",
        write_index_to_tdc=True, write_loss_angle=True,
    )  # fmt: skip
    c = read_campaign(camp)
    t = read_truth(camp)
    assert c.loss_angle_deg == t["campaign"]["loss_angle_deg_written"]
    assert c.loss_angle_deg == pytest.approx(t["campaign"]["loss_angle_truth_deg"], abs=1e-3)
    assert c.pressure_unit == "V" and c.bar_per_volt == 20.0
    assert c.index_to_tdc_deg == pytest.approx(t["campaign"]["index_to_tdc_deg"], abs=1e-4)
    p, *_ = _tdms(camp / "p1_DF100" / "pressure.tdms")
    assert 0.0 < p.max() < 5.0  # ~50 bar at 20 bar/V


def test_bad_arguments_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="pressure_format"):
        write_synthetic_campaign(tmp_path, OPS, pressure_format="hdf5")
    with pytest.raises(ValueError, match="unknown fuels"):
        write_synthetic_campaign(tmp_path, OPS, fuels=("DF50",))
    with pytest.raises(ValueError, match="lacks columns"):
        write_synthetic_campaign(tmp_path, OPS.drop("sampling_frequency_khz"))
    with pytest.raises(ValueError, match="op ids"):
        write_synthetic_campaign(tmp_path, OPS.with_columns(op=pl.lit("p 1")))
    (tmp_path / "golf4-ajm-synthetic").mkdir()
    (tmp_path / "golf4-ajm-synthetic" / "campaign.toml").write_text("# a real campaign\n")
    with pytest.raises(FileExistsError):
        write_synthetic_campaign(tmp_path, OPS, n_cycles=1)


def test_cli_synth_from_an_operating_points_file(tmp_path: Path) -> None:
    from cyclebench.cli import main

    ops_file = tmp_path / "ops.parquet"
    OPS.filter(pl.col("op") == "p7").write_parquet(ops_file)
    rc = main(
        ["synth", "--out", str(tmp_path / "landing"), "--seed", "3", "--cycles", "1",
         "--format", "parquet", "--operating-points", str(ops_file), "--fuels", "DF90", "--quiet"]
    )  # fmt: skip
    assert rc == 0
    camp = tmp_path / "landing" / "golf4-ajm-synthetic"
    assert (camp / "p7_DF90" / "pressure.parquet").is_file()
    assert (camp / "motored_2280" / "measurement.toml").is_file()
    assert read_truth(camp)["campaign"]["seed"] == 3


def test_the_pipeline_decodes_the_bench_to_its_truth(campaign: Path, truth: dict) -> None:
    """Integration with the readers (pipelines.bench.readers / crank_angle): TDC from the motored
    recordings within 0.1 deg of the truth, pegging within 0.05 bar, mean cycle within noise."""
    from pipelines.bench.config import CrankAngleConfig
    from pipelines.bench.crank_angle import pressure_cycles_from_capture
    from pipelines.bench.readers import read_pressure_capture
    from pipelines.bench.tdc import combine_tdc_estimates, tdc_from_motored_capture

    cfg = CrankAngleConfig(min_cycles=N_CYCLES)
    camp = read_campaign(campaign)
    estimates = []
    for name in ("motored_1315", "motored_2280"):
        m = read_measurement(campaign / name, camp)
        estimates.append(
            tdc_from_motored_capture(read_pressure_capture(m, camp), m, camp, config=cfg)
        )
    offset = combine_tdc_estimates(estimates)
    true_offset = truth["campaign"]["index_to_tdc_deg"] % 360.0
    assert abs((offset - true_offset + 180.0) % 360.0 - 180.0) < 0.1
    # no loss angle in campaign.toml: each recording's own estimate against the bench's truth
    for name, est in zip(("motored_1315", "motored_2280"), estimates, strict=True):
        assert est.loss_angle_source == "estimated"
        true_loss = truth["measurements"][name]["loss_angle_truth_deg"]
        print(f"{name}: loss angle {est.loss_angle_deg:.3f} deg, truth {true_loss:.3f} deg")
        assert est.loss_angle_deg == pytest.approx(true_loss, abs=0.2)
    cyc = pl.read_parquet(campaign / "truth_cycles.parquet")
    for name in ("p1_DF70", "p7_DF100"):
        t = truth["measurements"][name]
        m = read_measurement(campaign / name, camp)
        # the true index angle: an estimated loss angle 0.1 deg off moves the steepest rise by 1 bar
        pc = pressure_cycles_from_capture(
            read_pressure_capture(m, camp), m, camp, index_to_tdc_deg=true_offset, config=cfg
        )
        assert pc.n_cycles >= N_CYCLES
        assert pc.peg_offset_bar == pytest.approx(-t["sensor_offset_bar"], abs=0.05)
        mine = cyc.filter(pl.col("measurement") == name)
        ref = mine["pressure_bar"].to_numpy()
        # as the sensor reads it (gain error, thermal shock), pegged at intake BDC as the truth
        read = (1.0 + t["sensor_gain_error_pct"] / 100.0) * ref
        read = read + mine["sensor_thermal_shock_bar"].to_numpy()
        bdc = np.abs(pc.crank_deg + 180.0) <= 5.0
        d = pc.mean_bar - (read + ref[bdc].mean() - read[bdc].mean())
        # outside combustion: sensor noise / sqrt(cycles) (+ ADC step); near TDC cycle-to-cycle
        # variation of slightly different cycle sets adds a little
        quiet = np.abs(pc.crank_deg) > 60.0
        assert np.sqrt(np.mean(d[quiet] ** 2)) < 2.0 * t["sensor_noise_bar"] / np.sqrt(pc.n_cycles)
        assert np.abs(d).max() < 0.3  # bar, at the steepest combustion rise, few cycles


def test_clustered_speeds_share_one_motored_recording(tmp_path: Path) -> None:
    ops = pl.DataFrame(
        {
            "op": ["a", "b"],
            "engine_speed_rpm": [1315.2, 1314.9],
            "engine_torque_nm": [22.0, 60.0],
            "sampling_frequency_khz": [72.0, 72.0],
        }
    )
    camp = write_synthetic_campaign(tmp_path, ops, fuels=("DF100",), n_cycles=1)
    assert sorted(p.name for p in camp.iterdir() if p.is_dir()) == [
        "a_DF100",
        "b_DF100",
        "motored_1315",
    ]


def test_conrod_is_an_input_of_the_template(tmp_path: Path) -> None:
    text = TEMPLATE_PATH.read_text().replace("conrod_mm = 144.0", "conrod_mm = 150.0")
    assert "conrod_mm = 150.0" in text
    template = tmp_path / "engine.toml"
    template.write_text(text)
    one = OPS.filter(pl.col("op") == "p1")
    kw = {"fuels": ("DF100",), "n_cycles": 1, "seed": 2}
    a = write_synthetic_campaign(tmp_path / "a", one, template_path=template, **kw)
    b = write_synthetic_campaign(tmp_path / "b", one, **kw)
    assert read_campaign(a).geometry.conrod_m == pytest.approx(0.150)
    # a longer rod dwells longer near TDC: the motored loss angle is not the same number
    la = read_truth(a)["measurements"]["motored_1315"]["loss_angle_deg"]
    lb = read_truth(b)["measurements"]["motored_1315"]["loss_angle_deg"]
    assert la != pytest.approx(lb, abs=1e-4)


def test_written_on_helper_processes_the_campaign_is_the_same_bytes(tmp_path: Path) -> None:
    kw = {"fuels": FUELS, "n_cycles": 2, "seed": 5}
    one = write_synthetic_campaign(tmp_path / "one", OPS, **kw)
    two = write_synthetic_campaign(tmp_path / "two", OPS, workers=2, **kw)

    def files(camp: Path) -> dict[str, bytes]:
        return {str(p.relative_to(camp)): p.read_bytes() for p in camp.rglob("*") if p.is_file()}

    a, b = files(one), files(two)
    assert len(a) > 20 and sorted(a) == sorted(b)
    assert [name for name in a if a[name] != b[name]] == []
