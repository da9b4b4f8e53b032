"""The campaign report renderer and the emissions figures.

Checked against hand-built tables: the Markdown/HTML text of a small table, the trend
statements on data whose trend is known by construction, the grouped-bar matrices, the PNG
headers (size from the shared style), and the files a written report refers to.
"""

from __future__ import annotations

import struct

import numpy as np
import polars as pl
import pytest

from assets.storage.files import write_files_atomic
from pipelines.core.fuels import fuel_properties_table
from pipelines.core.ordering import fuel_order
from pipelines.report.content import campaign_report_blocks
from pipelines.report.document import FigureRef, Table
from pipelines.report.figure_style import STYLE
from pipelines.report.figures_emissions import (
    grouped_bar_table,
    plot_figures_11_to_14,
    plot_sr_measured_vs_nominal,
)
from pipelines.report.findings import trend_by_op, trend_findings
from pipelines.report.render import frame_to_markdown, render_html, render_markdown, report_files

FUELS = ["DF100", "DF90", "DF80", "DF70"]


def _emissions(nox_exception_op: str | None = None) -> pl.DataFrame:
    rows = []
    for i, op in enumerate(["p1", "p2", "p10"]):
        for k, fuel in enumerate(FUELS):
            nox = 400.0 + 100 * i - 30.0 * k
            if op == nox_exception_op and fuel == "DF80":
                nox += 100.0  # breaks the fall
            rows.append(
                {
                    "op": op,
                    "fuel": fuel,
                    "nox_ppm": nox,
                    "co_ppm": 150.0 + 40.0 * k,
                    "co2_pct": 6.0 + 0.01 * k,
                    "o2_pct": 12.0,
                }
            )
    rows.append({"op": "p1", "fuel": None, "nox_ppm": 0.0, "co_ppm": 0.0, "co2_pct": 0.0,
                 "o2_pct": 21.0})  # fmt: skip
    return pl.DataFrame(rows)


def _png_size(png: bytes) -> tuple[int, int]:
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", png[16:24])


def test_markdown_table_by_hand() -> None:
    frame = pl.DataFrame({"op": ["p1", "p2"], "sr_pct": [19.87654, float("nan")], "n": [3, 4]})
    assert frame_to_markdown(frame, digits=2) == (
        "| OP | SR measured [%] | n |\n|---|---|---|\n| p1 | 19.9 | 3 |\n| p2 | n/a | 4 |"
    )  # headers and decimals from the units table; a column it lacks keeps its name, digits


def test_html_escapes_and_matches_markdown_content() -> None:
    blocks = [Table(pl.DataFrame({"name": ["<b>x</b>"]}), "a & b"), FigureRef("f.png", "cap")]
    page = render_html(blocks, "t")
    assert "&lt;b&gt;x&lt;/b&gt;" in page and "<b>x</b>" not in page
    assert "a &amp; b" in page and 'src="f.png"' in page
    assert "![cap](f.png)" in render_markdown(blocks)


def test_trends_known_by_construction() -> None:
    t = trend_by_op(_emissions(), "nox_ppm", "falls")
    assert t["op"].to_list() == ["p1", "p2", "p10"] and t["monotonic"].all()
    assert t["values"][0].to_list() == [400.0, 370.0, 340.0, 310.0]
    assert trend_by_op(_emissions(), "co_ppm", "rises")["monotonic"].all()
    assert not trend_by_op(_emissions(), "co_ppm", "falls")["monotonic"].any()
    broken = trend_by_op(_emissions("p2"), "nox_ppm", "falls")
    assert broken["monotonic"].to_list() == [True, False, True]
    findings = trend_findings(_emissions("p2"), "LPG")
    assert findings[0] == "NOx falls with the LPG share except at p2 (2 of 3 OPs)."
    assert findings[1] == "CO rises with the LPG share at every OP (3 of 3 OPs)."
    assert findings[2].startswith("CO2 varies across fuels by at most 0.5 %")
    with pytest.raises(ValueError):
        trend_by_op(_emissions(), "nox_ppm", "up")


