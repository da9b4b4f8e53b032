"""How well N operating points stand for the cycle (pipelines.cycle.op_selection):
the N-OP estimate on an analytic map against the per-second integral by hand, the weighted
k-medoids against brute force, and the goal on the demo vehicle and three GTR 15 suite vehicles."""

from __future__ import annotations

import itertools

import numpy as np
import polars as pl
import pytest
from shared_data import SHARED_DATA

from pipelines.core.engine_map import (
    SPECIES,
    EngineMap,
    ReferenceEngine,
    load_engine_map,
    mass_rate_g_per_s,
    on_map_engine,
)
from pipelines.cycle.engine_trace import back_calculate_engine_trace
from pipelines.cycle.gearshift.calculation import calculate_gearshift
from pipelines.cycle.gearshift.suite import load_suite
from pipelines.cycle.op_selection import (
    counted_trace,
    grid_selection,
    n_op_estimate_g,
    op_selection_error,
    optimised_operating_points,
    weighted_k_medoids,
    whole_cycle_shares_pct,
    worst_species_error,
)
from pipelines.cycle.suite_vehicle import suite_engine_trace, vehicle_from_suite
from pipelines.cycle.vehicle import load_vehicle, to_gearshift_vehicle
from pipelines.cycle.wltc import load_wltc_cycle, with_driven_speed

SUITE = SHARED_DATA / "gearshift_reference"


# ------------------------------------------------------------------------------------------
# An analytic map and a toy trace, integrals by hand
# ------------------------------------------------------------------------------------------
def _bilinear_map() -> EngineMap:
    """fuel = 1e-4 n + 0.01 T, co2 = 3.2 fuel, nox = 1e-6 n T, co = 0.02 + 1e-5 n: all bilinear,
    so the map's bilinear interpolation is exact between its nodes."""
    n = np.array([500.0, 1000.0, 2500.0, 5000.0])
    t = np.array([0.0, 50.0, 100.0, 300.0])
    nn, tt = np.meshgrid(n, t, indexing="ij")
    fuel = 1e-4 * nn + 0.01 * tt
    rates = {"fuel": fuel, "co2": 3.2 * fuel, "nox": 1e-6 * nn * tt, "co": 0.02 + 1e-5 * nn}
    return EngineMap(n, t, rates)


def _toy_trace() -> pl.DataFrame:
    """Six counted seconds in three cells of a 100 rpm x 10 N m grid, one idle second (no
    traction) and one below the bench minimum: the last two are not counted."""
    return pl.DataFrame(
        {
            "engine_speed_rpm": [1010.0, 1030.0, 1050.0, 1220.0, 1240.0, 1450.0, 800.0, 1300.0],
            "engine_torque_nm": [12.0, 14.0, 16.0, 35.0, 35.0, 51.0, None, 3.0],
            "in_traction": [True] * 6 + [False, True],
            "below_min_torque": [False] * 7 + [True],
        }
    )


def test_bilinear_interpolation_is_exact_on_a_bilinear_map_and_held_at_the_edges() -> None:
    emap = _bilinear_map()
    n = np.array([700.0, 1234.5, 4999.0])
    t = np.array([10.0, 77.7, 250.0])
    got = mass_rate_g_per_s(emap, n, t)
    np.testing.assert_allclose(got["nox"], 1e-6 * n * t, rtol=1e-12)
    np.testing.assert_allclose(got["fuel"], 1e-4 * n + 0.01 * t, rtol=1e-12)
    edge = mass_rate_g_per_s(emap, [9000.0, 1000.0], [50.0, -5.0])
    np.testing.assert_allclose(edge["fuel"], [0.5 + 0.5, 0.1 + 0.0])  # held at 5000 rpm / 0 N m
    assert np.isnan(mass_rate_g_per_s(emap, [np.nan], [10.0])["co"][0])


