"""The measured Yanmar L100V trace (C. Depcik, University of Kansas: diesel with 18 % DME fumigated
into the intake; ``../shared/data/external/depcik_yanmarL100V_18Nm_DME18ESR_raw.txt``, see the
README beside it) as a DME-fumigated campaign: ``[fuels.DME18]`` with ``gas = "dme"``, DME from
the fuel registry, through the readers' crank-angle path, the charge of the measured flows and the
energy closure.

Independent of the registry: the data's authors' own DME LHV (28.882 MJ/kg after Semelsberger et
al., J. Power Sources 156 (2006) 497, in depcik/heat-release fuelspecs.m), their 18 % energy
substitution label, and their published flows (air 5.815, diesel 0.1933, DME 0.0650 g/s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from shared_data import SHARED_DATA

from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.contract import read_campaign, read_measurement
from pipelines.bench.crank_angle import pressure_cycles_from_ca_capture
from pipelines.bench.readers import read_pressure_capture
from pipelines.combustion.heat_release import HeatReleaseConfig
from pipelines.combustion.metrics import analyse_cycles, fuel_energy_closure
from pipelines.core.fuels import DIESEL, blend_properties, fuel_properties
from pipelines.core.gas_properties import measurement_charge
from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3
from pipelines.core.thermodynamics import R_AIR_J_PER_KGK

DEPCIK = SHARED_DATA / "external" / "depcik_yanmarL100V_18Nm_DME18ESR_raw.txt"
YANMAR = CylinderGeometry.from_mm(86.0, 75.0, 118.0, 21.2)  # README (Depcik's HR2022.m)
SPEED_RPM, TORQUE_NM = 1799.9, 18.0
IVC_DEG, EVO_DEG = -122.0, 144.0
AIR_G_PER_S, DIESEL_G_PER_S, DME_G_PER_S = 5.815, 0.1933, 0.0650
AUTHORS_DME_LHV_J_PER_KG = 28.882e6
TRUE_TDC_AT_RECORDED_DEG = -2.2  # motored peak -2.6 deg + the authors' 0.4 deg loss angle


def _campaign(root: Path) -> Path:
    camp = root / "yanmar-l100v-dme"
    camp.mkdir(parents=True)
    (camp / "campaign.toml").write_text(
        """[engine]
name = "Yanmar L100V"
cylinders = 1
bore_mm = 86.0
stroke_mm = 75.0
conrod_mm = 118.0
compression_ratio = 21.2
indicated_cylinder = 1

[encoder]
pulses_per_rev = 360

[pressure_sensor]
unit = "bar"
bar_per_volt = 1.0

[fuels.DME18]
diesel_energy_share = 0.82
gas = "dme"
""",
        encoding="utf-8",
    )
    m = camp / "p1-dme18"
    m.mkdir()
    (m / "measurement.toml").write_text(
        f"""op = "rp1"
fuel = "DME18"
mode = "fired"
speed_rpm = {SPEED_RPM}
torque_nm = {TORQUE_NM}
intake_manifold_pressure_bar = 1.01325
intake_air_temperature_c = 25.0
ambient_pressure_bar = 1.01325
recorded_at = 2023-02-13T12:00:00
""",
        encoding="utf-8",
    )
    data = np.loadtxt(DEPCIK)
    header = "crank_deg\t" + "\t".join(f"cycle_{k}" for k in range(1, 61))
    np.savetxt(m / "pressure_ca.csv", data, fmt="%.6f", delimiter="\t", header=header,
               comments="")  # fmt: skip
    return camp


def test_measured_dme_campaign_through_the_pressure_path(tmp_path: Path) -> None:
    camp = _campaign(tmp_path)
    campaign = read_campaign(camp)
    dme = campaign.fuels["DME18"].gas_fuel
    assert dme is not None and dme == fuel_properties("DME")
    # the registry's DME against the data authors' LHV, and the SR of their flows against
    # their 18 % label (Eq. 19 with the registry's LHVs)
    assert dme.lhv_j_per_kg == pytest.approx(AUTHORS_DME_LHV_J_PER_KG, rel=3e-3)
    e_dme = DME_G_PER_S * dme.lhv_j_per_kg
    sr_pct = 100.0 * e_dme / (e_dme + DIESEL_G_PER_S * DIESEL.lhv_j_per_kg)
    assert sr_pct == pytest.approx(18.0, abs=1.0)

    meas = read_measurement(camp / "p1-dme18", campaign, require_logs=False)
    capture = read_pressure_capture(meas, campaign)
    cycles = pressure_cycles_from_ca_capture(
        capture, meas, campaign, tdc_shift_deg=TRUE_TDC_AT_RECORDED_DEG,
        config=CrankAngleConfig(resolution_deg=0.2, min_cycles=60),
    )  # fmt: skip
    p = cycles.cycles_bar * 1e5
    # the charge of the measured flows: the blend burns DME's oxygen, lambda from air / fuel
    blend = blend_properties(DIESEL_G_PER_S, DME_G_PER_S, DIESEL, dme)
    lam = AIR_G_PER_S / (DIESEL_G_PER_S + DME_G_PER_S) / blend.afr_stoich
    charge, source = measurement_charge(
        lambda_flow=lam, diesel_g_per_s=DIESEL_G_PER_S, gas_g_per_s=DME_G_PER_S, gas=dme
    )
    assert source == "flows" and blend.o_to_c > 0.0
    assert charge.o_to_c == pytest.approx(blend.o_to_c)
    m_cycle = (AIR_G_PER_S + DME_G_PER_S) * 1e-3 / (SPEED_RPM / 120.0)
    p_ivc = float(np.interp(IVC_DEG, cycles.crank_deg, p.mean(axis=0)))
    t_ivc = p_ivc * float(cylinder_volume_m3(YANMAR, IVC_DEG)) / (m_cycle * R_AIR_J_PER_KGK)
    config = HeatReleaseConfig(
        gamma_model="brunt", wall_heat="woschni", ivc_deg=IVC_DEG, evo_deg=EVO_DEG,
        ivc_temperature_k=t_ivc,
    )  # fmt: skip
    res = analyse_cycles(
        cycles.crank_deg, p, YANMAR, speed_rpm=SPEED_RPM, config=config, charge=charge
    )
    closure = fuel_energy_closure(
        res.mean_cycle["total_hr_j"], DIESEL_G_PER_S, SPEED_RPM, 1,
        gas=dme, gas_g_per_s=DME_G_PER_S,
    )  # fmt: skip
    # the fuel energy per cycle by hand from the published flows and the authors' LHVs
    # (diesel 43.0 MJ/kg there, Table 6's 42.91 here: 0.2 % apart)
    by_hand = (DIESEL_G_PER_S * 43.0e6 + DME_G_PER_S * AUTHORS_DME_LHV_J_PER_KG) * 1e-3 / 15.0
    assert closure["fuel_energy_per_cycle_j"] == pytest.approx(by_hand, rel=3e-3)
    # the fuel burn releases most but not all of it (gross, wall heat added back)
    assert 70.0 < closure["apparent_combustion_efficiency_pct"] < 100.0
    assert 5.0 < res.mean_cycle["ca50_deg"] < 20.0
    assert res.mean_cycle["imep_net_bar"] > 5.0  # above the measured BMEP 5.19 bar less FMEP
