"""How well N operating points stand for the cycle, and a selection that does better.

Truth: an engine map (:mod:`pipelines.core.engine_map`; the synthetic bench's forward model) gives
the mass rate of fuel, CO2, NOx and CO at every second of the back-calculated engine trace; the
cycle integral is M = sum_i m(n_i, T_i) * 1 s over the counted seconds.

Counted seconds: exactly those the clustering counts today (:func:`pipelines.cycle.clustering.
counted_mask`: in traction, at or above the bench's minimum-torque curve, finite torque). Idle,
standstill, clutch-open, braking/coasting (motoring) and below-minimum seconds are on neither
side of the comparison; :func:`whole_cycle_shares_pct` states how much of the whole cycle's
mass they hold under stated assumptions.

N-OP estimate (the paper's cycle weighting, docs/method.md §4 and §7.6): M_N = sum_k m(OP_k) w_k
t_c, with w_k the OP's time share and t_c the counted time. Shares are renormalised over the
selected OPs (w_k = s_k / sum_selected s, as ``cycle_weighted_emissions`` does); the estimate
without renormalisation (w_k = s_k over all counted seconds, the uncovered cells contributing
nothing) is reported beside it. Relative error e = M_N / M - 1.

Selections:
- ``grid``: the paper's density-grid clustering (:mod:`pipelines.cycle.clustering`, steps 1-6),
  the N densest cells, at the vehicle's grid step and at other steps.
- ``pam_time`` / ``pam_work``: weighted k-medoids, PAM (Kaufman & Rousseeuw, *Finding Groups in
  Data*, Wiley 1990, ch. 2: BUILD then SWAP until no swap lowers the cost), on the counted
  seconds in speed-torque coordinates normalised by the vehicle's grid steps (the clustering's own
  metric, step 5), minimising sum_i w_i d(x_i, nearest medoid) with w_i = 1 s (time) or w_i =
  the second's positive engine work P_i * 1 s (work: the mass of fuel and NOx goes with work).
  The swap gain of every (medoid, candidate) pair is computed at once by the decomposition of
  Schubert & Rousseeuw (FastPAM1, SISAP 2019 / Information Systems 2021), giving the same swaps
  as PAM. Every counted second is assigned to its nearest medoid, so the selection covers all
  counted seconds; the shares come from that assignment (seconds, not work).
The bench-time budget is the number of OPs N (each OP costs one steady-state measurement per fuel).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numba
import numpy as np
import numpy.typing as npt
import polars as pl

from pipelines.core.engine_map import (
    SPECIES,
    EngineMap,
    ReferenceEngine,
    vehicle_mass_rate_g_per_s,
)
from pipelines.cycle.clustering import (
    counted_mask,
    grid_cells,
    sampling_frequency_hz,
    select_operating_points,
)
from pipelines.cycle.coverage import second_modes
from pipelines.cycle.vehicle import Engine

FloatArray = npt.NDArray[np.float64]

PAM_WEIGHTINGS: tuple[str, ...] = ("time", "work")
"""The k-medoids weightings: ``time`` (1 per second), ``work`` (positive engine work per second)."""
DEFAULT_N_RANGE: tuple[int, ...] = tuple(range(3, 16))
"""N = 3 ... 15 operating points."""
DEFAULT_GRID_FACTORS: tuple[float, ...] = (0.5, 1.0, 1.5, 2.0)
"""Grid steps compared: the vehicle's step (1.0) and half, 1.5 and twice it on both axes."""

ERROR_COLUMNS: tuple[str, ...] = (
    "method",
    "selection",
    "speed_step_rpm",
    "torque_step_nm",
    "n_ops",
    "n_ops_selected",
    "species",
    "truth_g",
    "estimate_g",
    "error_pct",
    "abs_error_pct",
    "estimate_unrenormalised_g",
    "error_unrenormalised_pct",
    "covered_seconds_pct",
    "counted_seconds",
)


@dataclass(frozen=True)
class CountedTrace:
    """The counted seconds of an engine trace: speed, torque, positive power and their positions."""

    speed_rpm: FloatArray
    torque_nm: FloatArray
    power_kw: FloatArray
    index: npt.NDArray[np.intp]


@dataclass(frozen=True)
class OperatingPointSet:
    """N representative points: positions among the counted seconds, and the counted seconds each
    stands for (``seconds``; their sum is ``covered_seconds``, at most the counted time)."""

    representative: npt.NDArray[np.intp]
    seconds: FloatArray
    counted_seconds: float

    @property
    def covered_seconds(self) -> float:
        return float(self.seconds.sum())


