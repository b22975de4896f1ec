"""The package's type information: python/copulacov/_core.pyi, shipped beside the compiled extension for editors
and type checkers, is what that extension generates (tools/gen_docs.py), so it describes the extension as built."""

from __future__ import annotations

import pytest

import copulacov
from scenario_texts import load_gen_docs


def test_core_stub_is_the_generated_one_and_an_edit_is_caught(tmp_path, monkeypatch, capsys):
    pytest.importorskip("pybind11_stubgen", reason="a developer tool (tools/setup.sh --dev)")
    gen_docs = load_gen_docs()
    dut = gen_docs.core_stub()
    assert gen_docs.check_stub(stub=dut) is None, (
        "python/copulacov/_core.pyi is not the installed extension's: install this checkout, run tools/gen_docs.py"
    )
    # The exception is the extension's own class there, though tracebacks name it copulacov.ScenarioError.
    assert "class ScenarioError(ValueError):" in dut.text.splitlines()
    assert copulacov.ScenarioError.__module__ == "copulacov"
    # A signature edited by hand differs from the generated one.
    line = next(x for x in dut.text.splitlines() if x.startswith("def option_names("))
    edited = tmp_path / "_core.pyi"
    edited.write_text(dut.text.replace(line, "def option_names() -> dict:"), encoding="utf-8")
    diff = gen_docs.check_stub(edited, dut)
    assert diff is not None
    assert "-def option_names() -> dict:" in diff.splitlines()
    assert "+" + line in diff.splitlines()
    # The check of tools/lint.sh fails on it and says how to regenerate.
    monkeypatch.setattr(gen_docs, "CORE_STUB", edited)
    assert gen_docs.main(["--check", "python/copulacov/_core.pyi"]) == 1
    assert "run tools/gen_docs.py" in capsys.readouterr().err
