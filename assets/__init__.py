"""The Dagster layer: thin wiring of the science in ``pipelines`` into assets, jobs and storage.

- ``definitions``: the one Dagster ``Definitions`` of cyclebench;
- ``defs``: the assets, checks, jobs, sensors and schedules, a package;
- ``storage``: the warehouse's files, compaction, landing folder and views, a package;
- ``io_manager``: the warehouse IO manager (Parquet under ``<warehouse>/<asset>/``);
- ``resources``: the settings resource (warehouse, landing folder, the steps' knobs);
- ``environment``: every environment variable cyclebench reads, with its default;
- ``partitions``: one dynamic partition per bench measurement;
- ``per_measurement``: the per-measurement framework: one factory for each step's assets and their checks;
- ``checks``: what the asset checks share;
- ``figures``: figures as files and as Dagster metadata;
- ``executors``: the executors of launched runs;
- ``pipeline_run``: the whole pipeline in one call (``cyclebench demo`` / ``run``);
- ``instance``: the Dagster instance the CLI and the UI share (SQLite files, or PostgreSQL);
- ``run_health``: runs whose process died, marked failed so they block nothing;
- ``sqlite_event_log``: the older import path of the instance, kept for dagster.yaml files that name it;
- ``dagster_internals``: the one module on Dagster's private API, with its contract test;
- ``demo``: the demo's synthetic campaign.
"""
