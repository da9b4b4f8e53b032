"""A test plan that covers the cycle: which steady points to measure so that every second of the
engine trace lies between measured points (docs/method.md §4b).

The cycle's g/km counts every second (:mod:`pipelines.exhaust.cycle_results`); a powered second
outside the grid OPs' cells is interpolated between the measured points in (engine speed, engine
power) when it lies inside their convex hull and extrapolated on a plane when not
(:mod:`pipelines.core.cycle_estimate`). So the plan is judged by the positive engine work of
the seconds that are *held*: in a measured cell or inside the hull,

    held_pct = 100 (W_cells + W_hull) / W_cycle,  W = sum over seconds of max(P_e, 0) * 1 s,

and the plan adds points until held_pct reaches the target (90 % by default) or the budget of
points is spent. The points, in order:

1. the grid OPs p1..pN, role ``grid``: the paper's Table 4, with their time shares;
2. ``idle``: the idle speed at zero torque, which the standstill, neutral and clutch-open seconds
   run at (an engine running without load; its rate replaces the extrapolation to zero load);
3. ``h1, h2, ...``, role ``high_power``: greedy, each the powered second of the cycle outside
   the current hull whose addition holds the most work, among the corners of the convex hull of
   the seconds still outside (ties: the first corner); a second of the trace is a point the
   engine reaches on the vehicle, so it lies under the full-load curve;
4. ``f1, f2, ...``, role ``fill``: once the target is reached, ``fill_points`` more (4 by
   default, within the budget), each the powered second whose addition most lowers the model
   variance of the cycle's sum with each second weighted by its positive work, a^T K a of
   :func:`pipelines.core.cycle_estimate.sum_error_form` (the form of the model
   uncertainty, for theta = 1). The work weighting stands for the rates before any is measured:
   the cycle's fuel and emissions are carried by its work (a Willans line; and NOx's model
   error, in log space, weighs each second by its rate: cycle_estimate's module docstring), so
   a second without load hardly matters and one at 30 kW does. It depends on where the points
   and the seconds lie and on the cycle's power, not on any rate, so the plan is made before
   measuring and reads no map. A greedy sequential design
   minimising the integrated prediction variance (Sacks, Welch, Mitchell & Wynn, Statistical
   Science 4, 1989, on designs for computer experiments); it puts points inside the large
   triangles that hold many seconds, where the hull's corners leave the estimate between points
   far apart (on the demo the torque between the grid OPs' 100 N m and the high-power points'
   240 N m, where the NOx rate changes from exponential to nearly linear in load:
   docs/operating_points.md).

Greedy selection maximising coverage is the classic approximation to maximum coverage (within
1 - 1/e of the optimum for a submodular coverage, Nemhauser, Wolsey & Fisher, Math. Programming
14, 1978); the hull's work is not strictly submodular, so here it is a heuristic that the
benchmark measures (docs/operating_points.md).

Per point: ``cycle_seconds`` (the seconds it stands for: the grid OP's cell, the idle seconds, and
for every other point the held powered seconds outside the cells nearest to it in the
normalised coordinates) and ``effective_seconds`` = sum_k H_ki, its weight in the estimate
(the smoother H of :mod:`pipelines.core.cycle_estimate` over every powered and idle second,
the cells' seconds included, as :mod:`pipelines.exhaust.cycle_results` estimates them):
d(g/km)/d(rate_i) = effective_seconds / d. ``expected_u_share_pct``: the share of point i in
sum_j (effective_seconds_j P_j)^2, the share of the independent (random) instrument variance of
the g/km if each rate's uncertainty is proportional to its power (a rate roughly proportional to
load, as fuel is by the Willans line); an expectation before measuring, not a budget. It stands
for fuel and CO2 (the linear estimate). ``expected_nox_u_share_pct``: the same for NOx, in the
log-space estimate's weights (the delta method's J_kj = m_hat_k H_kj / r_j of
:func:`pipelines.core.cycle_estimate.log_space_estimate`; with u_j proportional to r_j the point's
term is (sum_k m_hat_k H_kj)^2), m_hat the prior's NOx rate below.

**The expected NOx model u before measuring** (``expected_nox_model_u_pct``, cumulative like
``held_work_pct``: with this point and every point above it). The estimate's own model u
(:func:`pipelines.core.cycle_estimate.loo_scaled_model_u`, log space: t factor, theta from the
leave-one-out errors of ln r, each second weighted by its rate) computed on the rates of a prior
(:func:`prior_nox_rate`) at the plan's points and the cycle's seconds, over the prior's estimated
cycle sum: what the estimate would state if the engine were the prior. The prior is what a lab
knows before measuring, from published orders of magnitude, not this engine's map:

- fuel per second on a Willans line in torque, m_f ~ n (T + T_f) (Guzzella & Sciarretta,
  *Vehicle Propulsion Systems*, Springer, on engine models), the friction torque T_f a tenth of
  the maximum torque (an fmep of 1.5-2 bar against a full-load bmep of 18-20 bar of a
  turbocharged diesel: Heywood, *Internal Combustion Engine Fundamentals*, 1988, ch. 13 and 15);
- NOx per fuel at the Zeldovich rate exp(-69 090 K / T_b) (Heywood §11.2, Eq. 11.8), the
  burned-gas temperature T_b rising linearly with the fuel per cycle phi = (T + T_f) / (T_max +
  T_f) from 2300 K at no load to 2700 K at full load (assumed: the order of the adiabatic flame
  temperature of diesel fuel in air, Heywood ch. 3): NOx per fuel about 50-fold from no load to
  full load, the rate convex in load.

``target_u_pct``: fill points beyond ``fill_points``, each by the same greedy step, while the
expected NOx model u is above the target, within the budget. It is an expectation on the prior,
not a bound on the u the measured points will show: the prior has no knee that a real map may
have (docs/operating_points.md: on the class-2 van the measured u is larger than the prior's).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import polars as pl
from scipy.spatial import ConvexHull, QhullError

from pipelines.core.cycle_estimate import (
    inside_hull,
    loo_scaled_model_u,
    smoother_matrix,
    sum_error_form,
)
from pipelines.cycle.clustering import sampling_frequency_hz
from pipelines.cycle.coverage import positive_power_kw, second_modes, seconds_per_operating_point

FloatArray = npt.NDArray[np.float64]

DEFAULT_TARGET_WORK_PCT = 90.0
"""The share of the positive engine work the measured points must hold (cells or hull)."""
DEFAULT_BUDGET_POINTS = 10
"""At most this many points beyond the grid OPs (idle and fill points included)."""
DEFAULT_FILL_POINTS = 4
"""Fill points after the target is reached, within the budget (module docstring)."""
PRIOR_FRICTION_TORQUE_FRACTION = 0.1
"""The prior's friction torque over the maximum torque (module docstring: fmep / bmep)."""
PRIOR_BURNED_GAS_K = (2300.0, 2700.0)
"""The prior's burned-gas temperature at no load and at full load [K] (module docstring)."""
ZELDOVICH_ACTIVATION_K = 69090.0
"""The activation temperature of N2 + O -> NO, the rate-limiting step (Heywood Eq. 11.8)."""
FILL_QUERY_STEP = 1.0 / 30.0
FILL_CANDIDATE_STEP = 1.0 / 12.0
"""The fill step's resolution in the normalised coordinates (each axis over the points'
range): the seconds summed on cells of 1/30 (weights: seconds per cell), the candidates one
second per cell of 1/12 (module docstring)."""
PLAN_COLUMNS: tuple[str, ...] = (
    "op",
    "role",
    "engine_speed_rpm",
    "engine_torque_nm",
    "power_kw",
    "share_pct",
    "cycle_seconds",
    "effective_seconds",
    "expected_u_share_pct",
    "expected_nox_u_share_pct",
    "held_work_pct",
    "expected_nox_model_u_pct",
)
"""The plan's columns; ``held_work_pct`` and ``expected_nox_model_u_pct`` are cumulative: with
this point and every point above it."""


