"""What the hooks of ``assets/dagster_internals.py`` save against the public calls they stand in
for: a run shaped like the demo's bench run on the instance cyclebench writes (8 partitioned
assets and 8 partitioned checks over 35 dynamic partitions, one run over the range: 280
per-partition metadata calls, 280 check evaluations, about 900 events), timed per mode:

- ``hooks``: as cyclebench runs;
- ``public_emit``: ``log_event`` for each evaluation instead of :func:`emit_check_evaluations`;
- ``public_adder``: ``context.add_asset_metadata`` instead of :func:`partition_metadata_adder`;
- ``public``: both public;
- ``dagster_sqlite``: both public on Dagster's own SQLite event log (no pooled storage).

    .venv/bin/python benchmarks/bench_dagster_hooks.py MODE

Run on demand after a Dagster upgrade (docs/operations.md, "Upgrading Dagster"); not a test.
"""

import os
import sys
import tempfile
import time
from pathlib import Path

import dagster as dg

from assets import dagster_internals as internals
from assets.instance import dagster_yaml, ensure_dagster_home

mode = sys.argv[1] if len(sys.argv) > 1 else "hooks"
N, M = 35, 8
parts = dg.DynamicPartitionsDefinition(name="measurement")
keys = [f"c/m{i:02d}" for i in range(N)]


def public_adder(context):
    return lambda meta, k, p: context.add_asset_metadata(meta, asset_key=k, partition_key=p)


def public_emit(context, evaluations):
    for e in evaluations:
        context.op_execution_context.log_event(e)


adder = internals.partition_metadata_adder if mode in ("hooks", "public_emit") else public_adder
emit = internals.emit_check_evaluations if mode in ("hooks", "public_adder") else public_emit
timing = {"meta": 0.0, "checks": 0.0}


def make(i):
    @dg.asset(name=f"a{i}", partitions_def=parts, backfill_policy=dg.BackfillPolicy.single_run())
    def a(context: dg.AssetExecutionContext) -> dg.MaterializeResult:
        t = time.perf_counter()
        add = adder(context)
        for j, k in enumerate(context.partition_keys):
            add({"imep_bar": float(j), "valid_cycles": j}, context.asset_key, k)
        timing["meta"] += time.perf_counter() - t
        return dg.MaterializeResult(metadata={"n": len(context.partition_keys)})

    @dg.asset_check(asset=a, partitions_def=parts, name=f"c{i}")
    def c(context: dg.AssetCheckExecutionContext) -> dg.AssetCheckResult:
        t = time.perf_counter()
        ks = list(context.partition_keys)
        targets = internals.target_materializations(context.instance, a.key, ks)
        emit(
            context,
            [
                dg.AssetCheckEvaluation(
                    asset_key=a.key,
                    check_name=f"c{i}",
                    passed=True,
                    partition=k,
                    metadata={"x": 1.0},
                    target_materialization_data=targets.get(k),
                )
                for k in ks
            ],
        )
        timing["checks"] += time.perf_counter() - t
        return dg.AssetCheckResult(passed=True)

    return [a, c]


defs = [d for i in range(M) for d in make(i)]
with tempfile.TemporaryDirectory() as tmp:
    os.environ.pop("DAGSTER_HOME", None)
    home = ensure_dagster_home(Path(tmp) / "wh")
    if mode == "dagster_sqlite":
        text = dagster_yaml(home, postgres=False)
        (home / "dagster.yaml").write_text(text[: text.index("event_log_storage:")])
    with dg.DagsterInstance.from_config(str(home)) as inst:
        inst.add_dynamic_partitions("measurement", keys)
        t = time.perf_counter()
        r = dg.materialize(
            defs,
            instance=inst,
            tags={
                "dagster/asset_partition_range_start": keys[0],
                "dagster/asset_partition_range_end": keys[-1],
            },
            raise_on_error=True,
        )
        total = time.perf_counter() - t
        n = len(inst.all_logs(r.run_id))
        print(
            f"{mode:15s} {type(inst.event_log_storage).__name__:28s} run {total:6.2f} s  "
            f"metadata calls {timing['meta']:5.2f} s  check steps {timing['checks']:5.2f} s  events {n}"
        )
