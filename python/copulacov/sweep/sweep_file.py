"""The sweep file: reading and validating it, its trials or grid, the seeded perturbations of each run, and the
paper's table beside it (SPEC §6–§7). :func:`load_sweep` resolves every run's scenario, so a mistake is reported
before anything runs."""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "RunSpec",
    "Sweep",
    "SweepError",
    "Trial",
    "load_sweep",
    "parse_assignments",
    "perturbation_overrides",
    "read_paper_table",
]

KNOWN_KEYS = (
    "name",
    "description",
    "scenario",
    "paper_table",
    "runs_per_trial",
    "overrides",
    "trials",
    "grid",
    "perturbation",
)
PERTURBATION_KEYS = ("heading_std_rad", "position_std_m", "seed", "independent_trials", "vary_uncertainty_seed")
TRIAL_META_KEYS = ("id", "label")


class SweepError(ValueError):
    """A mistake in a sweep file or its use, reported as one line (the CLI exits with code 2)."""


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
        return hashlib.sha256(self.scenario_toml.encode("utf-8")).hexdigest()

    @property
    def relpath(self) -> Path:
        return Path("runs") / f"trial-{self.trial.id:03d}" / f"run-{self.run:03d}.json"


@dataclass
class Sweep:
    """A validated sweep file (see :func:`load_sweep`)."""

    path: Path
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
    def perturbation(self) -> dict[str, Any]:
        return {
            "heading_std_rad": self.heading_std_rad,
            "position_std_m": self.position_std_m,
            "seed": self.seed,
            "independent_trials": self.independent_trials,
            "vary_uncertainty_seed": self.vary_uncertainty_seed,
        }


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


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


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
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SweepError(f"{path}: invalid TOML: {e}") from None
    except RecursionError:
        raise SweepError(f"{path}: invalid TOML: nested too deeply") from None


def _label(overrides: Mapping[str, Any]) -> str:
    return ", ".join(f"{k.rsplit('.', 1)[-1]}={json.dumps(v)}" for k, v in overrides.items())


def _parse_trials(path: Path, value: Any) -> list[Trial]:
    if not isinstance(value, list) or not value or not all(isinstance(t, dict) for t in value):
        raise SweepError(f"{path}: trials: expected a non-empty array of tables ([[trials]])")
    trials = []
    for i, table in enumerate(value):
        tid = table.get("id", i + 1)
        if not isinstance(tid, int) or isinstance(tid, bool) or not 0 <= tid <= 999:
            raise SweepError(f"{path}: trials[{i}].id = {tid!r}: expected an integer in 0..999")
        label = table.get("label")
        if label is not None and not isinstance(label, str):
            raise SweepError(f"{path}: trials[{i}].label = {label!r}: expected a string")
        overrides = _flatten({k: v for k, v in table.items() if k not in TRIAL_META_KEYS})
        trials.append(Trial(tid, label if label is not None else _label(overrides), overrides))
    return trials


def _parse_grid(path: Path, value: Any) -> list[Trial]:
    if not isinstance(value, dict) or not value:
        raise SweepError(f"{path}: grid: expected a table of override keys to lists of values")
    axes = _flatten(value)
    for key, values in axes.items():
        if not isinstance(values, list) or not values:
            raise SweepError(f"{path}: grid.{key}: expected a non-empty list of values")
    combos = list(itertools.product(*axes.values()))
    if len(combos) > 1000:
        raise SweepError(f"{path}: grid: {len(combos)} combinations; at most 1000 trials (ids 0..999)")
    trials = []
    for i, combo in enumerate(combos):
        overrides = dict(zip(axes.keys(), combo))
        trials.append(Trial(i + 1, _label(overrides), overrides))
    return trials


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


