"""A check with nothing to check passes with ``skipped`` saying why, never fails: a run
without a motored recording no longer turns ``combustion_metrics`` red, nor a run over a motored
recording alone ``burn_order``; with something to check each still judges it."""

from __future__ import annotations

from types import SimpleNamespace

import dagster as dg
import pytest
from campaigns import ProcessedCampaign

import assets.checks as checks
from assets.defs.bench import enough_valid_cycles
from assets.defs.combustion import (
    burn_order,
    imep_consistent_with_torque,
    motored_heat_release_near_zero,
)
from assets.defs.exhaust import sr_within_tolerance
from assets.resources import CyclebenchSettings

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("processed_campaign")]


def _evaluate(check, processed: ProcessedCampaign, keys: list[str], logged: list | None = None):
    """The check (as its asset's step evaluates it) on the given partitions of the processed
    warehouse, in a stand-in for a batched run's step context (its instance the processed one, read only);
    the per-measurement evaluations it logs are appended to ``logged``."""
    settings = CyclebenchSettings(
        warehouse=str(processed.wh), landing=str(processed.landing), min_cycles=10
    )
    events = [] if logged is None else logged
    with (
        dg.DagsterInstance.from_config(str(processed.wh / ".dagster")) as instance,
        pytest.MonkeyPatch.context() as patch,
    ):
        patch.setattr(checks, "emit_evaluations", lambda _context, evs: events.extend(evs))
        context = SimpleNamespace(partition_keys=keys, has_partition_key=False, instance=instance)
        return check(context, settings)


def test_checks_with_nothing_to_check_pass_and_say_so(
    processed_campaign: ProcessedCampaign,
) -> None:
    keys = [f"{processed_campaign.folder.name}/{m}" for m in processed_campaign.measurements]
    motored = [k for k in keys if "motored" in k]
    fired = [k for k in keys if "motored" not in k]
    assert motored and fired
    for check, run in (
        (motored_heat_release_near_zero, fired),
        (burn_order, motored),
        (imep_consistent_with_torque, motored),
        (sr_within_tolerance, motored),
        (enough_valid_cycles, ["nowhere/never_processed"]),
    ):
        result = _evaluate(check, processed_campaign, run)
        assert result.passed, check.name
        assert "skipped" in result.metadata, check.name
    # with something to check, the same checks judge it (and do not say skipped)
    judged = _evaluate(motored_heat_release_near_zero, processed_campaign, motored)
    assert "skipped" not in judged.metadata
    assert judged.metadata["motored"].value == len(motored)
    assert judged.passed
    order = _evaluate(burn_order, processed_campaign, fired)
    assert "skipped" not in order.metadata and order.metadata["fired"].value == len(fired)


def test_each_measurement_is_recorded_under_its_partition(
    processed_campaign: ProcessedCampaign,
) -> None:
    """Per measurement one evaluation under its own partition: the judged ones with their
    numbers and their partition's latest materialization as target, those of the other mode
    passed with ``skipped``; a run of the other mode alone records them too."""
    keys = [f"{processed_campaign.folder.name}/{m}" for m in processed_campaign.measurements]
    motored = [k for k in keys if "motored" in k]
    logged: list = []
    result = _evaluate(burn_order, processed_campaign, keys, logged)
    by_key = {e.partition: e for e in logged}
    assert sorted(by_key) == sorted(keys) and len(logged) == len(keys)
    assert {e.check_name for e in logged} == {"burn_order"}
    for key, e in by_key.items():
        meta = {k: v.value for k, v in e.metadata.items()}
        if key in motored:
            assert e.passed and "motored" in meta["skipped"]
            continue
        assert e.passed == (meta["ca10_deg"] < meta["ca50_deg"] < meta["ca90_deg"])
        assert e.target_materialization_data is not None  # the UI counts it current
    assert result.metadata["per_measurement"].value == {
        k: by_key[k].passed for k in keys if k not in motored
    }
    logged.clear()
    _evaluate(
        motored_heat_release_near_zero,
        processed_campaign,
        fired := [k for k in keys if k not in motored],
        logged,
    )
    assert sorted(e.partition for e in logged) == sorted(fired)
    assert all(e.passed and "skipped" in e.metadata for e in logged)
