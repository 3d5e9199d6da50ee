#!/usr/bin/env bash
# A one-node Slurm cluster on this machine, in one folder, for trying and testing
# scripts/slurm-study.sh against Slurm itself (tests/slurm_live.rs):
#
#   scripts/slurm-local.sh up [DIR] [--gpu-stand-in] [--until-exit PID]
#   scripts/slurm-local.sh down [DIR]
#   scripts/slurm-local.sh status [DIR]
#
# `up` starts munged, slurmctld and slurmd (in that order, each in the foreground of its
# own session, no systemd) with their own key, config, state, spool, logs and sockets in
# DIR (default: a new folder from mktemp; DIR must be empty or absent), for a cluster of
# one node: this host (`hostname -s`, reached at 127.0.0.1), its CPUs (`nproc`) and its
# memory (MemTotal), one partition `debug`. It picks free TCP ports, waits until the node
# is idle, and prints on stdout the one line the clients need, so that
#
#   eval "$(scripts/slurm-local.sh up)"      # export SLURM_CONF=DIR/slurm.conf
#   sbatch --wrap hostname; squeue; sinfo
#   scripts/slurm-local.sh down              # DIR from $SLURM_CONF
#
# `down` cancels the cluster's jobs (scancel), then stops exactly the processes `up`
# started (their PIDs are in DIR/pids; a PID whose command line no longer names DIR is
# left alone) and keeps DIR (logs) unless it was made by `up` without a DIR.
#
#   --gpu-stand-in   declare one GPU on the node (gres.conf: File=/dev/null) where the host
#                    has no /dev/nvidia[0-9]*, so that `sbatch --gres=gpu:1` is accepted and
#                    a CUDA job meets a node without CUDA; with NVIDIA devices, those are
#                    declared instead (always, with or without this option)
#   --until-exit PID also stop the cluster when process PID ends (a test that is killed)
#
# It installs nothing: Debian/Ubuntu `apt-get install --no-install-recommends slurmctld
# slurmd slurm-client munge` (exit code 3 when one is missing). The daemons run as the
# calling user (SlurmUser and SlurmdUser); as root, jobs of any user run, otherwise only
# the caller's own. Accounting: none (no slurmdbd), so `sacct` has no records; the job
# completion log DIR/log/jobcomp.txt (jobcomp/filetxt) keeps each job's end state, and
# `scontrol show job` keeps finished jobs for MinJobAge = 1 h.
set -euo pipefail

die() { echo "slurm-local.sh: $*" >&2; exit "${code:-1}"; }
usage() { sed -n '2,37p' "$0"; }

cmd="${1:-}"
[ $# -gt 0 ] && shift
if [ "$cmd" = __watch ]; then watch_dir="$1"; watch_pid="$2"; set --; fi
dir=""
gpu_stand_in=0
until_pid=""
while [ $# -gt 0 ]; do
  case "$1" in
    --gpu-stand-in) gpu_stand_in=1; shift ;;
    --until-exit) until_pid="${2:-}"; shift 2 || die "--until-exit needs a PID" ;;
    -h|--help) usage; exit 0 ;;
    -*) code=2 die "unknown option $1 (see --help)" ;;
    *) [ -z "$dir" ] || code=2 die "one folder only (got $dir and $1)"; dir="$1"; shift ;;
  esac
done

# The folder of a running cluster: DIR, else the one $SLURM_CONF names.
cluster_dir() {
  if [ -n "$dir" ]; then
    (cd "$dir" 2>/dev/null && pwd) || code=2 die "$dir: no such folder"
  elif [ -n "${SLURM_CONF:-}" ] && [ -f "$(dirname "$SLURM_CONF")/pids" ]; then
    (cd "$(dirname "$SLURM_CONF")" && pwd)
  else
    code=2 die "give the cluster's folder (the DIR of \`up\`), or set SLURM_CONF=DIR/slurm.conf"
  fi
}

# Is TCP port $1 free (no socket bound to it, in any state)?
port_free() {
  local hex
  hex="$(printf ':%04X ' "$1")"
  ! cat /proc/net/tcp /proc/net/tcp6 2>/dev/null | awk '{ print $2 }' | grep -q -- "${hex% }\$"
}
free_port() {
  local p=$(( 20000 + (RANDOM * 32768 + RANDOM) % 30000 )) tries=0
  while ! port_free "$p" || ! port_free $((p + 1)); do
    p=$(( 20000 + (RANDOM * 32768 + RANDOM) % 30000 ))
    tries=$((tries + 1))
    [ "$tries" -lt 200 ] || die "no free TCP port pair found"
  done
  echo "$p"
}