def counted_trace(trace: pl.DataFrame) -> CountedTrace:
    """The seconds the clustering counts (:func:`~pipelines.cycle.clustering.counted_mask`) of an
    ``engine_trace`` frame (``engine_speed_rpm, engine_torque_nm, in_traction,
    below_min_torque``); P = 2 pi n T / 60 [kW]."""
    torque = trace["engine_torque_nm"].cast(pl.Float64).fill_null(np.nan).to_numpy()
    speed = trace["engine_speed_rpm"].cast(pl.Float64).to_numpy()
    mask = counted_mask(trace["in_traction"], trace["below_min_torque"], torque) & np.isfinite(
        speed
    )
    idx = np.flatnonzero(mask)
    n, t = speed[idx], torque[idx]
    return CountedTrace(n, t, n * t * np.pi / 30.0 / 1e3, idx)


# ------------------------------------------------------------------------------------------
# Integrals
# ------------------------------------------------------------------------------------------
def cycle_integral_g(rates_g_per_s: dict[str, FloatArray], dt_s: float = 1.0) -> dict[str, float]:
    """M = sum_i m_i dt per species [g] (the per-second integral of the trace)."""
    return {s: float(np.sum(v) * dt_s) for s, v in rates_g_per_s.items()}


def n_op_estimate_g(
    op_rates_g_per_s: dict[str, FloatArray],
    op_seconds: npt.ArrayLike,
    counted_seconds: float,
    *,
    renormalise: bool = True,
) -> dict[str, float]:
    """M_N = sum_k m_k w_k t_c [g]: w_k = s_k / sum(s) when ``renormalise`` (the shares of the
    selected OPs only), else s_k / t_c (uncovered seconds count as zero)."""
    s = np.asarray(op_seconds, dtype=np.float64)
    total = float(s.sum()) if renormalise else float(counted_seconds)
    if not total > 0:
        raise ValueError("the operating points stand for no counted seconds")
    w = s / total
    return {sp: float(np.sum(v * w) * counted_seconds) for sp, v in op_rates_g_per_s.items()}


def whole_cycle_shares_pct(
    trace: pl.DataFrame, emap: EngineMap, engine: ReferenceEngine | None = None
) -> dict[str, float]:
    """The counted seconds' share of the whole cycle's mass per species [%], under these
    assumptions: idle, standstill, neutral and clutch-open seconds run at 0 N m at their speed;
    braking/coasting in gear (engaged, no traction) is motoring with fuel cut-off (no fuel, no
    emissions); below-minimum traction seconds run at their torque."""
    ct = counted_trace(trace)
    speed = trace["engine_speed_rpm"].cast(pl.Float64).to_numpy()
    torque = trace["engine_torque_nm"].cast(pl.Float64).fill_null(np.nan).to_numpy()
    in_tr = trace["in_traction"].to_numpy().astype(bool)
    engaged = (trace["gear"].cast(pl.Int64).to_numpy() > 0) & ~trace[
        "clutch_disengaged"
    ].to_numpy().astype(bool)
    moving = trace["speed_kmh"].cast(pl.Float64).to_numpy() > 0
    motoring = engaged & moving & ~in_tr
    t_eff = np.where(in_tr, torque, 0.0)
    rates = vehicle_mass_rate_g_per_s(emap, speed, t_eff, engine)
    counted = cycle_integral_g({s: v[ct.index] for s, v in rates.items()})
    whole = cycle_integral_g({s: np.where(motoring, 0.0, v) for s, v in rates.items()})
    return {s: 100.0 * counted[s] / whole[s] for s in rates}


def whole_cycle_mass_g(
    trace: pl.DataFrame,
    emap: EngineMap,
    engine: ReferenceEngine | None = None,
    *,
    overrun: str = "fuel_cut",
) -> dict[str, float]:
    """The truth over every second of the trace [g per species]: powered seconds at the map's
    rate at their speed and torque, idle seconds (standstill, neutral, clutch open) at the map's
    zero-torque rate at their speed, overrun seconds at nothing (``overrun="fuel_cut"``) or at
    the zero-torque rate (``"idle"``) (:func:`pipelines.cycle.coverage.second_modes`). For tests
    and benchmarks: an estimate never reads a map (a real lab has none)."""
    mode = second_modes(trace).to_numpy()
    speed = trace["engine_speed_rpm"].cast(pl.Float64).to_numpy()
    torque = trace["engine_torque_nm"].cast(pl.Float64).fill_null(np.nan).to_numpy()
    t_eff = np.where(mode == "powered", torque, 0.0)
    rates = vehicle_mass_rate_g_per_s(emap, speed, t_eff, engine)
    off = (mode == "overrun") if overrun == "fuel_cut" else np.zeros(mode.size, dtype=bool)
    return cycle_integral_g({s: np.where(off, 0.0, v) for s, v in rates.items()})


