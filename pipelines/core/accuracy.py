"""What a campaign states about its instruments: the ``[uncertainty]`` table of campaign.toml
(docs/bench_data.md) with the defaults of the GUM budgets (docs/method.md §11), declared as the
schema of the table itself (:mod:`pipelines.core.toml_schema`).

Each instrument's accuracy is a gain term, +-max(% of reading, % of full scale), and an offset
term ``absolute`` in its own unit (a load cell's zero, an analyzer's intercept), the two independent
(:func:`pipelines.core.gum.limit_to_standard`).

Defaults (``[uncertainty]`` in campaign.toml overrides each):
- scales: gain (calibration) limit 0.5 % of reading (40 CFR 1065.320(c): calibration references
  traceable within +-0.5 %); resolution from the log (its smallest step) unless stated;
- analyzers: by the channel's ``type`` (:data:`ANALYZER_TYPES`): electrochemical cells +-5 % of
  reading (the portable analyzers' data sheets, e.g. Testo 350: the NO and CO cells +-5 % of
  reading above their lowest range); the laboratory types (CLD, NDIR, FID, paramagnetic,
  zirconia) and a channel without a type +-2 % of reading (IMO NOx Technical Code 2008,
  §5.5.1.3: the calibration curve within +-2 % of each calibration point; ISO 8178-1 the same),
  no full-scale or offset term unless stated;
- torque +-1 % of reading (the "of max" figure of 40 CFR 1065.205 Table 1, with "max" the mode's
  own value: its note, the peak expected over the test interval, which is the point itself for a
  steady mode) and an offset +-0.5 N m (assumed: the zero of a dynamometer load cell, 0.2 % of a
  250 N m range; UN R49 Annex 4 Table 7 and 40 CFR 1065.307 Table 1 allow an intercept up to 1 %
  of the maximum torque). At p1's 25 N m the offset alone is 2 % of the reading;
- speed +-0.5 % of reading (40 CFR 1065.205 Table 1, as torque);
- air flow meter +-2 % of reading (assumed: the order of 40 CFR 1065.205's flow meters);
- heating values (a term of u(SR), Eq. 19): the diesel LHV +-1 % (rectangular, u = 0.58 %): the
  paper's "approximately 42.91 MJ/kg" for a batch not analysed, handbook diesel LHVs lying
  about 1 % either side (42.5 MJ/kg, Heywood 1988 App. D; 43.1 MJ/kg, JEC Well-to-Wheels v5);
  the gas LHV +-0.5 % (rectangular, u = 0.29 %): computed from the stated composition
  (:mod:`pipelines.core.fuels`), 0.5 % being a propane mass fraction off by 0.38 between
  the components' 46.35 and 45.75 MJ/kg;
- the SR set point (the EGCU's energy share against campaign.toml's nominal): standard
  uncertainty 2 / sqrt(3) %-points, the project's SR tolerance band
  (:data:`SR_TOLERANCE_PCT`) read as a rectangular limit.

Rules of the table (each refusal names the key): every key optional, a misspelt key
``unknown-key``, a value that is not a number >= 0 ``invalid-value`` (as is a sub-table that is
not a table, and an analyzer ``type`` not known for its channel), ``scale_gain_correlation`` at
most 1; documentation keys allowed beside each.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any

from pydantic import (
    AfterValidator,
    BeforeValidator,
    ConfigDict,
    TypeAdapter,
    ValidationError,
    model_validator,
)
from pydantic.dataclasses import dataclass

from pipelines.core.errors import BenchDataError
from pipelines.core.gum import SQRT3, limit_to_standard
from pipelines.core.toml_schema import KEY, TABLE, refusal, rule_error, table_keys
from pipelines.core.toml_values import is_doc_key

SR_TOLERANCE_PCT = 2.0
"""Default band for |SR measured - SR nominal|, percentage points of energy share (assumed: the
EGCU calibration holds the energy share to about +-2 points; not from the paper)."""

ANALYZER_CHANNELS = ("nox_ppm", "co_ppm", "co2_pct", "o2_pct", "hc_ppm")


def _non_negative(value: Any) -> float:
    """A number >= 0 (never a bool; NaN is not >= 0)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not value >= 0.0:
        raise rule_error("invalid-value", f"{KEY} = {value!r} must be a number >= 0")
    return float(value)


def _at_most_one(value: float) -> float:
    if value > 1.0:
        raise rule_error("invalid-value", f"{KEY} must lie in [0, 1]")
    return value


