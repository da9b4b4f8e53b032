"""The schema of ``campaign.toml`` and ``measurement.toml`` (docs/bench_data.md, with the
extensions listed in :mod:`pipelines.bench.contract`): one model per table, its keys the fields
(a field without a default is required), each value read by its annotated type with the rules of
:mod:`pipelines.core.toml_values` (:mod:`pipelines.core.toml_schema`).

A broken rule is a pydantic error whose type is the rule id of :data:`pipelines.bench.rules.RULES`
and whose message names the key; :func:`pipelines.bench.contract.read_campaign` and
``read_measurement`` raise the first one as ``BenchDataError(file, rule, message)``. The fields of
a table are declared in the order the rules are checked, so that of several broken keys the same
one is named first. Rules another module owns (the plausibility gates, the MDF4 channel map, the
cylinder layout) raise their own ``BenchDataError`` from the validators: they need the file's
path, given as the validation context ``{"path": ...}``.

The naming rules of the layout (:func:`name_problem`) live here too: fuel and ``op`` names are
values of these files.
"""

from __future__ import annotations

import re
from datetime import date, datetime
from pathlib import Path
from typing import Annotated, Any, ClassVar, Self

from pydantic import AfterValidator, BeforeValidator, Field, ValidationInfo, model_validator

from pipelines.bench import plausibility
from pipelines.bench.mdf4 import ChannelRef, parse_channel_map
from pipelines.core import toml_values
from pipelines.core.accuracy import UncertaintySpec
from pipelines.core.errors import ConfigError
from pipelines.core.fuels import fuel_properties
from pipelines.core.geometry import CylinderGeometry
from pipelines.core.humidity import INTAKE_H2O_MAX_MOL_PER_MOL
from pipelines.core.structure_attenuation import AttenuationTable, validate_structure_attenuation
from pipelines.core.toml_schema import (
    KEY,
    TABLE,
    Integer,
    Number,
    Numbers,
    OptionalText,
    Positive,
    Text,
    TomlTable,
    integer,
    number,
    rule_error,
    text,
)
from pipelines.core.toml_values import TomlValueError
from pipelines.core.units import ZERO_CELSIUS_K

NAME_PATTERN = re.compile(r"[A-Za-z0-9._-]+")
MAX_NAME_CHARS = 100
"""Longest campaign, measurement, file, op or fuel name (an extension of docs/bench_data.md).
Names become path components of the warehouse, and the longest derived from a name is about
``.<campaign>_<figure key>.png.<8 random>.tmp`` or ``measurement=<name>``, a few dozen characters
beyond it; file systems allow 255 bytes per component, so 100 leaves room for every one."""
SENSOR_UNITS: tuple[str, ...] = ("bar", "V")
MODES: tuple[str, ...] = ("fired", "motored")
INJECTION_SIGNALS: tuple[str, ...] = ("current", "needle_lift")
INLINE_TABLES: tuple[str, ...] = ("gas_composition",)
"""Keys whose table is written inline (``[fuels.DF80].gas_composition.propane`` in messages)."""


def name_problem(name: str, what: str) -> tuple[str, str] | None:
    """``(rule, detail)`` when ``name`` breaks the naming rules, else None: ``[A-Za-z0-9._-]+``
    without ``..`` (docs/bench_data.md, Layout) and at most :data:`MAX_NAME_CHARS` characters."""
    if not NAME_PATTERN.fullmatch(name) or ".." in name:
        return "invalid-name", f"{what} name {name!r} must match [A-Za-z0-9._-]+ without '..'"
    if len(name) > MAX_NAME_CHARS:
        return (
            "name-too-long",
            f"{what} name {name[:24]!r}... has {len(name)} characters; at most "
            f"{MAX_NAME_CHARS} are accepted (warehouse paths are built from it)",
        )
    return None


def _path(info: ValidationInfo) -> Path:
    """The file being validated (the validation context), for the rules other modules raise."""
    return Path((info.context or {})["path"])


