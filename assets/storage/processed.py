"""What the warehouse has already processed, and what a ``landing_sensor`` tick would start.

A measurement counts as processed only once all its results are committed. The rule, whoever
started the run (``cyclebench run`` / ``demo``, a launch from the UI, the sensor, the schedule):

- ``raw_captures``, as it takes a measurement, forgets its processed record and writes a *taking*
  record (``<warehouse>/.processed/taking/<hash of key>.json``: the fingerprint of the files as
  taken and the run's id);
- every per-measurement step of ``bench_job`` (:data:`BENCH_STEPS`) notes, once it has written
  that measurement's partitions (or set it aside), that it is done with it in that run;
- the step that finds every step done in the taking's run writes the processed record
  (``<warehouse>/.processed/<hash of key>.json``: the fingerprint, and the artefacts that hold a
  partition of the measurement), last, and removes the taking record. A measurement set aside
  is committed at once (its result is its set-aside record): it is not taken again until one
  of its files changes.

A measurement's results also read its campaign's motored recordings (the TDC, the wall-heat
calibration): the taking record, and so the processed record, keeps their digest as the run
read them (:func:`motored_state`), and a tick asks again for a measurement whose digest is not
the campaign's now, once every motored recording of the campaign is committed as it is.

What changed is decided by the names, sizes and mtimes first (the fingerprint), then by the
contents: the records keep each file's BLAKE2b hash with its inode and ctime, and a file whose
ctime or inode moved since is hashed again (:func:`content_changed`), so an edit that kept the
size and restored the mtime is seen, and a tick over settled files reads none of them.

So a run killed (or interrupted, or failed) after ``raw_captures`` leaves a taking record and no
processed record: the sensor and ``cyclebench pending`` ask for the measurement again once that
run is no longer queued or running. A processed record whose artefacts lost a partition (or, for
a record from before the artefacts were listed, one without :data:`EVERY_MEASUREMENT`) counts as
not processed either. The sensor's cursor is only a cache of this, so switching the sensor on
over a warehouse built by ``cyclebench demo`` starts nothing for what is already there; a
warehouse written before these records existed counts a measurement as processed when its
``raw_captures`` partition or its set-aside record is newer than its files.

:func:`plan_tick` is the sensor's whole decision without Dagster (``cyclebench pending`` prints
it: a dry-run tick).
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
import threading
import time
import tomllib
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from upath import UPath

from assets.storage.files import PARQUET_FILE, partition_folder, write_bytes_atomic
from assets.storage.landing import (
    PROCESSED_DIR,
    REJECTIONS_DIR,
    landing_keys,
    measurement_dir,
    processed_record_path,
    removed_keys,
    safe_name,
)
from pipelines.bench.contract import PRESSURE_FILE_NAMES


def _files(folder: Path) -> list[tuple[str, Path]]:
    """(name in the records, path) of the files a measurement's fingerprint covers: its
    campaign's ``campaign.toml`` (as ``../campaign.toml``) and the files of its folder."""
    campaign_toml = folder.parent / "campaign.toml"
    out = []
    for p in [campaign_toml, *sorted(folder.iterdir())]:
        if p.is_file():
            out.append((f"../{p.name}" if p == campaign_toml else p.name, p))
    return out


def measurement_fingerprint(folder: Path) -> tuple[str, float]:
    """(fingerprint, newest mtime) of a measurement folder: names, sizes, mtimes of its files
    and of its campaign's ``campaign.toml`` (a unit or a TDC fixed there reprocesses every
    measurement of the campaign). The fast first test; :func:`content_changed` the second."""
    entries, newest = [], 0.0
    for name, p in _files(folder):
        st = p.stat()
        entries.append(f"{name}:{st.st_size}:{st.st_mtime_ns}")
        newest = max(newest, st.st_mtime)
    return hashlib.sha256("|".join(entries).encode()).hexdigest()[:20], newest


_HASHES: dict[tuple, str] = {}
_HASHES_LOCK = threading.Lock()


