"""Parameter sweeps: many runs of one scenario, per trial and per seeded perturbation (SPEC §6–§7).

A sweep file (TOML) names a base scenario and either a list of trials (tables of scenario overrides) or a
grid (the cartesian product of lists of values). Each trial runs ``runs_per_trial`` times: run 0 with the
nominal initial conditions, runs 1, 2, … with the initial headings and/or positions perturbed by Gaussian
noise. The closed loop is chaotic (SPEC §7), so a trial is a distribution, not a number; the report compares
distributions with the paper's single values (Table 4, SPEC §6).

Perturbations depend only on ``(seed, run)``: run r of every trial gets the same noise draws (common random
numbers, so trials differ by their parameters, not by luck), whatever the number of workers or the order in
which runs finish. ``independent_trials = true`` draws from ``(seed, trial, run)`` instead, so trials are
independent samples. ``vary_uncertainty_seed = true`` gives every run (run 0 too) its own seed of the testbed's
uncertainty (docs/uncertainty.md), from the same draws.

Layout of the output folder::

    OUT/runs/trial-XXX/run-YYY.json   one finished run each, written atomically: its summary and the resolved
                                      scenario it ran (TOML, every key written out) with its SHA-256
    OUT/table.csv, OUT/table.md       one row per trial, with the paper's values beside ours
    OUT/coverage_times.png            coverage-time distribution per trial

See ``sweeps/paper_table3.toml`` for a commented example (the paper's Table 3).
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import math
import os
import statistics
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "RunSpec",
    "Sweep",
    "SweepError",
    "SweepOutcome",
    "Trial",
    "load_sweep",
    "run_one",
    "run_sweep",
    "write_report",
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
RUN_FORMAT = 2  # 2: each run records the resolved scenario it ran and its SHA-256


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


@dataclass
class SweepOutcome:
    """What :func:`run_sweep` did: runs simulated now, runs kept from an earlier attempt, files written."""

    ran: list[tuple[int, int]]
    skipped: list[tuple[int, int]]
    report: list[Path]


# ----------------------------------------------------------------------------------------------------------
# Reading and validating a sweep file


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


def _read_paper_table(path: Path) -> dict[int, dict[str, str]]:
    """Rows of a CSV with a ``trial`` column, by trial id: the paper's values (e.g. Table 4, SPEC §6)."""
    import io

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
        _read_paper_table(paper)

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


# ----------------------------------------------------------------------------------------------------------
# Running


def run_one(scenario_toml: str, source: str = "sweep") -> dict[str, Any]:
    """Simulates one resolved scenario (:attr:`RunSpec.scenario_toml`); returns its summary (JSON-ready).
    A top-level function of plain arguments, so thread pools and Dask workers can call it (scenario objects do
    not pickle). It runs the text resolved when the sweep was loaded, so editing the base scenario while a
    sweep runs changes none of its runs."""
    from copulacov._core import parse_scenario
    from copulacov.simulation import _json_ready, simulate

    return _json_ready(simulate(parse_scenario(scenario_toml, source)).summary)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _write_atomic(path: Path, data: str | bytes) -> None:
    """Writes ``data`` into a temporary file beside ``path`` and moves it into place (never half-written)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp's 0600 would hide the results from the user's group
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode("utf-8") if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _record(sweep: Sweep, spec: RunSpec, summary: dict[str, Any]) -> dict[str, Any]:
    return {
        "format": RUN_FORMAT,
        "sweep": sweep.name,
        "trial": spec.trial.id,
        "label": spec.trial.label,
        "run": spec.run,
        "overrides": spec.overrides,
        "perturbation": sweep.perturbation,
        "scenario_sha256": spec.fingerprint,
        "scenario": spec.scenario_toml,
        "summary": summary,
    }


def _read_record(path: Path) -> dict[str, Any] | None:
    """A run file's record, or None if it cannot be read as one (never half-written: see _write_atomic)."""
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or not isinstance(record.get("summary"), dict):
        return None
    return record


def _read_valid(out: Path, spec: RunSpec) -> dict[str, Any] | None:
    """The stored record of ``spec`` if its file exists, parses and ran the same resolved scenario."""
    record = _read_record(out / spec.relpath)
    if (
        record is None
        or record.get("format") != RUN_FORMAT
        or record.get("trial") != spec.trial.id
        or record.get("run") != spec.run
        or record.get("scenario_sha256") != spec.fingerprint
        or "covered_fraction" not in record["summary"]
    ):
        return None
    return record


