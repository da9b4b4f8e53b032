"""The processed records: a measurement is committed last, once every per-measurement step of
the run that took it is done with it; a tick leaves one being taken by a run in flight alone and
asks again for one a finished run left uncommitted."""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import pytest

from assets.storage.files import partition_path
from assets.storage.processed import (
    BENCH_STEPS,
    measurement_fingerprint,
    plan_tick,
    processed_records,
    step_done,
    take_measurement,
    taking_records,
)


def test_bench_steps_are_the_per_measurement_steps() -> None:
    import assets.definitions  # noqa: F401  (defines every step)
    from assets.per_measurement import STAGES

    assert sorted(STAGES) == sorted(BENCH_STEPS)


def _landing(root: Path, key: str) -> Path:
    folder = root / "landing" / key
    folder.mkdir(parents=True)
    (folder.parent / "campaign.toml").write_text("[engine]\n")
    for name in ("measurement.toml", "pressure.csv"):
        (folder / name).write_text(f"{key} {name}\n")
    old = time.time() - 120
    for path in [folder.parent / "campaign.toml", *folder.iterdir()]:
        os.utime(path, (old, old))
    return root / "landing"


def test_the_last_step_commits_and_a_tick_follows_the_runs(tmp_path: Path) -> None:
    key = "bench7/p6_DF60"
    landing, wh = _landing(tmp_path, key), str(tmp_path / "wh")
    take_measurement(wh, landing, key, "run-a")
    for step in BENCH_STEPS[:-1]:
        assert not step_done(wh, key, step, "run-a")
        partition_path(wh, step, key).parent.mkdir(parents=True, exist_ok=True)
        partition_path(wh, step, key).write_bytes(b"PAR1")
    assert not step_done(wh, key, BENCH_STEPS[-1], "run-other")  # not the run that took it
    assert processed_records(wh) == {}

    def tick(running: tuple[str, ...] = ()):
        return plan_tick(landing, wh, seen={}, known=[key], settle_s=5, running=running)

    assert tick(("run-a",)).running == [key]  # left to the run in flight
    (again,) = tick().again  # the run ended without committing it
    assert again[0] == key and "run-a" in again[2]

    assert step_done(wh, key, BENCH_STEPS[-1], "run-a")  # the last one commits
    record = processed_records(wh)[key]
    assert record["fingerprint"] == measurement_fingerprint(landing / key)[0]
    assert record["artefacts"] == sorted(BENCH_STEPS[:-1])
    assert taking_records(wh) == {}
    plan = tick()
    assert plan.processed == 1 and plan.again == []

    partition_path(wh, "heat_release", key).unlink()  # a result lost since
    (again,) = tick().again
    assert "results missing: heat_release" in again[2]


def test_a_set_aside_measurement_is_committed_at_once(tmp_path: Path) -> None:
    key = "bench7/motored_1500"
    landing, wh = _landing(tmp_path, key), str(tmp_path / "wh")
    take_measurement(wh, landing, key, "run-b")
    assert step_done(wh, key, "raw_captures", "run-b", set_aside=True)
    assert processed_records(wh)[key]["artefacts"] == []
    assert plan_tick(landing, wh, seen={}, known=[key], settle_s=5).processed == 1


def test_an_edit_that_keeps_size_and_mtime_is_seen(tmp_path: Path) -> None:
    """The content decides: a file rewritten with the same size and its mtime set back runs
    again (once); a copy of the landing (new inodes and ctimes, the same bytes) does not."""
    key = "bench7/p4_DF40"
    landing, wh = _landing(tmp_path, key), str(tmp_path / "wh")
    take_measurement(wh, landing, key, "run-c")
    for step in BENCH_STEPS:
        step_done(wh, key, step, "run-c")
    first = plan_tick(landing, wh, seen={}, known=[key], settle_s=5)
    assert first.processed == 1

    copy = tmp_path / "copy" / "landing"
    shutil.copytree(landing, copy)  # copy2: the same mtimes, new inodes and ctimes
    assert plan_tick(copy, wh, seen={}, known=[key], settle_s=5).processed == 1

    pressure = landing / key / "pressure.csv"
    st = pressure.stat()
    text = pressure.read_text()
    pressure.write_text(text.replace("p", "q"))  # same size
    os.utime(pressure, ns=(st.st_atime_ns, st.st_mtime_ns))
    plan = plan_tick(landing, wh, seen=first.cursor, known=[key], settle_s=5)
    ((changed, fingerprint),) = plan.changed
    assert changed == key and fingerprint.startswith(measurement_fingerprint(landing / key)[0])
    assert plan_tick(landing, wh, seen=plan.cursor, known=[key], settle_s=5).changed == []


