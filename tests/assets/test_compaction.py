"""Per-campaign compact files of the summary artefacts (assets/storage/compaction.py) and the views over
them: fresh after every added, changed or removed measurement file, rewritten only then, atomic,
never following a link out of the warehouse, and giving exactly the answers of the measurement
files themselves."""

from __future__ import annotations

import json
import os
from pathlib import Path

import duckdb
import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from pipeline_cli import cli
from polars.testing import assert_frame_equal
from upath import UPath

from assets.storage import compaction
from assets.storage import views as warehouse_views
from assets.storage.compaction import (
    COMPACT_FILE,
    COMPACTED,
    MERGED,
    MERGED_FILE,
    refresh_compacted,
)
from assets.storage.files import DIGEST_KEY, partition_folder, write_partition
from pipelines.synthetic.campaign import paper_operating_points, write_synthetic_campaign

SQL_DIR = Path(__file__).resolve().parents[2] / "sql"
FUELS = ("DF100", "DF90", "DF80", "DF70")


def compact_path(root: Path, artefact: str, campaign: str) -> Path:
    return root / artefact / f"campaign={campaign}" / COMPACT_FILE


def write(root: Path, artefact: str, key: str, frame: pl.DataFrame) -> Path:
    write_partition(str(root), artefact, key, frame)
    return root / artefact / partition_folder(key) / "data.parquet"


def row(campaign: str, measurement: str, value: float) -> pl.DataFrame:
    return pl.DataFrame({"campaign": [campaign], "measurement": [measurement], "value": [value]})


def read_compact(root: Path, artefact: str, campaign: str) -> pl.DataFrame:
    return pl.read_parquet(compact_path(root, artefact, campaign))


def raw_connection(root: Path) -> duckdb.DuckDBPyConnection:
    """Views over the measurement files themselves (the layout before compaction), plus the
    questions of sql/: what the compacted warehouse must answer exactly."""
    con = duckdb.connect()
    for name in warehouse_views.artefact_names(root):
        pattern = str(root.resolve() / name / "**" / "data.parquet")
        con.execute(
            f"CREATE VIEW {name} AS SELECT * FROM read_parquet("
            f"{warehouse_views.sql_literal(pattern)}, union_by_name = true, "
            "hive_partitioning = false)"
        )
    warehouse_views.create_question_views(con, SQL_DIR)  # one may read another
    return con


def assert_same_views(root: Path, views: list[str]) -> None:
    """Same columns and types, and the same rows: exactly for an artefact's view, to 1e-12
    relative for a question's aggregates (a sum's order is not fixed), in the file's order."""
    raw = raw_connection(root)
    questions = {p.stem for p in SQL_DIR.glob("*.sql")}
    with duckdb.connect(str(root / "warehouse.duckdb"), read_only=True) as con:
        for view in views:
            assert con.sql(f"DESCRIBE {view}").fetchall() == raw.sql(f"DESCRIBE {view}").fetchall()
            order = "" if view in questions else " ORDER BY ALL"
            got = con.sql(f"SELECT * FROM {view}{order}").pl()
            want = raw.sql(f"SELECT * FROM {view}{order}").pl()
            assert got.height == want.height, view
            assert got.height > 0 or view not in COMPACTED, view
            if view in questions:
                assert_frame_equal(got, want, check_exact=False, rel_tol=1e-12, abs_tol=0.0)
            else:
                assert_frame_equal(got, want, check_exact=True)


# ------------------------------------------------------------------------------------ freshness


def kinds(changes: list[compaction.CompactionChange]) -> list[tuple[str, str, str, int]]:
    """(artefact, campaign or ``*`` for the merged file, action, files) of each change."""
    return sorted((c.artefact, c.campaign or "*", c.action, c.files) for c in changes)


