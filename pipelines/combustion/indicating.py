"""What an indicating system reports beside heat release, per cycle and per measurement, gathered
from :mod:`pipelines.combustion.injection`, :mod:`pipelines.combustion.noise`,
:mod:`pipelines.combustion.cycle_statistics` and :mod:`pipelines.combustion.diagnostics` (their
docstrings hold the definitions and sources; docs/method.md §6).

Per cycle (columns beside those of :func:`pipelines.combustion.metrics.analyse_cycles`):
injection timing and ignition delays (SOC - SOI, SOC the metrics' ``soc_deg`` of the same cycle,
the first pulse against the first event; the main pulse against ``soc_main_deg``),
the pressure-rise rate in bar/ms, the combustion-noise level, the ringing intensity, the
polytropic exponents and their flag, the misfire / partial-burn classes. Per measurement: the
same of the mean cycle (injection timing of the mean injection trace, ignition delay against the
mean cycle's SOC, bar/ms of its dp/dphi max, polytropic exponents of the mean cycle), the
combustion noise as the energy mean over the cycles, the ringing intensity as the mean over the
cycles, the standard deviations and COVs over the cycles and the counts of flagged cycles.
Without an injection channel the injection columns are NaN (every measurement has the columns).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pipelines.combustion import cycle_statistics, diagnostics, injection, noise
from pipelines.core.geometry import CylinderGeometry
from pipelines.core.structure_attenuation import DEFAULT_STRUCTURE_ATTENUATION, AttenuationTable

FloatArray = npt.NDArray[np.float64]

PER_CYCLE_COLUMNS: tuple[str, ...] = (
    *injection.INJECTION_COLUMNS,
    "ignition_delay_deg",
    "ignition_delay_ms",
    "ignition_delay_main_deg",
    "dpdt_max_bar_per_ms",
    "combustion_noise_db",
    "combustion_noise_rel_db",
    "ringing_intensity_mw_per_m2",
    "peak_temperature_k",
    "n_compression",
    "n_expansion",
    "polytropic_out_of_band",
    "imep_gross_ratio_to_median",
    "misfire",
    "partial_burn",
)
"""The columns :func:`indicating_metrics` adds to ``combustion_metrics_per_cycle``."""


@dataclass(frozen=True)
class IndicatingMetrics:
    per_cycle: dict[str, npt.NDArray]
    summary: dict[str, float]


def _nan_injection(n: int) -> dict[str, FloatArray]:
    return {k: np.full(n, np.nan) for k in injection.INJECTION_COLUMNS}


def indicating_metrics(
    crank_deg: npt.ArrayLike,
    pressure_pa: npt.ArrayLike,
    per_cycle: dict[str, npt.ArrayLike],
    mean_cycle: dict[str, float],
    geometry: CylinderGeometry,
    *,
    speed_rpm: float,
    ivc_temperature_k: float,
    fired: bool,
    injection_signal: npt.ArrayLike | None = None,
    injection_config: injection.InjectionConfig | None = None,
    ivc_deg: float = -140.0,
    evo_deg: float = 130.0,
    structure_attenuation: AttenuationTable | None = DEFAULT_STRUCTURE_ATTENUATION,
) -> IndicatingMetrics:
    """Per-cycle columns (:data:`PER_CYCLE_COLUMNS`) and the per-measurement summary.

    ``pressure_pa``: (cycles, n) the valid cycles, unfiltered; ``per_cycle`` / ``mean_cycle``:
    the metrics of :func:`pipelines.combustion.metrics.analyse_cycles` for them (``soc_deg``,
    ``soc_main_deg``,
    ``dpdphi_max_bar_per_deg``, ``pmax_bar``, ``ca50_deg``, ``imep_net_bar``,
    ``imep_gross_bar``); ``injection_signal``: (cycles, n) on the same grid, or None;
    ``structure_attenuation``: the noise meter's table (None: the A-weighted level alone);
    ``ivc_temperature_k``: the analysis's T_ivc (the trapped charge's), the base of the peak gas
    temperature of the ringing intensity.
    """
    phi = np.asarray(crank_deg, dtype=np.float64)
    p = np.atleast_2d(np.asarray(pressure_pa, dtype=np.float64))
    n = p.shape[0]
    col = {k: np.asarray(v, dtype=np.float64) for k, v in per_cycle.items()}
    out: dict[str, npt.NDArray] = {}
    summary: dict[str, float] = {}

    if injection_signal is not None:
        sig = np.atleast_2d(np.asarray(injection_signal, dtype=np.float64))
        inj = injection.injection_timing(phi, sig, speed_rpm=speed_rpm, config=injection_config)
        inj_mean = injection.injection_timing(
            phi, sig.mean(axis=0), speed_rpm=speed_rpm, config=injection_config
        )
    else:
        inj, inj_mean = (
            _nan_injection(n),
            {k: np.array(np.nan) for k in injection.INJECTION_COLUMNS},
        )
    out.update(inj)
    out.update(
        injection.ignition_delay(
            inj["soi_deg"], col["soc_deg"], speed_rpm=speed_rpm,
            soi_main_deg=inj["soi_main_deg"], soc_main_deg=col["soc_main_deg"],
        )
    )  # fmt: skip
    summary.update({k: float(v) for k, v in inj_mean.items()})
    summary.update(
        {
            k: float(v)
            for k, v in injection.ignition_delay(
                inj_mean["soi_deg"], mean_cycle["soc_deg"], speed_rpm=speed_rpm,
                soi_main_deg=inj_mean["soi_main_deg"], soc_main_deg=mean_cycle["soc_main_deg"],
            ).items()
        }
    )  # fmt: skip
    delays = out["ignition_delay_deg"][np.isfinite(out["ignition_delay_deg"])]
    summary["ignition_delay_std_deg"] = (
        float(np.std(delays, ddof=1)) if delays.size > 1 else float("nan")
    )

    out["dpdt_max_bar_per_ms"] = noise.pressure_rise_rate_bar_per_ms(
        col["dpdphi_max_bar_per_deg"], speed_rpm
    )
    out["combustion_noise_db"] = noise.combustion_noise_db(
        phi, p, speed_rpm, attenuation=structure_attenuation
    )
    out["peak_temperature_k"] = noise.peak_temperature_k(
        phi, p, geometry, ivc_temperature_k=ivc_temperature_k, ivc_deg=ivc_deg, evo_deg=evo_deg
    )
    out["ringing_intensity_mw_per_m2"] = noise.ringing_intensity_mw_per_m2(
        out["dpdt_max_bar_per_ms"], col["pmax_bar"], out["peak_temperature_k"]
    )
    summary["dpdt_max_bar_per_ms"] = float(
        noise.pressure_rise_rate_bar_per_ms(mean_cycle["dpdphi_max_bar_per_deg"], speed_rpm)
    )
    summary["combustion_noise_db"] = noise.energy_mean_db(out["combustion_noise_db"])
    # the same level under the name that says what it is: relative (docs/method.md §6, "Noise")
    out["combustion_noise_rel_db"] = out["combustion_noise_db"]
    summary["combustion_noise_rel_db"] = summary["combustion_noise_db"]
    summary["ringing_intensity_mw_per_m2"] = float(np.mean(out["ringing_intensity_mw_per_m2"]))

    diag = diagnostics.polytropic_diagnostics(phi, p, geometry)
    out.update(diag)
    diag_mean = diagnostics.polytropic_diagnostics(phi, p.mean(axis=0), geometry)
    summary["n_compression"] = float(diag_mean["n_compression"])
    summary["n_expansion"] = float(diag_mean["n_expansion"])
    summary["n_cycles_polytropic_out_of_band"] = float(
        np.count_nonzero(diag["polytropic_out_of_band"])
    )

    classes = cycle_statistics.burn_classes(col["imep_gross_bar"], fired=fired)
    out.update(classes)
    summary["n_misfires"] = float(np.count_nonzero(classes["misfire"]))
    summary["n_partial_burns"] = float(np.count_nonzero(classes["partial_burn"]))
    var = cycle_statistics.variability(col)
    for k in ("pmax_std_bar", "cov_pmax_pct", "ca50_std_deg", "lnv_imep_pct"):
        summary[k] = var[k]
    return IndicatingMetrics(per_cycle={k: out[k] for k in PER_CYCLE_COLUMNS}, summary=summary)
