"""Accuracy of the burn angles, the heat, the IMEP and the combustion events: the analysis
against known burns.

    .venv/bin/python benchmarks/accuracy_burn_angles.py            # the two forward models
    .venv/bin/python benchmarks/accuracy_burn_angles.py --demo     # + the demo's fired measurements

1. The two forward models of tests/pipelines/combustion/forward_models.py (Justi u(T, lambda) +
   Hohenberg; NIST Shomate species + Woschni), a single Wiebe burn and a pilot + main double
   Wiebe (8, 9.5 and 12 % of the fuel 9.5 deg before the main; not 10 %: CA10 then falls on the
   flat cumulative between the pilot and the main burn, 26 deg per %-point of the burned
   fraction, where a 0.1 % error of the heat moves it by the dwell, 3.5-4 deg; 9.5 %: 2 deg per
   %-point), lambda 1.3/2/3/4 x 1,000/2,500/4,000 rpm:
   the largest |error| of CA10, CA50, CA90 [deg], of the heat [%] and of the gross IMEP [%]
   (against the forward model's own p dV), for the fuel burn (the reported columns) and for the
   constant-gamma Eq. 17 net analysis (``*_net_*``), and the SOC errors [deg] (signed: the range
   min..max over the grid) of the first event (``soc_deg`` against the pilot's or the only
   start) and of the main combustion (``soc_main_deg`` against the main Wiebe's start; the net
   analysis has no main SOC column).
2. ``--demo``: ``cyclebench demo`` into a temporary folder (or ``--warehouse``/``--landing`` of an
   existing demo run), then every fired measurement's ``combustion_metrics`` against the truth
   the synthetic bench wrote (``truth_cycles.parquet``: the mean gross heat release; its burn
   angles by the first crossing of 10/50/90 % of its integral; SOC against the first event's
   start, ``soc_truth_deg`` of truth.toml (the pilot's), and against the main's,
   ``soc_main_truth_deg``; IMEP, NOx and CO [g/kWh] against the truth's mean cycle and logs;
   the IMEP error split (benchmarks/accuracy_imep.py) into ``dimep_sensor_pct`` (the bench's
   sensor: gain, thermal shock, drift), ``dimep_tdc_pct`` (the analysis's TDC) and
   ``dimep_rest_pct``;
   ``dca10_per_pct``: the truth's dCA10/dx [deg per %-point of the burned fraction], how far a
   1 %-point error of the normalised cumulative moves CA10 there (its conditioning).

3. ``--calibration``: the wall heat calibrated on the motored cycle
   (pipelines/combustion/wall_calibration.py) on the two forward models with walls losing 1.0 x
   and 1.5 x their correlation (at 450 and 400 K), each analysed with either correlation: the
   fitted scale and wall temperature, and the fired heat's error without and with the scale.

The loss angle the analysis estimates from the motored recordings, against each truth, is
printed by benchmarks/accuracy_loss_angle.py.

Prints tables; not a test (the tests hold the goals on a smaller grid).
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np
import polars as pl

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipelines.combustion.heat_release import HeatReleaseConfig  # noqa: E402
from pipelines.combustion.metrics import cycle_metrics  # noqa: E402
from pipelines.combustion.wall_calibration import motored_wall_heat_scale  # noqa: E402
from pipelines.core.gas_properties import charge_properties  # noqa: E402
from pipelines.core.geometry import CylinderGeometry, cylinder_volume_m3  # noqa: E402
from tests.pipelines.combustion import forward_models as fm  # noqa: E402

AJM = CylinderGeometry.from_mm(79.5, 95.5, 144.0, 18.0)
WALL = {"justi-hohenberg": "hohenberg", "shomate-woschni": "woschni"}


def _gross_imep_truth_bar(run: fm.Run) -> float:
    """The forward model's own gross work, the trapezoid of p dV over its samples."""
    v = cylinder_volume_m3(AJM, run.crank_deg)
    return float(np.trapezoid(run.pressure_pa, v)) / AJM.displacement_m3 / 1e5


