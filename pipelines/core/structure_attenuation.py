"""The combustion-noise meter's structure attenuation as data: the assumed default table, the
values saying which table a level used, and the check of a campaign's own table
(``campaign.toml [noise]``, docs/bench_data.md). The bench stage's contract holds the table; the
combustion stage applies it (:func:`pipelines.combustion.noise.structure_attenuation_db`, the
filter chain of Shahlari, Hocking and Ghandhi, SAE 2013-01-1659).
"""

from __future__ import annotations

import itertools

import numpy as np

DEFAULT_STRUCTURE_ATTENUATION: tuple[tuple[float, ...], tuple[float, ...]] = (
    (20.0, 100.0, 200.0, 500.0, 1_000.0, 2_000.0, 3_000.0, 5_000.0, 10_000.0, 20_000.0),
    (-150.0, -115.0, -100.0, -85.0, -76.0, -70.0, -70.0, -73.0, -80.0, -90.0),
)
"""(frequency Hz, attenuation dB) of the default structure attenuation, interpolated linearly in
log10(f): ASSUMED, of the shape of a meter's structure attenuation (strong at the low harmonics,
least at 1-3 kHz); not a meter's table. A meter's own table gives levels comparable to it
(``campaign.toml [noise] structure_attenuation_hz`` / ``structure_attenuation_db``)."""

AttenuationTable = tuple[tuple[float, ...], tuple[float, ...]]
"""(frequencies Hz, attenuation dB) of a structure-attenuation table."""

# A stored value (column combustion_noise_attenuation): kept as it was written before this table
# moved here from pipelines.combustion.noise.
ATTENUATION_DEFAULT = "assumed default (pipelines.combustion.noise.DEFAULT_STRUCTURE_ATTENUATION)"
ATTENUATION_CAMPAIGN = "campaign.toml [noise]"
ATTENUATION_NONE = "none: A-weighted cylinder pressure level"
"""Values of ``combustion_noise_attenuation``: which structure attenuation the level used."""


def validate_structure_attenuation(
    frequency_hz: tuple[float, ...] | list[float], attenuation_db: tuple[float, ...] | list[float]
) -> AttenuationTable | None:
    """A structure-attenuation table checked for
    :func:`pipelines.combustion.noise.structure_attenuation_db`: as many
    attenuations as frequencies, at least two points, frequencies finite, positive and strictly
    increasing (the table is interpolated in log10 f), attenuations finite. Both empty: None,
    the pure A-weighted cylinder pressure level. Raises ValueError naming the rule broken."""
    hz = tuple(float(x) for x in frequency_hz)
    db = tuple(float(x) for x in attenuation_db)
    if len(hz) != len(db):
        raise ValueError(
            f"structure_attenuation_hz has {len(hz)} values, structure_attenuation_db {len(db)}: "
            "one attenuation per frequency"
        )
    if not hz:
        return None
    if len(hz) < 2:
        raise ValueError("structure_attenuation_hz needs at least 2 points (or none: [] and [])")
    bad = [x for x in (*hz, *db) if not np.isfinite(x)]
    if bad:
        raise ValueError(f"structure attenuation values must be finite, got {bad[0]!r}")
    if hz[0] <= 0:
        raise ValueError(f"structure_attenuation_hz must be positive frequencies, got {hz[0]!r}")
    for a, b in itertools.pairwise(hz):
        if not b > a:
            raise ValueError(
                f"structure_attenuation_hz must increase strictly: {b!r} Hz after {a!r} Hz"
            )
    return hz, db
