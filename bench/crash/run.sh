#!/usr/bin/env bash
# Crash test (not a ctest): kills the daemon with -9 at KILLS moments (default 10; the odd ones
# mid-run, after a checkpoint of the running job exists; the even ones cycling through: just
# after a restart, early in a run before its first checkpoint, just after a job ended, just
# after a submission), restarting it each time on the same database, while JOBS solver jobs
# (coarse mesh, 0.15 s each, the same spec) run one at a time. A reference job of the same spec
# runs first without interruption. At the end it reports, as one JSON line and a table:
#   lost        submitted jobs that did not end succeeded (or are missing)
#   duplicated  jobs in the database beyond those submitted, plus repeated sample times in any
#               job's series
#   gaps        jobs whose series has a step between samples beyond 1.5 sample intervals, or
#               fewer samples than the reference
#   resumed     restarts at which a job resumed from its checkpoint (daemon logs)
#   identical   jobs whose result (but wall_time_s), energies, deformation and frames equal the
#               reference's, bit for bit (JSON numbers round-trip doubles)
#   integrity   PRAGMA integrity_check of the database
# Usage: bench/crash/run.sh [path/to/colonsim] [OUT_DIR]   Env: JOBS (6), KILLS (10),
# CHECKPOINT_S (0.3). Exit status 0 when lost = duplicated = gaps = 0, every job is identical
# and the integrity check says ok.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
BIN="${1:-$ROOT/build/bin/colonsim}"
WORK="${2:-$(mktemp -d)}"
mkdir -p "$WORK"
N_JOBS="${JOBS:-6}"
KILLS="${KILLS:-10}"
CKPT_S="${CHECKPOINT_S:-0.3}"
DB="$WORK/jobs.db"
CKDIR="$DB.checkpoints"
SPEC='{"scope": "UTC", "beta_deg": 30, "material": "he2019", "mesh": "coarse", "end_time_s": 0.15,
  "release_time_s": 0.05, "contact": {"friction": 0.2}, "numerics": {"tip_inside_mm": 100}}'
PID=""
STARTS=0
cleanup() { [ -n "$PID" ] && kill -9 "$PID" 2>/dev/null && wait "$PID" 2>/dev/null; true; }
trap cleanup EXIT

start() {
  STARTS=$((STARTS + 1))
  rm -f "$WORK/port"
  "$BIN" serve --host 127.0.0.1 --port 0 --port-file "$WORK/port" --db "$DB" --workers 1 \
    --threads-per-job 1 --checkpoint-interval-s "$CKPT_S" --progress-interval-s 0.05 \
    --max-attempts 3 >"$WORK/daemon-$STARTS.log" 2>&1 &
  PID=$!
  for _ in $(seq 300); do
    if [ -s "$WORK/port" ] && curl -fsS "http://127.0.0.1:$(cat "$WORK/port")/api/v1/health" \
      >/dev/null 2>&1; then
      API="http://127.0.0.1:$(cat "$WORK/port")/api/v1"
      return 0
    fi
    sleep 0.1
  done
  echo "daemon did not start: $(tail -5 "$WORK/daemon-$STARTS.log")" >&2
  exit 1
}
kill9() {
  kill -9 "$PID"
  wait "$PID" 2>/dev/null || true
  PID=""
}
submit() {
  curl -fsS -X POST -H 'Content-Type: application/json' -d "$SPEC" "$API/jobs" | jq -r .id
}
job() { curl -fsS "$API/jobs/$1"; }
# Prints the id and fraction of the running job ("" when none).
running() {
  curl -fsS "$API/jobs?state=running&page_size=5" |
    jq -r '.jobs[0] | select(. != null) | "\(.id) \(.progress.fraction)"'
}
count_done() {
  curl -fsS "$API/jobs?state=succeeded&page_size=100" | jq '.jobs | length'
}
wait_for() {  # wait_for SECONDS COMMAND...: polls every 10 ms until COMMAND succeeds
  local end=$((SECONDS + $1))
  shift
  while [ "$SECONDS" -lt "$end" ]; do "$@" && return 0; sleep 0.01; done
  return 1
}
mid_run() {  # a job running past 30 % whose checkpoint exists
  local r
  r="$(running)" || return 1
  [ -n "$r" ] || return 1
  set -- $r
  [ -f "$CKDIR/job-$1.ckpt" ] && awk -v f="$2" 'BEGIN { exit !(f >= 0.3) }'
}
early_run() {  # a job running before its first checkpoint
  local r
  r="$(running)" || return 1
  [ -n "$r" ] || return 1
  set -- $r
  [ ! -f "$CKDIR/job-$1.ckpt" ] && awk -v f="$2" 'BEGIN { exit !(f > 0.0) }'
}
one_more_done() { [ "$(count_done)" -gt "$DONE_BEFORE" ]; }

