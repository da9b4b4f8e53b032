"""The cycle estimate remembers its smoother matrices, leave-one-out parts and covariances by where
the points lie: every answer must be the bits of the computation done afresh, for each of several
rate fields on the same points (the cycle results' quantities of one fuel), and never carry a
rate over from one quantity to the next."""

from __future__ import annotations

import numpy as np
import pytest

from pipelines.core import cycle_estimate as ce

RNG = np.random.default_rng(7)
SPEED = np.array([800, 1200, 1600, 2000, 2400, 1400, 1800, 2200, 1000, 2600], dtype=float)
POWER = np.array([0.5, 6.0, 14.0, 22.0, 31.0, 9.0, 18.0, 27.0, 3.0, 36.0])
Q_SPEED = RNG.uniform(750, 2700, 400)
Q_POWER = RNG.uniform(0.0, 38.0, 400)


def _forget() -> None:
    for cache in (ce._SMOOTHERS, ce._LEAVE_ONE_OUT, ce._COVARIANCES):
        cache.items.clear()


def _fresh_theta(rates: np.ndarray) -> float:
    """theta = mean_j e_j^2 / Q_j (Kitanidis §3.5) from the uncached pieces."""
    x, _ = ce._scaled(SPEED, POWER, [], [])
    z = []
    for j in range(rates.size):
        keep = np.arange(rates.size) != j
        h_j = ce._smoother_made(x[keep], x[j : j + 1], ce.ESTIMATE_MODEL)[0]
        a = np.concatenate([h_j, -np.ones(1)])
        pts = np.vstack([x[keep], x[j : j + 1]])
        q_j = max(float(a @ ce._thin_plate(pts, pts) @ a), 0.0)
        if q_j > 0.0:
            z.append((rates[j] - float(h_j @ rates[keep])) ** 2 / q_j)
    return float(np.mean(z))


def test_every_quantity_gets_the_bits_of_a_fresh_computation() -> None:
    _forget()
    fields = [
        3.0 + 0.4 * POWER + 1e-3 * SPEED + RNG.normal(0, 0.3, POWER.size),  # a mass rate
        np.exp(0.05 * POWER) + RNG.normal(0, 0.05, POWER.size),  # NOx-like, positive
        50.0 * POWER**1.1 + RNG.normal(0, 5.0, POWER.size),
    ]
    remembered = [ce.loo_scale(SPEED, POWER, r) for r in fields]
    u_remembered = [ce.loo_scaled_model_u(SPEED, POWER, r, Q_SPEED, Q_POWER) for r in fields]
    assert len(ce._LEAVE_ONE_OUT.items) == 1  # one point set: its parts made once
    for r, theta, u in zip(fields, remembered, u_remembered, strict=True):
        assert theta == _fresh_theta(r)  # bit for bit
        _forget()
        assert ce.loo_scaled_model_u(SPEED, POWER, r, Q_SPEED, Q_POWER) == u
    assert len(set(remembered)) == 3  # no quantity was handed another's scale


def test_remembered_matrices_are_read_only_and_bounded() -> None:
    _forget()
    h = ce.smoother_matrix(SPEED, POWER, Q_SPEED, Q_POWER)
    with pytest.raises(ValueError):
        h[0, 0] = 1.0
    again = ce.smoother_matrix(SPEED, POWER, Q_SPEED, Q_POWER)
    assert np.array_equal(h, again)
    for k in range(ce._SMOOTHERS.size + 5):
        ce.smoother_matrix(SPEED + k, POWER, Q_SPEED[:10], Q_POWER[:10])
    assert len(ce._SMOOTHERS.items) == ce._SMOOTHERS.size


def test_rates_that_do_not_match_the_points_are_named() -> None:
    with pytest.raises(ValueError, match="3 rates for 10 points"):
        ce.loo_scale(SPEED, POWER, np.ones(3))
