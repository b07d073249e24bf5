#!/usr/bin/env bash
# The Slurm executor against a real one-node Slurm (deploy/slurm/start-test-cluster.sh), as root.
#   bash tests/integration/slurm.test.sh path/to/colonsim
# 1. The he2019-table1 study runs through a daemon with the local executor and through a daemon
#    with `--executor slurm`; the two Table I documents must be equal.
# 2. A long job submitted to the Slurm daemon shows progress read from its progress file while
#    Slurm runs it, then is cancelled: the daemon says cancelled and Slurm says CANCELLED.
# 3. A job whose Slurm job disappears without a status file (scancel behind the daemon's back,
#    as a node failure would) is requeued and succeeds on its second attempt.
# Both daemons use `--fake-runner` (jobs/src/fake_runner.cpp): made-up numbers, so this proves the
# plumbing (spec file, sbatch, squeue, status file, import into SQLite, Table I), not physics.
# Every wait is bounded; the cluster and the daemons are stopped by PID on exit.
set -euo pipefail

BIN="$(realpath "${1:?usage: slurm.test.sh path/to/colonsim}")"
HERE="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
[ "$(id -u)" -eq 0 ] || { echo "FAIL: slurm.test.sh must run as root (slurmd, munged)"; exit 1; }
for t in curl jq; do command -v "$t" >/dev/null || { echo "FAIL: needs $t"; exit 1; }; done

