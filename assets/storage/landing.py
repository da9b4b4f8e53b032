"""The landing folder seen from the warehouse: which measurements exist (their keys
``<campaign>/<measurement>``), how a key maps to its files without ever leaving the landing folder,
and the record of measurements set aside with their reason. No Dagster here: the dynamic partitions
are registered from these keys by :func:`assets.partitions.register_measurements`."""

from __future__ import annotations

import hashlib
import json
import os
import re
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Collection
from pathlib import Path

import polars as pl
from upath import UPath

from assets.storage.compaction import refresh_compacted
from assets.storage.files import PARQUET_FILE, partition_folder, write_bytes_atomic
from pipelines.bench.campaign_schema import name_problem
from pipelines.bench.contract import (
    PRESSURE_FILE_NAMES,
    Campaign,
    Measurement,
    read_campaign,
    read_measurement,
)
from pipelines.core.errors import BenchDataError

NAME = re.compile(r"^[A-Za-z0-9._-]+$")
REJECTIONS_DIR = ".rejections"
PROCESSED_DIR = ".processed"
CAMPAIGN_FIGURE = re.compile(
    r"fig10_[A-Za-z0-9.-]+|fig1[1-4]_[a-z0-9]+|sr_measured_vs_nominal|fig_op_selection_error"
    r"|energy_balance"
)
"""What follows ``<campaign>_`` in the name of a campaign report's figure (``figures/``)."""


def measurement_key(campaign: str, measurement: str) -> str:
    """The key of a measurement (and its Dagster partition): ``<campaign>/<measurement>``."""
    return f"{campaign}/{measurement}"


def split_measurement_key(key: str) -> tuple[str, str]:
    campaign, _, measurement = key.partition("/")
    if not campaign or not measurement or "/" in measurement:
        raise ValueError(f"partition key {key!r} is not <campaign>/<measurement>")
    return campaign, measurement


def safe_name(name: str) -> bool:
    """docs/bench_data.md names: ``[A-Za-z0-9._-]+``, and never ``..`` (so never a path of its own),
    at most ``MAX_NAME_CHARS`` long (so every warehouse path derived from it fits)."""
    return bool(NAME.match(name)) and name_problem(name, "") is None


def measurement_dir(landing: Path, key: str) -> tuple[Path, Path]:
    """``<campaign>/<measurement>`` -> (campaign dir, measurement dir), refusing names outside the
    contract before they are joined to any path."""
    campaign, measurement = split_measurement_key(key)
    for what, name in (("campaign", campaign), ("measurement", measurement)):
        if (problem := name_problem(name, what)) is not None:
            raise BenchDataError(landing / key, *problem)
    return landing / campaign, landing / campaign / measurement


class _ParsedCache:
    """Parsed TOML files kept while the files are unchanged: every step of a run (and its checks)
    asks for the same measurement's ``Campaign`` and ``Measurement``, which are parsed and
    validated once. An entry is served while the folder and its TOML file are the ones parsed
    (the folder's and the file's inode, size and mtime, and the file's content hash: a file
    replaced within the same mtime tick with the same size is caught by its content); a refusal
    (``BenchDataError``) is never kept, so it is raised again each time, as the reader raises
    it. Bounded (oldest out first); safe to share between the threads of a step."""

    def __init__(self, size: int = 4096) -> None:
        self._size = size
        self._lock = threading.Lock()
        self._entries: OrderedDict[tuple[str, str], tuple[tuple, object]] = OrderedDict()

    @staticmethod
    def _identity(folder: Path, toml: Path) -> tuple | None:
        try:
            d, f = folder.stat(), toml.stat()
            digest = hashlib.blake2b(toml.read_bytes(), digest_size=16).digest()
        except OSError:
            return None
        return (d.st_ino, d.st_mtime_ns, f.st_ino, f.st_size, f.st_mtime_ns, digest)

    def get(self, kind: str, folder: Path, toml: Path, parse: Callable[[], object]) -> object:
        stamp = self._identity(folder, toml)
        slot = (kind, str(folder))
        if stamp is not None:
            with self._lock:
                held = self._entries.get(slot)
                if held is not None and held[0] == stamp:
                    self._entries.move_to_end(slot)
                    return held[1]
        value = parse()  # a refusal raises here and is not kept
        if stamp is not None:
            with self._lock:
                self._entries[slot] = (stamp, value)
                self._entries.move_to_end(slot)
                while len(self._entries) > self._size:
                    self._entries.popitem(last=False)
        return value

    def clear(self) -> None:
        with self._lock:
            self._entries.clear()


