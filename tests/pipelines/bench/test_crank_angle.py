"""Crank-angle conversion: known-answer round trips (tests/signals.py), faults, TDC and pegging."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from signals import (
    AJM,
    KnownCapture,
    constant_speed_sample_angle_deg,
    cycle_pressure_bar,
    expected_complete_cycles,
    known_capture,
    pulse_for_psi,
    write_campaign,
    write_measurement_toml,
)

from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.contract import Campaign, Measurement, read_campaign, read_measurement
from pipelines.bench.crank_angle import (
    pressure_cycles_from_ca_capture,
    pressure_cycles_from_capture,
)
from pipelines.bench.cycles import required_sampling_rate_hz
from pipelines.bench.encoder import decode_encoder, encoder_edge_positions, sample_crank_angle_deg
from pipelines.bench.readers import CrankAngleCapture, TimeDomainCapture
from pipelines.bench.tdc import (
    _parabola_peak,
    ca_tdc_shift_from_motored,
    combine_tdc_estimates,
    tdc_from_motored_capture,
)
from pipelines.core.errors import BenchDataError
from pipelines.core.geometry import cylinder_volume_m3

SMALL = CrankAngleConfig(min_cycles=10, drift_compensation="none")
"""Each cycle pegged by its own offset alone: these tests compare single cycles between captures
that differ by a flagged cycle, and the drift trend (fitted over the valid cycles) would move every
cycle's ramp by its scatter, ~1e-4 bar; the drift compensation has its own tests below."""
TDC_TOL_DEG = 0.1
PEG_TOL_BAR = 0.05


def _env(
    tmp_path: Path, mode: str = "fired", speed_rpm: float = 1690.0, **campaign_kw
) -> tuple[Measurement, Campaign]:
    cdir = write_campaign(tmp_path / "landing" / "c1", **campaign_kw)
    mdir = write_measurement_toml(cdir / "m1", mode=mode, speed_rpm=speed_rpm)
    (mdir / "pressure.tdms").write_bytes(b"x")
    campaign = read_campaign(cdir)
    return read_measurement(mdir, campaign, require_logs=False), campaign


def _td(cap: KnownCapture) -> TimeDomainCapture:
    return TimeDomainCapture(
        Path("known.tdms"),
        cap.sample_interval_s,
        0.0,
        cap.pressure,
        cap.encoder_a,
        cap.encoder_z,
    )


def _shift_deg(crank: np.ndarray, measured: np.ndarray, truth: np.ndarray) -> float:
    """Least-squares angle shift d with measured(theta) ~ truth(theta + d) (linearised)."""
    dp = np.gradient(truth, crank)
    return float(np.sum((measured - truth) * dp) / np.sum(dp * dp))


@pytest.fixture(scope="module")
def fired() -> KnownCapture:
    return known_capture(n_cycles=16.5)


@pytest.fixture(scope="module")
def motored() -> KnownCapture:
    return known_capture(
        n_cycles=16.5, fired=False, peak_shift_deg=0.7, index_to_tdc_deg=123.45, start_deg=-100
    )


def test_edge_positions_are_sub_sample_exact() -> None:
    # linear ramps crossing 2.5 V at known fractional positions
    true = np.array([10.3, 25.75, 40.0, 55.5])
    s = np.arange(70, dtype=np.float64)
    x = np.zeros_like(s)
    for e in true:  # ramp of 1 V per sample through 2.5 V at e, then held high for 6 samples
        seg = (s >= e - 3) & (s < e + 6)
        x[seg] = np.clip(2.5 + (s[seg] - e), 0.0, 5.0)
    np.testing.assert_allclose(encoder_edge_positions(x, 2.5), true, atol=1e-12)


def test_hysteresis_rejects_chatter_on_slow_edges() -> None:
    """A slow edge with noise crosses the mid threshold several times: without hysteresis each
    crossing is an edge; the Schmitt trigger keeps one per pulse, at the last mid crossing."""
    rng = np.random.default_rng(0)
    period, n_pulses = 60, 50
    s = np.arange(period * n_pulses, dtype=np.float64)
    ramp = np.clip(((s % period) - 5.0) / 20.0, 0.0, 1.0)  # 20-sample rise through mid at 15
    ramp[(s % period) >= 40] = 0.0
    x = 5.0 * ramp + 0.3 * rng.standard_normal(s.size)
    plain = encoder_edge_positions(x, 2.5)
    schmitt = encoder_edge_positions(x, 2.5, hysteresis=1.0)
    assert plain.size > n_pulses
    assert schmitt.size == n_pulses
    # timing within the noise: 0.3 V noise on a 0.25 V/sample ramp is ~1.2 samples rms
    np.testing.assert_allclose(schmitt - period * np.arange(n_pulses), 15.0, atol=3.5)


