"""Every second of the cycle counted (pipelines/exhaust/cycle_results.py), the estimate between
the measured points and its model uncertainty (pipelines/core/cycle_estimate.py), and the
paper's time-share way beside it: by hand on toy cycles whose truth is known."""

import numpy as np
import polars as pl
import pytest

from pipelines.core.cycle_estimate import (
    between_model_u,
    inside_hull,
    leave_one_out_errors,
    log_space_estimate,
    loo_scale,
    loo_scaled_model_u,
    smoother_matrix,
)
from pipelines.exhaust.cycle_results import cycle_results_by_fuel


def nox_g_per_h(speed_rpm: float, power_kw: float) -> float:
    """A truth linear in speed and power: 10 + 4 P + 0.01 n g/h."""
    return 10.0 + 4.0 * power_kw + 0.01 * speed_rpm


# three OPs: (op, speed rpm, power kW)
OPS = [("p1", 1000.0, 2.0), ("p2", 1000.0, 6.0), ("p3", 2000.0, 6.0)]


def _measurements() -> pl.DataFrame:
    return pl.DataFrame(
        {
            "campaign": ["c"] * 3,
            "fuel": ["DF100"] * 3,
            "op": [o for o, _, _ in OPS],
            "speed_rpm": [n for _, n, _ in OPS],
            "power_kw": [p for _, _, p in OPS],
            "nox_g_per_h": [nox_g_per_h(n, p) for _, n, p in OPS],
        }
    )


def _seconds() -> pl.DataFrame:
    """20 s: 5 s in p1's cell, 3 in p2's, 2 in p3's, 4 powered outside at (1500 rpm, 4 kW; inside
    the points' triangle), 3 idle at 800 rpm, 3 overrun at 1500 rpm; counted: the 14 powered."""
    rows = (
        [("p1", "powered", 1000.0, 2.0)] * 5
        + [("p2", "powered", 1000.0, 6.0)] * 3
        + [("p3", "powered", 2000.0, 6.0)] * 2
        + [(None, "powered", 1500.0, 5.0)] * 4
        + [(None, "idle", 800.0, 0.0)] * 3
        + [(None, "overrun", 1500.0, 0.0)] * 3
    )
    return pl.DataFrame(
        {
            "op": [r[0] for r in rows],
            "mode": [r[1] for r in rows],
            "engine_speed_rpm": [r[2] for r in rows],
            "positive_power_kw": [r[3] for r in rows],
            "counted": [r[1] == "powered" for r in rows],
        }
    )


def test_every_second_counted_by_hand_idle_and_fuel_cut_off() -> None:
    """The linear estimate (CO; NOx is estimated in log space, the next test)."""
    d = 0.25
    co = _measurements().rename({"nox_g_per_h": "co_g_per_h"})
    row = cycle_results_by_fuel(co, _seconds(), d).row(0, named=True)
    assert (row["covered_seconds"], row["uncovered_seconds_with_power"]) == (10, 4)
    assert (row["idle_seconds"], row["overrun_seconds"], row["seconds_without_power"]) == (3, 3, 6)
    covered = (5 * 28.0 + 3 * 44.0 + 2 * 54.0) / 3600  # the OPs' own rates
    uncovered = 4 * nox_g_per_h(1500.0, 5.0) / 3600  # 45 g/h, interpolated inside the triangle
    idle = 3 * nox_g_per_h(800.0, 0.0) / 3600  # 18 g/h, the plane at zero load
    assert row["co_covered_g_per_km"] == pytest.approx(covered / d)
    assert row["co_uncovered_g_per_km"] == pytest.approx(uncovered / d)
    assert row["co_idle_g_per_km"] == pytest.approx(idle / d)
    assert row["co_overrun_g_per_km"] == 0.0  # fuel cut-off
    assert row["co_g_per_km"] == pytest.approx((covered + uncovered + idle) / d)
    assert row["interpolated_seconds"] == 4 and row["beyond_measured_seconds"] == 0
    # an engine that does not cut fuel: the overrun seconds at zero load, 25 g/h at 1500 rpm
    no_cut = cycle_results_by_fuel(co, _seconds(), d, overrun="idle").row(0, named=True)
    assert no_cut["co_overrun_g_per_km"] == pytest.approx(3 * 25.0 / 3600 / d)
    assert no_cut["co_g_per_km"] == pytest.approx(row["co_g_per_km"] + 3 * 25.0 / 3600 / d)
    with pytest.raises(ValueError, match="overrun"):
        cycle_results_by_fuel(co, _seconds(), d, overrun="coast")
    with pytest.raises(ValueError, match="mode"):
        cycle_results_by_fuel(co, _seconds().drop("mode"), d)


