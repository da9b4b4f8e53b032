"""One natural ordering of OPs and fuels (pipelines/core/ordering.py), used by every table and legend."""

from pipelines.core.ordering import fuel_key, fuel_order, natural_key, op_order


def test_operating_points_sort_by_their_number() -> None:
    assert op_order(["p10", "p2", "p1", "p2"]) == ["p1", "p2", "p10"]
    assert sorted(["fig10_p10", "fig10_p9"], key=natural_key) == ["fig10_p9", "fig10_p10"]


def test_fuels_sort_by_falling_diesel_share_then_others() -> None:
    fuels = ["DF70", "B7", "DF100", "hydrogen", "DF80", "DF90", "DF100"]
    assert fuel_order(fuels) == ["DF100", "DF90", "DF80", "DF70", "B7", "hydrogen"]
    assert fuel_key("df80") < fuel_key("df70")


def test_every_figure_and_table_module_uses_the_one_ordering() -> None:
    from pipelines.report import content, figures_combustion, figures_emissions, findings

    for module in (content, findings, figures_combustion, figures_emissions):
        assert module.fuel_order is fuel_order