def _one_of(allowed: tuple[str, ...], detail: str, rule: str = "invalid-value") -> AfterValidator:
    """A value among ``allowed`` (``detail`` with ``{got}`` for the value found)."""

    def check(value: Any) -> Any:
        if value not in allowed:
            raise rule_error(rule, detail.replace("{got}", repr(value)))
        return value

    return AfterValidator(check)


def _named(what: str) -> AfterValidator:
    """A name of the layout's rules (:func:`name_problem`)."""

    def check(value: str) -> str:
        if (problem := name_problem(value, what)) is not None:
            raise rule_error(*problem)
        return value

    return AfterValidator(check)


# ----------------------------------------------------------------------------- campaign.toml


class EngineTable(TomlTable):
    """``[engine]``: the engine (Table 5 of the paper), ``firing_order`` an extension
    (:mod:`pipelines.bench.cylinder_layout` reads it)."""

    cylinders: Integer
    indicated_cylinder: Integer
    bore_mm: Positive
    stroke_mm: Positive
    conrod_mm: Positive
    compression_ratio: Positive
    name: Text
    firing_order: Any = None

    @property
    def geometry(self) -> CylinderGeometry:
        """One cylinder's slider-crank geometry."""
        return CylinderGeometry.from_mm(
            self.bore_mm, self.stroke_mm, self.conrod_mm, self.compression_ratio
        )

    @model_validator(mode="after")
    def _engine(self, info: ValidationInfo) -> Self:
        if self.indicated_cylinder > self.cylinders:
            raise rule_error(
                "invalid-value",
                f"{TABLE}.indicated_cylinder {self.indicated_cylinder} > cylinders "
                f"{self.cylinders}",
            )
        try:
            self.geometry  # noqa: B018 (built to be refused here when impossible)
        except ValueError as exc:
            raise rule_error("invalid-value", f"{TABLE} geometry: {exc}") from None
        plausibility.check_engine_geometry(
            _path(info), self.cylinders, self.bore_mm, self.stroke_mm, self.conrod_mm,
            self.compression_ratio,
        )  # fmt: skip
        return self


class EncoderTable(TomlTable):
    """``[encoder]``: pulses per revolution of channel A, the optional index-to-TDC angle and
    (extension) the thermodynamic loss angle."""

    pulses_per_rev: Annotated[int, integer(lo=2)]
    index_to_tdc_deg: Annotated[float | None, number(lo=-720.0, hi=720.0)] = None
    loss_angle_deg: Annotated[float | None, number(lo=0.0, hi=5.0)] = None


class PressureSensorTable(TomlTable):
    """``[pressure_sensor]``: the pressure channel's unit, and its gain when in volts."""

    unit: Annotated[
        Any, _one_of(SENSOR_UNITS, f"{KEY} {{got}} must be 'bar' or 'V'", "invalid-unit")
    ]
    bar_per_volt: Annotated[float | None, number(positive=True)] = None

    @model_validator(mode="after")
    def _gain(self) -> Self:
        if self.unit == "V" and self.bar_per_volt is None:
            raise rule_error("missing-key", f"{TABLE}.bar_per_volt is required when unit='V'")
        return self


class AmbientTable(TomlTable):
    """Extension ``[ambient]``: intake humidity for the NOx correction
    (:mod:`pipelines.core.humidity`)."""

    intake_h2o_mol_per_mol: Annotated[
        float | None, number(lo=0.0, hi=INTAKE_H2O_MAX_MOL_PER_MOL)
    ] = None


def _gas_composition(value: Any) -> dict[str, float]:
    """A non-empty inline table of mass fractions, each in [0, 1]."""
    if not isinstance(value, dict) or not value:
        raise rule_error("wrong-type", f"{KEY} must be a non-empty table")
    try:
        return {
            species: toml_values.number_value(x, f"{KEY}.{species}", lo=0.0, hi=1.0)
            for species, x in value.items()
        }
    except TomlValueError as exc:
        raise rule_error(exc.rule, exc.detail) from None