# ------------------------------------------------------------------------------------------
# Selections
# ------------------------------------------------------------------------------------------
def grid_selection(
    ct: CountedTrace,
    speed_step_rpm: float,
    torque_step_nm: float,
    n_ops: int,
    *,
    speed_origin_rpm: float = 0.0,
    torque_origin_nm: float = 0.0,
) -> OperatingPointSet:
    """The paper's grid clustering of the counted seconds, the ``n_ops`` densest cells
    (:func:`~pipelines.cycle.clustering.grid_cells`, :func:`select_operating_points`)."""
    cells = grid_cells(
        ct.speed_rpm,
        ct.torque_nm,
        speed_step_rpm,
        torque_step_nm,
        speed_origin_rpm=speed_origin_rpm,
        torque_origin_nm=torque_origin_nm,
    )
    ops = select_operating_points(cells, n_ops)
    return OperatingPointSet(
        ops["representative_index"].to_numpy().astype(np.intp),
        ops["n_points"].to_numpy().astype(np.float64),
        float(ct.speed_rpm.size),
    )


def _distances_to(x: FloatArray, rows: npt.NDArray[np.intp]) -> FloatArray:
    """Euclidean distances [len(rows), m] from the points ``x[rows]`` to every point."""
    diff = x[rows][:, None, :] - x[None, :, :]
    return np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))


def _nearest_two(
    x: FloatArray, medoids: npt.NDArray[np.intp]
) -> tuple[npt.NDArray[np.intp], FloatArray, FloatArray]:
    """Per point: the position (in ``medoids``) of its nearest medoid, that distance and the
    distance to the second nearest (inf with one medoid)."""
    dm = _distances_to(x, medoids)
    order = np.argsort(dm, axis=0, kind="stable")
    cols = np.arange(x.shape[0])
    near = order[0]
    d1 = dm[near, cols]
    d2 = dm[order[1], cols] if medoids.size > 1 else np.full(cols.size, np.inf)
    return near, d1, d2


@numba.njit(cache=True)
def _build_gains(x: FloatArray, w: FloatArray, d1: FloatArray) -> FloatArray:  # pragma: no cover
    """BUILD: the cost decrease sum_i w_i max(d1_i - d_hi, 0) of adding each point h (2-D)."""
    m = x.shape[0]
    gain = np.zeros(m)
    for h in range(m):
        g = 0.0
        xh0, xh1 = x[h, 0], x[h, 1]
        for i in range(m):
            dx, dy = xh0 - x[i, 0], xh1 - x[i, 1]
            r = d1[i] - np.sqrt(dx * dx + dy * dy)
            if r > 0.0:
                g += w[i] * r
        gain[h] = g
    return gain


@numba.njit(cache=True)
def _swap_deltas(
    x: FloatArray,
    w: FloatArray,
    d1: FloatArray,
    d2: FloatArray,
    near: npt.NDArray[np.intp],
    is_medoid: npt.NDArray[np.bool_],
    k: int,
) -> FloatArray:  # pragma: no cover
    """SWAP: the cost change [m, k] of replacing medoid j by point h (2-D points). A point i
    closer to h than to its medoid gains d_ih - d1_i whichever medoid leaves; otherwise only the
    removal of its own medoid moves it, to min(d_ih, d2_i) (FastPAM1 decomposition)."""
    m = x.shape[0]
    delta = np.empty((m, k))
    for h in range(m):
        if is_medoid[h]:
            delta[h, :] = np.inf
            continue
        a = 0.0
        b = np.zeros(k)
        xh0, xh1 = x[h, 0], x[h, 1]
        for i in range(m):
            dx, dy = xh0 - x[i, 0], xh1 - x[i, 1]
            dih = np.sqrt(dx * dx + dy * dy)
            if dih < d1[i]:
                a += w[i] * (dih - d1[i])
            else:
                b[near[i]] += w[i] * (min(dih, d2[i]) - d1[i])
        for j in range(k):
            delta[h, j] = a + b[j]
    return delta


