"""Uncertainty of the combustion metrics from the three calibrations of a pressure analysis: the
TDC angle, the pegging level and the sensor gain (docs/method.md §11).

Method: sensitivity by re-running the analysis with each input perturbed by +-its standard
uncertainty (a one-at-a-time sensitivity study, JCGM 100:2008 5.1.3), the contributions combined
in quadrature (GUM Eq. (10), the three inputs independent). Each contribution is taken from both
one-sided shifts s+ = y(x + u) - y(x) and s- = y(x - u) - y(x), not from the central difference
|s+ - s-| / 2 alone, which hides a curved response (the burn angles' response to TDC is: one
side may move the metric ten times the other). The three analyses fix a quadratic through them;
for a normal input (each u here a standard uncertainty) its variance is the first-order term
plus GUM 5.1.2's second-order term, u = sqrt(((s+ - s-)/2)^2 + (s+ + s-)^2 / 2)
(:func:`pipelines.core.gum.one_sided_contribution`). Why not the larger of |s+|, |s-|: for a
normal input it is no standard deviation (it undershoots by a factor 1/sqrt(2) where the
curvature dominates and overshoots by up to 22 % where slope and curvature are comparable), and GUM 4.3.8's asymmetric rectangular bounds
describe an input known only between limits, not an output of a normal input. The one-sided
shifts of TDC are reported too (``shift_<metric>_tdc_plus``, ``..._minus``), so the asymmetry is
seen; the expectation's shift by the curvature, (s+ + s-)/2, is not corrected (GUM 5.1.2 leaves
y at f(x)).

- TDC: the true TDC lies delta after the recorded one, so the analysis is re-run on p(theta +
  delta) (periodic interpolation on the 720 deg grid). IMEP is first-order sensitive to it
  (Brunt & Pond, SAE 970036; Heywood §2.14: about 10 % of IMEP per degree at part load).
- Gain: the sensor's sensitivity off by epsilon stretches the pressure about the pegging
  reference: p_ref + (p - p_ref)(1 + epsilon), p_ref the pressure at intake BDC (-180 deg), where
  pegging sets the level.
- Pegging: an offset c added to the whole trace (IMEP is blind to it, the closed integral of
  c dV being zero; heat release and burn angles are not).

Defaults (``[uncertainty]`` of campaign.toml, :class:`pipelines.core.accuracy.
UncertaintySpec`): TDC 0.1 deg when ``index_to_tdc_deg`` is stated (a measured TDC: the
resolution asked of TDC determination, e.g. AVL's "0.1 deg CA" for indicating, assumed here),
0.2 deg when TDC comes from the motored peak plus a loss angle (assumed: about a third of a
typical thermodynamic loss angle of 0.5-1 deg, Hohenberg / Pischinger); sensor gain 0.5 %; pegging
0.01 bar (assumed: a manifold pressure sensor's accuracy).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np
import numpy.typing as npt

from pipelines.combustion.heat_release import HeatReleaseConfig
from pipelines.core.geometry import CylinderGeometry
from pipelines.core.gum import one_sided_contribution

FloatArray = npt.NDArray[np.float64]

METRICS = (
    "imep_net_bar",
    "imep_gross_bar",
    "pmax_bar",
    "ca10_deg",
    "ca50_deg",
    "ca90_deg",
    "total_hr_j",
)
"""The metrics given a ``u_*`` column (when the analysis reports them)."""
TDC_MEASURED_DEG = 0.1
TDC_FROM_LOSS_ANGLE_DEG = 0.2


def tdc_standard_uncertainty_deg(
    stated_deg: float | None, *, tdc_measured: bool, probe_deg: float | None = None
) -> float:
    """The TDC standard uncertainty: ``[uncertainty] tdc_deg`` when stated, else the TDC probe's
    own (``[tdc] uncertainty_deg``), else the default of the way TDC was found (module
    docstring)."""
    if stated_deg is not None:
        return float(stated_deg)
    if probe_deg is not None:
        return float(probe_deg)
    return TDC_MEASURED_DEG if tdc_measured else TDC_FROM_LOSS_ANGLE_DEG


def shift_tdc(crank_deg: npt.ArrayLike, pressure: npt.ArrayLike, delta_deg: float) -> FloatArray:
    """The trace as it reads when TDC lies ``delta_deg`` after the recorded one: p(theta +
    delta), periodic over the 720 deg cycle."""
    phi = np.asarray(crank_deg, dtype=np.float64)
    p = np.asarray(pressure, dtype=np.float64)
    period = 720.0 if (phi[-1] - phi[0]) > 360.0 else float(phi[-1] - phi[0])
    return np.interp(phi + delta_deg, phi, p, period=period)


def stretch_gain(
    crank_deg: npt.ArrayLike, pressure: npt.ArrayLike, epsilon: float, ref_deg: float = -180.0
) -> FloatArray:
    """p_ref + (p - p_ref)(1 + epsilon), p_ref the pressure at ``ref_deg`` (intake BDC)."""
    phi = np.asarray(crank_deg, dtype=np.float64)
    p = np.asarray(pressure, dtype=np.float64)
    p_ref = float(np.interp(ref_deg, phi, p))
    return p_ref + (p - p_ref) * (1.0 + epsilon)


def combustion_uncertainty_columns(
    analyse: Callable[[FloatArray, FloatArray], Mapping[str, float]],
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    *,
    u_tdc_deg: float,
    u_gain_rel: float,
    u_pegging_pa: float,
    per_cycle: Mapping[str, npt.ArrayLike] | None = None,
    k: float = 2.0,
) -> dict[str, float]:
    """``u_<metric>`` and its ``_tdc``, ``_gain``, ``_pegging`` contributions (each from the
    one-sided shifts, module docstring) for the :data:`METRICS` that
    ``analyse(crank_deg, pressure_pa)`` returns (finite), the one-sided shifts of TDC
    ``shift_<metric>_tdc_plus`` = y(TDC + u) - y and ``shift_<metric>_tdc_minus`` = y(TDC - u) - y, plus
    ``imep_net_pct_per_deg_tdc`` (the sensitivity of IMEP to TDC, % of IMEP per degree),
    ``u_tdc_deg`` as used, and the heat release as an interval ``total_hr_low_j`` ..
    ``total_hr_high_j`` = value -+ k u (k = 2: about 95 %).

    With ``per_cycle`` (each metric over the valid cycles) the random part of the mean cycle's
    metric, ``u_<metric>_random`` = std / sqrt(n) over the cycles (GUM 4.2.3, Type A), joins the
    three systematic contributions in ``u_<metric>``; it is the part a comparison between two
    measurements on the same set-up keeps (TDC, gain and pegging are common to both)."""
    phi = np.asarray(crank_deg, dtype=np.float64)
    p = np.asarray(pressure_pa, dtype=np.float64)
    base = analyse(phi, p)
    runs = {
        "tdc": (
            analyse(phi, shift_tdc(phi, p, u_tdc_deg)),
            analyse(phi, shift_tdc(phi, p, -u_tdc_deg)),
        ),
        "gain": (
            analyse(phi, stretch_gain(phi, p, u_gain_rel)),
            analyse(phi, stretch_gain(phi, p, -u_gain_rel)),
        ),
        "pegging": (analyse(phi, p + u_pegging_pa), analyse(phi, p - u_pegging_pa)),
    }
    out: dict[str, float] = {"u_tdc_deg": u_tdc_deg}
    for metric in METRICS:
        if metric not in base or not math.isfinite(float(base[metric])):
            continue
        y0 = float(base[metric])
        shifts = {
            name: (float(hi[metric]) - y0, float(lo[metric]) - y0)
            for name, (hi, lo) in runs.items()
        }
        parts = {name: float(one_sided_contribution(*pm)) for name, pm in shifts.items()}
        parts = {n: (v if math.isfinite(v) else float("nan")) for n, v in parts.items()}
        random = _type_a(per_cycle, metric)
        out[f"u_{metric}"] = math.sqrt(sum(v * v for v in parts.values()) + random**2)
        for name, v in parts.items():
            out[f"u_{metric}_{name}"] = v
        out[f"u_{metric}_random"] = random
        out[f"shift_{metric}_tdc_plus"], out[f"shift_{metric}_tdc_minus"] = shifts["tdc"]
    imep = float(base.get("imep_net_bar", float("nan")))
    if u_tdc_deg > 0.0 and math.isfinite(imep) and imep != 0.0:
        hi, lo = runs["tdc"]
        slope = (float(hi["imep_net_bar"]) - float(lo["imep_net_bar"])) / (2.0 * u_tdc_deg)
        out["imep_net_pct_per_deg_tdc"] = 100.0 * slope / abs(imep)
    if "u_total_hr_j" in out:
        q = float(base["total_hr_j"])
        out["total_hr_low_j"] = q - k * out["u_total_hr_j"]
        out["total_hr_high_j"] = q + k * out["u_total_hr_j"]
    return out


def _type_a(per_cycle: Mapping[str, npt.ArrayLike] | None, metric: str) -> float:
    """std / sqrt(n) of ``metric`` over the cycles (finite values only); 0 without them."""
    if per_cycle is None or metric not in per_cycle:
        return 0.0
    v = np.asarray(per_cycle[metric], dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(v.std(ddof=1) / math.sqrt(v.size)) if v.size > 1 else 0.0


def mean_cycle_uncertainty_columns(
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    geometry: CylinderGeometry,
    *,
    speed_rpm: float,
    intake_temperature_k: float,
    config: HeatReleaseConfig | None,
    per_cycle: Mapping[str, npt.ArrayLike] | None,
    u_tdc_deg: float,
    u_gain_rel: float,
    u_pegging_pa: float,
) -> dict[str, float]:
    """:func:`combustion_uncertainty_columns` of the ensemble-averaged cycle of ``pressure_pa``
    (cycles x points) with :func:`pipelines.combustion.metrics.analyse_cycles` as the analysis
    (the one ``combustion_metrics`` reports)."""
    from pipelines.combustion.metrics import analyse_cycles

    def analyse(phi: FloatArray, p: FloatArray) -> Mapping[str, float]:
        return analyse_cycles(
            phi, p[None, :], geometry, speed_rpm=speed_rpm,
            intake_temperature_k=intake_temperature_k, config=config,
        ).mean_cycle  # fmt: skip

    mean = np.atleast_2d(np.asarray(pressure_pa, dtype=np.float64)).mean(axis=0)
    columns = combustion_uncertainty_columns(
        analyse, crank_deg, mean, u_tdc_deg=u_tdc_deg, u_gain_rel=u_gain_rel,
        u_pegging_pa=u_pegging_pa, per_cycle=per_cycle,
    )  # fmt: skip
    return {k: significant(v, UNCERTAINTY_DIGITS) for k, v in columns.items()}


UNCERTAINTY_DIGITS = 4
"""Significant digits the stored uncertainties keep. GUM (JCGM 100:2008) §7.2.6 states u with at
most two significant digits, keeping more only against round-off; four keep the sums of squares
exact enough and drop the last-bit noise a half-difference of two near-equal analyses carries
(the JIT kernels' results may differ in the last bit between a fresh and a cached compile)."""


def significant(value: float, digits: int) -> float:
    """``value`` rounded to ``digits`` significant digits (NaN, inf and 0 unchanged)."""
    if not math.isfinite(value) or value == 0.0:
        return value
    return round(value, digits - 1 - math.floor(math.log10(abs(value))))
