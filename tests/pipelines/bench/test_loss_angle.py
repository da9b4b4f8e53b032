"""The thermodynamic loss angle estimated from a motored trace (pipelines.bench.loss_angle)
against truths it shares no assumption with: the two forward models of forward_models.py (Justi's
caloric law with Hohenberg's wall heat at 450 K; Shomate species with Woschni's), whose TDC is 0
by construction and whose peak precedes it by the true loss angle; and, as a plausibility check,
the measured Yanmar L100V motored trace of ../shared/data/external."""

from __future__ import annotations

import numpy as np
import pytest
from shared_data import SHARED_DATA

from pipelines.bench.loss_angle import _peak_deg, estimate_loss_angle
from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3
from tests.pipelines.combustion import forward_models as fm

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)
YANMAR = CylinderGeometry.from_mm(86.0, 75.0, 118.0, 21.2)
GOAL_DEG = 0.2
"""The accuracy asked of the estimate."""


@pytest.mark.parametrize("model", ["justi-hohenberg", "shomate-woschni"])
@pytest.mark.parametrize(("speed_rpm", "p_bdc_pa"), [(1000.0, 1.0e5), (4000.0, 1.6e5)])
def test_loss_angle_on_the_forward_models(model: str, speed_rpm: float, p_bdc_pa: float) -> None:
    c = fm.Case(model=model, air_ratio=2.0, speed_rpm=speed_rpm, p_bdc_pa=p_bdc_pa)
    run = fm.simulate(AJM, c, fired=False)
    true = -_peak_deg(run.crank_deg, run.pressure_pa, 1.0)
    near = np.abs(run.crank_deg) <= 40.0
    est = estimate_loss_angle(
        run.crank_deg[near], run.pressure_pa[near], AJM, speed_rpm=speed_rpm,
        trapped_mass_kg=run.trapped_mass_kg,
    )  # fmt: skip
    print(f"{model} {speed_rpm:.0f} rpm: {est.loss_angle_deg:.3f} deg, truth {true:.3f} deg")
    assert 0.15 < true < 0.7
    assert est.loss_angle_deg == pytest.approx(true, abs=GOAL_DEG)
    assert est.tdc_deg == pytest.approx(0.0, abs=0.05)  # measured: within 0.04 deg
    assert est.heat_loss_scale > 0.0


def test_loss_angle_survives_noise_offset_and_gain() -> None:
    """A 150-cycle mean's noise (0.05 bar per cycle), a pegging error of +-0.1 bar and a gain error
    of 1 % move the estimate by under 0.06 deg on the Hohenberg forward model."""
    c = fm.Case(model="justi-hohenberg", air_ratio=2.0, speed_rpm=2000.0)
    run = fm.simulate(AJM, c, fired=False)
    near = np.abs(run.crank_deg) <= 40.0
    phi, p = run.crank_deg[near], run.pressure_pa[near]
    rng = np.random.default_rng(3)

    def loss(q: np.ndarray) -> float:
        return estimate_loss_angle(
            phi, q, AJM, speed_rpm=2000.0, trapped_mass_kg=run.trapped_mass_kg
        ).loss_angle_deg

    base = loss(p)
    for q in (
        p + rng.normal(0.0, 5e3 / np.sqrt(150), p.size),
        p + 1e4,
        p - 1e4,
        p * 1.01,
        np.round(p / 1e3) * 1e3,
    ):
        assert loss(q) == pytest.approx(base, abs=0.06)


def test_a_trace_without_heat_loss_has_no_loss_angle() -> None:
    """A pure polytropic (no heat loss) peaks at its TDC: the estimate finds it there."""
    phi = np.arange(-40.0, 40.0, 0.1)
    v = cylinder_volume_m3(AJM, phi)
    p = 1e5 * (float(cylinder_volume_m3(AJM, -180.0)) / v) ** 1.36
    est = estimate_loss_angle(phi + 5.0, p, AJM, speed_rpm=2000.0, trapped_mass_kg=5e-4)
    assert est.tdc_deg == pytest.approx(5.0, abs=0.02)
    assert abs(est.loss_angle_deg) < 0.02


def test_a_peak_after_tdc_is_refused() -> None:
    """A trace whose apparent heat release is a gain (the peak after TDC) has no loss angle."""
    c = fm.Case(model="justi-hohenberg", air_ratio=2.0, speed_rpm=2000.0)
    run = fm.simulate(AJM, c, fired=False)
    near = np.abs(run.crank_deg) <= 40.0
    mirrored = run.pressure_pa[near][::-1]  # time reversed: heat flows in
    with pytest.raises(ValueError, match=r"before the motored peak|no TDC"):
        estimate_loss_angle(
            run.crank_deg[near], mirrored, AJM, speed_rpm=2000.0,
            trapped_mass_kg=run.trapped_mass_kg,
        )  # fmt: skip


def test_yanmar_motored_trace_is_plausible() -> None:
    """The measured Yanmar L100V motored trace (61 cycles, 0.2 deg, 1800 rpm): its own loss angle.
    Published loss angles are 0.4-1.3 deg (Staś, SAE 960610); the data's authors apply 0.4 deg.
    Measured here: 0.88 deg, within the 0.4-1.0 deg typical of small DI engines (a small
    bore at CR 21.2; blow-by, which the fit takes as heat loss, also delays the peak). The trapped
    air is the fired point's measured 5.815 g/s at 1799.9 rpm."""
    data = np.loadtxt(SHARED_DATA / "external" / "depcik_yanmarL100V_motoring_raw.txt")
    phi, mean_pa = data[:, 0], data[:, 1:].mean(axis=1) * 1e5
    near = np.abs(phi + 2.6) <= 40.0
    est = estimate_loss_angle(
        phi[near], mean_pa[near], YANMAR, speed_rpm=1800.0, trapped_mass_kg=5.815e-3 / 15.0
    )
    print(f"Yanmar motored: peak {est.peak_deg:.2f} deg, loss angle {est.loss_angle_deg:.2f} deg")
    assert est.peak_deg == pytest.approx(-2.6, abs=0.1)  # the README's peak
    assert 0.4 < est.loss_angle_deg < 1.5
