"""Combustion noise from the cylinder pressure (docs/method.md §6, "Noise"): the maximum pressure
rise rate per millisecond, a combustion-noise level in dB and the ringing intensity.

- Pressure rise rate: (dp/dt)max = (dp/dphi)max x 6 N / 1000 [bar/ms], N in rpm (6 N crank
  degrees per second), from the metrics' ``dpdphi_max_bar_per_deg`` (filtered pressure).
- Combustion-noise level, the filter chain of the AVL combustion-noise meter as compared by
  Shahlari, Hocking and Ghandhi, "A Comparison of Engine Combustion Noise Calculation Methods",
  SAE 2013-01-1659: the cylinder pressure of each cycle (unfiltered, the 720 deg cycle as one
  period in time at the mean speed, dt = h / (6 N)) is Fourier transformed; the cylinder
  pressure level of each harmonic k is CPL_k = 20 log10(p_rms,k / 20 uPa) with p_rms,k =
  sqrt(2) |X_k| / n (one-sided; the mean, k = 0, is left out); the structure attenuation SA(f)
  and the A-weighting A(f) are added; the level is the energy sum
  CNL = 10 log10 sum_k 10^((CPL_k + SA(f_k) + A(f_k)) / 10) over ``band_hz``. The A-weighting
  is the analytic one of IEC 61672-1:2013 (Eq. E.6, A(1 kHz) = 0 dB). The structure attenuation
  of a real meter is the meter's own table (AVL's is not published as numbers): the default
  :data:`pipelines.core.structure_attenuation.DEFAULT_STRUCTURE_ATTENUATION` is an *assumed* curve of the published shape (a
  high-pass: strong attenuation of the low harmonics of the pressure, least near 1-3 kHz);
  pass ``attenuation=None`` for the pure A-weighted cylinder pressure level, or your meter's
  table, to compare with it. The measurement's level is the energy mean over the cycles,
  10 log10 mean(10^(CNL/10)). With the default table the demo reads 88-116 dB fired (median
  105) and 87-98 dB motored, some 20 dB above what a combustion-noise meter reads on a
  light-duty diesel at part load (80-90 dB(A)): the assumed attenuation is too weak over
  0.2-2 kHz, and no meter's table is published as numbers to calibrate it against. The level
  is therefore a *relative* one: ``combustion_noise_rel_db`` (the same number as
  ``combustion_noise_db``, kept under its old name) compares measurements of one analysis
  (fuels, OPs, campaigns with the same table), not with a meter's reading.
- Ringing intensity (Eng, "Characterization of pressure waves in HCCI combustion", SAE
  2002-01-2859): RI = (beta (dp/dt)max)^2 / (2 gamma pmax) sqrt(gamma R Tmax) [MW/m^2] with
  beta = 0.05 ms, gamma = 1.35, R = 287.05 J/(kg K) and Tmax the peak mean gas temperature of
  the ideal-gas law, Tmax = T_ivc max(p V) / (p_ivc V_ivc) over the closed part (trapped mass
  from the state at IVC, T_ivc the analysis's: the trapped charge's from the air flow, else the
  intake temperature, as ``pipelines.combustion.heat_release`` takes it).
  5 MW/m^2 is the usual knock limit (Dec and Yang, SAE 2010-01-1086).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3
from pipelines.core.structure_attenuation import DEFAULT_STRUCTURE_ATTENUATION
from pipelines.core.units import PA_PER_BAR

FloatArray = npt.NDArray[np.float64]

REFERENCE_PRESSURE_PA = 20e-6
"""Reference sound pressure for dB, 20 uPa (IEC 61672-1)."""
RINGING_BETA_S = 0.05e-3
"""Eng's (SAE 2002-01-2859) scaling time of the pressure-rise rate, 0.05 ms."""
RINGING_GAMMA = 1.35
RINGING_GAS_CONSTANT_J_PER_KGK = 287.05
DEFAULT_BAND_HZ: tuple[float, float] = (20.0, 20_000.0)
"""Band of the noise level: the audible range."""


def pressure_rise_rate_bar_per_ms(
    dpdphi_bar_per_deg: npt.ArrayLike, speed_rpm: float
) -> FloatArray:
    """(dp/dt) = (dp/dphi) x 6 N / 1000 [bar/ms] (6 N deg/s at N rpm)."""
    return np.asarray(dpdphi_bar_per_deg, dtype=np.float64) * 6.0 * speed_rpm / 1e3


def a_weighting_db(frequency_hz: npt.ArrayLike) -> FloatArray:
    """A-weighting of IEC 61672-1:2013 (Annex E, Eq. E.6): 20 log10 R_A(f) + 2.00 dB with
    R_A = f4^2 f^4 / ((f^2 + f1^2) sqrt((f^2 + f2^2)(f^2 + f3^2)) (f^2 + f4^2)), f1 20.598997,
    f2 107.65265, f3 737.86223, f4 12194.217 Hz."""
    f2 = np.asarray(frequency_hz, dtype=np.float64) ** 2
    f1, fb, fc, f4 = 20.598997, 107.65265, 737.86223, 12194.217
    with np.errstate(divide="ignore"):
        ra = (f4**2 * f2**2) / ((f2 + f1**2) * np.sqrt((f2 + fb**2) * (f2 + fc**2)) * (f2 + f4**2))
        return 20.0 * np.log10(ra) + 2.00