def test_angle_for_every_sample_follows_the_rippled_crank(fired: KnownCapture) -> None:
    dec = decode_encoder(fired.encoder_a, fired.encoder_z, 360)
    ang = sample_crank_angle_deg(dec, fired.pressure.size)
    ok = np.isfinite(ang)
    # angle 0 = first index pulse, which lies index_to_tdc before a TDC (psi = 0 mod 360)
    psi_first_index = math.ceil((fired.psi_deg[0] + 87.3) / 360.0) * 360.0 - 87.3
    err = ang[ok] + psi_first_index - fired.psi_deg[ok]
    assert np.abs(err).max() < 0.01
    # while the constant-speed shortcut is off by the ripple (eps/2 rad ~ 0.57 deg)
    cs = constant_speed_sample_angle_deg(fired.encoder_z)
    ok2 = np.isfinite(cs)
    assert np.abs(cs[ok2] + psi_first_index - fired.psi_deg[ok2]).max() > 0.3


@pytest.mark.parametrize("start_deg", [-500.0, -140.0, 10.0])
def test_fired_round_trip_tdc_pegging_mean(tmp_path: Path, start_deg: float) -> None:
    cap = known_capture(n_cycles=12.5, start_deg=start_deg)
    m, c = _env(tmp_path)
    pc = pressure_cycles_from_capture(_td(cap), m, c, config=SMALL)
    truth = cycle_pressure_bar(pc.crank_deg)
    n = expected_complete_cycles(cap)
    assert n >= 11 and pc.n_cycles == n and pc.valid.all()
    assert pc.cycles_bar.shape == (n, 7200) and pc.crank_deg[0] == -360.0
    assert pc.crank_deg[-1] == pytest.approx(359.9)
    # TDC: the mean cycle is not shifted against the injected one
    assert abs(_shift_deg(pc.crank_deg, pc.mean_bar, truth)) < TDC_TOL_DEG / 10
    # pegging: the offset removed is the injected sensor offset
    assert pc.peg_offset_bar == pytest.approx(-cap.offset_bar, abs=PEG_TOL_BAR)
    # the mean is within the noise level of the injected cycle
    noise_of_mean = cap.noise_bar / math.sqrt(pc.n_cycles)
    assert np.sqrt(np.mean((pc.mean_bar - truth) ** 2)) < 1.5 * noise_of_mean
    assert np.abs(pc.mean_bar - truth).max() < 6 * noise_of_mean
    # cycle-to-cycle std = the sensor noise, seen through linear interpolation between two samples
    # (variance factor f^2 + (1 - f)^2, mean 2/3 over the sub-sample position f)
    assert np.sqrt(np.mean(pc.std_bar**2)) == pytest.approx(
        cap.noise_bar * math.sqrt(2 / 3), rel=0.1
    )
    assert pc.diagnostics["pegged_bdc_pressure_bar"] == pytest.approx(1.12, abs=PEG_TOL_BAR)
    assert pc.diagnostics["speed_rpm_measured"] == pytest.approx(1690.0, rel=1e-3)


def test_paper_rate_150_cycles_default_config(tmp_path: Path) -> None:
    """p1 of Table 4 (1315 rpm, 72 kHz, 0.11 deg/sample) with the default 150-cycle minimum."""
    cap = known_capture(speed_rpm=1315, fs_hz=72_000, n_cycles=151.5, ripple=0.03)
    m, c = _env(tmp_path, speed_rpm=1315.0)
    pc = pressure_cycles_from_capture(_td(cap), m, c)
    truth = cycle_pressure_bar(pc.crank_deg)
    assert pc.n_cycles == expected_complete_cycles(cap) == 151
    assert abs(_shift_deg(pc.crank_deg, pc.mean_bar, truth)) < TDC_TOL_DEG / 10
    assert np.sqrt(np.mean((pc.mean_bar - truth) ** 2)) < 1.5 * cap.noise_bar / math.sqrt(
        pc.n_cycles
    )
    with pytest.raises(BenchDataError) as err:
        pressure_cycles_from_capture(_td(cap), m, c, config=CrankAngleConfig(min_cycles=152))
    assert err.value.rule == "too-few-cycles"


def test_required_sampling_rate_reproduces_table4() -> None:
    table4 = {1315: 72e3, 1350: 73e3, 1375: 75e3, 1650: 90e3, 1690: 92e3, 1726: 94e3, 2280: 124e3}
    rpm = np.array(list(table4))
    np.testing.assert_allclose(
        required_sampling_rate_hz(rpm, 0.11), list(table4.values()), rtol=0.01
    )