_NonNegative = Annotated[float, BeforeValidator(_non_negative)]
_OptionalNonNegative = Annotated[
    float | None, BeforeValidator(lambda v: None if v is None else _non_negative(v))
]
_TABLE_CONFIG = ConfigDict(extra="forbid")
_NOT_A_TABLE = ("invalid-value", f"{TABLE} must be a table, got {{got}}")
_UNKNOWN_KEYS = f"{TABLE}: unknown keys {{unknown}}; use {{allowed}}"


@dataclass(frozen=True, config=_TABLE_CONFIG)
class Accuracy:
    """An instrument's accuracy limit: +-max(% of reading, % of full scale) and an independent
    offset +-``absolute`` (the instrument's unit); one ``[uncertainty.<instrument>]`` table."""

    pct_of_reading: _NonNegative
    pct_of_full_scale: _NonNegative = 0.0
    full_scale: _NonNegative = 0.0
    absolute: _NonNegative = 0.0

    @model_validator(mode="before")
    @classmethod
    def _table(cls, data: Any) -> Any:
        fields = dict.fromkeys((f.name for f in dataclasses.fields(cls)), False)
        return table_keys(data, fields, not_a_table=_NOT_A_TABLE, unknown_keys=_UNKNOWN_KEYS)

    def standard(self, value: float) -> float:
        """Standard uncertainty at ``value`` (:func:`pipelines.core.gum.limit_to_standard`)."""
        return float(
            limit_to_standard(
                value, self.pct_of_reading, self.pct_of_full_scale, self.full_scale, self.absolute
            )
        )


_LAB_PCT = 2.0
"""IMO NOx Technical Code 2008 §5.5.1.3 (and ISO 8178-1): within +-2 % of each calibration point."""
_ELECTROCHEMICAL_PCT = 5.0
"""Portable analyzers' data sheets (e.g. Testo 350: NO and CO cells +-5 % of reading)."""
ANALYZER_TYPES: dict[str, tuple[float, tuple[str, ...]]] = {
    "electrochemical": (_ELECTROCHEMICAL_PCT, ("nox_ppm", "co_ppm", "o2_pct")),
    "CLD": (_LAB_PCT, ("nox_ppm",)),
    "NDIR": (_LAB_PCT, ("co_ppm", "co2_pct", "hc_ppm")),
    "FID": (_LAB_PCT, ("hc_ppm",)),
    "paramagnetic": (_LAB_PCT, ("o2_pct",)),
    "zirconia": (_LAB_PCT, ("o2_pct",)),
}
"""``[uncertainty.analyzer.<channel>] type``: the default % of reading of each analyzer type and
the channels it measures (module docstring for the sources)."""


@dataclass(frozen=True, config=_TABLE_CONFIG)
class AnalyzerAccuracy(Accuracy):
    """One analyzer channel's accuracy, with its optional ``type`` (:data:`ANALYZER_TYPES`),
    whose default the stated numbers override."""

    type: str | None = None


_ANALYZER_DEFAULT = AnalyzerAccuracy(_LAB_PCT)


def _default_analyzers() -> dict[str, AnalyzerAccuracy]:
    return dict.fromkeys(ANALYZER_CHANNELS, _ANALYZER_DEFAULT)


def _type_default(channel: str, table: Any) -> AnalyzerAccuracy:
    """The default of a channel's table: its ``type``'s (refused when unknown for the channel),
    else the untyped default."""
    kind = table.get("type") if isinstance(table, dict) else None
    if kind is None:
        return _ANALYZER_DEFAULT
    known = [t for t, (_, channels) in ANALYZER_TYPES.items() if channel in channels]
    if kind not in known:
        raise rule_error(
            "invalid-value",
            f"{TABLE} {channel}: type = {kind!r} is not an analyzer type of {channel}; use one of "
            f"{known}",
        )
    return AnalyzerAccuracy(ANALYZER_TYPES[kind][0], type=kind)


def _over(default: Accuracy, table: Any) -> Any:
    """A stated accuracy table over its default (the keys it leaves out keep the default's)."""
    if isinstance(table, dict):
        return {**dataclasses.asdict(default), **table}
    return table