def test_n_op_error_on_the_analytic_map_equals_the_hand_integrals() -> None:
    """Truth: the six counted seconds summed by hand. Grid 100 x 10, N = 2: cells (10,1) with
    A, B, C (mean 1030/14 -> B) and (12,3) with D, E (mean 1230/35, tie -> the earlier, D).
    fuel: A .221 B .243 C .265 D .472 E .474 F .655 g/s -> 2.330 g; estimate renormalised
    6 s (3/5 .243 + 2/5 .472) = 2.0076 g, without renormalisation 3 .243 + 2 .472 = 1.673 g.
    nox (1e-6 n T): 12120 + 14420 + 16800 + 42700 + 43400 + 73950 = 203390e-6 g; estimate
    6 (3/5 14420 + 2/5 42700) e-6 = 0.154392 g; unrenormalised 0.12866 g."""
    err = op_selection_error(
        _toy_trace(), _bilinear_map(), 100.0, 10.0, n_range=(2,), grid_factors=(1.0,),
        weightings=(),
    )  # fmt: skip
    row = {r["species"]: r for r in err.iter_rows(named=True)}
    assert row["fuel"]["counted_seconds"] == 6
    assert row["fuel"]["truth_g"] == pytest.approx(2.330, rel=1e-12)
    assert row["fuel"]["estimate_g"] == pytest.approx(2.0076, rel=1e-12)
    assert row["fuel"]["estimate_unrenormalised_g"] == pytest.approx(1.673, rel=1e-12)
    assert row["fuel"]["error_pct"] == pytest.approx(100 * (2.0076 / 2.330 - 1), rel=1e-10)
    assert row["nox"]["truth_g"] == pytest.approx(0.203390, rel=1e-12)
    assert row["nox"]["estimate_g"] == pytest.approx(0.154392, rel=1e-12)
    assert row["nox"]["estimate_unrenormalised_g"] == pytest.approx(0.12866, rel=1e-12)
    assert row["co"]["covered_seconds_pct"] == pytest.approx(100 * 5 / 6)
    # all three cells (N = 3 asked, 3 occupied): every counted second covered, both estimates equal
    err3 = op_selection_error(
        _toy_trace(), _bilinear_map(), 100.0, 10.0, n_range=(3,), grid_factors=(1.0,),
        weightings=(),
    )  # fmt: skip
    assert np.allclose(err3["estimate_g"], err3["estimate_unrenormalised_g"])
    # fuel is linear: with every second its own OP the estimate is exact (N = 6, grid 1 x 1)
    sel = grid_selection(counted_trace(_toy_trace()), 1.0, 1.0, 6)
    ct = counted_trace(_toy_trace())
    rates = mass_rate_g_per_s(_bilinear_map(), ct.speed_rpm, ct.torque_nm)
    est = n_op_estimate_g({s: v[sel.representative] for s, v in rates.items()}, sel.seconds, 6.0)
    assert est["fuel"] == pytest.approx(2.330, rel=1e-12)


def test_whole_cycle_share_counts_idle_at_zero_torque_and_motoring_as_fuel_cut() -> None:
    """Toy: the six counted seconds, one idle second (800 rpm, 0 N m, neutral: fuel .08 g/s), one
    below-minimum second (1300 rpm / 3 N m: .16 g/s) and one coasting second in gear (fuel cut):
    fuel share 2.330 / (2.330 + .08 + .16) = 90.66 %."""
    tr = pl.concat(
        [
            _toy_trace(),
            pl.DataFrame(
                {
                    "engine_speed_rpm": [1500.0],
                    "engine_torque_nm": [None],
                    "in_traction": [False],
                    "below_min_torque": [False],
                },
                schema=_toy_trace().schema,
            ),
        ]
    ).with_columns(
        pl.Series("gear", [2] * 6 + [0, 2, 3]),
        pl.Series("clutch_disengaged", [False] * 9),
        pl.Series("speed_kmh", [30.0] * 6 + [0.0, 20.0, 40.0]),
    )
    share = whole_cycle_shares_pct(tr, _bilinear_map())
    assert share["fuel"] == pytest.approx(100 * 2.330 / (2.330 + 0.08 + 0.16), rel=1e-12)


def test_on_map_engine_maps_idle_rated_and_max_torque_onto_the_maps_engine() -> None:
    eng = ReferenceEngine(750.0, 3000.0, 150.0, 42.5)
    ref = ReferenceEngine(900.0, 4000.0, 285.0, 85.0)
    n, t, scale = on_map_engine([750.0, 3000.0, 1875.0], [0.0, 150.0, 75.0], eng, ref)
    np.testing.assert_allclose(n, [900.0, 4000.0, 2450.0])
    np.testing.assert_allclose(t, [0.0, 285.0, 142.5])
    assert scale == pytest.approx(0.5)


