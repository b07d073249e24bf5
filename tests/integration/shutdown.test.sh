#!/usr/bin/env bash
# Graceful shutdown of `colonsim serve` (local executor, --fake-runner, --workers 1):
#   bash tests/integration/shutdown.test.sh path/to/colonsim
# A. SIGINT while a long job runs and an SSE client watches it, with a 1 s grace: the process
#    exits by itself with status 0 (bounded wait), the SSE stream is closed by the server, the
#    running job is back in the queue without using up an attempt, the queued job was never
#    claimed, and the database passes PRAGMA integrity_check.
# B. SIGTERM while a short job runs, with a grace longer than the job: the job finishes and
#    succeeds during the drain, and the queued job is still not claimed. Meanwhile the API still
#    answers: /health says "stopping", a submission gets 503 with Retry-After, reads work.
# C. A restart on the same database runs what is left: every job succeeds exactly once.
# The fake runner's numbers are synthetic; this is about the daemon's life cycle, not physics.
set -euo pipefail

BIN="$(realpath "${1:?usage: shutdown.test.sh path/to/colonsim}")"
for t in curl jq sqlite3; do command -v "$t" >/dev/null || { echo "FAIL: needs $t"; exit 1; }; done
T="$(mktemp -d /tmp/colonsim-shutdown-test.XXXXXX)"
DB="$T/colonsim.db"
PID=""
SSE_PID=""
cleanup() {
  local rc=$?
  for p in $SSE_PID $PID; do kill -KILL "$p" 2>/dev/null || true; done
  if [ "$rc" -ne 0 ]; then
    echo "--- daemon logs (test failed, rc=$rc) ---"
    tail -n 30 "$T"/daemon-*.log 2>/dev/null || true
  fi
  rm -rf "$T"
  exit "$rc"
}
trap cleanup EXIT

fail() { echo "FAIL: $*"; exit 1; }
wait_for() {  # wait_for SECONDS DESCRIPTION COMMAND...
  local limit="$1" what="$2"
  shift 2
  local deadline=$((SECONDS + limit))
  until "$@" >/dev/null 2>&1; do
    [ $SECONDS -lt $deadline ] || fail "timed out after ${limit}s waiting for $what"
    sleep 0.1
  done
}
start() {  # start NAME ARGS...: the daemon on a free port; sets PID and URL
  local name="$1"
  shift
  rm -f "$T/port"
  "$BIN" serve --host 127.0.0.1 --port 0 --port-file "$T/port" --db "$DB" --fake-runner \
    --workers 1 --progress-interval-s 0.1 "$@" >"$T/daemon-$name.log" 2>&1 &
  PID=$!
  local deadline=$((SECONDS + 30))
  until [ -s "$T/port" ]; do
    kill -0 "$PID" 2>/dev/null || fail "daemon $name exited at start-up"
    [ $SECONDS -lt $deadline ] || fail "daemon $name wrote no port file within 30 s"
    sleep 0.1
  done
  URL="http://127.0.0.1:$(cat "$T/port")/api/v1"
  wait_for 30 "/health" curl -fsS -m 2 "$URL/health"
}
# signal_and_wait SIG LIMIT: sends SIG, waits at most LIMIT s for the process to exit by itself.
signal_and_wait() {
  kill -"$1" "$PID"
  local deadline=$((SECONDS + $2))
  while kill -0 "$PID" 2>/dev/null; do
    [ $SECONDS -lt $deadline ] || fail "daemon still running $2 s after SIG$1"
    sleep 0.1
  done
  local rc=0
  wait "$PID" || rc=$?
  [ "$rc" -eq 0 ] || fail "daemon exited with status $rc after SIG$1"
  PID=""
  curl -fsS -m 2 "$URL/health" >/dev/null 2>&1 && fail "something still answers on $URL"
  return 0
}
api() { curl -fsS -m 10 "$@"; }
submit() {
  api -X POST -H 'Content-Type: application/json' -d "$1" "$URL/jobs" | jq -r .id
}
job() { api "$URL/jobs/$1"; }
state_is() { [ "$(job "$1" | jq -r .state)" = "$2" ]; }
running_with_progress() { job "$1" | jq -e '.state == "running" and .progress.fraction > 0'; }
db() { sqlite3 -batch -noheader "$DB" "$1"; }