PARSED = _ParsedCache()
"""The parsed campaigns and measurements of this process (:func:`load_measurement`)."""


def load_campaign(campaign_dir: Path) -> Campaign:
    """``read_campaign(campaign_dir)``, parsed once while ``campaign.toml`` is unchanged."""
    campaign_dir = Path(campaign_dir)
    return PARSED.get(  # type: ignore[return-value]
        "campaign",
        campaign_dir,
        campaign_dir / "campaign.toml",
        lambda: read_campaign(campaign_dir),
    )


def load_measurement(landing: Path, key: str) -> tuple[Campaign, Measurement]:
    """The parsed ``campaign.toml`` and ``measurement.toml`` of ``key`` (``read_campaign`` and
    ``read_measurement``), each parsed once while its file and folder are unchanged: the
    measurement's folder lists its pressure file and logs, so a file added or removed there
    (which changes the folder's mtime) parses it again."""
    campaign_dir, mdir = measurement_dir(landing, key)
    campaign = load_campaign(campaign_dir)

    def parse() -> tuple[Campaign, Measurement]:
        return campaign, read_measurement(mdir, campaign)

    parsed: tuple[Campaign, Measurement] = PARSED.get(  # type: ignore[assignment]
        f"measurement:{id(campaign)}", mdir, mdir / "measurement.toml", parse
    )
    if parsed[0] is not campaign:  # the campaign was parsed again since
        parsed = parse()
    return parsed


def _entry_problem(path: Path, what: str) -> str | None:
    """Why an entry that is there cannot be read as the regular file (or folder) the contract
    asks for, as ``"<rule>: <detail>"``; None when it can (or is simply absent)."""
    if not os.path.lexists(path):
        return None
    if path.is_symlink() and not path.exists():
        return (
            f"dangling-symlink: {what} {path.name} is a symbolic link to {os.readlink(path)}, "
            "which does not exist; copy the data in instead"
        )
    want_dir = what.endswith("folder")
    if (path.is_dir() if want_dir else path.is_file()) is False:
        kind = "folder" if want_dir else "regular file"
        return (
            f"not-a-regular-file: {what} {path.name} is not a {kind} (a FIFO, socket, device or "
            f"{'file' if want_dir else 'folder'}); replace it by the {kind} the bench writes"
        )
    return None


