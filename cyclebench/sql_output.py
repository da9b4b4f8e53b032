"""``cyclebench sql`` output: a query's rows as an aligned text table, CSV, JSON or an Excel
workbook, with the standard library alone for the first three (no polars or pyarrow at start-up:
the query answers in well under a second, docs/benchmarks.md); headers with units and the
decimals numbers are printed with come from the units table, pipelines/core/quantities.py.

CSV and JSON follow what the polars writers gave before (header row / a list of row objects;
null as an empty field / ``null``; booleans ``true``/``false``; dates and times ISO 8601).
"""

from __future__ import annotations

import csv
import datetime as dt
import decimal
import io
import json
import math
import re
import uuid
from collections.abc import Sequence
from typing import Any


def _nested(type_name: str) -> bool:
    """A DuckDB type name of a nested column (list, array, struct, map, union)."""
    return type_name.endswith("]") or type_name.startswith(("STRUCT(", "MAP(", "UNION("))


def unwritable_columns(columns: Sequence[str], types: Sequence[str], fmt: str) -> list[str]:
    """Columns ``fmt`` (``csv`` / ``json``) cannot hold: binary ones, nested ones in CSV, nested
    ones holding binary in JSON."""
    out = []
    for name, t in zip(columns, types, strict=True):
        if t == "BLOB" or (_nested(t) and (fmt == "csv" or "BLOB" in t)):
            out.append(name)
    return out


def _scalar(value: Any) -> Any:
    """A value as JSON holds it (NaN and infinities as null, as polars wrote them)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, decimal.Decimal):
        return float(value)
    if isinstance(value, dt.datetime | dt.date | dt.time):
        return value.isoformat()
    if isinstance(value, dt.timedelta | uuid.UUID):
        return str(value)
    if isinstance(value, dict):
        return {str(k): _scalar(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_scalar(v) for v in value]
    return value


def _text(value: Any) -> str:
    """A value as one CSV field or table cell."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "NaN"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, dt.datetime | dt.date | dt.time):
        return value.isoformat()
    if isinstance(value, bytes | bytearray | memoryview):
        return "b'" + bytes(value).hex() + "'"
    return str(value)