def test_sampling_rate_too_low_is_refused(tmp_path: Path) -> None:
    m, c = _env(tmp_path)
    cap = known_capture(n_cycles=12.5, fs_hz=60_000.0)  # 0.17 deg per sample
    with pytest.raises(BenchDataError) as err:
        pressure_cycles_from_capture(_td(cap), m, c, config=SMALL)
    assert err.value.rule == "sampling-rate-too-low"
    # the same capture is fine for a 0.2 deg grid
    pc = pressure_cycles_from_capture(
        _td(cap), m, c, config=CrankAngleConfig(min_cycles=10, resolution_deg=0.2)
    )
    assert pc.crank_deg.size == 3600
    with pytest.raises(BenchDataError) as err:  # fewer than 4 samples per encoder period
        decode_encoder(
            cap.encoder_a, cap.encoder_z, 360, config=CrankAngleConfig(min_samples_per_pulse=6.0)
        )
    assert err.value.rule == "sampling-rate-too-low"


@pytest.mark.parametrize(("fault", "rule_text"), [("drop", "missing pulse"), ("extra", "extra")])
def test_encoder_fault_flags_exactly_its_cycle(
    tmp_path: Path, fired: KnownCapture, fault: str, rule_text: str
) -> None:
    m, c = _env(tmp_path)
    clean = pressure_cycles_from_capture(_td(fired), m, c, config=SMALL)
    # a pulse in the middle of the 6th cycle (cycle starts at firing TDC - 360)
    start_psi = math.ceil(fired.psi_deg[0] / 720.0) * 720.0
    psi = start_psi + 5 * 720.0 + 100.0
    pulse = pulse_for_psi(fired, psi)
    kw = {"drop_pulses": (pulse,)} if fault == "drop" else {"extra_pulses": (pulse,)}
    bad = known_capture(n_cycles=16.5, **kw)
    pc = pressure_cycles_from_capture(_td(bad), m, c, config=SMALL)
    assert pc.cycles_bar.shape == clean.cycles_bar.shape
    flagged = np.flatnonzero(~pc.valid)
    assert flagged.size == 1
    k = int(flagged[0])
    assert rule_text in pc.flag_reasons[k]
    # every other cycle is unchanged (not shifted): identical to the clean capture
    keep = pc.valid
    np.testing.assert_allclose(pc.cycles_bar[keep], clean.cycles_bar[keep], atol=1e-9)
    assert pc.n_cycles == clean.n_cycles - 1
    assert pc.diagnostics["encoder_faults"] == 1


def test_fault_cycle_is_the_one_holding_the_pulse(tmp_path: Path, fired: KnownCapture) -> None:
    m, c = _env(tmp_path)
    clean = pressure_cycles_from_capture(_td(fired), m, c, config=SMALL)
    # find the true psi of the first complete cycle's TDC from the clean decode
    dec = decode_encoder(fired.encoder_a, fired.encoder_z, 360)
    psi_first_index = math.ceil((fired.psi_deg[0] + 87.3) / 360.0) * 360.0 - 87.3
    parity = int(clean.diagnostics["firing_parity"])
    first_tdc_psi = psi_first_index + 87.3 + 360.0 * parity
    if first_tdc_psi - 360.0 < psi_first_index:
        first_tdc_psi += 720.0
    assert dec.n_revolutions > 20
    for k in (2, 7):
        pulse = pulse_for_psi(fired, first_tdc_psi + 720.0 * k - 200.0)
        pc = pressure_cycles_from_capture(
            _td(known_capture(n_cycles=16.5, drop_pulses=(pulse,))), m, c, config=SMALL
        )
        assert np.flatnonzero(~pc.valid).tolist() == [k]


def test_several_faults_flag_exactly_their_cycles(tmp_path: Path, fired: KnownCapture) -> None:
    """Three missing pulses in a row, two extra pulses, and a missing plus an extra pulse in one
    revolution (count right, timing wrong): exactly those three cycles are left out."""
    m, c = _env(tmp_path)
    clean = pressure_cycles_from_capture(_td(fired), m, c, config=SMALL)
    psi_first_index = math.ceil((fired.psi_deg[0] + 87.3) / 360.0) * 360.0 - 87.3
    first_tdc = psi_first_index + 87.3 + 360.0 * int(clean.diagnostics["firing_parity"])
    first_tdc += 720.0 * math.ceil((psi_first_index - (first_tdc - 360.0)) / 720.0)
    while first_tdc - 360.0 - 720.0 >= fired.psi_deg[0] + 1.0:  # cycles before the first index
        first_tdc -= 720.0

    def pulse(k: int, offset: float) -> int:
        return pulse_for_psi(fired, first_tdc + 720.0 * k + offset)

    drops = (pulse(3, 100.0), pulse(3, 101.0), pulse(3, 102.0), pulse(8, -50.0))
    extras = (pulse(5, -200.0), pulse(5, -150.0), pulse(8, -40.0))
    bad = known_capture(n_cycles=16.5, drop_pulses=drops, extra_pulses=extras)
    pc = pressure_cycles_from_capture(_td(bad), m, c, config=SMALL)
    dec = decode_encoder(bad.encoder_a, bad.encoder_z, 360)
    assert (np.diff(dec.edge_angle_deg) > 0).all()
    assert np.flatnonzero(~pc.valid).tolist() == [3, 5, 8]
    np.testing.assert_allclose(pc.cycles_bar[pc.valid], clean.cycles_bar[pc.valid], atol=1e-9)


