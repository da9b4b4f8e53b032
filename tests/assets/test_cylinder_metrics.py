"""Every cylinder in the warehouse: the shared processed campaign (one indicated cylinder, no
firing order) gives one ``cylinder_metrics`` row per measurement, the indicated cylinder's, equal
to ``combustion_metrics`` (same cycles, same analysis), and ``cylinder_balance`` shows no spread.
The per-cylinder figures against truth are tests/pipelines/measurement/test_cylinders.py."""

import pytest
from campaigns import ProcessedCampaign
from pipeline_cli import query

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("processed_campaign")]


def test_one_indicated_cylinder_row_per_measurement(processed_campaign: ProcessedCampaign) -> None:
    wh = processed_campaign.wh
    rows = query(
        wh,
        "SELECT c.measurement, c.cylinder, c.indicated, c.imep_net_bar, m.imep_net_bar AS m_imep, "
        "c.pmax_bar, m.pmax_bar AS m_pmax, c.n_cycles, m.n_cycles AS m_n, "
        "c.ca50_deg, m.ca50_deg AS m_ca50, m.mode "
        "FROM cylinder_metrics c JOIN combustion_metrics m USING (campaign, measurement) "
        "ORDER BY c.measurement",
    )
    assert rows["measurement"].to_list() == processed_campaign.measurements
    assert set(rows["cylinder"]) == {1} and all(rows["indicated"])
    for r in rows.iter_rows(named=True):  # combustion_metrics reads the float32 stored traces
        assert r["imep_net_bar"] == pytest.approx(r["m_imep"], rel=1e-6, abs=1e-6), r
        assert r["pmax_bar"] == pytest.approx(r["m_pmax"], rel=1e-6)
        assert r["n_cycles"] == r["m_n"]
        # the same charge and T_ivc: the fuel burn's CA50 as combustion_metrics' (NaN if motored)
        if r["mode"] == "fired":
            assert r["ca50_deg"] == pytest.approx(r["m_ca50"], abs=1e-3), r
    balance = query(wh, "SELECT n_cylinders, imep_net_spread_bar FROM cylinder_balance")
    assert balance.height == len(processed_campaign.measurements)
    assert set(balance["n_cylinders"]) == {1} and set(balance["imep_net_spread_bar"]) == {0.0}
