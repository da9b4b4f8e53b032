"""Shared synthetic campaigns (tests/campaigns.py), written once per test session and per xdist
worker instead of once per module.

- ``bench_campaign``: the landing of two OPs x two fuels + motored (read-only).
- ``processed_campaign``: that landing after one ``cyclebench run`` (read-only: landing and
  warehouse are shared by every test of the worker that asks for them).
- ``processed_campaign_copy``: a copy of it in the test's own tmp_path, for a test that changes
  the landing or the warehouse; ``copy_processed_campaign(root)`` makes one where a module-scoped
  fixture needs it.
- ``small_campaign``: the landing of one OP x two fuels + motored (read-only), for the tests that
  register it in a Dagster instance of their own and launch runs.

A session fixture runs once per xdist worker that uses it: the users of ``processed_campaign``
share the xdist group ``processed_campaign`` so that its `cyclebench run` is paid once.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest
from campaigns import (
    Campaign,
    ProcessedCampaign,
    copy_processed,
    run_pipeline,
    write_bench_campaign,
    write_small_campaign,
)

# The pipeline runs of the tests draw their figures as 100 dpi PNGs alone (a quarter of the time
# of the default 300 dpi PNG + SVG + PDF, which tests/pipelines/report/test_figure_outputs.py
# covers); a test that wants the default sets these itself.
os.environ.setdefault("CYCLEBENCH_FIGURE_DPI", "100")
os.environ.setdefault("CYCLEBENCH_FIGURE_FORMATS", "png")
os.environ.setdefault("CYCLEBENCH_CYCLE_FIGURES", "0")  # on for the shared processed campaign
# the tests' instances are their own SQLite files, never a lab's PostgreSQL database (the tests of
# the PostgreSQL instance create a throwaway one on $CYCLEBENCH_TEST_POSTGRES_URL)
os.environ.pop("CYCLEBENCH_POSTGRES_URL", None)


def pytest_configure(config: pytest.Config) -> None:
    """In a checkout whose JIT kernels were never compiled (a fresh clone: CI), run the pipeline
    once over a small synthetic campaign before the tests start, in the controller process only.
    A numba kernel compiled fresh and the same kernel loaded from its cache can differ in the
    last bit, so without this the first ``cyclebench run`` of the suite (compiling) and the later
    ones (loading the cache) would write different bytes for the same inputs, which the
    idempotency tests rightly refuse. Warm checkouts skip it (the cache index exists)."""
    if hasattr(config, "workerinput"):  # an xdist worker: the controller did it
        return
    cache = Path(__file__).resolve().parents[1] / "pipelines" / "combustion" / "__pycache__"
    if next(cache.glob("_kernels.*.nbi"), None) is not None:
        return
    import tempfile

    with tempfile.TemporaryDirectory(prefix="cyclebench-warm-") as tmp:
        run_pipeline(write_bench_campaign(Path(tmp)))


@pytest.fixture(scope="session")
def bench_campaign(tmp_path_factory: pytest.TempPathFactory) -> Campaign:
    return write_bench_campaign(tmp_path_factory.mktemp("bench_campaign"))


@pytest.fixture(scope="session")
def processed_campaign(bench_campaign: Campaign) -> ProcessedCampaign:
    return run_pipeline(bench_campaign)


@pytest.fixture(scope="session")
def copy_processed_campaign(
    processed_campaign: ProcessedCampaign,
) -> Callable[[Path], ProcessedCampaign]:
    return lambda root: copy_processed(processed_campaign, root)


@pytest.fixture()
def processed_campaign_copy(
    copy_processed_campaign: Callable[[Path], ProcessedCampaign], tmp_path: Path
) -> ProcessedCampaign:
    return copy_processed_campaign(tmp_path / "copy")


@pytest.fixture(scope="session")
def small_campaign(tmp_path_factory: pytest.TempPathFactory) -> Campaign:
    return write_small_campaign(tmp_path_factory.mktemp("small_campaign"))
