"""One natural ordering of operating points and fuels, shared by every table, figure and legend.

- Operating points sort by their trailing number: p1, p2, ..., p10 (not p1, p10, p2).
- Fuels sort by falling diesel share, as the paper's legends do: DF100, DF90, DF80, DF70; any other
  label (a trailing number read as the diesel share) follows, and labels without a number last,
  alphabetically. See docs/method.md (fuel labels: DFxx = xx % of the fuel energy from diesel).
"""

from __future__ import annotations

import re
from collections.abc import Iterable

_TRAILING_NUMBER = re.compile(r"^(.*?)(\d+)$")


def natural_key(text: str) -> tuple[str, int, str]:
    """Sort key putting p2 before p10: (prefix, trailing number, text); no number sorts first."""
    m = _TRAILING_NUMBER.match(text)
    return (m.group(1), int(m.group(2)), text) if m else (text, -1, text)


def fuel_key(fuel: str) -> tuple[int, float, str]:
    """Sort key of a fuel label: DFxx by diesel share descending, then other numbered labels by
    their number descending, then unnumbered labels alphabetically."""
    m = re.search(r"(\d+)$", fuel)
    if m is None:
        return (2, 0.0, fuel)
    group = 0 if fuel.upper().startswith("DF") and fuel[2:].isdigit() else 1
    return (group, -float(m.group(1)), fuel)


def fuel_order(fuels: Iterable[str]) -> list[str]:
    """The distinct fuel labels in the natural order (see :func:`fuel_key`)."""
    return sorted(set(fuels), key=fuel_key)


def op_order(ops: Iterable[str]) -> list[str]:
    """The distinct operating-point ids in natural order (p1, p2, ..., p10)."""
    return sorted(set(ops), key=natural_key)