def test_a_second_take_of_unchanged_files_reads_none_of_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import assets.storage.processed as processed

    key = "bench3/p2_DF90"
    landing, wh = _landing(tmp_path, key), str(tmp_path / "wh")
    take_measurement(wh, landing, key, "run-a")
    for step in BENCH_STEPS:
        partition_path(wh, step, key).parent.mkdir(parents=True, exist_ok=True)
        partition_path(wh, step, key).write_bytes(b"PAR1")
        step_done(wh, key, step, "run-a")
    first = processed_records(wh)[key]["files"]

    def read_again(path: Path, st: object = None) -> str:
        raise AssertionError(f"{path} hashed again though unchanged")

    monkeypatch.setattr(processed, "file_hash", read_again)
    take_measurement(wh, landing, key, "run-b")  # the recorded hashes reused
    assert taking_records(wh)[key]["files"] == first
    monkeypatch.undo()
    (landing / key / "pressure.csv").write_text("edited\n")  # a write moves the ctime: read it
    take_measurement(wh, landing, key, "run-c")
    assert taking_records(wh)[key]["files"]["pressure.csv"][4] != first["pressure.csv"][4]


def test_a_requested_measurement_no_run_took_is_asked_for_again(tmp_path: Path) -> None:
    """The sensor's cursor holds what it requested; that alone is not processed. A measurement
    requested (its fingerprint in the cursor) that no run took while a run that covered it has
    ended (killed before raw_captures reached it) is asked for again, once per such run; one a
    run in flight covers is left to it; one whose run is not there yet counts as requested."""
    keys = ["bench7/p3_DF80", "bench7/p5_DF80"]
    landing = _landing(tmp_path, keys[0])
    shutil.copytree(landing / keys[0], landing / keys[1], copy_function=shutil.copy2)
    wh = str(tmp_path / "wh")
    seen = {k: measurement_fingerprint(landing / k)[0] for k in keys}

    def tick(**kw):
        return plan_tick(landing, wh, seen=seen, known=keys, settle_s=5, **kw)

    assert tick().processed == 2 and tick().again == []  # requested, its run not there yet
    ended = dict.fromkeys(keys, "run-x")
    covered = tick(running=("run-y",), running_keys={keys[0]}, ended_keys=ended)
    assert covered.running == [keys[0]]
    ((key, fingerprint, why),) = covered.again
    assert (key, fingerprint) == (keys[1], seen[keys[1]])
    assert why == "requested, and run run-x ended before raw_captures took it"
    assert tick(running=("run-y",), ended_keys=ended).running == keys  # extent unknown
    first = tick(ended_keys=ended)
    assert [k for k, _, _ in first.again] == keys and first.processed == 0
    second = tick(ended_keys=dict.fromkeys(keys, "run-z"))  # the run asked for died too
    assert [w for *_, w in first.again] != [w for *_, w in second.again]
    take_measurement(wh, landing, keys[1], "run-z")  # taken, then committed
    for step in BENCH_STEPS:
        step_done(wh, keys[1], step, "run-z")
    assert [k for k, _, _ in tick(ended_keys=ended).again] == [keys[0]]
    assert tick(ended_keys=ended).processed == 1