def _analyzer_tables(table: Any) -> Any:
    """``[uncertainty.analyzer]``: one accuracy table per channel of :data:`ANALYZER_CHANNELS`,
    each over the default; the channels not stated keep it."""
    if isinstance(table, dict):
        table = {k: v for k, v in table.items() if not is_doc_key(k, v)}
    if not isinstance(table, dict) or set(table) - set(ANALYZER_CHANNELS):
        raise rule_error(
            "unknown-key", f"{TABLE} holds one table per channel of {list(ANALYZER_CHANNELS)}"
        )
    return {c: _over(_type_default(c, table[c]), table[c]) if c in table else _ANALYZER_DEFAULT
            for c in ANALYZER_CHANNELS}  # fmt: skip


TORQUE_DEFAULT = Accuracy(1.0, absolute=0.5)
"""+-1 % of reading and +-0.5 N m (module docstring)."""
LHV_DIESEL_LIMIT_PCT = 1.0
LHV_GAS_LIMIT_PCT = 0.5
"""The heating values' rectangular limits, % (module docstring)."""


def _accuracy_over(default: Accuracy) -> BeforeValidator:
    return BeforeValidator(lambda table: _over(default, table))


@dataclass(frozen=True, config=_TABLE_CONFIG)
class UncertaintySpec:
    """The ``[uncertainty]`` table of campaign.toml with its defaults (module docstring)."""

    analyzer: Annotated[dict[str, AnalyzerAccuracy], BeforeValidator(_analyzer_tables)] = (
        dataclasses.field(default_factory=_default_analyzers)
    )
    torque: Annotated[Accuracy, _accuracy_over(TORQUE_DEFAULT)] = TORQUE_DEFAULT
    speed: Annotated[Accuracy, _accuracy_over(Accuracy(0.5))] = Accuracy(0.5)
    air_flow: Annotated[Accuracy, _accuracy_over(Accuracy(2.0))] = Accuracy(2.0)
    scale_calibration_pct: _NonNegative = 0.5
    """Gain limit of each scale, % of reading (rectangular)."""
    scale_resolution_g: _OptionalNonNegative = None
    """Readout step of the scales; None: the smallest step found in the log."""
    scale_gain_correlation: Annotated[_NonNegative, AfterValidator(_at_most_one)] = 0.0
    """Correlation of the two scales' gain errors (1: calibrated with the same weights)."""
    lhv_diesel_pct: _NonNegative = LHV_DIESEL_LIMIT_PCT / SQRT3
    """Standard uncertainty of the diesel LHV, % of it (a term of u(SR))."""
    lhv_gas_pct: _NonNegative = LHV_GAS_LIMIT_PCT / SQRT3
    """Standard uncertainty of the gas LHV, % of it (a term of u(SR))."""
    sr_setpoint_pct: _NonNegative = SR_TOLERANCE_PCT / SQRT3
    """Standard uncertainty of the SR set point against the nominal, %-points."""
    tdc_deg: _OptionalNonNegative = None
    """Standard uncertainty of TDC, deg; None: a probe's ``[tdc] uncertainty_deg``, else 0.1 deg
    when TDC is given (index_to_tdc_deg, [tdc]), 0.2 deg when found from the motored peak and the
    loss angle (pipelines.combustion.uncertainty)."""
    pressure_gain_pct: _NonNegative = 0.5
    """Standard uncertainty of the pressure sensor's sensitivity, %."""
    pegging_bar: _NonNegative = 0.01
    """Standard uncertainty of the pegging level (the intake manifold pressure), bar."""

    @model_validator(mode="before")
    @classmethod
    def _table(cls, data: Any) -> Any:
        fields = dict.fromkeys((f.name for f in dataclasses.fields(cls)), False)
        return table_keys(
            data, fields, not_a_table=("invalid-value", f"{TABLE} must be a table"),
            unknown_keys=_UNKNOWN_KEYS,
        )  # fmt: skip


_SPEC = TypeAdapter(UncertaintySpec)


def uncertainty_spec(
    raw_campaign: Mapping[str, Any], path: str | Path = "campaign.toml"
) -> UncertaintySpec:
    """The :class:`UncertaintySpec` of a parsed campaign.toml (its optional ``[uncertainty]``
    table; absent: every default). A bad key or value raises ``BenchDataError`` naming it.

    :func:`pipelines.bench.contract.read_campaign` reads the table with the rest of the file
    (``Campaign.uncertainty``); this reads it from the parsed TOML alone."""
    path = Path(path)
    try:
        return _SPEC.validate_python(raw_campaign.get("uncertainty", {}))
    except ValidationError as exc:
        broken = refusal(exc, path.name, prefix=("uncertainty",))
        raise BenchDataError(path, broken.rule, broken.detail) from None
