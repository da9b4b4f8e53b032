"""The shared domain every stage builds on, at the bottom of ``pipelines/`` (it imports no stage).

- ``quantities``: the quantity registry (label, unit, decimals, per-cycle or mean, crank angle or
  not, with an uncertainty or not, headline or not) of every column the warehouse, the views and
  the report show;
- ``units``: unit conversions and physical constants used by more than one stage;
- ``errors``: the errors of the readers and validators;
- ``toml_values``: typed reading of TOML tables;
- ``toml_schema``: the pydantic base of the TOML schemas, whose errors name the file, the key
  and the rule;
- ``ordering``: the one natural ordering of operating points and fuels;
- ``species``: the gas components' atoms, formation enthalpies and LHVs (Cantera's NASA data);
- ``fuels``: the fuel registry (``pipelines/data/fuels.toml``): every fuel's properties from its
  composition, Table 6 beside, blends;
- ``humidity``: the NOx intake-humidity correction (40 CFR 1065.670);
- ``geometry``: the slider-crank cylinder volume and its derivative;
- ``thermodynamics``: gamma laws, trapped mass, wall heat transfer;
- ``gas_properties``: caloric data of the charge from its composition (NASA polynomials, Justi);
- ``friction``: friction mean effective pressure (the Chen-Flynn correlation);
- ``engine_map``: a tabulated engine map, bilinear interpolation, mapping to another engine;
- ``cycle_estimate``: the rate between the measured points and its model uncertainty (the bench
  plan judges a plan by it, the exhaust stage estimates the cycle with it);
- ``gum``: the GUM tools (propagation, sensitivity coefficients, Monte Carlo, budgets);
- ``accuracy``: the instruments' accuracy and the ``[uncertainty]`` table of ``campaign.toml``;
- ``structure_attenuation``: the combustion-noise meter's structure-attenuation table
  (``campaign.toml [noise]``), checked;
- ``helper_processes``: the pipe and the feeding loop of helper processes (``python -m``) that
  the synthetic bench and the report's figures run tasks on.
"""