def test_fault_before_the_first_index_pulse(tmp_path: Path) -> None:
    """Edges before the first index pulse are counted backward from it; a fault there cannot be
    re-anchored, so the cycle holding it (the first one here) is flagged, the rest unchanged."""
    m, c = _env(tmp_path)
    # the first cycle starts at psi = -360, before the first index pulse at psi = -87.3
    cap = known_capture(n_cycles=12.5, start_deg=-365.0)
    clean = pressure_cycles_from_capture(_td(cap), m, c, config=SMALL)
    bad = known_capture(n_cycles=12.5, start_deg=-365.0, drop_pulses=(pulse_for_psi(cap, -300.0),))
    pc = pressure_cycles_from_capture(_td(bad), m, c, config=SMALL)
    assert pc.cycles_bar.shape == clean.cycles_bar.shape
    assert np.flatnonzero(~pc.valid).tolist() == [0]
    assert "before the first index pulse" in pc.flag_reasons[0]
    np.testing.assert_allclose(pc.cycles_bar[1:], clean.cycles_bar[1:], atol=1e-9)


def test_wrong_pulse_count_and_missing_index_are_refused(tmp_path: Path) -> None:
    cap720 = known_capture(n_cycles=12.5, ppr=720, fs_hz=200_000.0)
    with pytest.raises(BenchDataError) as err:
        decode_encoder(cap720.encoder_a, cap720.encoder_z, 360)
    assert err.value.rule == "encoder-pulse-count"
    assert "720" in str(err.value)
    cap = known_capture(n_cycles=12.5)
    z = np.zeros_like(cap.encoder_z)
    z[1000:1005] = 5.0  # one index pulse only
    with pytest.raises(BenchDataError) as err:
        decode_encoder(cap.encoder_a, z, 360)
    assert err.value.rule == "missing-index-pulse"
    m, c = _env(tmp_path, ppr=180)
    with pytest.raises(BenchDataError) as err:
        pressure_cycles_from_capture(_td(cap), m, c, config=SMALL)
    assert err.value.rule == "encoder-pulse-count"


def test_one_missing_index_pulse_loses_nothing(tmp_path: Path, fired: KnownCapture) -> None:
    m, c = _env(tmp_path)
    clean = pressure_cycles_from_capture(_td(fired), m, c, config=SMALL)
    z = fired.encoder_z.copy()
    edges = encoder_edge_positions(z, 2.5)
    lo, hi = int(edges[6]) - 30, int(edges[6]) + 30
    z[lo:hi] = 0.0
    cap = KnownCapture(**{**fired.__dict__, "encoder_z": z})
    pc = pressure_cycles_from_capture(_td(cap), m, c, config=SMALL)
    assert pc.valid.all()
    np.testing.assert_allclose(pc.cycles_bar, clean.cycles_bar, atol=1e-9)


def test_tdc_not_found_without_offset(tmp_path: Path, fired: KnownCapture) -> None:
    m, c = _env(tmp_path, index_to_tdc_deg=None)
    with pytest.raises(BenchDataError) as err:
        pressure_cycles_from_capture(_td(fired), m, c, config=SMALL)
    assert err.value.rule == "tdc-not-found"


