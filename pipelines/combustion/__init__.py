"""Combustion stage: from pegged pressure cycles to heat release and combustion metrics
(docs/method.md §6).

- ``trapped_mass``: trapped mass and IVC temperature (logged air flow, or an assumed temperature);
- ``heat_release``: apparent net and gross heat release (Eq. 17), the filter, the fuel burn;
- ``metrics``: IMEP, pmax, burn points per cycle and of the mean cycle, brake side, energy closure;
- ``events``: the combustion events of a heat release rate (pilot, low-temperature, main): SOCs, heats;
- ``_kernels``: the numba kernels of ``metrics`` (private);
- ``_kernel_tools``: the kernels' building blocks and parameter records (private);
- ``injection``: SOI, injection duration (every pulse, the main one) and ignition delays;
- ``noise``: pressure-rise rate, combustion noise dB, ringing;
- ``cycle_statistics``: cycle-to-cycle variability, misfire and partial burn;
- ``diagnostics``: polytropic sensor diagnostics;
- ``wall_calibration``: the wall heat's scale fitted so a motored cycle's heat release closes;
- ``indicating``: the indicating metrics of a measurement, gathered from the modules above;
- ``uncertainty``: the metrics' uncertainty from the TDC, pegging and gain calibrations.
"""
