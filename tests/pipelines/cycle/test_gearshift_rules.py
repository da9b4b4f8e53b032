"""GTR 15 Annex 2 rules and Annex 1 §8-9 on small hand-made traces, where the expected gear and
clutch state follow from the text of the regulation (numbers worked out in the comments)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import polars as pl
import pytest

from pipelines.cycle.downscaling import (
    DOWNSCALING_PARAMETERS,
    downscale_trace,
    required_power_kw,
    round_half_up,
    scale_trace,
)
from pipelines.cycle.gearshift import corrections as gsc
from pipelines.cycle.gearshift import phases as gsp
from pipelines.cycle.gearshift.calculation import calculate_gearshift
from pipelines.cycle.gearshift.model import GearshiftOptions, GearshiftVehicle
from pipelines.cycle.gearshift.phases import classify_phases
from pipelines.cycle.gearshift.speeds import legacy_asm_pct, max_speed_and_gear, n95_high_rpm

WLTC = Path(__file__).resolve().parents[3] / "pipelines" / "data" / "wltc_cycles.csv"

# A 5-speed test vehicle: n_idle 800, n_rated 4000, P_rated 100 kW; P_wot rises linearly from
# 10 kW at 800 rpm to 100 kW at 4000 rpm and falls to 90 kW at 5000 rpm.
N_FL = np.arange(800.0, 5001.0, 200.0)
P_FL = np.where(N_FL <= 4000, 10 + 90 * (N_FL - 800) / 3200, 100 - 10 * (N_FL - 4000) / 1000)
NDV = np.array([110.0, 60.0, 40.0, 30.0, 24.0])
VEH = GearshiftVehicle(
    wltc_class="3b",
    rated_power_kw=100.0,
    rated_speed_rpm=4000.0,
    idle_speed_rpm=800.0,
    ndv_rpm_per_kmh=NDV,
    test_mass_kg=1500.0,
    mass_running_order_kg=1400.0,
    f0_n=150.0,
    f1_n_per_kmh=0.5,
    f2_n_per_kmh2=0.03,
    full_load_speed_rpm=N_FL,
    full_load_power_kw=P_FL,
)
NO_DSC = GearshiftOptions(do_dsc=False)


def _trip() -> np.ndarray:
    """10 s standstill, +1.5 km/h/s to 60 km/h, 60 s at 60, -2 km/h/s to 0, 10 s standstill."""
    return np.concatenate(
        [
            np.zeros(10),
            np.arange(1, 41) * 1.5,
            np.full(60, 60.0),
            60 - np.arange(1, 31) * 2.0,
            np.zeros(10),
        ]
    )


@pytest.fixture(scope="module")
def trip():
    return calculate_gearshift(VEH, _trip(), NO_DSC)


# ---------------------------------------------------------------- §2 vehicle figures


def test_round_half_up_not_to_even() -> None:
    assert round_half_up(2.5) == 3 and round_half_up(3.5) == 4 and round_half_up(-2.5) == -3
    assert round_half_up(908.5) == 909  # numpy's round gives 908
    assert round_half_up(0.125, 2) == 0.13  # 0.125 is exact in binary
    assert np.isnan(round_half_up(np.nan))


def test_n_min_drive_values_and_rounding() -> None:
    # §2(c): n_idle 785 -> 790 (nearest 10, half up); §2(k): 0.9 * 790 = 711,
    # n_idle + 0.125 (4004 - 790) = 1191.75 -> 1192
    veh = replace(VEH, idle_speed_rpm=785.0, rated_speed_rpm=4004.0)
    s = calculate_gearshift(veh, _trip(), NO_DSC).summary
    assert (s["n_min1"], s["n_min2d"], s["n_min2"], s["n_min3"]) == (790.0, 790.0, 711.0, 1192.0)
    # half up, not half to even: 800 + 0.125 (4004 - 800) = 1200.5 -> 1201 (numpy: 1200)
    s = calculate_gearshift(replace(VEH, rated_speed_rpm=4004.0), _trip(), NO_DSC).summary
    assert s["n_min3"] == 1201.0
    # 1.15 * n_idle is rounded as the binary product, as the reference does: 1.15 * 790 is
    # 908.4999.. in floating point -> 908 (the suite's n_min12 for n_idle 750 is 862, not 863)
    assert calculate_gearshift(veh, _trip(), NO_DSC).summary["n_min12"] == 908.0
    veh = replace(VEH, idle_speed_rpm=785.0)
    # a manufacturer's higher value overrides, a lower one does not
    s = calculate_gearshift(veh, _trip(), GearshiftOptions(do_dsc=False, n_min3_rpm=1300)).summary
    assert s["n_min3"] == 1300
    s = calculate_gearshift(veh, _trip(), GearshiftOptions(do_dsc=False, n_min3_rpm=1000)).summary
    assert s["n_min3"] == 1191
    with pytest.raises(ValueError, match="2 n_min_drive_set"):
        calculate_gearshift(veh, _trip(), GearshiftOptions(do_dsc=False, n_min3a_rpm=2400))


def test_n95_high_interpolates_the_falling_branch() -> None:
    # 95 % of 100 kW on the falling branch 100 kW @ 3000 -> 80 kW @ 4000: 3000 + 5/20 * 1000
    n = np.array([1000.0, 2000.0, 3000.0, 4000.0])
    assert n95_high_rpm(n, np.array([0.0, 50.0, 100.0, 80.0])) == pytest.approx(3250.0)
    # still >= 95 % at the last point: the last speed of the curve
    assert n95_high_rpm(n, np.array([0.0, 50.0, 100.0, 96.0])) == 4000.0
    assert n95_high_rpm(N_FL, P_FL) == pytest.approx(4500.0)


def test_v_max_and_its_gear() -> None:
    # Road load f2 v^3 / 3600 = 0.9 * 100 kW at v = (90 * 3600 / 0.0405)^(1/3) = 200 km/h.
    n = np.array([1000.0, 5000.0, 6000.0])
    p = np.array([50.0, 100.0, 100.0])
    # 5th: 25 rpm per km/h -> 200 km/h at 5000 rpm (full power); 4th ends at 6000/35 = 171 km/h;
    # 6th (20 rpm per km/h) is at 4000 rpm at 200 km/h with less power: lower v_max -> ng_vmax = 5
    v, g = max_speed_and_gear(np.array([35.0, 25.0, 20.0]), n, p, 0.0, 0.0, 0.0405)
    assert g == 2  # index among the three given gears: the 25 rpm per km/h one
    assert v == pytest.approx(200.0, abs=0.1)
    v, g = max_speed_and_gear(np.array([35.0, 25.0]), n, p, 0.0, 0.0, 0.0405)
    assert (g, round(v)) == (2, 200)


def test_legacy_asm_decays_exponentially() -> None:
    # GRPE-72-10-Rev.2 §3.4: ASM_0 up to n_start, ASM_0 exp(ln(0.5/ASM_0)) = 0.5 % at n_end
    asm = legacy_asm_pct(np.array([1000.0, 2000.0, 3000.0, 4000.0]), 10.0, 2000.0, 4000.0)
    assert asm[0] == 10.0 and asm[1] == 10.0
    assert asm[3] == pytest.approx(0.5)
    assert asm[2] == pytest.approx(round(10 * np.sqrt(0.05), 1))  # halfway: geometric mean
    assert (legacy_asm_pct(np.array([1000.0]), 0.0, 2000.0, 4000.0) == 0).all()


# ---------------------------------------------------------------- §3 and §4 on a trip


def test_constant_speed_uses_the_highest_gear_above_n_min_drive(trip) -> None:
    # 60 km/h: 5th at 24 * 60 = 1440 rpm >= n_min_drive_set 1200; road load 4.8 kW, far below
    # the available 0.9 * P_wot(1440) = 25.2 kW
    const = slice(50, 110)
    assert (trip.gear[const] == 5).all()
    assert np.allclose(trip.engine_speed_rpm[const], 1440.0)
    assert not trip.clutch_disengaged[const].any()


def test_moving_off_in_first_with_clutch_disengaged(trip) -> None:
    # §4: 1st gear engaged with the clutch disengaged before the vehicle moves (the reference
    # goes back to the last second with zero acceleration: seconds 8 and 9 here)
    assert (trip.gear[:8] == 0).all() and not trip.clutch_disengaged[:8].any()
    assert (trip.gear[8:10] == 1).all() and trip.clutch_disengaged[8:10].all()


def test_slipping_clutch_below_1_15_idle(trip) -> None:
    # §3.3: a >= 0 and n_1 = 110 v < 1.15 * 800 = 920 rpm: n = 920 and the clutch "undefined"
    # (1.5 .. 7.5 km/h -> 165 .. 825 rpm); from 9 km/h (990 rpm) on, the clutch is engaged
    assert trip.clutch_undefined[10:15].all() and trip.clutch_disengaged[10:15].all()
    assert np.allclose(trip.engine_speed_rpm[10:15], 920.0)
    assert not trip.clutch_disengaged[15:20].any()


def test_first_to_second_needs_1_15_idle(trip) -> None:
    # §2(k)(2)(i): 2nd after 1st only from 1.15 n_idle = 920 rpm: at 15 km/h n_2 = 900 -> 1st,
    # at 16.5 km/h n_2 = 990 -> 2nd
    assert trip.gear[19] == 1 and trip.gear[20] == 2


def test_acceleration_does_not_skip_gears(trip) -> None:
    acc = slice(10, 50)
    g = trip.gear[acc]
    steps = np.diff(g)
    assert steps.min() >= 0 and steps.max() == 1  # §4(a): no gear skipped
    # §4(a): each gear used for at least 2 s while accelerating
    _, counts = np.unique(g, return_counts=True)
    assert counts.min() >= 2
    assert list(np.unique(g)) == [1, 2, 3, 4, 5]


def test_deceleration_only_downshifts_and_no_first_gear_to_stop(trip) -> None:
    dec = slice(110, 140)
    g = trip.gear[dec]
    assert np.diff(g).max() <= 0  # §4(d): no upshift while decelerating
    assert not (g == 1).any()  # §4(f): 1st gear is not used when decelerating to a stop
    assert (trip.gear[139:] == 0).all()


def test_decelerating_below_idle_disengages_the_clutch() -> None:
    # 20 -> 12.2 km/h at -0.6 km/h/s, then constant: in 2nd (60 rpm per km/h) the decelerating
    # seconds at 13.4 .. 12.8 km/h are at 804 .. 768 rpm; below n_idle = 800 the clutch is
    # disengaged and the engine idles (§3.3); 2nd is allowed down to 0.9 n_idle = 720 rpm
    v = np.concatenate(
        [
            np.zeros(5),
            np.linspace(2, 20, 10),
            20 - 0.6 * np.arange(14),
            np.full(8, 12.2),
            np.zeros(1),
        ]
    )
    r = calculate_gearshift(VEH, v, NO_DSC)
    low = (np.append(np.diff(v) < 0, False)) & (r.gear == 2) & (60 * v < 800) & (v > 5)
    assert low.any()
    assert r.clutch_disengaged[low].all()
    assert np.allclose(r.engine_speed_rpm[low], 800.0)
    # at constant 12.2 km/h (732 rpm): 2nd with the clutch slipping at 1.15 n_idle
    const = (v == 12.2) & (np.append(np.diff(v), 1) == 0)
    assert (r.gear[const] == 2).all() and r.clutch_undefined[const].all()


def test_available_power_decides_the_gear() -> None:
    # With 30 % of the power, accelerating at 1.5 km/h/s from 60 km/h needs ~20 kW at 75 km/h:
    # 5th offers 0.9 * 0.3 * P_wot(1800) = 10.3 kW, 4th 13.7 kW, 3rd 19.4 kW -> 2nd.
    weak = replace(VEH, full_load_power_kw=0.3 * P_FL, rated_power_kw=30.0)
    v = np.concatenate(
        [
            np.zeros(5),
            np.linspace(1.5, 60, 40),
            np.full(20, 60.0),
            60 + 1.5 * np.arange(1, 21),
            np.full(30, 90.0),
            90 - 3.0 * np.arange(1, 31),
            np.zeros(5),
        ]
    )
    strong = calculate_gearshift(VEH, v, NO_DSC)
    r = calculate_gearshift(weak, v, NO_DSC)
    p_req = required_power_kw(v, VEH.f0_n, VEH.f1_n_per_kmh, VEH.f2_n_per_kmh2, VEH.test_mass_kg)
    # 64 .. 73: 60 -> 73.5 km/h at +1.5 km/h/s; 3rd (40 rpm per km/h) lacks the power,
    # 2nd is below n95_high = 4500 rpm: 2nd is the highest possible gear (§3.5)
    acc = np.arange(64, 74)
    p3 = 0.9 * np.interp(40 * v[acc], N_FL, 0.3 * P_FL)
    assert (p3 < p_req[acc]).all() and (60 * v[acc] < 4500).all()
    assert (r.gear[acc] == 2).all()
    assert (strong.gear[acc] >= 3).all()
    # wherever the weak car is in a gear > 2 while accelerating, that gear has the power, unless
    # no gear has it: then the reference keeps the gear with the most power (76.5 .. 88.5 km/h,
    # 2nd over n95_high: 3rd)
    high = (r.gear >= 3) & (np.append(np.diff(v), 0) > 0)
    n_used = v[high] * NDV[r.gear[high] - 1]
    p_av = 0.9 * np.interp(n_used, N_FL, 0.3 * P_FL)
    short = p_av < p_req[high]
    assert (r.gear[high][short] == 3).all() and (60 * v[high][short] > 4500 - 1e-6).all()


# ---------------------------------------------------------------- §4 corrections, gear by gear


def _flags(n: int) -> np.ndarray:
    return np.zeros(n, dtype=bool)


def test_4a_one_second_higher_gear_is_removed() -> None:
    # "If a one step higher gear (n+1) is required for only 1 second and the gears before and
    # after are the same (n) ... gear (n+1) shall be corrected to gear n."
    g = np.array([3.0, 3, 4, 3, 3])
    n = g.size
    gsc._correction_4a(g, np.ones(n), _flags(n), np.ones(n, dtype=bool), _flags(n), _flags(n))
    assert g.tolist() == [3, 3, 3, 3, 3]


def test_4a_gears_are_not_skipped_when_accelerating() -> None:
    g = np.array([2.0, 2, 4, 4, 4, 4, 4, 4])
    n = g.size
    acc = np.ones(n, dtype=bool)
    gsc._correction_4a(g, np.ones(n), acc, _flags(n), acc, _flags(n))
    assert np.diff(g).max() <= 1 and g[-1] == 4 and g[2] == 3


def test_4c_short_upshift_then_back_is_suppressed() -> None:
    # "... gear i used for 1 to 5 s, the gear before and after one step lower: corrected to i-1"
    for k, expected_changed in ((5, True), (6, False)):
        g = np.array([2.0] + [3.0] * k + [2.0, 2.0])
        gsc._correction_4c(g, np.ones(g.size))
        assert (g == 2).all() == expected_changed, k


def test_4d_no_upshift_in_a_deceleration() -> None:
    v = np.array([50.0, 48, 46, 44, 42, 40, 38, 36, 36, 36])
    g = np.array([4.0, 4, 5, 5, 4, 4, 3, 3, 3, 3])
    ph = classify_phases(v)
    gsc._correction_4d(
        g, ph.starts, ph.ends, ph.values.astype(np.int64), v, 5, np.zeros(v.size, dtype=bool)
    )
    assert g.tolist() == [4, 4, 4, 4, 4, 4, 3, 3, 3, 3]


def test_4f_one_second_gear_in_deceleration_becomes_neutral() -> None:
    # "If a gear is used for only 1 second during a deceleration phase it shall be replaced by
    # gear 0 with clutch disengaged"; with supp0 the next lower gear (downshift <= 3 steps)
    phases = np.full(7, gsp.DECEL, dtype=np.int64)
    dec = np.ones(7, dtype=bool)
    for supp0, mid, clutch in ((False, 0, True), (True, 3, False)):
        g = np.array([5.0, 5, 5, 4, 3, 3, 3])
        cd = _flags(7)
        gsc._correction_4f(g, cd, phases, dec, np.full(7, 5.0), supp0)
        assert g.tolist() == [5, 5, 5, mid, 3, 3, 3] and cd[3] == clutch


def test_4b_lower_gear_later_in_an_acceleration_limits_earlier_gears() -> None:
    # 4 is followed by 3 used repeatedly: the 4 is corrected down to 3
    v = np.array([0.0, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28])
    g = np.array([0.0, 2, 4, 3, 3, 3, 3, 3, 3, 3, 3])
    ph = classify_phases(v)
    gsc._correction_4b(g, ph.starts, ph.ends, ph.values.astype(np.int64), 5, _flags(11), _flags(11))
    assert g.tolist() == [0, 2, 3, 3, 3, 3, 3, 3, 3, 3, 3]


def test_phases_classification() -> None:
    v = np.array([0.0, 0, 2, 4, 6, 8, 8, 8, 6, 4, 2, 0, 0, 0.5, 3, 0])
    ph = classify_phases(v)
    s = ph.per_second
    assert s[0] == gsp.STANDSTILL and s[2] == gsp.ACCEL_FROM_STANDSTILL
    assert s[6] == gsp.CONSTANT and s[8] == gsp.DECEL_TO_STANDSTILL
    # v < 1 km/h is standstill; an acceleration or deceleration of <= 2 s is "too short"
    assert s[13] == gsp.STANDSTILL and s[14] == gsp.TOO_SHORT


# ---------------------------------------------------------------- Annex 1 §8-9


@pytest.fixture(scope="module")
def wltc3b() -> np.ndarray:
    df = (
        pl.read_csv(WLTC, schema_overrides={"class": pl.Utf8})
        .filter(pl.col("class") == "3b")
        .sort("time_s")
    )
    return df["speed_kmh"].to_numpy().astype(float)


def test_downscaling_window_round_trip(wltc3b: np.ndarray) -> None:
    t_beg, t_max, t_end, *_ = DOWNSCALING_PARAMETERS["3b"]
    f = 0.1
    v = downscale_trace(wltc3b, f, "3b")
    outside = np.r_[0:t_beg, t_end + 1 : wltc3b.size]
    assert np.array_equal(v[outside], wltc3b[outside])
    # t_beg .. t_max: accelerations scaled by (1 - f); only the final rounding to 0.1 differs
    rise = wltc3b[t_beg : t_max + 1] - wltc3b[t_beg]
    assert np.abs(v[t_beg : t_max + 1] - (wltc3b[t_beg] + (1 - f) * rise)).max() <= 0.05 + 1e-9
    assert v[t_max] < wltc3b[t_max] - 1  # the peak is lower
    # the correction runs to t_end inclusive and lands on the speed of second t_end + 1
    v_next = wltc3b[t_end + 1]
    f_corr = (v[t_max] - v_next) / (wltc3b[t_max] - v_next)
    v_end = (wltc3b[t_beg] + (1 - f) * rise[-1]) + f_corr * (wltc3b[t_end] - wltc3b[t_max])
    assert v[t_end] == pytest.approx(round_half_up(v_end, 1), abs=0.051)
    assert np.all(np.round(v * 10) == v * 10)  # 0.1 km/h resolution


def test_small_factor_not_applied(wltc3b: np.ndarray) -> None:
    kw = dict(
        rated_power_kw=50.0, test_mass_kg=1500.0, f0_n=150.0, f1_n_per_kmh=0.5, f2_n_per_kmh2=0.03
    )
    s = scale_trace(wltc3b, "3b", **kw, calc_dsc=False, f_dsc=0.01)
    assert s.f_dsc_applied == 0.0 and np.array_equal(s.speed_kmh, wltc3b)
    s = scale_trace(wltc3b, "3b", **kw, calc_dsc=False, f_dsc=0.011)
    assert s.f_dsc_applied == 0.011 and s.downscaled.any()
    # the calculated factor: r_max from the required power, f = a1 r_max + b1 (class 3b)
    # r_max = 42.1 kW / 50 kW = 0.84 < r0 = 0.867: no downscaling
    assert scale_trace(wltc3b, "3b", **kw).f_dsc_calc == 0.0
    # the calculated factor: r_max from the required power, f = a1 r_max + b1 (class 3b)
    kw["rated_power_kw"] = 35.0
    s = scale_trace(wltc3b, "3b", **kw)
    p = required_power_kw(wltc3b, 150.0, 0.5, 0.03, 1500.0)
    r = p.max() / 35.0
    assert s.r_max == pytest.approx(r) and r > 0.867
    assert s.f_dsc_calc == pytest.approx(round(0.588 * r - 0.510, 3))
    assert s.f_dsc_applied == s.f_dsc_calc  # applied as rounded (§8.3)
    assert s.speed_kmh.max() < wltc3b.max()


def test_capping_and_distance_compensation_conserve_distance(wltc3b: np.ndarray) -> None:
    kw = dict(
        rated_power_kw=200.0, test_mass_kg=1500.0, f0_n=150.0, f1_n_per_kmh=0.5, f2_n_per_kmh2=0.03
    )
    s = scale_trace(wltc3b, "3b", **kw, do_dsc=False, do_cap=True, do_cmp=True, v_cap_kmh=110.0)
    assert s.speed_kmh.max() == 110.0
    added = s.speed_kmh.size - wltc3b.size
    assert added == sum(s.phase_lengths_s) - 1800 and added > 0
    assert s.compensated.sum() == added and (s.speed_kmh[s.compensated] == 110.0).all()
    # per phase, the distance lost by capping is given back within half a second at v_cap
    ends = np.cumsum(s.phase_lengths_s)
    starts = ends - np.array(s.phase_lengths_s)
    ends0 = np.cumsum((589, 433, 455, 323))
    starts0 = ends0 - np.array((589, 433, 455, 323))
    for a, b, a0, b0 in zip(starts, ends, starts0, ends0, strict=True):
        assert abs(s.speed_kmh[a:b].sum() - wltc3b[a0:b0].sum()) <= 55.0 + 1e-9
    # the inserted seconds follow the last capped second of the extra-high phase
    first = int(np.flatnonzero(s.compensated)[0])
    assert s.capped[first - 1] and np.diff(np.flatnonzero(s.compensated)).max() == 1


def test_trace_too_short_for_downscaling_is_refused() -> None:
    with pytest.raises(ValueError, match="downscaling window"):
        scale_trace(np.zeros(100), "3b", 1.0, 1500.0, 1e6, 0.0, 0.0, calc_dsc=False, f_dsc=0.1)


def test_excluded_crawler_gear_autom_and_n_lim(trip) -> None:
    # §2(j): without gear 1 the vehicle moves off in 2nd; gears are reported by their real number
    r = calculate_gearshift(VEH, _trip(), GearshiftOptions(do_dsc=False, excl1=True))
    assert not (r.gear == 1).any()
    assert (r.gear[8:10] == 2).all() and (r.gear[50:110] == 5).all()
    # §1.5: automatic clutch: same gears, no clutch prescriptions
    r = calculate_gearshift(VEH, _trip(), GearshiftOptions(do_dsc=False, autom=True))
    assert np.array_equal(r.gear, trip.gear) and not r.clutch_disengaged.any()
    # §2(i): n_lim below n_max3 -> n_max3 = n_lim, v_max = n_lim / ndv_top in the top gear
    s = calculate_gearshift(VEH, _trip(), GearshiftOptions(do_dsc=False, n_lim_rpm=4200)).summary
    assert s["n_max3"] == 4200 and s["g_v_max"] == 5 and s["v_max_v"] == pytest.approx(4200 / 24)
    assert trip.summary["n_max3"] == pytest.approx(24 * trip.summary["v_max_v"])
