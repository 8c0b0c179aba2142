#!/usr/bin/env bash
# The independent validation: arealight against Blender Cycles (a benchmark, not a test).
# Installs what it needs only when asked for (Blender, numpy, OpenImageIO's python module), builds
# arealight unless a binary is given, then runs bench/validation/validate.py.
#   scripts/validation.sh                       everything, writes docs/validation/ and the table
#   scripts/validation.sh --deps                install only
#   AREALIGHT=/path/to/arealight scripts/validation.sh --scenes cornell --variants default
#   scripts/validation.sh --variant 'res 128=--voxel-res 128'   one more variant (CLI flags)
# Arguments other than --deps go to validate.py (see its --help). The work folder (Cycles images,
# cached between runs; delete it or pass --force-cycles after changing a scene) is build/validation.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PACKAGES=(blender python3-numpy python3-openimageio)

"$root/scripts/apt_install.sh" validation "${PACKAGES[@]}"
[ "${1:-}" = "--deps" ] && exit 0

if [ -z "${AREALIGHT:-}" ]; then
  build="${BUILD_DIR:-$root/build}"
  if [ ! -x "$build/server/arealight" ]; then
    "$root/scripts/setup.sh"
  fi
  export AREALIGHT="$build/server/arealight"
fi

# Debian's python3 has the numpy and OpenImageIO modules; a python3 earlier on PATH may not.
py=python3
if ! "$py" -c 'import numpy, OpenImageIO' 2>/dev/null; then py=/usr/bin/python3; fi

if (($# == 0)); then
  set -- --images "$root/docs/validation" --markdown "$root/docs/validation/table.md" \
    --json "$root/docs/validation/results.json" --brdf --cycles-timing --temporal --tv
fi
exec nice "$py" "$root/bench/validation/validate.py" "$@"