def test_compact_file_holds_the_campaigns_rows_with_a_manifest(tmp_path: Path) -> None:
    for m, v in (("m2", 2.0), ("m1", 1.0), ("m3", 3.0)):
        write(tmp_path, "heat_release", f"c1/{m}", row("c1", m, v))
    write(tmp_path, "heat_release", "c2/m1", row("c2", "m1", 9.0))
    changes = refresh_compacted(tmp_path)
    assert sorted((c.campaign, c.action, c.files, c.rows) for c in changes) == [
        ("c1", "written", 3, 3),
        ("c2", "written", 1, 1),
    ]
    assert "heat_release" not in MERGED, "a large artefact stays one file per campaign"
    assert not (tmp_path / "heat_release" / MERGED_FILE).exists()
    frame = read_compact(tmp_path, "heat_release", "c1")
    assert frame.columns == ["campaign", "measurement", "value"]
    assert frame["measurement"].to_list() == ["m1", "m2", "m3"], "sorted by measurement"
    manifest = compaction.read_manifest(compact_path(tmp_path, "heat_release", "c1"))
    assert [m[0] for m in manifest] == [
        f"heat_release/campaign=c1/measurement={m}/data.parquet" for m in ("m1", "m2", "m3")
    ]
    first = tmp_path / "heat_release/campaign=c1/measurement=m1/data.parquet"
    assert manifest[0][1:] == (first.stat().st_size, first.stat().st_mtime_ns)
    mode = compact_path(tmp_path, "heat_release", "c1").stat().st_mode & 0o777
    assert mode == first.stat().st_mode & 0o777, "readable by whom the measurement files are"


def test_one_row_per_measurement_artefacts_are_merged_into_one_file(tmp_path: Path) -> None:
    for c in ("c2", "c1"):
        for m in ("m1", "m2"):
            write(tmp_path, "emissions", f"{c}/{m}", row(c, m, 1.0))
    assert kinds(refresh_compacted(tmp_path)) == [
        ("emissions", "*", "written", 2),
        ("emissions", "c1", "written", 2),
        ("emissions", "c2", "written", 2),
    ]
    merged = tmp_path / "emissions" / MERGED_FILE
    frame = pl.read_parquet(merged)
    assert frame.select("campaign", "measurement").rows() == [
        ("c1", "m1"), ("c1", "m2"), ("c2", "m1"), ("c2", "m2")
    ]  # fmt: skip
    assert [m[0] for m in compaction.read_manifest(merged)] == [
        f"emissions/campaign={c}/{COMPACT_FILE}" for c in ("c1", "c2")
    ]
    assert refresh_compacted(tmp_path) == []
    write(tmp_path, "emissions", "c2/m3", row("c2", "m3", 3.0))
    assert kinds(refresh_compacted(tmp_path, campaigns={"c2"})) == [
        ("emissions", "*", "written", 2),
        ("emissions", "c2", "written", 3),
    ]
    assert pl.read_parquet(merged).height == 5
    assert compaction.read_compacted(str(tmp_path), "emissions").equals(pl.read_parquet(merged))