# ------------------------------------------------------------------------------------------
# Weighted k-medoids (PAM) against brute force
# ------------------------------------------------------------------------------------------
def _cost(d: np.ndarray, w: np.ndarray, medoids: list[int] | np.ndarray) -> float:
    """sum_i w_i min_k d[m_k, i] with the pairwise distances ``d``."""
    return float((w * d[list(medoids)].min(axis=0)).sum())


def test_weighted_k_medoids_against_brute_force() -> None:
    """20 seeded random sets of 12 weighted points, k = 1..4: the cost returned is the cost of
    the returned medoids, no single swap lowers it (PAM's stopping rule, checked by brute force)
    and it is the global optimum over all C(12, k) subsets in at least 17 of the 20 (PAM is a
    local search; Kaufman & Rousseeuw report it near-optimal, not optimal)."""
    at_optimum = 0
    for seed in range(20):
        rng = np.random.default_rng(seed)
        x, w, k = rng.normal(size=(12, 2)), rng.uniform(0.1, 2.0, 12), int(rng.integers(1, 5))
        med, labels, cost = weighted_k_medoids(x, w, k)
        dd = np.sqrt(((x[:, None, :] - x[None, :, :]) ** 2).sum(-1))
        assert cost == pytest.approx(_cost(dd, w, med), rel=1e-12)
        d = np.sqrt(((x[:, None, :] - x[med][None, :, :]) ** 2).sum(-1))
        assert np.array_equal(labels, np.argmin(d, axis=1))
        swaps = [
            _cost(dd, w, [*med[:j], h, *med[j + 1 :]])
            for j in range(k)
            for h in range(12)
            if h not in med
        ]
        assert min(swaps, default=np.inf) >= cost - 1e-12
        best = min(_cost(dd, w, c) for c in itertools.combinations(range(12), k))
        at_optimum += cost <= best + 1e-12
    assert at_optimum >= 17


def test_weights_move_the_medoid() -> None:
    """Three points on a line, k = 1: equal weights -> the middle one; a heavy end -> that end."""
    x = np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    assert weighted_k_medoids(x, np.ones(3), 1)[0].tolist() == [1]
    assert weighted_k_medoids(x, np.array([1.0, 1.0, 5.0]), 1)[0].tolist() == [2]


# ------------------------------------------------------------------------------------------
# The forward-model map and the goal on real traces
# ------------------------------------------------------------------------------------------
def test_bundled_map_is_the_forward_model_and_conserves_carbon() -> None:
    """Bundled nodes equal the forward model (printed to 9 decimals); between nodes the bilinear
    interpolation is within 1 % of a direct solve; CO2 + CO carry the fuel's carbon to within
    the HC (not tabulated), i.e. 97-100 %."""
    from pipelines.core.fuels import DIESEL
    from pipelines.exhaust.emissions import M_CO2_G_PER_MOL, M_CO_G_PER_MOL
    from pipelines.synthetic.engine_map import engine_map_g_per_s, engine_map_point_g_per_s

    emap = load_engine_map()
    for n, t in [(1400.0, 60.0), (2300.0, 140.0)]:
        direct = engine_map_point_g_per_s(n, t)
        tab = engine_map_g_per_s(n, t, emap)
        for key, val in direct.items():
            assert float(tab[key]) == pytest.approx(val, rel=1e-5, abs=1e-9)
    for n, t in [(1650.0, 23.5), (3050.0, 205.0)]:
        direct = engine_map_point_g_per_s(n, t)
        tab = engine_map_g_per_s(n, t, emap)
        for key, val in direct.items():
            assert float(tab[key]) == pytest.approx(val, rel=0.01)
    r = emap.rates_g_per_s
    carbon_out = r["co2"] * 12.011 / M_CO2_G_PER_MOL + r["co"] * 12.011 / M_CO_G_PER_MOL
    ratio = carbon_out / (r["fuel"] * DIESEL.carbon_mass_fraction)
    assert 0.97 < ratio.min() and ratio.max() <= 1.0 + 1e-6


def _demo_trace() -> tuple[pl.DataFrame, float, float, ReferenceEngine | None, int]:
    v = load_vehicle()
    cycle = load_wltc_cycle(v.wltc_class)
    shift = calculate_gearshift(to_gearshift_vehicle(v), cycle["speed_kmh"].to_numpy())
    tr = back_calculate_engine_trace(
        with_driven_speed(cycle, shift.speed_kmh), v, shift.gear, shift.clutch_disengaged
    )
    b = v.bench
    return tr, b.grid_speed_step_rpm, b.grid_torque_step_nm, None, b.n_operating_points


