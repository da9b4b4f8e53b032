"""The contract of ``assets/dagster_internals.py`` with the installed Dagster: the private names and
attributes its hooks use still exist with the signatures they call, and a run over many
partitions still records what they write (each partition's own metadata, each partition's check
evaluation naming the materialisation it checked, the evaluations stored as one batch) exactly as
the public calls they stand in for would. And no other module of ``assets/``, ``cyclebench/`` or
``pipelines/`` touches Dagster's private API. A Dagster upgrade re-runs this file first
(docs/operations.md, "Upgrading Dagster")."""

import inspect
import re
from collections.abc import Callable
from pathlib import Path

import dagster as dg
import pytest

from assets import dagster_internals as internals
from assets.instance import EVENT_BATCH_SIZE, dagster_yaml, ensure_dagster_home

REPO = Path(__file__).resolve().parents[2]
_NAMES = "|".join(internals.PRIVATE_ATTRIBUTES)
PRIVATE_USE = re.compile(rf"dagster\._|\.(?:{_NAMES})\b|[\"'](?:{_NAMES})[\"']")
"""``dagster._``, or one of the adapter's private attributes read (``x._events``) or named
(``getattr(x, "_events")``)."""
KEYS = [f"m{i:02d}" for i in range(6)]
PARTITIONS = dg.StaticPartitionsDefinition(KEYS)


def _private_hits(text: str) -> list[str]:
    return [line.strip() for line in text.splitlines() if PRIVATE_USE.search(line)]


def test_no_other_module_touches_dagsters_private_api() -> None:
    offenders = {}
    for package in ("assets", "cyclebench", "pipelines"):
        for path in sorted((REPO / package).rglob("*.py")):
            if path == REPO / "assets" / "dagster_internals.py":
                continue
            if hits := _private_hits(path.read_text()):
                offenders[str(path.relative_to(REPO))] = hits
    assert offenders == {}, "Dagster's private API belongs in assets/dagster_internals.py"
    # the instance cyclebench writes names public classes and its own modules only
    for postgres in (False, True):
        assert "dagster._" not in dagster_yaml(REPO, postgres=postgres)
    # and the adapter is where the rule finds them
    assert _private_hits((REPO / "assets" / "dagster_internals.py").read_text())


def test_the_layout_rule_catches_what_it_is_for() -> None:
    assert _private_hits("from dagster._core.events import DagsterEvent")
    assert _private_hits("    op_context._events.append(event)")
    assert _private_hits("step._metadata_accumulator = x")
    assert _private_hits("getattr(ctx, '_step_execution_context', None)")
    assert _private_hits("run.all_events  # public") == []
    assert _private_hits("import dagster as dg; dg.RunRecord; self._events_seen") == []


