"""The scenario schema (copulacov._core.scenario_schema), which the loader's reader records as it reads: every key
it lists loads with a value in its range and is refused outside it or with a value of another kind, each table
takes exactly the keys listed for it, the defaults listed are what a scenario without the key loads as, and
docs/scenario_format.md is the document generated from it."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from typing import Any

import pytest

from copulacov._core import ScenarioError, parse_scenario, scenario_schema
from copulacov.scenario import format_override, toml_module
from copulacov.scenario_format import markdown
from scenario_texts import ROOT

SCHEMA = scenario_schema()
TABLE_KINDS = ("table", "array of tables")
TABLES = [k for k in SCHEMA if k.kind in TABLE_KINDS]
KEYS = [k for k in SCHEMA if k.kind not in TABLE_KINDS]

# The required keys, one robot and one obstacle: every other key takes its default.
MINIMAL = """\
[domain]
min_m = [0.0, 0.0]
max_m = [4.0, 4.0]
grid_points = [41, 41]
[[robots]]
position_m = [1.0, 1.0]
heading_rad = 0.5
indifference = [0.3, 0.65, 0.01, 0.01]
avoidance_radius_m = 0.1
detection_radius_m = 0.6
communication_radius_m = 3.0
[[obstacles]]
position_m = [3.0, 3.0]
avoidance_radius_m = 0.1
detection_radius_m = 0.5
"""
SOURCE = "minimal.toml"


def load(overrides: list[str], text: str = MINIMAL):
    return parse_scenario(text, SOURCE, overrides)


def resolved(scenario) -> dict[str, Any]:
    return toml_module().loads(scenario.to_toml())


def value_at(document: dict[str, Any], path: str) -> Any:
    """The value at ``robots[0].heading_rad`` (KeyError if the document does not hold it)."""
    node: Any = document
    for part in path.split("."):
        if part.endswith("]"):
            name, index = part[:-1].split("[")
            node = node[name][int(index)]
        else:
            node = node[part]
    return node


def set_path(key) -> str:
    """The key of the first entry, as --set names it: robots[].position_m -> robots[0].position_m."""
    return key.path.replace("[]", "[0]")


BASE = resolved(load([]))


def base_value(key) -> Any:
    return value_at(BASE, set_path(key))


def toml_value(text: str) -> Any:
    return toml_module().loads("v = " + text)["v"]


def text_for(key) -> str:
    """MINIMAL as the key needs it: spacing_m excludes grid_points."""
    return MINIMAL.replace("grid_points = [41, 41]", "spacing_m = 0.1") if key.path == "domain.spacing_m" else MINIMAL


def inside_ends(key) -> list[float]:
    """Each finite end of the key's range that is in it, and the nearest double inside an open one."""
    out = []
    if math.isfinite(key.minimum):
        out.append(math.nextafter(key.minimum, math.inf) if key.minimum_open else key.minimum)
    if math.isfinite(key.maximum):
        out.append(math.nextafter(key.maximum, -math.inf) if key.maximum_open else key.maximum)
    return out


def outside_ends(key) -> list[float]:
    """Just beyond each finite end: the end itself if open, the next double outward if closed."""
    out = []
    if math.isfinite(key.minimum):
        out.append(key.minimum if key.minimum_open else math.nextafter(key.minimum, -math.inf))
    if math.isfinite(key.maximum):
        out.append(key.maximum if key.maximum_open else math.nextafter(key.maximum, math.inf))
    return out


def with_first(values: list, entry: Any) -> list:
    return [entry, *values[1:]]


def accepted_values(key) -> list[Any]:
    """Values in the key's range (its ends where another key's check allows them), each unlike the default."""
    kind = key.kind
    if kind == "number":
        ends = inside_ends(key)
        return ends or [2.5]
    if kind == "integer":
        high = key.maximum if math.isfinite(key.maximum) else 2**63 - 1
        return [int(key.minimum), int(high)]
    if kind == "boolean":
        return [True, False]
    if kind == "string":
        return ["tb3_7"]
    if kind == "choice":
        return list(key.choices)
    if kind == "2 numbers":
        return [[x + 0.25 for x in base_value(key)]]
    if kind == "2 integers":
        return [[int(key.minimum)] * 2, [21, 21]]
    if kind == "2x2 matrix":
        return [[[2.0, 0.5], [0.5, 1.0]]]
    if kind == "list of numbers":
        return [with_first(base_value(key), end) for end in inside_ends(key)]
    if kind == "list of choices":
        return [list(reversed(key.choices)), *([c] for c in key.choices)]
    raise AssertionError(f"{key.path}: a kind this test does not know: {kind}")