def test_refresh_follows_added_changed_and_removed_files(tmp_path: Path) -> None:
    for m in ("m1", "m2"):
        write(tmp_path, "emissions", f"c1/{m}", row("c1", m, 1.0))
    write(tmp_path, "substitution_ratio", "c1/m1", row("c1", "m1", 5.0))
    refresh_compacted(tmp_path)
    compact = compact_path(tmp_path, "emissions", "c1")
    merged = tmp_path / "emissions" / MERGED_FILE

    # nothing changed: nothing rewritten (same inode, same mtime), also in a fresh process cache
    before = [(p.stat().st_ino, p.stat().st_mtime_ns) for p in (compact, merged)]
    assert refresh_compacted(tmp_path) == []
    compaction._manifest_cache.clear()
    assert refresh_compacted(tmp_path) == []
    assert [(p.stat().st_ino, p.stat().st_mtime_ns) for p in (compact, merged)] == before

    write(tmp_path, "emissions", "c1/m3", row("c1", "m3", 3.0))  # added
    assert kinds(refresh_compacted(tmp_path, campaigns={"c1"})) == [
        ("emissions", "*", "written", 1),
        ("emissions", "c1", "written", 3),
    ]
    assert read_compact(tmp_path, "emissions", "c1")["measurement"].to_list() == ["m1", "m2", "m3"]

    write(tmp_path, "emissions", "c1/m2", row("c1", "m2", 22.0))  # changed
    assert len(refresh_compacted(tmp_path, campaigns=["c1"])) == 2
    assert pl.read_parquet(merged)["value"].to_list() == [1.0, 22.0, 3.0]

    (tmp_path / "emissions/campaign=c1/measurement=m1/data.parquet").unlink()  # removed
    assert len(refresh_compacted(tmp_path)) == 2
    assert pl.read_parquet(merged)["measurement"].to_list() == ["m2", "m3"]

    for m in ("m2", "m3"):  # the campaign emptied: its compact files go too
        (tmp_path / f"emissions/campaign=c1/measurement={m}/data.parquet").unlink()
    assert kinds(refresh_compacted(tmp_path)) == [
        ("emissions", "*", "removed", 0),
        ("emissions", "c1", "removed", 0),
    ]
    assert not compact.exists() and not merged.exists()
    assert compact_path(tmp_path, "substitution_ratio", "c1").exists(), "other artefacts kept"
    assert refresh_compacted(tmp_path) == []


def test_refresh_of_given_campaigns_leaves_the_others(tmp_path: Path) -> None:
    write(tmp_path, "heat_release", "c1/m1", row("c1", "m1", 1.0))
    write(tmp_path, "heat_release", "c2/m1", row("c2", "m1", 2.0))
    assert [c.campaign for c in refresh_compacted(tmp_path, campaigns={"c2"})] == ["c2"]
    assert not compact_path(tmp_path, "heat_release", "c1").exists()
    assert refresh_compacted(tmp_path, campaigns=set()) == []
    assert refresh_compacted(tmp_path, campaigns={"nowhere"}) == []


def test_raw_captures_and_traces_are_not_compacted(tmp_path: Path) -> None:
    assert "raw_captures" not in COMPACTED and "pressure_cycle_traces" not in COMPACTED
    write(tmp_path, "raw_captures", "c1/m1", row("c1", "m1", 1.0))
    write(tmp_path, "pressure_cycle_traces", "c1/m1", row("c1", "m1", 1.0))
    assert refresh_compacted(tmp_path) == []
    assert not list(tmp_path.rglob(COMPACT_FILE))


def test_columns_unified_by_name_as_duckdb_does(tmp_path: Path) -> None:
    write(tmp_path, "combustion_metrics", "c1/a_motored", pl.DataFrame(
        {"campaign": ["c1"], "measurement": ["a_motored"], "fuel": [None], "imep": [0.1]}
    ))  # fmt: skip
    write(tmp_path, "combustion_metrics", "c1/b_fired", pl.DataFrame(
        {"campaign": ["c1"], "measurement": ["b_fired"], "fuel": ["DF90"], "imep": [7.5],
         "extra": [1]}
    ))  # fmt: skip
    write(tmp_path, "combustion_metrics", "c2/a", pl.DataFrame(
        {"campaign": ["c2"], "measurement": ["a"], "imep": [8.0], "fuel": ["DF100"]}
    ))  # fmt: skip
    warehouse_views.rebuild_views(tmp_path, sql_dir=tmp_path / "no_sql")
    assert pq.read_schema(compact_path(tmp_path, "combustion_metrics", "c1")).field(
        "fuel"
    ).type in (pa.string(), pa.large_string(), pa.string_view())
    assert_same_views(tmp_path, ["combustion_metrics"])


# ----------------------------------------------------------------------------------- atomicity


