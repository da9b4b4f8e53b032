"""Benchmark: reading the ASAM MDF4 form of a capture against the other time-domain forms.

    .venv/bin/python benchmarks/bench_mdf4.py                  # p7 (1887 rpm, 103 kHz), 160 cycles
    .venv/bin/python benchmarks/bench_mdf4.py --cycles 40      # a quicker look

Writes the synthetic bench's p7 DF100 capture as ``pressure.tdms``, ``.mf4``, ``.parquet`` and
``.csv`` (same seed: the same samples), then times ``read_pressure_capture`` on each (read +
validate, best of 5, wall and process CPU). Also times two real logger files of
``../shared/data/external/css_canedge_mdf4`` when present: the refusal of a file that lacks the
contract's channels and the reading of one mapped channel (only the needed channels are read).
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import polars as pl  # noqa: E402

from pipelines.bench import mdf4  # noqa: E402
from pipelines.bench.contract import read_campaign, read_measurement  # noqa: E402
from pipelines.bench.readers import read_fuel_scales_log, read_pressure_capture  # noqa: E402
from pipelines.core.errors import BenchDataError  # noqa: E402

CSS = ROOT.parent / "shared" / "data" / "external" / "css_canedge_mdf4"


def _best(fn, repeat: int = 5) -> tuple[float, float]:
    wall = cpu = float("inf")
    for _ in range(repeat):
        gc.collect()
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - w0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=160)
    args = ap.parse_args()
    from pipelines.synthetic.campaign import paper_operating_points, write_synthetic_campaign

    one = paper_operating_points().filter(pl.col("op") == "p7")
    print(f"load average {os.getloadavg()[0]:.1f}; {args.cycles} cycles of p7 DF100")
    with tempfile.TemporaryDirectory() as tmp:
        for fmt in ("tdms", "mf4", "parquet", "csv"):
            camp = write_synthetic_campaign(
                Path(tmp) / fmt, one, fuels=("DF100",), n_cycles=args.cycles, motored=False,
                seed=5, pressure_format=fmt, write_index_to_tdc=True,
            )  # fmt: skip
            c = read_campaign(camp)
            m = read_measurement(camp / "p7_DF100", c)
            n = read_pressure_capture(m, c).n_samples  # warm-up (numba, imports)
            wall, cpu = _best(lambda m=m, c=c: read_pressure_capture(m, c))
            size = m.pressure_file.stat().st_size / 1e6
            print(
                f"{m.pressure_file.name:18s} {size:7.1f} MB  {n:,} samples x 3  "
                f"wall {wall * 1e3:7.1f} ms  cpu {cpu * 1e3:7.1f} ms  "
                f"{n / cpu / 1e6:6.1f} M samples/s/core"
            )
    can = CSS / "j1939_truck_idle_raw_can_00000001.MF4"
    gnss = CSS / "gnss_imu_decoded_00000001-60FE3F04.mf4"
    if can.exists() and gnss.exists():

        def refuse(path: Path) -> None:
            try:
                mdf4.read_channels(path, ("pressure", "encoder_a", "encoder_z"))
            except BenchDataError:
                return
            raise AssertionError("not refused")

        refs = {"diesel_g": mdf4.ChannelRef("CAN_DataFrame.DLC")}
        for label, fn in (
            ("CAN file: missing-channel refusal", lambda: refuse(can)),
            ("GNSS file: missing-channel refusal", lambda: refuse(gnss)),
            (
                "CAN file: one mapped channel, 57,849 frames",
                lambda: read_fuel_scales_log(can, channels=refs),
            ),
        ):
            fn()
            wall, cpu = _best(fn)
            print(f"{label:44s} wall {wall * 1e3:7.1f} ms  cpu {cpu * 1e3:7.1f} ms")


if __name__ == "__main__":
    main()
