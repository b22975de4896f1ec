"""The sweep file: reading and validating it, its trials or grid, the seeded perturbations of each run, and the
paper's table beside it (SPEC §6–§7). :func:`load_sweep` resolves every run's scenario, so a mistake is reported
before anything runs."""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "RunSpec",
    "Sweep",
    "SweepError",
    "Trial",
    "build_sweep",
    "load_sweep",
    "parse_assignments",
    "perturbation_overrides",
    "read_paper_table",
]

MAX_RUNS_PER_TRIAL = 1000
MAX_TRIAL_ID = 999  # a trial's folder is trial-XXX


class SweepError(ValueError):
    """A mistake in a sweep file or its use, reported as one line (the CLI exits with code 2)."""


# ----------------------------------------------------------------------------------------------------------
# The keys of a sweep file


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_plain_name(name: str) -> bool:
    return name not in ("", ".", "..") and len(name) <= 200 and not any(c in name for c in "/\\\0")


# Each kind of value: the test of its type, and the noun a message names it by.
_KINDS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "string": (lambda v: isinstance(v, str), "a string"),
    "integer": (lambda v: isinstance(v, int) and not isinstance(v, bool), "an integer"),
    "number": (_is_number, "a finite number"),
    "boolean": (lambda v: isinstance(v, bool), "true or false"),
    "table": (lambda v: isinstance(v, dict), "a table"),
    "tables": (lambda v: isinstance(v, list) and all(isinstance(t, dict) for t in v), "an array of tables"),
    "list": (lambda v: isinstance(v, list), "a list"),
}


@dataclass(frozen=True)
class Key:
    """What one key of a sweep file's table takes: a kind of value (one of ``_KINDS``), inclusive bounds of a
    number, whether a table or list may be empty, and the value when the key is absent. A ``required`` key must
    be given (the phrase says what it names); ``expected`` replaces the phrase a message derives from the kind;
    ``rule`` is a further test with the reason a message gives when a value fails it."""

    kind: str
    default: Any = None
    lo: float | None = None
    hi: float | None = None
    non_empty: bool = False
    required: str = ""
    expected: str = ""
    rule: tuple[Callable[[Any], bool], str] | None = None

    def expectation(self) -> str:
        """What the value must be, as a message says it: ``an integer in 1..1000``."""
        if self.expected:
            return self.expected
        noun = _KINDS[self.kind][1]
        if self.lo is not None and self.hi is not None:
            return f"{noun} in {self.lo:g}..{self.hi:g}"
        if self.lo is not None:
            return f"{noun} >= {self.lo:g}"
        if self.hi is not None:
            return f"{noun} <= {self.hi:g}"
        return "a non-empty " + noun.split(" ", 1)[1] if self.non_empty else noun  # noun: "a table", "an integer"

    def fault(self, value: Any) -> str | None:
        """Why this key does not take ``value``, or None if it does."""
        accepted = _KINDS[self.kind][0](value)
        if accepted and self.kind in ("integer", "number"):
            accepted = (self.lo is None or value >= self.lo) and (self.hi is None or value <= self.hi)
        if accepted and self.non_empty:
            accepted = len(value) > 0
        if not accepted:
            return f"expected {self.expectation()}"
        if self.rule is not None and not self.rule[0](value):
            return self.rule[1]
        return None


# The top level of a sweep file. Exactly one of trials and grid is given; paths are relative to the sweep file.
SWEEP_KEYS: dict[str, Key] = {
    # The output folder's name (default: the sweep file's name without .toml).
    "name": Key(
        "string",
        rule=(
            _is_plain_name,
            "not a plain name for an output folder (no '/', '\\', '.' or '..', at most 200 characters)",
        ),
    ),
    "description": Key("string", default=""),
    "scenario": Key("string", required="the base scenario, relative to the sweep file"),
    # A CSV with a trial column: the paper's values, shown beside ours in the report.
    "paper_table": Key("string"),
    "runs_per_trial": Key("integer", default=1, lo=1, hi=MAX_RUNS_PER_TRIAL),
    # Scenario overrides for every trial (dotted keys, as --set).
    "overrides": Key("table", default={}, expected="a table of scenario keys to values"),
    # [[trials]]: one table of scenario overrides per trial, besides the keys of TRIAL_KEYS.
    "trials": Key("tables", non_empty=True, expected="a non-empty array of tables ([[trials]])"),
    # [grid]: override keys to lists of values (each GRID_AXIS); one trial per combination.
    "grid": Key("table", non_empty=True, expected="a table of override keys to lists of values"),
    "perturbation": Key("table", default={}),
}

