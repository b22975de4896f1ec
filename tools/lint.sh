#!/usr/bin/env bash
# Checks that the tree is clean, with the pinned tools tools/setup.sh --dev installs into .venv (the same versions
# everywhere: Debian 12 and 13 ship different clang-format versions, which format the same code differently):
#   ruff check, ruff format --check   the Python code ([tool.ruff] in pyproject.toml: lint rules, 120 columns)
#   mypy --strict                     the package python/copulacov ([tool.mypy] in pyproject.toml), the compiled
#                                     extension through its checked-in stub python/copulacov/_core.pyi
#   generated stubs                   python/copulacov/_core.pyi is what the installed extension generates
#                                     (tools/gen_docs.py --check with pybind11-stubgen; tools/setup.sh installs
#                                     this checkout)
#   docs/scenario_format.md           is what the installed scenario loader documents (python -m
#                                     copulacov.scenario_format --check; tools/setup.sh installs this checkout)
#   clang-format --dry-run -Werror    every tracked C/C++ file (.clang-format)
#   clang-tidy                        the C++ sources under cpp/ (.clang-tidy: checks that find real bugs), with
#                                     the compile commands of a build: build/tests (tools/test.sh), or
#                                     COPULACOV_LINT_BUILD=DIR; a source without one there (the ROS bridge when
#                                     ROS 1 is not installed) is skipped with a note
#   generated docs                    docs/run_format.md is what the run record's schema generates
#                                     (tools/gen_docs.py --check)
#   API reference                     the docstrings build into docs/api with Sphinx without a warning
#                                     (tools/build_api_docs.sh, into build/api-docs)
# Runs every check and fails if any failed. tools/test.sh runs it after building, before the tests.
set -euo pipefail
cd "$(dirname "$0")/.."

bin=.venv/bin
for tool in ruff mypy pybind11-stubgen clang-format clang-tidy sphinx-build; do
  if [[ ! -x $bin/$tool ]]; then
    echo "tools/lint.sh: $bin/$tool is missing (tools/setup.sh --dev installs it)" >&2
    exit 2
  fi
done
build=${COPULACOV_LINT_BUILD:-build/tests}
if [[ ! -f $build/compile_commands.json ]]; then
  echo "tools/lint.sh: no $build/compile_commands.json (build first: tools/test.sh, or set COPULACOV_LINT_BUILD)" >&2
  exit 2
fi

failed=()
step() {  # step NAME COMMAND...: runs the command, timing it, and records a failure instead of stopping
  local name=$1 start=$SECONDS
  shift
  if "$@"; then
    echo "lint: $name clean ($((SECONDS - start)) s)"
  else
    echo "lint: $name FAILED ($((SECONDS - start)) s)" >&2
    failed+=("$name")
  fi
}

step "ruff check" "$bin/ruff" check --quiet
step "ruff format" "$bin/ruff" format --check --quiet
step "mypy --strict" "$bin/mypy" --strict
step "generated docs" "$bin/python" tools/gen_docs.py --check docs/run_format.md
step "generated stubs" "$bin/python" tools/gen_docs.py --check python/copulacov/_core.pyi

# The reference of every scenario key is generated from the loader: the checked-in one must be what it writes.
step "docs/scenario_format.md" "$bin/python" -m copulacov.scenario_format --check docs/scenario_format.md
step "API reference" ./tools/build_api_docs.sh

mapfile -t cxx < <(git ls-files -- '*.cc' '*.hpp' '*.h')
step "clang-format" "$bin/clang-format" --dry-run -Werror "${cxx[@]}"

# The sources to tidy: those under cpp/ the build compiles (its generated LCM headers must exist: build it first).
mapfile -t compiled < <("$bin/python" - "$build/compile_commands.json" <<'EOF'
import json, os, sys
for entry in json.load(open(sys.argv[1])):
    print(os.path.realpath(os.path.join(entry["directory"], entry["file"])))
EOF
)
tidy=()
while IFS= read -r f; do
  if printf '%s\n' "${compiled[@]}" | grep -qxF "$(realpath "$f")"; then
    tidy+=("$f")
  else
    echo "lint: clang-tidy skips $f (not compiled in $build)"
  fi
done < <(git ls-files -- 'cpp/*.cc')
if ((${#tidy[@]} == 0)); then
  echo "tools/lint.sh: $build/compile_commands.json compiles none of cpp/ (not a build of this tree?)" >&2
  exit 2
fi
tidy_files() {  # one clang-tidy per source, nproc at a time; only a failing source's output is printed
  printf '%s\0' "${tidy[@]}" | xargs -0 -n 1 -P "$(nproc)" sh -c \
    'out=$("$0" -p "$1" --quiet "$2" 2>&1) || { printf "%s\n" "$out"; exit 1; }' "$bin/clang-tidy" "$build"
}
step "clang-tidy (${#tidy[@]} sources)" tidy_files

if ((${#failed[@]})); then
  summary=$(printf '%s; ' "${failed[@]}")
  echo "tools/lint.sh: not clean: ${summary%; } (ruff format, ruff check --fix, clang-format -i and" \
    "tools/gen_docs.py fix most of it)" >&2
  exit 1
fi
