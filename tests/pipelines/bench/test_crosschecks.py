"""The cross-checks of pipelines.bench.crosschecks against independent numbers: the measured Yanmar
L100V point of ../shared/data/external (its published air and fuel flows, its pressure trace)
passes every one; a hand computation of the volumetric efficiency; the TDC comparison across
the encoder's wrap; and each refusal names its rule, the value and the range."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_real_pressure_data import (
    AIR_G_PER_S,
    DEPCIK,
    DIESEL_G_PER_S,
    DME_G_PER_S,
    LHV_J_PER_KG,
    SPEED_RPM,
    TRUE_TDC_AT_RECORDED_DEG,
    YANMAR,
    _depcik_config,
    _shift_to_true_tdc,
)

from pipelines.bench import crosschecks as cx
from pipelines.combustion.metrics import analyse_cycles, fuel_energy_per_cycle_j
from pipelines.core.errors import BenchDataError


def test_volumetric_efficiency_by_hand() -> None:
    """4 cylinders of 0.474 l at 1,650 rpm, 1.038 bar and 25.1 C: 28.7 g/s of intake mixture
    (the demo's p4: 21.5 g/s of air with 25 % EGR) is 0.907 of what the displacement holds."""
    v_d = math.pi / 4 * 0.0795**2 * 0.0955
    rho = 1.038e5 / (287.05 * 298.26)
    m_cycle = 28.68e-3 / (4 * 1650 / 120)
    expected = m_cycle / (rho * v_d)
    got = cx.volumetric_efficiency(
        28.68, speed_rpm=1650, cylinders=4, displacement_m3=v_d, manifold_pressure_bar=1.038,
        manifold_temperature_k=298.26,
    )  # fmt: skip
    assert got == pytest.approx(expected, rel=1e-12) and got == pytest.approx(0.907, abs=0.002)
    # vectorised: a manifold pressure 25 % high lowers it by the same factor
    both = cx.volumetric_efficiency(
        np.array([28.68, 28.68]), speed_rpm=1650, cylinders=4, displacement_m3=v_d,
        manifold_pressure_bar=np.array([1.038, 1.2975]), manifold_temperature_k=298.26,
    )  # fmt: skip
    assert both[1] / both[0] == pytest.approx(1 / 1.25)
    with pytest.raises(BenchDataError) as err:
        cx.check_volumetric_efficiency(
            "m/measurement.toml", float(both[1]), intake_mixture_g_per_s=28.68,
            manifold_pressure_bar=1.2975, manifold_temperature_c=25.1,
        )  # fmt: skip
    assert err.value.rule == "implausible-volumetric-efficiency"
    assert "0.726" in err.value.detail and "outside [0.75, 1.1]" in err.value.detail


def test_the_measured_yanmar_point_passes_the_intake_and_fuel_burn_checks() -> None:
    """The Yanmar L100V at its published air (5.815 g/s) and DME (0.065 g/s) flows, 1,799.9 rpm,
    1.013 bar, 25 C: volumetric efficiency 0.76; its fuel burn 0.89 of the published fuel
    flows' energy."""
    eta_v = cx.volumetric_efficiency(
        AIR_G_PER_S + DME_G_PER_S, speed_rpm=SPEED_RPM, cylinders=1,
        displacement_m3=YANMAR.displacement_m3, manifold_pressure_bar=1.01325,
        manifold_temperature_k=298.15,
    )  # fmt: skip
    assert eta_v == pytest.approx(0.760, abs=0.002)
    cx.check_volumetric_efficiency(
        DEPCIK, float(eta_v), intake_mixture_g_per_s=AIR_G_PER_S + DME_G_PER_S,
        manifold_pressure_bar=1.01325, manifold_temperature_c=25.0,
    )  # fmt: skip
    data = np.loadtxt(DEPCIK)
    phi, p = data[:, 0], data[:, 1:].T * 1e5
    p = _shift_to_true_tdc(phi, p, TRUE_TDC_AT_RECORDED_DEG)
    row = analyse_cycles(phi, p, YANMAR, speed_rpm=SPEED_RPM, config=_depcik_config(p, phi))
    fuel_j = fuel_energy_per_cycle_j(
        {"diesel": DIESEL_G_PER_S, "dme": DME_G_PER_S}, LHV_J_PER_KG, SPEED_RPM, 1
    )
    burn_j = row.mean_cycle["total_hr_j"]
    assert 0.85 < burn_j / fuel_j < 0.95, burn_j / fuel_j
    cx.check_fuel_burn_balance(DEPCIK, burn_j / fuel_j, fuel_burn_j=burn_j, fuel_energy_j=fuel_j)


def test_fuel_burn_above_the_fuel_fed_is_refused() -> None:
    with pytest.raises(BenchDataError) as err:
        cx.check_fuel_burn_balance("p.tdms", 1.27, fuel_burn_j=349.0, fuel_energy_j=274.0)
    assert err.value.rule == "fuel-burn-balance" and "outside [0, 1.1]" in err.value.detail
    cx.check_fuel_burn_balance("p.tdms", 1.10, fuel_burn_j=1.1, fuel_energy_j=1.0)
    cx.check_fuel_burn_balance("p.tdms", float("nan"), fuel_burn_j=1.0, fuel_energy_j=0.0)


@pytest.mark.parametrize(
    ("probe", "motored", "domain", "diff"),
    [
        (123.9, 123.46, "time", 0.44),
        (0.3, 359.6, "time", 0.7),  # across the index pulse
        (359.6, 0.3, "time", -0.7),
        (-2.0, -2.6, "crank", 0.6),
        (715.0, -4.5, "crank", -0.5),  # one 720 deg cycle apart
    ],
)
def test_a_probe_within_a_degree_of_the_motored_tdc_passes(
    probe: float, motored: float, domain: str, diff: float
) -> None:
    got = cx.check_tdc_probe_against_motored(
        "c/campaign.toml", probe, motored, domain=domain, motored=["motored_1315"]
    )
    assert got == pytest.approx(diff, abs=1e-9)


@pytest.mark.parametrize(
    ("probe", "motored", "domain"),
    [
        (120.46, 123.46, "time"),
        (125.46, 123.46, "time"),
        (1.2, 359.9, "time"),
        (0.0, -1.5, "crank"),
    ],
)
def test_a_probe_more_than_a_degree_off_is_refused(
    probe: float, motored: float, domain: str
) -> None:
    with pytest.raises(BenchDataError) as err:
        cx.check_tdc_probe_against_motored(
            "c/campaign.toml", probe, motored, domain=domain, motored=["motored_1315"]
        )
    assert err.value.rule == "tdc-probe-disagrees"
    assert "motored_1315" in err.value.detail and "outside +-1 deg" in err.value.detail


def test_motored_tdc_set_aside_names_each_recording_and_its_rule() -> None:
    err = cx.motored_tdc_set_aside(
        "c/campaign.toml", [("motored_1315", "implausible-motored-peak")], domain="time"
    )
    assert err.rule == "motored-tdc-set-aside"
    assert "motored_1315 (implausible-motored-peak)" in err.detail
