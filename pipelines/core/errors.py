"""Errors raised by the readers and validators: each names the file and the rule it breaks."""

from __future__ import annotations

from pathlib import Path


class BenchDataError(ValueError):
    """A bench file breaks the data contract (docs/bench_data.md).

    ``rule`` is a short, stable identifier of the broken rule (e.g. ``"missing-channel"``), so that
    tests and the ``rejected_measurements`` artefact can match on it; ``path`` is the file (or
    folder) concerned; the message says what was found and how to fix it.
    """

    def __init__(self, path: str | Path, rule: str, detail: str) -> None:
        self.path = str(path)
        self.rule = rule
        self.detail = detail
        super().__init__(f"{self.path}: [{rule}] {detail}")


class ConfigError(ValueError):
    """A configuration file (vehicle, engine, bench TOML) is invalid."""

    def __init__(self, path: str | Path, key: str, detail: str) -> None:
        self.path = str(path)
        self.key = key
        super().__init__(f"{self.path}: [{key}] {detail}")