def test_grouped_bar_matrix_and_figures() -> None:
    em = _emissions()
    ops, fuels, mean, std = grouped_bar_table(em, "nox_ppm")
    assert ops == ["p1", "p2", "p10"] and fuels == FUELS
    np.testing.assert_allclose(mean[2], [600.0, 570.0, 540.0, 510.0])
    assert np.isnan(std).all()  # single measurements, no window std: no whiskers
    figs = plot_figures_11_to_14(em, "c1")
    assert set(figs) == {"fig11_nox", "fig12_co", "fig13_co2", "fig14_o2"}
    dpi = STYLE["dpi"]  # shared style: 8 x 4.5 in at the style's dpi
    assert _png_size(figs["fig11_nox"]) == (8 * dpi, round(4.5 * dpi))
    assert fuel_order(["DF70", "DF100", "X", "DF90"]) == ["DF100", "DF90", "DF70", "X"]


def test_sr_figure() -> None:
    sr = pl.DataFrame(
        {
            "op": ["p1"] * 4,
            "fuel": FUELS,
            "sr_nominal_pct": [0.0, 10.0, 20.0, 30.0],
            "sr_pct": [0.0, 10.3, 19.6, 30.4],
            "sr_se_pct": [0.0, 0.1, 0.1, 0.2],
        }
    )
    size = (10 * STYLE["dpi"], round(4.5 * STYLE["dpi"]))
    assert _png_size(plot_sr_measured_vs_nominal(sr)) == size


def test_written_report_is_complete(tmp_path) -> None:
    em = _emissions()
    figs = plot_figures_11_to_14(em)
    files = {f"{k}.png": v for k, v in figs.items()}
    sr_table = pl.DataFrame({"OP": ["p1"], "Fuel": ["DF80"], "SR measured [%]": [19.64]})
    blocks = campaign_report_blocks(
        "c1",
        fuel_properties=fuel_properties_table(),  # diesel and the paper's LPG
        substitution_ratio_table=sr_table,
        emissions_by_op=em.filter(pl.col("fuel").is_not_null()),
        figures={k: f"{k}.png" for k in figs},
        checks=["Carbon balance closes within 2 % for 28 of 28 measurements."],
    )
    written = write_files_atomic(
        tmp_path, report_files(blocks, figures_png=files, title="c1")
    )  # the storage layer writes what the report renders
    md = written["report.md"].read_text()
    for name in files:
        assert f"]({name})" in md and (tmp_path / name).stat().st_size > 1000
    assert "| p1 | DF80 | 19.6 |" in md  # SR to 0.1 %-points
    assert "NOx falls with the LPG share at every OP (3 of 3 OPs)." in md
    assert "Dual-fuel diesel/LPG results" in md  # the gas named by its fuel_properties row
    assert "No combustion metrics available." in md  # a section without data says so
    assert md.index("Fig. 11") < md.index("Fig. 14") < md.index("## Cycle-weighted")
    assert "Carbon balance closes" in written["report.html"].read_text()
    assert not list(tmp_path.glob(".*tmp"))  # no temporary files left behind
    assert written["report.md"].stat().st_mode & 0o777 == 0o644  # readable, like any report
    with pytest.raises(ValueError):
        report_files(blocks, name="../evil")
    with pytest.raises(ValueError):
        write_files_atomic(tmp_path, {"../evil.md": b""})