def test_the_private_names_still_have_the_shapes_the_hooks_use() -> None:
    from dagster._core.definitions.asset_checks.asset_check_evaluation import (
        AssetCheckEvaluationTargetMaterializationData,
    )
    from dagster._core.events import DagsterEvent, DagsterEventBatchMetadata
    from dagster._core.execution.context.op_execution_context import OpExecutionContext
    from dagster._core.execution.context.system import StepExecutionContext
    from dagster._core.storage.event_log.sqlite.sqlite_event_log import SqliteEventLogStorage

    # 1. the pooled event log: the base class's constructor, and what the subclass overrides/uses
    assert list(inspect.signature(SqliteEventLogStorage.__init__).parameters) == [
        "self", "base_dir", "inst_data",
    ]  # fmt: skip
    assert "engine" in inspect.signature(SqliteEventLogStorage._initdb).parameters
    assert "shard" in inspect.signature(SqliteEventLogStorage._connect).parameters
    for name in ("conn_string_for_shard", "store_event", "store_event_batch", "dispose"):
        assert callable(getattr(SqliteEventLogStorage, name)), name
    init = inspect.getsource(SqliteEventLogStorage.__init__)
    assert "self._initialized_dbs" in init and "self._db_lock" in init
    # every statement of the base class goes through _connect (run_connection, index_connection)
    assert "self._connect(" in inspect.getsource(SqliteEventLogStorage.run_connection)
    # 2. log_event appends DagsterEvents to _events, consumed with the step's outputs
    assert "self._events.append" in inspect.getsource(OpExecutionContext.log_event)
    assert "self._events" in inspect.getsource(OpExecutionContext.consume_events)
    from_step = inspect.signature(DagsterEvent.from_step).parameters
    for name in ("event_type", "step_context", "event_specific_data", "message", "batch_metadata"):
        assert name in from_step, name
    assert DagsterEventBatchMetadata("b", True).is_end is True
    # 3. the target of an evaluation
    target = AssetCheckEvaluationTargetMaterializationData(storage_id=7, run_id="r", timestamp=1.5)
    assert (target.storage_id, target.run_id, target.timestamp) == (7, "r", 1.5)
    evaluation = dg.AssetCheckEvaluation(
        asset_key=dg.AssetKey("a"), check_name="c", passed=True, target_materialization_data=target
    )
    assert evaluation.target_materialization_data == target
    # 4. add_asset_metadata ends in the accumulator the adder writes
    source = inspect.getsource(StepExecutionContext.add_asset_metadata)
    assert "self._metadata_accumulator = self._metadata_accumulator" in source
    assert "with_additional_asset_metadata(" in source


def _job(metadata_adder: Callable[[dg.AssetExecutionContext], internals.PartitionMetadataAdder],
         emit: Callable[[dg.AssetCheckExecutionContext, list], None]) -> list:  # fmt: skip
    @dg.asset(partitions_def=PARTITIONS, backfill_policy=dg.BackfillPolicy.single_run())
    def numbered(context: dg.AssetExecutionContext) -> dg.MaterializeResult:
        add = metadata_adder(context)
        for i, key in enumerate(context.partition_keys):
            add({"own_number": i, "own_key": key}, numbered.key, key)
        return dg.MaterializeResult(metadata={"partitions": len(context.partition_keys)})

    @dg.asset_check(asset=numbered, partitions_def=PARTITIONS)
    def even(context: dg.AssetCheckExecutionContext) -> dg.AssetCheckResult:
        keys = list(context.partition_keys)
        targets = internals.target_materializations(context.instance, numbered.key, keys)
        emit(
            context,
            [
                dg.AssetCheckEvaluation(
                    asset_key=numbered.key,
                    check_name="even",
                    passed=KEYS.index(k) % 2 == 0,
                    partition=k,
                    metadata={"index": KEYS.index(k)},
                    target_materialization_data=targets.get(k),
                )
                for k in keys
            ],
        )
        return dg.AssetCheckResult(passed=True, metadata={"checked": len(keys)})

    return [numbered, even]


def _run_and_read(home: Path, defs: list, monkeypatch: pytest.MonkeyPatch) -> dict:
    batches: list[list[str]] = []
    with dg.DagsterInstance.from_config(str(home)) as inst:
        storage = inst.event_log_storage
        original = storage.store_event_batch

        def counting(events):
            batches.append([e.get_dagster_event().event_type_value for e in events])
            return original(events)

        monkeypatch.setattr(storage, "store_event_batch", counting)
        result = dg.materialize(
            defs,
            instance=inst,
            tags={
                "dagster/asset_partition_range_start": KEYS[0],
                "dagster/asset_partition_range_end": KEYS[-1],
            },
        )
        assert result.success
        key = dg.AssetKey("numbered")
        mats = inst.fetch_materializations(key, limit=100).records
        check_key = dg.AssetCheckKey(key, "even")
        evaluations = {
            e.partition: e for e in result.get_asset_check_evaluations() if e.partition is not None
        }
        return {
            "storage": type(storage).__name__,
            "meta": {
                r.partition_key: {
                    k: v.value
                    for k, v in r.asset_materialization.metadata.items()
                    if k.startswith("own_")
                }
                for r in mats
            },
            "mat_ids": {r.partition_key: r.storage_id for r in mats},
            "evaluations": {
                p: (e.passed, e.metadata["index"].value, e.target_materialization_data)
                for p, e in evaluations.items()
            },
            "stored": inst.event_log_storage.get_asset_check_execution_history(
                check_key, limit=100
            ),
            "batches": batches,
        }