# [perturbation]: runs 1, 2, ... of each trial start from Gaussian draws around the nominal initial conditions.
PERTURBATION_KEYS: dict[str, Key] = {
    "heading_std_rad": Key("number", default=0.0, lo=0.0),
    "position_std_m": Key("number", default=0.0, lo=0.0),
    "seed": Key("integer", lo=0),  # required when the runs are perturbed
    "independent_trials": Key("boolean", default=False),  # draw from (seed, trial, run), not (seed, run)
    "vary_uncertainty_seed": Key("boolean", default=False),  # every run its own uncertainty.seed
}

# A trial's own keys; its other keys are scenario overrides.
TRIAL_KEYS: dict[str, Key] = {
    "id": Key("integer", lo=0, hi=MAX_TRIAL_ID),  # default: its place in the file, from 1
    "label": Key("string"),  # default: its overrides
}

GRID_AXIS = Key("list", non_empty=True, expected="a non-empty list of values")


def _render(value: Any, depth: int = 0) -> str:
    """``value`` as TOML writes it, cut to one line of at most 80 characters (for a message)."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = json.dumps(value, ensure_ascii=False)
    elif isinstance(value, float) and not math.isfinite(value):
        text = "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    elif isinstance(value, (list, dict)) and depth > 3:
        text = "..."
    elif isinstance(value, list):
        text = "[" + ", ".join(_render(v, depth + 1) for v in value[:10]) + (", ...]" if len(value) > 10 else "]")
    elif isinstance(value, dict):
        items = [f"{k} = {_render(v, depth + 1)}" for k, v in list(value.items())[:10]]
        text = "{" + ", ".join(items) + (", ...}" if len(value) > 10 else "}")
    elif hasattr(value, "isoformat"):  # a TOML date or time
        text = value.isoformat()
    else:
        text = str(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _check(path: Path | str, where: str, value: Any, key: Key) -> Any:
    """``value`` if ``key`` takes it, else one SweepError naming the file, the key, the value and why."""
    fault = key.fault(value)
    if fault is not None:
        raise SweepError(f"{path}: {where} = {_render(value)}: {fault}")
    return value


def _read_table(
    path: Path | str, table: Mapping[str, Any], keys: Mapping[str, Key], where: str = "", others: bool = False
) -> dict[str, Any]:
    """The value of each of ``keys`` in ``table`` (``where`` names it in messages), checked, or its default when
    absent. Any other key is refused, naming those the table takes, unless ``others`` allows them."""
    if not others:
        unknown = next((k for k in table if k not in keys), None)
        if unknown is not None:
            raise SweepError(
                f"{path}: {where + ': ' if where else ''}unknown key '{unknown}' (known: {', '.join(keys)})"
            )
    prefix = f"{where}." if where else ""
    values = {}
    for name, key in keys.items():
        if name in table:
            values[name] = _check(path, prefix + name, table[name], key)
        elif key.required:
            raise SweepError(f"{path}: missing key '{prefix}{name}' ({key.required})")
        else:
            values[name] = key.default
    return values


# ----------------------------------------------------------------------------------------------------------
# Trials and runs


@dataclass(frozen=True)
class Trial:
    """One parameter setting: an id (``trial-XXX`` folder), a label and its scenario overrides."""

    id: int
    label: str
    overrides: dict[str, Any]


@dataclass(frozen=True)
class RunSpec:
    """One run of a trial: the complete overrides (sweep + trial + perturbation) and the resolved scenario they
    give (:meth:`copulacov.Scenario.to_toml`), which is what is simulated and what a finished run records, so a
    run can be told apart from another sweep's even when its overrides are the same."""

    trial: Trial
    run: int
    overrides: dict[str, Any]
    scenario_toml: str = ""

    @property
    def fingerprint(self) -> str:
        from copulacov.scenario import scenario_sha256

        return scenario_sha256(self.scenario_toml)

    @property
    def relpath(self) -> Path:
        return Path("runs") / f"trial-{self.trial.id:03d}" / f"run-{self.run:03d}.json"


