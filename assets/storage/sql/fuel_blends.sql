-- The fuel blends by name, one row per campaign, blend and component fuel, joinable to fuel_properties on (campaign, component) = (fuel_properties.campaign, fuel_properties.fuel): DFxx = xx % of the fuel energy from diesel, the rest from the campaign's gas (nominal SR = the gas energy share = 100 - xx, Eq. 19); each component's energy and mass share and the blend's LHV at the nominal split, from the LHVs of fuel_properties.
WITH fp AS (
    -- (a fuel_properties written before its campaign and kind columns: one table for all)
    SELECT * FROM fuel_properties
    UNION ALL BY NAME SELECT NULL::VARCHAR AS campaign, NULL::VARCHAR AS kind WHERE false
),
blends AS (
    SELECT
        campaign,
        fuel,
        coalesce(
            100.0 - avg(sr_nominal_pct),
            try_cast(regexp_extract(fuel, '^DF(\d+)$', 1) AS DOUBLE)
        ) AS diesel_energy_pct
    FROM substitution_ratio
    WHERE fuel IS NOT NULL
    GROUP BY campaign, fuel
),
gases AS (
    -- the gas of each blend as its rows name it; a diesel-only blend takes its campaign's gas
    -- (a warehouse written before the gas column: NULL, the campaign's gas)
    SELECT DISTINCT campaign, fuel, gas
    FROM (
        SELECT * FROM substitution_ratio
        UNION ALL BY NAME SELECT NULL::VARCHAR AS gas WHERE false
    ) AS s
    WHERE gas IS NOT NULL
),
campaign_gas AS (
    SELECT campaign, min(fuel) AS gas
    FROM fp
    WHERE coalesce(kind = 'gas', fuel <> 'diesel')
    GROUP BY campaign
),
split AS (
    SELECT
        b.campaign,
        b.fuel,
        coalesce(g.gas, cg.gas) AS gas,
        b.diesel_energy_pct,
        100.0 - b.diesel_energy_pct AS gas_energy_pct,
        b.diesel_energy_pct / d.lhv_mj_per_kg AS diesel_kg,
        (100.0 - b.diesel_energy_pct) / p.lhv_mj_per_kg AS gas_kg,
        d.lhv_mj_per_kg AS diesel_lhv,
        p.lhv_mj_per_kg AS gas_lhv
    FROM blends AS b
    LEFT JOIN gases AS g ON g.campaign = b.campaign AND g.fuel = b.fuel
    LEFT JOIN campaign_gas AS cg ON cg.campaign IS NOT DISTINCT FROM b.campaign OR cg.campaign IS NULL
    JOIN fp AS d ON d.fuel = 'diesel' AND (d.campaign = b.campaign OR d.campaign IS NULL)
    JOIN fp AS p
        ON p.fuel = coalesce(g.gas, cg.gas) AND (p.campaign = b.campaign OR p.campaign IS NULL)
),
components AS (
    SELECT campaign, fuel, 'diesel' AS component, diesel_energy_pct AS energy_share_pct,
        100.0 * diesel_kg / (diesel_kg + gas_kg) AS mass_share_pct,
        diesel_lhv AS component_lhv_mj_per_kg, gas_energy_pct,
        100.0 / (diesel_kg + gas_kg) AS blend_lhv_mj_per_kg
    FROM split
    UNION ALL
    SELECT campaign, fuel, gas AS component, gas_energy_pct AS energy_share_pct,
        100.0 * gas_kg / (diesel_kg + gas_kg) AS mass_share_pct,
        gas_lhv AS component_lhv_mj_per_kg, gas_energy_pct,
        100.0 / (diesel_kg + gas_kg) AS blend_lhv_mj_per_kg
    FROM split
)
SELECT
    campaign,
    fuel,
    gas_energy_pct AS sr_nominal_pct,
    component,
    energy_share_pct,
    mass_share_pct,
    component_lhv_mj_per_kg,
    blend_lhv_mj_per_kg
FROM components
ORDER BY
    campaign,
    trailing_number(fuel) DESC NULLS LAST,
    fuel,
    component <> 'diesel',
    component
