"""Scenarios: TOML files validated by the C++ loader (one schema for Python and the robot nodes)."""

from __future__ import annotations

import hashlib
import json
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from copulacov._core import (
    MAX_SIMULATION_STEPS,
    Scenario,
    ScenarioError,
    coverage_memory_bytes,
    load_scenario_file,
    parse_scenario,
)

__all__ = [
    "Scenario",
    "ScenarioError",
    "RecordedRun",
    "check_time_limit",
    "load_recorded_run",
    "load_scenario",
    "format_override",
    "scenario_record",
    "scenario_sha256",
    "scenario_difference",
    "scenario_warnings",
]


def _toml_value(value: object) -> str:
    """``value`` in TOML's inline syntax: NumPy scalars and arrays as the numbers and lists they hold, a mapping as
    an inline table (so ``{"robots": [{"position_m": [1, 2], "heading_rad": 0.0}, ...]}`` gives a whole list)."""
    if isinstance(value, np.ndarray):
        return _toml_value(value.tolist())
    if isinstance(value, np.generic):
        return _toml_value(value.item())
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{_toml_key(str(k))} = {_toml_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _toml_key(key: str) -> str:
    return key if key and all(c.isalnum() or c in "_-" for c in key) else _toml_value(key)


def format_override(key: str, value: object) -> str:
    """Turns a Python value into a ``key=value`` override in TOML syntax."""
    return f"{key}={_toml_value(value)}"


def load_scenario(
    path: str | os.PathLike[str], overrides: Mapping[str, object] | Sequence[str] | None = None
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


def scenario_sha256(scenario_toml: str) -> str:
    """The fingerprint of a resolved scenario: the SHA-256 (hex) of its :meth:`Scenario.to_toml` text, which a
    result records as ``scenario_sha256`` and a sweep's run files as theirs."""
    return hashlib.sha256(scenario_toml.encode("utf-8")).hexdigest()


def scenario_record(scenario: Scenario) -> dict[str, str]:
    """What every result records of the scenario it ran (``summary.json``): ``scenario_toml``, the resolved
    scenario with every key written out, and ``scenario_sha256``, its fingerprint (:func:`scenario_sha256`)."""
    text = scenario.to_toml()
    return {"scenario_toml": text, "scenario_sha256": scenario_sha256(text)}


@dataclass(frozen=True)
class RecordedRun:
    """The scenario a finished run recorded (:func:`load_recorded_run`), ready to run again."""

    scenario: Scenario  #: the recorded resolved scenario, compiled (with any overrides applied)
    t_max_s: float | None  #: the time limit the run had (``options.t_max_s``), None if it did not record one
    summary_path: Path  #: the ``summary.json`` it came from
    run_dir: Path  #: the run's folder (the one holding ``summary.json``)


def load_recorded_run(
    path: str | os.PathLike[str], overrides: Mapping[str, object] | Sequence[str] | None = None
) -> RecordedRun:
    """The scenario a result recorded, from its ``summary.json`` or the folder holding it (``results/x``).

    The summary's ``scenario_toml`` must match its ``scenario_sha256`` (:func:`scenario_record`): a summary
    without them, or whose text was edited, raises :class:`ScenarioError`, as does one that cannot be read.
    ``overrides`` apply to the recorded scenario as :func:`load_scenario` applies them to a file.
    """
    given = Path(path)
    summary_path = given / "summary.json" if given.is_dir() else given
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        where = f"{given}: a folder without summary.json" if given.is_dir() else f"{given}: no such file"
        raise ScenarioError(f"{where} (a run's summary.json, or the folder holding it)") from None
    except OSError as e:
        raise ScenarioError(f"{summary_path}: cannot read it ({e.strerror or e})") from None
    except (ValueError, UnicodeDecodeError) as e:
        raise ScenarioError(f"{summary_path}: not a run's summary.json (not JSON: {e})") from None
    if not isinstance(summary, dict):
        raise ScenarioError(f"{summary_path}: not a run's summary.json (a JSON {type(summary).__name__})")
    text = summary.get("scenario_toml")
    if not isinstance(text, str):
        raise ScenarioError(
            f"{summary_path}: records no scenario_toml (the resolved scenario it ran), so it cannot be run again"
        )
    recorded_sha256 = summary.get("scenario_sha256")
    if recorded_sha256 != scenario_sha256(text):
        raise ScenarioError(
            f"{summary_path}: scenario_toml does not match its scenario_sha256 (edited after the run?), so it is not "
            "the scenario that ran"
        )
    if isinstance(overrides, Mapping):
        items = [format_override(k, v) for k, v in overrides.items()]
    else:
        items = [str(o) for o in overrides or ()]
    scenario = parse_scenario(text, f"{summary_path} (scenario_toml)", items)
    options = summary.get("options")
    t_max_s = options.get("t_max_s") if isinstance(options, dict) else None
    if t_max_s is not None and not (isinstance(t_max_s, (int, float)) and not isinstance(t_max_s, bool)):
        raise ScenarioError(f"{summary_path}: options.t_max_s = {t_max_s!r}: expected a number of seconds")
    return RecordedRun(scenario, None if t_max_s is None else float(t_max_s), summary_path, summary_path.parent)


def check_time_limit(scenario: Scenario, t_max_s: float | None, option: str = "--t-max") -> None:
    """Raises :class:`ScenarioError` (one line naming ``option``) if a time limit given for ``scenario`` in place
    of its ``simulation.t_max_s`` is more steps of its ``dt_s`` than the core simulates (MAX_SIMULATION_STEPS,
    the loader's bound on ``simulation.t_max_s`` too). None: the scenario's own limit, which the loader checked."""
    if t_max_s is not None and t_max_s / scenario.dt_s > MAX_SIMULATION_STEPS:
        raise ScenarioError(
            f"{option} {t_max_s:g}: {t_max_s / scenario.dt_s:.3g} steps of dt = {scenario.dt_s:g} s; "
            f"at most {MAX_SIMULATION_STEPS:.0e} steps"
        )


def toml_module() -> ModuleType:
    """The standard library's TOML reader (Python >= 3.11), else tomli (a dependency on older Pythons)."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:
        import tomli as tomllib
    return tomllib


def _first_difference(old: Any, new: Any, path: str) -> tuple[str, Any, Any] | None:
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(set(old) | set(new)):
            sub = f"{path}.{key}" if path else key
            if key not in old or key not in new:
                return sub, old.get(key, "(absent)"), new.get(key, "(absent)")
            found = _first_difference(old[key], new[key], sub)
            if found:
                return found
        return None
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new) and old and isinstance(old[0], dict):
        for i, (a, b) in enumerate(zip(old, new)):
            found = _first_difference(a, b, f"{path}[{i}]")
            if found:
                return found
        return None
    if isinstance(old, list) and isinstance(new, list) and len(old) != len(new) and (old or new):
        if isinstance((old or new)[0], dict):
            return f"{path} (entries)", len(old), len(new)
    return None if old == new else (path, old, new)


def scenario_difference(
    old: Scenario | str, new: Scenario | str, ignore: Sequence[str] = ()
) -> tuple[str, Any, Any] | None:
    """The first key (``robots[0].heading_rad``) at which two resolved scenarios differ, with the two values,
    or None if they are the same scenario. Either side is a :class:`Scenario` or its :meth:`Scenario.to_toml`
    text; top-level keys in ``ignore`` (e.g. ``"name"``) are not compared."""
    tomllib = toml_module()
    a, b = (tomllib.loads(x if isinstance(x, str) else x.to_toml()) for x in (old, new))
    for key in ignore:
        a.pop(key, None)
        b.pop(key, None)
    return _first_difference(a, b, "")


def scenario_warnings(scenario: Scenario) -> list[str]:
    """What is allowed but probably not meant, one line each: robots that start outside the domain (the loader
    refuses them only beyond ten diagonals), and coverage maps that may need more than 80 % of this machine's
    memory (the loader refuses only beyond the scenario's own simulation.memory_limit_gib)."""
    lo, hi = scenario.domain.min_m, scenario.domain.max_m
    out = []
    for i, robot in enumerate(scenario.robots):
        x, y = (float(v) for v in robot.position_m)
        if not (lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1]):
            out.append(
                f"{scenario.source}: robots[{i}].position_m = [{x:g}, {y:g}] is outside the domain "
                f"[{lo[0]:g}, {hi[0]:g}] x [{lo[1]:g}, {hi[1]:g}]: its sensing counts only inside it"
            )
    nx, ny = scenario.domain.grid_shape
    need = coverage_memory_bytes(len(scenario.robots), nx * ny)
    have = _physical_memory_bytes()
    if have and need > 0.8 * have:
        out.append(
            f"{scenario.source}: the coverage maps of {len(scenario.robots)} robots on {nx} x {ny} points may need "
            f"{need / 2**30:.3g} GiB, more than 80 % of this machine's {have / 2**30:.3g} GiB "
            "(simulation.memory_limit_gib makes such a scenario a refusal on every machine)"
        )
    return out


def _physical_memory_bytes() -> int:
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        return 0


# Keep the exception's home visible in tracebacks and docs.
ScenarioError.__module__ = "copulacov"
