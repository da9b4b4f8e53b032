"""campaign.toml / measurement.toml validation and the landing layout (docs/bench_data.md)."""

from __future__ import annotations

import os
import re
from datetime import datetime
from pathlib import Path

import pytest
from signals import write_campaign, write_logs, write_measurement_toml

from pipelines.bench import contract as bc
from pipelines.bench.rules import RULES, fail
from pipelines.core.errors import BenchDataError


def _campaign(tmp_path: Path, **kw) -> Path:
    return write_campaign(tmp_path / "landing" / "golf4-ajm-2021", **kw)


def _measurement(campaign_dir: Path, name: str = "p5_DF80", **kw) -> Path:
    mdir = write_measurement_toml(campaign_dir / name, **kw)
    (mdir / "pressure.tdms").write_bytes(b"x")
    write_logs(mdir)
    return mdir


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new))


def test_campaign_parses_table5_engine(tmp_path: Path) -> None:
    c = bc.read_campaign(_campaign(tmp_path))
    assert c.name == "golf4-ajm-2021"
    assert c.cylinders == 4 and c.indicated_cylinder == 1 and c.pulses_per_rev == 360
    # paper Table 5: displacement 1896 cm^3 from bore 79.5 mm, stroke 95.5 mm, 4 cylinders
    assert c.cylinders * c.geometry.displacement_m3 * 1e6 == pytest.approx(1896, abs=1.0)
    assert c.geometry.compression_ratio == 18.0
    assert c.index_to_tdc_deg == pytest.approx(87.3)
    assert c.loss_angle_deg is None
    assert c.pressure_unit == "bar"
    assert set(c.fuels) == {"DF100", "DF80"}
    df80 = c.fuels["DF80"]
    assert df80.gas == "LPG" and df80.diesel_energy_share == 0.8
    assert df80.gas_composition == {"propane": 0.4, "butane": 0.6}
    assert c.fuels["DF100"].gas is None


def test_optional_keys(tmp_path: Path) -> None:
    c = bc.read_campaign(_campaign(tmp_path, index_to_tdc_deg=None, loss_angle_deg=0.8))
    assert c.index_to_tdc_deg is None and c.loss_angle_deg == 0.8


@pytest.mark.parametrize(
    ("old", "new", "rule"),
    [
        ("cylinders = 4\n", "", "missing-key"),
        ("cylinders = 4\n", "cylinders = 4\ncylinder = 4\n", "unknown-key"),
        ("cylinders = 4", 'cylinders = "four"', "wrong-type"),
        ("cylinders = 4", "cylinders = 4.0", "wrong-type"),
        ("bore_mm = 79.5", "bore_mm = -79.5", "invalid-value"),
        ("bore_mm = 79.5", "bore_mm = nan", "invalid-value"),
        ("conrod_mm = 144.0", "conrod_mm = 40.0", "invalid-value"),
        ("indicated_cylinder = 1", "indicated_cylinder = 5", "invalid-value"),
        ("pulses_per_rev = 360", "pulses_per_rev = 360.5", "wrong-type"),
        ('unit = "bar"', 'unit = "psi"', "invalid-unit"),
        ('unit = "bar"\nbar_per_volt = 1.0', 'unit = "V"', "missing-key"),
        ("propane = 0.4", "propane = 0.5", "invalid-value"),
        ('gas = "LPG"\n', "", "missing-key"),
        ("[pressure_sensor]", "[pressure_sensors]", "missing-key"),
        ("[fuels.DF100]", "[fuels.DF/100]", "invalid-toml"),
        ("[fuels.DF100]", '[fuels."DF 100"]', "invalid-name"),
        ("name = ", "name == ", "invalid-toml"),
    ],
)
def test_campaign_refusals(tmp_path: Path, old: str, new: str, rule: str) -> None:
    cdir = _campaign(tmp_path)
    _edit(cdir / "campaign.toml", old, new)
    with pytest.raises(BenchDataError) as err:
        bc.read_campaign(cdir)
    assert err.value.rule == rule
    assert err.value.path.endswith("campaign.toml")


