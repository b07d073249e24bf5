#!/usr/bin/env bash
# Stops the cluster started by start-test-cluster.sh: slurmd, slurmctld, munged, by the PIDs
# in their PID files under DIR. Idempotent; waits at most 20 s per daemon, then SIGKILL.
#
#   deploy/slurm/stop-test-cluster.sh [DIR] [--purge]   --purge also removes DIR
set -euo pipefail

DIR="${COLONSIM_SLURM_DIR:-/tmp/colonsim-slurm}"
purge=0
for a in "$@"; do
  case "$a" in
    --purge) purge=1 ;;
    -h | --help) sed -n '2,5p' "$0"; exit 0 ;;
    -*) echo "stop-test-cluster: unknown option $a (usage: stop-test-cluster.sh [DIR] [--purge])" >&2; exit 2 ;;
    *) DIR="$a" ;;
  esac
done
[ -d "$DIR" ] || exit 0
ours=0
grep -qs '^# Written by deploy/slurm/start-test-cluster.sh' "$DIR/slurm.conf" && ours=1

stop_pid_file() {
  local f="$1" pid
  [ -f "$f" ] || return 0
  pid="$(cat "$f" 2>/dev/null || true)"
  [[ "$pid" =~ ^[0-9]+$ ]] || { rm -f "$f"; return 0; }
  if kill -0 "$pid" 2>/dev/null; then
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 1 200); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    if kill -0 "$pid" 2>/dev/null; then
      echo "stop-test-cluster: $f ($pid) still running after 20 s, SIGKILL" >&2
      kill -KILL "$pid" 2>/dev/null || true
    fi
  fi
  rm -f "$f"
}

# Batch jobs outlive slurmd (their slurmstepd keeps running): cancel them first, and give them
# a few seconds to end.
if [ "$ours" -eq 1 ] && command -v scancel >/dev/null && [ -f "$DIR/slurmctld.pid" ] &&
  kill -0 "$(cat "$DIR/slurmctld.pid" 2>/dev/null)" 2>/dev/null; then
  export SLURM_CONF="$DIR/slurm.conf"
  if [ -n "$(timeout 10 squeue -h -o %i 2>/dev/null | head -1)" ]; then
    timeout 10 scancel --partition=colonsim 2>/dev/null || true
    for _ in $(seq 1 50); do
      [ -z "$(timeout 10 squeue -h -o %i 2>/dev/null | head -1)" ] && break
      sleep 0.1
    done
  fi
fi

stop_pid_file "$DIR/slurmd.pid"
stop_pid_file "$DIR/slurmctld.pid"
stop_pid_file "$DIR/munge/munged.pid"
if [ "$purge" -eq 1 ]; then
  if [ "$ours" -eq 1 ]; then
    rm -rf "$DIR"
  else
    echo "stop-test-cluster: $DIR has no slurm.conf of start-test-cluster.sh; not removing it" >&2
    exit 2
  fi
fi
