#!/usr/bin/env bash
# Start-up flags of `colonsim serve` (docs/api.md, docs/deploy.md):
#   bash tests/integration/serve_flags.test.sh path/to/colonsim
# A. --host, --port and --db take their last value, so `deploy/run.sh --port N` overrides the
#    wrapper's --port 8080: the daemon binds the later port and uses the later database. A
#    --static-dir without index.html is warned about at start-up.
# B. Bad input exits 2 with a reason on stderr, before binding anything: a port out of 0-65535,
#    a database in a directory that does not exist or a directory as the database, an unknown
#    --executor-opt key.
# C. A port already in use exits 1 and says why.
# D. OpenMP waits passively unless the caller chose (server/src/main.cpp): the daemon's
#    environment holds OMP_WAIT_POLICY=passive when it was unset, and keeps a value given.
set -euo pipefail

BIN="$(realpath "${1:?usage: serve_flags.test.sh path/to/colonsim}")"
command -v curl >/dev/null || { echo "FAIL: needs curl"; exit 1; }
T="$(mktemp -d /tmp/colonsim-serve-flags-test.XXXXXX)"
PID=""
cleanup() {
  local rc=$?
  [ -n "$PID" ] && kill -KILL "$PID" 2>/dev/null || true
  [ "$rc" -ne 0 ] && tail -n 20 "$T"/*.log 2>/dev/null || true
  rm -rf "$T"
  exit "$rc"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; exit 1; }

# A. The later --port / --db win.
env -u OMP_WAIT_POLICY "$BIN" serve --host 127.0.0.1 --port 8080 --db "$T/first.db" --fake-runner \
  --port 0 --port-file "$T/port" --db "$T/second.db" --static-dir "$T/no-dashboard" >"$T/a.log" 2>&1 &
PID=$!
deadline=$((SECONDS + 30))
until [ -s "$T/port" ]; do
  kill -0 "$PID" 2>/dev/null || fail "A: the daemon exited at start-up: $(cat "$T/a.log")"
  [ $SECONDS -lt $deadline ] || fail "A: no port file within 30 s"
  sleep 0.1
done
PORT="$(cat "$T/port")"
[ "$PORT" != 8080 ] || fail "A: bound 8080, the first --port"
curl -fsS -m 5 "http://127.0.0.1:$PORT/api/v1/health" >/dev/null || fail "A: no /health on $PORT"
[ -f "$T/second.db" ] || fail "A: the later --db was not used"
[ ! -e "$T/first.db" ] || fail "A: the first --db was created"
grep -q "no index.html" "$T/a.log" || fail "A: no warning for a --static-dir without index.html"
# D. (same process: the re-executed binary keeps its PID)
tr '\0' '\n' <"/proc/$PID/environ" | grep -qx "OMP_WAIT_POLICY=passive" ||
  fail "D: OMP_WAIT_POLICY is not passive in the daemon's environment"

# C. The same port again: status 1, and the message says the port is in use.
set +e
timeout 30 "$BIN" serve --host 127.0.0.1 --port "$PORT" --db "$T/c.db" --fake-runner >"$T/c.log" 2>&1
rc=$?
set -e
[ "$rc" -eq 1 ] || fail "C: port in use exited $rc, want 1"
grep -q "in use" "$T/c.log" || fail "C: no reason given: $(cat "$T/c.log")"
kill -INT "$PID"
wait "$PID" && rc=0 || rc=$?
[ "$rc" -eq 0 ] || fail "A: SIGINT exited $rc, want 0"
PID=""

# D. A value the caller gave is kept.
OMP_WAIT_POLICY=active "$BIN" serve --host 127.0.0.1 --port 0 --port-file "$T/port-d" \
  --db "$T/d.db" --fake-runner >"$T/d.log" 2>&1 &
PID=$!
deadline=$((SECONDS + 30))
until [ -s "$T/port-d" ]; do
  kill -0 "$PID" 2>/dev/null || fail "D: the daemon exited at start-up: $(cat "$T/d.log")"
  [ $SECONDS -lt $deadline ] || fail "D: no port file within 30 s"
  sleep 0.1
done
tr '\0' '\n' <"/proc/$PID/environ" | grep -qx "OMP_WAIT_POLICY=active" ||
  fail "D: the caller's OMP_WAIT_POLICY=active was replaced"
kill -INT "$PID"
wait "$PID" && rc=0 || rc=$?
[ "$rc" -eq 0 ] || fail "D: SIGINT exited $rc, want 0"
PID=""

# B. Bad input: status 2, a reason on stderr.
expect_bad() {  # expect_bad NAME WORD ARGS...: status 2 and WORD in the output
  local name="$1" word="$2"
  shift 2
  set +e
  timeout 30 "$BIN" serve --host 127.0.0.1 --fake-runner "$@" >"$T/$name.log" 2>&1
  local rc=$?
  set -e
  [ "$rc" -eq 2 ] || fail "B $name: exited $rc, want 2: $(cat "$T/$name.log")"
  grep -q -- "$word" "$T/$name.log" || fail "B $name: '$word' not in: $(cat "$T/$name.log")"
}
expect_bad port-range "port" --port 70000 --db "$T/b.db"
expect_bad port-negative "port" --port -1 --db "$T/b.db"
expect_bad db-dir "No such file" --port 0 --db "$T/no/such/dir/x.db"
expect_bad db-is-dir "is a directory" --port 0 --db "$T"
expect_bad executor-opt "unknown key" --port 0 --db "$T/b2.db" --executor slurm \
  --work-dir "$T/work" --executor-opt lost-grace-s=60
echo "PASS serve_flags"
