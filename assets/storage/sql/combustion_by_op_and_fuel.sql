-- Combustion metrics per operating point and fuel (paper §5.1): IMEP, pmax, max pressure-rise rate, SOC of the first and of the main combustion event, the events and their heats, burn points and duration, COV of IMEP, energy closure; injection timing, ignition delays (first and main pulse) and combustion noise; repeats averaged (noise levels as an energy mean).
SELECT
    campaign,
    op,
    fuel,
    count(*) AS n_measurements,
    avg(imep_net_bar) AS imep_net_bar,
    avg(imep_gross_bar) AS imep_gross_bar,
    avg(pmep_bar) AS pmep_bar,
    avg(bmep_bar) AS bmep_bar,
    avg(fmep_bar) AS fmep_bar,
    avg(cov_imep_pct) AS cov_imep_pct,
    avg(pmax_bar) AS pmax_bar,
    avg(pmax_deg) AS pmax_deg,
    avg(dpdphi_max_bar_per_deg) AS dpdphi_max_bar_per_deg,
    avg(peak_hrr_j_per_deg) AS peak_hrr_j_per_deg,
    avg(soc_deg) AS soc_deg,
    avg(soc_main_deg) AS soc_main_deg,
    avg(n_combustion_events) AS n_combustion_events,
    avg(event1_heat_j) AS event1_heat_j,
    avg(event2_heat_j) AS event2_heat_j,
    avg(event3_heat_j) AS event3_heat_j,
    avg(ca10_deg) AS ca10_deg,
    avg(ca50_deg) AS ca50_deg,
    avg(ca90_deg) AS ca90_deg,
    avg(burn_duration_deg) AS burn_duration_deg,
    avg(total_hr_j) AS total_hr_j,
    avg(apparent_combustion_efficiency_pct) AS apparent_combustion_efficiency_pct,
    avg(combustion_efficiency_exhaust_pct) AS combustion_efficiency_exhaust_pct,
    avg(net_heat_fraction_pct) AS net_heat_fraction_pct,
    avg(soi_deg) AS soi_deg,
    avg(injection_duration_deg) AS injection_duration_deg,
    avg(injection_duration_ms) AS injection_duration_ms,
    avg(ignition_delay_deg) AS ignition_delay_deg,
    avg(ignition_delay_ms) AS ignition_delay_ms,
    avg(soi_main_deg) AS soi_main_deg,
    avg(ignition_delay_main_deg) AS ignition_delay_main_deg,
    avg(dpdt_max_bar_per_ms) AS dpdt_max_bar_per_ms,
    10 * log10(avg(pow(10, combustion_noise_db / 10))) AS combustion_noise_db,
    10 * log10(avg(pow(10, combustion_noise_rel_db / 10))) AS combustion_noise_rel_db,
    avg(ringing_intensity_mw_per_m2) AS ringing_intensity_mw_per_m2,
    avg(pmax_std_bar) AS pmax_std_bar,
    avg(ca50_std_deg) AS ca50_std_deg,
    sum(n_misfires) AS n_misfires,
    sum(n_partial_burns) AS n_partial_burns
FROM (
    -- the combustion events', the main pulse's, the efficiencies' and the relative noise's columns are NULL where a warehouse predates them
    SELECT * FROM combustion_metrics
    UNION ALL BY NAME SELECT NULL::DOUBLE AS soc_main_deg, NULL::DOUBLE AS n_combustion_events, NULL::DOUBLE AS event1_heat_j, NULL::DOUBLE AS event2_heat_j, NULL::DOUBLE AS event3_heat_j, NULL::DOUBLE AS soi_main_deg, NULL::DOUBLE AS ignition_delay_main_deg, NULL::DOUBLE AS combustion_efficiency_exhaust_pct, NULL::DOUBLE AS net_heat_fraction_pct, NULL::DOUBLE AS combustion_noise_rel_db WHERE false
) AS combustion_metrics
WHERE mode = 'fired'
GROUP BY campaign, op, fuel
ORDER BY
    campaign,
    trailing_number(op) NULLS LAST,
    op,
    trailing_number(fuel) DESC NULLS LAST,
    fuel
