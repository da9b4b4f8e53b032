-- Campaign against campaign: every emission and combustion metric of one campaign minus the same metric of another (reference_campaign) at the same operating point id and fuel (repeats averaged, from metrics_by_op_and_fuel; every ordered pair of campaigns that share the point), for the same OPs and fuels measured on two days or two engines. change_abs in the metric's own unit, change_pct in % of the reference value only where the metric's zero is physical (ratio_scale; NULL for the crank-angle positions). Two campaigns are two set-ups (each its own TDC, calibration and analyzer span), so nothing is taken to cancel: u_change_abs = sqrt(u^2 + u_reference^2) with the whole standard uncertainties (GUM, docs/method.md §11), change_significant = |change| > 2 u_change_abs (k = 2; NULL where the metric has no uncertainty).
WITH m AS (
    SELECT
        *,
        trailing_number(op) AS op_no,
        trailing_number(fuel) AS fuel_no
    FROM metrics_by_op_and_fuel
)
SELECT
    l.campaign,
    r.campaign AS reference_campaign,
    l.op,
    l.fuel,
    l.source,
    l.metric,
    l.value,
    r.value AS reference_value,
    l.value - r.value AS change_abs,
    CASE
        WHEN l.ratio_scale AND r.value <> 0 THEN 100.0 * (l.value - r.value) / abs(r.value)
    END AS change_pct,
    l.u AS u_value,
    r.u AS u_reference_value,
    sqrt(l.u ^ 2 + r.u ^ 2) AS u_change_abs,
    abs(l.value - r.value) > 2.0 * sqrt(l.u ^ 2 + r.u ^ 2) AS change_significant,
    l.n_measurements,
    r.n_measurements AS reference_n_measurements,
    l.ratio_scale
FROM m AS l
JOIN m AS r
    ON r.campaign <> l.campaign AND r.op = l.op AND r.fuel = l.fuel AND r.metric = l.metric
ORDER BY
    l.campaign,
    r.campaign,
    l.op_no NULLS LAST,
    l.op,
    l.source DESC,
    l.metric,
    l.fuel_no DESC NULLS LAST,
    l.fuel
