#!/usr/bin/env bash
# Lints api_schema/openapi.json with @redocly/cli (node_modules, from package.json).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
REDOCLY="$ROOT/node_modules/.bin/redocly"
if [ ! -x "$REDOCLY" ]; then echo "openapi_lint: run npm ci first ($REDOCLY missing)" >&2; exit 1; fi
cd "$ROOT"
timeout 300 "$REDOCLY" lint --config api_schema/redocly.yaml --format stylish api_schema/openapi.json
