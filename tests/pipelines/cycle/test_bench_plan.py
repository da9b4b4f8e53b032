"""The test plan (pipelines/cycle/bench_plan.py): the grid OPs kept, idle and high-power points
added until the measured points hold 90 % of the positive work, then fill points where the
estimate's model variance falls most, and more while the prior's expected NOx model u is above a
target; the held work and the prior by hand, the fill points by brute force, the NOx shares by
finite differences of the log-space estimate."""

from __future__ import annotations

import numpy as np
import polars as pl
import pytest

from pipelines.core.cycle_estimate import loo_scaled_model_u, smoother_matrix, sum_error_form
from pipelines.cycle.bench_plan import (
    expected_nox_model_u_pct,
    held_work_pct,
    plan_test_points,
    prior_nox_rate,
)
from pipelines.cycle.clustering import bench_grid_operating_points
from pipelines.cycle.coverage import positive_power_kw, second_modes
from pipelines.cycle.engine_trace import vehicle_engine_trace
from pipelines.cycle.vehicle import load_vehicle


def test_held_work_by_hand() -> None:
    """A square of points in (speed, power): a second inside it is held, one beyond is not; a
    second in a cell is held wherever it lies."""
    n_pts = np.array([1000.0, 1000.0, 2000.0, 2000.0])
    p_pts = np.array([2.0, 10.0, 2.0, 10.0])
    speed = np.array([1500.0, 1500.0, 3000.0, 3000.0])
    power = np.array([5.0, 20.0, 10.0, 0.0])  # inside, beyond, beyond but in a cell, no power
    in_cell = np.array([False, False, True, False])
    assert held_work_pct(n_pts, p_pts, speed, power, in_cell) == pytest.approx(100 * 15 / 35)


@pytest.fixture(scope="module")
def demo() -> tuple[pl.DataFrame, pl.DataFrame, float]:
    v = load_vehicle()
    trace = vehicle_engine_trace(v)
    return trace, bench_grid_operating_points(trace, v.bench), v.engine.idle_speed_rpm


def test_the_plan_holds_90_pct_of_the_work_with_the_grid_ops_kept(demo) -> None:  # type: ignore[no-untyped-def]
    trace, ops, idle = demo
    plan = plan_test_points(trace, ops, idle)
    # the paper's OPs first, with their names and time shares
    grid = plan.filter(pl.col("role") == "grid")
    assert grid["op"].to_list() == ops["op"].to_list()
    assert grid["share_pct"].to_list() == pytest.approx(ops["share_pct"].to_list())
    row_idle = plan.filter(pl.col("role") == "idle").row(0, named=True)
    assert (row_idle["engine_speed_rpm"], row_idle["engine_torque_nm"]) == (idle, 0.0)
    assert plan["held_work_pct"][-1] >= 90.0
    assert plan["held_work_pct"][ops.height - 1] < 60.0  # the grid alone holds about half
    added = plan.filter(pl.col("role") == "high_power")
    assert 1 <= added.height <= 5  # the fewest points that reach the target, within the budget
    # every added point is a second of the trace: under the full-load curve
    v = load_vehicle()
    full = v.engine.full_load_torque_nm(added["engine_speed_rpm"].to_numpy())
    assert np.all(added["engine_torque_nm"].to_numpy() <= full + 1e-9)
    assert plan["held_work_pct"].to_numpy()[ops.height :].tolist() == sorted(
        plan["held_work_pct"].to_numpy()[ops.height :].tolist()
    )
    assert plan["expected_u_share_pct"].sum() == pytest.approx(100.0)
    # the idle point stands for the idle seconds at least
    assert row_idle["cycle_seconds"] >= int((trace["speed_kmh"] == 0).sum())


def test_the_budget_and_the_target_bound_the_plan(demo) -> None:  # type: ignore[no-untyped-def]
    trace, ops, idle = demo
    assert plan_test_points(trace, ops, idle, budget_points=0).height == ops.height
    two = plan_test_points(trace, ops, idle, budget_points=2)
    assert two["role"].to_list()[-2:] == ["idle", "high_power"]
    low = plan_test_points(trace, ops, idle, target_work_pct=60.0)
    assert low.height < plan_test_points(trace, ops, idle).height
    with pytest.raises(ValueError, match="budget_points"):
        plan_test_points(trace, ops, idle, budget_points=-1)
    with pytest.raises(ValueError, match="target_work_pct"):
        plan_test_points(trace, ops, idle, target_work_pct=0.0)


def test_fill_points_lower_the_work_weighted_model_variance_most(demo) -> None:  # type: ignore[no-untyped-def]
    """Each fill point is the second of the cycle whose addition lowers the form a^T K a of the
    cycle's work-weighted sum most (against a brute-force draw of other powered seconds, off
    the plan's candidate cells), the form falls with it, and the plan reads no rate: its
    points are the same whatever was measured (no input carries a rate)."""
    trace, ops, idle = demo
    plan = plan_test_points(trace, ops, idle, fill_points=2)
    assert plan["role"].to_list()[-2:] == ["fill", "fill"]
    assert plan["op"].to_list()[-2:] == ["f1", "f2"]
    assert plan.filter(pl.col("role") == "fill")["held_work_pct"].to_list() == pytest.approx(
        [plan["held_work_pct"][-3]] * 2, abs=1.0
    )  # inside the hull already: they hold no new work, they sharpen the estimate
    speed = trace["engine_speed_rpm"].cast(pl.Float64).to_numpy()
    mode = second_modes(trace).to_numpy()
    power = positive_power_kw(trace)
    est = (mode == "powered") | (mode == "idle")
    q_n, q_p = speed[est], np.where(mode == "powered", power, 0.0)[est]
    n_pts, p_pts = plan["engine_speed_rpm"].to_numpy(), plan["power_kw"].to_numpy()

    def form(n: np.ndarray, p: np.ndarray) -> float:
        return sum_error_form(n, p, q_n, q_p, q_p)  # every second, weighted by its work

    before = form(n_pts[:-2], p_pts[:-2])
    with_f1 = form(n_pts[:-1], p_pts[:-1])
    assert with_f1 < before and form(n_pts, p_pts) < with_f1
    rng = np.random.default_rng(5)
    others = rng.choice(np.flatnonzero((mode == "powered") & (power > 0)), 15, replace=False)
    for c in others:
        alt = form(np.append(n_pts[:-2], speed[c]), np.append(p_pts[:-2], power[c]))
        assert with_f1 <= alt * 1.02, c  # the cells' rounding: within 2 %
    with pytest.raises(ValueError, match="fill_points"):
        plan_test_points(trace, ops, idle, fill_points=-1)