def test_tdc_from_motored_with_configured_loss_angle(tmp_path: Path, motored: KnownCapture) -> None:
    m, c = _env(tmp_path, mode="motored", index_to_tdc_deg=None, loss_angle_deg=0.7)
    est = tdc_from_motored_capture(_td(motored), m, c)
    assert est.loss_angle_method.startswith("configured")
    assert est.index_to_tdc_deg == pytest.approx(123.45, abs=TDC_TOL_DEG)
    assert est.peak_after_index_deg == pytest.approx(123.45 - 0.7, abs=TDC_TOL_DEG)
    assert est.n_cycles >= 15
    # peak of the model: p_man (V_bdc/V_c)^n, pegged at BDC
    assert est.peak_pressure_bar == pytest.approx(1.12 * 18.0**1.35, rel=0.002)
    # the motored-derived TDC then references the cycles: peak 0.7 deg before TDC
    pc = pressure_cycles_from_capture(
        _td(motored), m, c, index_to_tdc_deg=est.index_to_tdc_deg, config=SMALL
    )
    peak, _, _ = _parabola_peak(pc.crank_deg, pc.mean_bar, 2.0)
    assert peak == pytest.approx(-0.7, abs=TDC_TOL_DEG)
    assert combine_tdc_estimates([est, est]) == pytest.approx(est.index_to_tdc_deg)
    wrap = [est.__class__(**{**est.__dict__, "index_to_tdc_deg": v}) for v in (359.95, 0.05)]
    assert combine_tdc_estimates(wrap) == pytest.approx(0.0, abs=1e-9) or combine_tdc_estimates(
        wrap
    ) == pytest.approx(360.0, abs=1e-9)


def test_constant_speed_shortcut_fails_tdc_tolerance(motored: KnownCapture) -> None:
    """The same peak search on angles from index pulses at constant speed misses TDC."""
    ang = constant_speed_sample_angle_deg(motored.encoder_z)
    ok = np.isfinite(ang)
    grid = np.arange(0.0, 720.0, 0.1)
    starts = np.arange(0.0, ang[ok].max() - 720.0, 720.0)
    mean = np.mean([np.interp(s + grid, ang[ok], motored.pressure[ok]) for s in starts], axis=0)
    peak, _, _ = _parabola_peak(grid, mean, 2.0)
    shortcut_index_to_tdc = (peak + 0.7) % 360.0
    assert abs(shortcut_index_to_tdc - 123.45) > 3 * TDC_TOL_DEG


def test_estimated_loss_angle_against_the_bench_engine_model() -> None:
    """The recording's own loss angle (heat-release shaping with Hohenberg's shape) against the
    synthetic bench's closed-cycle model (Woschni wall heat, its own gas properties): the peak of
    the model's trace precedes its TDC by the true loss angle."""
    from pipelines.bench.loss_angle import estimate_loss_angle
    from pipelines.core.thermodynamics import trapped_mass_kg
    from pipelines.synthetic.engine_model import (
        GasExchange,
        full_cycle_grid_deg,
        simulate_full_cycle_pressure_pa,
        thermodynamic_loss_angle_deg,
    )

    phi = full_cycle_grid_deg(0.1)
    v_bdc = float(cylinder_volume_m3(AJM, -180.0))
    for rpm, p_man in ((1315.0, 1.05e5), (2280.0, 1.4e5)):
        gx = GasExchange(
            intake_pressure_pa=p_man, exhaust_pressure_pa=1.05 * p_man, intake_temperature_k=303.15
        )
        p = simulate_full_cycle_pressure_pa(AJM, rpm, gx, np.zeros(phi.size)).pressure_pa
        true = thermodynamic_loss_angle_deg(phi, p)
        near = np.abs(phi) <= 40.0
        est = estimate_loss_angle(
            phi[near], p[near], AJM, speed_rpm=rpm,
            trapped_mass_kg=trapped_mass_kg(p_man, v_bdc, 303.15),
        )  # fmt: skip
        assert 0.05 < true < 0.5
        assert est.loss_angle_deg == pytest.approx(true, abs=0.05)
        assert est.tdc_deg == pytest.approx(0.0, abs=0.05)


def test_estimated_path_used_without_configured_loss_angle(
    tmp_path: Path, motored: KnownCapture
) -> None:
    """The known-answer motored capture is a polytropic without heat loss, peaking 0.7 deg before
    its TDC: its own estimate finds its TDC at its peak (no heat loss, no loss angle), so the
    campaign's value is what places TDC there; without it the estimate is used and says so."""
    m, c = _env(tmp_path, mode="motored", index_to_tdc_deg=None)
    est = tdc_from_motored_capture(_td(motored), m, c)
    assert est.loss_angle_source == "estimated"
    assert est.loss_angle_method.startswith("heat-release shaping")
    assert est.loss_angle_deg == est.loss_angle_estimated_deg
    assert est.index_to_tdc_deg == pytest.approx(est.peak_after_index_deg + est.loss_angle_deg)
    assert abs(est.loss_angle_deg) < 0.1
    m, c = _env(tmp_path, mode="motored", index_to_tdc_deg=None, loss_angle_deg=0.7)
    given = tdc_from_motored_capture(_td(motored), m, c)
    assert given.loss_angle_source == "campaign" and given.loss_angle_deg == 0.7
    assert given.loss_angle_estimated_deg == pytest.approx(est.loss_angle_deg)


