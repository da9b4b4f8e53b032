-- Energy balance per operating point and fuel (docs/method.md §6, "Energy balance"): where the fuel energy of one cylinder and cycle goes (brake work, friction and pumping, wall heat, the exhaust's sensible energy, unburned chemical energy from the exhaust, what the pressure and exhaust analyses leave unaccounted; the parts sum to the fuel energy), the heat release of the fuel burn, and the combustion efficiency from the pressure and from the exhaust; repeats averaged.
SELECT
    campaign,
    op,
    fuel,
    count(*) AS n_measurements,
    avg(fuel_energy_per_cycle_j) AS fuel_energy_per_cycle_j,
    avg(total_hr_j) AS total_hr_j,
    avg(energy_brake_work_j) AS energy_brake_work_j,
    avg(energy_friction_pumping_j) AS energy_friction_pumping_j,
    avg(energy_wall_heat_j) AS energy_wall_heat_j,
    avg(energy_exhaust_sensible_j) AS energy_exhaust_sensible_j,
    avg(energy_unburned_j) AS energy_unburned_j,
    avg(energy_unaccounted_j) AS energy_unaccounted_j,
    avg(apparent_combustion_efficiency_pct) AS apparent_combustion_efficiency_pct,
    avg(combustion_efficiency_exhaust_pct) AS combustion_efficiency_exhaust_pct
FROM (
    -- the energy balance's columns are NULL where a warehouse predates them (no row then)
    SELECT * FROM combustion_metrics
    UNION ALL BY NAME SELECT NULL::DOUBLE AS fuel_energy_per_cycle_j, NULL::DOUBLE AS energy_brake_work_j, NULL::DOUBLE AS energy_friction_pumping_j, NULL::DOUBLE AS energy_wall_heat_j, NULL::DOUBLE AS energy_exhaust_sensible_j, NULL::DOUBLE AS energy_unburned_j, NULL::DOUBLE AS energy_unaccounted_j, NULL::DOUBLE AS combustion_efficiency_exhaust_pct WHERE false
) AS combustion_metrics
WHERE mode = 'fired' AND fuel_energy_per_cycle_j IS NOT NULL AND NOT isnan(fuel_energy_per_cycle_j)
GROUP BY campaign, op, fuel
ORDER BY
    campaign,
    trailing_number(op) NULLS LAST,
    op,
    trailing_number(fuel) DESC NULLS LAST,
    fuel
