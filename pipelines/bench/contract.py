"""The bench data contract (docs/bench_data.md): ``campaign.toml`` and ``measurement.toml`` parsed
and validated into typed objects, the landing-folder layout, and the list of every rule a bench
file can break.

Every refusal raises :class:`pipelines.errors.BenchDataError` ``(path, rule, detail)`` whose ``rule``
is one of :data:`RULES` (stable kebab-case ids, used by tests, the docs and the
``rejected_measurements`` artefact). The contract may be extended, never narrowed: the optional keys
this project accepts beyond docs/bench_data.md are ``[encoder] loss_angle_deg`` (thermodynamic loss
angle for TDC from motored traces), ``[tdc]`` (a measured TDC, :class:`MeasuredTdc`),
``[mdf4.channels]`` (channel names of the MDF4 forms, :func:`pipelines.bench.mdf4.parse_channel_map`),
``[engine] firing_order`` and ``[cylinders]`` (every cylinder, :mod:`pipelines.bench.cylinder_layout`),
the ``[injection]`` table (what the optional injection
channel holds, :mod:`pipelines.bench.injection_channel`) and documentation keys (``source``, ``notes``, ``description``
and any key ending in ``_source`` or ``_note``, string-valued) anywhere in the TOML files.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Collection, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import date, datetime
from pathlib import Path
from typing import Any

from pipelines import toml_values
from pipelines.bench.cylinder_layout import CylinderLayout, parse_cylinder_layout
from pipelines.bench.mdf4 import (
    EMISSIONS_MDF4,
    FUEL_SCALES_MDF4,
    PRESSURE_MDF4,
    ChannelRef,
    parse_channel_map,
)
from pipelines.bench.rules import RULE_IDS as RULE_IDS
from pipelines.bench.rules import RULES as RULES
from pipelines.bench.rules import Rule as Rule
from pipelines.bench.rules import fail as fail
from pipelines.combustion.geometry import CylinderGeometry
from pipelines.combustion.noise import (
    ATTENUATION_CAMPAIGN,
    ATTENUATION_DEFAULT,
    ATTENUATION_NONE,
    DEFAULT_STRUCTURE_ATTENUATION,
    AttenuationTable,
    validate_structure_attenuation,
)
from pipelines.errors import ConfigError
from pipelines.exhaust.fuels import fuel_properties
from pipelines.toml_values import TomlValueError
from pipelines.units import ZERO_CELSIUS_K

NAME_PATTERN = re.compile(r"[A-Za-z0-9._-]+")
PRESSURE_FILE_NAMES: tuple[str, ...] = (
    "pressure.tdms",
    "pressure.csv",
    "pressure.parquet",
    "pressure_ca.csv",
    PRESSURE_MDF4,
)
SENSOR_UNITS: tuple[str, ...] = ("bar", "V")
MODES: tuple[str, ...] = ("fired", "motored")
DEFAULT_MAX_TOML_BYTES = 1_000_000
MAX_NAME_CHARS = 100
"""Longest campaign, measurement, file, op or fuel name (an extension of docs/bench_data.md).
Names become path components of the warehouse, and the longest derived from a name is about
``.<campaign>_<figure key>.png.<8 random>.tmp`` or ``measurement=<name>``, a few dozen characters
beyond it; file systems allow 255 bytes per component, so 100 leaves room for every one."""


@dataclass(frozen=True)
class FuelSpec:
    """One ``[fuels.<name>]`` table: nominal diesel energy share and the gas (if dual fuel)."""

    name: str
    diesel_energy_share: float
    gas: str | None
    gas_composition: dict[str, float]


@dataclass(frozen=True)
class MeasuredTdc:
    """``campaign.toml [tdc]``: firing TDC of the indicated cylinder measured on the engine (a
    capacitive TDC probe, motored, as AVL 428 / Kistler 2629 are used), in the capture's own angle
    reference: for time-domain captures the angle from the encoder index pulse to firing TDC (as
    ``[encoder] index_to_tdc_deg``), for crank-angle captures the recorded ``crank_deg`` of true
    firing TDC (the shift). It replaces the motored peak plus loss angle."""

    measured_deg: float
    source: str
    uncertainty_deg: float | None = None
    """Stated standard uncertainty of the measured angle, degrees (None when not stated)."""


@dataclass(frozen=True)
class Campaign:
    """A validated ``campaign.toml``: engine, encoder, pressure sensor and fuel plan."""

    name: str
    path: Path
    engine_name: str
    cylinders: int
    geometry: CylinderGeometry
    indicated_cylinder: int
    pulses_per_rev: int
    index_to_tdc_deg: float | None
    pressure_unit: str
    bar_per_volt: float
    fuels: dict[str, FuelSpec]
    raw: dict = field(repr=False)
    loss_angle_deg: float | None = None
    """Extension: thermodynamic loss angle (peak of motored pressure before TDC), degrees."""
    measured_tdc: MeasuredTdc | None = None
    """Extension: ``[tdc]``, a measured TDC used instead of the motored peak + loss angle."""
    mdf4_channels: dict[str, ChannelRef] = field(default_factory=dict)
    """Extension: ``[mdf4.channels]``, contract name -> channel of the MDF4 files."""
    cylinder_layout: CylinderLayout | None = None
    """Extension: ``[engine] firing_order`` + ``[cylinders]`` (every cylinder; None = only the
    indicated one), :mod:`pipelines.bench.cylinder_layout`."""
    vehicle: str | None = None
    """Extension ``vehicle = "<name>"``: the vehicle (its TOML ``[vehicle] name``) whose operating
    points the campaign was planned on; None = the warehouse's one."""
    intake_h2o_mol_per_mol: float | None = None
    """Extension ``[ambient] intake_h2o_mol_per_mol``: water in the intake air [mol/mol], for the
    NOx humidity correction (:mod:`pipelines.exhaust.humidity`) when emissions.csv logs none."""
    injection_signal: str = "current"
    """Extension: what the optional injection channel holds, ``[injection] signal`` ("current",
    A, or "needle_lift", mm; :mod:`pipelines.bench.injection_channel`)."""
    injection_threshold_fraction: float = 0.10
    """Extension: ``[injection] threshold_fraction``, the SOI/EOI level as a fraction of the
    channel's swing (:mod:`pipelines.combustion.injection`)."""
    structure_attenuation: AttenuationTable | None = DEFAULT_STRUCTURE_ATTENUATION
    """Extension ``[noise] structure_attenuation_hz`` / ``_db``: the combustion-noise meter's
    structure attenuation (None: the A-weighted cylinder pressure level alone)."""
    structure_attenuation_source: str = ATTENUATION_DEFAULT
    """Where ``structure_attenuation`` comes from (:mod:`pipelines.combustion.noise`)."""