def test_polytropic_two_point_pegging(tmp_path: Path, fired: KnownCapture) -> None:
    m, c = _env(tmp_path)
    cfg = CrankAngleConfig(min_cycles=10, pegging="polytropic", polytropic_exponent=1.35)
    pc = pressure_cycles_from_capture(_td(fired), m, c, config=cfg)
    assert pc.peg_offset_bar == pytest.approx(-fired.offset_bar, abs=PEG_TOL_BAR)
    assert pc.diagnostics["pegging"] == "polytropic"
    # a wrong exponent biases it: the method is sensitive, as expected
    wrong = CrankAngleConfig(min_cycles=10, pegging="polytropic", polytropic_exponent=1.25)
    pw = pressure_cycles_from_capture(_td(fired), m, c, config=wrong)
    assert abs(pw.peg_offset_bar + fired.offset_bar) > PEG_TOL_BAR


def test_crank_angle_domain_capture_tdc_and_pegging(tmp_path: Path) -> None:
    step = 0.5
    rec = -360.0 + step * np.arange(1440)
    shift = 1.3  # the recorder's 0 lies 1.3 deg before true TDC: true TDC at recorded +1.3
    rng = np.random.default_rng(3)
    motored = np.stack(
        [cycle_pressure_bar(rec - shift, fired=False, peak_shift_deg=0.7) for _ in range(20)]
    )
    fired = np.stack([cycle_pressure_bar(rec - shift) for _ in range(20)])
    offset = -2.5
    motored += offset + 0.02 * rng.standard_normal(motored.shape)
    fired += offset + 0.02 * rng.standard_normal(fired.shape)
    m, c = _env(tmp_path, mode="motored", index_to_tdc_deg=None, loss_angle_deg=0.7)
    est = ca_tdc_shift_from_motored(CrankAngleCapture(Path("mot.csv"), rec, motored), m, c)
    assert est.index_to_tdc_deg == pytest.approx(shift, abs=TDC_TOL_DEG)
    # the fired capture under a fired measurement (under the motored one it is refused:
    # implausible-motored-peak, tests/pipelines/bench/test_plausibility.py)
    m, c = _env(tmp_path / "fired", index_to_tdc_deg=None, loss_angle_deg=0.7)
    pc = pressure_cycles_from_ca_capture(
        CrankAngleCapture(Path("fired.csv"), rec, fired),
        m,
        c,
        tdc_shift_deg=est.index_to_tdc_deg,
        config=CrankAngleConfig(min_cycles=20),
    )
    truth = cycle_pressure_bar(pc.crank_deg)
    assert pc.crank_deg.size == 7200
    assert abs(_shift_deg(pc.crank_deg, pc.mean_bar, truth)) < TDC_TOL_DEG
    assert pc.peg_offset_bar == pytest.approx(-offset, abs=PEG_TOL_BAR)
    with pytest.raises(BenchDataError) as err:
        pressure_cycles_from_ca_capture(
            CrankAngleCapture(Path("fired.csv"), rec, fired), m, c, config=CrankAngleConfig()
        )
    assert err.value.rule == "too-few-cycles"


def test_config_validation() -> None:
    with pytest.raises(ValueError):
        CrankAngleConfig(resolution_deg=0.7)
    with pytest.raises(ValueError):
        CrankAngleConfig(pegging="guess")
    assert CrankAngleConfig().grid_deg.size == 7200
    assert CrankAngleConfig().deg_per_sample_limit == pytest.approx(0.125)


# ----------------------------------------------------------------------------- synthetic bench