def refused_values(key) -> list[Any]:
    """Values outside the key's range, and values of other kinds."""
    kind = key.kind
    if kind == "number":
        return [*outside_ends(key), math.inf, -math.inf, math.nan, "x", True, [1.0]]
    if kind == "integer":
        beyond = [int(key.minimum) - 1] + ([int(key.maximum) + 1] if math.isfinite(key.maximum) else [])
        return [*beyond, 1.5, "x", True]
    if kind == "boolean":
        return [1, "yes"]
    if kind == "string":
        return [3, True, ["a"]]
    if kind == "choice":
        return ["no_such_name", 3]
    if kind == "2 numbers":
        base = base_value(key)
        beyond = [with_first(base, x) for x in outside_ends(key)]
        return [*beyond, with_first(base, math.inf), with_first(base, math.nan), base[:1], [*base, 1.0], "x"]
    if kind == "2 integers":
        return [[int(key.minimum) - 1, 41], [41.5, 41], [41], [41, 41, 41], "x"]
    if kind == "2x2 matrix":
        return [[[1.0, 0.0], [0.0, -1.0]], [[1.0, 0.5], [0.4, 1.0]], [[1.0, 0.0], [0.0, math.inf]], [[1.0, 0.0]], "x"]
    if kind == "list of numbers":
        base = base_value(key)
        return [*(with_first(base, x) for x in outside_ends(key)), with_first(base, math.nan), ["a"], "x"]
    if kind == "list of choices":
        first = key.choices[0]
        return [["no_such_name"], [], [first, first], first, [3]]
    raise AssertionError(f"{key.path}: a kind this test does not know: {kind}")


def companions(key, value: Any) -> list[str]:
    """What another key's check needs for this value (the loader's checks between keys, not part of a range)."""
    if key.path == "robots[].objectives":  # one indifference probability per objective; one objective: U = 0
        return [format_override("robots[0].indifference", [0.01, 0.01, 0.65, 0.3] if len(value) == 4 else [0.0])]
    if key.path == "robots[].copula" and value == "amh":  # AMH's parameter lies in [-1, 1)
        return ["robots[0].delta=0.5"]
    return []


# Ends of a key's own range that a check between keys excludes in every scenario (the schema gives each key's own
# range; those checks are in the keys' descriptions), and the value inside the range tried instead.
UNREACHABLE = {
    # detection_radius_m must exceed it, and is at most 1e7 m itself
    ("robots[].avoidance_radius_m", 1e7): 0.5,
    ("obstacles[].avoidance_radius_m", 1e7): 0.4,
    # it must exceed avoidance_radius_m > 0
    ("robots[].detection_radius_m", 5e-324): 0.2,
    ("obstacles[].detection_radius_m", 5e-324): 0.2,
    # the coverage maps of every scenario need more than 5e-324 GiB
    ("simulation.memory_limit_gib", 5e-324): 1.0,
    # it must divide the domain's size into whole cells
    ("domain.spacing_m", 5e-324): 0.5,
}


def read_back(key, scenario) -> Any:
    """The value the loaded scenario holds for the key, or None where the resolved scenario does not write it."""
    if key.path == "domain.grid_points":
        return list(scenario.domain.grid_shape)
    try:
        return value_at(resolved(scenario), set_path(key))
    except KeyError:
        return None  # profile and noise_scale are resolved into the other keys


def same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a):
        return math.isnan(b)
    return a == b


@pytest.mark.parametrize("key", KEYS, ids=lambda k: k.path)
def test_every_key_loads_each_value_in_its_range(key):
    for value in accepted_values(key):
        value = UNREACHABLE.get((key.path, value), value) if isinstance(value, float) else value
        scenario = load([format_override(set_path(key), value), *companions(key, value)], text_for(key))
        held = read_back(key, scenario)
        if held is not None:
            assert same(held, value), f"{key.path} = {value!r} loaded as {held!r}"


@pytest.mark.parametrize("key", KEYS, ids=lambda k: k.path)
def test_every_key_refuses_values_outside_its_range_and_of_other_kinds(key):
    path = set_path(key)
    for value in refused_values(key):
        with pytest.raises(ScenarioError) as refused:
            load([format_override(path, value)], text_for(key))
        message = str(refused.value)
        assert f"{SOURCE} (--set {path}): {path} = " in message, f"{key.path} = {value!r}: {message}"
        assert any(why in message for why in ("must be", "expected", "unknown", "needs", "listed twice")), message


@pytest.mark.parametrize("key", [k for k in KEYS if k.defaults_path and not k.required], ids=lambda k: k.path)
def test_every_key_of_an_entry_may_come_from_its_table_of_defaults(key):
    for value in accepted_values(key):
        value = UNREACHABLE.get((key.path, value), value) if isinstance(value, float) else value
        scenario = load([format_override(key.defaults_path, value), *companions(key, value)])
        held = read_back(key, scenario)
        assert held is None or same(held, value), f"{key.defaults_path} = {value!r} gave {set_path(key)} = {held!r}"


