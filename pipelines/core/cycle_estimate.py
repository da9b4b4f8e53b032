"""The mass rate of a second the bench did not measure, from the measured points alone, with its
model uncertainty (docs/method.md §7b).

Every estimate here is a *linear smoother*: the predicted rate at query points is H r, r the
measured points' rates and H a matrix that depends only on where the points and the queries lie
in (engine speed, engine power). So the instrument uncertainty of the measured rates propagates
through H exactly (GUM Eq. (13), :mod:`pipelines.exhaust.cycle_results`).

Coordinates: speed n [rpm] and brake power P [kW], each divided by the measured points' range
(so a triangle is as wide in speed as in power). Models, fitted to the same measured points:

- ``interpolation`` (the estimate): a least-squares trend, m = a + b P + c n (a Willans line,
  m = a + b P, Guzzella & Sciarretta, *Vehicle Propulsion Systems*, Springer, on engine models,
  with a friction term growing with speed), from six points on m = a + b P + c P^2 + d n (the
  curvature of NOx and CO at high load), plus its residuals interpolated piecewise-linearly over
  the Delaunay triangulation of the points (barycentric weights; e.g. de Berg et al.,
  *Computational Geometry*, Springer, ch. 9), and outside their convex hull the residual of the
  nearest point. Inside the hull it passes through every measured point and is linear between
  them on the trend; outside it follows the trend. It never overshoots its points' residuals
  (a convex combination of them).
- ``thin_plate``: universal kriging with the thin-plate generalised covariance K(h) = h^2 ln h
  (an intrinsic random function of order 1, Matheron, Adv. Appl. Prob. 5, 1973; its predictor
  is the thin-plate spline with a polynomial drift, Duchon 1977; Wahba, *Spline Models for
  Observational Data*, SIAM 1990, §2.4): the same trend as drift plus sum_j lambda_j
  K(|x - x_j|), F^T lambda = 0 (F the drift at the points). Smooth where the piecewise-linear
  one has a kink on every edge, and its leave-one-out error at the points is smaller on smooth
  maps; but between points far apart (idle to the lowest-load OPs, the highest-power points) it
  overshoots, and in the benchmark its cycle error for CO is larger on the two cars (demo -2.3 %
  against -1.0 %; smaller on the van, -4.0 % against -4.6 %), so it is a candidate, not the
  estimate (docs/operating_points.md).
- ``plane``: m = a + b P + c n alone; ``willans``: m = a + b P (speed ignored);
  ``quadratic``: m = a + b P + c P^2 + d n; ``bilinear``: m = a + b P + c n + d P n. The last two
  only with at least five points.

Fewer points: three give the plane (exact), two a line in P, one the line through the origin;
the thin-plate term needs more points than the drift has terms.

NOx in log space (:data:`LOG_SPACE_SPECIES`, :func:`log_space_estimate`): the same smoother on
ln m, m_hat = exp(H ln r). Thermal NO forms at a rate exponential in the burned-gas temperature
(the extended Zeldovich mechanism, d[NO]/dt ~ T^-1/2 exp(-69090 K / T), Heywood, *Internal
Combustion Engine Fundamentals*, McGraw-Hill 1988, §11.2, Eq. 11.8), and that temperature rises
with load, so the NOx rate curves up with power by a factor the piecewise-linear estimate cuts
across: a chord of a convex rate lies above it, and a trend with P^2 fitted to the high-power
points bends the estimate between points far apart either way (on the synthetic bench -14 to
+18 % over the cycle, docs/operating_points.md). An exponential field is a plane in ln m, which
the estimate holds exactly; exp of a piecewise-linear ln m is piecewise exponential between the
points. It is a smoother of ln r, not of r: its weights in the instrument uncertainty are the
delta method's J = d m_hat / d r (GUM §5.1.2), and its model u is the error of E = sum_k
exp(l_k) to first order, dE = sum_k m_hat_k dl_k, i.e. the same error form on ln m with each
second weighted by its estimated rate, theta from the leave-one-out errors of ln r. CO2 and CO
stay linear: CO2 follows the fuel, a Willans line, which log space would bend (on the bench
their errors were already within 1.2 %).

Model uncertainty of a cycle part E = sum_k m(x_k) over its estimated seconds
(:func:`loo_scaled_model_u`): the variance of the estimate's error functional E_hat - E under
the thin-plate generalised covariance, u^2 = theta a^T K a, a = (H^T 1 at the points, -1 at each
second) (Cressie, *Statistics for Spatial Data*, Wiley 1993, §5.4: the prediction variance of any
linear predictor that reproduces the drift; the estimate's H reproduces its trend, so a
annihilates it and the form is non-negative). It is small near measured points and grows with
the distance from them, beyond the hull fastest, and the errors of neighbouring seconds are
correlated through K, so a thousand seconds near one point do not average their errors down.
The scale theta comes from leave-one-out cross-validation: e_j = r_j - r_hat_(-j)(x_j) the
error of predicting point j from the others by the estimate, Q_j the variance of that
prediction for theta = 1, and theta = mean_j e_j^2 / Q_j, the mean squared standardised residual
set to one (Kitanidis, *Introduction to Geostatistics*, Cambridge 1997, §3.5 and §6.8 on the Q2
statistic). So the model part is what the points' own interpolation errors say, scaled to where
the cycle's seconds lie; noise on the measured rates enters e_j and makes it larger, not
smaller. theta is learnt from few residuals, with nu = k - p degrees of freedom (k points, p
trend terms), so the standard uncertainty is that of a scaled t distribution,
u = sqrt(nu / (nu - 2)) sqrt(theta a^T K a) (JCGM 101:2008, §6.4.9.4: the standard deviation of
t_nu), which needs nu >= 3 (seven points with the P^2 trend).

Why not the spread of the candidate models or the jackknife over the points (the model u
before): the spread is dominated by the poorest candidate (on the van a global plane that misses
the points by its lack of fit: NOx +15 %), and the jackknife removes a point the estimate has
(idle: a quarter of the cycle's CO at one point, -12 to -18 % when it is removed), so both state
the error of a fit that is not the one made. The spread stays below three degrees of freedom,
where theta cannot be learnt (:func:`between_model_u`). What the model u does not see: a
curvature the points do not show (beyond the last point); ``work_beyond_measured_pct`` of
:mod:`pipelines.exhaust.cycle_results` says how much of the cycle lies outside the points. The
benchmark (docs/operating_points.md) compares the error against this u on three vehicles.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import TypeVar

import numpy as np
import numpy.typing as npt
from scipy.spatial import Delaunay, QhullError
from scipy.spatial.distance import cdist

FloatArray = npt.NDArray[np.float64]
_T = TypeVar("_T")

ESTIMATE_MODEL = "interpolation"
CANDIDATE_MODELS: tuple[str, ...] = (
    ESTIMATE_MODEL,
    "thin_plate",
    "plane",
    "willans",
    "quadratic",
    "bilinear",
)
"""The models of the module docstring; the first is the estimate."""
MIN_POINTS: dict[str, int] = {
    "interpolation": 1,
    "thin_plate": 1,
    "plane": 1,
    "willans": 1,
    "quadratic": 5,
    "bilinear": 5,
}
"""Fewest measured points a model is fitted to (fewer: left out of the spread)."""
LOG_SPACE_SPECIES: tuple[str, ...] = ("nox",)
"""Species estimated in log space, exp of the estimate of ln m (module docstring): NOx, whose
formation rate is exponential in the burned-gas temperature (Zeldovich)."""
QUADRATIC_TREND_POINTS = 6
"""From this many points the estimate's trend is quadratic in power (module docstring)."""
MIN_DEGREES_OF_FREEDOM = 3
"""Fewest degrees of freedom nu = k - p (k points, p trend terms) for the model u: below
three the t factor sqrt(nu / (nu - 2)) has no finite value (module docstring)."""
ESTIMATE_DESCRIPTION = (
    "interpolation between the measured points in speed and power (Delaunay, piecewise linear) "
    "on a least-squares trend (m = a + b P + c n; from six points + d P^2), which alone holds "
    "beyond them; NOx in log space (exp of that estimate of ln m); model u its error variance "
    "under a thin-plate generalised covariance, scaled by leave-one-out cross-validation"
)