def test_a_failed_write_leaves_the_old_compact_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    write(tmp_path, "emissions", "c1/m1", row("c1", "m1", 1.0))
    refresh_compacted(tmp_path)
    compact = compact_path(tmp_path, "emissions", "c1")
    old = compact.read_bytes()
    write(tmp_path, "emissions", "c1/m2", row("c1", "m2", 2.0))

    real = pq.write_table

    def torn(table: pa.Table, where: object, **kw: object) -> None:
        if isinstance(where, str):  # a local file is written by Arrow's own writer, by path
            Path(where).write_bytes(b"PAR1 half a file")
        else:
            where.write(b"PAR1 half a file")  # type: ignore[attr-defined]
        raise OSError("disk full")

    monkeypatch.setattr(pq, "write_table", torn)
    with pytest.raises(OSError, match="disk full"):
        refresh_compacted(tmp_path)
    assert compact.read_bytes() == old
    assert {p.name for p in compact.parent.iterdir()} == {
        "measurement=m1",
        "measurement=m2",
        COMPACT_FILE,
    }, "no temporary file left behind"
    monkeypatch.setattr(pq, "write_table", real)
    assert kinds(refresh_compacted(tmp_path)) == [
        ("emissions", "*", "written", 1),
        ("emissions", "c1", "written", 2),
    ], "the stale compact file is still seen as stale"
    assert read_compact(tmp_path, "emissions", "c1").height == 2


# ------------------------------------------------------------------------------ hostile names


def test_links_and_hostile_names_are_not_followed_out_of_the_warehouse(tmp_path: Path) -> None:
    wh, outside = tmp_path / "wh", tmp_path / "outside"
    write(wh, "emissions", "c1/m1", row("c1", "m1", 1.0))
    secret = write(outside, "emissions", "evil/m1", row("evil", "m1", 666.0))
    # a campaign folder, a measurement folder and a measurement file linked to the outside
    os.symlink(outside / "emissions" / "campaign=evil", wh / "emissions" / "campaign=evil")
    os.symlink(secret.parent, wh / "emissions" / "campaign=c1" / "measurement=m2")
    (wh / "emissions" / "campaign=c1" / "measurement=m3").mkdir()
    os.symlink(secret, wh / "emissions" / "campaign=c1" / "measurement=m3" / "data.parquet")
    # an artefact folder linked to the outside
    os.symlink(outside / "emissions", wh / "substitution_ratio")
    before = sorted((p, p.stat().st_mtime_ns) for p in outside.rglob("*"))

    refresh_compacted(wh)
    refresh_compacted(wh, campaigns={"evil", "../outside", "c1/../../outside", "..", ""})
    assert read_compact(wh, "emissions", "c1")["value"].to_list() == [1.0]
    assert sorted((p, p.stat().st_mtime_ns) for p in outside.rglob("*")) == before
    assert not list(outside.rglob(COMPACT_FILE)), "nothing written outside the warehouse"

    # a compact file replaced by a link to a file outside: the link is replaced, not its target
    compact = compact_path(wh, "emissions", "c1")
    compact.unlink()
    os.symlink(secret, compact)
    refresh_compacted(wh, campaigns={"c1"})
    assert not compact.is_symlink()
    assert read_compact(wh, "emissions", "c1")["value"].to_list() == [1.0]
    assert pl.read_parquet(secret)["value"].to_list() == [666.0]


# ------------------------------------------------------------------------------------- views


