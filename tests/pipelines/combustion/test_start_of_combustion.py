"""Start of combustion and ignition delay on the analysis-consistent forward model
(pipelines.synthetic.engine_model, one double Wiebe of the OP's shape from a known start, the
injector opened a Hardenberg-Hase delay plus an opening delay before it); the truth's ignition
delay is SOC_true - SOI = the Wiebe start - SOI. (The synthetic bench itself burns a pilot and a
main event: benchmarks/accuracy_burn_angles.py --demo measures the analysis on it.) The analysis's SOC (a threshold
of 2 % of the peak fuel-burn rate) lags the start by the double Wiebe's own rise to that rate,
0.14-0.31 deg over the paper's seven OPs with 0 and 30 % LPG (benchmarks/accuracy_burn_angles.py
--demo measures it through the whole pipeline)."""

from __future__ import annotations

import numpy as np
import pytest

from pipelines.combustion.heat_release import HeatReleaseConfig
from pipelines.combustion.injection import ignition_delay
from pipelines.combustion.metrics import cycle_metrics
from pipelines.core.geometry import CylinderGeometry
from pipelines.synthetic import engine_model as cm
from pipelines.synthetic.campaign import paper_operating_points
from pipelines.synthetic.injector import (
    INJECTOR_OPENING_DELAY_S,
    hardenberg_hase_manifold_delay_deg,
)
from pipelines.synthetic.operating_point import (
    double_wiebe_for_operating_point,
    exhaust_manifold_pressure_pa,
    intake_manifold_pressure_pa,
)

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)
PHI = cm.full_cycle_grid_deg(0.1)


@pytest.mark.parametrize(("op", "lpg_share"), [("p1", 0.3), ("p4", 0.0), ("p7", 0.3)])
def test_ignition_delay_matches_the_synthetic_truth(op: str, lpg_share: float) -> None:
    row = paper_operating_points().filter(paper_operating_points()["op"] == op).row(0, named=True)
    speed, torque = float(row["engine_speed_rpm"]), float(row["engine_torque_nm"])
    p_int = intake_manifold_pressure_pa(speed, torque)
    gx = cm.GasExchange(p_int, exhaust_manifold_pressure_pa(speed, torque, p_int), 303.15)
    wiebe = double_wiebe_for_operating_point(speed, torque, lpg_share)
    start = wiebe.start_deg
    hh = hardenberg_hase_manifold_delay_deg(
        speed, AJM.stroke_m, p_int, gx.intake_temperature_k, AJM.compression_ratio
    )
    soi = start - hh - INJECTOR_OPENING_DELAY_S * 6.0 * speed  # as the bench opens it
    truth_delay = start - soi
    rng = np.random.default_rng(3)
    hrr = cm.double_wiebe_hrr_j_per_deg(PHI, wiebe, 200.0 + 6.0 * torque)  # about the OP's heat
    p = cm.simulate_full_cycle_pressure_pa(AJM, speed, gx, hrr).pressure_pa
    cycles = p[None, :] + 0.03e5 * rng.standard_normal((12, PHI.size))  # the bench's noise
    cfg = HeatReleaseConfig(
        wall_heat="woschni", ivc_deg=gx.ivc_deg, evo_deg=gx.evo_deg,
        ivc_temperature_k=gx.ivc_temperature_k,
    )  # fmt: skip
    per = cycle_metrics(PHI, cycles, AJM, speed_rpm=speed, config=cfg)
    mean = cycle_metrics(PHI, cycles.mean(axis=0), AJM, speed_rpm=speed, config=cfg)
    for soc in (per["soc_deg"], mean["soc_deg"]):
        d = ignition_delay(np.full_like(soc, soi), soc, speed_rpm=speed)["ignition_delay_deg"]
        err = np.asarray(d) - truth_delay
        # late by the Wiebe's rise to 2 % of its peak rate (0.14-0.31 deg), never early by more
        # than the noise (0.03 bar: a scatter of 0.01-0.06 deg)
        assert np.all(err > -0.1) and np.all(err < 0.4), err
    # a single injection's premixed spike and diffusion hump are one combustion event
    assert np.all(per["n_combustion_events"] == 1.0), per["n_combustion_events"]
    np.testing.assert_array_equal(per["soc_main_deg"], per["soc_deg"])
