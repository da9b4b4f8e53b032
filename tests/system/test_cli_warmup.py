"""``cyclebench warmup`` (cyclebench/cmd_warmup.py): it compiles every numba kernel a pipeline
run uses, so that a run after it compiles nothing. Checked against numba's own cache: the kernels
are cached into a folder of the test's (``NUMBA_CACHE_DIR``), and a ``cyclebench run`` over another
campaign than the warm-up's (other seed, cycles and log length) adds no file to it."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.campaigns import write_small_campaign
from tests.pipeline_cli import cli

KERNEL_MODULES = (
    "speeds",  # pipelines/cycle/gearshift: the drive-cycle half
    "op_selection",
    "cylinder",  # pipelines/synthetic: the bench's forward model
    "cycles",  # pipelines/bench: the analysis
    "_kernels",  # pipelines/combustion: heat release and metrics
)


def _cached(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.suffix in (".nbi", ".nbc")}


@pytest.mark.skipif(
    not os.environ.get("CYCLEBENCH_LONG_TESTS"),
    reason="compiles every kernel from nothing (about 2 min) and runs a campaign: make test-long "
    "(CYCLEBENCH_LONG_TESTS=1) runs it",
)
def test_a_run_after_warmup_compiles_no_kernel(tmp_path: Path) -> None:
    numba_cache, scratch = tmp_path / "numba", tmp_path / "tmp"
    scratch.mkdir()
    env = {"NUMBA_CACHE_DIR": str(numba_cache), "TMPDIR": str(scratch)}
    warmed = cli("warmup", cwd=tmp_path, extra_env=env)
    assert warmed.returncode == 0, warmed.stdout[-3000:] + warmed.stderr[-3000:]
    assert "done in" in warmed.stdout
    cached = _cached(numba_cache)
    for module in KERNEL_MODULES:
        assert any(f"/{module}." in name for name in cached), (module, sorted(cached))
    assert not list(scratch.iterdir())  # its warehouse and landing are gone

    campaign = write_small_campaign(tmp_path / "campaign")
    ran = cli(
        "run",
        "--warehouse",
        str(tmp_path / "wh"),
        "--landing",
        str(campaign.landing),
        cwd=tmp_path,
        extra_env=env,
    )
    assert ran.returncode == 0, ran.stdout[-3000:] + ran.stderr[-3000:]
    assert _cached(numba_cache) == cached  # every kernel the run called was compiled already