def _describe_mismatch(record: dict[str, Any], spec: RunSpec, sweep: Sweep) -> str:
    """Why a finished run file is not this sweep's run (for the one-line refusal of --resume)."""
    if record.get("format") != RUN_FORMAT or not isinstance(record.get("scenario"), str):
        return (
            f"was written in run format {record.get('format')!r} without the scenario it ran, so it cannot be checked"
        )
    if record.get("sweep") != sweep.name:
        return f"belongs to sweep {record.get('sweep')!r}, not {sweep.name!r}"
    from copulacov.scenario import scenario_difference

    try:
        difference = scenario_difference(record["scenario"], spec.scenario_toml)
    except ValueError:  # the recorded text is not TOML (tomllib.TOMLDecodeError is a ValueError)
        difference = None
    if difference is None:
        return "ran another scenario (its fingerprint differs)"
    key, old, new = difference
    return f"ran {key} = {old!r}, this sweep has {new!r} (the sweep file, its base scenario or --set changed)"


def _check_resumable(out: Path, sweep: Sweep) -> None:
    """Refuses, in one line, a folder holding a run file that is not one of this sweep's runs as resolved now:
    --resume must never mix two sweeps' results or relabel old ones with a new base."""
    specs = {spec.relpath: spec for spec in sweep.runs}
    runs = out / "runs"
    files = sorted(runs.glob("trial-*/run-*.json")) if runs.is_dir() else []
    for path in files:
        rel = path.relative_to(out)
        record = _read_record(path)
        if record is None:
            continue  # unreadable: it is run again and replaced
        spec = specs.get(rel)
        if spec is None:
            raise SweepError(
                f"--resume: {path} is not a run of this sweep ({len(sweep.trials)} trials x "
                f"{sweep.runs_per_trial} runs); choose another --out"
            )
        if record.get("scenario_sha256") != spec.fingerprint or record.get("sweep") != sweep.name:
            raise SweepError(f"--resume: {path} {_describe_mismatch(record, spec, sweep)}; choose another --out")


class _LocalExecutor:
    """Threads: the C++ loop releases the GIL, so N threads run N simulations at once."""

    def __init__(self, workers: int):
        from concurrent.futures import ThreadPoolExecutor

        self.pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="sweep")

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        return self.pool.submit(fn, *args)

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        from concurrent.futures import as_completed

        return as_completed(list(futures))

    def stop(self) -> None:
        """Cancels what has not started and waits for what has (those results are still harvested)."""
        self.pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        self.pool.shutdown(wait=True)


class _DaskExecutor:
    """A Dask distributed cluster (``copulacov[dask]``): the same :func:`run_one` on remote workers; results
    come back to this process, which writes them (no shared file system needed)."""

    def __init__(self, scheduler: Any):
        try:
            import distributed
        except ModuleNotFoundError:
            raise SweepError("--executor dask needs Dask distributed: pip install copulacov[dask]") from None
        self.distributed = distributed
        if isinstance(scheduler, distributed.Client):
            self.client, self.own = scheduler, False
        else:
            try:
                self.client, self.own = distributed.Client(scheduler, timeout=10), True
            except (OSError, TimeoutError, ValueError) as e:
                raise SweepError(f"--scheduler {scheduler}: cannot connect ({e})") from None

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        return self.client.submit(fn, *args, pure=False)

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        return iter(self.distributed.as_completed(list(futures)))

    def stop(self) -> None:
        pass  # the caller cancels the futures still pending

    def close(self) -> None:
        if self.own:
            self.client.close()