@dataclass(frozen=True)
class Measurement:
    """A validated ``measurement.toml`` plus the files found beside it."""

    campaign: str
    name: str
    path: Path
    op: str
    fuel: str | None
    mode: str
    speed_rpm: float
    torque_nm: float
    intake_manifold_pressure_bar: float
    intake_air_temperature_c: float
    ambient_pressure_bar: float
    recorded_at: datetime
    pressure_file: Path
    emissions_file: Path | None
    fuel_scales_file: Path | None
    raw: dict = field(repr=False)


# ----------------------------------------------------------------------------- path checks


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


def check_name(path: Path, what: str) -> None:
    """Names are ``[A-Za-z0-9._-]+``, never hold ``..`` (docs/bench_data.md, Layout) and are at
    most :data:`MAX_NAME_CHARS` characters long."""
    problem = name_problem(path.name, what)
    if problem is not None:
        rule, detail = problem
        raise fail(path, rule, f"{detail}; rename it")


def check_unique_name(path: Path, what: str) -> None:
    """A folder's name must be unique in its parent ignoring letter case: ``P1_DF80`` beside
    ``p1_df80`` is one measurement name written twice (they merge when copied to a
    case-insensitive file system), so both are refused rather than one chosen."""
    key = path.name.casefold()
    twins = sorted(
        p.name
        for p in path.parent.iterdir()
        if p.name != path.name and p.name.casefold() == key and p.is_dir()
    )
    if twins:
        raise fail(
            path,
            "duplicate-name",
            f"{what} name {path.name!r} is also written as {twins} in {path.parent}; "
            "keep one folder per name",
        )


