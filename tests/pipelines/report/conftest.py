"""The report tests draw at 100 dpi as PNG alone (fast); test_figure_outputs.py sets the shipped
defaults (300 dpi, PNG + SVG + PDF) for its own tests."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from pipelines.report.figure_style import STYLE, configure_figures


@pytest.fixture(autouse=True)
def quick_figures() -> Iterator[None]:
    saved = dict(STYLE)
    configure_figures(dpi=100, formats=("png",))
    yield
    STYLE.clear()
    STYLE.update(saved)
