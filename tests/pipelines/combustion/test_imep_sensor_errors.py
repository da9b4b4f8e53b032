"""The IMEP against errors of the pressure reading (docs/benchmarks.md, "IMEP: where the demo's
error comes from"): the analysis's quadrature against hand-computed integrals, and against a
forward model read through a thermal shock of a shape unlike the synthetic bench's."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import ellipe

from pipelines.combustion.heat_release import HeatReleaseConfig
from pipelines.combustion.metrics import cycle_metrics, imep_bar
from pipelines.core.gas_properties import charge_properties
from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3
from tests.pipelines.combustion import forward_models as fm

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)
PHI = -360.0 + 0.1 * np.arange(7200)


def test_a_constant_offset_leaves_the_net_imep() -> None:
    """The closed integral of dV is zero: no pegging error moves the net IMEP."""
    assert abs(float(imep_bar(PHI, np.full(PHI.size, 1e5), AJM))) < 1e-12


def test_a_linear_drift_costs_its_closed_form() -> None:
    """A reading drifting at d bar per degree: the net IMEP of d phi is, by parts,
    d (720 V_c - int V dphi) / V_d, with int_-360^360 V dphi = 4 pi (V_c + V_d (R + 1) / 2)
    - (V_d / 2) 8 R E(1/R^2) (R = 2 l / s, E the complete elliptic integral of the second kind,
    parameter m = k^2): in degrees times 180/pi. The analysis's periodic quadrature against it."""
    d = 1e-5  # bar/deg: 0.05 bar/s at 830 rpm
    r = 2.0 * 144.0 / 95.5
    vd, vc = AJM.displacement_m3, float(cylinder_volume_m3(AJM, 0.0))
    int_v_rad = 4.0 * np.pi * (vc + 0.5 * vd * (r + 1.0)) - 0.5 * vd * 8.0 * r * ellipe(1.0 / r**2)
    expected = d * (720.0 * vc - np.degrees(int_v_rad)) / vd
    assert float(imep_bar(PHI, d * PHI * 1e5, AJM)) == pytest.approx(expected, rel=1e-6)
    assert expected == pytest.approx(-d * 360.0, rel=0.1)  # about - d 360: the mean volume


@pytest.fixture(scope="module")
def shocked() -> dict[str, tuple[float, float, float]]:
    """Two forward-model cases read through forward_models.thermal_shock_pa (the wall heat flux
    through 1.5 + 20 ms lags, 0.2 bar at its peak at lambda 2, 2500 rpm): the analysis's gross
    IMEP of the clean and the shocked trace, and the shock's own integral of p dV / V_d."""
    out = {}
    ref = fm.simulate(AJM, fm.Case("justi-hohenberg", 2.0, 2500.0))
    scale = 0.2e5 / float(np.max(np.abs(fm.thermal_shock_pa(ref, 2500.0, pa_per_kw=1.0))))
    for lam, rpm in ((2.0, 1000.0), (2.0, 4000.0)):
        c = fm.Case("justi-hohenberg", lam, rpm)
        run = fm.simulate(AJM, c)
        shock = fm.thermal_shock_pa(run, rpm, pa_per_kw=scale)
        i = int(np.searchsorted(run.crank_deg, -140.0))
        cfg = HeatReleaseConfig(
            wall_heat="hohenberg", ivc_temperature_k=float(run.temperature_k[i])
        )
        charge = charge_properties(lam, c.h_to_c, 0.0, c.residual_fraction)
        imep = [
            float(
                cycle_metrics(
                    run.crank_deg,
                    p,
                    AJM,
                    speed_rpm=rpm,
                    config=cfg,
                    motored_pressure_pa=run.motored_pressure_pa,
                    charge=charge,
                )["imep_gross_bar"]
            )
            for p in (run.pressure_pa, run.pressure_pa + shock)
        ]
        v = cylinder_volume_m3(AJM, run.crank_deg)
        own = float(np.trapezoid(shock, v)) / AJM.displacement_m3 / 1e5
        out[f"{rpm:.0f}"] = (imep[0], imep[1], own)
    return out


def test_the_analysis_adds_nothing_to_a_thermal_shock(shocked: dict) -> None:
    """The shocked trace's gross IMEP is the clean one's plus the shock's own p dV: the
    analysis passes the sensor's error through, about -1 % here, and invents none."""
    for clean, read, own in shocked.values():
        assert read - clean == pytest.approx(own, rel=1e-3, abs=1e-5)
        assert -0.02 < own / clean < -0.005


def test_a_one_point_thermal_shock_figure_does_not_carry_over_speed(shocked: dict) -> None:
    """The same sensor's shock costs a share of IMEP that grows with speed (its lag spans more
    crank angle): at 1,000 and 4,000 rpm the shares differ by more than 0.5 %-points, so one
    reference figure (a datasheet's at one OP) applied as a constant share leaves more than
    0.25 % at one of them, whatever the reference: the docs' reason to leave it uncorrected."""
    share = {k: own / clean for k, (clean, _read, own) in shocked.items()}
    assert share["4000"] < share["1000"] - 0.005