@pytest.mark.parametrize(
    ("old", "new", "detail"),
    [
        ("bore_mm = 79.5", "bore_mm = -79.5", "[engine].bore_mm must be positive, got -79.5"),
        ("cylinders = 4\n", "", "[engine] lacks ['cylinders']; they are required"),
        ("pulses_per_rev = 360", "pulses_per_rev = true", "[encoder].pulses_per_rev must be an "
         "integer, got True"),
        ("propane = 0.4", "propane = 1.4", "[fuels.DF80].gas_composition.propane must be in "
         "[0.0, 1.0], got 1.4"),
        ('unit = "bar"', "unit = 3", "[pressure_sensor].unit 3 must be 'bar' or 'V'"),
        ("[pressure_sensor]", "[pressure_sensors]", "campaign.toml lacks ['pressure_sensor']; they "
         "are required"),
    ],
)  # fmt: skip
def test_refusals_name_the_key_and_the_rule(
    tmp_path: Path, old: str, new: str, detail: str
) -> None:
    cdir = _campaign(tmp_path)
    _edit(cdir / "campaign.toml", old, new)
    with pytest.raises(BenchDataError) as err:
        bc.read_campaign(cdir)
    assert err.value.detail == detail


def test_documentation_keys_are_accepted(tmp_path: Path) -> None:
    cdir = _campaign(tmp_path)
    _edit(cdir / "campaign.toml", "cylinders = 4\n", 'cylinders = 4\nnotes = "bench 2"\n')
    assert bc.read_campaign(cdir).cylinders == 4
    _edit(cdir / "campaign.toml", 'notes = "bench 2"', "notes = 2")  # not a string: refused
    with pytest.raises(BenchDataError, match="unknown-key"):
        bc.read_campaign(cdir)


def test_campaign_file_rules(tmp_path: Path) -> None:
    cdir = _campaign(tmp_path)
    (cdir / "campaign.toml").write_bytes(b"")
    with pytest.raises(BenchDataError) as err:
        bc.read_campaign(cdir)
    assert err.value.rule == "empty-file"
    (cdir / "campaign.toml").unlink()
    with pytest.raises(BenchDataError) as err:
        bc.read_campaign(cdir)
    assert err.value.rule == "missing-file"


@pytest.mark.parametrize("name", ["golf 4", "golf4..x", "golf4$", "é"])
def test_invalid_campaign_names(tmp_path: Path, name: str) -> None:
    cdir = write_campaign(tmp_path / "landing" / name)
    with pytest.raises(BenchDataError) as err:
        bc.read_campaign(cdir)
    assert err.value.rule == "invalid-name"


def test_symlink_out_of_landing_is_refused(tmp_path: Path) -> None:
    cdir = _campaign(tmp_path)
    outside = write_measurement_toml(tmp_path / "elsewhere" / "m1")
    (outside / "pressure.tdms").write_bytes(b"x")
    os.symlink(outside, cdir / "m1")
    campaign = bc.read_campaign(cdir)
    with pytest.raises(BenchDataError) as err:
        bc.read_measurement(cdir / "m1", campaign)
    assert err.value.rule == "symlink-escape"
    # a symlinked file escaping the landing folder is refused too
    mdir = _measurement(cdir, "m2")
    (mdir / "pressure.tdms").unlink()
    os.symlink(outside / "pressure.tdms", mdir / "pressure.tdms")
    with pytest.raises(BenchDataError) as err:
        bc.read_measurement(mdir, campaign)
    assert err.value.rule == "symlink-escape"
    # a symlink that stays inside the landing folder is fine
    mdir3 = _measurement(cdir, "m3")
    (mdir3 / "pressure.tdms").unlink()
    os.symlink(cdir / "m2" / "emissions.csv", mdir3 / "pressure.csv")
    assert bc.read_measurement(mdir3, campaign).pressure_file.name == "pressure.csv"


