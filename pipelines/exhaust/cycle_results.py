"""The vehicle-level answer: the cycle's emissions and fuel consumption per km (docs/method.md §7b).

WLTP results are distance-specific (GTR 15 Annex 7 §3: M_i = m_i / d, g/km; fuel consumption in
l/100 km). Every second of the engine trace is counted, by what the engine does in it
(:func:`pipelines.cycle.coverage.second_modes`):

- **covered**: powered seconds in a measured OP's cell, each at the rate estimated at its own
  speed and power (``cells="interpolated"``, the default: the estimate passes through the OP,
  so a second at the OP gets its measured rate, and one at the cell's edge the rate between the
  OP and its neighbours), or at that OP's measured mass rate m_dot_i [g/s] (repeats averaged),
  m_covered = sum_i m_dot_i t_i (``cells="cell"``: the paper's cell approximation, which on
  the demo puts NOx 1.7 % and CO2 1.2 % low, docs/operating_points.md);
- **uncovered**: powered seconds outside the measured cells, each at the rate estimated at its
  speed and power from the measured points (:mod:`pipelines.core.cycle_estimate`:
  interpolation between them, a least-squares trend beyond them), clipped at zero;
- **idle**: standstill, neutral and clutch-open seconds, the engine at its idle speed without
  load: the same estimate at (idle speed, P = 0), which is the measured rate when the plan
  measured an idle point there (a point of the interpolation like the others), else an
  extrapolation to zero load that the model uncertainty covers;
- **overrun**: in gear, moving, without positive power (braking, coasting): fuel cut-off, no
  fuel and no emissions (``overrun="fuel_cut"``, the default: diesel engines with electronic
  injection cut the fuel on overrun above a speed threshold; Guzzella & Onder, *Introduction to
  Modeling and Control of Internal Combustion Engine Systems*, Springer, on fuel cut-off), or,
  for an engine that does not cut fuel, the zero-load rate at its speed (``overrun="idle"``).

g/km = (m_covered + m_uncovered + m_idle + m_overrun) / d_cycle, d_cycle the distance of the
engine trace. **Not included**: the cold start (the WLTP type 1 test starts at 23 degC soak; the
bench points are hot and steady, as is every second here) and the transient excess over the
steady map. Fuel volume: l/100 km = 100 m_fuel / (rho d), with the liquid densities below.

The paper's way beside it (``<q>_paper_g_per_km``): each measured grid OP's rate weighted by its
time share s_i of the counted seconds, renormalised over the measured OPs and scaled to the
counted time t_c: m_paper = t_c sum_i s_i m_dot_i / sum_i s_i (Table 4's shares, as
``cycle_weighted_emissions``); no idle, no overrun, no second outside the counted ones.

Uncertainty (GUM, docs/method.md §11). Two parts, each in a column of its own, combined in
``u_<q>_g_per_km`` = sqrt(u_instrument^2 + u_model^2):

- ``u_<q>_instrument_g_per_km``: the measurements'. Every figure is linear in the measurements'
  mass rates r_j (repeats of an OP averaged: weight 1/n_i each): y = sum_j w_j r_j, with
  w_j = (t_i + sum_k H_ki) / (n_i d), H the estimate's smoother matrix over the estimated
  seconds k it does not clip (t_i = 0 when the cells' seconds are estimated too). Each rate's standard uncertainty (``u_<species>_g_per_h`` of
  ``emissions``, ``u_<fuel>_g_per_s`` of ``substitution_ratio``, taken as those budgets give
  them) splits into a random part (``..._random``), independent between measurements (GUM
  Eq. (10)), and a systematic rest sqrt(u^2 - u_A^2), fully correlated across the OPs of a
  campaign (GUM Eq. (13), r = 1): u^2(y) = sum_j (w_j u_A,j)^2 + (sum_j w_j u_B,j)^2
  (:func:`pipelines.core.gum.weighted_sum_uncertainty`; the weights may be negative in an
  extrapolation and the systematic sum keeps their signs). A rate without a random part stated
  is taken as all systematic. ``u_<q>_covered_g_per_km`` is the same for the covered part.
  NOx, estimated in log space, is not linear in its rates: H is replaced by the delta method's
  weights J_kj = d m_hat_k / d r_j
  (:func:`pipelines.core.cycle_estimate.log_space_estimate`), its first-order Taylor series
  (GUM §5.1.2).
- ``u_<q>_model_g_per_km``: the estimate's model uncertainty over the estimated seconds
  (covered unless ``cells="cell"``, uncovered, idle, overrun without fuel cut-off): the error
  variance of their sum under a thin-plate generalised covariance, scaled by the measured points' leave-one-out errors, with the t factor
  of its degrees of freedom (:func:`pipelines.core.cycle_estimate.loo_scaled_model_u`); with
  fewer than three degrees of freedom (seven points with the P^2 drift) the spread of the
  candidate models fitted to the same points. With ``cells="cell"`` the covered part carries
  none: it is the paper's cell approximation, the measured rate standing for its cell, whose
  error that u does not hold.

The densities are conventions, without uncertainty.
"""

