"""Heat release and combustion metrics per measurement (docs/method.md §6): ``heat_release`` (apparent
net HRR, Eq. 17, and cumulative heat of the averaged cycle), ``combustion_metrics`` (one row per
measurement) and ``combustion_metrics_per_cycle`` (every valid cycle)."""

import base64
import dataclasses
import threading
import typing
from collections.abc import Callable

import dagster as dg
import numpy as np
import polars as pl
from upath import UPath

from assets.checks import row_results
from assets.per_measurement import (
    CheckRun,
    Step,
    Work,
    check,
    identity,
    measurement_of,
    per_measurement_asset,
    uncertainty_of,
    with_identity,
)
from assets.resources import CyclebenchSettings
from assets.storage.files import read_campaign_partitions, read_partition, write_partition
from pipelines.bench.contract import Campaign
from pipelines.combustion.heat_release import HeatReleaseConfig
from pipelines.combustion.metrics import (
    check_burn_order,
    check_fmep_plausible,
    check_motored_heat_release,
)
from pipelines.combustion.wall_calibration import WallHeatCalibration
from pipelines.core.geometry import cylinder_volume_m3
from pipelines.core.thermodynamics import compression_work_j
from pipelines.core.units import PA_PER_BAR
from pipelines.measurement.analysis import (
    ExhaustInputs,
    analyse_measurement,
    exhaust_inputs,
    mean_cycle_heat_release,
    motored_wall_heat_calibration,
)
from pipelines.measurement.energy_balance import (
    EFFICIENCY_AGREEMENT_BAND_PCT_POINTS,
    check_combustion_efficiency_agreement,
)
from pipelines.report.figures_measurement import measurement_thumbnail_svg

_D = typing.TypeVar("_D")

SETTINGS_FIELDS = frozenset(
    {
        "gamma_model",
        "gamma",
        "wall_heat",
        "wall_temperature_k",
        "wall_heat_calibration",
        "filter_kind",
        "filter_cutoff_per_deg",
        "ivc_deg",
        "evo_deg",
        "fuel_burn",
        "soc_search_start_deg",
        "soc_rate_threshold_fraction",
    }
)
"""The fields of ``HeatReleaseConfig`` a run sets as the asset config of ``heat_release`` and
``combustion_metrics`` (an interface: the launchpad's keys and defaults; a field named here
appears with the dataclass's type and default, nothing else to add)."""


def _settings_type(annotation: object) -> tuple[object, bool]:
    """(the Dagster config type of a dataclass field's type, whether "" stands for None): a
    ``Literal`` becomes its string (the dataclass validates it and names the choices), a
    ``Literal | None`` a string with "" for None; other types stay as they are."""
    args = typing.get_args(annotation)
    choices = [a for a in args if a is not type(None)]
    if typing.get_origin(annotation) is typing.Literal:
        return str, False
    if len(choices) == 1 and len(args) == 2 and typing.get_origin(choices[0]) is typing.Literal:
        return str, True
    return annotation, False


def _config_from_dataclass(source: type, names: frozenset[str]) -> type[dg.Config]:
    """A Dagster config class with the fields ``names`` of the dataclass ``source``, in its
    order, with its defaults (:func:`_settings_type` for the types)."""
    hints = typing.get_type_hints(source)
    defaults = source()
    annotations: dict[str, object] = {}
    namespace: dict[str, object] = {"__module__": __name__, "__annotations__": annotations}
    for f in dataclasses.fields(source):
        if f.name in names:
            tp, empty_is_none = _settings_type(hints[f.name])
            default = getattr(defaults, f.name)
            annotations[f.name] = tp
            namespace[f.name] = "" if empty_is_none and default is None else default
    missing = names - annotations.keys()
    if missing:
        raise TypeError(f"{source.__name__} has no field(s) {sorted(missing)}")
    # (the class statement's own call: dg.Config's metaclass makes the pydantic fields)
    return type(dg.Config)(f"_{source.__name__}Fields", (dg.Config,), namespace)


def _dataclass_from_config(source: type[_D], config: dg.Config) -> _D:
    """The dataclass ``source`` of a config class made by :func:`_config_from_dataclass` ("" back
    to None where it stands for None; the fields not in the config at their defaults)."""
    hints = typing.get_type_hints(source)
    values = {
        name: None if value == "" and _settings_type(hints[name])[1] else value
        for name, value in config.model_dump().items()
    }
    return source(**values)