def check_inside(path: Path, landing_dir: Path) -> None:
    """Refuse a path (symlink or not) that resolves outside the landing folder."""
    resolved = path.resolve()
    root = landing_dir.resolve()
    if not resolved.is_relative_to(root):
        raise fail(
            path,
            "symlink-escape",
            f"resolves to {resolved}, outside the landing folder {root}; copy the data in instead",
        )


def check_file(path: Path, landing_dir: Path, *, max_bytes: int | None = None) -> int:
    """A contract file: valid name, inside the landing folder, present, non-empty, not too large.

    Returns its size in bytes.
    """
    check_name(path, "file")
    if not path.exists() and not path.is_symlink():
        raise fail(path, "missing-file", "the contract requires this file; the bench must write it")
    check_inside(path, landing_dir)
    if not path.is_file():
        raise fail(path, "missing-file", "expected a regular file")
    size = path.stat().st_size
    if size == 0:
        raise fail(path, "empty-file", "the file has 0 bytes; the recording was not written")
    if max_bytes is not None and size > max_bytes:
        raise fail(
            path,
            "file-too-large",
            f"{size} bytes exceed the limit of {max_bytes} bytes; raise the limit or split it",
        )
    return size


def _load_toml(path: Path, landing_dir: Path) -> dict[str, Any]:
    check_file(path, landing_dir, max_bytes=DEFAULT_MAX_TOML_BYTES)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise fail(path, "invalid-toml", f"does not parse as TOML: {exc}") from exc


# ----------------------------------------------------------------------------- typed getters


@contextmanager
def _contract_rule(path: Path) -> Iterator[None]:
    """A broken TOML value rule (:mod:`pipelines.toml_values`) as the contract's error for ``path``."""
    try:
        yield
    except TomlValueError as exc:
        raise fail(path, exc.rule, exc.detail) from None


def _check_keys(
    path: Path, table: dict[str, Any], where: str, required: set[str], optional: set[str]
) -> None:
    with _contract_rule(path):
        toml_values.check_keys(table, where, required, optional)


def _table(path: Path, doc: dict[str, Any], key: str) -> dict[str, Any]:
    with _contract_rule(path):
        return toml_values.table(doc, key)


def _number(
    path: Path,
    table: dict[str, Any],
    key: str,
    where: str,
    *,
    positive: bool = False,
    lo: float | None = None,
    hi: float | None = None,
) -> float:
    with _contract_rule(path):
        return toml_values.number(table, key, where, positive=positive, lo=lo, hi=hi)


def _integer(path: Path, table: dict[str, Any], key: str, where: str, *, lo: int = 1) -> int:
    with _contract_rule(path):
        return toml_values.integer(table, key, where, lo=lo)


def _string(path: Path, table: dict[str, Any], key: str, where: str) -> str:
    with _contract_rule(path):
        return toml_values.string(table, key, where)


# ----------------------------------------------------------------------------- campaign.toml


