#!/usr/bin/env bash
# Sets up copulacov from this checkout: Debian packages, a virtual environment in .venv and the package
# (C++ core + pybind11 extension + the `copulacov` command) built and installed into it.
#   tools/setup.sh          what running needs
#   tools/setup.sh --dev    plus GoogleTest, Google Benchmark, pytest and hypothesis
# Idempotent: packages already present are not reinstalled; the C++ build is incremental (build/).
set -euo pipefail
cd "$(dirname "$0")/.."

dev=0
for arg in "$@"; do
  case "$arg" in
    --dev) dev=1 ;;
    *) echo "tools/setup.sh: unknown option '$arg' (use --dev)" >&2; exit 2 ;;
  esac
done

packages=(g++ make cmake ninja-build pkg-config libeigen3-dev libtomlplusplus-dev libcli11-dev libglib2.0-dev iproute2 nftables)
if [[ $dev == 1 ]]; then
  packages+=(libgtest-dev libgmock-dev libbenchmark-dev)
fi
python=${PYTHON:-python3}
if ! command -v "$python" >/dev/null 2>&1; then
  packages+=(python3 python3-venv python3-dev)
  python=/usr/bin/python3
elif [[ "$(command -v "$python")" == /usr/bin/* ]]; then
  packages+=(python3-venv python3-dev)  # Debian's Python keeps venv and headers in separate packages
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing Debian packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

if [[ ! -x .venv/bin/python ]]; then
  echo "setup: creating .venv with $($python --version)"
  "$python" -m venv .venv
fi
pip=(.venv/bin/python -m pip install --quiet --disable-pip-version-check)
requirements=(scikit-build-core pybind11 numpy matplotlib lcm==1.5.3 tqdm)
if [[ $dev == 1 ]]; then
  requirements+=(pytest hypothesis "dask[distributed]")
fi
"${pip[@]}" "${requirements[@]}"
echo "setup: building and installing copulacov into .venv"
"${pip[@]}" --no-build-isolation --no-deps --config-settings=cmake.define.COPULACOV_REQUIRE_NODES=ON .
echo "setup: done; the command is .venv/bin/copulacov"
