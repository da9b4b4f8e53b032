"""``identical-capture``: a measurement folder copied to a new name (``cp -r``, or ``cp -a``,
which keeps the modification times) is set aside naming the original, while the original, a
genuine repeat (one sample differs) and a folder with one file more are not, on folders of
random bytes standing in for captures."""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from pipelines.bench.copies import check_not_a_copy, original_of
from pipelines.core.errors import BenchDataError


def _measurement(folder: Path, seed: int) -> Path:
    folder.mkdir(parents=True)
    rng = np.random.default_rng(seed)
    (folder / "pressure.tdms").write_bytes(rng.bytes(300_000))
    (folder / "emissions.csv").write_text("t,nox_ppm\n0,222\n")
    (folder / "measurement.toml").write_text('op = "p1"\nfuel = "DF100"\n')
    return folder / "pressure.tdms"


@pytest.mark.parametrize("copy", [shutil.copy, shutil.copy2], ids=["cp -r", "cp -a"])
def test_a_copied_folder_is_set_aside_naming_the_original(tmp_path: Path, copy) -> None:
    campaign = tmp_path / "camp"
    original = _measurement(campaign / "p1_DF100", seed=1)
    _measurement(campaign / "p1_DF70", seed=2)
    time.sleep(0.01)
    shutil.copytree(campaign / "p1_DF100", campaign / "p1_DF100_b", copy_function=copy)
    duplicate = campaign / "p1_DF100_b" / "pressure.tdms"
    assert original_of(duplicate) == campaign / "p1_DF100"
    assert original_of(original) is None  # the original is kept
    assert original_of(campaign / "p1_DF70" / "pressure.tdms") is None
    with pytest.raises(BenchDataError) as err:
        check_not_a_copy(duplicate)
    assert err.value.rule == "identical-capture"
    assert "camp/p1_DF100" in str(err.value) and "p1_DF100_b" in str(err.value)
    check_not_a_copy(original)


def test_a_repeat_and_a_folder_with_more_files_are_not_copies(tmp_path: Path) -> None:
    campaign = tmp_path / "camp"
    _measurement(campaign / "p1_DF100", seed=1)
    time.sleep(0.01)
    shutil.copytree(campaign / "p1_DF100", campaign / "repeat")
    data = bytearray((campaign / "repeat" / "pressure.tdms").read_bytes())
    data[-1] ^= 1  # one sample's last bit: another recording
    (campaign / "repeat" / "pressure.tdms").write_bytes(bytes(data))
    assert original_of(campaign / "repeat" / "pressure.tdms") is None
    shutil.copytree(campaign / "p1_DF100", campaign / "more")
    (campaign / "more" / "notes.txt").write_text("a second log")
    assert original_of(campaign / "more" / "pressure.tdms") is None
    # a copy's measurement.toml edited (another fuel label): not the same measurement folder
    shutil.copytree(campaign / "p1_DF100", campaign / "relabelled")
    (campaign / "relabelled" / "measurement.toml").write_text('op = "p1"\nfuel = "DF90"\n')
    assert original_of(campaign / "relabelled" / "pressure.tdms") is None


def test_the_earlier_written_is_the_original_whatever_the_names(tmp_path: Path) -> None:
    campaign = tmp_path / "camp"
    _measurement(campaign / "z_first", seed=3)
    time.sleep(0.01)
    shutil.copytree(campaign / "z_first", campaign / "a_copy", copy_function=shutil.copy)
    assert original_of(campaign / "a_copy" / "pressure.tdms") == campaign / "z_first"
    assert original_of(campaign / "z_first" / "pressure.tdms") is None
    # the copy's times set back before the original's: then it counts as the original
    old = os.stat(campaign / "z_first" / "pressure.tdms").st_mtime_ns - 10**9
    os.utime(campaign / "a_copy" / "pressure.tdms", ns=(old, old))
    assert original_of(campaign / "z_first" / "pressure.tdms") == campaign / "a_copy"
