"""The asset config of ``heat_release``/``combustion_metrics`` (``HeatReleaseSettings``) is made
from ``pipelines.combustion.heat_release.HeatReleaseConfig``: its launchpad keys, types and
defaults are an interface, pinned here; a value it takes reaches the dataclass, whose validation
messages reach the run."""

from __future__ import annotations

import dataclasses
import warnings
from typing import Literal

import dagster as dg
import pytest

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from assets.defs.combustion import (
        HeatReleaseSettings,
        _config_from_dataclass,
        _dataclass_from_config,
    )
from pipelines.combustion.heat_release import HeatReleaseConfig

LAUNCHPAD = {
    "gamma_model": ("StringSourceType", "constant"),
    "gamma": ("Float", 1.35),
    "wall_heat": ("StringSourceType", ""),
    "wall_temperature_k": ("Float", 450.0),
    "wall_heat_calibration": ("StringSourceType", "motored"),
    "filter_kind": ("StringSourceType", "butterworth"),
    "filter_cutoff_per_deg": ("Float", 0.4),
    "ivc_deg": ("Float", -140.0),
    "evo_deg": ("Float", 130.0),
    "fuel_burn": ("BoolSourceType", True),
    "soc_search_start_deg": ("Float", -50.0),
    "soc_rate_threshold_fraction": ("Float", 0.02),
}


def test_launchpad_keys_types_and_defaults_are_kept() -> None:
    fields = HeatReleaseSettings.to_config_schema().as_field().config_type.fields
    got = {
        name: (f.config_type.key.removeprefix("Noneable."), f.default_value)
        for name, f in fields.items()
    }
    assert list(got) == list(LAUNCHPAD)
    assert got == LAUNCHPAD


def test_the_defaults_are_the_dataclass_defaults() -> None:
    assert HeatReleaseSettings().heat_release_config() == HeatReleaseConfig()


def test_values_reach_the_dataclass_and_empty_wall_heat_is_none() -> None:
    cfg = HeatReleaseSettings(
        gamma_model="brunt", wall_heat="hohenberg", soc_rate_threshold_fraction=0.05
    ).heat_release_config()
    assert (cfg.gamma_model, cfg.wall_heat, cfg.soc_rate_threshold_fraction) == (
        "brunt",
        "hohenberg",
        0.05,
    )
    assert HeatReleaseSettings(wall_heat="").heat_release_config().wall_heat is None
    assert cfg.burn_iterations == HeatReleaseConfig().burn_iterations  # not a launchpad key


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"gamma_model": "ideal"}, "gamma_model must be 'constant' or 'brunt'"),
        ({"wall_heat": "annand"}, "wall_heat must be None, 'woschni' or 'hohenberg'"),
        ({"filter_kind": "bessel"}, "filter_kind must be 'butterworth' or 'none'"),
        ({"ivc_deg": 140.0}, "ivc_deg must precede evo_deg"),
        ({"soc_rate_threshold_fraction": 1.5}, "soc_rate_threshold_fraction is a fraction"),
    ],
)
def test_the_dataclass_validation_messages_reach_the_run(values: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        HeatReleaseSettings(**values).heat_release_config()


@dataclasses.dataclass(frozen=True)
class _Toy:
    kind: Literal["a", "b"] = "a"
    model: Literal["x", "y"] | None = None
    scale: float = 2.0
    passes: int = 3
    hidden: float = 7.0


def test_a_dataclass_field_named_appears_with_its_type_and_default() -> None:
    cls = _config_from_dataclass(_Toy, frozenset({"kind", "model", "scale", "passes"}))
    assert issubclass(cls, dg.Config)
    assert cls().model_dump() == {"kind": "a", "model": "", "scale": 2.0, "passes": 3}
    assert _dataclass_from_config(_Toy, cls(model="y", passes=5)) == _Toy(model="y", passes=5)
    with pytest.raises(TypeError, match="no field"):
        _config_from_dataclass(_Toy, frozenset({"kind", "absent"}))
