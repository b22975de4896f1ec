"""Scenarios: TOML files validated by the C++ loader (one schema for Python and the robot nodes)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

from copulacov._core import Scenario, ScenarioError, load_scenario_file

__all__ = ["Scenario", "ScenarioError", "load_scenario", "format_override"]


def _toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def format_override(key: str, value: object) -> str:
    """Turns a Python value into a ``key=value`` override in TOML syntax."""
    return f"{key}={_toml_value(value)}"


def load_scenario(
    path: str | os.PathLike, overrides: Mapping[str, object] | Sequence[str] | None = None
) -> Scenario:
    """Reads and validates a scenario.

    ``overrides`` is either a list of ``"key=value"`` strings (as ``copulacov run --set``) or a mapping of
    keys to Python values, e.g. ``{"robots[0].heading_rad": 2.3, "simulation.t_max_s": 100}``.
    Raises :class:`ScenarioError` (a ``ValueError``) naming the file, the key, the value and why.
    """
    if overrides is None:
        items: list[str] = []
    elif isinstance(overrides, Mapping):
        items = [format_override(k, v) for k, v in overrides.items()]
    else:
        items = [str(o) for o in overrides]
    return load_scenario_file(os.fspath(path), items)


# Keep the exception's home visible in tracebacks and docs.
ScenarioError.__module__ = "copulacov"