def weighted_k_medoids(
    points: npt.ArrayLike,
    weights: npt.ArrayLike,
    k: int,
    *,
    init: Sequence[int] | None = None,
    max_swaps: int = 1000,
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp], float]:
    """Weighted PAM (Kaufman & Rousseeuw 1990, ch. 2) with Euclidean distance on 2-D points
    (m, 2): minimises C = sum_i w_i min_k ||x_i - x_{m_k}||.

    BUILD: the first medoid minimises C; each next one lowers C most. SWAP: the (medoid,
    non-medoid) exchange that lowers C most is made while it lowers C; all k (n - k) gains come
    from one pass, dC(j, h) = sum_i w_i min(d_ih - d1_i, 0) + sum_{i: near(i) = j, d_ih >= d1_i}
    w_i [min(d_ih, d2_i) - d1_i] (Schubert & Rousseeuw's FastPAM1 decomposition; numba kernels,
    no distance matrix). ``init``: medoids to start from (e.g. the solution for k - 1, a warm
    start; BUILD adds the rest). Returns the medoids (positions in ``points``, ascending), each point's
    label (position in the medoid array) and C.
    """
    x = np.ascontiguousarray(np.asarray(points, dtype=np.float64))
    w = np.ascontiguousarray(np.asarray(weights, dtype=np.float64))
    if x.ndim != 2 or x.shape[1] != 2:
        raise ValueError("points must be an (m, 2) array (normalised speed, torque)")
    m = x.shape[0]
    if w.shape != (m,) or np.any(w < 0) or not np.all(np.isfinite(w)):
        raise ValueError("weights must be one finite, non-negative value per point")
    if not 1 <= k <= m:
        raise ValueError(f"k must be within 1..{m}, got {k}")
    # first medoid: least total distance; against a reference distance L above every pairwise
    # distance the BUILD gain is L sum(w) - sum_i w_i d_hi, largest for that point
    span = float(np.sqrt(np.sum((x.max(axis=0) - x.min(axis=0)) ** 2)))
    d1 = np.full(m, 2.0 * span + 1.0)
    medoids: list[int] = list(dict.fromkeys(int(i) for i in (init or ())))[:k]
    if any(not 0 <= i < m for i in medoids):
        raise ValueError(f"init medoids must be positions within 0..{m - 1}")
    for i in medoids:
        d1 = np.minimum(d1, _distances_to(x, np.array([i], dtype=np.intp))[0])
    for _ in range(k - len(medoids)):
        gain = _build_gains(x, w, d1)
        gain[medoids] = -np.inf
        h = int(np.argmax(gain))
        medoids.append(h)
        d1 = np.minimum(d1, _distances_to(x, np.array([h], dtype=np.intp))[0])
    med = np.asarray(medoids, dtype=np.intp)
    for _ in range(max_swaps):
        near, d1, d2 = _nearest_two(x, med)
        cost = float(d1 @ w)
        is_med = np.zeros(m, dtype=np.bool_)
        is_med[med] = True
        delta = _swap_deltas(x, w, d1, d2, near.astype(np.intp), is_med, med.size)
        h, j = np.unravel_index(int(np.argmin(delta)), delta.shape)
        if not delta[h, j] < -1e-12 * max(cost, 1e-300):
            break
        med[j] = h
    med = np.sort(med)
    near, d1, _ = _nearest_two(x, med)
    return med, near.astype(np.intp), float(d1 @ w)


def pam_weights(ct: CountedTrace, weighting: str) -> FloatArray:
    """Per-second weights of :data:`PAM_WEIGHTINGS`: 1 s, or positive work P * 1 s [kJ]."""
    if weighting == "time":
        return np.ones(ct.speed_rpm.size)
    if weighting == "work":
        return np.maximum(ct.power_kw, 0.0)
    raise ValueError(f"unknown weighting {weighting!r}; use one of {PAM_WEIGHTINGS}")


def pam_selection(
    ct: CountedTrace,
    n_ops: int,
    speed_scale_rpm: float,
    torque_scale_nm: float,
    weighting: str = "time",
    init: Sequence[int] | None = None,
) -> OperatingPointSet:
    """Weighted k-medoids on (n / speed_scale, T / torque_scale) of the counted seconds; each
    medoid's seconds are those nearest to it. ``init``: a warm start (:func:`weighted_k_medoids`)."""
    x = np.column_stack([ct.speed_rpm / speed_scale_rpm, ct.torque_nm / torque_scale_nm])
    k = min(n_ops, x.shape[0])
    med, labels, _ = weighted_k_medoids(x, pam_weights(ct, weighting), k, init=init)
    seconds = np.bincount(labels, minlength=med.size).astype(np.float64)
    return OperatingPointSet(med, seconds, float(ct.speed_rpm.size))


