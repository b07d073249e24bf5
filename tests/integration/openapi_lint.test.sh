#!/usr/bin/env bash
# Lints api_schema/openapi.json with @redocly/cli (node_modules, from package.json); warnings fail.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
REDOCLY="$ROOT/node_modules/.bin/redocly"
if [ ! -x "$REDOCLY" ]; then echo "openapi_lint: run npm ci first ($REDOCLY missing)" >&2; exit 1; fi
cd "$ROOT"
# recommended-strict: the recommended rules with every warning an error, so that an example that
# does not conform to its schema (no-invalid-media-type-examples, a warning in "recommended")
# fails here: the examples are how the schema is checked against what the server accepts
# (tests/unit/server/test_openapi_examples.cpp runs the same examples through the validators).
timeout 300 "$REDOCLY" lint --config api_schema/redocly.yaml --extends recommended-strict \
  --format stylish api_schema/openapi.json
