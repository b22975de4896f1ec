#!/usr/bin/env bash
# Sets up copulacov from this checkout: Debian packages, a virtual environment in .venv and the package
# (C++ core + pybind11 extension + the `copulacov` command) built and installed into it.
#   tools/setup.sh          what running needs
#   tools/setup.sh --dev    plus GoogleTest, Google Benchmark, pytest and hypothesis, pandas and xarray (the
#                           `analysis` extra, so that its tests run), and the linters of tools/lint.sh
#                           (ruff, mypy, pybind11-stubgen, clang-format, clang-tidy from PyPI, pinned: Debian 12
#                           and 13 ship different clang-format versions, which format the same code differently,
#                           and another ruff or pybind11-stubgen writes other stubs), and Sphinx for the API
#                           reference (tools/build_api_docs.sh)
#   tools/setup.sh --ros    plus ROS 1 from Debian (roscpp, message headers, roslaunch, rospy) for the ROS bridge,
#                           when this Debian release has them (docs/ros.md); otherwise the bridge is skipped
# Idempotent: packages already present are not reinstalled; the C++ build is incremental (build/).
set -euo pipefail
cd "$(dirname "$0")/.."

dev=0
ros=0
for arg in "$@"; do
  case "$arg" in
    --dev) dev=1 ;;
    --ros) ros=1 ;;
    *) echo "tools/setup.sh: unknown option '$arg' (use --dev, --ros)" >&2; exit 2 ;;
  esac
done

packages=(g++ make cmake ninja-build pkg-config libeigen3-dev libtomlplusplus-dev libcli11-dev libglib2.0-dev libsodium-dev iproute2 nftables)
if [[ $dev == 1 ]]; then
  packages+=(libgtest-dev libgmock-dev libbenchmark-dev clang)  # clang: libFuzzer (tools/fuzz.sh)
fi
python=${PYTHON:-python3}
if ! command -v "$python" >/dev/null 2>&1; then
  packages+=(python3 python3-venv python3-dev)
  python=/usr/bin/python3
elif [[ "$(command -v "$python")" == /usr/bin/* ]]; then
  packages+=(python3-venv python3-dev)  # Debian's Python keeps venv and headers in separate packages
fi

installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }
if [[ $ros == 1 ]]; then
  ros_packages=(libroscpp-dev libgeometry-msgs-dev libnav-msgs-dev libvisualization-msgs-dev
                python3-rospy python3-roslaunch rosout python3-geometry-msgs python3-nav-msgs)
  ros_missing=()
  for p in "${ros_packages[@]}"; do installed "$p" || ros_missing+=("$p"); done
  if ((${#ros_missing[@]})); then
    apt-get update -qq
    unavailable=()
    for p in "${ros_missing[@]}"; do apt-cache show "$p" >/dev/null 2>&1 || unavailable+=("$p"); done
    if ((${#unavailable[@]})); then
      echo "setup: ROS 1 is not available from this Debian release (no ${unavailable[*]}): the ROS bridge is skipped"
    else
      packages+=("${ros_missing[@]}")
    fi
  fi
fi

missing=()
for p in "${packages[@]}"; do
  installed "$p" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing Debian packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
if [[ $dev == 1 ]]; then
  # The sanitizers' and libFuzzer's runtime libraries (tools/fuzz.sh, tools/test_sanitizers.sh with clang) come in
  # a package of their own beside clang, named after its version (libclang-rt-14-dev on Debian 12), which
  # clang does not depend on.
  clang_major=$(clang --version | sed -n 's/.*clang version \([0-9][0-9]*\).*/\1/p' | head -n 1)
  runtime="libclang-rt-${clang_major}-dev"
  if [[ -n $clang_major ]] && ! installed "$runtime"; then
    apt-cache show "$runtime" >/dev/null 2>&1 || apt-get update -qq
    if apt-cache show "$runtime" >/dev/null 2>&1; then
      echo "setup: installing Debian package: $runtime"
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$runtime" >/dev/null
    else  # older releases ship the runtime inside libclang-common-N-dev, which clang depends on
      echo "setup: no $runtime in this Debian release: clang's own packages carry its runtime"
    fi
  fi
fi

if [[ ! -x .venv/bin/python ]]; then
  echo "setup: creating .venv with $($python --version)"
  "$python" -m venv .venv
fi
pip=(.venv/bin/python -m pip install --quiet --disable-pip-version-check)
# pybind11 pinned: the signatures it writes into the extension are what python/copulacov/_core.pyi is generated from.
# mcap pinned: copulacov replay/launch --mcap writes files with it (docs/mcap.md).
# tomli-w pinned: copulacov.ScenarioSpec.to_toml's text is its output.
requirements=("scikit-build-core>=0.11" pybind11==3.1.0 numpy matplotlib lcm==1.5.3 tqdm pynacl mcap==1.6.0
              tomli-w==1.2.0)
if [[ $dev == 1 ]]; then
  requirements+=(pytest hypothesis "dask[distributed]" pandas==3.1.2 xarray==2026.9.0 ruff==0.17.8 mypy==2.5.0 types-tqdm==4.70.0.20261217
                 pybind11-stubgen==3.0.0 clang-format==23.1.5 clang-tidy==23.1.7 sphinx==9.0.4
                 nbformat==5.11.1 nbclient==0.11.0 ipykernel==7.4.0)  # the examples' notebook, executed by a test
fi
"${pip[@]}" "${requirements[@]}"
echo "setup: building and installing copulacov into .venv"
"${pip[@]}" --no-build-isolation --no-deps --config-settings=cmake.define.COPULACOV_REQUIRE_NODES=ON .
echo "setup: done; the command is .venv/bin/copulacov"