def load_sweep(path: str | os.PathLike, overrides: Iterable[str] = (), runs_per_trial: int | None = None) -> Sweep:
    """Reads and validates a sweep file; every trial's (and run's) overrides are validated by loading the
    scenario, so a mistake is reported before anything runs. ``overrides`` are ``KEY=VALUE`` strings (the
    CLI's ``--set``) applied to every run on top of the file's ``[overrides]`` and trials, e.g.
    ``safety.enabled=false``. ``runs_per_trial``, if given, replaces the file's (the CLI's
    ``--runs-per-trial``): run r keeps its draws, so a larger ensemble extends a smaller one. Raises
    :class:`SweepError` (one line)."""
    from copulacov.scenario import ScenarioError, load_scenario

    path = Path(path)
    command_line = parse_assignments(overrides)
    data = _read_toml(path)
    unknown = [k for k in data if k not in KNOWN_KEYS]
    if unknown:
        raise SweepError(f"{path}: unknown key '{unknown[0]}' (known: {', '.join(KNOWN_KEYS)})")
    for key in ("name", "description", "scenario", "paper_table"):
        if key in data and not isinstance(data[key], str):
            raise SweepError(f"{path}: {key} = {data[key]!r}: expected a string")
    name = data.get("name", path.stem)
    if name in ("", ".", "..") or len(name) > 200 or any(c in name for c in "/\\\0"):
        raise SweepError(
            f"{path}: name = {name!r}: not a plain name for an output folder "
            "(no '/', '\\', '.' or '..', at most 200 characters)"
        )
    if "scenario" not in data:
        raise SweepError(f"{path}: missing key 'scenario' (the base scenario, relative to the sweep file)")
    scenario_path = Path(os.path.normpath(path.parent / data["scenario"]))
    if not scenario_path.is_file():
        raise SweepError(f"{path}: scenario = {data['scenario']!r}: no such file {scenario_path}")
    runs = data.get("runs_per_trial", 1)
    if not isinstance(runs, int) or isinstance(runs, bool) or not 1 <= runs <= 1000:
        raise SweepError(f"{path}: runs_per_trial = {runs!r}: expected an integer in 1..1000")
    if runs_per_trial is not None:
        if not 1 <= runs_per_trial <= 1000:
            raise SweepError(f"--runs-per-trial {runs_per_trial}: expected an integer in 1..1000")
        runs = runs_per_trial
    common = data.get("overrides", {})
    if not isinstance(common, dict):
        raise SweepError(f"{path}: overrides: expected a table of scenario keys to values")
    common = _flatten(common)
    if ("trials" in data) == ("grid" in data):
        raise SweepError(f"{path}: give exactly one of 'trials' ([[trials]] tables) or 'grid' ([grid] table)")
    trials = _parse_trials(path, data["trials"]) if "trials" in data else _parse_grid(path, data["grid"])
    ids = [t.id for t in trials]
    dup = next((i for i in ids if ids.count(i) > 1), None)
    if dup is not None:
        raise SweepError(f"{path}: trial id {dup} appears more than once")

    pert = data.get("perturbation", {})
    if not isinstance(pert, dict):
        raise SweepError(f"{path}: perturbation: expected a table")
    unknown = [k for k in pert if k not in PERTURBATION_KEYS]
    if unknown:
        raise SweepError(f"{path}: perturbation: unknown key '{unknown[0]}' (known: {', '.join(PERTURBATION_KEYS)})")
    stds = {}
    for key in ("heading_std_rad", "position_std_m"):
        value = pert.get(key, 0.0)
        if not _is_number(value) or value < 0:
            raise SweepError(f"{path}: perturbation.{key} = {value!r}: expected a finite number >= 0")
        stds[key] = float(value)
    seed = pert.get("seed")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool) or seed < 0):
        raise SweepError(f"{path}: perturbation.seed = {seed!r}: expected an integer >= 0")
    flags = {}
    for key in ("independent_trials", "vary_uncertainty_seed"):
        value = pert.get(key, False)
        if not isinstance(value, bool):
            raise SweepError(f"{path}: perturbation.{key} = {value!r}: expected true or false")
        flags[key] = value
    if runs > 1 and seed is None and (any(stds.values()) or flags["vary_uncertainty_seed"]):
        raise SweepError(f"{path}: perturbation.seed is required so that the perturbations are reproducible")
    if runs > 1 and not any(stds.values()) and not flags["vary_uncertainty_seed"]:
        raise SweepError(
            f"{path}: runs_per_trial = {runs} needs perturbation.heading_std_rad or position_std_m > 0, or "
            "vary_uncertainty_seed = true (the runs would be identical)"
        )

    paper = None
    if "paper_table" in data:
        paper = path.parent / data["paper_table"]
        read_paper_table(paper)

    sweep = Sweep(
        path=path,
        name=data.get("name", path.stem),
        description=data.get("description", ""),
        scenario_path=scenario_path,
        trials=trials,
        runs_per_trial=runs,
        seed=seed,
        paper_table=paper,
        **stds,
        **flags,
    )
    for trial in trials:
        merged = {**common, **trial.overrides, **command_line}
        try:
            base = load_scenario(scenario_path, merged)
        except ScenarioError as e:
            raise SweepError(f"{path}: trial {trial.id}: {e}") from None
        headings = [float(r.heading_rad) for r in base.robots]
        positions = [[float(x) for x in r.position_m] for r in base.robots]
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
            resolved = base
            if extra:
                try:
                    resolved = load_scenario(scenario_path, {**merged, **extra})
                except ScenarioError as e:
                    raise SweepError(f"{path}: trial {trial.id}, run {run} (perturbed): {e}") from None
            sweep.runs.append(RunSpec(trial, run, {**merged, **extra}, resolved.to_toml()))
    return sweep