def test_write_campaign_report_one_call(tmp_path) -> None:
    from pipelines.report.content import campaign_report_files, mean_by_op_and_fuel
    from pipelines.report.figures_cycle import figure_png, new_figure

    em = _emissions().with_columns(campaign=pl.lit("c1"))
    em = pl.concat([em, em.filter(pl.col("op") == "p2").with_columns(pl.col("nox_ppm") + 10.0)])
    em = pl.concat([em, em.head(1).with_columns(campaign=pl.lit("other"), nox_ppm=pl.lit(1e6))])
    sr = pl.DataFrame(
        {
            "campaign": ["c1"] * 4,
            "op": ["p1"] * 4,
            "fuel": FUELS,
            "sr_nominal_pct": [0.0, 10.0, 20.0, 30.0],
            "sr_pct": [0.0, 10.3, 19.6, 30.4],
        }
    )
    table = mean_by_op_and_fuel(em.filter(pl.col("campaign") == "c1"), ["nox_ppm", "missing"])
    assert table.columns == ["op", "fuel", "nox_ppm"]
    assert (
        table["op"].to_list()[::4] == ["p1", "p2", "p10"] and table["fuel"][:4].to_list() == FUELS
    )
    assert table.filter((pl.col("op") == "p2") & (pl.col("fuel") == "DF90"))["nox_ppm"].item() == (
        pytest.approx(475.0)
    )  # 470 and its repeat 480
    fig, _ = new_figure()
    files = campaign_report_files(
        "c1", emissions=em, substitution_ratio=sr,
        extra_figures_png={"fig10_p1": figure_png(fig)},
    )  # fmt: skip
    written = write_files_atomic(tmp_path, files)
    md = written["report.md"].read_text()
    assert "| p2 | DF90 | 475 |" in md  # NOx to 1 ppm
    assert "1000000" not in md  # the other campaign is left out
    assert "Fig. 10. Cylinder pressure and net heat release rate (NHRR) against crank" in md
    assert md.index("Fig. 10.") < md.index("## Emission characteristics")
    for png in ("fig11_nox.png", "fig14_o2.png", "sr_measured_vs_nominal.png", "fig10_p1.png"):
        assert f"]({png})" in md and (tmp_path / png).exists()


def test_change_summary_compacts_the_long_sql_answer() -> None:
    from pipelines.report.findings import change_summary

    rows = []
    for op, nox_pct, ca50_abs in (("p10", -20.0, 2.0), ("p1", -10.0, 1.0), ("p2", -15.0, 1.5)):
        for fuel in ("DF90", "DF100"):
            own = fuel == "DF90"
            rows += [
                {"campaign": "c", "op": op, "fuel": fuel, "metric": "nox_ppm",
                 "change_abs": -30.0 if own else 0.0, "change_pct": nox_pct if own else 0.0},
                {"campaign": "c", "op": op, "fuel": fuel, "metric": "ca50_deg",
                 "change_abs": ca50_abs if own else 0.0, "change_pct": 99.0 if own else 0.0},
                {"campaign": "c", "op": op, "fuel": fuel, "metric": "total_hr_j",
                 "change_abs": 1.0, "change_pct": 1.0},
            ]  # fmt: skip
    out = change_summary(pl.DataFrame(rows))
    assert out.columns == ["metric", "fuel", "change", "p1", "p2", "p10"]
    assert out.rows() == [
        ("nox_ppm", "DF90", "%", -10.0, -15.0, -20.0),
        ("ca50_deg", "DF90", "°CA", 1.0, 1.5, 2.0),  # angles: degrees, not % of an angle
    ]
    blocks = campaign_report_blocks("c", change_vs_df100=pl.DataFrame(rows))
    md = render_markdown(blocks)
    assert (
        "| Quantity | Fuel | Change in | p1 | p2 | p10 |" in md
        and "campaign" not in md.split("\n")[8]
    )


