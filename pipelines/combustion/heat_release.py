"""Apparent net and gross heat release rate from cylinder pressure on a uniform crank-angle grid.

docs/method.md §6, paper Eq. 17 (single zone, first law, ideal gas, no mass loss):

    dQ_net/dphi = gamma/(gamma - 1) p dV/dphi + 1/(gamma - 1) V dp/dphi

with gamma = c_p/c_v (Eq. 18) either constant or from Brunt's correlation gamma(T) (SAE 981052,
Eq. 7), T the mean gas temperature of the ideal-gas law T = p V / (m R) with the trapped mass from
the state at inlet valve closing (pressure and volume at IVC, the intake or a given IVC
temperature). The gross heat release adds the wall heat loss back,
dQ_gross/dphi = dQ_net/dphi + dQ_wall/dphi, with dQ_wall/dphi = h A (T - T_wall) / (6 N) (N in rpm,
1/(6 N) the time of one crank degree) and h from Woschni (SAE 670931) or Hohenberg (SAE 790825).

Conventions: ``crank_deg`` is a uniform grid, 0 = firing TDC; pressures in Pa inside (the public
functions name the unit of every argument); heat in J, heat release rates in J per crank degree.
Arrays of pressure may be one cycle ``(n,)`` or many ``(cycles, n)``; every function works along
the last axis.

Pressure derivative: second-order central difference dp/dphi_i = (p_(i+1) - p_(i-1)) / (2 h),
periodic across the cycle boundary when the grid spans a full 720 deg cycle, one-sided second order
(``numpy.gradient(edge_order=2)``) at the ends otherwise.

Filtering: the pressure is low-pass filtered before differentiation by a zero-phase filter (forward
and backward pass, ``scipy.signal.sosfiltfilt``), by default a Butterworth of order 4 at
0.4 cycles per degree. The double pass gives an effective order of 8 and -6 dB at the cut-off. A
0.4 cycle/deg cut-off is 4.3 kHz at 1800 rpm: it keeps a 5 deg premixed spike of a diesel within
about 3 % of its peak (0.25 cycle/deg would cut it by 15 %; tests/pipelines/combustion/test_heat_release.py) and takes
the NHRR noise of 0.03 bar sample noise at 0.1 deg from about 1.7 J/deg per sample at TDC to below
0.1 J/deg (about 1 J/deg late in the expansion, where V is large). Full 720 deg cycles are padded
periodically (the end of a cycle continues into the start of the next), partial grids by odd
extension. The peak NHRR with and without filtering are both returned so the effect of
the filter is visible, never hidden.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
import numpy.typing as npt

from pipelines.core.gas_properties import (
    DEFAULT_LAMBDA,
    ChargeProperties,
    charge_properties,
    cp_from_coefficients,
    sensible_u_from_coefficients,
)
from pipelines.core.geometry import (
    CylinderGeometry,
    cylinder_volume_derivative_m3_per_deg,
    cylinder_volume_m3,
)
from pipelines.core.thermodynamics import (
    DEFAULT_GAMMA,
    R_AIR_J_PER_KGK,
    combustion_chamber_area_m2,
    hohenberg_heat_transfer_coefficient_w_per_m2k,
    mean_piston_speed_m_per_s,
    ratio_of_specific_heats_brunt,
    trapped_mass_kg,
    woschni_heat_transfer_coefficient_w_per_m2k,
)

FloatArray = npt.NDArray[np.float64]

CYCLE_DEG = 720.0


@dataclass(frozen=True)
class HeatReleaseConfig:
    """Configuration of the heat-release analysis; every default is stated and sourced.

    - ``gamma_model``: ``"constant"`` (default: the customary apparent-net-heat-release practice,
      Heywood §10.4; simple, robust, comparable between fuels) or ``"brunt"`` (Brunt gamma(T),
      SAE 981052, with T from the ideal-gas law and the trapped mass at IVC).
    - ``gamma``: the constant value, default ``DEFAULT_GAMMA`` = 1.35 (Heywood uses 1.3-1.35 for
      the closed diesel cycle; Brunt's gamma(T) gives 1.35 near 600 K, the mid-cycle mean
      temperature between compression and expansion, so the constant matches the variable model
      where most of the heat is released).
    - ``wall_heat``: ``None`` (net heat release only, the paper's Eq. 17), ``"woschni"`` or
      ``"hohenberg"`` for gross heat release; the fuel burn's model (``fuel_burn_wall_heat``).
      ``wall_temperature_k`` default 450 K (a typical mean of piston, head and liner of a
      water-cooled diesel, Heywood §12.6).
    - ``woschni_c1``/``woschni_c2``: Woschni's constants for the closed part of the cycle, 2.28 and
      3.24e-3 m/(s K) (Heywood Eq. 12.19). ``wall_heat_scale`` multiplies the coefficient (the
      usual calibration knob; 1.0 = the published correlation).
    - ``wall_heat_calibration``: ``"motored"`` (default) lets the measurement's analysis replace
      ``wall_heat_scale`` by the scale that closes the campaign's motored cycles at the same speed
      (:mod:`pipelines.combustion.wall_calibration`; the configured scale stays where the
      campaign has no usable motored recording); ``"none"`` keeps ``wall_heat_scale`` as
      configured (the behaviour before the calibration); with "motored" and no ``wall_heat`` the
      fuel burn's correlation is Hohenberg's, else Woschni's (``fuel_burn_wall_heat``).
    - ``motored_polytropic_n``: the exponent of the motored pressure p_mot = p_ivc (V_ivc/V)^n in
      Woschni's combustion term; 1.35 like the constant gamma.
    - ``filter_kind``: ``"butterworth"`` (default) or ``"none"``; ``filter_order`` 4,
      ``filter_cutoff_per_deg`` 0.4 cycles per crank degree (see the module docstring).
    - ``ivc_deg``/``evo_deg``: the closed part of the cycle over which heat release is integrated,
      -140 and +130 deg (inlet closing some 40 deg after BDC, exhaust opening some 50 deg before;
      typical of a small high-speed diesel; set them from the engine's valve timing when known).
    - ``ivc_temperature_k``: the gas temperature at IVC for the trapped mass; ``None`` (default)
      takes the intake air temperature given to the analysis. The combustion stage sets it per
      measurement from the logged air flow when there is one
      (:mod:`pipelines.combustion.trapped_mass`).
    - ``gas_constant_j_per_kgk``: the charge's specific gas constant, dry air 287.05 J/(kg K).
    - ``fuel_burn``: True (default) also computes the heat release of the fuel burn
      (:func:`fuel_burn_heat_release`: gas properties from the charge composition, wall heat
      added back with ``wall_heat`` or, when that is None, Woschni), and the reported burn
      angles and heat are those; False keeps the reported values on the Eq. 17 analysis above.
    - ``burn_iterations``: passes of the fuel burn after the first one (the burned fraction of
      one pass sets the composition of the next), default 1: on the forward models of the tests
      CA90 within 0.63 deg of the truth (2 passes after the first: 0.39 deg, the angles then
      move by below 0.05 deg with a third) at 2 passes instead of 3 (docs/benchmarks.md: 4.7x instead
      of 5.6-6.1x the constant-gamma kernel's time on ``--cycles 40``).
    - ``soc_search_start_deg``: SOC and the baseline of the burn angles (the minimum of the
      cumulative heat release before its maximum) are searched from this angle on, default -50
      deg (a window around TDC that holds any pilot injection of a diesel; never IVC, where a
      drift of the compression part would put it).
    - ``soc_rate_threshold_fraction``: SOC is the last upward crossing, before the peak of the
      (filtered) rate, of this fraction of the peak rate
      (:func:`pipelines.combustion.metrics.soc_from_rate_threshold_deg`), default 0.02: a
      Wiebe burn of shape 1.2 over 55 deg reaches it 0.39 deg after its start, the synthetic
      bench's double Wiebe 0.14-0.31 deg on its seven OPs analysed at the default lambda and
      0.01-0.14 deg through the demo's pipeline (0.05: 0.92 and 0.4-0.5 deg), while the rate's residual
      before SOC is about 0.1 J/deg against peaks of 15-70 J/deg
      (``benchmarks/accuracy_burn_angles.py``). The cumulative minimum SOC it replaces was
      10-12 deg early on the forward models, where the fuel burn's cumulative is flat before SOC.
    """

    gamma_model: Literal["constant", "brunt"] = "constant"
    gamma: float = DEFAULT_GAMMA
    wall_heat: Literal["woschni", "hohenberg"] | None = None
    wall_temperature_k: float = 450.0
    woschni_c1: float = 2.28
    woschni_c2: float = 3.24e-3
    wall_heat_scale: float = 1.0
    wall_heat_calibration: Literal["motored", "none"] = "motored"
    motored_polytropic_n: float = 1.35
    filter_kind: Literal["butterworth", "none"] = "butterworth"
    filter_order: int = 4
    filter_cutoff_per_deg: float = 0.4
    ivc_deg: float = -140.0
    evo_deg: float = 130.0
    ivc_temperature_k: float | None = None
    gas_constant_j_per_kgk: float = R_AIR_J_PER_KGK
    fuel_burn: bool = True
    burn_iterations: int = 1
    soc_search_start_deg: float = -50.0
    soc_rate_threshold_fraction: float = 0.02

    @property
    def fuel_burn_wall_heat(self) -> Literal["woschni", "hohenberg"]:
        """The wall-heat model of the fuel burn: ``wall_heat``; when that is None, Hohenberg with
        the motored calibration (Hohenberg's correlation was fitted on a direct-injection diesel,
        SAE 790825; Woschni's, scaled by the motored fit, reads 9-25 % high on the synthetic
        bench, docs/method.md §6), Woschni without it (the behaviour before the calibration)."""
        if self.wall_heat is not None:
            return self.wall_heat
        return "hohenberg" if self.wall_heat_calibration == "motored" else "woschni"

    def __post_init__(self) -> None:
        if self.gamma_model not in ("constant", "brunt"):
            raise ValueError(f"gamma_model must be 'constant' or 'brunt', not {self.gamma_model!r}")
        if not self.gamma > 1.0:
            raise ValueError("gamma must exceed 1")
        if self.wall_heat not in (None, "woschni", "hohenberg"):
            raise ValueError(
                f"wall_heat must be None, 'woschni' or 'hohenberg': {self.wall_heat!r}"
            )
        if self.wall_heat_calibration not in ("motored", "none"):
            raise ValueError(
                f"wall_heat_calibration must be 'motored' or 'none': {self.wall_heat_calibration!r}"
            )
        if self.filter_kind not in ("butterworth", "none"):
            raise ValueError(f"filter_kind must be 'butterworth' or 'none': {self.filter_kind!r}")
        if self.filter_order < 1 or self.filter_cutoff_per_deg <= 0:
            raise ValueError("filter order must be >= 1 and the cut-off positive")
        if not self.ivc_deg < self.evo_deg:
            raise ValueError("ivc_deg must precede evo_deg")
        if self.burn_iterations < 0:
            raise ValueError("burn_iterations must be >= 0")
        if not 0.0 < self.soc_rate_threshold_fraction < 1.0:
            raise ValueError(
                "soc_rate_threshold_fraction is a fraction of the peak rate, between 0 and 1 "
                f"(default 0.02): {self.soc_rate_threshold_fraction!r}"
            )


@dataclass(frozen=True)
class HeatReleaseResult:
    """Heat release of one or many cycles on the analysis grid (arrays along the last axis).

    ``cumulative_*_j`` start at 0 at IVC and are NaN outside the closed part [IVC, EVO]; the wall
    heat is zero outside it; ``gross_*`` equal the net values when no wall-heat model is
    configured.
    ``peak_net_hrr_unfiltered_j_per_deg`` is the peak of the same analysis on the unfiltered
    pressure (the effect of the filter, reported).
    """

    crank_deg: FloatArray
    pressure_pa: FloatArray  # after filtering
    net_hrr_j_per_deg: FloatArray
    gross_hrr_j_per_deg: FloatArray
    wall_heat_j_per_deg: FloatArray
    cumulative_net_hr_j: FloatArray
    cumulative_gross_hr_j: FloatArray
    gamma: FloatArray
    temperature_k: FloatArray
    trapped_mass_kg: FloatArray
    peak_net_hrr_j_per_deg: FloatArray
    peak_net_hrr_unfiltered_j_per_deg: FloatArray
    config: HeatReleaseConfig = field(repr=False)


def grid_step_deg(crank_deg: npt.ArrayLike) -> float:
    """The step of a uniform crank-angle grid; raises ValueError if the grid is not uniform."""
    phi = np.asarray(crank_deg, dtype=np.float64)
    if phi.ndim != 1 or phi.size < 3:
        raise ValueError("crank_deg must be a 1-D grid of at least 3 points")
    steps = np.diff(phi)
    h = float(np.mean(steps))
    if h <= 0 or np.max(np.abs(steps - h)) > 1e-6 * max(1.0, abs(h)):
        raise ValueError("crank_deg must be uniform and increasing")
    return h


def is_full_cycle(crank_deg: npt.ArrayLike) -> bool:
    """True when the uniform grid covers exactly one 720 deg cycle (n h = 720)."""
    phi = np.asarray(crank_deg, dtype=np.float64)
    h = grid_step_deg(phi)
    return bool(abs(phi.size * h - CYCLE_DEG) < 1e-6 * CYCLE_DEG)


def wrap_to_grid_deg(angle_deg: float, crank_deg: npt.ArrayLike) -> float:
    """Map an angle (deg from firing TDC) into the 720 deg span that starts at the grid's first point."""
    start = float(np.asarray(crank_deg)[0])
    return start + (angle_deg - start) % CYCLE_DEG


def pressure_derivative_per_deg(crank_deg: npt.ArrayLike, pressure: npt.ArrayLike) -> FloatArray:
    """dp/dphi per crank degree by the second-order central difference (unit of ``pressure``/deg).

    (p_(i+1) - p_(i-1)) / (2 h); periodic at the ends for a full 720 deg cycle, otherwise the
    one-sided second-order formula of ``numpy.gradient(edge_order=2)``.
    """
    p = np.asarray(pressure, dtype=np.float64)
    h = grid_step_deg(crank_deg)
    if is_full_cycle(crank_deg):
        return (np.roll(p, -1, axis=-1) - np.roll(p, 1, axis=-1)) / (2.0 * h)
    return np.gradient(p, h, axis=-1, edge_order=2)


def lowpass_sos(step_deg: float, config: HeatReleaseConfig) -> FloatArray | None:
    """Second-order sections of the configured low-pass filter for a grid step (None = no filter).

    Butterworth of ``filter_order`` at ``filter_cutoff_per_deg`` cycles/deg; the normalised cut-off
    is Wn = f_c / f_Nyquist = 2 h f_c.
    """
    if config.filter_kind == "none":
        return None
    wn = 2.0 * step_deg * config.filter_cutoff_per_deg
    if not 0.0 < wn < 1.0:
        raise ValueError(
            f"filter cut-off {config.filter_cutoff_per_deg} cycles/deg is not below the Nyquist "
            f"frequency {0.5 / step_deg} cycles/deg of a {step_deg} deg grid"
        )
    from scipy import signal  # (scipy.signal takes ~2 s to import: only where it is used)

    return signal.butter(config.filter_order, wn, btype="low", output="sos")


def zero_phase_filter(
    crank_deg: npt.ArrayLike, pressure: npt.ArrayLike, config: HeatReleaseConfig
) -> FloatArray:
    """Zero-phase low-pass (``scipy.signal.sosfiltfilt``) of pressure along the last axis.

    A full 720 deg cycle is padded periodically by ten cut-off periods on each side (capped at
    the cycle length) so the filter has no edge transient; a partial grid uses sosfiltfilt's odd
    extension. Returns the input unchanged (as float64) when ``filter_kind = "none"``.
    """
    p = np.asarray(pressure, dtype=np.float64)
    h = grid_step_deg(crank_deg)
    sos = lowpass_sos(h, config)
    if sos is None:
        return p.copy()
    from scipy import signal

    n = p.shape[-1]
    pad = min(n - 1, int(np.ceil(10.0 / config.filter_cutoff_per_deg / h)))
    if is_full_cycle(crank_deg):
        widths = [(0, 0)] * (p.ndim - 1) + [(pad, pad)]
        padded = np.pad(p, widths, mode="wrap")
        return signal.sosfiltfilt(sos, padded, axis=-1, padtype=None)[..., pad : pad + n]
    return signal.sosfiltfilt(sos, p, axis=-1, padlen=pad)


def apparent_net_hrr_j_per_deg(
    pressure_pa: npt.ArrayLike,
    dpdphi_pa_per_deg: npt.ArrayLike,
    volume_m3: npt.ArrayLike,
    dvdphi_m3_per_deg: npt.ArrayLike,
    gamma: npt.ArrayLike,
) -> FloatArray:
    """Eq. 17: dQ/dphi = gamma/(gamma-1) p dV/dphi + 1/(gamma-1) V dp/dphi  [J/deg]."""
    g = np.asarray(gamma, dtype=np.float64)
    return g / (g - 1.0) * np.asarray(pressure_pa) * np.asarray(dvdphi_m3_per_deg) + np.asarray(
        volume_m3
    ) * np.asarray(dpdphi_pa_per_deg) / (g - 1.0)


def wall_heat_rate_j_per_deg(
    pressure_pa: npt.ArrayLike,
    temperature_k: npt.ArrayLike,
    volume_m3: npt.ArrayLike,
    geometry: CylinderGeometry,
    speed_rpm: float,
    config: HeatReleaseConfig,
    *,
    motored_pressure_pa: npt.ArrayLike | None = None,
    reference_pressure_pa: npt.ArrayLike | None = None,
    reference_volume_m3: float | None = None,
    reference_temperature_k: float | None = None,
) -> FloatArray:
    """Heat lost to the walls per crank degree, dQ_w/dphi = h A (T - T_w) / (6 N)  [J/deg].

    h by Woschni (SAE 670931; Heywood Eq. 12.19; with the combustion term when the motored pressure
    and the reference state at IVC are given) or Hohenberg (SAE 790825); A the flat-head chamber
    area (``combustion_chamber_area_m2``); 1/(6 N) s per degree at N rpm. Returns zeros when no
    model is configured.
    """
    p = np.asarray(pressure_pa, dtype=np.float64)
    t = np.asarray(temperature_k, dtype=np.float64)
    v = np.broadcast_to(np.asarray(volume_m3, dtype=np.float64), p.shape)
    if config.wall_heat is None:
        return np.zeros_like(p)
    sp = mean_piston_speed_m_per_s(geometry.stroke_m, speed_rpm)
    if config.wall_heat == "woschni":
        if motored_pressure_pa is not None and np.ndim(reference_pressure_pa) > 0:
            # one reference state per cycle: evaluate cycle by cycle (the shared correlation takes
            # a scalar reference pressure)
            p_ref = np.asarray(reference_pressure_pa, dtype=np.float64)
            p_mot = np.broadcast_to(np.asarray(motored_pressure_pa, dtype=np.float64), p.shape)
            h = np.stack(
                [
                    woschni_heat_transfer_coefficient_w_per_m2k(
                        p[k],
                        t[k],
                        geometry.bore_m,
                        sp,
                        motored_pressure_pa=p_mot[k],
                        displacement_m3=geometry.displacement_m3,
                        reference_pressure_pa=float(p_ref[k]),
                        reference_volume_m3=reference_volume_m3,
                        reference_temperature_k=reference_temperature_k,
                        c1=config.woschni_c1,
                        c2=config.woschni_c2,
                    )
                    for k in range(p.shape[0])
                ]
            ).reshape(p.shape)
        else:
            h = woschni_heat_transfer_coefficient_w_per_m2k(
                p,
                t,
                geometry.bore_m,
                sp,
                motored_pressure_pa=motored_pressure_pa,
                displacement_m3=geometry.displacement_m3,
                reference_pressure_pa=None
                if reference_pressure_pa is None
                else float(reference_pressure_pa),  # type: ignore[arg-type]
                reference_volume_m3=reference_volume_m3,
                reference_temperature_k=reference_temperature_k,
                c1=config.woschni_c1,
                c2=config.woschni_c2,
            )
    else:
        h = hohenberg_heat_transfer_coefficient_w_per_m2k(p, t, v, sp)
    area = combustion_chamber_area_m2(geometry.bore_m, v)
    return config.wall_heat_scale * h * area * (t - config.wall_temperature_k) / (6.0 * speed_rpm)


def cumulative_heat_release_j(
    crank_deg: npt.ArrayLike, hrr_j_per_deg: npt.ArrayLike, start_deg: float, end_deg: float
) -> FloatArray:
    """Cumulative heat release by the trapezoid rule from ``start_deg`` (0 there) to ``end_deg``.

    Q(phi_k) = sum_(i0 < i <= k) (q_(i-1) + q_i) h / 2 over the grid points in [start, end]; NaN
    outside that window. ``start_deg``/``end_deg`` are wrapped into the grid's 720 deg span.
    """
    phi = np.asarray(crank_deg, dtype=np.float64)
    q = np.asarray(hrr_j_per_deg, dtype=np.float64)
    h = grid_step_deg(phi)
    i0, i1 = window_indices(phi, start_deg, end_deg)
    out = np.full(q.shape, np.nan)
    seg = q[..., i0 : i1 + 1]
    cum = np.concatenate(
        [np.zeros((*seg.shape[:-1], 1)), np.cumsum(0.5 * h * (seg[..., 1:] + seg[..., :-1]), -1)],
        axis=-1,
    )
    out[..., i0 : i1 + 1] = cum
    return out


def window_indices(crank_deg: npt.ArrayLike, start_deg: float, end_deg: float) -> tuple[int, int]:
    """Grid indices (first, last) of the closed window [start, end] deg on a uniform grid.

    Angles are wrapped into the grid's 720 deg span; the window must not straddle the grid's end.
    """
    phi = np.asarray(crank_deg, dtype=np.float64)
    a = wrap_to_grid_deg(start_deg, phi)
    b = wrap_to_grid_deg(end_deg, phi)
    if b < a:
        raise ValueError(
            f"window {start_deg}..{end_deg} deg straddles the end of the crank grid "
            f"{phi[0]}..{phi[-1]} deg; use a grid that contains it"
        )
    i0 = int(np.searchsorted(phi, a - 1e-9))
    i1 = int(np.searchsorted(phi, b + 1e-9)) - 1
    if i0 >= phi.size or i1 <= i0:
        raise ValueError(
            f"window {start_deg}..{end_deg} deg is not on the grid {phi[0]}..{phi[-1]}"
        )
    return i0, i1


def _trapped_mass_and_temperature(
    pressure_pa: FloatArray, volume_m3: FloatArray, i_ivc: int, t_ivc_k: float, r_j_per_kgk: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The state at IVC and the single-zone mean gas temperature: trapped mass
    m = p_ivc V_ivc / (R T_ivc) per cycle and T = p V / (m R) over the whole grid [K].
    Returns ``(p_ivc_pa, trapped_mass_kg, temperature_k)``."""
    p_ivc = pressure_pa[..., i_ivc]
    mass = trapped_mass_kg(p_ivc, volume_m3[i_ivc], t_ivc_k, r_j_per_kgk)  # type: ignore[arg-type]
    mass_arr = np.asarray(mass, dtype=np.float64)
    m_b = mass_arr[..., None] if mass_arr.ndim else mass_arr
    return p_ivc, mass_arr, pressure_pa * volume_m3 / (m_b * r_j_per_kgk)


def _ratio_of_specific_heats(temperature_k: FloatArray, cfg: HeatReleaseConfig) -> FloatArray:
    """gamma = c_p / c_v (Eq. 18) on every grid point: Brunt's gamma(T) (SAE 981052) or the
    configured constant."""
    if cfg.gamma_model == "brunt":
        return ratio_of_specific_heats_brunt(temperature_k)
    return np.full_like(temperature_k, cfg.gamma)


def _closed_part_wall_heat_j_per_deg(
    pressure_pa: FloatArray,
    volume_m3: FloatArray,
    window: tuple[int, int],
    p_ivc_pa: FloatArray,
    trapped_mass: FloatArray,
    t_ivc_k: float,
    geometry: CylinderGeometry,
    speed_rpm: float,
    cfg: HeatReleaseConfig,
    motored_pressure_pa: npt.ArrayLike | None,
) -> FloatArray:
    """The wall heat rate over [IVC, EVO] (:func:`wall_heat_rate_j_per_deg`), zero outside: the
    trapped-mass model means nothing when the valves are open. Woschni's motored reference is
    the given motored pressure or the polytropic p_ivc (V_ivc / V)^n (``motored_polytropic_n``)."""
    i0, i1 = window
    p_ivc_b = p_ivc_pa[..., None] if np.ndim(p_ivc_pa) else p_ivc_pa
    m_b = trapped_mass[..., None] if trapped_mass.ndim else trapped_mass
    w = slice(i0, i1 + 1)
    if motored_pressure_pa is None:
        p_mot = p_ivc_b * (volume_m3[w][0] / volume_m3[w]) ** cfg.motored_polytropic_n
    else:
        p_mot = np.asarray(motored_pressure_pa, dtype=np.float64)[..., w]
    wall = np.zeros_like(pressure_pa)
    # (a reading at or below zero, a sensor artefact, is clamped to 1 Pa in the correlation)
    p_w = np.maximum(pressure_pa[..., w], 1.0)
    wall[..., w] = wall_heat_rate_j_per_deg(
        p_w,
        p_w * volume_m3[w] / (m_b * cfg.gas_constant_j_per_kgk),
        volume_m3[w],
        geometry,
        speed_rpm,
        cfg,
        motored_pressure_pa=p_mot,
        reference_pressure_pa=p_ivc_pa,
        reference_volume_m3=float(volume_m3[i0]),
        reference_temperature_k=t_ivc_k,
    )
    return wall


def _peak_in_window_j_per_deg(hrr_j_per_deg: FloatArray, i0: int, i1: int) -> FloatArray:
    """The largest heat release rate of each cycle over the grid points i0..i1 [J/deg]."""
    window = np.zeros(hrr_j_per_deg.shape[-1], dtype=bool)
    window[i0 : i1 + 1] = True
    return np.asarray(np.max(np.where(window, hrr_j_per_deg, -np.inf), axis=-1))


def heat_release(
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    geometry: CylinderGeometry,
    *,
    speed_rpm: float,
    intake_temperature_k: float = 303.15,
    config: HeatReleaseConfig | None = None,
    motored_pressure_pa: npt.ArrayLike | None = None,
) -> HeatReleaseResult:
    """Apparent net (Eq. 17) and gross heat release of one cycle ``(n,)`` or many ``(cycles, n)``.

    Steps: zero-phase filter of the pressure (config); dp/dphi by central differences; V and the
    analytic dV/dphi of the slider crank; gamma constant or Brunt gamma(T) with T = p V/(m R),
    m = p_ivc V_ivc / (R T_ivc); Eq. 17 for the net rate; the wall heat rate (config) added for
    the gross rate; cumulative values by the trapezoid rule from IVC to EVO.

    ``motored_pressure_pa`` (Pa, on the same grid) is the motored reference of Woschni's
    combustion term; without it the polytropic p_ivc (V_ivc/V)^n (``motored_polytropic_n``) is used.
    """
    cfg = config or HeatReleaseConfig()
    phi = np.asarray(crank_deg, dtype=np.float64)
    p_raw = np.asarray(pressure_pa, dtype=np.float64)
    if p_raw.shape[-1] != phi.size:
        raise ValueError(f"pressure has {p_raw.shape[-1]} points per cycle, the grid {phi.size}")
    p = zero_phase_filter(phi, p_raw, cfg)
    v = cylinder_volume_m3(geometry, phi)
    dv = cylinder_volume_derivative_m3_per_deg(geometry, phi)
    i0, i1 = window_indices(phi, cfg.ivc_deg, cfg.evo_deg)
    t_ivc = cfg.ivc_temperature_k if cfg.ivc_temperature_k is not None else intake_temperature_k
    p_ivc, mass_arr, temperature = _trapped_mass_and_temperature(
        p, v, i0, t_ivc, cfg.gas_constant_j_per_kgk
    )
    gamma = _ratio_of_specific_heats(temperature, cfg)

    def _net(pp: FloatArray) -> FloatArray:  # Eq. 17 with these gas properties
        return apparent_net_hrr_j_per_deg(pp, pressure_derivative_per_deg(phi, pp), v, dv, gamma)

    net = _net(p)
    wall = _closed_part_wall_heat_j_per_deg(
        p, v, (i0, i1), p_ivc, mass_arr, t_ivc, geometry, speed_rpm, cfg, motored_pressure_pa
    )
    gross = net + wall
    net_unf = net if cfg.filter_kind == "none" else _net(p_raw)  # same gamma, unfiltered p
    return HeatReleaseResult(
        crank_deg=phi,
        pressure_pa=p,
        net_hrr_j_per_deg=net,
        gross_hrr_j_per_deg=gross,
        wall_heat_j_per_deg=wall,
        cumulative_net_hr_j=cumulative_heat_release_j(phi, net, cfg.ivc_deg, cfg.evo_deg),
        cumulative_gross_hr_j=cumulative_heat_release_j(phi, gross, cfg.ivc_deg, cfg.evo_deg),
        gamma=gamma,
        temperature_k=temperature,
        trapped_mass_kg=mass_arr,
        peak_net_hrr_j_per_deg=_peak_in_window_j_per_deg(net, i0, i1),
        peak_net_hrr_unfiltered_j_per_deg=_peak_in_window_j_per_deg(net_unf, i0, i1),
        config=cfg,
    )


# ------------------------------------------------------------------------------------------------
# The fuel burn: gas properties from the charge composition (docs/method.md §6, "Gas properties")
# ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FuelBurnResult:
    """Heat release of the fuel burn (:func:`fuel_burn_heat_release`), arrays along the last
    axis on the analysis grid; ``hrr``, ``wall`` zero and ``cumulative``, ``burned_fraction``,
    ``temperature_k`` NaN outside [IVC, EVO]. ``soc_index`` is the grid index of the cumulative
    minimum searched from ``soc_search_start_deg`` (the baseline of the burned fraction and of
    the burn angles; the reported SOC is the rate threshold's,
    :func:`pipelines.combustion.metrics.soc_from_rate_threshold_deg`)."""

    crank_deg: FloatArray
    hrr_j_per_deg: FloatArray
    cumulative_j: FloatArray
    burned_fraction: FloatArray
    temperature_k: FloatArray
    wall_heat_j_per_deg: FloatArray
    soc_index: npt.NDArray[np.intp]


def soc_and_peak_indices(
    cumulative_j: FloatArray, search_start: int
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """(SOC, first maximum) indices of each row of a cumulative heat release over the closed
    window (no NaN): the first maximum, and the first minimum at or before it searched from
    ``search_start`` on (from the window's start when the maximum precedes ``search_start``)."""
    q = np.atleast_2d(cumulative_j)
    imax = np.argmax(q, axis=-1)
    idx = np.arange(q.shape[-1])
    lo = np.where(imax >= search_start, search_start, 0)
    sel = (idx[None, :] >= lo[:, None]) & (idx[None, :] <= imax[:, None])
    imin = np.argmin(np.where(sel, q, np.inf), axis=-1)
    return imin, imax


def fuel_burn_rate_j_per_deg(
    pressure_pa: FloatArray,
    dpdphi_pa_per_deg: FloatArray,
    volume_m3: FloatArray,
    dvdphi_m3_per_deg: FloatArray,
    mass_gas_constant_j_per_k: FloatArray,
    burned_fraction: FloatArray,
    dxdphi_per_deg: FloatArray,
    wall_heat_j_per_deg: FloatArray,
    charge: ChargeProperties,
) -> tuple[FloatArray, FloatArray]:
    """First law of the closed single zone with the charge's caloric data, the rate of the
    fuel's heat release [J/deg] and the temperature [K]:

        dQ_f = m c_v dT + m (u_b - u_u) dx + p dV + dQ_w,
        m R T = p V,  R = (1 - x) R_u + x R_b,  c_v, u per kg mixed alike,

    and with m dT = (d(pV) - m T (R_b - R_u) dx) / R:

        dQ_f = c_v/R (V dp + p dV) + p dV + m dx [u_b(T) - u_u(T) - c_v/R T (R_b - R_u)] + dQ_w

    (Heywood §9.2.2 and Eq. 9.25 with a composition-dependent u; Gatowski et al., SAE 840359),
    u the sensible energies of :mod:`pipelines.core.gas_properties` (unburned = air plus
    residual gas, burned = the fuel's products at the measurement's lambda), x the burned
    fraction of the fuel. ``mass_gas_constant_j_per_k`` is m R_u of each cycle (p V / T at IVC);
    all arrays (cycles, n) or broadcastable.
    """
    coef, r_u, r_b = charge.kernel_arrays()
    d_r = r_b - r_u
    mass = mass_gas_constant_j_per_k / r_u
    x = burned_fraction
    r = r_u + x * d_r
    t = pressure_pa * volume_m3 / (mass * r)
    cv_u = cp_from_coefficients(coef[0], t) - r_u
    cv_b = cp_from_coefficients(coef[1], t) - r_b
    cv = cv_u + x * (cv_b - cv_u)
    du = sensible_u_from_coefficients(coef[1], r_b, t) - sensible_u_from_coefficients(
        coef[0], r_u, t
    )
    k = cv / r
    pdv = pressure_pa * dvdphi_m3_per_deg
    q = (
        k * (volume_m3 * dpdphi_pa_per_deg + pdv)
        + pdv
        + mass * dxdphi_per_deg * (du - k * t * d_r)
        + wall_heat_j_per_deg
    )
    return q, t


def fuel_burn_heat_release(
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    geometry: CylinderGeometry,
    *,
    speed_rpm: float,
    charge: ChargeProperties | None = None,
    intake_temperature_k: float = 303.15,
    config: HeatReleaseConfig | None = None,
    motored_pressure_pa: npt.ArrayLike | None = None,
) -> FuelBurnResult:
    """Heat release of the fuel burn of one cycle ``(n,)`` or many ``(cycles, n)``: the first
    law of :func:`fuel_burn_rate_j_per_deg` over [IVC, EVO] with the wall heat of
    ``config.fuel_burn_wall_heat`` (evaluated at T = p V / (m R_u) as in
    :func:`heat_release`), iterated on the burned fraction: pass 0 takes x = 0 (the unburned
    charge), each further pass (``burn_iterations``) x = (Q - Q_soc)/(Q_max - Q_soc) of the pass
    before, 0 before SOC, 1 after the maximum, dx/dphi by central differences.

    ``charge`` default: :data:`pipelines.core.gas_properties.DEFAULT_LAMBDA` with diesel
    (:data:`pipelines.core.fuels.DIESEL`) and the default residual fraction. The trapped mass
    is p_ivc V_ivc / (R_u T_ivc), T_ivc = ``config.ivc_temperature_k`` or the intake temperature.
    """
    cfg = config or HeatReleaseConfig()
    chg = charge or default_charge()
    phi = np.asarray(crank_deg, dtype=np.float64)
    p_raw = np.asarray(pressure_pa, dtype=np.float64)
    if p_raw.shape[-1] != phi.size:
        raise ValueError(f"pressure has {p_raw.shape[-1]} points per cycle, the grid {phi.size}")
    p = np.atleast_2d(zero_phase_filter(phi, p_raw, cfg))
    h = grid_step_deg(phi)
    dp = pressure_derivative_per_deg(phi, p)
    v = cylinder_volume_m3(geometry, phi)
    dv = cylinder_volume_derivative_m3_per_deg(geometry, phi)
    i0, i1 = window_indices(phi, cfg.ivc_deg, cfg.evo_deg)
    t_ivc = cfg.ivc_temperature_k if cfg.ivc_temperature_k is not None else intake_temperature_k
    r_u = chg.unburned.gas_constant_j_per_kgk
    wcfg = replace(cfg, wall_heat=cfg.fuel_burn_wall_heat, gas_constant_j_per_kgk=r_u)
    p_ivc, mass_arr, _ = _trapped_mass_and_temperature(p, v, i0, t_ivc, r_u)
    wall = _closed_part_wall_heat_j_per_deg(
        p, v, (i0, i1), p_ivc, mass_arr, t_ivc, geometry, speed_rpm, wcfg, motored_pressure_pa
    )
    w = slice(i0, i1 + 1)
    mr = (mass_arr * r_u)[:, None]
    s0 = int(np.searchsorted(phi[w], wrap_to_grid_deg(cfg.soc_search_start_deg, phi) - 1e-9))
    x = np.zeros_like(p[:, w])
    dx = np.zeros_like(x)
    idx = np.arange(x.shape[-1])
    for it in range(cfg.burn_iterations + 1):
        q, t = fuel_burn_rate_j_per_deg(p[:, w], dp[:, w], v[w], dv[w], mr, x, dx, wall[:, w], chg)
        cum = np.concatenate(
            [np.zeros((q.shape[0], 1)), np.cumsum(0.5 * h * (q[:, 1:] + q[:, :-1]), axis=-1)],
            axis=-1,
        )
        isoc, imax = soc_and_peak_indices(cum, s0)
        if it == cfg.burn_iterations:
            break
        rows = np.arange(q.shape[0])
        q0, q1 = cum[rows, isoc][:, None], cum[rows, imax][:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.clip((cum - q0) / (q1 - q0), 0.0, 1.0)
        x = np.where(idx[None, :] < isoc[:, None], 0.0, x)
        x = np.where(idx[None, :] > imax[:, None], 1.0, x)
        x = np.nan_to_num(x)
        dx = np.gradient(x, h, axis=-1)
    shape = p_raw.shape
    rate = np.zeros(p.shape)
    rate[:, w] = q
    cumulative = np.full(p.shape, np.nan)
    cumulative[:, w] = cum
    frac = np.full(p.shape, np.nan)
    frac[:, w] = x
    temp = np.full(p.shape, np.nan)
    temp[:, w] = t
    return FuelBurnResult(
        crank_deg=phi,
        hrr_j_per_deg=rate.reshape(shape),
        cumulative_j=cumulative.reshape(shape),
        burned_fraction=frac.reshape(shape),
        temperature_k=temp.reshape(shape),
        wall_heat_j_per_deg=wall.reshape(shape),
        soc_index=np.asarray(i0 + isoc, dtype=np.intp).reshape(shape[:-1]),
    )


def default_charge() -> ChargeProperties:
    """The charge when the measurement gives none: diesel at
    :data:`pipelines.core.gas_properties.DEFAULT_LAMBDA`, default residual fraction."""
    from pipelines.core.fuels import DIESEL

    return charge_properties(DEFAULT_LAMBDA, DIESEL.h_to_c, DIESEL.o_to_c)