@pytest.fixture(scope="module")
def synth_campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One OP (p5 of Table 4), DF100 and DF80 plus its motored recording, 12 cycles each; the loss
    angle written into campaign.toml and an ideal sensor (offset, noise and ADC only): a round trip
    of the decoding."""
    import polars as pl

    from pipelines.synthetic.campaign import write_synthetic_campaign

    ops = pl.DataFrame(
        {
            "op": ["p5"],
            "engine_speed_rpm": [1690.0],
            "engine_torque_nm": [71.0],
            "sampling_frequency_khz": [92.0],
        }
    )
    out = tmp_path_factory.mktemp("synth")
    return write_synthetic_campaign(
        out, ops, fuels=("DF100", "DF80"), n_cycles=12, seed=11, write_loss_angle=True,
        sensor_errors=False,
    )  # fmt: skip


def test_synthetic_bench_round_trip(synth_campaign: Path) -> None:
    """TDC from the motored recording within 0.1 deg of the truth file, pegging within 0.05 bar
    of the injected sensor offset, mean cycle within the noise of the injected mean."""
    import dataclasses

    import polars as pl

    from pipelines.bench.contract import discover_measurements
    from pipelines.bench.readers import read_pressure_capture
    from pipelines.synthetic.campaign import read_truth

    truth = read_truth(synth_campaign)
    truth_cycles = pl.read_parquet(synth_campaign / "truth_cycles.parquet")
    campaign = read_campaign(synth_campaign)
    assert campaign.index_to_tdc_deg is None and campaign.loss_angle_deg is not None
    cfg = CrankAngleConfig(min_cycles=8)
    found = discover_measurements(synth_campaign.parent)
    meas = {m.name: read_measurement(m, campaign) for _, m in found}
    assert set(meas) == {"motored_1690", "p5_DF100", "p5_DF80"}
    caps = {n: read_pressure_capture(m, campaign) for n, m in meas.items()}
    mot = meas["motored_1690"]
    est = tdc_from_motored_capture(caps[mot.name], mot, campaign, config=cfg)
    true_tdc = truth["campaign"]["index_to_tdc_deg"]
    assert est.index_to_tdc_deg == pytest.approx(true_tdc, abs=TDC_TOL_DEG)
    # the recording's own loss angle instead of the configured one also meets the tolerance
    no_loss = dataclasses.replace(campaign, loss_angle_deg=None)
    est2 = tdc_from_motored_capture(caps[mot.name], mot, no_loss, config=cfg)
    assert est2.index_to_tdc_deg == pytest.approx(true_tdc, abs=TDC_TOL_DEG)
    idx = combine_tdc_estimates([est])
    for name, m in meas.items():
        t = truth["measurements"][name]
        pc = pressure_cycles_from_capture(caps[name], m, campaign, index_to_tdc_deg=idx, config=cfg)
        assert pc.valid.all() and pc.n_cycles >= t["n_complete_cycles"] - 1
        # mean crank speed from the edges (the motion's wander is 0.15 %)
        assert pc.diagnostics["speed_rpm_measured"] == pytest.approx(t["speed_mean_rpm"], rel=3e-3)
        assert pc.peg_offset_bar == pytest.approx(-t["sensor_offset_bar"], abs=PEG_TOL_BAR)
        assert pc.diagnostics["pegged_bdc_pressure_bar"] == pytest.approx(
            t["pressure_at_intake_bdc_bar"], abs=PEG_TOL_BAR
        )
        ref = truth_cycles.filter(pl.col("measurement") == name)
        np.testing.assert_allclose(ref["crank_deg"].to_numpy(), pc.crank_deg, atol=1e-9)
        err = pc.mean_bar - ref["pressure_bar"].to_numpy()
        # noise of the mean plus the cycle-to-cycle variation of a cycle more or less
        assert np.sqrt(np.mean(err**2)) < 2 * t["sensor_noise_bar"] / math.sqrt(pc.n_cycles)
        assert abs(_shift_deg(pc.crank_deg, pc.mean_bar, ref["pressure_bar"].to_numpy())) < 0.02


def test_synthetic_capture_in_three_forms_gives_identical_cycles(
    tmp_path_factory: pytest.TempPathFactory,
) -> None:
    """The synthetic bench's TDMS, CSV and Parquet writers of the same seeded capture, read by
    these readers, give bit-identical cycles."""
    import polars as pl

    from pipelines.bench.readers import read_pressure_capture
    from pipelines.synthetic.campaign import read_truth, write_synthetic_campaign

    ops = pl.DataFrame(
        {
            "op": ["p7"],
            "engine_speed_rpm": [2280.0],
            "engine_torque_nm": [145.0],
            "sampling_frequency_khz": [124.0],
        }
    )
    cfg = CrankAngleConfig(min_cycles=8)
    cycles = {}
    for fmt in ("tdms", "csv", "parquet"):
        out = tmp_path_factory.mktemp(fmt)
        cdir = write_synthetic_campaign(
            out, ops, fuels=("DF70",), n_cycles=10, seed=5, pressure_format=fmt, motored=False
        )
        campaign = read_campaign(cdir)
        m = read_measurement(cdir / "p7_DF70", campaign)
        assert m.pressure_file.name == f"pressure.{fmt}"
        tdc = read_truth(cdir)["campaign"]["index_to_tdc_deg"]
        pc = pressure_cycles_from_capture(
            read_pressure_capture(m, campaign), m, campaign, index_to_tdc_deg=tdc, config=cfg
        )
        cycles[fmt] = pc.cycles_bar
    assert cycles["tdms"].shape[0] >= 8
    np.testing.assert_array_equal(cycles["csv"], cycles["tdms"])
    np.testing.assert_array_equal(cycles["parquet"], cycles["tdms"])


# ----------------------------------------------------------------------------- drift compensation

DRIFT_BAR_PER_S = 0.5
"""Ten times the synthetic bench's drift sd: 0.035 bar per cycle at 1690 rpm, 0.6 bar over the
capture."""


def _drifted(cap: KnownCapture, drift_bar: np.ndarray) -> KnownCapture:
    return dataclasses.replace(cap, pressure=cap.pressure + drift_bar)


def _net_imep_bar(pc) -> float:
    """Net IMEP of the mean cycle by the trapezoidal rule over p dV (Heywood Eq. 2.19)."""
    volume = cylinder_volume_m3(AJM, pc.crank_deg)
    p = np.append(pc.mean_bar, pc.mean_bar[0])
    v = np.append(volume, volume[0])
    return float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(v)) / AJM.displacement_m3)


def test_a_linear_zero_drift_is_compensated(tmp_path: Path, fired: KnownCapture) -> None:
    """A linear drift of the sensor zero moves every cycle's pegging offset by its rate per cycle:
    the offsets' trend is fitted and its ramp taken out within each cycle, so the pegged cycles
    of the drifting capture are those of the clean one (the trend is linear in the data), but
    for the crank's 2 % speed ripple: a drift linear in time is not quite linear in angle within
    a cycle, and that part (of the order of the ripple times the drift per cycle) stays. Each
    cycle's level alone leaves the whole ramp in: the mean cycle then differs by the drift from
    the pegging angle on, and its net IMEP by the ramp's work."""
    m, c = _env(tmp_path)
    t_s = np.arange(fired.pressure.size) * fired.sample_interval_s
    drifted = _drifted(fired, DRIFT_BAR_PER_S * t_s)
    linear = CrankAngleConfig(min_cycles=10)
    clean = pressure_cycles_from_capture(_td(fired), m, c, config=linear)
    compensated = pressure_cycles_from_capture(_td(drifted), m, c, config=linear)
    per_cycle_bar = DRIFT_BAR_PER_S * 720.0 / (6.0 * fired.speed_rpm)
    np.testing.assert_allclose(
        compensated.cycles_bar,
        clean.cycles_bar,
        atol=0.02 * per_cycle_bar / 10,  # ripple 0.02
    )
    assert compensated.diagnostics["peg_drift_bar_per_cycle"] - clean.diagnostics[
        "peg_drift_bar_per_cycle"
    ] == pytest.approx(-per_cycle_bar, rel=1e-3)
    plain = pressure_cycles_from_capture(_td(drifted), m, c, config=SMALL)
    plain_clean = pressure_cycles_from_capture(_td(fired), m, c, config=SMALL)
    gap = np.abs(plain.mean_bar - plain_clean.mean_bar).max()
    # pegged at intake BDC (-180 deg): the ramp has grown by 540/720 of a cycle's drift at +360
    assert gap == pytest.approx(0.75 * per_cycle_bar, rel=0.02)
    imep_error = _net_imep_bar(compensated) / _net_imep_bar(clean) - 1.0
    plain_error = _net_imep_bar(plain) / _net_imep_bar(plain_clean) - 1.0
    assert abs(plain_error) > 1e-3
    assert abs(imep_error) < abs(plain_error) / 50


