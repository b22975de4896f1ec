"""The progress extension (controller.progress = "reach", docs/progress.md) on random scenarios.

Several robots and several ellipsoidal obstacles (weight matrices P), drawn from fixed seeds. Whether every grid
point can be covered is decided here, independently of the controller: a flood fill of free space on the grid
(grid points whose P-distance to every obstacle is at least r + 0.1 m, 4-neighbour steps, from the robots' start
points), and a point counts as reachable when it lies within 0.3 m of that free space, so that a robot standing
there senses it at (27) ≥ M(1 − 0.3²/R̃²)². Where every point is reachable, the run must cover the domain within its
time limit; where some are not, it must end at the time limit (no hang), with every reachable point covered and
the unreachable ones reported.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

import copulacov

T_MAX_S = 600.0
FREE_CLEARANCE_M = 0.1
REACH_M = 0.3


def _scenario_text(obstacles, starts, progress="reach"):
    lines = [
        'name = "progress_random"',
        "[simulation]",
        "dt_s = 0.1",
        f"t_max_s = {T_MAX_S}",
        "stop_at_full_coverage = true",
        "record_robot_maps = false",
        "[controller]",
        f'progress = "{progress}"',
        "[domain]",
        "min_m = [0.0, 0.0]",
        "max_m = [6.0, 6.0]",
        "grid_points = [61, 61]",
        "[robot_defaults]",
        'objectives = ["avoidance", "proximity", "coverage", "global_coverage"]',
        "indifference = [0.3, 0.65, 0.01, 0.01]",
        "avoidance_radius_m = 0.1",
        "detection_radius_m = 0.6",
        "communication_radius_m = 8.0",
    ]
    for position, r, R, P in obstacles:
        position, r, R, P = [float(v) for v in position], float(r), float(R), np.asarray(P, dtype=float).tolist()
        lines += [
            "[[obstacles]]",
            f"position_m = [{position[0]!r}, {position[1]!r}]",
            f"avoidance_radius_m = {r!r}",
            f"detection_radius_m = {R!r}",
            f"weight_matrix = [[{P[0][0]!r}, {P[0][1]!r}], [{P[1][0]!r}, {P[1][1]!r}]]",
        ]
    for (x, y), heading in starts:
        lines += ["[[robots]]", f"position_m = [{float(x)!r}, {float(y)!r}]", f"heading_rad = {float(heading)!r}"]
    return "\n".join(lines) + "\n"


def _random_obstacles(rng, count):
    obstacles = []
    for _ in range(count):
        angle = rng.uniform(0.0, np.pi)
        rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        P = rot @ np.diag(rng.uniform(0.4, 2.5, size=2)) @ rot.T
        P = 0.5 * (P + P.T)
        r = rng.uniform(0.15, 0.45)
        obstacles.append((rng.uniform(1.2, 4.8, size=2), r, r + 0.3, P))
    return obstacles


def _p_distance(points, obstacle):
    position, _, _, P = obstacle
    d = points - position
    return np.sqrt(np.einsum("...i,ij,...j->...", d, P, d))


def _reachability(obstacles, starts, n=61, h=0.1):
    """(reachable, grid points): flood fill of free space from the start points, then every point within REACH_M."""
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    points = np.stack([ii * h, jj * h], axis=-1)
    free = np.ones((n, n), dtype=bool)
    for o in obstacles:
        free &= _p_distance(points, o) >= o[1] + FREE_CLEARANCE_M
    seen = np.zeros((n, n), dtype=bool)
    queue = deque()
    for (x, y), _ in starts:
        i, j = int(round(x / h)), int(round(y / h))
        assert free[i, j], "a start point must be in free space"
        seen[i, j] = True
        queue.append((i, j))
    while queue:
        i, j = queue.popleft()
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            a, b = i + di, j + dj
            if 0 <= a < n and 0 <= b < n and free[a, b] and not seen[a, b]:
                seen[a, b] = True
                queue.append((a, b))
    component = points[seen]
    reachable = np.zeros((n, n), dtype=bool)
    flat = points.reshape(-1, 2)
    best = np.full(flat.shape[0], np.inf)
    for chunk in np.array_split(component, max(1, len(component) // 512)):
        best = np.minimum(best, np.min(np.linalg.norm(flat[:, None, :] - chunk[None, :, :], axis=2), axis=1))
    reachable = (best <= REACH_M + 1e-12).reshape(n, n)
    return reachable, points


def _starts(rng, obstacles, count):
    starts = []
    while len(starts) < count:
        p = rng.uniform(0.3, 5.7, size=2)
        if any(_p_distance(p, o) < o[2] + 0.2 for o in obstacles):
            continue
        if any(np.linalg.norm(p - q) < 0.8 for q, _ in starts):
            continue
        starts.append((p, rng.uniform(0.0, 2 * np.pi)))
    return starts


def _run(tmp_path, obstacles, starts, progress="reach"):
    path = tmp_path / f"random_{progress}.toml"
    path.write_text(_scenario_text(obstacles, starts, progress))
    return copulacov.simulate(copulacov.load_scenario(path))


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5, 6])
def test_random_scenarios_are_covered_wherever_every_point_is_reachable(tmp_path, seed):
    rng = np.random.default_rng(seed)
    obstacles = _random_obstacles(rng, int(rng.integers(3, 6)))
    starts = _starts(rng, obstacles, int(rng.integers(2, 5)))
    reachable, _ = _reachability(obstacles, starts)
    result = _run(tmp_path, obstacles, starts)
    union = result.union_map
    covered = union >= 1.0
    left = np.argwhere(~covered & reachable)
    assert not left.size, (
        f"seed {seed}: {len(left)} reachable grid points not covered by {T_MAX_S} s, e.g. {left[:5].tolist()}; "
        f"covered {100 * result.summary['covered_fraction']:.2f} %"
    )
    assert result.summary["collisions"] == 0
    if reachable.all():
        assert result.summary["coverage_time_s"] is not None
        assert result.summary["coverage_time_s"] <= T_MAX_S
    else:
        # Reported, not hidden: the run ends at its time limit with only unreachable points left.
        unreachable = int((~reachable).sum())
        print(f"seed {seed}: {unreachable} grid points unreachable; {int((~covered).sum())} left uncovered")


def test_an_obstacle_enclosing_points_ends_at_the_time_limit_with_them_reported(tmp_path):
    # A disk of radius 2 m (P = I) in the middle of the domain: its points farther than R̃ = 1 m from free space can
    # never be sensed. The run must stop at t_max (no hang) with every reachable point covered.
    obstacles = [(np.array([3.0, 3.0]), 2.0, 2.3, np.eye(2))]
    starts = [((0.4, 0.4), 0.0), ((5.6, 0.4), 1.0), ((0.4, 5.6), 2.0)]
    reachable, points = _reachability(obstacles, starts)
    assert not reachable.all()
    result = _run(tmp_path, obstacles, starts)
    covered = result.union_map >= 1.0
    assert result.summary["coverage_time_s"] is None
    assert result.summary["simulated_s"] == pytest.approx(T_MAX_S)
    assert not np.argwhere(~covered & reachable).size
    never = np.linalg.norm(points - 3.0, axis=-1) < 2.0 - 1.0 - 0.05  # deeper than R̃ inside the disk
    assert (~covered[never]).all()
    print(f"{int((~reachable).sum())} grid points unreachable, {int((~covered).sum())} left uncovered")
