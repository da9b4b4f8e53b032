"""Two forward single-zone cylinder models with a known Wiebe burn, built on caloric laws and
wall-heat correlations written here from their publications (not imported from the analysis):

- ``"justi-hohenberg"``: Justi's u(T, lambda_v) of combustion gas (Justi 1938, as quoted by
  Pischinger, Klell, Sams, "Thermodynamik der Verbrennungskraftmaschine", 3rd ed. 2009), the
  instantaneous air ratio lambda_v = lambda / y of the burned-gas fraction y (lambda_v = inf:
  air), and Hohenberg's wall heat (SAE 790825);
- ``"shomate-woschni"``: species N2, O2, Ar, CO2, H2O with the Shomate cp(T) of the NIST
  Chemistry WebBook (Chase, NIST-JANAF Thermochemical Tables, 4th ed., 1998), mixed by mass
  between air and the fuel's lean products by the burned-gas fraction, and Woschni's wall heat
  (SAE 670931) referenced to the model's own motored run.

Both integrate the energy equation of a closed system of constant mass in temperature,
m du/dphi = dQ_f/dphi - p dV/dphi - dQ_w/dphi with p = m R(y) T / V, by classic RK4 at
0.2 deg from -180 deg (valves taken closed from BDC) to +180 deg. The burned-gas fraction is
y = x_r + (1 - x_r) X(phi) for a residual fraction x_r and the Wiebe burn X (Heywood Eq. 9.23);
R(y) is the mass-weighted gas constant of air and products (a mass balance, not a caloric law).
The truth is Q_f(phi) = Q_total X(phi).

With ``pilot_fraction`` > 0 the burn is a pilot + main double Wiebe, X = f_p X_p + (1 - f_p) X_m:
the pilot (a short premixed burn, ``pilot_duration_deg`` 6 deg, shape 2) starts
``pilot_lead_deg`` before the main Wiebe's ``start_deg`` (the pump-injector diesels' pilot of
8-12 % of the fuel some 9-10 deg before the main). The truths:
the first start (``first_start_deg``, the pilot's), the main one (``start_deg``), the pilot's
heat f_p Q_total.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from pipelines.core.geometry import (
    CylinderGeometry,
    cylinder_volume_derivative_m3_per_deg,
    cylinder_volume_m3,
)

FloatArray = npt.NDArray[np.float64]

R_U = 8.314462618
M = {"N2": 28.0134, "O2": 31.9988, "CO2": 44.0095, "H2O": 18.01528, "AR": 39.948}
AIR = {"N2": 0.78084, "O2": 0.20946, "AR": 0.00934, "CO2": 0.00036, "H2O": 0.0}
# NIST WebBook Shomate cp = A + B t + C t^2 + D t^3 + E / t^2 [J/(mol K)], t = T / 1000:
# (upper limit of the range, A, B, C, D, E); H2O's 500-1700 K piece is used down to 300 K
SHOMATE = {
    "N2": (
        (500.0, 28.98641, 1.853978, -9.647459, 16.63537, 0.000117),
        (2000.0, 19.50583, 19.88705, -8.598535, 1.369784, 0.527601),
        (6000.0, 35.51872, 1.128728, -0.196103, 0.014662, -4.553760),
    ),
    "O2": (
        (700.0, 31.32234, -20.23531, 57.86644, -36.50624, -0.007374),
        (2000.0, 30.03235, 8.772972, -3.988133, 0.788313, -0.741599),
        (6000.0, 20.91111, 10.72071, -2.020498, 0.146449, 9.245722),
    ),
    "CO2": (
        (1200.0, 24.99735, 55.18696, -33.69137, 7.948387, -0.136638),
        (6000.0, 58.16639, 2.720074, -0.492289, 0.038844, -6.447293),
    ),
    "H2O": (
        (1700.0, 30.09200, 6.832514, 6.793435, -2.534480, 0.082139),
        (6000.0, 41.96426, 8.622053, -1.499780, 0.098119, -11.15764),
    ),
    "AR": ((6000.0, 20.78600, 2.825911e-7, -1.464191e-7, 1.092131e-8, -3.661371e-8),),
}
T_TABLE = np.arange(250.0, 3600.0, 1.0)
STEP_DEG = 0.2
"""RK4 step and output grid (an RK4 error far below the goals; tests/pipelines/combustion/test_fuel_burn.py)."""


def _shomate_cp(species: str, t: FloatArray) -> FloatArray:
    out = np.zeros_like(t)
    lo = -np.inf
    for top, a, b, c, d, e in SHOMATE[species]:
        tt = t / 1000.0
        sel = (t > lo) & (t <= top) if lo > -np.inf else t <= top
        out = np.where(sel, a + b * tt + c * tt**2 + d * tt**3 + e / tt**2, out)
        lo = top
    return out


def products(lam: float, h_to_c: float) -> dict[str, float]:
    """Moles of the lean products per mole of fuel carbon of CH_y in air (mass balance)."""
    a = 1.0 + h_to_c / 4.0
    air = lam * a / AIR["O2"]
    n = {k: air * v for k, v in AIR.items()}
    n["CO2"] += 1.0
    n["H2O"] += h_to_c / 2.0
    n["O2"] -= a
    return n


def _per_kg(moles: dict[str, float]) -> tuple[float, FloatArray]:
    """(R [J/(kg K)], cv(T_TABLE) [J/(kg K)]) of a mixture given in moles (Shomate)."""
    mass = sum(moles[k] * M[k] for k in moles) * 1e-3
    cp = sum(moles[k] * _shomate_cp(k, T_TABLE) for k in moles) / mass
    r = R_U * sum(moles.values()) / mass
    return r, cp - r


def justi_u(t: float, lam_v: float) -> float:
    d = t - 273.15
    inv = 1.0 / lam_v
    return 144.5 * (
        1356.8
        + (489.6 + 46.4 * inv**0.93) * d * 1e-2
        + (7.768 + 3.36 * inv**0.8) * d * d * 1e-4
        - (0.0975 + 0.0485 * inv**0.75) * d**3 * 1e-6
    )


@dataclass(frozen=True)
class Case:
    model: str
    air_ratio: float
    speed_rpm: float
    h_to_c: float = 1.80
    lhv_j_per_kg: float = 42.91e6
    afr_stoich: float = 14.6
    residual_fraction: float = 0.03
    p_bdc_pa: float = 1.6e5
    t_bdc_k: float = 340.0
    wall_temperature_k: float = 450.0
    wall_heat_factor: float = 1.0
    """A multiple of the wall heat correlation (an engine whose walls lose more or less heat than
    the published correlation says: what a motored calibration must find)."""
    start_deg: float = -6.0
    duration_deg: float = 55.0
    shape: float = 1.2
    a: float = 6.908
    pilot_fraction: float = 0.0
    pilot_lead_deg: float = 9.5
    pilot_duration_deg: float = 6.0
    pilot_shape: float = 2.0

    @property
    def first_start_deg(self) -> float:
        """The truth of the first event's start: the pilot's, else the main Wiebe's."""
        return self.start_deg - (self.pilot_lead_deg if self.pilot_fraction > 0 else 0.0)

    def truth_deg(self, f: float) -> float:
        if self.pilot_fraction <= 0.0:
            return self.start_deg + self.duration_deg * (-np.log(1.0 - f) / self.a) ** (
                1.0 / (self.shape + 1.0)
            )
        fine = np.arange(self.first_start_deg, self.start_deg + self.duration_deg, 1e-3)
        return float(np.interp(f, _wiebe(fine, self)[0], fine))