class _Remembered:
    """The last ``size`` results of a function of where points lie (never of rates), by the
    arrays' shapes and bytes: the cycle results ask the same smoother matrix, leave-one-out
    predictions and covariance for every quantity of a fuel (NOx, CO, CO2, the fuels), since H
    and K depend only on where the points and the seconds lie (module docstring). A result is
    the one computed the first time, read-only, so every later use gives the same bits."""

    def __init__(self, size: int) -> None:
        self.size = size
        self.items: OrderedDict[tuple[object, ...], object] = OrderedDict()
        self.lock = threading.Lock()

    def get(self, key: tuple[object, ...], make: Callable[[], _T]) -> _T:
        with self.lock:
            if key in self.items:
                self.items.move_to_end(key)
                return self.items[key]  # type: ignore[return-value]
        value = make()
        for item in value if isinstance(value, tuple) else (value,):
            if isinstance(item, np.ndarray):
                item.flags.writeable = False
        with self.lock:
            self.items[key] = value
            while len(self.items) > self.size:
                self.items.popitem(last=False)
        return value


def _array_key(*arrays: FloatArray | str) -> tuple[object, ...]:
    return tuple(a if isinstance(a, str) else (a.shape, a.dtype.str, a.tobytes()) for a in arrays)


_SMOOTHERS = _Remembered(64)  # H (queries x points): at most a cycle's seconds x 15 points
_LEAVE_ONE_OUT = _Remembered(16)
_COVARIANCES = _Remembered(2)  # K of the points and a cycle's seconds: ~26 MB each


