#!/usr/bin/env bash
# The README's run command: installs dependencies, builds when needed, starts the daemon on
# 127.0.0.1:8080 with its database under var/. Extra arguments go to `colonsim serve` (e.g.
# --port 8081). COLONSIM_NO_INSTALL=1 skips the dependency check (deploy/install-deps.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
[ "${COLONSIM_NO_INSTALL:-0}" = 1 ] || ./deploy/install-deps.sh
BUILD_DIR="${COLONSIM_BUILD_DIR:-build}"
BIN="$BUILD_DIR/bin/colonsim"
# Build only when the binary is missing or a file it is built from (the C++ sources, the CMake
# files, the OpenAPI document it embeds) is newer than it: a start with nothing changed runs
# neither CMake nor the compiler. The dashboard (web_static/) is served from its folder as is. With a configured build directory only
# the colonsim target is built (CMake configures again by itself when a CMakeLists.txt changed).
stale() {
  [ -x "$BIN" ] || return 0
  [ -n "$(find CMakeLists.txt cmake solver jobs server bench api_schema \
    -type f -newer "$BIN" -print -quit 2>/dev/null)" ]
}
if stale; then
  if [ -f "$BUILD_DIR/CMakeCache.txt" ]; then
    echo "run.sh: sources changed since $BIN was built: building it" >&2
    cmake --build "$BUILD_DIR" --target colonsim -j "${COLONSIM_BUILD_JOBS:-$(nproc)}" >&2
  else
    ./deploy/build.sh
  fi
fi
mkdir -p var
# The daemon logs "listening on http://HOST:PORT/" (the dashboard) once it has bound the port.
# Later --host, --port and --db arguments override these (the last value counts).
# OpenMP threads sleep at barriers unless the caller chose otherwise: on a machine shared with
# other busy processes libgomp's default spinning made a 2-thread job 17x slower (docs/solver.md).
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-passive}"
exec "$BIN" serve --host 127.0.0.1 --port 8080 --db var/colonsim.db "$@"