def file_hash(path: Path, st: os.stat_result | None = None) -> str:
    """BLAKE2b (128 bits) of a file's bytes, kept in this process while the file's inode, size,
    mtime and ctime stay the same (so a sensor's ticks hash a file once, not every tick)."""
    st = st or path.stat()
    stamp = (str(path), st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
    with _HASHES_LOCK:
        if (held := _HASHES.get(stamp)) is not None:
            return held
    digest = hashlib.blake2b(digest_size=16)
    with path.open("rb") as f:
        while chunk := f.read(1 << 20):
            digest.update(chunk)
    value = digest.hexdigest()
    with _HASHES_LOCK:
        if len(_HASHES) > 100_000:
            _HASHES.clear()
        _HASHES[stamp] = value
    return value


def file_records(folder: Path, known: Mapping[str, list] | None = None) -> dict[str, list]:
    """``{name: [size, mtime_ns, ctime_ns, inode, content hash]}`` of the files of
    :func:`measurement_fingerprint`, as the processed record keeps them. A file whose size,
    mtime, ctime and inode are as in ``known`` (the measurement's previous record) keeps its
    recorded hash without being read, by :func:`content_changed`'s rule (every write moves the
    ctime): a run over an unchanged landing reads no file twice."""
    out: dict[str, list] = {}
    for name, p in _files(folder):
        st = p.stat()
        stamp = [st.st_size, st.st_mtime_ns, st.st_ctime_ns, st.st_ino]
        held = (known or {}).get(name)
        if isinstance(held, list) and len(held) == 5 and held[:4] == stamp:
            out[name] = [*stamp, held[4]]
        else:
            out[name] = [*stamp, file_hash(p, st)]
    return out


def content_changed(folder: Path, recorded: Mapping[str, list]) -> str | None:
    """The digest of the files' contents when one of them differs from ``recorded`` though names,
    sizes and mtimes are as recorded (an edit that restored the mtime); None when they are the
    same.

    The rule: a file whose inode and ctime are as recorded is unchanged without being read
    (every write moves the ctime, also when the mtime is set back, and nobody can set the ctime
    back); any other file is hashed and its hash compared (a copy or a restore from a backup has
    a new ctime and the same bytes: it is read once per process, then its hash is kept). So a
    tick over settled files reads none of them, and no edit goes unseen."""
    hashes, changed = [], False
    for name, p in _files(folder):
        st = p.stat()
        held = recorded.get(name)
        if (
            held is not None
            and len(held) == 5
            and (held[2], held[3])
            == (
                st.st_ctime_ns,
                st.st_ino,
            )
        ):
            hashes.append(f"{name}:{held[4]}")
            continue
        value = file_hash(p, st)
        hashes.append(f"{name}:{value}")
        changed = changed or held is None or len(held) != 5 or held[4] != value
    if not changed:
        return None
    return hashlib.sha256("|".join(hashes).encode()).hexdigest()[:12]


_MODES: dict[tuple, bool] = {}


def _is_motored(toml: Path) -> bool:
    """Whether a ``measurement.toml`` says ``mode = "motored"``, parsed once while the file is
    unchanged (one that cannot be read is not known to be motored: it is set aside on its own)."""
    try:
        st = toml.stat()
    except OSError:
        return False
    if not stat.S_ISREG(st.st_mode):
        return False  # a FIFO or a folder (refused by the landing): never opened, it would block
    stamp = (str(toml), st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
    with _HASHES_LOCK:
        held = _MODES.get(stamp)
    if held is None:
        try:
            held = tomllib.loads(toml.read_text()).get("mode") == "motored"
        except (OSError, ValueError):
            held = False
        with _HASHES_LOCK:
            if len(_MODES) > 100_000:
                _MODES.clear()
            _MODES[stamp] = held
    return held


def motored_keys(landing: Path, campaign: str) -> list[str]:
    """The keys of ``campaign``'s complete motored recordings in ``landing`` (a valid name, a
    ``measurement.toml`` with ``mode = "motored"``, a pressure file)."""
    try:
        folders = sorted(p for p in (Path(landing) / campaign).iterdir() if p.is_dir())
    except OSError:
        return []
    return [
        f"{campaign}/{p.name}"
        for p in folders
        if safe_name(p.name)
        and any((p / n).is_file() for n in PRESSURE_FILE_NAMES)
        and _is_motored(p / "measurement.toml")
    ]


UNCOMMITTED = "uncommitted"


def motored_state(
    warehouse: str,
    landing: Path,
    campaign: str,
    run_keys: Collection[str] = (),
    records: Mapping[str, dict] | None = None,
) -> tuple[str, bool]:
    """(digest, settled) of the state of ``campaign``'s motored recordings that its measurements'
    results are computed from: the campaign's TDC (``motored_tdc``) and the wall-heat scale
    fitted on the motored cycles (``wall_heat_calibration = "motored"``) read them.

    Each motored recording counts by the content hashes of its files: as committed (its
    processed record; ``records``, else read), or, for one of ``run_keys`` (taken by the same
    run, whose steps write it before any step reads it), as its files are now; one neither
    committed nor in the run counts as :data:`UNCOMMITTED`. ``settled``: every motored
    recording is committed with the files it has now (none new, changed, removed-and-uncommitted
    or in flight), so the digest is the one a run started now would record."""
    parts, settled = [], True
    for key in motored_keys(landing, campaign):
        folder = Path(landing) / key
        record = (
            records.get(key)
            if records is not None
            else _read_json(processed_record_path(warehouse, key))
        ) or {}
        files = record.get("files") if isinstance(record.get("files"), dict) else None
        if key in run_keys:
            files = file_records(folder, files)
            settled = False
        elif record.get("fingerprint") is None:
            parts.append(f"{key}={UNCOMMITTED}")
            settled = False
            continue
        elif record["fingerprint"] != measurement_fingerprint(folder)[0] or (
            files and content_changed(folder, files)
        ):
            settled = False
        token = (
            ",".join(f"{n}:{v[4]}" for n, v in sorted(files.items()) if len(v) == 5)
            if files
            else str(record.get("fingerprint"))
        )
        parts.append(f"{key}={token}")
    return hashlib.sha256("|".join(parts).encode()).hexdigest()[:16], settled


BENCH_STEPS = (
    "raw_captures",
    "motored_tdc",
    "pressure_cycles",
    "heat_release",
    "combustion_metrics",
    "cylinder_metrics",
    "emissions",
)
"""The per-measurement steps of ``bench_job`` (by the stage name they record set-asides under):
a measurement is committed once each of them is done with it in the run that took it."""
EVERY_MEASUREMENT = (
    "raw_captures",
    "pressure_cycles",
    "pressure_cycle_traces",
    "combustion_metrics",
)
"""Artefacts every measurement that is not set aside has a partition of, motored or fired: what a
processed record written before the records listed their artefacts is checked against."""
TAKING_DIR = "taking"


def _key_hash(key: str) -> str:
    return hashlib.sha1(key.encode()).hexdigest()[:16]


def _taking_path(warehouse: str, key: str, step: str | None = None) -> UPath:
    """The taking record of ``key`` (``step`` None) or the note that ``step`` is done with it."""
    name = _key_hash(key) + (".json" if step is None else f".{step}.done")
    return UPath(warehouse) / PROCESSED_DIR / TAKING_DIR / name


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def record_processed(
    warehouse: str,
    key: str,
    fingerprint: str,
    *,
    artefacts: Collection[str] | None = None,
    run_id: str | None = None,
    files: Mapping[str, list] | None = None,
    motored: str | None = None,
) -> None:
    """Note that the files of ``key`` with ``fingerprint`` (and ``files``:
    :func:`file_records`) are processed, their results in ``artefacts`` (by default: every
    artefact holding a partition of ``key`` now)."""
    if artefacts is None:
        artefacts = artefacts_of(warehouse, key)
    record = {
        "key": key,
        "fingerprint": fingerprint,
        "artefacts": sorted(artefacts),
        "files": dict(files or {}),
        "motored": motored,
        "run_id": run_id,
        "at": _now(),
    }
    write_bytes_atomic(processed_record_path(warehouse, key), json.dumps(record).encode())


def artefacts_of(warehouse: str, key: str) -> list[str]:
    """The artefacts that hold a partition of ``key`` in the warehouse."""
    root = UPath(warehouse)
    if not root.exists():
        return []
    return sorted(
        p.name
        for p in root.iterdir()
        if p.is_dir()
        and not p.name.startswith(".")
        and (p / partition_folder(key) / PARQUET_FILE).exists()
    )


def take_measurement(
    warehouse: str, landing: Path, key: str, run_id: str, run_keys: Collection[str] = ()
) -> None:
    """``raw_captures`` takes ``key`` in run ``run_id`` (over ``run_keys``): its processed record
    goes, a taking record with the fingerprint of its files as they are now, and the state of
    its campaign's motored recordings its results will be computed from
    (:func:`motored_state`), takes its place (committed by :func:`step_done` once every step is
    done with it)."""
    _, folder = measurement_dir(landing, key)
    if not folder.is_dir():
        return
    fingerprint = measurement_fingerprint(folder)[0]
    previous = _read_json(processed_record_path(warehouse, key)) or {}
    known = previous.get("files") if isinstance(previous.get("files"), dict) else None
    # as the run takes them: the hashes of what it processed
    files = file_records(folder, known)
    for step in BENCH_STEPS:
        _remove(_taking_path(warehouse, key, step))
    record = {
        "key": key,
        "fingerprint": fingerprint,
        "files": files,
        "motored": motored_state(warehouse, landing, key.partition("/")[0], set(run_keys))[0],
        "run_id": run_id,
        "at": _now(),
    }
    # not fsynced: a taking record lost to a power cut leaves the measurement uncommitted, so
    # it is taken again (as when its run dies); only the processed record commits
    write_bytes_atomic(_taking_path(warehouse, key), json.dumps(record).encode(), durable=False)
    forget_processed(warehouse, key)


def _read_json(path: UPath) -> dict | None:
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) else None


def _remove(path: UPath) -> None:
    try:
        path.unlink()
    except FileNotFoundError:
        pass


def step_done(warehouse: str, key: str, step: str, run_id: str, *, set_aside: bool = False) -> bool:
    """``step`` is done with ``key`` in run ``run_id`` (its partitions written, or the
    measurement set aside). Commits the measurement, writing its processed record last, when it
    is set aside or every step of :data:`BENCH_STEPS` is done with it in the run that took it;
    True when this call committed it. Steps of other runs (a run that did not take it: a check
    or a step launched alone from the UI) commit nothing."""
    taking = _read_json(_taking_path(warehouse, key))
    if taking is None or taking.get("run_id") != run_id:
        return False
    # a note, not fsynced: one lost to a power cut (old, empty or gone) reads as not done, so
    # the measurement is not committed and is taken again; the partitions it stands for were
    # fsynced when written, before the processed record that commits them
    write_bytes_atomic(_taking_path(warehouse, key, step), run_id.encode(), durable=False)
    if not set_aside:
        for other in BENCH_STEPS:
            try:
                if _taking_path(warehouse, key, other).read_text() != run_id:
                    return False
            except OSError:
                return False
    # every write of the measurement's results happened before this point in some step: the
    # later of two steps finishing at once sees both notes, so one of them always commits
    record_processed(
        warehouse,
        key,
        str(taking["fingerprint"]),
        artefacts=[] if set_aside else None,
        run_id=run_id,
        files=taking.get("files"),
        motored=taking.get("motored"),
    )
    forget_taking(warehouse, key)
    return True


def forget_taking(warehouse: str, key: str) -> None:
    """Remove the taking record of ``key`` and its steps' notes."""
    _remove(_taking_path(warehouse, key))
    for step in BENCH_STEPS:
        _remove(_taking_path(warehouse, key, step))


def taking_records(warehouse: str) -> dict[str, dict]:
    """``{key: taking record}`` of every measurement taken by a run that did not commit it (yet)."""
    folder = UPath(warehouse) / PROCESSED_DIR / TAKING_DIR
    out: dict[str, dict] = {}
    if not folder.exists():
        return out
    for path in folder.glob("*.json"):
        record = _read_json(path)
        if record is not None and "key" in record and "run_id" in record:
            out[str(record["key"])] = record
    return out


def forget_processed(warehouse: str, key: str) -> None:
    _remove(processed_record_path(warehouse, key))


def processed_records(warehouse: str) -> dict[str, dict]:
    """``{key: processed record}`` of every committed measurement."""
    folder = UPath(warehouse) / PROCESSED_DIR
    out: dict[str, dict] = {}
    if not folder.exists():
        return out
    for path in folder.glob("*.json"):
        record = _read_json(path)  # None: a record being replaced, or not ours: unseen
        if record is not None and "key" in record and "fingerprint" in record:
            out[str(record["key"])] = record
    return out


def processed_fingerprints(warehouse: str) -> dict[str, str]:
    """``{key: fingerprint}`` of every committed measurement."""
    return {k: str(r["fingerprint"]) for k, r in processed_records(warehouse).items()}


def present_partitions(warehouse: str, artefacts: Collection[str]) -> dict[str, set[str]]:
    """``{artefact: keys holding a partition}``, one listing per artefact folder (not one look-up
    per measurement: cheap on an object store too)."""
    root = UPath(warehouse)
    out: dict[str, set[str]] = {}
    for artefact in artefacts:
        keys: set[str] = set()
        folder = root / artefact
        if folder.exists():
            for path in folder.glob(f"campaign=*/measurement=*/{PARQUET_FILE}"):
                campaign = path.parent.parent.name.removeprefix("campaign=")
                keys.add(f"{campaign}/{path.parent.name.removeprefix('measurement=')}")
        out[artefact] = keys
    return out


def missing_results(warehouse: str, records: Mapping[str, dict]) -> dict[str, list[str]]:
    """``{key: artefacts}`` of committed measurements whose results lost a partition: the
    artefacts its record lists (:data:`EVERY_MEASUREMENT` for a record from before they were
    listed). A set-aside measurement (its set-aside record is there) has none to lose."""
    root = UPath(warehouse)
    wanted = {
        key: list(record["artefacts"]) if "artefacts" in record else list(EVERY_MEASUREMENT)
        for key, record in records.items()
    }
    present = present_partitions(warehouse, sorted({a for v in wanted.values() for a in v}))
    out: dict[str, list[str]] = {}
    for key, artefacts in wanted.items():
        lost = [a for a in artefacts if key not in present[a]]
        if lost and not (root / REJECTIONS_DIR / f"{_key_hash(key)}.json").exists():
            out[key] = lost
    return out


def _processed_before_records(warehouse: str, key: str, newest_mtime: float) -> bool:
    """A warehouse from before the records: ``raw_captures`` or a set-aside record of ``key``
    written after its newest file."""
    root = UPath(warehouse)
    rejection = root / REJECTIONS_DIR / (hashlib.sha1(key.encode()).hexdigest()[:16] + ".json")
    for path in (root / "raw_captures" / partition_folder(key) / PARQUET_FILE, rejection):
        try:
            if path.exists() and path.stat().st_mtime >= newest_mtime:
                return True
        except OSError:
            continue
    return False


@dataclass
class TickPlan:
    """What one ``landing_sensor`` tick does: ``new`` measurements (no partition yet) first, then
    ``changed`` ones (files differ from what was processed), ``motored`` ones (files as
    processed, but the campaign's motored recordings, all committed now, are not those its
    results were computed from: :func:`motored_state`), ``again`` ones (files as processed,
    results not all committed: taken by a run that is no longer queued or running, or a result's
    partition missing; each with why), ``gone`` ones (folder removed from a campaign folder that
    is still there: rows removed, cross-fuel refreshed). ``settling`` are still being written,
    ``running`` are being processed by a run in flight; ``processed`` counts those already in
    the warehouse as they are."""

    new: list[tuple[str, str]] = field(default_factory=list)
    changed: list[tuple[str, str]] = field(default_factory=list)
    motored: list[tuple[str, str]] = field(default_factory=list)
    again: list[tuple[str, str, str]] = field(default_factory=list)
    gone: list[str] = field(default_factory=list)
    settling: list[str] = field(default_factory=list)
    running: list[str] = field(default_factory=list)
    refused: list[tuple[str, str]] = field(default_factory=list)
    processed: int = 0
    cursor: dict[str, str] = field(default_factory=dict)

    def lines(self) -> list[str]:
        """The plan for a person, one line per kind of request."""

        def names(pairs: list[tuple[str, str]]) -> str:
            return ", ".join(k for k, _ in pairs)

        out = [
            f"new: {len(self.new)} measurement(s) -> one landing_job run (first; then the cross-fuel tables)"
            + (f": {names(self.new)}" if self.new else ""),
            f"changed: {len(self.changed)} -> one bench_job run each"
            + (f": {names(self.changed)}" if self.changed else ""),
            f"motored recordings of its campaign changed since: {len(self.motored)} -> one "
            "bench_job run each" + (f": {names(self.motored)}" if self.motored else ""),
            f"results not all committed: {len(self.again)} -> one bench_job run each"
            + (f": {'; '.join(f'{k} ({why})' for k, _, why in self.again)}" if self.again else ""),
            f"removed from the landing: {len(self.gone)} -> rows removed, cross_fuel_job"
            + (f": {', '.join(self.gone)}" if self.gone else ""),
            f"already processed as they are: {self.processed}",
        ]
        if self.running:
            out.append(f"being processed by a run in flight: {', '.join(self.running)}")
        if self.settling:
            out.append(f"still being written (settle time): {', '.join(self.settling)}")
        out += [f"not registered: {label}: {reason}" for label, reason in self.refused]
        return out


def plan_tick(
    landing: Path,
    warehouse: str,
    *,
    seen: Mapping[str, str],
    known: Collection[str],
    settle_s: float,
    running: Collection[str] = (),
    running_keys: Collection[str] | None = None,
    ended_keys: Mapping[str, str] | None = None,
    now: float | None = None,
) -> TickPlan:
    """The sensor's decision over ``landing``: ``seen`` is its cursor (key -> fingerprint),
    ``known`` the measurement partitions of the instance, ``running`` the ids of the
    ``bench_job`` runs queued or in flight. A measurement taken by a run not among ``running``
    and never committed, or committed with a result's partition missing since, is asked for
    again (``again``); one taken by a run in flight is left to it. Otherwise it counts as
    processed when its fingerprint (names, sizes, mtimes) is the cursor's or the warehouse's
    record (:func:`processed_records`) and, where the record holds its files' hashes, no content
    differs (:func:`content_changed`: a file is read only when its ctime or inode moved).

    The cursor alone does not make a measurement processed: one requested (its fingerprint in
    ``seen``) that no run took, committed or set aside, while a bench run that covered it has
    ended (``ended_keys``: measurement -> the newest ended run covering it; it was killed,
    interrupted or failed before ``raw_captures`` reached it), is asked for again unless a run
    in flight covers it too (``running_keys``, the measurements of the runs in ``running``;
    None: unknown, any run in flight may cover it). One whose run is not there yet counts as
    requested."""
    now = time.time() if now is None else now
    plan = TickPlan(cursor=dict(seen))
    keys, plan.refused = landing_keys(landing)
    records = processed_records(warehouse)
    done = {k: str(r["fingerprint"]) for k, r in records.items()}
    taken = taking_records(warehouse)
    lost = missing_results(warehouse, records) if records else {}
    in_flight = set(running)
    known_set = set(known)
    states: dict[str, tuple[str, bool]] = {}

    def request(kind: list[tuple[str, str]], key: str, fingerprint: str) -> None:
        """Ask for ``key`` under its amended ``fingerprint`` unless the cursor asked already."""
        plan.cursor[key] = fingerprint
        if seen.get(key) != fingerprint:
            kind.append((key, fingerprint))
        else:
            plan.processed += 1  # requested already

    for key in keys:
        _, folder = measurement_dir(landing, key)
        fingerprint, newest = measurement_fingerprint(folder)
        if now - newest < settle_s:
            plan.settling.append(key)
            continue  # still being written
        plan.cursor[key] = fingerprint
        taking = taken.get(key)
        if taking is not None and key in known_set:
            if taking["run_id"] in in_flight:
                plan.running.append(key)
            elif fingerprint == taking.get("fingerprint"):
                why = f"taken by run {taking['run_id']}, which ended without committing it"
                plan.again.append((key, fingerprint, why))
            else:
                plan.changed.append((key, fingerprint))
            continue
        if (
            seen.get(key) == fingerprint
            and done.get(key) != fingerprint
            and key in known_set
            and not _processed_before_records(warehouse, key, newest)
        ):
            # requested, never taken: in flight, or its run ended before raw_captures took it
            covered = key in running_keys if running_keys is not None else bool(in_flight)
            ended = (ended_keys or {}).get(key)
            if covered:
                plan.running.append(key)
            elif ended is not None:
                why = f"requested, and run {ended} ended before raw_captures took it"
                plan.again.append((key, fingerprint, why))
            else:
                plan.processed += 1  # requested; its run is not there yet
            continue
        if done.get(key) == fingerprint and (
            edited := content_changed(folder, records[key].get("files") or {})
            if records[key].get("files")
            else None
        ):
            # names, sizes and mtimes as processed, a content not: an edit that kept them
            request(plan.changed, key, f"{fingerprint}+{edited}")
            continue
        campaign = key.partition("/")[0]
        if campaign not in states:
            states[campaign] = motored_state(warehouse, landing, campaign, records=records)
        state, settled = states[campaign]
        recorded = records[key].get("motored") if done.get(key) == fingerprint else None
        if recorded is not None and settled and recorded != state:
            # as processed, but the campaign's motored recordings its results were computed
            # from changed since (added, changed, removed), and are all committed now
            request(plan.motored, key, f"{fingerprint}~{state}")
            continue
        if done.get(key) == fingerprint and key in lost:
            why = f"results missing: {', '.join(lost[key])} (committed {records[key].get('at')})"
            plan.again.append((key, fingerprint, why))
            continue
        if fingerprint in (seen.get(key), done.get(key)) or (
            key not in done
            and key in known_set
            and _processed_before_records(warehouse, key, newest)
        ):
            plan.processed += 1
            continue
        (plan.changed if key in known_set else plan.new).append((key, fingerprint))
    purge, _ = removed_keys(warehouse, landing, set(keys), known_set)
    plan.gone = [k for k in purge if not os.path.lexists(landing / k)]
    for key in plan.gone:
        plan.cursor.pop(key, None)
    return plan
