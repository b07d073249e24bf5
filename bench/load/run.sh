#!/usr/bin/env bash
# Load benchmark (not a test): 50 concurrent clients poll job resources for 30 s while two jobs
# run. Prints the load client's JSON (errors target 0, p99 target < 10 ms) plus machine/commit.
# Usage: bench/load/run.sh [path/to/colonsim] [--real | --list]
#   --real   run the two jobs with the solver (coarse mesh) instead of `serve --fake-runner`
#   --list   poll `GET /api/v1/jobs?page_size=20` instead, on a database of 10 000 finished jobs
#            (JOBS) with one fake job running; target p99 <= 20 ms
# Env: CLIENTS (50), DURATION_S (30), LOG_LEVEL (warn; "info" writes the access log).
# Besides the client's figures it reports the daemon's own view of the same requests (its
# /metrics latency histogram: handler start to response written), the load average before the
# run and the CPU that other processes used meanwhile (cores), since the machine may be shared.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
BIN="${1:-$ROOT/build/bin/colonsim}"
REAL=0
LIST=0
[ "${2:-}" = "--real" ] && REAL=1
[ "${2:-}" = "--list" ] && LIST=1
N_JOBS="${JOBS:-10000}"
P99_TARGET_MS=10
[ "$LIST" = 1 ] && P99_TARGET_MS=20
CLIENTS="${CLIENTS:-50}"
DURATION="${DURATION_S:-30}"
LOG_LEVEL="${LOG_LEVEL:-warn}"
WORK="$(mktemp -d)"
cleanup() { [ -n "${PID:-}" ] && kill -INT "$PID" 2>/dev/null && wait "$PID" 2>/dev/null; rm -rf "$WORK"; }
trap cleanup EXIT
g++ -std=c++20 -O2 -DCPPHTTPLIB_OPENSSL_SUPPORT -DCPPHTTPLIB_ZLIB_SUPPORT -DCPPHTTPLIB_BROTLI_SUPPORT \
  -o "$WORK/load_client" "$ROOT/bench/load/load_client.cpp" -lcpp-httplib -lpthread
ARGS=(--log-level "$LOG_LEVEL" serve --host 127.0.0.1 --port 0 --port-file "$WORK/port" --db "$WORK/jobs.db" --workers 2)
[ "$REAL" = 0 ] && ARGS+=(--fake-runner)
if [ "$LIST" = 1 ]; then
  # The schema comes from a daemon's start-up; then N_JOBS finished jobs are written directly,
  # each a copy of one job submitted through the API (same spec, same columns).
  "$BIN" "${ARGS[@]}" 2>"$WORK/seed.log" &
  PID=$!
  for _ in $(seq 100); do [ -s "$WORK/port" ] && break; sleep 0.1; done
  curl -fsS -X POST -H 'Content-Type: application/json' \
    -d '{"scope": "UTC", "beta_deg": 30, "material": "he2019", "end_time_s": 0.2}' \
    "http://127.0.0.1:$(cat "$WORK/port")/api/v1/jobs" >/dev/null
  kill -INT "$PID"; wait "$PID" || true; PID=
  rm -f "$WORK/port"
  python3 - "$WORK/jobs.db" "$N_JOBS" <<'PY'
import sqlite3, sys
db = sqlite3.connect(sys.argv[1])
spec, = db.execute("SELECT spec FROM jobs ORDER BY id LIMIT 1").fetchone()
db.execute("DELETE FROM jobs")
rows = [("simulation", "succeeded", 1, spec, 1.7e9 + i, 1.7e9 + i + 1, 1.7e9 + i + 2, 1.7e9 + i + 2, 1.0)
        for i in range(int(sys.argv[2]))]
db.executemany("INSERT INTO jobs(kind, state, attempt, spec, created_at, started_at, finished_at, "
               "updated_at, progress_fraction) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)", rows)