from __future__ import annotations

import numpy as np
import polars as pl

from pipelines.core.cycle_estimate import (
    CANDIDATE_MODELS,
    ESTIMATE_DESCRIPTION,
    ESTIMATE_MODEL,
    MIN_DEGREES_OF_FREEDOM,
    MIN_POINTS,
    between_model_u,
    inside_hull,
    log_space_applies,
    log_space_estimate,
    loo_scaled_model_u,
    model_u_degrees_of_freedom,
    smoother_matrix,
)

DIESEL_DENSITY_KG_PER_L = 0.835
"""Diesel at 15 °C: the middle of the 833-837 kg/m3 of the B7 diesel reference fuel of GTR 15
Annex 3, within EN 590's 820-845 kg/m3."""
LPG_DENSITY_KG_PER_L = 0.55
"""Liquid LPG at 15 °C, about 0.55 kg/l for the paper's 60/40 butane/propane mix by mass (typical
liquid densities: propane 0.51, n-butane 0.58 kg/l; 1 / (0.6/0.58 + 0.4/0.51) = 0.55)."""
UNCOVERED_MAP = ESTIMATE_DESCRIPTION
"""The map of the uncovered part, stated in every row (module docstring)."""
OVERRUN_MODES: tuple[str, ...] = ("fuel_cut", "idle")
"""Overrun seconds: fuel cut-off (nothing), or the zero-load rate at their speed."""
CELL_MODES: tuple[str, ...] = ("interpolated", "cell")
"""Seconds in a measured OP's cell: at the estimate at their own speed and power (which passes
through the OP), or at the OP's measured rate (the paper's cell approximation)."""

_SPECIES = ("nox", "co", "co2", "hc")


def _mass_rate_columns(measurements: pl.DataFrame) -> dict[str, pl.Expr]:
    """The mass rates [g/s] of the quantities present: species from ``*_g_per_h``, fuels."""
    out: dict[str, pl.Expr] = {}
    for s in _SPECIES:
        if f"{s}_g_per_h" in measurements.columns:
            out[s] = pl.col(f"{s}_g_per_h") / 3600.0
    for f in ("diesel", "gas"):
        if f"{f}_g_per_s" in measurements.columns:
            out[f] = pl.col(f"{f}_g_per_s").fill_null(0.0)
    return out


def _uncertainty_columns(measurements: pl.DataFrame) -> dict[str, tuple[pl.Expr, pl.Expr]]:
    """Per quantity present with an uncertainty: (u, u_random) of its mass rate in g/s
    (module docstring); a missing random part is 0 (all systematic)."""
    out: dict[str, tuple[pl.Expr, pl.Expr]] = {}
    cols = set(measurements.columns)
    for q, src, scale in (
        *((s, f"u_{s}_g_per_h", 3600.0) for s in _SPECIES),
        *((f, f"u_{f}_g_per_s", 1.0) for f in ("diesel", "gas")),
    ):
        if src in cols:
            u = pl.col(src).cast(pl.Float64) / scale
            ua = (
                pl.col(f"{src}_random").cast(pl.Float64) / scale
                if f"{src}_random" in cols
                else pl.lit(0.0)
            )
            out[q] = (u, ua)
    return out