def _fuel_spec(path: Path, name: str, table: Any) -> FuelSpec:
    where = f"[fuels.{name}]"
    if (problem := name_problem(name, "fuel")) is not None:
        raise fail(path, *problem)
    if not isinstance(table, dict):
        raise fail(path, "wrong-type", f"{where} must be a table")
    _check_keys(path, table, where, {"diesel_energy_share"}, {"gas", "gas_composition"})
    share = _number(path, table, "diesel_energy_share", where, lo=0.0, hi=1.0)
    gas = _string(path, table, "gas", where) if "gas" in table else None
    composition: dict[str, float] = {}
    if "gas_composition" in table:
        comp = table["gas_composition"]
        if not isinstance(comp, dict) or not comp:
            raise fail(path, "wrong-type", f"{where}.gas_composition must be a non-empty table")
        for species in comp:
            composition[species] = _number(
                path, comp, species, f"{where}.gas_composition", lo=0.0, hi=1.0
            )
        total = sum(composition.values())
        if abs(total - 1.0) > 1e-3:
            raise fail(
                path,
                "invalid-value",
                f"{where}.gas_composition mass fractions sum to {total:.4f}, not 1",
            )
        if gas is None:
            raise fail(path, "missing-key", f"{where} has gas_composition but no gas")
    if share < 1.0 and gas is None:
        raise fail(
            path, "missing-key", f"{where} diesel_energy_share {share} < 1 needs a gas = ... key"
        )
    if gas is not None:
        # the emissions stage needs the gas's properties: an unknown gas is this file's fault,
        # found when the campaign is read (once failed the emissions step of every campaign)
        try:
            fuel_properties(gas, composition or None)
        except ConfigError as exc:
            raise fail(
                path,
                "unknown-gas",
                f"{where} gas = {gas!r}{' with its gas_composition' if composition else ''}: {exc}",
            ) from None
    return FuelSpec(name, share, gas, composition)


