"""What one rewrite of a campaign's compact file costs after one measurement was added, read from
every measurement file (as before the layout) against the old compact file and the new file:

    .venv/bin/python benchmarks/bench_compaction.py --warehouse DIR

over a warehouse that ``cyclebench demo`` (or ``run``) built. Each compacted artefact's folder is
copied into a temporary folder (the warehouse is not written), its compact files written afresh
there (so they carry their layout), one fired measurement's file copied as a new measurement,
then both reads timed (CPU seconds of this process) and the two tables compared (equal, or the
benchmark fails). Prints one line per artefact and the write's CPU seconds. Run on demand; this
is not a test.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--warehouse", required=True)
    args = parser.parse_args()
    import polars as pl
    from polars.testing import assert_frame_equal

    from assets.storage import compaction
    from assets.storage.files import write_parquet_atomic

    warehouse = Path(args.warehouse).resolve()
    for artefact in compaction.COMPACTED:
        if not (warehouse / artefact).is_dir():
            continue
        with tempfile.TemporaryDirectory(prefix="bench_compaction_") as tmp:
            root = Path(tmp)
            shutil.copytree(warehouse / artefact, root / artefact, symlinks=True)
            for campaign in sorted((root / artefact).glob("campaign=*")):
                (campaign / compaction.COMPACT_FILE).unlink(missing_ok=True)
            (root / artefact / compaction.MERGED_FILE).unlink(missing_ok=True)
            compaction.refresh_compacted(root, artefacts=(artefact,))
            campaign = sorted((root / artefact).glob("campaign=*"))[0]
            measurements = sorted(campaign.glob("measurement=*"))
            source = next((m for m in measurements if "DF100" in m.name), measurements[0])
            shutil.copytree(source, source.with_name(source.name + "_bench"))
            sources = compaction.list_sources(root, campaign)
            target = campaign / compaction.COMPACT_FILE
            t0 = time.process_time()
            tables, _ = compaction._read_all(root, sources)
            full = compaction.compact_table(tables)
            t1 = time.process_time()
            read = compaction._read_incremental(root, target, sources)
            t2 = time.process_time()
            if read is None:
                print(f"{artefact}: no incremental read (the columns would change)")
                continue
            assert_frame_equal(pl.from_arrow(full), pl.from_arrow(read[0]), check_exact=True)
            t3 = time.process_time()
            write_parquet_atomic(read[0], root / "written.parquet")
            t4 = time.process_time()
            print(
                f"{artefact}: {len(sources)} files, {full.num_rows} rows: every file read "
                f"{t1 - t0:.3f} CPU-s, old compact file + new file {t2 - t1:.3f} CPU-s (the same "
                f"table); the write {t4 - t3:.3f} CPU-s"
            )
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(REPO))
    sys.exit(main())