def test_the_prior_by_hand() -> None:
    """Full load (T = T_max): phi = 1, T_b = 2700 K, the rate n; no load: phi = 0.1 / 1.1 and
    T_b = 2300 + 400 phi, so NOx per fuel (rate / phi) is exp(69090 (1/T_b - 1/2700)) = 54 times
    lower (the module docstring's 50-fold)."""
    t_max, n = 285.0, 2000.0
    p_full = n * t_max * np.pi / 30e3
    assert prior_nox_rate([n], [p_full], t_max)[0] == pytest.approx(n)
    phi0 = 0.1 / 1.1
    t_b = 2300.0 + 400.0 * phi0
    none = prior_nox_rate([n], [0.0], t_max)[0]
    assert none == pytest.approx(n * phi0 * np.exp(69090.0 * (1 / 2700.0 - 1 / t_b)))
    assert (n / 1.0) / (none / phi0) == pytest.approx(54.0, rel=0.02)
    # convex in load at fixed speed: the rate's second difference is positive
    p = np.array([10.0, 20.0, 30.0])
    r = prior_nox_rate(np.full(3, n), p, t_max)
    assert r[0] - 2 * r[1] + r[2] > 0


def test_a_target_u_adds_fill_points_until_the_prior_expects_it(demo) -> None:  # type: ignore[no-untyped-def]
    """With ``target_u_pct`` the plan adds fill points beyond ``fill_points`` while the expected
    NOx model u is above it: the same sequence as more fill points (its first rows are the
    plan with fewer), stopping at the first row within the target; the column is the
    estimate's own model u on the prior's rates (recomputed here from cycle_estimate) over the
    prior's estimated sum; an unreachable target stops at the budget."""
    trace, ops, idle = demo
    kw = {"max_torque_nm": 285.0}
    base = plan_test_points(trace, ops, idle, fill_points=1, **kw)
    expected = base["expected_nox_model_u_pct"].to_numpy()
    assert np.isnan(expected[: ops.height - 1]).all()  # too few points for a model u
    target = float(expected[-1]) * 0.8
    more = plan_test_points(trace, ops, idle, fill_points=1, target_u_pct=target, **kw)
    got = more["expected_nox_model_u_pct"].to_numpy()
    n_fill = int((more["role"] == "fill").sum())
    assert n_fill > 1 and got[-1] <= target and np.all(got[base.height - 1 : -1] > target)
    assert (
        more.head(base.height)
        .drop(
            "effective_seconds", "expected_u_share_pct", "expected_nox_u_share_pct", "cycle_seconds"
        )
        .equals(
            base.drop(
                "effective_seconds",
                "expected_u_share_pct",
                "expected_nox_u_share_pct",
                "cycle_seconds",
            )
        )
    )
    speed = trace["engine_speed_rpm"].cast(pl.Float64).to_numpy()
    mode = second_modes(trace).to_numpy()
    power = positive_power_kw(trace)
    est = (mode == "powered") | (mode == "idle")
    q_n, q_p = speed[est], np.where(mode == "powered", power, 0.0)[est]
    n_pts, p_pts = more["engine_speed_rpm"].to_numpy(), more["power_kw"].to_numpy()
    r = prior_nox_rate(n_pts, p_pts, 285.0)
    u = loo_scaled_model_u(n_pts, p_pts, r, q_n, q_p, log_space=True)
    e = np.exp(smoother_matrix(n_pts, p_pts, q_n, q_p) @ np.log(r)).sum()
    assert got[-1] == pytest.approx(100 * u / e, rel=1e-9)
    assert expected_nox_model_u_pct(n_pts, p_pts, q_n, q_p, 285.0) == pytest.approx(got[-1])
    capped = plan_test_points(trace, ops, idle, budget_points=9, target_u_pct=0.01, **kw)
    assert capped.height == ops.height + 9
    with pytest.raises(ValueError, match="target_u_pct"):
        plan_test_points(trace, ops, idle, target_u_pct=0.0)
    # the NOx shares: the delta method's (r_j dE/dr_j)^2 by finite differences of the
    # log-space sum E = sum_k exp(H ln r)_k, each rate's u proportional to the rate
    h = smoother_matrix(n_pts, p_pts, q_n, q_p)

    def total(rates: np.ndarray) -> float:
        return float(np.exp(h @ np.log(rates)).sum())

    grad = np.array(
        [
            (total(r * (1 + 1e-6 * (np.arange(r.size) == j))) - total(r)) / 1e-6
            for j in range(r.size)
        ]
    )
    share = 100 * grad**2 / np.sum(grad**2)
    assert more["expected_nox_u_share_pct"].to_numpy() == pytest.approx(share, abs=1e-3)
