"""The run record's schema (copulacov.run_record): what runs and replays record is what it says, a file that is
not a record is refused naming the file and the field, and docs/run_format.md is the one it generates."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

import copulacov
from copulacov import run_record as rr
from copulacov._core import simulate_record
from copulacov.replay import replay
from copulacov.run_record import figure_files
from copulacov.simulation import scenario_arrays
from scenario_texts import load_gen_docs


def _expected_shape(entry: rr.Field, sizes: dict[str, int]) -> tuple[int, ...]:
    return tuple(sizes[s] if isinstance(s, str) else s for s in entry.shape)


def _sizes(scenario, result, pairs: bool = True) -> dict[str, int]:
    """The record's dimensions, from the scenario and the run's summary (not from the arrays themselves)."""
    n = len(scenario.robots)
    nx, ny = scenario.domain.grid_shape
    return {
        "S": result.summary["steps"] + 1,
        "N": n,
        "K": len(scenario.obstacles),
        "P": n * (n - 1) // 2 if pairs else 0,
        "E": result.summary["collisions"],
        "nx": nx,
        "ny": ny,
    }


def _assert_fields_match_schema(arrays, sizes: dict[str, int]) -> None:
    for name, a in arrays.items():
        entry = rr.field(name)  # KeyError for a field the schema lacks
        if entry.dtype == "str":
            assert a.dtype.kind == "U", name
        else:
            assert a.dtype == np.dtype(entry.dtype), (name, a.dtype)
        assert a.shape == _expected_shape(entry, sizes), (name, a.shape)


@pytest.mark.parametrize(
    "overrides, lean, beliefs",
    [
        ([], False, False),
        (["simulation.record_robot_maps=false", "simulation.record_pair_distances=false"], True, False),
        (["uncertainty.profile=optitrack_lab"], False, True),
    ],
    ids=["default", "lean", "uncertainty"],
)
def test_every_field_a_run_records_is_in_the_schema(small_scenario_path, overrides, lean, beliefs):
    scenario = copulacov.load_scenario(small_scenario_path, overrides)
    result = copulacov.simulate(scenario, t_max=3.0)
    sizes = _sizes(scenario, result, pairs=not lean)
    # The bindings' arrays as they come, before Result casts anything: already of the schema's dtypes.
    raw, _ = simulate_record(scenario, 3.0)
    _assert_fields_match_schema({**raw, **scenario_arrays(scenario)}, sizes)
    # What the run records: every field a run always writes, and the conditional ones exactly when they hold.
    expected = {f.name for f in rr.FIELDS if rr.RUN in f.kinds and f.condition is None}
    expected |= set() if lean else {rr.MAPS.name}
    expected |= {rr.MEASURED_POSES.name, rr.ACTING.name} if beliefs else set()
    assert set(result.arrays) == expected
    _assert_fields_match_schema(result.arrays, sizes)


def _write_lockstep_log(result, path: Path) -> None:
    """An LCM log of a lockstep run as the nodes publish it: per step a motion-capture frame and each robot's
    status, taken from an in-process run."""
    import lcm
    from copulacov_msgs import mocap_poses_t, robot_status_t

    n = result.poses.shape[1]
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for k in range(len(result.t)):
        utime = round(k * result.scenario.dt_s * 1e6)
        m = mocap_poses_t()
        m.utime, m.step, m.last_frame = utime, k, int(k == len(result.t) - 1)
        m.covered_fraction = float(result.covered_fraction[k])
        m.num_robots, m.robot_id, m.tracked = n, list(range(n)), [1] * n
        m.x_m, m.y_m, m.theta_rad = ([float(x) for x in result.poses[k, :, c]] for c in range(3))
        log.write_event(utime, "COPULACOV_MOCAP", m.encode())
        for i in range(n):
            st = robot_status_t()
            st.utime, st.step, st.robot_id, st.active = utime, k, i, 1
            st.x_m, st.y_m, st.theta_rad = (float(x) for x in result.poses[k, i])
            st.u1_mps, st.u2_radps = (float(x) for x in result.controls[k, i])
            st.safety_intervened = int(result.safety_intervened[k, i])
            st.values = [float(x) for x in result.values[k, i]]
            st.goal = float(result.goal[k, i])
            st.epsilon = float("inf")
            st.nearest_x_m, st.nearest_y_m = (float(x) for x in result.nearest_uncovered[k, i])
            st.coverage_error = float(result.coverage_error[k, i])
            st.covered_fraction = float(result.covered_fraction[k])
            st.num_robots, st.layer_versions = n, [0] * n
            log.write_event(utime, f"COPULACOV_STATUS_{i}", st.encode())
    log.close()


def test_every_field_a_replay_records_is_in_the_schema(small_scenario_path, tmp_path):
    scenario = copulacov.load_scenario(small_scenario_path)
    run = copulacov.simulate(scenario, t_max=2.0)
    _write_lockstep_log(run, tmp_path / "run.lcmlog")
    result = replay(tmp_path / "run.lcmlog", scenario=scenario, mode="lockstep")
    sizes = _sizes(scenario, run)
    # A log holds no robot's map; it tells who was tracked and who reported.
    expected = {f.name for f in rr.FIELDS if rr.REPLAY in f.kinds and f.condition is None}
    assert set(result.arrays) == expected
    assert rr.MAPS.name not in expected and {rr.TRACKED.name, rr.REPORTING.name} <= expected
    _assert_fields_match_schema(result.arrays, sizes)
    # Lockstep: the replay's record is the run's, field by field.
    for name in expected & set(run.arrays):
        np.testing.assert_array_equal(result.arrays[name], run.arrays[name], err_msg=name)
    result.save(tmp_path / "replay")
    assert set(rr.read(tmp_path / "replay" / "run.npz")) == expected
    # The replay records the scenario it was rebuilt for, as a run does.
    summary = json.loads((tmp_path / "replay" / "summary.json").read_text())
    assert summary["scenario_toml"] == scenario.to_toml() == str(result.arrays[rr.SCENARIO_TOML.name])
    assert summary["scenario_sha256"] == hashlib.sha256(scenario.to_toml().encode("utf-8")).hexdigest()


def test_a_saved_run_records_its_resolved_scenario(small_scenario_path, tmp_path):
    scenario = copulacov.load_scenario(small_scenario_path, ["controller.heading_error=half_turn"])
    copulacov.simulate(scenario, t_max=1.0).save(tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    text = summary["scenario_toml"]
    assert text == scenario.to_toml() and 'heading_error = "half_turn"' in text
    assert summary["scenario_sha256"] == hashlib.sha256(text.encode("utf-8")).hexdigest()
    record = rr.read(tmp_path / "run.npz")
    assert record[rr.SCENARIO_TOML.name].shape == () and str(record[rr.SCENARIO_TOML.name]) == text
    # The recorded text is a scenario the loader reads back as the same one.
    assert copulacov.scenario.scenario_difference(text, scenario) is None


def test_an_older_run_npz_without_its_scenario_still_plots(saved_run, tmp_path):
    from copulacov.plots import plot_file

    older = {k: v for k, v in saved_run.items() if k != rr.SCENARIO_TOML.name}
    assert len(older) == len(saved_run) - 1
    np.savez_compressed(tmp_path / "run.npz", **older)
    written = plot_file(tmp_path / "run.npz", tmp_path / "figures")
    assert sorted(p.name for p in written) == sorted(figure_files(("png",)))


@pytest.fixture(scope="module")
def saved_run(tmp_path_factory) -> dict[str, np.ndarray]:
    from scenario_texts import SMALL_SCENARIO

    folder = tmp_path_factory.mktemp("saved")
    (folder / "small.toml").write_text(SMALL_SCENARIO)
    copulacov.simulate(copulacov.load_scenario(folder / "small.toml"), t_max=2.0).save(folder)
    with np.load(folder / "run.npz") as f:
        return dict(f)


def _wrong_shape(run):
    run["goal"] = run["goal"][:, :2]


def _renamed(run):
    run["gaol"] = run.pop("goal")


def _missing(run):
    del run["union_map"]


def _wrong_dtype(run):
    run["poses"] = run["poses"].astype(str)


def _other_sample_count(run):
    run["covered_fraction"] = run["covered_fraction"][:-1]


def _too_few_pairs(run):
    run["robot_pairs"] = run["robot_pairs"][:2]
    run["robot_distances"] = run["robot_distances"][:, :2]


def _replay_field_in_a_run(run):
    run["tracked"] = np.ones(run["goal"].shape, dtype=bool)


@pytest.mark.parametrize(
    "corrupt, field, fragment",
    [
        (_wrong_shape, "goal", "expected shape (S, N) = ("),
        (_renamed, "gaol", "a name it does not have"),
        (_missing, "union_map", "a record without it"),
        (_wrong_dtype, "poses", "dtype float64"),
        (_other_sample_count, "covered_fraction", "S = "),
        (_too_few_pairs, "robot_pairs", "N(N−1)/2 = 3"),
        (_replay_field_in_a_run, "tracked", "of copulacov launch and replay only"),
    ],
    ids=lambda v: v.__name__.strip("_") if callable(v) else None,
)
def test_a_wrong_run_npz_is_refused_naming_the_file_and_the_field(saved_run, tmp_path, corrupt, field, fragment):
    run = dict(saved_run)
    corrupt(run)
    path = tmp_path / "run.npz"
    np.savez_compressed(path, **run)
    with pytest.raises(copulacov.ScenarioError) as e:
        rr.read(path)
    assert str(path) in str(e.value) and repr(field) in str(e.value) and fragment in str(e.value)


def test_files_that_are_no_run_record_are_refused(saved_run, tmp_path):
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not an archive " * 100)
    single = tmp_path / "single.npy"
    np.save(single, saved_run["poses"])
    pickled = tmp_path / "pickled.npz"
    np.savez(pickled, **{**saved_run, "t": np.array([object()] * len(saved_run["t"]))})
    damaged = tmp_path / "damaged.npz"
    np.savez_compressed(damaged, **saved_run)
    data = bytearray(damaged.read_bytes())
    data[len(data) // 3 : len(data) // 3 + 200] = bytes(200)
    damaged.write_bytes(bytes(data))
    for path, fragment in (
        (garbage, "not a NumPy .npz archive"),
        (single, "not the .npz archive"),
        (pickled, "field 't' cannot be read"),
        (damaged, "cannot be read"),
        (tmp_path / "missing.npz", "cannot read"),
    ):
        with pytest.raises(copulacov.ScenarioError, match=fragment) as e:
            rr.read(path)
        assert str(path) in str(e.value)


def test_copulacov_plot_redraws_a_run_and_refuses_a_wrong_one_in_one_line(run_cli, saved_run, tmp_path):
    good = tmp_path / "good"
    good.mkdir()
    np.savez_compressed(good / "run.npz", **saved_run)
    proc = run_cli("plot", good, "--out", tmp_path / "figures")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == sorted(figure_files(("png",)))
    # An older run without nearest_robot_distance still plots: the figures draw it only when present.
    older = {k: v for k, v in saved_run.items() if k != "nearest_robot_distance"}
    np.savez_compressed(tmp_path / "older.npz", **older)
    assert run_cli("plot", tmp_path / "older.npz", "--out", tmp_path / "older").returncode == 0
    bad = tmp_path / "bad.npz"
    np.savez_compressed(bad, **{**saved_run, "goal": saved_run["goal"][:, :1]})
    proc = run_cli("plot", bad, "--out", tmp_path / "bad-figures")
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert str(bad) in proc.stderr and "'goal'" in proc.stderr
    assert not (tmp_path / "bad-figures").exists()


def test_a_record_that_does_not_match_is_a_programming_error(small_scenario_path, tmp_path):
    result = copulacov.simulate(copulacov.load_scenario(small_scenario_path), t_max=1.0)
    with pytest.raises(rr.RunRecordError) as e:
        rr.conform({**result.arrays, "controls": result.controls[:, :, :1]}, rr.RUN)
    assert (e.value.field, e.value.got) == ("controls", f"shape ({len(result.t)}, 3, 1)")
    assert "(S, N, 2)" in e.value.expected
    with pytest.raises(rr.RunRecordError, match="'tracked'"):
        copulacov.Result(result.scenario, {**result.arrays, "tracked": result.safety_intervened}, {}, rr.RUN)
    without_t = {k: v for k, v in result.arrays.items() if k != "t"}
    with pytest.raises(rr.RunRecordError, match="'t'"):
        rr.conform(without_t, rr.RUN)
    # Whatever was done to a Result's arrays, save writes only a record that matches the schema.
    result.arrays["goal"] = result.goal[:-1]
    with pytest.raises(rr.RunRecordError, match="'goal'"):
        result.save(tmp_path / "out")
    assert not (tmp_path / "out" / "run.npz").exists()


def test_run_format_md_is_the_generated_one_and_an_edit_is_caught(tmp_path, monkeypatch, capsys):
    gen_docs = load_gen_docs()
    assert gen_docs.check() is None, "docs/run_format.md is stale: run tools/gen_docs.py"
    edited = tmp_path / "run_format.md"
    text = gen_docs.RUN_FORMAT.read_text(encoding="utf-8")
    line = next(x for x in text.splitlines() if x.startswith("| `goal` |"))
    edited.write_text(text.replace(line, line.replace("eq. 43", "eq. 44")), encoding="utf-8")
    diff = gen_docs.check(edited)
    assert diff is not None
    assert "-" + line.replace("eq. 43", "eq. 44") in diff.splitlines()
    assert "+" + line in diff.splitlines()
    # A file that lost its last line break differs too (the generated file is compared byte for byte).
    edited.write_text(text.rstrip("\n"), encoding="utf-8")
    assert gen_docs.check(edited) is not None
    # The check of tools/lint.sh fails on it and says how to regenerate.
    monkeypatch.setattr(gen_docs, "RUN_FORMAT", edited)
    assert gen_docs.main(["--check", "docs/run_format.md"]) == 1
    assert "run tools/gen_docs.py" in capsys.readouterr().err
