#!/usr/bin/env bash
# A private single-node Slurm on this machine, for the slurm launcher's test and for trying a grid
# on the scheduler without a cluster. Everything (munge key and socket, slurm.conf, state, logs,
# pid files) lives under DIR; nothing system-wide is touched and no systemd is needed. As root.
#
#   scripts/slurm-local.sh start DIR   # prints the SLURM_CONF to export for sbatch/squeue/bcpo
#   scripts/slurm-local.sh stop DIR    # cancels every job, ends the daemons, checks none is left
#   scripts/slurm-local.sh status DIR  # exit 0 when the node is up
#
# Environment: SLURM_LOCAL_PORT (the controller's port, default 26817; the node daemon uses the
# next one), SLURM_LOCAL_MAX_ARRAY_SIZE (default 1001, Slurm's own default).
# Needs the Debian packages slurm-wlm and munge (scripts/install-deps.sh --slurm).
set -euo pipefail

usage() {
  echo "usage: $0 start|stop|status DIR" >&2
  exit 2
}
[[ $# -eq 2 ]] || usage
action=$1
mkdir -p "$2"
dir=$(cd "$2" && pwd)
conf=$dir/slurm.conf

die() {
  echo "slurm-local: $*" >&2
  exit 1
}

# The pid in FILE when that process is alive and not a zombie, else nothing.
live_pid() {
  local file=$1 pid state
  [[ -f $file ]] || return 0
  pid=$(tr -dc 0-9 <"$file" 2>/dev/null || true) # the daemon may remove it meanwhile
  [[ -n $pid && -r /proc/$pid/stat ]] || return 0
  state=$(sed -E 's/^[0-9]+ \(.*\) (.).*/\1/' "/proc/$pid/stat" 2>/dev/null) || return 0
  [[ $state == Z ]] || echo "$pid"
}

# Ends the daemon whose pid FILE names: SIGTERM, then SIGKILL after 10 s.
end_daemon() {
  local name=$1 file=$2 pid i
  pid=$(live_pid "$file")
  [[ -n $pid ]] || return 0
  kill -TERM "$pid" 2>/dev/null || true
  for ((i = 0; i < 100; i++)); do
    [[ -z $(live_pid "$file") ]] && return 0
    sleep 0.1
  done
  echo "slurm-local: $name (pid $pid) ignored SIGTERM for 10 s; killing it" >&2
  kill -KILL "$pid" 2>/dev/null || true
  sleep 0.2
  [[ -z $(live_pid "$file") ]] || die "$name (pid $pid) is still running"
}

node_up() {
  [[ -f $conf ]] || return 1
  local state
  state=$(SLURM_CONF=$conf timeout 5 sinfo -h -o %T 2>/dev/null || true)
  [[ $state == idle* || $state == mixed* || $state == allocated* ]]
}

start() {
  [[ $(id -u) -eq 0 ]] || die "needs root (slurmd runs jobs as their users)"
  for tool in munged munge unmunge slurmctld slurmd sinfo sbatch; do
    command -v "$tool" >/dev/null || die "$tool not found; install with scripts/install-deps.sh --slurm"
  done
  if [[ -n $(live_pid "$dir/slurmctld.pid") ]]; then
    node_up || die "a controller runs from $dir but the node is not up; stop it first"
    echo "export SLURM_CONF=$conf"
    return 0
  fi
  local port=${SLURM_LOCAL_PORT:-26817}
  local cpus memory_mb
  cpus=$(nproc)
  memory_mb=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)

  # munge: its own key, socket, log and seed, in a folder only it may write.
  mkdir -p "$dir/munge" "$dir/state" "$dir/spool"
  chown munge:munge "$dir/munge"
  chmod 0700 "$dir/munge"
  if [[ ! -f $dir/munge/munge.key ]]; then
    dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
    chown munge:munge "$dir/munge/munge.key"
    chmod 0400 "$dir/munge/munge.key"
  fi
  local socket=$dir/munge/munge.socket
  su -s /bin/sh munge -c "/usr/sbin/munged --force --socket='$socket' \
    --key-file='$dir/munge/munge.key' --pid-file='$dir/munge/munged.pid' \
    --log-file='$dir/munge/munged.log' --seed-file='$dir/munge/munged.seed'" ||
    die "munged did not start (see $dir/munge/munged.log)"
  munge -S "$socket" -n | unmunge -S "$socket" >/dev/null ||
    die "munge does not answer on $socket (see $dir/munge/munged.log)"

  cat >"$conf" <<EOF
# Written by scripts/slurm-local.sh: a private single-node cluster under $dir.
ClusterName=bcpo-local
SlurmctldHost=localhost
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
# No systemd or cgroup setup here: track processes by their parents, bind nothing.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SchedulerParameters=sched_min_interval=100000,batch_sched_delay=0
# No accounting database (sacct does not work): finished jobs are logged to a file.
JobCompType=jobcomp/filetxt
JobCompLoc=$dir/jobcomp.txt
MaxArraySize=${SLURM_LOCAL_MAX_ARRAY_SIZE:-1001}
KillWait=30
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory_mb State=UNKNOWN
PartitionName=local Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF

  slurmctld -f "$conf" || die "slurmctld did not start (see $dir/slurmctld.log)"
  slurmd -f "$conf" -N localhost || die "slurmd did not start (see $dir/slurmd.log)"
  local i
  for ((i = 0; i < 300; i++)); do
    if node_up; then
      echo "export SLURM_CONF=$conf"
      return 0
    fi
    sleep 0.1
  done
  die "the node did not come up within 30 s (see $dir/slurmctld.log and $dir/slurmd.log)"
}

stop() {
  # Jobs first, so that slurmd ends their processes; then the daemons by their own pid files.
  if [[ -f $conf && -n $(live_pid "$dir/slurmctld.pid") ]]; then
    SLURM_CONF=$conf timeout 10 scancel --full --user=root 2>/dev/null || true
    local i
    for ((i = 0; i < 150; i++)); do
      [[ -z $(SLURM_CONF=$conf timeout 5 squeue -h -o %i 2>/dev/null) ]] && break
      sleep 0.2
    done
  fi
  end_daemon slurmd "$dir/slurmd.pid"
  end_daemon slurmctld "$dir/slurmctld.pid"
  end_daemon munged "$dir/munge/munged.pid"
  local left=""
  for file in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munge/munged.pid"; do
    [[ -n $(live_pid "$file") ]] && left+=" $(basename "$file" .pid)"
  done
  [[ -z $left ]] || die "still running:$left"
  echo "slurm-local: stopped ($dir)"
}

case $action in
  start) start ;;
  stop) stop ;;
  status) node_up ;;
  *) usage ;;
esac
