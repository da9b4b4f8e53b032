"""cyclebench science layer: pure, vectorised functions, one module per stage of the method.

No Dagster import anywhere in this package. SI units inside; column and argument names carry the
unit wherever it is not SI (``speed_rpm``, ``pressure_bar``, ``crank_deg``). A package's
``__init__`` only says what it holds; every name is imported from the module that defines it.

The stages import only downward (the ``layers`` contract of ``.importlinter``): ``core`` at the
bottom, then ``cycle``, ``bench``, ``combustion``, ``exhaust``, ``measurement``, ``report``; the
synthetic bench on top imports only ``core``.

- ``core``: the shared domain: the quantity registry, units, errors, TOML reading, the natural
  ordering, fuels and species, engine geometry, the thermodynamic primitives, the engine map, the
  GUM tools and the instruments' accuracy;
- ``cycle``: drive cycle, vehicle, engine trace and operating points (docs/method.md §1-4);
- ``bench``: bench files to pegged, TDC-referenced pressure cycles (§5);
- ``combustion``: heat release and combustion metrics (§6);
- ``exhaust``: fuel flows, emissions and their cycle weighting (§7, §11);
- ``measurement``: one measurement's whole analysis, combustion and exhaust joined (§6-7);
- ``report``: the campaign report's tables, statements and figures (§8);
- ``synthetic``: the synthetic bench that writes a campaign with its ground truth.
"""
