"""Re-running an asset on the same inputs writes the same bytes.

Here: the warehouse write path (IO manager through real Dagster materialisations, and the view
file's catalogue) and the set-aside list. The real pipeline's artefacts are checked byte for byte
across a re-run in ``tests/assets/test_bad_inputs.py::test_rerun_with_the_same_inputs_writes_the_same_bytes``
(drive cycle, engine trace, operating points and every per-measurement artefact of the good
measurements).
"""

import contextlib
import hashlib
import io
from pathlib import Path

import duckdb
import polars as pl
import warehouse_writer as ww

from assets.storage import landing as bench_landing
from pipelines.core.errors import BenchDataError


def hashes(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("data.parquet"))
    }


def views(root: Path) -> list[tuple[str, str]]:
    with duckdb.connect(str(root / "warehouse.duckdb"), read_only=True) as con:
        return con.execute(
            "SELECT view_name, sql FROM duckdb_views() WHERE NOT internal ORDER BY 1"
        ).fetchall()


def test_same_materialisation_twice_gives_the_same_bytes(tmp_path: Path) -> None:
    wh = tmp_path / "wh"
    with contextlib.redirect_stdout(io.StringIO()):
        ww.materialise(wh, 0, 1)
        first, first_views = hashes(wh), views(wh)
        ww.materialise(wh, 1, 1)
        assert hashes(wh) != first  # a different version is a different file
        ww.materialise(wh, 0, 1)
    assert len(first) == len(ww.KEYS) + 1
    assert hashes(wh) == first
    assert views(wh) == first_views
    assert pl.read_parquet(
        wh / ww.TABLE / "campaign=camp" / "measurement=m2" / "data.parquet"
    ).equals(ww.frame("camp/m2", 0))


def test_set_aside_list_is_the_same_rows_on_a_rerun(tmp_path: Path) -> None:
    wh, landing = tmp_path / "wh", tmp_path / "landing"
    (landing / "c" / "bad name").mkdir(parents=True)
    (landing / "c" / "campaign.toml").write_text("[engine]\n")
    (landing / "c" / "bad name" / "measurement.toml").write_text("op = 'p1'\n")
    (landing / "c" / "bad name" / "pressure.csv").write_text("x\n")
    err = BenchDataError(landing / "c" / "m1" / "pressure.tdms", "truncated-file", "cut")
    bench_landing.record_rejection(str(wh), "c/m1", "raw_captures", err)
    (landing / "c" / "m1").mkdir()
    once = bench_landing.rejections_frame(str(wh), landing)
    bench_landing.record_rejection(str(wh), "c/m1", "raw_captures", err)
    twice = bench_landing.rejections_frame(str(wh), landing)
    (landing / "c" / "m1").rmdir()
    assert once.drop("rejected_at").equals(twice.drop("rejected_at"))
    assert twice.select("measurement", "rule").rows() == [
        ("bad name", "invalid-name"),
        ("m1", "truncated-file"),
    ]
    assert bench_landing.rejections_frame(str(wh)).height == 1
    # removed from the landing folder: no longer listed
    assert bench_landing.rejections_frame(str(wh), landing)["measurement"].to_list() == ["bad name"]
    bench_landing.clear_rejection(str(wh), "c/m1")
    assert bench_landing.rejections_frame(str(wh))["measurement"].to_list() == []