def _basis(model: str, speed: FloatArray, power: FloatArray, n_points: int) -> FloatArray:
    """Design matrix of ``model``'s trend at (speed, power), reduced to what ``n_points``
    points determine (module docstring)."""
    one = np.ones_like(power)
    if n_points == 1:
        return power[:, None]
    if n_points == 2 or model == "willans":
        return np.column_stack([one, power])
    interpolating = model in (ESTIMATE_MODEL, "thin_plate")
    if model == "quadratic" or (interpolating and n_points >= QUADRATIC_TREND_POINTS):
        return np.column_stack([one, power, power**2, speed])
    if model == "bilinear":
        return np.column_stack([one, power, speed, power * speed])
    return np.column_stack([one, power, speed])


def _barycentric_weights(points: FloatArray, queries: FloatArray) -> FloatArray | None:
    """(m x k) weights of piecewise-linear interpolation over the Delaunay triangulation of
    ``points`` (k x 2); outside the hull weight 1 on the nearest point. None when the points
    span no triangle (fewer than three, or all on a line)."""
    if points.shape[0] < 3:
        return None
    try:
        tri = Delaunay(points)
    except QhullError:
        return None
    w = np.zeros((queries.shape[0], points.shape[0]))
    simplex = tri.find_simplex(queries)
    inside = simplex >= 0
    if inside.any():
        t = tri.transform[simplex[inside]]
        b = np.einsum("ijk,ik->ij", t[:, :2, :], queries[inside] - t[:, 2, :])
        bary = np.column_stack([b, 1.0 - b.sum(axis=1)])
        # a triangle's three vertices are distinct: one assignment per row, no accumulation
        w[np.flatnonzero(inside)[:, None], tri.simplices[simplex[inside]]] = bary
    if (~inside).any():
        d2 = ((queries[~inside, None, :] - points[None, :, :]) ** 2).sum(axis=2)
        w[np.flatnonzero(~inside), d2.argmin(axis=1)] = 1.0
    return w


def _thin_plate(a: FloatArray, b: FloatArray) -> FloatArray:
    """K(|a_i - b_j|) = h^2 ln h (0 at h = 0), the thin-plate generalised covariance."""
    h2 = cdist(a, b, "sqeuclidean")  # h^2 ln h = h^2 ln(h^2) / 2
    return np.asarray(0.5 * h2 * np.log(np.where(h2 > 0.0, h2, 1.0)), dtype=np.float64)


def _kriging_weights(
    x: FloatArray, xq: FloatArray, basis: FloatArray, basis_q: FloatArray
) -> FloatArray | None:
    """H of universal kriging with the thin-plate covariance (module docstring): the system
    [[K, F], [F^T, 0]] [lambda; beta] = [r; 0] solved for r = each unit vector. None when the
    points do not determine it (no more points than drift terms, or a singular system)."""
    k, p = basis.shape
    if k <= p:
        return None
    a = np.block([[_thin_plate(x, x), basis], [basis.T, np.zeros((p, p))]])
    try:
        sol = np.linalg.solve(a, np.vstack([np.eye(k), np.zeros((p, k))]))
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(sol)):
        return None
    return np.hstack([_thin_plate(xq, x), basis_q]) @ sol


