"""The drive-cycle half's figures are drawn only when what they show changed
(assets/figures.py, save_figure_spec): the same spec twice draws once and gives the same metadata;
changed data, a changed setting, or a file gone or of another size draws it again."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl
import pytest

from assets.figures import save_figure_spec
from pipelines.report.figure_cache import FigureSpec, figure_key
from pipelines.report.figure_style import STYLE


@pytest.fixture(autouse=True)
def small_png(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(STYLE, "dpi", 50)
    monkeypatch.setitem(STYLE, "formats", ("png",))


def _spec(gear: list[int]) -> FigureSpec:
    n = len(gear)
    return FigureSpec(
        "fig06_gear_vs_time",
        "pipelines.report.figures_cycle:plot_gear_vs_time",
        (pl.Series("time_s", np.arange(n, dtype=float)), pl.Series("gear", gear)),
        {"title": "Gear per second"},
    )


def _inode(wh: Path) -> int:
    return (wh / "figures" / "fig06_gear_vs_time.png").stat().st_ino


def test_a_figure_is_drawn_again_only_when_it_changed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    wh = str(tmp_path)
    first = save_figure_spec(wh, _spec([0, 1, 2, 2, 3]))
    png = (tmp_path / "figures" / "fig06_gear_vs_time.png").read_bytes()
    assert (
        png.startswith(b"\x89PNG")
        and (tmp_path / "figures" / ".fig06_gear_vs_time.figure-key.json").exists()
    )
    assert set(first) == {"figure_fig06_gear_vs_time", "preview_fig06_gear_vs_time"}
    drawn = _inode(tmp_path)

    again = save_figure_spec(wh, _spec([0, 1, 2, 2, 3]))  # the same data: kept
    assert _inode(tmp_path) == drawn
    assert {k: v.value for k, v in again.items()} == {k: v.value for k, v in first.items()}

    save_figure_spec(wh, _spec([0, 1, 2, 3, 3]))  # one second's gear changed: drawn again
    assert _inode(tmp_path) != drawn
    changed = (tmp_path / "figures" / "fig06_gear_vs_time.png").read_bytes()
    assert changed != png

    monkeypatch.setitem(STYLE, "dpi", 60)  # a figure setting changed: drawn again
    inode = _inode(tmp_path)
    save_figure_spec(wh, _spec([0, 1, 2, 3, 3]))
    assert _inode(tmp_path) != inode

    path = tmp_path / "figures" / "fig06_gear_vs_time.png"
    path.write_bytes(path.read_bytes()[:-10])  # a file of another size than recorded: redrawn
    save_figure_spec(wh, _spec([0, 1, 2, 3, 3]))
    assert path.read_bytes().endswith(b"IEND\xaeB`\x82")
    path.unlink()  # a file gone: drawn again
    save_figure_spec(wh, _spec([0, 1, 2, 3, 3]))
    assert path.exists()


def test_a_series_argument_is_keyed_by_its_values_name_and_dtype() -> None:
    style = dict(STYLE)
    base = figure_key(_spec([0, 1, 2]), style)
    assert figure_key(_spec([0, 1, 2]), style) == base
    assert figure_key(_spec([0, 1, 3]), style) != base
    renamed = FigureSpec(
        "fig06_gear_vs_time",
        "pipelines.report.figures_cycle:plot_gear_vs_time",
        (pl.Series("time_s", [0.0, 1.0, 2.0]), pl.Series("g", [0, 1, 2])),
        {"title": "Gear per second"},
    )
    assert figure_key(renamed, style) != base
    as_float = FigureSpec(
        "fig06_gear_vs_time",
        "pipelines.report.figures_cycle:plot_gear_vs_time",
        (pl.Series("time_s", [0.0, 1.0, 2.0]), pl.Series("gear", [0.0, 1.0, 2.0])),
        {"title": "Gear per second"},
    )
    assert figure_key(as_float, style) != base
