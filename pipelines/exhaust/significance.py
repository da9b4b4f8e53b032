"""The report's judgement of the fuel comparisons against their uncertainty: which changes of
a headline metric versus DF100 lie inside their expanded uncertainty (k = 2), and the sentence
saying so (docs/method.md §11)."""

from __future__ import annotations

import polars as pl

HEADLINE_METRICS = (
    "nox_g_per_kwh",
    "co_g_per_kwh",
    "co2_g_per_kwh",
    "imep_net_bar",
    "ca50_deg",
    "total_hr_j",
)
"""The metrics whose fuel comparisons the significance check judges."""


def insignificant_changes(
    change_vs_df100: pl.DataFrame, metrics: tuple[str, ...] = HEADLINE_METRICS
) -> pl.DataFrame:
    """The rows of ``sql/change_vs_df100.sql`` (a blend against DF100 at one OP) whose change of
    a headline metric lies inside its expanded uncertainty (``change_significant`` false:
    |change| <= 2 u_change_abs). DF100's own rows, and metrics without uncertainty, are not
    comparisons; an empty or uncertainty-less table gives no rows."""
    needed = {"metric", "fuel", "change_significant"}
    if change_vs_df100.height == 0 or not needed <= set(change_vs_df100.columns):
        return change_vs_df100.clear() if change_vs_df100.width else pl.DataFrame()
    return change_vs_df100.filter(
        pl.col("metric").is_in(list(metrics))
        & (pl.col("fuel") != "DF100")
        & (pl.col("change_significant") == False)  # noqa: E712 (NULL: no uncertainty, not judged)
    )


def significance_sentence(change_vs_df100: pl.DataFrame) -> str | None:
    """One sentence for the report on the headline changes of ``change_vs_df100`` inside their
    expanded uncertainty (:func:`insignificant_changes`); None when the table carries no
    uncertainty (a warehouse written before it)."""
    if "change_significant" not in change_vs_df100.columns:
        return None
    judged = change_vs_df100.filter(
        pl.col("metric").is_in(list(HEADLINE_METRICS))
        & (pl.col("fuel") != "DF100")
        & pl.col("change_significant").is_not_null()
    )
    if judged.height == 0:
        return None
    inside = insignificant_changes(judged)
    head = (
        f"Of {judged.height} changes versus DF100 of {', '.join(HEADLINE_METRICS)}, "
        f"{inside.height} lie inside their expanded uncertainty (|change| <= 2u, k = 2; the "
        "random parts of both measurements, the set-up's systematic part cancelling)"
    )
    if inside.height == 0:
        return head + "."
    listed = "; ".join(
        f"{r['op']} {r['fuel']} {r['metric']} {r['change_abs']:+.3g} (u {r['u_change_abs']:.2g})"
        for r in inside.head(20).iter_rows(named=True)
    )
    more = f"; and {inside.height - 20} more" if inside.height > 20 else ""
    return f"{head}: {listed}{more}."
