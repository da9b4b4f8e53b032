"""Every cylinder on the synthetic bench: extra pressure channels ``pressure_<k>``,
phase-shifted by each cylinder's TDC offset, with a known IMEP factor per cylinder (the truth).

Forward model: cylinder ``k``'s pressure is the indicated cylinder's noiseless mean cycle, its
pressure above its minimum scaled by the factor ``f_k`` and delayed by ``tdc_offset_deg(k)`` crank
degrees: ``p_k = p_min + f_k (p - p_min)`` (the lowest pressure of the cycle kept, so the cycle
stays pegged near the manifold pressure), then given its own sensor offset and white noise. IMEP
is linear in pressure and a constant closes to zero over the cycle (IMEP = closed integral of p dV / V_d, Heywood,
*Internal Combustion Engine Fundamentals*, 2nd ed., §2.14), so cylinder ``k``'s true IMEP is
exactly ``f_k`` times that of the mean cycle: a cylinder-balance truth that needs no second
engine model. The per-cycle variation is not carried to the extra cylinders (each repeats the
mean cycle), so their IMEP has no cycle-to-cycle scatter to average out.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from pipelines.core.units import PA_PER_BAR
from pipelines.synthetic.engine_model import CRANK_STEP_DEG, full_cycle_grid_deg
from pipelines.synthetic.signals import Capture

FloatArray = npt.NDArray[np.float64]


def firing_offsets_deg(firing_order: tuple[int, ...], indicated: int) -> dict[int, float]:
    """Crank degrees from the indicated cylinder's firing TDC to each cylinder's, evenly spaced
    firing of a four-stroke engine: ``720 / n`` per step along the firing order."""
    n = len(firing_order)
    i0 = firing_order.index(indicated)
    return {c: 720.0 * ((i - i0) % n) / n for i, c in enumerate(firing_order)}


def mean_cycle_pressure_pa(capture: Capture) -> FloatArray:
    """The noiseless mean cycle of the complete cycles, on the full-cycle grid ``[-360, 360)``."""
    return capture.cycle_pressure_pa[capture.complete_rows].mean(axis=0)


def add_cylinders(
    capture: Capture,
    tdc_offset_deg: Mapping[int, float],
    imep_factor: Mapping[int, float],
    rng: np.random.Generator,
    *,
    bar_per_volt: float = 1.0,
    pressure_unit: str = "bar",
    noise_bar: float = 0.03,
) -> dict[int, float]:
    """Write the channels ``pressure_<k>`` of the cylinders of ``imep_factor`` into
    ``capture.cylinder_pressure`` (in ``pressure_unit``) and return each cylinder's IMEP factor
    against the mean cycle (the truth). Cylinder ``k`` reaches firing TDC ``tdc_offset_deg[k]``
    degrees after the indicated cylinder."""
    phi = full_cycle_grid_deg(CRANK_STEP_DEG)
    p_mean = mean_cycle_pressure_pa(capture)
    p_floor = float(p_mean.min())
    theta = capture.crank_angle_deg()  # indicated cylinder's TDC at 720 c
    for k, factor in imep_factor.items():
        local = (theta - float(tdc_offset_deg[k]) + 360.0) % 720.0 - 360.0
        p_pa = np.interp(local, phi, p_mean, period=720.0)
        p_bar = (p_floor + factor * (p_pa - p_floor)) / PA_PER_BAR
        p_bar = p_bar + rng.uniform(-1.2, -0.4) + noise_bar * rng.standard_normal(theta.size)
        capture.cylinder_pressure[k] = p_bar / bar_per_volt if pressure_unit == "V" else p_bar
    return dict(imep_factor)
