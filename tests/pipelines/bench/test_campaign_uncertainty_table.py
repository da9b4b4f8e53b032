"""The ``[uncertainty]`` extension of campaign.toml (docs/bench_data.md): accepted, or refused at
the contract with the rule and the key named, before any measurement is processed."""

from __future__ import annotations

from pathlib import Path

import pytest
from signals import write_campaign

from pipelines.bench import contract as bc
from pipelines.core.accuracy import uncertainty_spec
from pipelines.core.errors import BenchDataError


def _with_table(tmp_path: Path, table: str) -> Path:
    cdir = write_campaign(tmp_path / "landing" / "golf4-ajm-2021")
    with (cdir / "campaign.toml").open("a") as fh:
        fh.write("\n" + table)
    return cdir


def test_table_accepted_and_read(tmp_path: Path) -> None:
    cdir = _with_table(
        tmp_path,
        '[uncertainty]\ntdc_deg = 0.05\ntdc_source = "capacitive probe"\n'
        "[uncertainty.analyzer.co_ppm]\npct_of_reading = 1.0\n",
    )
    campaign = bc.read_campaign(cdir)
    spec = uncertainty_spec(campaign.raw)
    assert spec.tdc_deg == 0.05 and spec.analyzer["co_ppm"].pct_of_reading == 1.0
    assert campaign.uncertainty == spec  # read once with the campaign: the same table
    assert spec.analyzer["nox_ppm"].pct_of_reading == 2.0  # channels not stated keep the default


@pytest.mark.parametrize(
    ("table", "rule", "named"),
    [
        ("[uncertainty]\ntdc = 0.1\n", "unknown-key", "tdc"),
        ("[uncertainty]\npegging_bar = -0.1\n", "invalid-value", "pegging_bar"),
        ("[uncertainty.analyzer.nox]\npct_of_reading = 1.0\n", "unknown-key", "analyzer"),
        ('[uncertainty.torque]\npct_of_reading = "1 %"\n', "invalid-value", "pct_of_reading"),
    ],
)
def test_table_refusals(tmp_path: Path, table: str, rule: str, named: str) -> None:
    cdir = _with_table(tmp_path, table)
    with pytest.raises(BenchDataError) as err:
        bc.read_campaign(cdir)
    assert err.value.rule == rule and named in str(err.value)
    assert err.value.path.endswith("campaign.toml")