@dataclass(frozen=True)
class Run:
    crank_deg: FloatArray
    pressure_pa: FloatArray
    motored_pressure_pa: FloatArray
    temperature_k: FloatArray
    total_heat_j: float
    burned_heat_j: float
    """Q_total X at the analysis's EVO (130 deg): the heat the analysis can see."""
    trapped_mass_kg: float
    wall_heat_j_per_deg: FloatArray | None = None
    """The wall heat rate dQ_w/dphi at each sample [J/deg] (Hohenberg or Woschni above)."""


def _single_wiebe(
    phi: FloatArray, start: float, duration: float, shape: float, a: float
) -> tuple[FloatArray, FloatArray]:
    z = np.clip((phi - start) / duration, 0.0, None)
    x = 1.0 - np.exp(-a * z ** (shape + 1.0))
    dx = a * (shape + 1.0) * z**shape * np.exp(-a * z ** (shape + 1.0)) / duration
    return x, dx


def _wiebe(phi: FloatArray, c: Case) -> tuple[FloatArray, FloatArray]:
    x, dx = _single_wiebe(phi, c.start_deg, c.duration_deg, c.shape, c.a)
    if c.pilot_fraction <= 0.0:
        return x, dx
    xp, dxp = _single_wiebe(phi, c.first_start_deg, c.pilot_duration_deg, c.pilot_shape, c.a)
    f = c.pilot_fraction
    return f * xp + (1.0 - f) * x, f * dxp + (1.0 - f) * dx


