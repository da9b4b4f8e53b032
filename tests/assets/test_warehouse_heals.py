"""A warehouse that heals (assets.storage.health): a Parquet file that cannot be read is set
aside, kept under ``.damaged/``, and written again from the landing; ``cyclebench check`` finds
damage inside a page that the footer does not show, and says what it could not repair."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import polars as pl
import pyarrow.parquet as pq
import pytest

from assets.storage.health import DAMAGED_DIR, damaged_files, parquet_problem
from assets.storage.processed import processed_fingerprints
from tests.campaigns import ProcessedCampaign
from tests.pipeline_cli import cli


def _partition(wh: Path, asset: str, campaign: str, measurement: str) -> Path:
    return wh / asset / f"campaign={campaign}" / f"measurement={measurement}" / "data.parquet"


def _damage_first_page(path: Path) -> None:
    """Flip the bytes of the first page's header (just after the leading ``PAR1``): the footer
    still reads, the page does not."""
    data = bytearray(path.read_bytes())
    for i in range(4, 40):
        data[i] ^= 0xFF
    path.write_bytes(bytes(data))


def test_footer_and_page_damage_are_told_apart(tmp_path: Path) -> None:
    frame = pl.DataFrame({"x": [float(i) for i in range(10_000)], "n": list(range(10_000))})
    good = tmp_path / "good.parquet"
    frame.write_parquet(good)
    truncated = tmp_path / "truncated.parquet"
    truncated.write_bytes(good.read_bytes()[:100])
    paged = tmp_path / "paged.parquet"
    paged.write_bytes(good.read_bytes())
    _damage_first_page(paged)
    assert parquet_problem(good, deep=True) is None
    assert "magic" in (parquet_problem(truncated, deep=False) or "").lower()
    assert parquet_problem(paged, deep=False) is None  # the footer is intact
    assert parquet_problem(paged, deep=True) is not None
    found = {d.path.name for d in damaged_files(tmp_path, deep=True)}
    assert found == {"truncated.parquet", "paged.parquet"}


def test_a_truncated_partition_is_set_aside_and_written_again_by_the_next_run(
    copy_processed_campaign: Callable[[Path], ProcessedCampaign], tmp_path: Path
) -> None:
    run = copy_processed_campaign(tmp_path / "copy")
    fired = next(m for m in run.measurements if "motored" not in m)
    path = _partition(run.wh, "combustion_metrics", run.folder.name, fired)
    before = pl.read_parquet(path)
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])  # a copy cut short

    again = cli("run", "--warehouse", str(run.wh), "--landing", str(run.landing), cwd=run.root)
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    lines = [line for line in again.stdout.splitlines() if "damaged file" in line]
    assert len(lines) == 1 and f"measurement={fired}" in lines[0], again.stdout[-3000:]
    assert "processed again from the landing" in lines[0]
    kept = run.wh / DAMAGED_DIR / path.relative_to(run.wh)
    assert kept.is_file()  # nothing deleted
    after = pl.read_parquet(path)  # written again, the same rows
    assert after.equals(before)


def test_check_sets_aside_a_damaged_compact_file_and_the_views_answer(
    copy_processed_campaign: Callable[[Path], ProcessedCampaign], tmp_path: Path
) -> None:
    run = copy_processed_campaign(tmp_path / "copy")
    compact = run.wh / "emissions" / f"campaign={run.folder.name}" / "campaign.parquet"
    assert compact.is_file()
    rows = pq.read_metadata(compact).num_rows
    _damage_first_page(compact)
    motored = next(m for m in run.measurements if "motored" in m)
    truncated = _partition(run.wh, "pressure_cycles", run.folder.name, motored)
    truncated.write_bytes(b"PAR1")
    key = f"{run.folder.name}/{motored}"
    assert key in processed_fingerprints(str(run.wh))

    checked = cli("check", "--warehouse", str(run.wh), cwd=run.root)
    assert checked.returncode == 0, checked.stdout[-3000:] + checked.stderr[-3000:]
    out = checked.stdout
    assert out.count("damaged file") == 2, out
    assert "the compact file is rebuilt with the views" in out
    assert "2 file(s) set aside" in out and "0 view(s) failing" in out
    assert (run.wh / DAMAGED_DIR / compact.relative_to(run.wh)).is_file()
    assert key not in processed_fingerprints(str(run.wh))  # the sensor asks for it again
    assert pq.read_metadata(compact).num_rows == rows  # rebuilt from its measurements
    assert parquet_problem(compact, deep=True) is None


@pytest.mark.parametrize("warehouse", ["missing", "s3://bucket/wh"])
def test_check_refuses_what_is_not_a_local_warehouse(tmp_path: Path, warehouse: str) -> None:
    target = str(tmp_path / warehouse) if "://" not in warehouse else warehouse
    done = cli("check", "--warehouse", target, cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "--warehouse" in done.stderr
    assert "Traceback" not in done.stderr


def test_a_file_repaired_or_removed_since_the_scan_is_left_alone(tmp_path: Path) -> None:
    from assets.storage.health import set_aside

    good = pl.DataFrame({"x": [1.0, 2.0]})
    for name in ("rewritten", "removed"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "data.parquet").write_bytes(b"PAR1")
    found = damaged_files(tmp_path)
    assert len(found) == 2
    good.write_parquet(tmp_path / "rewritten" / "data.parquet")  # a run wrote it meanwhile
    (tmp_path / "removed" / "data.parquet").unlink()
    assert set_aside(tmp_path, found) == []
    assert pl.read_parquet(tmp_path / "rewritten" / "data.parquet").equals(good)
    assert not (tmp_path / DAMAGED_DIR).exists()
