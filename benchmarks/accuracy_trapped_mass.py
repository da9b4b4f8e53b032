"""Accuracy of the trapped mass and IVC temperature from the logged air flow:
every fired measurement of a demo warehouse against the synthetic bench's truth.

    .venv/bin/python benchmarks/accuracy_trapped_mass.py --warehouse WH --landing LANDING

(``cyclebench demo --warehouse WH --landing LANDING`` first.) The truth: ``truth.toml``
``trapped_mass_kg`` (what the forward model burned) and its IVC state at the bench's IVC
(-146 deg), carried to the analysis's IVC (-140 deg) along the true mean pressure
(``truth_cycles.parquet``): T(-140) = T_ivc p(-140) V(-140) / (p_ivc V(-146)). Prints a table and
the largest errors; not a test (tests/assets/test_trapped_mass_round_trip.py holds the goals).
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path

import polars as pl

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from assets.storage.views import connect_read_only  # noqa: E402
from pipelines.bench.contract import read_campaign  # noqa: E402
from pipelines.core.geometry import cylinder_volume_m3  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warehouse", type=Path, required=True)
    ap.add_argument("--landing", type=Path, required=True)
    args = ap.parse_args(argv)
    con = connect_read_only(str(args.warehouse))
    rows = con.sql(
        "SELECT campaign, measurement, trapped_mass_mg, t_ivc_k, trapped_mass_source, "
        "burned_gas_fraction_analysis FROM combustion_metrics WHERE mode = 'fired' "
        "ORDER BY measurement"
    ).pl()
    out = []
    for r in rows.iter_rows(named=True):
        folder = args.landing / r["campaign"]
        truth = tomllib.loads((folder / "truth.toml").read_text())["measurements"][r["measurement"]]
        cyc = pl.read_parquet(folder / "truth_cycles.parquet").filter(
            pl.col("measurement") == r["measurement"]
        )
        g = read_campaign(folder).geometry
        p140 = float(cyc.filter((pl.col("crank_deg") + 140.0).abs() < 1e-6)["pressure_bar"][0])
        t140 = (
            truth["ivc_temperature_k"]
            * p140
            * float(cylinder_volume_m3(g, -140.0))
            / (truth["ivc_pressure_bar"] * float(cylinder_volume_m3(g, -146.0)))
        )
        out.append(
            {
                "measurement": r["measurement"],
                "source": r["trapped_mass_source"],
                "egr_pct": truth.get("egr_pct", float("nan")),
                "mass_mg": r["trapped_mass_mg"],
                "dmass_pct": 100 * (r["trapped_mass_mg"] / (truth["trapped_mass_kg"] * 1e6) - 1),
                "t_ivc_k": r["t_ivc_k"],
                "t_true_k": t140,
                "dt_ivc_k": r["t_ivc_k"] - t140,
            }
        )
    frame = pl.DataFrame(out)
    with pl.Config(tbl_rows=60, tbl_cols=20, float_precision=2):
        print(frame)
        print(f"{frame.height} fired measurements; max |error|:")
        print(frame.select(pl.col("dmass_pct", "dt_ivc_k").abs().max()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
