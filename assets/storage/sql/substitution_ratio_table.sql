-- The substitution-ratio table as the paper would print it: per operating point and fuel, the gas burned with the diesel and the diesel and gas flows (kg/h), nominal and measured SR (Eq. 19, %), BSFC (g/kWh) and brake thermal efficiency (%), repeats averaged, rounded for print; u(SR) the standard uncertainty of the measured SR (GUM, docs/method.md §11).
SELECT
    campaign,
    op AS "OP",
    fuel AS "Fuel",
    max(gas) AS "Gas",
    round(avg(diesel_g_per_s) * 3.6, 3) AS "Diesel [kg/h]",
    round(avg(gas_g_per_s) * 3.6, 3) AS "Gas [kg/h]",
    round(avg(sr_nominal_pct), 1) AS "SR nominal [%]",
    round(avg(sr_pct), 1) AS "SR measured [%]",
    round(avg(sr_pct) - avg(sr_nominal_pct), 1) AS "SR deviation [%-pt]",
    round(avg(u_sr_pct), 2) AS "u(SR) [%-pt]",
    round(avg(bsfc_g_per_kwh), 1) AS "BSFC [g/kWh]",
    round(avg(brake_efficiency_pct), 1) AS "Brake efficiency [%]",
    count(*) AS "Measurements"
FROM (
    -- u_* (docs/method.md §11) are NULL where a warehouse predates them
    SELECT * FROM substitution_ratio
    UNION ALL BY NAME SELECT NULL::DOUBLE AS u_sr_pct, NULL::VARCHAR AS gas WHERE false
) AS substitution_ratio
WHERE fuel IS NOT NULL
GROUP BY campaign, op, fuel
ORDER BY
    campaign,
    trailing_number(op) NULLS LAST,
    op,
    avg(sr_nominal_pct),
    fuel