def _power_kw(speed_rpm: FloatArray, torque_nm: FloatArray) -> FloatArray:
    """P = 2 pi n T / 60 [kW] (Eq. 16)."""
    return speed_rpm * torque_nm * np.pi / 30.0 / 1e3


def held_work_pct(
    point_speed_rpm: FloatArray,
    point_power_kw: FloatArray,
    speed_rpm: FloatArray,
    power_kw: FloatArray,
    in_cell: npt.NDArray[np.bool_],
) -> float:
    """The positive work of the powered seconds held by the points (in a cell or inside the
    hull) in % of all positive work (module docstring)."""
    total = float(power_kw.sum())
    if total <= 0.0:
        return 100.0
    rest = (~in_cell) & (power_kw > 0)
    inside = np.zeros_like(rest)
    if rest.any():
        inside[rest] = inside_hull(point_speed_rpm, point_power_kw, speed_rpm[rest], power_kw[rest])
    return 100.0 * float(power_kw[in_cell | inside].sum()) / total


def prior_nox_rate(
    speed_rpm: npt.ArrayLike, power_kw: npt.ArrayLike, max_torque_nm: float
) -> FloatArray:
    """The prior's NOx rate at (speed, power), up to a constant factor (module docstring):
    n phi exp(E / T_full - E / T_b), phi = (T + T_f) / (T_max + T_f) the fuel per cycle, T_b
    from 2300 K (phi = 0) to 2700 K (phi = 1), E the Zeldovich activation temperature; 1 per rpm
    at full load. Only its shape enters a relative u."""
    n = np.asarray(speed_rpm, dtype=np.float64)
    torque = np.asarray(power_kw, dtype=np.float64) * 30e3 / np.pi / np.maximum(n, 1.0)
    friction = PRIOR_FRICTION_TORQUE_FRACTION * max_torque_nm
    phi = np.maximum(torque + friction, 0.0) / (max_torque_nm + friction)
    t_low, t_full = PRIOR_BURNED_GAS_K
    t_b = t_low + (t_full - t_low) * phi
    return n * phi * np.exp(ZELDOVICH_ACTIVATION_K * (1.0 / t_full - 1.0 / t_b))


