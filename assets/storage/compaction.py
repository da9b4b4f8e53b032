"""Compacted copies of the small per-measurement artefacts: one Parquet file per campaign, and
one per artefact for those of one row per measurement.

Every per-measurement artefact is written one file per measurement,
``<warehouse>/<artefact>/campaign=<c>/measurement=<m>/data.parquet``. A query over thousands of
such files spends its time opening them, so for the summary artefacts (:data:`COMPACTED`, small
per measurement; not ``raw_captures`` nor ``pressure_cycle_traces``) each campaign also gets
``<warehouse>/<artefact>/campaign=<c>/campaign.parquet``: exactly the rows of that campaign's
measurement files (the same columns and types, unified by name, in measurement order), which the
DuckDB views read instead (see :mod:`assets.storage.views`). The artefacts of one row per
measurement (:data:`MERGED`: the ones the cross-fuel questions read) also get
``<warehouse>/<artefact>/all_campaigns.parquet``, the campaign files' rows in one file (a few
thousand rows at a lab of a hundred campaigns), since even a hundred files cost a query more time
to open than their rows take to aggregate. The measurement files stay the source of truth; the
compact files are derived and may be deleted at any time.

Each compact file carries in its Parquet key-value metadata (:data:`MANIFEST_KEY`) the manifest of
the files it was built from: ``[relative path, size, mtime_ns]`` per file, the path relative to the
warehouse root, the size and time those of the file as it was read. :func:`refresh_compacted`
compares that manifest with a listing of the measurement files (``lstat`` only) and rewrites a
compact file only when a measurement file was added, changed or removed; it deletes it when the
campaign has no measurement file left. A local campaign file also carries its layout
(:data:`ROWS_KEY`: each source's row count and schema), so a rewrite takes the rows of the
unchanged measurement files from the old compact file and reads only the files added or changed
(one new measurement in a campaign of 75: one file read, not 75); when the columns unified over
the sources would come out otherwise (a source added, changed or removed moves or widens one),
every file is read. The merged file's manifest lists the campaign files the
same way and is refreshed after them, in the same call. The manifests are cached per process
(keyed by the compact file's inode, size and mtime), so a refresh with nothing to do costs one
``stat`` per file (the first one in a process also reads each compact file's footer once).

Compact files are written atomically (:func:`assets.storage.files.write_parquet_atomic`) under the
warehouse lock: a reader sees the old compact file or the new one. Symbolic links are never
followed below the warehouse root (neither artefact, campaign or measurement folders nor files),
and campaign names given by the caller that could make a path of their own are ignored.

An object-store warehouse (``s3://bucket/prefix``) gets the same compact and merged files, kept by
the same rule (:func:`refresh_object_store`): the store's listing in place of ``lstat``, a file's
ETag in place of its mtime, the sources fetched at once, and no lock (each compact file is one
PUT; a refresh that lost a race is rewritten by the next, whose manifest comparison sees it).
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import re
import stat
import threading
from collections.abc import Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq
from upath import UPath

from assets.storage.files import local_path, read_artefact, read_parquet, write_parquet_atomic

COMPACTED: tuple[str, ...] = (
    "motored_tdc",
    "pressure_cycles",
    "heat_release",
    "combustion_metrics",
    "combustion_metrics_per_cycle",
    "emissions",
    "substitution_ratio",
)
"""The per-measurement artefacts compacted per campaign (the summary ones; the large
``raw_captures`` and ``pressure_cycle_traces`` are read one measurement at a time anyway)."""

MERGED: tuple[str, ...] = ("motored_tdc", "combustion_metrics", "emissions", "substitution_ratio")
"""The compacted artefacts of one row per measurement, whose campaign files are also merged into
one file for the whole artefact (a few thousand rows): the cross-fuel questions read these."""

COMPACT_FILE = "campaign.parquet"
"""Name of the compact file in each campaign folder (never the measurement files' name)."""
MERGED_FILE = "all_campaigns.parquet"
"""Name of the merged file, in the artefact's own folder."""
MEASUREMENT_FILE = "data.parquet"
COMPACTION_WORKERS = min(4, os.cpu_count() or 1)
MANIFEST_KEY = b"cyclebench.compaction.sources"
ROWS_KEY = b"cyclebench.compaction.rows"
"""Key of a campaign compact file's layout: each source's row count and schema (the manifest's
order), so that a rewrite takes the unchanged sources' rows from it (:func:`_read_incremental`)."""
LOCK_FILE = ".warehouse.lock"
_CAMPAIGN_PREFIX = "campaign="
_MEASUREMENT_PREFIX = "measurement="
_SAFE_NAME = re.compile(r"^[A-Za-z0-9._-]+$")

Manifest = tuple[tuple[str, int, int | str], ...]
"""``((path relative to the warehouse root, size, mtime_ns), ...)`` sorted by path (on an object
store the version, e.g. the ETag, in place of ``mtime_ns``)."""


@dataclass(frozen=True)
class CompactionChange:
    """One compact file rewritten (``action="written"``) or deleted (``action="removed"``)."""

    artefact: str
    campaign: str
    path: Path | UPath
    action: str
    files: int
    rows: int


@contextmanager
def warehouse_lock(root: Path) -> Iterator[None]:
    """The warehouse's exclusive lock (``<root>/.warehouse.lock``, ``flock``): held while the
    view file is rebuilt and while compact files are refreshed, across threads and processes.
    Not re-entrant: code that holds it calls the ``_unlocked`` variants."""
    root.mkdir(parents=True, exist_ok=True)
    with open(root / LOCK_FILE, "a+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def safe_campaign(name: str) -> bool:
    """A campaign name that is one ordinary path component (``[A-Za-z0-9._-]+``, no ``..``)."""
    return bool(_SAFE_NAME.match(name)) and ".." not in name


def _real_dir(path: Path) -> bool:
    try:
        return stat.S_ISDIR(os.lstat(path).st_mode)
    except OSError:
        return False


def _campaign_dirs(artefact_dir: Path) -> Iterator[tuple[str, Path]]:
    """``(campaign, folder)`` for every real (not symlinked) ``campaign=<c>`` folder."""
    try:
        entries = list(os.scandir(artefact_dir))
    except OSError:
        return
    for entry in sorted(entries, key=lambda e: e.name + "/"):  # as the paths sort
        if entry.name.startswith(_CAMPAIGN_PREFIX) and entry.is_dir(follow_symlinks=False):
            yield entry.name[len(_CAMPAIGN_PREFIX) :], Path(entry.path)


def list_sources(root: Path, campaign_dir: Path) -> Manifest:
    """The campaign's measurement files as they are now: ``lstat`` of every regular
    ``measurement=<m>/data.parquet`` in a real ``measurement=<m>`` folder (symlinks skipped)."""
    out = []
    try:
        entries = list(os.scandir(campaign_dir))
    except OSError:
        return ()
    prefix = f"{campaign_dir.parent.name}/{campaign_dir.name}/"  # relative to the root
    for entry in entries:
        if not (entry.name.startswith(_MEASUREMENT_PREFIX) and entry.is_dir(follow_symlinks=False)):
            continue
        try:
            st = os.lstat(f"{entry.path}/{MEASUREMENT_FILE}")
        except OSError:
            continue
        if stat.S_ISREG(st.st_mode):
            out.append((f"{prefix}{entry.name}/{MEASUREMENT_FILE}", st.st_size, st.st_mtime_ns))
    return tuple(sorted(out))


_manifest_cache: dict[str, tuple[tuple[int, int, int], Manifest | None]] = {}
_cache_lock = threading.Lock()


def read_manifest(path: Path) -> Manifest | None:
    """The manifest stored in the compact file ``path``; None if there is no (regular) file or it
    holds no readable manifest. Cached per process by the file's (inode, size, mtime_ns)."""
    try:
        st = os.lstat(path)
    except OSError:
        return None
    if not stat.S_ISREG(st.st_mode):
        return None
    key = (st.st_ino, st.st_size, st.st_mtime_ns)
    with _cache_lock:
        cached = _manifest_cache.get(str(path))
    if cached is not None and cached[0] == key:
        return cached[1]
    manifest: Manifest | None
    try:
        meta = pq.read_metadata(path).metadata or {}
        manifest = tuple((str(p), int(s), int(t)) for p, s, t in json.loads(meta[MANIFEST_KEY]))
    except (OSError, KeyError, ValueError, TypeError, pa.ArrowException):
        manifest = None
    with _cache_lock:
        _manifest_cache[str(path)] = (key, manifest)
    return manifest


def _read_source(root: Path, relative: str) -> tuple[pa.Table, tuple[str, int, int]] | None:
    """One measurement file, opened without following a symlink; its manifest entry from the
    ``fstat`` of the open file, so the entry describes exactly the bytes read (None if it was
    removed meanwhile)."""
    try:
        fd = os.open(root / relative, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:
        return None
    with os.fdopen(fd, "rb") as fh:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            return None
        table = pq.read_table(pa.BufferReader(fh.read()))
    return table.replace_schema_metadata(None), (relative, st.st_size, st.st_mtime_ns)


def _plain_type(t: pa.DataType) -> pa.DataType:
    """The type a column is unified under: dictionary columns decoded and every string type as
    ``large_string`` (DuckDB reads all of them as VARCHAR, so nothing a view shows changes)."""
    if pa.types.is_dictionary(t):
        t = t.value_type
    if pa.types.is_string(t) or pa.types.is_large_string(t) or pa.types.is_string_view(t):
        return pa.large_string()
    return t


def compact_table(tables: Iterable[pa.Table]) -> pa.Table:
    """The rows of ``tables`` in order, columns unified by name (first appearance first; a column
    missing from a file is null there; null-typed or narrower columns widened, as DuckDB's
    ``union_by_name`` does)."""
    return pa.concat_tables([_plain(t) for t in tables], promote_options="permissive")


def _plain(table: pa.Table) -> pa.Table:
    """``table`` with its columns as :func:`compact_table` unifies them (no schema metadata)."""
    schema = pa.schema([f.with_type(_plain_type(f.type)) for f in table.schema])
    return table.cast(schema) if schema != table.schema else table


def _layout_of(schemas: list[pa.Schema], rows: list[int]) -> bytes:
    """:data:`ROWS_KEY`'s value for a compact file of sources of ``schemas`` and ``rows``: each
    source's row count and (an index into the distinct ones) its schema, as Arrow serialises it."""
    distinct: list[pa.Schema] = []
    index = []
    for schema in schemas:
        found = next((i for i, s in enumerate(distinct) if s.equals(schema, True)), None)
        if found is None:
            distinct.append(schema)
            found = len(distinct) - 1
        index.append(found)
    blobs = [base64.b64encode(s.serialize().to_pybytes()).decode() for s in distinct]
    return json.dumps({"rows": rows, "schema": index, "schemas": blobs}).encode()


Layout = dict[tuple[str, int, int | str], tuple[int, int, pa.Schema]]
"""Source -> ``(offset of its first row in the compact file, rows, its own schema)``."""


def _old_pieces(target: Path, sources: Manifest) -> tuple[pa.Table, Layout] | None:
    """The compact file ``target`` as it is (opened without following a symlink) and, for each
    of its sources also in ``sources`` (same path, size and mtime), where its rows lie in it and
    its schema (:data:`ROWS_KEY`); None when it has no layout or none of its sources is kept."""
    try:
        fd = os.open(target, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:
        return None
    try:
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                return None
            buffer = pa.BufferReader(fh.read())
        table = pq.read_table(buffer)
        meta = table.schema.metadata or {}
        old = [(str(p), int(s), int(t)) for p, s, t in json.loads(meta[MANIFEST_KEY])]
        layout = json.loads(meta[ROWS_KEY])
        rows = [int(n) for n in layout["rows"]]
        schemas = [pa.ipc.read_schema(pa.py_buffer(base64.b64decode(b))) for b in layout["schemas"]]
        of = [schemas[int(i)] for i in layout["schema"]]
    except (OSError, KeyError, IndexError, ValueError, TypeError, pa.ArrowException):
        return None
    if not len(rows) == len(of) == len(old) or sum(rows) != table.num_rows or min(rows) < 0:
        return None
    wanted, where, offset = set(sources), {}, 0
    for entry, n, schema in zip(old, rows, of, strict=True):
        if entry in wanted:
            where[entry] = (offset, n, schema)
        offset += n
    return (table.replace_schema_metadata(None), where) if where else None


def _read_all(root: Path, sources: Manifest) -> tuple[list[pa.Table], list[tuple[str, int, int]]]:
    tables, manifest = [], []
    for relative, _, _ in sources:
        read = _read_source(root, relative)
        if read is not None:
            tables.append(_plain(read[0]))
            manifest.append(read[1])
    return tables, manifest


def _read_incremental(
    root: Path, target: Path, sources: Manifest
) -> tuple[pa.Table, list[pa.Schema], list[int], list[tuple[str, int, int]]] | None:
    """The compact table of ``sources`` as :func:`compact_table` of every file gives it, the rows
    of the sources the compact file ``target`` holds unchanged sliced out of it and only the
    others read; with each source's schema and rows, and the manifest. None when that would not
    be the same table: no layout in ``target``, or the columns unified over the sources now
    (their order, their types) are not the compact file's (a source's rows in it are its own
    columns set into those)."""
    old = _old_pieces(target, sources)
    if old is None:
        return None
    table, where = old
    pieces, schemas, rows, manifest = [], [], [], []
    for entry in sources:
        if entry in where:
            offset, n, schema = where[entry]
            pieces.append(table.slice(offset, n))
        else:
            read = _read_source(root, entry[0])
            if read is None:
                continue  # removed meanwhile: as _read_all
            fresh = _plain(read[0])
            pieces.append(fresh)
            entry, n, schema = read[1], fresh.num_rows, fresh.schema
        schemas.append(schema)
        rows.append(n)
        manifest.append(entry)
    if not pieces:
        return None
    try:
        unified = pa.unify_schemas(schemas, promote_options="permissive")
    except (pa.ArrowException, TypeError, ValueError):
        return None
    if not unified.equals(table.schema, check_metadata=True):
        return None
    compact = pa.concat_tables(pieces, promote_options="permissive")
    if not compact.schema.equals(unified, check_metadata=True):
        return None
    return compact, schemas, rows, manifest


def _write_compact(
    root: Path, target: Path, sources: Manifest, artefact: str, campaign: str
) -> CompactionChange:
    """Write ``target`` from the files of ``sources`` (or remove it when there are none). A
    measurement file added or changed in a campaign of many costs one read of the old compact
    file and of that file, not of every file (:func:`_read_incremental`); the table written is
    the same."""
    if not sources:
        target.unlink(missing_ok=True)
        if campaign:
            try:
                target.parent.rmdir()  # the campaign folder, only if nothing else is left in it
            except OSError:
                pass
        return CompactionChange(artefact, campaign, target, "removed", 0, 0)
    read = _read_incremental(root, target, sources) if campaign else None
    if read is not None:
        table, schemas, rows, manifest = read
    else:
        tables, manifest = _read_all(root, sources)
        if not tables:
            return _write_compact(root, target, (), artefact, campaign)
        table = compact_table(tables)
        schemas, rows = [t.schema for t in tables], [t.num_rows for t in tables]
    meta = {MANIFEST_KEY: json.dumps(manifest).encode()}
    if campaign:  # where each source's rows are, for the next rewrite
        meta[ROWS_KEY] = _layout_of(schemas, rows)
    table = table.replace_schema_metadata(meta)
    write_parquet_atomic(table, target)
    st = os.lstat(target)
    with _cache_lock:  # the next refresh in this process need not read the footer back
        _manifest_cache[str(target)] = (
            (st.st_ino, st.st_size, st.st_mtime_ns),
            tuple(manifest),
        )
    return CompactionChange(artefact, campaign, target, "written", len(manifest), table.num_rows)


def _stale(target: Path, sources: Manifest) -> bool:
    if not sources:
        return os.path.lexists(target)
    return read_manifest(target) != sources


def _campaign_compacts(root: Path, artefact_dir: Path) -> Manifest:
    """The artefact's per-campaign compact files as they are now (``lstat``, regular files only),
    in the order DuckDB's glob lists them."""
    out = []
    for _, folder in _campaign_dirs(artefact_dir):
        path = folder / COMPACT_FILE
        try:
            st = os.lstat(path)
        except OSError:
            continue
        if stat.S_ISREG(st.st_mode):
            relative = f"{artefact_dir.name}/{folder.name}/{COMPACT_FILE}"
            out.append((relative, st.st_size, st.st_mtime_ns))
    return tuple(out)


def refresh_compacted_unlocked(
    root: Path, campaigns: Iterable[str] | None = None, artefacts: Iterable[str] = COMPACTED
) -> list[CompactionChange]:
    """:func:`refresh_compacted` for a caller that holds :func:`warehouse_lock` already."""
    root = Path(root)
    wanted = None if campaigns is None else sorted({c for c in campaigns if safe_campaign(c)})
    jobs = []
    for artefact in artefacts:
        artefact_dir = root / artefact
        if artefact not in COMPACTED or not _real_dir(artefact_dir):
            continue
        if wanted is None:
            folders = list(_campaign_dirs(artefact_dir))
        else:
            folders = [
                (c, artefact_dir / f"{_CAMPAIGN_PREFIX}{c}")
                for c in wanted
                if _real_dir(artefact_dir / f"{_CAMPAIGN_PREFIX}{c}")
            ]
        for campaign, folder in folders:
            sources = list_sources(root, folder)
            if _stale(folder / COMPACT_FILE, sources):
                jobs.append((folder / COMPACT_FILE, sources, artefact, campaign))
    # campaigns are independent: overlap them (the Parquet codecs release the GIL)
    workers = max(1, min(COMPACTION_WORKERS, len(jobs)))
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="compaction") as pool:
        changes = list(pool.map(lambda job: _write_compact(root, *job), jobs))
    for artefact in artefacts:
        artefact_dir = root / artefact
        if artefact not in MERGED or not _real_dir(artefact_dir):
            continue
        sources = _campaign_compacts(root, artefact_dir)
        target = artefact_dir / MERGED_FILE
        if _stale(target, sources):
            changes.append(_write_compact(root, target, sources, artefact, ""))
    return changes


def refresh_compacted(
    warehouse_root: str | os.PathLike[str],
    campaigns: Iterable[str] | None = None,
    *,
    artefacts: Iterable[str] = COMPACTED,
) -> list[CompactionChange]:
    """Bring the compact files of ``campaigns`` (every campaign found when None) up to date with
    their measurement files, under the warehouse lock; returns what was rewritten or removed
    (empty when nothing had changed, which costs only ``stat`` calls).

    Call it after writing or removing any measurement file of a compacted artefact, with the
    campaigns touched, e.g. ``refresh_compacted(settings.warehouse, campaigns={"c1"})``. An
    object-store warehouse (``s3://...``) gets the same compact files
    (:func:`refresh_object_store`)."""
    root = local_path(warehouse_root)
    if root is None:
        return refresh_object_store(str(warehouse_root), campaigns, artefacts)
    if not root.is_dir():
        return []
    with warehouse_lock(root):
        return refresh_compacted_unlocked(root, campaigns, artefacts)


def view_files(root: Path, artefact: str) -> str | None:
    """What the view of ``artefact`` reads, as a path or glob: the merged file of a
    :data:`MERGED` artefact, else the campaigns' compact files of a :data:`COMPACTED` one; None
    when it has neither (the view then globs the measurement files)."""
    artefact_dir = root / artefact
    if artefact not in COMPACTED or not _real_dir(artefact_dir):
        return None
    if artefact in MERGED and stat.S_ISREG(_lstat_mode(artefact_dir / MERGED_FILE)):
        return str(artefact_dir / MERGED_FILE)
    if _campaign_compacts(root, artefact_dir):
        return str(artefact_dir / f"{_CAMPAIGN_PREFIX}*" / COMPACT_FILE)
    return None


def read_compacted(warehouse: str, artefact: str) -> pl.DataFrame | None:
    """Every row of ``artefact`` (None if it has none), as
    :func:`assets.storage.files.read_artefact` gives it, but for a compacted artefact of a local
    warehouse from its compact files (refreshed first): one or tens of files, not thousands (on
    an object store too: :func:`refresh_object_store`)."""
    root = local_path(warehouse)
    if root is None and artefact in COMPACTED:
        return _read_store_compacted(str(warehouse), artefact)
    if artefact not in COMPACTED or root is None or not _real_dir(root / artefact):
        return read_artefact(warehouse, artefact)
    refresh_compacted(root, artefacts=(artefact,))
    merged = root / artefact / MERGED_FILE
    if artefact in MERGED and stat.S_ISREG(_lstat_mode(merged)):
        return pl.read_parquet(merged)
    files = [root / relative for relative, _, _ in _campaign_compacts(root, root / artefact)]
    frames = [pl.read_parquet(f) for f in files]
    return pl.concat(frames, how="diagonal_relaxed") if frames else None


def _lstat_mode(path: Path) -> int:
    try:
        return os.lstat(path).st_mode
    except OSError:
        return 0


# --- a warehouse on an object store (the module docstring's last paragraph) ----------------------

StoreEntry = tuple[int, str, float]
"""``(size, version, modified as POSIX seconds)`` of one object (0.0 when the store gives none)."""
Listing = dict[str, StoreEntry]
"""An object-store warehouse's objects by path relative to its root."""

_store_manifests: dict[tuple[str, int, str], Manifest | None] = {}


def _version(info: dict) -> str:
    for key in ("ETag", "etag", "generation", "md5Hash", "mtime", "LastModified", "updated"):
        if info.get(key):
            return str(info[key])
    return ""


def _modified(info: dict) -> float:
    for key in ("LastModified", "mtime", "updated", "created"):
        stamp = info.get(key)
        if isinstance(stamp, datetime):
            return stamp.timestamp()
        if isinstance(stamp, int | float):
            return float(stamp)
    return 0.0


def object_listing(uri: str, folders: Iterable[str] = ("",)) -> Listing:
    """The objects under ``folders`` (relative to warehouse ``uri``; ``""`` is all of it), listed
    afresh (the filesystem's cached listing dropped: another process may have written since)."""
    base = UPath(uri)
    fs, prefix = base.fs, base.path.rstrip("/")
    fs.invalidate_cache(prefix)
    out: Listing = {}
    for folder in folders:
        where = f"{prefix}/{folder}".rstrip("/")
        found: dict[str, dict] = fs.find(where, detail=True)  # type: ignore[assignment]
        for key, info in found.items():
            if info.get("type", "file") == "file":
                relative = str(key)[len(prefix) :].strip("/")
                out[relative] = (int(info.get("size") or 0), _version(info), _modified(info))
    return out


def _store_sources(listing: Listing, artefact: str) -> dict[str, Manifest]:
    """Per campaign, its measurement files of ``artefact`` as listed, sorted by path."""
    out: dict[str, list[tuple[str, int, str]]] = {}
    for relative, (size, version, _) in listing.items():
        parts = relative.split("/")
        if (
            len(parts) == 4
            and parts[0] == artefact
            and parts[1].startswith(_CAMPAIGN_PREFIX)
            and parts[2].startswith(_MEASUREMENT_PREFIX)
            and parts[3] == MEASUREMENT_FILE
        ):
            out.setdefault(parts[1][len(_CAMPAIGN_PREFIX) :], []).append((relative, size, version))
    return {campaign: tuple(sorted(files)) for campaign, files in out.items()}


def _store_compacts(listing: Listing, artefact: str) -> dict[str, str]:
    """Campaign -> path of its compact file of ``artefact``, as listed."""
    out = {}
    for relative in listing:
        parts = relative.split("/")
        if (
            len(parts) == 3
            and parts[0] == artefact
            and parts[1].startswith(_CAMPAIGN_PREFIX)
            and parts[2] == COMPACT_FILE
        ):
            out[parts[1][len(_CAMPAIGN_PREFIX) :]] = relative
    return out


def _store_manifest(base: UPath, relative: str, entry: StoreEntry) -> Manifest | None:
    """The manifest of the compact object ``relative`` (its Parquet footer), cached per process
    by (path, size, version)."""
    key = (f"{base.path.rstrip('/')}/{relative}", entry[0], entry[1])
    with _cache_lock:
        if key in _store_manifests:
            return _store_manifests[key]
    manifest: Manifest | None
    try:
        with (base / relative).open("rb") as fh:
            meta = pq.read_metadata(fh).metadata or {}
        manifest = tuple((str(p), int(s), str(t)) for p, s, t in json.loads(meta[MANIFEST_KEY]))
    except (OSError, KeyError, ValueError, TypeError, pa.ArrowException):
        manifest = None
    with _cache_lock:
        _store_manifests[key] = manifest
    return manifest


def _store_stale(base: UPath, listing: Listing, relative: str, sources: Manifest) -> bool:
    if not sources:
        return relative in listing
    entry = listing.get(relative)
    return entry is None or _store_manifest(base, relative, entry) != sources


def _write_store_compact(
    base: UPath, listing: Listing, relative: str, sources: Manifest, artefact: str, campaign: str
) -> CompactionChange:
    """Write the compact object ``relative`` from the objects of ``sources`` (fetched at once), or
    remove it when there are none; ``listing`` is brought up to date for it."""
    target = base / relative
    fs, prefix = base.fs, base.path.rstrip("/")
    blobs: dict[str, bytes] = (
        fs.cat([f"{prefix}/{p}" for p, _, _ in sources], on_error="omit") if sources else {}  # type: ignore[assignment]
    )
    tables, manifest = [], []
    for entry in sources:
        data = blobs.get(f"{prefix}/{entry[0]}")
        if isinstance(data, bytes):  # the listed version or a newer one (the next refresh sees)
            tables.append(pq.read_table(pa.BufferReader(data)).replace_schema_metadata(None))
            manifest.append(entry)
    if not tables:
        if relative in listing:
            target.unlink(missing_ok=True)
            listing.pop(relative, None)
        return CompactionChange(artefact, campaign, target, "removed", 0, 0)
    table = compact_table(tables)
    table = table.replace_schema_metadata({MANIFEST_KEY: json.dumps(manifest).encode()})
    write_parquet_atomic(table, target)
    info = fs.info(f"{prefix}/{relative}")
    listing[relative] = (int(info.get("size") or 0), _version(info), _modified(info))
    with _cache_lock:  # the next refresh in this process need not read the footer back
        _store_manifests[(f"{prefix}/{relative}", *listing[relative][:2])] = tuple(manifest)
    return CompactionChange(artefact, campaign, target, "written", len(manifest), table.num_rows)


def refresh_object_store(
    uri: str,
    campaigns: Iterable[str] | None = None,
    artefacts: Iterable[str] = COMPACTED,
    listing: Listing | None = None,
) -> list[CompactionChange]:
    """:func:`refresh_compacted` for an object-store warehouse ``uri``: the compact files of
    ``campaigns`` (every campaign listed when None) brought up to date, then the merged files.
    ``listing``: the warehouse's objects as listed a moment ago (it must cover ``artefacts``), kept
    up to date with what is written or removed; listed here when None."""
    base = UPath(uri)
    artefacts = [a for a in artefacts if a in COMPACTED]
    wanted = None if campaigns is None else sorted({c for c in campaigns if safe_campaign(c)})
    if listing is None:
        if wanted is None:
            listing = object_listing(uri, artefacts)
        else:  # the campaigns touched; a merged artefact's compact files of every campaign
            folders = [a for a in artefacts if a in MERGED]
            folders += [
                f"{a}/{_CAMPAIGN_PREFIX}{c}" for a in artefacts if a not in MERGED for c in wanted
            ]
            listing = object_listing(uri, folders)
    jobs = []
    for artefact in artefacts:
        sources = _store_sources(listing, artefact)
        compacts = _store_compacts(listing, artefact)
        for campaign in sorted(set(sources) | set(compacts)):
            if wanted is not None and campaign not in wanted:
                continue
            relative = f"{artefact}/{_CAMPAIGN_PREFIX}{campaign}/{COMPACT_FILE}"
            if _store_stale(base, listing, relative, sources.get(campaign, ())):
                jobs.append((relative, sources.get(campaign, ()), artefact, campaign))
    workers = max(1, min(COMPACTION_WORKERS, len(jobs)))
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="compaction") as pool:
        changes = list(pool.map(lambda job: _write_store_compact(base, listing, *job), jobs))
    for artefact in artefacts:
        if artefact not in MERGED:
            continue
        compacts = _store_compacts(listing, artefact)
        sources = tuple(sorted((p, listing[p][0], listing[p][1]) for p in compacts.values()))
        relative = f"{artefact}/{MERGED_FILE}"
        if _store_stale(base, listing, relative, sources):
            changes.append(_write_store_compact(base, listing, relative, sources, artefact, ""))
    return changes


def store_view_files(listing: Listing, artefact: str) -> str | None:
    """:func:`view_files` for an object-store warehouse, relative to its root, from a listing
    alone (no object read): the merged file, else the campaigns' compact files, when they cover
    every campaign of the artefact's measurement files and none of those is newer than its
    compact file (a measurement written since the last refresh); else None (the view then reads
    the measurement files)."""
    if artefact not in COMPACTED:
        return None
    sources, compacts = _store_sources(listing, artefact), _store_compacts(listing, artefact)
    if not compacts or set(compacts) != set(sources):
        return None
    for campaign, files in sources.items():
        if max(listing[p][2] for p, _, _ in files) > listing[compacts[campaign]][2]:
            return None
    merged = f"{artefact}/{MERGED_FILE}"
    if artefact in MERGED and merged in listing:
        if listing[merged][2] >= max(listing[p][2] for p in compacts.values()):
            return merged
    return f"{artefact}/{_CAMPAIGN_PREFIX}*/{COMPACT_FILE}"


def _read_store_compacted(uri: str, artefact: str) -> pl.DataFrame | None:
    """:func:`read_compacted` on an object store."""
    listing = object_listing(uri, (artefact,))
    refresh_object_store(uri, artefacts=(artefact,), listing=listing)
    files = store_view_files(listing, artefact)
    if files is None:
        return read_artefact(uri, artefact)
    base = UPath(uri)
    if files.endswith(MERGED_FILE):
        return read_parquet(base / files)
    compacts = _store_compacts(listing, artefact)
    frames = [read_parquet(base / compacts[c]) for c in sorted(compacts, key=lambda c: c + "/")]
    return pl.concat(frames, how="diagonal_relaxed") if frames else None
