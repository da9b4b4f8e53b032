"""A measured TDC (campaign.toml [tdc], a capacitive probe) instead of the motored peak + loss
angle: parsed and checked, preferred over every other source, and used by the crank-angle
conversion (a known capture whose index pulse lies 87.3 deg before firing TDC)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from signals import known_capture, write_campaign, write_logs, write_measurement_toml, write_tdms

from pipelines.bench.config import CrankAngleConfig
from pipelines.bench.contract import MeasuredTdc, read_campaign, read_measurement
from pipelines.bench.crank_angle import pressure_cycles_from_capture
from pipelines.bench.loss_angle import LOSS_ANGLE_METHOD
from pipelines.bench.readers import read_pressure_capture
from pipelines.bench.tdc import TDC_SOURCES, TdcEstimate, campaign_tdc_reference
from pipelines.core.errors import BenchDataError

TRUE_INDEX_TO_TDC_DEG = 87.3  # known_capture's default


def _campaign(tmp_path: Path, tdc_table: str | None, **kw) -> Path:
    cdir = write_campaign(tmp_path / "landing" / "c1", **kw)
    if tdc_table is not None:
        with (cdir / "campaign.toml").open("a") as fh:
            fh.write(f"\n[tdc]\n{tdc_table}\n")
    return cdir


def _estimate(deg: float, method: str = LOSS_ANGLE_METHOD) -> TdcEstimate:
    return TdcEstimate(deg, deg - 0.7, 0.7, method, 1690.0, 20, 48.0)


def test_measured_tdc_is_parsed(tmp_path: Path) -> None:
    table = 'measured_deg = 87.25\nuncertainty_deg = 0.05\nsource = "capacitive probe 2629C"'
    c = read_campaign(_campaign(tmp_path, table, index_to_tdc_deg=None))
    assert c.measured_tdc == MeasuredTdc(87.25, "capacitive probe 2629C", 0.05)
    c = read_campaign(_campaign(tmp_path / "b", "measured_deg = -1.5", index_to_tdc_deg=None))
    assert c.measured_tdc == MeasuredTdc(-1.5, "measured", None)
    assert read_campaign(_campaign(tmp_path / "c", None)).measured_tdc is None


@pytest.mark.parametrize(
    ("table", "rule", "needle"),
    [
        ("uncertainty_deg = 0.1", "missing-key", "measured_deg"),
        ('measured_deg = "87"', "wrong-type", "measured_deg"),
        ("measured_deg = 87.0\nuncertainty_deg = -0.1", "invalid-value", "uncertainty_deg"),
        ("measured_deg = 900.0", "invalid-value", "measured_deg"),
        ("measured_deg = 87.0\nprobe = 1", "unknown-key", "probe"),
    ],
)
def test_measured_tdc_refusals(tmp_path: Path, table: str, rule: str, needle: str) -> None:
    with pytest.raises(BenchDataError) as err:
        read_campaign(_campaign(tmp_path, table, index_to_tdc_deg=None))
    assert err.value.rule == rule and needle in str(err.value)
    assert Path(err.value.path).name == "campaign.toml"


def test_two_tdcs_are_refused(tmp_path: Path) -> None:
    with pytest.raises(BenchDataError) as err:
        read_campaign(_campaign(tmp_path, "measured_deg = 87.0", index_to_tdc_deg=87.3))
    assert err.value.rule == "invalid-value" and "keep one" in err.value.detail


def test_source_order(tmp_path: Path) -> None:
    """measured > configured > motored > recorded; the motored estimates of the domain are
    combined as before (circular mean in the time domain, mean shift in the crank domain)."""
    measured = read_campaign(
        _campaign(
            tmp_path / "m", "measured_deg = 87.1\nuncertainty_deg = 0.1", index_to_tdc_deg=None
        )
    )
    configured = read_campaign(_campaign(tmp_path / "c", None, index_to_tdc_deg=86.0))
    plain = read_campaign(_campaign(tmp_path / "p", None, index_to_tdc_deg=None))
    motored = [_estimate(359.5), _estimate(0.5)]  # circular mean 0, arithmetic mean 180
    for domain in ("time", "crank"):
        ref = campaign_tdc_reference(measured, domain, motored)
        assert (ref.deg, ref.source, ref.uncertainty_deg) == (87.1, "measured", 0.1)
    ref = campaign_tdc_reference(configured, "time", motored)
    assert (ref.deg, ref.source) == (86.0, "configured") and math.isnan(ref.uncertainty_deg)
    # index_to_tdc_deg is an encoder angle: it never shifts a crank-angle file
    assert campaign_tdc_reference(configured, "crank", []).source == "recorded"
    ref = campaign_tdc_reference(plain, "time", motored)
    assert ref.source == "motored" and ref.deg % 360.0 == pytest.approx(0.0, abs=1e-9)
    assert "2 motored recording(s)" in ref.note and LOSS_ANGLE_METHOD in ref.note
    ref = campaign_tdc_reference(plain, "crank", [_estimate(0.4), _estimate(0.6)])
    assert (ref.source, ref.deg) == ("motored", pytest.approx(0.5))
    ref = campaign_tdc_reference(plain, "crank", [])
    assert (ref.deg, ref.source) == (0.0, "recorded")
    with pytest.raises(BenchDataError) as err:
        campaign_tdc_reference(plain, "time", [])
    assert err.value.rule == "tdc-not-found" and "[tdc] measured_deg" in err.value.detail
    assert {"measured", "configured", "motored", "recorded"} == set(TDC_SOURCES)


def test_measured_tdc_references_the_cycles(tmp_path: Path) -> None:
    """A probe TDC equal to the true one gives the cycles of the configured true angle; one
    1 deg off moves the whole cycle by 1 deg (the peak of the motored-like compression)."""
    cap = known_capture(n_cycles=6.5, fired=False)
    cfg = CrankAngleConfig(min_cycles=4)
    results = {}
    for name, table, index in (
        ("configured", None, TRUE_INDEX_TO_TDC_DEG),
        ("measured", f"measured_deg = {TRUE_INDEX_TO_TDC_DEG}", None),
        ("off", f"measured_deg = {TRUE_INDEX_TO_TDC_DEG + 1.0}", None),
    ):
        cdir = _campaign(tmp_path / name, table, index_to_tdc_deg=index)
        mdir = write_measurement_toml(cdir / "m1", mode="motored")
        write_logs(mdir)
        write_tdms(mdir / "pressure.tdms", cap)
        c = read_campaign(cdir)
        m = read_measurement(mdir, c)
        ref = campaign_tdc_reference(c, "time", [_estimate(95.0)])  # a motored one is ignored
        cycles = pressure_cycles_from_capture(
            read_pressure_capture(m, c), m, c, index_to_tdc_deg=ref.deg, config=cfg
        )
        results[name] = (ref, cycles)
    (rc, cc), (rm, cm), (_, co) = results["configured"], results["measured"], results["off"]
    assert (rc.source, rm.source) == ("configured", "measured")
    np.testing.assert_array_equal(cm.mean_bar, cc.mean_bar)
    peak = {k: v[1].crank_deg[np.argmax(v[1].mean_bar)] for k, v in results.items()}
    assert abs(peak["configured"]) <= 0.2  # motored-like: peak at TDC (no loss in this model)
    assert peak["off"] - peak["measured"] == pytest.approx(-1.0, abs=0.11)
    assert co.tdc_offset_deg == pytest.approx(TRUE_INDEX_TO_TDC_DEG + 1.0)
