-- The g/km of every vehicle in the warehouse, per fuel: each vehicle's WLTC class and cycle distance, NOx, CO, CO2 in g/km and diesel and gas in l/100 km over its own cycle (cycle_results), within a vehicle the change versus its DF100, across vehicles the change versus the mean of every vehicle measured on the same fuel; u_* the standard uncertainty (GUM).
WITH c AS (
    SELECT * FROM cycle_results
    UNION ALL BY NAME SELECT NULL::VARCHAR AS vehicle, NULL::DOUBLE AS u_nox_g_per_km,
        NULL::DOUBLE AS u_co_g_per_km, NULL::DOUBLE AS u_co2_g_per_km WHERE false
),
cycle AS (
    SELECT vehicle, any_value(wltc_class) AS wltc_class FROM drive_cycle GROUP BY vehicle
),
fleet AS (
    SELECT
        fuel,
        count(DISTINCT vehicle) AS vehicles_on_fuel,
        avg(nox_g_per_km) AS nox_g_per_km,
        avg(co2_g_per_km) AS co2_g_per_km
    FROM c
    GROUP BY fuel
)
SELECT
    c.vehicle,
    d.wltc_class,
    c.campaign,
    c.fuel,
    c.cycle_distance_km,
    c.nox_g_per_km,
    c.co_g_per_km,
    c.co2_g_per_km,
    c.diesel_l_per_100km,
    c.gas_l_per_100km,
    100.0 * (c.nox_g_per_km - r.nox_g_per_km) / r.nox_g_per_km AS nox_change_vs_df100_pct,
    100.0 * (c.co2_g_per_km - r.co2_g_per_km) / r.co2_g_per_km AS co2_change_vs_df100_pct,
    f.vehicles_on_fuel,
    100.0 * (c.nox_g_per_km - f.nox_g_per_km) / f.nox_g_per_km AS nox_vs_vehicles_mean_pct,
    100.0 * (c.co2_g_per_km - f.co2_g_per_km) / f.co2_g_per_km AS co2_vs_vehicles_mean_pct,
    c.u_nox_g_per_km,
    c.u_co_g_per_km,
    c.u_co2_g_per_km
FROM c
LEFT JOIN cycle AS d ON d.vehicle = c.vehicle
LEFT JOIN cycle_results AS r ON r.campaign = c.campaign AND r.fuel = 'DF100'
LEFT JOIN fleet AS f ON f.fuel = c.fuel
ORDER BY
    c.vehicle,
    c.campaign,
    trailing_number(c.fuel) DESC NULLS LAST,
    c.fuel