def signed_weighted_sum_uncertainty(
    weights: np.ndarray, u_random: np.ndarray, u_systematic: np.ndarray
) -> float:
    """u of y = sum w_j y_j with the random parts independent and the systematic parts fully
    correlated, the weights' signs kept (GUM Eq. (13) with r = 1: u^2 = sum (w_j u_A,j)^2 +
    (sum w_j u_B,j)^2); equal to :func:`pipelines.core.gum.weighted_sum_uncertainty` for
    non-negative weights."""
    return float(np.sqrt(np.sum((weights * u_random) ** 2) + np.sum(weights * u_systematic) ** 2))


SECONDS_COLUMNS: tuple[str, ...] = ("op", "mode", "engine_speed_rpm", "positive_power_kw")
"""The columns ``cycle_results_by_fuel`` needs per second (``counted`` too for the paper's way)."""


def cycle_results_by_fuel(
    measurements: pl.DataFrame,
    seconds: pl.DataFrame,
    cycle_distance_km: float,
    *,
    overrun: str = "fuel_cut",
    cells: str = "interpolated",
    paper_shares: pl.DataFrame | None = None,
    diesel_density_kg_per_l: float = DIESEL_DENSITY_KG_PER_L,
    gas_density_kg_per_l: float = LPG_DENSITY_KG_PER_L,
) -> pl.DataFrame:
    """Per campaign and fuel: g/km of NOx, CO, CO2 (HC when logged) and l/100 km of diesel and gas
    over every second of the cycle, each part apart (module docstring).

    ``measurements``: one row per fired measurement, ``campaign, fuel, op, power_kw, speed_rpm``,
    the ``*_g_per_h`` of the ``emissions`` artefact and ``diesel_g_per_s, gas_g_per_s`` of the
    ``substitution_ratio`` one. ``seconds``: one row per second of the cycle (1 s each),
    :data:`SECONDS_COLUMNS`: ``op`` (the OP whose cell holds it, null if none:
    :func:`pipelines.cycle.coverage.seconds_per_operating_point`), ``mode``
    (:func:`pipelines.cycle.coverage.second_modes`), ``engine_speed_rpm``, ``positive_power_kw``
    (max(P_e, 0)); and ``counted`` (the clustering's counted seconds) for the paper's way, with
    ``paper_shares`` (``op, share_pct`` of the grid OPs).

    Columns per quantity q: ``q_covered_g_per_km``, ``q_uncovered_g_per_km``,
    ``q_idle_g_per_km``, ``q_overrun_g_per_km`` and their sum ``q_g_per_km``; ``q_paper_g_per_km``;
    the uncertainties ``u_q_g_per_km`` = combination of ``u_q_instrument_g_per_km`` and
    ``u_q_model_g_per_km``, and ``u_q_covered_g_per_km``; fuels also in l/100 km. Beside them the
    seconds and work of each part, how much lies beyond the measured points, ``uncovered_map``
    and ``overrun``.
    """
    if not cycle_distance_km > 0.0:
        raise ValueError(f"cycle distance must be positive, got {cycle_distance_km} km")
    if overrun not in OVERRUN_MODES:
        raise ValueError(f"overrun {overrun!r}: one of {OVERRUN_MODES}")
    if cells not in CELL_MODES:
        raise ValueError(f"cells {cells!r}: one of {CELL_MODES}")
    missing = [c for c in SECONDS_COLUMNS if c not in seconds.columns]
    if missing:
        raise ValueError(f"the cycle's seconds lack columns {missing} (need {SECONDS_COLUMNS})")
    rates = _mass_rate_columns(measurements)
    u_rates = _uncertainty_columns(measurements)
    fired = measurements.filter(
        pl.col("fuel").is_not_null() & pl.col("power_kw").is_not_nan() & (pl.col("power_kw") >= 0)
    )
    if "speed_rpm" not in fired.columns:
        raise ValueError("the measurements lack speed_rpm, which the estimate between them needs")
    per_measurement = fired.select(
        "campaign",
        "fuel",
        pl.col("op").cast(pl.String),
        *(rates[q].alias(q) for q in u_rates),
        *(u.alias(f"u_{q}") for q, (u, _) in u_rates.items()),
        *(ua.alias(f"u_{q}_random") for q, (_, ua) in u_rates.items()),
    )
    per_op = (
        fired.with_columns(pl.col("op").cast(pl.String), **rates)
        .group_by("campaign", "fuel", "op")
        .agg(pl.col(["power_kw", "speed_rpm", *rates]).mean())
        .sort("campaign", "fuel", "op")
    )
    sec = _Seconds(seconds, overrun, cells)
    shares = (
        dict(zip(paper_shares["op"].cast(pl.String), paper_shares["share_pct"], strict=True))
        if paper_shares is not None and "counted" in seconds.columns
        else {}
    )
    d = float(cycle_distance_km)
    rows: list[dict[str, object]] = []
    for (campaign, fuel), group in per_op.group_by("campaign", "fuel", maintain_order=True):
        est = _Estimate(group, sec)
        row: dict[str, object] = {
            "campaign": campaign,
            "fuel": fuel,
            "cycle_distance_km": d,
            **est.summary(),
            "uncovered_map": UNCOVERED_MAP,
            "overrun": overrun,
            "cells": cells,
        }
        measured = per_measurement.filter(
            (pl.col("campaign") == campaign) & (pl.col("fuel") == fuel)
        )
        for q in rates:
            row |= est.quantity(q, d)
            if q in u_rates:
                row |= est.instrument_uncertainty(q, measured, d)
                row |= _combined(q, row)
            if shares:
                row[f"{q}_paper_g_per_km"] = _paper_way(group, q, shares, sec.counted_seconds, d)
        for q, rho in (("diesel", diesel_density_kg_per_l), ("gas", gas_density_kg_per_l)):
            if q in rates:
                # g/km -> l/100 km: 100 km * (g/km) / 1000 g/kg / rho kg/l
                for key in [k for k in row if k.startswith((f"{q}_", f"u_{q}_"))]:
                    if key.endswith("_g_per_km") and row[key] is not None:
                        litres = key.removesuffix("_g_per_km") + "_l_per_100km"
                        row[litres] = float(row[key]) / 10.0 / rho  # type: ignore[arg-type]
        rows.append(row)
    return pl.DataFrame(rows).sort("campaign", "fuel") if rows else pl.DataFrame()