def test_a_measured_idle_point_gives_the_idle_seconds_its_rate() -> None:
    """The plan's idle point (800 rpm, 0 kW) is a point like the others: idle seconds at it
    take its measured rate exactly, even one the plane would not give."""
    m = pl.concat(
        [
            _measurements(),
            pl.DataFrame(
                {
                    "campaign": ["c"],
                    "fuel": ["DF100"],
                    "op": ["idle"],
                    "speed_rpm": [800.0],
                    "power_kw": [0.0],
                    "nox_g_per_h": [30.0],  # off the plane (18 g/h): the curvature near zero load
                }
            ),
        ]
    )
    row = cycle_results_by_fuel(m, _seconds(), 0.25).row(0, named=True)
    assert row["nox_idle_g_per_km"] == pytest.approx(3 * 30.0 / 3600 / 0.25)


def test_the_papers_way_by_hand() -> None:
    shares = pl.DataFrame({"op": ["p1", "p2", "p3"], "share_pct": [50.0, 30.0, 20.0]})
    row = cycle_results_by_fuel(_measurements(), _seconds(), 0.25, paper_shares=shares).row(
        0, named=True
    )
    # 14 counted seconds at the time-share mean rate (0.5 * 28 + 0.3 * 44 + 0.2 * 54 = 38 g/h)
    assert row["nox_paper_g_per_km"] == pytest.approx(14 * 38.0 / 3600 / 0.25)


def _curved(power_kw: np.ndarray) -> np.ndarray:
    """A truth curved in power beyond any candidate's shape in linear space, as NOx at high
    load: 5 exp(P / 8 kW) g/h (estimated as CO, in linear space: in log space it is the drift,
    reproduced exactly, :func:`test_log_space_reproduces_an_exponential_field_exactly`)."""
    return 5.0 * np.exp(power_kw / 8.0)


def _curved_case(drop: str | None) -> dict[str, object]:
    speeds = [1200.0, 1200.0, 1600.0, 1600.0, 2000.0, 2400.0, 2400.0]
    powers = [2.0, 10.0, 4.0, 14.0, 8.0, 6.0, 24.0]
    ops = [f"p{k + 1}" for k in range(len(speeds))]
    m = pl.DataFrame(
        {
            "campaign": "c",
            "fuel": "DF100",
            "op": ops,
            "speed_rpm": speeds,
            "power_kw": powers,
            "co_g_per_h": _curved(np.asarray(powers)),
            "u_co_g_per_h": 0.01 * _curved(np.asarray(powers)),
        }
    ).filter(pl.col("op") != (drop or ""))
    q_speed = np.linspace(1300.0, 2300.0, 40)
    q_power = np.linspace(3.0, 22.0, 40)
    seconds = pl.DataFrame(
        {
            "op": [None] * 40,
            "mode": ["powered"] * 40,
            "engine_speed_rpm": q_speed,
            "positive_power_kw": q_power,
        },
        schema_overrides={"op": pl.String},
    )
    row = cycle_results_by_fuel(m, seconds, 1.0).row(0, named=True)
    truth = float(_curved(q_power).sum() / 3600.0)
    return {"row": row, "truth": truth}


