#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for the grid tests: munged,
# slurmctld and slurmd on localhost, with their config, state and logs under
# one directory (default: .deps/slurm), nothing in /etc.
#
#   tools/slurm/cluster.sh start [DIR]   installs Debian's packages if missing,
#                                        writes DIR/slurm.conf, starts the
#                                        daemons, waits until the node is idle
#   tools/slurm/cluster.sh stop [DIR]    stops them
#
# Clients find the cluster with SLURM_CONF=DIR/slurm.conf. Runs as root (as
# the test machines do): the daemons' users are root.
set -euo pipefail

cmd=${1:-}
here=$(cd "$(dirname "$0")/../.." && pwd)
dir=$(realpath -m "${2:-$here/.deps/slurm}")

port_busy() {
  (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null
}

stop() {
  for pidfile in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munged.pid"; do
    if [[ -f $pidfile ]] && kill -0 "$(cat "$pidfile")" 2>/dev/null; then
      kill "$(cat "$pidfile")" || true
    fi
  done
  for pidfile in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munged.pid"; do
    for _ in $(seq 50); do
      [[ -f $pidfile ]] && kill -0 "$(cat "$pidfile")" 2>/dev/null || break
      sleep 0.1
    done
    rm -f "$pidfile"
  done
}

start() {
  if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    echo "installing slurmctld, slurmd, slurm-client and munge with apt" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -q slurmctld slurmd slurm-client munge >/dev/null 2>&1 || {
      apt-get update -q >/dev/null && apt-get install -y -q slurmctld slurmd slurm-client munge >/dev/null
    }
  fi
  stop
  # A clean controller: no jobs of an earlier start come back.
  rm -rf "$dir/ctld" "$dir/spool"
  mkdir -p "$dir/ctld" "$dir/spool" "$dir/munge"
  chmod 700 "$dir/munge"
  local node cpus mem ctld_port d_port
  node=$(hostname -s)
  # Ports of our own, free on this machine (another checkout may run its
  # cluster beside this one): from a hash of the directory, then upwards.
  ctld_port=$((20000 + $(printf '%s' "$dir" | cksum | cut -d' ' -f1) % 20000))
  while port_busy "$ctld_port" || port_busy $((ctld_port + 1)); do
    ctld_port=$((ctld_port + 2))
  done
  d_port=$((ctld_port + 1))
  cpus=$(nproc)
  mem=$(($(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 * 3 / 4))

  # munge: our own key, socket and state, so that nothing of the system's
  # is touched.
  if [[ ! -f $dir/munge/munge.key ]]; then
    dd if=/dev/urandom of="$dir/munge/munge.key" bs=1 count=1024 status=none
    chmod 400 "$dir/munge/munge.key"
  fi
  munged --force --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.socket" \
    --pid-file="$dir/munged.pid" --log-file="$dir/munge/munged.log" --seed-file="$dir/munge/munged.seed"

  cat >"$dir/slurm.conf" <<CONF
ClusterName=mgail-test
SlurmctldHost=$node
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$dir/ctld
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
SlurmctldPort=$ctld_port
SlurmdPort=$d_port
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmdTimeout=30
NodeName=$node CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$node Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF=$dir/slurm.conf
  slurmctld
  slurmd
  for _ in $(seq 100); do
    if sinfo -h -N -o '%T' 2>/dev/null | grep -qx idle; then
      echo "slurm: node $node idle ($cpus CPUs); SLURM_CONF=$dir/slurm.conf" >&2
      return 0
    fi
    sleep 0.2
  done
  echo "slurm did not come up; logs in $dir:" >&2
  tail -n 20 "$dir"/slurmctld.log "$dir"/slurmd.log "$dir"/munge/munged.log >&2 || true
  return 1
}

case $cmd in
  start) start ;;
  stop) stop ;;
  *) echo "usage: $0 start|stop [DIR]" >&2; exit 2 ;;
esac
