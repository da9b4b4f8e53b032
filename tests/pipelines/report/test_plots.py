"""The figures are valid PNGs of the style's size, drawn from real pipeline output."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest

from pipelines.cycle.clustering import grid_cells, select_operating_points
from pipelines.report.figure_style import STYLE
from pipelines.report.figures_cycle import (
    figure_png,
    new_figure,
    plot_gear_vs_time,
    plot_operating_points,
    plot_torque_vs_speed,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(data: bytes) -> tuple[int, int]:
    """Width and height from the IHDR chunk, after checking the signature and the chunk CRC."""
    assert data[:8] == PNG_SIGNATURE
    length, ctype = struct.unpack(">I4s", data[8:16])
    assert ctype == b"IHDR" and length == 13
    body = data[16 : 16 + 13]
    (crc,) = struct.unpack(">I", data[29:33])
    assert zlib.crc32(b"IHDR" + body) == crc
    width, height = struct.unpack(">II", body[:8])
    assert data.endswith(b"IEND\xaeB`\x82")
    return width, height


def expected() -> tuple[int, int]:
    """The style's figure size in pixels at its dpi (at call time: the dpi is configurable)."""
    return (
        round(STYLE["figsize_in"][0] * STYLE["dpi"]),
        round(STYLE["figsize_in"][1] * STYLE["dpi"]),
    )


def test_figure_png_size_and_validity() -> None:
    fig, ax = new_figure((4.0, 3.0))
    ax.plot([0, 1], [0, 1])
    assert png_size(figure_png(fig)) == (4 * STYLE["dpi"], 3 * STYLE["dpi"])


def test_gear_plot() -> None:
    t = np.arange(100)
    gear = np.clip(t // 15, 0, 6)
    png = plot_gear_vs_time(t, gear, speed_kmh=t * 1.2)
    assert png_size(png) == expected()
    assert len(png) > 5000  # something was drawn, not a blank canvas


def test_torque_speed_plot() -> None:
    rng = np.random.default_rng(0)
    n = rng.uniform(900, 3000, 500)
    t = rng.uniform(0, 250, 500)
    t[::7] = np.nan
    png = plot_torque_vs_speed(
        n, t, [800, 1900, 4000], [110, 285, 203], [800, 4000], [6, 45], counted=t > 20
    )
    assert png_size(png) == expected()


def test_operating_points_plot() -> None:
    rng = np.random.default_rng(1)
    n = rng.uniform(1200, 2400, 800)
    t = rng.uniform(0, 160, 800)
    cells = grid_cells(n, t, 300.0, 40.0)
    ops = select_operating_points(cells, 7)
    png = plot_operating_points(cells, ops, 300.0, 40.0, [800, 1900, 4000], [110, 285, 203])
    assert png_size(png) == expected()
    blank = plot_operating_points(cells.head(0), ops.head(0), 300.0, 40.0)
    assert png_size(blank) == expected()
    assert len(blank) < len(png)


def test_png_checker_rejects_garbage() -> None:
    with pytest.raises(AssertionError):
        png_size(b"GIF89a" + b"\0" * 40)
