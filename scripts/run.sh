#!/usr/bin/env bash
# The main job: installs what is missing, builds, renders the built-in demo scene with no
# arguments (out/demo.png, 512x512), then serves it with arealightd on http://127.0.0.1:8080
# (scene id "demo") until stopped. Extra arguments go to arealightd.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$root/build}"
"$root/scripts/setup.sh"
mkdir -p "$root/out"
(cd "$root/out" && "$build/server/arealight" render -o demo.png)
if [ -x "$build/server/arealightd" ]; then
  exec "$build/server/arealightd" "$@"
fi