def test_measurement_parses(tmp_path: Path) -> None:
    cdir = _campaign(tmp_path)
    m = bc.read_measurement(_measurement(cdir), bc.read_campaign(cdir))
    assert (m.campaign, m.name, m.op, m.fuel, m.mode) == (
        "golf4-ajm-2021",
        "p5_DF80",
        "p5",
        "DF80",
        "fired",
    )
    assert m.speed_rpm == 1690.0 and m.torque_nm == 71.0
    assert m.intake_manifold_pressure_bar == 1.12 and m.ambient_pressure_bar == 1.013
    assert m.recorded_at == datetime(2021, 7, 13, 10, 15)
    assert m.pressure_file.name == "pressure.tdms"
    assert m.emissions_file is not None and m.fuel_scales_file is not None


def test_motored_measurement_ignores_fuel_and_logs(tmp_path: Path) -> None:
    cdir = _campaign(tmp_path)
    mdir = write_measurement_toml(cdir / "motored_1690", mode="motored", torque_nm=0)
    (mdir / "pressure.csv").write_text("x")
    m = bc.read_measurement(mdir, bc.read_campaign(cdir))
    assert m.mode == "motored" and m.fuel is None and m.emissions_file is None


@pytest.mark.parametrize(
    ("old", "new", "rule"),
    [
        ('fuel = "DF80"', 'fuel = "DF60"', "unknown-fuel"),
        ('fuel = "DF80"\n', "", "missing-key"),
        ('mode = "fired"', 'mode = "idle"', "invalid-value"),
        ('op = "p5"', 'op = "p5/../x"', "invalid-name"),
        ("speed_rpm = 1690.0", "speed_rpm = 0", "invalid-value"),
        ("speed_rpm = 1690.0", 'speed_rpm = "1690"', "wrong-type"),
        (
            "intake_manifold_pressure_bar = 1.12",
            "intake_manifold_pressure_bar = -1",
            "invalid-value",
        ),
        ("recorded_at = 2021-07-13T10:15:00", 'recorded_at = "yesterday"', "wrong-type"),
        ("torque_nm = 71.0\n", "torque_nm = 71.0\ntorque = 3\n", "unknown-key"),
        ("ambient_pressure_bar = 1.013\n", "", "missing-key"),
    ],
)
def test_measurement_refusals(tmp_path: Path, old: str, new: str, rule: str) -> None:
    cdir = _campaign(tmp_path)
    mdir = _measurement(cdir)
    _edit(mdir / "measurement.toml", old, new)
    with pytest.raises(BenchDataError) as err:
        bc.read_measurement(mdir, bc.read_campaign(cdir))
    assert err.value.rule == rule
    assert err.value.path.endswith("measurement.toml")


def test_measurement_file_rules(tmp_path: Path) -> None:
    cdir = _campaign(tmp_path)
    campaign = bc.read_campaign(cdir)
    mdir = _measurement(cdir)
    (mdir / "pressure.csv").write_text("x")
    with pytest.raises(BenchDataError) as err:
        bc.read_measurement(mdir, campaign)
    assert err.value.rule == "ambiguous-pressure-file"
    (mdir / "pressure.csv").unlink()
    (mdir / "pressure.tdms").unlink()
    with pytest.raises(BenchDataError) as err:
        bc.read_measurement(mdir, campaign)
    assert err.value.rule == "missing-file"
    (mdir / "pressure_ca.csv").write_text("x")
    (mdir / "emissions.csv").unlink()
    with pytest.raises(BenchDataError) as err:
        bc.read_measurement(mdir, campaign)
    assert (err.value.rule, Path(err.value.path).name) == ("missing-file", "emissions.csv")
    assert bc.read_measurement(mdir, campaign, require_logs=False).emissions_file is None
    bad = write_measurement_toml(cdir / "p5 DF80")
    with pytest.raises(BenchDataError) as err:
        bc.read_measurement(bad, campaign)
    assert err.value.rule == "invalid-name"