class HeatReleaseSettings(_config_from_dataclass(HeatReleaseConfig, SETTINGS_FIELDS)):
    """Analysis settings; every default is ``pipelines.combustion.heat_release.HeatReleaseConfig``'s: gamma
    constant 1.35 or Brunt gamma(T); optional Woschni/Hohenberg wall heat for gross heat release;
    a zero-phase Butterworth low-pass before differentiation; the closed part IVC..EVO."""

    def heat_release_config(self) -> HeatReleaseConfig:
        """The dataclass of these settings (the others at their defaults); it validates them."""
        return _dataclass_from_config(HeatReleaseConfig, self)


def exhaust_of(settings: CyclebenchSettings, key: str) -> ExhaustInputs:
    """What the combustion analysis takes from the measurement's ``emissions`` and
    ``substitution_ratio`` partitions (:class:`pipelines.measurement.analysis.ExhaustInputs`)."""
    return exhaust_inputs(
        read_partition(settings.warehouse, "emissions", key),
        read_partition(settings.warehouse, "substitution_ratio", key),
    )


def wall_heat_calibrations_memo(
    settings: CyclebenchSettings, cfg: HeatReleaseConfig, log: Callable[[str], None]
) -> Callable[[Campaign], tuple[WallHeatCalibration, ...]]:
    """The wall heat calibrations of a campaign's motored recordings
    (:func:`pipelines.measurement.analysis.motored_wall_heat_calibration` on each one's
    ``pressure_cycles``, the recordings named by ``motored_tdc``), read once per campaign for the
    step that calls this (none when ``cfg.wall_heat_calibration`` is "none"); a recording whose
    fit fails is left out and said in ``log``."""
    memo: dict[str, tuple[WallHeatCalibration, ...]] = {}
    lock = threading.Lock()

    def lookup(campaign: Campaign) -> tuple[WallHeatCalibration, ...]:
        if cfg.wall_heat_calibration == "none":
            return ()
        with lock:
            found = memo.get(campaign.name)
            if found is None:
                found = _campaign_calibrations(settings, campaign, cfg, log)
                memo[campaign.name] = found
        return found

    return lookup


def _campaign_calibrations(
    settings: CyclebenchSettings,
    campaign: Campaign,
    cfg: HeatReleaseConfig,
    log: Callable[[str], None],
) -> tuple[WallHeatCalibration, ...]:
    rows = read_campaign_partitions(settings.warehouse, "motored_tdc", campaign.name)
    if rows is None:
        return ()
    out: list[WallHeatCalibration] = []
    for name in sorted(set(rows.filter(pl.col("mode") == "motored")["measurement"].to_list())):
        key = f"{campaign.name}/{name}"
        mean = read_partition(settings.warehouse, "pressure_cycles", key)
        if mean is None:
            continue  # set aside since: not a calibration
        _, measurement = measurement_of(settings, key)
        try:
            out.append(
                motored_wall_heat_calibration(
                    mean["crank_deg"].to_numpy(),
                    mean["pressure_bar"].to_numpy(),
                    campaign,
                    measurement,
                    exhaust_of(settings, key),
                    cfg,
                )
            )
        except ValueError as exc:
            log(f"{key}: no wall heat calibration ({exc})")
    return tuple(out)


@check(
    "combustion_metrics",
    "Fired measurements burn in order: CA10 < CA50 < CA90.",
    limit="CA10 < CA50 < CA90 (fired)",
)
def burn_order(run: CheckRun) -> dg.AssetCheckResult:
    fired, skipped = run.rows_of_mode("combustion_metrics", "fired")
    if not fired.height:
        return run.nothing("no fired measurement in this run", skipped, fired=0)
    ok = check_burn_order(fired["ca10_deg"], fired["ca50_deg"], fired["ca90_deg"])
    bad = fired.filter(~pl.Series(ok))["measurement"].to_list()
    return dg.AssetCheckResult(
        passed=bool(ok.all()),
        metadata={
            "fired": fired.height,
            "out_of_order": dg.MetadataValue.json(bad),
            **run.record(row_results(fired, ok, ["ca10_deg", "ca50_deg", "ca90_deg"]), skipped),
        },
    )


