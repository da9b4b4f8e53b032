-- Change versus DF100 in wide form: one row per campaign, operating point and fuel, three columns per quantity: <quantity>_value (repeats averaged), <quantity>_change (minus the DF100 value, in the quantity's own unit) and <quantity>_change_pct (in % of the DF100 value; NULL where that is 0 and for the crank-angle positions, whose zero is not physical), from change_vs_df100.
SELECT * EXCLUDE (op_no, fuel_no)
FROM (
    PIVOT (
        SELECT
            campaign, op, fuel, metric, value, change_abs, change_pct,
            trailing_number(op) AS op_no,
            trailing_number(fuel) AS fuel_no
        FROM change_vs_df100
    )
    ON metric IN (
        nox_ppm AS nox_ppm,
        co_ppm AS co_ppm,
        co2_pct AS co2_pct,
        o2_pct AS o2_pct,
        lambda_o2 AS lambda_o2,
        lambda_brettschneider AS lambda_brettschneider,
        nox_g_per_kwh AS nox_g_per_kwh,
        co_g_per_kwh AS co_g_per_kwh,
        co2_g_per_kwh AS co2_g_per_kwh,
        imep_net_bar AS imep_net_bar,
        imep_gross_bar AS imep_gross_bar,
        pmep_bar AS pmep_bar,
        cov_imep_pct AS cov_imep_pct,
        pmax_bar AS pmax_bar,
        pmax_deg AS pmax_deg,
        dpdphi_max_bar_per_deg AS dpdphi_max_bar_per_deg,
        soc_deg AS soc_deg,
        ca10_deg AS ca10_deg,
        ca50_deg AS ca50_deg,
        ca90_deg AS ca90_deg,
        burn_duration_deg AS burn_duration_deg,
        total_hr_j AS total_hr_j
    )
    USING first(value) AS value, first(change_abs) AS change, first(change_pct) AS change_pct
    GROUP BY campaign, op, fuel, op_no, fuel_no
)
ORDER BY campaign, op_no NULLS LAST, op, fuel_no DESC NULLS LAST, fuel
