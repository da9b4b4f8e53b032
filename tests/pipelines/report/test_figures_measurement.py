"""The per-measurement figure of the UI's partition page: an SVG of pressure and NHRR against
crank angle, with the p-V diagram beside it. Checked against curves of known shape: each peak
drawn where the curve peaks, the axes' round ticks labelled at the pixel their value maps to, and
a polytrope p V^n = const drawn as a straight line of slope -n on the log-log p-V axes."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3
from pipelines.report.figures_measurement import (
    HEIGHT_PX,
    LEFT_PANEL,
    MAX_POINTS,
    NHRR_COLOR,
    PRESSURE_COLOR,
    RIGHT_PANEL,
    WIDTH_PX,
    log_ticks,
    measurement_thumbnail_svg,
    nice_ticks,
)

SVG = "{http://www.w3.org/2000/svg}"
CRANK = np.linspace(-360.0, 360.0, 7201)


def _curves(svg: str) -> dict[str, np.ndarray]:
    root = ET.fromstring(svg)
    out = {}
    for line in root.iter(f"{SVG}polyline"):
        pts = np.array([[float(v) for v in p.split(",")] for p in line.get("points", "").split()])
        out[line.get("stroke", "")] = pts
    return out


def _texts(svg: str) -> list[tuple[str, float, float]]:
    """Every text of the figure: (text, x, y)."""
    return [
        (t.text, float(t.get("x")), float(t.get("y")))
        for t in ET.fromstring(svg).iter(f"{SVG}text")
        if t.text
    ]


def test_peaks_sit_where_the_curves_peak_and_ticks_where_their_values_are() -> None:
    pressure = 1.0 + 60.0 * np.exp(-(((CRANK - 8.0) / 25.0) ** 2))  # peak 61 bar at 8 deg
    hrr = 40.0 * np.exp(-(((CRANK - 20.0) / 8.0) ** 2))  # peak 40 J/deg at 20 deg
    svg = measurement_thumbnail_svg(CRANK, pressure, hrr, title="c/p5_DF70")
    root = ET.fromstring(svg)
    assert root.get("width") == str(WIDTH_PX) and root.get("height") == str(HEIGHT_PX)
    curves = _curves(svg)
    p, h = curves[PRESSURE_COLOR], curves[NHRR_COLOR]
    assert len(p) <= MAX_POINTS and len(h) <= MAX_POINTS
    x0, y0, x1, y1 = LEFT_PANEL
    # -40..80 deg over the plot's width: 8 deg lies at 40 % of it, 20 deg at 50 %
    assert p[np.argmin(p[:, 1]), 0] == pytest.approx(x0 + 0.4 * (x1 - x0), abs=2.0)
    assert h[np.argmin(h[:, 1]), 0] == pytest.approx(x0 + 0.5 * (x1 - x0), abs=2.0)
    texts = _texts(svg)
    # axis titles with units, the crank ticks every 20 deg, the pressure ticks 0..80 bar by 20
    for title in ("crank angle [deg aTDC]", "pressure [bar]", "NHRR [J/deg]", "c/p5_DF70"):
        assert title in [t for t, _, _ in texts], title
    below = {t: x for t, x, y in texts if y == pytest.approx(y1 + 20)}  # the crank ticks
    assert sorted(map(float, below)) == list(range(-40, 81, 20))
    for deg in range(-40, 81, 20):
        x = below[str(deg)]
        assert x == pytest.approx(x0 + (deg + 40) / 120 * (x1 - x0), abs=0.2), deg
    # 61 bar peaks below the top tick (80 bar): its pixel is 61/80 of the way up
    assert p[:, 1].min() == pytest.approx(y1 - 61.0 / 80.0 * (y1 - y0), abs=0.5)
    assert len(curves) == 2  # no p-V without a volume


def test_pv_panel_draws_a_polytrope_as_a_straight_line_of_slope_minus_n() -> None:
    # the slider-crank volume of an engine like the paper's (79.5 x 95.5 mm, CR 19)
    volume_m3 = cylinder_volume_m3(CylinderGeometry(0.0795, 0.0955, 0.144, 19.0), CRANK)
    n = 1.35
    pressure = 1.0 * (volume_m3.max() / volume_m3) ** n
    hrr = np.zeros_like(CRANK)
    svg = measurement_thumbnail_svg(CRANK, pressure, hrr, volume_m3=volume_m3)
    pv = _curves(svg)["#333"]
    x0, y0, x1, y1 = RIGHT_PANEL
    assert pv[:, 0].min() >= x0 and pv[:, 0].max() <= x1
    assert pv[:, 1].min() >= y0 and pv[:, 1].max() <= y1
    texts = _texts(svg)
    names = [t for t, _, _ in texts]
    assert "cylinder volume [dm³] (log)" in names and "pressure [bar] (log)" in names
    # pixel scales from the tick labels (log10 per pixel on each axis), then the slope
    pv_x = sorted((float(t), x) for t, x, y in texts if _is_number(t) and y > y1 and x > x0 - 1)
    (va, xa), (vb, xb) = pv_x[0], pv_x[-1]
    px_per_decade_x = (xb - xa) / np.log10(vb / va)
    ys = [(float(t), y) for t, x, y in texts if _is_number(t) and abs(x - (x0 - 8)) < 1]
    (pa, ya), (pb, yb) = min(ys), max(ys)
    px_per_decade_y = (ya - yb) / np.log10(pb / pa)
    slope = -np.polyfit(pv[:, 0] / px_per_decade_x, pv[:, 1] / px_per_decade_y, 1)[0]
    assert slope == pytest.approx(-n, abs=0.01)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def test_ticks_are_round_and_cover_the_range() -> None:
    assert nice_ticks(0.0, 61.0).tolist() == [0, 20, 40, 60, 80]
    assert nice_ticks(-3.0, 40.0).tolist() == [-10, 0, 10, 20, 30, 40]
    assert log_ticks(0.03, 0.6).tolist() == pytest.approx([0.05, 0.1, 0.2, 0.5])


def test_refuses_mismatched_or_empty_input() -> None:
    crank = np.linspace(-360.0, 360.0, 100)
    with pytest.raises(ValueError, match="differ in shape"):
        measurement_thumbnail_svg(crank, crank[:-1], crank)
    with pytest.raises(ValueError, match="differ in shape"):
        measurement_thumbnail_svg(crank, crank, crank, volume_m3=crank[:-1])
    far = np.linspace(200.0, 300.0, 10)
    with pytest.raises(ValueError, match="no crank angle"):
        measurement_thumbnail_svg(far, far, far)
