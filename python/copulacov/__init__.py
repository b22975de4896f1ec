"""copulacov: multi-objective multi-robot coverage control with multiattribute utility copulas.

Reference implementation of Valicka, Rekoske, Stipanović and Abbas (2014). The mathematics lives in the C++
core (``copulacov._core``); this package adds scenarios, runs, plots and the command line.
"""

import importlib
from types import ModuleType

from copulacov import placement
from copulacov._core import (
    CoverageGrid,
    ScenarioError,
    UtilityCopula,
    avoidance_gradient,
    avoidance_value,
    global_coverage_gradient,
    global_coverage_value,
    proximity_gradient,
    proximity_value,
    sensing,
)
from copulacov.scenario import Scenario, load_scenario
from copulacov.scenario_spec import Obstacle, Robot, ScenarioSpec
from copulacov.simulation import Result, simulate
from copulacov.sweeps import sweep

__version__ = "0.1.0"

__all__ = [
    "CoverageGrid",
    "Obstacle",
    "Result",
    "Robot",
    "Scenario",
    "ScenarioError",
    "ScenarioSpec",
    "UtilityCopula",
    "avoidance_gradient",
    "avoidance_value",
    "global_coverage_gradient",
    "global_coverage_value",
    "load_scenario",
    "placement",
    "proximity_gradient",
    "proximity_value",
    "sensing",
    "simulate",
    "sweep",
]


def __getattr__(name: str) -> ModuleType:
    """``copulacov.plots`` is imported on first use, so that only the programs that draw import matplotlib."""
    if name == "plots":
        return importlib.import_module("copulacov.plots")
    raise AttributeError(f"module 'copulacov' has no attribute {name!r}")