def structure_attenuation_db(
    frequency_hz: npt.ArrayLike,
    table: tuple[tuple[float, ...], tuple[float, ...]] = DEFAULT_STRUCTURE_ATTENUATION,
) -> FloatArray:
    """Attenuation [dB] at ``frequency_hz``, linear in log10(f) between the table's points and
    held constant beyond its ends."""
    f = np.maximum(np.asarray(frequency_hz, dtype=np.float64), 1e-9)
    ft, at = (np.asarray(x, dtype=np.float64) for x in table)
    return np.interp(np.log10(f), np.log10(ft), at)


def pressure_spectrum_levels_db(
    crank_deg: npt.ArrayLike, pressure_pa: npt.ArrayLike, speed_rpm: float
) -> tuple[FloatArray, FloatArray]:
    """(frequencies Hz, CPL_k dB re 20 uPa) of each cycle's harmonics k >= 1: the 720 deg cycle on
    its uniform grid as one period in time at ``speed_rpm`` (f_k = k N / 120)."""
    phi = np.asarray(crank_deg, dtype=np.float64)
    p = np.atleast_2d(np.asarray(pressure_pa, dtype=np.float64))
    n = phi.size
    h = float(phi[1] - phi[0])
    dt = h / (6.0 * speed_rpm)
    x = np.fft.rfft(p, axis=-1)[..., 1:]
    f = np.asarray(np.fft.rfftfreq(n, dt)[1:], dtype=np.float64)
    amp_rms = np.sqrt(2.0) * np.abs(x) / n
    if n % 2 == 0:  # the Nyquist bin is real and one-sided already
        amp_rms[..., -1] /= np.sqrt(2.0)
    with np.errstate(divide="ignore"):
        levels = np.asarray(20.0 * np.log10(amp_rms / REFERENCE_PRESSURE_PA), dtype=np.float64)
    return f, levels


def combustion_noise_db(
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    speed_rpm: float,
    *,
    attenuation: tuple[tuple[float, ...], tuple[float, ...]] | None = DEFAULT_STRUCTURE_ATTENUATION,
    a_weighting: bool = True,
    band_hz: tuple[float, float] = DEFAULT_BAND_HZ,
) -> FloatArray:
    """Combustion-noise level [dB] of each cycle (module docstring): the energy sum of the
    cylinder pressure levels with structure attenuation and A-weighting added, over ``band_hz``.
    ``pressure_pa``: ``(n,)`` or ``(cycles, n)``."""
    f, cpl = pressure_spectrum_levels_db(crank_deg, pressure_pa, speed_rpm)
    w = np.zeros_like(f)
    if attenuation is not None:
        w = w + structure_attenuation_db(f, attenuation)
    if a_weighting:
        w = w + a_weighting_db(f)
    sel = (f >= band_hz[0]) & (f <= band_hz[1])
    energy = np.sum(10.0 ** ((cpl[..., sel] + w[sel]) / 10.0), axis=-1)
    with np.errstate(divide="ignore"):
        out = 10.0 * np.log10(energy)
    return out.reshape(np.shape(pressure_pa)[:-1])


def energy_mean_db(levels_db: npt.ArrayLike) -> float:
    """10 log10 mean(10^(L/10)): the level of the mean acoustic energy of the cycles."""
    x = np.asarray(levels_db, dtype=np.float64)
    return float(10.0 * np.log10(np.mean(10.0 ** (x / 10.0))))


def peak_temperature_k(
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    geometry: CylinderGeometry,
    *,
    ivc_temperature_k: float,
    ivc_deg: float = -140.0,
    evo_deg: float = 130.0,
) -> FloatArray:
    """Peak mean gas temperature over [IVC, EVO] by the ideal-gas law with the trapped mass of the
    IVC state: Tmax = T_ivc max(p V) / (p_ivc V_ivc)."""
    phi = np.asarray(crank_deg, dtype=np.float64)
    p = np.atleast_2d(np.asarray(pressure_pa, dtype=np.float64))
    v = cylinder_volume_m3(geometry, phi)
    sel = (phi >= ivc_deg) & (phi <= evo_deg)
    i_ivc = int(np.argmin(np.abs(phi - ivc_deg)))
    pv = p[:, sel] * v[sel]
    out = ivc_temperature_k * pv.max(axis=-1) / (p[:, i_ivc] * v[i_ivc])
    return out.reshape(np.shape(pressure_pa)[:-1])


def ringing_intensity_mw_per_m2(
    dpdt_max_bar_per_ms: npt.ArrayLike,
    pmax_bar: npt.ArrayLike,
    tmax_k: npt.ArrayLike,
    *,
    gamma: float = RINGING_GAMMA,
    gas_constant_j_per_kgk: float = RINGING_GAS_CONSTANT_J_PER_KGK,
    beta_s: float = RINGING_BETA_S,
) -> FloatArray:
    """Eng's ringing intensity RI = (beta (dp/dt)max)^2 / (2 gamma pmax) sqrt(gamma R Tmax)
    [MW/m^2] (SAE 2002-01-2859), pressures in Pa and dp/dt in Pa/s inside."""
    dpdt = np.asarray(dpdt_max_bar_per_ms, dtype=np.float64) * PA_PER_BAR * 1e3
    pmax = np.asarray(pmax_bar, dtype=np.float64) * PA_PER_BAR
    t = np.asarray(tmax_k, dtype=np.float64)
    return (
        (beta_s * dpdt) ** 2
        / (2.0 * gamma * pmax)
        * np.sqrt(gamma * gas_constant_j_per_kgk * t)
        / 1e6
    )
