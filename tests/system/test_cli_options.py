"""Every option and environment variable is checked before anything starts: a bad value ends in
one line naming the option or variable, the value and the rule, exit status 2, no traceback.

Most cases call ``cyclebench.cli.main`` in this process (the refusal comes before any Dagster or
DuckDB work); the two cases first seen in the field, and ``cyclebench sql``'s memory limit and
spill folder, run the command as a process of its own.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from pipeline_cli import cli

from assets import environment
from assets.environment import VARIABLES, BadSetting
from assets.storage.views import rebuild_views
from cyclebench.cli import main


def refused(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    """``cyclebench ARGV`` in this process: exit status 2 and one ``cyclebench...`` line on
    stderr, no traceback; the line."""
    try:
        status = main(list(argv))
    except SystemExit as exc:  # argparse's refusal
        status = exc.code
    err = capsys.readouterr().err
    assert status == 2, err
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cyclebench"), err
    return lines[0]


BAD_VARIABLES = [
    ("CYCLEBENCH_WORKERS", "abc"),
    ("CYCLEBENCH_WORKERS", "-1"),
    ("CYCLEBENCH_WORKERS", "2.5"),
    ("CYCLEBENCH_MIN_CYCLES", "0"),
    ("CYCLEBENCH_MIN_CYCLES", "-5"),
    ("CYCLEBENCH_MIN_CYCLES", "ten"),
    ("CYCLEBENCH_SETTLE_S", "-1"),
    ("CYCLEBENCH_SETTLE_S", "soon"),
    ("CYCLEBENCH_SETTLE_S", "nan"),
    ("CYCLEBENCH_SENSOR_INTERVAL_S", "0"),
    ("CYCLEBENCH_SENSOR_INTERVAL_S", "1.5"),
    ("CYCLEBENCH_REPROCESS_CRON", "0 2 * *"),
    ("CYCLEBENCH_REPROCESS_CRON", "0 25 * * *"),
    ("CYCLEBENCH_REPROCESS_CRON", "nightly"),
    ("CYCLEBENCH_REPROCESS_CRON", "*/0 * * * *"),
    ("CYCLEBENCH_EXECUTOR", "threads"),
    ("CYCLEBENCH_EXECUTOR", "DASK"),
    ("CYCLEBENCH_MAX_CONCURRENT", "0"),
    ("CYCLEBENCH_MAX_CONCURRENT", "many"),
    ("CYCLEBENCH_POSTGRES_URL", "mysql://lab/db"),
    ("CYCLEBENCH_POSTGRES_URL", "localhost:5432"),
    ("CYCLEBENCH_HANDOVER_MB", "-1"),
    ("CYCLEBENCH_HANDOVER_MB", "1GB"),
    ("CYCLEBENCH_FIGURE_DPI", "49"),
    ("CYCLEBENCH_FIGURE_DPI", "1201"),
    ("CYCLEBENCH_FIGURE_DPI", "300dpi"),
    ("CYCLEBENCH_FIGURE_FORMATS", "gif"),
    ("CYCLEBENCH_FIGURE_FORMATS", "png,jpeg"),
    ("CYCLEBENCH_FIGURE_FORMATS", ","),
    ("CYCLEBENCH_CYCLE_FIGURES", "yes"),
    ("CYCLEBENCH_CYCLE_FIGURES", "2"),
]


@pytest.mark.parametrize("command", ["run", "pending", "ui"])
@pytest.mark.parametrize(("name", "text"), BAD_VARIABLES)
def test_a_bad_environment_variable_is_refused_at_start(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    command: str,
    name: str,
    text: str,
) -> None:
    monkeypatch.setenv("CYCLEBENCH_WAREHOUSE", str(tmp_path))
    monkeypatch.delenv("CYCLEBENCH_LANDING", raising=False)
    monkeypatch.delenv("CYCLEBENCH_VEHICLE", raising=False)
    monkeypatch.setenv(name, text)
    line = refused(capsys, command, "--warehouse", str(tmp_path))
    assert f"{name}={text!r}" in line and "must be" in line, line
    assert not (tmp_path / ".dagster").exists()  # refused before the instance is made


def test_every_rule_takes_its_default_and_names_the_variable() -> None:
    for name, variable in VARIABLES.items():
        if variable.default:
            environment.check(name, variable.default)
    with pytest.raises(BadSetting, match=r"CYCLEBENCH_WORKERS='abc': must be an integer >= 0"):
        environment.check("CYCLEBENCH_WORKERS", "abc")


@pytest.mark.parametrize(
    "cron",
    [
        "0 2 * * *",
        "*/15 1-5 * jan-mar mon-fri",
        "0 0 1,15 * 0",
        "@daily",
        "0 2 * * 7",
        "0 2 * *",
        "60 * * * *",
        "* 24 * * *",
        "0 0 0 * *",
        "0 0 * 13 *",
        "0 0 * * 8",
        "5-1 * * * *",
        "*/0 * * * *",
        "0 2 * * * *",
        "nightly",
    ],
)
def test_the_cron_rule_agrees_with_dagster(cron: str) -> None:
    from dagster._utils.schedules import is_valid_cron_string

    try:
        environment.Cron().parse(cron)
        ours = True
    except ValueError:
        ours = False
    assert ours == is_valid_cron_string(cron)


BAD_OPTIONS = [
    (["run", "--warehouse", "wh", "--min-cycles", "-5"], "--min-cycles", "-5"),
    (["run", "--warehouse", "wh", "--min-cycles", "0"], "--min-cycles", "0"),
    (["run", "--warehouse", "wh", "--min-cycles", "many"], "--min-cycles", "many"),
    (["demo", "--seed", "-1"], "--seed", "-1"),
    (["demo", "--seed", "0.5"], "--seed", "0.5"),
    (["sql", "--max-rows", "0", "SELECT 1"], "--max-rows", "0"),
    (["sql", "--timeout", "0", "SELECT 1"], "--timeout", "0"),
    (["sql", "--timeout", "inf", "SELECT 1"], "--timeout", "inf"),
    (["sql", "--timeout", "soon", "SELECT 1"], "--timeout", "soon"),
    (["sql", "--format", "xml", "SELECT 1"], "--format", "xml"),
    (["sql", "--memory-limit", "lots", "SELECT 1"], "--memory-limit", "lots"),
    (["sql", "--memory-limit", "0GB", "SELECT 1"], "--memory-limit", "0GB"),
    (["sql", "--memory-limit", "4096", "SELECT 1"], "--memory-limit", "4096"),
    (["ui", "--port", "0"], "--port", "0"),
    (["ui", "--port", "70000"], "--port", "70000"),
    (["ui", "--port", "http"], "--port", "http"),
    (["gearshift", "--suite", "s", "--out", "o.parquet", "--cases", "1,x"], "--cases", "1,x"),
    (["gearshift", "--suite", "s", "--out", "o.parquet", "--cases", "0"], "--cases", "0"),
    (["synth", "--out", "o", "--seed", "-3"], "--seed", "-3"),
    (["synth", "--out", "o", "--cycles", "0"], "--cycles", "0"),
    (["synth", "--out", "o", "--unit", "mV"], "--unit", "mV"),
    (["synth", "--out", "o", "--format", "xyz"], "--format", "xyz"),
    (["synth", "--out", "o", "--cylinders", "3=20"], "--cylinders", "3=20"),
]


@pytest.mark.parametrize(("argv", "option", "text"), BAD_OPTIONS)
def test_a_bad_option_value_is_refused_at_start(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    argv: list[str],
    option: str,
    text: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    line = refused(capsys, *argv)
    assert option in line and text in line and ("must be" in line or "choice" in line), line
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_the_two_cases_seen_in_the_field_as_processes(tmp_path: Path) -> None:
    workers = cli(
        "run", "--warehouse", str(tmp_path / "wh"), cwd=tmp_path,
        extra_env={"CYCLEBENCH_WORKERS": "abc"},
    )  # fmt: skip
    min_cycles = cli("run", "--warehouse", str(tmp_path / "wh"), "--min-cycles", "-5", cwd=tmp_path)
    for result, needle in ((workers, "CYCLEBENCH_WORKERS='abc'"), (min_cycles, "'-5'")):
        assert result.returncode == 2, result.stderr
        assert "Traceback" not in result.stderr, result.stderr
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr
        assert needle in result.stderr, result.stderr
    assert not (tmp_path / "wh").exists()


SETTINGS = "SELECT current_setting('memory_limit') AS m, current_setting('temp_directory') AS t"


def test_sql_has_a_bounded_memory_limit_and_spills_outside_the_warehouse(tmp_path: Path) -> None:
    wh = tmp_path / "wh"
    rebuild_views(wh)
    default = cli("sql", "--warehouse", str(wh), "--format", "csv", SETTINGS, cwd=tmp_path)
    assert default.returncode == 0, default.stderr
    memory, temp = default.stdout.splitlines()[1].split(",")
    number, unit = memory.split(" ")
    assert unit in ("KiB", "MiB", "GiB") and float(number) <= (4.0 if unit == "GiB" else 4096)
    assert Path(temp).parent == Path(tempfile.gettempdir()).resolve()
    assert not Path(temp).is_relative_to(wh.resolve())

    spill = tmp_path / "spill"
    given = cli(
        "sql", "--warehouse", str(wh), "--format", "csv", "--memory-limit", "256MiB",
        "--temp-dir", str(spill), SETTINGS, cwd=tmp_path,
    )  # fmt: skip
    assert given.returncode == 0, given.stderr
    assert given.stdout.splitlines()[1] == f"256.0 MiB,{spill.resolve()}"
    assert spill.is_dir()


def test_sql_refuses_a_spill_folder_it_cannot_create(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "a-file").write_text("")
    line = refused(capsys, "sql", "--temp-dir", str(tmp_path / "a-file" / "spill"), "SELECT 1")
    assert "--temp-dir" in line and "a-file" in line, line


def test_the_code_location_refuses_a_bad_variable_as_it_loads(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from assets.definitions import build_definitions

    monkeypatch.setenv("CYCLEBENCH_EXECUTOR", "threads")
    with pytest.raises(BadSetting, match=r"CYCLEBENCH_EXECUTOR='threads': must be one of"):
        build_definitions()
