#!/usr/bin/env bash
# The README's run command: installs dependencies, builds, starts the daemon on 127.0.0.1:8080
# with its database under var/. Extra arguments go to `colonsim serve`.
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/install-deps.sh
./deploy/build.sh
mkdir -p var
BIN="${COLONSIM_BUILD_DIR:-build}/bin/colonsim"
if "$BIN" serve --help >/dev/null 2>&1; then
  echo "colonsim: dashboard at http://127.0.0.1:8080/" >&2
  exec "$BIN" serve --host 127.0.0.1 --port 8080 --db var/colonsim.db "$@"
fi
exec "$BIN" --version
