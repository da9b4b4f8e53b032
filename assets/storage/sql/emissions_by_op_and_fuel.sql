-- Paper Figs. 11-14: mean NOx, CO, CO2 and O2 per operating point and fuel with their steady-window standard deviations (and the lambdas, brake-specific NOx/CO/CO2), repeats averaged; u_* = standard uncertainty (GUM, docs/method.md §11; the mean of the repeats' u).
SELECT
    campaign,
    op,
    fuel,
    count(*) AS n_measurements,
    avg(nox_ppm) AS nox_ppm,
    avg(co_ppm) AS co_ppm,
    avg(co2_pct) AS co2_pct,
    avg(o2_pct) AS o2_pct,
    avg(nox_ppm_std) AS nox_ppm_std,
    avg(co_ppm_std) AS co_ppm_std,
    avg(co2_pct_std) AS co2_pct_std,
    avg(o2_pct_std) AS o2_pct_std,
    avg(lambda_o2) AS lambda_o2,
    avg(lambda_brettschneider) AS lambda_brettschneider,
    avg(nox_g_per_kwh) AS nox_g_per_kwh,
    avg(co_g_per_kwh) AS co_g_per_kwh,
    avg(co2_g_per_kwh) AS co2_g_per_kwh,
    avg(u_nox_ppm) AS u_nox_ppm,
    avg(u_co_ppm) AS u_co_ppm,
    avg(u_co2_pct) AS u_co2_pct,
    avg(u_o2_pct) AS u_o2_pct,
    avg(u_nox_g_per_kwh) AS u_nox_g_per_kwh,
    avg(u_co_g_per_kwh) AS u_co_g_per_kwh,
    avg(u_co2_g_per_kwh) AS u_co2_g_per_kwh
FROM (
    -- u_* (docs/method.md §11) are NULL where a warehouse predates them
    SELECT * FROM emissions
    UNION ALL BY NAME SELECT NULL::DOUBLE AS u_nox_ppm, NULL::DOUBLE AS u_co_ppm, NULL::DOUBLE AS u_co2_pct, NULL::DOUBLE AS u_o2_pct, NULL::DOUBLE AS u_nox_g_per_kwh, NULL::DOUBLE AS u_co_g_per_kwh, NULL::DOUBLE AS u_co2_g_per_kwh WHERE false
) AS emissions
WHERE fuel IS NOT NULL
GROUP BY campaign, op, fuel
ORDER BY
    campaign,
    trailing_number(op) NULLS LAST,
    op,
    trailing_number(fuel) DESC NULLS LAST,
    fuel