def test_model_uncertainty_grows_when_a_point_is_removed() -> None:
    full = _curved_case(None)
    u_full = full["row"]["u_co_model_g_per_km"]  # type: ignore[index]
    assert u_full > 0.0
    for drop in ("p1", "p2", "p3", "p4", "p5", "p6"):  # every point the seconds lie around
        fewer = _curved_case(drop)
        assert fewer["row"]["u_co_model_g_per_km"] > 1.5 * u_full, drop  # type: ignore[index]
    for drop in (None, "p1", "p2", "p3", "p4", "p5", "p6", "p7"):
        case = _curved_case(drop)  # and the error lies within 2 u of the known truth
        row, truth = case["row"], float(case["truth"])  # type: ignore[arg-type]
        err = abs(row["co_g_per_km"] - truth)  # type: ignore[index]
        assert err <= 2.0 * row["u_co_g_per_km"], drop  # type: ignore[index]
    # without the highest point the cycle runs beyond the points, and says so
    beyond = _curved_case("p7")["row"]["work_beyond_measured_pct"]  # type: ignore[index]
    assert beyond > 50.0 and full["row"]["work_beyond_measured_pct"] == 0.0  # type: ignore[index]
    # each part in a column of its own, the total their root sum of squares
    row = full["row"]
    assert row["u_co_g_per_km"] == pytest.approx(  # type: ignore[index]
        np.hypot(row["u_co_instrument_g_per_km"], row["u_co_model_g_per_km"])  # type: ignore[index]
    )


def test_a_linear_truth_gives_no_model_uncertainty() -> None:
    """Every candidate holds a plane exactly: nothing to disagree about."""
    speeds = np.array([1000.0, 1000.0, 2000.0, 2000.0, 1500.0])
    powers = np.array([2.0, 8.0, 2.0, 12.0, 6.0])
    r = 10.0 + 4.0 * powers + 0.01 * speeds
    q_n, q_p = np.array([1200.0, 1900.0, 2500.0]), np.array([3.0, 10.0, 20.0])
    truth = 10.0 + 4.0 * q_p + 0.01 * q_n
    preds = {
        m: float((smoother_matrix(speeds, powers, q_n, q_p, m) @ r).sum())
        for m in ("interpolation", "plane", "quadratic", "bilinear")
    }
    assert preds["interpolation"] == pytest.approx(truth.sum())
    assert between_model_u(preds) == pytest.approx(0.0, abs=1e-9)


def test_interpolation_passes_through_the_points_and_is_linear_between() -> None:
    speeds = np.array([1000.0, 1000.0, 2000.0, 2000.0])
    powers = np.array([2.0, 10.0, 2.0, 10.0])
    for model in ("interpolation", "thin_plate"):  # exact at every measured point
        assert smoother_matrix(speeds, powers, speeds, powers, model) == pytest.approx(np.eye(4))
    # a rate off any plane: inside the triangle (p1, p2, p4) the value is barycentric
    r = np.array([1.0, 5.0, 2.0, 20.0])
    mid = smoother_matrix(speeds, powers, [1250.0], [6.0]) @ r
    tri = inside_hull(speeds, powers, [1250.0, 3000.0], [6.0, 6.0])
    assert tri.tolist() == [True, False]
    assert float(mid[0]) == pytest.approx(_bary(r), rel=1e-9)


def _bary(r: np.ndarray) -> float:
    """The piecewise-linear value at (1250 rpm, 6 kW) in the square of the four points, scaled
    to (x, y) = (0.25, 0.5): on either diagonal's triangle, a plane through its three corners."""
    import scipy.spatial

    pts = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]])
    tri = scipy.spatial.Delaunay(pts)
    s = tri.find_simplex(np.array([[0.25, 0.5]]))[0]
    corners = tri.simplices[s]
    a = np.column_stack([pts[corners], np.ones(3)])
    coef = np.linalg.solve(a, r[corners])
    return float(coef @ [0.25, 0.5, 1.0])


