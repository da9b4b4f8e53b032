"""The bench data contract (docs/bench_data.md): ``campaign.toml`` and ``measurement.toml`` parsed
and validated into typed objects, the landing-folder layout, and the list of every rule a bench
file can break.

Every refusal raises :class:`pipelines.core.errors.BenchDataError` ``(path, rule, detail)`` whose ``rule``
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

import tomllib
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any, TypeVar

from pydantic import ValidationError

from pipelines.bench import plausibility
from pipelines.bench.campaign_schema import INLINE_TABLES, CampaignToml, MeasurementToml
from pipelines.bench.campaign_schema import MAX_NAME_CHARS as MAX_NAME_CHARS
from pipelines.bench.campaign_schema import MODES as MODES
from pipelines.bench.campaign_schema import NAME_PATTERN as NAME_PATTERN
from pipelines.bench.campaign_schema import SENSOR_UNITS as SENSOR_UNITS
from pipelines.bench.campaign_schema import name_problem as name_problem
from pipelines.bench.copies import check_not_a_copy
from pipelines.bench.cylinder_layout import CylinderLayout, parse_cylinder_layout
from pipelines.bench.mdf4 import (
    EMISSIONS_MDF4,
    FUEL_SCALES_MDF4,
    PRESSURE_MDF4,
    ChannelRef,
)
from pipelines.bench.rules import RULE_IDS as RULE_IDS
from pipelines.bench.rules import RULES as RULES
from pipelines.bench.rules import Rule as Rule
from pipelines.bench.rules import fail as fail
from pipelines.core import toml_schema
from pipelines.core.accuracy import UncertaintySpec
from pipelines.core.fuels import FuelProperties, fuel_properties
from pipelines.core.geometry import CylinderGeometry
from pipelines.core.structure_attenuation import (
    ATTENUATION_CAMPAIGN,
    ATTENUATION_DEFAULT,
    ATTENUATION_NONE,
    DEFAULT_STRUCTURE_ATTENUATION,
    AttenuationTable,
)

PRESSURE_FILE_NAMES: tuple[str, ...] = (
    "pressure.tdms",
    "pressure.csv",
    "pressure.parquet",
    "pressure_ca.csv",
    PRESSURE_MDF4,
)
DEFAULT_MAX_TOML_BYTES = 1_000_000


@dataclass(frozen=True)
class FuelSpec:
    """One ``[fuels.<name>]`` table: nominal diesel energy share and the gas (if dual fuel), as
    named (``gas``, ``gas_composition``) and resolved once from the fuel registry
    (``gas_fuel``, :func:`pipelines.core.fuels.fuel_properties`): the stages receive the
    resolved fuel."""

    name: str
    diesel_energy_share: float
    gas: str | None
    gas_composition: dict[str, float]
    gas_fuel: FuelProperties | None = None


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
    NOx humidity correction (:mod:`pipelines.core.humidity`) when emissions.csv logs none."""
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
    uncertainty: UncertaintySpec = field(default_factory=UncertaintySpec)
    """Extension ``[uncertainty]``: the instrument accuracies of the GUM budgets, with their
    defaults (:class:`pipelines.core.accuracy.UncertaintySpec`)."""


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


_Table = TypeVar("_Table", bound=toml_schema.TomlTable)


def _schema(path: Path, model: type[_Table], doc: dict[str, Any], **context: Any) -> _Table:
    """``doc`` validated by its schema (:mod:`pipelines.bench.campaign_schema`); the first broken
    rule raised as the contract's error for ``path``, naming the key."""
    try:
        return model.model_validate(doc, context={"path": path, **context})
    except ValidationError as exc:
        broken = toml_schema.refusal(exc, path.name, inline=INLINE_TABLES)
        raise fail(path, broken.rule, broken.detail) from None


# ----------------------------------------------------------------------------- campaign.toml


