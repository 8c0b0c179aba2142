#!/usr/bin/env bash
# Every study of docs/benchmarks.md in one command, an older build beside the current one where
# the older build can run it. Writes OUT/<study>_<build>[_<run>].json and .log, OUT/machine.txt,
# then bench/rerun_summary.py turns them into OUT/summary.md (the tables of docs/benchmarks.md)
# and OUT/stages.png (frame time by stage, before and after; needs gnuplot).
#
#   bench/rerun.sh [--new BUILD] [--old BUILD] [--out DIR] [--only a,b,...] [--quick]
#
#   --new    the build to measure (default build/)
#   --old    an older build to set beside it (its bench/ and server/ binaries); without it the
#            old columns are left out. Old binaries lacking a flag fail only their own study.
#   --only   studies to run (default all): pairs gl table big voxel moving temporal backends
#            light daemon validation
#   --quick  one frame of each at small sizes: checks that every study runs, measures nothing
#
# Run it on an idle machine: the pairs alternate old and new so that load falls on both alike, but
# the other studies run once. It takes about 30 minutes on 2 cores (`--quick`: about 3).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
new="$root/build" old="" out="$root/build/rerun" only="" quick=0
while (($#)); do
  case "$1" in
    --new) new="$2"; shift 2 ;;
    --old) old="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --only) only="$2"; shift 2 ;;
    --quick) quick=1; shift ;;
    *) echo "rerun.sh: unknown argument '$1' (see the comment at the top)" >&2; exit 2 ;;
  esac
done
for b in "$new" ${old:+"$old"}; do
  [ -x "$b/bench/render_bench" ] || { echo "rerun.sh: no $b/bench/render_bench (build it first)" >&2; exit 2; }
done
mkdir -p "$out"
cornell="$root/../shared/scenes/cornell-box-original/CornellBox-Original.glb"
atrium="$root/build/validation/scenes/atrium.glb"
wanted() { [ -z "$only" ] || [[ ",$only," == *",$1,"* ]]; }
builds() { echo new; [ -n "$old" ] && echo old; return 0; }
dir_of() { if [ "$1" = new ]; then echo "$new"; else echo "$old"; fi; }

# Frames per row and sizes: the documented ones, or one frame at small sizes with --quick.
if ((quick)); then F=(--frames 1 --warmup 0); S512=128; S256=64; S1024=128; VPLS=64,256; PAIRS=1; PATHN=4
else F=(--frames 9 --warmup 2); S512=512; S256=256; S1024=1024; VPLS=64,128,256,512,1024; PAIRS=3; PATHN=60; fi
QUIET=(--reference-size 0 --voxel-scaling "" --chart "")
NEWONLY=(--no-stencil --temporal-path 0)  # the old render_bench may lack them: see run_rb

{ date -u; uname -m; nproc; uptime; git -C "$root" rev-parse HEAD; } > "$out/machine.txt"
# One render_bench run: name, build, then its arguments. A failure is logged, not fatal.
run_rb() {
  local name="$1" b="$2"; shift 2
  echo "== $name ($b) load: $(cut -d' ' -f1-3 /proc/loadavg)"
  echo "$name $b $(cut -d' ' -f1-3 /proc/loadavg)" >> "$out/load.txt"
  "$(dir_of "$b")/bench/render_bench" "$@" --json "$out/${name}_$b.json" > "$out/${name}_$b.log" 2>&1 \
    || echo "   $name ($b) failed: see $out/${name}_$b.log"
}

if wanted pairs; then  # the headline frames, old and new alternated, the default backend
  for i in $(seq 1 "$PAIRS"); do
    for b in $(builds); do
      run_rb "pairs_demo_$i" "$b" --sizes $S512 --vpls 256 --visibility voxel "${F[@]}" "${QUIET[@]}" "${NEWONLY[@]}"
      run_rb "pairs_cornell_$i" "$b" --scene "$cornell" --sizes $S256 --vpls 256 --visibility voxel \
        "${F[@]}" "${QUIET[@]}" "${NEWONLY[@]}"
    done
  done
fi
if wanted gl; then  # the same demo frame on the GL pipeline (llvmpipe here, the GPU path)
  for b in $(builds); do
    run_rb gl_demo "$b" --backend gl --sizes $S512 --vpls 256 --visibility voxel --frames 3 --warmup 1 \
      "${QUIET[@]}" "${NEWONLY[@]}"
  done
