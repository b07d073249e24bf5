#!/usr/bin/env bash
# Bounded libFuzzer run of fuzz/fuzz_spec (job-spec parser + request validation), built with
# clang in its own directory. Seeds: fuzz/corpus/spec (kept in the repo, never written to).
# Usage: fuzz.test.sh [path/to/colonsim]  (the argument only locates the build directory)
# Env: COLONSIM_FUZZ_SECONDS (default 60).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
if [ $# -gt 0 ]; then BUILD="$(cd "$(dirname "$1")/.." && pwd)/fuzz-build"; else BUILD="$ROOT/build-fuzz"; fi
SECONDS_BUDGET="${COLONSIM_FUZZ_SECONDS:-60}"
if ! command -v clang++ >/dev/null; then echo "fuzz: clang++ not installed" >&2; exit 1; fi
cmake -S "$ROOT/fuzz" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ >/dev/null
cmake --build "$BUILD" -j2 --target fuzz_spec
NEW="$(mktemp -d)"
ART="$(mktemp -d)"
trap 'rm -rf "$NEW" "$ART"' EXIT
"$BUILD/fuzz_spec" -max_total_time="$SECONDS_BUDGET" -timeout=10 -rss_limit_mb=2048 -max_len=16384 \
  -dict="$ROOT/fuzz/spec.dict" -artifact_prefix="$ART/" -print_final_stats=1 \
  "$NEW" "$ROOT/fuzz/corpus/spec"
echo "fuzz: no crash in ${SECONDS_BUDGET} s; $(ls "$NEW" | wc -l) new inputs (not kept)"