def expected_nox_model_u_pct(
    point_speed_rpm: FloatArray,
    point_power_kw: FloatArray,
    query_speed_rpm: FloatArray,
    query_power_kw: FloatArray,
    max_torque_nm: float,
) -> float:
    """100 u_model / E of the log-space NOx estimate on the prior's rates (module docstring):
    :func:`pipelines.core.cycle_estimate.loo_scaled_model_u` over the queries' estimated sum
    exp(H ln r). NaN when the points give too few degrees of freedom for the model u."""
    r = prior_nox_rate(point_speed_rpm, point_power_kw, max_torque_nm)
    u = loo_scaled_model_u(
        point_speed_rpm, point_power_kw, r, query_speed_rpm, query_power_kw, log_space=True
    )
    if not np.isfinite(u):
        return float("nan")
    h = smoother_matrix(point_speed_rpm, point_power_kw, query_speed_rpm, query_power_kw)
    return 100.0 * u / float(np.exp(h @ np.log(r)).sum())


def _hull_vertices(
    rows: npt.NDArray[np.intp], speed_rpm: FloatArray, power_kw: FloatArray
) -> npt.NDArray[np.intp]:
    """The seconds among ``rows`` at the corners of their convex hull in (speed, power): adding
    a point grows the measured hull, and a corner of the outside seconds grows it furthest
    (the candidates of the greedy step); all of ``rows`` when they span no polygon."""
    if rows.size < 3:
        return rows
    try:
        hull = ConvexHull(np.column_stack([speed_rpm[rows], power_kw[rows]]))
    except QhullError:
        return rows
    return rows[hull.vertices]


