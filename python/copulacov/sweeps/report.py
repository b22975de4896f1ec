"""The report of a finished sweep: one row per trial (``table.csv``, ``table.md``) with the paper's values beside
ours, one row per run (``runs.csv``, read back by :func:`read_table`), and the coverage-time distribution per trial
(``coverage_times.png``) (SPEC §6–§7)."""

from __future__ import annotations

import csv
import io
import json
import os
import statistics
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from copulacov.sweeps.run_files import read_record, read_valid_record, write_atomic
from copulacov.sweeps.sweep_file import Sweep, SweepError, Trial, read_paper_table

__all__ = ["RUN_ID_COLUMNS", "RUN_METRIC_COLUMNS", "read_table", "run_row", "trial_row", "write_report"]

#: The columns of ``runs.csv`` before the swept parameters: the trial's id and label, the run's number, the
#: perturbation seed of the sweep and the run's ``uncertainty.seed``.
RUN_ID_COLUMNS: tuple[str, ...] = ("trial", "label", "run", "seed", "uncertainty_seed")

#: The columns of ``runs.csv`` after the swept parameters: each run's summary (docs/run_format.md). Distances
#: are None (empty in the CSV) where they do not apply (one robot, no obstacle), ``coverage_time_s`` where full
#: coverage was not reached; ``t_max_s`` is the run's time limit.
RUN_METRIC_COLUMNS: tuple[str, ...] = (
    "coverage_time_s",
    "reached",
    "covered_fraction",
    "proximity_fraction",
    "connected_fraction",
    "collisions",
    "min_robot_distance_m",
    "min_obstacle_distance_m",
    "safety_interventions",
    "stale_estimate_steps",
    "progress_changes",
    "steps",
    "simulated_s",
    "t_max_s",
    "wall_s",
)

RUNS_FILE = "runs.csv"

# The metrics that are None where they do not apply: float columns (NaN there) in a DataFrame.
_OPTIONAL_NUMBERS = ("coverage_time_s", "min_robot_distance_m", "min_obstacle_distance_m")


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


def run_row(record: Mapping[str, Any], parameters: Iterable[str]) -> dict[str, Any]:
    """One row of the run table from a run's record (:func:`copulacov.sweeps.run_files.make_record`): its ids,
    the value each of ``parameters`` (dotted scenario keys) had in that run, as typed in the overrides it ran,
    and its metrics (:data:`RUN_ID_COLUMNS`, the parameters, :data:`RUN_METRIC_COLUMNS`)."""
    summary = record["summary"]
    overrides = record.get("overrides", {})
    coverage_time = summary.get("coverage_time_s")
    row: dict[str, Any] = {
        "trial": record["trial"],
        "label": record.get("label"),
        "run": record["run"],
        "seed": record.get("perturbation", {}).get("seed"),
        "uncertainty_seed": summary.get("uncertainty", {}).get("seed"),
    }
    row.update({key: overrides.get(key) for key in parameters})
    row.update(
        coverage_time_s=coverage_time,
        reached=coverage_time is not None,
        covered_fraction=summary["covered_fraction"],
        proximity_fraction=summary.get("proximity_fraction"),
        connected_fraction=summary.get("connected_fraction"),
        collisions=summary.get("collisions"),
        min_robot_distance_m=summary.get("min_robot_distance"),
        min_obstacle_distance_m=summary.get("min_obstacle_distance"),
        safety_interventions=summary.get("safety_interventions", 0),
        stale_estimate_steps=summary.get("stale_estimate_steps", 0),
        progress_changes=summary.get("progress_changes"),
        steps=summary.get("steps"),
        simulated_s=summary.get("simulated_s"),
        t_max_s=_time_and_cap(summary)[2],
        wall_s=summary.get("wall_s"),
    )
    return row