def _synthetic_lab(root: Path, campaigns: int) -> None:
    """Per-measurement emissions, substitution ratio, combustion metrics and heat release of a few
    campaigns (fired at 3 OPs x 4 fuels plus a motored one without fuel), and the cycle-weighted
    table."""
    weighted = []
    for c in range(campaigns):
        campaign = f"lab-{c:03d}"
        for i, op in enumerate(("p1", "p2", "p10")):
            for k, fuel in enumerate((*FUELS, None)):
                m = f"{op}_{fuel or 'motored'}"
                ident = {"campaign": campaign, "measurement": m, "op": op, "fuel": fuel}
                x = 1.0 + c + 10.0 * i + k
                write(root, "emissions", f"{campaign}/{m}", pl.DataFrame([{
                    **ident, "nox_ppm": 300.0 * x, "co_ppm": 50.0 + x, "co2_pct": 5.0,
                    "o2_pct": 13.0 + 0.01 * x, "nox_ppm_std": 4.0, "co_ppm_std": 2.0,
                    "co2_pct_std": 0.02, "o2_pct_std": 0.05, "lambda_o2": 2.6,
                    "lambda_brettschneider": 2.5 + 0.01 * k, "lambda_o2_balance": 2.52,
                    "lambda_flow": float("nan") if k == 2 else 2.5, "lambda_spread_pct": x,
                    "nox_g_per_kwh": 10.0 - k, "co_g_per_kwh": 1.0 + k, "co2_g_per_kwh": 800.0,
                    "mode": "motored" if fuel is None else "fired", "power_kw": 10.0 + x,
                }]))  # fmt: skip
                write(root, "substitution_ratio", f"{campaign}/{m}", pl.DataFrame([{
                    **ident, "diesel_g_per_s": 1.0 / x, "gas_g_per_s": 0.1 * k,
                    "sr_pct": 10.0 * k + 0.1 * x, "sr_nominal_pct": 10.0 * k,
                    "bsfc_g_per_kwh": 210.0 + x, "brake_efficiency_pct": 38.0 - 0.1 * x,
                    "mode": "motored" if fuel is None else "fired", "power_kw": 10.0 + x,
                    "speed_rpm": 1500.0 + i, "torque_nm": 50.0 + x,
                }]))  # fmt: skip
                write(root, "combustion_metrics", f"{campaign}/{m}", pl.DataFrame([{
                    **ident, "mode": "motored" if fuel is None else "fired",
                    **{col: x + j for j, col in enumerate((
                        "imep_net_bar", "imep_gross_bar", "pmep_bar", "bmep_bar", "fmep_bar",
                        "cov_imep_pct", "pmax_bar", "pmax_deg", "dpdphi_max_bar_per_deg",
                        "peak_hrr_j_per_deg", "soc_deg", "ca10_deg", "ca50_deg", "ca90_deg",
                        "burn_duration_deg", "total_hr_j", "apparent_combustion_efficiency_pct",
                        "soi_deg", "injection_duration_deg", "injection_duration_ms",
                        "ignition_delay_deg", "ignition_delay_ms", "dpdt_max_bar_per_ms",
                        "combustion_noise_db", "ringing_intensity_mw_per_m2", "pmax_std_bar",
                        "ca50_std_deg", "n_misfires", "n_partial_burns",
                    ))},
                    "speed_rpm": 1500.0 + i, "torque_nm": 50.0 + x,
                }]))  # fmt: skip
                write(root, "heat_release", f"{campaign}/{m}", pl.DataFrame({
                    **{k: [v] * 3 for k, v in ident.items()}, "crank_deg": [-10.0, 0.0, 10.0],
                    "hrr_j_per_deg": [0.0, x, 0.5 * x],
                }))  # fmt: skip
        for k, fuel in enumerate(FUELS):
            weighted.append(
                {"campaign": campaign, "fuel": fuel, "nox_g_per_kwh": 9.0 - k + c,
                 "co_g_per_kwh": 1.0 + k, "co2_g_per_kwh": 790.0 + k,
                 "cycle_share_covered_pct": 80.0}
            )  # fmt: skip
    (root / "cycle_weighted_emissions").mkdir(parents=True, exist_ok=True)
    pl.DataFrame(weighted).write_parquet(root / "cycle_weighted_emissions" / "data.parquet")
    (root / "fuel_properties").mkdir(parents=True, exist_ok=True)
    pl.DataFrame({"fuel": ["diesel", "LPG"], "lhv_mj_per_kg": [42.91, 45.99]}).write_parquet(
        root / "fuel_properties" / "data.parquet"
    )


