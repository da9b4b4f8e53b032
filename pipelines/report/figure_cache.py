"""Figures drawn only when what they show changed: each figure of the campaign report is a
:class:`FigureSpec` (the plot function and the exact arguments it draws from), keyed by
:func:`figure_key`, a SHA-256 of

- the arguments' content (a frame's every value, column name and dtype, as Arrow IPC bytes),
- the figure settings in :data:`pipelines.report.figure_style.STYLE` (dpi, formats, sizes...),
- :func:`code_version`: the source of the figure modules and the versions of the libraries that
  draw and encode (matplotlib, numpy, polars, Pillow), so a changed plot function or library
  redraws every figure.

Two specs with the same key draw the same bytes (the figures carry no date:
:func:`pipelines.report.figures_cycle.figure_png`), so a figure whose key is unchanged can be
kept as it is on disk; the storage side (``assets/figures.py``) keeps the keys in a manifest beside
the figures. :func:`draw_specs` draws the others, on up to ``workers`` processes: the caller's
process draws at once while the helper processes (``python -m pipelines.report.figure_cache``,
fresh interpreters: nothing of the caller is forked or re-run) start, and draws whatever they have
not taken yet.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import importlib.util
import io
import pickle
import subprocess
import threading
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
import polars as pl

from pipelines.core.helper_processes import feed_helper, receive, send, serve

CACHE_FORMAT = "cyclebench-figure-key/1"
"""Changes when the key's recipe changes (every figure then redraws once)."""

FIGURE_MODULES = (
    "pipelines.core.ordering",
    "pipelines.report.figure_cache",
    "pipelines.report.figure_inputs",
    "pipelines.report.figure_style",
    "pipelines.report.figures_cycle",
    "pipelines.report.figures_combustion",
    "pipelines.report.figures_emissions",
)
"""The code a figure's pixels depend on; any edit in these redraws every figure."""

DRAWING_LIBRARIES = ("matplotlib", "numpy", "polars", "pillow", "fonttools")


@lru_cache(maxsize=1)
def code_version() -> str:
    """SHA-256 over the source of :data:`FIGURE_MODULES` and the versions of
    :data:`DRAWING_LIBRARIES`."""
    h = hashlib.sha256(CACHE_FORMAT.encode())
    for name in FIGURE_MODULES:  # read, not imported: a run that draws nothing loads no matplotlib
        spec = importlib.util.find_spec(name)
        if spec is None or spec.origin is None:
            raise ImportError(f"figure module {name} not found")
        h.update(name.encode())
        with open(spec.origin, "rb") as source:
            h.update(source.read())
    for lib in DRAWING_LIBRARIES:
        try:
            version = importlib.metadata.version(lib)
        except importlib.metadata.PackageNotFoundError:
            version = "-"
        h.update(f"{lib}={version};".encode())
    return h.hexdigest()


def _feed(h: Any, obj: object) -> None:
    """Feed an unambiguous encoding of ``obj`` (frames, series, arrays, scalars, containers) into ``h``;
    anything else is a ``TypeError`` (an argument the key cannot see must not be cached)."""
    if isinstance(obj, pl.Series):  # as the one-column frame it is (its name and dtype too)
        h.update(b"P")
        obj = obj.to_frame()
    if isinstance(obj, pl.DataFrame):
        buf = io.BytesIO()
        obj.rechunk().write_ipc(buf, compression="uncompressed")
        data = buf.getvalue()
        h.update(b"F%d:" % len(data))
        h.update(data)
    elif isinstance(obj, np.ndarray):
        data = np.ascontiguousarray(obj).tobytes()
        h.update(f"A{obj.dtype.str}{obj.shape}:{len(data)}:".encode())
        h.update(data)
    elif obj is None or isinstance(obj, (bool, int, float, str)):
        text = repr(obj)
        h.update(f"S{type(obj).__name__}{len(text)}:{text}".encode())
    elif isinstance(obj, (tuple, list)):
        h.update(f"L{len(obj)}[".encode())
        for item in obj:
            _feed(h, item)
        h.update(b"]")
    elif isinstance(obj, Mapping):
        h.update(f"M{len(obj)}{{".encode())
        for k in sorted(obj, key=str):
            _feed(h, str(k))
            _feed(h, obj[k])
        h.update(b"}")
    else:
        raise TypeError(f"figure input of type {type(obj).__name__} cannot be keyed")