# the demo plan's points: the 7 grid OPs, idle and three high-power points (rpm, N m)
PLAN_SPEED = np.array([1391, 1398, 1377, 1596, 1638, 1637, 1887, 900, 1532, 2446, 2431.0])
PLAN_TORQUE = np.array([25, 59, 98, 24, 58, 94, 60, 0, 240, 129, 20.0])
PLAN_POWER = PLAN_SPEED * PLAN_TORQUE * np.pi / 30e3


def _co_like(speed_rpm: np.ndarray, power_kw: np.ndarray) -> np.ndarray:
    """CO [g/h] falling steeply from idle with load, rising again at full load, a little with
    speed: 20 / (P + 3) + 0.5 + 0.002 P^1.5 + 1e-4 n."""
    return 20.0 / (power_kw + 3.0) + 0.5 + 0.002 * power_kw**1.5 + 1e-4 * speed_rpm


def _fuel_like(speed_rpm: np.ndarray, power_kw: np.ndarray) -> np.ndarray:
    """Fuel [g/h]: a Willans line bending up at high load, friction growing with speed:
    300 + 210 P + 1.5 P^2 + 0.1 n + 4e-5 n^2."""
    return 300.0 + 210.0 * power_kw + 1.5 * power_kw**2 + 0.1 * speed_rpm + 4e-5 * speed_rpm**2


@pytest.mark.parametrize("truth", [_co_like, _fuel_like])
def test_thin_plate_predicts_left_out_points_better_than_piecewise_linear(truth) -> None:  # type: ignore[no-untyped-def]
    """Leave-one-out on a known analytic map at the demo plan's points: each point predicted
    from the other ten. The thin-plate candidate's RMS error is below the piecewise-linear
    estimate's (on an exponential NOx-like map not: there the piecewise-linear does better at
    the highest-power point, which removed is an extrapolation). The cycle's error is another
    matter (the estimate's docstring): smaller at the points is not smaller over the cycle."""
    r = truth(PLAN_SPEED, PLAN_POWER)
    new = leave_one_out_errors(PLAN_SPEED, PLAN_POWER, r, "thin_plate")
    old = leave_one_out_errors(PLAN_SPEED, PLAN_POWER, r, "interpolation")
    assert np.sqrt(np.mean(new**2)) < np.sqrt(np.mean(old**2))
    # the refit really leaves the point out: the error is not zero
    assert np.all(np.abs(new) > 0.0)


def _plan_cycle(truth, drop: int | None, theta: float | None = None) -> tuple[float, float, float]:  # type: ignore[no-untyped-def]
    """(estimate, u_model, truth) of the sum over 200 seconds spread over the plan's hull, with
    point ``drop`` left out of the measured points (``theta``: the scale, else learnt)."""
    keep = np.arange(PLAN_SPEED.size) != (-1 if drop is None else drop)
    rng = np.random.default_rng(3)
    q_n = rng.uniform(1000.0, 2400.0, 200)
    q_p = rng.uniform(0.5, 30.0, 200)
    n, p = PLAN_SPEED[keep], PLAN_POWER[keep]
    r = truth(n, p)
    est = float((smoother_matrix(n, p, q_n, q_p) @ r).sum())
    u = loo_scaled_model_u(n, p, r, q_n, q_p, theta=theta)
    return est, u, float(truth(q_n, q_p).sum())


@pytest.mark.parametrize("truth", [_co_like, _fuel_like])
def test_loo_scaled_model_u_grows_when_a_point_is_removed_and_covers_the_error(truth) -> None:  # type: ignore[no-untyped-def]
    """Any one point removed: at the same scale theta the model u grows (the seconds lie
    further from the points), and with theta learnt again from the points left the error
    stays within 2 u. (Learnt again, u may also shrink: without a point whose left-out
    prediction was poor, theta is smaller.)"""
    theta = loo_scale(PLAN_SPEED, PLAN_POWER, truth(PLAN_SPEED, PLAN_POWER))
    est, u_full, t = _plan_cycle(truth, None)
    assert theta > 0.0 and u_full > 0.0 and abs(est - t) <= 2.0 * u_full
    assert _plan_cycle(truth, None, theta)[1] == pytest.approx(u_full)
    for drop in range(PLAN_SPEED.size):
        assert _plan_cycle(truth, drop, theta)[1] > u_full, drop
        est_d, u_d, _ = _plan_cycle(truth, drop)
        assert abs(est_d - t) <= 2.0 * u_d, drop