# ------------------------------------------------------------------------------------------
# Errors
# ------------------------------------------------------------------------------------------
def selection_error_rows(
    sel: OperatingPointSet,
    rates_g_per_s: dict[str, FloatArray],
    truth_g: dict[str, float],
    **labels: object,
) -> list[dict[str, object]]:
    """One row per species: truth, renormalised and unrenormalised estimate, errors [%]."""
    op_rates = {s: v[sel.representative] for s, v in rates_g_per_s.items()}
    est = n_op_estimate_g(op_rates, sel.seconds, sel.counted_seconds)
    raw = n_op_estimate_g(op_rates, sel.seconds, sel.counted_seconds, renormalise=False)
    rows: list[dict[str, object]] = []
    for s in rates_g_per_s:
        err = 100.0 * (est[s] / truth_g[s] - 1.0)
        rows.append(
            {
                **labels,
                "n_ops_selected": int(sel.representative.size),
                "species": s,
                "truth_g": truth_g[s],
                "estimate_g": est[s],
                "error_pct": err,
                "abs_error_pct": abs(err),
                "estimate_unrenormalised_g": raw[s],
                "error_unrenormalised_pct": 100.0 * (raw[s] / truth_g[s] - 1.0),
                "covered_seconds_pct": 100.0 * sel.covered_seconds / sel.counted_seconds,
                "counted_seconds": int(sel.counted_seconds),
            }
        )
    return rows


_ERROR_SCHEMA: dict[str, type[pl.DataType]] = {
    "method": pl.Utf8,
    "selection": pl.Utf8,
    "speed_step_rpm": pl.Float64,
    "torque_step_nm": pl.Float64,
    "n_ops": pl.Int64,
    "n_ops_selected": pl.Int64,
    "species": pl.Utf8,
    "truth_g": pl.Float64,
    "estimate_g": pl.Float64,
    "error_pct": pl.Float64,
    "abs_error_pct": pl.Float64,
    "estimate_unrenormalised_g": pl.Float64,
    "error_unrenormalised_pct": pl.Float64,
    "covered_seconds_pct": pl.Float64,
    "counted_seconds": pl.Int64,
}


def op_selection_error(
    trace: pl.DataFrame,
    emap: EngineMap,
    speed_step_rpm: float,
    torque_step_nm: float,
    *,
    engine: ReferenceEngine | None = None,
    n_range: Iterable[int] = DEFAULT_N_RANGE,
    grid_factors: Sequence[float] = DEFAULT_GRID_FACTORS,
    weightings: Sequence[str] = PAM_WEIGHTINGS,
    speed_origin_rpm: float = 0.0,
    torque_origin_nm: float = 0.0,
) -> pl.DataFrame:
    """The ``op_selection_error`` table (:data:`ERROR_COLUMNS`): per method, grid step, N and
    species, the counted seconds' integral on the map (truth) against the N-OP estimate.

    ``method`` is ``grid`` (``selection`` "grid <dn>x<dT>", ``speed_step_rpm`` / ``torque_step_nm``
    its step; the vehicle's step and ``grid_factors`` times it) or ``pam_<weighting>``
    (``selection`` the method, the steps being the normalisation scales; N ascending, each PAM
    run warm-started from the N - 1 medoids). ``engine``: the
    vehicle's engine when it is not the map's (see :func:`~pipelines.core.engine_map.on_map_engine`).
    """
    ct = counted_trace(trace)
    if ct.speed_rpm.size == 0:
        raise ValueError("the engine trace has no counted seconds")
    rates = vehicle_mass_rate_g_per_s(emap, ct.speed_rpm, ct.torque_nm, engine)
    truth = cycle_integral_g(rates)
    ns = sorted(set(int(n) for n in n_range))
    rows: list[dict[str, object]] = []
    for f in grid_factors:
        dn, dt = speed_step_rpm * f, torque_step_nm * f
        for n in ns:
            sel = grid_selection(
                ct, dn, dt, n, speed_origin_rpm=speed_origin_rpm, torque_origin_nm=torque_origin_nm
            )
            rows += selection_error_rows(
                sel, rates, truth, method="grid", selection=f"grid {dn:g}x{dt:g}",
                speed_step_rpm=dn, torque_step_nm=dt, n_ops=n,
            )  # fmt: skip
    for wname in weightings:
        warm: list[int] | None = None  # N ascending: each run starts from the N - 1 medoids
        for n in ns:
            sel = pam_selection(ct, n, speed_step_rpm, torque_step_nm, wname, init=warm)
            warm = sel.representative.tolist()
            rows += selection_error_rows(
                sel, rates, truth, method=f"pam_{wname}", selection=f"pam_{wname}",
                speed_step_rpm=speed_step_rpm, torque_step_nm=torque_step_nm, n_ops=n,
            )  # fmt: skip
    return pl.DataFrame(rows, schema=_ERROR_SCHEMA).select(ERROR_COLUMNS)