@dataclass(frozen=True)
class FigureSpec:
    """One figure (or a family drawn by one call, e.g. Figs. 11-14) before it is drawn.

    ``name``: the figure's key in the report (``fig10_p1``); for a ``draw`` that returns a dict of
    figures, the family's name (their own names come from ``draw``). ``draw``: the plot function
    as ``"module:function"`` (imported when drawn, so that a run whose figures are all unchanged
    never loads matplotlib), a function of ``args``/``kwargs`` alone."""

    name: str
    draw: str
    args: tuple[Any, ...] = ()
    kwargs: dict[str, Any] = field(default_factory=dict)

    def function(self) -> Callable[..., Any]:
        module, _, attr = self.draw.partition(":")
        return getattr(importlib.import_module(module), attr)

    def render(self) -> dict[str, bytes]:
        """Draw: ``{figure name: rendered figure}``."""
        out = self.function()(*self.args, **self.kwargs)
        return dict(out) if isinstance(out, dict) else {self.name: out}


def figure_key(spec: FigureSpec, style: Mapping[str, Any]) -> str:
    """SHA-256 (hex) of what ``spec`` draws: its function, its arguments' content, the figure
    settings ``style`` and :func:`code_version`."""
    h = hashlib.sha256(code_version().encode())
    _feed(h, spec.draw)
    _feed(h, spec.name)
    _feed(h, list(spec.args))
    _feed(h, spec.kwargs)
    _feed(h, dict(style))
    return h.hexdigest()


def _render_with_style(
    style: dict[str, Any], spec: FigureSpec
) -> dict[str, tuple[bytes, dict[str, bytes]]]:
    """Draw with the caller's figure settings (plain bytes back, as a helper sends them)."""
    from pipelines.report.figure_style import STYLE

    STYLE.clear()
    STYLE.update(style)
    return {k: (bytes(v), dict(getattr(v, "formats", {}))) for k, v in spec.render().items()}


_WHO = "figure helper"


def helper_main() -> None:
    """A figure helper process (``python -m pipelines.report.figure_cache``): reads
    ``(style, spec)`` tasks from stdin until ``None``, answers each with its figures or the error
    text. A plain module started by :func:`draw_specs`, so nothing of the caller's ``__main__``
    runs again in it (as multiprocessing's spawn would)."""
    for name in FIGURE_MODULES:  # the imports, before the first task
        importlib.import_module(name)
    serve(_answer, _WHO)


def _answer(task: tuple[dict[str, Any], FigureSpec]) -> object:
    """A task's figures, or its error text (the caller draws it again and raises it there)."""
    try:
        return ("ok", _render_with_style(*task))
    except Exception as exc:
        return ("error", f"{type(exc).__name__}: {exc}")


def draw_specs(specs: Sequence[FigureSpec], workers: int = 1) -> list[dict[str, bytes]]:
    """Draw every spec, in order; ``workers`` > 1 draws on that many processes at once: the
    caller's, which starts drawing at once from the end of the list, and ``workers - 1`` helper
    processes that take specs from the front once they have started. Same bytes either way: a
    helper draws with the caller's :data:`~pipelines.report.figure_style.STYLE`. A spec a helper
    could not draw (an error, a helper that died) is drawn by the caller, which raises its error."""
    from pipelines.report.figure_style import STYLE, RenderedFigure

    helpers = min(max(workers, 1) - 1, len(specs) // 2)
    if helpers < 1 or len(specs) < 3:  # a helper's start (~1-2 s) would not pay off
        return [s.render() for s in specs]
    style = dict(STYLE)
    results: list[dict[str, bytes] | None] = [None] * len(specs)
    work, lock = deque(range(len(specs))), threading.Lock()

    def on_helper(i: int, proc: subprocess.Popen[bytes]) -> bool:
        try:
            send(proc.stdin, (style, specs[i]))
            status, answer = receive(proc.stdout, _WHO)
        except (OSError, EOFError, pickle.PickleError):
            return False  # the caller draws what is left
        if status == "ok":
            results[i] = {k: RenderedFigure(png, fmts) for k, (png, fmts) in answer.items()}
        return True

    threads = [
        threading.Thread(
            target=feed_helper,
            args=("pipelines.report.figure_cache", work, lock, on_helper),
            daemon=True,
        )
        for _ in range(helpers)
    ]
    for t in threads:
        t.start()
    while True:
        with lock:
            if not work:
                break
            i = work.pop()
        results[i] = specs[i].render()
    for t in threads:
        t.join()
    return [r if r is not None else s.render() for r, s in zip(results, specs, strict=True)]


if __name__ == "__main__":
    helper_main()
