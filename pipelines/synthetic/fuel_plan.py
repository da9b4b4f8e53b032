"""The gas the synthetic bench burns: the campaign template's fuel plan with another gas of the
fuel registry (``cyclebench synth --gas NAME``, ``cyclebench demo --gas NAME``).

The template (``pipelines/data/bench/synthetic_bench.toml``) plans DF100, DF90, DF80 and DF70 with
the paper's LPG; :func:`with_gas` puts another registry gas (hydrogen, methane, DME, CNG ...) into
every dual-fuel blend at the same nominal energy shares. The forward model then burns that gas by
its own properties (LHV, stoichiometric AFR, atoms: :mod:`pipelines.synthetic.bench_fuels`).
"""

from __future__ import annotations

from typing import Any

from pipelines.core.errors import ConfigError
from pipelines.synthetic.bench_fuels import bench_fuel

DEFAULT_GAS = "lpg"
"""The template's own gas: the paper's LPG (40 % propane, 60 % butane by mass)."""


def with_gas(template: dict[str, Any], gas: str) -> dict[str, Any]:
    """The template with ``gas`` (a registry fuel of kind gas) in every dual-fuel blend of its
    plan, at the registry's composition; the template itself for :data:`DEFAULT_GAS`. ValueError
    naming the gas for one the registry does not hold or a liquid."""
    if gas.strip().lower() == DEFAULT_GAS:
        return template
    try:
        props = bench_fuel(gas)
    except ConfigError as exc:
        raise ValueError(f"--gas {gas!r}: {exc}") from None
    if props.kind != "gas":
        raise ValueError(f"--gas {gas!r} is a {props.kind}, not a gas")
    fuels = {}
    for name, ftab in template["fuels"].items():
        ftab = dict(ftab)
        if "gas" in ftab:
            ftab["gas"] = gas
            ftab.pop("gas_composition", None)
        fuels[name] = ftab
    return {**template, "fuels": fuels}
