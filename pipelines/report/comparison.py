"""The report's section on request (``CYCLEBENCH_REPORT_COMPARE=1``): one campaign against every
other campaign of the warehouse measured at the same OPs and fuels (two days, two engines), from
the view ``change_vs_campaign`` (sql/change_vs_campaign.sql: the change in the metric's own unit,
in % only where its zero is physical, and u(change) = sqrt(u^2 + u_ref^2) with the whole standard
uncertainties, GUM JCGM 100:2008 Eq. (10) with the two set-ups independent).

The headline metrics (:data:`COMPARED_METRICS`) are tabulated per reference campaign, OP and
fuel in the natural order, each row rounded as its metric, with one sentence per reference
campaign counting the changes beyond 2 u (k = 2).
"""

from __future__ import annotations

from collections.abc import Sequence

import polars as pl

from pipelines.core import quantities as units
from pipelines.core.ordering import fuel_order, op_order
from pipelines.report.document import Block, Heading, Paragraph, Table

__all__ = ["COMPARED_METRICS", "campaign_comparison_blocks"]

COMPARED_METRICS = (
    "nox_g_per_kwh", "co_g_per_kwh", "co2_g_per_kwh", "imep_net_bar", "pmax_bar", "ca10_deg",
    "ca50_deg", "total_hr_j",
)  # fmt: skip
"""The metrics of the comparison table: the headline figures with a stated uncertainty."""
TABLE_COLUMNS = (
    "reference_campaign", "op", "fuel", "metric", "value", "reference_value", "change_abs",
    "change_pct", "u_change_abs", "change_significant",
)  # fmt: skip


def campaign_comparison_blocks(
    change_vs_campaign: pl.DataFrame | None,
    campaign: str,
    metrics: Sequence[str] = COMPARED_METRICS,
) -> list[Block]:
    """The section comparing ``campaign`` with each other campaign of ``change_vs_campaign``
    (its rows whose ``campaign`` is this one); a sentence when there is none to compare with."""
    blocks: list[Block] = [Heading("Against other campaigns")]
    rows = (
        change_vs_campaign.filter(
            (pl.col("campaign") == campaign) & pl.col("metric").is_in(list(metrics))
        )
        if change_vs_campaign is not None and "reference_campaign" in change_vs_campaign.columns
        else pl.DataFrame()
    )
    if rows.height == 0:
        blocks.append(
            Paragraph("No other campaign of the warehouse was measured at the same OPs and fuels.")
        )
        return blocks
    blocks.append(
        Paragraph(
            "The change is this campaign's value minus the other's at the same OP and fuel, in "
            "the metric's unit (crank angles in °CA, no %); u(change) combines both standard "
            "uncertainties whole, since two campaigns share no set-up; beyond 2u: |change| > "
            "2 u(change) (k = 2)."
        )
    )
    ops, fuels = op_order(rows["op"].to_list()), fuel_order(rows["fuel"].to_list())
    order = {m: i for i, m in enumerate(metrics)}
    rows = rows.with_columns(
        pl.col("op").replace_strict(ops, list(range(len(ops)))).alias("_o"),
        pl.col("fuel").replace_strict(fuels, list(range(len(fuels)))).alias("_f"),
        pl.col("metric").replace_strict(order).alias("_m"),
    ).sort("reference_campaign", "_m", "_o", "_f")
    for reference in rows["reference_campaign"].unique(maintain_order=True).to_list():
        part = rows.filter(pl.col("reference_campaign") == reference)
        judged = part.filter(pl.col("change_significant").is_not_null())
        beyond = int(judged["change_significant"].sum())
        blocks.append(
            Paragraph(
                f"Against {reference}: {beyond} of {judged.height} changes lie beyond 2u, "
                f"{judged.height - beyond} inside their uncertainty."
            )
        )
        metric_names = part["metric"].to_list()
        table = part.select(TABLE_COLUMNS).with_columns(
            pl.Series("metric", [units.header(m) for m in metric_names])
        )
        blocks.append(
            Table(
                table,
                f"{campaign} against {reference}",
                row_decimals=tuple(
                    max(q.decimals, 1) if (q := units.quantity(m)) is not None else 3
                    for m in metric_names
                ),
            )
        )
    return blocks
