"""Synthetic bench signals: the crank motion is consistent (speed is the derivative of the angle,
the ripple has the set amplitude at firing frequency, the inversion reaches the angles) and the
captured cycles vary from cycle to cycle as an engine does (CoV of IMEP 1-3 %)."""

from __future__ import annotations

import numpy as np
import pytest

from pipelines.synthetic.campaign import load_bench_template, template_geometry
from pipelines.synthetic.engine_model import (
    CRANK_STEP_DEG,
    GasExchange,
    full_cycle_grid_deg,
    indicated_mean_effective_pressure_pa,
)
from pipelines.synthetic.operating_point import (
    exhaust_manifold_pressure_pa,
    intake_manifold_pressure_pa,
    solve_operating_point,
)
from pipelines.synthetic.signals import CrankMotion, synthesize_capture


def test_crank_motion_speed_is_the_derivative_and_inverts() -> None:
    m = CrankMotion(1315.0, 100.0, 0.02, 8.0, 0.0015, 0.3, 1.0)
    t = np.arange(0.0, 200 / (2 * 1315.0 / 60.0), 1.0 / 72e3)  # 200 ripple periods
    th = m.angle_deg(t)
    np.testing.assert_allclose(np.gradient(th, t)[1:-1], m.speed_deg_per_s(t)[1:-1], rtol=1e-6)
    assert np.all(np.diff(th) > 0)
    # mean speed is the set speed; the ripple is A of it at twice the revolution frequency
    w = m.speed_deg_per_s(t)
    assert w.mean() == pytest.approx(6 * 1315.0, rel=2e-3)
    spec = np.abs(np.fft.rfft(w - w.mean())) / (w.size / 2)
    f = np.fft.rfftfreq(w.size, 1 / 72e3)
    k = int(np.argmax(spec))
    assert f[k] == pytest.approx(2 * 1315.0 / 60.0, rel=0.01)
    assert spec[k] == pytest.approx(0.02 * 6 * 1315.0, rel=0.02)
    ang = np.arange(th[0] + 1, th[-1] - 1, 0.5)
    for guess in (None, (th, t)):
        tt = m.time_of_angle_s(ang, guess=guess, iterations=5 if guess is None else 2)
        assert np.abs(m.angle_deg(tt) - ang).max() < 1e-8


def test_cov_of_imep_is_one_to_three_percent() -> None:
    template = load_bench_template()
    geometry = template_geometry(template)
    for sr in (0.0, 0.3):
        p_int = intake_manifold_pressure_pa(1690.0, 71.0)
        gx = GasExchange(p_int, exhaust_manifold_pressure_pa(1690.0, 71.0, p_int), 310.0)
        sol = solve_operating_point(geometry, 4, 1690.0, 71.0, sr, gx)
        cap = synthesize_capture(
            geometry, sol, gx, speed_rpm=1690.0, torque_nm=71.0, sampling_frequency_hz=20e3,
            n_cycles=80, index_to_tdc_deg=120.0, pulses_per_rev=360,
            rng=np.random.default_rng(3), lpg_energy_share=sr,
        )  # fmt: skip
        phi = full_cycle_grid_deg(CRANK_STEP_DEG)
        imep = indicated_mean_effective_pressure_pa(
            geometry, phi, cap.cycle_pressure_pa[cap.complete_rows]
        )
        cov = 100 * imep.std(ddof=1) / imep.mean()
        assert 1.0 < cov < 3.0, (sr, cov)
        # the crank angle kept from the sample clock is the motion's at the sample times
        assert np.array_equal(cap.crank_angle_deg(), cap.motion.angle_deg(cap.time_s))