@check(
    "combustion_metrics",
    "IMEP is consistent with the brake torque: IMEP > BMEP and FMEP = IMEP - BMEP within "
    "0.3-3.5 bar.",
    limit="0.3 bar < FMEP < 3.5 bar (fired)",
)
def imep_consistent_with_torque(run: CheckRun) -> dg.AssetCheckResult:
    fired, skipped = run.rows_of_mode("combustion_metrics", "fired")
    if not fired.height:
        return run.nothing("no fired measurement in this run", skipped, fired=0)
    ok = check_fmep_plausible(fired["fmep_bar"])
    return dg.AssetCheckResult(
        passed=bool(ok.all()),
        metadata={
            "fmep_min_bar": float(fired["fmep_bar"].min()),
            "fmep_max_bar": float(fired["fmep_bar"].max()),
            "implausible": dg.MetadataValue.json(
                fired.filter(~pl.Series(ok))["measurement"].to_list()
            ),
            **run.record(row_results(fired, ok, ["imep_net_bar", "bmep_bar", "fmep_bar"]), skipped),
        },
    )


@check(
    "combustion_metrics",
    "Motored recordings release no heat: the heat 'released' by the apparent analysis (rise of "
    "the cumulative after its minimum; wall loss only lowers it) within 5 % of the compression "
    "work.",
    limit="|net| and |gross| heat < 0.05 x compression work (motored)",
)
def motored_heat_release_near_zero(run: CheckRun) -> dg.AssetCheckResult:
    motored, skipped = run.rows_of_mode("combustion_metrics", "motored")
    if not motored.height:
        return run.nothing("no motored recording in this run", skipped, motored=0)
    worst, results = 0.0, []
    for row in motored.iter_rows(named=True):
        key = f"{row['campaign']}/{row['measurement']}"
        mean = read_partition(run.settings.warehouse, "pressure_cycles", key)
        campaign, _ = measurement_of(run.settings, key)
        work = compression_work_j(
            campaign.geometry,
            mean["crank_deg"].to_numpy(),
            mean["pressure_bar"].to_numpy() * PA_PER_BAR,
        )
        passed = check_motored_heat_release(row["total_hr_net_j"], row["total_gross_hr_j"], work)
        numbers = {
            "total_hr_net_j": row["total_hr_net_j"],
            "total_gross_hr_j": row["total_gross_hr_j"],
            "compression_work_j": work,
            "heat_over_compression_work": abs(row["total_hr_net_j"]) / work,
        }
        results.append((key, passed, numbers))
        worst = max(worst, abs(row["total_hr_net_j"]) / work)
    return dg.AssetCheckResult(
        passed=all(p for _, p, _ in results),
        metadata={
            "motored": len(results),
            "max_heat_over_compression_work": worst,
            **run.record(results, skipped),
        },
    )


@check(
    "combustion_metrics",
    "The pressure analysis and the exhaust agree on the combustion efficiency: the fuel burn's "
    "heat over the scales' fuel energy (apparent_combustion_efficiency_pct) within "
    f"{EFFICIENCY_AGREEMENT_BAND_PCT_POINTS:g} %-points of the exhaust's CO, HC and H2 "
    "(combustion_efficiency_exhaust_pct, Heywood Eq. 4.69); the band is the wall-heat model's "
    "uncertainty (docs/method.md §6). A warning (severity WARN), never a failure: a gap says the "
    "pressure analysis's wall-heat model loses or gains heat the exhaust does not show (on the "
    "independent synthetic bench Woschni's walls at 450 K read 6-13 %-points low at idle and "
    "light load; calibrated on the motored recordings, within 2.2); the results stand.",
    limit=f"|pressure - exhaust| <= {EFFICIENCY_AGREEMENT_BAND_PCT_POINTS:g} %-pt (fired)",
)
def combustion_efficiency_agreement(run: CheckRun) -> dg.AssetCheckResult:
    fired, skipped = run.rows_of_mode("combustion_metrics", "fired")
    if not fired.height:
        return run.nothing("no fired measurement in this run", skipped, fired=0)
    cols = ["apparent_combustion_efficiency_pct", "combustion_efficiency_exhaust_pct"]
    for col in cols:  # rows written before the exhaust efficiency existed: nothing to compare
        if col not in fired.columns:
            fired = fired.with_columns(pl.lit(float("nan")).alias(col))
    ok = check_combustion_efficiency_agreement(fired[cols[0]], fired[cols[1]])
    gap = np.abs(fired[cols[0]].to_numpy() - fired[cols[1]].to_numpy())
    n_out = int((~ok).sum())
    summary = (
        f"{n_out} of {fired.height} fired measurements: the pressure analysis's combustion "
        f"efficiency differs from the exhaust's by more than {EFFICIENCY_AGREEMENT_BAND_PCT_POINTS:g} "
        f"%-points (largest {float(np.nanmax(gap)):.1f}): its wall-heat model, not the exhaust, "
        "is the first suspect (the check's `disagree` metadata names them)"
        if np.isfinite(gap).any()
        else "no efficiency to compare"
    )
    return dg.AssetCheckResult(
        passed=bool(ok.all()),
        severity=dg.AssetCheckSeverity.WARN,
        metadata={
            "summary": summary,
            "band_pct_points": EFFICIENCY_AGREEMENT_BAND_PCT_POINTS,
            "max_gap_pct_points": float(np.nanmax(gap)) if np.isfinite(gap).any() else "nan",
            "disagree": dg.MetadataValue.json(
                fired.filter(~pl.Series(ok))["measurement"].to_list()
            ),
            **run.record(row_results(fired, ok, cols), skipped, dg.AssetCheckSeverity.WARN),
        },
    )