def _combined(q: str, row: dict[str, object]) -> dict[str, float]:
    """u_<q>_g_per_km from its instrument and model parts (independent: root sum of squares)."""
    ui = row.get(f"u_{q}_instrument_g_per_km")
    um = row.get(f"u_{q}_model_g_per_km", 0.0)
    if ui is None:
        return {}
    return {f"u_{q}_g_per_km": float(np.hypot(float(ui), float(um)))}  # type: ignore[arg-type]


def _paper_way(
    group: pl.DataFrame, q: str, shares: dict[str, float], counted_seconds: int, d: float
) -> float | None:
    """The paper's time-share estimate [g/km] (module docstring) over the measured grid OPs."""
    s = np.array([shares.get(op, np.nan) for op in group["op"].to_list()], dtype=np.float64)
    r = group[q].to_numpy().astype(np.float64)
    ok = np.isfinite(s) & np.isfinite(r) & (s > 0)
    if not ok.any():
        return None
    return float(counted_seconds * np.sum(s[ok] * r[ok]) / np.sum(s[ok]) / d)


class _Seconds:
    """The cycle's seconds as arrays: mode, cell, speed, power; and which get an estimate."""

    def __init__(self, seconds: pl.DataFrame, overrun: str, cells: str) -> None:
        self.mode = seconds["mode"].cast(pl.String).to_numpy()
        unknown = set(self.mode.tolist()) - {"powered", "idle", "overrun"}
        if unknown:
            raise ValueError(f"unknown second modes {sorted(map(str, unknown))}")
        self.op = seconds["op"].cast(pl.String).to_numpy()
        self.speed = seconds["engine_speed_rpm"].cast(pl.Float64).to_numpy()
        self.power = seconds["positive_power_kw"].cast(pl.Float64).fill_null(0.0).to_numpy()
        self.overrun = overrun
        self.cells = cells
        self.counted_seconds = (
            int(seconds["counted"].cast(pl.Boolean).sum()) if "counted" in seconds.columns else 0
        )


