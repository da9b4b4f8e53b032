"""The ``cyclebench`` command.

cyclebench demo                      the whole pipeline on the bundled defaults into ./warehouse
cyclebench run --warehouse DIR [--vehicle FILE] [--landing DIR] [--prune]
cyclebench purge --warehouse DIR --campaign NAME [--campaign NAME ...]
cyclebench sql "SELECT ..." | --file sql/NAME.sql  [--warehouse DIR] [--format table|csv|json|xlsx]
                                     [--output FILE] [--headers names|units] [--max-rows N]
                                     [--timeout S] [--memory-limit 4GiB] [--temp-dir DIR]
cyclebench ui [--port 3000]          Dagster webserver + daemon on 127.0.0.1
cyclebench pending --warehouse DIR --landing DIR   what landing_sensor would start now (dry run)
cyclebench gearshift --suite DIR --out FILE.parquet [--cases 1,5,9]
cyclebench synth --out DIR [--seed N]
cyclebench warmup                    compile and cache the numba kernels (make env runs it)

Every option's value is checked by its rule as it is parsed (:func:`option`, the rules of
:mod:`assets.environment`) and every CYCLEBENCH_* variable before a command starts
(:func:`check_environment`): a bad one is one line ``cyclebench...: <setting>=<value>: must be
<rule>; ...`` and exit status 2, as every :class:`UsageError`.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import os
import signal
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

# One BLAS thread per process unless the environment says otherwise: cyclebench's matrices are
# small and its work is already spread over processes (Dagster's steps, the synthetic bench's and
# the figures' helpers); OpenBLAS's own threads spin against them on a shared 2-core machine
# (docs/benchmarks.md). Set before numpy loads, here and in every process the CLI starts.
for _blas_threads in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_blas_threads, "1")

from assets.environment import (  # noqa: E402
    VARIABLES,
    BadSetting,
    Integer,
    MemorySize,
    Number,
    Rule,
    check_all,
)

# Sub-command modules that register themselves (``register(subparsers)``), owned by their stage.
COMMAND_MODULES = (
    "cyclebench.cmd_gearshift",
    "cyclebench.cmd_synth",
    "cyclebench.cmd_check",
    "cyclebench.cmd_plan",
    "cyclebench.cmd_warmup",
)


class UsageError(Exception):
    """A mistake a person can fix: printed as one line ``cyclebench: ...``, exit status 2."""


class Parser(argparse.ArgumentParser):
    """argparse whose mistakes (a bad option value, a missing option) are one line
    ``cyclebench <command>: argument --x: ...`` and exit status 2, without the usage block."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message}; `{self.prog} --help` lists the options\n")


