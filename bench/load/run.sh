#!/usr/bin/env bash
# Load benchmark (not a test): 50 concurrent clients poll job resources for 30 s while two jobs
# run. Prints the load client's JSON (errors target 0, p99 target < 10 ms) plus machine/commit.
# Usage: bench/load/run.sh [path/to/colonsim] [--real]
#   --real   run the two jobs with the solver (coarse mesh) instead of `serve --fake-runner`
# Env: CLIENTS (50), DURATION_S (30).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
BIN="${1:-$ROOT/build/bin/colonsim}"
REAL=0
[ "${2:-}" = "--real" ] && REAL=1
CLIENTS="${CLIENTS:-50}"
DURATION="${DURATION_S:-30}"
WORK="$(mktemp -d)"
cleanup() { [ -n "${PID:-}" ] && kill -INT "$PID" 2>/dev/null && wait "$PID" 2>/dev/null; rm -rf "$WORK"; }
trap cleanup EXIT
g++ -std=c++20 -O2 -DCPPHTTPLIB_OPENSSL_SUPPORT -DCPPHTTPLIB_ZLIB_SUPPORT -DCPPHTTPLIB_BROTLI_SUPPORT \
  -o "$WORK/load_client" "$ROOT/bench/load/load_client.cpp" -lcpp-httplib -lpthread
ARGS=(--log-level warn serve --host 127.0.0.1 --port 0 --port-file "$WORK/port" --db "$WORK/jobs.db" --workers 2)
[ "$REAL" = 0 ] && ARGS+=(--fake-runner)
"$BIN" "${ARGS[@]}" 2>"$WORK/daemon.log" &
PID=$!
for _ in $(seq 100); do [ -s "$WORK/port" ] && break; sleep 0.1; done
if [ ! -s "$WORK/port" ]; then cat "$WORK/daemon.log" >&2; exit 1; fi
PORT="$(cat "$WORK/port")"
if [ "$REAL" = 0 ]; then
  BODY='{"scope": "UTC", "beta_deg": 30, "material": "he2019", "end_time_s": 60}'
else
  BODY='{"scope": "UTC", "beta_deg": 30, "material": "he2019", "mesh": "coarse"}'
fi
IDS=()
for _ in 1 2; do
  IDS+=("$(curl -fsS -X POST -H 'Content-Type: application/json' -d "$BODY" "http://127.0.0.1:$PORT/api/v1/jobs" \
    | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')")
done
sleep 1
"$WORK/load_client" "$PORT" "$CLIENTS" "$DURATION" "/api/v1/jobs/${IDS[0]}" "/api/v1/jobs/${IDS[1]}" \
  > "$WORK/result.json" || true
STATES="$(for id in "${IDS[@]}"; do curl -fsS "http://127.0.0.1:$PORT/api/v1/jobs/$id" \
  | python3 -c 'import json,sys; print(json.load(sys.stdin)["state"])'; done | paste -sd, -)"
python3 - "$WORK/result.json" "$STATES" "$REAL" "$(git -C "$ROOT" rev-parse --short=12 HEAD 2>/dev/null || echo unknown)" <<'PY'
import json, sys, platform, os
r = json.load(open(sys.argv[1]))
r.update({"job_states_after": sys.argv[2], "runner": "solver" if sys.argv[3] == "1" else "fake",
          "machine": f"{platform.node()} {platform.machine()} {os.cpu_count()} cpus", "commit": sys.argv[4]})
print(json.dumps(r))
PY