def read_campaign(campaign_dir: Path) -> Campaign:
    """Parse and validate ``<campaign>/campaign.toml`` (docs/bench_data.md, campaign.toml).

    The landing folder is the campaign folder's parent: nothing may resolve outside it.
    """
    campaign_dir = Path(campaign_dir)
    landing = campaign_dir.parent
    check_name(campaign_dir, "campaign")
    check_inside(campaign_dir, landing)
    path = campaign_dir / "campaign.toml"
    doc = _load_toml(path, landing)
    _check_keys(
        path,
        doc,
        "campaign.toml",
        {"engine", "encoder", "pressure_sensor", "fuels"},
        {"tdc", "mdf4", "ambient", "vehicle", "injection", "uncertainty", "cylinders", "noise"},
    )
    vehicle = _string(path, doc, "vehicle", "campaign.toml") if "vehicle" in doc else None

    eng = _table(path, doc, "engine")
    _check_keys(
        path,
        eng,
        "[engine]",
        {
            "name",
            "cylinders",
            "bore_mm",
            "stroke_mm",
            "conrod_mm",
            "compression_ratio",
            "indicated_cylinder",
        },
        {"firing_order"},
    )
    cylinders = _integer(path, eng, "cylinders", "[engine]")
    indicated = _integer(path, eng, "indicated_cylinder", "[engine]")
    if indicated > cylinders:
        raise fail(
            path,
            "invalid-value",
            f"[engine].indicated_cylinder {indicated} > cylinders {cylinders}",
        )
    bore = _number(path, eng, "bore_mm", "[engine]", positive=True)
    stroke = _number(path, eng, "stroke_mm", "[engine]", positive=True)
    conrod = _number(path, eng, "conrod_mm", "[engine]", positive=True)
    cr = _number(path, eng, "compression_ratio", "[engine]", positive=True)
    try:
        geometry = CylinderGeometry.from_mm(bore, stroke, conrod, cr)
    except ValueError as exc:
        raise fail(path, "invalid-value", f"[engine] geometry: {exc}") from exc
    from pipelines.bench import plausibility

    plausibility.check_engine_geometry(path, cylinders, bore, stroke, conrod, cr)

    enc = _table(path, doc, "encoder")
    _check_keys(path, enc, "[encoder]", {"pulses_per_rev"}, {"index_to_tdc_deg", "loss_angle_deg"})
    ppr = _integer(path, enc, "pulses_per_rev", "[encoder]", lo=2)
    index_to_tdc = (
        _number(path, enc, "index_to_tdc_deg", "[encoder]", lo=-720.0, hi=720.0)
        if "index_to_tdc_deg" in enc
        else None
    )
    loss_angle = (
        _number(path, enc, "loss_angle_deg", "[encoder]", lo=0.0, hi=5.0)
        if "loss_angle_deg" in enc
        else None
    )

    sensor = _table(path, doc, "pressure_sensor")
    _check_keys(path, sensor, "[pressure_sensor]", {"unit"}, {"bar_per_volt"})
    unit = sensor["unit"]
    if unit not in SENSOR_UNITS:
        raise fail(path, "invalid-unit", f"[pressure_sensor].unit {unit!r} must be 'bar' or 'V'")
    if unit == "V" and "bar_per_volt" not in sensor:
        raise fail(path, "missing-key", "[pressure_sensor].bar_per_volt is required when unit='V'")
    bar_per_volt = (
        _number(path, sensor, "bar_per_volt", "[pressure_sensor]", positive=True)
        if "bar_per_volt" in sensor
        else 1.0
    )

    intake_h2o = None
    if "ambient" in doc:  # extension: intake humidity for the NOx correction
        ambient = _table(path, doc, "ambient")
        _check_keys(path, ambient, "[ambient]", set(), {"intake_h2o_mol_per_mol"})
        if "intake_h2o_mol_per_mol" in ambient:
            from pipelines.exhaust.humidity import INTAKE_H2O_MAX_MOL_PER_MOL

            intake_h2o = _number(
                path, ambient, "intake_h2o_mol_per_mol", "[ambient]", lo=0.0,
                hi=INTAKE_H2O_MAX_MOL_PER_MOL,
            )  # fmt: skip

    fuels_table = _table(path, doc, "fuels")
    if not fuels_table:
        raise fail(path, "missing-key", "[fuels] must define at least one fuel")
    fuels = {name: _fuel_spec(path, name, t) for name, t in fuels_table.items()}
    from pipelines.exhaust.uncertainty import uncertainty_spec

    uncertainty_spec(doc, path)  # extension [uncertainty]: refused here when misspelt or negative

    measured_tdc = _measured_tdc(path, doc, index_to_tdc)
    mdf4_table = _table(path, doc, "mdf4") if "mdf4" in doc else {}
    _check_keys(path, mdf4_table, "[mdf4]", set(), {"channels"})
    mdf4_channels = (
        parse_channel_map(path, mdf4_table["channels"]) if "channels" in mdf4_table else {}
    )
    injection_signal, injection_fraction = "current", 0.10
    if "injection" in doc:
        inj = _table(path, doc, "injection")
        _check_keys(path, inj, "[injection]", {"signal"}, {"threshold_fraction"})
        injection_signal = _string(path, inj, "signal", "[injection]")
        if injection_signal not in ("current", "needle_lift"):
            raise fail(
                path,
                "invalid-value",
                f"[injection].signal {injection_signal!r} must be 'current' or 'needle_lift'",
            )
        if "threshold_fraction" in inj:
            injection_fraction = _number(
                path, inj, "threshold_fraction", "[injection]", lo=0.01, hi=0.9
            )

    attenuation, attenuation_source = _structure_attenuation(path, doc)
    layout = parse_cylinder_layout(
        path,
        eng,
        _table(path, doc, "cylinders") if "cylinders" in doc else None,
        cylinders=cylinders,
        indicated=indicated,
    )
    return Campaign(
        name=campaign_dir.name,
        path=campaign_dir,
        engine_name=_string(path, eng, "name", "[engine]"),
        cylinders=cylinders,
        geometry=geometry,
        indicated_cylinder=indicated,
        pulses_per_rev=ppr,
        index_to_tdc_deg=index_to_tdc,
        pressure_unit=unit,
        bar_per_volt=bar_per_volt,
        fuels=fuels,
        raw=doc,
        loss_angle_deg=loss_angle,
        measured_tdc=measured_tdc,
        mdf4_channels=mdf4_channels,
        cylinder_layout=layout,
        vehicle=vehicle,
        intake_h2o_mol_per_mol=intake_h2o,
        injection_signal=injection_signal,
        injection_threshold_fraction=injection_fraction,
        structure_attenuation=attenuation,
        structure_attenuation_source=attenuation_source,
    )


