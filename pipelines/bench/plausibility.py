"""Physical plausibility gates for bench data: a measurement whose numbers cannot
come from a running engine is refused before any of its rows reaches a table.

Every gate is a small pure function named after the quantity and its unit; it raises
:func:`pipelines.bench.contract.fail` ``(path, rule, "<value> outside <range>: <how to fix>")``
with one of the rule ids at the end of :data:`pipelines.bench.contract.RULES`. The ranges are the
module constants below, each with its reasoning; docs/operations.md ("Plausibility gates") lists
them. They are generous on purpose: they catch unit mix-ups (Pa, psi, ADC counts declared bar, kg
logged as g), inverted or time-reversed signals and mislabelled recordings, which are off by
factors, not by percent; the asset checks keep the tight engineering bands as the second line.

Where each gate is called (always before the row it judges is written; a refusal at
``combustion_metrics`` also purges what earlier steps of the run wrote for the measurement):

- :func:`check_engine_geometry` - ``read_campaign`` (campaign.toml);
- :func:`check_set_points` - ``read_measurement`` (measurement.toml);
- :func:`check_operating_point_set_point` and :func:`check_zero_torque_fired` -
  ``check_operating_point`` (against the planned OPs);
- :func:`check_motored_capture` - ``pipelines.bench.tdc`` (a motored capture, before its peak
  becomes the campaign's TDC in ``motored_tdc``);
- :func:`check_encoder_speed_rpm` and :func:`check_pegged_cycle` - ``pipelines.bench.crank_angle``
  (the mean cycle, before ``pressure_cycles``);
- :func:`check_fmep_bar` and :func:`check_heat_release_j` - the ``combustion_metrics`` step
  (IMEP and heat release are first known there; earlier rows of a refused measurement are purged);
- :func:`check_ivc_temperature_k` - the ``combustion_metrics`` step (the trapped mass from the
  logged air flow, :mod:`pipelines.combustion.trapped_mass`).
- :func:`check_apparent_combustion_efficiency_pct` - the ``combustion_metrics`` step (the heat
  released against the fuel energy of the scales, once both are known).

Source for the engine ranges: Heywood, *Internal Combustion Engine Fundamentals* (McGraw-Hill),
the chapters on engine design and operating parameters (sizes, speeds, con-rod ratio, BMEP), on
the thermodynamics of the closed cycle (polytropic compression, n = 1.25 to 1.40 between a
heat-loss-dominated and the adiabatic limit) and on engine friction (FMEP of about 1-2.5 bar for
automotive diesels). Chapter and table numbers are not cited: they differ between editions.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from pipelines.bench.rules import fail
from pipelines.core.friction import chen_flynn_fmep_pa
from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3
from pipelines.core.units import PA_PER_BAR

# ----------------------------------------------------------------------------- engine geometry

CYLINDERS_RANGE: tuple[int, int] = (1, 24)
"""Cylinders of one engine: 1 (research single-cylinder) to 24 (large V engines; road and rail
engines rarely exceed 20). ``cylinders = 1e20`` is a typo, not an engine."""
BORE_MM_RANGE: tuple[float, float] = (20.0, 1000.0)
"""Bore: model engines from ~20 mm to two-stroke marine diesels below 1 m."""
STROKE_MM_RANGE: tuple[float, float] = (20.0, 3500.0)
"""Stroke: the same engines, long-stroke marine diesels up to ~3.5 m."""
COMPRESSION_RATIO_RANGE: tuple[float, float] = (6.0, 30.0)
"""Geometric compression ratio: spark ignition 6-14, compression ignition 12-24;
30 leaves room for research engines. 1.05 would not ignite any fuel and is a typo."""
CONROD_TO_CRANK_RADIUS_RANGE: tuple[float, float] = (2.0, 8.0)
"""R = l / a, con-rod length over crank radius: 3 to 4 for automotive engines, more for some
large slow-speed ones; below 2 the rod's swing is too large to be built, above 8 the value is
more likely mm mistaken for cm or a radius given as the stroke."""

# ----------------------------------------------------------------------------- set points

SPEED_RPM_RANGE: tuple[float, float] = (50.0, 10_000.0)
"""Set-point speed: slow-speed marine diesels idle near 50 rpm; automotive diesels stay below
5,500 rpm and race engines near 10,000. 99,999 rpm or 1e308 are typos."""
MANIFOLD_PRESSURE_BAR_RANGE: tuple[float, float] = (0.2, 6.0)
"""Intake manifold pressure, absolute: a throttled SI engine at idle draws ~0.2 bar, two-stage
turbocharged diesels reach ~5 bar boost (6 bar absolute). 100 bar is not an intake."""
INTAKE_AIR_TEMPERATURE_C_RANGE: tuple[float, float] = (-40.0, 150.0)
"""Intake air: cold-cell tests at -40 C, uncooled compressor outlet up to ~150 C."""
AMBIENT_PRESSURE_BAR_RANGE: tuple[float, float] = (0.5, 1.2)
"""Ambient: 0.5 bar at ~5,500 m altitude chambers to 1.08 bar, the highest sea-level record."""
FIRED_BMEP_BAR_RANGE: tuple[float, float] = (0.0, 40.0)
"""Brake mean effective pressure of a fired set point, BMEP = 4 pi T / V_d,total: a fired engine
cannot deliver negative torque at steady state (that is motoring), and the most highly rated
heavy-duty and marine diesels reach ~30 bar; 40 bar is the generous ceiling."""
MOTORED_BMEP_BAR_RANGE: tuple[float, float] = (-10.0, 0.5)
"""A motored set point: the dynamometer drives the engine, torque 0 (as recorded) or negative
(friction and pumping, rarely beyond -5 bar); a positive torque means the engine was fired."""
OP_CELL_MARGIN = 2.0
"""A measurement's set point lies within its OP's speed-torque grid cell (docs/method.md §4)
widened by 2 cells on every side (cells are 300 rpm x 40 N m for the bundled vehicle): a campaign
planned on another trace or grid (the paper's OPs against this vehicle's clustering lie within
~1.3 cells in speed and ~1.6 cells in torque) still passes; a label of another region of the map,
e.g. p1 (1200-1500 rpm, 0-40 N m) on a 2,280 rpm / 145 N m set point, does not. A motored
recording is judged on speed only (it runs at the OP's speed without load)."""

ZERO_TORQUE_NM = 0.5
"""A recorded torque below 0.5 N m is no torque: the resolution of a bench's torque flange
(0.05-0.1 % of a 500-1,000 N m range) is ~0.5 N m."""
IDLE_TORQUE_NM = 5.0
"""An OP planned at up to 5 N m is idle: a drive cycle's idle and coasting points hold only the
auxiliaries' few N m. Above it the OP delivers work, and a fired measurement of it logs torque."""

# ----------------------------------------------------------------------------- pressure trace

ENCODER_SPEED_TOLERANCE = 0.05
"""The speed the encoder measures (mean over the capture) lies within 5 % of the set point:
bench speed controllers hold +-10 rpm; a wrong encoder resolution, a wrong sample interval or
another recording's file are off by far more."""
PEAK_PRESSURE_BAR_MAX = 300.0
"""Pegged mean-cycle peak pressure: the highest-rated diesels are designed for ~250 bar; a Pa,
psi or ADC-count capture declared in bar lands far above (1e5, 14.5, ~1e3 times)."""
MIN_PRESSURE_BAR = -0.5
"""Pegged mean-cycle minimum: absolute pressure is positive; 0.5 bar allowance for sensor drift
between the pegging window and the gas exchange. An inverted sensor dips to minus the peak."""
COMPRESSION_WINDOW_DEG: tuple[float, float] = (-150.0, -30.0)
"""Compression is judged between 150 and 30 deg before firing TDC: after IVC, before injection."""
COMPRESSION_N_MIN = 1.25
"""Lower polytropic exponent of compression (1.25-1.40; heat loss lowers it)."""
COMPRESSION_FACTOR_MIN = 0.5
"""The measured pressure rise over the compression window is at least half the polytropic one,
p(-30)/p(-150) >= 0.5 (V(-150)/V(-30))^1.25: pegging error, leakage and a late IVC cost less
than that; a time-reversed or inverted trace, or one from the wrong stroke, falls short."""
MOTORED_PEAK_N: tuple[float, float] = (1.25, 1.40)
"""Motored peak pressure ~ p_IVC * CR^n, n in [1.25, 1.40] (polytropic compression)."""
MOTORED_PEAK_FACTOR: tuple[float, float] = (0.4, 1.3)
"""Generous factors around that estimate: the effective compression starts at IVC, not BDC, and
blow-by and heat loss lower the peak (0.4 x at n = 1.25); a boost above the manifold reading or a
mild resonance raise it (1.3 x at n = 1.40). A fired capture labelled motored, a wrong compression
ratio or a sensor gain error falls outside."""
PEAK_PRESSURE_WINDOW_DEG: tuple[float, float] = (-20.0, 40.0)
"""The mean cycle peaks near firing TDC: motored at the loss angle before it (~-1 deg), fired up to
~25 deg after it for late combustion; a time-reversed or wrongly referenced capture does not."""
MOTORED_EXPONENT_WINDOW_DEG: tuple[float, float] = (-60.0, -10.0)
"""The motored capture's polytropic exponent is fitted between 60 and 10 deg before TDC (a line
through ln p against ln V): late in compression, where the clearance volume V_c = V_d / (CR - 1) is
a large part of V, so that a wrong declared compression ratio shows in the exponent."""
MOTORED_EXPONENT_RANGE: tuple[float, float] = (1.20, 1.45)
"""The polytropic exponent of motored compression lies between the heat-loss-dominated 1.25 and
the adiabatic ~1.40 of air (Heywood, the chapter on the thermodynamics of the closed cycle: n =
1.25-1.40); +-0.05 for a +-0.2 bar pegging error (+-0.02) and a +-0.5 deg TDC error (+-0.01). The
measured Yanmar L100V motoring capture (CR 21.2) gives 1.27, the synthetic bench's (CR 18) 1.36.
Declared against the wrong geometry the fit leaves the range: the AJM's motored capture gives 1.52
with compression_ratio 14 and ~1.18 with 26, the Yanmar's 1.47 with 15 and 1.13 with 30; the
peak-pressure estimate (:data:`MOTORED_PEAK_FACTOR`) accepts both."""

MOTORED_EXPANSION_RATIO_MAX = 1.10
"""A motored cycle is nearly symmetric about its peak; heat loss and blow-by make expansion lower:
p(peak + 90 deg) <= 1.10 p(peak - 90 deg) (the synthetic bench's motored cycles: 0.95-0.97). A
fired cycle's expansion runs well above its compression (1.35-2.3 at 90 deg for the synthetic
bench's OPs, light load included): such a capture labelled motored is refused before it enters the
campaign's TDC estimate (where it would shift every measurement's crank angle)."""
MOTORED_SYMMETRY_DEG = 90.0
"""Angle either side of the motored peak at which the two pressures are compared: late enough
for a light-load fired cycle's heat to show, before EVO and after IVC."""

# ----------------------------------------------------------------------------- IMEP and heat

FMEP_BAR_MIN = -0.2
"""Floor of FMEP = IMEP_net - BMEP of a fired measurement: the indicated work pays for the brake
work and friction, so FMEP > 0; -0.2 bar allows for the IMEP error of a 0.2 deg TDC error. The
asset check keeps the 0.3-3.5 bar band."""
FMEP_CORRELATION_FACTOR = 2.0
FMEP_CORRELATION_ALLOWANCE_BAR = 0.5
"""Ceiling of a fired measurement's FMEP at its speed and peak pressure: twice the Chen-Flynn
estimate plus 0.5 bar, 2 x FMEP_CF(p_max, S_p) + 0.5 bar (2.7 bar at the synthetic bench's p1,
1,391 rpm, p_max 57 bar; 4.9 bar at 4,000 rpm). Twice leaves room for engines with twice the
friction of the correlation's (small single-cylinder engines with their own pumps, cold oil), the
0.5 bar for the IMEP error of a 0.5 deg TDC error at light load. A capture of a higher load filed
under a lower one (IMEP 5.04 bar of p2 against the 1.64 bar BMEP of p1, FMEP 3.4 bar at
1,391 rpm) falls above it."""
FIRED_HEAT_MIN = 0.15
"""Heat released by a fired capture, at least 15 % of its compression work (p dV, BDC to TDC):
even at idle the fuel burnt overcomes friction (FMEP ~1 bar against ~3-4 bar of compression work
per cycle at CR 18); a motored capture labelled fired releases ~0."""
MOTORED_HEAT_MAX = 0.15
"""Heat 'released' by a motored capture, at most 15 % of its compression work: the apparent
analysis of a motored cycle gives noise and wall-loss error only (the asset check holds 5 %)."""


APPARENT_COMBUSTION_EFFICIENCY_PCT_RANGE: tuple[float, float] = (50.0, 110.0)
"""Net heat released per cycle over the fuel energy the scales fed per cycle (``fuel_energy_closure``,
E_fuel = sum m_dot LHV / (n_cyl N / 120)) of a fired measurement. The fuel's energy bounds the
heat: combustion efficiency is above ~98 % for a diesel (Heywood, the chapter on engine
operating parameters), and the net (apparent) heat release misses the heat lost to the walls, 10-25
% of the fuel energy (Heywood, the chapters on heat release analysis and on heat transfer), so a
net heat release above 100 % of the fuel energy cannot be; 110 % allows for the measurement
uncertainty (scale flow, pressure gain, LHV: a few % each). Below 50 % a fired point would lose
half its fuel (the synthetic bench: 80-85 %; the measured Yanmar L100V: 77 %): the scales belong to
another measurement or read high, or the pressure gain is low. A capture of a higher load filed
under a lower one (525 J from the 280 J of fuel, 150 %) falls above it."""


def _check_motored_peak(
    path: str | Path,
    peak_bar: float,
    intake_manifold_pressure_bar: float,
    geometry: CylinderGeometry,
    fix: str,
) -> None:
    """``implausible-motored-peak``: the motored peak pressure within the polytropic estimate
    p_man CR^n, n in :data:`MOTORED_PEAK_N`, widened by :data:`MOTORED_PEAK_FACTOR`; ``fix`` says
    what to check in the caller's setting."""
    cr = geometry.compression_ratio
    lo = MOTORED_PEAK_FACTOR[0] * intake_manifold_pressure_bar * cr ** MOTORED_PEAK_N[0]
    hi = MOTORED_PEAK_FACTOR[1] * intake_manifold_pressure_bar * cr ** MOTORED_PEAK_N[1]
    if _outside(peak_bar, lo, hi):
        raise fail(
            path,
            "implausible-motored-peak",
            f"motored peak pressure {peak_bar:.4g} bar outside [{lo:.3g}, {hi:.3g}] bar, the "
            f"polytropic estimate p_man CR^n (p_man {intake_manifold_pressure_bar:g} bar, CR "
            f"{cr:g}, n 1.25-1.40): {fix}",
        )


def _outside(value: float, lo: float, hi: float) -> bool:
    return not (np.isfinite(value) and lo <= value <= hi)


def check_engine_geometry(
    path: str | Path,
    cylinders: int,
    bore_mm: float,
    stroke_mm: float,
    conrod_mm: float,
    compression_ratio: float,
) -> None:
    """``implausible-engine``: cylinders, bore, stroke, con-rod ratio and compression ratio within
    engine-like ranges (:data:`CYLINDERS_RANGE` ... :data:`CONROD_TO_CRANK_RADIUS_RANGE`)."""
    r = conrod_mm / (stroke_mm / 2.0)
    for key, value, (lo, hi) in (
        ("cylinders", cylinders, CYLINDERS_RANGE),
        ("bore_mm", bore_mm, BORE_MM_RANGE),
        ("stroke_mm", stroke_mm, STROKE_MM_RANGE),
        ("compression_ratio", compression_ratio, COMPRESSION_RATIO_RANGE),
        ("conrod_mm / (stroke_mm / 2)", r, CONROD_TO_CRANK_RADIUS_RANGE),
    ):
        if _outside(float(value), lo, hi):
            raise fail(
                path,
                "implausible-engine",
                f"[engine] {key} = {value:g} outside [{lo:g}, {hi:g}] for an engine: correct "
                "campaign.toml (units: mm; compression ratio V_max / V_min)",
            )


def check_set_points(
    path: str | Path,
    *,
    mode: str,
    speed_rpm: float,
    torque_nm: float,
    intake_manifold_pressure_bar: float,
    intake_air_temperature_c: float,
    ambient_pressure_bar: float,
    total_displacement_m3: float,
) -> None:
    """``implausible-set-point``: the measurement.toml set points within engine-like ranges; the
    torque as BMEP (:data:`FIRED_BMEP_BAR_RANGE`, :data:`MOTORED_BMEP_BAR_RANGE`)."""
    bmep_bar = 4.0 * np.pi * torque_nm / total_displacement_m3 / 1e5
    bmep_range = FIRED_BMEP_BAR_RANGE if mode == "fired" else MOTORED_BMEP_BAR_RANGE
    for key, value, (lo, hi), unit in (
        ("speed_rpm", speed_rpm, SPEED_RPM_RANGE, "rpm"),
        ("intake_manifold_pressure_bar", intake_manifold_pressure_bar,
         MANIFOLD_PRESSURE_BAR_RANGE, "bar absolute"),
        ("intake_air_temperature_c", intake_air_temperature_c, INTAKE_AIR_TEMPERATURE_C_RANGE,
         "C"),
        ("ambient_pressure_bar", ambient_pressure_bar, AMBIENT_PRESSURE_BAR_RANGE, "bar"),
    ):  # fmt: skip
        if _outside(float(value), lo, hi):
            raise fail(
                path,
                "implausible-set-point",
                f"{key} = {value:g} outside [{lo:g}, {hi:g}] {unit}: correct the set point "
                "in measurement.toml (check its unit)",
            )
    lo, hi = bmep_range
    if _outside(float(bmep_bar), lo, hi):
        raise fail(
            path,
            "implausible-set-point",
            f"torque_nm = {torque_nm:g} is BMEP {bmep_bar:.3g} bar, outside [{lo:g}, {hi:g}] bar "
            f"for a {mode} measurement: correct torque_nm (N m at the crankshaft; a fired engine "
            "delivers torque >= 0, a motored one absorbs it)",
        )


def check_operating_point_set_point(
    path: str | Path,
    op: str,
    *,
    mode: str,
    speed_rpm: float,
    torque_nm: float,
    cell: tuple[float, float, float, float],
    planned: tuple[float, float] | None = None,
    margin_cells: float = OP_CELL_MARGIN,
) -> None:
    """``op-set-point-mismatch``: the set point lies in the OP's grid ``cell`` = (speed_low_rpm,
    speed_high_rpm, torque_low_nm, torque_high_nm), widened by :data:`OP_CELL_MARGIN` cells
    (torque of fired measurements only); ``margin_cells`` = 0 asks for the cell itself (a fired
    set point in the OP's cell, a motored speed in its speed range). The message gives both
    values: the set point and the OP's planned point ``planned`` = (engine_speed_rpm,
    engine_torque_nm) when known."""
    if not margin_cells >= 0.0:
        raise ValueError(f"margin_cells must be >= 0, got {margin_cells}")
    s_lo, s_hi, t_lo, t_hi = (float(x) for x in cell)
    ds, dt = margin_cells * (s_hi - s_lo), margin_cells * (t_hi - t_lo)
    checks = [("speed_rpm", speed_rpm, s_lo - ds, s_hi + ds, "rpm")]
    if mode == "fired":
        checks.append(("torque_nm", torque_nm, t_lo - dt, t_hi + dt, "N m"))
    for key, value, lo, hi, unit in checks:
        if _outside(float(value), lo, hi):
            raise fail(
                path,
                "op-set-point-mismatch",
                f"{key} = {value:g} outside [{lo:g}, {hi:g}] {unit}, the grid cell of op {op!r} "
                f"widened by {margin_cells:g} cells"
                + (
                    f" (op {op!r} is planned at {planned[0]:.0f} rpm / {planned[1]:.0f} N m)"
                    if planned is not None
                    else ""
                )
                + ": label the measurement with the OP it was run at (or plan the campaign on "
                "this vehicle's operating points)",
            )


def check_encoder_speed_rpm(path: str | Path, measured_rpm: float, set_point_rpm: float) -> None:
    """``speed-mismatch``: the encoder's mean speed within :data:`ENCODER_SPEED_TOLERANCE` of the
    set point."""
    tol = ENCODER_SPEED_TOLERANCE * set_point_rpm
    if not abs(measured_rpm - set_point_rpm) <= tol:
        raise fail(
            path,
            "speed-mismatch",
            f"encoder speed {measured_rpm:.1f} rpm outside {set_point_rpm:g} +- {tol:.0f} rpm "
            "(5 % of the set point): check pulses_per_rev, the sample interval and that the file "
            "belongs to this measurement",
        )


def _at(crank_deg: npt.NDArray[np.float64], p: npt.NDArray[np.float64], deg: float) -> float:
    return float(np.interp(deg, crank_deg, p))


def check_pegged_cycle(
    path: str | Path,
    crank_deg: npt.ArrayLike,
    mean_bar: npt.ArrayLike,
    geometry: CylinderGeometry,
    *,
    mode: str,
    intake_manifold_pressure_bar: float,
) -> None:
    """The pegged, TDC-referenced mean cycle (bar, 0 = firing TDC) of one measurement:

    - ``implausible-pressure``: peak <= :data:`PEAK_PRESSURE_BAR_MAX`, minimum >=
      :data:`MIN_PRESSURE_BAR` (unit, gain and sign of the sensor);
    - ``no-compression-rise``: the pressure rises towards TDC on compression
      (:data:`COMPRESSION_FACTOR_MIN`, :data:`COMPRESSION_N_MIN`) and peaks within
      :data:`PEAK_PRESSURE_WINDOW_DEG` of firing TDC;
    - ``implausible-motored-peak``: a motored peak within the polytropic estimate
      p_man CR^n (:data:`MOTORED_PEAK_N`, :data:`MOTORED_PEAK_FACTOR`);
    - ``implausible-polytropic-exponent``: a motored compression's polytropic exponent with the
      declared geometry (:func:`check_motored_exponent`).
    """
    crank = np.asarray(crank_deg, dtype=np.float64)
    p = np.asarray(mean_bar, dtype=np.float64)
    peak, low = float(np.max(p)), float(np.min(p))
    if _outside(peak, -np.inf, PEAK_PRESSURE_BAR_MAX) or _outside(low, MIN_PRESSURE_BAR, np.inf):
        raise fail(
            path,
            "implausible-pressure",
            f"pegged cylinder pressure spans {low:.4g} to {peak:.4g} bar, outside "
            f"[{MIN_PRESSURE_BAR:g}, {PEAK_PRESSURE_BAR_MAX:g}] bar: check the sensor unit "
            "(bar, not Pa or psi), bar_per_volt and the sign of the charge amplifier",
        )
    a, b = COMPRESSION_WINDOW_DEG
    v_ratio = float(cylinder_volume_m3(geometry, a) / cylinder_volume_m3(geometry, b))
    need = COMPRESSION_FACTOR_MIN * v_ratio**COMPRESSION_N_MIN
    p_a, p_b = _at(crank, p, a), _at(crank, p, b)
    rise = p_b / p_a if p_a > 0 else float("nan")
    if _outside(rise, need, np.inf):
        raise fail(
            path,
            "no-compression-rise",
            f"pressure {p_a:.3g} bar at {a:g} deg and {p_b:.3g} bar at {b:g} deg: ratio "
            f"{rise:.3g} outside [{need:.3g}, inf), the polytropic rise towards firing TDC: "
            "check the sensor sign, the time order of the samples and the TDC reference",
        )
    peak_deg = float(crank[int(np.argmax(p))])
    lo, hi = PEAK_PRESSURE_WINDOW_DEG
    if _outside(peak_deg, lo, hi):
        raise fail(
            path,
            "no-compression-rise",
            f"the mean cycle peaks at {peak_deg:.1f} deg, outside [{lo:g}, {hi:g}] deg of firing "
            "TDC: check the TDC reference (index_to_tdc_deg), the encoder direction and the time "
            "order of the samples",
        )
    if mode != "motored":
        return
    _check_motored_peak(
        path, peak, intake_manifold_pressure_bar, geometry,
        "a fired capture labelled motored, a wrong compression_ratio or a wrong sensor gain",
    )  # fmt: skip
    check_motored_exponent(path, crank, p, geometry)


def motored_polytropic_exponent(
    crank_deg: npt.ArrayLike,
    pressure_bar: npt.ArrayLike,
    geometry: CylinderGeometry,
    window_deg: tuple[float, float] = MOTORED_EXPONENT_WINDOW_DEG,
) -> float:
    """The polytropic exponent n of p V^n = const fitted by least squares to ln p against ln V
    over ``window_deg`` of compression (deg, 0 = firing TDC); NaN if the window holds fewer than 3
    points with p > 0."""
    crank = np.asarray(crank_deg, dtype=np.float64)
    p = np.asarray(pressure_bar, dtype=np.float64)
    sel = (crank >= window_deg[0]) & (crank <= window_deg[1]) & (p > 0)
    if np.count_nonzero(sel) < 3:
        return float("nan")
    v = np.asarray(cylinder_volume_m3(geometry, crank[sel]), dtype=np.float64)
    slope = np.polyfit(np.log(v), np.log(p[sel]), 1)[0]
    return float(-slope)


def check_motored_exponent(
    path: str | Path,
    crank_deg: npt.ArrayLike,
    mean_bar: npt.ArrayLike,
    geometry: CylinderGeometry,
) -> None:
    """``implausible-polytropic-exponent``: the declared geometry against the motored compression.
    The polytropic exponent of the pegged, TDC-referenced motored mean cycle over
    :data:`MOTORED_EXPONENT_WINDOW_DEG` (:func:`motored_polytropic_exponent`, the volumes from
    [engine] bore, stroke, con-rod and compression ratio) lies within
    :data:`MOTORED_EXPONENT_RANGE`."""
    n = motored_polytropic_exponent(crank_deg, mean_bar, geometry)
    lo, hi = MOTORED_EXPONENT_RANGE
    if _outside(n, lo, hi):
        a, b = MOTORED_EXPONENT_WINDOW_DEG
        raise fail(
            path,
            "implausible-polytropic-exponent",
            f"motored compression from {a:g} to {b:g} deg gives the polytropic exponent n = "
            f"{n:.3g} with compression_ratio {geometry.compression_ratio:g}, outside [{lo:g}, "
            f"{hi:g}] (1.25-1.40 +- 0.05): check [engine] compression_ratio (and bore, stroke, "
            "conrod_mm) in campaign.toml, the TDC reference and the sensor's linearity",
        )


def fmep_bar_range(mean_piston_speed_m_per_s: float, pmax_bar: float) -> tuple[float, float]:
    """The plausible FMEP of a fired measurement at its mean piston speed S_p (m/s) and peak
    pressure (bar): [:data:`FMEP_BAR_MIN`, 2 x FMEP_CF + 0.5 bar], FMEP_CF = A + B p_max + C S_p
    + D S_p^2 the Chen-Flynn correlation (:func:`pipelines.core.friction.chen_flynn_fmep_pa`;
    ceiling :data:`FMEP_CORRELATION_FACTOR`,
    :data:`FMEP_CORRELATION_ALLOWANCE_BAR`)."""
    sp = float(mean_piston_speed_m_per_s)
    fmep_cf_bar = chen_flynn_fmep_pa(float(pmax_bar) * PA_PER_BAR, sp) / PA_PER_BAR
    return FMEP_BAR_MIN, FMEP_CORRELATION_FACTOR * fmep_cf_bar + FMEP_CORRELATION_ALLOWANCE_BAR


def check_fmep_bar(
    path: str | Path,
    imep_net_bar: float,
    bmep_bar: float,
    *,
    speed_rpm: float,
    stroke_m: float,
    pmax_bar: float,
) -> None:
    """``implausible-imep``: a fired measurement's FMEP = IMEP_net - BMEP within
    :func:`fmep_bar_range` at its speed (mean piston speed S_p = 2 S N, Heywood Eq. 2.2) and peak
    pressure: the indicated work pays for the brake work and for a friction that grows with the
    piston speed (Chen-Flynn). A NaN peak pressure is taken as 0 bar (the lowest ceiling)."""
    fmep = imep_net_bar - bmep_bar
    sp = 2.0 * stroke_m * speed_rpm / 60.0
    pmax = float(pmax_bar) if np.isfinite(pmax_bar) else 0.0
    lo, hi = fmep_bar_range(sp, pmax)
    if _outside(fmep, lo, hi):
        raise fail(
            path,
            "implausible-imep",
            f"IMEP_net {imep_net_bar:.4g} bar - BMEP {bmep_bar:.4g} bar = FMEP {fmep:.4g} bar, "
            f"outside [{lo:g}, {hi:.3g}] bar at {speed_rpm:.0f} rpm (S_p {sp:.3g} m/s, p_max "
            f"{pmax:.3g} bar: -0.2 to 2 x Chen-Flynn + 0.5 bar): check torque_nm, the sensor gain "
            "and the TDC reference, and that the capture is this measurement's",
        )


def check_zero_torque_fired(
    path: str | Path,
    op: str,
    *,
    mode: str,
    torque_nm: float,
    planned_torque_nm: float,
) -> None:
    """``zero-torque-fired``: a fired measurement records the torque it delivered. A fired set
    point with torque_nm below :data:`ZERO_TORQUE_NM` at an OP planned above
    :data:`IDLE_TORQUE_NM` (not idle) is a torque that was not recorded: its BMEP would be 0 and
    its FMEP = IMEP (2-3 bar at light load, above any friction of the Chen-Flynn correlation's
    range at the speed), its brake-specific emissions NaN (no work), dropped from the means."""
    if mode != "fired" or not np.isfinite(planned_torque_nm):
        return
    if planned_torque_nm > IDLE_TORQUE_NM and abs(torque_nm) < ZERO_TORQUE_NM:
        raise fail(
            path,
            "zero-torque-fired",
            f"fired torque_nm = {torque_nm:g} outside [{ZERO_TORQUE_NM:g}, inf) N m at op {op!r}, "
            f"planned at {planned_torque_nm:.0f} N m (idle: <= {IDLE_TORQUE_NM:g} N m): record "
            "the torque the engine delivered (N m at the crankshaft) in measurement.toml",
        )


def check_heat_release_j(
    path: str | Path, *, mode: str, heat_released_j: float, compression_work_j: float
) -> None:
    """``implausible-heat-release``: a fired capture releases heat (at least
    :data:`FIRED_HEAT_MIN` of its compression work), a motored one does not (at most
    :data:`MOTORED_HEAT_MAX`)."""
    share = heat_released_j / compression_work_j if compression_work_j > 0 else float("nan")
    if mode == "fired" and _outside(share, FIRED_HEAT_MIN, np.inf):
        raise fail(
            path,
            "implausible-heat-release",
            f"net heat released {heat_released_j:.4g} J per cycle is {share:.3g} x the "
            f"compression work, outside [{FIRED_HEAT_MIN:g}, inf): a motored capture labelled "
            'fired? set mode = "motored" or check the file',
        )
    if mode == "motored" and _outside(abs(share), 0.0, MOTORED_HEAT_MAX):
        raise fail(
            path,
            "implausible-heat-release",
            f"net heat released {heat_released_j:.4g} J per cycle is {share:.3g} x the "
            f"compression work, outside [0, {MOTORED_HEAT_MAX:g}]: a fired capture labelled "
            'motored? set mode = "fired" with its fuel, or check the file',
        )


def check_apparent_combustion_efficiency_pct(
    path: str | Path,
    efficiency_pct: float,
    *,
    heat_released_j: float,
    fuel_energy_j: float,
    band_pct: tuple[float, float] | None = None,
) -> None:
    """``energy-balance``: the net heat's share of the fuel energy of a fired measurement,
    100 Q_net / E_fuel per cycle (``net_heat_fraction_pct``, the ``apparent_combustion_efficiency_pct``
    of :func:`pipelines.combustion.metrics.fuel_energy_closure`), within
    :data:`APPARENT_COMBUSTION_EFFICIENCY_PCT_RANGE` (or ``band_pct``): the heat a cycle releases
    cannot exceed the energy of the fuel fed to it. NaN (no fuel-scale row) is not judged."""
    if np.isnan(efficiency_pct):
        return
    lo, hi = band_pct or APPARENT_COMBUSTION_EFFICIENCY_PCT_RANGE
    if _outside(efficiency_pct, lo, hi):
        raise fail(
            path,
            "energy-balance",
            f"net heat released {heat_released_j:.4g} J per cycle from {fuel_energy_j:.4g} J of "
            f"fuel: apparent combustion efficiency {efficiency_pct:.4g} % outside [{lo:g}, "
            f"{hi:g}] %: the capture and the fuel scales do not belong to the same point (a "
            "capture of another OP, or the scales of another measurement), or the pressure gain "
            "or the scales' unit is wrong",
        )


def check_motored_capture(
    path: str | Path,
    *,
    peak_bar: float,
    before_bar: float,
    after_bar: float,
    geometry: CylinderGeometry,
    intake_manifold_pressure_bar: float,
    measured_rpm: float,
    set_point_rpm: float,
) -> None:
    """A motored capture before it sets the campaign's TDC (``motored_tdc``): its encoder speed
    (:func:`check_encoder_speed_rpm`), its pegged peak against the polytropic estimate
    (``implausible-motored-peak``) and no heat released: the pegged pressure
    :data:`MOTORED_SYMMETRY_DEG` after the peak at most :data:`MOTORED_EXPANSION_RATIO_MAX` times
    that as far before it
    (``implausible-heat-release``)."""
    check_encoder_speed_rpm(path, measured_rpm, set_point_rpm)
    _check_motored_peak(
        path, peak_bar, intake_manifold_pressure_bar, geometry,
        "check the sensor unit, gain and sign, the compression_ratio, and that the capture is "
        "motored",
    )  # fmt: skip
    ratio = after_bar / before_bar if before_bar > 0 else float("nan")
    if _outside(ratio, 0.0, MOTORED_EXPANSION_RATIO_MAX):
        raise fail(
            path,
            "implausible-heat-release",
            f"pressure {MOTORED_SYMMETRY_DEG:g} deg after the peak is {ratio:.3g} x that as far "
            "before it, outside "
            f"[0, {MOTORED_EXPANSION_RATIO_MAX:g}] for a motored cycle: heat was released (a fired "
            'capture labelled motored? set mode = "fired" with its fuel)',
        )


IVC_TEMPERATURE_BAND_K: tuple[float, float] = (280.0, 450.0)
"""Plausible gas temperature at IVC from the air flow [K] (the reasoning:
:mod:`pipelines.combustion.trapped_mass`)."""


def check_ivc_temperature_k(
    path: str | Path,
    t_ivc_k: float,
    *,
    air_g_per_s: float,
    trapped_mass_mg: float,
    egr_pct: float,
    band_k: tuple[float, float] | None = None,
) -> None:
    """``implausible-ivc-temperature``: the IVC temperature of the trapped mass from the logged
    air flow (:func:`pipelines.combustion.trapped_mass.trapped_charge_from_air_flow`) within
    :data:`IVC_TEMPERATURE_BAND_K` (280-450 K; the reasoning is
    :mod:`pipelines.combustion.trapped_mass`'s). Outside it the air flow cannot be the engine's (under- or over-reading
    meter, wrong unit), EGR is recirculated but not logged (``egr_pct``), or the speed or the
    number of cylinders is wrong: the trapped mass, and with it the gas temperature of the heat
    release, would be wrong by the same factor."""
    lo, hi = band_k or IVC_TEMPERATURE_BAND_K
    if _outside(t_ivc_k, lo, hi):
        raise fail(
            path,
            "implausible-ivc-temperature",
            f"T_ivc {t_ivc_k:.4g} K from the logged air flow (emissions air_g_per_s "
            f"{air_g_per_s:.4g} g/s, EGR {egr_pct:.3g} %: trapped mass {trapped_mass_mg:.4g} mg "
            f"per cylinder and cycle) is outside [{lo:g}, {hi:g}] K: check the air-flow meter and "
            "its unit (g/s), log egr_pct when the engine recirculates exhaust, and check "
            "speed_rpm and [engine] cylinders",
        )
