"""The ``cyclebench`` command line.

- ``cli``: the command and its subcommands;
- ``cmd_gearshift``: ``cyclebench gearshift``, WLTP gear selection for a fleet;
- ``cmd_synth``: ``cyclebench synth``, the synthetic bench campaign;
- ``cmd_check``: ``cyclebench check``, every file and view of a warehouse verified;
- ``sql_output``: ``cyclebench sql`` output as a text table, CSV or JSON.
"""