@dataclass
class Sweep:
    """A validated sweep: read from a sweep file (:func:`load_sweep`, ``path`` is the file) or built from Python
    arguments (:func:`build_sweep`, ``path`` is None). ``scenario_path`` names the base scenario: its file, or
    the source of a scenario given as TOML text."""

    path: Path | None
    name: str
    description: str
    scenario_path: Path
    trials: list[Trial]
    runs_per_trial: int = 1
    heading_std_rad: float = 0.0
    position_std_m: float = 0.0
    seed: int | None = None
    independent_trials: bool = False
    vary_uncertainty_seed: bool = False
    paper_table: Path | None = None
    runs: list[RunSpec] = field(default_factory=list)

    @property
    def swept_keys(self) -> list[str]:
        """The scenario keys the trials set, in the order they first appear: the parameters of the run table."""
        keys: dict[str, None] = {}
        for trial in self.trials:
            keys.update(dict.fromkeys(trial.overrides))
        return list(keys)

    @property
    def perturbation(self) -> dict[str, Any]:
        return {
            "heading_std_rad": self.heading_std_rad,
            "position_std_m": self.position_std_m,
            "seed": self.seed,
            "independent_trials": self.independent_trials,
            "vary_uncertainty_seed": self.vary_uncertainty_seed,
        }


# ----------------------------------------------------------------------------------------------------------
# Reading a sweep file


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """TOML dotted keys (``robot_defaults.delta = 2``) arrive as nested tables; turn them back into the
    dotted override keys that :func:`copulacov.load_scenario` takes."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        full = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, Mapping):
            out.update(_flatten(value, full))
        else:
            out[full] = value
    return out


def _tomllib(what: str) -> Any:
    from copulacov.scenario import toml_module

    try:
        return toml_module()
    except ModuleNotFoundError:  # pragma: no cover - Python 3.9/3.10 without tomli
        raise SweepError(f"{what}: reading sweep files needs Python >= 3.11 or `pip install tomli`") from None


MAX_FILE_BYTES = 16 << 20  # as the scenario loader's limit


def _read_text(path: Path, what: str = "file") -> str:
    """A regular UTF-8 text file of at most MAX_FILE_BYTES, or one SweepError saying why not."""
    import stat

    try:
        info = path.stat()
    except OSError as e:
        raise SweepError(f"{path}: cannot read the {what} ({e.strerror or e})") from None
    if stat.S_ISDIR(info.st_mode):
        raise SweepError(f"{path}: is a directory, not a {what}")
    if not stat.S_ISREG(info.st_mode):
        raise SweepError(f"{path}: is not a regular file (a FIFO or a device?)")
    if info.st_size > MAX_FILE_BYTES:
        raise SweepError(f"{path}: {info.st_size} bytes is not a {what} (at most {MAX_FILE_BYTES >> 20} MiB)")
    try:
        return path.read_bytes()[: MAX_FILE_BYTES + 1].decode("utf-8")
    except OSError as e:
        raise SweepError(f"{path}: cannot read the {what} ({e.strerror or e})") from None
    except UnicodeDecodeError as e:
        raise SweepError(f"{path}: not a UTF-8 text {what} (byte {e.start}: {e.reason})") from None


def _read_toml(path: Path) -> dict[str, Any]:
    tomllib = _tomllib(str(path))
    text = _read_text(path, "sweep file")
    try:
        data: dict[str, Any] = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{path}: invalid TOML: {e}") from None
    except RecursionError:
        raise SweepError(f"{path}: invalid TOML: nested too deeply") from None
    return data


def _label(overrides: Mapping[str, Any]) -> str:
    return ", ".join(f"{k.rsplit('.', 1)[-1]}={json.dumps(v)}" for k, v in overrides.items())


def _parse_trials(path: Path | str, tables: list[dict[str, Any]]) -> list[Trial]:
    trials = []
    for i, table in enumerate(tables):
        own = _read_table(path, table, TRIAL_KEYS, f"trials[{i}]", others=True)
        overrides = _flatten({k: v for k, v in table.items() if k not in TRIAL_KEYS})
        trial_id = i + 1 if own["id"] is None else own["id"]
        trials.append(Trial(trial_id, _label(overrides) if own["label"] is None else own["label"], overrides))
    return trials


def _parse_grid(path: Path | str, grid: dict[str, Any]) -> list[Trial]:
    axes = {key: _check(path, f"grid.{key}", values, GRID_AXIS) for key, values in _flatten(grid).items()}
    combinations = math.prod(len(values) for values in axes.values())
    if combinations > MAX_TRIAL_ID + 1:
        raise SweepError(
            f"{path}: grid: {combinations} combinations; at most {MAX_TRIAL_ID + 1} trials (ids 0..{MAX_TRIAL_ID})"
        )
    return [
        Trial(i + 1, _label(overrides), overrides)
        for i, overrides in enumerate(dict(zip(axes, combo)) for combo in itertools.product(*axes.values()))
    ]


def read_paper_table(path: Path) -> dict[int, dict[str, str]]:
    """Rows of a CSV with a ``trial`` column, by trial id: the paper's values (e.g. Table 4, SPEC §6)."""
    try:
        rows = list(csv.DictReader(io.StringIO(_read_text(path, "paper_table CSV"), newline="")))
    except csv.Error as e:
        raise SweepError(f"{path}: paper_table is not a CSV ({e})") from None
    if not rows or "trial" not in rows[0]:
        raise SweepError(f"{path}: paper_table must be a CSV with a 'trial' column")
    table = {}
    for row in rows:
        try:
            table[int(row["trial"])] = row
        except (TypeError, ValueError):
            raise SweepError(f"{path}: paper_table: trial = {row['trial']!r} is not an integer") from None
    return table