# --- A: SIGINT, running job requeued, SSE closed ---------------------------------------------
start A --shutdown-grace-s 1
long="$(submit '{"scope": "UTC", "beta_deg": 0, "material": "he2019", "end_time_s": 5}')"
queued="$(submit '{"scope": "SDC", "beta_deg": 45, "material": "he2019", "end_time_s": 0.5}')"
wait_for 30 "job $long to run and report progress" running_with_progress "$long"
state_is "$queued" queued || fail "job $queued should wait behind $long with --workers 1"
# curl's own -m bound (120 s) is far beyond the wait below: a stream the server does not close
# makes this test fail, not hang.
curl -sS -N -m 120 "$URL/jobs/$long/events" >"$T/sse.txt" 2>"$T/sse.err" &
SSE_PID=$!
wait_for 30 "the SSE stream to send an event" grep -q '^data:' "$T/sse.txt"
signal_and_wait INT 30
deadline=$((SECONDS + 10))
while kill -0 "$SSE_PID" 2>/dev/null; do
  [ $SECONDS -lt $deadline ] || fail "the SSE stream stayed open after the daemon exited"
  sleep 0.1
done
sse_rc=0
wait "$SSE_PID" || sse_rc=$?
SSE_PID=""
[ "$sse_rc" -ne 28 ] || fail "the SSE client timed out instead of seeing the stream end"
[ "$(db "SELECT state FROM jobs WHERE id = $long")" = queued ] ||
  fail "running job $long is $(db "SELECT state FROM jobs WHERE id = $long") after SIGINT, not queued"
[ "$(db "SELECT attempt FROM jobs WHERE id = $long")" = 0 ] ||
  fail "the requeue of job $long used up an attempt"
[ "$(db "SELECT state || ',' || attempt FROM jobs WHERE id = $queued")" = "queued,0" ] ||
  fail "queued job $queued was claimed during shutdown"
[ "$(db "PRAGMA integrity_check")" = ok ] || fail "integrity_check after SIGINT"
echo "ok: SIGINT: exited 0, SSE closed (curl status $sse_rc), job $long requeued, $queued untouched"

# --- B: SIGTERM, running job drains to success ------------------------------------------------
start B --shutdown-grace-s 60
wait_for 30 "job $long to run again" running_with_progress "$long"
kill -TERM "$PID"
wait_for 10 "/health to say stopping" sh -c "curl -sS -m 2 '$URL/health' | jq -e '.status == \"stopping\"'"
state_is "$long" running || fail "job $long is not running during the drain (or the API is gone)"
code="$(curl -sS -m 5 -o "$T/503.json" -D "$T/503.headers" -w '%{http_code}' -X POST \
  -H 'Content-Type: application/json' -d '{"scope": "UTC", "beta_deg": 0, "material": "he2019"}' \
  "$URL/jobs")" || fail "POST /jobs during the drain: no answer"
[ "$code" = 503 ] || fail "POST /jobs during the drain answered $code, not 503"
grep -qi '^Retry-After: 5' "$T/503.headers" || fail "the 503 has no Retry-After: 5"
jq -e '.status == 503' "$T/503.json" >/dev/null || fail "the 503 is not a problem document"
echo "ok: SIGTERM: during the drain /health says stopping and POST /jobs gets 503 + Retry-After"
signal_and_wait TERM 60
[ "$(db "SELECT state FROM jobs WHERE id = $long")" = succeeded ] ||
  fail "job $long did not finish during the drain: $(db "SELECT state FROM jobs WHERE id = $long")"
[ "$(db "SELECT state || ',' || attempt FROM jobs WHERE id = $queued")" = "queued,0" ] ||
  fail "queued job $queued was claimed during the drain"
[ "$(db "PRAGMA integrity_check")" = ok ] || fail "integrity_check after SIGTERM"
echo "ok: SIGTERM: job $long finished during the drain, exited 0, $queued untouched"

# --- C: restart runs what is left --------------------------------------------------------------
start C
wait_for 60 "job $queued to succeed after the restart" state_is "$queued" succeeded
state_is "$long" succeeded || fail "job $long changed state after the restart"
api "$URL/jobs/$long/result" | jq -e '.final_deformation_mm > 0' >/dev/null ||
  fail "job $long has no result"
signal_and_wait INT 30
[ "$(db "SELECT count(*) FROM jobs WHERE state = 'succeeded'")" = 2 ] || fail "not 2 succeeded jobs"
echo "shutdown.test.sh: all checks passed"