def _cell(value: Any) -> Any:
    """A value as a CSV cell: TOML's true/false, lists and tables as JSON, None empty."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return value


def _csv(columns: list[str], rows: Iterable[Mapping[str, Any]]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({c: _cell(row.get(c)) for c in columns})
    return buf.getvalue()


def _as_table(rows: list[dict[str, Any]], columns: list[str]) -> Any:
    """A pandas DataFrame of ``rows`` when pandas is installed (``copulacov[analysis]``), else the rows. In the
    DataFrame a metric that does not apply is NaN, not None, so that its column is numeric."""
    try:
        import pandas as pd
    except ImportError:
        return rows
    frame = pd.DataFrame(rows, columns=columns)
    for column in _OPTIONAL_NUMBERS:  # None where a metric does not apply: NaN in a numeric column
        frame[column] = frame[column].astype("float64")
    return frame


def read_table(out: str | os.PathLike[str]) -> Any:
    """The run table of the sweep folder ``out`` (written by :func:`copulacov.sweep` or ``copulacov sweep``):
    one row per run of ``out/runs.csv``, with the columns :data:`RUN_ID_COLUMNS`, one per swept parameter
    (named by its dotted key) and :data:`RUN_METRIC_COLUMNS`. Values are typed as the run records hold them (the
    CSV is for people and spreadsheets): a parameter's value as the sweep gave it, ``reached`` a bool, None where
    a metric does not apply (NaN in a DataFrame). A pandas DataFrame when pandas is installed, else a list of
    dicts. Raises
    :class:`SweepError` for a folder without a finished sweep's table."""
    out = Path(out)
    path = out / RUNS_FILE
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SweepError(f"{path}: no run table (not a finished sweep's folder)") from None
    except (OSError, UnicodeDecodeError) as e:
        raise SweepError(f"{path}: cannot read the run table ({e})") from None
    reader = csv.DictReader(io.StringIO(text, newline=""))
    columns = list(reader.fieldnames or [])
    if columns[: len(RUN_ID_COLUMNS)] != list(RUN_ID_COLUMNS) or columns[-len(RUN_METRIC_COLUMNS) :] != list(
        RUN_METRIC_COLUMNS
    ):
        raise SweepError(f"{path}: not a run table (expected the columns {', '.join(RUN_ID_COLUMNS)}, ...)")
    parameters = columns[len(RUN_ID_COLUMNS) : -len(RUN_METRIC_COLUMNS)]
    rows = []
    for line in reader:
        try:
            trial, run = int(line["trial"]), int(line["run"])
        except (TypeError, ValueError):
            raise SweepError(f"{path}: line {reader.line_num}: trial and run must be integers") from None
        record_path = out / "runs" / f"trial-{trial:03d}" / f"run-{run:03d}.json"
        record = read_record(record_path)
        if record is None:
            raise SweepError(f"{record_path}: missing or unreadable; run the sweep again with resume")
        rows.append(run_row(record, parameters))
    return _as_table(rows, columns)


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


def _markdown(sweep: Sweep, rows: list[dict[str, Any]], paper_cols: list[str], paper: dict[int, dict[str, str]]) -> str:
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
    by_trial: dict[int, list[dict[str, Any]]],
    paper: dict[int, dict[str, str]],
    paper_cols: list[str],
) -> bytes:
    """coverage_times.png: copulacov.plots.coverage_times of one row per run (its trial's overrides as the
    parameter columns, the paper's time when the paper table has one)."""
    from copulacov.plots import coverage_times

    time_col = next((c for c in paper_cols if "time" in c), None)
    rows = []
    for trial in trials:
        for run, summary in enumerate(by_trial[trial.id]):
            t, reached, cap = _time_and_cap(summary)
            row: dict[str, Any] = {
                "trial": trial.id,
                "label": trial.label,
                **trial.overrides,
                "run": run,
                "coverage_time_s": t if reached else None,
                "reached": reached,
                "cap_s": cap,
            }
            if time_col:
                row[f"paper_{time_col.removeprefix('paper_')}"] = paper.get(trial.id, {}).get(time_col)
            rows.append(row)
    title = f"{sweep.name}: coverage time per trial ({sweep.runs_per_trial} run(s) each)"
    fig = coverage_times(rows, title=title)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    return buf.getvalue()


def write_report(sweep: Sweep, out: str | os.PathLike[str]) -> list[Path]:
    """Writes ``table.csv`` (one row per trial, a column per swept parameter), ``runs.csv`` (one row per run, see
    :func:`read_table`), ``table.md`` and ``coverage_times.png`` from the run files in ``out`` (SPEC §6–§7). Every
    run of the sweep must be finished."""
    out = Path(out)
    by_trial: dict[int, list[dict[str, Any]]] = {t.id: [] for t in sweep.trials}
    records: dict[int, list[dict[str, Any]]] = {t.id: [] for t in sweep.trials}
    missing = 0
    for spec in sweep.runs:
        record = read_valid_record(out, spec)
        if record is None:
            missing += 1
        else:
            by_trial[spec.trial.id].append(record["summary"])
            records[spec.trial.id].append(record)
    if missing:
        raise SweepError(f"{out}: {missing} run(s) missing or invalid; run the sweep again with --resume")
    paper = read_paper_table(sweep.paper_table) if sweep.paper_table else {}
    paper_cols = _paper_columns(paper) if paper else []
    rows = [trial_row(t, by_trial[t.id]) for t in sweep.trials]
    parameters = sweep.swept_keys
    # Each trial's parameters as its runs ran them (a trial's value, unless --set replaced it for every run).
    trial_parameters = {
        row["trial"]: {key: records[row["trial"]][0].get("overrides", {}).get(key) for key in parameters}
        for row in rows
    }

    columns = ["trial", "label", *parameters] + [k for k in rows[0] if k not in ("trial", "label", "cap_s")]
    columns += ["cap_s"] + paper_cols
    table = [
        {**row, **trial_parameters[row["trial"]], **{c: paper.get(row["trial"], {}).get(c, "") for c in paper_cols}}
        for row in rows
    ]
    run_columns = [*RUN_ID_COLUMNS, *parameters, *RUN_METRIC_COLUMNS]
    run_rows = [run_row(record, parameters) for t in sweep.trials for record in records[t.id]]
    written = [out / "table.csv", out / RUNS_FILE, out / "table.md", out / "coverage_times.png"]
    write_atomic(written[0], _csv(columns, table))
    write_atomic(written[1], _csv(run_columns, run_rows))
    write_atomic(written[2], _markdown(sweep, rows, paper_cols, paper))
    write_atomic(written[3], _figure(sweep, sweep.trials, by_trial, paper, paper_cols))
    return written
