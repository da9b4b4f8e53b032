-- Cycle-weighted brake-specific NOx, CO and CO2 per fuel (each OP weighted by its share of the drive cycle), the change versus DF100 in %, the share of the OPs' weight the measured OPs hold, their coverage of the counted seconds, the cycle time and the positive engine work; u_* the standard uncertainty of each weighted figure (GUM); vehicle: the vehicle whose cycle weights it (campaign_vehicles).
SELECT
    w.campaign,
    w.fuel,
    w.nox_g_per_kwh,
    w.co_g_per_kwh,
    w.co2_g_per_kwh,
    100.0 * (w.nox_g_per_kwh - r.nox_g_per_kwh) / r.nox_g_per_kwh AS nox_change_vs_df100_pct,
    100.0 * (w.co_g_per_kwh - r.co_g_per_kwh) / r.co_g_per_kwh AS co_change_vs_df100_pct,
    100.0 * (w.co2_g_per_kwh - r.co2_g_per_kwh) / r.co2_g_per_kwh AS co2_change_vs_df100_pct,
    w.cycle_share_covered_pct,
    abs(w.cycle_share_covered_pct - r.cycle_share_covered_pct) < 1e-9 AS same_coverage_as_df100,
    w.counted_seconds_covered_pct,
    w.cycle_time_covered_pct,
    w.positive_work_covered_pct,
    w.weighting,
    w.u_nox_g_per_kwh,
    w.u_co_g_per_kwh,
    w.u_co2_g_per_kwh,
    w.vehicle
FROM (
    -- u_* (GUM, docs/method.md §11) are NULL where a warehouse predates them
    SELECT * FROM cycle_weighted_emissions
    UNION ALL BY NAME SELECT NULL::DOUBLE AS u_nox_g_per_kwh, NULL::DOUBLE AS u_co_g_per_kwh,
        NULL::DOUBLE AS u_co2_g_per_kwh, NULL::VARCHAR AS vehicle WHERE false
) AS w
LEFT JOIN cycle_weighted_emissions AS r
    ON r.campaign = w.campaign AND r.fuel = 'DF100'
ORDER BY
    w.campaign,
    trailing_number(w.fuel) DESC NULLS LAST,
    w.fuel
