"""Exhaust stage: fuel properties, fuel flows from the scales, emissions per measurement and their
cycle weighting (docs/method.md §7).

- ``fuel_flow``: mass flows from the scale logs, substitution ratio, BSFC, brake efficiency;
- ``emissions``: steady-window means, lambda three ways, exhaust flow, brake-specific emissions;
- ``rules``: every rule the analyzer and fuel-scale stage can break;
- ``plausibility``: the physical plausibility gates of the analyzer and fuel-scale logs;
- ``cycle_weighting``: the emissions weighted by each operating point's share of the cycle;
- ``cycle_results``: g/km and l/100 km over every second of the cycle, each part apart;
- ``uncertainty``: the uncertainty budgets of the fuel flows, the SR and the emissions (§11);
- ``significance``: which changes between fuels the uncertainty makes significant.
"""