def run_sweep(
    sweep: Sweep,
    out: str | os.PathLike,
    *,
    workers: int = 1,
    resume: bool = False,
    executor: str = "local",
    scheduler: Any = None,
    progress: bool = True,
    on_run_done: Callable[[RunSpec, dict[str, Any]], None] | None = None,
) -> SweepOutcome:
    """Runs every run of ``sweep`` not yet finished in ``out`` and writes the report (SPEC §6–§7).

    Each finished run is written atomically to ``out/runs/trial-XXX/run-YYY.json`` as soon as it finishes.
    Without ``resume``, an ``out`` that already holds runs is refused (nothing is overwritten); with it, runs
    whose file exists and ran the same resolved scenario are kept, and a folder holding any other run (another
    sweep's, or this one's before its sweep file or base scenario changed) is refused. On ``KeyboardInterrupt``
    (Ctrl-C, or raised by ``on_run_done``, called after each written run) the runs still queued are cancelled,
    the ones already finished are written, and ``KeyboardInterrupt`` is raised again with a message.
    ``executor`` is ``"local"`` (``workers`` threads) or ``"dask"`` (``scheduler``: an address or a Client).
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SweepError(f"--out {out}: exists and is not a directory")
    if workers < 1:
        raise SweepError(f"--workers {workers}: must be at least 1")
    if resume:
        _check_resumable(out, sweep)
    pending: list[RunSpec] = []
    skipped: list[tuple[int, int]] = []
    existing = 0
    for spec in sweep.runs:
        existing += (out / spec.relpath).exists()
        if resume and _read_valid(out, spec) is not None:
            skipped.append((spec.trial.id, spec.run))
        else:
            pending.append(spec)
    if existing and not resume:
        raise SweepError(
            f"--out {out}: already holds {existing} finished run(s); pass --resume to keep them and run the "
            "rest, or choose another --out"
        )
    if executor == "dask":
        if scheduler is None:
            raise SweepError("--executor dask needs --scheduler ADDRESS, e.g. tcp://127.0.0.1:8786")
        pool: _LocalExecutor | _DaskExecutor = _DaskExecutor(scheduler)
    elif executor == "local":
        pool = _LocalExecutor(workers)
    else:
        raise SweepError(f"--executor {executor}: expected local or dask")

    from tqdm import tqdm

    ran: list[tuple[int, int]] = []
    bar = tqdm(
        total=len(sweep.runs),
        initial=len(skipped),
        unit="run",
        desc=sweep.name,
        file=sys.stderr,
        disable=not progress,
        dynamic_ncols=True,
        smoothing=0.1,
    )
    futures: dict[Any, RunSpec] = {}

    def finish(fut: Any) -> None:
        spec = futures.pop(fut)
        record = _record(sweep, spec, fut.result())
        _write_atomic(out / spec.relpath, json.dumps(record, indent=1) + "\n")
        ran.append((spec.trial.id, spec.run))
        bar.update(1)
        if on_run_done is not None:
            on_run_done(spec, record)

    try:
        for spec in pending:
            futures[pool.submit(run_one, spec.scenario_toml, os.fspath(sweep.scenario_path))] = spec
        for fut in pool.as_completed(list(futures)):
            finish(fut)
    except BaseException as error:
        for fut in futures:
            fut.cancel()
        pool.stop()
        for fut in [f for f in futures if f.done() and not f.cancelled() and f.exception() is None]:
            try:
                finish(fut)
            except KeyboardInterrupt:
                pass
        if not isinstance(error, KeyboardInterrupt):
            raise
        done = len(skipped) + len(ran)
        raise KeyboardInterrupt(
            f"interrupted: {done} of {len(sweep.runs)} runs finished and kept in {out / 'runs'}; "
            "run again with --resume to continue"
        ) from None
    finally:
        bar.close()
        pool.close()
    return SweepOutcome(ran=ran, skipped=skipped, report=write_report(sweep, out))


# ----------------------------------------------------------------------------------------------------------
# Report


def _pct(x: float | None) -> float | None:
    return None if x is None else 100.0 * x


def _time_and_cap(summary: Mapping[str, Any]) -> tuple[float, bool, float]:
    """(coverage time or the cap if not reached, reached, cap): not-reached runs are censored at the cap."""
    cap = float(summary.get("options", {}).get("t_max_s") or summary["simulated_s"])
    t = summary.get("coverage_time_s")
    return (cap, False, cap) if t is None else (float(t), True, cap)


def _minimum(values: Iterable[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return min(vals) if vals else None


def trial_row(trial: Trial, summaries: list[dict[str, Any]]) -> dict[str, Any]:
    """One report row. A single run: time (coverage time or the cap), % covered, % proximity (all pairs),
    collisions. An ensemble (SPEC §7): fully covered runs, median and range of the censored coverage time,
    quartiles, median and minimum % covered, median % proximity and % connected, minimum distances and collisions; the
    commands the safety layer shortened (docs/safety.md)."""
    times = [_time_and_cap(s) for s in summaries]
    cap = max(c for _, _, c in times)
    row: dict[str, Any] = {"trial": trial.id, "label": trial.label, "runs": len(summaries)}
    if len(summaries) == 1:
        s = summaries[0]
        row.update(
            time_s=times[0][0],
            reached=times[0][1],
            covered_pct=_pct(s["covered_fraction"]),
            proximity_pct=_pct(s["proximity_fraction"]),
            collisions=s["collisions"],
            safety_interventions=int(s.get("safety_interventions", 0)),
            cap_s=cap,
        )
        return row
    t = [x for x, _, _ in times]
    covered = [100.0 * s["covered_fraction"] for s in summaries]
    q1, _, q3 = statistics.quantiles(t, n=4, method="inclusive")
    row.update(
        covered_runs=sum(r for _, r, _ in times),
        time_median_s=statistics.median(t),
        time_q1_s=q1,
        time_q3_s=q3,
        time_min_s=min(t),
        time_max_s=max(t),
        covered_median_pct=statistics.median(covered),
        covered_min_pct=min(covered),
        proximity_median_pct=statistics.median(100.0 * s["proximity_fraction"] for s in summaries),
        connected_median_pct=statistics.median(100.0 * s["connected_fraction"] for s in summaries),
        min_robot_distance_m=_minimum(s.get("min_robot_distance") for s in summaries),
        min_obstacle_distance_m=_minimum(s.get("min_obstacle_distance") for s in summaries),
        collisions=sum(int(s["collisions"]) for s in summaries),
        collision_runs=sum(int(s["collisions"]) > 0 for s in summaries),
        safety_interventions=sum(int(s.get("safety_interventions", 0)) for s in summaries),
        safety_runs=sum(int(s.get("safety_interventions", 0)) > 0 for s in summaries),
        cap_s=cap,
    )
    return row


def _paper_columns(paper: dict[int, dict[str, str]]) -> list[str]:
    """The paper's result columns: those named ``paper_*``, else every column but ``trial``."""
    names = list(next(iter(paper.values())).keys())
    chosen = [n for n in names if n.startswith("paper_")]
    return chosen or [n for n in names if n != "trial"]