def forward_model_grid() -> None:
    print("forward models: max |error| over lambda 1.3/2/3/4 x 1000/2500/4000 rpm")
    print(f"{'model':16s} {'pilot':>5s} {'analysis':10s} {'CA10':>6s} {'CA50':>6s} {'CA90':>6s}"
          f" {'heat %':>7s} {'IMEP %':>7s} {'SOC min..max':>13s} {'SOC main min..max':>18s}"
          f" {'loss angle':>10s}")  # fmt: skip
    for model, wall in WALL.items():
        for pilot in (0.0, 0.08, 0.095, 0.12):
            errs: dict[str, list[np.ndarray]] = {"fuel burn": [], "net": []}
            socs: dict[str, list[tuple[float, float]]] = {"fuel burn": [], "net": []}
            for lam in (1.3, 2.0, 3.0, 4.0):
                for rpm in (1000.0, 2500.0, 4000.0):
                    c = fm.Case(model, lam, rpm, pilot_fraction=pilot)
                    run = fm.simulate(AJM, c)
                    i = int(np.searchsorted(run.crank_deg, -140.0))
                    cfg = HeatReleaseConfig(
                        wall_heat=wall, ivc_temperature_k=float(run.temperature_k[i])
                    )  # type: ignore[arg-type]
                    m = cycle_metrics(
                        run.crank_deg, run.pressure_pa, AJM, speed_rpm=rpm, config=cfg,
                        motored_pressure_pa=run.motored_pressure_pa,
                        charge=charge_properties(lam, c.h_to_c, 0.0, c.residual_fraction),
                    )  # fmt: skip
                    truth = [c.truth_deg(f) for f in (0.1, 0.5, 0.9)]
                    imep = float(m["imep_gross_bar"]) / _gross_imep_truth_bar(run) - 1.0
                    for key, sfx in (("fuel burn", ""), ("net", "_net")):
                        ca = [float(m[f"ca{k}{sfx}_deg"]) for k in (10, 50, 90)]
                        heat = float(m[f"total_hr{sfx}_j"]) / run.burned_heat_j - 1.0
                        errs[key].append(
                            np.array([*np.subtract(ca, truth), 100.0 * heat, 100.0 * imep])
                        )
                        main = float(m["soc_main_deg"]) - c.start_deg if not sfx else np.nan
                        socs[key].append((float(m[f"soc{sfx}_deg"]) - c.first_start_deg, main))
            for key, rows in errs.items():
                mx = np.max(np.abs(np.array(rows)), axis=0)
                sc = np.array(socs[key])
                main = (f"{sc[:, 1].min():11.2f}..{sc[:, 1].max():5.2f}" if key == "fuel burn"
                        else f"{'-':>18s}")  # fmt: skip
                print(f"{model:16s} {pilot:5.3f} {key:10s} {mx[0]:6.2f} {mx[1]:6.2f} {mx[2]:6.2f}"
                      f" {mx[3]:7.2f} {mx[4]:7.3f} {sc[:, 0].min():6.2f}..{sc[:, 0].max():5.2f} "
                      f"{main} {'n/a':>10s}")  # fmt: skip


