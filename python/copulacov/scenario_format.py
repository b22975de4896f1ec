"""docs/scenario_format.md, written from the keys the scenario loader reads (``copulacov._core.scenario_schema``)::

    python -m copulacov.scenario_format                 print the document
    python -m copulacov.scenario_format --output FILE   write it to FILE
    python -m copulacov.scenario_format --check FILE    exit 1, naming the first line that differs, unless FILE is
                                                        the current document

The loader's reader records each key it is asked for (path, kind, range, default, description), so the document
cannot describe a key, range or default the loader does not have. tools/lint.sh runs ``--check``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from copulacov._core import ScenarioKey, scenario_schema

__all__ = ["markdown", "main"]

COMMAND = "python -m copulacov.scenario_format --output docs/scenario_format.md"

PREAMBLE = f"""\
# Scenario files: every key

<!-- Generated from the scenario loader (cpp/scenario/src/scenario_loader.cc) by `{COMMAND}`;
tools/lint.sh fails when it is not current. Edit the loader's descriptions, not this file. -->

A scenario is a TOML file; `scenarios/*.toml` are commented examples. The loader refuses unknown keys, wrong types
and values out of range before anything runs, with one message naming the file and line, the key, the value and
why. The tables below list every key in the order the loader reads it.

- **Defaults.** A key left out takes the default below, which is the default of the configuration structs
  (`cpp/core/include/copulacov/scenario.hpp`), or what the default's note says. A *required* key has none.
- **Tables of defaults.** Every `[[robots]]` entry takes each key of `[robot_defaults]` that it does not give itself,
  and every `[[obstacles]]` entry each key of `[obstacle_defaults]`: a key common to the team (a required one too) is
  given once there, and a heterogeneous team overrides any key per robot.
- **Uncertainty profiles.** `uncertainty.profile` sets every key of `[uncertainty]` first; the keys given override
  it, then `noise_scale` scales its spreads. The defaults listed there are those without a profile.
- **Overrides.** `copulacov run --set KEY=VALUE` (and the overrides of `copulacov.load_scenario`) set a key before
  the scenario is checked: a dotted path with array indices (`simulation.dt_s=0.05`, `robots[0].heading_rad=2.3`),
  and a TOML value (a bare word is a string).
- **Ranges.** `[a, b]` includes its ends, `(a, b)` excludes them; every number must be finite, and an integer may be
  written for a number. The range of 2 numbers, 2 integers or a list of numbers applies to each entry.
- **Kinds.** 2 numbers are `[x, y]`. A 2x2 matrix is `[[a, b], [b, c]]`, symmetric and positive definite;
  off-diagonal entries that differ by rounding (within a relative 1e-12 of the largest entry, as `R @ D @ R.T`
  gives in NumPy) are replaced by their mean. A list of choices names each choice at most once.

`Scenario.to_toml()` (Python) and `scenario_to_toml` (C++) write a loaded scenario back with every key explicit;
read back, it is the same scenario to the bit.
"""

_TABLE_KINDS = ("table", "array of tables")


def _text(text: str) -> str:
    """Plain text as Markdown shows it (in a table cell: no | there either)."""
    for c in "\\*<|":
        text = text.replace(c, "\\" + c)
    return text


def _code(text: str) -> str:
    return "`" + text.replace("|", "\\|") + "`"


def _default(key: ScenarioKey) -> str:
    if key.required:
        return "*required*"
    if key.default_value:
        return _code(key.default_value)
    return _text(key.default_note)


def _range(key: ScenarioKey) -> str:
    if key.choices:
        names = ", ".join(_code(c) for c in key.choices)
        return f"each of {names}" if key.kind == "list of choices" else names
    if key.range:
        return key.range
    if key.kind in ("number", "integer", "2 numbers", "list of numbers"):
        return "finite"
    return ""


def _table(keys: Sequence[ScenarioKey], prefix: str) -> list[str]:
    lines = ["| key | kind | default | range or choices | description |", "|---|---|---|---|---|"]
    for key in keys:
        cells = (_code(key.path[len(prefix) :]), key.kind, _default(key), _range(key), _text(key.description))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _heading(table: ScenarioKey) -> str:
    name = f"[[{table.path}]]" if table.kind == "array of tables" else f"[{table.path}]"
    return f"## `{name}`" + (" (required)" if table.required else "")


def markdown(schema: Sequence[ScenarioKey] | None = None) -> str:
    """The document, from ``schema`` (default: the loader's own, :func:`copulacov._core.scenario_schema`)."""
    keys = list(scenario_schema() if schema is None else schema)
    tables = [k for k in keys if k.kind in _TABLE_KINDS]
    out = [PREAMBLE, "## Top level", ""]
    out += _table([k for k in keys if "." not in k.path and k.kind not in _TABLE_KINDS], "")
    for table in tables:
        prefix = table.path + ("[]." if table.kind == "array of tables" else ".")
        own = [k for k in keys if k.path.startswith(prefix)]
        if not own:
            continue  # a table of defaults: described with the array whose keys it gives
        out += ["", _heading(table), "", _text(table.description[:1].upper() + table.description[1:]) + "."]
        for name in sorted({k.defaults_path.split(".")[0] for k in own if k.defaults_path}):
            described = next((t.description for t in tables if t.path == name), "any of these keys")
            out += ["", f"`[{name}]`: {_text(described)}."]
        out += [""] + _table(own, prefix)
    return "\n".join(out) + "\n"


def _first_difference(expected: str, actual: str) -> int:
    """1-based number of the first line where the texts differ."""
    want, have = expected.splitlines(), actual.splitlines()
    for number, (a, b) in enumerate(zip(want, have), start=1):
        if a != b:
            return number
    return min(len(want), len(have)) + 1


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m copulacov.scenario_format",
        description="Writes docs/scenario_format.md from the keys the scenario loader reads.",
    )
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--output", type=Path, metavar="FILE", help="write the document to FILE (default: print it)")
    where.add_argument("--check", type=Path, metavar="FILE", help="exit 1 unless FILE holds the current document")
    args = parser.parse_args(argv)
    text = markdown()
    if args.check is not None:
        try:
            current = args.check.read_text(encoding="utf-8")
        except OSError as e:
            print(f"{args.check}: cannot read it ({e.strerror}); write it with: {COMMAND}", file=sys.stderr)
            return 1
        if current != text:
            line = _first_difference(text, current)
            print(
                f"{args.check}: not what the scenario loader documents (line {line} differs); "
                f"regenerate it with: {COMMAND}",
                file=sys.stderr,
            )
            return 1
        return 0
    if args.output is not None:
        try:
            with open(args.output, "w", encoding="utf-8", newline="\n") as f:
                f.write(text)
        except OSError as e:
            print(f"{args.output}: cannot write it ({e.strerror})", file=sys.stderr)
            return 2
        return 0
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