def plan_test_points(
    trace: pl.DataFrame,
    grid_ops: pl.DataFrame,
    idle_speed_rpm: float,
    *,
    target_work_pct: float = DEFAULT_TARGET_WORK_PCT,
    budget_points: int = DEFAULT_BUDGET_POINTS,
    fill_points: int = DEFAULT_FILL_POINTS,
    target_u_pct: float | None = None,
    max_torque_nm: float | None = None,
) -> pl.DataFrame:
    """The test plan (module docstring): the grid OPs, idle, high-power points until the
    target or the budget, then ``fill_points`` fill points within the budget, and with
    ``target_u_pct`` more while the prior's expected NOx model u is above it, within the budget;
    :data:`PLAN_COLUMNS`, one row per point in measurement order.

    ``trace``: the ``engine_trace`` artefact; ``grid_ops``: the ``operating_points`` one (``op,
    engine_speed_rpm, engine_torque_nm, share_pct`` and the cell bounds); ``max_torque_nm``: the
    engine's, for the prior (default: the trace's largest torque)."""
    if budget_points < 0:
        raise ValueError(f"budget_points must be at least 0, got {budget_points}")
    if fill_points < 0:
        raise ValueError(f"fill_points must be at least 0, got {fill_points}")
    if not 0.0 < target_work_pct <= 100.0:
        raise ValueError(f"target_work_pct must be in (0, 100], got {target_work_pct}")
    if target_u_pct is not None and not target_u_pct > 0.0:
        raise ValueError(f"target_u_pct must be above 0, got {target_u_pct}")
    speed = trace["engine_speed_rpm"].cast(pl.Float64).to_numpy()
    torque = trace["engine_torque_nm"].cast(pl.Float64).fill_null(np.nan).to_numpy()
    power = positive_power_kw(trace)
    mode = second_modes(trace).to_numpy()
    cell = seconds_per_operating_point(trace, grid_ops).to_numpy()
    in_cell = np.array([c is not None for c in cell]) & (mode == "powered")
    ops = grid_ops["op"].cast(pl.String).to_list()
    n_pts = list(grid_ops["engine_speed_rpm"].cast(pl.Float64).to_numpy())
    t_pts = list(grid_ops["engine_torque_nm"].cast(pl.Float64).to_numpy())
    roles = ["grid"] * len(ops)
    extra = 0
    if budget_points >= 1 and (mode == "idle").any():
        ops.append("idle")
        n_pts.append(float(idle_speed_rpm))
        t_pts.append(0.0)
        roles.append("idle")
        extra = 1

    def held_now(ns: list[float], ts: list[float]) -> float:
        n_a, t_a = np.asarray(ns), np.asarray(ts)
        return held_work_pct(n_a, _power_kw(n_a, t_a), speed, power, in_cell)

    k = 0
    while extra < budget_points and held_now(n_pts, t_pts) < target_work_pct:
        pts_p = _power_kw(np.asarray(n_pts), np.asarray(t_pts))
        rest = np.flatnonzero((mode == "powered") & ~in_cell)
        outside = rest[~inside_hull(np.asarray(n_pts), pts_p, speed[rest], power[rest])]
        if outside.size == 0:
            break
        cand = _hull_vertices(outside, speed, power)
        scores = [held_now([*n_pts, float(speed[c])], [*t_pts, float(torque[c])]) for c in cand]
        best = int(cand[int(np.argmax(scores))])
        k += 1
        extra += 1
        ops.append(f"h{k}")
        n_pts.append(float(speed[best]))
        t_pts.append(float(torque[best]))
        roles.append("high_power")
    powered = np.flatnonzero((mode == "powered") & (power > 0))
    if max_torque_nm is None:
        max_torque_nm = float(np.nanmax(torque[powered])) if powered.size else 1.0
    est = (mode == "powered") | (mode == "idle")  # the seconds the estimate sums
    q_n, q_p = speed[est], np.where(mode == "powered", power, 0.0)[est]

    def expected_now(ns: list[float], ts: list[float]) -> float:
        n_a = np.asarray(ns)
        return expected_nox_model_u_pct(
            n_a, _power_kw(n_a, np.asarray(ts)), q_n, q_p, max_torque_nm
        )

    f = 0
    while powered.size and extra < budget_points:
        if f >= fill_points and (
            target_u_pct is None or expected_now(n_pts, t_pts) <= target_u_pct
        ):  # NaN (too few points for a model u) is not within the target
            break
        best = _fill_point(np.asarray(n_pts), np.asarray(t_pts), speed, power, powered, mode)
        f += 1
        extra += 1
        ops.append(f"f{f}")
        n_pts.append(float(speed[best]))
        t_pts.append(float(torque[best]))
        roles.append("fill")
    held = [held_now(n_pts[: i + 1], t_pts[: i + 1]) for i in range(len(ops))]
    expected = [expected_now(n_pts[: i + 1], t_pts[: i + 1]) for i in range(len(ops))]
    plan = _with_durations(
        trace, grid_ops, ops, roles, np.asarray(n_pts), np.asarray(t_pts), held, in_cell
    )
    p_all = _power_kw(np.asarray(n_pts), np.asarray(t_pts))
    h = smoother_matrix(np.asarray(n_pts), p_all, q_n, q_p)
    m_hat = np.exp(h @ np.log(prior_nox_rate(np.asarray(n_pts), p_all, max_torque_nm)))
    nox_weight = (h.T @ m_hat) ** 2  # the delta method's weight of each point, squared
    return plan.with_columns(
        pl.Series("expected_nox_u_share_pct", 100.0 * nox_weight / nox_weight.sum()),
        pl.Series("expected_nox_model_u_pct", expected, dtype=pl.Float64),
    ).select(PLAN_COLUMNS)


