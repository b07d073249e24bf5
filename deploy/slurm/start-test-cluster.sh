#!/usr/bin/env bash
# Starts a one-node Slurm test cluster on 127.0.0.1 (munged, slurmctld, slurmd) from Debian's
# slurm-wlm and munge. Run as root. Idempotent and non-interactive; waits at most
# COLONSIM_SLURM_WAIT_S (default 60) seconds for the node to be idle.
#
#   deploy/slurm/start-test-cluster.sh [DIR]     DIR defaults to $COLONSIM_SLURM_DIR or
#                                                /tmp/colonsim-slurm
#
# Everything lives under DIR: slurm.conf, the munge key and socket, state, spool, logs, PID
# files. Nothing in /etc is touched; clients find the cluster through SLURM_CONF:
#
#   export SLURM_CONF=DIR/slurm.conf
#
# No slurmdbd: accounting_storage/none, jobcomp/filetxt (DIR/jobcomp.txt),
# proctrack/linuxproc and task/none (no cgroups needed). Ports: COLONSIM_SLURM_PORT (default
# 16817) for slurmctld and the next one for slurmd, so a system Slurm on 6817/6818 is left alone.
# Stop it with deploy/slurm/stop-test-cluster.sh DIR.
set -euo pipefail

case "${1:-}" in
  -h | --help) sed -n '2,17p' "$0"; exit 0 ;;
  -*) echo "start-test-cluster: unknown option $1 (usage: start-test-cluster.sh [DIR])" >&2; exit 2 ;;
esac
[ $# -le 1 ] || { echo "start-test-cluster: one DIR at most (usage: start-test-cluster.sh [DIR])" >&2; exit 2; }
DIR="${1:-${COLONSIM_SLURM_DIR:-/tmp/colonsim-slurm}}"
WAIT_S="${COLONSIM_SLURM_WAIT_S:-60}"
CTLD_PORT="${COLONSIM_SLURM_PORT:-16817}"
SLURMD_PORT=$((CTLD_PORT + 1))
NODE=colonsim-node1
PARTITION=colonsim

log() { echo "start-test-cluster: $*" >&2; }
die() { log "error: $*"; exit 1; }

[ "$(id -u)" -eq 0 ] || die "run as root (slurmd and munged need it)"

need=()
command -v slurmctld >/dev/null || need+=(slurm-wlm)
command -v munged >/dev/null || need+=(munge)
if [ ${#need[@]} -gt 0 ]; then
  log "installing ${need[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${need[@]}" >&2
fi

# A DIR that exists already keeps its mode unless it is one of ours (an earlier run's
# slurm.conf), so that e.g. DIR=/tmp never loses its sticky bit.
if [ ! -d "$DIR" ] || grep -qs '^# Written by deploy/slurm/start-test-cluster.sh' "$DIR/slurm.conf"; then
  mkdir -p "$DIR"
  chmod 0755 "$DIR"
fi
DIR="$(cd "$DIR" && pwd -P)"
mkdir -p "$DIR/munge" "$DIR/state" "$DIR/spool" "$DIR/log"
# 0755 so that clients other than root (e.g. the colonsim service user) reach the munge socket;
# the key itself stays 0400.
chmod 0755 "$DIR/munge"
export SLURM_CONF="$DIR/slurm.conf"

alive() { [ -f "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

# --- munge: a private key, socket and PID file under DIR -----------------------------------
MUNGE_SOCKET="$DIR/munge/munge.socket.2"
if [ ! -s "$DIR/munge/munge.key" ]; then
  dd if=/dev/urandom of="$DIR/munge/munge.key" bs=1 count=1024 status=none
  chmod 0400 "$DIR/munge/munge.key"
fi
if ! alive "$DIR/munge/munged.pid"; then
  rm -f "$MUNGE_SOCKET" "$MUNGE_SOCKET.lock"
  # --force: munged refuses root and non-default directory layouts otherwise.
  munged --force --socket="$MUNGE_SOCKET" --key-file="$DIR/munge/munge.key" \
    --pid-file="$DIR/munge/munged.pid" --log-file="$DIR/log/munged.log" \
    --seed-file="$DIR/munge/munged.seed"
  for _ in $(seq 1 50); do [ -S "$MUNGE_SOCKET" ] && break; sleep 0.1; done
fi
[ -S "$MUNGE_SOCKET" ] || die "munged did not create $MUNGE_SOCKET (see $DIR/log/munged.log)"
munge --socket="$MUNGE_SOCKET" -n | unmunge --socket="$MUNGE_SOCKET" >/dev/null ||
  die "munge round trip failed"

# --- slurm.conf: this machine's real CPU layout and memory (slurmd -C) ---------------------
hw="$(slurmd -C | head -n 1 | sed -e 's/^NodeName=[^ ]* //')"
[ -n "$hw" ] || die "slurmd -C printed nothing"
cat >"$DIR/slurm.conf.new" <<CONF
# Written by deploy/slurm/start-test-cluster.sh: one node on 127.0.0.1, no slurmdbd.
ClusterName=colonsimtest
SlurmctldHost=$(hostname -s)(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$MUNGE_SOCKET
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool/slurmd-%n
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$DIR/jobcomp.txt
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
SwitchType=switch/none
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=300
KillWait=5
Waittime=0
NodeName=$NODE NodeAddr=127.0.0.1 NodeHostname=$(hostname -s) $hw State=UNKNOWN
PartitionName=$PARTITION Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
CONF
changed=1
if [ -f "$DIR/slurm.conf" ] && cmp -s "$DIR/slurm.conf.new" "$DIR/slurm.conf"; then changed=0; fi
mv "$DIR/slurm.conf.new" "$DIR/slurm.conf"
if [ "$changed" -eq 1 ]; then
  # A new configuration: restart whatever runs with the old one.
  for f in slurmd slurmctld; do
    if alive "$DIR/$f.pid"; then kill "$(cat "$DIR/$f.pid")" 2>/dev/null || true; fi
  done
  for _ in $(seq 1 100); do
    alive "$DIR/slurmd.pid" || alive "$DIR/slurmctld.pid" || break
    sleep 0.1
  done
fi

# --- daemons --------------------------------------------------------------------------------
if ! alive "$DIR/slurmctld.pid"; then
  log "starting slurmctld"
  slurmctld -f "$DIR/slurm.conf" -i # -i: do not stop on unreadable state files of an earlier run
fi
if ! alive "$DIR/slurmd.pid"; then
  log "starting slurmd"
  slurmd -f "$DIR/slurm.conf" -N "$NODE"
fi

deadline=$((SECONDS + WAIT_S))
state=""
while [ $SECONDS -lt $deadline ]; do
  state="$(sinfo --noheader --nodes="$NODE" --format=%T 2>/dev/null | head -n 1 || true)"
  case "$state" in
    idle | mixed | allocated) break ;;
    down* | drain* | *unk*) scontrol update NodeName="$NODE" State=RESUME >/dev/null 2>&1 || true ;;
  esac
  sleep 0.5
done
case "$state" in
  idle | mixed | allocated) ;;
  *)
    log "node $NODE is '${state:-unreachable}' after ${WAIT_S}s; last log lines:"
    tail -n 20 "$DIR/log/slurmctld.log" "$DIR/log/slurmd.log" >&2 2>/dev/null || true
    exit 1
    ;;
esac
log "node $NODE is $state; export SLURM_CONF=$DIR/slurm.conf (partition $PARTITION)"
echo "SLURM_CONF=$DIR/slurm.conf"
