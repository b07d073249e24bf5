#!/usr/bin/env bash
# The README's run command: installs dependencies, builds, starts the daemon on 127.0.0.1:8080
# with its database under var/. Extra arguments go to `colonsim serve` (e.g. --port 8081).
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/install-deps.sh
./deploy/build.sh
mkdir -p var
BIN="${COLONSIM_BUILD_DIR:-build}/bin/colonsim"
# The daemon logs "listening on http://HOST:PORT/" (the dashboard) once it has bound the port.
# Later --host, --port and --db arguments override these (the last value counts).
# OpenMP threads sleep at barriers unless the caller chose otherwise: on a machine shared with
# other busy processes libgomp's default spinning made a 2-thread job 17x slower (docs/solver.md).
export OMP_WAIT_POLICY="${OMP_WAIT_POLICY:-passive}"
exec "$BIN" serve --host 127.0.0.1 --port 8080 --db var/colonsim.db "$@"
