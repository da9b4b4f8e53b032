"""Asset checks evaluated per partition in a batched run: ``cyclebench run`` processes a
small campaign in one run over all its measurements, one of which has an implausible torque
that ``imep_consistent_with_torque`` catches (FMEP = IMEP - BMEP below its 0.3 bar floor) but
the plausibility gate does not set aside (its floor is -0.2 bar). Read back from the Dagster
instance the way the UI computes a check's partition statuses: that measurement failed with its
own IMEP, BMEP and FMEP, the other passed, the motored recording skipped (no evaluation: not
applicable), and every other per-measurement check passed on each measurement it applies to and
skipped the others; the run's verdicts are unchanged.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys

import pytest
from campaigns import PER_MEASUREMENT_CHECKS as RUN_VERDICT_CHECKS
from campaigns import Campaign, displacement_m3, plant_fmep
from pipeline_cli import cli

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("check_partitions")]  # one module fixture

BAD = "p5_DF70"
FMEP_TARGET_BAR = 0.05
"""Between the gate's floor (-0.2 bar, pipelines.bench.plausibility.FMEP_BAR_MIN) and the
check's (0.3 bar, pipelines.combustion.metrics.check_fmep_plausible): caught, not set aside."""

PER_MEASUREMENT_CHECKS = {("motored_tdc", "tdc_found"): "all", **RUN_VERDICT_CHECKS}
"""Each check and the recordings it applies to: the run's per-measurement verdicts and TDC."""