def read_campaign(campaign_dir: Path) -> Campaign:
    """Parse and validate ``<campaign>/campaign.toml`` (docs/bench_data.md, campaign.toml) by
    its schema (:class:`pipelines.bench.campaign_schema.CampaignToml`).

    The landing folder is the campaign folder's parent: nothing may resolve outside it.
    """
    campaign_dir = Path(campaign_dir)
    landing = campaign_dir.parent
    check_name(campaign_dir, "campaign")
    check_inside(campaign_dir, landing)
    path = campaign_dir / "campaign.toml"
    doc = _load_toml(path, landing)
    toml = _schema(path, CampaignToml, doc)
    eng = toml.engine
    layout = parse_cylinder_layout(
        path,
        {"firing_order": eng.firing_order} if eng.firing_order is not None else {},
        toml.cylinders,
        cylinders=eng.cylinders,
        indicated=eng.indicated_cylinder,
    )
    if toml.noise is None:
        attenuation, attenuation_source = DEFAULT_STRUCTURE_ATTENUATION, ATTENUATION_DEFAULT
    else:
        attenuation = toml.noise.table
        attenuation_source = ATTENUATION_CAMPAIGN if attenuation is not None else ATTENUATION_NONE
    tdc = toml.tdc
    injection = toml.injection
    return Campaign(
        name=campaign_dir.name,
        path=campaign_dir,
        engine_name=eng.name,
        cylinders=eng.cylinders,
        geometry=eng.geometry,
        indicated_cylinder=eng.indicated_cylinder,
        pulses_per_rev=toml.encoder.pulses_per_rev,
        index_to_tdc_deg=toml.encoder.index_to_tdc_deg,
        pressure_unit=toml.pressure_sensor.unit,
        bar_per_volt=toml.pressure_sensor.bar_per_volt or 1.0,
        fuels={
            name: FuelSpec(
                name,
                f.diesel_energy_share,
                f.gas,
                f.gas_composition,
                fuel_properties(f.gas, f.gas_composition or None) if f.gas else None,
            )
            for name, f in toml.fuels.items()
        },
        raw=doc,
        loss_angle_deg=toml.encoder.loss_angle_deg,
        measured_tdc=(
            MeasuredTdc(tdc.measured_deg, tdc.source.strip() or "measured", tdc.uncertainty_deg)
            if tdc is not None
            else None
        ),
        mdf4_channels=toml.mdf4.channels,
        cylinder_layout=layout,
        vehicle=toml.vehicle,
        intake_h2o_mol_per_mol=toml.ambient.intake_h2o_mol_per_mol,
        injection_signal=injection.signal if injection is not None else "current",
        injection_threshold_fraction=(
            injection.threshold_fraction if injection is not None else 0.10
        ),
        structure_attenuation=attenuation,
        structure_attenuation_source=attenuation_source,
        uncertainty=toml.uncertainty,
    )


# ----------------------------------------------------------------------------- measurement.toml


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
    """Parse and validate ``<measurement>/measurement.toml`` against its campaign, by its schema
    (:class:`pipelines.bench.campaign_schema.MeasurementToml`).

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
    toml = _schema(
        path,
        MeasurementToml,
        doc,
        fuels=campaign.fuels,
        campaign_toml=campaign.path / "campaign.toml",
    )
    mode = toml.mode

    pressure_file = _find_pressure_file(measurement_dir)
    check_name(pressure_file, "file")
    check_inside(pressure_file, landing)
    check_not_a_copy(pressure_file)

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

    set_points = toml.set_points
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
        op=toml.op,
        fuel=toml.fuel if mode == "fired" else None,
        mode=mode,
        **set_points,
        recorded_at=toml.recorded_at,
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
    recorded: str | None = None,
) -> Collection[str] | Mapping[str, tuple[float, ...]]:
    """The operating points a campaign is planned on: those of the vehicle campaign.toml names
    (``vehicle``), else of the warehouse's one. ``by_vehicle`` maps each vehicle name of the
    ``operating_points`` artefact to its OPs (key None: a table without a ``vehicle`` column).
    A named vehicle the warehouse does not hold is refused (``unknown-vehicle``, with both names);
    a table without vehicle names, or a campaign naming none, takes the warehouse's only vehicle,
    or, with several, ``recorded``: the vehicle an earlier run resolved for this campaign while
    it was the only one (so a second vehicle does not refuse the first one's campaigns)."""
    if None in by_vehicle:  # OPs written before they carried their vehicle: the only one
        return by_vehicle[None]
    if campaign.vehicle is None and len(by_vehicle) == 1:
        return next(iter(by_vehicle.values()))
    if campaign.vehicle in by_vehicle:
        return by_vehicle[campaign.vehicle]
    if campaign.vehicle is None and recorded is not None and recorded in by_vehicle:
        return by_vehicle[recorded]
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
    cells of it; None = its default, 0 = in the cell itself). With the OP's planned point, a
    fired measurement at an OP above idle must record its torque (``zero-torque-fired``,
    :func:`pipelines.bench.plausibility.check_zero_torque_fired`)."""
    if measurement.op not in known_ops:
        raise fail(
            measurement.path / "measurement.toml",
            "unknown-op",
            f"op = {measurement.op!r} is not an operating point of this warehouse's drive cycle "
            f"({', '.join(sorted(known_ops))}); use one of them, or re-run the drive-cycle half "
            "with the vehicle and grid this campaign was planned with",
        )
    if isinstance(known_ops, Mapping):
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
        planned = tuple(known_ops[measurement.op][4:6])
        if len(planned) == 2:
            plausibility.check_zero_torque_fired(
                measurement.path / "measurement.toml",
                measurement.op,
                mode=measurement.mode,
                torque_nm=measurement.torque_nm,
                planned_torque_nm=float(planned[1]),
            )
