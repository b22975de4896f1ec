"""Sweeps from Python: :func:`sweep` builds the sweep a sweep file would give (:func:`build_sweep`), runs it
through the same :func:`run_sweep` into the same resumable folder, and returns its run table
(:func:`read_table`)."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from copulacov.sweeps.execution import PYTHON_SPELLING, run_sweep
from copulacov.sweeps.report import read_table
from copulacov.sweeps.sweep_file import PYTHON_ORIGIN, SweepError, build_sweep

__all__ = ["sweep"]


def sweep(
    base: Any,
    trials: Iterable[Mapping[str, Any]] | None = None,
    grid: Mapping[str, Any] | None = None,
    runs_per_trial: int = 1,
    perturbation: Mapping[str, Any] | None = None,
    workers: int | None = None,
    executor: str = "local",
    scheduler: Any = None,
    out: str | os.PathLike[str] | None = None,
    resume: bool = False,
    progress: bool = True,
    overrides: Mapping[str, Any] | None = None,
    name: str | None = None,
    t_max_s: float | None = None,
) -> Any:
    """Runs a parameter sweep of ``base`` and returns its run table, one row per run (SPEC §6–§7).

    The arguments are the keys of a sweep file (docs/python.md, "Sweeps and tables"):

    - ``base``: a scenario file's path, a compiled :class:`copulacov.Scenario` or any object with ``to_toml()``
      (a ``ScenarioSpec``).
    - ``trials``: a list of dicts of scenario overrides (dotted keys, ``{"robot_defaults.delta": 2.0}``), one
      trial each, optionally with ``id`` and ``label``; or ``grid``: a dict of keys to lists of values, one
      trial per combination (the cartesian product). Exactly one of the two.
    - ``runs_per_trial`` runs of each trial; runs 1, 2, … perturbed as ``perturbation`` says (a dict of
      ``heading_std_rad``, ``position_std_m``, ``seed``, ``independent_trials``, ``vary_uncertainty_seed``).
    - ``overrides``: scenario overrides for every trial; ``t_max_s``: every run's ``simulation.t_max_s``.
    - ``workers`` threads (default: the number of CPUs), or ``executor="dask"`` with ``scheduler`` (an
      address or a ``distributed.Client``).
    - ``out``: the sweep's folder, as ``copulacov sweep --out`` writes it (run files, ``table.csv``,
      ``runs.csv``, ``table.md``, ``coverage_times.png``); ``resume=True`` keeps the runs already finished
      there. Without ``out`` the sweep runs in a temporary folder, removed once the table is read: nothing is
      left on disk, and running the same call again runs everything again.
    - ``name`` names the sweep in its records (default: the base scenario's name); ``progress`` shows a
      progress bar on stderr.

    Every mistake raises :class:`copulacov.sweeps.SweepError` (a ``ValueError``), one line naming the argument,
    the value and why, before anything runs. Returns a pandas DataFrame when pandas is installed
    (``pip install copulacov[analysis]``), else a list of dicts with the same columns: see
    :func:`copulacov.sweeps.read_table`.
    """
    if resume and out is None:
        raise SweepError(f"{PYTHON_ORIGIN}: resume=True needs out= (the folder of the runs to keep)")
    swept = build_sweep(
        base,
        trials=trials,
        grid=grid,
        runs_per_trial=runs_per_trial,
        perturbation=perturbation,
        overrides=overrides,
        name=name,
        t_max_s=t_max_s,
    )
    options: dict[str, Any] = {
        "workers": os.cpu_count() or 1 if workers is None else workers,
        "executor": executor,
        "scheduler": scheduler,
        "progress": progress,
        "spelling": PYTHON_SPELLING,
    }
    if out is not None:
        run_sweep(swept, out, resume=resume, **options)
        return read_table(out)
    folder = Path(tempfile.mkdtemp(prefix=f"copulacov-sweep-{swept.name}-"))
    try:
        try:
            run_sweep(swept, folder, **options)
        except KeyboardInterrupt:
            raise KeyboardInterrupt(
                "interrupted: the runs finished so far were in a temporary folder and are removed; pass out= to "
                "keep every finished run and resume=True to continue from them"
            ) from None
        return read_table(folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
