"""``<warehouse>/warehouse.duckdb``: a DuckDB file that holds only views over the Parquet files.

One view per artefact, named after the artefact, over ``<warehouse>/<artefact>/**/data.parquet``,
except for the per-measurement summary artefacts of :data:`assets.storage.compaction.COMPACTED`, whose view
reads their compact files instead (the same rows in one file,
``<artefact>/all_campaigns.parquet``, for the one-row-per-measurement ones, else one per campaign,
``<artefact>/campaign=*/campaign.parquet``; refreshed first, see :mod:`assets.storage.compaction`); then
one view per question in ``sql/*.sql`` (a single SELECT each), named after the file's stem.
The file is rebuilt beside the old one and renamed over it, under a file lock, so that read-only
readers (``cyclebench sql``, ``duckdb.connect(..., read_only=True)``) never meet a lock or a
half-built catalogue: they keep the old file open until they reconnect.

The file is written in DuckDB's storage format :data:`STORAGE_VERSION` (the storage-compatibility
option), so the DuckDB 1.x command line, DBeaver's driver and other tools of the 1.x line open it
too; every statement that built it is also written to ``<warehouse>/views.sql`` (:data:`VIEWS_SQL`),
which any DuckDB can run to make the same views in a database of its own. Each view carries a
comment (``COMMENT ON VIEW``; ``duckdb_views().comment``): the question of a ``sql/`` file, or the
artefact it reads, and what the fuel labels mean (:data:`FUEL_LABELS`).

An object-store warehouse gets the same views in an in-memory database over the bucket's files,
through the warehouse's fsspec filesystem registered with DuckDB (:func:`connect_object_store`),
the compacted artefacts' views over their compact files there too.
"""

from __future__ import annotations

import os
import re
import threading
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from importlib import resources
from pathlib import Path

import duckdb
import polars as pl
from upath import UPath

from assets.storage import compaction, readonly
from assets.storage.files import atomic_path, local_path, write_bytes_atomic
from assets.storage.readonly import (  # the read side, re-exported (it imports DuckDB only)
    DB_FILE as DB_FILE,
)
from assets.storage.readonly import (
    READ_ONLY_STATEMENTS as READ_ONLY_STATEMENTS,
)
from assets.storage.readonly import (
    TRANSIENT_READ_ERRORS as TRANSIENT_READ_ERRORS,
)
from assets.storage.readonly import NeedsViews, restrict
from assets.storage.readonly import (
    read_only_query as read_only_query,
)
from assets.storage.readonly import (
    sql_literal as sql_literal,
)
from assets.storage.readonly import (
    views_point_elsewhere as views_point_elsewhere,
)

STORAGE_VERSION = "v1.0.0"
"""DuckDB storage format of ``warehouse.duckdb`` (``storage_compatibility_version``): readable
by every DuckDB from 1.0 on (tested with the DuckDB CLI 1.x release from PyPI)."""
VIEWS_SQL = "views.sql"
FUEL_LABELS = (
    "Fuel labels: DFxx = xx % of the fuel energy from diesel, the rest from the campaign's gas "
    "(LPG in the paper; hydrogen, methane, DME ... as the campaign names it; DF100 pure diesel; "
    "DF80 = 80 % diesel energy, 20 % gas); SR = substitution ratio, the gas share of the fuel "
    "energy in % (Eq. 19, measured from the fuel scales; nominal = 100 - xx)."
)
"""What the blend names and SR mean: in the comment of every view with a fuel column."""
ARTEFACT_COMMENTS = {
    "fuel_properties": "Component fuels per campaign (fuel = 'diesel' or the campaign's gas, "
    "e.g. 'LPG', 'hydrogen'; kind = liquid or gas): paper Table 6 beside the values computed "
    "from composition. The blends DFxx join through the fuel_blends view "
    "(fuel_blends.campaign, component = fuel_properties.campaign, fuel).",
}
"""Comments of artefact views that say more than where the artefact is (and no fuel labels)."""
SQL_DIR = Path(str(resources.files("assets.storage") / "sql"))
"""The cross-fuel questions, shipped inside the package (``sql/`` at the top of the checkout is a
link to this folder), found through ``importlib.resources`` so an installed wheel has them too."""
_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def artefact_names(root: Path) -> list[str]:
    """Artefact folders that hold at least one committed Parquet file."""
    if not root.is_dir():
        return []
    return sorted(
        d.name
        for d in root.iterdir()
        if d.is_dir() and _IDENTIFIER.match(d.name) and next(d.rglob("data.parquet"), None)
    )


