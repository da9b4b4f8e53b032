"""Reciprocating-engine geometry: the slider-crank cylinder volume and its derivative.

Heywood, *Internal Combustion Engine Fundamentals* (2nd ed., 2018), Eq. 2.5-2.6; docs/method.md §6.
Crank angle ``crank_deg`` is measured from firing TDC of the indicated cylinder (0 = TDC of the
compression stroke, -180 = intake BDC, +180 = expansion BDC, 360 = gas-exchange TDC).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class CylinderGeometry:
    """One cylinder of a four-stroke engine, SI units.

    ``conrod_m`` is the connecting-rod length between centres; the paper does not publish it for the
    AJM (144 mm is the value commonly quoted for the VW EA188 family; keep it an input).
    """

    bore_m: float
    stroke_m: float
    conrod_m: float
    compression_ratio: float

    def __post_init__(self) -> None:
        if not (self.bore_m > 0 and self.stroke_m > 0):
            raise ValueError("bore and stroke must be positive")
        if not self.conrod_m > self.stroke_m / 2:
            raise ValueError("con-rod length must exceed the crank radius (stroke/2)")
        if not self.compression_ratio > 1:
            raise ValueError("compression ratio must exceed 1")

    @classmethod
    def from_mm(
        cls, bore_mm: float, stroke_mm: float, conrod_mm: float, compression_ratio: float
    ) -> CylinderGeometry:
        return cls(bore_mm / 1e3, stroke_mm / 1e3, conrod_mm / 1e3, compression_ratio)

    @property
    def crank_radius_m(self) -> float:
        return self.stroke_m / 2.0

    @property
    def piston_area_m2(self) -> float:
        return np.pi * self.bore_m**2 / 4.0

    @property
    def displacement_m3(self) -> float:
        """Swept volume of one cylinder, V_d = pi B^2 S / 4."""
        return self.piston_area_m2 * self.stroke_m

    @property
    def clearance_volume_m3(self) -> float:
        """V_c = V_d / (r_c - 1)."""
        return self.displacement_m3 / (self.compression_ratio - 1.0)


def cylinder_volume_m3(geometry: CylinderGeometry, crank_deg: npt.ArrayLike) -> FloatArray:
    """Instantaneous cylinder volume, slider-crank (Heywood Eq. 2.5; docs/method.md §6).

    V = V_c + (pi B^2 / 4) [l + a - a cos(phi) - sqrt(l^2 - a^2 sin^2(phi))], a = S/2.
    """
    phi = np.deg2rad(np.asarray(crank_deg, dtype=np.float64))
    a, rod = geometry.crank_radius_m, geometry.conrod_m
    s = rod + a - a * np.cos(phi) - np.sqrt(rod * rod - (a * np.sin(phi)) ** 2)
    return geometry.clearance_volume_m3 + geometry.piston_area_m2 * s


def cylinder_volume_derivative_m3_per_deg(
    geometry: CylinderGeometry, crank_deg: npt.ArrayLike
) -> FloatArray:
    """Analytic dV/dphi of the slider-crank volume, per crank-angle degree.

    dV/dphi = (pi B^2/4) a sin(phi) [1 + a cos(phi) / sqrt(l^2 - a^2 sin^2(phi))] * (pi/180).
    """
    phi = np.deg2rad(np.asarray(crank_deg, dtype=np.float64))
    a, rod = geometry.crank_radius_m, geometry.conrod_m
    root = np.sqrt(rod * rod - (a * np.sin(phi)) ** 2)
    dv_drad = geometry.piston_area_m2 * a * np.sin(phi) * (1.0 + a * np.cos(phi) / root)
    return dv_drad * (np.pi / 180.0)
