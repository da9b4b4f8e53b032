"""Typed reading of TOML tables, shared by the bench contract (campaign.toml, measurement.toml) and
the vehicle configuration: one set of rules for "a number", "a positive number", "an integer", "a
non-empty string", "an array of numbers", "a table" and "no unknown keys".

Each reader raises :class:`TomlValueError` with the dotted key, a stable rule id (``missing-key``,
``wrong-type``, ``invalid-value``, ``unknown-key``) and a message that says what was found; the
callers turn it into their own error naming the file (:class:`pipelines.core.errors.BenchDataError` with
the rule, :class:`pipelines.core.errors.ConfigError` with the key).
"""

from __future__ import annotations

import math
from collections.abc import Collection
from typing import Any


class TomlValueError(ValueError):
    """A TOML value breaks its rule: ``key`` (dotted), ``rule`` (stable id), ``detail``."""

    def __init__(self, key: str, rule: str, detail: str) -> None:
        self.key, self.rule, self.detail = key, rule, detail
        super().__init__(f"[{rule}] {detail}")


def is_doc_key(key: str, value: Any) -> bool:
    """Free-text documentation beside a value (``source``, ``notes``, ``*_source``, ``*_note``)."""
    return isinstance(value, str) and (
        key in ("source", "notes", "description") or key.endswith(("_source", "_note"))
    )


def check_keys(
    table: dict[str, Any], where: str, required: Collection[str], optional: Collection[str] = ()
) -> None:
    """Every required key present, and no key beside the required, optional and documentation
    keys (a misspelt key is an error, never silently ignored)."""
    missing = sorted(set(required) - table.keys())
    if missing:
        raise TomlValueError(where, "missing-key", f"{where} lacks {missing}; they are required")
    allowed = set(required) | set(optional)
    extra = sorted(k for k, v in table.items() if k not in allowed and not is_doc_key(k, v))
    if extra:
        raise TomlValueError(
            f"{where}.{extra[0]}",
            "unknown-key",
            f"{where} has unknown keys {extra}; allowed: {sorted(allowed)}",
        )


def table(doc: dict[str, Any], key: str, *, required: bool = True) -> dict[str, Any]:
    """``doc[key]`` as a table; ``{}`` when absent and not required."""
    if key not in doc:
        if required:
            raise TomlValueError(key, "missing-key", f"table [{key}] is required")
        return {}
    value = doc[key]
    if not isinstance(value, dict):
        raise TomlValueError(key, "wrong-type", f"[{key}] must be a table")
    return value


def _present(t: dict[str, Any], key: str, where: str) -> Any:
    if key not in t:
        raise TomlValueError(f"{where}.{key}", "missing-key", f"missing key {key!r} in [{where}]")
    return t[key]


def number(
    t: dict[str, Any],
    key: str,
    where: str,
    *,
    positive: bool = False,
    lo: float | None = None,
    hi: float | None = None,
    default: float | None = None,
) -> float:
    """A finite number (int or float, never a bool), optionally > 0 and within [lo, hi]."""
    if default is not None and key not in t:
        return default
    value = _present(t, key, where)
    return number_value(value, f"{where}.{key}", positive=positive, lo=lo, hi=hi)


def number_value(
    value: Any,
    full: str,
    *,
    positive: bool = False,
    lo: float | None = None,
    hi: float | None = None,
) -> float:
    """:func:`number` of a value already taken from its table, ``full`` its dotted key."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TomlValueError(full, "wrong-type", f"{full} must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise TomlValueError(full, "invalid-value", f"{full} must be finite, got {value!r}")
    if positive and not x > 0:
        raise TomlValueError(full, "invalid-value", f"{full} must be positive, got {value!r}")
    if (lo is not None and x < lo) or (hi is not None and x > hi):
        allowed = (
            f"at most {hi}"
            if lo is None
            else f"at least {lo}"
            if hi is None
            else f"in [{lo}, {hi}]"
        )
        raise TomlValueError(full, "invalid-value", f"{full} must be {allowed}, got {value!r}")
    return x


def integer(t: dict[str, Any], key: str, where: str, *, lo: int = 1) -> int:
    """An integer (never a bool) of at least ``lo``."""
    return integer_value(_present(t, key, where), f"{where}.{key}", lo=lo)


def integer_value(value: Any, full: str, *, lo: int = 1) -> int:
    """:func:`integer` of a value already taken from its table, ``full`` its dotted key."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise TomlValueError(full, "wrong-type", f"{full} must be an integer, got {value!r}")
    if value < lo:
        raise TomlValueError(full, "invalid-value", f"{full} must be >= {lo}, got {value}")
    return value


def string(t: dict[str, Any], key: str, where: str) -> str:
    """A non-empty string."""
    return string_value(t.get(key), f"{where}.{key}")


def string_value(value: Any, full: str) -> str:
    """:func:`string` of a value already taken from its table (None: absent), ``full`` its key."""
    if not isinstance(value, str) or not value.strip():
        raise TomlValueError(
            full, "wrong-type", f"{full} must be a non-empty string, got {value!r}"
        )
    return value


def numbers(t: dict[str, Any], key: str, where: str, *, min_len: int = 2) -> tuple[float, ...]:
    """An array of at least ``min_len`` finite numbers."""
    return numbers_value(_present(t, key, where), f"{where}.{key}", min_len=min_len)


def numbers_value(value: Any, full: str, *, min_len: int = 2) -> tuple[float, ...]:
    """:func:`numbers` of a value already taken from its table, ``full`` its dotted key."""
    if not isinstance(value, list) or len(value) < min_len:
        raise TomlValueError(
            full, "wrong-type", f"{full} must be an array of at least {min_len} numbers"
        )
    if any(isinstance(x, bool) or not isinstance(x, int | float) for x in value):
        raise TomlValueError(full, "wrong-type", f"{full}: every element must be a number")
    if not all(math.isfinite(float(x)) for x in value):
        raise TomlValueError(full, "invalid-value", f"{full}: every element must be finite")
    return tuple(float(x) for x in value)
