"""Atomic warehouse writes under SIGKILL.

A real materialisation (Dagster runs through the project's warehouse IO manager, then the DuckDB
view rebuild; ``tests/warehouse_writer.py``) rewrites a warehouse that holds a complete version 0,
alternating versions 1 and 0 (each run starting with the version the warehouse does not hold), and
is killed with SIGKILL at a random moment, repeatedly. After each
kill every Parquet file must read and equal, row for row, version 0 or version 1 of its partition,
and the DuckDB file must open read-only and answer over its views with complete partitions. Then a
run that is not killed completes and leaves version 1 everywhere.
"""

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import duckdb
import polars as pl
import pytest
import warehouse_writer as ww

from assets.storage.files import partition_folder

WRITER = Path(ww.__file__)
KILLS = 8


class Writer:
    """``tests/warehouse_writer.py serve``: Dagster imported once; one forked materialisation per
    request, whose pid is known, so it can be killed at any moment."""

    def __init__(self, warehouse: Path) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, str(WRITER), str(warehouse), "serve"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        assert self.readline() == "ready"

    def readline(self) -> str:
        assert self.proc.stdout is not None
        return self.proc.stdout.readline().strip()

    def run(self, first: int, loops: int, kill_after_s: float | None = None) -> tuple[int, int]:
        """(exit status, complete materialisations) of one request, killed after the delay."""
        assert self.proc.stdin is not None
        self.proc.stdin.write(f"run {first} {loops}\n")
        self.proc.stdin.flush()
        child = int(self.readline().split()[1])
        if kill_after_s is not None:
            time.sleep(kill_after_s)
            os.kill(child, signal.SIGKILL)
        done = 0
        while (line := self.readline()).startswith("done"):
            done += 1
        assert line.startswith("exit"), line
        return int(line.split()[1]), done

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        self.proc.wait(timeout=60)


def check_warehouse(warehouse: Path) -> set[int]:
    """Every file readable and equal to one version; returns the versions seen."""
    seen = set()
    for key in ww.KEYS:
        path = warehouse / ww.TABLE / partition_folder(key) / "data.parquet"
        got = pl.read_parquet(path)
        version = int(got["version"][0])
        assert got.equals(ww.frame(key, version)), f"{path}: neither version"
        seen.add(version)
    summary = pl.read_parquet(warehouse / ww.SUMMARY / "data.parquet")
    assert summary.equals(ww.summary(int(summary["version"][0])))
    versions = {v: ww.expected(v) for v in (0, 1)}
    with duckdb.connect(str(warehouse / "warehouse.duckdb"), read_only=True) as con:
        rows = con.execute(
            f"SELECT key, count(*), sum(value), min(version) FROM {ww.TABLE} GROUP BY key"
        ).fetchall()
        assert con.execute(f"SELECT rows FROM {ww.SUMMARY}").fetchall() == [
            (len(ww.KEYS) * ww.ROWS,)
        ]
    assert sorted(r[0] for r in rows) == sorted(ww.KEYS)
    for key, n, total, version in rows:
        assert (n, pytest.approx(total)) == versions[version][key]
    return seen


def test_sigkill_during_materialisation_leaves_old_or_new_and_next_run_completes(
    tmp_path: Path,
) -> None:
    wh = tmp_path / "wh"
    writer = Writer(wh)
    try:
        assert writer.run(0, 1) == (0, 1)
        # the kill delays scale with a warm run (the first one also creates the Dagster
        # instance's databases and is several times slower than the runs that get killed)
        started = time.perf_counter()
        assert writer.run(0, 1) == (0, 1)
        one_run_s = time.perf_counter() - started
        assert check_warehouse(wh) == {0}
        rng = random.Random(7)
        seen: set[int] = set()
        now = {0}
        for i in range(KILLS):
            # each killed run starts with the version the warehouse does not hold (all of it),
            # so a kill before its first replacement and one after leave different versions
            first = 1 if now == {0} else 0
            status, done = writer.run(first, 4, kill_after_s=rng.uniform(0.2, 1.8) * one_run_s)
            assert status == -signal.SIGKILL and done < 4, f"kill {i}: the writer ended first"
            now = check_warehouse(wh)
            seen |= now
        assert seen == {0, 1}, "the kills fell both before and after some files were replaced"
        # the next run completes and leaves the new version everywhere
        assert writer.run(1, 1) == (0, 1)
        assert check_warehouse(wh) == {1}
    finally:
        writer.close()
    leftovers = [p.name for p in wh.rglob("*.tmp")]
    with duckdb.connect(str(wh / "warehouse.duckdb"), read_only=True) as con:
        assert con.execute(f"SELECT count(*) FROM {ww.TABLE}").fetchall() == [
            (len(ww.KEYS) * ww.ROWS,)
        ], f"views must ignore half-written temporaries {leftovers}"