@per_measurement_asset(
    name="heat_release",
    config=HeatReleaseSettings,
    specs=[
        dg.AssetSpec(
            "heat_release",
            deps=["pressure_cycles", "emissions", "substitution_ratio"],
            kinds={"numpy", "parquet"},
            description="Apparent net heat release rate (Eq. 17) and cumulative heat release of "
            "each measurement's averaged cycle; gross values when a wall-heat model is "
            "configured; the fuel burn's rate and cumulative (gas properties from the charge "
            "composition, lambda from the exhaust stage). Motored recordings too, as a check "
            "(their net heat release must stay near zero).",
        )
    ],
)
def heat_release_curves(step: Step, config: HeatReleaseSettings) -> Work:
    settings = step.settings
    cfg = config.heat_release_config()
    calibrations_of = wall_heat_calibrations_memo(settings, cfg, step.context.log.warning)

    def work(key: str) -> dict[str, float] | None:
        mean = read_partition(settings.warehouse, "pressure_cycles", key)
        if mean is None:
            return None
        campaign, measurement = measurement_of(settings, key)
        frame, peak = mean_cycle_heat_release(
            mean["crank_deg"].to_numpy(),
            mean["pressure_bar"].to_numpy(),
            campaign,
            measurement,
            exhaust_of(settings, key),
            cfg,
            calibrations_of(campaign),
        )
        write_partition(settings.warehouse, "heat_release", key, with_identity(frame, measurement))
        return {"peak": peak}

    return work


