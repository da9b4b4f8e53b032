"""The fuel burn (gas properties from the charge composition) on two forward models with other
caloric laws and wall-heat correlations (tests/pipelines/combustion/forward_models.py), over
lambda 1.3-4 and 1,000-4,000 rpm: CA10 within 1.0 deg, CA50 within 0.5 deg, CA90 within 1.5
deg, the heat within 3 % of the truth, SOC (a threshold of the rate) within 1 deg after the
Wiebe start, by the numpy reference and by the kernel."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipelines.combustion.heat_release import HeatReleaseConfig, fuel_burn_heat_release
from pipelines.combustion.metrics import (
    burn_points_deg,
    cycle_metrics,
    soc_from_rate_threshold_deg,
)
from pipelines.core.gas_properties import charge_properties
from pipelines.core.geometry import CylinderGeometry
from tests.pipelines.combustion import forward_models as fm

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)
GRID = [(1.3, 1000.0), (1.3, 4000.0), (2.5, 2500.0), (4.0, 1000.0), (4.0, 4000.0)]
WALL = {"justi-hohenberg": "hohenberg", "shomate-woschni": "woschni"}


def _analyse(run: fm.Run, c: fm.Case, lam: float, **cfg_kw: object):  # type: ignore[no-untyped-def]
    i = int(np.searchsorted(run.crank_deg, -140.0))
    cfg = HeatReleaseConfig(
        wall_heat=WALL[c.model],
        ivc_temperature_k=float(run.temperature_k[i]),
        **cfg_kw,  # type: ignore[arg-type]
    )
    fb = fuel_burn_heat_release(
        run.crank_deg, run.pressure_pa, AJM, speed_rpm=c.speed_rpm, config=cfg,
        motored_pressure_pa=run.motored_pressure_pa,
        charge=charge_properties(lam, c.h_to_c, 0.0, c.residual_fraction),
    )  # fmt: skip
    _, total, ca, at_max = burn_points_deg(
        run.crank_deg, fb.cumulative_j, search_start_deg=cfg.soc_search_start_deg
    )
    soc = soc_from_rate_threshold_deg(
        run.crank_deg, fb.hrr_j_per_deg, fb.cumulative_j,
        fraction=cfg.soc_rate_threshold_fraction, search_start_deg=cfg.soc_search_start_deg,
    )  # fmt: skip
    return soc, total, ca, at_max


def _kernel(run: fm.Run, c: fm.Case, **cfg_kw: object) -> dict[str, np.ndarray]:
    i = int(np.searchsorted(run.crank_deg, -140.0))
    cfg = HeatReleaseConfig(
        wall_heat=WALL[c.model],
        ivc_temperature_k=float(run.temperature_k[i]),
        **cfg_kw,  # type: ignore[arg-type]
    )
    return cycle_metrics(
        run.crank_deg, run.pressure_pa, AJM, speed_rpm=c.speed_rpm, config=cfg,
        motored_pressure_pa=run.motored_pressure_pa,
        charge=charge_properties(c.air_ratio, c.h_to_c, 0.0, c.residual_fraction),
    )  # fmt: skip


@pytest.mark.parametrize("model", list(WALL))
@pytest.mark.parametrize(("lam", "rpm"), GRID)
def test_fuel_burn_angles_and_heat_meet_the_goals(model: str, lam: float, rpm: float) -> None:
    c = fm.Case(model, lam, rpm)
    run = fm.simulate(AJM, c)
    soc, total, ca, _ = _analyse(run, c, lam)
    err = np.asarray(ca) - [c.truth_deg(f) for f in (0.1, 0.5, 0.9)]
    assert abs(err[0]) < 1.0 and abs(err[1]) < 0.5 and abs(err[2]) < 1.5, err
    assert float(total) == pytest.approx(run.burned_heat_j, rel=0.03)
    # SOC: the Wiebe's rate reaches 2 % of its peak 0.39 deg after its start (shape 1.2,
    # duration 55 deg); the cumulative minimum it replaced was 10-12 deg early here
    assert c.start_deg <= float(soc) < c.start_deg + 1.0
    m = _kernel(run, c)
    assert float(m["soc_deg"]) == pytest.approx(float(soc), abs=1e-6)
    # the net analysis's SOC: the net rate crosses the threshold once it exceeds the wall loss
    assert c.start_deg <= float(m["soc_net_deg"]) < c.start_deg + 2.0


@pytest.mark.parametrize("model", list(WALL))
def test_soc_of_a_motored_or_very_lean_trace_is_never_at_ivc(model: str) -> None:
    """Nothing or little burns: SOC stays in the search window (or NaN when the cumulative's
    maximum precedes it), never at IVC; with 0.03 bar sensor noise on top."""
    rng = np.random.default_rng(11)
    for c, fired in ((fm.Case(model, 2.0, 1500.0), False), (fm.Case(model, 12.0, 1500.0), True)):
        run = fm.simulate(AJM, c, fired=fired)
        noise = 0.03e5 * rng.standard_normal(run.crank_deg.size)
        for p in (run.pressure_pa, run.pressure_pa + noise):
            m = _kernel(dataclasses.replace(run, pressure_pa=p), c)
            for col in ("soc_deg", "soc_net_deg"):
                soc = float(m[col])
                assert np.isnan(soc) or -50.0 <= soc <= 130.0, (col, soc)
            if fired:  # lambda 12: a light load, still found within 1 deg
                assert c.start_deg <= float(m["soc_deg"]) < c.start_deg + 1.0


def test_soc_before_the_search_start_falls_back_to_the_cumulative_minimum() -> None:
    """A burn that starts before the search window (-55 deg): the rate is above the threshold
    back to -50 deg, so SOC is the documented fallback, the cumulative minimum searched from
    -50 deg on (here the search start itself: the cumulative rises all the way)."""
    c = dataclasses.replace(fm.Case("shomate-woschni", 2.0, 2000.0), start_deg=-55.0)
    run = fm.simulate(AJM, c)
    m = _kernel(run, c)
    assert float(m["soc_deg"]) == pytest.approx(-50.0, abs=0.21)  # the grid step of the model


def test_iterating_on_the_burned_fraction_converges_and_matters() -> None:
    c = fm.Case("shomate-woschni", 1.3, 2500.0)
    run = fm.simulate(AJM, c)
    ca0 = np.asarray(_analyse(run, c, 1.3, burn_iterations=0)[2])
    ca2 = np.asarray(_analyse(run, c, 1.3, burn_iterations=2)[2])
    ca3 = np.asarray(_analyse(run, c, 1.3, burn_iterations=3)[2])
    assert np.max(np.abs(ca3 - ca2)) < 0.05  # converged
    assert abs(ca0[2] - c.truth_deg(0.9)) > 2.0  # without the composition of the burn: CA90 late


def test_the_measured_lambda_matters_for_ca90() -> None:
    """The burned products' heat capacity depends on lambda: analysed with lambda 1.5 or 4
    instead of the true 2, CA10 stays, CA90 moves by over a degree (why the measurement's lambda
    is wired into the analysis)."""
    c = fm.Case("justi-hohenberg", 2.0, 2000.0)
    run = fm.simulate(AJM, c)
    cas = [np.asarray(_analyse(run, c, lam)[2]) for lam in (1.5, 2.0, 4.0)]
    assert abs(cas[1][2] - c.truth_deg(0.9)) < 0.5
    assert abs(cas[0][0] - cas[2][0]) < 0.1
    assert abs(cas[0][2] - cas[2][2]) > 1.0
