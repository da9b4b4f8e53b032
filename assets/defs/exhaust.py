"""Emissions and fuel flows per fired measurement (docs/method.md §7): ``emissions`` (steady-window
analyzer means, three lambdas, brake-specific g/kWh, carbon balance) and ``substitution_ratio``
(scale-slope fuel flows, Eq. 19 SR against nominal, BSFC, brake efficiency)."""

import dagster as dg
import polars as pl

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
)
from assets.storage.files import partition_path, write_partition
from pipelines.bench.readers import read_emissions_log, read_fuel_scales_log
from pipelines.core.accuracy import SR_TOLERANCE_PCT
from pipelines.core.errors import BenchDataError
from pipelines.exhaust.emissions import (
    CARBON_BALANCE_TOLERANCE,
    LAMBDA_BAND_PCT,
    check_carbon_balance,
    check_lambda_agreement,
    fired_measurement_rows,
)
from pipelines.exhaust.fuel_flow import check_sr_within_tolerance
from pipelines.exhaust.uncertainty import measurement_uncertainty_rows


class EmissionsSettings(dg.Config):
    settle_s: float = 0.0
    """Seconds at the start of each log left out of the steady window."""
    strict_scales: bool = False
    """Refuse a measurement whose scale log is not steady (refill jump, drift) instead of flagging."""


@check(
    "substitution_ratio",
    f"Measured SR within {SR_TOLERANCE_PCT} %-points of nominal.",
    limit=f"|SR - nominal| <= {SR_TOLERANCE_PCT} %-points (fired)",
)
def sr_within_tolerance(run: CheckRun) -> dg.AssetCheckResult:
    rows, skipped = run.rows_of_mode("substitution_ratio", "fired", select=False)
    if rows.height == 0:
        return run.nothing("no fired measurement in this run", skipped, fired=0)
    table = check_sr_within_tolerance(rows)
    return dg.AssetCheckResult(
        passed=bool(table["passed"].all()),
        metadata={
            "fired": rows.height,
            "max_abs_error_pct": float(table["sr_error_pct"].abs().max()),
            "outside": dg.MetadataValue.json(
                table.filter(~pl.col("passed"))["measurement"].to_list()
            ),
            **run.record(
                row_results(
                    rows.with_columns(sr_error_pct=table["sr_error_pct"]),
                    table["passed"],
                    ["sr_pct", "sr_nominal_pct", "sr_error_pct"],
                ),
                skipped,
            ),
        },
    )


@check(
    "emissions",
    "The three lambdas agree within the stated band, and the carbon balance closes (carbon in "
    "the fuels = carbon in CO2 + CO + HC).",
    limit=f"lambda spread <= {LAMBDA_BAND_PCT} %; |carbon balance - 1| <= "
    f"{CARBON_BALANCE_TOLERANCE} (fired)",
)
def lambdas_and_carbon_balance(run: CheckRun) -> dg.AssetCheckResult:
    rows, skipped = run.rows_of_mode("emissions", "fired", select=False)
    if rows.height == 0:
        return run.nothing("no fired measurement in this run", skipped, fired=0)
    lam = check_lambda_agreement(rows)
    carbon = check_carbon_balance(rows)
    return dg.AssetCheckResult(
        passed=bool(lam["passed"].all() and carbon["passed"].all()),
        metadata={
            "fired": rows.height,
            "max_lambda_spread_pct": float(rows["lambda_spread_pct"].max()),
            "carbon_balance_min": float(rows["carbon_balance_ratio"].min()),
            "carbon_balance_max": float(rows["carbon_balance_ratio"].max()),
            **run.record(
                row_results(
                    rows.with_columns(
                        lambdas_agree=lam["passed"], carbon_balance_closes=carbon["passed"]
                    ),
                    lam["passed"].to_numpy() & carbon["passed"].to_numpy(),
                    [
                        "lambda_spread_pct",
                        "carbon_balance_ratio",
                        "lambdas_agree",
                        "carbon_balance_closes",
                    ],
                ),
                skipped,
            ),
        },
    )


@per_measurement_asset(
    name="measurement_emissions",
    config=EmissionsSettings,
    checks=[sr_within_tolerance, lambdas_and_carbon_balance],
    specs=[
        dg.AssetSpec(
            "emissions",
            deps=["raw_captures"],
            kinds={"polars", "parquet"},
            description="Per fired measurement: NOx, CO, CO2, O2 (and HC) over the steady window "
            "with std; lambda from O2 (Eq. 20 corrected), Brettschneider and air/fuel flows; "
            "brake-specific NOx (as NO2), CO, CO2 in g/kWh (40 CFR 1065.650); carbon balance.",
        ),
        dg.AssetSpec(
            "substitution_ratio",
            deps=["raw_captures"],
            kinds={"polars", "parquet"},
            description="Per fired measurement: diesel and gas mass flows from the scales (least "
            "squares, with standard errors and steadiness), SR by Eq. 19 against nominal, BSFC "
            "and brake thermal efficiency.",
        ),
    ],
)
def measurement_emissions(step: Step, config: EmissionsSettings) -> Work:
    settings, context = step.settings, step.context

    def work(key: str) -> dict[str, float] | None:
        if not partition_path(settings.warehouse, "raw_captures", key).exists():
            return None  # set aside upstream
        campaign, measurement = measurement_of(settings, key)
        if measurement.mode != "fired":
            return {}
        for path, what in (
            (measurement.emissions_file, "emissions.csv"),
            (measurement.fuel_scales_file, "fuel_scales.csv"),
        ):
            if path is None:
                raise BenchDataError(
                    measurement.path / what, "missing-file", f"a fired measurement needs {what}"
                )
        fuel = campaign.fuels[measurement.fuel]
        spec = uncertainty_of(campaign)
        emissions_log = read_emissions_log(
            measurement.emissions_file, channels=campaign.mdf4_channels
        )
        scales_log = read_fuel_scales_log(
            measurement.fuel_scales_file, channels=campaign.mdf4_channels
        )
        em_row, sr_row = fired_measurement_rows(
            emissions_log,
            scales_log,
            speed_rpm=measurement.speed_rpm,
            torque_nm=measurement.torque_nm,
            diesel_energy_share=fuel.diesel_energy_share,
            gas=fuel.gas_fuel,
            keys=identity(measurement),
            emissions_path=measurement.emissions_file,
            scales_path=measurement.fuel_scales_file,
            strict_scales=config.strict_scales,
            settle_s=config.settle_s,
            intake_h2o_mol_per_mol=campaign.intake_h2o_mol_per_mol,
        )
        try:  # GUM budgets (docs/method.md §11)
            em_u, sr_u = measurement_uncertainty_rows(
                emissions_log,
                scales_log,
                sr_row,
                gas=fuel.gas_fuel,
                spec=spec,
                settle_s=config.settle_s,
            )
            em_row, sr_row = {**em_row, **em_u}, {**sr_row, **sr_u}
        except (ValueError, ArithmeticError, BenchDataError) as exc:  # the rows stand without u
            context.log.warning(f"{key}: no uncertainty budget ({exc})")
        write_partition(settings.warehouse, "emissions", key, pl.DataFrame([em_row]))
        write_partition(settings.warehouse, "substitution_ratio", key, pl.DataFrame([sr_row]))
        return {
            "sr_pct": float(sr_row["sr_pct"]),
            "nox_ppm": float(em_row["nox_ppm"]),
            "nox_g_per_kwh": float(em_row["nox_g_per_kwh"]),
        }

    return work
