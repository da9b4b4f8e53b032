"""The synthetic bench's signals in time: the crank motion, the cylinder pressure sampled at the
crank angle of each sample, and the shaft encoder's A and Z channels with their edges.

:func:`synthesize_capture` samples cycles of the forward model (``pipelines.synthetic.
engine_model``) at the OP's sampling frequency, with crank-speed ripple, cycle-to-cycle
variation, encoder edges with jitter, an index pulse at a known angle, sensor noise and offset.

Model choices (assumed = chosen to be plausible for a light-duty DI diesel and its bench):
- Cycle-to-cycle variation: per-cycle heat N(1, 1.2 % + 2 % x SR) and start jitter 0.3 deg.
- Crank speed: omega = omega_0 [1 - A cos(2 (psi - delta))] + slow governor wander, A 0.5-2 %
  (larger at low speed), minimum delta = 8 deg after each firing TDC (4 cylinders: 2 per rev).
- Encoder: A square wave, 360 pulses/rev, rising a quarter period after the index angle; Z high
  for half a period once per revolution (its rising edge is the index angle); tanh edges with a
  10-90 % rise time of 0.8 sample intervals (so edges are resolvable to a fraction of a sample),
  0.2 us edge jitter, 0.01 V noise.
- Pressure sensor: sensor offset U(-1.2, -0.4) bar, white noise 0.03 bar, a 16-bit +-10 V ADC
  (NI USB-6212) at 20 bar/V; written in bar (or V). With ``sensor_errors``
  (``pipelines.synthetic.sensors``; the campaign draws them per measurement) also a gain error,
  the thermal-shock drift during combustion and the charge amplifier's drift.

Angles: the capture's crank angle theta is referenced to firing TDC of the indicated cylinder
(theta = 720 k); the index pulse is at theta = -index_to_tdc_deg (mod 360).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np
import numpy.typing as npt

from pipelines.core.geometry import CylinderGeometry
from pipelines.core.units import PA_PER_BAR
from pipelines.synthetic import engine_model as cm
from pipelines.synthetic.cylinder import (
    BenchFullCycle,
    simulate_bench_full_cycle,
    wall_temperatures,
)
from pipelines.synthetic.engine_model import CRANK_STEP_DEG
from pipelines.synthetic.operating_point import OperatingPointSolution
from pipelines.synthetic.sensors import IDEAL_SENSOR, SensorErrors, thermal_shock_bar
from pipelines.synthetic.thermo import air_tables

FloatArray = npt.NDArray[np.float64]

ADC_RANGE_V = 10.0
ADC_BITS = 16
"""NI USB-6212: 16-bit, +-10 V range (NI data sheet)."""
ENCODER_JITTER_S = 0.2e-6
"""Standard deviation of the encoder edge times (assumed)."""


# ------------------------------------------------------------------------------------------
# Crank motion
# ------------------------------------------------------------------------------------------
def crank_ripple_amplitude(speed_rpm: float, torque_nm: float, *, fired: bool = True) -> float:
    """Relative crank-speed ripple at firing frequency (assumed): fired 1.5 % (1315/N)^1.5
    (0.8 + 0.4 T/145), clipped to 0.5-2 %; motored (compression torque and the second-order
    inertia torque, which does not fade with speed) 1.0 % (1315/N), clipped to 0.6-2 %."""
    if fired:
        a = 0.015 * (1315.0 / speed_rpm) ** 1.5 * (0.8 + 0.4 * max(torque_nm, 0.0) / 145.0)
        return float(np.clip(a, 0.005, 0.02))
    return float(np.clip(0.010 * 1315.0 / speed_rpm, 0.006, 0.02))


@dataclass(frozen=True)
class CrankMotion:
    """theta(t) = psi - (A/2)(180/pi) sin(2 (psi - delta)) - W [cos(2 pi f t + phi_w) - cos(phi_w)],
    psi = theta_0 + 6 N t (deg), W = 6 N B / (2 pi f): the integral of
    omega = 6 N [1 - A cos(2 (psi - delta)) + B sin(2 pi f t + phi_w)] deg/s (A ripple at firing
    frequency of a four-cylinder engine, B slow governor wander at f)."""

    speed_rpm: float
    start_deg: float
    ripple_amplitude: float
    ripple_min_deg: float
    wander_amplitude: float
    wander_frequency_hz: float
    wander_phase_rad: float

    def angle_deg(self, time_s: npt.ArrayLike) -> FloatArray:
        t = np.asarray(time_s, dtype=np.float64)
        w = 6.0 * self.speed_rpm
        psi = self.start_deg + w * t
        ripple = (
            0.5
            * self.ripple_amplitude
            * np.rad2deg(np.sin(2.0 * np.deg2rad(psi - self.ripple_min_deg)))
        )
        wf = 2.0 * np.pi * self.wander_frequency_hz
        wander = (w * self.wander_amplitude / wf) * (
            np.cos(wf * t + self.wander_phase_rad) - np.cos(self.wander_phase_rad)
        )
        return psi - ripple - wander

    def speed_deg_per_s(self, time_s: npt.ArrayLike) -> FloatArray:
        t = np.asarray(time_s, dtype=np.float64)
        w = 6.0 * self.speed_rpm
        psi = self.start_deg + w * t
        wf = 2.0 * np.pi * self.wander_frequency_hz
        return w * (
            1.0
            - self.ripple_amplitude * np.cos(2.0 * np.deg2rad(psi - self.ripple_min_deg))
            + self.wander_amplitude * np.sin(wf * t + self.wander_phase_rad)
        )

    def time_of_angle_s(
        self,
        angle_deg: npt.ArrayLike,
        *,
        guess: tuple[FloatArray, FloatArray] | None = None,
        iterations: int = 5,
    ) -> FloatArray:
        """Invert theta(t) by Newton's method (theta is monotonic). ``guess`` = (theta, t) at
        sample times for a linear-interpolation first guess (then 2 iterations reach 1e-15 s)."""
        target = np.asarray(angle_deg, dtype=np.float64)
        if guess is not None:
            theta_s, t_s = guess
            slope = 6.0 * self.speed_rpm
            t = np.interp(target, theta_s, t_s)
            t = t + np.where(target < theta_s[0], (target - theta_s[0]) / slope, 0.0)
            t = t + np.where(target > theta_s[-1], (target - theta_s[-1]) / slope, 0.0)
        else:
            t = (target - self.start_deg) / (6.0 * self.speed_rpm)
        for _ in range(iterations):
            t = t - (self.angle_deg(t) - target) / self.speed_deg_per_s(t)
        return t


def crank_motion_from_truth(entry: dict[str, Any]) -> CrankMotion:
    """The true crank motion of a measurement from its ``truth.toml`` table (for tests)."""
    return CrankMotion(
        speed_rpm=float(entry["speed_mean_rpm"]),
        start_deg=float(entry["motion_start_deg"]),
        ripple_amplitude=float(entry["ripple_amplitude"]),
        ripple_min_deg=float(entry["ripple_min_deg_after_tdc"]),
        wander_amplitude=float(entry["wander_amplitude"]),
        wander_frequency_hz=float(entry["wander_frequency_hz"]),
        wander_phase_rad=float(entry["wander_phase_rad"]),
    )


# ------------------------------------------------------------------------------------------
# The capture in time
# ------------------------------------------------------------------------------------------
@dataclass
class Capture:
    """A time-domain capture and what it was made from (noiseless cycles, truth numbers)."""

    time_s: FloatArray
    pressure: FloatArray  # sensor unit
    encoder_a_v: npt.NDArray[np.float32]
    encoder_z_v: npt.NDArray[np.float32]
    sample_interval_s: float
    cycle_pressure_pa: FloatArray  # (n_cycles_total, 7200) noiseless, cycle k spans theta 720k
    first_cycle: int  # the cycle number of row 0 (theta = 720 first_cycle is its firing TDC)
    complete_rows: npt.NDArray[np.intp]  # rows fully inside the capture
    motion: CrankMotion
    truth: dict[str, Any]
    injection_a: npt.NDArray[np.float32] | None = None
    """The optional injector current at every sample [A] (written as the ``injection`` channel)."""
    injection_ca_a: FloatArray | None = None
    """The same on the crank-angle grid of each complete cycle (``injection_ca.csv``)."""
    cylinder_pressure: dict[int, FloatArray] = field(default_factory=dict)
    """Every cylinder (optional): cylinder -> channel ``pressure_<k>`` in the sensor unit
    (:func:`pipelines.synthetic.cylinders.add_cylinders`); empty by default."""
    theta_deg: FloatArray | None = None
    """The true crank angle at every sample, ``motion.angle_deg(time_s)`` (kept from the sample
    clock, so that the injection channel and the cylinders do not compute it again); None: not
    kept (:meth:`crank_angle_deg` computes it)."""

    def crank_angle_deg(self) -> FloatArray:
        """The true crank angle at every sample [deg] (:attr:`theta_deg`, else computed)."""
        if self.theta_deg is not None:
            return self.theta_deg
        return self.motion.angle_deg(self.time_s)


@numba.njit(cache=True)
def _edge_level_kernel(
    n: int, dt: float, edge_times: FloatArray, rising: npt.NDArray[np.bool_], tau: float
) -> FloatArray:  # pragma: no cover - jitted
    """0..1 level of a square wave with tanh edges: one merge walk over samples and edges."""
    out = np.empty(n)
    m = edge_times.size
    j = 0
    for i in range(n):
        t = i * dt
        while j < m and edge_times[j] <= t:
            j += 1
        # nearest edge: j - 1 (before) or j (after)
        if j == 0:
            k = 0
        elif j == m:
            k = m - 1
        elif t - edge_times[j - 1] <= edge_times[j] - t:
            k = j - 1
        else:
            k = j
        x = (t - edge_times[k]) / tau
        s = 1.0 if rising[k] else -1.0
        if x > 6.0:
            out[i] = 0.5 + 0.5 * s
        elif x < -6.0:
            out[i] = 0.5 - 0.5 * s
        else:
            out[i] = 0.5 + 0.5 * s * np.tanh(x)
    return out


@numba.njit(cache=True)
def _sample_cycles_kernel(
    theta_deg: FloatArray, p_flat: FloatArray, n_grid: int, first: int, step_deg: float
) -> FloatArray:  # pragma: no cover - jitted
    """Pressure at each sample's crank angle: linear interpolation in the concatenated cycles
    (cycle k spans theta in [720 k - 360, 720 k + 360) on a grid of ``n_grid`` points)."""
    out = np.empty(theta_deg.size)
    for i in range(theta_deg.size):
        c = math.floor((theta_deg[i] + 360.0) / 720.0)
        x = (theta_deg[i] - 720.0 * c + 360.0) / step_deg
        j = min(int(x), n_grid - 1)
        f = x - j
        k = (c - first) * n_grid + j
        out[i] = p_flat[k] * (1.0 - f) + p_flat[k + 1] * f
    return out


def _edge_voltages(
    n: int,
    dt: float,
    edge_times: FloatArray,
    rising: npt.NDArray[np.bool_],
    rise_time_s: float,
    rng: np.random.Generator,
    low_v: float = 0.05,
    high_v: float = 4.95,
    noise_v: float = 0.01,
) -> npt.NDArray[np.float32]:
    """TTL voltage at samples i dt with finite, symmetric (tanh) edges at ``edge_times``: each
    sample follows its nearest edge (edges are several samples apart); 10-90 % rise time
    ``rise_time_s`` (line driver and DAQ input settling), plus input noise."""
    tau = rise_time_s / 2.1972245773362196  # 10-90 % of tanh is 2 atanh(0.8) tau
    level = _edge_level_kernel(n, dt, edge_times, rising, tau)
    v = (low_v + (high_v - low_v) * level).astype(np.float32)
    v += np.float32(noise_v) * rng.standard_normal(n, dtype=np.float32)
    return v


@dataclass(frozen=True)
class _SampleClock:
    """The sample times of a capture and the true crank angle at each."""

    time_s: FloatArray
    theta_deg: FloatArray
    sample_interval_s: float
    first_cycle: int
    """The cycle number of the first sample (cycle k spans theta in [720 k - 360, 720 k + 360))."""
    n_cycles: int
    """Cycles touched by the capture, the first and last usually cut."""


def _crank_motion(
    speed_rpm: float, torque_nm: float, *, fired: bool, rng: np.random.Generator
) -> CrankMotion:
    """The true crank motion of one capture: the set speed off by 0.1 % (1 sigma), a random
    start angle, the ripple of :func:`crank_ripple_amplitude` and a slow governor wander."""
    speed_true = speed_rpm * (1.0 + 0.001 * rng.standard_normal())
    return CrankMotion(
        speed_rpm=speed_true,
        start_deg=float(rng.uniform(0.0, 720.0)),
        ripple_amplitude=crank_ripple_amplitude(speed_rpm, torque_nm, fired=fired),
        ripple_min_deg=8.0 if fired else 0.0,
        wander_amplitude=0.0015,
        wander_frequency_hz=float(rng.uniform(0.15, 0.35)),
        wander_phase_rad=float(rng.uniform(0.0, 2.0 * np.pi)),
    )


def _sample_clock(motion: CrankMotion, n_cycles: int, sampling_frequency_hz: float) -> _SampleClock:
    """Samples of ``n_cycles`` + 2 cycles at the slowest the governor wander allows, so at least
    ``n_cycles`` + 1 complete ones."""
    dt = 1.0 / sampling_frequency_hz
    duration = (n_cycles + 2.0) * 720.0 / (6.0 * motion.speed_rpm * (1.0 - motion.wander_amplitude))
    n = math.ceil(duration / dt)
    t = np.arange(n) * dt
    theta = motion.angle_deg(t)
    first = math.floor((theta[0] + 360.0) / 720.0)
    last = math.floor((theta[-1] + 360.0) / 720.0)
    return _SampleClock(t, theta, dt, first, last - first + 1)


def _cycle_heat_release(
    solution: OperatingPointSolution | None,
    gas_exchange: cm.GasExchange,
    n_cycles: int,
    lpg_energy_share: float,
    rng: np.random.Generator,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Gross heat-release rate of every cycle on the full-cycle grid, (cycles x angles), with
    the cycle-to-cycle variation of the heat and of the start; also the per-cycle heat and
    start shift. ``solution`` None = motored (no heat)."""
    phi = cm.full_cycle_grid_deg(CRANK_STEP_DEG)
    hrr = np.zeros((n_cycles, phi.size))
    if solution is None:
        return hrr, np.zeros(n_cycles), np.zeros(n_cycles)
    sigma_q = 0.012 + 0.02 * lpg_energy_share
    q_k = solution.gross_heat_j * (1.0 + sigma_q * rng.standard_normal(n_cycles))
    dsoc = 0.3 * rng.standard_normal(n_cycles)
    # the Wiebe functions are zero before the earliest start: evaluate from there to EVO
    lo = max(solution.burn.start_deg + float(dsoc.min()) - 0.5, gas_exchange.ivc_deg)
    i0 = int(np.searchsorted(phi, lo))
    i1 = round((gas_exchange.evo_deg + 360.0) / CRANK_STEP_DEG) + 1
    hrr[:, i0:i1] = q_k[:, None] * solution.burn.unit_hrr_per_deg(phi[None, i0:i1] - dsoc[:, None])
    return hrr, q_k, dsoc


