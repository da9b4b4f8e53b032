"""The data a report figure draws, selected without loading matplotlib (the campaign report keys
each figure by this data first and draws only the changed ones: :mod:`pipelines.report.figure_cache`)."""

from __future__ import annotations

import polars as pl


def nearest_motored_trace(motored: pl.DataFrame, speed_rpm: float, op: str) -> pl.DataFrame:
    """The motored reference drawn in Fig. 10 for an OP run at ``speed_rpm``: every row of the
    motored measurement whose speed (``speed_rpm``, one per measurement) is nearest, relabelled
    with ``op`` so that it joins that OP's curves. ``motored``: the motored rows of the long frame
    (``measurement``, ``speed_rpm`` and the Fig. 10 columns), at least one measurement."""
    nearest = (
        motored.group_by("measurement")
        .agg(pl.col("speed_rpm").first())
        .sort((pl.col("speed_rpm") - speed_rpm).abs())["measurement"][0]
    )
    return motored.filter(pl.col("measurement") == nearest).with_columns(op=pl.lit(op))