def test_only_the_commit_is_fsynced_and_a_lost_note_is_not_done(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from assets.storage.processed import _taking_path

    key = "bench7/p6_DF60"
    landing, wh = _landing(tmp_path, key), str(tmp_path / "wh")
    synced: list[int] = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: synced.append(fd) or real_fsync(fd))
    take_measurement(wh, landing, key, "run-a")
    for step in BENCH_STEPS[:-1]:
        assert not step_done(wh, key, step, "run-a")
    assert synced == []  # the taking record and the notes: renamed into place, not fsynced
    # a note a power cut left empty reads as not done: nothing is committed, the
    # measurement is taken again
    _taking_path(wh, key, BENCH_STEPS[0]).write_bytes(b"")
    assert not step_done(wh, key, BENCH_STEPS[-1], "run-a")
    assert processed_records(wh) == {}
    assert step_done(wh, key, BENCH_STEPS[0], "run-a")  # its note again: the commit
    assert len(synced) == 1 and list(processed_records(wh)) == [key]  # the processed record


def _commit(wh: str, landing: Path, keys: list[str], run_id: str) -> None:
    """``keys`` taken and committed by one run over them (``raw_captures`` takes each)."""
    for key in keys:
        take_measurement(wh, landing, key, run_id, set(keys))
    for key in keys:
        for step in BENCH_STEPS:
            step_done(wh, key, step, run_id)


def test_a_campaign_follows_its_motored_recordings(tmp_path: Path) -> None:
    """Its measurements' results read the campaign's motored recordings (the TDC, the wall-heat
    calibration): one added, changed or removed re-runs them once it is committed, and only
    then; the run that re-takes them records the state it read, so they run once."""
    fired, motored, added = "c/p5_DF100", "c/motored_2000", "c/motored_1500"
    landing, wh = _landing(tmp_path, fired), str(tmp_path / "wh")
    _landing(tmp_path, motored)
    (landing / motored / "measurement.toml").write_text('op = "p5"\nmode = "motored"\n')
    old = time.time() - 120
    os.utime(landing / motored / "measurement.toml", (old, old))
    _commit(wh, landing, [motored, fired], "run-a")  # one run over both, as `cyclebench run`
    keys = [motored, fired]

    def tick(seen: dict, known: list[str]):
        return plan_tick(landing, wh, seen=seen, known=known, settle_s=5)

    first = tick({}, keys)
    assert (first.processed, first.motored, first.changed) == (2, [], [])

    shutil.copytree(landing / motored, landing / added, copy_function=shutil.copy2)
    waiting = tick(first.cursor, keys)  # new, not committed yet: nothing else runs before it
    assert [k for k, _ in waiting.new] == [added] and waiting.motored == []
    keys.append(added)
    _commit(wh, landing, [added], "run-b")  # its own run (landing_job)
    plan = tick(waiting.cursor, keys)
    assert sorted(k for k, _ in plan.motored) == [motored, fired] and plan.processed == 1
    assert tick(plan.cursor, keys).motored == []  # requested: not twice
    _commit(wh, landing, [motored, fired], "run-c")  # the runs it asked for
    quiet = tick({}, keys)
    assert (quiet.processed, quiet.motored) == (3, [])

    record = landing / added / "pressure.csv"
    record.write_text("retaken\n")
    os.utime(record, (old, old))
    changed = tick(quiet.cursor, keys)  # changed: it runs first, the others after its commit
    assert [k for k, _ in changed.changed] == [added] and changed.motored == []
    _commit(wh, landing, [added], "run-d")
    assert sorted(k for k, _ in tick(changed.cursor, keys).motored) == [motored, fired]
    _commit(wh, landing, [motored, fired], "run-e")

    shutil.rmtree(landing / added)  # removed: its rows go, the others follow
    gone = tick({}, keys)
    assert gone.gone == [added]
    assert sorted(k for k, _ in gone.motored) == [motored, fired]


def test_a_fifo_as_measurement_toml_is_never_opened(tmp_path: Path) -> None:
    """The landing refuses it (``not-a-regular-file``); looking for the motored recordings must
    not block on it."""
    from assets.storage.processed import motored_keys

    key = "c/p1_fifo"
    landing = _landing(tmp_path, key)
    (landing / key / "measurement.toml").unlink()
    os.mkfifo(landing / key / "measurement.toml")
    assert motored_keys(landing, "c") == []
