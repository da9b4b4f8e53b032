"""The shared TOML value rules (pipelines/core/toml_values.py) and how each caller names the file."""

import pytest

from pipelines.core import toml_values as tv
from pipelines.core.toml_values import TomlValueError


@pytest.mark.parametrize(
    ("table", "kwargs", "rule", "words"),
    [
        ({}, {}, "missing-key", "missing key 'x'"),
        ({"x": True}, {}, "wrong-type", "must be a number"),
        ({"x": "1"}, {}, "wrong-type", "must be a number"),
        ({"x": float("nan")}, {}, "invalid-value", "finite"),
        ({"x": 0}, {"positive": True}, "invalid-value", "positive"),
        ({"x": 5}, {"hi": 2.0}, "invalid-value", "at most 2.0"),
        ({"x": -1}, {"lo": 0.0}, "invalid-value", "at least 0.0"),
        ({"x": 9}, {"lo": 0.0, "hi": 1.0}, "invalid-value", "in [0.0, 1.0]"),
    ],
)
def test_number_rules(table, kwargs, rule, words) -> None:
    with pytest.raises(TomlValueError) as err:
        tv.number(table, "x", "engine", **kwargs)
    assert err.value.rule == rule and words in err.value.detail and err.value.key == "engine.x"


def test_number_default_integer_string_and_arrays() -> None:
    assert tv.number({}, "x", "s", default=3.0) == 3.0
    assert tv.number({"x": 2}, "x", "s", lo=0.0, hi=2.0) == 2.0
    assert tv.integer({"n": 4}, "n", "s") == 4
    with pytest.raises(TomlValueError, match="integer"):
        tv.integer({"n": 4.0}, "n", "s")
    with pytest.raises(TomlValueError, match=">= 1"):
        tv.integer({"n": 0}, "n", "s")
    with pytest.raises(TomlValueError, match="non-empty string"):
        tv.string({"name": " "}, "name", "s")
    assert tv.numbers({"a": [1, 2.5]}, "a", "s") == (1.0, 2.5)
    with pytest.raises(TomlValueError, match="at least 2 numbers"):
        tv.numbers({"a": [1]}, "a", "s")
    with pytest.raises(TomlValueError, match="every element must be a number"):
        tv.numbers({"a": [1, "2"]}, "a", "s")


def test_unknown_and_missing_keys_but_documentation_is_allowed() -> None:
    tv.check_keys({"a": 1, "a_source": "Table 2", "notes": "x"}, "t", {"a"})
    with pytest.raises(TomlValueError) as err:
        tv.check_keys({"a": 1, "cylindres": 4}, "t", {"a"}, {"cylinders"})
    assert err.value.rule == "unknown-key" and err.value.key == "t.cylindres"
    with pytest.raises(TomlValueError, match="lacks"):
        tv.check_keys({}, "t", {"a"})
    with pytest.raises(TomlValueError, match="must be a table"):
        tv.table({"t": 1}, "t")
    assert tv.table({}, "t", required=False) == {}


def test_both_callers_name_the_file(tmp_path) -> None:
    from pipelines.core.errors import BenchDataError, ConfigError
    from pipelines.cycle.vehicle import _number

    with pytest.raises(ConfigError, match=r"v\.toml: \[engine\.x\]"):
        _number({"x": -1}, "engine", "x", tmp_path / "v.toml")
    from signals import write_campaign

    from pipelines.bench.contract import read_campaign

    cdir = write_campaign(tmp_path / "landing" / "c1")
    path = cdir / "campaign.toml"
    path.write_text(path.read_text().replace("bore_mm = 79.5", 'bore_mm = "a"'))
    with pytest.raises(BenchDataError) as err:
        read_campaign(cdir)
    assert err.value.rule == "wrong-type" and err.value.path.endswith("campaign.toml")
    assert err.value.detail == "[engine].bore_mm must be a number, got 'a'"
