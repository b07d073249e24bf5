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
    *) DIR="$a" ;;
  esac
done
[ -d "$DIR" ] || exit 0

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

stop_pid_file "$DIR/slurmd.pid"
stop_pid_file "$DIR/slurmctld.pid"
stop_pid_file "$DIR/munge/munged.pid"
if [ "$purge" -eq 1 ]; then rm -rf "$DIR"; fi