def landing_keys(landing: Path) -> tuple[list[str], list[tuple[str, str]]]:
    """Complete measurements in the landing folder as partition keys, and the entries refused
    before any file is read (key-like label ``<campaign>/<measurement>``, ``"<rule>: <reason>"``)
    — those are never registered: names outside the contract (``invalid-name``), campaign folders
    whose names differ only in letter case (``duplicate-name``), a campaign folder with complete
    measurements but no ``campaign.toml`` (``missing-file``), dangling symbolic links
    (``dangling-symlink``) and a ``measurement.toml``, ``campaign.toml`` or pressure file that is
    a FIFO, socket or folder (``not-a-regular-file``). A measurement folder that is still being
    written (no ``measurement.toml`` or no pressure file yet) is neither."""
    keys: list[str] = []
    refused: list[tuple[str, str]] = []
    landing = Path(landing)
    if not landing.is_dir():
        return keys, refused
    entries = sorted(landing.iterdir())
    folded: dict[str, list[str]] = {}
    for p in entries:
        if p.is_dir():
            folded.setdefault(p.name.casefold(), []).append(p.name)
    for cdir in entries:
        if not cdir.is_dir():
            problem = _entry_problem(cdir, "campaign folder")
            if problem and problem.startswith("dangling-symlink"):
                refused.append((f"{cdir.name}/", problem))
            continue  # a file beside the campaigns (a README) is not a campaign
        campaign_problem = None
        twins = [n for n in folded[cdir.name.casefold()] if n != cdir.name]
        campaign_toml = cdir / "campaign.toml"
        if twins:
            campaign_problem = (
                f"duplicate-name: campaign name {cdir.name!r} is also written as {twins} in "
                f"{landing}; keep one folder per name"
            )
        elif not campaign_toml.is_file():
            campaign_problem = _entry_problem(campaign_toml, "campaign file") or (
                f"missing-file: {campaign_toml} is absent; every campaign folder needs its "
                "campaign.toml (docs/bench_data.md)"
            )
        for mdir in sorted(cdir.iterdir()):
            label = f"{cdir.name}/{mdir.name}"
            if not mdir.is_dir():
                if mdir == campaign_toml:
                    continue  # judged above, for the whole campaign
                problem = _entry_problem(mdir, "measurement folder")
                if problem and problem.startswith("dangling-symlink"):
                    refused.append((label, problem))
                continue  # extra files in a campaign folder are ignored
            toml_problem = _entry_problem(mdir / "measurement.toml", "measurement file")
            pressure_problems = [
                _entry_problem(mdir / n, "pressure file") for n in PRESSURE_FILE_NAMES
            ]
            pressure = [n for n in PRESSURE_FILE_NAMES if (mdir / n).is_file()]
            complete = (mdir / "measurement.toml").is_file() and bool(pressure)
            problem = toml_problem or (
                next((p for p in pressure_problems if p), None)
                if (mdir / "measurement.toml").is_file()
                else None
            )
            if not (complete or problem):
                continue  # still being written
            named = name_problem(cdir.name, "campaign") or name_problem(mdir.name, "measurement")
            if named is not None:
                problem = (
                    "invalid-name: names must match [A-Za-z0-9._-]+ without '..'"
                    if named[0] == "invalid-name"
                    else ": ".join(named)
                )
            problem = problem or campaign_problem
            if problem:
                refused.append((label, problem))
            else:
                keys.append(measurement_key(cdir.name, mdir.name))
    return keys, refused


# ------------------------------------------------------------------------------ rejections


def _rejection_path(warehouse: str, key: str) -> UPath:
    """``<warehouse>/.rejections/<hash of key>.json``: a local folder or an object-store prefix."""
    name = hashlib.sha1(key.encode()).hexdigest()[:16] + ".json"
    return UPath(warehouse) / REJECTIONS_DIR / name


def processed_record_path(warehouse: str, key: str) -> UPath:
    """``<warehouse>/.processed/<hash of key>.json``: the files a bench run took for ``key``
    (:mod:`assets.storage.processed`)."""
    name = hashlib.sha1(key.encode()).hexdigest()[:16] + ".json"
    return UPath(warehouse) / PROCESSED_DIR / name