READ_PARTITION_STATUS = """
import json, sys, warnings
warnings.filterwarnings("ignore")
import dagster as dg
from dagster._core.event_api import PartitionKeyFilter  # no public name: the UI's own filter
from assets.partitions import measurement_partitions
inst = dg.DagsterInstance.get()
keys = inst.get_dynamic_partitions("measurement")
out = {}
for asset, name in json.loads(sys.argv[1]):
    key = dg.AssetCheckKey(dg.AssetKey(asset), name)
    with dg.partition_loading_context(dynamic_partitions_store=inst):  # as the UI's partitionStatuses
        state = inst.event_log_storage.get_asset_check_state([(key, measurement_partitions)])[key]
    status = {s.value: sorted(sub.subset_value.get_partition_keys())
              for s, sub in state.subsets.items() if not sub.is_empty}
    latest = {}
    for p in [None, *keys]:
        records = inst.event_log_storage.get_asset_check_execution_history(
            key, limit=1, partition_filter=PartitionKeyFilter(key=p))
        if not records or records[0].status.value == "PLANNED":
            continue  # planned, never evaluated: not applicable to it (skipped)
        e = records[0].event.dagster_event.event_specific_data
        latest[p or ""] = {"passed": e.passed, "partition": e.partition, "run": records[0].run_id,
                           "meta": {k: getattr(v, "value", None) for k, v in e.metadata.items()}}
    out[f"{asset}.{name}"] = {"status": status, "latest": latest}
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def batched(tmp_path_factory: pytest.TempPathFactory, small_campaign: Campaign) -> dict:
    root = tmp_path_factory.mktemp("check_partitions")
    landing = root / "landing"
    shutil.copytree(small_campaign.landing, landing)
    folder = landing / small_campaign.folder.name
    torque_nm = plant_fmep(folder, BAD, FMEP_TARGET_BAR)
    wh = root / "wh"
    run = cli("run", "--warehouse", str(wh), "--landing", str(landing), cwd=root, min_cycles=14)
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-4000:]
    env = {**os.environ, "DAGSTER_HOME": str(wh / ".dagster")}
    done = subprocess.run(
        [sys.executable, "-c", READ_PARTITION_STATUS, json.dumps(list(PER_MEASUREMENT_CHECKS))],
        capture_output=True, text=True, env=env, check=True, timeout=300,
    )  # fmt: skip
    keys = sorted(f"{folder.name}/{p.parent.name}" for p in folder.glob("*/measurement.toml"))
    return {
        "found": json.loads(done.stdout.strip().splitlines()[-1]),
        "stdout": run.stdout,
        "keys": keys,
        "bad": f"{folder.name}/{BAD}",
        "torque_nm": torque_nm,
        "folder": folder,
    }


def test_the_failing_measurement_is_the_one_that_failed(batched: dict) -> None:
    found, bad, keys = batched["found"], batched["bad"], batched["keys"]
    assert len(keys) == 3
    imep = found["combustion_metrics.imep_consistent_with_torque"]
    motored = next(k for k in keys if "motored" in k)
    assert imep["status"] == {
        "FAILED": [bad],
        "SUCCEEDED": sorted(set(keys) - {bad, motored}),
        "SKIPPED": [motored],
    }
    latest = imep["latest"]
    # the batch was one run: every evaluation, the run's verdict too, from the same run
    assert len({v["run"] for v in latest.values()}) == 1
    # the failing measurement's own numbers: FMEP = IMEP - BMEP near the planted value, BMEP that
    # of the torque written (4 pi T / V_d by hand), below the check's 0.3 bar floor
    vd_m3 = displacement_m3(batched["folder"])
    meta = latest[bad]["meta"]
    assert latest[bad]["passed"] is False and latest[bad]["partition"] == bad
    assert meta["bmep_bar"] == pytest.approx(4 * math.pi * batched["torque_nm"] / vd_m3 / 1e5)
    assert meta["fmep_bar"] == pytest.approx(meta["imep_net_bar"] - meta["bmep_bar"])
    assert -0.2 < meta["fmep_bar"] < 0.3
    assert meta["fmep_bar"] == pytest.approx(FMEP_TARGET_BAR, abs=0.15)
    good = next(k for k in keys if k != bad and "motored" not in k)
    assert latest[good]["passed"] is True and 0.3 < latest[good]["meta"]["fmep_bar"] < 3.5
    assert motored not in latest  # no evaluation: not applicable (the UI counts it skipped)
    # the run's verdict (no partition) as before: failed, naming the measurement
    overall = latest[""]
    assert overall["partition"] is None and overall["passed"] is False
    assert overall["meta"]["per_measurement"] == {bad: False, good: True}
    assert list(overall["meta"]["not_applicable"]) == [motored]
    table = overall["meta"]["measurements_table"]  # Markdown: the failed one first, with its limit
    rows = [r for r in table.splitlines() if r.startswith("| golf4")]
    assert rows[0].startswith(f"| {bad} |") and rows[0].endswith("| **FAILED** |")
    assert "0.3 bar < FMEP < 3.5 bar" in rows[0]
    assert rows[-1].startswith(f"| {motored} |") and "not applicable" in rows[-1]
    assert overall["meta"]["implausible"] == [BAD]


def test_every_other_check_passed_on_each_measurement(batched: dict) -> None:
    found, keys = batched["found"], batched["keys"]
    motored = {k for k in keys if "motored" in k}
    for (asset, name), which in PER_MEASUREMENT_CHECKS.items():
        if name == "imep_consistent_with_torque":
            continue
        judged = sorted({"all": set(keys), "fired": set(keys) - motored, "motored": motored}[which])
        expected = {"SUCCEEDED": judged}
        if skipped := sorted(set(keys) - set(judged)):
            expected["SKIPPED"] = skipped
        got = found[f"{asset}.{name}"]
        assert got["status"] == expected, (name, got["status"])
        assert got["latest"][""]["passed"] is True, name
        for key in judged:
            assert got["latest"][key]["partition"] == key, (name, key)
        assert not set(skipped) & set(got["latest"]), name
    # each measurement's numbers on its own evaluation
    cycles = found["pressure_cycles.enough_valid_cycles"]["latest"]
    assert all(cycles[k]["meta"]["valid_cycles"] >= 14 for k in keys)
    peg = found["pressure_cycles.pegged_at_manifold_pressure"]["latest"]
    for k in keys:
        m = peg[k]["meta"]
        assert m["error_bar"] == pytest.approx(
            abs(m["pegged_bdc_pressure_bar"] - m["intake_manifold_pressure_bar"])
        )
    sr = found["substitution_ratio.sr_within_tolerance"]["latest"]
    df70 = sr[batched["bad"]]["meta"]
    assert df70["sr_nominal_pct"] == pytest.approx(30.0)  # DF70: 30 % of the energy from gas
    assert df70["sr_error_pct"] == pytest.approx(df70["sr_pct"] - df70["sr_nominal_pct"])


def test_run_summary_counts_checks_not_partitions(batched: dict) -> None:
    """``cyclebench run``'s summary still counts one verdict per check (15 of them), whatever
    the number of measurements, and names the one that failed."""
    line = next(x for x in batched["stdout"].splitlines() if x.startswith("Asset checks:"))
    passed, total = map(int, re.match(r"Asset checks: (\d+)/(\d+) passed", line).groups())
    assert total == 15 and passed < total
    failed = re.search(r"; failed: ([^;]+)", line)
    assert failed is not None and failed.group(1).split(", ") == [
        "combustion_metrics:imep_consistent_with_torque"
    ], line
