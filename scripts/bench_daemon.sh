#!/usr/bin/env bash
# The daemon studies of bench/rerun.sh: one build's arealightd on a free loopback port, load_bench
# against the built-in demo (4 clients, then a stream), then the Cornell box uploaded and load_bench
# against it with one client. Writes OUT/daemon_{demo,cornell}_NAME.{json,log}.
#   scripts/bench_daemon.sh BUILD OUT NAME CORNELL.glb [QUICK]
set -euo pipefail
build="$1" out="$2" name="$3" cornell="$4" quick="${5:-0}"
log="$out/daemon_server_$name.log"
"$build/server/arealightd" --port 0 --quiet > "$log" 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null; wait $pid 2>/dev/null || true' EXIT
port=""
for _ in $(seq 1 300); do  # the daemon prints its port once it listens
  port=$(sed -n 's/.*listening on http:\/\/[^:]*:\([0-9]*\).*/\1/p' "$log" | head -n1)
  [ -n "$port" ] && break
  kill -0 $pid 2>/dev/null || { echo "arealightd exited: see $log" >&2; exit 1; }
  sleep 0.1
done
[ -n "$port" ] || { echo "arealightd did not listen within 30 s: see $log" >&2; exit 1; }
if [ "$quick" = 1 ]; then n=(--requests 2 --stream-frames 4); else n=(--requests 16 --stream-frames 60); fi
"$build/bench/load_bench" --port "$port" --clients 4 "${n[@]}" --json "$out/daemon_demo_$name.json" \
  > "$out/daemon_demo_$name.log" 2>&1
curl -sf -X PUT "http://127.0.0.1:$port/v1/scenes/cornell" -H 'Content-Type: model/gltf-binary' \
  --data-binary "@$cornell" > /dev/null
"$build/bench/load_bench" --port "$port" --scene cornell --size 256 --vpls 256 --clients 1 "${n[@]}" \
  --json "$out/daemon_cornell_$name.json" > "$out/daemon_cornell_$name.log" 2>&1