def test_discover_lists_complete_measurements_only(tmp_path: Path) -> None:
    cdir = _campaign(tmp_path)
    _measurement(cdir, "b_complete")
    _measurement(cdir, "a_complete")
    (cdir / "writing").mkdir()
    ((cdir / "writing") / "pressure.tdms").write_bytes(b"x")  # measurement.toml not yet written
    write_measurement_toml(cdir / "no_pressure")
    (tmp_path / "landing" / "not_a_campaign" / "m").mkdir(parents=True)
    found = bc.discover_measurements(tmp_path / "landing")
    assert [m.name for _, m in found] == ["a_complete", "b_complete"]
    assert all(c == cdir for c, _ in found)
    assert bc.discover_measurements(tmp_path / "absent") == []


def test_rule_table_is_complete_and_stable() -> None:
    ids = [r.id for r in RULES]
    assert len(ids) == len(set(ids))
    assert all(re.fullmatch(r"[a-z]+(-[a-z]+)*", i) for i in ids)
    assert all(r.description for r in RULES)
    # every rule id raised anywhere in the readers is listed (and fail() refuses unlisted ones)
    root = Path(bc.__file__).parent
    used: set[str] = set()
    for mod in sorted(root.glob("*.py")):
        text = mod.read_text()
        used |= set(re.findall(r'fail\(\s*[^,]+,\s*"([a-z-]+)"', text))
    assert used, "no fail() calls found"
    assert used <= set(ids), used - set(ids)
    with pytest.raises(AssertionError):
        fail("x", "no-such-rule", "")


def test_date_only_recorded_at_is_midnight(tmp_path: Path) -> None:
    cdir = _campaign(tmp_path)
    mdir = _measurement(cdir)
    _edit(mdir / "measurement.toml", "2021-07-13T10:15:00", "2021-07-13")
    m = bc.read_measurement(mdir, bc.read_campaign(cdir))
    assert m.recorded_at == datetime(2021, 7, 13, 0, 0)


def test_names_differing_only_in_case_are_both_refused(tmp_path: Path) -> None:
    cdir = _campaign(tmp_path)
    campaign = bc.read_campaign(cdir)
    first = _measurement(cdir, "p5_DF80")
    assert bc.read_measurement(first, campaign).name == "p5_DF80"
    second = _measurement(cdir, "P5_df80")
    for mdir, twin in ((first, "P5_df80"), (second, "p5_DF80")):
        with pytest.raises(BenchDataError) as err:
            bc.read_measurement(mdir, campaign)
        assert err.value.rule == "duplicate-name" and twin in str(err.value)
    (cdir / "P5_df80.txt").write_text("a file, not a measurement folder")
    second.rename(cdir / "p6_DF80")
    assert bc.read_measurement(first, campaign).name == "p5_DF80"


def test_operating_point_must_come_from_the_clustering(tmp_path: Path) -> None:
    cdir = _campaign(tmp_path)
    mdir = write_measurement_toml(cdir / "motored_1690", mode="motored", torque_nm=0)
    (mdir / "pressure.csv").write_text("x")
    m = bc.read_measurement(mdir, bc.read_campaign(cdir))
    bc.check_operating_point(m, {m.op, "p1"})  # a planned OP passes
    with pytest.raises(BenchDataError) as err:
        bc.check_operating_point(m, {"p1", "p2"})
    assert err.value.rule == "unknown-op"
    assert err.value.path.endswith("measurement.toml") and repr(m.op) in str(err.value)