def _fill_point(
    n_pts: FloatArray,
    t_pts: FloatArray,
    speed: FloatArray,
    power: FloatArray,
    powered: npt.NDArray[np.intp],
    mode: npt.NDArray[np.object_],
) -> int:
    """The powered second whose addition to the points most lowers the model variance form of
    the cycle's sum, each second weighted by its positive work (module docstring, step 4)."""
    p_pts = _power_kw(n_pts, t_pts)
    sn, sp = float(np.ptp(n_pts)) or 1.0, float(np.ptp(p_pts)) or 1.0
    est = (mode == "powered") | (mode == "idle")
    q_n, q_p = speed[est], np.where(mode == "powered", power, 0.0)[est]
    cells = np.round(np.column_stack([q_n / sn, q_p / sp]) / FILL_QUERY_STEP)
    _, first, inverse = np.unique(cells, axis=0, return_index=True, return_inverse=True)
    weight = np.bincount(inverse.ravel(), weights=q_p).astype(np.float64)  # work per cell
    cand_cells = np.round(
        np.column_stack([speed[powered] / sn, power[powered] / sp]) / FILL_CANDIDATE_STEP
    )
    _, cand_first = np.unique(cand_cells, axis=0, return_index=True)
    cand = powered[np.sort(cand_first)]
    forms = [
        sum_error_form(
            np.append(n_pts, speed[c]), np.append(p_pts, power[c]), q_n[first], q_p[first], weight
        )
        for c in cand
    ]
    return int(cand[int(np.argmin(forms))])


