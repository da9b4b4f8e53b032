"""Every cylinder: ``cylinder_metrics``, one row per measurement x indicated cylinder (IMEP, pmax,
CA50, COV of IMEP), from :mod:`pipelines.measurement.cylinders`. The indicated cylinder's ``pressure``
and, when ``campaign.toml`` gives ``[engine] firing_order``, each ``pressure_<k>`` channel of the
time-domain capture (as ``raw_captures`` read it in the same run, else read again from the landing
folder: ``raw_captures`` keeps the indicated cylinder only); a measurement without extra channels,
or a crank-angle capture, gives one row, its indicated cylinder's. The view ``cylinder_balance``
(sql/) compares the cylinders."""

import dagster as dg
import polars as pl

from assets.defs.bench import CaptureConfig, campaign_tdc_memo
from assets.defs.combustion import HeatReleaseSettings, exhaust_of, wall_heat_calibrations_memo
from assets.per_measurement import (
    Step,
    Work,
    measurement_of,
    per_measurement_asset,
    with_identity,
)
from assets.storage.files import read_partition, write_partition
from pipelines.bench.crank_angle import pressure_cycles_from_ca_capture
from pipelines.bench.readers import TimeDomainCapture, read_pressure_capture
from pipelines.core.units import PA_PER_BAR
from pipelines.measurement.analysis import (
    analysis_charge,
    analysis_trapped_charge,
    calibrated_config,
)
from pipelines.measurement.cylinders import cylinder_metric_rows, cylinder_pressure_cycles


@per_measurement_asset(
    name="cylinder_metrics",
    config=CaptureConfig,
    specs=[
        dg.AssetSpec(
            "cylinder_metrics",
            deps=["pressure_cycles", "emissions", "substitution_ratio"],
            kinds={"numpy", "parquet"},
            description="One row per measurement and indicated cylinder: the cylinder, its TDC offset "
            "from the indicated cylinder (firing order / [cylinders] of campaign.toml), its index-to-TDC "
            "angle (mod 360, as pressure_cycles.tdc_offset_deg; the revolution from its own pressure), "
            "IMEP net and "
            "gross, pmax and its angle, CA50, COV and std of IMEP over its valid cycles (the default "
            "heat-release settings, the measurement's charge and each cylinder's IVC temperature as "
            "combustion_metrics takes them). Without pressure_<k> channels, the indicated cylinder's row only.",
        )
    ],
)
def cylinder_metrics(step: Step, config: CaptureConfig) -> Work:
    settings = step.settings
    cfg = config.crank_angle(settings)
    tdc_of = campaign_tdc_memo(settings)
    hr_default = HeatReleaseSettings().heat_release_config()
    calibrations_of = wall_heat_calibrations_memo(settings, hr_default, step.context.log.warning)

    def work(key: str) -> dict[str, float] | None:
        if read_partition(settings.warehouse, "pressure_cycles", key) is None:
            return None
        campaign, measurement = measurement_of(settings, key)
        capture = read_pressure_capture(
            measurement, campaign, max_bytes=int(config.max_capture_mb * 1024**2)
        )
        if isinstance(capture, TimeDomainCapture):
            tdc = tdc_of(campaign, "time")
            cycles = cylinder_pressure_cycles(
                capture, measurement, campaign, index_to_tdc_deg=tdc.deg, config=cfg
            )
        else:
            tdc = tdc_of(campaign, "crank")
            cycles = {
                campaign.indicated_cylinder: pressure_cycles_from_ca_capture(
                    capture, measurement, campaign, tdc_shift_deg=tdc.deg, config=cfg
                )
            }
        # the charge and each cylinder's T_ivc as combustion_metrics takes them; an implausible
        # air-flow T_ivc sets the measurement aside here too (implausible-ivc-temperature), so no
        # cylinder row is analysed with it
        exhaust = exhaust_of(settings, key)
        charge, _ = analysis_charge(campaign, measurement, exhaust)
        # the wall heat scaled as combustion_metrics scales it (the campaign's motored recordings)
        hr, _ = calibrated_config(hr_default, measurement.speed_rpm, calibrations_of(campaign))
        t_ivc = {
            k: analysis_trapped_charge(
                campaign, measurement, exhaust, cyc.crank_deg,
                cyc.cycles_bar[cyc.valid] * PA_PER_BAR, charge, hr,
            ).t_ivc_k
            for k, cyc in cycles.items()
        }  # fmt: skip
        rows = cylinder_metric_rows(
            cycles, measurement, campaign, config=hr, charge=charge, ivc_temperature_k=t_ivc
        )
        frame = pl.DataFrame(rows).with_columns(tdc_source=pl.lit(tdc.source, dtype=pl.Utf8))
        write_partition(
            settings.warehouse, "cylinder_metrics", key, with_identity(frame, measurement)
        )
        return {"cylinders": frame.height}

    return work