def test_op_selection_section_computes_its_paragraph_from_the_table() -> None:
    """The OP-selection section: the paper grid is the grid at the step the k-medoids rows carry;
    the paragraph names the grid's best |error| and the fewest k-medoids points that reach it."""
    from pipelines.report.findings import op_selection_summary
    from pipelines.report.render import render_markdown

    rows = []
    for sel, method, dn, dt, errs in [
        ("grid 300x40", "grid", 300.0, 40.0, {3: 40.0, 5: 30.0, 7: 20.0}),
        ("grid 600x80", "grid", 600.0, 80.0, {3: 5.0, 5: 3.0, 7: 2.0}),
        ("pam_time", "pam_time", 300.0, 40.0, {3: 25.0, 5: 15.0, 7: 4.0}),
    ]:
        for n, e in errs.items():
            for species, scale in (("fuel", 0.5), ("nox", 1.0)):
                rows.append(
                    {"method": method, "selection": sel, "speed_step_rpm": dn,
                     "torque_step_nm": dt, "n_ops": n, "species": species,
                     "abs_error_pct": e * scale}
                )  # fmt: skip
    errors = pl.DataFrame(rows)
    summary = op_selection_summary(errors)
    assert summary.columns == [
        "n_ops",
        "grid 300x40",
        "pam_time",
    ]  # the 600x80 grid is not the paper's
    assert summary["pam_time"].to_list() == [25.0, 15.0, 4.0]
    md = render_markdown(
        campaign_report_blocks(
            "c", op_selection_error=errors, figures={"fig_op_selection_error": "f.png"}
        )
    )
    assert "(grid 300x40) is at best 20.0 % off (N = 7)" in md
    assert "reaches that with N = 5." in md
    assert "](f.png)" in md
    assert "How well the operating points" not in render_markdown(campaign_report_blocks("c"))


def test_every_table_is_a_csv_and_a_sheet_with_units_and_a_download_link(tmp_path) -> None:
    """The report's tables as files: each one's CSV and a sheet of tables.xlsx, under the
    headers the printed table has (units included), every number as the frame holds it (not the
    printed rounding, which is the cell's format), and one link per table in the HTML."""
    import csv

    from openpyxl import load_workbook

    em = pl.DataFrame(
        {"op": ["p1", "p1"], "fuel": ["DF100", "DF70"], "nox_ppm": [222.123456, 149.5],
         "ca10_deg": [0.0098865, 1.857714]}
    )  # fmt: skip
    blocks = [
        Table(em, "Exhaust per OP and fuel"),
        Table(pl.DataFrame({"op": ["p1"], "sr_pct": [29.987]}), ""),
    ]
    written = write_files_atomic(tmp_path, report_files(blocks, title="t"))
    assert {"table_01_exhaust_per_op_and_fuel.csv", "table_02.csv", "tables.xlsx"} <= set(written)
    text = written["table_01_exhaust_per_op_and_fuel.csv"].read_text(encoding="utf-8-sig")
    rows = list(csv.reader(text.splitlines()))
    assert rows[0] == ["OP", "Fuel", "NOx [ppm]", "CA10 [°CA]"]
    assert [float(v) for v in rows[1][2:]] == [222.123456, 0.0098865]
    book = load_workbook(written["tables.xlsx"])
    sheet = "table_01_exhaust_per_op_and_fue"  # Excel's 31 characters
    assert book.sheetnames == [sheet, "table_02"]
    ws = book[sheet]
    assert ws["A1"].value == "Exhaust per OP and fuel"  # the caption above the header
    assert [c.value for c in ws[2]] == ["OP", "Fuel", "NOx [ppm]", "CA10 [°CA]"]
    assert ws["C4"].value == 149.5 and ws["D3"].value == pytest.approx(0.0098865)
    assert ws["C3"].number_format == "0" and ws["D3"].number_format == "0.0"
    assert [c.value for c in book["table_02"][1]] == ["OP", "SR measured [%]"]
    page = written["report.html"].read_text()
    assert page.count('href="tables.xlsx" download') == 2
    assert 'href="table_01_exhaust_per_op_and_fuel.csv" download' in page
    assert "[CSV](table_02.csv)" in written["report.md"].read_text()
