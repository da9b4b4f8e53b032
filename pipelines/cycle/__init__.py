"""Drive-cycle stage: from the WLTC and a vehicle to the engine trace and the bench operating
points that stand for it (docs/method.md §1-4).

- ``wltc``: the WLTC drive cycle (class selection, speed trace, distances);
- ``downscaling``: WLTC downscaling, speed capping and distance compensation (GTR 15 Annex 1);
- ``vehicle``: the vehicle, engine and bench set-up, validated from TOML;
- ``dynamics``: longitudinal vehicle dynamics, from the speed trace to engine speed and torque;
- ``engine_trace``: the engine trace of a vehicle over the cycle and the checks on it;
- ``gearshift``: WLTP gear selection for manual gearboxes (GTR 15 Annex 2), a package;
- ``suite_vehicle``: a vehicle of the gear-shift suite's tables as a pipeline vehicle;
- ``clustering``: density-based grid clustering of the operating points (paper §3);
- ``coverage``: how much of the cycle the bench operating points stand for;
- ``op_selection``: how well N operating points stand for the cycle, and a better selection;
- ``bench_plan``: the test plan, the grid OPs plus idle and high-power points that cover the cycle.
"""