def test_loo_scaled_model_u_is_zero_on_the_drift_and_unknown_without_degrees_of_freedom() -> None:
    r = 10.0 + 4.0 * PLAN_POWER + 0.01 * PLAN_SPEED + 0.05 * PLAN_POWER**2  # in the drift
    u = loo_scaled_model_u(PLAN_SPEED, PLAN_POWER, r, [1500.0, 2000.0], [5.0, 20.0])
    assert u == pytest.approx(0.0, abs=1e-9)
    # six points: the P^2 drift has four terms, two degrees of freedom, no t factor
    assert np.isnan(loo_scaled_model_u(PLAN_SPEED[:6], PLAN_POWER[:6], r[:6], [1500.0], [5.0]))


def _exponential(speed_rpm: np.ndarray, power_kw: np.ndarray) -> np.ndarray:
    """An exactly exponential field, as Zeldovich NO in a burned-gas temperature linear in load:
    3 exp(0.08 P + 2e-4 n) g/h; its logarithm is a plane, in the estimate's drift."""
    return 3.0 * np.exp(0.08 * power_kw + 2e-4 * speed_rpm)


def test_log_space_reproduces_an_exponential_field_exactly() -> None:
    """exp(H ln r) is the field at any second inside or beyond the plan's points; H r is not
    (a chord of a convex function lies above it); and through the cycle's g/km NOx (log space)
    hits the truth with no model u where the same rates as CO (linear) miss it."""
    rng = np.random.default_rng(7)
    q_n, q_p = rng.uniform(1000.0, 2400.0, 300), rng.uniform(0.0, 45.0, 300)
    r = _exponential(PLAN_SPEED, PLAN_POWER)
    h = smoother_matrix(PLAN_SPEED, PLAN_POWER, q_n, q_p)
    truth = _exponential(q_n, q_p)
    pred, _ = log_space_estimate(h, r)
    assert pred == pytest.approx(truth, rel=1e-9)
    assert abs((h @ r).sum() / truth.sum() - 1.0) > 0.01
    m = pl.DataFrame(
        {
            "campaign": "c",
            "fuel": "DF100",
            "op": [f"p{k}" for k in range(PLAN_SPEED.size)],
            "speed_rpm": PLAN_SPEED,
            "power_kw": PLAN_POWER,
            "nox_g_per_h": r,
            "co_g_per_h": r,
        }
    )
    seconds = pl.DataFrame(
        {"op": [None] * q_n.size, "mode": ["powered"] * q_n.size, "engine_speed_rpm": q_n}
        | {"positive_power_kw": q_p},
        schema_overrides={"op": pl.String},
    )
    row = cycle_results_by_fuel(m, seconds, 1.0).row(0, named=True)
    assert row["nox_g_per_km"] == pytest.approx(truth.sum() / 3600.0, rel=1e-9)
    assert row["u_nox_model_g_per_km"] == pytest.approx(0.0, abs=1e-9 * row["nox_g_per_km"])
    assert abs(row["co_g_per_km"] / row["nox_g_per_km"] - 1.0) > 0.005
    assert row["u_co_model_g_per_km"] > 0.0


