"""The GUM tools of the uncertainty budgets (docs/method.md §11): the law of propagation of
uncertainty, its Monte Carlo check, Type B standard uncertainties from accuracy limits, and the
combination of correlated and uncorrelated parts.

Method. JCGM 100:2008 (GUM) law of propagation of uncertainty for uncorrelated inputs, Eq. (10):
u_c^2(y) = sum_i (c_i u(x_i))^2 with sensitivity coefficients c_i = df/dx_i, evaluated here by
central differences of the analysis function itself (GUM 5.1.3: c_i may be evaluated
numerically). A Type B standard uncertainty from an accuracy limit +-a of a data sheet or a
standard is a / sqrt(3) (rectangular distribution, GUM 4.3.7). The propagation is checked against
the Monte Carlo method of JCGM 101:2008 (§7, Gaussian inputs) in the tests. Parts fully
correlated between terms (a systematic error shared by measurements on the same instruments)
add linearly, GUM Eq. (13) with r = 1.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

SQRT3 = math.sqrt(3.0)


@dataclass(frozen=True)
class Budget:
    """An uncertainty budget of one output: value, combined standard uncertainty and each
    input's contribution |c_i| u(x_i) (same unit as the value)."""

    value: float
    u: float
    contributions: dict[str, float]


def propagate(
    f: Callable[[Mapping[str, float]], float],
    x: Mapping[str, float],
    u: Mapping[str, float],
    *,
    rel_step: float = 1e-3,
) -> Budget:
    """GUM Eq. (10) for uncorrelated inputs: u_c^2 = sum (c_i u_i)^2, c_i by a central
    difference of ``f`` with step h_i = rel_step u_i (the linearisation over +-u_i/1000: the
    first-order GUM, not a finite-step Monte Carlo). Inputs with u_i = 0 contribute nothing."""
    y0 = float(f(x))
    contributions: dict[str, float] = {}
    for name, ui in u.items():
        if not ui > 0.0:
            contributions[name] = 0.0
            continue
        h = rel_step * ui
        hi = float(f({**x, name: x[name] + h}))
        lo = float(f({**x, name: x[name] - h}))
        contributions[name] = abs((hi - lo) / (2.0 * h)) * ui
    total = math.sqrt(sum(c * c for c in contributions.values()))
    return Budget(y0, total, contributions)


def monte_carlo(
    f: Callable[[Mapping[str, float]], float],
    x: Mapping[str, float],
    u: Mapping[str, float],
    *,
    n: int = 2000,
    seed: int = 0,
) -> tuple[float, float]:
    """JCGM 101:2008 §7: ``n`` draws of every input from N(x_i, u_i^2), the output's mean and
    standard deviation (the standard uncertainty)."""
    rng = np.random.default_rng(seed)
    draws = np.empty(n)
    for k in range(n):
        xi = {name: x[name] + u.get(name, 0.0) * rng.standard_normal() for name in x}
        draws[k] = f(xi)
    return float(draws.mean()), float(draws.std(ddof=1))


def limit_to_standard(
    value: npt.ArrayLike,
    pct_of_reading: float,
    pct_of_full_scale: float = 0.0,
    full_scale: float = 0.0,
    absolute: float = 0.0,
) -> np.ndarray:
    """Standard uncertainty of an accuracy limit: a gain term +-a_g, a_g = max(pct_of_reading |x|,
    pct_of_full_scale FS) / 100, and an offset term +-a_0 = ``absolute`` (in the unit of x: a
    load cell's zero, an analyzer's intercept), each read as a rectangular distribution (GUM
    4.3.7, u = a / sqrt(3)) and the two independent (UN R49 Annex 4 Table 7 and 40 CFR 1065.307
    Table 1 verify an instrument's slope and intercept as separate criteria), so combined by
    GUM Eq. (10): u = sqrt(a_g^2 + a_0^2) / sqrt(3)."""
    v = np.abs(np.asarray(value, dtype=np.float64))
    a_gain = np.maximum(pct_of_reading * v, pct_of_full_scale * full_scale) / 100.0
    return np.hypot(a_gain, absolute) / SQRT3


