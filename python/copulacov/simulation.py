"""Running a scenario in process: the closed loop runs in C++; this module packages its record."""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from copulacov import run_record as rr
from copulacov._core import Scenario, UtilityCopula, simulate_record
from copulacov.paths import STAGING_PREFIX, figure_names
from copulacov.scenario import scenario_record
from copulacov.scenario_spec import ScenarioSpec

__all__ = ["Result", "simulate", "scenario_arrays", "copula_summary", "uncertainty_summary"]


def scenario_arrays(scenario: Scenario) -> dict[str, np.ndarray]:
    """The scenario's geometry and radii as arrays (the static part of ``run.npz``)."""
    d = scenario.domain
    robots = scenario.robots
    obstacles = scenario.obstacles
    # Cast by the schema, which holds each field's dtype.
    raw = {
        rr.GRID_ORIGIN.name: d.grid_origin,
        rr.GRID_SPACING.name: d.grid_spacing,
        rr.C_STAR.name: d.c_star,
        rr.DOMAIN_MIN.name: d.min_m,
        rr.DOMAIN_MAX.name: d.max_m,
        rr.OBSTACLES.name: np.asarray([o.position_m for o in obstacles], dtype=float).reshape(-1, 2),
        rr.OBSTACLE_AVOIDANCE_RADIUS.name: [o.avoidance_radius_m for o in obstacles],
        rr.OBSTACLE_DETECTION_RADIUS.name: [o.detection_radius_m for o in obstacles],
        rr.OBSTACLE_WEIGHT_MATRIX.name: np.asarray([o.weight_matrix for o in obstacles], dtype=float).reshape(-1, 2, 2),
        rr.AVOIDANCE_RADIUS.name: [r.avoidance_radius_m for r in robots],
        rr.DETECTION_RADIUS.name: [r.detection_radius_m for r in robots],
        rr.COMMUNICATION_RADIUS.name: [r.communication_radius_m for r in robots],
        rr.SENSING_RADIUS.name: [r.sensing_radius_m for r in robots],
        rr.ROBOT_NAMES.name: [r.name for r in robots],
    }
    return rr.conform(raw, required=())


def copula_summary(scenario: Scenario) -> list[dict[str, Any]]:
    """Each robot's objectives and copula parameters (eqs. 14–16) for ``summary.json``."""
    out = []
    for r in scenario.robots:
        c = UtilityCopula(r.indifference, r.delta, r.copula)
        out.append(
            {
                "name": r.name,
                "objectives": list(r.objectives),
                "indifference": list(r.indifference),
                "copula": r.copula,
                "delta": r.delta,
                "a": c.a,
                "b": c.b,
                "l": [float(x) for x in c.l],
            }
        )
    return out


UNCERTAINTY_KEYS = (
    "seed",
    "mocap_rate_hz",
    "position_noise_m",
    "heading_noise_rad",
    "dropout_probability",
    "estimate_timeout_s",
    "latency_frames",
    "speed_scale_noise",
    "speed_noise_mps",
    "turn_scale_noise",
    "turn_noise_radps",
    "speed_limit_mps",
    "turn_limit_radps",
    "coverage_margin",
    "sensing_credit",
)


def uncertainty_summary(scenario: Scenario) -> dict[str, Any]:
    """The scenario's [uncertainty] as it ran (docs/uncertainty.md), and whether any of it was active."""
    u = scenario.uncertainty
    out: dict[str, Any] = {key: getattr(u, key) for key in UNCERTAINTY_KEYS}
    out["frames_per_step"] = u.frames_per_step(scenario.dt_s)
    out["active"] = u.active(scenario.dt_s)
    return out


def _json_ready(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, np.generic):
        return _json_ready(value.item())
    return value