QUESTION_MACROS = (
    # p1, p2, ..., p10 and DF100, DF90, ...: the natural order of pipelines/ordering.py
    "CREATE OR REPLACE MACRO trailing_number(name) AS"
    " try_cast(regexp_extract(name, '(\\d+)$', 1) AS INTEGER)",
)
"""The macros the questions of ``sql/`` use, made before them (and in ``views.sql``):
``trailing_number(name)``, the number that ends an OP's or a fuel's name (NULL if none)."""


def question_files(sql_dir: Path = SQL_DIR) -> list[Path]:
    return sorted(p for p in sql_dir.glob("*.sql") if _IDENTIFIER.match(p.stem))


def view_source(root: Path, name: str) -> str:
    """The ``read_parquet`` expression of artefact ``name``'s view: its compact files for a
    compacted artefact that has them (:func:`assets.storage.compaction.view_files`), else every
    ``data.parquet`` under its folder."""
    resolved = root.resolve()
    pattern = compaction.view_files(resolved, name) or str(resolved / name / "**" / "data.parquet")
    return f"read_parquet({sql_literal(pattern)}, union_by_name = true, hive_partitioning = false)"


_views_seen: dict[str, tuple[tuple[int, int, int, int], frozenset[str]]] = {}


def existing_views(db_path: Path) -> set[str]:
    """The views in the view file ``db_path`` (empty if there is none or it cannot be opened);
    remembered per process by the file's (device, inode, size, mtime_ns): the view file is only
    ever replaced whole (:func:`rebuild_views`), so the same identity holds the same views, and
    each asset output that asks (:func:`ensure_view`) no longer opens the file."""
    try:
        st = os.stat(db_path)
    except OSError:
        return set()
    key = (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)
    seen = _views_seen.get(str(db_path))
    if seen is not None and seen[0] == key:
        return set(seen[1])
    try:
        with duckdb.connect(str(db_path), read_only=True) as con:
            names = {
                r[0]
                for r in con.execute(
                    "SELECT view_name FROM duckdb_views() WHERE NOT internal"
                ).fetchall()
            }
    except duckdb.Error:
        return set()
    _views_seen[str(db_path)] = (key, frozenset(names))
    return names


def rebuild_views(base_path: object, sql_dir: Path = SQL_DIR) -> dict[str, list[str]]:
    """Refresh the compact files (:func:`assets.storage.compaction.refresh_compacted`, every campaign),
    then rebuild the view file atomically, both under the warehouse lock. Returns
    ``{"artefacts": [...], "questions": [...], "skipped": [...]}`` (a question is skipped while
    an artefact it reads does not exist yet)."""
    root = local_path(base_path)
    if root is None:
        return rebuild_object_store_views(str(base_path), sql_dir)
    report: dict[str, list[str]] = {"artefacts": [], "questions": [], "skipped": []}
    with compaction.warehouse_lock(root):
        compaction.refresh_compacted_unlocked(root)
        statements: list[str] = []
        with atomic_path(root / DB_FILE, create=False) as tmp:
            try:
                config: dict[str, str | bool | int | float | list[str]] = {
                    "storage_compatibility_version": STORAGE_VERSION
                }
                with duckdb.connect(str(tmp), config=config) as con:
                    create_views(con, root, sql_dir, report, statements)
                    con.execute("CHECKPOINT")
            finally:
                tmp.with_name(tmp.name + ".wal").unlink(missing_ok=True)
        write_bytes_atomic(root / VIEWS_SQL, views_script(root, statements).encode())
    return report


