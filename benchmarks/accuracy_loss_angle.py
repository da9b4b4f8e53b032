"""Accuracy of the thermodynamic loss angle estimated from a motored recording
(pipelines.bench.loss_angle, docs/method.md §5.2) against known truths.

    .venv/bin/python benchmarks/accuracy_loss_angle.py            # the two forward models
    .venv/bin/python benchmarks/accuracy_loss_angle.py --bench    # + the synthetic bench

1. The two forward models of tests/pipelines/combustion/forward_models.py (Justi u(T, lambda) +
   Hohenberg at 450 K; NIST Shomate species + Woschni), motored, 1,000/2,500/4,000 rpm x BDC
   pressure 1.0/1.6 bar: the true loss angle (the parabola vertex of the model's peak; its TDC is
   0) and the estimate's error.
2. ``--bench``: the demo's synthetic campaign (seed 0, Table 4's OPs, DF100 only, 160 cycles, its
   sensor errors, no loss angle written) into a temporary folder, then each motored recording
   through the pipeline's ``tdc_from_motored_capture``: its loss angle and TDC against truth.toml.

Prints a table; not a test (the tests hold the 0.2 deg goal on fewer cases).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipelines.bench.loss_angle import _peak_deg, estimate_loss_angle  # noqa: E402
from pipelines.core.geometry import CylinderGeometry  # noqa: E402
from tests.pipelines.combustion import forward_models as fm  # noqa: E402

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)


def forward_models() -> None:
    print("model            rpm   p_bdc  truth  estimate  error [deg]")
    worst = 0.0
    for model in ("justi-hohenberg", "shomate-woschni"):
        for rpm in (1000.0, 2500.0, 4000.0):
            for p_bdc in (1.0e5, 1.6e5):
                c = fm.Case(model=model, air_ratio=2.0, speed_rpm=rpm, p_bdc_pa=p_bdc)
                run = fm.simulate(AJM, c, fired=False)
                near = np.abs(run.crank_deg) <= 40.0
                true = -_peak_deg(run.crank_deg, run.pressure_pa, 1.0)
                est = estimate_loss_angle(
                    run.crank_deg[near], run.pressure_pa[near], AJM, speed_rpm=rpm,
                    trapped_mass_kg=run.trapped_mass_kg,
                ).loss_angle_deg  # fmt: skip
                worst = max(worst, abs(est - true))
                print(
                    f"{model:15s} {rpm:5.0f} {p_bdc / 1e5:5.1f} {true:6.3f} {est:8.3f} "
                    f"{est - true:+8.3f}"
                )
    print(f"largest |error| {worst:.3f} deg (goal 0.2)")


def bench() -> None:
    from pipelines.bench.config import CrankAngleConfig
    from pipelines.bench.contract import read_campaign, read_measurement
    from pipelines.bench.readers import read_pressure_capture
    from pipelines.bench.tdc import combine_tdc_estimates, tdc_from_motored_capture
    from pipelines.synthetic.campaign import (
        paper_operating_points,
        read_truth,
        write_synthetic_campaign,
    )

    with tempfile.TemporaryDirectory() as tmp:
        camp_dir = write_synthetic_campaign(
            Path(tmp), paper_operating_points(), fuels=("DF100",), seed=0, n_cycles=160
        )
        truth = read_truth(camp_dir)
        camp = read_campaign(camp_dir)
        assert camp.loss_angle_deg is None
        print("\nrecording        truth  estimate  error [deg]")
        estimates = []
        for name in sorted(m for m in truth["measurements"] if m.startswith("motored")):
            m = read_measurement(camp_dir / name, camp)
            est = tdc_from_motored_capture(
                read_pressure_capture(m, camp), m, camp, config=CrankAngleConfig()
            )
            estimates.append(est)
            t = truth["measurements"][name]["loss_angle_truth_deg"]
            print(f"{name:15s} {t:6.3f} {est.loss_angle_deg:8.3f} {est.loss_angle_deg - t:+8.3f}")
        offset = combine_tdc_estimates(estimates)
        true = truth["campaign"]["index_to_tdc_deg"] % 360.0
        print(f"campaign TDC error {(offset - true + 180.0) % 360.0 - 180.0:+.3f} deg")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench", action="store_true", help="also the synthetic bench's campaign")
    args = ap.parse_args(argv)
    forward_models()
    if args.bench:
        bench()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
