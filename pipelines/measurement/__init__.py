"""Measurement stage: one measurement's whole analysis, joining the combustion and exhaust stages
(docs/method.md §6-7), below the report.

- ``analysis``: one measurement's combustion analysis as the heat-release and combustion-metrics
  assets run it (the charge from the exhaust results, gates, u re-runs);
- ``cylinders``: every cylinder's pressure cycles and metrics;
- ``energy_balance``: combustion efficiency from the exhaust and the pressure, the energy balance.
"""
