"""Every environment variable cyclebench reads, with its default, meaning and rule, in one place.

The Dagster layer turns them into the :class:`assets.resources.CyclebenchSettings` resource when
the code location loads; the CLI sets them from its options. No Dagster here (the storage layer
reads ``CYCLEBENCH_HANDOVER_MB`` through :func:`value` too). ``docs/operations.md`` lists them.

Each variable's rule (:class:`Integer`, :class:`Number`, :class:`Choice`, :class:`ChoiceList`,
:class:`Cron`, :class:`Prefixed`, :class:`Text`) is checked whenever its value is read
(:func:`value`) and, for all of them at once, by :func:`check_all` before the CLI or the code
location starts anything; a value that breaks it raises :class:`BadSetting`, one line naming the
variable, the value, the rule and the fix. The CLI's options use the same rules.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from pipelines.core.errors import ConfigError

REPO_ROOT = Path(__file__).resolve().parent.parent


class BadSetting(ConfigError):
    """An environment variable or a CLI option whose value breaks its rule: one line naming the
    setting, the value, the rule and the fix (the CLI prints it and exits with status 2)."""

    def __init__(self, setting: str, text: str, rule: str, fix: str = "") -> None:
        self.path = setting
        self.key = setting
        self.text = text
        self.rule = rule
        message = f"{setting}={text!r}: must be {rule}"
        ValueError.__init__(self, f"{message}; {fix}" if fix else message)


@dataclass(frozen=True)
class Text:
    """Any text (a path, an address): nothing to check here."""

    def parse(self, text: str) -> str:
        return text

    def __str__(self) -> str:
        return "any text"


@dataclass(frozen=True)
class Integer:
    """A whole number within ``minimum..maximum`` (either end open when None)."""

    minimum: int | None = None
    maximum: int | None = None

    def parse(self, text: str) -> int:
        try:
            number = int(text.strip())
        except ValueError:
            raise ValueError(str(self)) from None
        if (self.minimum is not None and number < self.minimum) or (
            self.maximum is not None and number > self.maximum
        ):
            raise ValueError(str(self))
        return number

    def __str__(self) -> str:
        return f"an integer{_bounds(self.minimum, self.maximum)}"


@dataclass(frozen=True)
class Number:
    """A finite number ``>= minimum`` (``> minimum`` when ``strict``)."""

    minimum: float | None = None
    strict: bool = False

    def parse(self, text: str) -> float:
        try:
            number = float(text.strip())
        except ValueError:
            raise ValueError(str(self)) from None
        low = self.minimum
        if not math.isfinite(number) or (
            low is not None and (number <= low if self.strict else number < low)
        ):
            raise ValueError(str(self))
        return number

    def __str__(self) -> str:
        if self.minimum is None:
            return "a finite number"
        return f"a number {'>' if self.strict else '>='} {self.minimum:g}"


@dataclass(frozen=True)
class Choice:
    """One of ``choices``."""

    choices: tuple[str, ...]

    def parse(self, text: str) -> str:
        if text.strip() not in self.choices:
            raise ValueError(str(self))
        return text.strip()

    def __str__(self) -> str:
        return f"one of {', '.join(self.choices)}"


@dataclass(frozen=True)
class ChoiceList:
    """A comma-separated, non-empty list of some of ``choices`` (case-insensitive)."""

    choices: tuple[str, ...]

    def parse(self, text: str) -> tuple[str, ...]:
        items = tuple(f.strip().lower() for f in text.split(",") if f.strip())
        if not items or any(item not in self.choices for item in items):
            raise ValueError(str(self))
        return items

    def __str__(self) -> str:
        return f"a comma-separated list of {', '.join(self.choices)}"


@dataclass(frozen=True)
class Prefixed:
    """Text starting with one of ``prefixes`` (a URL's scheme)."""

    prefixes: tuple[str, ...]

    def parse(self, text: str) -> str:
        if not text.strip().startswith(self.prefixes):
            raise ValueError(str(self))
        return text.strip()

    def __str__(self) -> str:
        return f"a URL starting with {' or '.join(self.prefixes)}"


@dataclass(frozen=True)
class MemorySize:
    """An amount of memory as DuckDB takes it: a positive number and a unit of B, KB, MB, GB,
    TB, KiB, MiB, GiB, TiB (``2GiB``, ``512 MB``)."""

    def parse(self, text: str) -> str:
        match = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*([KMGT]i?B|B)\s*", text, re.IGNORECASE)
        if match is None or float(match[1]) <= 0:
            raise ValueError(str(self))
        return f"{match[1]}{match[2]}"

    def __str__(self) -> str:
        return "an amount of memory with its unit, e.g. 2GiB or 512MB"


CRON_FIELDS = (  # (lowest, highest, names) of minute, hour, day of month, month, day of week
    (0, 59, ()),
    (0, 23, ()),
    (1, 31, ()),
    (1, 12, ("jan", "feb", "mar", "apr", "may", "jun", "jul", "aug", "sep", "oct", "nov", "dec")),
    (0, 7, ("sun", "mon", "tue", "wed", "thu", "fri", "sat")),
)
CRON_MACROS = ("@hourly", "@daily", "@midnight", "@weekly", "@monthly", "@yearly", "@annually")


@dataclass(frozen=True)
class Cron:
    """A cron expression of five fields (minute hour day-of-month month day-of-week; each ``*``,
    a value, a range ``a-b``, a step ``/n`` or a comma list of them; month and weekday names
    allowed) or one of ``@hourly``, ``@daily``, ``@weekly``, ``@monthly``, ``@yearly``."""

    def parse(self, text: str) -> str:
        text = " ".join(text.split())
        if text.lower() in CRON_MACROS:
            return text
        fields = text.split(" ")
        if len(fields) != 5 or not all(
            _cron_field(f, *spec) for f, spec in zip(fields, CRON_FIELDS, strict=True)
        ):
            raise ValueError(str(self))
        return text

    def __str__(self) -> str:
        return "a cron expression of five fields (minute hour day month weekday), e.g. '0 2 * * *'"


def _cron_field(field: str, low: int, high: int, names: tuple[str, ...]) -> bool:
    def value(text: str) -> int | None:
        if text.lower() in names:
            return names.index(text.lower()) + (1 if low == 1 else 0)
        return int(text) if text.isdigit() and low <= int(text) <= high else None

    for item in field.split(","):
        span, _, step = item.partition("/")
        if step and not (step.isdigit() and int(step) >= 1):
            return False
        if span == "*":
            continue
        first, dash, last = span.partition("-")
        ends = [value(first), value(last)] if dash else [value(first)]
        if None in ends:  # a range may wrap round (5-1), as croniter reads it
            return False
    return True


def _bounds(minimum: float | None, maximum: float | None) -> str:
    if minimum is not None and maximum is not None:
        return f" from {minimum:g} to {maximum:g}"
    if minimum is not None:
        return f" >= {minimum:g}"
    if maximum is not None:
        return f" <= {maximum:g}"
    return ""


Rule = Text | Integer | Number | Choice | ChoiceList | Prefixed | Cron | MemorySize

EXECUTORS = ("in_process", "multiprocess", "dask")
FIGURE_FORMATS = ("png", "svg", "pdf")


class Variable(NamedTuple):
    """A variable's default (used when it is unset or blank), its meaning and the rule its value
    must keep (checked by :func:`value` and :func:`check_all`)."""

    default: str
    meaning: str
    rule: Rule = Text()


VARIABLES: dict[str, Variable] = {
    "CYCLEBENCH_WAREHOUSE": Variable(
        str(REPO_ROOT / "warehouse"), "warehouse root: a folder or s3://bucket/prefix"
    ),
    "CYCLEBENCH_LANDING": Variable(
        str(REPO_ROOT / "landing"), "landing folder the bench writes campaigns into"
    ),
    "CYCLEBENCH_VEHICLE": Variable("", "vehicle TOML; empty = the bundled Golf IV 1.9 TDI (AJM)"),
    "CYCLEBENCH_MIN_CYCLES": Variable(
        "150", "fewest valid cycles a fired capture must hold", Integer(1)
    ),
    "CYCLEBENCH_WORKERS": Variable(
        "0", "measurements analysed at once in a step; 0 = the cores", Integer(0)
    ),
    "CYCLEBENCH_SETTLE_S": Variable(
        "10", "seconds a measurement's files must rest before the sensor", Number(0)
    ),
    "CYCLEBENCH_SENSOR_INTERVAL_S": Variable(
        "3",
        "seconds between two landing_sensor ticks (read as the code location loads; Dagster's "
        "sensor daemon looks every 5 s: below that, it ticks on every look)",
        Integer(1),
    ),
    "CYCLEBENCH_REPROCESS_CRON": Variable("0 2 * * *", "cron of nightly_reprocessing", Cron()),
    "CYCLEBENCH_EXECUTOR": Variable(
        "in_process", "in_process, multiprocess or dask", Choice(EXECUTORS)
    ),
    "CYCLEBENCH_MAX_CONCURRENT": Variable(
        "2", "steps at once with the multiprocess executor", Integer(1)
    ),
    "CYCLEBENCH_DASK_ADDRESS": Variable("", "tcp://host:8786 of a Dask scheduler; empty = local"),
    "CYCLEBENCH_POSTGRES_URL": Variable(
        "",
        "postgresql://user:password@host:5432/db of a lab server's instance; empty = SQLite",
        Prefixed(("postgresql://", "postgres://", "postgresql+psycopg2://")),
    ),
    "CYCLEBENCH_RUN_MAX_RUNTIME_S": Variable(
        "21600",
        "seconds a run may stay STARTED before Dagster's run monitoring (the daemon of cyclebench "
        "ui) cancels it, also one whose process died on another host; 0 = no limit",
        Integer(0),
    ),
    "CYCLEBENCH_HANDOVER_MB": Variable(
        "", "hand-over cache; empty = RAM/4, at most 4 GiB", Number(0)
    ),
    "CYCLEBENCH_FIGURE_DPI": Variable(
        "300", "resolution of every figure's PNG, 50-1200 dpi", Integer(50, 1200)
    ),
    "CYCLEBENCH_FIGURE_FORMATS": Variable(
        "png",
        "formats of every figure, comma-separated of png, svg, pdf (PNG always)",
        ChoiceList(FIGURE_FORMATS),
    ),
    "CYCLEBENCH_CYCLE_FIGURES": Variable(
        "0",
        "1: the report draws each fired measurement's cycle-to-cycle figure; 0: skips them",
        Choice(("0", "1")),
    ),
    "CYCLEBENCH_REPORT_COMPARE": Variable(
        "0",
        "1: each campaign's report compares it with every other campaign at the same OPs and "
        "fuels (change_vs_campaign); 0: no such section",
        Choice(("0", "1")),
    ),
}


def check(name: str, text: str, setting: str | None = None) -> object:
    """``text`` parsed by variable ``name``'s rule; :class:`BadSetting` naming ``setting`` (the
    variable, or the CLI option that sets it), the value and the rule when it breaks it."""
    variable = VARIABLES[name]
    try:
        return variable.rule.parse(text)
    except ValueError as exc:
        default = f"unset it for the default {variable.default!r}" if variable.default else ""
        fix = f"give another value ({variable.meaning})" + (f" or {default}" if default else "")
        raise BadSetting(setting or name, text, str(exc), fix) from None


def value(name: str) -> str:
    """The variable's value, or its documented default when unset or blank; a set value that
    breaks the variable's rule raises :class:`BadSetting`."""
    text = os.environ.get(name, "").strip()
    if not text:
        return VARIABLES[name].default
    check(name, text)
    return text


def integer(name: str) -> int:
    """The variable as a whole number (its rule is an :class:`Integer`)."""
    return int(value(name))


def number(name: str) -> float:
    """The variable as a number (its rule is a :class:`Number` or an :class:`Integer`)."""
    return float(value(name))


def check_all() -> None:
    """Every variable that is set checked against its rule, before anything starts (the CLI and
    the code location call it): :class:`BadSetting` for the first that breaks it."""
    for name in VARIABLES:
        value(name)