# Is PID $1 running with DIR $2 in its command line? (Not a zombie: its command line is
# empty; not a PID reused by another program.)
ours() {
  [ -n "$1" ] && [ -r "/proc/$1/cmdline" ] && tr '\0' ' ' <"/proc/$1/cmdline" 2>/dev/null | grep -qF -- "$2"
}
# The PIDs of DIR/pids (name pid per line) that are still ours.
our_pids() {
  local d="$1" name pid
  [ -f "$d/pids" ] || return 0
  while read -r name pid; do
    if ours "$pid" "$d"; then echo "$name $pid"; fi
  done <"$d/pids"
}

stop_cluster() {
  local d="$1" name pid left t
  if [ -f "$d/slurm.conf" ] && [ -n "$(our_pids "$d" | awk '$1 == "slurmctld"')" ]; then
    # Jobs first, through the scheduler (their processes are slurmstepd's, not ours).
    local jobs
    jobs="$(SLURM_CONF="$d/slurm.conf" squeue -h -o %A 2>/dev/null | sort -u | tr '\n' ' ')" || jobs=""
    if [ -n "${jobs// /}" ]; then
      # shellcheck disable=SC2086
      SLURM_CONF="$d/slurm.conf" scancel $jobs 2>/dev/null || true
      for t in $(seq 1 50); do
        [ -z "$(SLURM_CONF="$d/slurm.conf" squeue -h -o %A 2>/dev/null)" ] && break
        sleep 0.2
      done
    fi
  fi
  # The watcher, then slurmd, slurmctld, munged: TERM, then KILL after 10 s.
  for name in watcher slurmd slurmctld munged; do
    pid="$(our_pids "$d" | awk -v n="$name" '$1 == n { print $2 }')"
    [ -n "$pid" ] && [ "$pid" != "$$" ] || continue
    kill -TERM "$pid" 2>/dev/null || true
    for t in $(seq 1 100); do
      ours "$pid" "$d" || break
      sleep 0.1
    done
    if ours "$pid" "$d"; then
      echo "slurm-local.sh: $name ($pid) did not stop in 10 s: KILL" >&2
      kill -KILL "$pid" 2>/dev/null || true
    fi
  done
  left="$(our_pids "$d" | awk -v me="$$" '$2 != me')"
  [ -z "$left" ] || die "still running after down: $left"
  rm -f "$d/pids"
}

case "$cmd" in
  up) ;;
  __watch)
    # Started by `up --until-exit PID`: waits for PID to end, then does `down`.
    while kill -0 "$watch_pid" 2>/dev/null && [ -f "$watch_dir/pids" ]; do sleep 1; done
    if [ -f "$watch_dir/pids" ]; then
      echo "process $watch_pid ended: stopping the cluster" >&2
      stop_cluster "$watch_dir"
      [ ! -f "$watch_dir/.made-by-up" ] || rm -rf "$watch_dir"
    fi
    exit 0 ;;
  down)
    d="$(cluster_dir)"
    [ -f "$d/pids" ] || die "$d: no cluster started there (no $d/pids)"
    stop_cluster "$d"
    if [ -f "$d/.made-by-up" ]; then rm -rf "$d"; echo "local Slurm in $d stopped and removed" >&2
    else echo "local Slurm in $d stopped (logs in $d/log)" >&2; fi
    exit 0 ;;
  status)
    d="$(cluster_dir)"
    our_pids "$d"
    SLURM_CONF="$d/slurm.conf" sinfo -N -o '%N %T %C %m %G'
    exit 0 ;;
  ''|-h|--help) usage; [ -n "$cmd" ] && exit 0; exit 2 ;;
  *) code=2 die "unknown command $cmd: up, down or status (see --help)" ;;
esac

# ---- up ----
missing=""
for b in munged slurmctld slurmd sbatch squeue scontrol sinfo scancel; do
  command -v "$b" >/dev/null || missing="$missing $b"
done
if [ -n "$missing" ]; then
  code=3 die "not installed:$missing (Debian/Ubuntu: apt-get install -y --no-install-recommends slurmctld slurmd slurm-client munge)"
fi
if [ -n "$until_pid" ] && ! kill -0 "$until_pid" 2>/dev/null; then
  code=2 die "--until-exit $until_pid: no such process"
fi

made=0
if [ -z "$dir" ]; then
  dir="$(mktemp -d "${TMPDIR:-/tmp}/bdem-slurm.XXXXXX")"
  made=1
fi
mkdir -p "$dir"
d="$(cd "$dir" && pwd)"
[ -z "$(ls -A "$d")" ] || code=2 die "$d is not empty (give an empty or new folder, or none)"
[ "$made" -eq 0 ] || : >"$d/.made-by-up"
chmod 0700 "$d"
mkdir -p "$d/munge" "$d/state" "$d/spool" "$d/log" "$d/run"
chmod 0700 "$d/munge"
: >"$d/pids"
# Whatever fails from here stops what was started.
trap 'st=$?; if [ "$st" -ne 0 ]; then stop_cluster "$d" 2>/dev/null || true; echo "slurm-local.sh: up failed; logs in $d/log" >&2; fi' EXIT

