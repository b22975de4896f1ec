"""Running a sweep: each run simulated by a local thread pool or a Dask cluster, written atomically as it
finishes (its record: the resolved scenario it ran, with its fingerprint, and its summary), and the checks that
let ``--resume`` keep only this sweep's finished runs."""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from copulacov.paths import check_output_path
from copulacov.sweeps.report import write_report
from copulacov.sweeps.run_files import RUN_FORMAT, make_record, read_record, read_valid_record, write_atomic
from copulacov.sweeps.sweep_file import RunSpec, Sweep, SweepError

__all__ = ["CLI_SPELLING", "PYTHON_SPELLING", "RUN_FORMAT", "OptionSpelling", "SweepOutcome", "run_one", "run_sweep"]

EXECUTORS = ("local", "dask")


@dataclass(frozen=True)
class OptionSpelling:
    """How a message names an option of :func:`run_sweep`: as the command line's ``--out DIR`` or as the
    Python argument ``out='DIR'`` of :func:`copulacov.sweep`, so each caller's user reads their own words."""

    python: bool = False

    def name(self, option: str) -> str:
        """The option alone: ``--out`` or ``out``."""
        return option if self.python else "--" + option.replace("_", "-")

    def value(self, option: str, value: Any) -> str:
        """The option with a value: ``--workers 0`` or ``workers=0``."""
        return f"{option}={value!r}" if self.python else f"{self.name(option)} {value}"

    def flag(self, option: str) -> str:
        """A switch turned on: ``--resume`` or ``resume=True``."""
        return f"{option}=True" if self.python else self.name(option)


CLI_SPELLING = OptionSpelling()
PYTHON_SPELLING = OptionSpelling(python=True)


@dataclass
class SweepOutcome:
    """What :func:`run_sweep` did: runs simulated now, runs kept from an earlier attempt, files written."""

    ran: list[tuple[int, int]]
    skipped: list[tuple[int, int]]
    report: list[Path]


def run_one(scenario_toml: str, source: str = "sweep") -> dict[str, Any]:
    """Simulates one resolved scenario (:attr:`RunSpec.scenario_toml`); returns its summary (JSON-ready).
    A top-level function of plain arguments, so thread pools and Dask workers can call it (scenario objects do
    not pickle). It runs the text resolved when the sweep was loaded, so editing the base scenario while a
    sweep runs changes none of its runs."""
    from copulacov._core import parse_scenario
    from copulacov.simulation import _json_ready, simulate

    summary: dict[str, Any] = _json_ready(simulate(parse_scenario(scenario_toml, source)).summary)
    # The run's record holds the scenario once, as its "scenario" and "scenario_sha256" (make_record).
    for key in ("scenario_toml", "scenario_sha256"):
        summary.pop(key, None)
    return summary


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


def _check_resumable(out: Path, sweep: Sweep, spelling: OptionSpelling) -> None:
    """Refuses, in one line, a folder holding a run file that is not one of this sweep's runs as resolved now:
    --resume must never mix two sweeps' results or relabel old ones with a new base."""
    specs = {spec.relpath: spec for spec in sweep.runs}
    runs = out / "runs"
    files = sorted(runs.glob("trial-*/run-*.json")) if runs.is_dir() else []
    for path in files:
        rel = path.relative_to(out)
        record = read_record(path)
        if record is None:
            continue  # unreadable: it is run again and replaced
        spec = specs.get(rel)
        if spec is None:
            raise SweepError(
                f"{spelling.flag('resume')}: {path} is not a run of this sweep ({len(sweep.trials)} trials x "
                f"{sweep.runs_per_trial} runs); choose another {spelling.name('out')}"
            )
        if record.get("scenario_sha256") != spec.fingerprint or record.get("sweep") != sweep.name:
            raise SweepError(
                f"{spelling.flag('resume')}: {path} {_describe_mismatch(record, spec, sweep)}; "
                f"choose another {spelling.name('out')}"
            )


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

    def __init__(self, scheduler: Any, spelling: OptionSpelling):
        try:
            import distributed
        except ModuleNotFoundError:
            raise SweepError(
                f"{spelling.value('executor', 'dask')} needs Dask distributed: pip install copulacov[dask]"
            ) from None
        self.distributed = distributed
        if isinstance(scheduler, distributed.Client):
            self.client, self.own = scheduler, False
        else:
            try:
                self.client, self.own = distributed.Client(scheduler, timeout=10), True
            except (OSError, TimeoutError, ValueError) as e:
                raise SweepError(f"{spelling.value('scheduler', scheduler)}: cannot connect ({e})") from None

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        return self.client.submit(fn, *args, pure=False)

    def as_completed(self, futures: Iterable[Any]) -> Iterator[Any]:
        completed: Iterator[Any] = iter(self.distributed.as_completed(list(futures)))  # distributed: untyped
        return completed

    def stop(self) -> None:
        pass  # the caller cancels the futures still pending

    def close(self) -> None:
        if self.own:
            self.client.close()


