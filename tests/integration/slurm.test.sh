#!/usr/bin/env bash
# The Slurm executor against a real one-node Slurm (deploy/slurm/start-test-cluster.sh), as root.
#   bash tests/integration/slurm.test.sh path/to/colonsim
# 1. The same work runs through a daemon with the local executor and a daemon with
#    `--executor slurm`, and must give the same outcome:
#    - when `colonsim run` has --fake-runner: the he2019-table1 study; the two Table I documents
#      must be equal (the fake runner, jobs/src/fake_runner.cpp, makes up its numbers, so this
#      proves the plumbing - spec file, sbatch, squeue, status file, import into SQLite,
#      Table I - not physics);
#    - otherwise with the real solver: a 2 x 2 study (UTC and SDC, 0 and 45 deg, coarse mesh,
#      50 ms simulated) whose Table I documents must be equal.
#    Then a real-solver study (UTC and SDC at 45 deg, coarse, 0.35 s: the tip reaches the V apex
#    and deforms the colon), never on the fake runner, whose Table I must be identical.
# 2. Cancel: a job held PENDING by a blocker job is cancelled; the daemon says cancelled and
#    Slurm says CANCELLED. With --fake-runner and a progress flag, a RUNNING job also shows
#    progress read from its progress file, then is cancelled.
# 3. Lost job: a job whose Slurm job vanishes without a status file (scancel behind the
#    daemon's back, as a node failure would) is requeued and ends on its second attempt like
#    the same job run locally.
# 5. Shutdown: SIGINT with a job still PENDING in Slurm scancels it and puts the job back in the
#    queue; a daemon restarted on the same database resubmits it, and it ends as it should.
# Every wait is bounded; the cluster and the daemons are stopped by PID on exit.
set -euo pipefail

BIN="$(realpath "${1:?usage: slurm.test.sh path/to/colonsim}")"
HERE="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
[ "$(id -u)" -eq 0 ] || { echo "FAIL: slurm.test.sh must run as root (slurmd, munged)"; exit 1; }
for t in curl jq sqlite3; do command -v "$t" >/dev/null || { echo "FAIL: needs $t"; exit 1; }; done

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
  "$BIN" serve --host 127.0.0.1 --port 0 --port-file "$T/$name.port" --db "$T/$name.db" "$@" \
    >"$T/$name.log" 2>&1 &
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
run_study() {  # run_study BODY: prints Table I of the study BODY on the daemon at URL
  local sid
  sid="$(api -X POST -H 'Content-Type: application/json' -d "$1" "$URL/studies" | jq -r .id)"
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
# A random even port pair, so that daemons left over by a killed earlier run cannot collide.
export COLONSIM_SLURM_PORT=$((17000 + 2 * (RANDOM % 5000)))
bash "$ROOT/deploy/slurm/start-test-cluster.sh" "$CLUSTER" >"$T/cluster-start.log" 2>&1 ||
  { cat "$T/cluster-start.log"; fail "the one-node Slurm cluster did not start"; }
export SLURM_CONF="$CLUSTER/slurm.conf"
hello="$(cd "$T" && sbatch --parsable --wrap hostname --output "$T/hello.out")"
wait_for 60 "sbatch --wrap hostname to finish" test -s "$T/hello.out"
echo "ok: one-node Slurm $(sinfo --version) ran job $hello on $(cat "$T/hello.out")"

run_help="$("$BIN" run --help 2>&1 || true)"
FAKE=0
grep -q -- '--fake-runner' <<<"$run_help" && FAKE=1
PROGRESS=0
grep -q -E -- '--progress(-file)?[ ,]' <<<"$run_help" && PROGRESS=1
# Both are in this tree's binary; a build without them must not skip sections silently.
[ "$FAKE" -eq 1 ] && [ "$PROGRESS" -eq 1 ] ||
  fail "colonsim run --help lacks --fake-runner or --progress (fake $FAKE, progress $PROGRESS)"
RUN_OPT=()
LOCAL_OPT=()
if [ "$FAKE" -eq 1 ]; then
  RUN_OPT=(--executor-opt run_args=--fake-runner)
  LOCAL_OPT=(--fake-runner)
fi
echo "mode: colonsim run --fake-runner: $FAKE, progress file: $PROGRESS"

small() {  # small SCOPE BETA: a job that ends quickly on either runner (sections 2, 3, 5)
  printf '{"scope": "%s", "beta_deg": %s, "material": "he2019", "mesh": "coarse", ' "$1" "$2"
  printf '"release_time_s": 0.02, "end_time_s": 0.05}'
}
terminal() { case "$(job_state "$1")" in succeeded | failed | cancelled) ;; *) return 1 ;; esac; }
outcome() {  # the executor-independent part of a finished job
  local j
  j="$(api "$URL/jobs/$1")"
  if [ "$(jq -r .state <<<"$j")" = succeeded ]; then
    api "$URL/jobs/$1/result" | jq -S '{state: "succeeded", final_deformation_mm,
      final_lateral_deformation_mm, max_deformation_mm, peak_insertion_force_n, steps, runner}'
  else
    jq -S '{state, error_code: .error.code}' <<<"$j"
  fi
}
submit() { api -X POST -H 'Content-Type: application/json' -d "$1" "$URL/jobs" | jq -r .id; }

