"""Known-answer bench signals for the reader and crank-angle tests (not the synthetic bench: a
minimal kinematic generator whose every answer is set by hand).

A capture is generated from an explicit crank angle psi(t) (deg, firing TDC of the indicated
cylinder at psi = 0 mod 720) with a speed ripple at firing frequency (two per revolution, 4-cylinder
four-stroke): phi(t) = Omega t + (eps/2) sin(2 Omega t + ph), so d(phi)/dt = Omega (1 + eps cos(..)).
The encoder A channel is a TTL square wave with linear ramps (so the threshold crossing of two
samples on the ramp is exact), the index pulse Z rises exactly ``index_to_tdc_deg`` before firing
TDC, and the pressure is a closed-form cycle (polytropic compression/expansion from the manifold
pressure, a Gaussian combustion bump when fired) plus a sensor offset and white noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import polars as pl

from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)
POLYTROPIC_N = 1.35


def cycle_pressure_bar(
    theta_deg: np.ndarray,
    *,
    manifold_bar: float = 1.12,
    fired: bool = True,
    bump_bar: float = 40.0,
    peak_shift_deg: float = 0.0,
    geometry: CylinderGeometry = AJM,
) -> np.ndarray:
    """Absolute pressure of the model cycle at cycle angle theta in [-360, 360).

    Closed part |theta| <= 180: p_man (V_bdc / V)^n; open part: p_man. ``peak_shift_deg`` moves
    the whole closed part earlier (a motored peak ``peak_shift_deg`` before TDC: a loss angle).
    Fired: + bump_bar exp(-((theta - 8)/12)^2).
    """
    th = np.asarray(theta_deg, dtype=np.float64) + peak_shift_deg
    th = (th + 360.0) % 720.0 - 360.0
    v_bdc = float(cylinder_volume_m3(geometry, -180.0))
    closed = np.abs(th) <= 180.0
    p = np.full(th.shape, manifold_bar)
    p[closed] = manifold_bar * (v_bdc / cylinder_volume_m3(geometry, th[closed])) ** POLYTROPIC_N
    if fired:
        p = p + bump_bar * np.exp(-(((th - 8.0) / 12.0) ** 2))
    return p


@dataclass
class KnownCapture:
    pressure: np.ndarray
    encoder_a: np.ndarray
    encoder_z: np.ndarray
    sample_interval_s: float
    start_offset_s: float
    index_to_tdc_deg: float
    offset_bar: float
    noise_bar: float
    manifold_bar: float
    speed_rpm: float
    psi_deg: np.ndarray = field(repr=False)
    """True crank angle of every sample (firing TDC at 0 mod 720)."""
    cycle_of_pulse: dict[int, int] = field(default_factory=dict)


def known_capture(
    *,
    speed_rpm: float = 1690.0,
    fs_hz: float = 92_000.0,
    n_cycles: float = 24.0,
    index_to_tdc_deg: float = 87.3,
    ppr: int = 360,
    ripple: float = 0.02,
    ripple_phase_rad: float | None = None,
    offset_bar: float = -3.2,
    noise_bar: float = 0.02,
    manifold_bar: float = 1.12,
    fired: bool = True,
    peak_shift_deg: float = 0.0,
    start_deg: float = -500.0,
    a_phase_pulses: float = 0.3,
    ramp_pulses: float = 0.25,
    drop_pulses: tuple[int, ...] = (),
    extra_pulses: tuple[int, ...] = (),
    seed: int = 7,
) -> KnownCapture:
    """A capture of ``n_cycles`` cycles starting at crank angle ``start_deg`` (see module doc).

    ``drop_pulses`` / ``extra_pulses``: global A pulse numbers to remove / to double (a narrow
    spurious pulse in the low half). Pulse m starts at psi = m * dpp + (a_phase - index_to_tdc).
    """
    rng = np.random.default_rng(seed)
    omega = 2 * math.pi * speed_rpm / 60.0
    duration = n_cycles * 720.0 / (6.0 * speed_rpm)
    n = int(duration * fs_hz)
    t = np.arange(n) / fs_hz
    # None: slowest at every TDC (psi = 0 mod 180), as a 4-cylinder crank runs
    ph = math.pi + 2 * math.radians(start_deg) if ripple_phase_rad is None else ripple_phase_rad
    phi = omega * t + 0.5 * ripple * np.sin(2 * omega * t + ph)
    psi = start_deg + np.rad2deg(phi)
    dpp = 360.0 / ppr
    rel = psi + index_to_tdc_deg  # 0 mod 360 at the index pulse
    # encoder A: pulse number and phase within the pulse
    u = rel / dpp - a_phase_pulses
    pn = np.floor(u).astype(np.int64)
    x = u - pn

    def ttl(inside: np.ndarray) -> np.ndarray:
        return 5.0 * np.clip(0.5 + inside / ramp_pulses, 0.0, 1.0)

    # signed distance (in pulses) into the high half [0, 0.5), negative in the low half
    d = np.where(x < 0.5, np.minimum(x, 0.5 - x), -np.minimum(x - 0.5, 1.0 - x))
    enc_a = ttl(d)
    for m in drop_pulses:
        enc_a[pn == m] = 0.0
    for m in extra_pulses:
        sel = pn == m
        xs = x[sel]
        spur = np.minimum(xs - 0.65, 0.85 - xs)  # a spurious pulse in [0.65, 0.85)
        enc_a[sel] = np.maximum(enc_a[sel], ttl(spur))
    # encoder Z: high for the first half pulse after the index angle
    zr = (rel % 360.0) / dpp
    zr = np.where(zr > ppr / 2, zr - ppr, zr)
    enc_z = ttl(np.minimum(zr, 0.5 - zr))
    theta = (psi + 360.0) % 720.0 - 360.0
    p_true = cycle_pressure_bar(
        theta, manifold_bar=manifold_bar, fired=fired, peak_shift_deg=peak_shift_deg
    )
    pressure = p_true + offset_bar + noise_bar * rng.standard_normal(n)
    return KnownCapture(
        pressure=pressure,
        encoder_a=enc_a,
        encoder_z=enc_z,
        sample_interval_s=1.0 / fs_hz,
        start_offset_s=0.0,
        index_to_tdc_deg=index_to_tdc_deg,
        offset_bar=offset_bar,
        noise_bar=noise_bar,
        manifold_bar=manifold_bar,
        speed_rpm=speed_rpm,
        psi_deg=psi,
    )


def expected_complete_cycles(cap: KnownCapture, a_phase: float = 0.3, ppr: int = 360) -> int:
    """Firing cycles [TDC - 360, TDC + 360) lying between the first and the last A edge."""
    dpp = 360.0 / ppr
    u0 = (cap.psi_deg[0] + cap.index_to_tdc_deg) / dpp - a_phase
    u1 = (cap.psi_deg[-1] + cap.index_to_tdc_deg) / dpp - a_phase
    first = (math.ceil(u0) + a_phase) * dpp - cap.index_to_tdc_deg
    last = (math.floor(u1) + a_phase) * dpp - cap.index_to_tdc_deg
    k = np.arange(math.floor(first / 720.0) - 1, math.ceil(last / 720.0) + 2)
    return int(np.count_nonzero((720.0 * k - 360.0 >= first) & (720.0 * k + 360.0 <= last)))


def pulse_cycle_start_deg(cap: KnownCapture, pulse: int, ppr: int = 360, a_phase: float = 0.3):
    """True crank angle (psi) of the rising edge of A pulse ``pulse``."""
    return pulse * 360.0 / ppr + (a_phase * 360.0 / ppr) - cap.index_to_tdc_deg


def pulse_for_psi(cap: KnownCapture, psi_deg: float, ppr: int = 360, a_phase: float = 0.3) -> int:
    """The global A pulse number whose rising edge is at or just before ``psi_deg``."""
    return math.floor((psi_deg + cap.index_to_tdc_deg) / (360.0 / ppr) - a_phase)


# ----------------------------------------------------------------------------- writers

CAMPAIGN_TOML = """\
[engine]
name = "VW AJM 1.9 TDI"
cylinders = 4
bore_mm = 79.5
stroke_mm = 95.5
conrod_mm = 144.0
conrod_source = "assumed (EA188 family)"
compression_ratio = 18.0
indicated_cylinder = 1