def run_sweep(
    sweep: Sweep,
    out: str | os.PathLike[str],
    *,
    workers: int = 1,
    resume: bool = False,
    executor: str = "local",
    scheduler: Any = None,
    progress: bool = True,
    on_run_done: Callable[[RunSpec, dict[str, Any]], None] | None = None,
    spelling: OptionSpelling = CLI_SPELLING,
) -> SweepOutcome:
    """Runs every run of ``sweep`` not yet finished in ``out`` and writes the report (SPEC §6–§7).

    Each finished run is written atomically to ``out/runs/trial-XXX/run-YYY.json`` as soon as it finishes.
    Without ``resume``, an ``out`` that already holds runs is refused (nothing is overwritten); with it, runs
    whose file exists and ran the same resolved scenario are kept, and a folder holding any other run (another
    sweep's, or this one's before its sweep file or base scenario changed) is refused. On ``KeyboardInterrupt``
    (Ctrl-C, or raised by ``on_run_done``, called after each written run) the runs still queued are cancelled,
    the ones already finished are written, and ``KeyboardInterrupt`` is raised again with a message.
    ``executor`` is ``"local"`` (``workers`` threads) or ``"dask"`` (``scheduler``: an address or a Client).
    Options that cannot work (an executor without its scheduler, an ``out`` that cannot be made) raise
    :class:`SweepError` before anything runs; its message names them as ``spelling`` says (the command line's
    options, or :func:`copulacov.sweep`'s arguments).
    """
    out = Path(out)
    sp = spelling
    if executor not in EXECUTORS:
        raise SweepError(f"{sp.value('executor', executor)}: expected {' or '.join(EXECUTORS)}")
    if executor == "dask" and scheduler is None:
        address = "a scheduler address or a distributed.Client" if sp.python else "ADDRESS"
        raise SweepError(
            f"{sp.value('executor', 'dask')} needs {sp.name('scheduler')} {address}, e.g. tcp://127.0.0.1:8786"
        )
    if executor == "local" and scheduler not in (None, ""):
        raise SweepError(f"{sp.name('scheduler')} applies to {sp.value('executor', 'dask')} only")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise SweepError(f"{sp.value('workers', workers)}: must be at least 1")
    try:
        check_output_path(out)
    except ValueError as e:
        raise SweepError(str(e)) from None
    if resume:
        _check_resumable(out, sweep, sp)
    pending: list[RunSpec] = []
    skipped: list[tuple[int, int]] = []
    existing = 0
    for spec in sweep.runs:
        existing += (out / spec.relpath).exists()
        if resume and read_valid_record(out, spec) is not None:
            skipped.append((spec.trial.id, spec.run))
        else:
            pending.append(spec)
    if existing and not resume:
        raise SweepError(
            f"{sp.value('out', os.fspath(out))}: already holds {existing} finished run(s); pass {sp.flag('resume')} "
            f"to keep them and run the rest, or choose another {sp.name('out')}"
        )
    pool: _LocalExecutor | _DaskExecutor = (
        _DaskExecutor(scheduler, sp) if executor == "dask" else _LocalExecutor(workers)
    )

    from copulacov.console import progress_bar

    ran: list[tuple[int, int]] = []
    bar = progress_bar(  # a live bar on a terminal, plain lines in a log file or pipe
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
        record = make_record(sweep, spec, fut.result())
        write_atomic(out / spec.relpath, json.dumps(record, indent=1) + "\n")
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
            f"run again with {sp.flag('resume')} to continue"
        ) from None
    finally:
        bar.close()
        pool.close()
    # The report reads the run files this module writes: imported here so that neither module needs the other
    # to be loaded first.

    return SweepOutcome(ran=ran, skipped=skipped, report=write_report(sweep, out))
