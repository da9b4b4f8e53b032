"""TOML tables declared as pydantic models, with the rules and messages of
:mod:`pipelines.core.toml_values`: a table's keys are its model's fields (a field without a default is
required), documentation keys (``source``, ``notes``, ``*_source``, ``*_note``, string-valued) are
allowed beside them, and every value is read by one of the annotated types below (``Number``,
``Integer``, ``Text``, ...) so that a bool is never a number, an int is a number but a float never
an integer, and NaN or inf is refused.

A broken rule is raised inside the model as a ``PydanticCustomError`` whose type is the rule id
(``missing-key``, ``unknown-key``, ``wrong-type``, ``invalid-value`` or a caller's own) and whose
message may hold the placeholders :data:`KEY` (the dotted key of the value, ``[engine].bore_mm``)
and :data:`TABLE` (the table, ``[engine]``; the file name at the top level). :func:`refusal`
turns the first error of a ``ValidationError`` into a :class:`TomlValueError` with the
placeholders filled from the error's location, which the callers raise as their own error naming
the file (:class:`pipelines.core.errors.BenchDataError` with the rule).
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping
from typing import Annotated, Any, ClassVar, LiteralString, cast

from pydantic import BaseModel, BeforeValidator, ConfigDict, ValidationError, model_validator
from pydantic_core import ArgsKwargs, PydanticCustomError

from pipelines.core import toml_values
from pipelines.core.errors import BenchDataError
from pipelines.core.toml_values import TomlValueError, is_doc_key

KEY = "{@key}"
"""Placeholder of a message: the dotted key of the value the error is about."""
TABLE = "{@table}"
"""Placeholder of a message: the table the error is about (the file name at the top level)."""


def rule_error(rule: str, detail: str) -> PydanticCustomError:
    """A broken rule as pydantic's error: its type is the rule id, its message the detail (with
    :data:`KEY` / :data:`TABLE` placeholders)."""
    return PydanticCustomError(cast(LiteralString, rule), cast(LiteralString, detail))


def _as_rule(check: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """A :mod:`pipelines.core.toml_values` check whose :class:`TomlValueError` becomes :func:`rule_error`."""

    def run(value: Any) -> Any:
        try:
            return check(value)
        except TomlValueError as exc:
            raise rule_error(exc.rule, exc.detail) from None

    return run


def number(
    *, positive: bool = False, lo: float | None = None, hi: float | None = None
) -> BeforeValidator:
    """A finite number (:func:`pipelines.core.toml_values.number_value`)."""
    return BeforeValidator(
        _as_rule(lambda v: toml_values.number_value(v, KEY, positive=positive, lo=lo, hi=hi))
    )


def integer(*, lo: int = 1) -> BeforeValidator:
    """An integer of at least ``lo`` (:func:`pipelines.core.toml_values.integer_value`)."""
    return BeforeValidator(_as_rule(lambda v: toml_values.integer_value(v, KEY, lo=lo)))


def numbers(*, min_len: int = 2) -> BeforeValidator:
    """An array of finite numbers (:func:`pipelines.core.toml_values.numbers_value`)."""
    return BeforeValidator(_as_rule(lambda v: toml_values.numbers_value(v, KEY, min_len=min_len)))


def text() -> BeforeValidator:
    """A non-empty string (:func:`pipelines.core.toml_values.string_value`)."""
    return BeforeValidator(_as_rule(lambda v: toml_values.string_value(v, KEY)))


Number = Annotated[float, number()]
Positive = Annotated[float, number(positive=True)]
Integer = Annotated[int, integer()]
Text = Annotated[str, text()]
OptionalText = Annotated[str | None, text()]
Numbers = Annotated[tuple[float, ...], numbers(min_len=0)]


def table_keys(
    data: Any,
    fields: Mapping[str, bool],
    *,
    not_a_table: tuple[str, str] = ("wrong-type", f"{TABLE} must be a table"),
    unknown_keys: str | None = None,
) -> Any:
    """The key rules of one table: ``data`` must be a table (else ``not_a_table``, rule and
    message), hold every required key of ``fields`` (name -> required) and no key beside them
    and the documentation keys (which are dropped unless declared). ``unknown_keys`` is an
    own message for unknown keys (placeholders ``{unknown}`` and ``{allowed}``); the default is
    :func:`pipelines.core.toml_values.check_keys`'. Values already validated (a model instance, the
    arguments of a constructor) pass unchanged."""
    if isinstance(data, BaseModel | ArgsKwargs):
        return data
    if not isinstance(data, dict):
        rule, detail = not_a_table
        raise rule_error(rule, detail.replace("{got}", repr(data)))
    required = {k for k, req in fields.items() if req}
    if unknown_keys is not None:
        extra = sorted(k for k, v in data.items() if k not in fields and not is_doc_key(k, v))
        if extra:
            raise rule_error(
                "unknown-key",
                unknown_keys.replace("{unknown}", repr(extra)).replace(
                    "{allowed}", repr(sorted(fields))
                ),
            )
    try:
        toml_values.check_keys(data, TABLE, required, set(fields) - required)
    except TomlValueError as exc:
        raise rule_error(exc.rule, exc.detail) from None
    return {k: v for k, v in data.items() if k in fields}


class TomlTable(BaseModel):
    """One TOML table: its keys the model's fields (:func:`table_keys`), values validated by
    their annotated types; frozen. Subclasses may set :attr:`not_a_table` and
    :attr:`unknown_keys` for their own messages, and :attr:`doc_fields`."""

    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)

    not_a_table: ClassVar[tuple[str, str]] = ("wrong-type", f"{TABLE} must be a table")
    unknown_keys: ClassVar[str | None] = None
    doc_fields: ClassVar[tuple[str, ...]] = ()
    """Fields that are documentation keys the table also reads (``[tdc] source``): read when
    text, unknown keys otherwise, as every documentation key."""

    @model_validator(mode="before")
    @classmethod
    def _table_keys(cls, data: Any) -> Any:
        fields = {
            (f.alias or name): f.is_required()
            for name, f in cls.model_fields.items()
            if (f.alias or name) not in cls.doc_fields
        }
        table = table_keys(data, fields, not_a_table=cls.not_a_table, unknown_keys=cls.unknown_keys)
        if isinstance(data, dict) and isinstance(table, dict):
            table.update((k, data[k]) for k in cls.doc_fields if isinstance(data.get(k), str))
        return table


def location_names(
    loc: tuple[str | int, ...], filename: str, *, inline: Collection[str] = ()
) -> tuple[str, str]:
    """``(table, key)`` of an error location as the messages name them: ``("engine", "bore_mm")``
    is the key ``[engine].bore_mm`` of the table ``[engine.bore_mm]``; the empty location is
    the file itself; keys in ``inline`` are inline tables written after the brackets
    (``[fuels.DF80].gas_composition``)."""
    parts = [str(p) for p in loc]

    def table(names: list[str]) -> str:
        if not names:
            return filename
        cut = next((i for i, n in enumerate(names) if n in inline and i > 0), len(names))
        head = f"[{'.'.join(names[:cut])}]"
        return head + "".join(f".{n}" for n in names[cut:])

    key = f"{table(parts[:-1])}.{parts[-1]}" if parts else filename
    return table(parts), key


_BUILTIN_RULES = {
    "missing": ("missing-key", f"{KEY} is required"),
    "extra_forbidden": ("unknown-key", f"{KEY} is not a key of the table"),
    "model_type": ("wrong-type", f"{TABLE} must be a table"),
    "model_attributes_type": ("wrong-type", f"{TABLE} must be a table"),
    "dataclass_type": ("wrong-type", f"{TABLE} must be a table"),
    "dict_type": ("wrong-type", f"{TABLE} must be a table"),
}
"""Pydantic's own error types, should one arise past the tables' key rules."""


def refusal(
    exc: ValidationError,
    filename: str,
    *,
    inline: Collection[str] = (),
    prefix: tuple[str, ...] = (),
) -> TomlValueError:
    """The first error of ``exc`` (the first broken key in the declared order) as a
    :class:`TomlValueError` with its rule and its message, :data:`KEY` and :data:`TABLE`
    filled from its location (:func:`location_names`; ``prefix`` the location of the validated
    table in its file, when a table is validated alone).

    A :class:`pipelines.core.errors.BenchDataError` raised by a validator (a rule checked by another
    module, which names its file itself) is re-raised as it is, as is any other exception a
    validator raised (a programming error is never turned into a data error)."""
    error = exc.errors(include_url=False)[0]
    cause = (error.get("ctx") or {}).get("error")
    if isinstance(cause, BenchDataError) or (
        error["type"] in ("value_error", "assertion_error") and isinstance(cause, BaseException)
    ):
        raise cause
    table, key = location_names((*prefix, *error["loc"]), filename, inline=inline)
    rule, detail = _BUILTIN_RULES.get(error["type"], (error["type"], error["msg"]))
    if error["type"] not in _BUILTIN_RULES and error["type"] in _PYDANTIC_TYPE_ERRORS:
        rule, detail = "wrong-type", f"{KEY} {error['msg']}, got {error.get('input')!r}"
    detail = detail.replace(KEY, key).replace(TABLE, table)
    return TomlValueError(key, rule, detail)


_PYDANTIC_TYPE_ERRORS = frozenset(
    {"float_type", "int_type", "string_type", "bool_type", "list_type", "tuple_type"}
)
