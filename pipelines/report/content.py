"""The campaign report: the tables and figures of the paper's results section (§5.1 combustion,
§5.2 emissions, plus the substitution ratio, cycle weighting and the checks) as blocks
(:mod:`pipelines.report.document`), rendered as one Markdown file and, optionally, the same content
as an HTML page beside it (:mod:`pipelines.report.render`).

Each figure's caption (its title, what the error bars are: :func:`figure_caption`) is printed next
to it; the trend statements are computed from the data (:mod:`pipelines.report.findings`).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

import polars as pl

from pipelines.core.ordering import fuel_order, natural_key, op_order
from pipelines.report.document import Block, Contents, FigureRef, Heading, Paragraph, Table
from pipelines.report.findings import (
    change_summary,
    change_summary_table,
    op_selection_summary,
    trend_findings,
)
from pipelines.report.render import format_value, report_files

_WHISKERS_U = (
    "Error bars: expanded uncertainty U = 2u (k = 2, about 95 %) of the steady-window mean, GUM "
    "(analyzer accuracy and window scatter, docs/method.md §11)."
)
_WHISKERS_STD = (
    "Error bars: ± 1 standard deviation: the spread of the repeats at that OP and fuel, or, for a "
    "single measurement, the analyzer signal's standard deviation over its steady window (no "
    "uncertainty recorded)."
)
_FIGURE_CAPTIONS = {
    "fig11_nox": "Fig. 11. NOx per operating point and fuel",
    "fig12_co": "Fig. 12. CO per operating point and fuel",
    "fig13_co2": "Fig. 13. CO2 per operating point and fuel",
    "fig14_o2": "Fig. 14. O2 per operating point and fuel",
    "sr_measured_vs_nominal": "Substitution ratio (Eq. 19): measured against nominal (left) and "
    "the deviation measured - nominal in %-points per OP (right)",
    "fig10": "Fig. 10. Cylinder pressure and net heat release rate (NHRR) against crank angle, "
    "{op}: one curve per fuel, the motored recording nearest the OP's speed dashed",
    "energy_balance": "Energy balance per operating point and fuel",
}
"""Captions of the figures the report places in its sections, by figure key (``fig10`` for every
``fig10_<op>``, with ``{op}`` filled in)."""

FIGURE_NOTES: dict[str, list[str]] = {
    "fig11_nox": [],
    "fig12_co": [],
    "fig13_co2": [],
    "fig14_o2": [],
    "sr_measured_vs_nominal": [
        "Error bars: the expanded uncertainty 2u(SR) (k = 2, GUM, docs/method.md §11) where it "
        "was recorded, else ± 2 standard errors of the fuel-scale regressions (§7.3); the figure "
        "says which."
    ],
    "fig10": [],
    "energy_balance": [
        "Per cylinder and cycle, as a share of the fuel energy the scales fed: brake work "
        "(BMEP), friction and pumping (the work of IVC-EVO less the brake work), the wall heat of "
        "the fuel burn's model, the exhaust's sensible energy (the charge's at EVO above IVC by "
        "the first law: the exhaust temperature is not measured), the unburned chemical energy "
        "from the exhaust's CO, HC and H2 (H2 estimated by the water-gas equilibrium), and what "
        "the pressure and the exhaust analyses leave unaccounted (negative: the pressure finds "
        "more heat than the exhaust allows). The marker is the fuel burn's heat release."
    ],
}
"""Sentences printed after a figure's caption, by figure key: what its error bars are, where
they come from. A figure that gains error bars gets its sentence here."""
for _key in ("fig11_nox", "fig12_co", "fig13_co2", "fig14_o2"):
    FIGURE_NOTES[_key].append(_WHISKERS_STD)


def figure_caption(key: str, campaign: str = "", notes: Sequence[str] | None = None) -> str:
    """The caption of figure ``key`` (``fig11_nox``, ``fig10_p3``, ...): its title, the campaign
    and the notes of :data:`FIGURE_NOTES` (what the error bars are; ``notes`` instead, when the
    caller knows better, e.g. that uncertainties were recorded); a key without a caption is its
    own caption."""
    base = key.split("_", 1)[0] if key.startswith("fig10") else key
    title = _FIGURE_CAPTIONS.get(base, key)
    if base == "fig10":
        title = title.format(op=key.removeprefix("fig10").strip("_") or "all OPs")
    if campaign:
        title = f"{title} (campaign {campaign})"
    return " ".join([f"{title}.", *(FIGURE_NOTES.get(base, []) if notes is None else notes)])


class FigureSet(dict[str, str]):
    """Figure key -> PNG file name, with what every caption and link needs: the campaign and the
    formats each figure was also written in (``svg``, ``pdf``)."""

    def __init__(
        self, files: dict[str, str], campaign: str = "", formats: Sequence[str] = ()
    ) -> None:
        super().__init__(files)
        self.campaign = campaign
        self.formats = tuple(f for f in formats if f != "png")

    def place(self, key: str, caption: str | None = None) -> FigureRef:
        """The figure ``key`` as a block with its caption (``caption``, else
        :func:`figure_caption`) and its other formats; taken out of the set (a section places
        each figure once)."""
        file_name = self.pop(key)
        stem = file_name.rsplit(".", 1)[0]
        also = tuple(f"{stem}.{ext}" for ext in self.formats)
        return FigureRef(file_name, caption or figure_caption(key, self.campaign), also)


def _table_or_note(frame: pl.DataFrame | None, caption: str, note: str) -> Block:
    """The frame as a table, or the note when there is no data. The report is per campaign: its
    name is in the title, not in every row (``campaign`` is dropped)."""
    if frame is None or frame.height == 0:
        return Paragraph(note)
    return Table(frame.drop("campaign", strict=False), caption)


def _place(figures: dict[str, str], key: str, caption: str | None = None) -> FigureRef:
    """Figure ``key`` as a block, taken out of ``figures`` (captioned ``caption``, else as
    :func:`figure_caption`)."""
    if isinstance(figures, FigureSet):
        return figures.place(key, caption)
    return FigureRef(figures.pop(key), caption or figure_caption(key))


def gas_label(fuel_properties: pl.DataFrame | None) -> str:
    """The campaign's gas as the report names it: the ``fuel`` of its ``fuel_properties`` rows of
    kind gas ("LPG", "hydrogen", ... joined by "/"), "gas" when none is known."""
    if fuel_properties is None or "kind" not in fuel_properties.columns:
        return "gas"
    names = fuel_properties.filter(pl.col("kind") == "gas")["fuel"].unique(maintain_order=True)
    return "/".join(names.to_list()) or "gas"


def _title_blocks(campaign: str, gas: str) -> list[Block]:
    """The title and the paragraph that says what the report holds (paper §5)."""
    return [
        Heading(f"Campaign report: {campaign}", 1),
        Paragraph(
            f"Dual-fuel diesel/{gas} results as in §5 of Kneba, Stepanenko, Rudnicki (WLTP "
            "methodology paper): fuel properties, substitution ratio, combustion and emission "
            "characteristics per operating point (OP) and fuel, and cycle-weighted figures."
        ),
    ]


def _fuel_and_substitution_ratio_blocks(
    fuel_properties: pl.DataFrame | None,
    substitution_ratio_table: pl.DataFrame | None,
    figures: dict[str, str],
) -> list[Block]:
    """Table 6 (fuel properties) and the substitution ratio (Eq. 19) with its figure; the figure
    placed here is taken out of ``figures``."""
    if fuel_properties is not None and "campaign" in fuel_properties.columns:
        fuel_properties = fuel_properties.drop("campaign")
    b: list[Block] = [
        Heading("Fuel properties (Table 6)"),
        _table_or_note(
            fuel_properties,
            "Table 6 values beside the values computed from the fuel composition",
            "No fuel properties available.",
        ),
        Heading("Substitution ratio"),
        _table_or_note(
            substitution_ratio_table,
            "SR measured from the fuel scales (Eq. 19) against the nominal set point",
            "No fuel-scale data in this campaign.",
        ),
    ]
    if "sr_measured_vs_nominal" in figures:
        b.append(_place(figures, "sr_measured_vs_nominal"))
    return b


def _combustion_blocks(
    combustion_by_op: pl.DataFrame | None,
    figures: dict[str, str],
    energy_balance: pl.DataFrame | None = None,
) -> list[Block]:
    """§5.1: the Fig. 10 pressure/NHRR figures in natural OP order, then the indicating metrics
    (each measurement's cycle figure is in the appendix, :func:`_appendix_blocks`), then the
    energy balance (table and stacked bar figure); the figures placed here are taken out of
    ``figures``."""
    b: list[Block] = [Heading("Combustion characteristics (§5.1)")]
    for key in sorted((k for k in figures if k.startswith("fig10")), key=natural_key):
        b.append(_place(figures, key))
    b.append(
        _table_or_note(
            combustion_by_op,
            "Indicating metrics per OP and fuel (averages of the measured cycles). The combustion "
            "noise is a relative level (combustion_noise_rel_db): the structure attenuation is "
            "an assumed curve, so compare fuels and OPs, not a meter's dB(A)",
            "No combustion metrics available.",
        )
    )
    b.append(Heading("Energy balance", level=3))
    b.append(
        _table_or_note(
            energy_balance,
            "Energy balance per OP and fuel, J per cylinder and cycle, and the combustion "
            "efficiency from the pressure (fuel burn) and from the exhaust (Heywood Eq. 4.69)",
            "No energy balance available (no fuel scales or no exhaust HC).",
        )
    )
    if "energy_balance" in figures:
        b.append(_place(figures, "energy_balance"))
    return b


SET_ASIDE_COLUMNS = ("measurement", "stage", "rule", "file", "reason")


def _set_aside_blocks(set_aside: pl.DataFrame | None) -> list[Block]:
    """The measurements set aside (``rejected_measurements`` of the campaign), each with the step
    that set it aside, the rule, the file and the reason; none of their numbers is in the
    report. ``None``: the caller has no list, and the section is left out."""
    if set_aside is None:
        return []
    b: list[Block] = [Heading("Measurements set aside")]
    if set_aside.height == 0:
        b.append(Paragraph("None: every measurement of the campaign is in the results below."))
        return b
    b.append(
        Paragraph(
            f"{set_aside.height} measurement(s) set aside: their numbers are in none of the "
            "tables and figures below. Fix or replace their files in the landing folder and the "
            "next run takes them again (docs/operations.md lists every rule)."
        )
    )
    columns = [c for c in SET_ASIDE_COLUMNS if c in set_aside.columns]
    rows = set_aside.select(columns).sort("measurement")
    if "reason" in rows.columns:  # one line per row in a Markdown table
        rows = rows.with_columns(pl.col("reason").str.replace_all(r"\s+", " "))
    b.append(Table(rows, "Measurements set aside"))
    return b


def _appendix_blocks(figures: dict[str, str]) -> list[Block]:
    """The per-measurement figures (``cycles_<measurement>``: cycle-to-cycle variation), then any
    figure of no section, by key; taken out of ``figures``."""
    b: list[Block] = []

    # every number in the key in numeric order (p2_DF100 before p10_DF70; DF70 before DF100)
    def digits_key(k: str) -> list[str | int]:
        return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", k)]

    for key in sorted((k for k in figures if k.startswith("cycles_")), key=digits_key):
        name = key.removeprefix("cycles_")
        caption = (
            f"Cycle-to-cycle variation, {name}: return map of net IMEP (cycle n+1 against n) "
            "and histograms of net IMEP, pmax and CA50"
        )
        b.append(_place(figures, key, caption))
    for key in sorted(figures):
        b.append(_place(figures, key))
    if b:
        b.insert(0, Heading("Appendix: per-measurement figures"))
    return b


def _emission_blocks(
    emissions_by_op: pl.DataFrame | None,
    change_vs_df100: pl.DataFrame | None,
    figures: dict[str, str],
    gas: str = "gas",
) -> list[Block]:
    """§5.2: Figs. 11-14, the exhaust table, the trend findings computed from it and the change
    versus DF100; the figures placed here are taken out of ``figures``."""
    b: list[Block] = [Heading("Emission characteristics (§5.2)")]
    has_u = emissions_by_op is not None and "u_nox_ppm" in emissions_by_op.columns
    whiskers = _WHISKERS_U if has_u else _WHISKERS_STD
    for key in ("fig11_nox", "fig12_co", "fig13_co2", "fig14_o2"):
        if key in figures:
            campaign = figures.campaign if isinstance(figures, FigureSet) else ""
            b.append(_place(figures, key, figure_caption(key, campaign, [whiskers])))
    b.append(
        _table_or_note(
            emissions_by_op,
            "Exhaust analysis per OP and fuel (dry; steady-window means)",
            "No emissions data available.",
        )
    )
    if emissions_by_op is not None and emissions_by_op.height:
        b.append(
            Paragraph(
                "Findings computed from the data: " + " ".join(trend_findings(emissions_by_op, gas))
            )
        )
    if change_vs_df100 is not None and change_vs_df100.height:
        if "metric" in change_vs_df100.columns:
            compact = change_summary(change_vs_df100)
            b.append(
                change_summary_table(compact.drop("campaign", strict=False))
                if compact.height
                else Paragraph("No metric to compare with DF100.")
            )
        else:
            b.append(
                _table_or_note(
                    change_vs_df100, "Change versus DF100", "No metric to compare with DF100."
                )
            )
        from pipelines.exhaust.significance import significance_sentence

        sentence = significance_sentence(change_vs_df100)
        if sentence:
            b.append(Paragraph(sentence))
    return b


def _cycle_weighted_blocks(cycle_weighted: pl.DataFrame | None) -> list[Block]:
    """The brake-specific emissions weighted by each OP's share of the drive cycle."""
    return [
        Heading("Cycle-weighted emissions"),
        _table_or_note(
            cycle_weighted,
            "Brake-specific emissions weighted by each OP's share of the drive cycle (weighting "
            "says time or work share); cycle_share_covered_pct is the measured OPs' part of the "
            "OPs' weight, the *_covered_pct their part of the counted seconds, of the cycle time "
            "and of the positive engine work",
            "No cycle-weighted figures available.",
        ),
    ]


def _fmt(value: object, digits: int = 3) -> str:
    return format_value(float(value), digits) if isinstance(value, int | float) else "n/a"


HEADLINE_COLUMNS = (
    "nox_g_per_km", "u_nox_g_per_km", "co_g_per_km", "u_co_g_per_km", "co2_g_per_km",
    "u_co2_g_per_km", "diesel_l_per_100km", "gas_l_per_100km", "nox_covered_g_per_km",
    "co2_covered_g_per_km", "nox_paper_g_per_km", "co2_paper_g_per_km", "co2_from_measured_ops_pct",
)  # fmt: skip
"""The headline table's columns, in print order (after the fuel): the quantities the registry
flags ``headline`` (held equal by tests/pipelines/core/test_quantity_registry.py); the last is
computed from the table."""


def cycle_headline(
    cycle_results: pl.DataFrame | None, cycle_weighted: pl.DataFrame | None
) -> list[Block]:
    """The report's lead: per fuel the g/km and l/100 km over the cycle and the share
    the measured OPs give, and the OPs' coverage of the counted seconds, the cycle time and the
    positive engine work (never renormalised away), stated once when every fuel has the same."""
    if (
        cycle_results is None
        or cycle_results.height == 0
        or "nox_g_per_km" not in cycle_results.columns
    ):
        return []
    first = cycle_results.row(0, named=True)
    cover_cols = ("counted_seconds_covered_pct", "cycle_time_covered_pct")
    cover_cols += ("positive_work_covered_pct",)
    coverage = ""
    if cycle_weighted is not None and set(cover_cols) <= set(cycle_weighted.columns):
        distinct = cycle_weighted.select(cover_cols).unique(maintain_order=True)
        for r in distinct.iter_rows(named=True):
            same = pl.all_horizontal([pl.col(c) == r[c] for c in cover_cols])
            fuels = cycle_weighted.filter(same)["fuel"].to_list()
            which = "every fuel" if distinct.height == 1 else ", ".join(fuels)
            coverage += (
                f" The measured OPs ({which}) cover {_fmt(r['counted_seconds_covered_pct'], 1)} % "
                f"of the counted seconds, {_fmt(r['cycle_time_covered_pct'], 1)} % of the cycle "
                f"time and {_fmt(r['positive_work_covered_pct'], 1)} % of the positive engine "
                "work."
            )
    uncertainty = ""
    u_cols = {"NOx": "u_nox_g_per_km", "CO": "u_co_g_per_km", "CO2": "u_co2_g_per_km"}
    recorded = {
        name: cycle_results[c].drop_nulls().to_list()
        for name, c in u_cols.items()
        if c in cycle_results.columns
    }
    spans = [  # two significant digits, as GUM 7.2.6 advises for an uncertainty
        f"{name} {min(u):.2g}-{max(u):.2g} g/km" for name, u in recorded.items() if u
    ]
    if spans:
        uncertainty = (
            " Standard uncertainties (k = 1, first-order GUM; the span over the fuels): "
            + ", ".join(spans)
            + ": the instruments' part (mostly the analyzer and flow parts every OP shares, "
            "which do not average down) and the model part of the estimated seconds (the "
            "error variance of the interpolation between the measured points, scaled by "
            "their leave-one-out errors), combined; each apart in "
            "`u_*_instrument_g_per_km` and `u_*_model_g_per_km` of `cycle_results_by_fuel`."
        )
    wanted = ["fuel", *HEADLINE_COLUMNS[:-1]]
    table = cycle_results.select([c for c in wanted if c in cycle_results.columns]).with_columns(
        (100.0 * pl.col("co2_covered_g_per_km") / pl.col("co2_g_per_km")).alias(
            "co2_from_measured_ops_pct"
        )
    )
    idle = first.get("idle_seconds")
    overrun = first.get("overrun_seconds")
    beyond = first.get("work_beyond_measured_pct")
    cut = (
        "as fuel cut-off (nothing)"
        if first.get("overrun", "fuel_cut") == "fuel_cut"
        else ("at the zero-load estimate (no fuel cut-off)")
    )
    without_power = (
        f"the {idle} s of idle (standstill, neutral, clutch open) at the estimate at idle speed "
        f"and zero load, the {overrun} s of overrun (braking, coasting in gear) {cut}; "
        if idle is not None
        else f"the {first['seconds_without_power']} s without engine power are not estimated; "
    )
    reach = (
        f"{_fmt(beyond, 1)} % of the positive work lies beyond the measured points "
        f"(up to {_fmt(first['max_uncovered_power_kw'], 1)} kW, measured up to "
        f"{_fmt(first['max_measured_power_kw'], 1)} kW), held by the trend alone"
        if beyond is not None
        else f"extrapolated up to {_fmt(first['max_uncovered_power_kw'], 1)} kW from at most "
        f"{_fmt(first['max_measured_power_kw'], 1)} kW measured"
    )
    return [
        Heading("Headline: the cycle in g/km and how much of it the OPs stand for"),
        Paragraph(
            f"Every second of the cycle's {_fmt(first['cycle_distance_km'])} km, hot (the cold "
            "start is not included). Measured: the OPs' mass rates times their seconds in the "
            f"cycle. Interpolated: the {first['uncovered_seconds_with_power']} s with engine "
            f"power outside the OPs' cells, by {first['uncovered_map']}; {reach}. Modelled: "
            + without_power
            + "the paper's time-share weighting of the OPs (`*_paper_g_per_km`) beside."
            + coverage
            + uncertainty
        ),
        Table(table, "Per fuel over the cycle: totals, and the part from the measured OPs"),
    ]


def _cycle_results_blocks(cycle_results: pl.DataFrame | None) -> list[Block]:
    """g/km and l/100 km over the cycle per fuel (the ``cycle_results_by_fuel`` view)."""
    return [
        Heading("Cycle results in g/km"),
        _table_or_note(
            cycle_results,
            "Per fuel over every second of the drive cycle: mass per km from the measured OPs' "
            "mass rates times their seconds in the cycle (covered), the estimate between the "
            "measured points of the powered seconds outside them (uncovered), idle, overrun, "
            "their sum, and the paper's time-share estimate",
            "No cycle results available.",
        ),
    ]


VEHICLE_COLUMNS = (
    "vehicle",
    "wltc_class",
    "campaign",
    "fuel",
    "cycle_distance_km",
    "nox_g_per_km",
    "co2_g_per_km",
    "diesel_l_per_100km",
    "gas_l_per_100km",
    "nox_change_vs_df100_pct",
    "co2_change_vs_df100_pct",
    "nox_vs_vehicles_mean_pct",
    "co2_vs_vehicles_mean_pct",
)
"""The columns of ``cycle_results_by_vehicle`` the report's comparison across vehicles shows."""


def vehicle_comparison_blocks(vehicles: pl.DataFrame | None, campaign: str) -> list[Block]:
    """The campaign's vehicle, and with several vehicles in the warehouse the g/km of each over
    its own cycle per fuel: within a vehicle against its DF100, across vehicles against the mean
    of the vehicles measured on the same fuel (``cycle_results_by_vehicle``)."""
    if vehicles is None or vehicles.height == 0 or "vehicle" not in vehicles.columns:
        return []
    own = vehicles.filter(pl.col("campaign") == campaign)
    names = vehicles["vehicle"].drop_nulls().unique().sort().to_list()
    if own.height == 0 or len(names) < 2:
        return []
    first = own.row(0, named=True)
    text = (
        f"This campaign's cycle is that of {first['vehicle']} (WLTC class {first['wltc_class']}, "
        f"{first['cycle_distance_km']:.2f} km). The warehouse holds {len(names)} vehicles, each "
        "over its own cycle with its own operating points: within a vehicle a blend is compared "
        "with its DF100, across vehicles with the mean of the vehicles measured on that fuel."
    )
    table = vehicles.select([c for c in VEHICLE_COLUMNS if c in vehicles.columns])
    return [
        Heading("Across the vehicles of the warehouse"),
        Paragraph(text),
        Table(table, "Per vehicle and fuel over each vehicle's cycle (cycle_results_by_vehicle)"),
    ]


def _op_selection_blocks(
    op_selection_error: pl.DataFrame | None, figures: dict[str, str]
) -> list[Block]:
    """How well N operating points stand for the cycle: the paper grid against
    weighted k-medoids on the engine map, a computed paragraph, the table and the figure."""
    if op_selection_error is None or op_selection_error.height == 0:
        return []
    table = op_selection_summary(op_selection_error)
    if table.height == 0:
        return []
    grid_col = next(c for c in table.columns if c.startswith("grid"))
    pam_cols = [c for c in table.columns if c.startswith("pam")]
    best = pam_cols[0]
    rows = table.to_dicts()
    n_grid_best = min(rows, key=lambda r: r[grid_col])
    fewer = [r["n_ops"] for r in rows if r[best] <= n_grid_best[grid_col]]
    text = (
        "On the engine map (the synthetic bench's forward model, DF100) the cycle integral over "
        "every counted second is compared with the N-OP estimate (OP mass rate x time share x "
        f"counted time; shares renormalised over the chosen OPs). The paper grid ({grid_col}) "
        f"is at best {n_grid_best[grid_col]:.1f} % off (N = {n_grid_best['n_ops']}), largest "
        f"|error| over fuel, CO2, NOx and CO; weighted k-medoids ({best}, PAM) reaches that with "
        + (f"N = {min(fewer)}." if fewer else "none of the N compared.")
        + " Idle, motoring and below-minimum seconds are on neither side, as in the clustering."
    )
    b: list[Block] = [
        Heading("How well the operating points stand for the cycle"),
        Paragraph(text),
        Table(table, "Largest |error| [%] of the N-OP cycle estimate per N and selection", 2),
    ]
    if "fig_op_selection_error" in figures:
        b.append(
            _place(
                figures,
                "fig_op_selection_error",
                "N-OP cycle estimate against the per-second integral on the engine map, vs N",
            )
        )
    return b


def campaign_report_blocks(
    campaign: str,
    *,
    fuel_properties: pl.DataFrame | None = None,
    substitution_ratio_table: pl.DataFrame | None = None,
    emissions_by_op: pl.DataFrame | None = None,
    combustion_by_op: pl.DataFrame | None = None,
    change_vs_df100: pl.DataFrame | None = None,
    cycle_weighted: pl.DataFrame | None = None,
    figures: dict[str, str] | None = None,
    energy_balance: pl.DataFrame | None = None,
    checks: Sequence[str] = (),
    cycle_results: pl.DataFrame | None = None,
    op_selection_error: pl.DataFrame | None = None,
    figure_formats: Sequence[str] = (),
    set_aside: pl.DataFrame | None = None,
    vehicles: pl.DataFrame | None = None,
) -> list[Block]:
    """The blocks of the report, in the order of the paper's results section. Every input is
    optional; a section without data says so. ``figures`` maps a figure key (``fig10_<op>``,
    ``fig11_nox`` .. ``fig14_o2``, ``sr_measured_vs_nominal``) to its PNG file name; figures of no
    section follow the per-measurement figures in the appendix, by key. ``op_selection_error``
    (with the figure ``fig_op_selection_error``) adds the section on how well N OPs stand for the
    cycle. ``figure_formats``: the other formats each figure was written in beside its PNG
    (``svg``, ``pdf``: linked from its caption). ``set_aside`` (measurement, stage, rule, file,
    reason) is listed right after the headline. ``energy_balance`` (the
    ``energy_balance_by_op_and_fuel`` view, with the figure ``energy_balance``) closes the
    combustion section. ``vehicles`` (the ``cycle_results_by_vehicle`` view, every vehicle's
    rows) adds the comparison across the warehouse's vehicles.

    Order: title, contents, the headline, the set-aside measurements, then the paper's §5
    (fuels, SR, combustion, emissions, cycle-weighted figures), the OP selection, checks, and
    the appendix with the per-measurement figures."""
    # each section takes out the figures it places
    figures = FigureSet(dict(figures or {}), campaign, figure_formats)
    gas = gas_label(fuel_properties)
    b = _title_blocks(campaign, gas)
    b.append(Contents())
    b += cycle_headline(cycle_results, cycle_weighted)
    b += _set_aside_blocks(set_aside)
    b += _fuel_and_substitution_ratio_blocks(fuel_properties, substitution_ratio_table, figures)
    b += _combustion_blocks(combustion_by_op, figures, energy_balance)
    b += _emission_blocks(emissions_by_op, change_vs_df100, figures, gas)
    b += _cycle_weighted_blocks(cycle_weighted)
    b += _cycle_results_blocks(cycle_results)
    b += vehicle_comparison_blocks(vehicles, campaign)
    b += _op_selection_blocks(op_selection_error, figures)
    if checks:
        b.append(Heading("Checks"))
        b.append(Paragraph(" ".join(checks)))
    b += _appendix_blocks(figures)
    return b


# --- one call for the asset ---------------------------------------------------------------------

EMISSION_TABLE_COLUMNS = (
    "op", "fuel", "nox_ppm", "co_ppm", "co2_pct", "o2_pct", "hc_ppm", "lambda_o2",
    "lambda_brettschneider", "lambda_flow", "nox_g_per_kwh", "co_g_per_kwh", "co2_g_per_kwh",
)  # fmt: skip
SR_TABLE_COLUMNS = (
    "op", "fuel", "diesel_g_per_s", "gas_g_per_s", "sr_nominal_pct", "sr_pct", "sr_se_pct",
    "bsfc_g_per_kwh", "bsfc_diesel_eq_g_per_kwh", "brake_efficiency_pct",
)  # fmt: skip
COMBUSTION_TABLE_COLUMNS = (
    "op", "fuel", "imep_net_bar", "cov_imep_pct", "pmax_bar", "pmax_deg",
    "dpdphi_max_bar_per_deg", "soc_deg", "ca10_deg", "ca50_deg", "ca90_deg", "burn_duration_deg",
)  # fmt: skip


def mean_by_op_and_fuel(frame: pl.DataFrame, columns: Sequence[str]) -> pl.DataFrame:
    """Repeats averaged per (op, fuel), fired rows only, in the natural OP order and DF100..DF70
    fuel order; only the ``columns`` present (``op`` and ``fuel`` first)."""
    present = [c for c in columns if c in frame.columns and c not in ("op", "fuel")]
    fired = frame.filter(pl.col("fuel").is_not_null())
    out = fired.group_by("op", "fuel").agg(pl.col(present).mean())
    ops = op_order(out["op"].unique().to_list())
    fuels = fuel_order(out["fuel"].to_list())
    return (
        out.with_columns(
            pl.col("op").replace_strict(ops, list(range(len(ops)))).alias("_o"),
            pl.col("fuel").replace_strict(fuels, list(range(len(fuels)))).alias("_f"),
        )
        .sort("_o", "_f")
        .select("op", "fuel", *present)
    )


def campaign_report_files(
    campaign: str,
    *,
    emissions: pl.DataFrame,
    substitution_ratio: pl.DataFrame,
    fuel_properties: pl.DataFrame | None = None,
    combustion_metrics: pl.DataFrame | None = None,
    cycle_weighted: pl.DataFrame | None = None,
    change_vs_df100: pl.DataFrame | None = None,
    extra_figures_png: dict[str, bytes] | None = None,
    checks: Sequence[str] = (),
    name: str = "report",
) -> dict[str, bytes]:
    """Draw Figs. 11-14 and the SR figure, tabulate the artefacts per OP and fuel, and render the
    Markdown + HTML report with its PNGs, by file name (see :func:`report_files`).

    ``extra_figures_png`` adds figures drawn elsewhere, e.g. ``{"fig10_p1": png}`` (pressure
    and NHRR of paper Fig. 10); keys become file names ``<key>.png``.
    """
    from pipelines.report.figures_emissions import (
        plot_figures_11_to_14,
        plot_sr_measured_vs_nominal,
    )

    em = (
        emissions.filter(pl.col("campaign") == campaign)
        if "campaign" in emissions.columns
        else emissions
    )
    sr = (
        substitution_ratio.filter(pl.col("campaign") == campaign)
        if "campaign" in substitution_ratio.columns
        else substitution_ratio
    )
    pngs = {f"{k}.png": v for k, v in plot_figures_11_to_14(em, campaign).items()}
    if sr.height:
        pngs["sr_measured_vs_nominal.png"] = plot_sr_measured_vs_nominal(sr)
    pngs.update({f"{k}.png": v for k, v in (extra_figures_png or {}).items()})
    cw = cycle_weighted
    if cw is not None and "campaign" in cw.columns:
        cw = cw.filter(pl.col("campaign") == campaign).drop("campaign")
    cm = None
    if combustion_metrics is not None:
        cm_c = (
            combustion_metrics.filter(pl.col("campaign") == campaign)
            if "campaign" in combustion_metrics.columns
            else combustion_metrics
        )
        cm = mean_by_op_and_fuel(cm_c, COMBUSTION_TABLE_COLUMNS)
    blocks = campaign_report_blocks(
        campaign,
        fuel_properties=fuel_properties,
        substitution_ratio_table=mean_by_op_and_fuel(sr, SR_TABLE_COLUMNS) if sr.height else None,
        emissions_by_op=mean_by_op_and_fuel(em, EMISSION_TABLE_COLUMNS) if em.height else None,
        combustion_by_op=cm,
        change_vs_df100=change_vs_df100,
        cycle_weighted=cw,
        figures={k.removesuffix(".png"): k for k in pngs},
        checks=checks,
        figure_formats=figure_formats_of(pngs.values()),
    )
    return report_files(blocks, figures_png=pngs, name=name, title=f"Campaign report: {campaign}")


def figure_formats_of(figures: Iterable[bytes]) -> tuple[str, ...]:
    """The formats every one of ``figures`` (rendered figures) also has beside its PNG."""
    common: set[str] | None = None
    order: list[str] = []
    for figure in figures:
        formats = list(getattr(figure, "formats", {}))
        order = order or formats
        common = set(formats) if common is None else common & set(formats)
    return tuple(f for f in order if common and f in common)
