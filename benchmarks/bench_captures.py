"""Benchmark: bench captures from file to averaged cycle.

    .venv/bin/python benchmarks/bench_captures.py            # demo campaign, 160 cycles per OP
    .venv/bin/python benchmarks/bench_captures.py --campaign DIR   # an existing campaign
    .venv/bin/python benchmarks/bench_captures.py --cycles 40      # a quicker look

Reports, for the largest capture (p7: 2280 rpm, 124 kHz) and for the whole campaign (7 OPs x 4
fuels + 7 motored):
- samples per second per core, from the arrays to the averaged cycle (decode, angle map, TDC
  parity, resampling to 0.1 deg, pegging, mean/std) and from the file (read + validate + the same);
  "per core" = samples / process CPU seconds (the conversion is single-threaded; polars' CSV reader
  may use more threads, which CPU time counts);
- peak memory of the conversion as traced by tracemalloc (numpy's allocations) relative to the
  capture's size in memory (pressure + encoder_a + encoder_z arrays as read).

Goal: >= 20 M samples/s per core end to end, peak memory < 3x the capture.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import tempfile
import threading
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipelines.bench.config import CrankAngleConfig  # noqa: E402
from pipelines.bench.contract import (  # noqa: E402
    Campaign,
    Measurement,
    discover_measurements,
    read_campaign,
    read_measurement,
)
from pipelines.bench.crank_angle import pressure_cycles_from_capture  # noqa: E402
from pipelines.bench.readers import TimeDomainCapture, read_pressure_capture  # noqa: E402
from pipelines.bench.tdc import combine_tdc_estimates, tdc_from_motored_capture  # noqa: E402


def _capture_bytes(c: TimeDomainCapture) -> int:
    return int(c.pressure_bar.nbytes + c.encoder_a.nbytes + c.encoder_z.nbytes)


def _cpu(fn, repeat: int = 3) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        gc.collect()
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def _peak_bytes(fn) -> int:
    gc.collect()
    tracemalloc.start()
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    fn()
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    return peak


def _rss_bytes() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _peak_rss_bytes(fn) -> int:
    """Resident-set high-water mark above the level before ``fn``, sampled every 0.2 ms by a
    thread (numpy, numba nogil kernels and polars release the GIL); counts what tracemalloc cannot
    see (polars/pyarrow buffers). An estimate: memory the allocator keeps from earlier runs is in
    the baseline."""
    gc.collect()
    base = _rss_bytes()
    peak = base
    done = threading.Event()

    def sample() -> None:
        nonlocal peak
        while not done.is_set():
            peak = max(peak, _rss_bytes())
            time.sleep(0.0002)

    th = threading.Thread(target=sample, daemon=True)
    th.start()
    fn()
    done.set()
    th.join()
    return max(peak, _rss_bytes()) - base


def _generate(out: Path, cycles: int, fmt: str) -> Path:
    from pipelines.synthetic.campaign import paper_operating_points, write_synthetic_campaign

    t0 = time.perf_counter()
    camp = write_synthetic_campaign(
        out, paper_operating_points(), n_cycles=cycles, pressure_format=fmt, seed=0
    )
    print(f"synthetic campaign ({cycles} cycles, {fmt}): {time.perf_counter() - t0:.1f} s wall")
    return camp


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--campaign", type=Path, help="an existing campaign folder")
    ap.add_argument("--cycles", type=int, default=160, help="cycles per synthetic capture")
    ap.add_argument("--format", default="tdms", choices=("tdms", "csv", "parquet"))
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        camp_dir = args.campaign or _generate(Path(tmp), args.cycles, args.format)
        campaign: Campaign = read_campaign(camp_dir)
        cfg = CrankAngleConfig(min_cycles=min(150, max(1, args.cycles - 10)))
        meas: list[Measurement] = [
            read_measurement(m, campaign)
            for c, m in discover_measurements(camp_dir.parent)
            if c == camp_dir
        ]
        motored = [m for m in meas if m.mode == "motored"]
        fired = [m for m in meas if m.mode == "fired"]
        # warm up the compiled kernels (numba cache) outside the timings
        warm = read_pressure_capture(motored[0], campaign)
        est0 = tdc_from_motored_capture(warm, motored[0], campaign, config=cfg)
        pressure_cycles_from_capture(
            warm, motored[0], campaign, index_to_tdc_deg=est0.index_to_tdc_deg, config=cfg
        )

        # ---- one capture: the largest
        sizes = {m.name: read_pressure_capture(m, campaign).n_samples for m in fired}
        big = max(fired, key=lambda m: sizes[m.name])
        cap = read_pressure_capture(big, campaign)
        idx = est0.index_to_tdc_deg
        n = cap.n_samples
        size = _capture_bytes(cap)
        t_conv, pc = _cpu(
            lambda: pressure_cycles_from_capture(
                cap, big, campaign, index_to_tdc_deg=idx, config=cfg
            )
        )
        t_file, _ = _cpu(
            lambda: pressure_cycles_from_capture(
                read_pressure_capture(big, campaign),
                big,
                campaign,
                index_to_tdc_deg=idx,
                config=cfg,
            )
        )
        peak_conv = _peak_bytes(
            lambda: pressure_cycles_from_capture(
                cap, big, campaign, index_to_tdc_deg=idx, config=cfg
            )
        )
        cap = None  # release the arrays before the file-to-cycle peak measurement
        peak_file = _peak_bytes(
            lambda: pressure_cycles_from_capture(
                read_pressure_capture(big, campaign),
                big,
                campaign,
                index_to_tdc_deg=idx,
                config=cfg,
            )
        )
        rss_file = _peak_rss_bytes(
            lambda: pressure_cycles_from_capture(
                read_pressure_capture(big, campaign),
                big,
                campaign,
                index_to_tdc_deg=idx,
                config=cfg,
            )
        )
        print(f"\none capture: {big.name} ({big.pressure_file.name}), {n:,} samples, "
              f"{pc.n_cycles} cycles, capture {size / 1e6:.1f} MB in memory, "
              f"file {big.pressure_file.stat().st_size / 1e6:.1f} MB")  # fmt: skip
        print(f"  arrays -> averaged cycle: {t_conv * 1e3:7.1f} ms CPU = "
              f"{n / t_conv / 1e6:6.1f} M samples/s/core; peak {peak_conv / 1e6:.1f} MB = "
              f"{peak_conv / size:.2f} x capture")  # fmt: skip
        print(f"  file   -> averaged cycle: {t_file * 1e3:7.1f} ms CPU = "
              f"{n / t_file / 1e6:6.1f} M samples/s/core; peak {peak_file / 1e6:.1f} MB = "
              f"{peak_file / size:.2f} x capture (includes the arrays read)")  # fmt: skip
        print(f"  file   -> averaged cycle, resident-set rise (sampled): {rss_file / 1e6:.1f} MB = "
              f"{rss_file / size:.2f} x capture")  # fmt: skip

        # ---- the whole campaign, file to averaged cycle, TDC from the motored recordings
        total = 0
        wall0, cpu0 = time.perf_counter(), time.process_time()
        ests = []
        for m in motored:
            c = read_pressure_capture(m, campaign)
            ests.append(tdc_from_motored_capture(c, m, campaign, config=cfg))
            total += c.n_samples
        idx = combine_tdc_estimates(ests)
        n_cycles = 0
        for m in meas:
            c = read_pressure_capture(m, campaign)
            r = pressure_cycles_from_capture(c, m, campaign, index_to_tdc_deg=idx, config=cfg)
            total += c.n_samples
            n_cycles += r.n_cycles
        cpu = time.process_time() - cpu0
        wall = time.perf_counter() - wall0
        print(f"\nwhole campaign: {len(fired)} fired + {len(motored)} motored captures "
              f"(motored read twice: TDC, then cycles), {total:,} samples, {n_cycles} cycles")  # fmt: skip
        print(f"  {cpu:.2f} s CPU, {wall:.2f} s wall = {total / cpu / 1e6:.1f} M samples/s/core "
              f"(file to averaged cycle)")  # fmt: skip
        print(f"  index-to-TDC from motored: {idx:.3f} deg ({len(ests)} recordings)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