def _structure_attenuation(path: Path, doc: dict[str, Any]) -> tuple[AttenuationTable | None, str]:
    """Extension ``[noise]``: the combustion-noise meter's structure attenuation,
    ``structure_attenuation_hz`` (strictly increasing, positive) and ``structure_attenuation_db``
    (one finite value per frequency), both required in the table; both empty (``[]``) for the
    pure A-weighted level. Without ``[noise]`` the assumed default table."""
    if "noise" not in doc:
        return DEFAULT_STRUCTURE_ATTENUATION, ATTENUATION_DEFAULT
    noise_table = _table(path, doc, "noise")
    keys = {"structure_attenuation_hz", "structure_attenuation_db"}
    _check_keys(path, noise_table, "[noise]", keys, set())
    with _contract_rule(path):
        hz = toml_values.numbers(noise_table, "structure_attenuation_hz", "[noise]", min_len=0)
        db = toml_values.numbers(noise_table, "structure_attenuation_db", "[noise]", min_len=0)
    try:
        table = validate_structure_attenuation(hz, db)
    except ValueError as exc:
        raise fail(path, "invalid-value", f"[noise] {exc}") from None
    return table, ATTENUATION_CAMPAIGN if table is not None else ATTENUATION_NONE


def _measured_tdc(
    path: Path, doc: dict[str, Any], index_to_tdc_deg: float | None
) -> MeasuredTdc | None:
    """``[tdc]``: ``measured_deg`` (required), ``uncertainty_deg`` (>= 0, optional), ``source``
    (text, default "measured"); refused beside ``[encoder] index_to_tdc_deg`` (two TDCs)."""
    if "tdc" not in doc:
        return None
    table = _table(path, doc, "tdc")
    _check_keys(path, table, "[tdc]", {"measured_deg"}, {"uncertainty_deg"})
    if index_to_tdc_deg is not None:
        raise fail(
            path,
            "invalid-value",
            f"[tdc] measured_deg and [encoder] index_to_tdc_deg = {index_to_tdc_deg} both give "
            "the TDC; keep one of them",
        )
    measured = _number(path, table, "measured_deg", "[tdc]", lo=-720.0, hi=720.0)
    uncertainty = (
        _number(path, table, "uncertainty_deg", "[tdc]", lo=0.0, hi=10.0)
        if "uncertainty_deg" in table
        else None
    )
    source = table.get("source", "measured")
    return MeasuredTdc(measured, source.strip() or "measured", uncertainty)


# ----------------------------------------------------------------------------- measurement.toml

_MEASUREMENT_REQUIRED = {
    "op",
    "mode",
    "speed_rpm",
    "torque_nm",
    "intake_manifold_pressure_bar",
    "intake_air_temperature_c",
    "ambient_pressure_bar",
    "recorded_at",
}


def _find_pressure_file(measurement_dir: Path) -> Path:
    present = [measurement_dir / n for n in PRESSURE_FILE_NAMES if (measurement_dir / n).exists()]
    if not present:
        raise fail(
            measurement_dir,
            "missing-file",
            f"no pressure file; the contract requires one of {list(PRESSURE_FILE_NAMES)}",
        )
    if len(present) > 1:
        raise fail(
            measurement_dir,
            "ambiguous-pressure-file",
            f"found {[p.name for p in present]}; keep exactly one pressure file",
        )
    return present[0]


