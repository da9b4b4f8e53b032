"""Partitions: one dynamic partition per bench measurement, keyed ``<campaign>/<measurement>``."""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

import dagster as dg
from upath import UPath

from assets.storage.landing import (
    forget_measurement,
    landing_keys,
    measurement_key,
    purge_campaign,
    removed_keys,
    split_measurement_key,
    warehouse_keys,
)

__all__ = [
    "MEASUREMENT_PARTITIONS_NAME",
    "PRUNE_MAX_SHARE",
    "PruneRefused",
    "check_prune",
    "measurement_key",
    "measurement_partitions",
    "register_measurements",
    "split_measurement_key",
]

MEASUREMENT_PARTITIONS_NAME = "measurement"
measurement_partitions = dg.DynamicPartitionsDefinition(name=MEASUREMENT_PARTITIONS_NAME)

PRUNE_MAX_SHARE = 0.5
"""The largest share of the warehouse's measurements one ``--prune`` removes without
``--force-prune``: a landing that lost more than half of them at once is more likely unmounted,
half-copied or pointed at the wrong folder than cleared on purpose."""


REMOVALS_LOG = "removals.jsonl"
"""The warehouse's record of every measurement it lost to the landing: one JSON line each
(``removed_at``, ``key``, ``reason``), appended, never rewritten."""


def log_removal(warehouse: str, key: str, reason: str) -> None:
    """Append the removal of measurement ``key`` to the warehouse's :data:`REMOVALS_LOG`."""
    line = json.dumps({"removed_at": datetime.now(UTC).isoformat(), "key": key, "reason": reason})
    log = UPath(warehouse) / REMOVALS_LOG
    if log.protocol in ("", "file", "local"):
        with log.open("a", encoding="utf-8") as f:
            f.write(line + "\n")
    else:  # an object store appends by rewriting
        log.write_text((log.read_text() if log.exists() else "") + line + "\n")


class PruneRefused(Exception):
    """A prune that would empty the warehouse, or most of it: nothing was removed."""


def check_prune(landing: Path, n_landing: int, campaigns: dict[str, int], n_warehouse: int) -> None:
    """Refuse (:class:`PruneRefused`) a prune of the ``campaigns`` (name -> measurements in the
    warehouse) over a ``landing`` that holds ``n_landing`` complete measurements when that landing
    is empty or unreadable, or when the prune would remove more than :data:`PRUNE_MAX_SHARE` of the
    ``n_warehouse`` measurements the warehouse holds."""
    if not campaigns:
        return
    listed = ", ".join(f"{c} ({n})" for c, n in sorted(campaigns.items()))
    removed = sum(campaigns.values())
    how = "give --force-prune to remove them anyway, or `cyclebench purge --campaign NAME` for one"
    if n_landing == 0:
        raise PruneRefused(
            f"--prune over {landing}: the landing holds no complete measurement (missing, empty, "
            f"unreadable or unmounted?); it would remove every campaign of the warehouse: "
            f"{listed}. Nothing was removed; check the landing, or {how}"
        )
    if n_warehouse and removed / n_warehouse > PRUNE_MAX_SHARE:
        raise PruneRefused(
            f"--prune over {landing}: it would remove {removed} of the warehouse's {n_warehouse} "
            f"measurements at once (more than {PRUNE_MAX_SHARE:.0%}): {listed}. Nothing was "
            f"removed; check the landing, or {how}"
        )


def register_measurements(
    instance: dg.DagsterInstance,
    landing: Path,
    *,
    progress: Callable[[str], None] = print,
    prune: bool = True,
    warehouse: str | None = None,
    prune_campaigns: bool = False,
    force_prune: bool = False,
    purged: list[str] | None = None,
) -> list[str]:
    """Add a dynamic partition for every complete measurement in ``landing``; with ``prune``, drop
    partitions whose files are gone. Returns the landing's keys in the instance's partition order
    (a contiguous range, so one run can cover them all).

    With ``warehouse``, the warehouse follows the landing: a measurement that is no longer in the
    landing (deleted, renamed, refused at registration) while its campaign folder is still there
    loses its rows in every per-measurement artefact; one whose whole campaign folder is gone
    keeps them (an unmounted or emptied landing never empties the warehouse) unless
    ``prune_campaigns``, which removes those campaigns altogether (refused by :func:`check_prune`,
    before anything is removed, over an empty landing or when it would remove more than
    :data:`PRUNE_MAX_SHARE` of the warehouse, unless ``force_prune``). The keys removed are appended
    to ``purged``."""
    keys, refused = landing_keys(landing)
    for label, reason in refused:
        progress(f"set aside {label}: {reason}")
    known = instance.get_dynamic_partitions(MEASUREMENT_PARTITIONS_NAME)
    wanted = set(keys)
    if warehouse is not None:
        gone, kept = removed_keys(warehouse, landing, wanted, set(known))
        for key in gone:
            forget_measurement(warehouse, key)
            log_removal(warehouse, key, f"no longer in {landing}")
            progress(f"removed from the warehouse: {key} (no longer in {landing})")
        campaigns_kept = sorted({split_measurement_key(k)[0] for k in kept})
        if prune_campaigns:
            counts = Counter(split_measurement_key(k)[0] for k in kept)
            if not force_prune:
                n_warehouse = len(warehouse_keys(warehouse) | set(gone) | set(kept))
                check_prune(landing, len(keys), dict(counts), n_warehouse)
            for campaign in campaigns_kept:
                removed = purge_campaign(warehouse, campaign)
                for key in removed:
                    log_removal(warehouse, key, f"--prune: campaign {campaign} not in {landing}")
                gone += removed
                progress(
                    f"removed campaign {campaign} from the warehouse (--prune): "
                    f"{len(removed)} measurements, {', '.join(removed) or 'no rows'}"
                )
        elif campaigns_kept:
            progress(
                f"kept in the warehouse: campaign(s) {', '.join(campaigns_kept)} not in {landing} "
                "(unmounted?); `cyclebench purge --campaign NAME` or `run --prune` removes them"
            )
        if purged is not None:
            purged.extend(gone)
    if prune:
        stale = [k for k in known if k not in wanted]
        for key in stale:
            instance.delete_dynamic_partition(MEASUREMENT_PARTITIONS_NAME, key)
        known = [k for k in known if k in wanted]
    known_set = set(known)
    new = [k for k in keys if k not in known_set]
    if new:
        instance.add_dynamic_partitions(MEASUREMENT_PARTITIONS_NAME, new)
    ordered = instance.get_dynamic_partitions(MEASUREMENT_PARTITIONS_NAME)
    return [k for k in ordered if k in wanted]