def _public_adder(context: dg.AssetExecutionContext) -> internals.PartitionMetadataAdder:
    return lambda meta, asset_key, key: context.add_asset_metadata(
        meta, asset_key=asset_key, partition_key=key
    )


def _public_emit(context: dg.AssetCheckExecutionContext, evaluations: list) -> None:
    for evaluation in evaluations:
        context.op_execution_context.log_event(evaluation)


def test_a_run_over_many_partitions_records_what_the_hooks_write(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("DAGSTER_HOME", "")
    monkeypatch.delenv("DAGSTER_HOME")
    monkeypatch.delenv("DAGSTER_EVENT_BATCH_SIZE", raising=False)
    home = ensure_dagster_home(tmp_path / "wh")
    monkeypatch.setenv("DAGSTER_EVENT_BATCH_SIZE", str(EVENT_BATCH_SIZE))
    fast = _run_and_read(
        home,
        _job(internals.partition_metadata_adder, internals.emit_check_evaluations),
        monkeypatch,
    )
    assert fast["storage"] == "PooledSqliteEventLogStorage"
    # each partition its own metadata
    assert fast["meta"] == {k: {"own_number": i, "own_key": k} for i, k in enumerate(KEYS)}
    # each partition its own evaluation, naming the materialisation it checked
    assert sorted(fast["evaluations"]) == KEYS
    for i, key in enumerate(KEYS):
        passed, index, target = fast["evaluations"][key]
        assert (passed, index) == (i % 2 == 0, i)
        assert target is not None and target.storage_id == fast["mat_ids"][key]
    # stored: the six partitions' and the run's verdict; the six as one batch
    stored = [r.event.dagster_event for r in fast["stored"] if r.event is not None]
    assert sorted(
        e.event_specific_data.partition or ""
        for e in stored
        if e.event_type_value == "ASSET_CHECK_EVALUATION"
    ) == ["", *KEYS]
    assert ["ASSET_CHECK_EVALUATION"] * len(KEYS) in fast["batches"]
    # the public calls the hooks stand in for record the same
    other = tmp_path / "public"
    other.mkdir()
    (other / "dagster.yaml").write_text((home / "dagster.yaml").read_text())
    (other / "dagster.yaml").write_text(
        (home / "dagster.yaml").read_text().replace(str(home), str(other))
    )
    public = _run_and_read(other, _job(_public_adder, _public_emit), monkeypatch)
    assert public["meta"] == fast["meta"]
    assert {k: v[:2] for k, v in public["evaluations"].items()} == {
        k: v[:2] for k, v in fast["evaluations"].items()
    }
    assert ["ASSET_CHECK_EVALUATION"] * len(KEYS) not in public["batches"]


def test_the_hooks_fall_back_to_the_public_calls_where_the_internals_differ() -> None:
    """A Dagster whose contexts lack the private attributes (renamed in an upgrade): the adapter
    calls ``add_asset_metadata`` and ``log_event`` instead."""
    calls: list[tuple] = []

    class OpContext:  # no _events, no _step_execution_context
        def log_event(self, event: object) -> None:
            calls.append(("log_event", event))

    class Context:
        op_execution_context = OpContext()

        def add_asset_metadata(self, metadata, asset_key=None, partition_key=None) -> None:
            calls.append(("add_asset_metadata", dict(metadata), asset_key, partition_key))

    key = dg.AssetKey("numbered")
    internals.partition_metadata_adder(Context())({"n": 1}, key, "m01")  # type: ignore[arg-type]
    evaluation = dg.AssetCheckEvaluation(asset_key=key, check_name="even", passed=True)
    internals.emit_check_evaluations(Context(), [evaluation])  # type: ignore[arg-type]
    assert calls == [("add_asset_metadata", {"n": 1}, key, "m01"), ("log_event", evaluation)]
