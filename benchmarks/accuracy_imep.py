"""The demo's net IMEP against the synthetic bench's truth, decomposed into its causes.

    .venv/bin/python benchmarks/accuracy_imep.py --warehouse W --landing L   # an existing demo
    .venv/bin/python benchmarks/accuracy_imep.py                            # runs the demo first

The net IMEP is linear in the pressure and blind to a constant offset (the closed integral of
dV is zero), so the sensor's errors add up exactly, measurement by measurement, from what the
bench wrote (truth.toml, truth_cycles.parquet), each as % of the truth's IMEP:

- ``gain``: the sensor's gain error g (``sensor_gain_error_pct``): + g;
- ``shock``: the closed integral of the mean thermal-shock error (``sensor_thermal_shock_bar``
  of truth_cycles.parquet) over dV;
- ``drift``: the charge amplifier's drift within one cycle, d t(phi) with t = phi / (6 N): the
  per-cycle pegging removes its level, not its slope;
- ``tdc``: the analysis's TDC against the bench's (``index_to_tdc_deg`` of truth.toml against
  motored_tdc's), the truth's mean pressure shifted by the difference;
- ``rest``: what is left (analysis - truth - the four above): the crank-angle resolution
  (resampling the time-domain capture on the 0.1 deg grid), the noise and the ADC, which cycles
  were averaged.

``analysis_own``: the analysis's IMEP recomputed from its own mean pegged pressure
(pressure_cycles), a check of the definition (the periodic trapezoid over -360..360 deg, the
truth's too). The truth IMEP is the same closed integral of the bench's mean cylinder pressure
(after blow-by: the pressure the sensor sees), over the same complete cycles.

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

from pipelines.combustion.metrics import imep_bar  # noqa: E402
from pipelines.core.geometry import CylinderGeometry  # noqa: E402

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)


def _imep(phi: np.ndarray, p_bar: np.ndarray) -> float:
    return float(imep_bar(phi, np.asarray(p_bar) * 1e5, AJM))


def _shifted(phi: np.ndarray, p: np.ndarray, shift_deg: float) -> np.ndarray:
    """p(phi + shift) on the periodic 720 deg grid."""
    return np.interp(phi + shift_deg, phi, p, period=720.0)


def decompose(warehouse: Path, landing: Path) -> pl.DataFrame:
    def table(asset: str) -> pl.DataFrame:
        files = sorted((Path(warehouse) / asset).glob("campaign=*/measurement=*/data.parquet"))
        return pl.concat([pl.read_parquet(f) for f in files], how="diagonal_relaxed")

    metrics = table("combustion_metrics").filter(pl.col("mode") == "fired").sort("measurement")
    tdc = table("motored_tdc")
    pcyc = table("pressure_cycles").sort("measurement", "crank_deg")
    (truth_file,) = list(Path(landing).rglob("truth_cycles.parquet"))[:1]
    cycles = pl.read_parquet(truth_file)
    truth = tomllib.loads((truth_file.parent / "truth.toml").read_text())
    tm_all = truth["measurements"]
    tdc_truth = float(truth.get("campaign", {}).get("index_to_tdc_deg", np.nan))
    if not np.isfinite(tdc_truth):
        tdc_truth = float(next(v for k, v in _flat(truth) if k == "index_to_tdc_deg"))
    tdc_analysis = float(tdc["index_to_tdc_deg"].drop_nulls().median())
    rows = []
    for r in metrics.iter_rows(named=True):
        name = r["measurement"]
        t = cycles.filter(pl.col("measurement") == name).sort("crank_deg")
        tm = tm_all[name]
        phi = t["crank_deg"].to_numpy()
        p_true = t["pressure_bar"].to_numpy()
        truth_imep = float(tm["imep_net_bar"])
        shock = t["sensor_thermal_shock_bar"].to_numpy()
        rpm = float(tm["speed_mean_rpm"])
        drift = float(tm.get("charge_amplifier_drift_bar_per_s", 0.0)) * phi / (6.0 * rpm)
        # analysis TDC later than the truth's by d: its phi reads the truth's phi + d
        d_tdc = tdc_analysis - tdc_truth
        a = pcyc.filter(pl.col("measurement") == name)
        own = _imep(a["crank_deg"].to_numpy(), a["pressure_bar"].to_numpy())
        terms = {
            "gain": 100.0 * float(tm.get("sensor_gain_error_pct", 0.0)) / 100.0,
            "shock": 100.0 * _imep(phi, shock) / truth_imep,
            "drift": 100.0 * _imep(phi, drift) / truth_imep,
            "tdc": 100.0 * (_imep(phi, _shifted(phi, p_true, d_tdc)) / truth_imep - 1.0),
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
        })  # fmt: skip
    print(f"TDC: analysis {tdc_analysis:.3f} deg after the index, bench {tdc_truth:.3f} deg")
    return pl.DataFrame(rows)


def _flat(d: dict, prefix: str = ""):  # type: ignore[no-untyped-def]
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _flat(v, prefix + k + ".")
        else:
            yield k, v


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--warehouse", type=Path)
    ap.add_argument("--landing", type=Path)
    args = ap.parse_args(argv)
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
    with pl.Config(tbl_rows=80, tbl_cols=20, float_precision=2, tbl_width_chars=250):
        print(frame)
        print("max |error| [%]:")
        print(frame.select(pl.exclude("measurement", "n_cycles", "n_truth")).select(
            pl.all().abs().max()
        ))  # fmt: skip
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