def perturbation_overrides(
    base_headings: list[float],
    base_positions: list[list[float]],
    run: int,
    seed: int | None,
    heading_std_rad: float,
    position_std_m: float,
    trial: int | None = None,
    vary_uncertainty_seed: bool = False,
) -> dict[str, Any]:
    """The perturbed initial conditions of run ``run`` (SPEC §7): none for run 0, else Gaussian noise drawn
    from ``SeedSequence([seed, run])`` — the same draws for run r of every trial, on any worker — or from
    ``SeedSequence([seed, trial, run])`` when ``trial`` is given (independent trials). With
    ``vary_uncertainty_seed`` every run also gets ``uncertainty.seed``, the first word of the same sequence."""
    entropy = [int(seed or 0), run] if trial is None else [int(seed or 0), trial, run]
    sequence = np.random.SeedSequence(entropy)
    out: dict[str, Any] = {}
    if vary_uncertainty_seed:
        out["uncertainty.seed"] = int(sequence.generate_state(1, np.uint64)[0] >> np.uint64(1))  # a TOML integer
    if run == 0 or (heading_std_rad == 0 and position_std_m == 0):
        return out
    rng = np.random.default_rng(sequence)
    n = len(base_headings)
    dh = rng.standard_normal(n)
    dp = rng.standard_normal((n, 2))
    for i in range(n):
        if heading_std_rad > 0:
            out[f"robots[{i}].heading_rad"] = float(base_headings[i] + heading_std_rad * dh[i])
        if position_std_m > 0:
            out[f"robots[{i}].position_m"] = [float(base_positions[i][k] + position_std_m * dp[i, k]) for k in (0, 1)]
    return out


