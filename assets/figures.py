"""Figures: PNG files (and their SVG/PDF) in ``<warehouse>/figures/`` and the same image as
Dagster metadata. Resolution and formats: ``CYCLEBENCH_FIGURE_DPI`` (default 300) and
``CYCLEBENCH_FIGURE_FORMATS`` (default ``png``; ``png,svg,pdf`` adds the vector files, which take
about as long again to draw), applied by :func:`apply_figure_settings` before a step draws.

Every figure is drawn only when what it shows changed. The campaign report's figures
(:func:`refresh_report_figures`): each figure's key
(:func:`pipelines.report.figure_cache.figure_key`, a hash of its data, the figure settings and the
figure code) is kept in
``reports/<campaign>/figures-manifest.json`` with the sizes of its files; a figure whose key and
files are unchanged is kept as it is, any other is drawn again, and the files of a figure no
longer in the report (a measurement gone, a format switched off) are removed. The drive-cycle
half's figures (:func:`save_figure_spec`): the same key, in ``figures/.<name>.figure-key.json``."""

from __future__ import annotations

import base64
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import dagster as dg
import polars as pl
from upath import UPath

from assets.environment import value
from assets.storage.files import write_bytes_atomic

if TYPE_CHECKING:
    from pipelines.report.figure_cache import FigureSpec

MANIFEST = "figures-manifest.json"
"""Per campaign report folder: every figure's key and its files' sizes (see the module docstring)."""
FIGURE_EXTENSIONS = ("png", "svg", "pdf")


def apply_figure_settings() -> None:
    """Set the figures' dpi and formats from ``CYCLEBENCH_FIGURE_DPI`` and
    ``CYCLEBENCH_FIGURE_FORMATS`` (comma-separated, of png, svg, pdf); unset: 300 dpi, PNG
    alone. A bad value is a one-line ``ValueError`` naming the variable."""
    from pipelines.report.figure_style import FIGURE_FORMATS, configure_figures

    dpi_text = value("CYCLEBENCH_FIGURE_DPI")
    formats_text = value("CYCLEBENCH_FIGURE_FORMATS")
    try:
        dpi = int(dpi_text)
        formats = tuple(f.strip().lower() for f in formats_text.split(",") if f.strip())
        configure_figures(dpi=dpi, formats=formats or FIGURE_FORMATS)
    except ValueError as exc:
        raise ValueError(
            f"CYCLEBENCH_FIGURE_DPI={dpi_text!r} / CYCLEBENCH_FIGURE_FORMATS={formats_text!r}: "
            f"{exc}; give a dpi of 50..1200 and formats among {', '.join(FIGURE_FORMATS)}"
        ) from None


def cycle_figures_enabled() -> bool:
    """``CYCLEBENCH_CYCLE_FIGURES``: draw the campaign report's per-measurement cycle-to-cycle
    figures (return map and histograms, about 1 s each, one per fired measurement): ``1``, or
    ``0`` (default). A bad value
    is a one-line ``ValueError`` naming the variable."""
    text = value("CYCLEBENCH_CYCLE_FIGURES")
    if text not in ("0", "1"):
        raise ValueError(f"CYCLEBENCH_CYCLE_FIGURES={text!r}: give 1 (draw them) or 0 (skip them)")
    return text == "1"


def save_figure(warehouse: str, name: str, png: bytes) -> dict[str, dg.MetadataValue]:
    """Write ``figures/<name>.png`` atomically (and ``<name>.svg`` / ``.pdf`` when the figure
    was rendered in those too) and return metadata that shows it in the UI."""
    path = UPath(warehouse) / "figures" / f"{name}.png"
    write_bytes_atomic(path, bytes(png))
    for ext, data in getattr(png, "formats", {}).items():
        write_bytes_atomic(path.with_suffix(f".{ext}"), data)
    return figure_metadata(warehouse, name, png)


def _key_path(warehouse: str, name: str) -> UPath:
    return UPath(warehouse) / "figures" / f".{name}.figure-key.json"


