#!/usr/bin/env bash
# Installs what is missing, builds (Release, warnings as errors), builds the unit tests with
# AddressSanitizer + UndefinedBehaviorSanitizer and runs them, then runs every test with CTest.
# Arguments go to ctest (e.g. `scripts/test.sh -L unit` for the fast set); with arguments, or with
# AREALIGHT_SKIP_SANITIZE=1, the sanitizer stage is skipped; likewise the libFuzzer stage
# (scripts/fuzz.sh, 30 s per target) with AREALIGHT_SKIP_FUZZ=1.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build}"
"$root/scripts/setup.sh"
if [ "$#" -eq 0 ] && [ "${AREALIGHT_SKIP_SANITIZE:-0}" != "1" ]; then
  asan="$root/build-asan"
  echo "== unit tests under ASan + UBSan ($asan)"
  cmake -S "$root" -B "$asan" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DAREALIGHT_SANITIZE=ON \
        -DAREALIGHT_WERROR=ON >/dev/null
  cmake --build "$asan" --parallel "$(nproc)" --target test_unit
  # The suppression covers a leak inside OpenImageIO when libpng aborts on a corrupt file.
  LSAN_OPTIONS="suppressions=$root/tests/lsan.supp" UBSAN_OPTIONS="print_stacktrace=1" \
    "$asan/tests/test_unit" --gtest_brief=1
fi

if [ "$#" -eq 0 ] && [ "${AREALIGHT_SKIP_FUZZ:-0}" != "1" ]; then
  echo "== libFuzzer targets, ${FUZZ_SECONDS:-30} s each"
  "$root/scripts/fuzz.sh"
fi

(cd "$build" && ctest --output-on-failure --parallel "$(nproc)" --timeout 900 "$@")