@per_measurement_asset(
    name="combustion_metrics",
    config=HeatReleaseSettings,
    checks=[
        burn_order,
        imep_consistent_with_torque,
        motored_heat_release_near_zero,
        combustion_efficiency_agreement,
    ],
    specs=[
        dg.AssetSpec(
            "combustion_metrics",
            # heat_release: its averaged cycle is the partition page's pressure / NHRR figure
            deps=["pressure_cycle_traces", "substitution_ratio", "emissions", "heat_release"],
            kinds={"numpy", "parquet"},
            description="One row per measurement: the averaged cycle's IMEP (net, gross), PMEP, "
            "pmax, max dp/dphi, SOC, CA10/50/90, burn duration, heat released of the fuel burn "
            "(and of the Eq. 17 net analysis, *_net_*); COV and LNV of IMEP over the cycles; "
            "BMEP, FMEP; energy closure against the scales' fuel energy: combustion efficiency "
            "from the pressure (fuel burn) and from the exhaust, the energy balance per cylinder "
            "and cycle. Motored rows: NaN burn angles, FMEP and energy columns.",
        ),
        dg.AssetSpec(
            "combustion_metrics_per_cycle",
            deps=["pressure_cycle_traces"],
            kinds={"numpy", "parquet"},
            description="The same metrics for every valid cycle of every measurement.",
        ),
    ],
)
def combustion_metrics(step: Step, config: HeatReleaseSettings) -> Work:
    settings, context = step.settings, step.context
    cfg = config.heat_release_config()
    calibrations_of = wall_heat_calibrations_memo(settings, cfg, context.log.warning)

    def work(key: str) -> dict[str, float] | None:
        traces = read_partition(settings.warehouse, "pressure_cycle_traces", key)
        mean = read_partition(settings.warehouse, "pressure_cycles", key)
        if traces is None or mean is None:
            return None
        campaign, measurement = measurement_of(settings, key)
        valid = traces.filter(pl.col("valid"))
        crank = mean["crank_deg"].to_numpy()  # the float64 grid (traces store it as float32)
        n_points = crank.size
        p_pa = (
            valid["pressure_bar"].to_numpy().astype(np.float64).reshape(-1, n_points) * PA_PER_BAR
        )
        injection = (
            valid["injection"].to_numpy().astype(np.float64).reshape(-1, n_points)
            if "injection" in valid.columns
            else None
        )
        result = analyse_measurement(
            crank,
            p_pa,
            mean["pressure_bar"].to_numpy(),
            campaign,
            measurement,
            exhaust_of(settings, key),
            cfg,
            uncertainty_of(campaign),
            injection=injection,
            calibrations=calibrations_of(campaign),
        )
        for line in result.warnings:
            context.log.warning(f"{key}: {line}")
        row = {**identity(measurement), **result.row}
        write_partition(settings.warehouse, "combustion_metrics", key, pl.DataFrame([row]))
        write_partition(
            settings.warehouse,
            "combustion_metrics_per_cycle",
            key,
            with_identity(result.per_cycle, measurement),
        )
        return measurement_summary(settings, key, row, n_valid=valid.height // n_points)

    return work


def measurement_summary(
    settings: CyclebenchSettings, key: str, row: dict[str, object], *, n_valid: int
) -> dict[str, object]:
    """What a measurement's ``combustion_metrics`` partition page shows: IMEP, CA50, pmax, the
    valid cycles, NOx and SR (from the exhaust artefacts of the same measurement, when fired)
    and the averaged cycle's pressure / NHRR and p-V figure with links to the report."""
    summary: dict[str, object] = {
        "imep_net_bar": round(float(row["imep_net_bar"]), 3),  # type: ignore[arg-type]
        "ca50_deg": round(float(row["ca50_deg"]), 2),  # type: ignore[arg-type]
        "pmax_bar": round(float(row["pmax_bar"]), 2),  # type: ignore[arg-type]
        "valid_cycles": n_valid,
    }
    emissions = read_partition(settings.warehouse, "emissions", key)
    if emissions is not None:
        summary["nox_ppm"] = round(float(emissions["nox_ppm"][0]), 1)
        summary["nox_g_per_kwh"] = round(float(emissions["nox_g_per_kwh"][0]), 3)
    sr = read_partition(settings.warehouse, "substitution_ratio", key)
    if sr is not None:
        summary["sr_pct"] = round(float(sr["sr_pct"][0]), 2)
    hr = read_partition(settings.warehouse, "heat_release", key)
    if hr is not None:
        campaign, measurement = measurement_of(settings, key)
        crank = hr["crank_deg"].to_numpy()
        svg = measurement_thumbnail_svg(
            crank,
            hr["pressure_bar"].to_numpy(),
            hr["hrr_j_per_deg"].to_numpy(),
            volume_m3=cylinder_volume_m3(campaign.geometry, crank),
            title=key,
        )
        summary["pressure_and_nhrr"] = dg.MetadataValue.md(
            f"![pressure, NHRR and p-V of {key}](data:image/svg+xml;base64,"
            f"{base64.b64encode(svg.encode()).decode()})\n\n"
            + report_figure_links(settings.warehouse, key, measurement.op)
        )
    return summary


def report_figure_links(warehouse: str, key: str, op: str) -> str:
    """Markdown links (``file://``) to the campaign report's combustion section, its Fig. 10
    for the measurement's OP (every fuel of the OP on one figure) and the report's folder, each
    with its path written out (a browser opens a ``file://`` link from the UI's page only when
    copied into its address bar). The report is written after the bench steps: the files may
    not exist yet."""
    folder = UPath(warehouse) / "reports" / key.partition("/")[0]
    targets = [
        ("campaign report, combustion section", folder / "report.html", "#combustion-characteristics-51"),
        (f"Fig. 10 of {op} (all fuels)", folder / f"fig10_{op}.png", ""),
        ("report folder (all figures, tables.xlsx)", folder, ""),
    ]  # fmt: skip
    lines = []
    for label, path, fragment in targets:
        uri = path.absolute().as_uri() if path.protocol in ("", "file", "local") else str(path)
        lines.append(f"- {label}: [{path}{fragment}]({uri}{fragment})")
    return "\n".join(lines)