class FuelTable(TomlTable):
    """``[fuels.<name>]``: the nominal diesel energy share and, for a dual-fuel blend, the gas and
    its composition (mass fractions summing to 1)."""

    diesel_energy_share: Annotated[float, number(lo=0.0, hi=1.0)]
    gas: OptionalText = None
    gas_composition: Annotated[dict[str, float], BeforeValidator(_gas_composition)] = Field(
        default_factory=dict
    )

    @model_validator(mode="after")
    def _blend(self) -> Self:
        comp = self.gas_composition
        if comp:
            total = sum(comp.values())
            if abs(total - 1.0) > 1e-3:
                raise rule_error(
                    "invalid-value",
                    f"{TABLE}.gas_composition mass fractions sum to {total:.4f}, not 1",
                )
            if self.gas is None:
                raise rule_error("missing-key", f"{TABLE} has gas_composition but no gas")
        if self.diesel_energy_share < 1.0 and self.gas is None:
            raise rule_error(
                "missing-key",
                f"{TABLE} diesel_energy_share {self.diesel_energy_share} < 1 needs a gas = ... key",
            )
        if self.gas is not None:
            # the emissions stage needs the gas's properties: an unknown gas is this file's
            # fault, found when the campaign is read (once failed the emissions step of every
            # campaign)
            try:
                fuel_properties(self.gas, comp or None)
            except ConfigError as exc:
                raise rule_error(
                    "unknown-gas",
                    f"{TABLE} gas = {self.gas!r}"
                    f"{' with its gas_composition' if comp else ''}: {exc}",
                ) from None
        return self


def _fuels(value: Any) -> Any:
    """``[fuels]``: a table of at least one fuel, each named by the naming rules."""
    if not isinstance(value, dict):
        raise rule_error("wrong-type", f"{TABLE} must be a table")
    if not value:
        raise rule_error("missing-key", f"{TABLE} must define at least one fuel")
    for name in value:
        if (problem := name_problem(name, "fuel")) is not None:
            raise rule_error(*problem)
    return value


class TdcTable(TomlTable):
    """Extension ``[tdc]``: a measured firing TDC (:class:`pipelines.bench.contract.MeasuredTdc`)."""

    measured_deg: Annotated[float, number(lo=-720.0, hi=720.0)]
    uncertainty_deg: Annotated[float | None, number(lo=0.0, hi=10.0)] = None
    source: str = "measured"
    """A documentation key (text), recorded with the TDC."""

    doc_fields: ClassVar[tuple[str, ...]] = ("source",)


class Mdf4Table(TomlTable):
    """Extension ``[mdf4]``: the channel names of the MDF4 forms
    (:func:`pipelines.bench.mdf4.parse_channel_map`)."""

    channels: Annotated[
        dict[str, ChannelRef],
        BeforeValidator(lambda table, info: parse_channel_map(_path(info), table)),
    ] = Field(default_factory=dict)


class InjectionTable(TomlTable):
    """Extension ``[injection]``: what the optional injection channel holds
    (:mod:`pipelines.bench.injection_channel`)."""

    signal: Annotated[
        str,
        text(),
        _one_of(INJECTION_SIGNALS, f"{KEY} {{got}} must be 'current' or 'needle_lift'"),
    ]
    threshold_fraction: Annotated[float, number(lo=0.01, hi=0.9)] = 0.10


class NoiseTable(TomlTable):
    """Extension ``[noise]``: the combustion-noise meter's structure attenuation (both arrays
    empty: none; :func:`pipelines.core.structure_attenuation.validate_structure_attenuation`)."""

    structure_attenuation_hz: Numbers
    structure_attenuation_db: Numbers

    @property
    def table(self) -> AttenuationTable | None:
        return validate_structure_attenuation(
            self.structure_attenuation_hz, self.structure_attenuation_db
        )

    @model_validator(mode="after")
    def _attenuation(self) -> Self:
        try:
            self.table  # noqa: B018 (built to be refused here when invalid)
        except ValueError as exc:
            raise rule_error("invalid-value", f"{TABLE} {exc}") from None
        return self