GOAL_CASES = {27: "1", 80: "2", 35: "3a"}
"""Three GTR 15 suite vehicles of the classes the demo (3b) is not: 15.5 kW class 1, 46.3 kW
class 2, 95.3 kW class 3a (downscaled)."""


def _suite_trace(case: int) -> tuple[pl.DataFrame, float, float, ReferenceEngine | None, int]:
    (c,) = load_suite(SUITE, cases=[case])
    assert c.vehicle.wltc_class == GOAL_CASES[case]
    v = vehicle_from_suite(c.vehicle, f"suite case {case}")
    e = v.engine
    eng = ReferenceEngine(e.idle_speed_rpm, e.rated_speed_rpm, e.max_torque_nm, e.rated_power_kw)
    b = v.bench
    tr = suite_engine_trace(c.vehicle, c.options, v)
    return tr, b.grid_speed_step_rpm, b.grid_torque_step_nm, eng, b.n_operating_points


@pytest.mark.parametrize(
    "which",
    [
        "demo",
        pytest.param(27, marks=pytest.mark.skipif(not SUITE.is_dir(), reason="no suite")),
        pytest.param(80, marks=pytest.mark.skipif(not SUITE.is_dir(), reason="no suite")),
        pytest.param(35, marks=pytest.mark.skipif(not SUITE.is_dir(), reason="no suite")),
    ],
)
def test_optimised_selection_beats_the_paper_grid(which: str | int) -> None:
    """The goal of the weighted k-medoids selection: the time-weighted k-medoids set is more
    accurate (largest |error| over fuel, CO2, NOx, CO) than the paper-grid set with the same
    number of points (the vehicle's N) and with fewer points (N - 2) at least as accurate as the
    grid with N."""
    tr, dn, dt, engine, n_ops = _demo_trace() if which == "demo" else _suite_trace(int(which))
    err = op_selection_error(
        tr, load_engine_map(), dn, dt, engine=engine, n_range=(n_ops - 2, n_ops),
        grid_factors=(1.0,), weightings=("time",),
    )  # fmt: skip
    w = worst_species_error(err)
    grid_n = w.filter((pl.col("method") == "grid") & (pl.col("n_ops") == n_ops))
    pam_n = w.filter((pl.col("method") == "pam_time") & (pl.col("n_ops") == n_ops))
    pam_fewer = w.filter((pl.col("method") == "pam_time") & (pl.col("n_ops") == n_ops - 2))
    worst_grid = float(grid_n["max_abs_error_pct"][0])
    assert float(pam_n["max_abs_error_pct"][0]) < worst_grid
    assert float(pam_fewer["max_abs_error_pct"][0]) <= worst_grid
    assert set(err["species"].unique()) == set(SPECIES)


def test_optimised_operating_points_cover_every_counted_second() -> None:
    tr = _toy_trace()
    ops = optimised_operating_points(tr, 3, 100.0, 10.0)
    assert ops["op"].to_list() == ["p1", "p2", "p3"]
    assert int(ops["n_points"].sum()) == 6
    assert float(ops["share_pct"].sum()) == pytest.approx(100.0)
    assert ops["engine_speed_rpm"].is_sorted()
    # each OP is a real counted second of the trace
    pos = ops["representative_index"].to_list()
    assert all(tr["in_traction"][i] and not tr["below_min_torque"][i] for i in pos)
    # three natural groups (the three cells): one OP each, 3 + 2 + 1 seconds
    assert ops["n_points"].to_list() == [3, 2, 1]


def test_optimised_operating_points_are_the_tables_set() -> None:
    """The asset's OPs are the set whose error the table gives at that N (same warm chain)."""
    tr, emap = _toy_trace(), _bilinear_map()
    err = op_selection_error(tr, emap, 100.0, 10.0, n_range=(2, 3, 4), grid_factors=())
    ops = optimised_operating_points(tr, 4, 100.0, 10.0, chain_from=2)
    rates = mass_rate_g_per_s(emap, ops["engine_speed_rpm"], ops["engine_torque_nm"])
    est = n_op_estimate_g(rates, ops["n_points"].to_numpy(), 6.0)
    row = err.filter((pl.col("method") == "pam_time") & (pl.col("n_ops") == 4))
    for r in row.iter_rows(named=True):
        assert est[r["species"]] == pytest.approx(r["estimate_g"], rel=1e-12)
