"""The names this module had before the instance moved to :mod:`assets.instance` and the pooled
event log to :mod:`assets.dagster_internals`, kept so that a ``dagster.yaml`` naming
``module: assets.sqlite_event_log`` / ``class: PooledSqliteEventLogStorage`` (one copied from an
older cyclebench) still loads, and so that older imports keep working."""

from assets.dagster_internals import MAX_ENGINES, PooledSqliteEventLogStorage
from assets.instance import EVENT_BATCH_SIZE, dagster_yaml, ensure_dagster_home

__all__ = [
    "EVENT_BATCH_SIZE",
    "MAX_ENGINES",
    "PooledSqliteEventLogStorage",
    "dagster_yaml",
    "ensure_dagster_home",
]