user="$(id -un)"
node="$(hostname -s)"
cpus="$(nproc)"
mem_mb="$(awk '/^MemTotal:/ { printf "%d", $2 / 1024 }' /proc/meminfo)"
port="$(free_port)"

# munge: a key of our own, its socket in DIR (AuthInfo below points Slurm at it).
dd if=/dev/urandom of="$d/munge/munge.key" bs=1024 count=1 status=none
chmod 0400 "$d/munge/munge.key"
sock="$d/munge/munge.socket"

gres_line=""
gres_types=""
mapfile -t nv < <(ls /dev/nvidia[0-9]* 2>/dev/null | sort -V)
if [ "${#nv[@]}" -gt 0 ]; then
  : >"$d/gres.conf"
  for f in "${nv[@]}"; do echo "NodeName=$node Name=gpu File=$f" >>"$d/gres.conf"; done
  gres_line=" Gres=gpu:${#nv[@]}"
  gres_types="GresTypes=gpu"
elif [ "$gpu_stand_in" -eq 1 ]; then
  # A stand-in: Slurm schedules it like a GPU (CUDA_VISIBLE_DEVICES=0 in the job), but
  # there is no device behind it.
  echo "NodeName=$node Name=gpu File=/dev/null" >"$d/gres.conf"
  gres_line=" Gres=gpu:1"
  gres_types="GresTypes=gpu"
fi

cat >"$d/slurm.conf" <<EOF
# Written by scripts/slurm-local.sh up: a one-node cluster in $d.
ClusterName=bdem-local
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$sock
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/run/slurmctld.pid
SlurmdPidFile=$d/run/slurmd.pid
SlurmctldLogFile=$d/log/slurmctld.log
SlurmdLogFile=$d/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$d/log/jobcomp.txt
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
# A job at its time limit gets SIGTERM, then SIGKILL 2 s later; finished jobs stay in
# \`scontrol show job\` for an hour.
KillWait=2
MinJobAge=3600
$gres_types
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb$gres_line State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
[ -f "$d/gres.conf" ] || : >"$d/gres.conf"
: >"$d/cgroup.conf"
export SLURM_CONF="$d/slurm.conf"

# Each daemon in the foreground of its own session: $! is the daemon itself.
start() {
  local name="$1"; shift
  setsid "$@" >"$d/log/$name.out" 2>&1 </dev/null &
  echo "$name $!" >>"$d/pids"
}
wait_for() { # what, seconds, command...
  local what="$1" secs="$2" t; shift 2
  for t in $(seq 1 $((secs * 10))); do
    "$@" >/dev/null 2>&1 && return 0
    sleep 0.1
  done
  die "$what not ready in $secs s (logs in $d/log: $(ls "$d/log" | tr '\n' ' '))"
}
alive() { [ -n "$(our_pids "$d" | awk -v n="$1" '$1 == n')" ]; }

start munged munged --foreground --force --socket="$sock" --key-file="$d/munge/munge.key" \
  --log-file="$d/log/munged.log" --pid-file="$d/run/munged.pid" --seed-file="$d/munge/munged.seed"
wait_for "munged" 10 test -S "$sock"
alive munged || die "munged exited: $(tail -3 "$d/log/munged.log" "$d/log/munged.out" 2>/dev/null)"

start slurmctld slurmctld -D -i -f "$d/slurm.conf"
wait_for "slurmctld (port $port)" 30 scontrol ping
alive slurmctld || die "slurmctld exited: $(tail -5 "$d/log/slurmctld.log" 2>/dev/null)"

start slurmd slurmd -D -N "$node" -f "$d/slurm.conf"
node_idle() { sinfo -h -n "$node" -o %T | grep -qx idle; }
wait_for "node $node (slurmd, port $((port + 1)))" 30 node_idle
alive slurmd || die "slurmd exited: $(tail -5 "$d/log/slurmd.log" 2>/dev/null)"

if [ -n "$until_pid" ]; then
  # Stops the cluster once PID is gone (nohup: not with our terminal).
  setsid nohup bash "$0" __watch "$d" "$until_pid" >"$d/log/watcher.out" 2>&1 </dev/null &
  echo "watcher $!" >>"$d/pids"
fi

gpus=""
[ -n "$gres_line" ] && gpus=", ${gres_line# Gres=} ($(sed -n 's/.*File=//p' "$d/gres.conf" | tr '\n' ' ' | sed 's/ $//'))"
echo "local Slurm up in $d: node $node, $cpus CPUs, $mem_mb MB$gpus, partition debug, slurmctld port $port" >&2
echo "  stop it with: scripts/slurm-local.sh down $d" >&2
echo "export SLURM_CONF=$d/slurm.conf"
