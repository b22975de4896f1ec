"""Fuzz test of scenario loading as users meet it: mutants of the shipped scenarios (byte flips, deletions,
duplicated lines, random values in keys, type changes) through ``copulacov.load_scenario`` and ``copulacov
run``. Each must give a scenario that runs, or ScenarioError / exit code 2 with one line naming the file — no
traceback. Fixed seed, fixed number of mutants."""

from __future__ import annotations

import random
import subprocess
import sys

import pytest

import copulacov
from copulacov import cli
from scenario_texts import SCENARIOS

MUTANTS_PER_SCENARIO = 100
# TOML values of every type and edge (one a line), shared with the C++ fuzz test.
ODD_VALUES = (SCENARIOS.parent / "tests" / "data" / "odd_toml_values.txt").read_text().splitlines()


def mutate(text: str, rng: random.Random) -> str:
    for _ in range(rng.randint(1, 3)):
        lines = text.split("\n")
        assignments = [i for i, line in enumerate(lines) if "=" in line and not line.startswith("#")]
        kind = rng.randrange(7)
        if kind == 0 and text:  # flip a byte (may leave invalid UTF-8)
            data = bytearray(text.encode("utf-8", "surrogateescape"))
            data[rng.randrange(len(data))] ^= rng.randint(1, 255)
            text = data.decode("utf-8", "surrogateescape")
            continue
        if kind == 1 and text:  # delete a byte range
            at = rng.randrange(len(text))
            text = text[:at] + text[at + rng.randint(1, 20) :]
            continue
        if kind == 2:
            del lines[rng.randrange(len(lines))]
        elif kind == 3:
            lines.insert(rng.randrange(len(lines)), rng.choice(lines))
        elif kind == 4 and assignments:  # a random value into a key
            i = rng.choice(assignments)
            lines[i] = lines[i][: lines[i].index("=") + 1] + " " + rng.choice(ODD_VALUES)
        elif kind == 5 and assignments:  # type change: quote the value, or unquote a string, or keep one element
            i = rng.choice(assignments)
            key, value = lines[i].split("=", 1)
            value = value.split(" #")[0].strip()
            if '"' in value:
                value = value.replace('"', "")
            elif value.startswith("["):
                value = value.strip("[]").split(",")[0] or "[]"
            else:
                value = f'"{value}"'
            lines[i] = f"{key}= {value}"
        else:  # an unknown key
            lines.insert(rng.randrange(len(lines)), f"bogus_{rng.randrange(100)} = {rng.choice(ODD_VALUES)}")
        text = "\n".join(lines)
    return text


def mutants():
    rng = random.Random(6)
    for path in sorted(SCENARIOS.glob("*.toml")):
        original = path.read_text()
        for m in range(MUTANTS_PER_SCENARIO):
            yield f"{path.stem}-{m}", mutate(original, rng)


def write(tmp_path, name, text):
    path = tmp_path / f"{name}.toml"
    path.write_bytes(text.encode("utf-8", "surrogateescape"))
    return path


def test_mutated_scenarios_load_or_fail_cleanly(tmp_path, capsys):
    outcomes = {"accepted": 0, "rejected": 0}
    for name, text in mutants():
        path = write(tmp_path, name, text)
        try:
            scenario = copulacov.load_scenario(path)
        except copulacov.ScenarioError as e:
            outcomes["rejected"] += 1
            message = str(e)
            assert "\n" not in message, f"{name}: {message!r}"
            assert message.startswith(str(path)), f"{name}: {message!r}"
            # The CLI says the same in one line with exit code 2 (in process: no traceback can hide).
            assert cli.main(["run", str(path), "--no-plots", "--out", str(tmp_path / "out")]) == 2
            err = capsys.readouterr().err
            assert err.count("\n") == 1 and err.startswith("copulacov: error: "), f"{name}: {err!r}"
            continue
        outcomes["accepted"] += 1
        # A scenario that loads runs: three steps through the CLI, which writes its summary.
        t_max = repr(3 * scenario.dt_s)
        out = tmp_path / f"out-{name}"
        assert cli.main(["run", str(path), "--no-plots", "--t-max", t_max, "--out", str(out)]) == 0, name
        assert (out / "summary.json").exists()
        capsys.readouterr()
    assert outcomes["accepted"] > 15 and outcomes["rejected"] > 150, outcomes


@pytest.mark.parametrize("index", [3, 17, 42, 77, 150, 201])
def test_cli_process_exits_two_with_one_line(tmp_path, index):
    # A few mutants through a real `copulacov run` process: exit code 0 or 2, never a traceback.
    name, text = list(mutants())[index]
    path = write(tmp_path, name, text)
    try:
        t_max = repr(3 * copulacov.load_scenario(path).dt_s)  # three steps, whatever dt the mutant has
    except copulacov.ScenarioError:
        t_max = "1"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "copulacov",
            "run",
            str(path),
            "--no-plots",
            "--t-max",
            t_max,
            "--out",
            str(tmp_path / "o"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert "Traceback" not in proc.stderr, proc.stderr
    if proc.returncode == 2:
        assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("copulacov: error: "), proc.stderr
    else:
        assert proc.returncode == 0, proc.stderr
