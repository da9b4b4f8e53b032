"""A warehouse that heals: find the Parquet files that cannot be read, set them aside, and let the
next run write them again from the landing.

Every warehouse file is written to a temporary name, flushed (fsync) and renamed
(:func:`assets.storage.files.atomic_path`), so a killed writer leaves the old file or the new one.
What remains is damage from outside: a disk or copy that truncated a file, flipped bytes, a file
edited by hand. A damaged file must not stop every later run (``rebuild_views`` failed on it with
"Parquet magic bytes not found"), and nothing may be deleted:

- :func:`damaged_files` finds them: the footer of every Parquet file (``quick``, a few ms per
  hundred files: what each ``cyclebench run`` does first), or every page of every file (``deep``:
  flipped bytes inside a page only show when it is decoded; what ``cyclebench check`` does).
- :func:`set_aside` moves each into ``<warehouse>/.damaged/<its path>`` (kept, never removed) and
  forgets the measurement's processed record when it was a per-measurement partition, so that
  ``cyclebench run`` (which processes every measurement of the landing) and ``landing_sensor``
  (which processes what is not recorded as processed) write it again from the landing. A compact
  file is rebuilt by the next view refresh (its manifest no longer matches); a drive-cycle or
  cross-fuel file by the next run of its job.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow.parquet as pq

from assets.storage.compaction import warehouse_lock
from assets.storage.processed import forget_processed

DAMAGED_DIR = ".damaged"
"""Where damaged files are kept, under the warehouse root (hidden: no view reads it)."""


@dataclass(frozen=True)
class Damaged:
    """One Parquet file that could not be read, with the reader's message."""

    path: Path
    reason: str
    deep: bool = False
    """Found by decoding every page (else by the footer alone)."""

    def measurement_key(self, root: Path) -> str | None:
        """``campaign/measurement`` of a per-measurement partition file, else None."""
        parts = self.path.relative_to(root).parts
        if (
            len(parts) == 4
            and parts[1].startswith("campaign=")
            and parts[2].startswith("measurement=")
        ):
            return f"{parts[1].removeprefix('campaign=')}/{parts[2].removeprefix('measurement=')}"
        return None


def parquet_files(root: Path) -> Iterator[Path]:
    """Every Parquet file of the warehouse, outside hidden folders (Dagster's, the damaged ones)."""
    for path in sorted(root.rglob("*.parquet")):
        relative = path.relative_to(root).parts
        if not any(part.startswith(".") for part in relative[:-1]) and path.is_file():
            yield path


def parquet_problem(path: Path, *, deep: bool) -> str | None:
    """Why ``path`` cannot be read as Parquet (the reader's message), or None. ``deep`` decodes
    every page; otherwise only the footer (schema, row groups) is read."""
    try:
        if deep:  # every page decoded, its CRC checked where the writer stored one
            pq.read_table(path, page_checksum_verification=True)
        else:
            pq.read_metadata(path)
    except FileNotFoundError:  # replaced or removed since it was listed: nothing damaged
        return None
    except Exception as exc:  # any reader failure is the file's damage
        return f"{type(exc).__name__}: {exc}".splitlines()[0][:300]
    return None


def damaged_files(root: Path, *, deep: bool = False) -> list[Damaged]:
    """The Parquet files of the warehouse at ``root`` that cannot be read (see
    :func:`parquet_problem`)."""
    found = []
    for path in parquet_files(root):
        reason = parquet_problem(path, deep=deep)
        if reason is not None:
            found.append(Damaged(path, reason, deep))
    return found


def set_aside(root: Path, damaged: list[Damaged]) -> list[str]:
    """Move each damaged file to ``<root>/.damaged/`` (a file already there gets a numbered
    name) and forget the processed record of its measurement; one line per file saying what
    happened and what writes it again. Each is read again under the lock first: a run may have
    replaced it with a good file since it was found."""
    lines = []
    with warehouse_lock(root):
        for item in damaged:
            if parquet_problem(item.path, deep=item.deep) is None:
                continue
            relative = item.path.relative_to(root)
            target = root / DAMAGED_DIR / relative
            n = 1
            while target.exists():
                target = root / DAMAGED_DIR / relative.with_name(f"{relative.stem}.{n}.parquet")
                n += 1
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.move(item.path, target)
            key = item.measurement_key(root)
            if key is not None:
                forget_processed(str(root), key)
                again = f"measurement {key} is processed again from the landing"
            elif item.path.name in ("campaign.parquet", "all_campaigns.parquet"):
                again = "the compact file is rebuilt with the views"
            else:
                again = "the next run of its job writes it again"
            lines.append(
                f"damaged file {relative} ({item.reason}) moved to "
                f"{target.relative_to(root)}; {again}"
            )
    return lines


def heal(root: Path, *, deep: bool = False, progress: Callable[[str], None] = print) -> list[str]:
    """:func:`damaged_files` then :func:`set_aside`, each line through ``progress``."""
    if not root.is_dir():
        return []
    lines = set_aside(root, damaged_files(root, deep=deep))
    for line in lines:
        progress(line)
    return lines


@dataclass
class CheckReport:
    """What :func:`check_warehouse` found: files read, files set aside, views that answer and
    views that do not (with the reason)."""

    files: int = 0
    set_aside: list[str] = field(default_factory=list)
    views_ok: list[str] = field(default_factory=list)
    views_failed: dict[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """Everything readable now (a file set aside is repaired: its job writes it again)."""
        return not self.views_failed


def check_warehouse(root: Path, *, progress: Callable[[str], None] = print) -> CheckReport:
    """``cyclebench check``: decode every page of every Parquet file (:func:`damaged_files`,
    deep), set the damaged ones aside (:func:`set_aside`), rebuild the views and count the rows of
    each; a view that still fails is reported with DuckDB's message."""
    from assets.storage import views as warehouse_views

    report = CheckReport(files=sum(1 for _ in parquet_files(root)))
    report.set_aside = heal(root, deep=True, progress=progress)
    warehouse_views.rebuild_views(root)
    con = warehouse_views.connect_read_only(root)
    try:
        names = [
            r[0]
            for r in con.sql("SELECT view_name FROM duckdb_views() WHERE NOT internal").fetchall()
        ]
        for name in sorted(names):
            try:
                con.sql(f'SELECT count(*) FROM "{name}"').fetchall()
                report.views_ok.append(name)
            except Exception as exc:
                report.views_failed[name] = str(exc).splitlines()[0][:300]
    finally:
        con.close()
    return report