def _sensor_pressure(
    clock: _SampleClock,
    cycle_pressure_pa: FloatArray,
    rng: np.random.Generator,
    *,
    noise_bar: float,
    bar_per_volt: float,
    pressure_unit: str,
    errors: SensorErrors = IDEAL_SENSOR,
    thermal_shock_cycles_bar: FloatArray | None = None,
) -> tuple[FloatArray, float, float]:
    """The pressure channel: the cycles, read with the sensor's gain error and thermal shock
    (``thermal_shock_cycles_bar``, on the cycle grid), at each sample's crank angle (linear
    interpolation in the cycle grid), the charge amplifier's drift, a sensor offset, white noise
    and the ADC's quantisation and range. Returns the channel in ``pressure_unit``, the offset
    [bar] and the ADC step [V]."""
    n_grid = cycle_pressure_pa.shape[1]
    read_pa = (1.0 + errors.gain_error) * cycle_pressure_pa
    if thermal_shock_cycles_bar is not None:
        read_pa = read_pa + thermal_shock_cycles_bar * PA_PER_BAR
    flat = np.append(read_pa.ravel(), read_pa[-1, 0])
    p_read_pa = _sample_cycles_kernel(
        clock.theta_deg, flat, n_grid, clock.first_cycle, CRANK_STEP_DEG
    )
    offset_bar = float(rng.uniform(-1.2, -0.4))
    p_bar = p_read_pa / PA_PER_BAR + offset_bar + noise_bar * rng.standard_normal(clock.time_s.size)
    p_bar = p_bar + errors.drift_bar_per_s * clock.time_s
    lsb = 2.0 * ADC_RANGE_V / 2**ADC_BITS
    volts = np.clip(np.round(p_bar / bar_per_volt / lsb) * lsb, -ADC_RANGE_V, ADC_RANGE_V)
    pressure = volts if pressure_unit == "V" else volts * bar_per_volt
    return pressure, offset_bar, lsb


