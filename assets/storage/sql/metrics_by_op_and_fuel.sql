-- Every emission and combustion metric per campaign, operating point and fuel in long form (repeats averaged; fired measurements only), with its standard uncertainty u (GUM, docs/method.md §11), the random part of it u_random, n_measurements averaged, and ratio_scale: false for the crank-angle positions (pmax_deg, soc_deg, ca10/50/90_deg), whose zero (TDC) is a convention, so that only their differences mean something (no % of them); the common ground of change_vs_df100 and change_vs_campaign.
WITH em AS (
    SELECT
        campaign, op, fuel,
        avg(nox_ppm) AS nox_ppm,
        avg(co_ppm) AS co_ppm,
        avg(co2_pct) AS co2_pct,
        avg(o2_pct) AS o2_pct,
        avg(lambda_o2) AS lambda_o2,
        avg(lambda_brettschneider) AS lambda_brettschneider,
        avg(nox_g_per_kwh) AS nox_g_per_kwh,
        avg(co_g_per_kwh) AS co_g_per_kwh,
        avg(co2_g_per_kwh) AS co2_g_per_kwh,
        count(*) AS n_measurements
    FROM emissions
    WHERE fuel IS NOT NULL
    GROUP BY campaign, op, fuel
),
cm AS (
    SELECT
        campaign, op, fuel,
        avg(imep_net_bar) AS imep_net_bar,
        avg(imep_gross_bar) AS imep_gross_bar,
        avg(pmep_bar) AS pmep_bar,
        avg(cov_imep_pct) AS cov_imep_pct,
        avg(pmax_bar) AS pmax_bar,
        avg(pmax_deg) AS pmax_deg,
        avg(dpdphi_max_bar_per_deg) AS dpdphi_max_bar_per_deg,
        avg(soc_deg) AS soc_deg,
        avg(ca10_deg) AS ca10_deg,
        avg(ca50_deg) AS ca50_deg,
        avg(ca90_deg) AS ca90_deg,
        avg(burn_duration_deg) AS burn_duration_deg,
        avg(total_hr_j) AS total_hr_j,
        count(*) AS n_measurements
    FROM combustion_metrics
    WHERE fuel IS NOT NULL
    GROUP BY campaign, op, fuel
),
eu AS (
    SELECT
        campaign, op, fuel,
        avg(u_nox_ppm) AS u_nox_ppm, avg(u_co_ppm) AS u_co_ppm,
        avg(u_co2_pct) AS u_co2_pct, avg(u_o2_pct) AS u_o2_pct,
        avg(u_nox_g_per_kwh) AS u_nox_g_per_kwh, avg(u_co_g_per_kwh) AS u_co_g_per_kwh,
        avg(u_co2_g_per_kwh) AS u_co2_g_per_kwh,
        avg(u_nox_ppm_random) AS r_nox_ppm, avg(u_co_ppm_random) AS r_co_ppm,
        avg(u_co2_pct_random) AS r_co2_pct, avg(u_o2_pct_random) AS r_o2_pct,
        avg(u_nox_g_per_kwh_random) AS r_nox_g_per_kwh,
        avg(u_co_g_per_kwh_random) AS r_co_g_per_kwh,
        avg(u_co2_g_per_kwh_random) AS r_co2_g_per_kwh
    FROM (
        -- u_* (docs/method.md §11) are NULL where a warehouse predates them
        SELECT * FROM emissions
        UNION ALL BY NAME SELECT NULL::DOUBLE AS u_nox_ppm, NULL::DOUBLE AS u_co_ppm, NULL::DOUBLE AS u_co2_pct, NULL::DOUBLE AS u_o2_pct, NULL::DOUBLE AS u_nox_g_per_kwh, NULL::DOUBLE AS u_co_g_per_kwh, NULL::DOUBLE AS u_co2_g_per_kwh, NULL::DOUBLE AS u_nox_ppm_random, NULL::DOUBLE AS u_co_ppm_random, NULL::DOUBLE AS u_co2_pct_random, NULL::DOUBLE AS u_o2_pct_random, NULL::DOUBLE AS u_nox_g_per_kwh_random, NULL::DOUBLE AS u_co_g_per_kwh_random, NULL::DOUBLE AS u_co2_g_per_kwh_random WHERE false
    ) AS emissions
    WHERE fuel IS NOT NULL
    GROUP BY campaign, op, fuel
),
cu AS (
    SELECT
        campaign, op, fuel,
        avg(u_imep_net_bar) AS u_imep_net_bar, avg(u_imep_gross_bar) AS u_imep_gross_bar,
        avg(u_pmax_bar) AS u_pmax_bar, avg(u_ca10_deg) AS u_ca10_deg,
        avg(u_ca50_deg) AS u_ca50_deg, avg(u_ca90_deg) AS u_ca90_deg,
        avg(u_total_hr_j) AS u_total_hr_j,
        avg(u_imep_net_bar_random) AS r_imep_net_bar,
        avg(u_imep_gross_bar_random) AS r_imep_gross_bar,
        avg(u_pmax_bar_random) AS r_pmax_bar, avg(u_ca10_deg_random) AS r_ca10_deg,
        avg(u_ca50_deg_random) AS r_ca50_deg, avg(u_ca90_deg_random) AS r_ca90_deg,
        avg(u_total_hr_j_random) AS r_total_hr_j
    FROM (
        -- u_* (docs/method.md §11) are NULL where a warehouse predates them
        SELECT * FROM combustion_metrics
        UNION ALL BY NAME SELECT NULL::DOUBLE AS u_imep_net_bar, NULL::DOUBLE AS u_imep_gross_bar, NULL::DOUBLE AS u_pmax_bar, NULL::DOUBLE AS u_ca10_deg, NULL::DOUBLE AS u_ca50_deg, NULL::DOUBLE AS u_ca90_deg, NULL::DOUBLE AS u_total_hr_j, NULL::DOUBLE AS u_imep_net_bar_random, NULL::DOUBLE AS u_imep_gross_bar_random, NULL::DOUBLE AS u_pmax_bar_random, NULL::DOUBLE AS u_ca10_deg_random, NULL::DOUBLE AS u_ca50_deg_random, NULL::DOUBLE AS u_ca90_deg_random, NULL::DOUBLE AS u_total_hr_j_random WHERE false
    ) AS combustion_metrics
    WHERE fuel IS NOT NULL
    GROUP BY campaign, op, fuel
),
ulong AS (
    SELECT campaign, op, fuel, substr(metric, 3) AS metric, value AS u
    FROM (UNPIVOT eu ON COLUMNS('^u_') INTO NAME metric VALUE value)
    UNION ALL
    SELECT campaign, op, fuel, substr(metric, 3) AS metric, value AS u
    FROM (UNPIVOT cu ON COLUMNS('^u_') INTO NAME metric VALUE value)
),
rlong AS (
    SELECT campaign, op, fuel, substr(metric, 3) AS metric, value AS r
    FROM (UNPIVOT eu ON COLUMNS('^r_') INTO NAME metric VALUE value)
    UNION ALL
    SELECT campaign, op, fuel, substr(metric, 3) AS metric, value AS r
    FROM (UNPIVOT cu ON COLUMNS('^r_') INTO NAME metric VALUE value)
),
unc AS (
    SELECT u.campaign, u.op, u.fuel, u.metric, u.u, r.r
    FROM ulong AS u
    LEFT JOIN rlong AS r
        ON r.campaign = u.campaign AND r.op = u.op AND r.fuel = u.fuel AND r.metric = u.metric
),
long AS (
    SELECT 'emissions' AS source, campaign, op, fuel, n_measurements, metric, value
    FROM (
        UNPIVOT em
        ON nox_ppm, co_ppm, co2_pct, o2_pct, lambda_o2, lambda_brettschneider,
           nox_g_per_kwh, co_g_per_kwh, co2_g_per_kwh
        INTO NAME metric VALUE value
    )
    UNION ALL
    SELECT 'combustion_metrics' AS source, campaign, op, fuel, n_measurements, metric, value
    FROM (
        UNPIVOT cm
        ON imep_net_bar, imep_gross_bar, pmep_bar, cov_imep_pct, pmax_bar, pmax_deg,
           dpdphi_max_bar_per_deg, soc_deg, ca10_deg, ca50_deg, ca90_deg, burn_duration_deg,
           total_hr_j
        INTO NAME metric VALUE value
    )
)
SELECT
    l.campaign,
    l.op,
    l.fuel,
    l.source,
    l.metric,
    l.value,
    u.u,
    u.r AS u_random,
    l.n_measurements,
    l.metric NOT IN ('pmax_deg', 'soc_deg', 'ca10_deg', 'ca50_deg', 'ca90_deg') AS ratio_scale
FROM long AS l
LEFT JOIN unc AS u
    ON u.campaign = l.campaign AND u.op = l.op AND u.fuel = l.fuel AND u.metric = l.metric
ORDER BY
    l.campaign,
    trailing_number(l.op) NULLS LAST,
    l.op,
    l.source DESC,
    l.metric,
    trailing_number(l.fuel) DESC NULLS LAST,
    l.fuel
