"""Warehouse files: where an artefact's Parquet lives, and the one atomic write every writer uses.

No Dagster here: the IO manager (``assets/io_manager.py``), the bench steps, compaction, the views,
the report, the figures and the CLI all write through :func:`atomic_writer`.

- A location is a local path, a ``file://`` URI or an object-store URI (``s3://bucket/prefix``),
  as a string or a ``UPath``; :func:`local_path` tells which.
- Locally a file is written beside its target (``mkstemp`` in the same folder), flushed, fsynced,
  given the permissions of the process's umask and renamed into place with ``os.replace``: a reader
  sees the old file or the new one, never half of one, and a crash leaves at most a hidden
  ``.<name>.*.tmp`` file. On an object store one PUT is atomic already.
- Every file carries the SHA-256 of the table it holds (:func:`table_digest`, in its Parquet
  key-value metadata under :data:`DIGEST_KEY`). A per-measurement partition
  (:func:`write_partition`) that already holds the table is kept as it is
  (:func:`write_parquet_atomic` with ``keep_unchanged``): a re-run over unchanged measurements
  encodes, writes and fsyncs none of their partitions again (unpartitioned artefacts, small, are
  always written: their time says when they were last refreshed).
- Layout: unpartitioned artefact ``<warehouse>/<asset>/data.parquet``; per-measurement partitions
  (key ``<campaign>/<measurement>``) in hive folders
  ``<warehouse>/<asset>/campaign=<c>/measurement=<m>/data.parquet``.
"""

from __future__ import annotations

import hashlib
import io
import os
import re
import struct
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq
from upath import UPath

from assets.storage.handover import HAND_OVER

PARQUET_FILE = "data.parquet"
DIGEST_KEY = b"cyclebench.table_sha256"
"""The Parquet key-value metadata entry holding the SHA-256 of the file's table
(:func:`table_digest`)."""
_FILE_NAME = re.compile(r"[A-Za-z0-9._-]+")
LOCAL_PROTOCOLS = ("", "file", "local")
_UMASK = os.umask(0)
os.umask(_UMASK)


def local_path(location: object) -> Path | None:
    """The local file or folder a warehouse location names (a path, a ``file://`` URI or a local
    ``UPath``); None for an object-store location (``s3://...`` as a string or a ``UPath``)."""
    if getattr(location, "protocol", "") not in LOCAL_PROTOCOLS:
        return None
    text = str(getattr(location, "path", location))
    if "://" in text and not text.startswith("file://"):
        return None
    return Path(text.removeprefix("file://"))


@contextmanager
def atomic_path(
    target: Path, *, mode: int = 0o666, create: bool = True, durable: bool = True
) -> Iterator[Path]:
    """A fresh hidden path beside ``target`` for a writer that wants a path of its own (DuckDB,
    polars); when the block ends without an exception the file there is fsynced, given ``mode``
    masked by the umask and renamed onto ``target``; otherwise it is removed. ``create=False``
    hands over a path that does not exist yet (DuckDB creates its database file itself).
    ``durable=False`` leaves out the fsync: readers still see the old file or the new one, but
    after a power cut the file may be the old one, empty or gone (for notes whose loss only
    makes work be done again)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp = Path(name)
    if not create:
        tmp.unlink()
    try:
        yield tmp
        os.chmod(tmp, mode & ~_UMASK)  # mkstemp makes 0600; warehouse files are for reading
        if durable:
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


@contextmanager
def atomic_writer(
    location: object, *, mode: int = 0o666, durable: bool = True
) -> Iterator[IO[bytes]]:
    """A binary file handle whose contents replace ``location`` atomically when the block ends
    without an exception (and are discarded otherwise): a local file through :func:`atomic_path`
    (``durable`` as there), an object-store key in one PUT."""
    target = local_path(location)
    if target is None:
        buf = io.BytesIO()
        yield buf
        remote = location if isinstance(location, UPath) else UPath(str(location))
        remote.parent.mkdir(parents=True, exist_ok=True)
        with remote.open("wb") as fh:  # one PUT: atomic on an object store
            fh.write(buf.getvalue())
        return
    with atomic_path(target, mode=mode, durable=durable) as tmp, open(tmp, "wb") as fh:
        yield fh


def write_bytes_atomic(location: object, data: bytes, *, durable: bool = True) -> None:
    """Write ``data`` to ``location`` atomically (see :func:`atomic_writer`)."""
    with atomic_writer(location, durable=durable) as fh:
        fh.write(data)


def write_files_atomic(folder: object, files: dict[str, bytes]) -> dict[str, object]:
    """Write each ``{file name: bytes}`` into ``folder``, each atomically; returns the locations by
    file name. A name must be a plain file name (``[A-Za-z0-9._-]+``, not ``.``/``..``)."""
    base = folder if isinstance(folder, UPath) else UPath(str(folder))
    written: dict[str, object] = {}
    for name, data in files.items():
        if not _FILE_NAME.fullmatch(name) or name in (".", ".."):
            raise ValueError(f"file name {name!r} must match [A-Za-z0-9._-]+")
        target = base / name
        write_bytes_atomic(target, data)
        written[name] = local_path(target) or target
    return written


def to_arrow(obj: Any) -> pa.Table:
    if isinstance(obj, pl.DataFrame):
        return obj.to_arrow()
    if isinstance(obj, pa.Table):
        return obj
    raise TypeError(f"the warehouse stores polars DataFrames or pyarrow Tables, not {type(obj)!r}")


def parquet_options(schema: pa.Schema) -> dict[str, Any]:
    """How the warehouse encodes a table: zstd; dictionary pages for labels, delta encoding for
    integer counters, byte-stream-split floats (dictionary-encoding a high-cardinality float
    column costs time and gains nothing; the split puts the bytes of like significance together:
    a raw capture 6 % smaller and read about 2.5x faster, written no slower); no min/max
    statistics for dictionary columns (the per-measurement constants, where statistics cost half
    the column's write time and prune nothing the file's folder does not already say). No
    timestamps: same rows, same bytes. A CRC32 checksum on every page (Parquet's page header
    ``crc``), so damage inside a page is found (:mod:`assets.storage.health`) instead of read."""
    labels, counters, floats, with_statistics = [], [], [], []
    for f in schema:
        if pa.types.is_integer(f.type):
            counters.append(f.name)
        elif pa.types.is_floating(f.type):
            floats.append(f.name)
        else:
            labels.append(f.name)
        if not pa.types.is_dictionary(f.type):
            with_statistics.append(f.name)
    encoding = {name: "DELTA_BINARY_PACKED" for name in counters}
    encoding |= {name: "BYTE_STREAM_SPLIT" for name in floats}
    return {
        "compression": "zstd",
        "write_page_checksum": True,  # CRC32 per page: `cyclebench check` finds flipped bytes
        "write_statistics": with_statistics,
        "use_dictionary": labels,
        "column_encoding": encoding,
    }


class _HashSink:
    """A write-only file for Arrow's IPC writer that feeds what it is given to a hash."""

    closed = False

    def __init__(self, digest: Any) -> None:
        self.digest = digest

    def write(self, data: Any) -> int:
        self.digest.update(data)
        return len(data)

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self.closed = True


