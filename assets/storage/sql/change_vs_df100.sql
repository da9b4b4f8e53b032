-- Change of every emission and combustion metric versus DF100 (pure diesel) at the same campaign and operating point (repeats averaged first, from metrics_by_op_and_fuel): change_abs in the metric's own unit and change_pct in % of the DF100 value, the latter only where the metric's zero is physical (ratio_scale; NULL for the crank-angle positions pmax_deg, soc_deg, ca10/50/90_deg, whose zero is TDC, a convention); with the standard uncertainty of both values (u_*, GUM) and of the change, u_change_abs: the random parts independent, the set-up's systematic part common to both (docs/method.md §11), so sqrt(u_A^2 + u_A,DF100^2 + (change x u_B,rel)^2) for a ratio-scale metric (its systematic error proportional to the value: gain, calibration) and sqrt(u^2 + u_DF100^2) with the whole u of both for a crank angle (its systematic part, from the TDC, the gain and the pegging, reaches each fuel's angle through a sensitivity of its own, 0.06 to 0.13 deg of the same 0.2 deg TDC error at p1 of the demo, of a sign not kept, so no part is taken to cancel); change_significant = |change| > 2 u_change_abs (k = 2; NULL where the metric has no uncertainty).
WITH m AS (
    SELECT
        *,
        trailing_number(op) AS op_no,
        trailing_number(fuel) AS fuel_no
    FROM metrics_by_op_and_fuel
),
pairs AS (
    SELECT
        l.campaign,
        l.op,
        l.fuel,
        l.source,
        l.metric,
        l.value,
        r.value AS df100_value,
        l.value - r.value AS change_abs,
        CASE
            WHEN l.ratio_scale AND r.value <> 0 THEN 100.0 * (l.value - r.value) / abs(r.value)
        END AS change_pct,
        l.u AS u_value,
        r.u AS u_df100_value,
        CASE WHEN l.u IS NOT NULL AND r.u IS NOT NULL THEN
            CASE WHEN l.ratio_scale THEN sqrt(
                coalesce(l.u_random, 0.0) ^ 2 + coalesce(r.u_random, 0.0) ^ 2
                + ((l.value - r.value) * CASE
                    WHEN r.value <> 0
                        THEN sqrt(greatest(r.u ^ 2 - coalesce(r.u_random, 0.0) ^ 2, 0.0)) / abs(r.value)
                    ELSE 0.0 END) ^ 2
            )
            -- a crank angle: the whole u of both, in quadrature (see the comment above)
            ELSE sqrt(l.u ^ 2 + r.u ^ 2)
            END
        END AS u_change_abs,
        l.ratio_scale,
        l.op_no,
        l.fuel_no
    FROM m AS l
    JOIN m AS r
        ON r.campaign = l.campaign AND r.op = l.op AND r.metric = l.metric AND r.fuel = 'DF100'
)
SELECT
    campaign, op, fuel, source, metric, value, df100_value, change_abs, change_pct, u_value,
    u_df100_value, u_change_abs,
    CASE
        WHEN u_change_abs IS NULL THEN NULL
        WHEN fuel = 'DF100' THEN false
        ELSE abs(change_abs) > 2.0 * u_change_abs
    END AS change_significant,
    ratio_scale
FROM pairs
ORDER BY
    campaign,
    op_no NULLS LAST,
    op,
    source DESC,
    metric,
    fuel_no DESC NULLS LAST,
    fuel
