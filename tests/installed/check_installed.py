"""What a user of the installed C++ library gets (find_package(copulacov), README): installs a build into a
temporary prefix, then builds a separate CMake project against it with each C++ compiler found (the build's
own, and Clang when it is installed):

- every installed header, included alone in its own translation unit, compiles with -std=c++17 (no GNU
  extensions), -pedantic -Wall -Wextra -Werror: a header needs nothing it does not include itself and uses no
  extension a pedantic build refuses;
- the exported targets carry -ffp-contract=off (cpp/core/CMakeLists.txt says why) to what is built with them;
- with the build's compiler, a program linked to copulacov::scenario loads the paper's scenario and prints its
  robot count, which must be 3.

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

#include <copulacov/scenario_loader.hpp>

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  const copulacov::Scenario s = copulacov::load_scenario_file(argv[1]);
  std::printf("%zu\\n", s.robots.size());
  return 0;
}
"""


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
                if proc.returncode != 0 or proc.stdout.strip() != "3":
                    sys.exit(f"load_paper: exit {proc.returncode}, printed {proc.stdout!r} {proc.stderr!r}")
                print(f"{cxx}: a program linked to copulacov::scenario loads the paper's scenario (3 robots)")


if __name__ == "__main__":
    main()
