"""Combustion noise against hand-made traces of known spectrum, the A-weighting against its
standard's table, the ringing intensity by hand."""

import numpy as np
import pytest
from signals import AJM, cycle_pressure_bar

from pipelines.combustion.noise import (
    a_weighting_db,
    combustion_noise_db,
    energy_mean_db,
    peak_temperature_k,
    pressure_rise_rate_bar_per_ms,
    ringing_intensity_mw_per_m2,
)

PHI = -360.0 + 0.1 * np.arange(7200)


def test_a_weighting_matches_iec_61672_table():
    # IEC 61672-1:2013 Table 3, at the exact base-10 mid-band frequencies 1000 x 10^(k/10) Hz of
    # the nominal 31.5 ... 16,000 Hz (the table rounds to 0.1 dB)
    f = 1000.0 * 10.0 ** (np.arange(-15, 13, 3) / 10.0)
    table = [-39.4, -26.2, -16.1, -8.6, -3.2, 0.0, 1.2, 1.0, -1.1, -6.6]
    np.testing.assert_allclose(a_weighting_db(f), table, atol=0.1)


def test_pure_tone_gives_its_known_level():
    speed = 1200.0  # one cycle = 0.1 s, harmonics every 10 Hz
    t = (PHI + 360.0) / (6.0 * speed)
    a_pa = 1000.0  # 10 mbar amplitude: rms 707 Pa -> 20 log10(707.1 / 20e-6) = 150.97 dB
    expected = 20.0 * np.log10(a_pa / np.sqrt(2.0) / 20e-6)
    for f in (1000.0, 100.0):
        p = 50e5 + a_pa * np.sin(2.0 * np.pi * f * t)
        lin = combustion_noise_db(PHI, p, speed, attenuation=None, a_weighting=False)
        assert float(lin) == pytest.approx(expected, abs=1e-6)
        aw = combustion_noise_db(PHI, p, speed, attenuation=None)
        assert float(aw) == pytest.approx(expected + float(a_weighting_db(f)), abs=1e-6)
    # two tones of equal amplitude: +3.01 dB
    p2 = a_pa * (np.sin(2 * np.pi * 1000.0 * t) + np.sin(2 * np.pi * 2000.0 * t))
    lin2 = combustion_noise_db(PHI, p2, speed, attenuation=None, a_weighting=False)
    assert float(lin2) == pytest.approx(expected + 10 * np.log10(2), abs=1e-6)


def test_attenuation_table_adds_in_db_and_levels_rise_with_combustion():
    speed = 1200.0
    t = (PHI + 360.0) / (6.0 * speed)
    p = 1000.0 * np.sin(2.0 * np.pi * 1000.0 * t)
    table = ((10.0, 100_000.0), (-60.0, -60.0))
    lin = combustion_noise_db(PHI, p, speed, attenuation=None, a_weighting=False)
    att = combustion_noise_db(PHI, p, speed, attenuation=table, a_weighting=False)
    assert float(att) == pytest.approx(float(lin) - 60.0, abs=1e-9)
    soft = cycle_pressure_bar(PHI, bump_bar=20.0) * 1e5
    hard = soft + 15e5 * np.exp(-(((PHI - 2.0) / 1.5) ** 2))  # a sharp premixed spike
    levels = combustion_noise_db(PHI, np.stack([soft, hard]), speed)
    assert levels[1] > levels[0] + 5.0
    assert energy_mean_db([80.0, 80.0]) == pytest.approx(80.0)
    assert energy_mean_db([80.0, 70.0]) == pytest.approx(10 * np.log10((1 + 0.1) / 2) + 80.0)