[encoder]
pulses_per_rev = {ppr}
{index_line}
{loss_line}

[pressure_sensor]
unit = "{unit}"
bar_per_volt = {bar_per_volt}

[fuels.DF100]
diesel_energy_share = 1.0
[fuels.DF80]
diesel_energy_share = 0.8
gas = "LPG"
gas_composition = {{ propane = 0.4, butane = 0.6 }}
"""

MEASUREMENT_TOML = """\
op = "{op}"
fuel = "{fuel}"
mode = "{mode}"
speed_rpm = {speed_rpm}
torque_nm = {torque_nm}
intake_manifold_pressure_bar = {manifold_bar}
intake_air_temperature_c = 30.0
ambient_pressure_bar = 1.013
recorded_at = 2021-07-13T10:15:00
"""


def write_campaign(
    campaign_dir: Path,
    *,
    index_to_tdc_deg: float | None = 87.3,
    loss_angle_deg: float | None = None,
    ppr: int = 360,
    unit: str = "bar",
    bar_per_volt: float = 1.0,
) -> Path:
    campaign_dir.mkdir(parents=True, exist_ok=True)
    text = CAMPAIGN_TOML.format(
        ppr=ppr,
        index_line="" if index_to_tdc_deg is None else f"index_to_tdc_deg = {index_to_tdc_deg}",
        loss_line="" if loss_angle_deg is None else f"loss_angle_deg = {loss_angle_deg}",
        unit=unit,
        bar_per_volt=bar_per_volt,
    )
    (campaign_dir / "campaign.toml").write_text(text)
    return campaign_dir


def write_measurement_toml(
    mdir: Path,
    *,
    op: str = "p5",
    fuel: str = "DF80",
    mode: str = "fired",
    speed_rpm: float = 1690.0,
    torque_nm: float | None = None,
    manifold_bar: float = 1.12,
) -> Path:
    """``torque_nm`` defaults to 71 N m fired and 0 motored (a motored engine delivers none)."""
    if torque_nm is None:
        torque_nm = 71.0 if mode == "fired" else 0.0
    mdir.mkdir(parents=True, exist_ok=True)
    (mdir / "measurement.toml").write_text(
        MEASUREMENT_TOML.format(
            op=op,
            fuel=fuel,
            mode=mode,
            speed_rpm=speed_rpm,
            torque_nm=torque_nm,
            manifold_bar=manifold_bar,
        )
    )
    return mdir


def write_logs(mdir: Path, n: int = 60) -> None:
    t = np.arange(n, dtype=np.float64)
    pl.DataFrame(
        {
            "time_s": t,
            "nox_ppm": 400.0 + t * 0.1,
            "co_ppm": 150.0 + 0 * t,
            "co2_pct": 5.0 + 0 * t,
            "o2_pct": 13.0 + 0 * t,
        }
    ).write_csv(mdir / "emissions.csv")
    pl.DataFrame({"time_s": t, "diesel_g": 1000.0 - 0.5 * t, "gas_g": 500.0 - 0.1 * t}).write_csv(
        mdir / "fuel_scales.csv"
    )


def write_tdms(path: Path, cap: KnownCapture, *, dtype: type = np.float64) -> Path:
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    props = {
        "wf_increment": cap.sample_interval_s,
        "wf_start_offset": cap.start_offset_s,
        "wf_samples": cap.pressure.size,
    }
    with TdmsWriter(path) as w:
        w.write_segment(
            [
                GroupObject("capture"),
                ChannelObject("capture", "pressure", cap.pressure.astype(dtype), props),
                ChannelObject("capture", "encoder_a", cap.encoder_a.astype(dtype), props),
                ChannelObject("capture", "encoder_z", cap.encoder_z.astype(dtype), props),
            ]
        )
    return path


def _frame(cap: KnownCapture) -> pl.DataFrame:
    t = cap.start_offset_s + np.arange(cap.pressure.size) * cap.sample_interval_s
    return pl.DataFrame(
        {
            "time_s": t,
            "pressure": cap.pressure,
            "encoder_a": cap.encoder_a,
            "encoder_z": cap.encoder_z,
        }
    )


def write_csv(path: Path, cap: KnownCapture) -> Path:
    _frame(cap).write_csv(path)
    return path


def write_parquet(path: Path, cap: KnownCapture) -> Path:
    _frame(cap).write_parquet(path)
    return path


def write_ca_csv(path: Path, crank_deg: np.ndarray, cycles_bar: np.ndarray, sep: str = ",") -> Path:
    header = sep.join(["crank_deg", *(f"cycle_{i + 1}" for i in range(cycles_bar.shape[0]))])
    body = np.column_stack([crank_deg, cycles_bar.T])
    np.savetxt(path, body, delimiter=sep, header=header, comments="", fmt="%.10g")
    return path


def constant_speed_sample_angle_deg(encoder_z: np.ndarray) -> np.ndarray:
    """The shortcut the method forbids: angle from the index pulses alone, assuming constant speed
    within each revolution (NaN outside the first..last index pulse)."""
    from pipelines.bench.encoder import encoder_edge_positions

    z = encoder_edge_positions(encoder_z, 2.5)
    s = np.arange(encoder_z.size, dtype=np.float64)
    return np.interp(s, z, 360.0 * np.arange(z.size), left=np.nan, right=np.nan)
