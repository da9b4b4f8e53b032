"""The synthetic campaigns the end-to-end tests share (the fixtures of tests/conftest.py are built
from these; a test module imports the helpers from here, never from conftest).

- :func:`write_bench_campaign`: two OPs (p1, p7) x two fuels (DF100, DF70) plus their motored
  recordings, 24 cycles and 60 s logs each: the campaign ``cyclebench run`` processes once per test
  session (:func:`run_pipeline`) for the tests that read a whole processed warehouse.
- :func:`write_small_campaign`: one OP (p5) x two fuels plus its motored recording, 20 cycles and
  40 s logs: for the tests that launch Dagster runs themselves (executors, object store, UI), each
  registering it in a Dagster instance of its own (:func:`register_campaign`).

Both are read-only for the tests that share them; a test that changes a landing or a warehouse
works on a copy (:func:`copy_processed`).
"""

from __future__ import annotations

import math
import os
import re
import shutil
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import polars as pl
from pipeline_cli import cli

PER_MEASUREMENT_CHECKS = {
    ("pressure_cycles", "enough_valid_cycles"): "all",
    ("pressure_cycles", "pegged_at_manifold_pressure"): "all",
    ("combustion_metrics", "burn_order"): "fired",
    ("combustion_metrics", "imep_consistent_with_torque"): "fired",
    ("combustion_metrics", "motored_heat_release_near_zero"): "motored",
    ("combustion_metrics", "combustion_efficiency_agreement"): "fired",
    ("substitution_ratio", "sr_within_tolerance"): "fired",
    ("emissions", "lambdas_and_carbon_balance"): "fired",
}
"""The checks evaluated per measurement in the run's verdict, and the recordings each applies to
(the others are skipped: no evaluation)."""

CAMPAIGN = "golf4-ajm-synthetic"
BENCH_N_CYCLES = 24
SMALL_N_CYCLES = 20


@dataclass(frozen=True)
class Campaign:
    root: Path  # the folder holding ``landing`` (and ``wh`` once processed)
    landing: Path
    folder: Path  # landing / CAMPAIGN
    truth: dict  # the synthetic bench's truth.toml


@dataclass(frozen=True, kw_only=True)
class ProcessedCampaign(Campaign):
    wh: Path
    stdout: str  # what ``cyclebench run`` printed

    @property
    def measurements(self) -> list[str]:
        """The measurement folders of the landing (fired and motored), sorted."""
        return sorted(p.name for p in self.folder.iterdir() if (p / "measurement.toml").is_file())


def _ops(names: list[str]) -> pl.DataFrame:
    from pipelines.synthetic.campaign import paper_operating_points

    return paper_operating_points().filter(pl.col("op").is_in(names))


def _write(root: Path, ops: list[str], **kw) -> Campaign:
    from pipelines.synthetic.campaign import write_synthetic_campaign

    landing = root / "landing"
    folder = write_synthetic_campaign(landing, _ops(ops), campaign_name=CAMPAIGN, **kw)
    truth = tomllib.loads((folder / "truth.toml").read_text())
    return Campaign(root=root, landing=landing, folder=folder, truth=truth)


def write_bench_campaign(root: Path) -> Campaign:
    """p1, p7 x DF100, DF70 + motored (6 measurements) into ``root/landing``."""
    return _write(
        root,
        ["p1", "p7"],
        fuels=("DF100", "DF70"),
        seed=3,
        n_cycles=BENCH_N_CYCLES,
        log_duration_s=60,
    )


def write_small_campaign(root: Path) -> Campaign:
    """p5 x DF100, DF70 + motored (3 measurements) into ``root/landing``."""
    return _write(
        root, ["p5"], fuels=("DF100", "DF70"), seed=7, n_cycles=SMALL_N_CYCLES, log_duration_s=40
    )


def run_pipeline(campaign: Campaign) -> ProcessedCampaign:
    """``cyclebench run`` over the campaign's landing into ``root/wh`` (must succeed)."""
    wh = campaign.root / "wh"
    result = cli(
        "run",
        "--warehouse",
        str(wh),
        "--landing",
        str(campaign.landing),
        cwd=campaign.root,
        extra_env={"CYCLEBENCH_CYCLE_FIGURES": "1"},  # the report's per-measurement figures
    )
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-4000:]
    return ProcessedCampaign(**vars(campaign), wh=wh, stdout=result.stdout)


