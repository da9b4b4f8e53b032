"""The report's figure keys (pipelines/report/figure_cache.py): a key sees every value a figure
draws and every figure setting, and nothing else (a frame's chunking, a copy); the figures a
helper process draws are the bytes the caller would have drawn."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import polars as pl
import pytest

from pipelines.core.helper_processes import receive, send
from pipelines.report import figure_cache
from pipelines.report.figure_cache import FigureSpec, draw_specs, figure_key
from pipelines.report.figure_style import STYLE, configure_figures

BARS = "pipelines.report.figures_emissions:plot_grouped_bars"


def _frame(nox_p2: float = 410.0) -> pl.DataFrame:
    rows = [
        {"op": op, "fuel": fuel, "nox_ppm": base - 50.0 * k}
        for op, base in (("p1", 220.0), ("p2", nox_p2))
        for k, fuel in enumerate(("DF100", "DF80"))
    ]
    return pl.DataFrame(rows)


def _spec(frame: pl.DataFrame, title: str = "NOx") -> FigureSpec:
    return FigureSpec("fig11_nox", BARS, (frame, "nox_ppm", "NOx [ppm]", title))


def test_the_key_follows_the_data_the_settings_and_nothing_else() -> None:
    style = dict(STYLE)
    base = figure_key(_spec(_frame()), style)
    chunked = pl.concat([_frame().head(2), _frame().tail(2)], rechunk=False)
    assert chunked.n_chunks() == 2
    assert figure_key(_spec(chunked), style) == base, "same values, other chunks: same key"
    assert figure_key(_spec(_frame().clone()), style) == base
    assert figure_key(_spec(_frame(nox_p2=410.0 + 1e-9)), style) != base, "one value changed"
    assert figure_key(_spec(_frame(), title="NOx (other)"), style) != base
    assert figure_key(_spec(_frame().rename({"nox_ppm": "nox"})), style) != base
    assert figure_key(_spec(_frame().cast({"nox_ppm": pl.Float32})), style) != base
    assert figure_key(_spec(_frame()), {**style, "dpi": style["dpi"] + 1}) != base
    assert figure_key(_spec(_frame()), {**style, "formats": ("png", "svg")}) != base
    other = FigureSpec(
        "fig11_nox", "pipelines.report.figures_emissions:plot_sr", _spec(_frame()).args
    )
    assert figure_key(other, style) != base, "another plot function"
    array = FigureSpec("a", BARS, (np.arange(3.0),))
    assert figure_key(array, style) != figure_key(FigureSpec("a", BARS, (np.arange(3),)), style)
    with pytest.raises(TypeError, match="cannot be keyed"):
        figure_key(FigureSpec("a", BARS, (object(),)), style)


def test_the_code_version_reads_every_figure_module() -> None:
    version = figure_cache.code_version()
    assert len(version) == 64
    assert "pipelines.report.figures_cycle" in figure_cache.FIGURE_MODULES
    assert "pipelines.report.figure_style" in figure_cache.FIGURE_MODULES


def test_a_helper_process_draws_the_callers_bytes() -> None:
    """One task through the helper's pipe (python -m pipelines.report.figure_cache) against the
    same spec drawn here, at the settings of this process (not the helper's defaults)."""
    configure_figures(dpi=60, formats=("png", "svg"))
    spec = _spec(_frame())
    here = spec.render()["fig11_nox"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "pipelines.report.figure_cache"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
    )
    send(proc.stdin, (dict(STYLE), spec))
    status, answer = receive(proc.stdout, "figure helper")
    send(proc.stdin, (dict(STYLE), FigureSpec("x", BARS, (_frame(),))))
    bad_status, bad = receive(proc.stdout, "figure helper")  # a missing argument: the error text
    send(proc.stdin, None)
    assert proc.wait(timeout=60) == 0
    assert status == "ok"
    png, formats = answer["fig11_nox"]
    assert png == bytes(here) and formats == here.formats and set(formats) == {"svg"}
    assert bad_status == "error" and "TypeError" in bad


def test_draw_specs_on_two_processes_gives_the_serial_result_in_order() -> None:
    specs = [_spec(_frame(nox_p2=400.0 + k), title=f"NOx {k}") for k in range(5)]
    serial = draw_specs(specs, workers=1)
    parallel = draw_specs(specs, workers=2)
    assert [list(d) for d in parallel] == [["fig11_nox"]] * 5
    for a, b in zip(serial, parallel, strict=True):
        assert bytes(a["fig11_nox"]) == bytes(b["fig11_nox"])
        assert a["fig11_nox"].formats == b["fig11_nox"].formats
    assert len({bytes(d["fig11_nox"]) for d in serial}) == 5, "each spec its own figure"
    with pytest.raises(TypeError):  # a spec that cannot draw raises in the caller
        draw_specs([*specs, FigureSpec("x", BARS, (_frame(),))], workers=2)
