"""The warehouse on an object store: ``CYCLEBENCH_WAREHOUSE=s3://bucket/wh`` against a local
S3-compatible server (moto's server mode on 127.0.0.1, a free port, fake credentials). The cycle
half (``drive_cycle_job``: the UPath IO manager) and one motored measurement of ``bench_job``
(the per-measurement writer) run through ``dagster job execute``; what lands in the bucket must
equal, frame for frame, the same jobs run into a local folder.

The DuckDB views of an object-store warehouse: built in memory over the bucket with
the warehouse's own fsspec filesystem registered with DuckDB (no httpfs extension, which is
downloaded at run time and not reachable here), written as ``<warehouse>/views.sql``, and
queried read-only by ``cyclebench sql --warehouse s3://...``. Polars reads the Parquet from S3
natively, as this test does to compare."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import polars as pl
import pytest
from campaigns import SMALL_N_CYCLES, Campaign, register_campaign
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


@pytest.fixture(scope="module")
def s3() -> Iterator[dict[str, str]]:
    moto_server = pytest.importorskip("moto.server")
    import boto3

    port = _free_port()
    server = moto_server.ThreadedMotoServer(ip_address="127.0.0.1", port=port, verbose=False)
    server.start()
    env = {
        "AWS_ACCESS_KEY_ID": "testing",
        "AWS_SECRET_ACCESS_KEY": "testing",
        "AWS_DEFAULT_REGION": "us-east-1",
        "AWS_ENDPOINT_URL": f"http://127.0.0.1:{port}",
    }
    try:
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
        server.stop()


def _job(job: str, warehouse: str, landing: Path, extra: dict[str, str], tags: dict | None = None):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CYCLEBENCH_", "DAGSTER_"))}
    env.update(
        CYCLEBENCH_WAREHOUSE=warehouse,
        CYCLEBENCH_LANDING=str(landing),
        CYCLEBENCH_MIN_CYCLES=str(N_CYCLES - 6),
        PYTHONPATH=str(REPO),
        **extra,
    )
    cmd = [sys.executable, "-m", "dagster", "job", "execute", "-m", "assets.definitions", "-j", job]
    if tags:
        cmd += ["--tags", json.dumps(tags)]
    done = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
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
    this module's own; its motored measurement runs into the bucket and into a local folder."""
    root = tmp_path_factory.mktemp("object_store")
    landing, home = small_campaign.landing, root / "dagster_home"
    keys = register_campaign(home, landing)
    motored = next(k for k in keys if "motored" in k)
    tags = {"dagster/partition": motored}
    remote = f"s3://{BUCKET}/wh"
    local = root / "wh_local"
    for warehouse in (str(local), remote):
        extra = {**s3, "DAGSTER_HOME": str(home)}
        _job("drive_cycle_job", warehouse, landing, extra)
        _job("bench_job", warehouse, landing, extra, tags)
    return {"local": local, "remote": remote, "motored": motored}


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
    assert local and remote == local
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
    from pipelines.errors import BenchDataError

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