# --- 1. the same work through the local and the Slurm executor -----------------------------
# 1a. A study (the full preset on the fake runner when offered, else a cut-down real one).
start_daemon local --threads-per-job 1 "${LOCAL_OPT[@]}"
if [ "$FAKE" -eq 1 ]; then
  STUDY='{"preset": "he2019-table1"}'
else  # the real solver: 2 scopes x 2 angles, coarse mesh, 50 ms simulated
  STUDY='{"scopes": ["UTC", "SDC"], "betas_deg": [0, 45], "material": "he2019",
    "reference": "SDC", "mesh": "coarse", "release_time_s": 0.02, "end_time_s": 0.05}'
fi
run_study "$STUDY" | jq -S "del(.rows[].job_ids)" >"$T/table-local.json"
jq -e '.rows | length > 0' "$T/table-local.json" >/dev/null || fail "local Table I has no rows"
j="$(submit "$(small UTC 0)")"
wait_for 600 "local job $j to end" terminal "$j"
outcome "$j" >"$T/local-UTC-0.json"
jq -e '.state == "succeeded"' "$T/local-UTC-0.json" >/dev/null ||
  fail "the local reference job did not succeed: $(cat "$T/local-UTC-0.json")"
stop_daemon

mkdir -p "$T/work"
start_daemon slurm --threads-per-job 1 --executor slurm --partition colonsim \
  --work-dir "$T/work" "${RUN_OPT[@]}" --executor-opt lost_grace_s=2 \
  --executor-opt squeue_interval_s=1 --lease-s 6
run_study "$STUDY" | jq -S "del(.rows[].job_ids)" >"$T/table-slurm.json"
diff -u "$T/table-local.json" "$T/table-slurm.json" || fail "Table I differs between executors"
echo "ok: Table I of $(jq -c . <<<"$STUDY") through Slurm equals the local executor's:" \
  "$(jq -c .rows "$T/table-slurm.json")"
stop_daemon

# 1b. A real-solver study (never the fake runner) whose jobs reach contact: Table I through
#     Slurm must equal the local one, and the colon must deform.
REAL_STUDY='{"scopes": ["UTC", "SDC"], "betas_deg": [45], "material": "he2019",
  "reference": "SDC", "mesh": "coarse", "end_time_s": 0.35}'
start_daemon local --threads-per-job 1
# (job_ids: each daemon's store numbers its own jobs; the cells must match, not the ids.)
run_study "$REAL_STUDY" | jq -S "{reference, rows: [.rows[] | del(.job_ids)]}" >"$T/real-local.json"
stop_daemon
start_daemon slurm --threads-per-job 1 --executor slurm --partition colonsim \
  --work-dir "$T/work" --executor-opt lost_grace_s=2 --executor-opt squeue_interval_s=1 --lease-s 6
run_study "$REAL_STUDY" | jq -S "{reference, rows: [.rows[] | del(.job_ids)]}" >"$T/real-slurm.json"
jq -e '.rows[0].final_deformation_mm.SDC > 0.01 and .rows[0].final_deformation_mm.UTC > 0.01
  and (.rows[0].difference_mm.UTC | type == "number")' "$T/real-slurm.json" >/dev/null ||
  fail "the real-solver study did not deform the colon: $(jq -c .rows "$T/real-slurm.json")"
diff -u "$T/real-local.json" "$T/real-slurm.json" ||
  fail "the real-solver Table I differs between executors"
n_status="$(find "$T/work" -name status.json | wc -l)"
[ "$n_status" -ge 2 ] || fail "expected status files from Slurm batch jobs, found $n_status"
echo "ok: real-solver Table I of $(jq -c . <<<"$REAL_STUDY") through Slurm ($n_status batch" \
  "jobs) equals the local one: $(jq -c .rows "$T/real-slurm.json")"
stop_daemon
start_daemon slurm --threads-per-job 1 --executor slurm --partition colonsim \
  --work-dir "$T/work" "${RUN_OPT[@]}" --executor-opt lost_grace_s=2 \
  --executor-opt squeue_interval_s=1 --lease-s 6

# --- 2. cancel ------------------------------------------------------------------------------
cpus="$(sinfo --noheader --format=%c | head -n 1)"
blocker="$(cd "$T" && sbatch --parsable --job-name blocker --cpus-per-task="$cpus" \
  --output=/dev/null --wrap 'sleep 600')"
blocker_runs() { [ "$(squeue_state "$blocker")" = RUNNING ]; }
wait_for 60 "the blocker job to hold the node" blocker_runs
jid="$(submit "$(small UTC 15)")"
wait_for 60 "job $jid's Slurm job id" slurm_id_of "$jid" 1
sid="$(slurm_id_of "$jid" 1)"
squeue --json | jq -e --argjson id "$sid" --arg name "colonsim-$jid" \
  '.jobs[] | select(.job_id == $id and .name == $name)' >/dev/null ||
  fail "Slurm job $sid is not named colonsim-$jid"