def _scaled(
    point_speed_rpm: npt.ArrayLike,
    point_power_kw: npt.ArrayLike,
    query_speed_rpm: npt.ArrayLike,
    query_power_kw: npt.ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    """Points and queries in the coordinates of the module docstring (each axis over the
    points' range)."""
    n = np.asarray(point_speed_rpm, dtype=np.float64)
    p = np.asarray(point_power_kw, dtype=np.float64)
    qn = np.asarray(query_speed_rpm, dtype=np.float64)
    qp = np.asarray(query_power_kw, dtype=np.float64)
    sn = float(np.ptp(n)) if n.size else 1.0
    sp = float(np.ptp(p)) if p.size else 1.0
    sn, sp = sn or 1.0, sp or 1.0
    return np.column_stack([n / sn, p / sp]), np.column_stack([qn / sn, qp / sp])


def smoother_matrix(
    point_speed_rpm: npt.ArrayLike,
    point_power_kw: npt.ArrayLike,
    query_speed_rpm: npt.ArrayLike,
    query_power_kw: npt.ArrayLike,
    model: str = ESTIMATE_MODEL,
) -> FloatArray:
    """H (queries x points): the rates ``model`` predicts at the queries are H r for measured
    rates r at the points (module docstring). Raises ValueError for an unknown model or no
    point."""
    if model not in CANDIDATE_MODELS:
        raise ValueError(f"unknown estimate model {model!r}; one of {CANDIDATE_MODELS}")
    x, xq = _scaled(point_speed_rpm, point_power_kw, query_speed_rpm, query_power_kw)
    return _smoother_scaled(x, xq, model)


def _smoother_scaled(x: FloatArray, xq: FloatArray, model: str) -> FloatArray:
    """:func:`smoother_matrix` in the scaled coordinates (remembered: :class:`_Remembered`)."""
    return _SMOOTHERS.get(_array_key(x, xq, model), lambda: _smoother_made(x, xq, model))


def _smoother_made(x: FloatArray, xq: FloatArray, model: str) -> FloatArray:
    k = x.shape[0]
    if k == 0:
        raise ValueError("no measured point to estimate from")
    basis = _basis(model, x[:, 0], x[:, 1], k)
    basis_q = _basis(model, xq[:, 0], xq[:, 1], k)
    if model == "thin_plate":
        h = _kriging_weights(x, xq, basis, basis_q)
        if h is not None:
            return h
    fit = np.linalg.pinv(basis)  # least squares: coefficients = fit @ r
    h = basis_q @ fit
    if model == ESTIMATE_MODEL:
        bary = _barycentric_weights(x, xq)
        if bary is not None:
            h = h + bary @ (np.eye(k) - basis @ fit)  # the residuals r - B fit r, interpolated
    return h


def inside_hull(
    point_speed_rpm: npt.ArrayLike,
    point_power_kw: npt.ArrayLike,
    query_speed_rpm: npt.ArrayLike,
    query_power_kw: npt.ArrayLike,
) -> npt.NDArray[np.bool_]:
    """Per query: inside the convex hull of the measured points in (speed, power), i.e.
    interpolated rather than extrapolated. Points spanning no triangle: only queries on one of
    them count as inside."""
    n = np.asarray(point_speed_rpm, dtype=np.float64)
    p = np.asarray(point_power_kw, dtype=np.float64)
    qn = np.asarray(query_speed_rpm, dtype=np.float64)
    qp = np.asarray(query_power_kw, dtype=np.float64)
    sn = float(np.ptp(n)) or 1.0
    sp = float(np.ptp(p)) or 1.0
    x, xq = np.column_stack([n / sn, p / sp]), np.column_stack([qn / sn, qp / sp])
    if n.size >= 3:
        try:
            return np.asarray(Delaunay(x).find_simplex(xq, tol=1e-9) >= 0)
        except QhullError:
            pass
    return np.array([bool(np.any(np.all(np.isclose(x, q), axis=1))) for q in xq], dtype=bool)


def between_model_u(estimates: dict[str, float]) -> float:
    """u_model of one estimated quantity from its value under each candidate model (module
    docstring: RMS deviation of the other candidates from the estimate's); 0 with no other
    candidate."""
    e0 = estimates[ESTIMATE_MODEL]
    others = np.array([v for m, v in estimates.items() if m != ESTIMATE_MODEL], dtype=np.float64)
    others = others[np.isfinite(others)]
    if others.size == 0:
        return 0.0
    return float(np.sqrt(np.mean((others - e0) ** 2)))


def leave_one_out_errors(
    point_speed_rpm: npt.ArrayLike,
    point_power_kw: npt.ArrayLike,
    rates: npt.ArrayLike,
    model: str = ESTIMATE_MODEL,
) -> FloatArray:
    """e_j = r_j - r_hat_(-j)(x_j): each measured rate predicted by ``model`` refitted on the
    other points (in the coordinates of all the points), minus the rate."""
    x, _ = _scaled(point_speed_rpm, point_power_kw, [], [])
    r = np.asarray(rates, dtype=np.float64)
    out = np.empty(r.size)
    for j in range(r.size):
        keep = np.arange(r.size) != j
        out[j] = r[j] - float((_smoother_scaled(x[keep], x[j : j + 1], model) @ r[keep])[0])
    return out


def _error_form(x: FloatArray, weights: FloatArray, xq: FloatArray, wq: FloatArray) -> float:
    """a^T K a for the error functional sum_q wq_q m_hat(xq_q) - sum_q wq_q m(xq_q), the
    estimate's weights ``weights`` on the points (module docstring); at least 0."""
    pts = np.vstack([x, xq])
    a = np.concatenate([weights, -wq])
    k = _COVARIANCES.get(_array_key(pts), lambda: _thin_plate(pts, pts))
    return max(float(a @ k @ a), 0.0)


def log_space_applies(quantity: str, rates: npt.ArrayLike) -> bool:
    """Whether ``quantity`` (a column such as ``nox_g_per_h``) is estimated in log space
    (module docstring): its species is one of :data:`LOG_SPACE_SPECIES` and every finite rate
    is positive (a logarithm needs it), from two points on (one gives a trend through the
    origin, which in log space would put 1 at zero load); else the linear estimate."""
    r = np.asarray(rates, dtype=np.float64)
    r = r[np.isfinite(r)]
    return quantity.split("_")[0] in LOG_SPACE_SPECIES and r.size >= 2 and bool(np.all(r > 0.0))


def log_space_estimate(h: FloatArray, rates: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """(m_hat, J) of the log-space estimate (module docstring): m_hat = exp(H ln r) at the
    queries and its Jacobian J_kj = d m_hat_k / d r_j = m_hat_k H_kj / r_j, the weights of the
    measured rates in the delta method (GUM §5.1.2, first-order Taylor series). Raises
    ValueError on a rate that is not positive."""
    r = np.asarray(rates, dtype=np.float64)
    if not np.all(r > 0.0):
        raise ValueError(f"log-space estimate needs positive rates, got {r[~(r > 0.0)]}")
    pred = np.exp(h @ np.log(r))
    return pred, pred[:, None] * h / r[None, :]


def loo_scale(
    point_speed_rpm: npt.ArrayLike,
    point_power_kw: npt.ArrayLike,
    rates: npt.ArrayLike,
    model: str = ESTIMATE_MODEL,
) -> float:
    """theta = mean_j e_j^2 / Q_j (module docstring), in the rates' units squared (pass ln r
    for the log-space estimate: then dimensionless); 0 when no left-out prediction has a
    variance."""
    x, _ = _scaled(point_speed_rpm, point_power_kw, [], [])
    r = np.asarray(rates, dtype=np.float64)
    if r.size != x.shape[0]:
        raise ValueError(f"{r.size} rates for {x.shape[0]} points")
    z = []
    for j, (h_j, q_j) in enumerate(_leave_one_out(x, model)):
        if q_j > 0.0:
            keep = np.arange(r.size) != j
            z.append((r[j] - float(h_j @ r[keep])) ** 2 / q_j)
    return float(np.mean(z)) if z else 0.0


def _leave_one_out(x: FloatArray, model: str) -> tuple[tuple[FloatArray, float], ...]:
    """Per point j: the weights of its prediction from the other points and that prediction's
    variance Q_j for theta = 1 (:func:`loo_scale`); where the points lie alone, remembered."""

    def made() -> tuple[tuple[FloatArray, float], ...]:
        out = []
        for j in range(x.shape[0]):
            keep = np.arange(x.shape[0]) != j
            h_j = _smoother_scaled(x[keep], x[j : j + 1], model)
            out.append((h_j[0], _error_form(x[keep], h_j[0], x[j : j + 1], np.ones(1))))
        return tuple(out)

    return _LEAVE_ONE_OUT.get(_array_key(x, model), made)


def loo_scaled_model_u(
    point_speed_rpm: npt.ArrayLike,
    point_power_kw: npt.ArrayLike,
    rates: npt.ArrayLike,
    query_speed_rpm: npt.ArrayLike,
    query_power_kw: npt.ArrayLike,
    model: str = ESTIMATE_MODEL,
    theta: float | None = None,
    *,
    log_space: bool = False,
) -> float:
    """u_model of E = sum over the queries of the estimated rate (module docstring):
    sqrt(nu / (nu - 2)) sqrt(theta a^T K a), theta from leave-one-out (:func:`loo_scale`)
    unless given; the same units as ``rates``. ``log_space``: the estimate exp(H ln r), the
    field ln m, theta from the leave-one-out errors of ln r and each query weighted by its
    estimated rate (the delta method, module docstring). NaN with fewer than
    :data:`MIN_DEGREES_OF_FREEDOM` degrees of freedom (:func:`model_u_degrees_of_freedom`);
    0 without a query."""
    r = np.asarray(rates, dtype=np.float64)
    nu = model_u_degrees_of_freedom(r.size)
    if nu < MIN_DEGREES_OF_FREEDOM:
        return float("nan")
    x, xq = _scaled(point_speed_rpm, point_power_kw, query_speed_rpm, query_power_kw)
    if xq.shape[0] == 0:
        return 0.0
    field = np.log(r) if log_space else r
    if theta is None:
        theta = loo_scale(point_speed_rpm, point_power_kw, field, model)
    xu, inverse = np.unique(xq, axis=0, return_inverse=True)  # idle seconds share one point
    wq = np.bincount(inverse.ravel(), minlength=xu.shape[0]).astype(np.float64)
    h = _smoother_scaled(x, xu, model)
    if log_space:  # d E = sum_k m_hat_k d ln m_k: each second weighted by its estimate
        wq = wq * np.exp(h @ field)
    t_factor = nu / (nu - 2.0)
    return float(np.sqrt(t_factor * theta * _error_form(x, h.T @ wq, xu, wq)))


def model_u_degrees_of_freedom(n_points: int) -> int:
    """nu = k - p: the measured points less the estimate's drift terms (module docstring)."""
    one = np.ones(1)
    return n_points - _basis(ESTIMATE_MODEL, one, one, n_points).shape[1]


def sum_error_form(
    point_speed_rpm: npt.ArrayLike,
    point_power_kw: npt.ArrayLike,
    query_speed_rpm: npt.ArrayLike,
    query_power_kw: npt.ArrayLike,
    query_weight: npt.ArrayLike | None = None,
) -> float:
    """a^T K a of the estimate's error in sum_q w_q m(x_q) (module docstring), for theta = 1:
    the model variance of a cycle sum up to its scale, from where the points and the queries
    lie alone (no rate), so a plan can compare candidate points before measuring
    (:mod:`pipelines.cycle.bench_plan`). ``query_weight``: seconds per query (default 1)."""
    x, xq = _scaled(point_speed_rpm, point_power_kw, query_speed_rpm, query_power_kw)
    if xq.shape[0] == 0 or x.shape[0] == 0:
        return 0.0
    wq = (
        np.ones(xq.shape[0]) if query_weight is None else np.asarray(query_weight, dtype=np.float64)
    )
    h = _smoother_scaled(x, xq, ESTIMATE_MODEL)
    return _error_form(x, h.T @ wq, xq, wq)