def save_figure_spec(warehouse: str, spec: FigureSpec) -> dict[str, dg.MetadataValue]:
    """:func:`save_figure` of a :class:`pipelines.report.figure_cache.FigureSpec` (a figure of the
    drive-cycle half, ``figures/<spec.name>.*``), drawn only when its key changed or one of its
    files is missing or of another size than recorded; the key and the sizes are kept in
    ``figures/.<name>.figure-key.json``. A figure kept is read back for its metadata."""
    from pipelines.report.figure_cache import CACHE_FORMAT, figure_key
    from pipelines.report.figure_style import STYLE, RenderedFigure

    name = spec.name
    key = figure_key(spec, dict(STYLE))
    path, record_path = UPath(warehouse) / "figures" / f"{name}.png", _key_path(warehouse, name)
    try:
        record = json.loads(record_path.read_text())
    except (OSError, ValueError):
        record = None
    sizes = record.get("sizes") if isinstance(record, dict) else None
    if (
        isinstance(record, dict)
        and record.get("format") == CACHE_FORMAT
        and record.get("key") == key
        and isinstance(sizes, dict)
        and "png" in sizes
        and all(
            ext in FIGURE_EXTENSIONS and _size(path.with_suffix(f".{ext}")) == size
            for ext, size in sizes.items()
        )
    ):
        return figure_metadata(warehouse, name, RenderedFigure(path.read_bytes()))
    (rendered,) = spec.render().values()
    meta = save_figure(warehouse, name, rendered)
    files = {"png": bytes(rendered), **dict(getattr(rendered, "formats", {}))}
    record = {"format": CACHE_FORMAT, "key": key, "sizes": {e: len(d) for e, d in files.items()}}
    write_bytes_atomic(record_path, (json.dumps(record, sort_keys=True) + "\n").encode())
    return meta


def figure_metadata(warehouse: str, name: str, png: bytes) -> dict[str, dg.MetadataValue]:
    """The metadata that shows ``figures/<name>.png`` in the UI (its path and a preview)."""
    path = UPath(warehouse) / "figures" / f"{name}.png"
    b64 = base64.b64encode(png).decode("ascii")
    return {
        f"figure_{name}": dg.MetadataValue.path(str(path)),
        f"preview_{name}": dg.MetadataValue.md(f"![{name}](data:image/png;base64,{b64})"),
    }


def markdown_table(frame: pl.DataFrame, max_rows: int = 40) -> dg.MetadataValue:
    """A frame as a Markdown table for the Dagster UI."""
    with pl.Config(
        tbl_formatting="MARKDOWN",
        tbl_hide_column_data_types=True,
        tbl_hide_dataframe_shape=True,
        tbl_rows=max_rows,
        tbl_cols=-1,
        float_precision=3,
    ):
        return dg.MetadataValue.md(str(frame))


@dataclass
class ReportFigures:
    """What :func:`refresh_report_figures` did: per campaign its figures by name (in the specs'
    order; drawn or read back from disk), and the names drawn, kept and removed."""

    figures: dict[str, dict[str, bytes]] = field(default_factory=dict)
    drawn: list[str] = field(default_factory=list)
    kept: list[str] = field(default_factory=list)
    removed: list[str] = field(default_factory=list)


def _read_manifest(path: UPath) -> dict[str, dict]:
    """The manifest's specs, ``{}`` when it is missing or not one we wrote (all then redraw)."""
    from pipelines.report.figure_cache import CACHE_FORMAT

    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    if not isinstance(data, dict) or data.get("format") != CACHE_FORMAT:
        return {}
    specs = data.get("specs")
    return specs if isinstance(specs, dict) else {}


def _size(path: UPath) -> int | None:
    try:
        return int(path.stat().st_size)
    except (OSError, ValueError):
        return None


def _kept(record: object, key: str, folders: tuple[UPath, UPath], campaign: str) -> dict | None:
    """The recorded figures of a spec when its key is ``key`` and every file is on disk with its
    recorded size, in the report folder and in ``figures/``; else None (draw it again)."""
    if not isinstance(record, dict) or record.get("key") != key:
        return None
    figures = record.get("figures")
    if not isinstance(figures, dict) or not figures:
        return None
    report_dir, figures_dir = folders
    for name, sizes in figures.items():
        if not isinstance(sizes, dict) or "png" not in sizes:
            return None
        for ext, size in sizes.items():
            if ext not in FIGURE_EXTENSIONS:
                return None
            for path in (report_dir / f"{name}.{ext}", figures_dir / f"{campaign}_{name}.{ext}"):
                if _size(path) != size:
                    return None
    return figures