def to_csv(columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows([_text(v) for v in row] for row in rows)
    return buf.getvalue()


def to_json(columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    records = [dict(zip(columns, (_scalar(v) for v in row), strict=True)) for row in rows]
    return json.dumps(records, separators=(",", ":"), ensure_ascii=False)


def _cell(value: Any, width: int, decimals: int | None = None) -> str:
    text = "null" if value is None else _text(value)
    if isinstance(value, float) and math.isfinite(value):
        if decimals is not None and abs(value) < 1e7:
            text = f"{value:.{decimals}f}"
            if text.startswith("-") and float(text) == 0.0:
                text = text[1:]  # a rounded-away sign: "-0.00" is "0.00"
        else:
            text = f"{value:.10g}"
    return text if len(text) <= width else text[: width - 1] + "…"


# --- the units table (pipelines/core/quantities.py): headers, units and decimals ---

IN_METRIC_UNIT = frozenset(
    {"value", "df100_value", "reference_value", "change_abs", "change", "change_abs_mean"}
)
"""Columns of a long view (one with a ``metric`` column) in the unit of the row's metric."""
U_OF_METRIC = frozenset(
    {"u", "u_random", "u_value", "u_df100_value", "u_reference_value", "u_change_abs"}
)
"""Uncertainties of a row's metric: one decimal more than the metric itself."""
PCT_DECIMALS = {"change_pct": 1}
_FUEL_COLUMN = re.compile(r"^(DF\d+)(_.*)?$")
_OP_COLUMN = re.compile(r"^(p\d+)(_.*)?$")


def _quantities():  # the units table, read only when a table or a workbook needs it
    from pipelines.core import quantities

    return quantities


def decimals_of(columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[list[int | None]]:
    """Per row and column, the decimals a number is shown with: the units table's for a column
    it holds (``nox_ppm``: 0, ``ca10_deg``: 1), the row's metric's for the value columns of a
    long view (``value``, ``change_abs``, ...; one more for their ``u_*``), 1 for ``change_pct``,
    None (10 significant digits) for any other."""
    q = _quantities()
    fixed: list[int | None] = []
    for c in columns:
        entry = None if c in IN_METRIC_UNIT | U_OF_METRIC else q.quantity(c)
        fixed.append(entry.decimals if entry is not None else PCT_DECIMALS.get(c))
    if "metric" not in columns:
        return [fixed for _ in rows]
    m = list(columns).index("metric")
    out = []
    for row in rows:
        entry = q.quantity(row[m]) if isinstance(row[m], str) else None
        if entry is None:
            out.append(fixed)
            continue
        out.append(
            [
                entry.decimals
                if c in IN_METRIC_UNIT
                else entry.decimals + 1
                if c in U_OF_METRIC
                else d
                for c, d in zip(columns, fixed, strict=True)
            ]
        )
    return out


def unit_headers(columns: Sequence[str]) -> list[str]:
    """Each column's header with its unit from the units table (``NOx [ppm]``), else its name."""
    q = _quantities()
    return [q.header(c) for c in columns]


def with_unit_column(
    columns: Sequence[str], types: Sequence[str], rows: Sequence[Sequence[Any]]
) -> tuple[list[str], list[str], list[tuple[Any, ...]]]:
    """A long view's answer (a ``metric`` column, no ``unit``) with ``unit`` after ``metric``: the
    unit of the row's metric, which its ``value``, ``change_abs`` and ``u_*`` are in."""
    if "metric" not in columns or "unit" in columns:
        return list(columns), list(types), [tuple(r) for r in rows]
    q = _quantities()
    m = list(columns).index("metric") + 1
    out = []
    for row in rows:
        entry = q.quantity(row[m - 1]) if isinstance(row[m - 1], str) else None
        out.append((*row[:m], entry.unit if entry is not None else None, *row[m:]))
    return [*columns[:m], "unit", *columns[m:]], [*types[:m], "VARCHAR", *types[m:]], out


def natural_column_order(columns: Sequence[str]) -> list[int]:
    """The positions of ``columns`` with those named after a fuel (``DF70``, ``DF70_value``: a
    PIVOT ON fuel) in the natural fuel order DF100, DF90, ... and those named after an OP in
    p1, p2, ..., p10, each set in the places it held; any other column stays where it is."""
    from pipelines.core.ordering import fuel_key, natural_key

    order = list(range(len(columns)))
    for pattern, key in ((_FUEL_COLUMN, fuel_key), (_OP_COLUMN, natural_key)):
        places = [i for i, c in enumerate(columns) if pattern.match(c)]
        if len(places) < 2:
            continue
        ranked = sorted(
            places,
            key=lambda i: (key(pattern.match(columns[i]).group(1)), i),  # type: ignore[union-attr]
        )
        for place, i in zip(places, ranked, strict=True):
            order[place] = i
    return order


def to_xlsx(
    columns: Sequence[str],
    rows: Sequence[Sequence[Any]],
    *,
    sheet: str,
    note: str,
    headers: Sequence[str],
) -> bytes:
    """The answer as an Excel workbook: one sheet ``sheet`` (the query in its first row, then the
    headers), numbers at full precision shown with the units table's decimals, and a sheet
    ``columns`` naming each header's column (pipelines/report/export.py)."""
    from pipelines.report.export import Sheet, sheet_name, xlsx_bytes

    taken: set[str] = set()
    answer = Sheet(
        sheet_name(sheet, taken), tuple(headers), rows, decimals_of(columns, rows), note=note
    )
    legend = Sheet(
        sheet_name("columns", taken),
        ("header", "column"),
        [(h, c) for h, c in zip(headers, columns, strict=True)],
    )
    return xlsx_bytes([answer, legend])


def to_table(
    columns: Sequence[str],
    types: Sequence[str],
    rows: Sequence[Sequence[Any]],
    *,
    max_rows: int = 50,
    max_chars: int = 60,
    registry_digits: bool = False,
) -> str:
    """An aligned text table: the header, the DuckDB types, the rows (numbers right-aligned);
    past ``max_rows`` the first and last rows with a ``…`` line between; the row count below, and
    how many rows the ``…`` stands for. ``registry_digits``: numbers with the decimals of the
    units table (:func:`decimals_of`), else 10 significant digits."""
    shown: list[Sequence[Any] | None] = list(rows)
    digits = decimals_of(columns, rows) if registry_digits else None
    shown_digits: list[Sequence[int | None] | None] = list(digits) if digits else [None] * len(rows)
    cut = 0
    if max_rows >= 0 and len(rows) > max_rows:
        head = (max_rows + 1) // 2
        tail = len(rows) - (max_rows - head)
        cut = tail - head
        shown = [*rows[:head], None, *rows[tail:]]
        shown_digits = [*shown_digits[:head], None, *shown_digits[tail:]]
    cells = [
        None
        if row is None
        else [_cell(v, max_chars, d[i] if d is not None else None) for i, v in enumerate(row)]
        for row, d in zip(shown, shown_digits, strict=True)
    ]
    numeric = [
        any(k in t for k in ("INT", "DOUBLE", "FLOAT", "DECIMAL", "REAL", "NUMERIC"))
        and not _nested(t)
        for t in types
    ]
    widths = [
        max([len(c), len(t), *(len(r[i]) for r in cells if r is not None)])
        for i, (c, t) in enumerate(zip(columns, types, strict=True))
    ]

    def line(values: Sequence[str], right: Sequence[bool]) -> str:
        return "  ".join(
            v.rjust(w) if r else v.ljust(w) for v, w, r in zip(values, widths, right, strict=True)
        ).rstrip()

    left = [False] * len(columns)
    out = [
        line(list(columns), left),
        line([t.lower() for t in types], left),
        "  ".join("-" * w for w in widths),
    ]
    for row in cells:
        out.append("…" if row is None else line(row, numeric))
    count = f"{len(rows)} row{'s' if len(rows) != 1 else ''}, {len(columns)} columns"
    if cut:
        count += f"; {cut} rows not shown (…): --max-rows {len(rows)} shows them all"
    out.append(f"({count})")
    return "\n".join(out) + "\n"