def test_a_curved_drift_is_reduced_and_no_drift_costs_nothing(
    tmp_path: Path, fired: KnownCapture
) -> None:
    """A drift that slows along the capture (an amplifier's exponential approach, the same end
    value as the linear one) is not a ramp: its trend is taken out, the curvature within a cycle
    stays; the mean cycle is closer to the clean one than with each cycle's level alone. Without
    any drift the fitted trend is the offsets' scatter, and the compensation moves the mean cycle
    by far less than the sensor noise."""
    m, c = _env(tmp_path)
    t_s = np.arange(fired.pressure.size) * fired.sample_interval_s
    tau_s = t_s[-1] / 2
    curved = DRIFT_BAR_PER_S * t_s[-1] * (1 - np.exp(-t_s / tau_s)) / (1 - np.exp(-2.0))
    drifted = _drifted(fired, curved)
    linear = CrankAngleConfig(min_cycles=10)
    clean = pressure_cycles_from_capture(_td(fired), m, c, config=linear)
    plain_clean = pressure_cycles_from_capture(_td(fired), m, c, config=SMALL)
    err_linear = np.abs(
        pressure_cycles_from_capture(_td(drifted), m, c, config=linear).mean_bar - clean.mean_bar
    ).max()
    err_plain = np.abs(
        pressure_cycles_from_capture(_td(drifted), m, c, config=SMALL).mean_bar
        - plain_clean.mean_bar
    ).max()
    assert err_linear < 0.25 * err_plain
    assert np.abs(clean.mean_bar - plain_clean.mean_bar).max() < 0.1 * fired.noise_bar
