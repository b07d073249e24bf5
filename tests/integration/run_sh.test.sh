#!/usr/bin/env bash
# deploy/run.sh builds only when a source is newer than the binary: with a fresh binary it runs
# no CMake at all; with an older one it builds the colonsim target of the configured build
# directory; without a configured one it runs deploy/build.sh. cmake is a stub here that records
# its arguments (no real build), the binary a copy of the one under test, started with --help.
set -euo pipefail
BIN="$1"
SRC="$(cd "$(dirname "$0")/../.." && pwd)"
T="$(mktemp -d)"
trap 'rm -rf "$T"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
mkdir -p "$T/stub" "$T/build/bin"
cat > "$T/stub/cmake" <<STUB
#!/usr/bin/env bash
echo "cmake \$*" >> "$T/cmake.log"
STUB
chmod +x "$T/stub/cmake"
cp "$BIN" "$T/build/bin/colonsim"
run() {
  rm -f "$T/cmake.log"
  PATH="$T/stub:$PATH" COLONSIM_NO_INSTALL=1 COLONSIM_BUILD_DIR="$T/build" \
    bash "$SRC/deploy/run.sh" --help > "$T/out" 2>&1 || fail "run.sh --help: $(cat "$T/out")"
  grep -q -- "--port" "$T/out" || fail "no serve help: $(cat "$T/out")"
}
# 1. A binary newer than every source: no cmake call.
touch "$T/build/bin/colonsim"
run
[ ! -s "$T/cmake.log" ] || fail "cmake ran although nothing changed: $(cat "$T/cmake.log")"
# 2. An older binary in a configured build directory: cmake --build of the colonsim target only.
touch "$T/build/CMakeCache.txt"
touch -d '2000-01-01' "$T/build/bin/colonsim"
run
[ "$(wc -l < "$T/cmake.log")" = 1 ] || fail "expected one cmake call: $(cat "$T/cmake.log")"
grep -q -- "--build $T/build --target colonsim" "$T/cmake.log" || fail "$(cat "$T/cmake.log")"
# 3. No configured build directory: deploy/build.sh (configure, then build).
rm "$T/build/CMakeCache.txt"
run
grep -q -- "-S . -B $T/build" "$T/cmake.log" || fail "build.sh did not configure: $(cat "$T/cmake.log")"
echo "run.sh builds only when needed: ok"
