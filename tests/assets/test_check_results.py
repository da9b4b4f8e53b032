"""Asset checks say which measurement broke them: each evaluation of a per-measurement check carries
``per_measurement`` = {"<campaign>/<measurement>": passed} beside the run's verdict."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from campaigns import PER_MEASUREMENT_CHECKS, ProcessedCampaign

# one xdist worker for every user of processed_campaign: one `cyclebench run` for all of them
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("processed_campaign")]

READ_EVALUATIONS = """
import json, sys, warnings
warnings.filterwarnings("ignore")
import dagster as dg
from dagster._core.event_api import PartitionKeyFilter  # no public name: the UI's own filter
inst = dg.DagsterInstance.get()
out = {}
for asset, name in json.loads(sys.argv[1]):
    key = dg.AssetCheckKey(dg.AssetKey(asset), name)
    # the run's verdict: filed under no partition (each measurement has its own evaluation,
    # tests/assets/test_check_partitions.py)
    record = inst.event_log_storage.get_latest_asset_check_execution_by_key(
        [key], partition_filter=PartitionKeyFilter(key=None))[key]
    evaluation = record.event.dagster_event.event_specific_data
    per = evaluation.metadata.get("per_measurement")
    out[f"{asset}.{name}"] = [evaluation.passed, per.value if per is not None else None]
print(json.dumps(out))
"""


def test_every_per_measurement_check_names_each_measurement(
    processed_campaign: ProcessedCampaign,
) -> None:
    import json

    env = {**os.environ, "DAGSTER_HOME": str(processed_campaign.wh / ".dagster")}
    checks = json.dumps([list(k) for k in PER_MEASUREMENT_CHECKS])
    done = subprocess.run(
        [sys.executable, "-c", READ_EVALUATIONS, checks],
        capture_output=True, text=True, env=env, check=True, timeout=300,
    )  # fmt: skip
    found = json.loads(done.stdout.strip().splitlines()[-1])
    keys = {f"{processed_campaign.folder.name}/{m}" for m in processed_campaign.measurements}
    motored = {k for k in keys if "motored" in k}
    for (asset, name), which in PER_MEASUREMENT_CHECKS.items():
        passed, per = found[f"{asset}.{name}"]
        assert per is not None, f"{asset}.{name} has no per_measurement"
        expected = {"all": keys, "fired": keys - motored, "motored": motored}[which]
        assert set(per) == expected, (asset, name)
        assert passed == all(per.values())  # the run's verdict is every measurement's