class _Estimate:
    """One campaign and fuel: the measured points, which seconds each part holds, and the
    candidate models' smoother matrices at the estimated seconds."""

    def __init__(self, group: pl.DataFrame, sec: _Seconds) -> None:
        self.group = group
        self.sec = sec
        self.ops = group["op"].to_list()
        self.point_speed = group["speed_rpm"].to_numpy().astype(np.float64)
        self.point_power = group["power_kw"].to_numpy().astype(np.float64)
        covered = np.isin(sec.op, np.asarray(self.ops, dtype=object)) & (sec.mode == "powered")
        self.parts = {
            "covered": covered,
            "uncovered": (sec.mode == "powered") & ~covered,
            "idle": sec.mode == "idle",
            "overrun": sec.mode == "overrun",
        }
        self.t_i = np.array(
            [np.count_nonzero(covered & (sec.op == op)) for op in self.ops], dtype=np.float64
        )
        estimated = self.parts["uncovered"] | self.parts["idle"]
        self.est_parts = ["uncovered", "idle", "overrun"]
        if sec.cells == "interpolated":  # the cells' seconds at the estimate too, not at t_i
            estimated = estimated | covered
            self.t_i = np.zeros_like(self.t_i)
            self.est_parts.append("covered")
        if sec.overrun == "idle":
            estimated = estimated | self.parts["overrun"]
        self.estimated = estimated
        # queries: powered seconds at their power, idle and overrun seconds at zero load
        self.query_speed = sec.speed[estimated]
        self.query_power = np.where(sec.mode == "powered", sec.power, 0.0)[estimated]
        self._h: dict[tuple[str, bytes], np.ndarray] = {}

    def smoother(self, model: str, finite: np.ndarray) -> np.ndarray:
        """H of ``model`` over the points with a finite rate (cached)."""
        key = (model, finite.tobytes())
        if key not in self._h:
            self._h[key] = smoother_matrix(
                self.point_speed[finite],
                self.point_power[finite],
                self.query_speed,
                self.query_power,
                model,
            )
        return self._h[key]

    def predict(self, model: str, finite: np.ndarray, r: np.ndarray, log_space: bool) -> np.ndarray:
        """The estimated rate at every query: H r clipped at zero, or exp(H ln r) in log space
        (:func:`pipelines.core.cycle_estimate.log_space_estimate`)."""
        h = self.smoother(model, finite)
        if log_space:
            return log_space_estimate(h, r[finite])[0]
        return np.clip(h @ r[finite], 0.0, None)

    def summary(self) -> dict[str, object]:
        """Seconds and positive work of each part, and how much lies beyond the points."""
        p, parts = self.sec.power, self.parts
        powered_est = parts["uncovered"]
        inside = inside_hull(
            self.point_speed, self.point_power, self.sec.speed[powered_est], p[powered_est]
        )
        beyond_work = float(p[powered_est][~inside].sum())
        total_work = float(p.sum())
        return {
            "ops_measured": ",".join(self.ops),
            "covered_seconds": int(parts["covered"].sum()),
            "uncovered_seconds_with_power": int(parts["uncovered"].sum()),
            "seconds_without_power": int((parts["idle"] | parts["overrun"]).sum()),
            "idle_seconds": int(parts["idle"].sum()),
            "overrun_seconds": int(parts["overrun"].sum()),
            "covered_positive_work_kwh": float(p[parts["covered"]].sum() / 3600.0),
            "uncovered_positive_work_kwh": float(p[powered_est].sum() / 3600.0),
            "interpolated_seconds": int(inside.sum()),
            "beyond_measured_seconds": int((~inside).sum()),
            "work_beyond_measured_pct": 100.0 * beyond_work / total_work if total_work else 0.0,
            "max_measured_power_kw": float(np.max(self.point_power)),
            "max_uncovered_power_kw": float(p[powered_est].max()) if powered_est.any() else 0.0,
        }

    def quantity(self, q: str, d: float) -> dict[str, float]:
        """The parts' g/km of quantity q and its model uncertainty."""
        r = self.group[q].to_numpy().astype(np.float64)
        finite = np.isfinite(r)
        out: dict[str, float] = {}
        m_cell = float(np.sum(np.where(finite, r, 0.0) * self.t_i))
        where = {part: self.parts[part][self.estimated] for part in self.est_parts}
        if not finite.any():  # no finite rate: nothing to estimate from
            return {f"{q}_g_per_km": float("nan")}
        log_space = log_space_applies(q, r)
        pred = self.predict(ESTIMATE_MODEL, finite, r, log_space)
        for part in self.est_parts:
            out[f"{q}_{part}_g_per_km"] = float(pred[where[part]].sum()) / d
        out[f"{q}_covered_g_per_km"] = out.get(f"{q}_covered_g_per_km", 0.0) + m_cell / d
        out[f"{q}_g_per_km"] = (m_cell + float(pred.sum())) / d
        if model_u_degrees_of_freedom(int(finite.sum())) >= MIN_DEGREES_OF_FREEDOM:
            u_model = loo_scaled_model_u(
                self.point_speed[finite],
                self.point_power[finite],
                r[finite],
                self.query_speed,
                self.query_power,
                log_space=log_space,
            )
        else:  # too few points to learn the scale from: the candidates' spread
            per_model = {
                model: float(self.predict(model, finite, r, log_space).sum())
                for model in CANDIDATE_MODELS
                if finite.sum() >= MIN_POINTS[model]
            }
            u_model = between_model_u(per_model)
        out[f"u_{q}_model_g_per_km"] = u_model / d
        return out

    def instrument_uncertainty(self, q: str, measured: pl.DataFrame, d: float) -> dict[str, float]:
        """``u_<q>_covered_g_per_km`` and ``u_<q>_instrument_g_per_km`` (module docstring): each
        measurement's weight in the covered part and in the total, random and systematic parts
        combined by GUM Eq. (13) with r = 1."""
        r = self.group[q].to_numpy().astype(np.float64)
        finite = np.isfinite(r)
        if not finite.any():
            return {}
        h_rows = self.smoother(ESTIMATE_MODEL, finite)
        unclipped = h_rows @ r[finite] > 0.0
        if log_space_applies(q, r):  # the delta method's weights d m_hat_k / d r_j
            h_rows = log_space_estimate(h_rows, r[finite])[1]
            unclipped = np.ones(h_rows.shape[0], dtype=bool)  # exp is never clipped
        h = np.zeros(len(self.ops))
        h[finite] = h_rows[unclipped].sum(axis=0)
        h_cov = np.zeros(len(self.ops))  # the cells' seconds when they are estimated too
        in_cell = self.parts["covered"][self.estimated]
        h_cov[finite] = h_rows[unclipped & in_cell].sum(axis=0)
        index = {op: i for i, op in enumerate(self.ops)}
        rows = measured.filter(pl.col(q).is_not_null() & pl.col(f"u_{q}").is_not_null())
        if rows.height == 0:
            return {}
        op_of = np.array([index[o] for o in rows["op"].to_list()], dtype=np.int64)
        n_i = np.bincount(op_of, minlength=len(self.ops)).astype(np.float64)
        u = rows[f"u_{q}"].to_numpy()
        ua = np.minimum(rows[f"u_{q}_random"].fill_null(0.0).to_numpy(), u)
        ub = np.sqrt(np.maximum(u**2 - ua**2, 0.0))
        w_cov = (self.t_i[op_of] + h_cov[op_of]) / n_i[op_of] / d
        w_tot = (self.t_i[op_of] + h[op_of]) / n_i[op_of] / d
        return {
            f"u_{q}_covered_g_per_km": signed_weighted_sum_uncertainty(w_cov, ua, ub),
            f"u_{q}_instrument_g_per_km": signed_weighted_sum_uncertainty(w_tot, ua, ub),
        }
