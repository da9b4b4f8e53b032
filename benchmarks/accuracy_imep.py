"""The demo's net IMEP against the synthetic bench's truth, decomposed into its causes.

    .venv/bin/python benchmarks/accuracy_imep.py --warehouse W --landing L   # an existing demo
    .venv/bin/python benchmarks/accuracy_imep.py                            # runs the demo first

The net IMEP is linear in the pressure and blind to a constant offset (the closed integral of
dV is zero), so the sensor's errors add up exactly, measurement by measurement, from what the
bench wrote (truth.toml, truth_cycles.parquet), each as % of the truth's IMEP:

- ``gain``: the sensor's gain error g (``sensor_gain_error_pct``): + g;
- ``shock``: the closed integral of the mean thermal-shock error (``sensor_thermal_shock_bar``
  of truth_cycles.parquet) over dV;
- ``drift``: the charge amplifier's drift within one cycle, d t(phi) with t = phi / (6 N), as
  far as the analysis leaves it: the per-cycle pegging removes its level, and the drift
  compensation (``CrankAngleConfig.drift_compensation``, "linear" by default) its slope, the
  offsets' trend along the capture (``pipelines.bench.cycles.drift_ramp_bar``), so nothing
  with the default; the whole ramp with "none";
- ``tdc``: the analysis's TDC against the bench's (``index_to_tdc_deg`` of truth.toml against
  the ``tdc_offset_deg`` pressure_cycles used: time-domain captures, as the demo's), the truth's
  mean pressure shifted by the difference (``tdc_error_deg``);
- ``rest``: what is left (analysis - truth - the four above): the crank-angle resolution
  (resampling the time-domain capture on the 0.1 deg grid), the noise and the ADC, which cycles
  were averaged.

``analysis_own``: the analysis's IMEP recomputed from its own mean pegged pressure
(pressure_cycles), a check of the definition (the periodic trapezoid over -360..360 deg, the
truth's too). The truth IMEP is the same closed integral of the bench's mean cylinder pressure
(after blow-by: the pressure the sensor sees), over the same complete cycles.

The thermal shock, what a lab could correct: a one-point characterisation of the sensor against a
cooled reference sensor at one OP (sensor makers state their thermal-shock figure at one
reference speed and IMEP; 1500 rpm and 9 bar assumed here), Delta IMEP_ref [%], applied to every
OP as the same relative error. ``shock_1pt``:
the shock's part left after that correction, with the demo's measurement nearest 1500 rpm / 9 bar
(by the analysis's own speed and IMEP) as the reference and its truth as the lab's figure;
``error_1pt``: the IMEP error after it.

``--models``: the same one-point rule on the forward models of
tests/pipelines/combustion/forward_models.py (gross IMEP, -180..180 deg), with two shapes of
shock: the bench's (an 8 ms lag of the heat-release rate, pipelines/synthetic/sensors.py) and
one unlike it (forward_models.thermal_shock_pa: the wall heat flux through a 1.5 + 20 ms pair of
lags), each scaled to 0.2 bar at the reference case's peak (lambda 2, 2500 rpm): the shock's
Delta IMEP per case and what the one-point correction leaves.

Prints one row per fired measurement and the largest |error| with and without the thermal shock.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

import numpy as np
import polars as pl

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipelines.bench.config import CrankAngleConfig  # noqa: E402
from pipelines.bench.contract import read_campaign  # noqa: E402
from pipelines.combustion.metrics import imep_bar  # noqa: E402
from pipelines.core.geometry import CylinderGeometry  # noqa: E402

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)


def _imep(phi: np.ndarray, p_bar: np.ndarray, geometry: CylinderGeometry = AJM) -> float:
    return float(imep_bar(phi, np.asarray(p_bar) * 1e5, geometry))


def _shifted(phi: np.ndarray, p: np.ndarray, shift_deg: float) -> np.ndarray:
    """p(phi + shift) on the periodic 720 deg grid."""
    return np.interp(phi + shift_deg, phi, p, period=720.0)


def decompose(warehouse: Path, landing: Path) -> pl.DataFrame:
    def table(asset: str) -> pl.DataFrame:
        files = sorted((Path(warehouse) / asset).glob("campaign=*/measurement=*/data.parquet"))
        return pl.concat([pl.read_parquet(f) for f in files], how="diagonal_relaxed")

    metrics = table("combustion_metrics").filter(pl.col("mode") == "fired").sort("measurement")
    pcyc = table("pressure_cycles").sort("campaign", "measurement", "crank_deg")
    truths = {p.parent.name: p for p in Path(landing).rglob("truth_cycles.parquet")}
    loaded: dict[str, tuple[pl.DataFrame, dict, CylinderGeometry]] = {}
    rows = []
    for r in metrics.iter_rows(named=True):
        name, campaign = r["measurement"], r["campaign"]
        if campaign not in truths:
            continue  # not a synthetic campaign: no truth
        if campaign not in loaded:
            f = truths[campaign]
            loaded[campaign] = (
                pl.read_parquet(f),
                tomllib.loads((f.parent / "truth.toml").read_text()),
                read_campaign(f.parent).geometry,
            )
        cycles, truth, geo = loaded[campaign]
        t = cycles.filter(pl.col("measurement") == name).sort("crank_deg")
        tm = truth["measurements"][name]
        phi = t["crank_deg"].to_numpy()
        p_true = t["pressure_bar"].to_numpy()
        truth_imep = float(tm["imep_net_bar"])
        shock = t["sensor_thermal_shock_bar"].to_numpy()
        rpm = float(tm["speed_mean_rpm"])
        drift = float(tm.get("charge_amplifier_drift_bar_per_s", 0.0)) * phi / (6.0 * rpm)
        if CrankAngleConfig().drift_compensation == "linear":  # the demo's, the default
            drift = np.zeros_like(drift)  # its trend is taken out within each cycle
        a = pcyc.filter((pl.col("campaign") == campaign) & (pl.col("measurement") == name))
        # the index-to-TDC angle the analysis used (time-domain captures) against the bench's:
        # a TDC later by d reads the truth's pressure at phi + d
        d_tdc = float(a["tdc_offset_deg"][0]) - float(truth["campaign"]["index_to_tdc_deg"])
        a = pcyc.filter(pl.col("measurement") == name)
        own = _imep(a["crank_deg"].to_numpy(), a["pressure_bar"].to_numpy(), geo)
        terms = {
            "gain": 100.0 * float(tm.get("sensor_gain_error_pct", 0.0)) / 100.0,
            "shock": 100.0 * _imep(phi, shock, geo) / truth_imep,
            "drift": 100.0 * _imep(phi, drift, geo) / truth_imep,
            "tdc": 100.0 * (_imep(phi, _shifted(phi, p_true, d_tdc), geo) / truth_imep - 1.0),
        }
        total = 100.0 * (r["imep_net_bar"] / truth_imep - 1.0)
        rows.append({
            "measurement": name, "rpm": rpm, "imep_truth_bar": truth_imep,
            "thermal_shock_peak_bar": float(tm.get("thermal_shock_peak_bar", 0.0)),
            "error_pct": total, **terms,
            "rest": total - sum(terms.values()),
            "without_shock": total - terms["shock"],
            "analysis_own_pct": 100.0 * (own / r["imep_net_bar"] - 1.0),
            "n_cycles": int(a["n_cycles"][0]), "n_truth": int(tm.get("n_complete_cycles", -1)),
            "tdc_error_deg": d_tdc,
        })  # fmt: skip
    frame = pl.DataFrame(rows)
    analysis = metrics.select("measurement", "imep_net_bar", "speed_rpm")
    ref = analysis.sort(
        (pl.col("speed_rpm") / 1500.0 - 1.0) ** 2 + (pl.col("imep_net_bar") / 9.0 - 1.0) ** 2
    )["measurement"][0]
    ref_pct = float(frame.filter(pl.col("measurement") == ref)["shock"][0])
    print(f"one-point thermal-shock reference: {ref} (truth {ref_pct:+.2f} % of IMEP)")
    return frame.with_columns(
        shock_1pt=pl.col("shock") - ref_pct,
        error_1pt=pl.col("error_pct") - ref_pct,
        without_tdc=pl.col("error_pct") - pl.col("tdc"),
        without_tdc_1pt=pl.col("error_pct") - pl.col("tdc") - ref_pct,
    )


def forward_models() -> None:
    """The one-point thermal-shock correction on the forward models (see the module docstring)."""
    from pipelines.core.geometry import cylinder_volume_m3
    from pipelines.synthetic.sensors import THERMAL_SHOCK_TIME_CONSTANT_S, SensorErrors
    from pipelines.synthetic.sensors import thermal_shock_bar as bench_shock_bar
    from tests.pipelines.combustion import forward_models as fm

    def gross(run: fm.Run, p: np.ndarray) -> float:
        return float(np.trapezoid(p, cylinder_volume_m3(AJM, run.crank_deg)))

    unit = SensorErrors(0.0, 1.0, THERMAL_SHOCK_TIME_CONSTANT_S, 0.0)
    shapes = {
        "bench (HRR, 8 ms)": lambda run, c: (
            1e5
            * bench_shock_bar(
                run.total_heat_j * fm._wiebe(run.crank_deg, c)[1], fm.STEP_DEG, c.speed_rpm, unit
            )[0]
        ),
        "wall flux, 1.5+20 ms": lambda run, c: fm.thermal_shock_pa(run, c.speed_rpm, pa_per_kw=1.0),
    }
    print("forward models: the shock's Delta IMEP (gross) [%] and what a one-point correction at")
    print("lambda 2, 2500 rpm leaves; each shape scaled to a 0.2 bar peak there")
    for model in ("justi-hohenberg", "shomate-woschni"):
        runs = {}
        for lam in (1.3, 2.0, 3.0, 4.0):
            for rpm in (1000.0, 2500.0, 4000.0):
                c = fm.Case(model, lam, rpm)
                runs[(lam, rpm)] = (c, fm.simulate(AJM, c))
        for shape, fn in shapes.items():
            c_ref, run_ref = runs[(2.0, 2500.0)]
            e_ref = fn(run_ref, c_ref)
            scale = 0.2e5 / float(np.max(np.abs(e_ref)))
            ref_pct = 100.0 * gross(run_ref, scale * e_ref) / gross(run_ref, run_ref.pressure_pa)
            cells = []
            for (lam, rpm), (c, run) in runs.items():
                pct = 100.0 * gross(run, scale * fn(run, c)) / gross(run, run.pressure_pa)
                cells.append((lam, rpm, pct, pct - ref_pct))
            arr = np.array([x[2:] for x in cells])
            print(f"{model:16s} {shape:22s} ref {ref_pct:+.2f} %: shock {arr[:, 0].min():+.2f}.."
                  f"{arr[:, 0].max():+.2f} %, left after the correction "
                  f"{arr[:, 1].min():+.2f}..{arr[:, 1].max():+.2f} %")  # fmt: skip
            for lam, rpm, pct, left in cells:
                print(
                    f"    lambda {lam:.1f} {rpm:5.0f} rpm: shock {pct:+.2f} %, left {left:+.2f} %"
                )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--warehouse", type=Path)
    ap.add_argument("--landing", type=Path)
    ap.add_argument("--models", action="store_true", help="the forward models (no demo)")
    args = ap.parse_args(argv)
    if args.models:
        forward_models()
        return 0
    tmp = None
    if args.warehouse is None or args.landing is None:
        tmp = tempfile.TemporaryDirectory(prefix="imep-demo-")
        args.warehouse, args.landing = Path(tmp.name) / "warehouse", Path(tmp.name) / "landing"
        subprocess.run(
            [sys.executable, "-m", "cyclebench.cli", "demo", "--warehouse", str(args.warehouse),
             "--landing", str(args.landing)],
            cwd=ROOT, check=True, capture_output=True, text=True,
        )  # fmt: skip
    frame = decompose(args.warehouse, args.landing)
    with pl.Config(tbl_rows=80, tbl_cols=24, float_precision=2, tbl_width_chars=250):
        print(frame)
        print("max |error| [%]:")
        print(frame.select(pl.exclude("measurement", "n_cycles", "n_truth", "tdc_error_deg")).select(
            pl.all().abs().max()
        ))  # fmt: skip
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
