"""Combustion stage: from pegged pressure cycles to heat release and combustion metrics
(docs/method.md §6).

- :mod:`pipelines.combustion.geometry`: the slider-crank cylinder volume and its derivative;
- :mod:`pipelines.combustion.thermodynamics`: gamma laws, trapped mass, wall heat transfer;
- :mod:`pipelines.combustion.gas_properties`: caloric data of the charge from its composition
  (NASA polynomials, Justi), lambda per measurement (issue 14);
- :mod:`pipelines.combustion.trapped_mass`: trapped mass and IVC temperature (from the logged air
  flow, or an assumed IVC temperature);
- :mod:`pipelines.combustion.heat_release`: apparent net and gross heat release (Eq. 17), filter;
- :mod:`pipelines.combustion.metrics`: IMEP, pmax, burn points and the rest per cycle and for the
  mean cycle (their numba kernels in the private :mod:`pipelines.combustion._kernels`), the brake
  side, the energy closure and the checks;
- :mod:`pipelines.combustion.injection`, :mod:`~pipelines.combustion.noise`,
  :mod:`~pipelines.combustion.cycle_statistics`, :mod:`~pipelines.combustion.diagnostics`: SOI,
  injection duration and ignition delay; pressure-rise rate, noise dB, ringing; variability and
  misfire / partial burn; polytropic sensor diagnostics; gathered by
  :mod:`pipelines.combustion.indicating`.

The public names of these modules are re-exported here (``from pipelines.combustion import
analyse_cycles``); private helpers are imported from the module that defines them.
"""

from __future__ import annotations

from pipelines._exports import lazy_exports

# a name that is also a module of the package is bound eagerly: importing the module would
# otherwise set the package attribute to the module object
from pipelines.combustion.heat_release import heat_release as heat_release