def read_measurement(
    measurement_dir: Path, campaign: Campaign, *, require_logs: bool = True
) -> Measurement:
    """Parse and validate ``<measurement>/measurement.toml`` against its campaign.

    Fired measurements need ``emissions.csv`` and ``fuel_scales.csv`` (docs/bench_data.md layout)
    unless ``require_logs`` is False; the log contents are validated by ``pipelines.bench.readers``.
    """
    measurement_dir = Path(measurement_dir)
    landing = campaign.path.parent
    check_name(measurement_dir, "measurement")
    check_inside(measurement_dir, landing)
    check_unique_name(measurement_dir, "measurement")
    path = measurement_dir / "measurement.toml"
    doc = _load_toml(path, landing)
    _check_keys(path, doc, "measurement.toml", _MEASUREMENT_REQUIRED, {"fuel"})
    where = "measurement.toml"

    mode = _string(path, doc, "mode", where)
    if mode not in MODES:
        raise fail(path, "invalid-value", f"mode {mode!r} must be 'fired' or 'motored'")
    op = _string(path, doc, "op", where)
    if (problem := name_problem(op, "op")) is not None:
        raise fail(path, *problem)
    fuel: str | None = None
    if mode == "fired":
        if "fuel" not in doc:
            raise fail(path, "missing-key", "fired measurements need fuel = <a key of [fuels]>")
        fuel = _string(path, doc, "fuel", where)
    elif "fuel" in doc:  # ignored when motored, but still checked against the campaign
        fuel = _string(path, doc, "fuel", where)
    if fuel is not None and fuel not in campaign.fuels:
        raise fail(
            path,
            "unknown-fuel",
            f"fuel {fuel!r} is not in [fuels] of {campaign.path / 'campaign.toml'}; "
            f"known: {sorted(campaign.fuels)}",
        )
    if mode == "motored":
        fuel = None

    recorded = doc["recorded_at"]
    if isinstance(recorded, datetime):
        recorded_at = recorded
    elif isinstance(recorded, date) and not isinstance(recorded, datetime):
        recorded_at = datetime.combine(recorded, datetime.min.time())
    else:
        raise fail(path, "wrong-type", f"recorded_at must be a TOML date-time, got {recorded!r}")

    pressure_file = _find_pressure_file(measurement_dir)
    check_name(pressure_file, "file")
    check_inside(pressure_file, landing)

    def log(name: str, mdf4_name: str) -> Path | None:
        forms = [
            measurement_dir / n
            for n in (name, mdf4_name)
            if (measurement_dir / n).exists() or (measurement_dir / n).is_symlink()
        ]
        if len(forms) > 1:
            raise fail(
                measurement_dir,
                "ambiguous-log-file",
                f"found {[p.name for p in forms]}; keep one form of the log",
            )
        p = forms[0] if forms else measurement_dir / name
        if forms:
            check_name(p, "file")
            check_inside(p, landing)
            return p
        if mode == "fired" and require_logs:
            raise fail(p, "missing-file", "fired measurements need this log (docs/bench_data.md)")
        return None

    set_points = {
        "speed_rpm": _number(path, doc, "speed_rpm", where, positive=True),
        "torque_nm": _number(path, doc, "torque_nm", where),
        "intake_manifold_pressure_bar": _number(
            path, doc, "intake_manifold_pressure_bar", where, positive=True
        ),
        "intake_air_temperature_c": _number(
            path, doc, "intake_air_temperature_c", where, lo=-ZERO_CELSIUS_K
        ),
        "ambient_pressure_bar": _number(path, doc, "ambient_pressure_bar", where, positive=True),
    }
    from pipelines.bench import plausibility

    plausibility.check_set_points(
        path,
        mode=mode,
        total_displacement_m3=campaign.geometry.displacement_m3 * campaign.cylinders,
        **set_points,
    )
    return Measurement(
        campaign=campaign.name,
        name=measurement_dir.name,
        path=measurement_dir,
        op=op,
        fuel=fuel,
        mode=mode,
        **set_points,
        recorded_at=recorded_at,
        pressure_file=pressure_file,
        emissions_file=log("emissions.csv", EMISSIONS_MDF4),
        fuel_scales_file=log("fuel_scales.csv", FUEL_SCALES_MDF4),
        raw=doc,
    )