def _fmt(value: Any, digits: int = 1) -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def _fmt_time(t: float, cap: float) -> str:
    return f"≥{cap:g}" if t >= cap else f"{t:.1f}"


def _markdown(sweep: Sweep, rows: list[dict[str, Any]], paper_cols: list[str], paper: dict[int, dict]) -> str:
    ensemble = sweep.runs_per_trial > 1
    lines = [f"# Sweep {sweep.name}", ""]
    if sweep.description:
        lines += [sweep.description, ""]
    lines.append(f"Base scenario `{sweep.scenario_path.name}`; {len(rows)} trials × {sweep.runs_per_trial} runs.")
    if ensemble:
        lines.append(
            f"Run 0 of each trial is unperturbed; runs 1–{sweep.runs_per_trial - 1} perturb the initial "
            f"headings by N(0, {sweep.heading_std_rad:g} rad) and positions by "
            f"N(0, {sweep.position_std_m:g} m), seed {sweep.seed} (SPEC §7), "
            + (
                "drawn independently for every trial."
                if sweep.independent_trials
                else "with the same draws for run r of every trial (common random numbers)."
            )
            + (" Every run has its own uncertainty.seed." if sweep.vary_uncertainty_seed else "")
        )
        lines.append(
            "Times: median [quartiles] (min–max) over runs, a run that does not reach full coverage counted at the cap "
            "(shown ≥cap). Proximity: all-pairs share of samples; connected: communication graph connected."
        )
        head = [
            "trial",
            "label",
            "covered runs",
            "time s: median [quartiles] (range)",
            "covered %: median / min",
            "proximity % (median)",
            "connected % (median)",
            "min dist robots / obstacles m",
            "collisions (runs)",
            "safety: shortened commands (runs)",
        ]
    else:
        lines.append("Time: coverage time, or the cap (≥cap) when full coverage is not reached.")
        head = [
            "trial",
            "label",
            "time s",
            "covered %",
            "proximity %",
            "collisions",
            "safety: shortened commands",
        ]
    head += [f"paper: {c.removeprefix('paper_')}" for c in paper_cols]
    lines += ["", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        cap = row["cap_s"]
        if ensemble:
            cells = [
                str(row["trial"]),
                row["label"],
                f"{row['covered_runs']}/{row['runs']}",
                f"{_fmt_time(row['time_median_s'], cap)} [{_fmt_time(row['time_q1_s'], cap)}–"
                f"{_fmt_time(row['time_q3_s'], cap)}] ({_fmt_time(row['time_min_s'], cap)}–"
                f"{_fmt_time(row['time_max_s'], cap)})",
                f"{row['covered_median_pct']:.1f} / {row['covered_min_pct']:.1f}",
                _fmt(row["proximity_median_pct"]),
                _fmt(row["connected_median_pct"]),
                f"{_fmt(row['min_robot_distance_m'], 2)} / {_fmt(row['min_obstacle_distance_m'], 2)}",
                f"{row['collisions']} ({row['collision_runs']})",
                f"{row['safety_interventions']} ({row['safety_runs']})",
            ]
        else:
            cells = [
                str(row["trial"]),
                row["label"],
                _fmt_time(row["time_s"], cap),
                _fmt(row["covered_pct"]),
                _fmt(row["proximity_pct"]),
                str(row["collisions"]),
                str(row["safety_interventions"]),
            ]
        cells += [paper.get(row["trial"], {}).get(c, "") or "" for c in paper_cols]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines) + "\n"


