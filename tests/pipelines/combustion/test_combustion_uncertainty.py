"""TDC, gain and pegging sensitivity of the combustion metrics (pipelines.combustion.uncertainty).

Hand cases on an analytic trace: a pegging offset leaves IMEP unchanged (the closed integral of
c dV is zero); a gain error stretches IMEP by exactly (1 + epsilon); a TDC error equals the IMEP
of the unshifted trace against the volume shifted the other way (computed independently with the
analytic dV/dphi at theta - delta, no interpolation).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipelines.combustion.metrics import imep_bar
from pipelines.combustion.uncertainty import (
    combustion_uncertainty_columns,
    shift_tdc,
    stretch_gain,
    tdc_standard_uncertainty_deg,
)
from pipelines.core.geometry import (
    CylinderGeometry,
    cylinder_volume_derivative_m3_per_deg,
    cylinder_volume_m3,
)
from pipelines.core.units import PA_PER_BAR

GEOM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)
PHI = np.arange(-360.0, 360.0, 0.1)


def _trace() -> np.ndarray:
    """Polytropic compression/expansion from 1 bar at BDC plus a combustion bump after TDC."""
    v = cylinder_volume_m3(GEOM, PHI)
    p = 1.0e5 * (v.max() / v) ** 1.32
    return p + 40e5 * np.exp(-(((PHI - 12.0) / 18.0) ** 2))


def _imep(phi, p):
    return {"imep_net_bar": float(imep_bar(phi, p, GEOM))}


def test_pegging_gain_and_tdc_by_hand() -> None:
    p = _trace()
    imep0 = _imep(PHI, p)["imep_net_bar"]
    assert imep0 > 1.0
    out = combustion_uncertainty_columns(
        _imep, PHI, p, u_tdc_deg=0.5, u_gain_rel=0.01, u_pegging_pa=0.05e5
    )
    assert out["u_imep_net_bar_pegging"] == pytest.approx(0.0, abs=1e-9 * imep0)
    assert out["u_imep_net_bar_gain"] == pytest.approx(0.01 * imep0, rel=1e-9)
    # TDC: p(theta + d) against V(theta) equals p(theta) against V(theta - d)
    h = 0.1

    def imep_volume_shifted(d):
        dv = cylinder_volume_derivative_m3_per_deg(GEOM, PHI - d)
        return float(h * np.sum(p * dv) / GEOM.displacement_m3 / PA_PER_BAR)

    # from both one-sided shifts (GUM 5.1.2's second-order term beside the central difference)
    s_plus = imep_volume_shifted(0.5) - imep_volume_shifted(0.0)
    s_minus = imep_volume_shifted(-0.5) - imep_volume_shifted(0.0)
    expected = math.sqrt(((s_plus - s_minus) / 2.0) ** 2 + (s_plus + s_minus) ** 2 / 2.0)
    assert out["u_imep_net_bar_tdc"] == pytest.approx(expected, rel=2e-3)
    assert out["shift_imep_net_bar_tdc_plus"] == pytest.approx(s_plus, rel=2e-3)
    assert out["shift_imep_net_bar_tdc_minus"] == pytest.approx(s_minus, rel=2e-3)
    assert out["u_imep_net_bar"] == pytest.approx(
        np.sqrt(out["u_imep_net_bar_tdc"] ** 2 + out["u_imep_net_bar_gain"] ** 2), rel=1e-9
    )
    # a later true TDC (positive d) reads the expansion earlier: IMEP falls
    slope = (imep_volume_shifted(0.5) - imep_volume_shifted(-0.5)) / 1.0
    assert out["imep_net_pct_per_deg_tdc"] == pytest.approx(100.0 * slope / imep0, rel=2e-3)


def test_shift_and_stretch_are_what_they_say() -> None:
    p = _trace()
    shifted = shift_tdc(PHI, p, 1.0)
    assert shifted[np.searchsorted(PHI, 11.0)] == pytest.approx(p[np.searchsorted(PHI, 12.0)])
    stretched = stretch_gain(PHI, p, 0.1)
    i_bdc = int(np.argmin(np.abs(PHI + 180.0)))
    assert stretched[i_bdc] == pytest.approx(p[i_bdc])
    assert stretched.max() - p[i_bdc] == pytest.approx(1.1 * (p.max() - p[i_bdc]))


def test_random_part_and_heat_release_interval() -> None:
    p = _trace()

    def analyse(phi, pp):
        return {"imep_net_bar": float(imep_bar(phi, pp, GEOM)), "total_hr_j": 500.0}

    cycles = {"imep_net_bar": np.array([5.0, 5.2, 4.8, 5.1, 4.9]), "total_hr_j": np.full(5, 500.0)}
    out = combustion_uncertainty_columns(
        analyse, PHI, p, u_tdc_deg=0.2, u_gain_rel=0.0, u_pegging_pa=0.0, per_cycle=cycles
    )
    assert out["u_imep_net_bar_random"] == pytest.approx(
        np.std(cycles["imep_net_bar"], ddof=1) / np.sqrt(5)
    )
    assert out["u_total_hr_j"] == 0.0
    assert out["total_hr_low_j"] == out["total_hr_high_j"] == 500.0


def test_tdc_defaults() -> None:
    assert tdc_standard_uncertainty_deg(None, tdc_measured=True) == 0.1
    assert tdc_standard_uncertainty_deg(None, tdc_measured=False) == 0.2
    assert tdc_standard_uncertainty_deg(0.3, tdc_measured=True) == 0.3
    # a capacitive probe's stated uncertainty ([tdc] uncertainty_deg), unless overridden
    assert tdc_standard_uncertainty_deg(None, tdc_measured=True, probe_deg=0.05) == 0.05
    assert tdc_standard_uncertainty_deg(0.3, tdc_measured=True, probe_deg=0.05) == 0.3


def test_stored_uncertainties_keep_four_significant_digits() -> None:
    """GUM §7.2.6: u carries few significant digits; the stored ones keep four, so the last-bit
    noise of a half-difference of two near-equal analyses does not reach the warehouse."""
    from pipelines.combustion.uncertainty import significant

    assert significant(0.0783691234, 4) == 0.07837
    assert significant(0.07836912340000001, 4) == significant(0.0783691234, 4)
    assert significant(-1234.5678, 4) == -1235.0
    assert significant(0.0, 4) == 0.0
    assert math.isnan(significant(float("nan"), 4))
