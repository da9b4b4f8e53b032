"""The wall heat calibrated on the motored cycle (pipelines.combustion.wall_calibration) against
the forward models of forward_models.py, whose walls lose a known multiple of their correlation
at a known temperature: their caloric laws (Justi, Shomate) are not the analysis's NASA
polynomials, so the fit's own model is not what it is checked against."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipelines.combustion.heat_release import HeatReleaseConfig
from pipelines.combustion.metrics import cycle_metrics
from pipelines.combustion.wall_calibration import (
    WallHeatCalibration,
    motored_wall_heat_scale,
    wall_heat_scale_at_speed,
)
from pipelines.core.gas_properties import charge_properties
from pipelines.core.geometry import CylinderGeometry
from pipelines.measurement.analysis import (
    WALL_HEAT_SOURCE_CONFIGURED,
    WALL_HEAT_SOURCE_MOTORED,
    calibrated_config,
)
from tests.pipelines.combustion import forward_models as fm

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)
WALL = {"justi-hohenberg": "hohenberg", "shomate-woschni": "woschni"}


def _calibrate(case: fm.Case, wall: str) -> tuple[WallHeatCalibration, HeatReleaseConfig]:
    motored = fm.simulate(AJM, case, fired=False)
    i = int(np.searchsorted(motored.crank_deg, -140.0))
    cfg = HeatReleaseConfig(
        wall_heat=wall,  # type: ignore[arg-type]
        ivc_temperature_k=float(motored.temperature_k[i]),
        wall_temperature_k=case.wall_temperature_k,
    )
    cal = motored_wall_heat_scale(
        motored.crank_deg,
        motored.pressure_pa,
        AJM,
        speed_rpm=case.speed_rpm,
        intake_temperature_k=300.0,
        config=cfg,
        charge=charge_properties(case.air_ratio, case.h_to_c, 0.0, case.residual_fraction),
    )
    return cal, cfg


def _fired_heat_error(case: fm.Case, cfg: HeatReleaseConfig, scale: float) -> float:
    run = fm.simulate(AJM, case)
    i = int(np.searchsorted(run.crank_deg, -140.0))
    m = cycle_metrics(
        run.crank_deg,
        run.pressure_pa,
        AJM,
        speed_rpm=case.speed_rpm,
        config=dataclasses.replace(
            cfg, wall_heat_scale=scale, ivc_temperature_k=float(run.temperature_k[i])
        ),
        motored_pressure_pa=run.motored_pressure_pa,
        charge=charge_properties(case.air_ratio, case.h_to_c, 0.0, case.residual_fraction),
    )
    return float(m["total_hr_j"]) / run.burned_heat_j - 1.0


@pytest.mark.parametrize(
    ("model", "scale_tol", "wall_tol_k", "heat_tol"),
    # Justi's u(T) is not the analysis's air: the motored fit takes up 4-6 % of scale and
    # 15-25 K of wall temperature; Shomate's species are close to the NASA polynomials
    [("shomate-woschni", 0.02, 5.0, 0.01), ("justi-hohenberg", 0.07, 25.0, 0.025)],
)
def test_motored_fit_recovers_a_known_wall_heat(
    model: str, scale_tol: float, wall_tol_k: float, heat_tol: float
) -> None:
    """An engine whose walls lose 1.5 x its correlation at 400 K: the motored fit finds the
    1.5 and the 400 K, and with the scale the fired burn's heat is right where the published
    correlation reads it 5-9 % low."""
    for rpm in (1000.0, 2500.0):
        case = fm.Case(model, 2.0, rpm, wall_heat_factor=1.5, wall_temperature_k=400.0)
        cal, cfg = _calibrate(case, WALL[model])
        assert cal.scale == pytest.approx(1.5, rel=scale_tol)
        assert cal.wall_temperature_k == pytest.approx(400.0, abs=wall_tol_k)
        assert cal.wall_heat_j == pytest.approx(-cal.net_heat_j, rel=0.03)  # closes at EVO
        unscaled = _fired_heat_error(case, cfg, 1.0)
        calibrated = _fired_heat_error(case, cfg, cal.scale)
        assert unscaled < -0.04
        assert abs(calibrated) < heat_tol


def test_published_correlation_is_left_alone() -> None:
    """An engine that follows Woschni exactly: the scale stays 1 within 2 %."""
    cal, _ = _calibrate(fm.Case("shomate-woschni", 2.0, 2500.0), "woschni")
    assert cal.scale == pytest.approx(1.0, rel=0.02)
    assert cal.wall_temperature_k == pytest.approx(450.0, abs=5.0)


def test_no_wall_heat_is_refused() -> None:
    """Adiabatic walls (the forward model's factor 0): no scale within the band, a clear error."""
    with pytest.raises(ValueError, match="wall heat scale"):
        _calibrate(fm.Case("shomate-woschni", 2.0, 2500.0, wall_heat_factor=0.0), "woschni")


def test_scale_between_speeds() -> None:
    """Linear between the recorded speeds (recordings at one speed averaged), held beyond."""
    speeds, scales = [1000.0, 2000.0, 2000.0, 3000.0], [1.2, 1.0, 1.2, 0.9]
    assert wall_heat_scale_at_speed(speeds, scales, 1500.0) == pytest.approx(1.15)
    assert wall_heat_scale_at_speed(speeds, scales, 500.0) == pytest.approx(1.2)
    assert wall_heat_scale_at_speed(speeds, scales, 4000.0) == pytest.approx(0.9)
    with pytest.raises(ValueError, match="no motored"):
        wall_heat_scale_at_speed([], [], 1000.0)


def test_calibrated_config_and_its_switch() -> None:
    cal = WallHeatCalibration(1.3, 380.0, -40.0, 40.0, 0.5, 2000.0)
    cfg, source = calibrated_config(HeatReleaseConfig(), 2000.0, [cal])
    assert (cfg.wall_heat_scale, source) == (1.3, WALL_HEAT_SOURCE_MOTORED)
    assert cfg.fuel_burn_wall_heat == "hohenberg"
    off = HeatReleaseConfig(wall_heat_calibration="none")
    cfg, source = calibrated_config(off, 2000.0, [cal])
    assert (cfg.wall_heat_scale, source) == (1.0, WALL_HEAT_SOURCE_CONFIGURED)
    assert cfg.fuel_burn_wall_heat == "woschni"  # the behaviour before the calibration
    assert calibrated_config(HeatReleaseConfig(), 2000.0, [])[1] == WALL_HEAT_SOURCE_CONFIGURED
    with pytest.raises(ValueError, match="wall_heat_calibration"):
        HeatReleaseConfig(wall_heat_calibration="fired")  # type: ignore[arg-type]


def test_yanmar_motored_trace_is_refused_not_fitted() -> None:
    """The measured Yanmar L100V motored trace (../shared/data/external; its authors shift and
    scale it to their fired data, so its pegging is not known): referenced to its own TDC
    (estimate_loss_angle), its cumulative closes only at a wall temperature of 100-210 K, which
    no motored engine has; the band refuses it with the reason, so a campaign's fired points keep
    the configured scale rather than one fitted to a pressure error."""
    from shared_data import SHARED_DATA

    from pipelines.bench.loss_angle import estimate_loss_angle

    yanmar = CylinderGeometry.from_mm(86.0, 75.0, 118.0, 21.2)
    data = np.loadtxt(SHARED_DATA / "external" / "depcik_yanmarL100V_motoring_raw.txt")
    phi, p = data[:, 0], data[:, 1:].mean(axis=1) * 1e5
    near = np.abs(phi + 2.6) <= 40.0
    tdc = estimate_loss_angle(
        phi[near], p[near], yanmar, speed_rpm=1800.0, trapped_mass_kg=5.815e-3 / 15.0
    ).tdc_deg
    grid = np.arange(-180.0, 180.01, 0.2)
    pressure = np.interp(grid, phi - tdc, p)
    for wall in ("hohenberg", "woschni"):
        with pytest.raises(ValueError, match="wall temperature of"):
            motored_wall_heat_scale(
                grid,
                pressure,
                yanmar,
                speed_rpm=1800.0,
                intake_temperature_k=320.0,
                config=HeatReleaseConfig(wall_heat=wall, ivc_temperature_k=320.0),  # type: ignore[arg-type]
                charge=charge_properties(20.0, 1.8, 0.0, 0.0),
            )
