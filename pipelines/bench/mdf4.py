"""ASAM MDF4 forms of the bench data contract (docs/bench_data.md): ``pressure.mf4`` (the time-domain
capture) and ``emissions.mf4`` / ``fuel_scales.mf4`` (the analyzer and scale logs), read with
asammdf.

The standard is ASAM MDF 4.x (ASAM e.V., "ASAM MDF, Measurement Data Format", version 4.1/4.2):
a file holds data groups of channel groups; each channel group holds one *master* channel (the
time base of its records: ``cn_type`` 2 master or 3 virtual master, ``cn_sync_type`` 1 time) and
its signal channels, each with a conversion to physical values and a unit string. A channel name
may repeat across channel groups (every group of a bus logger has its own ``time`` or
``Timestamp`` master); bus-logging groups hold whole frames (byte arrays, structures), not numbers.

The contract's channels are found by their contract names (``pressure``, ``encoder_a``,
``encoder_z``; ``nox_ppm``, ...; ``diesel_g``, ...), or by the names mapped in ``campaign.toml``
``[mdf4.channels]`` (:func:`parse_channel_map`); only those channels are read. This module does
what is MDF4-specific (the file, the channels, their units, invalidation bits, the time master) and
returns plain arrays: :mod:`pipelines.bench.readers` applies the rules every form shares (NaN/inf,
flat or clipped channels, the logs' value rules). It imports nothing of the bench package but its
rules and the cylinder channel names, so that the contract can use :func:`parse_channel_map`.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import numpy.typing as npt

from pipelines.bench.cylinder_layout import CYLINDER_CHANNELS
from pipelines.bench.rules import fail

if TYPE_CHECKING:
    from asammdf import MDF

FloatArray = npt.NDArray[np.floating]

PRESSURE_MDF4 = "pressure.mf4"
EMISSIONS_MDF4 = "emissions.mf4"
FUEL_SCALES_MDF4 = "fuel_scales.mf4"

MAPPABLE_CHANNELS: tuple[str, ...] = (
    "pressure",
    "encoder_a",
    "encoder_z",
    "injection",
    "nox_ppm",
    "co_ppm",
    "co2_pct",
    "o2_pct",
    "hc_ppm",
    "air_g_per_s",
    "intake_h2o_mol_per_mol",
    "egr_pct",
    "diesel_g",
    "gas_g",
)
"""Contract names that ``[mdf4.channels]`` may map to another channel name (the time is always the
channel group's master, never mapped)."""
MAPPABLE_CHANNELS = (*MAPPABLE_CHANNELS, *CYLINDER_CHANNELS)  # every cylinder: pressure_<k>

_BAR = frozenset({"bar", "bara", "barg", "bar(a)", "bar(g)", "bar a", "bar g"})
_VOLT = frozenset({"v", "volt", "volts"})
_PPM = frozenset({"ppm", "ppmv", "ppm vol", "vol ppm"})
_PCT = frozenset({"%", "pct", "vol%", "%vol", "% vol", "vol-%", "vol %", "%v/v"})
CHANNEL_UNITS: dict[str, frozenset[str]] = {
    "encoder_a": _VOLT,
    "encoder_z": _VOLT,
    "nox_ppm": _PPM,
    "co_ppm": _PPM,
    "hc_ppm": _PPM,
    "co2_pct": _PCT,
    "o2_pct": _PCT,
    "air_g_per_s": frozenset({"g/s", "g s-1", "g·s-1"}),
    "egr_pct": _PCT,
    "diesel_g": frozenset({"g"}),
    "gas_g": frozenset({"g"}),
}
"""Unit strings accepted for each contract channel when the file states one (compared lower-case,
spaces trimmed); an empty unit is taken to be the contract's. The pressure's unit is the campaign's
``[pressure_sensor] unit`` (:func:`pressure_units`)."""

TIME_UNITS_S: dict[str, float] = {"": 1.0, "s": 1.0, "sec": 1.0, "ms": 1e-3, "us": 1e-6}
TIME_UNITS_S.update({"µs": 1e-6, "μs": 1e-6, "ns": 1e-9})
"""Time-master units and their factor to seconds."""

TIME_STEP_TOLERANCE = 0.01
"""Time steps of a capture's master may deviate from their mean by this fraction (as the CSV form,
:data:`pipelines.bench.readers.SAMPLE_INTERVAL_TOLERANCE`)."""

_CUT_WORDS = ("seek", "unpack", "buffer", "out of range", "exceeds the file size", "incomplete")
"""Words of asammdf's errors when a block or its data lies past the end of the file (a cut copy)."""

_SYNC_KINDS = {0: "none", 1: "time", 2: "angle", 3: "distance", 4: "index"}


class ChannelRef(NamedTuple):
    """Where a contract channel lives in the file: its channel name, and the channel group's index
    when the name repeats across groups."""

    name: str
    group: int | None = None


def pressure_units(sensor_unit: str) -> frozenset[str]:
    """Unit strings accepted for the pressure channel of a campaign whose sensor unit is
    ``sensor_unit`` (``bar`` or ``V``)."""
    return _BAR if sensor_unit == "bar" else _VOLT


# ----------------------------------------------------------------------------- campaign.toml


def parse_channel_map(path: Path, table: Any) -> dict[str, ChannelRef]:
    """``campaign.toml [mdf4.channels]``: ``<contract name> = "<channel name>"`` or
    ``{ name = "<channel name>", group = <channel-group index> }`` (docs/bench_data.md).

    Keys outside :data:`MAPPABLE_CHANNELS` are ``unknown-key``; values that are not a non-empty
    string or such a table are ``wrong-type``; two contract names on one channel are
    ``invalid-value``."""
    if not isinstance(table, dict):
        raise fail(path, "wrong-type", "[mdf4.channels] must be a table")
    out: dict[str, ChannelRef] = {}
    for key, value in table.items():
        where = f"[mdf4.channels].{key}"
        if key not in MAPPABLE_CHANNELS:
            raise fail(
                path,
                "unknown-key",
                f"[mdf4.channels] maps unknown contract channel {key!r}; allowed: "
                f"{list(MAPPABLE_CHANNELS)}",
            )
        if isinstance(value, str):
            ref = ChannelRef(value)
        elif isinstance(value, dict):
            extra = sorted(set(value) - {"name", "group"})
            if extra:
                raise fail(
                    path, "unknown-key", f"{where} has unknown keys {extra}; use name, group"
                )
            name, group = value.get("name"), value.get("group")
            if not isinstance(name, str):
                raise fail(path, "missing-key" if name is None else "wrong-type",
                           f"{where} needs name = \"<channel name>\"")  # fmt: skip
            if group is not None and (
                isinstance(group, bool) or not isinstance(group, int) or group < 0
            ):
                raise fail(path, "wrong-type", f"{where}.group {group!r} must be an integer >= 0")
            ref = ChannelRef(name, group)
        else:
            raise fail(path, "wrong-type", f"{where} must be a channel name or {{ name, group }}")
        if not ref.name.strip():
            raise fail(path, "invalid-value", f"{where} is an empty channel name")
        out[key] = ref
    seen: dict[ChannelRef, str] = {}
    for key, ref in out.items():
        if ref in seen:
            raise fail(
                path,
                "invalid-value",
                f"[mdf4.channels] maps both {seen[ref]!r} and {key!r} to channel {ref.name!r}",
            )
        seen[ref] = key
    return out


# ----------------------------------------------------------------------------- the file


def _drop_failed_init_noise(unraisable: Any) -> None:
    """asammdf's ``MDF4.__del__`` raises AttributeError on an object whose ``__init__`` failed
    (a corrupt file): Python prints that as "Exception ignored ..." with a traceback after our
    one-line refusal. Only that case is dropped; everything else goes to the previous hook."""
    obj = getattr(unraisable, "object", None)
    if (
        isinstance(unraisable.exc_value, AttributeError)
        and getattr(obj, "__qualname__", "") == "MDF4.__del__"
    ):
        return
    _previous_unraisablehook(unraisable)


_previous_unraisablehook = sys.unraisablehook


@contextmanager
def open_mdf(path: Path) -> Iterator[MDF]:
    """The file opened by asammdf (metadata only; samples are read per channel), refused as
    ``unreadable-file`` (not MDF, unparsable) or ``truncated-file`` (a block or its data lies
    past the end of the file) with the library's reason."""
    from asammdf import MDF

    if sys.unraisablehook is not _drop_failed_init_noise:
        globals()["_previous_unraisablehook"] = sys.unraisablehook
        sys.unraisablehook = _drop_failed_init_noise
    size = path.stat().st_size
    with path.open("rb") as fh:
        head = fh.read(64)
    magic = head[:8]
    if magic not in (b"MDF     ", b"UnFinMF "):
        raise fail(
            path,
            "unreadable-file",
            f"not an ASAM MDF file (identification {magic!r}, expected 'MDF     ')",
        )
    if len(head) < 64:
        raise fail(path, "truncated-file", f"only {size} bytes: the MDF identification is cut")
    try:
        mdf = MDF(path)
    except Exception as exc:  # asammdf raises MdfException, ValueError, struct.error, ...
        text = " ".join(str(exc).split())
        cut = any(w in text.lower() for w in _CUT_WORDS)
        raise fail(
            path,
            "truncated-file" if cut else "unreadable-file",
            f"MDF blocks cannot be read in {size} bytes ({type(exc).__name__}: {text}); "
            + ("the file ends early, re-copy it" if cut else "is it an MDF file?"),
        ) from None
    try:
        yield mdf
    finally:
        mdf.close()


def _finalized(path: Path) -> bool:
    """A finalized file ('MDF     '); bus loggers write unfinalized ones ('UnFinMF ') whose record
    counts asammdf rebuilds from the data present."""
    with path.open("rb") as fh:
        return fh.read(8) == b"MDF     "


def _signal_channels(mdf: MDF) -> list[str]:
    """Names of the non-master channels, each once, in file order (for error messages)."""
    names: list[str] = []
    for group in mdf.groups:
        for ch in group.channels:
            if ch.channel_type not in (2, 3) and ch.name not in names:
                names.append(ch.name)
    return names


def _locate(mdf: MDF, path: Path, key: str, ref: ChannelRef) -> tuple[int, int] | None:
    """(group, index) of the channel ``ref`` for contract name ``key``; None when absent."""
    entries = [tuple(e) for e in mdf.channels_db.get(ref.name, ())]
    if ref.group is not None:
        entries = [e for e in entries if e[0] == ref.group]
    signals = [(g, i) for g, i in entries if mdf.groups[g].channels[i].channel_type not in (2, 3)]
    mapped = f"channel {ref.name!r}" + (f" (mapped from {key!r})" if ref.name != key else "")
    if not signals:
        if entries:
            raise fail(
                path,
                "missing-channel",
                f"{mapped} is the time master of channel group(s) {sorted({g for g, _ in entries})}"
                ", not a signal; map the signal channel in campaign.toml [mdf4.channels]",
            )
        return None
    if len(signals) > 1:
        raise fail(
            path,
            "ambiguous-channel",
            f"{mapped} is in channel groups {sorted(g for g, _ in signals)}; say which in "
            f'campaign.toml [mdf4.channels] {key} = {{ name = "{ref.name}", group = N }}',
        )
    return signals[0]


def _unit(text: Any) -> str:
    return str(text or "").strip().lower()


def _time_base(mdf: MDF, path: Path, group: int, n: int, stamps: np.ndarray) -> FloatArray:
    """The group's time master in seconds (refused: no master, a master of angle / distance /
    index, an unknown time unit)."""
    master = mdf.masters_db.get(group)
    if master is None:
        raise fail(path, "no-time-master", f"channel group {group} has no master channel")
    ch = mdf.groups[group].channels[master]
    sync = int(getattr(ch, "sync_type", 1))  # MDF 3 masters carry no sync type: time
    kind = _SYNC_KINDS.get(sync, str(sync))
    if kind != "time":
        raise fail(
            path,
            "no-time-master",
            f"the master {ch.name!r} of channel group {group} is a(n) {kind} master; the "
            "time-domain contract needs a time master",
        )
    unit = _unit(ch.unit)
    if unit not in TIME_UNITS_S:
        raise fail(
            path,
            "unit-mismatch",
            f"time master {ch.name!r} of channel group {group} is in {ch.unit!r}; "
            f"expected one of {sorted(u for u in TIME_UNITS_S if u)}",
        )
    t = np.asarray(stamps, dtype=np.float64)
    if t.size != n:
        raise fail(path, "channel-length-mismatch", f"group {group}: {t.size} times, {n} samples")
    return t * TIME_UNITS_S[unit] if TIME_UNITS_S[unit] != 1.0 else t


def read_channels(
    path: Path,
    required: tuple[str, ...],
    optional: tuple[str, ...] = (),
    *,
    channels: Mapping[str, ChannelRef] | None = None,
    units: Mapping[str, frozenset[str]] | None = None,
) -> tuple[FloatArray, dict[str, np.ndarray]]:
    """The contract channels ``required`` (+ the present ``optional``) of an MDF file and their
    common time base in seconds: ``(time_s, {contract name: samples})``.

    Refusals (rule ids of :data:`pipelines.bench.rules.RULES`): ``missing-channel`` (absent, or the
    name is a master), ``ambiguous-channel`` (the name is in several channel groups and no group is
    mapped), ``non-numeric-column`` (bus frames, byte arrays, text), ``unit-mismatch`` (a stated
    unit other than the contract's, ``units``), ``invalid-samples`` (invalidation bits set),
    ``no-time-master``, ``truncated-file`` (a finalized file with fewer samples than its
    channel group states), ``channel-length-mismatch`` / ``inconsistent-sample-interval``
    (channels of different groups on different time bases). Integer samples become float64;
    float32 ones are kept (as the TDMS reader does)."""
    channels = channels or {}
    units = units or CHANNEL_UNITS
    finalized = _finalized(path)
    with open_mdf(path) as mdf:
        where: dict[str, tuple[int, int]] = {}
        for key in (*required, *optional):
            loc = _locate(mdf, path, key, channels.get(key, ChannelRef(key)))
            if loc is not None:
                where[key] = loc
            elif key in required:
                ref = channels.get(key, ChannelRef(key))
                found = _signal_channels(mdf)
                raise fail(
                    path,
                    "missing-channel",
                    f"channel {ref.name!r}"
                    + (f" (mapped from {key!r})" if ref.name != key else "")
                    + (f" in channel group {ref.group}" if ref.group is not None else "")
                    + f" absent; found {len(found)} channels {found[:12]}; map the file's name in "
                    "campaign.toml [mdf4.channels]",
                )
        data: dict[str, np.ndarray] = {}
        times: dict[int, FloatArray] = {}
        # one pass over each channel group's records for all its channels (all samples, with
        # their invalidation bits; conversions to physical values applied)
        signals = mdf.select([(None, g, i) for g, i in where.values()])
        for (key, (g, i)), sig in zip(where.items(), signals, strict=True):
            ch = mdf.groups[g].channels[i]
            x = np.asarray(sig.samples)
            if x.ndim != 1 or x.dtype.kind not in "iuf":
                shape = f" of shape {x.shape[1:]}" if x.ndim > 1 else ""
                raise fail(
                    path,
                    "non-numeric-column",
                    f"channel {ch.name!r} holds {x.dtype}{shape} samples (bus frames, bytes or "
                    "text), not one number per sample",
                )
            unit = _unit(sig.unit)
            allowed = units.get(key)
            if unit and allowed is not None and unit not in allowed:
                raise fail(
                    path,
                    "unit-mismatch",
                    f"channel {ch.name!r} ({key}) is in {sig.unit!r}; the contract expects "
                    f"{sorted(allowed)[0]!r} (campaign.toml [pressure_sensor] for the pressure)",
                )
            invalid = sig.invalidation_bits
            if invalid is not None and np.any(invalid):
                first = int(np.flatnonzero(np.asarray(invalid))[0])
                raise fail(
                    path,
                    "invalid-samples",
                    f"channel {ch.name!r} marks {int(np.count_nonzero(invalid))} samples invalid "
                    f"(first at index {first}); re-record or cut the capture",
                )
            cycles = int(mdf.groups[g].channel_group.cycles_nr)
            if finalized and x.size != cycles:
                raise fail(
                    path,
                    "truncated-file",
                    f"channel {ch.name!r} holds {x.size} samples, its channel group states "
                    f"{cycles}; re-copy the file",
                )
            if g not in times:
                times[g] = _time_base(mdf, path, g, x.size, sig.timestamps)
            data[key] = x if x.dtype.kind == "f" else x.astype(np.float64)
    groups = {key: g for key, (g, _) in where.items()}
    ref_group = groups[required[0]]
    t = times[ref_group]
    for key, g in groups.items():
        if g == ref_group:
            continue
        other = times[g]
        if other.size != t.size:
            raise fail(
                path,
                "channel-length-mismatch",
                f"{required[0]!r} (group {ref_group}) holds {t.size} samples, {key!r} "
                f"(group {g}) {other.size}; write the channels in one channel group",
            )
        scale = max(float(np.abs(t).max(initial=0.0)), 1.0)
        if not np.allclose(other, t, rtol=0.0, atol=1e-9 * scale):
            raise fail(
                path,
                "inconsistent-sample-interval",
                f"{required[0]!r} (group {ref_group}) and {key!r} (group {g}) have different "
                "time bases; write the channels in one channel group",
            )
    return t, data


def check_uniform_time(path: Path, t: FloatArray) -> tuple[float, float]:
    """(sample interval, start offset) of a capture's time master: strictly increasing, steps
    within :data:`TIME_STEP_TOLERANCE` of their mean (the contract's fixed sampling rate)."""
    if t.size < 2:
        raise fail(path, "truncated-file", f"only {t.size} samples")
    step = np.diff(t)
    if not (step > 0).all():
        i = int(np.argmin(step > 0))
        raise fail(
            path,
            "non-monotonic-time",
            f"the time master does not increase at sample {i + 1} ({t[i]} -> {t[i + 1]} s)",
        )
    mean = float((t[-1] - t[0]) / (t.size - 1))
    dev = float(np.abs(step - mean).max())
    if dev > TIME_STEP_TOLERANCE * mean:
        raise fail(
            path,
            "inconsistent-sample-interval",
            f"time steps vary by up to {dev:.3g} s around {mean:.6g} s; the contract needs a "
            "fixed sampling rate",
        )
    return mean, float(t[0])