def test_views_over_compact_files_answer_as_the_measurement_files(tmp_path: Path) -> None:
    _synthetic_lab(tmp_path, campaigns=3)
    report = warehouse_views.rebuild_views(UPath(tmp_path))
    # the lab writes neither cycle_results, nor cylinder_metrics, nor the coverage columns of
    # cycle_weighted_emissions (nor drive_cycle): the four questions over them are skipped, no other
    assert sorted(s.split(":")[0] for s in report["skipped"]) == [
        "cycle_results_by_fuel.sql",
        "cycle_results_by_vehicle.sql",
        "cycle_weighted_by_fuel.sql",
        "cylinder_balance.sql",
    ]
    skipped = {
        "cycle_results_by_fuel",
        "cycle_results_by_vehicle",
        "cycle_weighted_by_fuel",
        "cylinder_balance",
    }
    assert set(report["questions"]) == {p.stem for p in SQL_DIR.glob("*.sql")} - skipped
    assert len(list(tmp_path.rglob(COMPACT_FILE))) == 4 * 3
    assert len(list(tmp_path.rglob(MERGED_FILE))) == 3
    with duckdb.connect(str(tmp_path / "warehouse.duckdb"), read_only=True) as con:
        sql = {
            r[0]: r[1]
            for r in con.execute(
                "SELECT view_name, sql FROM duckdb_views() WHERE NOT internal"
            ).fetchall()
        }
    assert MERGED_FILE in sql["emissions"]
    assert "campaign=*/campaign.parquet" in sql["heat_release"]
    assert "**/data.parquet" in sql["cycle_weighted_emissions"]
    assert_same_views(tmp_path, report["artefacts"] + report["questions"])


def test_pipeline_refresh_calls_keep_the_views_current(tmp_path: Path) -> None:
    """As the pipeline does it: write (or purge) measurement files, then refresh the campaigns
    touched; the views, built once, see the change without a rebuild (a new campaign too)."""
    _synthetic_lab(tmp_path, campaigns=1)
    warehouse_views.rebuild_views(tmp_path)
    # a bench step writes two measurements of a new campaign and one of lab-000 again
    new = {"campaign": "lab-new", "op": "p1", "fuel": "DF100", "nox_ppm": 1.0}
    for m in ("p1_DF100", "p1_DF100_repeat"):
        write(tmp_path, "emissions", f"lab-new/{m}", pl.DataFrame([{**new, "measurement": m}]))
    write(tmp_path, "emissions", "lab-000/p1_DF100", pl.DataFrame([{
        "campaign": "lab-000", "measurement": "p1_DF100", "op": "p1", "fuel": "DF100",
        "nox_ppm": 123.0,
    }]))  # fmt: skip
    # ... and a measurement set aside is purged (purge_measurement removes its folders)
    gone = tmp_path / "emissions" / partition_folder("lab-000/p2_DF90")
    (gone / "data.parquet").unlink()
    gone.rmdir()
    refresh_compacted(tmp_path, campaigns={"lab-new", "lab-000"})
    assert_same_views(tmp_path, ["emissions", "emissions_by_op_and_fuel", "lambda_agreement"])
    with duckdb.connect(str(tmp_path / "warehouse.duckdb"), read_only=True) as con:
        assert con.sql("SELECT count(*) FROM emissions WHERE campaign = 'lab-new'").fetchall() == [
            (2,)
        ]


