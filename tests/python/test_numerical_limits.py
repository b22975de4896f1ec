"""Paper §5.3: when w = exp(-v) underflows, an objective goes silently inactive. The summary counts it per
objective (robot-samples), the command line warns, and nothing becomes NaN."""

import json

import numpy as np

import copulacov
from scenario_texts import SCENARIOS

PAPER = SCENARIOS / "paper_simulation.toml"
NAMES = ["avoidance", "proximity", "coverage", "global_coverage"]


def underflows(values):
    """The definition on the recorded values (S, N, 4): exp(-v) below the smallest normal double."""
    with np.errstate(over="ignore"):
        return {name: int(np.sum(np.exp(-values[..., k]) < np.finfo(float).tiny)) for k, name in enumerate(NAMES)}


def test_summary_counts_inactive_objectives_without_nan():
    far = copulacov.load_scenario(PAPER, {"robots[2].position_m": [1.0, 1.0]})  # ≈ 11 m from the others, R̂ = 8
    result = copulacov.simulate(far, t_max=2.0)
    counts = result.summary["inactive_objective_steps"]
    assert counts == underflows(result.values)
    assert counts["proximity"] >= 3 * 10
    for name in ("goal", "values", "controls", "poses"):
        assert not np.isnan(result.arrays[name]).any(), name
    json.dumps(result.summary)  # serialisable as written to summary.json

    healthy = copulacov.simulate(copulacov.load_scenario(PAPER), t_max=2.0)
    assert healthy.summary["inactive_objective_steps"] == dict.fromkeys(NAMES, 0)


def test_cli_warns_about_inactive_objectives(run_cli, tmp_path):
    out = tmp_path / "out"
    proc = run_cli("run", PAPER, "--set", "robots[2].position_m=[1.0, 1.0]", "--t-max", "1", "--no-plots", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "warning" in proc.stdout and "proximity" in proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["inactive_objective_steps"]["proximity"] > 0
