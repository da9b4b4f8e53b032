"""Start of injection, injection duration and ignition delay from an injector-current or
needle-lift channel on the crank-angle grid (docs/method.md §6, "Injection").

Definitions (angles in deg from firing TDC of the indicated cylinder):

- The channel of each cycle has a *baseline* (its median over the cycle: the injector is closed
  for most of it) and a *peak* (its maximum inside the search window, by default the closed part
  -180..180 deg). A cycle whose swing peak - baseline is below ``min_swing`` has no injection
  (NaN).
- Threshold level = baseline + ``threshold_fraction`` (default 0.10) x swing. An injection pulse
  is a run of grid points above the level; runs closer than ``merge_gap_deg`` are one pulse (the
  dip between the peak and the hold phase of a solenoid current, noise at the threshold) and runs
  shorter than ``min_pulse_deg`` are dropped. This is the threshold method of indicating systems
  (AVL IndiCom "injection signal" and Kistler KiBox "start of injection" both set SOI where the
  needle-lift or current signal crosses a level set as a fraction of its swing; Heywood,
  *Internal Combustion Engine Fundamentals*, §10.5: ignition delay measured from the start of
  injection, by needle lift, to the start of combustion).
- ``soi_deg``: where the first pulse rises through the level (linear interpolation between the
  two grid points); ``eoi_deg``: where that pulse falls back through it;
  ``injection_duration_deg`` = EOI - SOI; ``injection_duration_ms`` = duration / (6 N) x 1000
  (N in rpm); ``n_injections``: the number of pulses in the window (pilot + main count 2).
- Several pulses (pilot + main, or a post injection after them): every pulse is found; the
  *main* pulse is the longest (at one rail pressure the one that injects the most fuel; a pilot
  is short), the first of equal ones. ``soi_main_deg`` and ``injection_duration_main_deg`` are
  its start and duration (the first pulse's with a single injection).
- ``ignition_delay_deg`` = SOC - SOI, the first pulse against the first combustion event
  (``soc_deg`` of :mod:`pipelines.combustion.metrics`: the pilot's or the low-temperature heat
  release), ``ignition_delay_ms`` likewise in ms; ``ignition_delay_main_deg`` = SOC_main - SOI_main,
  the main pulse against the main combustion (``soc_main_deg``).

A current signal gives the electrical (commanded) start; the needle lift the hydraulic start,
later by the injector's opening delay (0.1-0.3 ms for common-rail solenoid injectors). The
definition is the same; which one a measurement used is its campaign's ``[injection] signal``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pipelines.bench.injection_channel import median_of_finite

FloatArray = npt.NDArray[np.float64]

INJECTION_COLUMNS: tuple[str, ...] = (
    "soi_deg",
    "eoi_deg",
    "injection_duration_deg",
    "injection_duration_ms",
    "n_injections",
    "soi_main_deg",
    "injection_duration_main_deg",
)
"""Per-cycle injection columns of :func:`injection_timing` (and ``ignition_delay_*`` beside)."""


@dataclass(frozen=True)
class InjectionConfig:
    """Settings of the threshold method (see the module docstring)."""

    threshold_fraction: float = 0.10
    window_deg: tuple[float, float] = (-180.0, 180.0)
    merge_gap_deg: float = 0.5
    min_pulse_deg: float = 0.2
    min_swing: float = 0.5
    """Smallest swing that counts as an injection, in the channel's unit (0.5 A for a current;
    the needle-lift default of :data:`MIN_SWING` is 0.01 mm)."""

    def __post_init__(self) -> None:
        if not 0.0 < self.threshold_fraction < 1.0:
            raise ValueError("threshold_fraction must lie in (0, 1)")
        if not self.window_deg[0] < self.window_deg[1]:
            raise ValueError("window_deg must be increasing")


MIN_SWING: dict[str, float] = {"current": 0.5, "needle_lift": 0.01}
"""Smallest swing of an injection per signal kind: 0.5 A (solenoid injectors peak at 10-25 A),
0.01 mm (needles lift 0.1-0.3 mm)."""


def _crossing(phi: FloatArray, x: FloatArray, i: int, level: float) -> float:
    """Angle where x crosses ``level`` between grid points i - 1 and i (linear)."""
    x0, x1 = x[i - 1], x[i]
    t = (level - x0) / (x1 - x0) if x1 != x0 else 0.0
    return float(phi[i - 1] + t * (phi[i] - phi[i - 1]))


def _pulses(
    phi: FloatArray, x: FloatArray, level: float, cfg: InjectionConfig
) -> list[tuple[float, float]]:
    """(start, end) angles of the pulses of one cycle above ``level`` in the window."""
    above = x > level
    n = x.size
    edges = np.flatnonzero(np.diff(above.astype(np.int8)))
    runs: list[tuple[float, float]] = []
    start: float | None = float(phi[0]) if above[0] else None
    for e in edges:
        i = int(e) + 1  # first point after the change
        if above[i]:
            start = _crossing(phi, x, i, level)
        elif start is not None:
            runs.append((start, _crossing(phi, x, i, level)))
            start = None
    if start is not None:
        runs.append((start, float(phi[n - 1])))
    merged: list[tuple[float, float]] = []
    for s, e in runs:
        if merged and s - merged[-1][1] < cfg.merge_gap_deg:
            merged[-1] = (merged[-1][0], e)
        else:
            merged.append((s, e))
    lo, hi = cfg.window_deg
    return [(s, e) for s, e in merged if e - s >= cfg.min_pulse_deg and lo <= s <= hi]


def injection_timing(
    crank_deg: npt.ArrayLike,
    signal: npt.ArrayLike,
    *,
    speed_rpm: float,
    config: InjectionConfig | None = None,
) -> dict[str, FloatArray]:
    """Per cycle: :data:`INJECTION_COLUMNS` of the threshold method (module docstring).

    ``signal``: ``(m,)`` or ``(cycles, m)`` on the uniform grid ``crank_deg``. Cycles without an
    injection (swing below ``min_swing``, no pulse in the window) get NaN and ``n_injections`` 0.
    """
    cfg = config or InjectionConfig()
    phi = np.asarray(crank_deg, dtype=np.float64)
    x_in = np.asarray(signal, dtype=np.float64)
    x2 = np.atleast_2d(x_in)
    if x2.shape[-1] != phi.size:
        raise ValueError(f"signal has {x2.shape[-1]} points per cycle, the grid {phi.size}")
    lo, hi = cfg.window_deg
    win = (phi >= lo) & (phi <= hi)
    out = {k: np.full(x2.shape[0], np.nan) for k in INJECTION_COLUMNS}
    out["n_injections"][:] = 0.0
    with_nan = np.asarray(np.isnan(x2).any(axis=1), dtype=bool)
    for c, x in enumerate(x2):
        # the cycle's median (as np.median, in a fifth of its time)
        base = float(np.median(x)) if with_nan[c] else median_of_finite(x)
        swing = float(x[win].max()) - base
        if not swing >= cfg.min_swing:
            continue
        pulses = _pulses(phi, x, base + cfg.threshold_fraction * swing, cfg)
        if not pulses:
            continue
        s, e = pulses[0]
        out["soi_deg"][c] = s
        out["eoi_deg"][c] = e
        out["injection_duration_deg"][c] = e - s
        out["n_injections"][c] = float(len(pulses))
        durations = np.array([b - a for a, b in pulses])
        main = int(np.argmax(durations))
        out["soi_main_deg"][c] = pulses[main][0]
        out["injection_duration_main_deg"][c] = durations[main]
    out["injection_duration_ms"] = out["injection_duration_deg"] / (6.0 * speed_rpm) * 1e3
    shape = x_in.shape[:-1]
    return {k: v.reshape(shape) for k, v in out.items()}


def ignition_delay(
    soi_deg: npt.ArrayLike,
    soc_deg: npt.ArrayLike,
    *,
    speed_rpm: float,
    soi_main_deg: npt.ArrayLike | None = None,
    soc_main_deg: npt.ArrayLike | None = None,
) -> dict[str, FloatArray]:
    """Ignition delay = SOC - SOI (Heywood §10.5), in deg and in ms (deg / (6 N) x 1000); with
    the main pulse's start and the main combustion's, ``ignition_delay_main_deg`` =
    SOC_main - SOI_main too."""
    d = np.asarray(soc_deg, dtype=np.float64) - np.asarray(soi_deg, dtype=np.float64)
    out = {"ignition_delay_deg": d, "ignition_delay_ms": d / (6.0 * speed_rpm) * 1e3}
    if soi_main_deg is not None and soc_main_deg is not None:
        out["ignition_delay_main_deg"] = np.asarray(soc_main_deg, dtype=np.float64) - np.asarray(
            soi_main_deg, dtype=np.float64
        )
    return out