def simulate(geometry: CylinderGeometry, c: Case, *, fired: bool = True) -> Run:
    """RK4 at 0.1 deg in T from -180 to 180 deg; see the module docstring."""
    h = STEP_DEG
    phi = np.round(np.arange(-180.0 / h, 180.0 / h + 0.5) * h, 10)
    half = phi[:-1] + 0.5 * h
    mass = c.p_bdc_pa * float(cylinder_volume_m3(geometry, -180.0))
    burned = products(c.air_ratio, c.h_to_c)
    r_air, cv_air_tab = _per_kg(AIR)
    r_b, cv_b_tab = _per_kg(burned)
    mass = mass / (((1 - c.residual_fraction) * r_air + c.residual_fraction * r_b) * c.t_bdc_k)
    fuel = mass * (1 - c.residual_fraction) / (c.air_ratio * c.afr_stoich)
    q_total = fuel * c.lhv_j_per_kg if fired else 0.0
    sp = 2.0 * geometry.stroke_m * c.speed_rpm / 60.0
    s_per_deg = 1.0 / (6.0 * c.speed_rpm)
    bore = geometry.bore_m
    v_ivc = float(cylinder_volume_m3(geometry, -180.0))
    motored = None
    if c.model == "shomate-woschni" and fired:
        motored = simulate(geometry, c, fired=False).pressure_pa

    angles = np.concatenate([phi, half])
    v_all = cylinder_volume_m3(geometry, angles)
    dv_all = cylinder_volume_derivative_m3_per_deg(geometry, angles)
    x_all, dx_all = _wiebe(angles, c)
    if not fired:
        x_all, dx_all = np.zeros_like(x_all), np.zeros_like(dx_all)
    pm_all = None if motored is None else np.interp(angles, phi, motored)

    def rhs(j: int, t: float) -> tuple[float, float]:
        v, dv, xf, dxf = v_all[j], dv_all[j], x_all[j], dx_all[j]
        y = c.residual_fraction + (1 - c.residual_fraction) * xf
        dy = (1 - c.residual_fraction) * dxf
        r = (1 - y) * r_air + y * r_b
        p = mass * r * t / v
        if c.model == "justi-hohenberg":
            lam_v = c.air_ratio / y
            e = 1e-4
            cv = (justi_u(t + 0.05, lam_v) - justi_u(t - 0.05, lam_v)) / 0.1
            # du/dy at constant T through lambda_v = lambda / y
            du_dy = (justi_u(t, c.air_ratio / (y + e)) - justi_u(t, c.air_ratio / (y - e))) / (
                2 * e
            )
            hc = 130.0 * v**-0.06 * (p / 1e5) ** 0.8 * t**-0.4 * (sp + 1.4) ** 0.8
        else:
            cv_a = float(np.interp(t, T_TABLE, cv_air_tab))
            cv_b = float(np.interp(t, T_TABLE, cv_b_tab))
            cv = (1 - y) * cv_a + y * cv_b
            # u_b - u_a at T: the integral of the cv difference from 298.15 K
            du_dy = _du_table(t)
            pm = p if pm_all is None else pm_all[j]
            w = 2.28 * sp + 3.24e-3 * geometry.displacement_m3 * c.t_bdc_k / (
                c.p_bdc_pa * v_ivc
            ) * max(p - pm, 0.0)
            hc = 3.26 * bore**-0.2 * (p / 1e3) ** 0.8 * t**-0.55 * w**0.8
        area = 0.5 * np.pi * bore**2 + 4.0 * v / bore
        qw = c.wall_heat_factor * hc * area * (t - c.wall_temperature_k) * s_per_deg
        dq = q_total * dxf
        dtdphi = (dq - p * dv - qw - mass * du_dy * dy) / (mass * cv)
        wall_rate[0] = qw
        return dtdphi, p

    if c.model == "shomate-woschni":
        diff = cv_b_tab - cv_air_tab
        ref = np.interp(
            298.15, T_TABLE, np.concatenate([[0.0], np.cumsum(0.5 * (diff[1:] + diff[:-1]))])
        )
        du_tab = np.concatenate([[0.0], np.cumsum(0.5 * (diff[1:] + diff[:-1]))]) - ref

        def _du(t: float) -> float:
            return float(np.interp(t, T_TABLE, du_tab))
    else:

        def _du(t: float) -> float:
            return 0.0

    _du_table = _du
    wall_rate = [0.0]
    t = c.t_bdc_k
    temps = np.empty(phi.size)
    press = np.empty(phi.size)
    walls = np.empty(phi.size)
    n = phi.size
    for i in range(n):
        k1, p_i = rhs(i, t)
        temps[i], press[i], walls[i] = t, p_i, wall_rate[0]
        if i == n - 1:
            break
        k2, _ = rhs(n + i, t + 0.5 * h * k1)
        k3, _ = rhs(n + i, t + 0.5 * h * k2)
        k4, _ = rhs(i + 1, t + h * k3)
        t = t + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    x_evo = float(_wiebe(np.array([130.0]), c)[0][0]) if fired else 0.0
    return Run(
        crank_deg=phi,
        pressure_pa=press,
        motored_pressure_pa=press if motored is None else motored,
        temperature_k=temps,
        total_heat_j=q_total,
        burned_heat_j=q_total * x_evo,
        trapped_mass_kg=mass,
        wall_heat_j_per_deg=walls,
    )