def _table(value: Any) -> Any:
    if not isinstance(value, dict):
        raise rule_error("wrong-type", f"{TABLE} must be a table")
    return value


class CampaignToml(TomlTable):
    """``campaign.toml``: the four tables of the contract and the optional extensions."""

    vehicle: OptionalText = None
    engine: EngineTable
    encoder: EncoderTable
    pressure_sensor: PressureSensorTable
    ambient: AmbientTable = Field(default_factory=AmbientTable)
    fuels: Annotated[dict[str, FuelTable], BeforeValidator(_fuels)]
    uncertainty: UncertaintySpec = Field(default_factory=UncertaintySpec)
    tdc: TdcTable | None = None
    mdf4: Mdf4Table = Field(default_factory=Mdf4Table)
    injection: InjectionTable | None = None
    noise: NoiseTable | None = None
    cylinders: Annotated[dict[str, Any] | None, BeforeValidator(_table)] = None
    """Extension ``[cylinders]``, read with ``[engine] firing_order`` by
    :func:`pipelines.bench.cylinder_layout.parse_cylinder_layout`."""

    @model_validator(mode="after")
    def _one_tdc(self) -> Self:
        if self.tdc is not None and self.encoder.index_to_tdc_deg is not None:
            raise rule_error(
                "invalid-value",
                f"[tdc] measured_deg and [encoder] index_to_tdc_deg = "
                f"{self.encoder.index_to_tdc_deg} both give the TDC; keep one of them",
            )
        return self


# ----------------------------------------------------------------------------- measurement.toml


def _recorded_at(value: Any) -> datetime:
    """A TOML date-time (offset or local); a date alone is its midnight."""
    if isinstance(value, datetime):
        return value
    if isinstance(value, date):
        return datetime.combine(value, datetime.min.time())
    raise rule_error("wrong-type", f"recorded_at must be a TOML date-time, got {value!r}")


def _known_fuel(value: str | None, info: ValidationInfo) -> str | None:
    """A fuel of the campaign (the context's ``fuels`` and ``campaign_toml``)."""
    ctx = info.context or {}
    if value is not None and "fuels" in ctx and value not in ctx["fuels"]:
        raise rule_error(
            "unknown-fuel",
            f"fuel {value!r} is not in [fuels] of {ctx['campaign_toml']}; "
            f"known: {sorted(ctx['fuels'])}",
        )
    return value


class MeasurementToml(TomlTable):
    """``measurement.toml``: the operating point, fuel, mode and set points of one recording."""

    mode: Annotated[
        str,
        text(),
        _one_of(MODES, "mode {got} must be 'fired' or 'motored'"),
    ]
    op: Annotated[str, text(), _named("op")]
    fuel: Annotated[str | None, text(), AfterValidator(_known_fuel)] = None
    """A key of the campaign's [fuels]; checked when motored too, where it is then ignored."""
    recorded_at: Annotated[datetime, BeforeValidator(_recorded_at)]
    speed_rpm: Positive
    torque_nm: Number
    intake_manifold_pressure_bar: Positive
    intake_air_temperature_c: Annotated[float, number(lo=-ZERO_CELSIUS_K)]
    ambient_pressure_bar: Positive

    @model_validator(mode="after")
    def _fired_fuel(self) -> Self:
        if self.mode == "fired" and self.fuel is None:
            raise rule_error("missing-key", "fired measurements need fuel = <a key of [fuels]>")
        return self

    @property
    def set_points(self) -> dict[str, float]:
        """The five set points by their keys."""
        return {
            "speed_rpm": self.speed_rpm,
            "torque_nm": self.torque_nm,
            "intake_manifold_pressure_bar": self.intake_manifold_pressure_bar,
            "intake_air_temperature_c": self.intake_air_temperature_c,
            "ambient_pressure_bar": self.ambient_pressure_bar,
        }