def _encoder_voltages(
    motion: CrankMotion,
    clock: _SampleClock,
    index_to_tdc_deg: float,
    pulses_per_rev: int,
    rise_time_s: float,
    rng: np.random.Generator,
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """The A and Z channels. A is a square wave of period P = 360/ppr deg with its rising edges a
    quarter period after the index angle (A rising at e = P/4 + k P, falling at 3P/4 + k P,
    e = theta - theta_z); Z is high from e = 0 to P/2 once per revolution, its rising edge is
    the index angle, so no A edge coincides with a Z edge."""
    t, theta = clock.time_s, clock.theta_deg
    n, dt = t.size, clock.sample_interval_s
    theta_z0 = -index_to_tdc_deg
    half = 180.0 / pulses_per_rev  # degrees between successive A edges
    m0 = math.floor((theta[0] - theta_z0) / half) - 1
    m1 = math.ceil((theta[-1] - theta_z0) / half) + 1
    m = np.arange(m0, m1 + 1)
    a_angles = theta_z0 + half * (m + 0.5)
    a_times = motion.time_of_angle_s(a_angles, guess=(theta, t), iterations=2)
    a_times = a_times + ENCODER_JITTER_S * rng.standard_normal(m.size)
    enc_a = _edge_voltages(n, dt, a_times, (m % 2) == 0, rise_time_s, rng)
    r0 = math.floor((theta[0] - theta_z0) / 360.0) - 1
    r1 = math.ceil((theta[-1] - theta_z0) / 360.0) + 1
    revs = np.arange(r0, r1 + 1)
    z_angles = np.ravel(np.column_stack([theta_z0 + 360.0 * revs, theta_z0 + 360.0 * revs + half]))
    z_times = motion.time_of_angle_s(z_angles) + ENCODER_JITTER_S * rng.standard_normal(
        z_angles.size
    )
    z_rising = np.tile([True, False], revs.size)
    enc_z = _edge_voltages(n, dt, z_times, z_rising, rise_time_s, rng)
    return enc_a, enc_z


def _complete_rows(clock: _SampleClock) -> npt.NDArray[np.intp]:
    """Rows of the cycles fully inside the capture: the first and last are cut, unless the
    capture starts exactly at the start of its first cycle."""
    complete = np.arange(clock.n_cycles)[1:-1]
    if clock.theta_deg[0] <= 720.0 * clock.first_cycle - 360.0 + 1e-9:
        complete = np.arange(clock.n_cycles)[:-1]
    return complete


def _capture_truth(
    motion: CrankMotion,
    clock: _SampleClock,
    complete: npt.NDArray[np.intp],
    sim: BenchFullCycle,
    heat: tuple[FloatArray, FloatArray, FloatArray],
    *,
    offset_bar: float,
    noise_bar: float,
    adc_lsb_bar: float,
    rise_time_s: float,
) -> dict[str, Any]:
    """What the capture was made from, for ``truth.toml`` (scalars) and the truth cycles
    (arrays); ``heat`` = (hrr, per-cycle heat, per-cycle start shift)."""
    hrr, q_k, dsoc = heat
    first = clock.first_cycle
    return {
        "speed_mean_rpm": motion.speed_rpm,
        "capture_start_crank_deg": float(clock.theta_deg[0]),
        "motion_start_deg": motion.start_deg,
        "first_cycle_number": first,
        "n_samples": clock.time_s.size,
        "sample_interval_s": clock.sample_interval_s,
        "n_cycles_in_capture": int(clock.n_cycles),
        "n_complete_cycles": int(complete.size),
        "first_complete_cycle_tdc_time_s": float(
            motion.time_of_angle_s(np.array([720.0 * (first + complete[0])]))[0]
        ),
        "sensor_offset_bar": offset_bar,
        "sensor_noise_bar": noise_bar,
        "adc_lsb_bar": adc_lsb_bar,
        "ripple_amplitude": motion.ripple_amplitude,
        "ripple_min_deg_after_tdc": motion.ripple_min_deg,
        "wander_amplitude": motion.wander_amplitude,
        "wander_frequency_hz": motion.wander_frequency_hz,
        "wander_phase_rad": motion.wander_phase_rad,
        "encoder_jitter_s": ENCODER_JITTER_S,
        "encoder_rise_time_s": rise_time_s,
        "cycle_heat_j": q_k,
        "cycle_soc_shift_deg": dsoc,
        "hrr_j_per_deg": hrr,
        "wall_heat_j_per_deg": sim.closed.wall_heat_j_per_deg,
        "blowby_kg_per_deg": sim.closed.blowby_kg_per_deg,
        "ivc_index": sim.ivc_index,
    }


def synthesize_capture(
    geometry: CylinderGeometry,
    solution: OperatingPointSolution | None,
    gas_exchange: cm.GasExchange,
    *,
    speed_rpm: float,
    torque_nm: float,
    sampling_frequency_hz: float,
    n_cycles: int,
    index_to_tdc_deg: float,
    pulses_per_rev: int,
    rng: np.random.Generator,
    lpg_energy_share: float = 0.0,
    bar_per_volt: float = 20.0,
    pressure_unit: str = "bar",
    noise_bar: float = 0.03,
    sensor_errors: SensorErrors = IDEAL_SENSOR,
) -> Capture:
    """Sample ``n_cycles`` + 2 cycles in time (a random start angle, so at least ``n_cycles`` + 1
    complete ones); ``solution`` None = motored. ``sensor_errors``: the gain error, thermal shock
    and drift of ``pipelines.synthetic.sensors`` (default none; they draw nothing from ``rng``).

    Steps, in the order they draw from ``rng``: the crank motion, the per-cycle heat release,
    the cycles of the forward model, the pressure channel, the encoder channels."""
    motion = _crank_motion(speed_rpm, torque_nm, fired=solution is not None, rng=rng)
    clock = _sample_clock(motion, n_cycles, sampling_frequency_hz)
    heat = _cycle_heat_release(solution, gas_exchange, clock.n_cycles, lpg_energy_share, rng)
    if solution is None:  # motored: air, the motored walls
        tables, walls, energy = air_tables(), wall_temperatures(0.0, motored=True), 1.0
    else:
        tables, walls = solution.charge.tables, solution.walls
        energy = heat[1] / solution.burn.combustion_efficiency
    sim = simulate_bench_full_cycle(
        geometry, motion.speed_rpm, gas_exchange, heat[0], tables, walls,
        charge_fuel_energy_j=energy,
    )  # fmt: skip
    p_cycles = np.atleast_2d(sim.pressure_pa)
    shock = thermal_shock_bar(heat[0], CRANK_STEP_DEG, motion.speed_rpm, sensor_errors)
    pressure, offset_bar, lsb = _sensor_pressure(
        clock, p_cycles, rng, noise_bar=noise_bar, bar_per_volt=bar_per_volt,
        pressure_unit=pressure_unit, errors=sensor_errors, thermal_shock_cycles_bar=shock,
    )  # fmt: skip
    rise = 0.8 * clock.sample_interval_s
    enc_a, enc_z = _encoder_voltages(motion, clock, index_to_tdc_deg, pulses_per_rev, rise, rng)
    complete = _complete_rows(clock)
    truth = _capture_truth(
        motion, clock, complete, sim, heat, offset_bar=offset_bar, noise_bar=noise_bar,
        adc_lsb_bar=lsb * bar_per_volt, rise_time_s=rise,
    )  # fmt: skip
    truth |= sensor_errors.truth()
    truth["thermal_shock_peak_bar"] = float(shock[complete].min(axis=1).mean())
    truth["thermal_shock_bar"] = shock
    return Capture(
        time_s=clock.time_s,
        pressure=pressure,
        encoder_a_v=enc_a,
        encoder_z_v=enc_z,
        sample_interval_s=clock.sample_interval_s,
        cycle_pressure_pa=p_cycles,
        first_cycle=clock.first_cycle,
        complete_rows=complete,
        motion=motion,
        truth=truth,
        theta_deg=clock.theta_deg,
    )


# ------------------------------------------------------------------------------------------
# The injector current (optional injection channel of the contract)
# ------------------------------------------------------------------------------------------
INJECTOR_PEAK_A = 18.0
INJECTOR_HOLD_A = 10.0
INJECTOR_RISE_S = 0.08e-3
INJECTOR_PEAK_PHASE_S = 0.25e-3
INJECTOR_FALL_S = 0.05e-3
INJECTOR_NOISE_A = 0.05
"""Peak-and-hold current of a solenoid injector (assumed, of the usual shape: a linear rise to
18 A in 0.08 ms, peak until 0.25 ms after the start of energising, 0.02 ms down to a 10 A hold,
0.05 ms back to zero at the end; 0.05 A clamp noise)."""


def injector_current_a(time_since_start_s: npt.ArrayLike, energising_s: float) -> FloatArray:
    """The peak-and-hold current [A] at ``time_since_start_s`` after the start of energising,
    0 before and after the pulse (piecewise linear)."""
    t = np.asarray(time_since_start_s, dtype=np.float64)
    tr, tp, tf = INJECTOR_RISE_S, INJECTOR_PEAK_PHASE_S, INJECTOR_FALL_S
    e = max(energising_s, tr)
    if e <= tp:
        knots, values = [0.0, tr, e, e + tf], [0.0, INJECTOR_PEAK_A, INJECTOR_PEAK_A, 0.0]
    else:
        knots = [0.0, tr, tp, tp + 0.02e-3, e, e + tf]
        values = [0.0, INJECTOR_PEAK_A, INJECTOR_PEAK_A, INJECTOR_HOLD_A, INJECTOR_HOLD_A, 0.0]
    return np.interp(t, knots, values, left=0.0, right=0.0)


def injector_current_crossings_s(energising_s: float, fraction: float) -> tuple[float, float]:
    """Times after the start of energising where the current rises through and falls back
    through ``fraction`` of its peak (the threshold method's SOI and EOI), from the knots."""
    level = fraction * INJECTOR_PEAK_A
    e = max(energising_s, INJECTOR_RISE_S)
    top = INJECTOR_PEAK_A if e <= INJECTOR_PEAK_PHASE_S else INJECTOR_HOLD_A
    return fraction * INJECTOR_RISE_S, e + INJECTOR_FALL_S * (1.0 - level / top)


def injection_signal(
    motion: CrankMotion,
    time_s: FloatArray,
    theta_deg: FloatArray,
    *,
    pulses: list[tuple[float, float]] | None,
    rng: np.random.Generator,
) -> FloatArray:
    """The injector current at every sample: per cycle one pulse per (start of energising
    [deg of the cycle], energising time [s]) of ``pulses`` (angle-based, as an ECU commands
    them), plus clamp noise; ``pulses`` None = no injection (motored: noise only)."""
    noise = INJECTOR_NOISE_A * rng.standard_normal(time_s.size)
    if not pulses:
        return noise
    k = np.floor((theta_deg + 360.0) / 720.0)
    ks = np.arange(k.min() - 1, k.max() + 2)
    idx = (k - ks[0]).astype(np.intp)
    out = noise
    for command_deg, energising_s in pulses:
        t0 = motion.time_of_angle_s(720.0 * ks + command_deg, guess=(theta_deg, time_s))
        out = out + injector_current_a(time_s - t0[idx], energising_s)
    return out


def injection_on_cycle_grid(
    motion: CrankMotion,
    cycle_numbers: npt.ArrayLike,
    grid_deg: FloatArray,
    *,
    pulses: list[tuple[float, float]],
) -> FloatArray:
    """The noiseless current on the crank-angle grid of each cycle (cycle k spans 720 k + grid)."""
    ks = np.asarray(cycle_numbers, dtype=np.float64)
    t = motion.time_of_angle_s(720.0 * ks[:, None] + grid_deg[None, :])
    out = np.zeros_like(t)
    for command_deg, energising_s in pulses:
        t0 = motion.time_of_angle_s(720.0 * ks + command_deg)
        out += injector_current_a(t - t0[:, None], energising_s)
    return out