class Result:
    """One run: the recorded arrays (the fields of copulacov.run_record, docs/run_format.md), a summary and
    ``save``. Both record the resolved scenario that ran: the array ``scenario_toml``, and the summary's
    ``scenario_toml`` and ``scenario_sha256`` (:func:`copulacov.scenario.scenario_record`).

    Every array is also an attribute: ``result.t``, ``result.poses``, ``result.goal``, ``result.values``,
    ``result.covered_fraction``, ``result.maps``, … ``kind`` is the kind of run (``run_record.RUN`` in process,
    ``run_record.REPLAY`` rebuilt from a log), which says what fields the record holds: ``arrays`` are checked
    against the schema here and again when saved (RunRecordError names a field that does not match).
    """

    def __init__(self, scenario: Scenario, arrays: dict[str, np.ndarray], summary: dict[str, Any], kind: str = rr.RUN):
        self.scenario = scenario
        self.kind = kind
        # Every result records the resolved scenario it ran, and its fingerprint, whoever made it.
        record = scenario_record(scenario)
        self.arrays = rr.conform({**arrays, rr.SCENARIO_TOML.name: np.asarray(record["scenario_toml"])}, kind)
        self.summary = {**summary, **record}

    def __getattr__(self, name: str) -> np.ndarray:
        arrays: dict[str, np.ndarray] = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(f"Result has no attribute or array {name!r}")

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"Result({s.get('scenario')!r}, coverage_time_s={s.get('coverage_time_s')}, "
            f"covered_fraction={s.get('covered_fraction'):.4f}, steps={s.get('steps')})"
        )

    def to_dataframe(self) -> Any:
        """The run's per-step record as a tidy pandas DataFrame: columns ``time_s``, ``robot`` (-1 for a
        team-wide quantity), ``quantity`` (``x_m``, ``y_m``, ``heading_rad``, ``control_v``, ``goal``,
        ``value[coverage]``, ``covered_fraction``, …: :mod:`copulacov.run_tables` lists them) and ``value``.
        Needs pandas (``pip install copulacov[analysis]``)."""
        from copulacov.run_tables import to_dataframe

        return to_dataframe(self.arrays)

    def to_xarray(self) -> Any:
        """The run's per-step record as an ``xarray.Dataset``: one variable per quantity of
        :meth:`to_dataframe`, over the dimensions ``time`` and ``robot`` (team-wide ones over ``time`` only).
        Needs xarray (``pip install copulacov[analysis]``)."""
        from copulacov.run_tables import to_xarray

        return to_xarray(self.arrays, {"scenario": str(self.summary.get("scenario", "")), "kind": self.kind})

    def save(
        self,
        directory: str | os.PathLike[str],
        plots: bool = False,
        title: str | None = None,
        formats: Sequence[str] = ("png",),
    ) -> list[Path]:
        """Writes ``summary.json``, ``run.npz`` (and the figures when ``plots``, in each of ``formats``: ``"png"``,
        ``"pdf"``, ``"svg"``) into ``directory``.

        Files are written into a temporary folder first and moved into place only once all are complete, so
        an interrupted save never leaves a half-written output.
        """
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=out))
        try:
            (staging / "summary.json").write_text(json.dumps(_json_ready(self.summary), indent=2) + "\n")
            rr.write(staging / "run.npz", self.arrays, self.kind)
            if plots:
                from copulacov.plots import plot_run

                plot_run(self.arrays, staging, formats=formats, title=title or self.summary.get("scenario"))
            written = []
            for f in sorted(staging.iterdir()):
                os.replace(f, out / f.name)
                written.append(out / f.name)
            # A previous run's figures that this save did not write would sit beside results they do not show.
            for name in figure_names():
                if out / name not in written:
                    (out / name).unlink(missing_ok=True)
            return written
        finally:
            shutil.rmtree(staging, ignore_errors=True)


def simulate(scenario: Scenario | ScenarioSpec, t_max: float | None = None) -> Result:
    """Runs ``scenario`` (a compiled :class:`copulacov.Scenario`, or a :class:`copulacov.ScenarioSpec`, which is
    built first) in process until full coverage (if it stops there) or ``t_max`` seconds (default: the
    scenario's ``simulation.t_max_s``). The closed loop runs entirely in C++."""
    if isinstance(scenario, ScenarioSpec):
        scenario = scenario.build()
    horizon = scenario.t_max_s if t_max is None else float(t_max)
    if not (horizon > 0 and math.isfinite(horizon)):
        from copulacov._core import ScenarioError

        raise ScenarioError(f"t_max = {t_max}: must be a positive number of seconds")
    start = time.perf_counter()
    arrays, metrics = simulate_record(scenario, horizon)
    wall = time.perf_counter() - start
    arrays.update(scenario_arrays(scenario))
    cov = metrics["coverage_time_s"]
    arrays[rr.COVERAGE_TIME_S.name] = np.asarray(np.nan if cov is None else cov)
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "source": scenario.source,
        **metrics,
        "wall_s": wall,
        "realtime_factor": metrics["simulated_s"] / wall if wall > 0 else None,
        "options": {
            "dt_s": scenario.dt_s,
            "t_max_s": horizon,
            "map_sharing": scenario.map_sharing,
            "heading_error": scenario.heading_error,
            "progress": scenario.progress,
            "coverage_scaling": scenario.coverage_scaling,
            "nearest_uncovered": scenario.nearest_uncovered,
            "safety": scenario.safety,
            "safety_margin_m": scenario.safety_margin_m,
        },
        "uncertainty": uncertainty_summary(scenario),
        "robots": copula_summary(scenario),
    }
    return Result(scenario, arrays, summary, rr.RUN)
