cmake_minimum_required(VERSION 3.25)
project(tunebench VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the experiments are the product, and they must be fast.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(TUNEBENCH_BUILD_TESTS "Build the GoogleTest suite" ON)
option(TUNEBENCH_BUILD_BENCHMARKS "Build the Google Benchmark suite" ON)
option(TUNEBENCH_BUILD_PYTHON "Build the tunebench Python module (python/, pybind11)" ON)
# AddressSanitizer + UndefinedBehaviorSanitizer (with float-cast-overflow), for a separate build
# folder; not part of the default test command. scripts/sanitize.sh configures, builds and tests:
#   cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTUNEBENCH_SANITIZE=ON
option(TUNEBENCH_SANITIZE "Build with -fsanitize=address,undefined,float-cast-overflow" OFF)
if(TUNEBENCH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  # Under ASan, Eigen switches to its own aligned allocator, which frees memory that the
  # prebuilt libpagmo/libceres allocated with plain malloc (a false heap-buffer-overflow); ASan's
  # malloc is 16-byte aligned, so keep Eigen's normal allocation, as those libraries use.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)           # header-only: Odeint
find_package(fmt REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(TBB REQUIRED)
find_package(NLopt REQUIRED)
find_package(Ceres REQUIRED)
find_package(ZLIB REQUIRED)                 # experiments/io/gzip: compact tables and the run archive

# Warnings are part of the contract: -Wall -Wextra -Wpedantic clean.
add_library(tunebench_warnings INTERFACE)
target_compile_options(tunebench_warnings INTERFACE -Wall -Wextra -Wpedantic)

# The Python module links the static libraries into a shared object: they are built as
# position-independent code (no -mfma or -ffast-math anywhere, so the bits do not change).
if(TUNEBENCH_BUILD_PYTHON)
  # Debian's NumPy, SciPy and Optuna live under /usr/bin/python3, which a pyenv python3 on PATH
  # does not see: build for that interpreter when it is there.
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  find_package(Python COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG)
  if(pybind11_FOUND)
    set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  else()
    message(STATUS "tunebench: pybind11 not found, the Python module is not built (scripts/bootstrap.sh installs it)")
  endif()
endif()

add_subdirectory(lib)
add_subdirectory(tuners)
add_subdirectory(experiments)
if(TUNEBENCH_BUILD_PYTHON AND pybind11_FOUND)
  add_subdirectory(python)
endif()
if(TUNEBENCH_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(TUNEBENCH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  # The program end to end: help, outputs, and bad input that writes nothing.
  add_test(NAME cli_end_to_end
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/cli_test.sh $<TARGET_FILE:tunebench>)
  # A single-node Slurm cluster on 127.0.0.1 runs scripts/slurm_sweep.sh; skipped (exit 77) when
  # Slurm and munge are not installed.
  add_test(NAME slurm_cluster
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/slurm_test.sh $<TARGET_FILE:tunebench>)
  set_tests_properties(slurm_cluster PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
  # notebooks-data/tunebench.ipynb executed headless on small outputs; prints SKIPPED without
  # jupyter-nbconvert.
  add_test(NAME notebook
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/notebook_test.sh $<TARGET_FILE:tunebench>)
  # Bring your own tuner: examples/ (SciPy, Optuna) through the Python module and the protocol,
  # graded in one compare beside native tuners; skipped (77) without the module or the packages.
  add_test(NAME external_tuners
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/external_tuners_test.sh $<TARGET_FILE:tunebench>
                   ${PROJECT_BINARY_DIR}/python)
  set_tests_properties(external_tuners PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
  # plotting.save_all: parallel figures are the serial bytes; reuse only while nothing changed.
  add_test(NAME figures COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/figures_test.py)
  set_tests_properties(figures PROPERTIES SKIP_RETURN_CODE 77)
  # report.html (notebooks-data/report.py) of a compare, a sweep and a reproduction, opened in
  # headless Chromium: renders without console errors, holds every figure and table; keeps a
  # screenshot in the build folder. Skipped (77) without chromium.
  add_test(NAME report_browser
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/report_browser_test.sh $<TARGET_FILE:tunebench>
                   ${PROJECT_BINARY_DIR}/report-artefacts)
  set_tests_properties(report_browser PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
  # The README's and docs' result numbers are the committed result files' (generated blocks), and
  # those were made by this build's tuner set and suite.
  add_test(NAME readme_numbers
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/readme_numbers_test.py
                   $<TARGET_FILE:tunebench>)
endif()
