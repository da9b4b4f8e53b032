-- Every measurement in one row with every summary figure: its combustion metrics joined to its measured substitution ratio (SR, the gas share of the fuel energy, Eq. 19), fuel flows, BSFC and efficiency, and its exhaust analysis (NOx, CO, CO2, O2, lambdas, g/kWh); motored recordings included (fuel NULL, no SR).
SELECT
    c.*,
    s.* EXCLUDE (campaign, measurement, op, fuel, mode, speed_rpm, torque_nm),
    e.* EXCLUDE (campaign, measurement, op, fuel, mode, power_kw)
FROM combustion_metrics AS c
LEFT JOIN substitution_ratio AS s
    ON s.campaign = c.campaign AND s.measurement = c.measurement
LEFT JOIN emissions AS e
    ON e.campaign = c.campaign AND e.measurement = c.measurement
ORDER BY
    c.campaign,
    trailing_number(c.op) NULLS LAST,
    c.op,
    c.fuel IS NULL,
    trailing_number(c.fuel) DESC NULLS LAST,
    c.fuel,
    c.measurement
