"""The one module of cyclebench that uses Dagster's private API (``dagster._...`` and private
attributes), pinned to the ``dagster`` version in ``pyproject.toml``. Everything else goes through
``import dagster as dg``; ``tests/test_layout.py`` fails when another module of ``assets/``,
``cyclebench/`` or ``pipelines/`` names ``dagster._`` or one of the attributes below, and
``tests/assets/test_dagster_internals.py`` fails when a Dagster upgrade changes what the hooks
rely on. Each hook exists for speed; each has a public replacement that gives the same results,
only slower (figures of the demo's bench run on the 2-core machine under load, with the command
in ``docs/operations.md``, "Upgrading Dagster"):

1. :class:`PooledSqliteEventLogStorage`, a subclass of Dagster's private
   ``SqliteEventLogStorage`` (``dagster._core.storage.event_log.sqlite``) that overrides its
   private ``_connect`` and uses its private ``_initdb``, ``_initialized_dbs`` and ``_db_lock``:
   one pooled engine per database file, ``PRAGMA synchronous = NORMAL``, and a batch of events
   stored in one transaction per database file (``store_event_batch``) instead of one each.
   Replacement: drop ``event_log_storage`` from ``dagster.yaml`` (Dagster's own SQLite event log
   reads and writes the same files), or the PostgreSQL instance (``docs/deploy.md``).
2. :func:`emit_check_evaluations`: a check's per-measurement ``AssetCheckEvaluation`` events
   built with the private ``DagsterEvent.from_step`` and ``DagsterEventBatchMetadata``
   (``dagster._core.events``) and appended to the private ``OpExecutionContext._events`` (the
   list ``log_event`` appends to), so the event log stores them as one batch.
   Replacement: ``context.log_event(evaluation)`` for each (one transaction per evaluation),
   which it does itself on the PostgreSQL instance.
3. :func:`target_materializations`: the private ``AssetCheckEvaluationTargetMaterializationData``
   (``dagster._core.definitions.asset_checks``) that names the materialisation an evaluation
   checked, so the UI counts the evaluation current until the partition is materialised again
   (Dagster fills it in for an ``AssetCheckResult``, not for a logged evaluation).
   Replacement: none public; without it the evaluations are recorded with no target.
4. :func:`partition_metadata_adder`: per-partition asset metadata written straight into the
   private ``StepExecutionContext._metadata_accumulator`` (reached through the private
   ``OpExecutionContext._step_execution_context``), skipping the check of the public
   ``context.add_asset_metadata(..., partition_key=...)`` that the partition is in the run, which
   reads every dynamic partition from the instance again on each call.
   Replacement: ``context.add_asset_metadata`` (it falls back to it by itself when the attributes
   are missing).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import Any

import dagster as dg
import sqlalchemy as db
from dagster._core.definitions.asset_checks.asset_check_evaluation import (
    AssetCheckEvaluationTargetMaterializationData,
)
from dagster._core.events import (
    DagsterEvent,
    DagsterEventBatchMetadata,
    DagsterEventType,
    generate_event_batch_id,
)
from dagster._core.storage.event_log.sqlite.sqlite_event_log import SqliteEventLogStorage
from dagster._serdes import ConfigurableClassData

PRIVATE_ATTRIBUTES = (
    "_events",
    "_step_execution_context",
    "_metadata_accumulator",
    "_initialized_dbs",
    "_initdb",
    "_db_lock",
    "_connect",
)
"""The private attributes of Dagster's objects the hooks use (``tests/test_layout.py`` keeps them
out of every other module)."""

# ------------------------------------------------------------------ 1. the pooled SQLite event log

SQLITE_BUSY_TIMEOUT_S = 120
MAX_ENGINES = 8
"""Database files whose engine stays open (the index + the runs being written or watched)."""


def _fast_sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA synchronous = NORMAL")
    cursor.close()


class PooledSqliteEventLogStorage(SqliteEventLogStorage):
    """Dagster's ``SqliteEventLogStorage`` with pooled engines and ``synchronous = NORMAL``;
    same files, same schema, so an instance can switch back and forth.

    The event log is one SQLite database per run plus an index database, in
    ``<home>/history/runs`` exactly where Dagster's default puts it. Every partition of every
    per-measurement asset stores planned, materialisation and check events (about 900 events for
    the demo's bench run), so each stored event is made several times cheaper:

    - one pooled SQLAlchemy engine per database file, kept for the few most recent files, instead
      of a new engine and connection for every statement;
    - events handed over in batches (Dagster does so for the planned and materialisation events
      of a run over many partitions when ``DAGSTER_EVENT_BATCH_SIZE`` is set, which
      ``ensure_dagster_home`` does) are stored in one transaction per database file;
    - ``PRAGMA synchronous = NORMAL``. The databases are in WAL mode already (Dagster sets it); in
      WAL mode NORMAL skips the fsync of every commit and syncs at checkpoints, so the database
      stays consistent after a crash and at worst loses the last events before a power cut. The
      warehouse's Parquet files, which are the data, are fsynced on every write regardless.
    """

    def __init__(self, base_dir: str, inst_data: ConfigurableClassData | None = None):
        self._engines: OrderedDict[str, db.engine.Engine] = OrderedDict()
        self._batch_state = threading.local()
        super().__init__(base_dir, inst_data=inst_data)

    @classmethod
    def from_config_value(
        cls, inst_data: ConfigurableClassData | None, config_value: dict[str, Any]
    ) -> PooledSqliteEventLogStorage:
        return cls(inst_data=inst_data, **config_value)

    def _engine(self, shard: str) -> db.engine.Engine:
        engine = self._engines.get(shard)
        if engine is not None:
            self._engines.move_to_end(shard)
            return engine
        engine = db.create_engine(
            self.conn_string_for_shard(shard),
            connect_args={"timeout": SQLITE_BUSY_TIMEOUT_S},
            pool_size=1,
            max_overflow=4,
        )
        db.event.listen(engine, "connect", _fast_sqlite_pragmas)
        if shard not in self._initialized_dbs:
            self._initdb(engine)
            self._initialized_dbs.add(shard)
        self._engines[shard] = engine
        while len(self._engines) > MAX_ENGINES:
            _, old = self._engines.popitem(last=False)
            old.dispose()
        return engine

    @contextmanager
    def _connect(self, shard: str) -> Iterator[db.engine.Connection]:
        batch = getattr(self._batch_state, "connections", None)
        if batch is not None:  # inside store_event_batch (this thread holds the lock already)
            conn = batch.get(shard)
            if conn is None:
                conn = self._engine(shard).connect()
                conn.begin()
                batch[shard] = conn
            yield conn
            return
        with self._db_lock:
            with self._engine(shard).connect() as conn, conn.begin():
                yield conn

    def store_event_batch(self, events: Sequence[dg.EventLogEntry]) -> None:
        """Store ``events`` (a batch Dagster hands over when ``DAGSTER_EVENT_BATCH_SIZE`` is set:
        the planned and materialisation events of a run over many partitions, the check
        evaluations of :func:`emit_check_evaluations`) in one transaction per database file
        instead of one per event; all of them or, on an error, none (Dagster then stores them one
        by one)."""
        connections: dict[str, db.engine.Connection] = {}
        with self._db_lock:
            self._batch_state.connections = connections
            try:
                for event in events:
                    self.store_event(event)
                for conn in connections.values():
                    conn.commit()
            except BaseException:
                for conn in connections.values():
                    conn.rollback()
                raise
            finally:
                self._batch_state.connections = None
                for conn in connections.values():
                    conn.close()

    def dispose(self) -> None:
        for engine in self._engines.values():
            engine.dispose()
        self._engines.clear()
        super().dispose()


# ------------------------------------------------------------- 2. check evaluations as one batch


def emit_check_evaluations(
    context: dg.AssetCheckExecutionContext, evaluations: Sequence[dg.AssetCheckEvaluation]
) -> None:
    """Log ``evaluations`` as the step's events, as ``context.log_event`` does, but handed to the
    event log as one batch (Dagster's batch metadata, as it does for the materialisations of a
    run over many partitions): with ``DAGSTER_EVENT_BATCH_SIZE`` set (cyclebench's instance sets
    it) they are stored in one transaction instead of one per evaluation. They come out in the
    step's event stream before the run's verdict, as logged events do. Logs them one by one
    (``log_event``) on another event log than :class:`PooledSqliteEventLogStorage` (Dagster's
    own storages accept no check evaluations in a batch) and where Dagster's internals differ."""
    if not evaluations:
        return
    op_context = context.op_execution_context
    events = getattr(op_context, "_events", None)
    if not isinstance(events, list) or not isinstance(
        context.instance.event_log_storage, PooledSqliteEventLogStorage
    ):  # another storage (PostgreSQL's) refuses check evaluations in a batch
        for evaluation in evaluations:
            op_context.log_event(evaluation)
        return
    step_context = op_context.get_step_execution_context()
    batch_id, last = generate_event_batch_id(), len(evaluations) - 1
    for i, evaluation in enumerate(evaluations):
        events.append(  # the list OpExecutionContext.log_event appends to
            DagsterEvent.from_step(
                event_type=DagsterEventType.ASSET_CHECK_EVALUATION,
                step_context=step_context,
                event_specific_data=evaluation,
                message=f"Asset check '{evaluation.check_name}' on "
                f"'{evaluation.asset_key.to_user_string()}' "
                + ("passed" if evaluation.passed else "did not pass")
                + f" for partition '{evaluation.partition}'.",
                batch_metadata=DagsterEventBatchMetadata(batch_id, i == last),
            )
        )


# ------------------------------------------------------- 3. the materialisation a check judged


def target_materializations(
    instance: dg.DagsterInstance, asset_key: dg.AssetKey, keys: Sequence[str]
) -> dict[str, AssetCheckEvaluationTargetMaterializationData]:
    """The latest materialization of each partition ``keys`` of ``asset_key`` (two queries), as
    the ``target_materialization_data`` of an ``AssetCheckEvaluation``: an evaluation names the
    one it checked, so the UI counts it current until the partition is materialised again."""
    ids = instance.event_log_storage.get_latest_storage_id_by_partition(
        asset_key, dg.DagsterEventType.ASSET_MATERIALIZATION, set(keys)
    )
    if not ids:
        return {}
    records = instance.fetch_materializations(
        dg.AssetRecordsFilter(asset_key=asset_key, storage_ids=list(ids.values())),
        limit=len(ids),
    ).records
    by_id = {r.storage_id: r for r in records}
    return {
        key: AssetCheckEvaluationTargetMaterializationData(
            storage_id=sid, run_id=by_id[sid].run_id, timestamp=by_id[sid].timestamp
        )
        for key, sid in ids.items()
        if sid in by_id
    }


# ----------------------------------------------------------------- 4. per-partition metadata

PartitionMetadataAdder = Callable[[Mapping[str, object], dg.AssetKey, str], None]


def partition_metadata_adder(context: dg.AssetExecutionContext) -> PartitionMetadataAdder:
    """``context.add_asset_metadata(metadata, asset_key, partition_key)``, the same call without
    its per-call check that the partition is in the run (which reads every dynamic partition from
    the instance again: about 10 ms a call, 300 calls for the demo's bench run; the keys given
    must be the run's own). Falls back to the public call where Dagster's internals differ."""
    step = getattr(context.op_execution_context, "_step_execution_context", None)
    if step is None or not hasattr(
        getattr(step, "_metadata_accumulator", None), "with_additional_asset_metadata"
    ):
        return lambda meta, asset_key, key: context.add_asset_metadata(
            meta, asset_key=asset_key, partition_key=key
        )

    def add(meta: Mapping[str, object], asset_key: dg.AssetKey, key: str) -> None:
        step._metadata_accumulator = step._metadata_accumulator.with_additional_asset_metadata(
            asset_key=asset_key, partition_key=key, metadata=meta
        )

    return add