def calibration_grid() -> None:
    print("motored wall-heat calibration: forward-model engine x analysis correlation")
    for model in WALL:
        for wall in ("hohenberg", "woschni"):
            for factor, t_wall in ((1.0, 450.0), (1.5, 400.0)):
                for lam, rpm in ((1.3, 1000.0), (3.0, 2500.0), (4.0, 1000.0)):
                    c = fm.Case(model, lam, rpm, wall_heat_factor=factor, wall_temperature_k=t_wall)
                    mot = fm.simulate(AJM, c, fired=False)
                    run = fm.simulate(AJM, c)
                    i = int(np.searchsorted(mot.crank_deg, -140.0))
                    charge = charge_properties(lam, c.h_to_c, 0.0, c.residual_fraction)
                    cfg = HeatReleaseConfig(
                        wall_heat=wall, ivc_temperature_k=float(mot.temperature_k[i])
                    )  # type: ignore[arg-type]
                    cal = motored_wall_heat_scale(
                        mot.crank_deg, mot.pressure_pa, AJM, speed_rpm=rpm,
                        intake_temperature_k=300.0, config=cfg, charge=charge,
                    )  # fmt: skip
                    cfg = HeatReleaseConfig(
                        wall_heat=wall, ivc_temperature_k=float(run.temperature_k[i])
                    )  # type: ignore[arg-type]
                    err = []
                    for scale in (1.0, cal.scale):
                        m = cycle_metrics(
                            run.crank_deg, run.pressure_pa, AJM, speed_rpm=rpm,
                            config=dataclasses.replace(cfg, wall_heat_scale=scale),
                            motored_pressure_pa=run.motored_pressure_pa, charge=charge,
                        )  # fmt: skip
                        err.append(100.0 * (float(m["total_hr_j"]) / run.burned_heat_j - 1.0))
                    print(f"{model:16s} x{factor:.1f} {t_wall:.0f} K | {wall:9s} lambda {lam:.1f}"
                          f" {rpm:5.0f} rpm: scale {cal.scale:5.3f}, T_w {cal.wall_temperature_k:4.0f}"
                          f" K; heat {err[0]:+6.2f} % -> {err[1]:+6.2f} %")  # fmt: skip


def _truth_angles(crank: np.ndarray, hrr: np.ndarray) -> tuple[list[float], float, float]:
    """The truth's CA10/50/90, its heat, and dCA10/dx [deg per %-point of the burned fraction]
    (central difference over x 0.099..0.101: how far a 1 %-point error of the normalised
    cumulative moves CA10; large where CA10 sits on the flat between a pilot and the main)."""
    h = float(crank[1] - crank[0])
    cum = np.concatenate([[0.0], np.cumsum(0.5 * h * (hrr[1:] + hrr[:-1]))])
    total = float(cum[-1])
    ca = [float(np.interp(f * total, cum, crank)) for f in (0.1, 0.5, 0.9)]
    slope = float(np.interp(0.101 * total, cum, crank) - np.interp(0.099 * total, cum, crank))
    return ca, total, slope / 0.2


def _g_per_kwh(tm: dict, species: str) -> float:
    """The truth's engine-out NOx (as NO2) or CO [g/kWh] from its dry ppm and molar flow."""
    molar = {"nox": 46.0055, "co": 28.010}[species]
    kw = 2.0 * np.pi * tm["torque_nm"] * tm["speed_mean_rpm"] / 60.0 / 1e3
    if not kw > 0.0:  # idle: no brake work, no g/kWh
        return float("nan")
    return tm[f"{species}_ppm"] * 1e-6 * tm["exhaust_dry_mol_per_s"] * molar * 3600.0 / kw