def parse_assignments(assignments: Iterable[str]) -> dict[str, Any]:
    """``KEY=VALUE`` strings (as ``--set``) to overrides: VALUE is a TOML value, a bare word a string."""
    tomllib = _tomllib("--set")
    out: dict[str, Any] = {}
    for text in assignments:
        key, eq, value = text.partition("=")
        if not eq or not key.strip():
            raise SweepError(f"--set {text}: expected KEY=VALUE, e.g. safety.enabled=false")
        try:
            out[key.strip()] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            out[key.strip()] = value
    return out


# ----------------------------------------------------------------------------------------------------------
# Resolving a sweep: the same checks and runs whether it comes from a file or from Python arguments

#: The origin a sweep built from Python arguments names in its messages, in place of a sweep file's path.
PYTHON_ORIGIN = "sweep()"


@dataclass(frozen=True)
class ScenarioBase:
    """The base scenario of a sweep: a scenario file (``path``) or TOML text (``text``, a compiled scenario's or a
    spec's ``to_toml()``), which :meth:`load` resolves with overrides; ``source`` names it in messages."""

    source: str
    path: Path | None = None
    text: str | None = None
    # True for the text of a compiled scenario, which writes every robot's and obstacle's keys out, so that a
    # [robot_defaults] or [obstacle_defaults] override would change nothing.
    resolved: bool = False

    def load(self, overrides: Mapping[str, Any]) -> Any:
        """The scenario with ``overrides`` (dotted keys to values) applied; raises ScenarioError."""
        from copulacov.scenario import format_override, load_scenario

        if self.path is not None:
            return load_scenario(self.path, overrides)
        from copulacov._core import parse_scenario

        return parse_scenario(self.text or "", self.source, [format_override(k, v) for k, v in overrides.items()])


def _resolve(
    origin: Path | str,
    top: Mapping[str, Any],
    *,
    name: str,
    base: ScenarioBase,
    command_line: Mapping[str, Any],
    runs_per_trial: int | None,
    runs_option: str,
    sweep_path: Path | None,
    paper: Path | None = None,
) -> Sweep:
    """A :class:`Sweep` from the checked top-level values ``top`` (those of SWEEP_KEYS): its trials, the seeded
    perturbations of every run and every run's resolved scenario. ``origin`` (a sweep file's path, or
    PYTHON_ORIGIN) starts every message; ``runs_option`` names a ``runs_per_trial`` given apart from ``top``."""
    runs, runs_given = top["runs_per_trial"], f"runs_per_trial = {top['runs_per_trial']}"
    if runs_per_trial is not None:
        runs, runs_given = runs_per_trial, f"{runs_option} {runs_per_trial}"
        fault = SWEEP_KEYS["runs_per_trial"].fault(runs)
        if fault is not None:
            raise SweepError(f"{runs_given}: {fault}")
    common = _flatten(top["overrides"])
    if (top["trials"] is None) == (top["grid"] is None):
        raise SweepError(f"{origin}: give exactly one of 'trials' ([[trials]] tables) or 'grid' ([grid] table)")
    trials = _parse_trials(origin, top["trials"]) if top["trials"] is not None else _parse_grid(origin, top["grid"])
    ids = [t.id for t in trials]
    dup = next((i for i in ids if ids.count(i) > 1), None)
    if dup is not None:
        raise SweepError(f"{origin}: trial id {dup} appears more than once")
    if base.resolved:
        for where, keys in (("overrides", common), *((f"trial {t.id}", t.overrides) for t in trials)):
            key = next((k for k in keys if k.split(".", 1)[0].endswith("_defaults")), None)
            if key is not None:
                raise SweepError(
                    f"{origin}: {where}: {key}: a compiled Scenario writes every robot's and obstacle's keys out, "
                    f"so a {key.split('.', 1)[0]} override changes nothing; set robots[i].* / obstacles[k].* or "
                    "pass the scenario file or a ScenarioSpec as base"
                )

    pert = _read_table(origin, top["perturbation"], PERTURBATION_KEYS, "perturbation")
    stds = {key: float(pert[key]) for key in ("heading_std_rad", "position_std_m")}
    seed = pert["seed"]
    flags = {key: pert[key] for key in ("independent_trials", "vary_uncertainty_seed")}
    perturbed = any(stds.values()) or flags["vary_uncertainty_seed"]
    if runs > 1 and seed is None and perturbed:
        raise SweepError(f"{origin}: perturbation.seed is required so that the perturbations are reproducible")
    if runs > 1 and not perturbed:
        raise SweepError(
            f"{origin}: {runs_given} needs perturbation.heading_std_rad or position_std_m > 0, or "
            "vary_uncertainty_seed = true (the runs would be identical)"
        )

    sweep = Sweep(
        path=sweep_path,
        name=name,
        description=top["description"],
        scenario_path=base.path if base.path is not None else Path(base.source),
        trials=trials,
        runs_per_trial=runs,
        seed=seed,
        paper_table=paper,
        heading_std_rad=stds["heading_std_rad"],
        position_std_m=stds["position_std_m"],
        independent_trials=flags["independent_trials"],
        vary_uncertainty_seed=flags["vary_uncertainty_seed"],
    )
    from copulacov.scenario import ScenarioError

    for trial in trials:
        merged = {**common, **trial.overrides, **command_line}
        try:
            nominal = base.load(merged)
        except ScenarioError as e:
            raise SweepError(f"{origin}: trial {trial.id}: {e}") from None
        headings = [float(r.heading_rad) for r in nominal.robots]
        positions = [[float(x) for x in r.position_m] for r in nominal.robots]
        for run in range(runs):
            extra = perturbation_overrides(
                headings,
                positions,
                run,
                seed,
                **stds,
                trial=trial.id if flags["independent_trials"] else None,
                vary_uncertainty_seed=flags["vary_uncertainty_seed"],
            )
            resolved = nominal
            if extra:
                try:
                    resolved = base.load({**merged, **extra})
                except ScenarioError as e:
                    raise SweepError(f"{origin}: trial {trial.id}, run {run} (perturbed): {e}") from None
            sweep.runs.append(RunSpec(trial, run, {**merged, **extra}, resolved.to_toml()))
    return sweep