def refresh_report_figures(
    warehouse: str,
    specs_by_campaign: Mapping[str, Sequence[object]],
    *,
    workers: int = 1,
    log: Callable[[str], None] | None = None,
) -> ReportFigures:
    """Bring every campaign's report figures up to date: draw the specs
    (:class:`pipelines.report.figure_cache.FigureSpec`) whose key changed or whose files are
    missing (a spec shared by campaigns, same key, is drawn once), write them into
    ``reports/<campaign>/`` and ``figures/<campaign>_<name>.*``, remove the figure files no spec
    makes any more, and write each campaign's manifest last (a run stopped half-way leaves the old
    keys, which no longer match: those figures draw again)."""
    from pipelines.report.figure_cache import CACHE_FORMAT, draw_specs, figure_key
    from pipelines.report.figure_style import STYLE, RenderedFigure

    root = UPath(warehouse)
    style = dict(STYLE)
    out = ReportFigures()
    plans: dict[str, list[tuple[object, str, dict | None]]] = {}
    manifests: dict[str, dict[str, dict]] = {}
    to_draw: dict[str, object] = {}  # key -> spec, each distinct figure once
    for campaign, specs in specs_by_campaign.items():
        folders = (root / "reports" / campaign, root / "figures")
        manifests[campaign] = _read_manifest(folders[0] / MANIFEST)
        plan = []
        for spec in specs:
            key = figure_key(spec, style)  # type: ignore[arg-type]
            kept = _kept(manifests[campaign].get(spec.name), key, folders, campaign)  # type: ignore[attr-defined]
            if kept is None:
                to_draw.setdefault(key, spec)
            plan.append((spec, key, kept))
        plans[campaign] = plan
    keys = list(to_draw)
    drawn = dict(zip(keys, draw_specs([to_draw[k] for k in keys], workers), strict=True))

    for campaign, plan in plans.items():
        report_dir, figures_dir = root / "reports" / campaign, root / "figures"
        figures: dict[str, bytes] = {}
        records: dict[str, dict] = {}
        for spec, key, kept in plan:
            name = spec.name  # type: ignore[attr-defined]
            if kept is not None:
                for fig_name, sizes in kept.items():
                    formats = {  # in the order a drawn figure has them (the report lists them)
                        ext: (report_dir / f"{fig_name}.{ext}").read_bytes()
                        for ext in sorted(sizes, key=_format_order(style))
                        if ext != "png"
                    }
                    png = (report_dir / f"{fig_name}.png").read_bytes()
                    figures[fig_name] = RenderedFigure(png, formats)
                    out.kept.append(f"{campaign}/{fig_name}")
                records[name] = {"key": key, "figures": kept}
                continue
            sizes_by_figure = {}
            for fig_name, rendered in drawn[key].items():
                files = {"png": bytes(rendered), **dict(getattr(rendered, "formats", {}))}
                for ext, data in files.items():
                    write_bytes_atomic(report_dir / f"{fig_name}.{ext}", data)
                    write_bytes_atomic(figures_dir / f"{campaign}_{fig_name}.{ext}", data)
                sizes_by_figure[fig_name] = {ext: len(data) for ext, data in files.items()}
                figures[fig_name] = rendered
                out.drawn.append(f"{campaign}/{fig_name}")
            records[name] = {"key": key, "figures": sizes_by_figure}
        wanted = {f"{n}.{ext}" for n, sizes in _figure_files(records).items() for ext in sizes}
        # stale: in the report folder any figure file not wanted (also of a warehouse written
        # before the manifest); in figures/ the ones the old manifest listed
        stale = [
            p
            for p in (report_dir.iterdir() if report_dir.exists() else [])
            if p.suffix.lstrip(".") in FIGURE_EXTENSIONS and p.name not in wanted
        ]
        stale += [
            figures_dir / f"{campaign}_{n}.{ext}"
            for n in _figure_files(manifests[campaign])
            for ext in FIGURE_EXTENSIONS
            if f"{n}.{ext}" not in wanted
        ]
        for path in stale:
            if path.exists():
                path.unlink()
                out.removed.append(f"{campaign}/{path.name}")
        manifest = {"format": CACHE_FORMAT, "specs": records}
        write_bytes_atomic(
            report_dir / MANIFEST, (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode()
        )
        out.figures[campaign] = figures
    if log is not None:
        log(
            f"report figures: {len(out.drawn)} drawn ({len(to_draw)} distinct, "
            f"{workers} worker(s)), {len(out.kept)} kept unchanged, {len(out.removed)} files removed"
        )
    return out


def _format_order(style: Mapping[str, object]) -> Callable[[str], int]:
    order = [str(f) for f in style.get("formats", ())]  # type: ignore[union-attr]
    return lambda ext: order.index(ext) if ext in order else len(order)


def _figure_files(records: Mapping[str, object]) -> dict[str, dict]:
    """``{figure name: {ext: size}}`` over a manifest's spec records."""
    out: dict[str, dict] = {}
    for record in records.values():
        figures = record.get("figures") if isinstance(record, dict) else None
        if isinstance(figures, dict):
            out.update({n: s for n, s in figures.items() if isinstance(s, dict)})
    return out
