"""What a user of the installed C++ library gets (find_package(copulacov), README): installs a build into a
temporary prefix, then builds a separate CMake project against it with each C++ compiler found (the build's
own, and Clang when it is installed):

- every installed header, included alone in its own translation unit, compiles with -std=c++17 (no GNU
  extensions), -pedantic -Wall -Wextra -Werror: a header needs nothing it does not include itself and uses no
  extension a pedantic build refuses;
- no installed header uses the extensions of the fast kernels that -pedantic lets through (vector types,
  __int128, builtins), and the internal kernel headers (cpp/core/internal/) are not installed;
- the exported targets carry -ffp-contract=off (cpp/core/CMakeLists.txt says why) to what is built with them;
- with the build's compiler, a program linked to copulacov::scenario loads the paper's scenario, runs its first
  second through the installed simulator and prints the robot count, the grid's cell count (through the
  forwarding header coverage_grid.hpp), the link count of the start (team_maps.hpp), the steps run and whether
  robot 0's map and the union hold coverage, which must be 3, 10201, 6, 10 and 1.

    python tests/installed/check_installed.py BUILD_DIR CXX_COMPILER SOURCE_DIR
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

CONSUMER = """cmake_minimum_required(VERSION 3.16)
project(copulacov_consumer CXX)
find_package(copulacov REQUIRED)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
file(GLOB headers RELATIVE ${HEADER_DIR} ${HEADER_DIR}/copulacov/*.hpp)
set(units)
foreach(header ${headers})
  string(MAKE_C_IDENTIFIER ${header} unit)
  file(WRITE ${CMAKE_BINARY_DIR}/${unit}.cc "#include <${header}>\\n")
  list(APPEND units ${CMAKE_BINARY_DIR}/${unit}.cc)
endforeach()
add_library(each_header_alone OBJECT ${units})
target_link_libraries(each_header_alone PRIVATE copulacov::core copulacov::scenario)
target_compile_options(each_header_alone PRIVATE -pedantic -Wall -Wextra -Werror)
if(LINK_PROGRAM)
  add_executable(load_paper load_paper.cc)
  target_link_libraries(load_paper PRIVATE copulacov::scenario)
endif()
"""

PROGRAM = """#include <cstdio>
#include <vector>

#include <copulacov/coverage_grid.hpp>
#include <copulacov/scenario_loader.hpp>
#include <copulacov/simulator.hpp>
#include <copulacov/team_maps.hpp>

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  const copulacov::Scenario s = copulacov::load_scenario_file(argv[1]);
  const copulacov::GridGeometry& grid = s.domain.grid;
  std::vector<copulacov::Vector2d> positions;
  for (const copulacov::RobotConfig& robot : s.robots) positions.push_back(robot.position_m);
  std::size_t links = 0;
  for (const std::vector<int>& near : copulacov::link_graph(s, positions)) links += near.size();
  copulacov::Simulator simulator(s);
  while (simulator.time_s() < 1.0 - 1e-9) simulator.step();
  const bool sensed = simulator.map_values(0).maxCoeff() > 0.0 && simulator.union_values().sum() > 0.0;
  std::printf("%zu %d %zu %.0f %d\\n", s.robots.size(), grid.cells(), links, simulator.time_s() / s.simulation.dt_s,
              sensed ? 1 : 0);
  return 0;
}
"""

# Extensions -pedantic lets through (behind __extension__, or attributes), which the fast kernels use and an
# installed header must not. (GCC's and Clang's common function attributes, such as errors.hpp's cold, are fine.)
EXTENSIONS = ("__int128", "__builtin_", "__extension__", "vector_size")


def run(argv: list[str]) -> None:
    proc = subprocess.run(argv, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(argv)}\n{proc.stdout[-6000:]}{proc.stderr[-6000:]}")


def main() -> None:
    build, compiler, source = Path(sys.argv[1]), sys.argv[2], Path(sys.argv[3])
    compilers = [compiler] + [
        c for c in [shutil.which("clang++")] if c and Path(c).resolve() != Path(compiler).resolve()
    ]
    with tempfile.TemporaryDirectory() as tmp:
        prefix = Path(tmp) / "prefix"
        run(["cmake", "--install", str(build), "--prefix", str(prefix)])
        headers = sorted((prefix / "include" / "copulacov").glob("*.hpp"))
        if len(headers) < 10:
            sys.exit(f"only {len(headers)} headers installed under {prefix / 'include'}")
        internal = sorted((source / "cpp" / "core" / "internal").rglob("*.hpp"))
        installed = {h.relative_to(prefix / "include") for h in (prefix / "include").rglob("*.hpp")}
        leaked = [str(h) for h in internal if h.relative_to(source / "cpp" / "core" / "internal") in installed]
        if not internal or leaked:
            sys.exit(f"internal headers: {len(internal)} found, installed: {leaked}")
        for header in headers:
            used = [word for word in EXTENSIONS if word in header.read_text()]
            if used:
                sys.exit(f"installed header {header.name} uses compiler extensions: {', '.join(used)}")
        project = Path(tmp) / "consumer"
        project.mkdir()
        (project / "CMakeLists.txt").write_text(CONSUMER)
        (project / "load_paper.cc").write_text(PROGRAM)
        for k, cxx in enumerate(compilers):
            out = Path(tmp) / f"build{k}"
            link = k == 0  # the libraries are the build compiler's (with its link-time optimisation)
            run(
                [
                    "cmake",
                    "-S",
                    str(project),
                    "-B",
                    str(out),
                    "-G",
                    "Ninja",
                    f"-DCMAKE_CXX_COMPILER={cxx}",
                    f"-DCMAKE_PREFIX_PATH={prefix}",
                    f"-DHEADER_DIR={prefix / 'include'}",
                    f"-DLINK_PROGRAM={'ON' if link else 'OFF'}",
                    "-DCMAKE_BUILD_TYPE=Release",
                    "-DCMAKE_EXPORT_COMPILE_COMMANDS=ON",
                ]
            )
            run(["cmake", "--build", str(out)])
            commands = json.loads((out / "compile_commands.json").read_text())
            missing = [c["file"] for c in commands if "-ffp-contract=off" not in c["command"]]
            if missing:
                sys.exit(f"{cxx}: copulacov::core did not pass -ffp-contract=off to {missing}")
            print(f"{cxx}: {len(headers)} installed headers compile alone, pedantically")
            if link:
                proc = subprocess.run(
                    [str(out / "load_paper"), str(source / "scenarios" / "paper_simulation.toml")],
                    capture_output=True,
                    text=True,
                )
                if proc.returncode != 0 or proc.stdout.strip() != "3 10201 6 10 1":
                    sys.exit(f"load_paper: exit {proc.returncode}, printed {proc.stdout!r} {proc.stderr!r}")
                print(f"{cxx}: a program linked to copulacov::scenario loads and runs the paper's scenario")


if __name__ == "__main__":
    main()