def _with_durations(
    trace: pl.DataFrame,
    grid_ops: pl.DataFrame,
    ops: list[str],
    roles: list[str],
    n_pts: FloatArray,
    t_pts: FloatArray,
    held: list[float],
    in_cell: npt.NDArray[np.bool_],
) -> pl.DataFrame:
    """The plan's rows with each point's cycle seconds, effective seconds and expected share of
    the instrument variance (module docstring)."""
    speed = trace["engine_speed_rpm"].cast(pl.Float64).to_numpy()
    power = positive_power_kw(trace)
    mode = second_modes(trace).to_numpy()
    cell = seconds_per_operating_point(trace, grid_ops).to_numpy()
    p_pts = _power_kw(n_pts, t_pts)
    shares = dict(
        zip(grid_ops["op"].cast(pl.String), grid_ops["share_pct"].cast(pl.Float64), strict=True)
    )
    t_i = np.array([np.count_nonzero(in_cell & (cell == op)) for op in ops], dtype=np.float64)
    est = (mode == "powered") | (mode == "idle")  # the cells' seconds are estimated too
    q_p = np.where(mode == "powered", power, 0.0)[est]
    h = smoother_matrix(n_pts, p_pts, speed[est], q_p)
    effective = h.sum(axis=0)
    # the seconds each point stands for: cells, idle, and the rest to the nearest point
    sn, sp = float(np.ptp(n_pts)) or 1.0, float(np.ptp(p_pts)) or 1.0
    rest = (mode == "powered") & ~in_cell
    d2 = (speed[rest, None] / sn - n_pts[None, :] / sn) ** 2 + (
        power[rest, None] / sp - p_pts[None, :] / sp
    ) ** 2
    nearest = np.bincount(d2.argmin(axis=1), minlength=len(ops)) if rest.any() else 0
    seconds = t_i + nearest
    if "idle" in ops:
        seconds[ops.index("idle")] += float(np.count_nonzero(mode == "idle"))
    weight = (effective * np.maximum(p_pts, 1e-3)) ** 2
    return pl.DataFrame(
        {
            "op": ops,
            "role": roles,
            "engine_speed_rpm": n_pts,
            "engine_torque_nm": t_pts,
            "power_kw": p_pts,
            "share_pct": [shares.get(op) for op in ops],
            "cycle_seconds": seconds.astype(np.int64),
            "effective_seconds": effective,
            "expected_u_share_pct": 100.0 * weight / weight.sum(),
            "held_work_pct": held,
        },
        schema_overrides={"share_pct": pl.Float64, "held_work_pct": pl.Float64},
    )


def with_sampling_frequency(plan: pl.DataFrame, resolution_deg: float) -> pl.DataFrame:
    """The plan with each point's ``sampling_frequency_khz`` for the crank-angle resolution
    (f = 6 n / resolution, as the grid OPs': :func:`pipelines.cycle.clustering.sampling_frequency_hz`)."""
    f = sampling_frequency_hz(plan["engine_speed_rpm"].to_numpy(), resolution_deg) / 1e3
    return plan.with_columns(pl.Series("sampling_frequency_khz", f))


def plan_as_template(plan: pl.DataFrame, template_text: str) -> str:
    """A campaign template (the text of a template such as ``pipelines/data/bench/
    synthetic_bench.toml``) whose ``[[operating_points]]`` are the plan's: its engine, encoder,
    sensor and fuel plan kept, everything from its first ``[[operating_points]]`` on replaced.
    The synthetic bench takes it (``cyclebench synth --template``) and a real bench reads the
    same points; each carries its ``role``, ``cycle_seconds`` and ``held_work_pct``."""
    lines = template_text.splitlines()
    first = next((i for i, ln in enumerate(lines) if ln.strip() == "[[operating_points]]"), None)
    head = lines if first is None else lines[:first]
    while head and head[-1].lstrip().startswith("#"):  # the old points' own comment
        head.pop()
    out = [
        *head,
        "# The test plan (cyclebench plan, pipelines/cycle/bench_plan.py): the grid OPs of the",
        "# vehicle's clustering (role grid, with their share of the counted seconds), idle and",
        "# the high-power points that make the measured points hold the cycle's positive work.",
    ]
    for r in plan.iter_rows(named=True):
        out += [
            "[[operating_points]]",
            f'op = "{r["op"]}"',
            f'role = "{r["role"]}"',
            f"engine_speed_rpm = {r['engine_speed_rpm']:.1f}",
            f"engine_torque_nm = {r['engine_torque_nm']:.1f}",
            f"sampling_frequency_khz = {r['sampling_frequency_khz']:.1f}",
            *([f"share_pct = {r['share_pct']:.2f}"] if r["share_pct"] is not None else []),
            f"cycle_seconds = {r['cycle_seconds']}",
            f"held_work_pct = {r['held_work_pct']:.1f}",
        ]
    return "\n".join(out) + "\n"