_EXPORTS = {
    "UNCERTAINTY_DIGITS": "uncertainty",
    "significant": "uncertainty",
    "METRICS": "uncertainty",
    "TDC_FROM_LOSS_ANGLE_DEG": "uncertainty",
    "TDC_MEASURED_DEG": "uncertainty",
    "combustion_uncertainty_columns": "uncertainty",
    "mean_cycle_uncertainty_columns": "uncertainty",
    "shift_tdc": "uncertainty",
    "stretch_gain": "uncertainty",
    "tdc_standard_uncertainty_deg": "uncertainty",
    "CylinderGeometry": "geometry",
    "cylinder_volume_derivative_m3_per_deg": "geometry",
    "cylinder_volume_m3": "geometry",
    "ChargeProperties": "gas_properties",
    "charge_properties": "gas_properties",
    "lambda_for_measurement": "gas_properties",
    "measurement_charge": "gas_properties",
    "CYCLE_DEG": "heat_release",
    "FuelBurnResult": "heat_release",
    "fuel_burn_heat_release": "heat_release",
    "HeatReleaseConfig": "heat_release",
    "HeatReleaseResult": "heat_release",
    "apparent_net_hrr_j_per_deg": "heat_release",
    "cumulative_heat_release_j": "heat_release",
    "grid_step_deg": "heat_release",
    "is_full_cycle": "heat_release",
    "lowpass_sos": "heat_release",
    "pressure_derivative_per_deg": "heat_release",
    "wall_heat_rate_j_per_deg": "heat_release",
    "window_indices": "heat_release",
    "wrap_to_grid_deg": "heat_release",
    "zero_phase_filter": "heat_release",
    "BURN_ANGLE_COLUMNS": "metrics",
    "CombustionAnalysis": "metrics",
    "KERNEL_SETTLING_PERIODS": "metrics",
    "METRIC_COLUMNS": "metrics",
    "analyse_cycles": "metrics",
    "apparent_combustion_efficiency": "metrics",
    "bmep_bar": "metrics",
    "burn_points_deg": "metrics",
    "soc_from_rate_threshold_deg": "metrics",
    "check_burn_order": "metrics",
    "check_fmep_plausible": "metrics",
    "check_motored_heat_release": "metrics",
    "cycle_metrics": "metrics",
    "cycle_metrics_reference": "metrics",
    "fmep_bar": "metrics",
    "fuel_energy_closure": "metrics",
    "fuel_energy_per_cycle_j": "metrics",
    "imep_bar": "metrics",
    "imep_from_samples_bar": "metrics",
    "summarise_cycles": "metrics",
    "DEFAULT_GAMMA": "thermodynamics",
    "R_AIR_J_PER_KGK": "thermodynamics",
    "combustion_chamber_area_m2": "thermodynamics",
    "compression_work_j": "thermodynamics",
    "hohenberg_heat_transfer_coefficient_w_per_m2k": "thermodynamics",
    "mean_gas_temperature_k": "thermodynamics",
    "mean_piston_speed_m_per_s": "thermodynamics",
    "ratio_of_specific_heats_brunt": "thermodynamics",
    "trapped_mass_kg": "thermodynamics",
    "woschni_heat_transfer_coefficient_w_per_m2k": "thermodynamics",
    "INJECTION_COLUMNS": "injection",
    "InjectionConfig": "injection",
    "MIN_SWING": "injection",
    "ignition_delay": "injection",
    "injection_timing": "injection",
    "DEFAULT_BAND_HZ": "noise",
    "DEFAULT_STRUCTURE_ATTENUATION": "noise",
    "ATTENUATION_CAMPAIGN": "noise",
    "ATTENUATION_DEFAULT": "noise",
    "ATTENUATION_NONE": "noise",
    "AttenuationTable": "noise",
    "validate_structure_attenuation": "noise",
    "REFERENCE_PRESSURE_PA": "noise",
    "RINGING_BETA_S": "noise",
    "RINGING_GAMMA": "noise",
    "RINGING_GAS_CONSTANT_J_PER_KGK": "noise",
    "a_weighting_db": "noise",
    "combustion_noise_db": "noise",
    "energy_mean_db": "noise",
    "peak_temperature_k": "noise",
    "pressure_rise_rate_bar_per_ms": "noise",
    "pressure_spectrum_levels_db": "noise",
    "ringing_intensity_mw_per_m2": "noise",
    "structure_attenuation_db": "noise",
    "MISFIRE_FRACTION": "cycle_statistics",
    "PARTIAL_BURN_FRACTION": "cycle_statistics",
    "burn_classes": "cycle_statistics",
    "variability": "cycle_statistics",
    "COMPRESSION_BAND": "diagnostics",
    "COMPRESSION_WINDOW_DEG": "diagnostics",
    "EXPANSION_BAND": "diagnostics",
    "EXPANSION_WINDOW_DEG": "diagnostics",
    "polytropic_diagnostics": "diagnostics",
    "polytropic_exponent": "diagnostics",
    "IndicatingMetrics": "indicating",
    "PER_CYCLE_COLUMNS": "indicating",
    "indicating_metrics": "indicating",
    "AIR_MOLE_FRACTIONS": "gas_properties",
    "DEFAULT_LAMBDA": "gas_properties",
    "DEFAULT_RESIDUAL_FRACTION": "gas_properties",
    "GasMixture": "gas_properties",
    "MOLAR_MASS_G_PER_MOL": "gas_properties",
    "NASA7": "gas_properties",
    "R_UNIVERSAL_J_PER_MOLK": "gas_properties",
    "SPECIES": "gas_properties",
    "T_MID_K": "gas_properties",
    "T_REFERENCE_K": "gas_properties",
    "air": "gas_properties",
    "burned_products_mole_fractions": "gas_properties",
    "cp_from_coefficients": "gas_properties",
    "justi_cv_j_per_kgk": "gas_properties",
    "justi_internal_energy_j_per_kg": "gas_properties",
    "mass_mix": "gas_properties",
    "mixture": "gas_properties",
    "nasa_cv_and_du": "gas_properties",
    "sensible_u_from_coefficients": "gas_properties",
    "IVC_TEMPERATURE_BAND_K": "trapped_mass",
    "SOURCE_AIR_FLOW": "trapped_mass",
    "SOURCE_ASSUMED_T_IVC": "trapped_mass",
    "SOURCE_CONFIGURED_T_IVC": "trapped_mass",
    "TrappedCharge": "trapped_mass",
    "burned_gas_fraction": "trapped_mass",
    "ivc_state": "trapped_mass",
    "measurement_trapped_charge": "trapped_mass",
    "per_cycle_mass_kg": "trapped_mass",
    "trapped_charge_from_air_flow": "trapped_mass",
    "trapped_charge_from_temperature": "trapped_mass",
    "default_charge": "heat_release",
    "fuel_burn_rate_j_per_deg": "heat_release",
    "soc_and_peak_indices": "heat_release",
}
__all__ = sorted([*_EXPORTS, "heat_release"])
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
