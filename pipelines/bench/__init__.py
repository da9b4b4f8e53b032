"""Bench stage: from the files of a test-bench campaign to pegged, TDC-referenced pressure cycles
(docs/method.md §5; the file contract is docs/bench_data.md).

- ``contract``: ``campaign.toml`` and ``measurement.toml``, the landing-folder layout;
- ``campaign_schema``: the declarative schema of ``campaign.toml`` and ``measurement.toml``;
- ``rules``: every rule a bench file can break, and :func:`~pipelines.bench.rules.fail`;
- ``copies``: a measurement folder that is a byte-identical copy of another (``identical-capture``);
- ``config``: the settings of the crank-angle conversion (``CrankAngleConfig``);
- ``readers``: strict readers of every file form (pressure captures, logs);
- ``mdf4``: the ASAM MDF4 forms' channels (asammdf), for the readers;
- ``encoder``: the encoder channels A/Z decoded into crank angle;
- ``cycles``: cycle splitting, resampling to the grid, flags, pegging;
- ``tdc``: firing TDC from motored recordings, the thermodynamic loss angle;
- ``loss_angle``: the thermodynamic loss angle of a motored trace (heat-release shaping);
- ``crank_angle``: the time-domain and crank-angle-domain paths to averaged cycles;
- ``cylinder_layout``: firing order, TDC offsets and the ``pressure_<k>`` channels;
- ``injection_channel``: the optional injection channel and its rules;
- ``plausibility``: the physical plausibility gates of bench data;
- ``crosschecks``: cross-checks against the campaign (TDC probe and motored recordings) and
  the measurement's own physics (volumetric efficiency, fuel burn against the fuel fed).
"""
