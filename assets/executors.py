"""Executors of launched runs (UI, daemon, ``dagster job execute``), chosen by configuration.

The executor of launched runs (UI, daemon, ``dagster job execute``) is configuration, not code:

- ``CYCLEBENCH_EXECUTOR=in_process`` (default): every step in the run's process, which suits the
  sub-second steps of this pipeline best.
- ``CYCLEBENCH_EXECUTOR=multiprocess``: Dagster's multiprocess executor, one process per step,
  at most ``CYCLEBENCH_MAX_CONCURRENT`` (default 2) at once.
- ``CYCLEBENCH_EXECUTOR=dask``: dagster-dask; steps are submitted to the Dask scheduler at
  ``CYCLEBENCH_DASK_ADDRESS`` (``tcp://host:8786``), or to a local cluster started for the run
  when it is unset. dagster-dask 0.29.27 hands the run record to ``Client.submit`` as it is,
  and dask >= 2024.12 walks every tuple argument, which Dagster's partition-subset records
  refuse (``Iteration is not allowed on @record KeyRangesPartitionsSubset``): every partitioned
  run fails. ``PickledArgsDaskExecutor`` below is dagster-dask's executor with the step's
  arguments pickled into one bytes argument, so dask has nothing to walk.

(``cyclebench run`` / ``demo`` call ``execute_in_process`` and are always in process.)
"""

from __future__ import annotations

import pickle
from collections.abc import Iterator, Sequence
from typing import Any

import dagster as dg

from assets import environment
from pipelines.core.errors import ConfigError

EXECUTORS = environment.EXECUTORS


def _step_on_dask_worker(dependencies: Sequence[Any], payload: bytes) -> list[Any]:
    """Run one step on a Dask worker (``dependencies`` only orders the futures)."""
    from dagster_dask.executor import query_on_dask_worker

    return list(query_on_dask_worker(dependencies, *pickle.loads(payload)))


def _pickled_dask_executor_def() -> dg.ExecutorDefinition:
    from dagster_dask import dask_executor
    from dagster_dask.executor import DaskExecutor, get_dask_resource_requirements

    class PickledArgsDaskExecutor(DaskExecutor):
        """dagster-dask's executor, the step arguments pickled (see the module docstring)."""

        def execute(self, plan_context: Any, execution_plan: Any) -> Iterator[Any]:
            import dask.distributed

            if not plan_context.instance.is_persistent:
                raise dg.DagsterInvariantViolationError(
                    "the dask executor needs a persistent instance (set DAGSTER_HOME)"
                )
            job_name = plan_context.job_name
            if self.cluster_type == "existing":
                cluster: Any = self.cluster_configuration["address"]
            elif self.cluster_type == "local":
                cluster = dask.distributed.LocalCluster(**self.build_dict(job_name))
            else:
                raise dg.DagsterInvariantViolationError(
                    f"cluster type {self.cluster_type!r}: cyclebench configures 'existing' or "
                    "'local' (a remote scheduler address covers the other deployments)"
                )
            instance_ref = plan_context.instance.get_ref()
            with dask.distributed.Client(cluster) as client:
                futures: dict[str, Any] = {}
                for level in execution_plan.get_steps_to_execute_by_level():
                    for step in level:
                        deps = [
                            futures[key]
                            for step_input in step.step_inputs
                            for key in step_input.dependency_keys
                        ]
                        payload = pickle.dumps(
                            (
                                plan_context.reconstructable_job,
                                plan_context.dagster_run,
                                plan_context.run_config,
                                [step.key],
                                instance_ref,
                                execution_plan.known_state,
                            )
                        )
                        futures[step.key] = client.submit(
                            _step_on_dask_worker,
                            deps,
                            payload,
                            key=f"{job_name}.{step.key}.{plan_context.run_id}",
                            resources=get_dask_resource_requirements(step.tags),
                        )
                done = dask.distributed.as_completed(list(futures.values()), with_results=True)
                for _future, events in done:
                    yield from events

    @dg.executor(
        name="dask",
        config_schema=dask_executor.config_schema,
        requirements=dg.multiple_process_executor_requirements(),
    )
    def pickled_args_dask_executor(init_context: dg.InitExecutorContext) -> DaskExecutor:
        ((kind, cluster_config),) = init_context.executor_config["cluster"].items()
        return PickledArgsDaskExecutor(kind, cluster_config)

    return pickled_args_dask_executor


def executor_from_env() -> dg.ExecutorDefinition:
    """The executor named by ``CYCLEBENCH_EXECUTOR`` (see the module docstring)."""
    name = environment.value("CYCLEBENCH_EXECUTOR")
    if name == "in_process":
        return dg.in_process_executor
    if name == "multiprocess":
        limit = environment.integer("CYCLEBENCH_MAX_CONCURRENT")
        return dg.multiprocess_executor.configured({"max_concurrent": limit})
    if name == "dask":
        address = environment.value("CYCLEBENCH_DASK_ADDRESS")
        cluster = {"existing": {"address": address}} if address else {"local": {}}
        return _pickled_dask_executor_def().configured({"cluster": cluster})
    raise ConfigError(
        "$CYCLEBENCH_EXECUTOR", "executor", f"{name!r}: choose one of {', '.join(EXECUTORS)}"
    )