def load_sweep(path: str | os.PathLike[str], overrides: Iterable[str] = (), runs_per_trial: int | None = None) -> Sweep:
    """Reads and validates a sweep file; every trial's (and run's) overrides are validated by loading the
    scenario, so a mistake is reported before anything runs. ``overrides`` are ``KEY=VALUE`` strings (the
    CLI's ``--set``) applied to every run on top of the file's ``[overrides]`` and trials, e.g.
    ``safety.enabled=false``. ``runs_per_trial``, if given, replaces the file's (the CLI's
    ``--runs-per-trial``): run r keeps its draws, so a larger ensemble extends a smaller one. Raises
    :class:`SweepError` (one line)."""
    path = Path(path)
    command_line = parse_assignments(overrides)
    data = _read_toml(path)
    top = _read_table(path, data, SWEEP_KEYS)
    name = top["name"]
    if name is None:  # the output folder is named after the file
        name = _check(path, "name (the sweep file's name)", path.stem, SWEEP_KEYS["name"])
    scenario_path = Path(os.path.normpath(path.parent / top["scenario"]))
    if not scenario_path.is_file():
        raise SweepError(f"{path}: scenario = {_render(top['scenario'])}: no such file {scenario_path}")
    paper = None
    if top["paper_table"] is not None:
        paper = path.parent / top["paper_table"]
        read_paper_table(paper)
    return _resolve(
        path,
        top,
        name=name,
        base=ScenarioBase(str(scenario_path), path=scenario_path),
        command_line=command_line,
        runs_per_trial=runs_per_trial,
        runs_option="--runs-per-trial",
        sweep_path=path,
        paper=paper,
    )


