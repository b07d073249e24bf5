#!/usr/bin/env bash
# The README's test command: installs dependencies, builds, runs the whole suite (all labels).
# Exits non-zero when any test fails. Pass a ctest label regex as $1 to run a subset (e.g. unit).
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/install-deps.sh
./deploy/build.sh
BUILD_DIR="${COLONSIM_BUILD_DIR:-build}"
mkdir -p "$BUILD_DIR/test-artifacts"
label_args=()
[ $# -gt 0 ] && label_args=(-L "$1")
cd "$BUILD_DIR"
ctest --output-on-failure --no-tests=error -j 2 --timeout 900 "${label_args[@]}" </dev/null
