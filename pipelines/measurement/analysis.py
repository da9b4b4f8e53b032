"""The combustion analysis of one measurement, as the ``heat_release`` and ``combustion_metrics``
assets (and the direct side of ``benchmarks/bench_demo.py``) run it: the charge from the exhaust
stage's results, the trapped charge and T_ivc, the averaged cycle's heat release and fuel burn
(docs/method.md §6, Eq. 17), every cycle's metrics, the mean cycle's uncertainty re-runs (§11),
the plausibility gates, the energy closure and the indicating metrics (injection, noise, cycle
statistics, sensor diagnostics).

Pure: the parsed ``campaign.toml`` / ``measurement.toml``, the exhaust stage's two rows and the
pressure arrays in, one row and the per-cycle table out; the assets read and write the files.
It sits in the bench package because it assembles a bench measurement from the combustion and
exhaust stages' functions (the bench stage already imports both, and they import no bench
module)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import polars as pl

from pipelines.bench.contract import Campaign, Measurement
from pipelines.bench.crosschecks import (
    check_fuel_burn_balance,
    check_volumetric_efficiency,
    volumetric_efficiency,
)
from pipelines.bench.plausibility import (
    check_apparent_combustion_efficiency_pct,
    check_fmep_bar,
    check_heat_release_j,
    check_ivc_temperature_k,
)
from pipelines.bench.rules import fail
from pipelines.combustion.heat_release import (
    HeatReleaseConfig,
    fuel_burn_heat_release,
    heat_release,
    window_indices,
)
from pipelines.combustion.indicating import IndicatingMetrics, indicating_metrics
from pipelines.combustion.injection import MIN_SWING, InjectionConfig
from pipelines.combustion.metrics import (
    BURN_ANGLE_COLUMNS,
    CombustionAnalysis,
    analyse_cycles,
    bmep_bar,
    fmep_bar,
    fuel_energy_closure,
)
from pipelines.combustion.trapped_mass import (
    SOURCE_AIR_FLOW,
    TrappedCharge,
    burned_gas_fraction,
    measurement_trapped_charge,
)
from pipelines.combustion.uncertainty import (
    mean_cycle_uncertainty_columns,
    tdc_standard_uncertainty_deg,
)
from pipelines.combustion.wall_calibration import (
    WallHeatCalibration,
    motored_wall_heat_scale,
    wall_heat_scale_at_speed,
)
from pipelines.core.accuracy import UncertaintySpec
from pipelines.core.fuels import DIESEL, blend_properties
from pipelines.core.gas_properties import (
    DEFAULT_RESIDUAL_FRACTION,
    ChargeProperties,
    measurement_charge,
)
from pipelines.core.geometry import cylinder_volume_derivative_m3_per_deg
from pipelines.core.thermodynamics import compression_work_j
from pipelines.core.units import PA_PER_BAR, ZERO_CELSIUS_K
from pipelines.measurement.energy_balance import (
    ENERGY_BALANCE_COLUMNS,
    energy_balance_j,
    exhaust_combustion_efficiency,
)

FloatArray = npt.NDArray[np.float64]

EGR_PCT_MAX = 80.0
"""Largest EGR rate accepted [% of the intake mixture]: above it no diesel burns (Heywood ch. 4:
light-duty diesels run at most some 50-60 % EGR in low-temperature combustion)."""


@dataclasses.dataclass(frozen=True)
class ExhaustInputs:
    """What the combustion analysis takes from the exhaust stage's ``emissions`` and
    ``substitution_ratio`` rows of the same measurement (None where absent: a motored
    recording, a fired one without exhaust data)."""

    lambda_flow: float | None = None
    lambda_brettschneider: float | None = None
    egr_pct: float | None = None
    air_g_per_s_logged: float | None = None
    """The logged air flow (``air_g_per_s_used`` when ``exhaust_flow_method`` is "air-flow")."""
    diesel_g_per_s: float | None = None
    gas_g_per_s: float | None = None
    co_g_per_h: float | None = None
    hc_g_per_h: float | None = None
    co_ppm: float | None = None
    co2_pct: float | None = None
    """The exhaust's CO and HC mass rates and the dry CO and CO2 (the exhaust's combustion
    efficiency, :mod:`pipelines.measurement.energy_balance`)."""


def _first(frame: pl.DataFrame | Mapping[str, Any] | None, col: str) -> float | None:
    if frame is None:
        return None
    if isinstance(frame, pl.DataFrame):
        value = frame[col][0] if col in frame.columns else None
    else:
        value = frame.get(col)
    return None if value is None else float(value)


def exhaust_inputs(
    emissions: pl.DataFrame | Mapping[str, Any] | None,
    substitution: pl.DataFrame | Mapping[str, Any] | None,
) -> ExhaustInputs:
    """The :class:`ExhaustInputs` of an ``emissions`` and a ``substitution_ratio`` row (a one-row
    frame as the warehouse holds it, or the row's mapping as the exhaust stage returns it)."""
    method = None
    if isinstance(emissions, pl.DataFrame):
        if "exhaust_flow_method" in emissions.columns:
            method = emissions["exhaust_flow_method"][0]
    elif emissions is not None:
        method = emissions.get("exhaust_flow_method")
    return ExhaustInputs(
        lambda_flow=_first(emissions, "lambda_flow"),
        lambda_brettschneider=_first(emissions, "lambda_brettschneider"),
        egr_pct=_first(emissions, "egr_pct"),
        air_g_per_s_logged=_first(emissions, "air_g_per_s_used") if method == "air-flow" else None,
        diesel_g_per_s=_first(substitution, "diesel_g_per_s"),
        gas_g_per_s=_first(substitution, "gas_g_per_s"),
        co_g_per_h=_first(emissions, "co_g_per_h"),
        hc_g_per_h=_first(emissions, "hc_g_per_h"),
        co_ppm=_first(emissions, "co_ppm"),
        co2_pct=_first(emissions, "co2_pct"),
    )


def egr_pct(exhaust: ExhaustInputs, measurement: Measurement) -> float:
    """The logged EGR rate (emissions ``egr_pct``, steady-window mean), 0 when not logged;
    ``invalid-value`` above :data:`EGR_PCT_MAX` (the reader refuses negative values)."""
    egr = exhaust.egr_pct
    if egr is None or not np.isfinite(egr):
        return 0.0
    if egr > EGR_PCT_MAX:
        raise fail(
            measurement.emissions_file or measurement.path,
            "invalid-value",
            f"mean egr_pct {egr:.4g} % is above {EGR_PCT_MAX:g} % of the intake mixture: "
            "log the EGR rate in percent (not a fraction of 1 x 100 twice, not ppm)",
        )
    return egr


def analysis_charge(
    campaign: Campaign, measurement: Measurement, exhaust: ExhaustInputs
) -> tuple[ChargeProperties, str]:
    """The measurement's charge (pipelines.core.gas_properties.measurement_charge): lambda
    from the exhaust stage's ``lambda_flow`` (air flow logged) or Brettschneider lambda, the
    blend of the measured fuel flows; the burned gas of the unburned charge the residual
    (``DEFAULT_RESIDUAL_FRACTION``) plus the logged EGR (``egr_pct``); defaults for motored rows
    and without exhaust data."""
    fuel = campaign.fuels.get(measurement.fuel) if measurement.fuel else None
    return measurement_charge(
        lambda_flow=exhaust.lambda_flow,
        exhaust_lambda=exhaust.lambda_brettschneider,
        diesel_g_per_s=exhaust.diesel_g_per_s,
        gas_g_per_s=exhaust.gas_g_per_s,
        gas=fuel.gas_fuel if fuel is not None else None,
        residual_fraction=burned_gas_fraction(
            DEFAULT_RESIDUAL_FRACTION, egr_pct(exhaust, measurement)
        ),
    )


def analysis_trapped_charge(
    campaign: Campaign,
    measurement: Measurement,
    exhaust: ExhaustInputs,
    crank: FloatArray,
    p_pa: FloatArray,
    charge: ChargeProperties,
    cfg: HeatReleaseConfig,
    *,
    check: bool = True,
) -> TrappedCharge:
    """The trapped mass and T_ivc (pipelines.combustion.trapped_mass.measurement_trapped_charge):
    from the logged air flow (emissions ``exhaust_flow_method`` = "air-flow"), the measured gas
    flow (premixed, trapped with the air) and the logged EGR when there is one, refused
    (``implausible-ivc-temperature``) when its T_ivc is outside the band (``check``; the
    ``heat_release`` curves leave the refusal to ``combustion_metrics``, which runs after them
    and purges what they wrote); else the intake temperature as T_ivc."""
    air = exhaust.air_g_per_s_logged
    gas = exhaust.gas_g_per_s if measurement.mode == "fired" else None
    egr = egr_pct(exhaust, measurement)
    trapped_gas = gas if gas is not None and np.isfinite(gas) else 0.0
    trapped = measurement_trapped_charge(
        crank,
        p_pa,
        campaign.geometry,
        speed_rpm=measurement.speed_rpm,
        cylinders=campaign.cylinders,
        intake_temperature_k=measurement.intake_air_temperature_c + ZERO_CELSIUS_K,
        gas_constant_j_per_kgk=charge.unburned.gas_constant_j_per_kgk,
        residual_fraction=DEFAULT_RESIDUAL_FRACTION,
        ivc_deg=cfg.ivc_deg,
        configured_t_ivc_k=cfg.ivc_temperature_k,
        air_g_per_s=air,
        premixed_fuel_g_per_s=trapped_gas,
        egr_pct=egr,
    )
    if check and trapped.source == SOURCE_AIR_FLOW:
        check_ivc_temperature_k(
            measurement.emissions_file or measurement.path,
            trapped.t_ivc_k,
            air_g_per_s=float(air or np.nan),
            trapped_mass_mg=trapped.trapped_mass_kg * 1e6,
            egr_pct=egr,
        )
        # the declared manifold state against the air the engine drew (premixed gas and EGR
        # pass the intake valves with it)
        mixture = (float(air or np.nan) + trapped_gas) / (1.0 - egr / 100.0)
        check_volumetric_efficiency(
            measurement.path / "measurement.toml",
            float(
                volumetric_efficiency(
                    mixture,
                    speed_rpm=measurement.speed_rpm,
                    cylinders=campaign.cylinders,
                    displacement_m3=campaign.geometry.displacement_m3,
                    manifold_pressure_bar=measurement.intake_manifold_pressure_bar,
                    manifold_temperature_k=measurement.intake_air_temperature_c + ZERO_CELSIUS_K,
                )
            ),
            intake_mixture_g_per_s=mixture,
            manifold_pressure_bar=measurement.intake_manifold_pressure_bar,
            manifold_temperature_c=measurement.intake_air_temperature_c,
        )
    return trapped


def _trapped_columns(trapped: TrappedCharge, charge: ChargeProperties) -> dict[str, float | str]:
    """The combustion_metrics columns of the trapped charge."""
    return {
        "trapped_mass_mg": trapped.trapped_mass_kg * 1e6,
        "t_ivc_k": trapped.t_ivc_k,
        "trapped_mass_source": trapped.source,
        "trapped_air_mg": trapped.air_mass_kg * 1e6,
        "trapped_premixed_fuel_mg": trapped.premixed_fuel_mass_kg * 1e6,
        "burned_gas_fraction_analysis": charge.residual_fraction,
    }


WALL_HEAT_SOURCE_MOTORED = "motored"
WALL_HEAT_SOURCE_CONFIGURED = "configured"
"""Where a row's ``wall_heat_scale`` came from (``wall_heat_scale_source``): the campaign's
motored recordings (:mod:`pipelines.combustion.wall_calibration`) or the configured
``HeatReleaseConfig.wall_heat_scale`` (calibration off, or no usable motored recording)."""


def motored_wall_heat_calibration(
    crank: FloatArray,
    mean_pressure_bar: FloatArray,
    campaign: Campaign,
    measurement: Measurement,
    exhaust: ExhaustInputs,
    cfg: HeatReleaseConfig,
) -> WallHeatCalibration:
    """The wall heat scale that closes a motored recording's averaged cycle
    (:func:`pipelines.combustion.wall_calibration.motored_wall_heat_scale`) with the charge and
    T_ivc its own analysis takes (:func:`analysis_charge`, :func:`analysis_trapped_charge`,
    unchecked). ValueError when it cannot be fitted (the message names the speed)."""
    if measurement.mode != "motored":
        raise ValueError(f"{measurement.path}: the wall heat is calibrated on motored recordings")
    p_pa = mean_pressure_bar * PA_PER_BAR
    charge, _ = analysis_charge(campaign, measurement, exhaust)
    trapped = analysis_trapped_charge(
        campaign, measurement, exhaust, crank, p_pa, charge, cfg, check=False
    )
    return motored_wall_heat_scale(
        crank,
        p_pa,
        campaign.geometry,
        speed_rpm=measurement.speed_rpm,
        intake_temperature_k=measurement.intake_air_temperature_c + ZERO_CELSIUS_K,
        config=dataclasses.replace(cfg, ivc_temperature_k=trapped.t_ivc_k),
        charge=charge,
    )


def calibrated_config(
    cfg: HeatReleaseConfig, speed_rpm: float, calibrations: Sequence[WallHeatCalibration]
) -> tuple[HeatReleaseConfig, str]:
    """The analysis's settings with the motored recordings' wall heat scale at ``speed_rpm``
    (:func:`pipelines.combustion.wall_calibration.wall_heat_scale_at_speed`) when
    ``cfg.wall_heat_calibration`` is "motored" and there are ``calibrations``, and the scale's
    source (:data:`WALL_HEAT_SOURCE_MOTORED` or :data:`WALL_HEAT_SOURCE_CONFIGURED`)."""
    if cfg.wall_heat_calibration != "motored" or not calibrations:
        return cfg, WALL_HEAT_SOURCE_CONFIGURED
    scale = wall_heat_scale_at_speed(
        [c.speed_rpm for c in calibrations], [c.scale for c in calibrations], speed_rpm
    )
    return dataclasses.replace(cfg, wall_heat_scale=scale), WALL_HEAT_SOURCE_MOTORED


def mean_cycle_heat_release(
    crank: FloatArray,
    mean_pressure_bar: FloatArray,
    campaign: Campaign,
    measurement: Measurement,
    exhaust: ExhaustInputs,
    cfg: HeatReleaseConfig,
    calibrations: Sequence[WallHeatCalibration] = (),
) -> tuple[pl.DataFrame, float]:
    """The ``heat_release`` table of a measurement's averaged cycle, and its peak net heat
    release rate between IVC and EVO [J/deg]. The table: the apparent net heat
    release rate and cumulative (Eq. 17), the gross values and wall heat of the configured
    wall-heat model, gamma and the mean gas temperature, and the fuel burn's rate, cumulative
    and burned fraction (the charge's properties; T_ivc from the trapped charge, unchecked: the
    refusal is ``combustion_metrics``'); the wall heat scaled by :func:`calibrated_config`)."""
    cfg, _ = calibrated_config(cfg, measurement.speed_rpm, calibrations)
    p_pa = mean_pressure_bar * PA_PER_BAR
    charge, _ = analysis_charge(campaign, measurement, exhaust)
    trapped = analysis_trapped_charge(
        campaign, measurement, exhaust, crank, p_pa, charge, cfg, check=False
    )
    kw = {
        "speed_rpm": measurement.speed_rpm,
        "intake_temperature_k": measurement.intake_air_temperature_c + ZERO_CELSIUS_K,
        "config": dataclasses.replace(cfg, ivc_temperature_k=trapped.t_ivc_k),
    }
    hr = heat_release(crank, p_pa, campaign.geometry, **kw)  # type: ignore[arg-type]
    fb = fuel_burn_heat_release(crank, p_pa, campaign.geometry, charge=charge, **kw)  # type: ignore[arg-type]
    frame = pl.DataFrame(
        {
            "crank_deg": hr.crank_deg,
            "pressure_bar": mean_pressure_bar,
            "hrr_j_per_deg": hr.net_hrr_j_per_deg,
            "cumulative_hr_j": hr.cumulative_net_hr_j,
            "gross_hrr_j_per_deg": hr.gross_hrr_j_per_deg,
            "cumulative_gross_hr_j": hr.cumulative_gross_hr_j,
            "wall_heat_j_per_deg": hr.wall_heat_j_per_deg,
            "gamma": np.broadcast_to(hr.gamma, hr.crank_deg.shape),
            "temperature_k": hr.temperature_k,
            "fuel_burn_hrr_j_per_deg": fb.hrr_j_per_deg,
            "cumulative_fuel_burn_j": fb.cumulative_j,
            "burned_fraction": fb.burned_fraction,
        }
    )
    return frame, float(np.max(hr.peak_net_hrr_j_per_deg))


@dataclasses.dataclass(frozen=True)
class MeasurementCombustion:
    """One measurement's combustion analysis: its ``combustion_metrics`` row (without the
    identity columns), its ``combustion_metrics_per_cycle`` table (idem) and what went without
    an error but should be said (for the run's log)."""

    row: dict[str, object]
    per_cycle: pl.DataFrame
    warnings: list[str]


def analyse_measurement(
    crank: FloatArray,
    p_pa: FloatArray,
    mean_pressure_bar: FloatArray,
    campaign: Campaign,
    measurement: Measurement,
    exhaust: ExhaustInputs,
    cfg: HeatReleaseConfig,
    spec: UncertaintySpec,
    *,
    injection: FloatArray | None = None,
    calibrations: Sequence[WallHeatCalibration] = (),
) -> MeasurementCombustion:
    """The ``combustion_metrics`` of one measurement from its valid cycles ``p_pa`` (cycles x
    ``crank``, Pa), its averaged cycle ``mean_pressure_bar`` and the exhaust stage's results:

    - the charge and trapped charge (:func:`analysis_charge`, :func:`analysis_trapped_charge`,
      refused with ``implausible-ivc-temperature``), T_ivc into the analysis's settings;
    - the wall heat scale of the campaign's motored recordings ``calibrations`` at this speed
      (:func:`calibrated_config`; the configured scale, and a warning, without them);
    - every cycle and the mean cycle (:func:`pipelines.combustion.metrics.analyse_cycles`);
      BMEP and FMEP (motored: NaN burn angles and FMEP);
    - the TDC, gain and pegging re-runs on the mean cycle (docs/method.md §11; without them,
      when they fail, a warning and no u columns);
    - the plausibility gates (``implausible-heat-release``, the FMEP range, the apparent
      combustion efficiency, the fuel burn against the fuel fed; the volumetric efficiency with
      the trapped charge), refusals raised before any row exists;
    - the energy closure against the scales' fuel energy (fired, with exhaust data);
    - injection, noise, cycle statistics and sensor diagnostics
      (:func:`pipelines.combustion.indicating.indicating_metrics`)."""
    warnings: list[str] = []
    cfg, wall_source = calibrated_config(cfg, measurement.speed_rpm, calibrations)
    if cfg.wall_heat_calibration == "motored" and wall_source == WALL_HEAT_SOURCE_CONFIGURED:
        warnings.append(
            "no motored recording to calibrate the wall heat on: the configured "
            f"wall_heat_scale {cfg.wall_heat_scale:g} stands"
        )
    intake_k = measurement.intake_air_temperature_c + ZERO_CELSIUS_K
    charge, lambda_source = analysis_charge(campaign, measurement, exhaust)
    trapped = analysis_trapped_charge(campaign, measurement, exhaust, crank, p_pa, charge, cfg)
    cfg_m = dataclasses.replace(cfg, ivc_temperature_k=trapped.t_ivc_k)
    analysis = analyse_cycles(
        crank,
        p_pa,
        campaign.geometry,
        speed_rpm=measurement.speed_rpm,
        intake_temperature_k=intake_k,
        config=cfg_m,
        charge=charge,
    )
    per_cycle = analysis.per_cycle
    total_vd = campaign.geometry.displacement_m3 * campaign.cylinders
    row: dict[str, Any] = {
        **analysis.summary_row(),
        "speed_rpm": measurement.speed_rpm,
        "torque_nm": measurement.torque_nm,
    }
    row["bmep_bar"] = float(bmep_bar(measurement.torque_nm, total_vd))
    try:  # TDC, gain and pegging re-run on the mean cycle (docs/method.md §11)
        row.update(
            mean_cycle_uncertainty_columns(
                crank,
                p_pa,
                campaign.geometry,
                speed_rpm=measurement.speed_rpm,
                intake_temperature_k=intake_k,
                config=cfg_m,
                per_cycle={c: analysis.per_cycle[c].to_numpy() for c in analysis.per_cycle.columns},
                u_tdc_deg=tdc_standard_uncertainty_deg(
                    spec.tdc_deg,
                    tdc_measured=campaign.index_to_tdc_deg is not None
                    or campaign.measured_tdc is not None,
                    probe_deg=campaign.measured_tdc.uncertainty_deg
                    if campaign.measured_tdc is not None
                    else None,
                ),
                u_gain_rel=spec.pressure_gain_pct / 100.0,
                u_pegging_pa=spec.pegging_bar * PA_PER_BAR,
            )
        )
    except (ValueError, ArithmeticError) as exc:  # no u columns, the metrics stand
        warnings.append(f"no combustion uncertainty ({exc})")
    row["fmep_bar"] = float(fmep_bar(row["imep_net_bar"], measurement.torque_nm, total_vd))
    row["wall_heat_scale"] = cfg.wall_heat_scale
    row["wall_heat_scale_source"] = wall_source
    row.update(_own_wall_heat_fit(crank, mean_pressure_bar, campaign, measurement, exhaust, cfg))
    row["lambda_analysis"] = charge.air_ratio
    row["lambda_analysis_source"] = lambda_source
    row.update(_trapped_columns(trapped, charge))
    row["combustion_noise_attenuation"] = campaign.structure_attenuation_source
    if measurement.mode == "motored":
        # nothing burns: no burn angles, and FMEP = IMEP - BMEP is not a friction figure
        for col in BURN_ANGLE_COLUMNS:
            row[col] = float("nan")
        row["fmep_bar"] = float("nan")
        row["n_combustion_events"] = 0.0
        per_cycle = per_cycle.with_columns(
            [pl.lit(float("nan")).alias(c) for c in BURN_ANGLE_COLUMNS]
            + [pl.lit(0.0).alias("n_combustion_events")]
        )
    # plausibility gates (refusals, before any row is written; the asset checks stay)
    check_heat_release_j(
        measurement.pressure_file,
        mode=measurement.mode,
        heat_released_j=float(row["total_hr_net_j"]),
        compression_work_j=float(
            compression_work_j(campaign.geometry, crank, mean_pressure_bar * PA_PER_BAR)
        ),
    )
    if measurement.mode == "fired":
        check_fmep_bar(
            measurement.pressure_file,
            row["imep_net_bar"],
            row["bmep_bar"],
            speed_rpm=measurement.speed_rpm,
            stroke_m=campaign.geometry.stroke_m,
            pmax_bar=float(row["pmax_bar"]),
        )
    row.update(dict.fromkeys(ENERGY_COLUMNS, float("nan")))
    row["exhaust_h2_basis"] = ""
    fuel_name = measurement.fuel if measurement.mode == "fired" else None
    if exhaust.diesel_g_per_s is not None and fuel_name is not None:
        fuel = campaign.fuels[fuel_name]
        closure = fuel_energy_closure(
            row["total_hr_net_j"],
            exhaust.diesel_g_per_s,
            measurement.speed_rpm,
            campaign.cylinders,
            gas=fuel.gas_fuel,
            gas_g_per_s=exhaust.gas_g_per_s,
        )
        # the net heat's share: the gate's figure (apparent_combustion_efficiency_pct before
        # it became the fuel burn's)
        row["net_heat_fraction_pct"] = closure["apparent_combustion_efficiency_pct"]
        energy = closure["fuel_energy_per_cycle_j"]
        row["fuel_energy_per_cycle_j"] = energy
        check_apparent_combustion_efficiency_pct(
            measurement.pressure_file,
            row["net_heat_fraction_pct"],
            heat_released_j=float(row["total_hr_net_j"]),
            fuel_energy_j=energy,
        )
        check_fuel_burn_balance(
            measurement.pressure_file,
            float(row["total_hr_j"]) / energy if energy > 0 else float("nan"),
            fuel_burn_j=float(row["total_hr_j"]),
            fuel_energy_j=energy,
        )
        row.update(_energy_balance(crank, p_pa, campaign, measurement, exhaust, cfg_m, charge, row))
    extra = _indicating(crank, p_pa, injection, analysis, campaign, measurement, cfg_m)
    row.update(extra.summary)
    per_cycle = per_cycle.with_columns(pl.Series(k, v) for k, v in extra.per_cycle.items())
    return MeasurementCombustion(row=row, per_cycle=per_cycle, warnings=warnings)


def _own_wall_heat_fit(
    crank: FloatArray,
    mean_pressure_bar: FloatArray,
    campaign: Campaign,
    measurement: Measurement,
    exhaust: ExhaustInputs,
    cfg: HeatReleaseConfig,
) -> dict[str, float]:
    """A motored row's own wall heat fit (:func:`motored_wall_heat_calibration`):
    ``motored_wall_heat_scale`` and ``motored_wall_temperature_k``; NaN on fired rows, with the
    calibration off and where the fit is refused."""
    out = {"motored_wall_heat_scale": float("nan"), "motored_wall_temperature_k": float("nan")}
    if measurement.mode != "motored" or cfg.wall_heat_calibration == "none":
        return out
    try:
        cal = motored_wall_heat_calibration(
            crank, mean_pressure_bar, campaign, measurement, exhaust, cfg
        )
    except ValueError:
        return out
    return {
        "motored_wall_heat_scale": cal.scale,
        "motored_wall_temperature_k": cal.wall_temperature_k,
    }


ENERGY_COLUMNS: tuple[str, ...] = (
    "fuel_energy_per_cycle_j",
    "apparent_combustion_efficiency_pct",
    "net_heat_fraction_pct",
    "combustion_efficiency_exhaust_pct",
    "closed_work_j",
    *ENERGY_BALANCE_COLUMNS,
)
"""The energy columns of a ``combustion_metrics`` row (NaN on motored rows and without the
scales; ``exhaust_h2_basis`` beside them)."""


def _energy_balance(
    crank: FloatArray,
    p_pa: FloatArray,
    campaign: Campaign,
    measurement: Measurement,
    exhaust: ExhaustInputs,
    cfg: HeatReleaseConfig,
    charge: ChargeProperties,
    row: Mapping[str, Any],
) -> dict[str, float | str]:
    """The energy columns of a fired measurement with the scales' fuel energy
    (:mod:`pipelines.measurement.energy_balance`): the apparent combustion efficiency of the
    fuel burn, the exhaust's (Heywood Eq. 4.69) and the energy balance per cylinder and cycle,
    the wall heat and the closed part's work those of the fuel burn of the mean cycle."""
    energy = float(row["fuel_energy_per_cycle_j"])
    fuel = campaign.fuels[measurement.fuel]  # type: ignore[index]
    diesel_g = float(exhaust.diesel_g_per_s or 0.0)
    gas_g = float(exhaust.gas_g_per_s or 0.0) if fuel.gas_fuel is not None else 0.0
    blend = blend_properties(diesel_g, gas_g, DIESEL, fuel.gas_fuel)
    fuel_power_w = energy * campaign.cylinders * measurement.speed_rpm / 120.0
    out: dict[str, float | str] = dict(
        exhaust_combustion_efficiency(
            {
                "co_g_per_h": exhaust.co_g_per_h,
                "hc_g_per_h": exhaust.hc_g_per_h,
                "co_ppm": exhaust.co_ppm,
                "co2_pct": exhaust.co2_pct,
            },
            fuel_power_w=fuel_power_w,
            blend=blend,
        )
    )
    for k in ("unburned_co_w", "unburned_hc_w", "unburned_h2_w"):
        out.pop(k)
    out["apparent_combustion_efficiency_pct"] = 100.0 * float(row["total_hr_j"]) / energy
    mean = p_pa.mean(axis=0)
    fb = fuel_burn_heat_release(
        crank, mean, campaign.geometry, speed_rpm=measurement.speed_rpm, charge=charge,
        intake_temperature_k=measurement.intake_air_temperature_c + ZERO_CELSIUS_K, config=cfg,
    )  # fmt: skip
    h = float(crank[1] - crank[0])
    i0, i1 = window_indices(crank, cfg.ivc_deg, cfg.evo_deg)
    w = slice(i0, i1 + 1)
    wall = fb.wall_heat_j_per_deg[w]
    wall_j = h * float(np.sum(wall) - 0.5 * (wall[0] + wall[-1]))
    pdv = mean[w] * cylinder_volume_derivative_m3_per_deg(campaign.geometry, crank[w])
    closed_work = h * float(np.sum(pdv) - 0.5 * (pdv[0] + pdv[-1]))
    out["closed_work_j"] = closed_work
    out.update(
        energy_balance_j(
            fuel_energy_j=energy,
            fuel_burn_heat_j=float(row["total_hr_j"]),
            closed_work_j=closed_work,
            brake_work_j=float(row["bmep_bar"]) * PA_PER_BAR * campaign.geometry.displacement_m3,
            wall_heat_j=wall_j,
            combustion_efficiency_exhaust_pct=float(out["combustion_efficiency_exhaust_pct"]),
        )
    )
    return out


def _indicating(
    crank: FloatArray,
    p_pa: FloatArray,
    injection: FloatArray | None,
    analysis: CombustionAnalysis,
    campaign: Campaign,
    measurement: Measurement,
    cfg: HeatReleaseConfig,
) -> IndicatingMetrics:
    """Injection, noise, cycle statistics and sensor diagnostics of the valid cycles
    (:func:`pipelines.combustion.indicating.indicating_metrics`)."""
    return indicating_metrics(
        crank,
        p_pa,
        {k: analysis.per_cycle[k].to_numpy() for k in analysis.per_cycle.columns},
        analysis.mean_cycle,
        campaign.geometry,
        speed_rpm=measurement.speed_rpm,
        # the peak gas temperature (ringing) from the analysis's T_ivc
        ivc_temperature_k=cfg.ivc_temperature_k
        if cfg.ivc_temperature_k is not None
        else measurement.intake_air_temperature_c + ZERO_CELSIUS_K,
        fired=measurement.mode == "fired",
        injection_signal=injection,
        injection_config=InjectionConfig(
            threshold_fraction=campaign.injection_threshold_fraction,
            min_swing=MIN_SWING[campaign.injection_signal],
        ),
        ivc_deg=cfg.ivc_deg,
        evo_deg=cfg.evo_deg,
        structure_attenuation=campaign.structure_attenuation,
    )