db.commit()
PY
fi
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
N_RUN=2
[ "$LIST" = 1 ] && N_RUN=1
for _ in $(seq "$N_RUN"); do
  IDS+=("$(curl -fsS -X POST -H 'Content-Type: application/json' -d "$BODY" "http://127.0.0.1:$PORT/api/v1/jobs" \
    | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')")
done
sleep 1
busy_ticks() { awk '/^cpu /{print $2 + $3 + $4 + $7 + $8 + $9}' /proc/stat; }  # USER_HZ ticks
proc_ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }
LOAD_BEFORE="$(cut -d' ' -f1-3 /proc/loadavg)"
B0="$(busy_ticks)"
D0="$(proc_ticks "$PID")"
PATHS=("/api/v1/jobs/${IDS[0]}" "/api/v1/jobs/${IDS[1]:-${IDS[0]}}")
[ "$LIST" = 1 ] && PATHS=("/api/v1/jobs?page_size=20")
/usr/bin/env time -f '%U %S' -o "$WORK/client_time" \
  "$WORK/load_client" "$PORT" "$CLIENTS" "$DURATION" "${PATHS[@]}" \
  > "$WORK/result.json" && CLIENT_RC=0 || CLIENT_RC=$?
B1="$(busy_ticks)"
D1="$(proc_ticks "$PID")"
curl -fsS "http://127.0.0.1:$PORT/metrics" > "$WORK/metrics.txt" || true
STATES="$(for id in "${IDS[@]}"; do curl -fsS "http://127.0.0.1:$PORT/api/v1/jobs/$id" \
  | python3 -c 'import json,sys; print(json.load(sys.stdin)["state"])'; done | paste -sd, -)"
python3 - "$WORK/result.json" "$STATES" "$REAL" "$(git -C "$ROOT" rev-parse --short=12 HEAD 2>/dev/null || echo unknown)" \
  "$WORK/metrics.txt" "$LOAD_BEFORE" "$B0 $B1 $D0 $D1" "$WORK/client_time" "$DURATION" "$LOG_LEVEL" \
  "$CLIENT_RC" "$P99_TARGET_MS" "${PATHS[*]}" <<'PY'
import json, sys, platform, os
try:
    r = json.load(open(sys.argv[1]))
except (OSError, ValueError):
    r = {}
r.update({"paths": sys.argv[13], "p99_target_ms": float(sys.argv[12]),
          "job_states_after": sys.argv[2], "runner": "solver" if sys.argv[3] == "1" else "fake",
          "machine": f"{platform.node()} {platform.machine()} {os.cpu_count()} cpus", "commit": sys.argv[4],
          "log_level": sys.argv[10], "load_avg_before": sys.argv[6]})
# Daemon-side latency: cumulative histogram buckets (seconds) from /metrics.
buckets = {}
for line in open(sys.argv[5]):
    if line.startswith("colonsim_http_request_duration_seconds_bucket"):
        le = line.split('le="')[1].split('"')[0]
        buckets[le] = int(line.split()[-1])
total = buckets.get("+Inf", 0)
if total:
    r["daemon_fraction_within_ms"] = {f"{float(le) * 1e3:g}": round(n / total, 5)
                                      for le, n in buckets.items() if le != "+Inf"}
    r["daemon_p99_bucket_ms"] = next((float(le) * 1e3 for le, n in buckets.items()
                                      if le != "+Inf" and n >= 0.99 * total), None)
# CPU, in cores, over the client's run: this daemon, the load client, everything else.
b0, b1, d0, d1 = (int(x) for x in sys.argv[7].split())
hz, secs = os.sysconf("SC_CLK_TCK"), float(sys.argv[9])
try:
    client_s = sum(float(x) for x in open(sys.argv[8]).read().split()[-2:])
except (OSError, ValueError):
    client_s = 0.0
daemon_s = (d1 - d0) / hz
r["cpu_cores"] = {"daemon": round(daemon_s / secs, 2), "load_client": round(client_s / secs, 2),
                  "others": round(max(0.0, (b1 - b0) / hz - daemon_s - client_s) / secs, 2)}
# The targets (README "Benchmarks"): no failed request, client p99 under 10 ms (job resources)
# or at most 20 ms (--list: GET /jobs pages).
p99 = r.get("p99_ms")
r["load_ok"] = (sys.argv[11] == "0" and r.get("errors", 1) == 0
                and isinstance(p99, (int, float)) and p99 <= float(sys.argv[12]))
print(json.dumps(r))
sys.exit(0 if r["load_ok"] else 1)
PY
