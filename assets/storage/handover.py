"""The hand-over cache: a per-measurement step of a run reads back what the step before wrote (a
1 M-sample capture, a 1.2 M-row trace table). :func:`assets.storage.files.write_partition` keeps what
it wrote here, bounded by ``CYCLEBENCH_HANDOVER_MB``, and :func:`~assets.storage.files.read_partition`
serves it while the file on disk is still the one written (same size, mtime and inode); anything else
is read from the file. Other processes (multiprocess or dask steps, the UI) always read the file.
No Dagster here."""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from pathlib import Path

import pyarrow as pa

from assets import environment


def _default_handover_bytes() -> int:
    """``CYCLEBENCH_HANDOVER_MB`` (a number >= 0) if set, else a quarter of the machine's memory, at most 4 GiB."""
    if environment.value("CYCLEBENCH_HANDOVER_MB"):
        return int(environment.number("CYCLEBENCH_HANDOVER_MB") * 1024**2)
    try:
        physical = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        physical = 4 * 1024**3
    return min(physical // 4, 4 * 1024**3)


def table_bytes(table: pa.Table) -> int:
    """Memory held by ``table``'s buffers, each shared buffer counted once (the constant columns of
    ``assets.per_measurement.constant_column`` share their index buffer)."""
    seen: dict[int, int] = {}
    for column in table.columns:
        for chunk in column.chunks:
            for array in (chunk, getattr(chunk, "dictionary", None)):
                if array is None:
                    continue
                for buf in array.buffers():
                    if buf is not None:
                        seen[buf.address] = buf.size
    return sum(seen.values())


class HandOverCache:
    """Tables this process wrote to local warehouse files, for the steps that read them back:
    least recently used first out, at most ``max_bytes``; an entry is served only while the file's
    (size, mtime_ns, inode) is what it was right after the write, so a file replaced or removed by
    anybody else is read from disk. Thread-safe (the bench steps write from worker threads)."""

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self._entries: OrderedDict[str, tuple[tuple[int, int, int], pa.Table, int]] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    @staticmethod
    def _stamp(path: Path) -> tuple[int, int, int] | None:
        try:
            st = path.stat()
        except OSError:
            return None
        return (st.st_size, st.st_mtime_ns, st.st_ino)

    def put(self, path: Path, table: pa.Table) -> None:
        size = table_bytes(table)
        stamp = self._stamp(path)
        with self._lock:
            self._drop(str(path))
            if stamp is None or size > self.max_bytes:
                return
            self._entries[str(path)] = (stamp, table, size)
            self._bytes += size
            while self._bytes > self.max_bytes:
                self._drop(next(iter(self._entries)))

    def get(self, path: Path) -> pa.Table | None:
        stamp = self._stamp(path)
        with self._lock:
            entry = self._entries.get(str(path))
            if entry is None or entry[0] != stamp:
                if entry is not None:
                    self._drop(str(path))
                self.misses += 1
                return None
            self._entries.move_to_end(str(path))
            self.hits += 1
            return entry[1]

    def _drop(self, key: str) -> None:
        entry = self._entries.pop(key, None)
        if entry is not None:
            self._bytes -= entry[2]

    def clear(self) -> None:
        with self._lock:
            self._entries.clear()
            self._bytes = 0


HAND_OVER = HandOverCache(_default_handover_bytes())
