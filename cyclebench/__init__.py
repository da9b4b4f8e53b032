"""The ``cyclebench`` command line.

- ``cli``: the command and its subcommands;
- ``cmd_gearshift``: ``cyclebench gearshift``, WLTP gear selection for a fleet;
- ``cmd_synth``: ``cyclebench synth``, the synthetic bench campaign;
- ``cmd_check``: ``cyclebench check``, every file and view of a warehouse verified;
- ``cmd_plan``: ``cyclebench plan``, the test plan of a vehicle as a campaign template;
- ``cmd_warmup``: ``cyclebench warmup``, the numba kernels compiled and cached once at install;
- ``sql_output``: ``cyclebench sql`` output as a text table, CSV or JSON.
"""
