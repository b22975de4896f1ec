"""The report of a finished sweep: one row per trial (``table.csv``, ``table.md``) with the paper's values beside
ours, and the coverage-time distribution per trial (``coverage_times.png``) (SPEC §6–§7)."""

from __future__ import annotations

import csv
import io
import os
import statistics
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from copulacov.sweep.run_files import read_valid_record, write_atomic
from copulacov.sweep.sweep_file import Sweep, SweepError, Trial, read_paper_table

__all__ = ["trial_row", "write_report"]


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
    """Writes ``table.csv``, ``table.md`` and ``coverage_times.png`` from the run files in ``out``
    (SPEC §6–§7). Every run of the sweep must be finished."""
    out = Path(out)
    by_trial: dict[int, list[dict[str, Any]]] = {t.id: [] for t in sweep.trials}
    missing = 0
    for spec in sweep.runs:
        record = read_valid_record(out, spec)
        if record is None:
            missing += 1
        else:
            by_trial[spec.trial.id].append(record["summary"])
    if missing:
        raise SweepError(f"{out}: {missing} run(s) missing or invalid; run the sweep again with --resume")
    paper = read_paper_table(sweep.paper_table) if sweep.paper_table else {}
    paper_cols = _paper_columns(paper) if paper else []
    rows = [trial_row(t, by_trial[t.id]) for t in sweep.trials]

    buf = io.StringIO()
    columns = [k for k in rows[0] if k != "cap_s"] + ["cap_s"] + paper_cols
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({**row, **{c: paper.get(row["trial"], {}).get(c, "") for c in paper_cols}})
    written = [out / "table.csv", out / "table.md", out / "coverage_times.png"]
    write_atomic(written[0], buf.getvalue())
    write_atomic(written[1], _markdown(sweep, rows, paper_cols, paper))
    write_atomic(written[2], _figure(sweep, sweep.trials, by_trial, paper, paper_cols))
    return written