def test_delta_method_weights_by_hand() -> None:
    """Two points on a line in power: in log space the rate halfway is their geometric mean,
    sqrt(4 * 16) = 8 g/h, with d m / d r1 = sqrt(r2 / r1) / 2 = 1 and d m / d r2 = 0.25. The
    instrument u of one second there (all systematic, r = 1): 1 * 0.4 + 0.25 * 1.6 = 0.8 g/h."""
    h = smoother_matrix([1000.0, 1000.0], [0.0, 10.0], [1000.0], [5.0])
    pred, jac = log_space_estimate(h, np.array([4.0, 16.0]))
    assert pred == pytest.approx([8.0]) and jac[0] == pytest.approx([1.0, 0.25])
    # the Jacobian against finite differences
    for j in range(2):
        r = np.array([4.0, 16.0])
        r[j] *= 1.0 + 1e-6
        fd = (log_space_estimate(h, r)[0][0] - 8.0) / (r[j] - [4.0, 16.0][j])
        assert fd == pytest.approx(jac[0, j], rel=1e-5)
    m = pl.DataFrame(
        {
            "campaign": "c",
            "fuel": "DF100",
            "op": ["a", "b"],
            "speed_rpm": [1000.0, 1000.0],
            "power_kw": [0.0, 10.0],
            "nox_g_per_h": [4.0, 16.0],
            "u_nox_g_per_h": [0.4, 1.6],
        }
    )
    seconds = pl.DataFrame(
        {"op": [None], "mode": ["powered"], "engine_speed_rpm": [1000.0]}
        | {"positive_power_kw": [5.0]},
        schema_overrides={"op": pl.String},
    )
    row = cycle_results_by_fuel(m, seconds, 0.5).row(0, named=True)
    assert row["nox_g_per_km"] == pytest.approx(8.0 / 3600 / 0.5)
    assert row["u_nox_instrument_g_per_km"] == pytest.approx(0.8 / 3600 / 0.5)
    with pytest.raises(ValueError, match="positive"):
        log_space_estimate(h, np.array([4.0, 0.0]))


def _nox_like(speed_rpm: np.ndarray, power_kw: np.ndarray) -> np.ndarray:
    """NOx [g/h] exponential in load at low load and nearly linear above, a little with speed
    (ln of it is no quadratic in P): 5 exp(P / 8 kW) / (1 + exp((P - 20 kW) / 8 kW)) + 20 P
    + 1e-3 n."""
    return (
        5.0 * np.exp(power_kw / 8.0) / (1.0 + np.exp((power_kw - 20.0) / 8.0))
        + 20.0 * power_kw
        + 1e-3 * speed_rpm
    )


def test_log_space_model_u_grows_when_a_point_is_removed_and_covers_the_error() -> None:
    """As for the linear estimate: at the same scale theta any point removed makes the model u
    of the sum over 200 seconds grow relative to the estimate (the delta method weights each
    second by its estimated rate, so u moves with the estimate; its relative u is the
    variance of ln m's error, which grows as for the linear estimate), and with theta learnt
    again the error stays within 2 u."""
    rng = np.random.default_rng(3)
    q_n, q_p = rng.uniform(1000.0, 2400.0, 200), rng.uniform(0.5, 30.0, 200)
    truth = float(_nox_like(q_n, q_p).sum())

    def case(drop: int | None, theta: float | None = None) -> tuple[float, float]:
        keep = np.arange(PLAN_SPEED.size) != (-1 if drop is None else drop)
        n, p = PLAN_SPEED[keep], PLAN_POWER[keep]
        r = _nox_like(n, p)
        est = float(log_space_estimate(smoother_matrix(n, p, q_n, q_p), r)[0].sum())
        return est, loo_scaled_model_u(n, p, r, q_n, q_p, theta=theta, log_space=True)

    theta = loo_scale(PLAN_SPEED, PLAN_POWER, np.log(_nox_like(PLAN_SPEED, PLAN_POWER)))
    est, u_full = case(None)
    assert theta > 0.0 and u_full > 0.0 and abs(est - truth) <= 2.0 * u_full
    assert case(None, theta)[1] == pytest.approx(u_full)
    for drop in range(PLAN_SPEED.size):
        est_t, u_t = case(drop, theta)
        assert u_t / est_t > u_full / est, drop
        est_d, u_d = case(drop)
        assert abs(est_d - truth) <= 2.0 * u_d, drop