start
REF="$(submit)"
for _ in $(seq 600); do
  [ "$(job "$REF" | jq -r .state)" = succeeded ] && break
  sleep 0.1
done
IDS=()
for _ in $(seq "$N_JOBS"); do IDS+=("$(submit)"); done

MOMENTS=()
declare -A KILLED
kinds=(after-restart early-in-run after-a-job-ended after-submit)
for k in $(seq "$KILLS"); do
  if [ $((k % 2)) = 1 ]; then
    kind=mid-run
    wait_for 120 mid_run || kind="mid-run(none running)"
  else
    kind="${kinds[$(((k / 2 - 1) % 4))]}"
    case "$kind" in
      after-restart) sleep 0.05 ;;
      early-in-run) wait_for 60 early_run || kind="early-in-run(none)" ;;
      after-a-job-ended)
        DONE_BEFORE="$(count_done)"
        wait_for 120 one_more_done || kind="after-a-job-ended(none)"
        ;;
      after-submit) IDS+=("$(submit)") ;;
    esac
  fi
  # A job whose daemon dies under it kMaxDaemonCrashes (5) times fails by design
  # (daemon_crashes): never kill under one job more than 3 times; wait for the next job.
  r="$(running || true)"
  if [ -n "$r" ]; then
    set -- $r
    if [ "${KILLED[$1]:-0}" -ge 3 ]; then
      job_id="$1"
      other_job() { r2="$(running)" && [ -n "$r2" ] && [ "${r2%% *}" != "$job_id" ]; }
      wait_for 300 other_job || true
      kind="$kind(next job)"
      r="$(running || true)"
      [ -n "$r" ] && set -- $r
    fi
    [ -n "$r" ] && KILLED[$1]=$((${KILLED[$1]:-0} + 1))
  fi
  MOMENTS+=("$kind")
  kill9
  start
done

# Let every job end.
for _ in $(seq 1200); do
  left="$(curl -fsS "$API/jobs?page_size=100" | jq '[.jobs[] | select(.state == "queued" or .state == "running")] | length')"
  [ "$left" = 0 ] && break
  sleep 0.25
done

# Collect the outputs of every job for the comparison.
mkdir -p "$WORK/out"
for id in "$REF" "${IDS[@]}"; do
  d="$WORK/out/$id"
  mkdir -p "$d"
  job "$id" >"$d/job.json" || echo '{}' >"$d/job.json"
  curl -fsS "$API/jobs/$id/result" >"$d/result.json" 2>/dev/null || echo 'null' >"$d/result.json"
  curl -fsS "$API/jobs/$id/energies" >"$d/energies.json" 2>/dev/null || echo 'null' >"$d/energies.json"
  curl -fsS "$API/jobs/$id/deformation" >"$d/deformation.json" 2>/dev/null || echo 'null' >"$d/deformation.json"
  for t in 0 0.04 0.08 0.12 0.15; do
    curl -fsS "$API/jobs/$id/frames?t_s=$t" 2>/dev/null || printf 'null'
    echo
  done >"$d/frames.jsonl"
