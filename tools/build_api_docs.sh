#!/usr/bin/env bash
# Builds the API reference (docs/api: Sphinx autodoc over the modules docs/api/index.rst lists) into build/api-docs,
# or the folder given as the argument, with warnings as errors (-W --keep-going: every warning is reported, then
# the build fails). It documents the copulacov that the Python imports: the installed checkout (tools/setup.sh
# installs it into .venv), or with PYTHONPATH=python a tree whose compiled extension sits beside its sources.
# PYTHON=... picks another interpreter than .venv/bin/python. tools/lint.sh runs it.
set -euo pipefail
cd "$(dirname "$0")/.."
python=${PYTHON:-.venv/bin/python}
out=${1:-build/api-docs}
rm -rf docs/api/generated  # autosummary's page per module, written again from index.rst on every build
"$python" -m sphinx -E -W --keep-going -q -b html docs/api "$out"
echo "API reference: $out/index.html"