def _figure(
    sweep: Sweep,
    trials: list[Trial],
    by_trial: dict[int, list[dict]],
    paper: dict[int, dict],
    paper_cols: list[str],
) -> bytes:
    """Coverage-time distribution per trial: box + strip, not-reached runs at the cap (red ×), paper (◇)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    n = len(trials)
    fig = Figure(figsize=(max(6.0, 0.32 * n + 2.0), 4.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    data, cap = [], 0.0
    for trial in trials:
        times = [_time_and_cap(s) for s in by_trial[trial.id]]
        data.append([t for t, _, _ in times])
        cap = max([cap] + [c for _, _, c in times])
    positions = list(range(1, n + 1))
    if sweep.runs_per_trial > 1:
        ax.boxplot(
            data,
            positions=positions,
            widths=0.6,
            showfliers=False,
            whis=(0, 100),
            medianprops={"color": "tab:blue"},
            boxprops={"color": "0.5"},
            whiskerprops={"color": "0.5"},
            capprops={"color": "0.5"},
        )
    rng = np.random.default_rng(0)  # fixed jitter: the figure is reproducible
    reached_label = not_label = True
    for x, trial in zip(positions, trials):
        for t, reached, _ in (_time_and_cap(s) for s in by_trial[trial.id]):
            jx = x + (rng.uniform(-0.18, 0.18) if sweep.runs_per_trial > 1 else 0.0)
            if reached:
                ax.plot(jx, t, "o", ms=3.5, color="tab:blue", alpha=0.7, label="run" if reached_label else None)
                reached_label = False
            else:
                ax.plot(jx, t, "x", ms=5, color="tab:red", label="not covered (at cap)" if not_label else None)
                not_label = False
    time_col = next((c for c in paper_cols if "time" in c), None)
    if time_col:
        first = True
        for x, trial in zip(positions, trials):
            try:
                value = float(paper.get(trial.id, {}).get(time_col, ""))
            except ValueError:
                continue
            ax.plot(x, value, "D", ms=6, mfc="none", mec="black", mew=1.3, label="paper" if first else None)
            first = False
    ax.axhline(cap, color="tab:red", lw=0.8, ls="--")
    ax.set_xticks(positions, [str(t.id) for t in trials], fontsize=8 if n > 20 else 10)
    ax.set_xlim(0.3, n + 0.7)
    ax.set_xlabel("trial")
    ax.set_ylabel("coverage time (s)")
    ax.set_title(f"{sweep.name}: coverage time per trial ({sweep.runs_per_trial} run(s) each; cap {cap:g} s)")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    return buf.getvalue()


def write_report(sweep: Sweep, out: str | os.PathLike) -> list[Path]:
    """Writes ``table.csv``, ``table.md`` and ``coverage_times.png`` from the run files in ``out``
    (SPEC §6–§7). Every run of the sweep must be finished."""
    out = Path(out)
    by_trial: dict[int, list[dict[str, Any]]] = {t.id: [] for t in sweep.trials}
    missing = 0
    for spec in sweep.runs:
        record = _read_valid(out, spec)
        if record is None:
            missing += 1
        else:
            by_trial[spec.trial.id].append(record["summary"])
    if missing:
        raise SweepError(f"{out}: {missing} run(s) missing or invalid; run the sweep again with --resume")
    paper = _read_paper_table(sweep.paper_table) if sweep.paper_table else {}
    paper_cols = _paper_columns(paper) if paper else []
    rows = [trial_row(t, by_trial[t.id]) for t in sweep.trials]

    buf = io.StringIO()
    columns = [k for k in rows[0] if k != "cap_s"] + ["cap_s"] + paper_cols
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({**row, **{c: paper.get(row["trial"], {}).get(c, "") for c in paper_cols}})
    written = [out / "table.csv", out / "table.md", out / "coverage_times.png"]
    _write_atomic(written[0], buf.getvalue())
    _write_atomic(written[1], _markdown(sweep, rows, paper_cols, paper))
    _write_atomic(written[2], _figure(sweep, sweep.trials, by_trial, paper, paper_cols))
    return written
