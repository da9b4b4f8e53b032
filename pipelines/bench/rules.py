"""Every rule a bench file can break, with its id and a one-line meaning (docs/operations.md lists
them; the ``rejected_measurements`` artefact names them), and :func:`fail`, the one way to raise
one. A module of its own so that the contract, the readers and the plausibility gates all use it
without importing each other."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from pipelines.core.errors import BenchDataError

__all__ = ["RULES", "RULE_IDS", "Rule", "fail"]


class Rule(NamedTuple):
    id: str
    description: str


RULES: tuple[Rule, ...] = (
    Rule(
        "invalid-name", "a campaign, measurement or file name is not [A-Za-z0-9._-]+ or holds '..'"
    ),
    Rule(
        "duplicate-name",
        "two measurement folders of a campaign differ only in letter case (one name, two folders "
        "on a case-insensitive copy)",
    ),
    Rule(
        "identical-capture",
        "every file of a measurement folder is byte-identical to an earlier folder's of the "
        "campaign (a copy, not a repeat); the message names the original",
    ),
    Rule("symlink-escape", "a file or folder resolves outside the landing folder"),
    Rule("missing-file", "a file the contract requires is absent"),
    Rule("empty-file", "a file has 0 bytes"),
    Rule("file-too-large", "a file exceeds the configured size limit"),
    Rule(
        "truncated-file", "a file ends early (incomplete TDMS segment, ragged CSV row, cut Parquet)"
    ),
    Rule("unreadable-file", "a file cannot be parsed in its format"),
    Rule("invalid-toml", "a TOML file does not parse"),
    Rule("missing-key", "a TOML table or key the contract requires is absent"),
    Rule("unknown-key", "a TOML key or table is not in the contract (typo protection)"),
    Rule("wrong-type", "a TOML value has the wrong type"),
    Rule("invalid-value", "a value is out of its physical or stated range"),
    Rule("unknown-fuel", "measurement fuel is not a key of [fuels] in campaign.toml"),
    Rule("unknown-op", "measurement op is not an operating point of the drive-cycle clustering"),
    Rule(
        "unknown-vehicle",
        "campaign.toml names a vehicle whose operating points the warehouse does not hold",
    ),
    Rule("invalid-unit", "pressure sensor unit is not 'bar' or 'V'"),
    Rule("ambiguous-pressure-file", "a measurement holds more than one pressure file"),
    Rule(
        "missing-channel", "a TDMS group/channel, CSV/Parquet column or waveform property is absent"
    ),
    Rule("unknown-column", "a column name is outside the contract (pressure_ca.csv cycle_N)"),
    Rule("channel-length-mismatch", "the channels of one capture have different lengths"),
    Rule("invalid-sample-interval", "sample interval is not a positive finite number"),
    Rule("inconsistent-sample-interval", "channels disagree on the interval or time steps vary"),
    Rule("non-monotonic-time", "time column does not strictly increase"),
    Rule("non-numeric-column", "a column the contract states numeric is not"),
    Rule("non-finite-value", "a channel or column holds NaN or inf"),
    Rule(
        "saturated-channel", "a channel sits at its extreme value for a run of samples (clipping)"
    ),
    Rule("flat-channel", "a channel does not vary (sensor or encoder disconnected)"),
    Rule("encoder-pulse-count", "encoder pulses per index revolution differ from pulses_per_rev"),
    Rule("missing-index-pulse", "encoder channel Z holds no (or too few) index pulses"),
    Rule("sampling-rate-too-low", "sampling rate too low for the encoder or the crank-angle grid"),
    Rule("too-few-cycles", "fewer complete, unflagged cycles than the configured minimum"),
    Rule("non-uniform-crank-grid", "pressure_ca.csv crank_deg is not a uniform increasing grid"),
    Rule("invalid-crank-range", "pressure_ca.csv crank_deg does not span one 720 degree cycle"),
    Rule(
        "tdc-not-found",
        "no [tdc] measured_deg, no index_to_tdc_deg and no usable motored measurement in the "
        "campaign",
    ),
    Rule(
        "loss-angle-not-found",
        "a motored recording gives no thermodynamic loss angle (heat-release shaping finds no TDC "
        "within -1..+4 deg of its peak) and campaign.toml gives none",
    ),
    Rule(
        "tdc-probe-disagrees",
        "[tdc] measured_deg differs from the TDC of the campaign's motored recordings by more than "
        "1 deg (every measurement referenced to it is set aside)",
    ),
    Rule(
        "motored-tdc-set-aside",
        "the campaign's TDC comes from its motored recordings and every one of them was set aside",
    ),
    # --- isolation: failures that used to escape as unexpected exceptions
    Rule(
        "name-too-long",
        "a campaign, measurement, file, op or fuel name is longer than 100 characters (every "
        "derived warehouse path must fit the file system's 255-byte name limit)",
    ),
    Rule(
        "unknown-gas", "campaign.toml names a gas (or gas component) the fuel table does not know"
    ),
    Rule(
        "internal-error",
        "an unexpected error while processing the measurement (a bug or an input no rule "
        "foresees); the message holds the exception",
    ),
    # -- the landing as a whole (entries that used to be skipped without a word) --
    # --- ASAM MDF4 forms (pipelines.bench.mdf4) and the measured TDC ---
    Rule(
        "ambiguous-channel",
        "an MDF4 channel name is in several channel groups and campaign.toml [mdf4.channels] "
        "names no group",
    ),
    Rule(
        "unit-mismatch",
        "an MDF4 channel states a unit other than the contract's (or [pressure_sensor] unit)",
    ),
    Rule("invalid-samples", "an MDF4 channel's invalidation bits mark samples invalid"),
    Rule(
        "no-time-master",
        "an MDF4 channel group has no time master channel (none, or an angle/distance/index one)",
    ),
    Rule("ambiguous-log-file", "a measurement holds a log in two forms (emissions.csv and .mf4)"),
    Rule("dangling-symlink", "a campaign, measurement or file is a symbolic link to nothing"),
    Rule(
        "not-a-regular-file",
        "measurement.toml, campaign.toml or the pressure file is a FIFO, socket, device or folder",
    ),
    # --- the optional injection channel (pipelines.bench.injection_channel) and the per-cylinder
    # channels (pipelines.bench.cylinder_layout) ---
    Rule(
        "inverted-channel",
        "the injection channel goes down from its closed-injector level instead of up (sign)",
    ),
    Rule(
        "channel-out-of-range",
        "the injection channel leaves [-5, 60] A (current) or [-0.1, 2] mm (needle lift)",
    ),
    Rule(
        "invalid-firing-order",
        "[engine] firing_order is not a permutation of the cylinders 1..n (or [cylinders] without it)",
    ),
    Rule(
        "invalid-tdc-offset",
        "[cylinders] tdc_offset_deg names a cylinder outside the firing order, lies outside "
        "[0, 720) deg, or is not 0 for the indicated cylinder",
    ),
    Rule(
        "unknown-cylinder-channel",
        "a pressure_<k> channel of a cylinder not in [engine] firing_order, or of the indicated one",
    ),
    # --- physical plausibility gates (pipelines.bench.plausibility) ---
    Rule(
        "implausible-engine",
        "[engine] cylinders, bore, stroke, con-rod ratio or compression ratio outside engine-like "
        "ranges",
    ),
    Rule(
        "implausible-set-point",
        "a measurement.toml set point (speed, torque as BMEP, manifold pressure, intake air, "
        "ambient) outside engine-like ranges",
    ),
    Rule(
        "op-set-point-mismatch",
        "the speed or torque set point lies far from the planned point of the measurement's OP",
    ),
    Rule(
        "speed-mismatch", "the encoder-measured speed differs from the set point by more than 5 %"
    ),
    Rule(
        "implausible-pressure",
        "pegged cylinder pressure outside [-0.5, 300] bar (unit, gain or sign of the sensor)",
    ),
    Rule(
        "no-compression-rise",
        "pressure does not rise polytropically towards TDC on compression, or peaks far from TDC",
    ),
    Rule(
        "implausible-motored-peak",
        "motored peak pressure outside the polytropic estimate p_man CR^n (n 1.25-1.40)",
    ),
    Rule(
        "implausible-imep",
        "FMEP = IMEP_net - BMEP of a fired measurement outside [-0.2 bar, 2 x the Chen-Flynn "
        "friction at its piston speed and peak pressure + 0.5 bar]",
    ),
    Rule(
        "implausible-heat-release",
        "a fired capture releases no heat, or a motored one does (against its compression work)",
    ),
    Rule(
        "implausible-ivc-temperature",
        "the IVC temperature of the trapped mass from the logged air flow, T_ivc = p_ivc V_ivc / "
        "(m R), outside [280, 450] K",
    ),
    # --- cross-checks inside a measurement, from the physics already computed ---
    Rule(
        "energy-balance",
        "the net heat released per cycle over the scales' fuel energy per cycle (apparent "
        "combustion efficiency) outside 50-110 %",
    ),
    Rule(
        "zero-torque-fired",
        "a fired measurement records torque_nm 0 at an OP planned above idle (> 5 N m)",
    ),
    Rule(
        "implausible-polytropic-exponent",
        "the polytropic exponent of the motored compression (60-10 deg before TDC) with the "
        "declared geometry outside [1.20, 1.45]",
    ),
    Rule(
        "implausible-volumetric-efficiency",
        "the logged intake mixture over the mass the displacement holds at the declared manifold "
        "state outside [0.75, 1.10]",
    ),
    Rule(
        "fuel-burn-balance",
        "the fuel burn (heat release with the wall heat) per cycle above 1.10 x the scales' fuel "
        "energy per cycle",
    ),
)
"""Every rule id a bench file can break, with a one-line description (docs, rejected artefact)."""

RULE_IDS: frozenset[str] = frozenset(r.id for r in RULES)


def fail(path: str | Path, rule: str, detail: str) -> BenchDataError:
    """Build a :class:`BenchDataError` for a rule of :data:`RULES` (asserts the id is listed)."""
    if rule not in RULE_IDS:  # a programming error, not a data error
        raise AssertionError(f"rule {rule!r} is not listed in RULES")
    return BenchDataError(path, rule, detail)
