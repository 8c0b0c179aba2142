#!/usr/bin/env bash
# Installs the npm packages the tests use (Redocly's OpenAPI linter, ajv, playwright-core) from
# package-lock.json with `npm ci`, only when node_modules is missing or older than the lockfile.
# playwright-core drives the system's Chromium: no browser is downloaded.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
stamp="node_modules/.lock-sha256"
want="$(sha256sum package-lock.json | cut -d' ' -f1)"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  exit 0
fi
echo "setup: npm ci (package-lock.json)"
PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error
echo "$want" > "$stamp"