def copy_processed(processed: ProcessedCampaign, root: Path) -> ProcessedCampaign:
    """The landing and the warehouse copied into ``root`` (file times kept, so the compact files
    stay as fresh as they were), the copy's Dagster instance pointed at its own folder and its
    views rebuilt over its own files (the view file names absolute paths)."""
    from assets.sqlite_event_log import dagster_yaml
    from assets.storage.views import rebuild_views

    root.mkdir(parents=True, exist_ok=True)
    landing, wh = root / "landing", root / "wh"
    shutil.copytree(processed.landing, landing, symlinks=True)
    shutil.copytree(processed.wh, wh, symlinks=True)
    home = wh / ".dagster"
    if (home / "dagster.yaml").is_file():
        (home / "dagster.yaml").write_text(dagster_yaml(home.resolve()))
    rebuild_views(wh)
    return replace(
        processed, root=root, landing=landing, folder=landing / processed.folder.name, wh=wh
    )


def register_campaign(home: Path, landing: Path) -> list[str]:
    """A Dagster instance in ``home`` (cyclebench's dagster.yaml) with a dynamic partition for
    every measurement of ``landing``; returns their keys in partition order."""
    import dagster as dg

    from assets.partitions import register_measurements
    from assets.sqlite_event_log import dagster_yaml

    home.mkdir(parents=True, exist_ok=True)
    (home / "dagster.yaml").write_text(dagster_yaml(home))
    with dg.DagsterInstance.from_config(str(home)) as instance:
        return register_measurements(instance, landing, progress=lambda _m: None)


def plant_cases(campaign_folder: Path, good: str, cases: Iterable[Any]) -> None:
    """Write each hostile case beside the good measurements: a campaign-level case (``.name``,
    ``.campaign_level``, ``.make(folder)``) gets a campaign folder of its own in the landing with
    this campaign's ``campaign.toml`` and motored recordings; any other case a copy of the good
    measurement ``good``, which ``case.make`` then breaks."""
    landing = campaign_folder.parent
    for case in cases:
        if case.campaign_level:
            cdir = landing / case.name
            cdir.mkdir()
            shutil.copy(campaign_folder / "campaign.toml", cdir / "campaign.toml")
            for motored in campaign_folder.glob("motored_*"):
                shutil.copytree(motored, cdir / motored.name)
            case.make(cdir)
        else:
            shutil.copytree(campaign_folder / good, campaign_folder / case.name)
            case.make(campaign_folder / case.name)


def write_repeat(source: Path, target: Path) -> None:
    """A repeat of measurement folder ``source`` as ``target``: its files copied with their times
    (as a copy job lands them), the pressure file's last sample, the last float32 of a synthetic
    TDMS (the injection channel after the last cycle), moved by one unit in the last place. A
    second recording differs in every sample; one makes it a repeat, where an unchanged copy is
    set aside as ``identical-capture``."""
    shutil.copytree(source, target, copy_function=shutil.copy2)
    pressure = next(target / n for n in ("pressure.tdms", "pressure.csv") if (target / n).exists())
    data = bytearray(pressure.read_bytes())
    data[-4 if pressure.suffix == ".tdms" else -2] ^= 1
    stat = pressure.stat()
    pressure.write_bytes(bytes(data))
    os.utime(pressure, ns=(stat.st_atime_ns, stat.st_mtime_ns))


def displacement_m3(campaign_folder: Path) -> float:
    """V_d = cylinders x pi/4 bore^2 x stroke, from the campaign.toml the synthetic bench wrote."""
    engine = tomllib.loads((campaign_folder / "campaign.toml").read_text())["engine"]
    bore_m, stroke_m = engine["bore_mm"] * 1e-3, engine["stroke_mm"] * 1e-3
    return engine["cylinders"] * math.pi / 4 * bore_m**2 * stroke_m


def plant_fmep(campaign_folder: Path, measurement: str, fmep_bar: float) -> float:
    """Rewrite ``torque_nm`` of ``measurement`` so that the synthetic truth's IMEP_net minus the
    BMEP of the new torque is ``fmep_bar``; BMEP = 4 pi T / V_d (four-stroke, Heywood Eq. 2.20).
    Returns the torque written (N m, 2 decimals)."""
    truth = tomllib.loads((campaign_folder / "truth.toml").read_text())
    imep_bar = truth["measurements"][measurement]["imep_net_bar"]
    torque_nm = round(
        (imep_bar - fmep_bar) * 1e5 * displacement_m3(campaign_folder) / (4 * math.pi), 2
    )
    path = campaign_folder / measurement / "measurement.toml"
    text, n = re.subn(r"(?m)^torque_nm = .*$", f"torque_nm = {torque_nm}", path.read_text())
    assert n == 1, path
    path.write_text(text)
    return torque_nm
