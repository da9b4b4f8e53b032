"""Every cylinder: pressure cycles of each indicated cylinder of a time-domain capture,
the encoder decoded once (docs/method.md §5 as :mod:`pipelines.bench.crank_angle`, per cylinder).

Cylinder ``k``'s firing TDC lies ``tdc_offset_deg(k)`` after the indicated cylinder's
(:mod:`pipelines.bench.cylinder_layout`), so its index-to-TDC angle is the indicated cylinder's
plus that offset; the compression revolution is told from the exchange revolution by its own
pressure, as for the indicated cylinder. Each cylinder's cycles are then pegged, flagged and
averaged exactly as the indicated cylinder's (:func:`pipelines.bench.crank_angle._finish`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.contract import Campaign, Measurement
from pipelines.bench.crank_angle import PressureCycles, _finish
from pipelines.bench.cycles import (
    _check_rate,
    _complete_cycle_starts,
    _firing_parity,
    _flag_cycles,
    resample_cycles,
)
from pipelines.bench.encoder import decode_encoder
from pipelines.bench.readers import FloatArray, TimeDomainCapture
from pipelines.combustion.heat_release import HeatReleaseConfig
from pipelines.combustion.metrics import analyse_cycles
from pipelines.core.gas_properties import ChargeProperties
from pipelines.core.units import PA_PER_BAR, ZERO_CELSIUS_K


def cylinder_pressures_bar(
    capture: TimeDomainCapture, indicated_cylinder: int
) -> dict[int, FloatArray]:
    """Cylinder -> its unpegged pressure channel [bar]: the indicated cylinder's ``pressure`` and
    every ``pressure_<k>`` of the capture, in cylinder order."""
    found = {indicated_cylinder: capture.pressure_bar, **capture.cylinder_pressure_bar}
    return dict(sorted(found.items()))


def cylinder_pressure_cycles(
    capture: TimeDomainCapture,
    measurement: Measurement,
    campaign: Campaign,
    *,
    index_to_tdc_deg: float,
    config: CrankAngleConfig | None = None,
) -> dict[int, PressureCycles]:
    """Cylinder -> its pegged 720 degree cycles on the uniform grid (0 = that cylinder's firing
    TDC). ``index_to_tdc_deg`` is the indicated cylinder's (campaign TDC reference); cylinder
    ``k`` uses it plus ``tdc_offset_deg(k)``. Without a layout only the indicated cylinder."""
    cfg = config or CrankAngleConfig()
    source = str(capture.source)
    decode = decode_encoder(
        capture.encoder_a, capture.encoder_z, campaign.pulses_per_rev, source=source, config=cfg
    )
    rate = dict(_check_rate(source, decode, capture.sample_interval_s, cfg))
    layout = campaign.cylinder_layout
    offsets = layout.tdc_offset_deg if layout is not None else {campaign.indicated_cylinder: 0.0}
    out: dict[int, PressureCycles] = {}
    for k, pressure in cylinder_pressures_bar(capture, campaign.indicated_cylinder).items():
        cyl_capture = replace(capture, pressure_bar=pressure, cylinder_pressure_bar={})
        tdc = (float(index_to_tdc_deg) + offsets[k]) % 360.0
        parity = _firing_parity(cyl_capture.pressure_bar, decode, tdc, cfg.firing_window_deg)
        starts = _complete_cycle_starts(decode, tdc, parity)
        raw = resample_cycles(cyl_capture.pressure_bar, decode, starts, cfg.grid_deg + 360.0)
        valid, reasons = _flag_cycles(starts, decode)
        diag: dict[str, float | int | str] = {
            **rate,
            "cylinder": k,
            "cylinder_tdc_offset_deg": offsets[k],
            "firing_parity": parity,
        }
        out[k] = _finish(
            f"{source} (cylinder {k})", cfg.grid_deg, raw, valid, reasons, measurement, campaign,
            cfg, tdc, diag,
        )  # fmt: skip
    return out


CYLINDER_METRIC_COLUMNS: tuple[str, ...] = (
    "imep_net_bar",
    "imep_gross_bar",
    "pmax_bar",
    "pmax_deg",
    "ca50_deg",
    "cov_imep_pct",
    "imep_net_std_bar",
)
"""Metrics of :func:`pipelines.combustion.analyse_cycles` kept per cylinder (mean cycle; COV and
std over the valid cycles)."""


def cylinder_metric_rows(
    cycles: dict[int, PressureCycles],
    measurement: Measurement,
    campaign: Campaign,
    *,
    config: HeatReleaseConfig | None = None,
    charge: ChargeProperties | None = None,
    ivc_temperature_k: Mapping[int, float] | None = None,
) -> list[dict[str, float | int | bool]]:
    """One row per cylinder: its number, whether it is the indicated one, its TDC offset from the
    indicated cylinder and its index-to-TDC angle, the valid cycles and
    :data:`CYLINDER_METRIC_COLUMNS` of the same analysis as ``combustion_metrics``: the
    measurement's ``charge`` (lambda, blend, burned gas; the default charge without it) and each
    cylinder's IVC temperature ``ivc_temperature_k[k]`` (from the air flow, as
    :func:`pipelines.combustion.trapped_mass.measurement_trapped_charge` gives it; without an
    entry the configured one or the intake air temperature)."""
    layout = campaign.cylinder_layout
    base = config if config is not None else HeatReleaseConfig()
    rows: list[dict[str, float | int | bool]] = []
    for k, cyc in cycles.items():
        valid = cyc.cycles_bar[cyc.valid]
        t_ivc = (ivc_temperature_k or {}).get(k)
        analysis = analyse_cycles(
            cyc.crank_deg,
            valid * PA_PER_BAR,
            campaign.geometry,
            speed_rpm=measurement.speed_rpm,
            intake_temperature_k=measurement.intake_air_temperature_c + ZERO_CELSIUS_K,
            config=base if t_ivc is None else replace(base, ivc_temperature_k=t_ivc),
            charge=charge,
        )
        summary = analysis.summary_row()
        rows.append(
            {
                "cylinder": int(k),
                "indicated": k == campaign.indicated_cylinder,
                "cylinder_tdc_offset_deg": layout.tdc_offset_deg[k] if layout is not None else 0.0,
                "index_to_tdc_deg": cyc.tdc_offset_deg,
                "n_cycles": cyc.n_cycles,
                **{c: float(summary[c]) for c in CYLINDER_METRIC_COLUMNS},
            }
        )
    return rows
