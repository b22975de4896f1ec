"""Seeded random placement of robots and obstacles in a :class:`~copulacov.ScenarioSpec`'s domain.

Both functions append their new entries to the spec and return them. Positions are drawn uniformly inside
the domain (``numpy.random.Generator`` from ``seed``: the same spec and seed give the same entries) and kept
only when they clear everything already placed, the spec's own robots and obstacles included:

- robot to robot: beyond the larger avoidance radius plus ``clearance_m`` (Euclidean; a radius under a
  weight matrix P counts as the region's largest extent, r / sqrt(smallest eigenvalue of P));
- robot to obstacle: beyond the obstacle's avoidance radius plus ``clearance_m`` in its P-weighted norm
  (the loader's check, eq. 18);
- obstacle to obstacle: the two avoidance regions (as their largest extents) apart by ``clearance_m``;
- robots stay their avoidance radius inside the domain's edges.

``clearance_m`` defaults to the safety layer's margin (``safety.margin_m``, or the loader's default). The radii
and weight matrices are what each entry resolves to (its own keys, else ``[robot_defaults]`` /
``[obstacle_defaults]``, else the loader's defaults: :meth:`~copulacov.ScenarioSpec.entry_value`). A position
that cannot be found in ``max_tries`` draws raises ``ScenarioError`` and leaves the spec as it was.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np

from copulacov._core import ScenarioError
from copulacov.scenario_spec import Obstacle, Robot, ScenarioSpec, schema_default

__all__ = ["random_obstacles", "random_robots"]

DEFAULT_MAX_TRIES = 10_000


def _domain(spec: ScenarioSpec, caller: str) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = spec.domain.min_m, spec.domain.max_m
    if lo is None or hi is None:
        raise ScenarioError(f"{spec.source}: {caller}: domain.min_m and domain.max_m must be set to place entries")
    return np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)


def _clearance(spec: ScenarioSpec, clearance_m: float | None, caller: str) -> float:
    if clearance_m is None:
        margin = spec.safety.margin_m
        clearance_m = float(schema_default("safety.margin_m") if margin is None else margin)
    if not (math.isfinite(clearance_m) and clearance_m >= 0):
        raise ScenarioError(f"{spec.source}: {caller}: clearance_m = {clearance_m}: must be a finite number >= 0")
    return float(clearance_m)


def _resolved(spec: ScenarioSpec, entry: Robot | Obstacle, key: str, caller: str, index: str, new: bool = False) -> Any:
    value = spec.entry_value(entry, key)
    if value is None:
        table = "robot_defaults" if isinstance(entry, Robot) else "obstacle_defaults"
        how = f"{caller}(..., {key}=...) or {table}.{key}" if new else f"{index}.{key} or {table}.{key}"
        raise ScenarioError(
            f"{spec.source}: {caller}: {index}.{key} is set neither by the entry nor in [{table}]; set {how}"
        )
    return value


def _weight(spec: ScenarioSpec, entry: Robot | Obstacle) -> np.ndarray:
    p = spec.entry_value(entry, "weight_matrix")
    return np.eye(2) if p is None else np.asarray(p, dtype=float)


def _extent(radius_m: float, weight: np.ndarray) -> float:
    """The largest Euclidean distance from the centre to the boundary of {d : sqrt(dᵀPd) <= radius_m}."""
    smallest = float(np.linalg.eigvalsh((weight + weight.T) / 2).min())
    return radius_m / math.sqrt(smallest) if smallest > 0 else math.inf


class _Placed:
    """What is already in the domain: robots (position, extent) and obstacles (position, radius, P, extent)."""

    def __init__(self, spec: ScenarioSpec, caller: str):
        self.robots: list[tuple[np.ndarray, float]] = []
        self.obstacles: list[tuple[np.ndarray, float, np.ndarray, float]] = []
        for i, robot in enumerate(spec.robots):
            position = _resolved(spec, robot, "position_m", caller, f"robots[{i}]")
            radius = float(_resolved(spec, robot, "avoidance_radius_m", caller, f"robots[{i}]"))
            self.robots.append((np.asarray(position, dtype=float), _extent(radius, _weight(spec, robot))))
        for k, obstacle in enumerate(spec.obstacles):
            position = _resolved(spec, obstacle, "position_m", caller, f"obstacles[{k}]")
            radius = float(_resolved(spec, obstacle, "avoidance_radius_m", caller, f"obstacles[{k}]"))
            weight = _weight(spec, obstacle)
            self.obstacles.append((np.asarray(position, dtype=float), radius, weight, _extent(radius, weight)))

    def robot_fits(self, x: np.ndarray, extent: float, clearance_m: float) -> bool:
        for other, other_extent in self.robots:
            if np.linalg.norm(x - other) <= max(extent, other_extent) + clearance_m:
                return False
        for position, radius, weight, _ in self.obstacles:
            d = x - position
            if math.sqrt(float(d @ weight @ d)) <= radius + clearance_m:
                return False
        return True

    def obstacle_fits(self, x: np.ndarray, radius: float, weight: np.ndarray, clearance_m: float) -> bool:
        extent = _extent(radius, weight)
        for position, _, _, other_extent in self.obstacles:
            if np.linalg.norm(x - position) <= extent + other_extent + clearance_m:
                return False
        for robot, _ in self.robots:
            d = robot - x
            if math.sqrt(float(d @ weight @ d)) <= radius + clearance_m:
                return False
        return True


def _check_count(spec: ScenarioSpec, n: int, caller: str) -> None:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ScenarioError(f"{spec.source}: {caller}: n = {n!r}: must be a whole number >= 0")


def random_robots(
    spec: ScenarioSpec,
    n: int,
    seed: int,
    clearance_m: float | None = None,
    heading: str | float = "random",
    max_tries: int = DEFAULT_MAX_TRIES,
    **robot_keys: Any,
) -> list[Robot]:
    """Appends ``n`` robots at seeded random positions in the domain to ``spec.robots`` and returns them.

    ``heading`` is ``"random"`` (uniform in [0, 2π)) or one heading in radians for all. ``robot_keys`` are set
    on every new robot (e.g. ``avoidance_radius_m=0.1``); keys left out take ``[robot_defaults]``. Each robot
    clears the robots and obstacles already placed as the module describes; ``ScenarioError`` when one cannot
    be placed in ``max_tries`` draws (the spec is then unchanged).
    """
    caller = "random_robots"
    _check_count(spec, n, caller)
    if not (heading == "random" or (isinstance(heading, (int, float, np.floating)) and math.isfinite(heading))):
        raise ScenarioError(f"{spec.source}: {caller}: heading = {heading!r}: must be 'random' or radians")
    lo, hi = _domain(spec, caller)
    clearance = _clearance(spec, clearance_m, caller)
    placed = _Placed(spec, caller)
    rng = np.random.default_rng(seed)
    new: list[Robot] = []
    for i in range(n):
        robot = Robot(**robot_keys)
        index = f"robots[{len(spec.robots) + i}]"
        spec.robots.append(robot)  # so that [robot_defaults] and the entry's keys resolve as for the others
        try:
            radius = float(_resolved(spec, robot, "avoidance_radius_m", caller, index, new=True))
        finally:
            spec.robots.pop()
        extent = _extent(radius, _weight(spec, robot))
        position = _draw(
            rng, lo + extent, hi - extent, max_tries, partial(placed.robot_fits, extent=extent, clearance_m=clearance)
        )
        if position is None:
            raise ScenarioError(
                f"{spec.source}: {caller}: robot {i + 1} of {n} finds no free position after {max_tries} draws "
                f"(clear by {clearance:g} m of the avoidance radii, in [{lo[0]:g}, {hi[0]:g}] x [{lo[1]:g}, "
                f"{hi[1]:g}]): place fewer robots, or lower clearance_m"
            )
        robot.position_m = position
        robot.heading_rad = float(rng.uniform(0.0, 2 * math.pi)) if heading == "random" else float(heading)
        placed.robots.append((np.asarray(position), extent))
        new.append(robot)
    spec.robots.extend(new)
    return new


def random_obstacles(
    spec: ScenarioSpec,
    n: int,
    seed: int,
    clearance_m: float | None = None,
    max_tries: int = DEFAULT_MAX_TRIES,
    **obstacle_keys: Any,
) -> list[Obstacle]:
    """Appends ``n`` obstacles at seeded random positions in the domain to ``spec.obstacles`` and returns
    them. ``obstacle_keys`` are set on every new obstacle (e.g. ``avoidance_radius_m=0.1``); keys left out take
    ``[obstacle_defaults]``. Each obstacle keeps clear of the obstacles and robots already placed as the module
    describes; ``ScenarioError`` when one cannot be placed in ``max_tries`` draws (the spec is then unchanged).
    """
    caller = "random_obstacles"
    _check_count(spec, n, caller)
    lo, hi = _domain(spec, caller)
    clearance = _clearance(spec, clearance_m, caller)
    placed = _Placed(spec, caller)
    rng = np.random.default_rng(seed)
    new: list[Obstacle] = []
    for i in range(n):
        obstacle = Obstacle(**obstacle_keys)
        spec.obstacles.append(obstacle)
        try:
            radius = float(
                _resolved(
                    spec, obstacle, "avoidance_radius_m", caller, f"obstacles[{len(spec.obstacles) - 1}]", new=True
                )
            )
            weight = _weight(spec, obstacle)
        finally:
            spec.obstacles.pop()
        position = _draw(
            rng, lo, hi, max_tries, partial(placed.obstacle_fits, radius=radius, weight=weight, clearance_m=clearance)
        )
        if position is None:
            raise ScenarioError(
                f"{spec.source}: {caller}: obstacle {i + 1} of {n} finds no free position after {max_tries} "
                f"draws (clear by {clearance:g} m of the robots and other obstacles, in [{lo[0]:g}, {hi[0]:g}] x "
                f"[{lo[1]:g}, {hi[1]:g}]): place fewer obstacles, or lower clearance_m"
            )
        obstacle.position_m = position
        placed.obstacles.append((np.asarray(position), radius, weight, _extent(radius, weight)))
        new.append(obstacle)
    spec.obstacles.extend(new)
    return new


def _draw(
    rng: np.random.Generator, lo: np.ndarray, hi: np.ndarray, max_tries: int, fits: Callable[[np.ndarray], bool]
) -> Sequence[float] | None:
    """A uniform draw in the box [lo, hi] that ``fits``, or None after ``max_tries`` draws (or an empty box)."""
    if np.any(hi < lo):
        return None
    for _ in range(max_tries):
        x = rng.uniform(lo, hi)
        if fits(x):
            return [float(v) for v in x]
    return None