def one_sided_contribution(shift_plus: npt.ArrayLike, shift_minus: npt.ArrayLike) -> np.ndarray:
    """The standard uncertainty one input gives an output from the output's one-sided shifts
    s+ = y(x + u) - y(x) and s- = y(x - u) - y(x), the input normal with standard uncertainty u.

    The three analyses fix a quadratic y = y0 + c (x' - x) + q (x' - x)^2 with c u = (s+ - s-)/2
    and q u^2 = (s+ + s-)/2; for a normal input its variance is c^2 u^2 + 2 q^2 u^4 (the
    second-order term of GUM 5.1.2, Note to Eq. (10): 1/2 (d2f/dx2)^2 u^4), so
    u(y) = sqrt(((s+ - s-)/2)^2 + (s+ + s-)^2 / 2). A linear response (s- = -s+) gives the
    central difference |s+ - s-|/2; a curved one more, where the central difference hides the
    curvature (s+ = s- gives sqrt(2) |s+|, the central difference 0)."""
    sp = np.asarray(shift_plus, dtype=np.float64)
    sm = np.asarray(shift_minus, dtype=np.float64)
    return np.sqrt(((sp - sm) / 2.0) ** 2 + (sp + sm) ** 2 / 2.0)


def sensitivity_coefficients(
    f: Callable[[Mapping[str, float]], Mapping[str, float]],
    x: Mapping[str, float],
    u: Mapping[str, float],
    outputs: list[str],
    *,
    rel_step: float = 1e-3,
) -> dict[str, dict[str, float]]:
    """c_i = d y_k / d x_i of a vector-valued ``f`` for every input and output, by the central
    difference of :func:`propagate` (step rel_step u_i; 0 for an input with u_i = 0)."""
    coeff: dict[str, dict[str, float]] = {}
    for name, ui in u.items():
        if not ui > 0.0:
            coeff[name] = dict.fromkeys(outputs, 0.0)
            continue
        h = rel_step * ui
        hi = f({**x, name: x[name] + h})
        lo = f({**x, name: x[name] - h})
        coeff[name] = {k: (float(hi[k]) - float(lo[k])) / (2.0 * h) for k in outputs}
    return coeff


def weighted_sum_uncertainty(
    weights: npt.ArrayLike, u_random: npt.ArrayLike, u_systematic: npt.ArrayLike
) -> float:
    """Standard uncertainty of y = sum w_i y_i (a cycle weighting, g/kWh or g/km) from its terms'
    random parts (independent, GUM Eq. (10)) and systematic parts (fully correlated between the
    terms, GUM Eq. (13) with r = 1): u^2 = sum (w_i u_A,i)^2 + (sum |w_i| u_B,i)^2."""
    w = np.asarray(weights, dtype=np.float64)
    ua = np.asarray(u_random, dtype=np.float64)
    ub = np.asarray(u_systematic, dtype=np.float64)
    return float(math.sqrt(float(np.sum((w * ua) ** 2)) + float(np.sum(np.abs(w) * ub)) ** 2))


def difference_uncertainty(
    u_random_a: npt.ArrayLike,
    u_random_b: npt.ArrayLike,
    difference: npt.ArrayLike,
    relative_systematic: npt.ArrayLike = 0.0,
) -> np.ndarray:
    """u(y_a - y_b) of two measurements on the same instruments: their random parts
    independent, a systematic part common to both (relative u_B,rel, r = 1) acting on the
    difference only (the random parts independent, GUM Eq. (10); the systematic part as GUM Eq. (13)
    with r = 1)."""
    return np.sqrt(
        np.asarray(u_random_a, dtype=np.float64) ** 2
        + np.asarray(u_random_b, dtype=np.float64) ** 2
        + (np.asarray(difference, dtype=np.float64) * np.asarray(relative_systematic)) ** 2
    )
