"""WLTP gear selection for manual gearboxes: UN GTR 15 Annex 2 (amendment 6 draft), with the
downscaling, capping and distance compensation of Annex 1 §8-9 in front of it.

This reproduces the behaviour of the UNECE gear-shift calculation tool (Heinz Steven, program
version 08.10.2019) as its HORIBA MATLAB port does for the 125 published verification cases; the
places where that reference deviates from, or interprets, the regulation's text are listed in
``docs/gearshift.md``.

Modules, by the paragraphs of Annex 2 they implement:

- :mod:`~pipelines.cycle.gearshift.model`: the vehicle (§2), the reference suite's switches, the
  per-second result;
- :mod:`~pipelines.cycle.gearshift.speeds`: §2 vehicle figures (n_idle, n_min_drive, n95_high,
  v_max and ng_vmax, n_max, ASM) and the available power (§3.4), with the reference's trace
  where it does not cover the required power;
- :mod:`~pipelines.cycle.gearshift.phases`: driving phases per second (§3.3, §4);
- :mod:`~pipelines.cycle.gearshift.possible_gears`: §3.2-3.5 engine speeds, the possible gears by
  engine speed and the possible gears to be used, the clutch states at low engine speed, the
  gear sequence before the corrections;
- :mod:`~pipelines.cycle.gearshift.corrections`: the §4 (a)-(f) corrections (numba kernels);
- :mod:`~pipelines.cycle.gearshift.calculation`: :func:`calculate_gearshift`, the whole
  procedure for one trace, in that order;
- :mod:`~pipelines.cycle.gearshift.suite`: the UNECE verification suite's tables (read them, run
  the cases).
"""
