"""What a user or a packager reads about the distribution: its version, its licence, its citation."""

import re
from pathlib import Path

import copulacov
from copulacov.scenario import toml_module

ROOT = Path(__file__).resolve().parents[2]


def test_version_option_prints_the_package_version(run_cli):
    proc = run_cli("--version")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"copulacov {copulacov.__version__}\n"
    assert re.fullmatch(r"\d+\.\d+\.\d+", copulacov.__version__)


def test_every_declared_version_is_the_package_version():
    # pyproject.toml reads the version from copulacov/__init__.py; the CMake project, the ROS package and the
    # citation declare it again, and must agree with it.
    pyproject = toml_module().loads((ROOT / "pyproject.toml").read_text())
    assert "version" in pyproject["project"]["dynamic"]
    assert pyproject["tool"]["scikit-build"]["metadata"]["version"]["input"] == "python/copulacov/__init__.py"
    cmake = re.search(r"project\(copulacov VERSION (\S+)", (ROOT / "CMakeLists.txt").read_text())
    ros = re.search(r"<version>(.*)</version>", (ROOT / "package.xml").read_text())
    citation = re.search(r"^version: (\S+)$", (ROOT / "CITATION.cff").read_text(), re.MULTILINE)
    assert cmake and ros and citation
    assert {cmake[1], ros[1], citation[1]} == {copulacov.__version__}


def test_the_licence_is_the_one_the_metadata_declares():
    pyproject = toml_module().loads((ROOT / "pyproject.toml").read_text())
    assert pyproject["project"]["license"] == "BSD-3-Clause"
    assert pyproject["project"]["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("BSD 3-Clause License") and "the copulacov authors" in text
    assert "<license>BSD-3-Clause</license>" in (ROOT / "package.xml").read_text()
    assert re.search(r"^license: BSD-3-Clause$", (ROOT / "CITATION.cff").read_text(), re.MULTILINE)


def test_the_citation_names_the_paper():
    text = (ROOT / "CITATION.cff").read_text()
    assert text.startswith("#") and "cff-version: 1.2.0" in text
    assert "doi: 10.2478/pjbr-2014-0002" in text
    for family in ("Valicka", "Rekoske", "Stipanović", "Abbas"):
        assert f"family-names: {family}" in text