fi
if wanted table; then  # the main table, with the stencil study and the references at 128²
  run_rb table new --sizes $S256,$S512 --vpls $VPLS --visibility both --frames 5 --warmup 1 \
    --voxel-scaling "" --temporal-path 0 --chart "$out/fps_vs_vpls.png" $( ((quick)) && echo --reference-size 32)
fi
if wanted big; then
  run_rb big new --sizes $S1024 --vpls 64,128,256 --visibility both --frames 3 --warmup 1 "${QUIET[@]}" \
    --temporal-path 0 $( ((quick)) && echo --no-stencil)
fi
if wanted voxel; then
  run_rb voxel new --sizes 64 --vpls 64 --visibility none --no-full --no-stencil --reference-size 0 \
    --frames 6 --warmup 2 --temporal-path 0 --chart "" \
    --voxel-scaling "$( ((quick)) && echo 10000 || echo 10000,100000,1000000)"
fi
if wanted moving; then
  run_rb moving new --moving "$( ((quick)) && echo 10000 || echo 10000,100000,1000000)" \
    --frames $( ((quick)) && echo 1 || echo 9) --warmup 1
fi
if wanted temporal; then
  for s in $S256 $S512; do
    run_rb "temporal_$s" new --sizes $s --vpls 256 --visibility voxel --backend cpu --no-full --no-stencil \
      --reference-size 0 --voxel-scaling "" --chart "" --frames 3 --warmup 1 --temporal-path $PATHN
  done
  # The GL pipeline's reuse (llvmpipe here: what a GPU runs), the smaller size.
  run_rb "temporal_gl_$S256" new --sizes $S256 --vpls 256 --visibility voxel --backend gl --no-full \
    --no-stencil --reference-size 0 --voxel-scaling "" --chart "" --frames 3 --warmup 1 --temporal-path $PATHN
fi
if wanted backends; then  # gl against cpu on the same frames, with the error against the exact reference
  for b in $(builds); do
    run_rb backends_demo "$b" --sizes $S256,$S512 --vpls 256 --visibility both --frames 5 --warmup 2 --compare-backends
  done
  run_rb backends_cornell new --scene "$cornell" --sizes $S256 --vpls 256 --visibility voxel --frames 5 --warmup 2 \
    --compare-backends
  [ -f "$atrium" ] && run_rb backends_atrium new --scene "$atrium" --sizes $S256 --vpls 256 --visibility voxel \
    --frames 5 --warmup 2 --compare-backends
fi
if wanted light; then
  for b in $(builds); do
    echo "== light ($b)"
    [ -x "$(dir_of "$b")/bench/light_samples_bench" ] || { echo "   light ($b): no light_samples_bench"; continue; }
    "$(dir_of "$b")/bench/light_samples_bench" --frames $( ((quick)) && echo 1 || echo 10) \
      --json "$out/light_$b.json" > "$out/light_$b.log" 2>&1 || echo "   light ($b) failed"
  done
fi
if wanted daemon; then  # the daemon on loopback: the demo, then the Cornell box uploaded
  for b in $(builds); do
    echo "== daemon ($b) load: $(cut -d' ' -f1-3 /proc/loadavg)"
    "$root/scripts/bench_daemon.sh" "$(dir_of "$b")" "$out" "$b" "$cornell" "$quick" \
      || echo "   daemon ($b) failed: see $out/daemon_*_$b.log"
  done
fi
if wanted validation; then  # against Cycles (cached images under build/validation)
  echo "== validation (new) load: $(cut -d' ' -f1-3 /proc/loadavg)"
  py=python3; "$py" -c 'import numpy, OpenImageIO' 2>/dev/null || py=/usr/bin/python3
  scenes=$( ((quick)) && echo cornell || echo all)
  args=(--arealight "$new/server/arealight" --json "$out/validation.json" --markdown "$out/validation.md")
  [ "$scenes" = all ] || args+=(--scenes "$scenes")
  "$py" "$root/bench/validation/validate.py" "${args[@]}" --variants "default,backend gl,reference exact" \
    > "$out/validation.log" 2>&1 || echo "   validation failed: see $out/validation.log"
  ((quick)) || "$py" "$root/bench/validation/validate.py" --arealight "$new/server/arealight" --scenes cornell \
    --variants default --cycles-timing --json "$out/cycles_timing.json" > "$out/cycles_timing.log" 2>&1 \
    || echo "   cycles timing failed: see $out/cycles_timing.log"
fi
echo "load at the end: $(uptime)" >> "$out/machine.txt"
/usr/bin/python3 "$root/bench/rerun_summary.py" "$out" && echo "wrote $out/summary.md"
