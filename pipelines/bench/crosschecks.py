"""Cross-checks of a measurement against what its own physics and its campaign already give, each
a gate that sets the measurement aside with a rule of :data:`pipelines.bench.rules.RULES`
(docs/operations.md, "Rule ids"):

- :func:`check_tdc_probe_against_motored` (``tdc-probe-disagrees``): a campaign's TDC probe
  (``[tdc] measured_deg``) against the TDC its motored recordings give (peak plus loss angle);
  called where a measurement's TDC is chosen (``pressure_cycles``), so every measurement of the
  campaign that would be referenced to the probe is set aside;
- :func:`motored_tdc_set_aside` (``motored-tdc-set-aside``): a campaign whose TDC would come
  from its motored recordings while every one of them was set aside; its fired measurements are
  set aside with the motored recordings' rules instead of being referenced to no TDC or to the
  crank angle as recorded;
- :func:`volumetric_efficiency` and :func:`check_volumetric_efficiency`
  (``implausible-volumetric-efficiency``): the declared intake manifold state against the logged
  air flow (``combustion_metrics``);
- :func:`check_fuel_burn_balance` (``fuel-burn-balance``): the fuel burn (heat release with the
  wall heat added back) against the fuel the scales fed, which catches a declared displacement
  that is not the engine's (bore and stroke swapped) where the motored compression cannot
  (``combustion_metrics``).

Source of the engine facts: Heywood, *Internal Combustion Engine Fundamentals* (McGraw-Hill),
the chapters on engine operating parameters (volumetric efficiency, combustion efficiency) and on
gas exchange; chapter numbers are not cited as they differ between editions.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from pipelines.bench.rules import fail
from pipelines.core.errors import BenchDataError
from pipelines.core.thermodynamics import R_AIR_J_PER_KGK
from pipelines.core.units import PA_PER_BAR

# ----------------------------------------------------------------------------- TDC

TDC_PROBE_TOLERANCE_DEG = 1.0
"""Largest difference between a campaign's TDC probe (``[tdc] measured_deg``) and the TDC of
its motored recordings (peak plus thermodynamic loss angle) that both can be right. A capacitive
TDC probe is stated to about 0.1 deg; the motored estimate carries the loss angle, 0.4-1.3 deg
for a tight engine (Staś, SAE 960610), which the first-law model or a configured value knows to a
few tenths (the synthetic bench's motored estimate lies within 0.01 deg of its truth). One degree
of TDC error moves IMEP by several per cent (Brunt and Emtage, SAE 960609, on the IMEP error of
a TDC phasing error; the demo's OPs move 9-18 % per degree, ``imep_net_pct_per_deg_tdc``, the most at light
load): a probe 3 deg early gave IMEP +54 % and heat +57 % at the demo's light load. Above 1 deg one of the two is
wrong, and every measurement referenced to the probe is set aside."""


def _wrapped_difference_deg(a_deg: float, b_deg: float, period_deg: float) -> float:
    """a - b in (-period/2, period/2]."""
    half = period_deg / 2.0
    return float(-((half - (a_deg - b_deg)) % period_deg) + half)


def check_tdc_probe_against_motored(
    path: str | Path,
    probe_deg: float,
    motored_deg: float,
    *,
    domain: str,
    motored: Sequence[str],
    tolerance_deg: float = TDC_PROBE_TOLERANCE_DEG,
) -> float:
    """``tdc-probe-disagrees``: the probe's TDC ``probe_deg`` within ``tolerance_deg`` of the TDC
    ``motored_deg`` the campaign's motored recordings ``motored`` (their names) give. Time domain:
    both index-to-TDC angles, compared modulo 360 deg (the encoder index once a revolution);
    crank-angle domain: both the recorded angle of true TDC, compared modulo 720 deg. Returns the
    difference probe - motored [deg]."""
    if domain not in ("time", "crank"):
        raise ValueError(f"domain {domain!r} must be 'time' or 'crank'")
    diff = _wrapped_difference_deg(probe_deg, motored_deg, 360.0 if domain == "time" else 720.0)
    if not abs(diff) <= tolerance_deg:
        names = ", ".join(motored)
        raise fail(
            path,
            "tdc-probe-disagrees",
            f"[tdc] measured_deg = {probe_deg:g} deg and the motored recording(s) {names} "
            f"({motored_deg:.3f} deg, peak plus loss angle) differ by {diff:+.2f} deg, outside "
            f"+-{tolerance_deg:g} deg: every measurement referenced to this TDC is set aside; "
            "measure the TDC again (probe position, encoder index) or check the motored "
            "recording(s) and [encoder] loss_angle_deg",
        )
    return diff


def motored_tdc_set_aside(
    path: str | Path, set_aside: Sequence[tuple[str, str]], *, domain: str
) -> BenchDataError:
    """``motored-tdc-set-aside``: the error for a measurement whose campaign takes its TDC from
    its motored recordings (no probe, no ``index_to_tdc_deg``) when every motored recording of
    the ``domain`` was set aside; ``set_aside`` lists each one's (name, rule). Without it the
    measurement would be refused as ``tdc-not-found`` (time domain) or referenced to the crank
    angle as recorded (crank-angle domain), which the set-aside motored recording was there to
    correct (the measured Yanmar file's recorded reference is 2.2 deg off)."""
    names = ", ".join(f"{name} ({rule})" for name, rule in set_aside)
    return fail(
        path,
        "motored-tdc-set-aside",
        f"the campaign's {domain}-domain TDC comes from its motored recordings, and every one was "
        f"set aside: {names}; outside [1, inf) usable motored recordings: fix the motored "
        "recording(s), or give [tdc] measured_deg (or [encoder] index_to_tdc_deg) in "
        "campaign.toml",
    )


# ----------------------------------------------------------------------------- intake

VOLUMETRIC_EFFICIENCY_RANGE: tuple[float, float] = (0.75, 1.10)
"""Volumetric efficiency of a fired measurement, the intake mixture inducted per cylinder and
cycle over the mass the displaced volume holds at the intake manifold state, eta_v = m_i /
(rho_man V_d) (Heywood, the chapter on engine operating parameters, Eq. 2.27 with the density
of the inlet manifold). Typical maximum values for naturally aspirated engines are 80-90 %, a
diesel's higher than a spark-ignition engine's, and an unthrottled diesel stays near its maximum
at part load (Heywood); referred to the manifold state a turbocharged engine is in the same
range, and ram and tuning effects can take it a little above 100 %. The floor is 80 % less 5
%-points for the air meter's and the manifold sensors' accuracy (a few % each); the ceiling 110
%. The synthetic bench's OPs give 0.90-0.91 (its cooled EGR counted in m_i), the measured Yanmar
L100V point 0.76 (air and DME at 1.013 bar and 25 C). A manifold pressure 25 % high (1.30 bar
for 1.04) gives 0.72-0.73 at every demo OP; an air flow logged in the wrong unit or a manifold
pressure in kPa or gauge is off by far more. Not caught: a manifold pressure up to ~20 % high at
the demo's VE (0.91 / 1.20 = 0.76)."""


def volumetric_efficiency(
    intake_mixture_g_per_s: npt.ArrayLike,
    *,
    speed_rpm: npt.ArrayLike,
    cylinders: int,
    displacement_m3: float,
    manifold_pressure_bar: npt.ArrayLike,
    manifold_temperature_k: npt.ArrayLike,
) -> npt.NDArray[np.float64] | float:
    """eta_v = m_i / (rho_man V_d) of a four-stroke (Heywood Eq. 2.27): m_i = m_dot_i / (z N /
    120) the intake mixture per cylinder and cycle [kg] (air, premixed fuel and EGR),
    rho_man = p_man / (R T_man) [kg/m^3] with R of dry air (the intake mixture's own is within 1 %
    of it at the EGR and gas shares a bench logs), V_d the displacement of one cylinder [m^3]."""
    m_dot = np.asarray(intake_mixture_g_per_s, dtype=np.float64) * 1e-3
    n = np.asarray(speed_rpm, dtype=np.float64)
    m_cycle = m_dot / (cylinders * n / 120.0)
    rho = (
        np.asarray(manifold_pressure_bar, dtype=np.float64)
        * PA_PER_BAR
        / (R_AIR_J_PER_KGK * np.asarray(manifold_temperature_k, dtype=np.float64))
    )
    eta = m_cycle / (rho * displacement_m3)
    return float(eta) if np.ndim(eta) == 0 else eta


def check_volumetric_efficiency(
    path: str | Path,
    eta_v: float,
    *,
    intake_mixture_g_per_s: float,
    manifold_pressure_bar: float,
    manifold_temperature_c: float,
    band: tuple[float, float] | None = None,
) -> None:
    """``implausible-volumetric-efficiency``: the volumetric efficiency of a fired measurement
    (:func:`volumetric_efficiency`) within :data:`VOLUMETRIC_EFFICIENCY_RANGE` (or ``band``):
    the declared intake manifold pressure and temperature agree with the air the engine drew."""
    lo, hi = band or VOLUMETRIC_EFFICIENCY_RANGE
    if not (np.isfinite(eta_v) and lo <= eta_v <= hi):
        raise fail(
            path,
            "implausible-volumetric-efficiency",
            f"volumetric efficiency {eta_v:.3g} of the logged intake mixture "
            f"({intake_mixture_g_per_s:.4g} g/s of air, premixed gas and EGR) at the declared "
            f"intake_manifold_pressure_bar {manifold_pressure_bar:g} and intake_air_temperature_c "
            f"{manifold_temperature_c:g} is outside [{lo:g}, {hi:g}]: check the manifold "
            "pressure (absolute, bar) and temperature in measurement.toml, and the air-flow "
            "meter and its unit (g/s)",
        )


# ----------------------------------------------------------------------------- energy

FUEL_BURN_BALANCE_MAX = 1.10
"""Ceiling of the fuel burn over the fuel energy the scales fed, per cycle: the heat release with
the wall heat added back (``total_hr_j`` of the fuel-burn analysis) is the fuel's chemical energy
released, at most the fuel's energy times the combustion efficiency (above 98 % for a diesel,
Heywood, the chapter on engine operating parameters): energy is conserved. 10 % is left for the
wall-heat model (Woschni's coefficient is uncertain by some 30 % of a 10-20 % wall loss), the
scales and the LHV (about 1 % each) and the pressure gain. The synthetic bench gives 0.99-1.01,
the measured Yanmar L100V point 0.89. Bore and stroke swapped (79.5 x 95.5 mm declared 95.5 x
79.5 mm: 20 % more displacement, a clearance volume 20 % larger at the same compression ratio)
scale every volume, and with them the heat, by 1.2 plus the trapped mass's effect: 1.27 at the
demo's OPs, which no motored-compression check sees (the compression ratio and the pressure
trace are unchanged; the fitted polytropic exponent moves by 0.001)."""


def check_fuel_burn_balance(
    path: str | Path,
    ratio: float,
    *,
    fuel_burn_j: float,
    fuel_energy_j: float,
    ceiling: float = FUEL_BURN_BALANCE_MAX,
) -> None:
    """``fuel-burn-balance``: the fuel burn per cycle over the scales' fuel energy per cycle at
    most :data:`FUEL_BURN_BALANCE_MAX` (or ``ceiling``); NaN (no scales) is not judged."""
    if np.isnan(ratio):
        return
    if not ratio <= ceiling:
        raise fail(
            path,
            "fuel-burn-balance",
            f"the fuel burn {fuel_burn_j:.4g} J per cycle (heat release with the wall heat) is "
            f"{ratio:.3g} x the {fuel_energy_j:.4g} J of fuel the scales fed, outside [0, "
            f"{ceiling:g}]: more energy released than fed; check [engine] bore_mm, stroke_mm "
            "(swapped?), conrod_mm and cylinders in campaign.toml, the pressure gain and the "
            "scales",
        )