def views_script(root: Path | str, statements: list[str]) -> str:
    """``views.sql``: the statements that built the view file, runnable by any DuckDB
    (``duckdb my.duckdb < views.sql``, or ``.read views.sql`` in its shell)."""
    head = (
        f"-- The views of the cyclebench warehouse {root}: run this file with any DuckDB "
        "(1.0 or later) to make them in a database of your own, e.g. `duckdb my.duckdb < "
        f"{root}/{VIEWS_SQL}`. Rewritten with the warehouse's views; do not edit.\n"
    )
    return head + "".join(f"{s};\n" for s in statements)


def question_text(path: Path) -> str:
    """The question a ``sql/`` file answers: its leading ``--`` comment lines, as one line."""
    lines = []
    for line in path.read_text().splitlines():
        if not line.startswith("--"):
            break
        lines.append(line.removeprefix("--").strip())
    return " ".join(lines)


def _comment(
    con: duckdb.DuckDBPyConnection, name: str, text: str, *, fuel_labels: bool = True
) -> str:
    columns = {
        r[0].lower()
        for r in con.execute(
            "SELECT column_name FROM duckdb_columns() WHERE table_name = ?", [name]
        ).fetchall()
    }
    if fuel_labels and "fuel" in columns:
        text = f"{text} {FUEL_LABELS}".strip()
    statement = f"COMMENT ON VIEW {name} IS {sql_literal(text)}"
    con.execute(statement)
    return statement


def create_views(
    con: duckdb.DuckDBPyConnection,
    root: Path,
    sql_dir: Path = SQL_DIR,
    report: dict[str, list[str]] | None = None,
    statements: list[str] | None = None,
) -> dict[str, list[str]]:
    """Create the artefact views of warehouse ``root`` and the question views in ``con``, each
    with its comment; the statements that did are appended to ``statements``."""
    sources = [(name, view_source(root, name), f"{root / name}/") for name in artefact_names(root)]
    return _create(con, sources, sql_dir, report, statements)


def _create(
    con: duckdb.DuckDBPyConnection,
    sources: list[tuple[str, str, str]],
    sql_dir: Path,
    report: dict[str, list[str]] | None,
    statements: list[str] | None,
) -> dict[str, list[str]]:
    """The views of ``sources`` (name, ``read_parquet`` expression, where the files are), then
    the questions of ``sql_dir``, each with its comment."""
    report = report if report is not None else {"artefacts": [], "questions": [], "skipped": []}
    done = statements if statements is not None else []
    for name, source, where in sources:
        create = f"CREATE OR REPLACE VIEW {name} AS SELECT * FROM {source}"
        con.execute(create)
        text = f"Artefact {name} ({where})."
        if name in ARTEFACT_COMMENTS:
            text = f"{text} {ARTEFACT_COMMENTS[name]}"
        done += [create, _comment(con, name, text, fuel_labels=name not in ARTEFACT_COMMENTS)]
        report["artefacts"].append(name)
    create_question_views(con, sql_dir, report, done)
    return report


def create_question_views(
    con: duckdb.DuckDBPyConnection,
    sql_dir: Path = SQL_DIR,
    report: dict[str, list[str]] | None = None,
    statements: list[str] | None = None,
) -> dict[str, list[str]]:
    """One view per question of ``sql_dir`` in ``con``, each with its comment, over whatever
    ``con`` already holds (the artefacts' views); the statements are appended to ``statements``.
    A question may read another (change_vs_campaign reads metrics_by_op_and_fuel): each pass
    creates what it can, until a pass creates nothing; what is left is skipped with its error."""
    report = report if report is not None else {"artefacts": [], "questions": [], "skipped": []}
    done = statements if statements is not None else []
    for macro in QUESTION_MACROS:
        con.execute(macro)
        done.append(macro)
    pending = question_files(sql_dir)
    errors: dict[str, str] = {}
    while pending:
        left = []
        for path in pending:
            query = path.read_text().strip().rstrip(";")
            create = f"CREATE OR REPLACE VIEW {path.stem} AS\n{query}"
            try:
                con.execute(create)
            except duckdb.Error as exc:
                errors[path.name] = str(exc).splitlines()[0]
                left.append(path)
                continue
            done += [create, _comment(con, path.stem, question_text(path))]
            report["questions"].append(path.stem)
        if len(left) == len(pending):
            break
        pending = left
    report["skipped"] += [f"{path.name}: {errors[path.name]}" for path in pending]
    return report