def demo(warehouse: Path | None, landing: Path | None) -> None:
    tmp = None
    if warehouse is None or landing is None:
        tmp = tempfile.TemporaryDirectory(prefix="burn-demo-")
        warehouse, landing = Path(tmp.name) / "warehouse", Path(tmp.name) / "landing"
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "cyclebench.cli", "demo", "--warehouse", str(warehouse),
             "--landing", str(landing)],
            cwd=ROOT, check=True, capture_output=True, text=True,
        )  # fmt: skip
        print(f"cyclebench demo: {time.perf_counter() - t0:.0f} s wall")
    from assets.storage.views import connect_read_only

    con = connect_read_only(str(warehouse))
    rows = con.sql(
        "SELECT campaign, measurement, ca10_deg, ca50_deg, ca90_deg, total_hr_j, ca10_net_deg, "
        "ca50_net_deg, ca90_net_deg, total_hr_net_j, lambda_analysis, lambda_analysis_source, "
        "soc_deg, soc_net_deg, ignition_delay_deg, soc_main_deg, n_combustion_events, "
        "imep_net_bar "
        "FROM combustion_metrics WHERE mode = 'fired' ORDER BY measurement"
    ).pl()
    em = {
        r["measurement"]: r
        for r in con.sql("SELECT measurement, nox_g_per_kwh, co_g_per_kwh FROM emissions")
        .pl()
        .iter_rows(named=True)
    }
    out = []
    for r in rows.iter_rows(named=True):
        (folder,) = [p for p in Path(landing).rglob("truth_cycles.parquet")
                     if p.parent.name == r["campaign"]] or list(Path(landing).rglob("truth_cycles.parquet"))[:1]  # fmt: skip
        t = pl.read_parquet(folder).filter(pl.col("measurement") == r["measurement"])
        tm = tomllib.loads((folder.parent / "truth.toml").read_text())["measurements"]
        tm = tm[r["measurement"]]
        ca_t, q_t, slope = _truth_angles(
            t["crank_deg"].to_numpy(), t["gross_hrr_j_per_deg"].to_numpy()
        )
        out.append({
            "measurement": r["measurement"],
            "dca10": r["ca10_deg"] - ca_t[0], "dca10_per_pct": slope,
            "dca50": r["ca50_deg"] - ca_t[1],
            "dca90": r["ca90_deg"] - ca_t[2], "dheat_pct": 100 * (r["total_hr_j"] / q_t - 1),
            "dca10_net": r["ca10_net_deg"] - ca_t[0], "dca50_net": r["ca50_net_deg"] - ca_t[1],
            "dca90_net": r["ca90_net_deg"] - ca_t[2],
            "dheat_net_pct": 100 * (r["total_hr_net_j"] / q_t - 1),
            "dsoc": r["soc_deg"] - tm["soc_truth_deg"],
            "dsoc_main": r["soc_main_deg"] - tm["soc_main_truth_deg"],
            "n_events": r["n_combustion_events"],
            "dsoc_net": r["soc_net_deg"] - tm["soc_truth_deg"],
            "dign_delay": r["ignition_delay_deg"] - tm.get("ignition_delay_deg", np.nan),
            "dimep_pct": 100 * (r["imep_net_bar"] / tm["imep_net_bar"] - 1),
            "dnox_pct": 100 * (em[r["measurement"]]["nox_g_per_kwh"] / _g_per_kwh(tm, "nox") - 1),
            "dco_pct": 100 * (em[r["measurement"]]["co_g_per_kwh"] / _g_per_kwh(tm, "co") - 1),
            "lambda": r["lambda_analysis"], "source": r["lambda_analysis_source"],
        })  # fmt: skip
    frame = pl.DataFrame(out)
    # the IMEP error's parts (benchmarks/accuracy_imep.py): the bench's sensor (gain, thermal
    # shock, drift, from its truth) and the analysis's TDC; ``dimep_rest_pct`` what is left
    from benchmarks.accuracy_imep import decompose

    parts = decompose(Path(warehouse), Path(landing)).select(
        "measurement",
        dimep_sensor_pct=pl.col("gain") + pl.col("shock") + pl.col("drift"),
        dimep_tdc_pct=pl.col("tdc"),
        dimep_rest_pct=pl.col("rest"),
    )
    frame = frame.join(parts, on="measurement", how="left")
    with pl.Config(tbl_rows=60, tbl_cols=20, float_precision=2, tbl_width_chars=250):
        print(frame)
    num = frame.select(pl.exclude("measurement", "source", "lambda", "n_events", "dca10_per_pct"))
    print(f"{frame.height} fired measurements; max |error|:")
    with pl.Config(tbl_cols=20, float_precision=2, tbl_width_chars=200):
        print(num.select(pl.all().abs().max()))
        print("SOC and ignition delay errors [deg], signed (late > 0): min, max")
        print(frame.select(
            [pl.concat_list(pl.col(c).min(), pl.col(c).max()).alias(c)
             for c in ("dsoc", "dsoc_main", "dsoc_net", "dign_delay")]
        ))  # fmt: skip
    if tmp is not None:
        tmp.cleanup()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--demo", action="store_true", help="also the demo's fired measurements")
    ap.add_argument("--warehouse", type=Path, help="an existing demo warehouse")
    ap.add_argument("--landing", type=Path, help="its landing folder")
    ap.add_argument("--skip-models", action="store_true")
    ap.add_argument("--calibration", action="store_true", help="the motored wall-heat calibration")
    args = ap.parse_args(argv)
    if not args.skip_models:
        forward_model_grid()
    if args.calibration:
        calibration_grid()
    if args.demo:
        demo(args.warehouse, args.landing)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
