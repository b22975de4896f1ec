"""Scenario paths and TOML texts shared by the tests, and the project's tools loaded as modules."""

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"


def load_gen_docs() -> ModuleType:
    """tools/gen_docs.py as a module (it is a script, not part of the package)."""
    spec = importlib.util.spec_from_file_location("gen_docs_under_test", ROOT / "tools" / "gen_docs.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


SMALL_SCENARIO = """
name = "small"
[simulation]
dt_s = 0.1
t_max_s = 20.0
[domain]
min_m = [0.0, 0.0]
max_m = [4.0, 4.0]
grid_points = [41, 41]
[robot_defaults]
indifference = [0.3, 0.65, 0.01, 0.01]
avoidance_radius_m = 0.1
detection_radius_m = 0.6
communication_radius_m = 3.0
[[robots]]
position_m = [1.0, 1.0]
heading_rad = 0.5
[[robots]]
position_m = [3.0, 1.0]
heading_rad = 2.0
[[robots]]
position_m = [2.0, 3.0]
heading_rad = 4.0
[[obstacles]]
position_m = [2.0, 2.0]
avoidance_radius_m = 0.1
detection_radius_m = 0.5
"""

# Two robots that only care about coverage, head on: with the raw dynamics they drive through each other.
HEAD_ON_COVERAGE = """
[simulation]
stop_at_full_coverage = false
[domain]
min_m = [0.0, 0.0]
max_m = [4.0, 4.0]
grid_points = [41, 41]
[robot_defaults]
objectives = ["coverage"]
indifference = [0.0]
avoidance_radius_m = 0.2
detection_radius_m = 0.3
communication_radius_m = 5.0
[[robots]]
position_m = [1.0, 2.0]
heading_rad = 0.0
[[robots]]
position_m = [3.0, 2.0]
heading_rad = 3.141592653589793
"""
