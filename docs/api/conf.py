"""Sphinx configuration of the API reference (tools/build_api_docs.sh builds it into build/api-docs).

The reference is generated from the docstrings of the ``copulacov`` that Python imports: the installed package
(tools/setup.sh installs this checkout), or the tree's ``python/`` when it is first on ``PYTHONPATH`` with the
compiled extension beside it. The modules it covers are listed in index.rst.
"""

from __future__ import annotations

import importlib
import pkgutil

import copulacov

project = "copulacov"
author = "the copulacov authors"
copyright = "the copulacov authors"
version = release = copulacov.__version__

extensions = ["sphinx.ext.autodoc", "sphinx.ext.autosummary"]
templates_path = ["_templates"]
exclude_patterns = ["_build"]

# One page per module of index.rst, from _templates/module.rst (generated into generated/, not checked in).
autosummary_generate = True
autodoc_default_options = {"members": True, "undoc-members": True, "show-inheritance": True}
# Signatures as written; the types are in the signatures (and python/copulacov/_core.pyi), not repeated below.
autodoc_typehints = "signature"
autodoc_member_order = "bysource"
# The default role (`x`) is a cross-reference to a Python object, as in the docstrings' :func:`...` spelled short.
default_role = "py:obj"

html_theme = "alabaster"
html_title = f"copulacov {release} API reference"


def _reexports() -> dict[str, list[str]]:
    """Per module of the package, the names of its ``__all__`` that are the package's own (``copulacov.Scenario``
    is ``copulacov.scenario.Scenario``, the compiled core's class): documented once, on the package's page."""
    public = {name: getattr(copulacov, name) for name in copulacov.__all__}
    found: dict[str, list[str]] = {}
    for info in pkgutil.walk_packages(copulacov.__path__, "copulacov."):
        if info.name.rsplit(".", 1)[-1].startswith("_"):  # the compiled core, __main__
            continue
        module = importlib.import_module(info.name)
        names = [n for n in getattr(module, "__all__", []) if n in public and getattr(module, n) is public[n]]
        if names:
            found[info.name] = names
    return found


autosummary_context = {"reexports": _reexports()}
