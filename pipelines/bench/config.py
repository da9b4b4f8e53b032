"""The settings of the crank-angle conversion (docs/method.md §5), shared by the encoder decoding,
the cycle resampling and pegging, and the two top-level paths of :mod:`pipelines.bench.crank_angle`
(a module of its own so that none of them imports another for it)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class CrankAngleConfig:
    """Settings of the crank-angle conversion (defaults documented per field)."""

    resolution_deg: float = 0.1
    """Step of the uniform output grid [-360, 360); must divide 720."""
    min_cycles: int = 150
    """Fewest complete, unflagged cycles a capture must give (the paper records 150)."""
    max_deg_per_sample: float | None = None
    """Coarsest crank-angle spacing of the samples at the fastest revolution; None -> 1.25 x
    ``resolution_deg`` (Table 4's rates give 0.11 deg at 0.1 deg resolution)."""
    min_samples_per_pulse: float = 4.0
    """Fewest samples per encoder A period (2 per half period: Nyquist for the TTL square wave)."""
    encoder_threshold_v: float | None = None
    """Edge threshold; None -> midway between the channel's minimum and maximum."""
    encoder_hysteresis_fraction: float = 0.2
    """Schmitt-trigger half-band as a fraction of the channel's swing (0.2: 30 % / 70 %)."""
    pulse_interval_tolerance: float = 0.4
    """An A interval outside (1 -/+ tol) x its revolution's mean locates a missing/extra pulse."""
    firing_window_deg: float = 30.0
    """Half-width around each candidate TDC where pressure tells compression from exchange."""
    pegging: str = "manifold"
    """"manifold" (intake manifold pressure near intake BDC) or "polytropic" (two-point)."""
    drift_compensation: str = "linear"
    """"linear": the pegging offsets' trend along the capture (the sensor zero's drift) is taken
    out within each cycle as a ramp through the pegging angle; "none": each cycle's offset alone
    (its level), as before (``pipelines.bench.cycles.peg_drift_bar_per_cycle``)."""
    peg_window_deg: tuple[float, float] = (-185.0, -175.0)
    """Window (cycle angles) whose mean pressure is set to the intake manifold pressure."""
    polytropic_exponent: float = 1.37
    """n of the two-point method (compression, docs/method.md §5)."""
    polytropic_points_deg: tuple[float, float] = (-100.0, -60.0)
    """The two compression angles of the two-point method (after IVC, before injection)."""
    polytropic_half_width_deg: float = 2.0
    """Pressure at each point = mean over +- this half-width (noise)."""
    peak_fit_half_width_deg: float = 2.0
    """Half-width of the least-squares parabola fitted to the motored peak."""
    wall_temperature_k: float = 400.0
    """Wall temperature of the heat-loss shape of the loss-angle estimate of a motored cycle
    (``pipelines.bench.loss_angle``; assumed: a warm engine motored without combustion has
    its walls a little above the coolant, ~363 K; the scale is fitted, so 400 K or 450 K moves
    the forward models' estimate by 0.01-0.02 deg)."""
    max_cycles: int | None = None
    """Keep at most this many valid cycles (the first ones); None -> all."""

    def __post_init__(self) -> None:
        n = round(720.0 / self.resolution_deg)
        if not (self.resolution_deg > 0 and abs(n * self.resolution_deg - 720.0) < 1e-9):
            raise ValueError("resolution_deg must be positive and divide 720")
        if self.pegging not in ("manifold", "polytropic"):
            raise ValueError("pegging must be 'manifold' or 'polytropic'")
        if self.drift_compensation not in ("linear", "none"):
            raise ValueError("drift_compensation must be 'linear' or 'none'")
        if self.min_cycles < 1:
            raise ValueError("min_cycles must be >= 1")

    @property
    def grid_deg(self) -> FloatArray:
        """The output grid: [-360, 360) in steps of ``resolution_deg``."""
        n = round(720.0 / self.resolution_deg)
        return -360.0 + self.resolution_deg * np.arange(n, dtype=np.float64)

    @property
    def deg_per_sample_limit(self) -> float:
        return (
            self.max_deg_per_sample
            if self.max_deg_per_sample is not None
            else 1.25 * self.resolution_deg
        )