def option(rule: Rule) -> Callable[[str], object]:
    """An argparse ``type`` that parses an option's value by ``rule`` (the rules of
    :mod:`assets.environment`): a value that breaks it is refused by :class:`Parser` in one line
    naming the option, the value and the rule."""

    def parse(text: str) -> object:
        try:
            return rule.parse(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{text!r} must be {exc}") from None

    return parse


class GasName:
    """A gas of the fuel registry (``pipelines/data/fuels.toml``), by name or alias."""

    def parse(self, text: str) -> str:
        from pipelines.core.fuels import default_registry, fuel_properties

        try:
            kind = fuel_properties(text).kind
        except ValueError:
            kind = None
        if kind != "gas":
            raise ValueError(str(self)) from None
        return default_registry().fuel_key(text)

    def __str__(self) -> str:
        from pipelines.core.fuels import default_registry

        reg = default_registry()
        gases = sorted(k for k, v in reg.fuels.items() if v.get("kind") == "gas")
        return f"a gas of the fuel registry ({', '.join(gases)})"


def variable_option(name: str) -> Callable[[str], object]:
    """An argparse ``type`` for an option that sets environment variable ``name``: the
    variable's own rule (:data:`assets.environment.VARIABLES`)."""
    return option(VARIABLES[name].rule)


def check_environment() -> None:
    """Every CYCLEBENCH_* variable checked against its rule before anything starts
    (:func:`assets.environment.check_all`); a bad one is a :class:`UsageError`."""
    try:
        check_all()
    except BadSetting as exc:
        raise UsageError(str(exc)) from None


WRITE_DENIED = {errno.EROFS, errno.EACCES, errno.EPERM}
DISK_FULL = {errno.ENOSPC, errno.EDQUOT}


def describe_os_error(exc: OSError) -> str | None:
    """One line naming the file and the fix for the write failures a person can act on (a
    read-only or full warehouse); None for anything else."""
    where = exc.filename or "the warehouse"
    if exc.errno in DISK_FULL:
        return (
            f"no space left on the device of {where}: free space there, or give --warehouse a "
            "folder on a disk with room, and run again (the warehouse is consistent)"
        )
    if exc.errno in WRITE_DENIED:
        return (
            f"cannot write {where} ({exc.strerror}): the warehouse must be writable by this user; "
            "give --warehouse a writable folder (a read-only copy can still be queried with "
            "`cyclebench sql --warehouse DIR`)"
        )
    return None


def _progress(message: str) -> None:
    print(f"[cyclebench {time.strftime('%H:%M:%S')}] {message}", flush=True)


def _set_env(
    warehouse: Path, landing: Path | None, vehicle: Path | None, min_cycles: int | None = None
) -> None:
    os.environ["CYCLEBENCH_WAREHOUSE"] = str(warehouse.resolve())
    if min_cycles is not None:
        os.environ["CYCLEBENCH_MIN_CYCLES"] = str(min_cycles)
    if landing is not None:
        os.environ["CYCLEBENCH_LANDING"] = str(landing.resolve())
    if vehicle is not None:
        if not vehicle.is_file():
            raise UsageError(f"--vehicle {vehicle}: no such file; give the path of a vehicle TOML")
        os.environ["CYCLEBENCH_VEHICLE"] = str(vehicle.resolve())
    check_environment()


def _landing(args: argparse.Namespace, demo: bool) -> tuple[Path | None, bool]:
    """(--landing, whether to run the bench half). Without --landing and CYCLEBENCH_LANDING,
    ``run`` plans the operating points alone (the method's first step, before any bench test);
    a landing that is given must exist."""
    if demo:
        return Path(args.landing), True
    if args.landing:
        landing, setting = Path(args.landing), f"--landing {args.landing}"
    elif os.environ.get("CYCLEBENCH_LANDING"):
        landing = Path(os.environ["CYCLEBENCH_LANDING"])
        setting = f"CYCLEBENCH_LANDING={landing}"
    else:
        return None, False
    if not landing.is_dir():
        raise UsageError(
            f"{setting}: no such folder ({landing.absolute()}); give the folder the bench writes "
            "its campaigns into (mounted?), or leave it out to plan the operating points alone"
        )
    return (landing if args.landing else None), True


def check_vehicle() -> None:
    """Read the vehicle TOML before anything runs: an error in it is one line naming the file."""
    from pipelines.core.errors import ConfigError
    from pipelines.cycle.vehicle import load_vehicle

    path = os.environ.get("CYCLEBENCH_VEHICLE") or None
    try:
        load_vehicle(Path(path) if path else None)
    except ConfigError as exc:
        setting = "--vehicle / CYCLEBENCH_VEHICLE"
        raise UsageError(
            f"{setting}: {exc}; fix the file (pipelines/data/vehicles/golf4_19tdi_ajm.toml "
            "shows every key) and run again"
        ) from None


def cmd_run(args: argparse.Namespace, *, demo: bool = False) -> int:
    warehouse = Path(args.warehouse)
    landing, bench = _landing(args, demo)
    _set_env(
        warehouse,
        landing,
        Path(args.vehicle) if args.vehicle else None,
        getattr(args, "min_cycles", None),
    )
    if getattr(args, "force_prune", False) and not getattr(args, "prune", False):
        raise UsageError("--force-prune only goes with --prune")
    from assets.partitions import PruneRefused
    from assets.pipeline_run import print_summary, run_pipeline

    started = time.perf_counter()
    check_vehicle()
    if not bench:
        _progress("no --landing (nor CYCLEBENCH_LANDING): the drive-cycle half alone")
    try:
        result = run_pipeline(
            synthesize=demo,
            progress=_progress,
            seed=getattr(args, "seed", 0),
            gas=getattr(args, "gas", "lpg"),
            bench=bench,
            prune=getattr(args, "prune", False),
            force_prune=getattr(args, "force_prune", False),
        )
    except PruneRefused as exc:
        raise UsageError(str(exc)) from exc
    if not (warehouse / "warehouse.duckdb").exists():  # the drive-cycle half failed on a fresh one
        for failure in result.failures:
            print(f"FAILED {failure}", file=sys.stderr)
        return 1
    print_summary(result)
    _progress(f"done in {time.perf_counter() - started:.1f} s; warehouse: {warehouse.resolve()}")
    return 0 if result.success else 1


def cmd_purge(args: argparse.Namespace) -> int:
    from assets.storage.landing import safe_name

    warehouse = Path(args.warehouse)
    for campaign in args.campaign:
        if not safe_name(campaign):
            raise UsageError(f"--campaign {campaign!r}: names are [A-Za-z0-9._-]+ without '..'")
    if not (warehouse / "warehouse.duckdb").exists():
        raise UsageError(f"--warehouse {warehouse}: no warehouse here (no warehouse.duckdb)")
    _set_env(warehouse, Path(args.landing) if args.landing else None, None)
    from assets.pipeline_run import purge_campaigns

    result = purge_campaigns(list(args.campaign), progress=_progress)
    return 0 if result.success else 1


def cmd_demo(args: argparse.Namespace) -> int:
    args.warehouse = args.warehouse or "warehouse"
    args.landing = args.landing or str(Path(args.warehouse) / ".." / "landing")
    return cmd_run(args, demo=True)


SQL_MEMORY_CAP = 4 * 1024**3


def default_sql_memory_limit() -> str:
    """DuckDB's ``memory_limit`` for ``cyclebench sql``: a quarter of the machine's memory, at
    most 4 GiB (DuckDB's own default, 80 %, would crowd out the pipeline and the UI)."""
    try:
        physical = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        physical = SQL_MEMORY_CAP
    return f"{min(physical // 4, SQL_MEMORY_CAP) // 1024**2}MiB"


def default_sql_temp_dir() -> Path:
    """Where ``cyclebench sql`` lets DuckDB spill a query larger than its memory: a folder of
    this user's under the system's temporary folder, never inside the warehouse."""
    user = getattr(os, "getuid", lambda: "user")()
    return Path(tempfile.gettempdir()) / f"cyclebench-sql-{user}"


def cmd_sql(args: argparse.Namespace) -> int:
    # DuckDB and the standard library only: start-up is most of a query's time (docs/benchmarks.md)
    import duckdb

    from assets.storage import readonly
    from assets.storage.readonly import explain_permission_error, query_rows
    from cyclebench import sql_output

    if bool(args.query) == bool(args.file):
        print("cyclebench sql: give a query or --file, not both", file=sys.stderr)
        return 2
    if args.format == "xlsx" and args.output is None:
        print(
            "cyclebench sql: --format xlsx writes a workbook: give --output FILE.xlsx",
            file=sys.stderr,
        )
        return 2
    if args.file:
        try:
            query = Path(args.file).read_text()
        except (OSError, UnicodeDecodeError) as exc:
            print(
                f"cyclebench sql: --file {args.file}: cannot read it ({getattr(exc, 'strerror', None) or exc}); "
                "give the path of a .sql file, e.g. sql/change_vs_df100.sql",
                file=sys.stderr,
            )
            return 2
    else:
        query = args.query
    warehouse = args.warehouse or os.environ.get("CYCLEBENCH_WAREHOUSE") or "warehouse"
    temp_dir = Path(args.temp_dir or default_sql_temp_dir())
    try:
        temp_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(
            f"cyclebench sql: --temp-dir {temp_dir}: cannot create it ({exc.strerror}); give a "
            "writable folder for DuckDB to spill large queries to",
            file=sys.stderr,
        )
        return 2
    limits = {
        "memory_limit": args.memory_limit or default_sql_memory_limit(),
        "temp_directory": str(temp_dir.resolve()),
    }
    try:
        try:
            con = readonly.connect_read_only(warehouse, limits)
        except readonly.NeedsViews:  # moved, or on an object store: build the views (slower)
            from assets.storage import views

            con = views.connect_read_only(warehouse, limits)
    except (FileNotFoundError, duckdb.PermissionException) as exc:
        print(f"cyclebench sql: {exc}", file=sys.stderr)
        return 2
    import threading

    stopped = threading.Event()

    def stop() -> None:
        stopped.set()
        con.interrupt()

    timer = threading.Timer(args.timeout, stop)
    timer.daemon = True
    timer.start()
    try:
        # read-only; retries a read that raced a rewrite
        columns, types, rows = query_rows(con, query)
    except duckdb.Error as exc:
        if stopped.is_set():
            print(
                f"cyclebench sql: query stopped after {args.timeout:g} s (--timeout); "
                "narrow it (WHERE, LIMIT) or give a longer --timeout",
                file=sys.stderr,
            )
            return 2
        print(f"cyclebench sql: {explain_permission_error(exc)}", file=sys.stderr)
        return 1
    finally:
        timer.cancel()
        timer.join()  # no thread left running as the interpreter exits
    if readonly.PIVOT_WORD.search(query):  # a PIVOT's columns in the natural fuel / OP order
        order = sql_output.natural_column_order(columns)
        columns, types = [columns[i] for i in order], [types[i] for i in order]
        rows = [tuple(row[i] for i in order) for row in rows]
    headers = args.headers or ("units" if args.format == "xlsx" else "names")
    if headers == "units" and args.format != "table":
        columns, types, rows = sql_output.with_unit_column(columns, types, rows)
    if args.format in ("csv", "json"):
        binary = sql_output.unwritable_columns(columns, types, args.format)
        if binary:
            print(
                f"cyclebench sql: --format {args.format} cannot hold the binary or nested column(s) "
                f"{', '.join(binary)}; select e.g. hex({binary[0]}) or "
                f"octet_length({binary[0]}) instead, or use --format table",
                file=sys.stderr,
            )
            return 2
    names = sql_output.unit_headers(columns) if headers == "units" else list(columns)
    if args.format == "csv":
        text: str | bytes = sql_output.to_csv(names, rows)
    elif args.format == "json":
        text = sql_output.to_json(names, rows) + "\n"
    elif args.format == "xlsx":
        text = sql_output.to_xlsx(
            columns,
            rows,
            sheet=Path(args.file).stem if args.file else "answer",
            note=" ".join(query.split())[:2000],
            headers=names,
        )
    else:
        text = sql_output.to_table(names, types, rows, max_rows=args.max_rows, registry_digits=True)
    if args.output is None:
        sys.stdout.write(text if isinstance(text, str) else text.decode())
        return 0
    return write_output(Path(args.output), text if isinstance(text, bytes) else text.encode())


def write_output(path: Path, data: bytes) -> int:
    """``cyclebench sql --output``: ``data`` written to ``path`` through a temporary name in its
    folder and a rename (a reader never sees half a file); one line and exit 2 when it cannot."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        print(
            f"cyclebench sql: --output {path}: cannot write it ({exc.strerror}); give a file in "
            "a writable folder",
            file=sys.stderr,
        )
        return 2
    print(f"cyclebench sql: {path} written ({len(data)} bytes)", file=sys.stderr)
    return 0


LOOPBACK = ("127.0.0.1", "localhost", "::1")


def check_ui_host(host: str, allow_remote: bool) -> None:
    """``cyclebench ui`` binds the loopback address: the Dagster UI has no login, and whoever
    reaches its port can launch, wipe and re-run. Another address needs ``--allow-remote``."""
    loopback = host in LOOPBACK or host.startswith("127.")
    if loopback:
        return
    if not allow_remote:
        raise UsageError(
            f"--host {host}: the Dagster UI has no login, so anyone who reaches the port could "
            "launch, wipe or re-run; it binds 127.0.0.1 unless you add --allow-remote (put it "
            "behind an authenticating reverse proxy: docs/deploy.md)"
        )
    _progress(
        f"--host {host} --allow-remote: the UI has no login; anyone who reaches "
        "this port can launch, wipe or re-run. Serve it through an authenticating reverse proxy "
        "(docs/deploy.md) or a firewall that admits only that proxy"
    )


def cmd_pending(args: argparse.Namespace) -> int:
    warehouse = Path(args.warehouse or os.environ.get("CYCLEBENCH_WAREHOUSE") or "warehouse")
    if not warehouse.is_dir():
        raise UsageError(f"--warehouse {warehouse}: no such folder")
    landing = Path(args.landing) if args.landing else None
    if landing is not None and not landing.is_dir():
        raise UsageError(f"--landing {landing}: no such folder ({landing.absolute()})")
    _set_env(warehouse, landing, None)
    from assets.sqlite_event_log import ensure_dagster_home

    ensure_dagster_home(warehouse)
    import dagster as dg

    from assets.defs.automation import preview_tick
    from assets.resources import CyclebenchSettings

    with dg.DagsterInstance.get() as instance:
        for line in preview_tick(instance, CyclebenchSettings.from_env()):
            print(line)
    return 0


UI_WORKSPACE = """\
# written by `cyclebench ui` at every start
load_from:
  - python_module:
      module_name: assets.definitions
      location_name: cyclebench
"""
"""The workspace ``cyclebench ui`` serves: one code location named ``cyclebench`` (as in
``pyproject.toml``'s ``[tool.dagster]`` and ``[tool.dg.project]``, so that Dagster does not warn
at every load that the names differ)."""


def cmd_ui(args: argparse.Namespace) -> int:
    from assets.sqlite_event_log import ensure_dagster_home

    check_ui_host(args.host, args.allow_remote)
    warehouse = Path(args.warehouse or os.environ.get("CYCLEBENCH_WAREHOUSE") or "warehouse")
    if args.landing and not Path(args.landing).is_dir():
        raise UsageError(
            f"--landing {args.landing}: no such folder ({Path(args.landing).absolute()}); give the "
            "folder the bench writes its campaigns into (mounted?) for landing_sensor to watch"
        )
    _set_env(warehouse, Path(args.landing) if args.landing else None, None)
    home = ensure_dagster_home(warehouse)
    workspace = home / "workspace.yaml"
    workspace.write_text(UI_WORKSPACE)
    cmd = [
        sys.executable,
        "-m",
        "dagster",
        "dev",
        "-w",
        str(workspace),
        "-h",
        args.host,
        "-p",
        str(args.port),
    ]
    _progress(
        f"Dagster UI on http://{args.host}:{args.port} (DAGSTER_HOME={home}); Ctrl-C or SIGTERM "
        "stops it"
    )
    # A SIGINT ignored here (a process started in the background by a shell or a service script)
    # would stay ignored across exec, and ``dagster dev`` maps SIGTERM to SIGINT's handler: both
    # would then be ignored and the UI could only be killed. The default dispositions make both
    # a KeyboardInterrupt in ``dagster dev``, which stops the webserver, the daemon and the code
    # server before it exits.
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    os.execvpe(cmd[0], cmd, {**os.environ, "DAGSTER_HOME": str(home)})
    return 0  # pragma: no cover


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="cyclebench", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser(
        "demo", help="run the whole pipeline on the bundled demo into ./warehouse"
    )
    demo.add_argument("--warehouse", default=None, help="default: ./warehouse")
    demo.add_argument("--landing", default=None, help="default: ./landing (synthetic campaign)")
    demo.add_argument("--vehicle", default=None, help="vehicle TOML (default: bundled Golf IV)")
    demo.add_argument(
        "--seed", type=option(Integer(0)), default=0, help="synthetic bench seed (an integer >= 0)"
    )
    demo.add_argument(
        "--gas",
        type=option(GasName()),
        default="lpg",
        help="gas of the synthetic DF90/DF80/DF70 blends, a gas of the fuel registry "
        "(lpg, hydrogen, methane, dme, cng, ...; default lpg)",
    )
    demo.set_defaults(func=cmd_demo)

    run = sub.add_parser("run", help="run the pipeline on your vehicle and bench data")
    run.add_argument("--warehouse", required=True)
    run.add_argument("--vehicle", default=None, help="vehicle TOML (default: bundled Golf IV)")
    run.add_argument(
        "--landing",
        default=None,
        help="bench landing folder (docs/bench_data.md layout); must exist. Without it (and "
        "without $CYCLEBENCH_LANDING) only the drive-cycle half runs: the operating points are "
        "planned before any bench test. Measurements removed from a campaign folder that is "
        "still there lose their rows; a campaign folder that is gone keeps them",
    )
    run.add_argument(
        "--min-cycles",
        type=variable_option("CYCLEBENCH_MIN_CYCLES"),
        default=None,
        help="fewest valid cycles per capture, >= 1 (default 150)",
    )
    run.add_argument(
        "--prune",
        action="store_true",
        help="also remove from the warehouse every campaign whose folder is no longer in the "
        "landing (never a landing file); refused over an empty or unreadable landing, or when it "
        "would remove more than half of the warehouse's measurements at once",
    )
    run.add_argument(
        "--force-prune",
        action="store_true",
        help="with --prune: remove those campaigns even when that empties the warehouse or most "
        "of it (every removal is listed and logged in <warehouse>/removals.jsonl)",
    )
    run.set_defaults(func=cmd_run)

    purge = sub.add_parser(
        "purge",
        help="remove whole campaigns from a warehouse (never from the landing)",
        description="Remove every row of the given campaigns from the warehouse: the "
        "per-measurement tables, their set-aside records, report and figures; the cross-fuel "
        "tables and the views are then refreshed. The landing folder is not touched. A campaign "
        "folder missing from the landing never does this by itself.",
    )
    purge.add_argument("--warehouse", required=True)
    purge.add_argument(
        "--campaign", action="append", required=True, help="campaign name; repeat for several"
    )
    purge.add_argument(
        "--landing", default=None, help="the landing of your runs (for the set-aside list)"
    )
    purge.set_defaults(func=cmd_purge)

    sql = sub.add_parser("sql", help="read-only SQL on a warehouse")
    sql.add_argument("query", nargs="?", default=None)
    sql.add_argument("--file", default=None, help="a .sql file, e.g. sql/change_vs_df100.sql")
    sql.add_argument(
        "--warehouse", default=None, help="default: $CYCLEBENCH_WAREHOUSE or ./warehouse"
    )
    sql.add_argument(
        "--format",
        choices=("table", "csv", "json", "xlsx"),
        default="table",
        help="table (numbers with the units table's decimals), csv, json, or xlsx (an Excel "
        "workbook: needs --output)",
    )
    sql.add_argument(
        "--output", default=None, help="write the answer to this file instead of the terminal"
    )
    sql.add_argument(
        "--headers",
        choices=("names", "units"),
        default=None,
        help="column names as they are, or headers with units ('NOx [ppm]'; a long view gets a "
        "unit column); default: units for xlsx, names otherwise",
    )
    sql.add_argument(
        "--max-rows",
        type=option(Integer(1)),
        default=50,
        help="rows --format table shows, >= 1 (default 50; the count below says how many it cut)",
    )
    sql.add_argument(
        "--timeout",
        type=option(Number(0, strict=True)),
        default=60.0,
        help="stop the query after this many seconds, > 0 (default 60; exit status 2)",
    )
    sql.add_argument(
        "--memory-limit",
        type=option(MemorySize()),
        default=None,
        help="DuckDB's memory limit, e.g. 2GiB or 512MB (default: a quarter of the RAM, at most "
        "4 GiB); a larger query spills to --temp-dir",
    )
    sql.add_argument(
        "--temp-dir",
        default=None,
        help="folder DuckDB spills to (default: cyclebench-sql-<uid> in the system's temporary "
        "folder, never the warehouse)",
    )
    sql.set_defaults(func=cmd_sql)

    ui = sub.add_parser("ui", help="the Dagster UI for this code location, on 127.0.0.1")
    ui.add_argument(
        "--warehouse",
        default=None,
        help="the warehouse to serve; the Dagster instance is <warehouse>/.dagster "
        "(default: $CYCLEBENCH_WAREHOUSE, else ./warehouse)",
    )
    ui.add_argument(
        "--landing",
        default=None,
        help="bench landing folder landing_sensor watches (docs/bench_data.md layout); must "
        "exist (default: $CYCLEBENCH_LANDING; without either the sensor has nothing to watch)",
    )
    ui.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default 127.0.0.1); another one needs --allow-remote",
    )
    ui.add_argument(
        "--port",
        type=option(Integer(1, 65535)),
        default=3000,
        help="TCP port of the webserver, 1..65535 (default 3000)",
    )
    ui.add_argument(
        "--allow-remote",
        action="store_true",
        help="allow a --host other than the loopback: the UI has no login, so put an "
        "authenticating reverse proxy in front (docs/deploy.md)",
    )
    ui.set_defaults(func=cmd_ui)

    pending = sub.add_parser(
        "pending",
        help="what landing_sensor would start now (a dry-run tick)",
        description="The landing sensor's decision without starting anything: the new "
        "measurements (one bench_job run, first), the changed ones (one run each), those removed "
        "from the landing, how many are already processed as they are, and whether a "
        "cross_fuel_job run would follow. Nothing is registered and the sensor's cursor is not "
        "moved.",
    )
    pending.add_argument(
        "--warehouse", default=None, help="default: $CYCLEBENCH_WAREHOUSE or ./warehouse"
    )
    pending.add_argument("--landing", default=None, help="default: $CYCLEBENCH_LANDING")
    pending.set_defaults(func=cmd_pending)

    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (UsageError, BadSetting) as exc:
        print(f"cyclebench: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cyclebench: interrupted; nothing after it was started", file=sys.stderr)
        return 130
    except OSError as exc:
        message = describe_os_error(exc)
        if message is None:
            raise
        print(f"cyclebench: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
