"""The campaign report redraws only the figures whose data changed (assets/figures.py,
refresh_report_figures), on a copy of the processed campaign: a second cross-fuel run with the
same inputs rewrites no figure and the same report; one measurement's cycles changed redraw its
cycle figure alone, its heat release Fig. 10 of its OP alone; a measurement gone takes its figure
files with it."""

from __future__ import annotations

import json
import os
from pathlib import Path

import dagster as dg
import polars as pl
import pytest
from campaigns import CAMPAIGN, ProcessedCampaign

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("processed_campaign")]

MEASUREMENT, OP = "p7_DF70", "p7"


def _figure_files(wh: Path) -> dict[str, int]:
    """Every figure file of the campaign's report (both copies) by path, with its inode: an
    atomic write is a new file, so a redrawn figure has a new inode."""
    report = wh / "reports" / CAMPAIGN
    paths = [p for p in report.iterdir() if p.suffix in (".png", ".svg", ".pdf")]
    paths += list((wh / "figures").glob(f"{CAMPAIGN}_*"))
    return {str(p.relative_to(wh)): p.stat().st_ino for p in paths}


def _run(wh: Path, landing: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, object]:
    """cross_fuel_job on the copy; the report's materialisation metadata."""
    from assets.definitions import build_definitions

    monkeypatch.setenv("CYCLEBENCH_WAREHOUSE", str(wh))
    monkeypatch.setenv("CYCLEBENCH_LANDING", str(landing))
    monkeypatch.setenv("CYCLEBENCH_CYCLE_FIGURES", "1")  # as the fixture's run drew them
    job = build_definitions().resolve_job_def("cross_fuel_job")
    with dg.DagsterInstance.from_config(str(wh / ".dagster")) as instance:
        result = job.execute_in_process(instance=instance, raise_on_error=False)
    assert result.success
    (event,) = [
        m
        for m in result.get_asset_materialization_events()
        if m.asset_key == dg.AssetKey("campaign_report")
    ]
    return {k: v.value for k, v in event.materialization.metadata.items()}


def _rewrite(wh: Path, artefact: str, measurement: str, change: pl.Expr) -> None:
    """One measurement's artefact file rewritten with one column changed (the views' compact
    files follow it: assets/storage/compaction.py)."""
    path = wh / artefact / f"campaign={CAMPAIGN}" / f"measurement={measurement}" / "data.parquet"
    frame = pl.read_parquet(path)
    frame.with_columns(change).write_parquet(path)
    stat = path.stat()
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))


def _redrawn(before: dict[str, int], after: dict[str, int]) -> set[str]:
    return {p for p, ino in after.items() if before.get(p) != ino}


def test_only_the_figures_of_changed_data_are_drawn_again(
    processed_campaign_copy: ProcessedCampaign, monkeypatch: pytest.MonkeyPatch
) -> None:
    wh, landing = processed_campaign_copy.wh, processed_campaign_copy.landing
    report = wh / "reports" / CAMPAIGN
    manifest = json.loads((report / "figures-manifest.json").read_text())
    names = sorted(n for spec in manifest["specs"].values() for n in spec["figures"])
    assert f"cycles_{MEASUREMENT}" in names and f"fig10_{OP}" in names and "fig11_nox" in names
    files, md, html = (
        _figure_files(wh),
        (report / "report.md").read_bytes(),
        (report / "report.html").read_bytes(),
    )

    meta = _run(wh, landing, monkeypatch)  # the same inputs
    assert meta["figures_drawn"] == 0 and meta["figures_kept"] == len(names)
    assert _figure_files(wh) == files, "no figure file rewritten"
    assert (report / "report.md").read_bytes() == md
    assert (report / "report.html").read_bytes() == html
    assert json.loads((report / "figures-manifest.json").read_text()) == manifest

    # one measurement's cycles: its cycle figure and nothing else
    old_png = (report / f"cycles_{MEASUREMENT}.png").read_bytes()
    _rewrite(wh, "combustion_metrics_per_cycle", MEASUREMENT, pl.col("imep_net_bar") * 1.05)
    meta = _run(wh, landing, monkeypatch)
    after = _figure_files(wh)
    assert _redrawn(files, after) == {
        f"reports/{CAMPAIGN}/cycles_{MEASUREMENT}.png",
        f"figures/{CAMPAIGN}_cycles_{MEASUREMENT}.png",
    }
    assert meta["figures_drawn"] == 1 and meta["figures_kept"] == len(names) - 1
    assert (report / f"cycles_{MEASUREMENT}.png").read_bytes() != old_png
    assert (wh / "figures" / f"{CAMPAIGN}_cycles_{MEASUREMENT}.png").read_bytes() == (
        report / f"cycles_{MEASUREMENT}.png"
    ).read_bytes()
    assert (report / "report.md").read_bytes() == md, "the report text did not change"

    # its heat release: Fig. 10 of its OP, not the other OP's nor its cycle figure again
    _rewrite(wh, "heat_release", MEASUREMENT, pl.col("hrr_j_per_deg") * 1.1)
    files = after
    meta = _run(wh, landing, monkeypatch)
    after = _figure_files(wh)
    assert _redrawn(files, after) == {
        f"reports/{CAMPAIGN}/fig10_{OP}.png",
        f"figures/{CAMPAIGN}_fig10_{OP}.png",
    }

    # a figure file deleted by hand is drawn again (its key alone does not keep it)
    (report / "fig11_nox.png").unlink()
    files = after
    meta = _run(wh, landing, monkeypatch)
    after = _figure_files(wh)
    assert {p for p in _redrawn(files, after) if "fig1" in p} == {
        f"reports/{CAMPAIGN}/fig11_nox.png",
        f"figures/{CAMPAIGN}_fig11_nox.png",
        f"reports/{CAMPAIGN}/fig12_co.png",  # Figs. 11-14 are drawn by one call
        f"figures/{CAMPAIGN}_fig12_co.png",
        f"reports/{CAMPAIGN}/fig13_co2.png",
        f"figures/{CAMPAIGN}_fig13_co2.png",
        f"reports/{CAMPAIGN}/fig14_o2.png",
        f"figures/{CAMPAIGN}_fig14_o2.png",
    }

    # the measurement's cycles gone: its cycle figure files go too, the rest stays
    gone = (
        wh / "combustion_metrics_per_cycle" / f"campaign={CAMPAIGN}" / f"measurement={MEASUREMENT}"
    )
    for p in gone.iterdir():
        p.unlink()
    gone.rmdir()
    files = after
    meta = _run(wh, landing, monkeypatch)
    after = _figure_files(wh)
    assert set(files) - set(after) == {
        f"reports/{CAMPAIGN}/cycles_{MEASUREMENT}.png",
        f"figures/{CAMPAIGN}_cycles_{MEASUREMENT}.png",
    }
    assert _redrawn(files, after) == set()
    assert f"cycles_{MEASUREMENT}" not in (report / "report.md").read_text()