def record_rejection(warehouse: str, key: str, stage: str, error: BenchDataError) -> None:
    """Note that measurement ``key`` was set aside at ``stage`` (the files stay untouched)."""
    path = _rejection_path(warehouse, key)
    campaign, _, measurement = key.partition("/")
    record = {
        "campaign": campaign,
        "measurement": measurement,
        "stage": stage,
        "rule": error.rule,
        "file": error.path,
        "reason": str(error),
        "rejected_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    write_bytes_atomic(path, json.dumps(record).encode())


def read_rejection(warehouse: str, key: str) -> dict[str, str] | None:
    """The set-aside record of ``key`` (campaign, measurement, stage, rule, file, reason,
    rejected_at), or None."""
    path = _rejection_path(warehouse, key)
    try:
        return json.loads(path.read_text()) if path.exists() else None
    except (OSError, ValueError):
        return None


def purge_measurement(warehouse: str, key: str) -> list[str]:
    """Remove every per-measurement artefact's partition of ``key`` from the warehouse (never a
    landing file): a measurement set aside at any stage leaves no rows behind, so the warehouse
    holds exactly what it held before it landed, and later stages skip it (upstream missing).
    Returns the artefacts a partition was removed from."""
    campaign, _, measurement = key.partition("/")
    if not (safe_name(campaign) and safe_name(measurement)):
        return []  # never a path outside the artefact folders (keys are registered names)
    root = UPath(warehouse)
    if not root.exists():
        return []
    removed = []
    for artefact in sorted(p for p in root.iterdir() if p.is_dir()):
        if not safe_name(artefact.name) or artefact.name.startswith("."):
            continue
        folder = artefact / partition_folder(key)
        target = folder / PARQUET_FILE
        if target.exists():
            target.unlink()
            removed.append(artefact.name)
            try:
                folder.rmdir()
            except OSError:
                pass
    if removed:
        refresh_compacted(warehouse, campaigns={campaign})
    return removed


def clear_rejection(warehouse: str, key: str) -> None:
    path = _rejection_path(warehouse, key)
    if path.exists():
        path.unlink()


# ------------------------------------------------------------------------------ following the landing


def warehouse_keys(warehouse: str) -> set[str]:
    """Every measurement key that has a partition file in some per-measurement artefact of the
    warehouse (``<artefact>/campaign=<c>/measurement=<m>/data.parquet``), whatever the Dagster
    instance remembers: the files are what the views read."""
    root = UPath(warehouse)
    keys: set[str] = set()
    if not root.exists():
        return keys
    for artefact in root.iterdir():
        if artefact.name.startswith(".") or not safe_name(artefact.name) or not artefact.is_dir():
            continue
        for cdir in artefact.glob("campaign=*"):
            campaign = cdir.name.partition("=")[2]
            for mdir in cdir.glob("measurement=*"):
                measurement = mdir.name.partition("=")[2]
                if (
                    safe_name(campaign)
                    and safe_name(measurement)
                    and (mdir / PARQUET_FILE).exists()
                ):
                    keys.add(measurement_key(campaign, measurement))
    return keys


def removed_keys(
    warehouse: str,
    landing: Path,
    present: Collection[str],
    candidates: Collection[str] = (),
) -> tuple[list[str], list[str]]:
    """Keys in the warehouse (or in ``candidates``, e.g. the instance's partitions) that are not
    ``present`` in the landing, split into (removed while their campaign folder is still there:
    to purge, campaign folder gone: to keep). An unmounted or emptied landing has no campaign
    folders, so it never empties the warehouse."""
    stale = (warehouse_keys(warehouse) | set(candidates)) - set(present)
    purge, keep = [], []
    for key in sorted(stale):
        campaign, _ = split_measurement_key(key)
        there = safe_name(campaign) and os.path.lexists(Path(landing) / campaign)
        (purge if there else keep).append(key)
    return purge, keep


def forget_measurement(warehouse: str, key: str) -> list[str]:
    """A measurement gone from the landing: its partition files and its rejection record."""
    removed = purge_measurement(warehouse, key)
    clear_rejection(warehouse, key)
    record = processed_record_path(warehouse, key)
    if record.exists():
        record.unlink()
    return removed


def purge_campaign(warehouse: str, campaign: str) -> list[str]:
    """Remove every row of ``campaign`` from the warehouse (never a landing file): its
    measurements' partition files, rejection records, report folder and figures. Returns the
    measurement keys removed. Only on request (``cyclebench purge --campaign``, ``run --prune``):
    a campaign folder missing from the landing alone never removes anything."""
    if not safe_name(campaign):
        raise ValueError(f"campaign {campaign!r} must match [A-Za-z0-9._-]+ without '..'")
    keys = sorted(k for k in warehouse_keys(warehouse) if split_measurement_key(k)[0] == campaign)
    for key in keys:
        forget_measurement(warehouse, key)
    root = UPath(warehouse)
    folder = root / REJECTIONS_DIR
    if folder.exists():
        for p in folder.glob("*.json"):
            if json.loads(p.read_text()).get("campaign") == campaign:
                p.unlink()
    if (processed := root / PROCESSED_DIR).exists():
        for p in processed.glob("*.json"):
            if str(json.loads(p.read_text()).get("key", "")).partition("/")[0] == campaign:
                p.unlink()
    report = root / "reports" / campaign
    if report.exists():
        for p in sorted(report.rglob("*"), reverse=True):
            p.rmdir() if p.is_dir() else p.unlink()
        report.rmdir()
    figures = root / "figures"
    if figures.exists():
        # and the per-measurement cycle figures (``<campaign>_cycles_<measurement>``) of its
        # measurements (named, since a measurement name may hold ``_``), in each of a figure's
        # formats (assets/figures.py)
        cycle_figures = {f"cycles_{split_measurement_key(k)[1]}" for k in keys}
        for ext in ("png", "svg", "pdf"):
            for p in figures.glob(f"{campaign}_*.{ext}"):
                rest = p.stem[len(campaign) + 1 :]
                if CAMPAIGN_FIGURE.fullmatch(rest) or rest in cycle_figures:
                    p.unlink()
    refresh_compacted(warehouse, campaigns={campaign})
    return keys


REJECTION_SCHEMA = {
    "campaign": pl.Utf8,
    "measurement": pl.Utf8,
    "stage": pl.Utf8,
    "rule": pl.Utf8,
    "file": pl.Utf8,
    "reason": pl.Utf8,
    "rejected_at": pl.Utf8,
}


def landing_refusals(landing: Path) -> pl.DataFrame:
    """Measurements never registered because a name breaks the contract (stage ``landing``,
    rule ``invalid-name``), as rows of ``rejected_measurements``; ``rejected_at`` is the folder's
    modification time, so the same landing gives the same rows."""
    rows = []
    for label, reason in landing_keys(Path(landing))[1]:
        campaign, _, measurement = label.partition("/")
        folder = Path(landing) / campaign / measurement
        mtime = folder.lstat().st_mtime if os.path.lexists(folder) else 0.0
        rule, _, detail = reason.partition(": ")
        rows.append(
            {
                "campaign": campaign,
                "measurement": measurement,
                "stage": "landing",
                "rule": rule,
                "file": str(folder),
                "reason": f"{folder}: [{rule}] {detail}",
                "rejected_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(mtime)),
            }
        )
    return pl.DataFrame(rows, schema=REJECTION_SCHEMA)


def rejections_frame(warehouse: str, landing: Path | None = None) -> pl.DataFrame:
    """Every recorded rejection (``<warehouse>/.rejections``) plus, with ``landing``, the
    measurements refused at registration for their names."""
    schema = REJECTION_SCHEMA
    folder = UPath(warehouse) / REJECTIONS_DIR
    rows = (
        [json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))]
        if folder.exists()
        else []
    )
    if landing is not None:  # a measurement removed from the landing folder is no longer listed
        # (one of a campaign folder that is gone altogether stays, like its rows: an unmounted
        # or emptied landing removes nothing)
        rows = [
            r
            for r in rows
            if not safe_name(r["campaign"])
            or not os.path.lexists(Path(landing) / r["campaign"])
            or os.path.lexists(Path(landing) / r["campaign"] / r["measurement"])
        ]
    frame = pl.DataFrame(rows, schema=schema)
    if landing is not None:
        frame = pl.concat([frame, landing_refusals(landing)])
    return frame.sort("campaign", "measurement")