def thermal_shock_pa(
    run: Run,
    speed_rpm: float,
    *,
    pa_per_kw: float,
    time_constants_s: tuple[float, ...] = (1.5e-3, 20e-3),
    weights: tuple[float, ...] = (0.5, 0.5),
) -> FloatArray:
    """A pressure sensor's thermal-shock error [Pa] on ``run``'s samples, of a shape unlike the
    synthetic bench's (a single 8 ms lag of the heat-release rate): the response to the heat
    flux into the walls (Rosseel and Sierens model the shock as the diaphragm's response to the
    wall heat flux; here the model's own Hohenberg or Woschni wall heat rate in kW), through a
    sum of first-order lags (a fast one for the diaphragm's front, a slow one for its body:
    1.5 and 20 ms, assumed), -pa_per_kw times the response (linear: the early compression,
    where the gas is colder than the walls, reads high). Zero before the first sample (the
    closed part only: the models have no gas exchange over which it would relax)."""
    if run.wall_heat_j_per_deg is None:
        raise ValueError("the run has no wall heat rate")
    dt = STEP_DEG / (6.0 * speed_rpm)
    x = run.wall_heat_j_per_deg * 6.0 * speed_rpm / 1e3
    out = np.zeros_like(x)
    for tau, w in zip(time_constants_s, weights, strict=True):
        a = 1.0 - np.exp(-dt / tau)
        y = 0.0
        for i, xi in enumerate(x):
            y += a * (xi - y)
            out[i] += w * y
    return -pa_per_kw * out