# --- a warehouse on an object store -------------------------------------------------------------


def object_store_sources(
    uri: str, listing: compaction.Listing | None = None
) -> list[tuple[str, str, str]]:
    """(name, ``read_parquet`` expression, folder) of every artefact folder under object-store
    warehouse ``uri`` that holds a committed ``data.parquet`` (one listing of the prefix, or
    ``listing``): a compacted artefact's view reads its compact files when the listing shows them
    up to date (:func:`assets.storage.compaction.store_view_files`), as a local warehouse's does."""
    listing = compaction.object_listing(uri) if listing is None else listing
    base = UPath(uri)
    folder = f"{uri.split('://', 1)[0]}://{base.path.rstrip('/')}"
    names = set()
    for relative in listing:
        parts = relative.split("/")
        if len(parts) >= 2 and parts[-1] == "data.parquet" and _IDENTIFIER.match(parts[0]):
            names.add(parts[0])
    out = []
    for name in sorted(names):
        files = compaction.store_view_files(listing, name) or f"{name}/**/data.parquet"
        source = (
            f"read_parquet({sql_literal(f'{folder}/{files}')}, "
            "union_by_name = true, hive_partitioning = false)"
        )
        out.append((name, source, f"{folder}/{name}/"))
    return out


def connect_object_store(
    uri: str, sql_dir: Path = SQL_DIR, report: dict[str, list[str]] | None = None,
    statements: list[str] | None = None, *, read_only: bool = True,
    listing: compaction.Listing | None = None, limits: Mapping[str, str] | None = None,
) -> duckdb.DuckDBPyConnection:  # fmt: skip
    """An in-memory DuckDB connection with the views of object-store warehouse ``uri``
    (``s3://bucket/prefix``): the warehouse's own fsspec filesystem (the one the IO manager
    writes with, credentials and endpoint from the environment) registered with DuckDB
    (``register_filesystem``), so no DuckDB extension (httpfs) is needed. ``read_only``: file
    access limited to the warehouse prefix, configuration locked (as for a local warehouse).
    ``listing``: the warehouse's objects (:func:`assets.storage.compaction.object_listing`), listed
    here when None. ``limits``: DuckDB settings (``memory_limit``, ``temp_directory``) set before
    the lock."""
    base = UPath(uri)
    folder = f"{uri.split('://', 1)[0]}://{base.path.rstrip('/')}/"
    con = duckdb.connect(":memory:")
    con.register_filesystem(base.fs)
    _create(con, object_store_sources(uri, listing), sql_dir, report, statements)
    readonly.apply_limits(con, limits)
    if read_only:
        con.execute(f"SET allowed_directories = [{sql_literal(folder)}]")
        con.execute("SET enable_external_access = false")
        con.execute("SET lock_configuration = true")
    return con


