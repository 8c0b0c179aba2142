#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan + fuzzer coverage) in build-fuzz and runs
# each for FUZZ_SECONDS (default 30). Seeds: tests/fuzz/corpus/<target> and, for glTF, the shared
# scenes (../shared/scenes from the repository root, read in place). New inputs collect in
# build-fuzz/corpus/<target>; a crash leaves its input in build-fuzz and fails the script.
#   scripts/fuzz.sh                 every target, 30 s each
#   FUZZ_SECONDS=600 scripts/fuzz.sh fuzz_gltf
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${FUZZ_BUILD_DIR:-$root/build-fuzz}"
seconds="${FUZZ_SECONDS:-30}"
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(fuzz_gltf fuzz_json_bodies fuzz_image fuzz_video)

CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DAREALIGHT_FUZZ=ON -DAREALIGHT_TESTS=OFF >/dev/null
cmake --build "$build" --parallel "$(nproc)" --target "${targets[@]}"

for t in "${targets[@]}"; do
  name="${t#fuzz_}"
  work="$build/corpus/$name"
  mkdir -p "$work"
  seeds=("$root/tests/fuzz/corpus/$name")
  if [ "$name" = gltf ] && [ -d "$root/../shared/scenes" ]; then seeds+=("$root/../shared/scenes"); fi
  echo "== $t for ${seconds}s"
  # -rss_limit_mb: the daemon's own limits keep an input well below this; a leak or an unbounded
  # allocation trips it. Timeouts: one input may not take 10 s.
  # Full malloc stacks, so the suppressions (OpenImageIO inside libpng errors) match.
  (cd "$build" && ASAN_OPTIONS="detect_leaks=1:fast_unwind_on_malloc=0" UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
    LSAN_OPTIONS="suppressions=$root/tests/lsan.supp" \
    "$build/tests/fuzz/$t" -seed="${FUZZ_SEED:-1}" -max_total_time="$seconds" -rss_limit_mb=3072 -timeout=10 \
    -max_len=1048576 -print_final_stats=1 "$work" "${seeds[@]}" > "$build/$t.log" 2>&1 || { tail -n 60 "$build/$t.log"; exit 1; }
  tail -n 6 "$build/$t.log")
done
