"""Sensor diagnostics from the pressure cycles (docs/method.md §6, "Sensor diagnostics"): the
polytropic exponents of compression and expansion per cycle, flagged when outside a stated band.

p V^n = const on a closed part without combustion, so n = -d ln p / d ln V: the least-squares
slope of ln p on ln V over a window (Heywood, *Internal Combustion Engine Fundamentals*, §9.2:
compression and expansion follow polytropes of n about 1.3; Randolph, SAE 900170, and Brunt and
Emtage, SAE 960187: the polytropic index of compression is the standard check of pegging and of
the sensor, since an offset or a gain error bends the log p - log V line). A drifting sensor
(charge-amplifier drift: an offset growing in time) bends both windows; a thermally shocked one
(the diaphragm heated by the flame reads low during expansion) raises the expansion exponent.

Windows (stated): compression -90..-30 deg (after IVC has settled, before any pilot injection of
the synthetic or the paper's engine burns), expansion 60..110 deg (combustion over, before EVO).
Band (stated, from the references above): compression 1.25-1.40 (the same range as the
``implausible-motored-peak`` gate of ``pipelines.bench.plausibility``, Heywood), expansion
1.20-1.40 (burned gas has a lower gamma; wall heat loss raises n only slightly on expansion).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3

FloatArray = npt.NDArray[np.float64]

COMPRESSION_WINDOW_DEG: tuple[float, float] = (-90.0, -30.0)
EXPANSION_WINDOW_DEG: tuple[float, float] = (60.0, 110.0)
COMPRESSION_BAND: tuple[float, float] = (1.25, 1.40)
EXPANSION_BAND: tuple[float, float] = (1.20, 1.40)


def polytropic_exponent(
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    geometry: CylinderGeometry,
    window_deg: tuple[float, float],
) -> FloatArray:
    """n = -slope of the least-squares line of ln p on ln V over ``window_deg`` (per cycle; NaN
    where a pressure in the window is not positive)."""
    phi = np.asarray(crank_deg, dtype=np.float64)
    p = np.atleast_2d(np.asarray(pressure_pa, dtype=np.float64))
    sel = (phi >= window_deg[0]) & (phi <= window_deg[1])
    x = np.log(cylinder_volume_m3(geometry, phi[sel]))
    xc = x - x.mean()
    with np.errstate(invalid="ignore", divide="ignore"):
        y = np.log(np.where(p[:, sel] > 0.0, p[:, sel], np.nan))
    slope = ((y - y.mean(axis=-1, keepdims=True)) * xc).sum(axis=-1) / (xc**2).sum()
    return (-slope).reshape(np.shape(pressure_pa)[:-1])


def polytropic_diagnostics(
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    geometry: CylinderGeometry,
    *,
    compression_window_deg: tuple[float, float] = COMPRESSION_WINDOW_DEG,
    expansion_window_deg: tuple[float, float] = EXPANSION_WINDOW_DEG,
    compression_band: tuple[float, float] = COMPRESSION_BAND,
    expansion_band: tuple[float, float] = EXPANSION_BAND,
) -> dict[str, npt.NDArray]:
    """Per cycle: ``n_compression``, ``n_expansion`` and ``polytropic_out_of_band`` (either
    exponent outside its band, or not finite)."""
    nc = polytropic_exponent(crank_deg, pressure_pa, geometry, compression_window_deg)
    ne = polytropic_exponent(crank_deg, pressure_pa, geometry, expansion_window_deg)
    ok_c = (nc >= compression_band[0]) & (nc <= compression_band[1])
    ok_e = (ne >= expansion_band[0]) & (ne <= expansion_band[1])
    return {"n_compression": nc, "n_expansion": ne, "polytropic_out_of_band": ~(ok_c & ok_e)}
