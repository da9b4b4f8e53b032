"""Every cylinder: the optional ``[engine] firing_order`` and ``[cylinders]
tdc_offset_deg`` of ``campaign.toml`` and the per-cylinder pressure channels ``pressure_<k>`` of
the time-domain capture forms (docs/bench_data.md, Extensions).

``pressure`` stays the indicated cylinder (``[engine] indicated_cylinder``); ``pressure_<k>`` is
cylinder ``k``. Firing TDC of cylinder ``k`` lies ``tdc_offset_deg(k)`` crank degrees after that of
the indicated cylinder: by default ``720 / n`` times the distance from the indicated cylinder to
``k`` in the firing order (a four-stroke engine with evenly spaced firing, Heywood, *Internal
Combustion Engine Fundamentals*, 2nd ed., §2.2 / firing-order convention), or as stated per
cylinder in ``[cylinders] tdc_offset_deg`` (uneven V engines, a measured phase).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipelines.bench.rules import fail

_CYCLE_DEG = 720.0
MAX_CYLINDERS = 24
"""Largest cylinder number whose channel ``pressure_<k>`` the readers look for."""
CYLINDER_CHANNEL = re.compile(r"pressure_([0-9]+)")
CYLINDER_CHANNELS: tuple[str, ...] = tuple(f"pressure_{k}" for k in range(1, MAX_CYLINDERS + 1))
"""Every per-cylinder pressure channel name a capture may carry (``pressure_1`` ...)."""


@dataclass(frozen=True)
class CylinderLayout:
    """The firing order and the TDC offset of every cylinder from the indicated one."""

    firing_order: tuple[int, ...]
    indicated_cylinder: int
    tdc_offset_deg: dict[int, float]
    """Cylinder -> degrees from the indicated cylinder's firing TDC to its own, in [0, 720)."""


def default_offsets_deg(firing_order: tuple[int, ...], indicated: int) -> dict[int, float]:
    """Evenly spaced firing: cylinder ``k`` fires ``720 / n x ((pos(k) - pos(indicated)) mod n)``
    degrees after the indicated cylinder (``[1, 3, 4, 2]``, indicated 1: 3 -> 180, 4 -> 360,
    2 -> 540)."""
    n = len(firing_order)
    pos = {c: i for i, c in enumerate(firing_order)}
    return {c: _CYCLE_DEG / n * ((pos[c] - pos[indicated]) % n) for c in firing_order}


def parse_cylinder_layout(
    path: Path,
    engine: dict[str, Any],
    cylinders_table: dict[str, Any] | None,
    *,
    cylinders: int,
    indicated: int,
) -> CylinderLayout | None:
    """``[engine] firing_order`` (a permutation of ``1..cylinders``, rule
    ``invalid-firing-order``) and ``[cylinders] tdc_offset_deg`` (a table ``"<k>" = deg`` for
    cylinders of the firing order, each in ``[0, 720)``, the indicated one 0; rule
    ``invalid-tdc-offset``). None when neither is given (one indicated cylinder, as before)."""
    if "firing_order" not in engine:
        if cylinders_table is not None:
            raise fail(
                path,
                "invalid-firing-order",
                "[cylinders] needs [engine] firing_order = [...] (every cylinder, in firing order)",
            )
        return None
    order = engine["firing_order"]
    if (
        not isinstance(order, list)
        or not all(isinstance(c, int) and not isinstance(c, bool) for c in order)
        or sorted(order) != list(range(1, cylinders + 1))
    ):
        raise fail(
            path,
            "invalid-firing-order",
            f"[engine].firing_order = {order!r} must list each cylinder 1..{cylinders} once",
        )
    firing = tuple(int(c) for c in order)
    offsets = default_offsets_deg(firing, indicated)
    table = cylinders_table or {}
    unknown = sorted(set(table) - {"tdc_offset_deg"})
    if unknown:
        raise fail(path, "unknown-key", f"[cylinders] keys {unknown}; known: ['tdc_offset_deg']")
    stated = table.get("tdc_offset_deg", {})
    if not isinstance(stated, dict):
        raise fail(path, "wrong-type", "[cylinders].tdc_offset_deg must be a table '<k>' = deg")
    for key, value in stated.items():
        if not key.isdigit() or int(key) not in offsets:
            raise fail(
                path,
                "invalid-tdc-offset",
                f"[cylinders].tdc_offset_deg names cylinder {key!r}, not one of the firing order "
                f"{list(firing)}",
            )
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise fail(path, "wrong-type", f"[cylinders].tdc_offset_deg.{key} = {value!r}")
        deg = float(value)
        if not 0.0 <= deg < _CYCLE_DEG:
            raise fail(
                path,
                "invalid-tdc-offset",
                f"[cylinders].tdc_offset_deg.{key} = {deg} must lie in [0, 720) degrees",
            )
        if int(key) == indicated and deg != 0.0:
            raise fail(
                path,
                "invalid-tdc-offset",
                f"[cylinders].tdc_offset_deg.{key} = {deg}: the indicated cylinder is the "
                "reference (0)",
            )
        offsets[int(key)] = deg
    return CylinderLayout(firing, indicated, offsets)


def cylinder_of_channel(name: str) -> int | None:
    """``pressure_<k>`` -> ``k``; any other name -> None."""
    m = CYLINDER_CHANNEL.fullmatch(name)
    return int(m.group(1)) if m else None


def check_cylinder_channels(
    path: Path | str, names: list[str], layout: CylinderLayout | None
) -> list[str]:
    """The per-cylinder channels among ``names`` that are read. Without a layout none are (an
    extra column, ignored as the contract has always ignored them); with one, a channel of a
    cylinder outside the firing order, or ``pressure_<indicated>`` beside ``pressure``, is refused
    (rule ``unknown-cylinder-channel``)."""
    found = [n for n in names if cylinder_of_channel(n) is not None]
    if layout is None or not found:
        return []
    for name in found:
        k = cylinder_of_channel(name)
        if k not in layout.tdc_offset_deg:
            raise fail(
                path,
                "unknown-cylinder-channel",
                f"channel {name!r}: cylinder {k} is not in [engine] firing_order "
                f"{list(layout.firing_order)}",
            )
        if k == layout.indicated_cylinder:
            raise fail(
                path,
                "unknown-cylinder-channel",
                f"channel {name!r} is the indicated cylinder {k}, whose pressure is 'pressure'; "
                "drop one of them",
            )
    return sorted(found, key=lambda n: cylinder_of_channel(n) or 0)