def worst_species_error(errors: pl.DataFrame) -> pl.DataFrame:
    """Per selection and N: the largest |error| over the species (``max_abs_error_pct``) and each
    species' error as a column ``error_<species>_pct``."""
    wide = errors.pivot(
        on="species", index=["method", "selection", "n_ops"], values="error_pct"
    ).rename({s: f"error_{s}_pct" for s in SPECIES if s in errors["species"].unique()})
    worst = errors.group_by("method", "selection", "n_ops").agg(
        pl.col("abs_error_pct").max().alias("max_abs_error_pct")
    )
    return wide.join(worst, on=["method", "selection", "n_ops"]).sort("selection", "n_ops")


def optimised_operating_points(
    trace: pl.DataFrame,
    n_ops: int,
    speed_step_rpm: float,
    torque_step_nm: float,
    *,
    weighting: str = "time",
    resolution_deg: float = 0.11,
    chain_from: int = DEFAULT_N_RANGE[0],
) -> pl.DataFrame:
    """The k-medoids operating points p1..pN (ordered by speed, then torque) in the columns of
    ``operating_points`` where they apply: ``op, engine_speed_rpm, engine_torque_nm, n_points,
    share_pct`` (of the counted seconds; they sum to 100), ``sampling_frequency_khz``,
    ``cell_share_covered_pct`` (100), ``mean_speed_rpm, mean_torque_nm`` (of the seconds it stands
    for), ``representative_index`` (position in the trace), ``method``. PAM is warm-started up the
    chain ``chain_from`` .. ``n_ops`` as in :func:`op_selection_error`, so the set is the one whose
    error that table gives for N = ``n_ops``."""
    ct = counted_trace(trace)
    if ct.speed_rpm.size == 0:
        raise ValueError("the engine trace has no counted seconds")
    warm: list[int] | None = None
    for n in range(min(chain_from, n_ops), n_ops + 1):
        sel = pam_selection(ct, n, speed_step_rpm, torque_step_nm, weighting, init=warm)
        warm = sel.representative.tolist()
    x = np.column_stack([ct.speed_rpm / speed_step_rpm, ct.torque_nm / torque_step_nm])
    med = np.sort(np.asarray(warm, dtype=np.intp))
    labels, _, _ = _nearest_two(np.ascontiguousarray(x), med)
    counts = np.bincount(labels, minlength=med.size)
    mean_n = np.bincount(labels, weights=ct.speed_rpm, minlength=med.size) / counts
    mean_t = np.bincount(labels, weights=ct.torque_nm, minlength=med.size) / counts
    order = np.lexsort((ct.torque_nm[med], ct.speed_rpm[med]))
    speed = ct.speed_rpm[med][order]
    return pl.DataFrame(
        {
            "op": [f"p{k + 1}" for k in range(med.size)],
            "engine_speed_rpm": speed,
            "engine_torque_nm": ct.torque_nm[med][order],
            "n_points": counts[order].astype(np.int64),
            "share_pct": 100.0 * counts[order] / ct.speed_rpm.size,
            "sampling_frequency_khz": sampling_frequency_hz(speed, resolution_deg) / 1e3,
            "cell_share_covered_pct": np.full(med.size, 100.0 * counts.sum() / ct.speed_rpm.size),
            "mean_speed_rpm": mean_n[order],
            "mean_torque_nm": mean_t[order],
            "representative_index": ct.index[med][order].astype(np.int64),
            "method": [f"pam_{weighting}"] * med.size,
        }
    )


def map_engine_of(engine: Engine) -> ReferenceEngine:
    """A vehicle's engine as the :class:`~pipelines.core.engine_map.ReferenceEngine` the map is
    placed on (idle, rated speed, maximum torque, rated power)."""
    return ReferenceEngine(
        engine.idle_speed_rpm, engine.rated_speed_rpm, engine.max_torque_nm, engine.rated_power_kw
    )
