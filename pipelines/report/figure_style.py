"""The figures' settings (:data:`STYLE`: size, dpi, formats, colours) and the rendered-figure
type, apart from the drawing code so that the campaign report can key its figures
(:mod:`pipelines.report.figure_cache`) without loading matplotlib; :mod:`pipelines.report.figures_cycle`
re-exports every name (the same objects)."""

from __future__ import annotations

from typing import Any

STYLE: dict[str, Any] = {
    "figsize_in": (8.0, 4.5),
    "dpi": 300,  # print quality (journals ask for 300 dpi raster figures)
    "formats": ("png", "svg", "pdf"),  # every figure in these; PNG always
    "title_in_image": False,  # titles are captions in the report, not part of the image
    "font_size": 9,
    "grid_alpha": 0.3,
    "color_main": "#1f77b4",
    "color_secondary": "#7f7f7f",
    "color_full_load": "#d62728",  # paper Fig. 7: red full-load curve
    "color_min_torque": "#1f3fbf",  # paper Fig. 7: blue minimum-torque curve
    "color_highlight": "#ff7f0e",
    "color_excluded": "#c7c7c7",
    "marker_size": 6.0,
}


FIGURE_FORMATS = ("png", "svg", "pdf")
"""The formats :func:`configure_figures` accepts."""


class RenderedFigure(bytes):
    """A figure's PNG bytes (what every plot function returns, so callers that write PNGs keep
    working) with the same figure in the other configured formats: ``formats`` maps an
    extension (``svg``, ``pdf``) to that file's bytes."""

    formats: dict[str, bytes]

    def __new__(cls, png: bytes, formats: dict[str, bytes] | None = None) -> RenderedFigure:
        out = super().__new__(cls, png)
        out.formats = dict(formats or {})
        return out


def configure_figures(*, dpi: int | None = None, formats: tuple[str, ...] | None = None) -> None:
    """Set the raster resolution [dots per inch] and the formats (PNG always among them) of every
    figure drawn from now on. Raises ``ValueError`` for a dpi outside 50..1200 or an unknown
    format."""
    if dpi is not None:
        if not 50 <= dpi <= 1200:
            raise ValueError(f"figure dpi {dpi} outside 50..1200")
        STYLE["dpi"] = int(dpi)
    if formats is not None:
        unknown = [f for f in formats if f not in FIGURE_FORMATS]
        if unknown:
            raise ValueError(f"figure formats {unknown} not among {FIGURE_FORMATS}")
        STYLE["formats"] = ("png", *dict.fromkeys(f for f in formats if f != "png"))


def figure_files(name: str, figure: bytes) -> dict[str, bytes]:
    """``{"<name>.png": png, "<name>.svg": svg, ...}``: the files of one rendered figure."""
    files = {f"{name}.png": bytes(figure)}
    for ext, data in getattr(figure, "formats", {}).items():
        files[f"{name}.{ext}"] = data
    return files