def _plain(value: Any) -> Any:
    """A Python argument's value as the sweep file would hold it: NumPy scalars and arrays, tuples and ranges as
    plain numbers and lists (mappings recursively), so that checks and overrides see TOML's kinds of value."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (tuple, range)):
        return [_plain(v) for v in value]
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _scenario_base(base: Any) -> tuple[ScenarioBase, str]:
    """The base scenario of :func:`build_sweep`, and the default name of its sweep."""
    from copulacov._core import Scenario

    if isinstance(base, (str, os.PathLike)):
        path = Path(os.path.normpath(os.fspath(base)))
        if not path.is_file():
            raise SweepError(f"{PYTHON_ORIGIN}: base = {_render(os.fspath(base))}: no such file {path}")
        return ScenarioBase(str(path), path=path), path.stem
    to_toml = getattr(base, "to_toml", None)
    if not callable(to_toml):
        raise SweepError(
            f"{PYTHON_ORIGIN}: base = {_render(base)}: expected a scenario path, a copulacov.Scenario or an "
            "object with to_toml() (a ScenarioSpec)"
        )
    text = to_toml()
    if not isinstance(text, str):
        raise SweepError(f"{PYTHON_ORIGIN}: base.to_toml() returned {type(text).__name__}, not TOML text")
    scenario_name = getattr(base, "name", None)
    scenario_name = scenario_name if isinstance(scenario_name, str) else ""
    source = getattr(base, "source", None)
    if not (isinstance(source, str) and source):
        source = f"<{type(base).__name__} {scenario_name}>" if scenario_name else f"<{type(base).__name__}>"
    return ScenarioBase(source, text=text, resolved=isinstance(base, Scenario)), scenario_name


def build_sweep(
    base: Any,
    *,
    trials: Iterable[Mapping[str, Any]] | None = None,
    grid: Mapping[str, Any] | None = None,
    runs_per_trial: int = 1,
    perturbation: Mapping[str, Any] | None = None,
    overrides: Mapping[str, Any] | None = None,
    name: str | None = None,
    description: str = "",
    t_max_s: float | None = None,
) -> Sweep:
    """The :class:`Sweep` of :func:`copulacov.sweep`'s arguments, checked as a sweep file is (:func:`load_sweep`):
    ``trials``, ``grid``, ``runs_per_trial``, ``perturbation`` and ``overrides`` take what the file's keys of the
    same names take (dotted scenario keys to values), and a mistake raises the same one-line :class:`SweepError`,
    starting ``sweep():`` and naming the argument. ``base`` is a scenario path, a compiled
    :class:`copulacov.Scenario` or any object with ``to_toml()`` (a ``ScenarioSpec``). ``t_max_s`` sets
    ``simulation.t_max_s`` of every run. ``name`` (default: the base scenario's name) names the sweep's records."""
    scenario_base, default_name = _scenario_base(base)
    data: dict[str, Any] = {
        "runs_per_trial": _plain(runs_per_trial),
        "overrides": _plain(overrides) if overrides is not None else {},
        "perturbation": _plain(perturbation) if perturbation is not None else {},
        "description": description,
    }
    if trials is not None:
        data["trials"] = [_plain(t) for t in trials] if isinstance(trials, (list, tuple)) else _plain(trials)
    if grid is not None:
        data["grid"] = _plain(grid)
    if name is not None:
        data["name"] = name
    keys = {k: v for k, v in SWEEP_KEYS.items() if k not in ("scenario", "paper_table")}
    top = {**_read_table(PYTHON_ORIGIN, data, keys), "paper_table": None}
    sweep_name: str = top["name"] if top["name"] is not None else default_name
    if not _is_plain_name(sweep_name):  # a scenario's name may not name a folder
        sweep_name = "sweep"
    command_line: dict[str, Any] = {}
    if t_max_s is not None:
        _check(PYTHON_ORIGIN, "t_max_s", _plain(t_max_s), Key("number", lo=0.0, expected="a positive number"))
        if not t_max_s > 0:
            raise SweepError(f"{PYTHON_ORIGIN}: t_max_s = {_render(t_max_s)}: expected a positive number")
        command_line["simulation.t_max_s"] = float(t_max_s)
    return _resolve(
        PYTHON_ORIGIN,
        top,
        name=sweep_name,
        base=scenario_base,
        command_line=command_line,
        runs_per_trial=None,
        runs_option="runs_per_trial",
        sweep_path=None,
    )