def table_digest(table: pa.Table) -> str:
    """The SHA-256 of ``table`` and of how it is encoded (pyarrow's version,
    :func:`parquet_options`): equal digests, equal tables written the same way, so the same file.
    A table of flat columns (numbers, strings, booleans, dictionaries of those: every
    per-measurement artefact) is hashed as its serialised schema (with its metadata but
    :data:`DIGEST_KEY`) and, per chunk, its length, offset, null count and buffers, each buffer
    read once: one the chunks share (the index buffer of the constant columns of
    :func:`assets.per_measurement.constant_column`) is named by its first place after that. Any
    other table is hashed as Arrow's IPC stream format lays it out. Tables equal in value but laid
    out in other chunks or buffers differ (a rewrite, never a stale file)."""
    table = _without_digest(table)
    digest = hashlib.sha256(f"pyarrow {pa.__version__} {parquet_options(table.schema)!r}".encode())
    if not all(_flat(f.type) for f in table.schema):
        with pa.ipc.new_stream(_HashSink(digest), table.schema) as writer:
            writer.write_table(table)
        return digest.hexdigest()
    schema = table.schema.serialize()
    digest.update(b"buffers;" + struct.pack("<q", schema.size))
    digest.update(schema)
    seen: dict[tuple[int, int], int] = {}
    for column in table.columns:
        digest.update(struct.pack("<q", column.num_chunks))
        for chunk in column.chunks:
            _hash_array(digest, chunk, seen)
    return digest.hexdigest()


def _flat(kind: pa.DataType) -> bool:
    """A type whose arrays are their own buffers (no child arrays): what :func:`_hash_array`
    hashes; a dictionary of such values too."""
    if pa.types.is_dictionary(kind):
        return _flat(kind.value_type)
    return not pa.types.is_nested(kind) and not isinstance(kind, pa.ExtensionType)


def _hash_array(digest: Any, array: pa.Array, seen: dict[tuple[int, int], int]) -> None:
    """Feed one flat array to ``digest``: its length, offset and null count, then each buffer
    (absent, a reference to one fed already, or its size and bytes), then its dictionary."""
    buffers = array.buffers()
    digest.update(struct.pack("<qqqq", len(array), array.offset, array.null_count, len(buffers)))
    for buf in buffers:
        if buf is None:
            digest.update(b"N")
            continue
        place = seen.get((buf.address, buf.size))
        if place is not None:
            digest.update(b"R" + struct.pack("<q", place))
            continue
        seen[(buf.address, buf.size)] = len(seen)
        digest.update(b"B" + struct.pack("<q", buf.size))
        digest.update(buf)
    if isinstance(array, pa.DictionaryArray):
        _hash_array(digest, array.dictionary, seen)