def test_campaign_names_its_vehicle_and_gets_its_operating_points(tmp_path: Path) -> None:
    cdir = _campaign(tmp_path)
    plain = bc.read_campaign(cdir)
    assert plain.vehicle is None
    _edit(cdir / "campaign.toml", "[engine]", 'vehicle = "Golf IV"\n\n[engine]')
    named = bc.read_campaign(cdir)
    assert named.vehicle == "Golf IV"
    golf = {"p1": (1200.0, 1500.0, 0.0, 40.0, 1391.0, 25.0)}
    passat = {"p1": (1500.0, 1800.0, 40.0, 80.0, 1650.0, 60.0)}
    assert bc.operating_points_of_vehicle(named, {"Golf IV": golf, "Passat": passat}) is golf
    assert bc.operating_points_of_vehicle(plain, {"Golf IV": golf}) is golf  # the warehouse's one
    assert bc.operating_points_of_vehicle(named, {None: passat}) is passat  # unnamed table
    with pytest.raises(BenchDataError) as err:
        bc.operating_points_of_vehicle(named, {"Passat": passat})
    assert err.value.rule == "unknown-vehicle"
    assert "'Golf IV'" in str(err.value) and "'Passat'" in str(err.value)
    with pytest.raises(BenchDataError) as err:  # two vehicles held, none named
        bc.operating_points_of_vehicle(plain, {"Golf IV": golf, "Passat": passat})
    assert err.value.rule == "unknown-vehicle"
    # none named, two held: the vehicle recorded while it was the only one, if still held
    both = {"Golf IV": golf, "Passat": passat}
    assert bc.operating_points_of_vehicle(plain, both, "Golf IV") is golf
    assert bc.operating_points_of_vehicle(named, both, "Passat") is golf  # the name comes first
    with pytest.raises(BenchDataError):
        bc.operating_points_of_vehicle(plain, both, "Polo")  # recorded, but no longer held
    _edit(cdir / "campaign.toml", 'vehicle = "Golf IV"', "vehicle = 3")
    with pytest.raises(BenchDataError) as err:
        bc.read_campaign(cdir)
    assert err.value.rule == "wrong-type"


def test_set_point_mismatch_names_both_values(tmp_path: Path) -> None:
    cdir = _campaign(tmp_path)
    mdir = _measurement(cdir, "p5_DF80", speed_rpm=3000, torque_nm=60)
    m = bc.read_measurement(mdir, bc.read_campaign(cdir))
    near = {m.op: (1500.0, 1800.0, 40.0, 80.0, 1638.0, 58.0)}
    with pytest.raises(BenchDataError) as err:
        bc.check_operating_point(m, near)
    text = str(err.value)
    assert err.value.rule == "op-set-point-mismatch"
    assert "= 3000" in text and "planned at 1638 rpm / 58 N m" in text


def test_strict_set_point_check_asks_for_the_cell_itself(tmp_path: Path) -> None:
    cdir = _campaign(tmp_path)
    campaign = bc.read_campaign(cdir)
    cell = {"p5": (1500.0, 1800.0, 40.0, 80.0, 1638.0, 58.0)}
    fired = bc.read_measurement(
        _measurement(cdir, "p5_DF80", speed_rpm=1690, torque_nm=85), campaign
    )
    bc.check_operating_point(fired, cell)  # 5 N m above the cell: inside the default 2-cell margin
    with pytest.raises(BenchDataError) as err:
        bc.check_operating_point(fired, cell, margin_cells=0.0)
    assert err.value.rule == "op-set-point-mismatch"
    assert "torque_nm = 85 outside [40, 80]" in str(err.value) and "58 N m" in str(err.value)
    mdir = write_measurement_toml(cdir / "motored_1690", mode="motored", torque_nm=0, op="p5")
    (mdir / "pressure.csv").write_text("x")
    motored = bc.read_measurement(mdir, campaign)
    bc.check_operating_point(motored, cell, margin_cells=0.0)  # speed in range, torque not judged
    slow = {"p5": (1800.0, 2100.0, 40.0, 80.0)}  # no planned point: the message names the cell
    with pytest.raises(BenchDataError) as err:
        bc.check_operating_point(motored, slow, margin_cells=0.0)
    assert "speed_rpm = 1690 outside [1800, 2100]" in str(err.value)
