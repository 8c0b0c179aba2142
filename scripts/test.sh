#!/usr/bin/env bash
# Installs what is missing, builds (Release, warnings as errors) and runs every test with CTest.
# Extra arguments go to ctest (e.g. `scripts/test.sh -L unit` for the fast set).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build}"
"$root/scripts/setup.sh"
cd "$build"
ctest --output-on-failure --parallel "$(nproc)" --timeout 900 "$@"