[ "$(squeue_state "$sid")" = PENDING ] || fail "Slurm job $sid is not PENDING behind the blocker"
api -X POST "$URL/jobs/$jid/cancel" >/dev/null
wait_for 10 "job $jid to be cancelled" job_is "$jid" cancelled
slurm_cancelled() { [ "$(squeue_state "$sid")" = CANCELLED ]; }
wait_for 30 "Slurm job $sid to be CANCELLED" slurm_cancelled
echo "ok: cancelling pending job $jid ran scancel on Slurm job $sid"

# --- 3. a lost Slurm job is requeued --------------------------------------------------------
jid="$(submit "$(small UTC 0)")"
wait_for 60 "job $jid's Slurm job id" slurm_id_of "$jid" 1
first="$(slurm_id_of "$jid" 1)"
scancel "$first"  # behind the daemon's back: no status file will ever appear
wait_for 120 "job $jid's second attempt" slurm_id_of "$jid" 2
scancel "$blocker"
wait_for 600 "job $jid to end after its requeue" terminal "$jid"
[ ! -e "$T/work/job-$jid/a1/status.json" ] || fail "attempt 1 of job $jid left a status file"
[ -e "$T/work/job-$jid/a2/status.json" ] || fail "attempt 2 of job $jid left no status file"
diff -u "$T/local-UTC-0.json" <(outcome "$jid") ||
  fail "job $jid ended differently after its requeue"
echo "ok: job $jid lost Slurm job $first, was requeued as $(slurm_id_of "$jid" 2) and ended" \
  "like the local run"

# --- 4. progress from the progress file while Slurm runs the job, then cancel ---------------
if [ "$FAKE" -eq 1 ] && [ "$PROGRESS" -eq 1 ]; then
  jid="$(submit '{"scope": "UTC", "beta_deg": 30, "material": "he2019", "end_time_s": 60}')"
  wait_for 60 "job $jid's Slurm job id" slurm_id_of "$jid" 1
  sid="$(slurm_id_of "$jid" 1)"
  progressed() { api "$URL/jobs/$jid" | jq -e '.progress.fraction > 0'; }
  wait_for 60 "progress of job $jid from its progress file" progressed
  [ "$(squeue_state "$sid")" = RUNNING ] || fail "Slurm job $sid is not RUNNING"
  api -X POST "$URL/jobs/$jid/cancel" >/dev/null
  wait_for 10 "job $jid to be cancelled" job_is "$jid" cancelled
  wait_for 30 "Slurm job $sid to be CANCELLED" slurm_cancelled
  echo "ok: running job $jid showed progress from its progress file, and cancel ran scancel"
else
  echo "note: progress over Slurm not checked: needs colonsim run --fake-runner and --progress"
fi

# --- 5. shutdown hands Slurm jobs back; a restart resubmits them -----------------------------
blocker="$(cd "$T" && sbatch --parsable --job-name blocker --cpus-per-task="$cpus" \
  --output=/dev/null --wrap 'sleep 600')"
wait_for 60 "the blocker job to hold the node" blocker_runs
jid="$(submit "$(small UTC 0)")"
wait_for 60 "job $jid's Slurm job id" slurm_id_of "$jid" 1
before="$(slurm_id_of "$jid" 1)"
stop_daemon  # SIGINT; the 5 s grace runs out while the job is PENDING
slurm_gone() { [ "$(squeue_state "$before")" = CANCELLED ]; }
wait_for 30 "Slurm job $before to be cancelled by the shutdown" slurm_gone
state="$(sqlite3 -batch -noheader "$T/slurm.db" "SELECT state FROM jobs WHERE id = $jid")"
[ "$state" = queued ] || fail "job $jid is '$state' after the shutdown, not queued"
start_daemon slurm --threads-per-job 1 --executor slurm --partition colonsim \
  --work-dir "$T/work" "${RUN_OPT[@]}" --executor-opt lost_grace_s=2 \
  --executor-opt squeue_interval_s=1 --lease-s 6
latest_slurm_id() {  # the Slurm job id of job $1's newest attempt
  local f
  f="$(ls -t "$T/work/job-$1"/a*/slurm_job_id 2>/dev/null | head -n 1)"
  [ -n "$f" ] && cat "$f"
}
resubmitted() { [ -n "$(latest_slurm_id "$jid")" ] && [ "$(latest_slurm_id "$jid")" != "$before" ]; }
wait_for 60 "job $jid to be resubmitted after the restart" resubmitted
scancel "$blocker"
wait_for 600 "job $jid to end after the restart" terminal "$jid"
diff -u "$T/local-UTC-0.json" <(outcome "$jid") || fail "job $jid ended differently after restart"
echo "ok: shutdown cancelled Slurm job $before and requeued job $jid; the restarted daemon" \
  "resubmitted it as $(latest_slurm_id "$jid") and it ended like the local run"

stop_daemon
echo "slurm.test.sh: all checks passed"
