"""A run's per-step record as tables: the tidy long format of :meth:`copulacov.Result.to_dataframe` (one row per
time, robot and quantity) and the :class:`xarray.Dataset` of :meth:`copulacov.Result.to_xarray` (one variable per
quantity over ``time`` and ``robot``).

The quantities are derived from the run-record schema (:mod:`copulacov.run_record`, docs/run_format.md): every
field sampled at each step (its shape starts with ``S``) gives one quantity per component. A team-wide field
(shape ``(S,)``, e.g. ``covered_fraction``) has robot -1 in the DataFrame and no robot dimension in the Dataset;
a per-robot field (``(S, N)``, e.g. ``goal``) keeps its name; a field with components is split:

- ``poses`` into ``x_m``, ``y_m``, ``heading_rad`` (``measured_poses`` likewise, with the prefix ``measured_``);
- ``controls`` into ``control_v`` (m/s) and ``control_w`` (rad/s);
- ``values`` into ``value[avoidance]``, ``value[proximity]``, ``value[coverage]``, ``value[global_coverage]``;
- ``nearest_uncovered`` into ``nearest_uncovered_x_m``, ``nearest_uncovered_y_m``;
- ``obstacle_distances`` into ``obstacle_distance[k]`` per obstacle k;
- ``robot_distances`` (per pair) into ``robot_distance[j]``: robot i's distance to robot j, for both robots of
  each pair.

Booleans (``connected``, ``safety_intervened``, …) are 1.0 or 0.0; NaN stays NaN (an objective a robot does not
use, a replayed robot that did not report).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from copulacov import run_record as rr

__all__ = ["COMPONENTS", "TEAM", "quantities", "to_dataframe", "to_xarray"]

#: The robot of a team-wide quantity in the DataFrame.
TEAM = -1

#: The quantities a per-robot field with fixed components is split into, in the order of its last axis.
COMPONENTS: dict[str, tuple[str, ...]] = {
    rr.POSES.name: ("x_m", "y_m", "heading_rad"),
    rr.MEASURED_POSES.name: ("measured_x_m", "measured_y_m", "measured_heading_rad"),
    rr.CONTROLS.name: ("control_v", "control_w"),
    rr.VALUES.name: ("value[avoidance]", "value[proximity]", "value[coverage]", "value[global_coverage]"),
    rr.NEAREST_UNCOVERED.name: ("nearest_uncovered_x_m", "nearest_uncovered_y_m"),
}


def _units(field: rr.Field, count: int) -> list[str]:
    """The unit of each of a field's ``count`` components (the schema lists them as ``"m, m, rad"``)."""
    units = [u.strip() for u in field.unit.split(",")]
    return units if len(units) == count else [field.unit] * count


def quantities(arrays: Mapping[str, np.ndarray]) -> Iterator[tuple[str, int, np.ndarray, str]]:
    """Every per-step series of a run record: ``(quantity, robot, values over the samples, unit)``, robot
    :data:`TEAM` for a team-wide quantity, in the schema's order of fields (the module's docstring lists the
    names)."""
    for field in rr.FIELDS:
        if field.name == rr.T.name or field.name not in arrays or not field.shape or field.shape[0] != "S":
            continue
        data = np.asarray(arrays[field.name])
        values = data.astype(np.float64) if data.dtype == bool else data
        if field.shape == ("S",):
            yield field.name, TEAM, values, field.unit
        elif field.shape == ("S", "N"):
            for i in range(values.shape[1]):
                yield field.name, i, values[:, i], field.unit
        elif field.shape == ("S", "P"):
            pairs = np.asarray(arrays[rr.ROBOT_PAIRS.name]).reshape(-1, 2)
            by_robot: dict[int, list[tuple[int, int]]] = {}
            for p, (i, j) in enumerate(pairs.tolist()):
                by_robot.setdefault(i, []).append((j, p))
                by_robot.setdefault(j, []).append((i, p))
            for i in sorted(by_robot):
                for j, p in sorted(by_robot[i]):
                    yield f"robot_distance[{j}]", i, values[:, p], field.unit
        elif len(field.shape) == 3 and field.shape[1] == "N":
            count = values.shape[2]
            if field.name in COMPONENTS:
                names = list(COMPONENTS[field.name])
            else:  # a field per other entity (obstacles): its name, singular, with the entity's index
                names = [f"{field.name.removesuffix('s')}[{k}]" for k in range(count)]
            units = _units(field, count)
            for c, (name, unit) in enumerate(zip(names, units)):
                for i in range(values.shape[1]):
                    yield name, i, values[:, i, c], unit