@pytest.mark.parametrize("table", TABLES, ids=lambda t: t.path)
def test_each_table_takes_exactly_the_keys_the_schema_lists(table):
    # The loader names the keys a table takes when it refuses an unknown one: the schema's keys, in its order.
    if table.kind == "array of tables":
        own = [k.path.split(".")[-1] for k in KEYS if k.path.startswith(table.path + "[].")]
        at = f"{table.path}[0]"
    else:
        defaults_of = [k for k in KEYS if k.defaults_path.startswith(table.path + ".")]
        own = [k.path.split(".")[-1] for k in KEYS if k.path.startswith(table.path + ".")]
        own = own or [k.defaults_path.split(".")[-1] for k in defaults_of]
        at = table.path
    with pytest.raises(ScenarioError, match=rf"takes: {', '.join(own)}$"):
        load([f"{at}.no_such_key=1"])
    # And nothing but a table is one.
    with pytest.raises(ScenarioError, match=rf"{table.path} = 3: expected (a table|an array of tables)"):
        load([f"{table.path}=3"])


def test_the_top_level_takes_exactly_the_keys_and_tables_the_schema_lists():
    top = [k.path for k in SCHEMA if "." not in k.path]
    with pytest.raises(ScenarioError, match=rf"the top level takes: {', '.join(top)}$"):
        load(["no_such_key=1"])


@pytest.mark.parametrize("key", [k for k in KEYS if k.default_value], ids=lambda k: k.path)
def test_every_default_is_what_a_scenario_without_the_key_loads_as(key):
    given = load([f"{set_path(key)}={key.default_value}"])
    assert given.to_toml() == load([]).to_toml()
    held = read_back(key, load([]))
    assert held is None or same(held, toml_value(key.default_value))


def test_defaults_that_follow_from_other_keys():
    notes = {k.path: k.default_note for k in KEYS if not k.required and not k.default_value}
    assert set(notes) == {
        "domain.grid_points",
        "domain.spacing_m",
        "domain.d_max_m",
        "domain.centroid_m",
        "simulation.memory_limit_gib",
        "uncertainty.profile",
        "uncertainty.speed_limit_mps",
        "uncertainty.turn_limit_radps",
        "robots[].name",
        "robots[].ros_name",
    }
    assert all(notes.values()), notes
    scenario = load([])
    assert scenario.domain.d_max_m == math.hypot(4.0, 4.0)  # the diagonal
    assert list(scenario.domain.centroid_m) == [2.0, 2.0]  # the centre
    assert scenario.memory_limit_gib is None
    assert math.isinf(scenario.uncertainty.speed_limit_mps) and math.isinf(scenario.uncertainty.turn_limit_radps)
    robot = MINIMAL[MINIMAL.index("[[robots]]") : MINIMAL.index("[[obstacles]]")]
    two = load([], MINIMAL + robot.replace("[1.0, 1.0]", "[1.0, 3.0]"))
    assert [(r.name, r.ros_name) for r in two.robots] == [("robot1", "robot0"), ("robot2", "robot1")]


@pytest.mark.parametrize("key", [k for k in KEYS if k.required], ids=lambda k: k.path)
def test_every_required_key_is_missed(key):
    table, name = key.path.rsplit(".", 1)
    section = f"[[{table[:-2]}]]" if table.endswith("[]") else f"[{table}]"
    lines, current, kept = MINIMAL.splitlines(), None, []
    for line in lines:
        if line.startswith("["):
            current = line
        if not (current == section and line.startswith(f"{name} = ")):
            kept.append(line)
    assert len(kept) == len(lines) - 1, f"test setup: {key.path} not in MINIMAL"
    with pytest.raises(ScenarioError, match=re.escape(f"{SOURCE}: {set_path(key)}: missing (")):
        load([], "\n".join(kept))


def test_scenario_format_document_is_current():
    assert (ROOT / "docs" / "scenario_format.md").read_text(encoding="utf-8") == markdown()


def run_generator(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "copulacov.scenario_format", *args], capture_output=True, text=True, timeout=120
    )


def test_generator_check_fails_naming_the_stale_line(tmp_path):
    current = tmp_path / "current.md"
    assert run_generator("--output", str(current)).returncode == 0
    assert current.read_bytes() == (ROOT / "docs" / "scenario_format.md").read_bytes()
    assert run_generator("--check", str(current)).returncode == 0
    stale = tmp_path / "stale.md"
    lines = current.read_text(encoding="utf-8").splitlines(keepends=True)
    stale.write_text("".join(lines[:20] + ["| `dt_s` | number | `0.2` |  | an old default |\n"] + lines[21:]))
    result = run_generator("--check", str(stale))
    assert result.returncode == 1
    assert f"{stale}: not what the scenario loader documents (line 21 differs)" in result.stderr
    assert "--output docs/scenario_format.md" in result.stderr
    result = run_generator("--check", str(tmp_path / "absent.md"))
    assert result.returncode == 1 and "absent.md: cannot read it" in result.stderr
