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
    OUT/table.csv, OUT/table.md       one row per trial (a column per swept parameter), with the paper's
                                      values beside ours
    OUT/runs.csv                      one row per run: its parameters and metrics (read back by read_table)
    OUT/coverage_times.png            coverage-time distribution per trial

See ``sweeps/paper_table3.toml`` for a commented example (the paper's Table 3); the keys a sweep file takes are
the tables of :mod:`copulacov.sweeps.sweep_file` (``SWEEP_KEYS``, ``PERTURBATION_KEYS``, ``TRIAL_KEYS``).

The package's modules: :mod:`~copulacov.sweeps.sweep_file` (reading and validating the sweep file, its trials,
grid and perturbations), :mod:`~copulacov.sweeps.execution` (running: run files, resume, the local and Dask
executors), :mod:`~copulacov.sweeps.report` (the tables and the figure) and :mod:`~copulacov.sweeps.api`
(:func:`copulacov.sweep`: the same sweep from Python arguments, returning its run table).
"""

from copulacov.sweeps.api import sweep
from copulacov.sweeps.execution import RUN_FORMAT, SweepOutcome, run_one, run_sweep
from copulacov.sweeps.report import read_table, run_row, trial_row, write_report
from copulacov.sweeps.sweep_file import (
    RunSpec,
    Sweep,
    SweepError,
    Trial,
    build_sweep,
    load_sweep,
    parse_assignments,
    perturbation_overrides,
)

__all__ = [
    "RUN_FORMAT",
    "RunSpec",
    "Sweep",
    "SweepError",
    "SweepOutcome",
    "Trial",
    "build_sweep",
    "load_sweep",
    "parse_assignments",
    "perturbation_overrides",
    "read_table",
    "run_one",
    "run_row",
    "run_sweep",
    "sweep",
    "trial_row",
    "write_report",
]