@pytest.mark.slow
def test_real_warehouse_views_unchanged_by_compaction(tmp_path: Path) -> None:
    """A small campaign through `cyclebench run`: every artefact view and every question of
    sql/ over the compact files equals DuckDB reading the measurement files directly."""
    landing, wh = tmp_path / "landing", tmp_path / "wh"
    ops = paper_operating_points().filter(pl.col("op") == "p1")
    write_synthetic_campaign(
        landing, ops, fuels=("DF100", "DF70"), seed=5, n_cycles=24, log_duration_s=60
    )
    result = cli("run", "--warehouse", str(wh), "--landing", str(landing), cwd=tmp_path)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-4000:]
    compacted = {p.parent.parent.name for p in wh.rglob(COMPACT_FILE)}
    assert compacted == set(COMPACTED)
    assert refresh_compacted(wh) == [], "the pipeline left the compact files fresh"
    report = warehouse_views.rebuild_views(wh)
    assert_same_views(wh, report["artefacts"] + report["questions"])


def rows(campaign: str, measurement: str, values: list[float]) -> pl.DataFrame:
    return pl.DataFrame(
        {
            "campaign": [campaign] * len(values),
            "measurement": [measurement] * len(values),
            "cycle": list(range(len(values))),
            "value": values,
        }
    )


def same_table(got: pa.Table, want: pa.Table) -> bool:
    """Equal columns and rows, and equal metadata but the digest (of the chunks' layout too)."""
    meta = [{k: v for k, v in t.schema.metadata.items() if k != DIGEST_KEY} for t in (got, want)]
    return got.equals(want) and meta[0] == meta[1]


def rebuilt_from_scratch(root: Path, artefact: str, campaign: str) -> pa.Table:
    """The compact file as a refresh from every measurement file writes it (the old one gone)."""
    path = compact_path(root, artefact, campaign)
    kept = path.read_bytes()
    path.unlink()
    compaction._manifest_cache.clear()
    refresh_compacted(root, campaigns={campaign}, artefacts=(artefact,))
    table = pq.read_table(path)
    path.write_bytes(kept)
    return table


def test_a_rewrite_reads_only_the_files_added_or_changed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    for i, m in enumerate(("m1", "m2", "m3", "m4")):
        write(tmp_path, "heat_release", f"c1/{m}", rows("c1", m, [i + 0.5, i + 0.25, -i * 1e-17]))
    refresh_compacted(tmp_path)
    read: list[str] = []
    real = compaction._read_source
    monkeypatch.setattr(
        compaction, "_read_source", lambda root, rel: read.append(rel) or real(root, rel)
    )
    write(tmp_path, "heat_release", "c1/m0", rows("c1", "m0", [7.0]))  # added, first in order
    write(tmp_path, "heat_release", "c1/m3", rows("c1", "m3", [3.0, 3.5]))  # changed
    (tmp_path / "heat_release/campaign=c1/measurement=m2/data.parquet").unlink()  # removed
    write(tmp_path, "heat_release", "c1/m5", rows("c1", "m5", [5.0]).head(0))  # added, no rows
    (change,) = refresh_compacted(tmp_path)
    assert (change.files, change.rows) == (5, 1 + 3 + 2 + 3 + 0)
    assert sorted(read) == [
        f"heat_release/campaign=c1/measurement={m}/data.parquet" for m in ("m0", "m3", "m5")
    ], "the unchanged measurements' rows come from the old compact file"
    got = pq.read_table(compact_path(tmp_path, "heat_release", "c1"))
    monkeypatch.setattr(compaction, "_read_source", real)
    want = rebuilt_from_scratch(tmp_path, "heat_release", "c1")
    assert same_table(got, want), "the same table, the same manifest"
    assert pl.from_arrow(got)["measurement"].to_list() == [
        "m0", "m1", "m1", "m1", "m3", "m3", "m4", "m4", "m4"
    ]  # fmt: skip
    assert refresh_compacted(tmp_path) == []