def discover_measurements(landing_dir: Path) -> list[tuple[Path, Path]]:
    """Complete measurements under a landing folder: ``(campaign_dir, measurement_dir)`` pairs.

    Complete = ``<campaign>/campaign.toml`` exists and the measurement folder holds
    ``measurement.toml`` and at least one pressure file (the bench writes ``measurement.toml``
    last). Incomplete ones are skipped (still being written); names and symlinks are not judged
    here but by :func:`read_campaign` / :func:`read_measurement`, so a bad one is refused with its
    reason rather than silently ignored. Sorted for determinism.
    """
    landing_dir = Path(landing_dir)
    found: list[tuple[Path, Path]] = []
    if not landing_dir.is_dir():
        return found
    for campaign_dir in sorted(p for p in landing_dir.iterdir() if p.is_dir()):
        if not (campaign_dir / "campaign.toml").is_file():
            continue
        for mdir in sorted(p for p in campaign_dir.iterdir() if p.is_dir()):
            if (mdir / "measurement.toml").is_file() and any(
                (mdir / n).exists() for n in PRESSURE_FILE_NAMES
            ):
                found.append((campaign_dir, mdir))
    return found


def operating_points_of_vehicle(
    campaign: Campaign,
    by_vehicle: Mapping[str | None, Collection[str] | Mapping[str, tuple[float, ...]]],
) -> Collection[str] | Mapping[str, tuple[float, ...]]:
    """The operating points a campaign is planned on: those of the vehicle campaign.toml names
    (``vehicle``), else of the warehouse's one. ``by_vehicle`` maps each vehicle name of the
    ``operating_points`` artefact to its OPs (key None: a table without a ``vehicle`` column).
    A named vehicle the warehouse does not hold is refused (``unknown-vehicle``, with both names);
    a table without vehicle names, or a campaign naming none, takes the warehouse's only vehicle."""
    if None in by_vehicle:  # OPs written before they carried their vehicle: the only one
        return by_vehicle[None]
    if campaign.vehicle is None and len(by_vehicle) == 1:
        return next(iter(by_vehicle.values()))
    if campaign.vehicle in by_vehicle:
        return by_vehicle[campaign.vehicle]
    held = ", ".join(repr(v) for v in by_vehicle if v is not None) or "none named"
    raise fail(
        campaign.path / "campaign.toml",
        "unknown-vehicle",
        f"vehicle = {campaign.vehicle!r}, but the warehouse holds the operating points of {held}"
        if campaign.vehicle is not None
        else f"no vehicle named, and the warehouse holds the operating points of {held}: name "
        'one (vehicle = "...")',
    )


def check_operating_point(
    measurement: Measurement,
    known_ops: Collection[str] | Mapping[str, tuple[float, ...]],
    *,
    margin_cells: float | None = None,
) -> None:
    """Refuse a measurement whose ``op`` is not one of the operating points of the drive-cycle
    clustering (docs/bench_data.md: "operating-point id from the clustering of the drive cycle").

    When ``known_ops`` maps each OP to its grid cell ``(speed_low_rpm, speed_high_rpm,
    torque_low_nm, torque_high_nm)``, the measurement's set point must also lie near it (``op-set-point-mismatch``,
    :func:`pipelines.bench.plausibility.check_operating_point_set_point`, within ``margin_cells``
    cells of it; None = its default, 0 = in the cell itself)."""
    if measurement.op not in known_ops:
        raise fail(
            measurement.path / "measurement.toml",
            "unknown-op",
            f"op = {measurement.op!r} is not an operating point of this warehouse's drive cycle "
            f"({', '.join(sorted(known_ops))}); use one of them, or re-run the drive-cycle half "
            "with the vehicle and grid this campaign was planned with",
        )
    if isinstance(known_ops, Mapping):
        from pipelines.bench import plausibility

        plausibility.check_operating_point_set_point(
            measurement.path / "measurement.toml",
            measurement.op,
            mode=measurement.mode,
            speed_rpm=measurement.speed_rpm,
            torque_nm=measurement.torque_nm,
            cell=tuple(known_ops[measurement.op][:4]),  # type: ignore[arg-type]
            planned=tuple(known_ops[measurement.op][4:6]) or None,  # type: ignore[arg-type]
            margin_cells=plausibility.OP_CELL_MARGIN if margin_cells is None else margin_cells,
        )