def _without_digest(table: pa.Table) -> pa.Table:
    meta = table.schema.metadata
    if not meta or DIGEST_KEY not in meta:
        return table
    return table.replace_schema_metadata({k: v for k, v in meta.items() if k != DIGEST_KEY} or None)


def stored_digest(path: Path) -> str | None:
    """The table digest in the footer of the local Parquet file ``path`` (None: no file, no
    digest, or a footer that cannot be read)."""
    try:
        meta = pq.read_metadata(path).metadata or {}
    except (OSError, pa.ArrowException):
        return None
    value = meta.get(DIGEST_KEY)
    return value.decode() if value is not None else None


def write_parquet_atomic(
    table: pa.Table, location: object, *, keep_unchanged: bool = False
) -> bool:
    """Write ``table`` to ``location`` so that readers see the old file or the new one, never
    half; with ``keep_unchanged``, a local file that already holds this table (its
    :data:`DIGEST_KEY`) is kept, not written again. True when the file was written."""
    table = _without_digest(table)
    digest = table_digest(table)
    target = local_path(location)
    if keep_unchanged and target is not None and stored_digest(target) == digest:
        return False
    meta = {**(table.schema.metadata or {}), DIGEST_KEY: digest.encode()}
    table, options = table.replace_schema_metadata(meta), parquet_options(table.schema)
    if target is not None:  # Arrow's own file writer: no Python file object, no GIL held
        with atomic_path(target) as tmp:
            pq.write_table(table, str(tmp), **options)
        return True
    with atomic_writer(location) as fh:
        pq.write_table(table, fh, **options)
    return True


def read_parquet(location: object) -> pl.DataFrame:
    """One Parquet file of the warehouse, local or on an object store."""
    if (local := local_path(location)) is not None:
        return pl.read_parquet(local)
    remote = location if isinstance(location, UPath) else UPath(str(location))
    with remote.open("rb") as fh:
        return pl.read_parquet(fh)


def partition_folder(partition_key: str) -> str:
    """``campaign/measurement`` -> ``campaign=<c>/measurement=<m>`` (hive style)."""
    parts = partition_key.split("/")
    if len(parts) == 2:
        return f"campaign={parts[0]}/measurement={parts[1]}"
    return f"partition={partition_key}"


def partition_path(warehouse: str, asset: str, partition_key: str) -> UPath:
    return UPath(warehouse) / asset / partition_folder(partition_key) / PARQUET_FILE


def store_table(location: object, frame: Any, *, keep_unchanged: bool = False) -> int:
    """The one write of a warehouse table, whoever writes it (the IO manager, a per-measurement
    step): atomic (:func:`write_parquet_atomic`, ``keep_unchanged`` as there), and kept for the
    next step of this process (:data:`assets.storage.handover.HAND_OVER`) when local; returns
    the row count."""
    table = to_arrow(frame)
    write_parquet_atomic(table, location, keep_unchanged=keep_unchanged)
    if (local := local_path(location)) is not None:
        HAND_OVER.put(local, table)
    return table.num_rows


def load_table(location: object) -> pl.DataFrame | None:
    """The one read of a warehouse table: what this process wrote there while the file is still
    that one (:data:`assets.storage.handover.HAND_OVER`), else the file; None if there is none."""
    local = local_path(location)
    if local is not None:
        if (table := HAND_OVER.get(local)) is not None:
            return pl.from_arrow(table)  # type: ignore[return-value]
        return read_parquet(local) if local.exists() else None
    remote = location if isinstance(location, UPath) else UPath(str(location))
    return read_parquet(remote) if remote.exists() else None


def write_partition(warehouse: str, asset: str, partition_key: str, frame: Any) -> int:
    """Write one partition of ``asset`` (:func:`store_table`), unless it holds this table
    already; returns the row count."""
    return store_table(partition_path(warehouse, asset, partition_key), frame, keep_unchanged=True)


def read_partition(warehouse: str, asset: str, partition_key: str) -> pl.DataFrame | None:
    """One partition of ``asset`` (:func:`load_table`), or None if it was never written (e.g.
    set aside upstream)."""
    return load_table(partition_path(warehouse, asset, partition_key))


def read_campaign_partitions(warehouse: str, asset: str, campaign: str) -> pl.DataFrame | None:
    """Every written partition of ``asset`` for one campaign, concatenated (None if none)."""
    return read_artefact(warehouse, f"{asset}/campaign={campaign}")


def read_artefact(warehouse: str, asset: str) -> pl.DataFrame | None:
    """Every written partition of ``asset`` (or its one file), concatenated; None if none."""
    root = UPath(warehouse) / asset
    if not root.exists():
        return None
    files = sorted(root.rglob(PARQUET_FILE))
    frames = [read_parquet(p) for p in files]
    return pl.concat(frames, how="diagonal_relaxed") if frames else None
