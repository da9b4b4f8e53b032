-- Cylinder balance per measurement (every indicated cylinder): IMEP of each indicated cylinder compared across cylinders: spread (max - min), sample standard deviation and COV (std / abs(mean); fired measurements only, NULL for a motored one, whose IMEP near 0 is a loss, not a combustion to be stable), with the weakest and strongest cylinder; measurements with one indicated cylinder show n_cylinders = 1 and no spread.
SELECT
    campaign,
    measurement,
    any_value(op) AS op,
    any_value(fuel) AS fuel,
    any_value(mode) AS mode,
    count(*) AS n_cylinders,
    avg(imep_net_bar) AS imep_net_mean_bar,
    min(imep_net_bar) AS imep_net_min_bar,
    max(imep_net_bar) AS imep_net_max_bar,
    max(imep_net_bar) - min(imep_net_bar) AS imep_net_spread_bar,
    coalesce(stddev_samp(imep_net_bar), 0.0) AS imep_net_std_bar,
    CASE WHEN any_value(mode) = 'fired' THEN
        100.0 * coalesce(stddev_samp(imep_net_bar), 0.0) / nullif(abs(avg(imep_net_bar)), 0.0)
    END AS imep_net_cov_pct,
    arg_min(cylinder, imep_net_bar) AS weakest_cylinder,
    arg_max(cylinder, imep_net_bar) AS strongest_cylinder,
    max(pmax_bar) - min(pmax_bar) AS pmax_spread_bar,
    max(ca50_deg) - min(ca50_deg) AS ca50_spread_deg
FROM cylinder_metrics
GROUP BY campaign, measurement
ORDER BY
    campaign,
    trailing_number(any_value(op)) NULLS LAST,
    trailing_number(any_value(fuel)) DESC NULLS FIRST,
    measurement