def rebuild_object_store_views(uri: str, sql_dir: Path = SQL_DIR) -> dict[str, list[str]]:
    """The compact files of an object-store warehouse refreshed
    (:func:`assets.storage.compaction.refresh_object_store`, every campaign), then its views,
    checked by building them, written as ``<uri>/views.sql`` (DuckDB cannot write its database
    file to an object store; any DuckDB with the bucket's filesystem, or ``cyclebench sql
    --warehouse s3://...``, has them). One listing of the warehouse serves both."""
    report: dict[str, list[str]] = {"artefacts": [], "questions": [], "skipped": []}
    statements: list[str] = []
    listing = compaction.object_listing(uri)
    compaction.refresh_object_store(uri, listing=listing)
    con = connect_object_store(uri, sql_dir, report, statements, read_only=False, listing=listing)
    con.close()
    write_bytes_atomic(UPath(uri) / VIEWS_SQL, views_script(uri.rstrip("/"), statements).encode())
    return report


def connect_read_only(
    warehouse: str | Path, limits: Mapping[str, str] | None = None
) -> duckdb.DuckDBPyConnection:
    """A read-only connection to the warehouse views (:func:`assets.storage.readonly.connect_read_only`),
    building them first where needed: for a copied or moved warehouse (a restored backup) the view
    file is rebuilt for its folder, or, when the copy cannot be written, built in memory for this
    connection only; for an object-store warehouse in memory (:func:`connect_object_store`).
    ``limits``: DuckDB settings (``memory_limit``, ``temp_directory``) set before the lock."""
    try:
        return readonly.connect_read_only(warehouse, limits)
    except NeedsViews:
        pass
    text = str(warehouse)
    if "://" in text and not text.startswith("file://"):
        return connect_object_store(text, limits=limits)
    root = Path(text.removeprefix("file://")).resolve()
    try:
        rebuild_views(root)
        return readonly.connect_read_only(root, limits)
    except OSError:
        con = duckdb.connect(":memory:")
        create_views(con, root)
        return restrict(con, root, limits)


_DEFERRED = threading.Lock()
_deferring = 0
_pending: dict[Path, set[str]] = {}
"""Within :func:`views_deferred`: the artefacts :func:`ensure_view` was asked for, per warehouse."""


@contextmanager
def views_deferred() -> Iterator[None]:
    """Within the block, :func:`ensure_view` notes the artefact instead of rebuilding the view
    file (``cyclebench run`` / ``demo``: the first run wrote a dozen new artefacts, and each
    rebuilt every view; the run rebuilds them once at its end, and ``campaign_report`` for
    itself). When the block ends, also on an error or an early return, a warehouse with a noted
    artefact still without a view has its view file rebuilt once."""
    global _deferring
    with _DEFERRED:
        _deferring += 1
    try:
        yield
    finally:
        with _DEFERRED:
            _deferring -= 1
            noted = dict(_pending) if _deferring == 0 else {}
            if _deferring == 0:
                _pending.clear()
        for root, artefacts in noted.items():
            if not artefacts <= existing_views(root / DB_FILE):
                rebuild_views(root)


def ensure_view(base_path: object, artefact: str) -> None:
    """Rebuild the view file only if ``artefact`` has no view yet (within
    :func:`views_deferred`: once, at its end)."""
    root = local_path(base_path)
    if root is None:
        return
    with _DEFERRED:
        if _deferring:
            _pending.setdefault(root, set()).add(artefact)
            return
    if artefact not in existing_views(root / DB_FILE):
        rebuild_views(base_path)


def query_frame(
    con: duckdb.DuckDBPyConnection, query: str, *, attempts: int = 5, wait_s: float = 0.05
) -> pl.DataFrame:
    """Run a read-only ad hoc query (as :func:`read_only_query`) to a polars frame, retrying a
    read that raced a rewrite of the warehouse (:data:`TRANSIENT_READ_ERRORS`): each file is
    replaced atomically, but DuckDB may look at one path twice within a query and meet the old and
    the new file. Any other error, or the last attempt's, is raised."""
    for attempt in range(1, attempts + 1):
        try:
            return read_only_query(con, query).pl()
        except duckdb.Error as exc:
            if attempt == attempts or not any(m in str(exc) for m in TRANSIENT_READ_ERRORS):
                raise
            time.sleep(wait_s * attempt)
    raise AssertionError("unreachable")  # pragma: no cover
