"""Ad hoc read-only DuckDB queries while the pipeline rewrites the warehouse.

A reader process queries ``warehouse.duckdb`` in a loop, the way ``cyclebench sql`` does
(``connect_read_only`` + ``query_frame``: a fresh read-only connection per query) and over one
long-lived read-only connection, while a writer process materialises the warehouse again and
again through the project's IO manager and view rebuild (``tests/warehouse_writer.py``). No query
may fail (no lock error, no error left after the transient-read retry) and every result must hold
every partition complete: its row count and sum equal to one whole version of that partition.
"""

import json
import subprocess
import sys
from pathlib import Path

import warehouse_writer as ww

READER = r"""
import json, sys
from pathlib import Path
import duckdb
from assets.storage.views import connect_read_only, query_frame
wh, stop_file, out = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3])
sql = "SELECT key, count(*) AS n, sum(value) AS s FROM fault_table GROUP BY key ORDER BY key"
results, errors, raw_transient = [], [], []
long_lived = duckdb.connect(str(wh / "warehouse.duckdb"), read_only=True)
while not stop_file.exists():
    for fresh in (True, False):
        try:
            if fresh:
                con = connect_read_only(wh)
                try:
                    frame = query_frame(con, sql)
                finally:
                    con.close()
            else:
                try:  # the bare connection once, to count how often DuckDB meets a rewrite
                    long_lived.execute(sql).fetchall()
                except duckdb.Error as exc:
                    raw_transient.append(str(exc).splitlines()[0])
                frame = query_frame(long_lived, sql)
            results.append(frame.rows())
        except Exception as exc:
            errors.append(f"fresh={fresh} {type(exc).__name__}: {exc}")
out.write_text(json.dumps({"results": results, "errors": errors, "raw": raw_transient}))
"""


def test_read_only_queries_never_lock_or_see_partial_results(tmp_path: Path) -> None:
    wh = tmp_path / "wh"
    first = subprocess.run(
        [sys.executable, ww.__file__, str(wh), "0", "1"], capture_output=True, text=True
    )
    assert first.returncode == 0, first.stderr[-2000:]
    stop, out = tmp_path / "stop", tmp_path / "reader.json"
    reader = subprocess.Popen(
        [sys.executable, "-c", READER, str(wh), str(stop), str(out)],
        cwd=Path(__file__).resolve().parents[2],
    )
    try:
        writer = subprocess.run(
            [sys.executable, ww.__file__, str(wh), "1", "6"],
            capture_output=True,
            text=True,
            timeout=600,
        )
    finally:
        stop.touch()
        reader.wait(timeout=120)
    assert writer.returncode == 0, writer.stderr[-2000:]
    assert writer.stdout.split().count("done") == 6
    report = json.loads(out.read_text())
    assert report["errors"] == [], report["errors"][:5]
    assert not any("lock" in e.lower() for e in report["raw"]), report["raw"][:5]
    complete = {
        v: {(k, n, round(total, 6)) for k, (n, total) in ww.expected(v).items()} for v in (0, 1)
    }
    assert len(report["results"]) >= 20, "the reader ran while the writer wrote"
    seen = set()
    for rows in report["results"]:
        assert [r[0] for r in rows] == sorted(ww.KEYS), rows
        for key, n, total in rows:
            match = [v for v in (0, 1) if (key, n, round(total, 6)) in complete[v]]
            assert match, f"partition {key}: {n} rows, sum {total} is no complete version"
            seen.update(match)
    assert seen == {0, 1}, "the reader saw the warehouse before and after a rewrite"