T="$(mktemp -d /tmp/colonsim-slurm-test.XXXXXX)"
CLUSTER="$T/cluster"
PIDS=()
cleanup() {
  local rc=$?
  for p in "${PIDS[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  for p in "${PIDS[@]}"; do
    for _ in $(seq 1 100); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$p" 2>/dev/null || true
  done
  bash "$ROOT/deploy/slurm/stop-test-cluster.sh" "$CLUSTER" || true
  if [ "$rc" -ne 0 ]; then
    echo "--- logs (test failed, rc=$rc) ---"
    tail -n 40 "$T"/*.log 2>/dev/null || true
    tail -n 20 "$CLUSTER"/log/*.log 2>/dev/null || true
    find "$T/work" -name slurm.out -exec tail -n 5 {} + 2>/dev/null | tail -n 40 || true
  fi
  rm -rf "$T"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

fail() { echo "FAIL: $*"; exit 1; }
# wait_for SECONDS DESCRIPTION COMMAND...: polls COMMAND every 0.25 s, fails after SECONDS.
wait_for() {
  local limit="$1" what="$2"
  shift 2
  local deadline=$((SECONDS + limit))
  until "$@" >/dev/null 2>&1; do
    [ $SECONDS -lt $deadline ] || fail "timed out after ${limit}s waiting for $what"
    sleep 0.25
  done
}

# start_daemon NAME ARGS...: starts `colonsim serve` on a free port (--port 0); sets URL.
start_daemon() {
  local name="$1"
  shift
  rm -f "$T/$name.port"
  "$BIN" serve --host 127.0.0.1 --port 0 --port-file "$T/$name.port" --db "$T/$name.db" \
    --fake-runner "$@" >"$T/$name.log" 2>&1 &
  local pid=$!
  PIDS+=("$pid")
  local deadline=$((SECONDS + 30))
  until [ -s "$T/$name.port" ]; do
    kill -0 "$pid" 2>/dev/null || fail "daemon $name exited at start-up (see its log below)"
    [ $SECONDS -lt $deadline ] || fail "daemon $name wrote no port file within 30 s"
    sleep 0.1
  done
  URL="http://127.0.0.1:$(cat "$T/$name.port")/api/v1"
  wait_for 30 "daemon $name to answer /health" curl -fsS -m 2 "$URL/health"
}

stop_daemon() {  # by PID: SIGINT, bounded wait
  local pid="${PIDS[-1]}"
  kill -INT "$pid"
  for _ in $(seq 1 300); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  kill -0 "$pid" 2>/dev/null && fail "daemon $pid still running 30 s after SIGINT"
  wait "$pid" || fail "daemon $pid exited with status $?"
  unset 'PIDS[-1]'
}

api() { curl -fsS -m 10 "$@"; }
job_state() { api "$URL/jobs/$1" | jq -r .state; }
job_is() { [ "$(job_state "$1")" = "$2" ]; }
study_done() {  # every job of study $1 is terminal
  api "$URL/studies/$1" >"$T/study.json"
  local ids
  ids="$(jq -r '.job_ids[]' "$T/study.json")"
  for j in $ids; do
    case "$(job_state "$j")" in succeeded | failed | cancelled) ;; *) return 1 ;; esac
  done
}
run_study() {  # prints Table I of the preset study on the daemon at URL
  local sid
  sid="$(api -X POST -H 'Content-Type: application/json' -d '{"preset": "he2019-table1"}' \
    "$URL/studies" | jq -r .id)"
  [ -n "$sid" ] && [ "$sid" != null ] || fail "POST /studies gave no id"
  wait_for 300 "study $sid to finish" study_done "$sid"
  for j in $(jq -r '.job_ids[]' "$T/study.json"); do
    job_is "$j" succeeded || fail "study job $j is $(job_state "$j")"
  done
  api "$URL/studies/$sid/table"
}
squeue_state() {  # squeue_state SLURM_JOB_ID -> job_state as squeue --json reports it
  squeue --json | jq -r --argjson id "$1" \
    '.jobs[] | select(.job_id == $id) | (.job_state | if type == "array" then .[0] else . end)'
}
slurm_id_of() {  # the Slurm job id of daemon job $1, attempt $2, from the work dir
  cat "$T/work/job-$1/a$2/slurm_job_id" 2>/dev/null
}

# --- the cluster --------------------------------------------------------------------------
bash "$ROOT/deploy/slurm/start-test-cluster.sh" "$CLUSTER" >"$T/cluster-start.log" 2>&1 ||
  { cat "$T/cluster-start.log"; fail "the one-node Slurm cluster did not start"; }
export SLURM_CONF="$CLUSTER/slurm.conf"
hello="$(cd "$T" && sbatch --parsable --wrap hostname --output "$T/hello.out")"
wait_for 60 "sbatch --wrap hostname to finish" test -s "$T/hello.out"
echo "ok: one-node Slurm $(sinfo --version) ran job $hello on $(cat "$T/hello.out")"

# --- 1. Table I: local executor vs Slurm executor -------------------------------------------
start_daemon local
run_study | jq -S . >"$T/table-local.json"
stop_daemon
jq -e '.rows | length > 0' "$T/table-local.json" >/dev/null || fail "local Table I has no rows"

mkdir -p "$T/work"
start_daemon slurm --executor slurm --partition colonsim --work-dir "$T/work" \
  --executor-opt run_args=--fake-runner --executor-opt lost_grace_s=2 \
  --executor-opt squeue_interval_s=1 --lease-s 6
SLURM_URL="$URL"
run_study | jq -S . >"$T/table-slurm.json"
diff -u "$T/table-local.json" "$T/table-slurm.json" || fail "Table I differs between executors"
n_slurm="$(find "$T/work" -name status.json | wc -l)"
[ "$n_slurm" -ge 9 ] || fail "expected 9 status files from Slurm batch jobs, found $n_slurm"
echo "ok: Table I through Slurm ($n_slurm batch jobs) equals the local executor's"

# --- 2. progress from the progress file, then cancel ---------------------------------------
long='{"scope": "UTC", "beta_deg": 30, "material": "he2019", "end_time_s": 60}'
jid="$(api -X POST -H 'Content-Type: application/json' -d "$long" "$URL/jobs" | jq -r .id)"
wait_for 60 "job $jid's Slurm job id" slurm_id_of "$jid" 1
sid="$(slurm_id_of "$jid" 1)"
squeue --json | jq -e --argjson id "$sid" --arg name "colonsim-$jid" \
  '.jobs[] | select(.job_id == $id and .name == $name)' >/dev/null ||
  fail "Slurm job $sid is not named colonsim-$jid"
progressed() { api "$URL/jobs/$jid" | jq -e '.progress.fraction > 0'; }
wait_for 60 "progress of job $jid from its progress file" progressed
api -X POST -d "" "$URL/jobs/$jid/cancel" >/dev/null
wait_for 10 "job $jid to be cancelled" job_is "$jid" cancelled
slurm_cancelled() { [ "$(squeue_state "$sid")" = CANCELLED ]; }
wait_for 30 "Slurm job $sid to be CANCELLED" slurm_cancelled
echo "ok: job $jid showed progress while Slurm job $sid ran, and cancel ran scancel"

# --- 3. a lost Slurm job is requeued --------------------------------------------------------
short='{"scope": "PDC", "beta_deg": 15, "material": "he2019", "end_time_s": 20}'
jid="$(api -X POST -H 'Content-Type: application/json' -d "$short" "$URL/jobs" | jq -r .id)"
wait_for 60 "job $jid's Slurm job id" slurm_id_of "$jid" 1
first="$(slurm_id_of "$jid" 1)"
slurm_running() { [ "$(squeue_state "$first")" = RUNNING ]; }
wait_for 60 "Slurm job $first to run" slurm_running
scancel --signal=KILL --full "$first"  # the batch script dies before it writes status.json
wait_for 120 "job $jid's second attempt" slurm_id_of "$jid" 2
wait_for 120 "job $jid to succeed on attempt 2" job_is "$jid" succeeded
[ ! -e "$T/work/job-$jid/a1/status.json" ] || fail "attempt 1 of job $jid left a status file"
api "$URL/jobs/$jid/result" | jq -e '.final_deformation_mm > 0' >/dev/null ||
  fail "job $jid has no result after its requeue"
echo "ok: job $jid lost its Slurm job $first, was requeued and succeeded as $(slurm_id_of "$jid" 2)"

stop_daemon
echo "slurm.test.sh: all checks passed"