done
ALL_JOBS="$(curl -fsS "$API/jobs?page_size=100" | jq '.jobs | length')"
kill -INT "$PID"
wait "$PID" 2>/dev/null || true
PID=""
INTEGRITY="$(sqlite3 "$DB" 'PRAGMA integrity_check' | head -1)"
CKPT_LEFT="$(ls "$CKDIR" 2>/dev/null | wc -l)"
RESUMED="$(cat "$WORK"/daemon-*.log | grep -c 'resuming from its checkpoint' || true)"
REFUSED="$(cat "$WORK"/daemon-*.log | grep -c 'checkpoint refused' || true)"

python3 - "$WORK" "$REF" "$ALL_JOBS" "$INTEGRITY" "$RESUMED" "$REFUSED" "$CKPT_LEFT" \
  "$(IFS=,; echo "${MOMENTS[*]}")" "${IDS[@]}" <<'EOF'
import json, os, sys
work, ref, all_jobs, integrity, resumed, refused, left, moments = sys.argv[1:9]
ids = sys.argv[9:]
def load(i):
    d = os.path.join(work, "out", i)
    r = json.load(open(os.path.join(d, "result.json")))
    if isinstance(r, dict):
        r.pop("wall_time_s", None)
        r.pop("job_id", None)
    series = {}
    for k in ("energies", "deformation"):
        s = json.load(open(os.path.join(d, k + ".json")))
        if isinstance(s, dict):
            s.pop("job_id", None)
        series[k] = s
    frames = []
    text, pos, dec = open(os.path.join(d, "frames.jsonl")).read(), 0, json.JSONDecoder()
    while True:
        while pos < len(text) and text[pos].isspace():
            pos += 1
        if pos >= len(text):
            break
        f, pos = dec.raw_decode(text, pos)
        if isinstance(f, dict):
            f.pop("job_id", None)
        frames.append(f)
    return json.load(open(os.path.join(d, "job.json"))), r, series, frames
_, rref, sref, fref = load(ref)
def times(series):
    e = series.get("energies")
    if not isinstance(e, dict):
        return []
    cols = e.get("energies", e)
    return cols.get("t_s", []) if isinstance(cols, dict) else []
tref = times(sref)
lost = dup = gaps = ident = 0
rows = []
for i in ids:
    job, r, s, f = load(i)
    state = job.get("state", "missing")
    t = times(s)
    d = len(t) - len(set(t))
    interval = tref[1] - tref[0] if len(tref) > 1 else 1e-3
    g = any(b - a > 1.5 * interval for a, b in zip(t, t[1:])) or len(t) < len(tref)
    same = r == rref and s == sref and f == fref
    lost += state != "succeeded"
    dup += d
    gaps += bool(g)
    ident += same
    rows.append((i, state, job.get("attempt"), len(t), d, g, same))
dup += max(0, int(all_jobs) - len(ids) - 1)
report = {"jobs": len(ids), "kills": len(moments.split(",")), "moments": moments.split(","),
          "lost": lost, "duplicated": dup, "gaps": gaps, "resumed": int(resumed),
          "refused_checkpoints": int(refused), "identical": ident,
          "checkpoints_left": int(left), "integrity_check": integrity,
          "reference_samples": len(tref)}
print(json.dumps(report))
print(f"{'job':>5} {'state':>10} {'attempt':>7} {'samples':>7} {'dup':>4} {'gap':>4} identical")
for row in rows:
    print(f"{row[0]:>5} {row[1]:>10} {str(row[2]):>7} {row[3]:>7} {row[4]:>4} {str(row[5]):>4} {row[6]}")
ok = lost == 0 and dup == 0 and gaps == 0 and ident == len(ids) and integrity == "ok"
sys.exit(0 if ok else 1)
EOF