def _pandas() -> Any:
    try:
        import pandas as pd
    except ImportError:
        raise ImportError(
            "Result.to_dataframe needs pandas: pip install copulacov[analysis] (or pip install pandas)"
        ) from None
    return pd


def to_dataframe(arrays: Mapping[str, np.ndarray]) -> Any:
    """The record's per-step series as a tidy pandas DataFrame with columns ``time_s`` (float), ``robot`` (int,
    :data:`TEAM` for a team-wide quantity), ``quantity`` (str) and ``value`` (float): one row per sample of each
    series of :func:`quantities`. Raises ImportError (naming the ``analysis`` extra) without pandas."""
    pd = _pandas()
    t = np.asarray(arrays[rr.T.name], dtype=np.float64)
    series = list(quantities(arrays))
    n = len(t)
    return pd.DataFrame(
        {
            "time_s": np.tile(t, len(series)),
            "robot": np.repeat(np.asarray([robot for _, robot, _, _ in series], dtype=np.int64), n),
            "quantity": np.repeat(np.asarray([name for name, _, _, _ in series], dtype=object), n),
            "value": np.concatenate([v.astype(np.float64) for _, _, v, _ in series]) if series else np.zeros(0),
        }
    )


def to_xarray(arrays: Mapping[str, np.ndarray], attrs: Mapping[str, Any] | None = None) -> Any:
    """The record's per-step series as an :class:`xarray.Dataset`: one variable per quantity of
    :func:`quantities`, over ``("time",)`` for a team-wide quantity and ``("time", "robot")`` for a per-robot
    one (NaN where a robot has none, e.g. ``robot_distance[i]`` of robot i itself), with its unit in
    ``attrs["units"]``. Coordinates: ``time`` (s), ``robot`` (0 … N−1) and ``robot_name``. ``attrs`` become
    the Dataset's. Raises ImportError (naming the ``analysis`` extra) without xarray."""
    try:
        import xarray as xr
    except ImportError:
        raise ImportError(
            "Result.to_xarray needs xarray: pip install copulacov[analysis] (or pip install xarray)"
        ) from None
    t = np.asarray(arrays[rr.T.name], dtype=np.float64)
    names = arrays.get(rr.ROBOT_NAMES.name)
    robots = int(np.asarray(arrays[rr.POSES.name]).shape[1])
    team: dict[str, tuple[np.ndarray, str]] = {}
    per_robot: dict[str, tuple[np.ndarray, str]] = {}
    for name, robot, values, unit in quantities(arrays):
        if robot == TEAM:
            team[name] = (values.astype(np.float64), unit)
        else:
            if name not in per_robot:
                per_robot[name] = (np.full((len(t), robots), np.nan), unit)
            per_robot[name][0][:, robot] = values
    variables: dict[str, Any] = {}
    for name, (values, unit) in per_robot.items():
        variables[name] = xr.Variable(("time", "robot"), values, attrs={"units": unit})
    for name, (values, unit) in team.items():
        variables[name] = xr.Variable(("time",), values, attrs={"units": unit})
    coords: dict[str, Any] = {
        "time": xr.Variable(("time",), t, attrs={"units": "s"}),
        "robot": np.arange(robots),
    }
    if names is not None:
        coords["robot_name"] = ("robot", np.asarray(names, dtype=str))
    return xr.Dataset(variables, coords=coords, attrs=dict(attrs or {}))
