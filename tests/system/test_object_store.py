"""The warehouse on an object store: ``CYCLEBENCH_WAREHOUSE=s3://bucket/wh`` against a local
S3-compatible server (moto's server mode, ``python -m moto.server``, a process of its own on
127.0.0.1 at a free port, fake credentials given to s3fs, Polars and DuckDB through the usual
``AWS_*`` variables). The cycle half (``drive_cycle_job``: the UPath IO manager), the small
campaign's three measurements in one ``bench_job`` run (the per-measurement writer) and
``cross_fuel_job`` (the cross-fuel tables and ``campaign_report``) run into the bucket in one
process; the cycle half and the motored measurement also run into a local folder through
``dagster job execute``, and what lands in the bucket must equal it, frame for frame.

The DuckDB views of an object-store warehouse: built in memory over the bucket with the
warehouse's own fsspec filesystem registered with DuckDB (no httpfs extension, which is
downloaded at run time and not reachable here), written as ``<warehouse>/views.sql``, and queried
read-only by ``cyclebench sql --warehouse s3://...``; the summary artefacts' views read their
compact files in the bucket (``all_campaigns.parquet``, ``campaign=*/campaign.parquet``), as a
local warehouse's do. Polars reads the Parquet from S3 natively, as this test does to compare."""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import polars as pl
import pytest
from campaigns import CAMPAIGN, SMALL_N_CYCLES, Campaign, register_campaign
from polars.testing import assert_frame_equal

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("object_store")]
REPO = Path(__file__).resolve().parents[2]
BUCKET = "cyclebench-lab"
N_CYCLES = SMALL_N_CYCLES
CYCLE_ARTEFACTS = ("drive_cycle", "engine_trace", "operating_points")
BENCH_ARTEFACTS = ("raw_captures", "motored_tdc", "pressure_cycles", "heat_release")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for(port: int, server: subprocess.Popen, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if server.poll() is not None:
            raise RuntimeError(f"moto.server exited with {server.returncode}")
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
            return
        except OSError:
            time.sleep(0.1)
    raise TimeoutError(f"moto.server did not listen on 127.0.0.1:{port} in {timeout_s:.0f} s")


@pytest.fixture(scope="module")
def s3() -> Iterator[dict[str, str]]:
    """moto's S3 server as a process of its own (``python -m moto.server``), one bucket."""
    pytest.importorskip("moto.server")
    import boto3

    port = _free_port()
    server = subprocess.Popen(
        [sys.executable, "-m", "moto.server", "-H", "127.0.0.1", "-p", str(port)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    env = {
        "AWS_ACCESS_KEY_ID": "testing",
        "AWS_SECRET_ACCESS_KEY": "testing",
        "AWS_DEFAULT_REGION": "us-east-1",
        "AWS_ENDPOINT_URL": f"http://127.0.0.1:{port}",
    }
    try:
        _wait_for(port, server)
        client = boto3.client(
            "s3",
            endpoint_url=env["AWS_ENDPOINT_URL"],
            aws_access_key_id="testing",
            aws_secret_access_key="testing",
            region_name="us-east-1",
        )
        client.create_bucket(Bucket=BUCKET)
        yield env
    finally:
        server.terminate()
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()


def _env(warehouse: str, landing: Path, extra: dict[str, str]) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CYCLEBENCH_", "DAGSTER_"))}
    env.update(
        CYCLEBENCH_WAREHOUSE=warehouse,
        CYCLEBENCH_LANDING=str(landing),
        CYCLEBENCH_MIN_CYCLES=str(N_CYCLES - 6),
        PYTHONPATH=str(REPO),
        **extra,
    )
    return env


def _job(job: str, warehouse: str, landing: Path, extra: dict[str, str], tags: dict | None = None):
    cmd = [sys.executable, "-m", "dagster", "job", "execute", "-m", "assets.definitions", "-j", job]
    if tags:
        cmd += ["--tags", json.dumps(tags)]
    env = _env(warehouse, landing, extra)
    done = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-5000:]


_JOBS_IN_ONE_PROCESS = """
import json, sys
import dagster as dg
from assets.definitions import defs
with dg.DagsterInstance.get() as instance:
    for job, tags in json.loads(sys.argv[1]):
        run = defs.resolve_job_def(job).execute_in_process(
            instance=instance, tags=tags, raise_on_error=False
        )
        if not run.success:
            sys.exit(f"{job} failed")
"""


def _jobs(warehouse: str, landing: Path, extra: dict[str, str], jobs: list) -> None:
    """Several jobs one after the other in one process (``execute_in_process`` on the instance
    of ``DAGSTER_HOME``, as ``cyclebench run`` does): one start-up of Dagster, not one per job."""
    cmd = [sys.executable, "-c", _JOBS_IN_ONE_PROCESS, json.dumps(jobs)]
    env = _env(warehouse, landing, extra)
    done = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-5000:]


def _storage_options(env: dict[str, str]) -> dict[str, str]:
    return {
        "aws_access_key_id": env["AWS_ACCESS_KEY_ID"],
        "aws_secret_access_key": env["AWS_SECRET_ACCESS_KEY"],
        "aws_region": env["AWS_DEFAULT_REGION"],
        "aws_endpoint_url": env["AWS_ENDPOINT_URL"],
        "aws_allow_http": "true",
    }


@pytest.fixture(scope="module")
def runs(
    s3: dict[str, str], tmp_path_factory: pytest.TempPathFactory, small_campaign: Campaign
) -> dict:
    """The shared small campaign (tests/conftest.py), read-only, registered in an instance of
    this module's own: all of it into the bucket (the three measurements in one bench run, then
    the cross-fuel tables and the report), the cycle half and the motored measurement into a
    local folder too."""
    root = tmp_path_factory.mktemp("object_store")
    landing, home = small_campaign.landing, root / "dagster_home"
    keys = register_campaign(home, landing)
    motored = next(k for k in keys if "motored" in k)
    remote = f"s3://{BUCKET}/wh"
    local = root / "wh_local"
    extra = {**s3, "DAGSTER_HOME": str(home)}
    _job("drive_cycle_job", str(local), landing, extra)
    _job("bench_job", str(local), landing, extra, {"dagster/partition": motored})
    batch = {
        "dagster/asset_partition_range_start": keys[0],
        "dagster/asset_partition_range_end": keys[-1],
    }
    jobs = [("drive_cycle_job", None), ("bench_job", batch), ("cross_fuel_job", None)]
    _jobs(remote, landing, extra, jobs)
    return {"local": local, "remote": remote, "motored": motored, "keys": keys, "cwd": REPO}


def _remote_frame(runs: dict, s3: dict[str, str], asset: str, partition: str | None = None):
    path = f"{runs['remote']}/{asset}/"
    if partition:
        campaign, measurement = partition.split("/")
        path += f"campaign={campaign}/measurement={measurement}/"
    return pl.read_parquet(path + "data.parquet", storage_options=_storage_options(s3))


def test_cycle_half_on_s3_equals_local(runs: dict, s3: dict[str, str]) -> None:
    for asset in CYCLE_ARTEFACTS:
        local = pl.read_parquet(runs["local"] / asset / "data.parquet")
        assert_frame_equal(_remote_frame(runs, s3, asset), local)
    # the local run also built its DuckDB view file (the bucket's views: below)
    assert (runs["local"] / "warehouse.duckdb").is_file()


def test_figures_written_to_the_bucket(runs: dict, s3: dict[str, str]) -> None:
    import s3fs

    fs = s3fs.S3FileSystem(
        key=s3["AWS_ACCESS_KEY_ID"],
        secret=s3["AWS_SECRET_ACCESS_KEY"],
        endpoint_url=s3["AWS_ENDPOINT_URL"],
    )
    local = sorted(p.name for p in (runs["local"] / "figures").glob("*.png"))
    remote = sorted(Path(p).name for p in fs.glob(f"{BUCKET}/wh/figures/*.png"))
    # the bucket has the cross-fuel run's figures too, named after the campaign
    assert local and [n for n in remote if not n.startswith(CAMPAIGN)] == local
    png = fs.cat(f"{BUCKET}/wh/figures/{local[0]}")
    assert png[:8] == b"\x89PNG\r\n\x1a\n"


def test_per_measurement_assets_on_s3_equal_local(runs: dict, s3: dict[str, str]) -> None:
    key = runs["motored"]
    campaign, measurement = key.split("/")
    for asset in BENCH_ARTEFACTS:
        local = pl.read_parquet(
            runs["local"]
            / asset
            / f"campaign={campaign}"
            / f"measurement={measurement}"
            / "data.parquet"
        )
        assert_frame_equal(
            _remote_frame(runs, s3, asset, key),
            local,
            check_exact=False,
            rel_tol=1e-12,
            abs_tol=1e-12,
        )


def test_rejection_records_on_s3(s3: dict[str, str], monkeypatch: pytest.MonkeyPatch) -> None:
    """A measurement set aside on an s3:// warehouse is recorded in the bucket, listed, cleared."""
    from assets.storage.landing import clear_rejection, record_rejection, rejections_frame
    from pipelines.core.errors import BenchDataError

    for k, v in s3.items():
        monkeypatch.setenv(k, v)
    wh = f"s3://{BUCKET}/rejections-test"
    err = BenchDataError("/landing/c/m/pressure.tdms", "truncated-file", "ends early")
    record_rejection(wh, "c/m", "raw_captures", err)
    frame = rejections_frame(wh)
    assert frame.select("campaign", "measurement", "rule").rows() == [("c", "m", "truncated-file")]
    clear_rejection(wh, "c/m")
    assert rejections_frame(wh).height == 0
    assert not Path("s3:").exists(), "nothing written to a local folder named after the URI"


def test_duckdb_views_over_the_bucket(
    runs: dict, s3: dict[str, str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """``rebuild_views`` on the bucket writes ``views.sql``; ``connect_read_only`` answers the
    same as the local warehouse's view file, and refuses files outside the bucket prefix."""
    import duckdb
    import s3fs

    from assets.storage import views as warehouse_views
    from assets.storage.readonly import query_rows

    for k, v in s3.items():
        monkeypatch.setenv(k, v)
    report = warehouse_views.rebuild_views(runs["remote"])
    assert set(CYCLE_ARTEFACTS) | set(BENCH_ARTEFACTS) <= set(report["artefacts"])
    fs = s3fs.S3FileSystem(endpoint_url=s3["AWS_ENDPOINT_URL"])
    script = fs.cat(f"{BUCKET}/wh/views.sql").decode()
    assert f"read_parquet('{runs['remote']}/drive_cycle/**/data.parquet'" in script
    question = "SELECT wltc_class, count(*) AS n, sum(speed_kmh) AS s FROM drive_cycle GROUP BY 1"
    con = warehouse_views.connect_read_only(runs["remote"])
    try:
        _, _, remote_rows = query_rows(con, question)
        with pytest.raises(duckdb.Error):
            query_rows(con, f"SELECT * FROM read_csv('{runs['local']}/drive_cycle/x.csv')")
    finally:
        con.close()
    local = warehouse_views.connect_read_only(runs["local"])
    try:
        _, _, local_rows = query_rows(local, question)
    finally:
        local.close()
    assert remote_rows == local_rows and remote_rows[0][1] > 1000
    env = {k: v for k, v in os.environ.items() if not k.startswith("CYCLEBENCH_")}
    cli = subprocess.run(
        [sys.executable, "-m", "cyclebench.cli", "sql", "--warehouse", runs["remote"],
         "--format", "csv", "SELECT count(*) AS n FROM motored_tdc"],
        cwd=REPO, env={**env, **s3}, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert cli.returncode == 0 and cli.stdout.split() == ["n", "1"], cli.stderr


def _fs(s3: dict[str, str]):
    import s3fs

    return s3fs.S3FileSystem(
        key=s3["AWS_ACCESS_KEY_ID"],
        secret=s3["AWS_SECRET_ACCESS_KEY"],
        endpoint_url=s3["AWS_ENDPOINT_URL"],
        skip_instance_cache=True,
    )


def test_campaign_report_in_the_bucket(runs: dict, s3: dict[str, str]) -> None:
    """``campaign_report`` on the s3:// warehouse writes its Markdown, HTML and every figure it
    links into the bucket (nothing into a local folder named after the URI)."""
    fs = _fs(s3)
    folder = f"{BUCKET}/wh/reports/{CAMPAIGN}"
    md = fs.cat(f"{folder}/report.md").decode()
    html = fs.cat(f"{folder}/report.html").decode()
    assert md.startswith(f"# Campaign report: {CAMPAIGN}") and "<h1" in html
    assert "DF70" in md  # the fired measurements are in it, not only the motored one
    linked = set(re.findall(r"\]\(([A-Za-z0-9._-]+\.png)\)", md))
    in_bucket = {Path(p).name for p in fs.ls(folder)}
    assert linked and linked <= in_bucket and "figures-manifest.json" in in_bucket
    assert all(fs.cat(f"{folder}/{name}")[:8] == b"\x89PNG\r\n\x1a\n" for name in linked)
    rows = _remote_frame(runs, s3, "campaign_report")
    assert rows["report_path"].to_list() == [f"{runs['remote']}/reports/{CAMPAIGN}/report.md"]
    assert not (runs["cwd"] / "s3:").exists()


def test_views_read_the_compacted_files(
    runs: dict, s3: dict[str, str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The bucket's views (``views.sql``, written by the report's views rebuild) name the compact
    files of the summary artefacts; DuckDB opens those and no measurement file of theirs to
    answer the cross-fuel questions; and the views' rows are the measurement files' rows."""
    import duckdb
    import s3fs

    from assets.storage import compaction

    for k, v in s3.items():
        monkeypatch.setenv(k, v)
    fs = _fs(s3)
    script = fs.cat(f"{BUCKET}/wh/views.sql").decode()
    remote = runs["remote"]
    for artefact in compaction.COMPACTED:
        files = (
            f"{artefact}/{compaction.MERGED_FILE}"
            if artefact in compaction.MERGED
            else f"{artefact}/campaign=*/{compaction.COMPACT_FILE}"
        )
        assert f"read_parquet('{remote}/{files}'" in script, artefact
        assert f"'{remote}/{artefact}/**/data.parquet'" not in script, artefact

    opened: list[str] = []

    class Counting(s3fs.S3FileSystem):
        def _open(self, path, *args, **kwargs):  # type: ignore[no-untyped-def]
            opened.append(str(path))
            return super()._open(path, *args, **kwargs)

    con = duckdb.connect(":memory:")
    con.register_filesystem(
        Counting(
            key="testing",
            secret="testing",
            endpoint_url=s3["AWS_ENDPOINT_URL"],
            skip_instance_cache=True,
        )
    )
    con.execute(script)
    try:
        opened.clear()
        for question in ("emissions_by_op_and_fuel", "change_vs_df100", "substitution_ratio_table"):
            assert con.sql(f"SELECT * FROM {question}").fetchall(), question
        relative = [p.split(f"{BUCKET}/wh/", 1)[1] for p in opened]
        read = {r.split("/")[0]: r for r in relative if r.split("/")[0] in compaction.COMPACTED}
        assert read, relative
        assert all(
            r.endswith((compaction.MERGED_FILE, compaction.COMPACT_FILE)) for r in read.values()
        )
        assert not [r for r in relative if "measurement=" in r and r.split("/")[0] in read]
        for artefact in compaction.COMPACTED:
            keys = sorted(fs.glob(f"{BUCKET}/wh/{artefact}/campaign=*/measurement=*/data.parquet"))
            direct = pl.concat([pl.read_parquet(fs.cat(k)) for k in keys], how="diagonal_relaxed")
            assert_frame_equal(
                con.sql(f"SELECT * FROM {artefact}").pl(), direct, check_dtypes=False
            )
    finally:
        con.close()


def test_compaction_on_the_bucket_follows_its_measurements(
    runs: dict, s3: dict[str, str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """``refresh_compacted`` on an s3:// warehouse writes the compact and merged files once,
    does nothing while nothing changes (also in a fresh process: the manifests read back from the
    files' footers), follows a new campaign and removes the files when the measurements go."""
    from assets.storage import compaction

    for k, v in s3.items():
        monkeypatch.setenv(k, v)
    fs = _fs(s3)
    wh = f"s3://{BUCKET}/compaction-test"
    sources = sorted(fs.glob(f"{BUCKET}/wh/emissions/campaign=*/measurement=*/data.parquet"))
    assert len(sources) == 2
    for key in sources:
        fs.copy(key, key.replace(f"{BUCKET}/wh/", f"{BUCKET}/compaction-test/"))

    first = compaction.refresh_compacted(wh)
    assert [(c.campaign, c.action, c.files, c.rows) for c in first] == [
        (CAMPAIGN, "written", 2, 2),
        ("", "written", 1, 2),
    ]
    assert compaction.refresh_compacted(wh) == []
    compaction._store_manifests.clear()  # as a new process: the footers read back
    assert compaction.refresh_compacted(wh) == []
    listing = compaction.object_listing(wh)
    assert compaction.store_view_files(listing, "emissions") == "emissions/all_campaigns.parquet"

    fs.copy(
        sources[0], f"{BUCKET}/compaction-test/emissions/campaign=other/measurement=m/data.parquet"
    )
    # a campaign without its compact file yet: the view reads the measurement files
    assert compaction.store_view_files(compaction.object_listing(wh), "emissions") is None
    again = compaction.refresh_compacted(wh, campaigns={"other"})
    assert [(c.campaign, c.action, c.files) for c in again] == [
        ("other", "written", 1),
        ("", "written", 2),
    ]
    frame = compaction.read_compacted(wh, "emissions")
    assert frame is not None and frame.height == 3

    fs.rm([k for k in fs.find(f"{BUCKET}/compaction-test") if k.endswith("/data.parquet")])
    gone = compaction.refresh_compacted(wh)
    assert {c.action for c in gone} == {"removed"} and len(gone) == 3
    assert fs.find(f"{BUCKET}/compaction-test") == []
