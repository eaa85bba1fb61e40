#!/usr/bin/env bash
# The sanitizer check (not part of scripts/test.sh): builds everything with AddressSanitizer and
# UndefinedBehaviorSanitizer (plus -fsanitize=float-cast-overflow) in its own folder, then runs
# every test. Any report stops the test that triggered it.
#
#   bash scripts/sanitize.sh [ctest arguments, e.g. -R hardening]
#
# Build folder: $TUNEBENCH_ASAN_BUILD_DIR (default build-asan). Slower than the Release build
# (about 2-3× per experiment), so the tests take a few minutes.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
BUILD_DIR="${TUNEBENCH_ASAN_BUILD_DIR:-build-asan}"
# Installs what is missing and configures the sanitizer folder on its first run.
TUNEBENCH_BUILD_DIR="$BUILD_DIR" TUNEBENCH_CONFIGURE_ARGS="-DTUNEBENCH_SANITIZE=ON -DTUNEBENCH_BUILD_BENCHMARKS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo" \
  scripts/bootstrap.sh
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0:strict_string_checks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
# The Python module is instrumented too; tests that import it in /usr/bin/python3 preload these.
export TUNEBENCH_SANITIZER_PRELOAD="$(g++ -print-file-name=libasan.so) $(g++ -print-file-name=libubsan.so)"
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "${TUNEBENCH_JOBS:-$(nproc)}" "$@"