def test_pressure_rise_rate_and_ringing_by_hand():
    # 5 bar/deg at 1800 rpm = 5 x 10.8 deg/ms = 54 bar/ms
    assert float(pressure_rise_rate_bar_per_ms(5.0, 1800.0)) == pytest.approx(54.0)
    # RI = (0.05e-3 s x 54e8 Pa/s)^2 / (2 1.35 100e5 Pa) sqrt(1.35 287.05 2000 K) / 1e6
    ri = ringing_intensity_mw_per_m2(54.0, 100.0, 2000.0)
    by_hand = (0.05e-3 * 54e8) ** 2 / (2 * 1.35 * 100e5) * np.sqrt(1.35 * 287.05 * 2000.0) / 1e6
    assert float(ri) == pytest.approx(by_hand, rel=1e-12)
    assert 2.0 < float(ri) < 3.0  # 2.38 MW/m^2: below the 5 MW/m^2 knock limit


def test_peak_temperature_of_a_polytropic_cycle():
    # motored polytrope p V^1.35 = const from -180: T V^0.35 = const, peak at TDC
    p = cycle_pressure_bar(PHI, fired=False) * 1e5
    t = peak_temperature_k(PHI, p, AJM, ivc_temperature_k=320.0, ivc_deg=-140.0)
    from pipelines.core.geometry import cylinder_volume_m3

    v_ivc, v_tdc = cylinder_volume_m3(AJM, [-140.0, 0.0])
    assert float(t) == pytest.approx(320.0 * (v_ivc / v_tdc) ** 0.35, rel=1e-6)


def test_ringing_of_the_indicating_metrics_uses_the_analysis_t_ivc_by_hand():
    """indicating_metrics' ringing intensity from the given T_ivc (the trapped charge's, 330 K
    here, not a 303 K intake): Tmax = T_ivc max(p V) / (p_ivc V_ivc) and Eng's RI by hand from
    the per-cycle dp/dphi max and pmax; 303 K instead would read Tmax 8 % and RI 4 % low."""
    from pipelines.combustion.indicating import indicating_metrics
    from pipelines.core.geometry import cylinder_volume_m3

    p = np.stack([cycle_pressure_bar(PHI, fired=True) * 1e5] * 2)
    per_cycle = {
        "soc_deg": np.array([-5.0, -5.0]),
        "soc_main_deg": np.array([-5.0, -5.0]),
        "dpdphi_max_bar_per_deg": np.array([4.0, 4.0]),
        "pmax_bar": p.max(axis=-1) / 1e5,
        "imep_gross_bar": np.array([8.0, 8.0]),
        "imep_net_bar": np.array([7.8, 7.8]),
        "ca50_deg": np.array([8.0, 8.0]),
    }
    mean = {k: float(v[0]) for k, v in per_cycle.items()}
    out = indicating_metrics(
        PHI, p, per_cycle, mean, AJM, speed_rpm=2000.0, ivc_temperature_k=330.0, fired=True
    )
    v = cylinder_volume_m3(AJM, PHI)
    sel = (PHI >= -140.0) & (PHI <= 130.0)
    i_ivc = int(np.argmin(np.abs(PHI + 140.0)))
    t_max = 330.0 * float(np.max(p[0, sel] * v[sel])) / (p[0, i_ivc] * v[i_ivc])
    assert out.per_cycle["peak_temperature_k"][0] == pytest.approx(t_max, rel=1e-12)
    dpdt_pa_per_s = 4.0 * 12.0 * 1e5 * 1e3  # 4 bar/deg x 12 deg/ms at 2000 rpm
    ri = (0.05e-3 * dpdt_pa_per_s) ** 2 / (2 * 1.35 * per_cycle["pmax_bar"][0] * 1e5)
    ri *= np.sqrt(1.35 * 287.05 * t_max) / 1e6
    assert out.per_cycle["ringing_intensity_mw_per_m2"][0] == pytest.approx(ri, rel=1e-12)
    assert out.summary["ringing_intensity_mw_per_m2"] == pytest.approx(ri, rel=1e-12)
    assert out.summary["combustion_noise_rel_db"] == out.summary["combustion_noise_db"]