def test_a_new_column_is_compacted_from_every_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    for m in ("m1", "m2"):
        write(tmp_path, "heat_release", f"c1/{m}", rows("c1", m, [1.0, 2.0]))
    refresh_compacted(tmp_path)
    wider = rows("c1", "m3", [3.0]).with_columns(pl.lit(1.5).alias("extra"))
    write(tmp_path, "heat_release", "c1/m3", wider)
    read: list[str] = []
    real = compaction._read_source
    monkeypatch.setattr(
        compaction, "_read_source", lambda root, rel: read.append(rel) or real(root, rel)
    )
    refresh_compacted(tmp_path)
    assert len(read) == 1 + 3, "the new file read, then, the columns changed, every file"
    path = compact_path(tmp_path, "heat_release", "c1")
    table = pq.read_table(path)
    assert table.column_names == ["campaign", "measurement", "cycle", "value", "extra"]
    assert table["extra"].to_pylist() == [None] * 4 + [1.5]
    for m, frame in (
        ("m0", rows("c1", "m0", [4.0])),
        ("m4", wider.with_columns(pl.lit(2).alias("extra"))),
    ):
        read.clear()  # the columns as they are (an int column widened to the double): one file read
        write(tmp_path, "heat_release", f"c1/{m}", frame)
        refresh_compacted(tmp_path)
        assert len(read) == 1, m
    read.clear()
    write(tmp_path, "heat_release", "c1/m0", rows("c1", "m0", [4.0]).drop("cycle"))
    refresh_compacted(tmp_path)  # first in order, it moves its columns: every file read
    assert len(read) == 1 + 5
    monkeypatch.setattr(compaction, "_read_source", real)
    got = pq.read_table(path)
    assert got.column_names == ["campaign", "measurement", "value", "cycle", "extra"]
    assert same_table(got, rebuilt_from_scratch(tmp_path, "heat_release", "c1"))


def test_a_compact_file_with_a_wrong_layout_is_rebuilt(tmp_path: Path) -> None:
    for m in ("m1", "m2"):
        write(tmp_path, "heat_release", f"c1/{m}", rows("c1", m, [1.0, 2.0]))
    refresh_compacted(tmp_path)
    path = compact_path(tmp_path, "heat_release", "c1")
    table = pq.read_table(path)
    layout = json.loads(table.schema.metadata[compaction.ROWS_KEY])
    assert layout["rows"] == [2, 2] and layout["schema"] == [0, 0]
    sources = compaction.read_manifest(path)
    for rows_, ok in (([1, 3], True), ([1, 2], False), ([4], False), ([-1, 5], False)):
        meta = {**table.schema.metadata, compaction.ROWS_KEY: json.dumps({**layout, "rows": rows_})}
        pq.write_table(table.replace_schema_metadata(meta), path)
        assert (compaction._old_pieces(path, sources) is not None) is ok, rows_
    meta[compaction.ROWS_KEY] = b"not json"
    pq.write_table(table.replace_schema_metadata(meta), path)
    assert compaction._old_pieces(path, sources) is None
    write(tmp_path, "heat_release", "c1/m3", rows("c1", "m3", [3.0]))
    refresh_compacted(tmp_path)
    got = pq.read_table(path)
    assert same_table(got, rebuilt_from_scratch(tmp_path, "heat_release", "c1"))


def test_the_view_names_are_read_again_only_when_the_view_file_is_replaced(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    db = tmp_path / "warehouse.duckdb"
    assert warehouse_views.existing_views(db) == set()
    write(tmp_path, "emissions", "c1/m1", row("c1", "m1", 1.0))
    warehouse_views.rebuild_views(tmp_path)
    opened: list[str] = []
    real = duckdb.connect
    monkeypatch.setattr(
        warehouse_views.duckdb, "connect", lambda *a, **k: opened.append(a[0]) or real(*a, **k)
    )
    assert "emissions" in warehouse_views.existing_views(db)
    assert "heat_release" not in warehouse_views.existing_views(db)
    assert len(opened) == 1, "the second look is remembered"
    write(tmp_path, "heat_release", "c1/m1", row("c1", "m1", 1.0))
    warehouse_views.ensure_view(tmp_path, "heat_release")  # rebuilt: a new file
    assert {"emissions", "heat_release"} <= warehouse_views.existing_views(db)
    db.unlink()
    assert warehouse_views.existing_views(db) == set()
