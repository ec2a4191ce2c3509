#!/usr/bin/env bash
# A private one-node Slurm cluster on this machine, for tests (Debian's slurm-wlm and munge:
# tools/scripts/setup.sh):
#   tests/slurm/one_node_slurm.sh start STATE_DIR   munged, slurmctld and slurmd; when the node
#                                                   is idle, writes and prints STATE_DIR/env
#   tests/slurm/one_node_slurm.sh stop STATE_DIR    cancels its jobs, ends what start started
# Everything lives in STATE_DIR: the munge key, socket and log, slurm.conf (free ports chosen at
# start), the controller's state, slurmd's spool, pid files and logs. Nothing system-wide is
# used or touched (no /etc/munge key, no system munged or slurm.conf), so two clusters with two
# STATE_DIRs run side by side. The clients find the cluster through SLURM_CONF (STATE_DIR/env):
# slurm.conf's AuthInfo names the private munge socket. Runs as root (SlurmUser=root).
# start exits non-zero naming the step that failed, with the tail of the daemons' logs.
# Debian's packages ask at install to start the system's munged (with /etc/munge/munge.key),
# slurmd and slurmctld (those two only with an /etc/slurm/slurm.conf, which Debian does not
# ship); if they run, they are not in the way: their socket is /run/munge/munge.socket.2, their
# ports 6817-6818, and this cluster's ports are ones the kernel hands out for port 0.
set -euo pipefail

usage() { echo "usage: $0 start|stop STATE_DIR" >&2; exit 2; }
[ $# -eq 2 ] || usage
action="$1"
case "$2" in
  "") usage ;;
  /*) state="$2" ;;
  *) state="$PWD/$2" ;;
esac
start_timeout=30     # seconds from start until the node is idle
stop_timeout=15      # seconds for the jobs and each daemon to end

conf="$state/slurm.conf"
socket="$state/munge.socket"
daemons=(slurmd slurmctld munged)

# The pid in STATE_DIR/NAME.pid when that process is alive and is the one start started (its
# command line names STATE_DIR: a pid reused by another process is left alone).
live_pid() {
  local f="$state/$1.pid" pid
  [ -s "$f" ] || return 1
  pid="$(cat "$f")"
  [[ "$pid" =~ ^[0-9]+$ ]] || return 1
  [ -r "/proc/$pid/cmdline" ] || return 1
  tr '\0' ' ' < "/proc/$pid/cmdline" | grep -qF -- "$state/" || return 1
  echo "$pid"
}

# What is left of this cluster's jobs: the processes whose environment holds its SLURM_CONF and
# a SLURM_JOB_ID (the jobs, which inherit the submitter's SLURM_CONF) and its slurmstepds.
job_pids() {
  local e pid env
  for e in /proc/[0-9]*/environ; do
    pid="${e#/proc/}"; pid="${pid%/environ}"
    [ "$pid" != "$$" ] || continue
    env="$(tr '\0' '\n' 2>/dev/null < "$e")" || continue
    grep -qxF -- "SLURM_CONF=$conf" <<< "$env" || continue
    if grep -q '^SLURM_JOB_ID=' <<< "$env" || grep -q '^slurmstepd' "/proc/$pid/cmdline" 2>/dev/null; then
      echo "$pid"
    fi
  done
  return 0
}

logs_tail() {
  local f
  for f in "$state"/munged.log "$state"/slurmctld.log "$state"/slurmd.log; do
    [ -f "$f" ] || continue
    echo "--- last lines of $f:" >&2
    tail -n 25 "$f" >&2
  done
}

fail() {
  echo "one_node_slurm: start failed: $*" >&2
  logs_tail
  stop_all >/dev/null 2>&1 || true
  exit 1
}

# TERM to the live daemons (all at once: each takes about 2 s to end), KILL to those left after
# stop_timeout s; then what is left of the jobs.
stop_all() {
  local name pid pids=() i left
  for name in "${daemons[@]}"; do
    pid="$(live_pid "$name")" || continue
    kill -TERM "$pid" 2>/dev/null || true
    pids+=("$pid")
  done
  for ((i = 0; i < stop_timeout * 10; i++)); do
    left=""
    for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && left+=" $pid"; done
    [ -z "$left" ] && break
    sleep 0.1
  done
  if [ -n "$left" ]; then
    echo "one_node_slurm: daemon(s)$left did not end in ${stop_timeout} s: KILL" >&2
    kill -KILL $left 2>/dev/null || true
  fi
  left="$(job_pids)"
  if [ -n "$left" ]; then
    echo "one_node_slurm: ending the cluster's leftover job processes:" $left >&2
    kill -KILL $left 2>/dev/null || true
  fi
  return 0
}

do_stop() {
  [ -d "$state" ] || { echo "one_node_slurm: $state does not exist: nothing to stop"; return 0; }
  # Jobs still queued or running end first (scancel through the controller, while it runs).
  if [ -f "$conf" ] && live_pid slurmctld >/dev/null; then
    SLURM_CONF="$conf" scancel --quiet --full --user=root 2>/dev/null || true
    local i
    for ((i = 0; i < stop_timeout * 10; i++)); do
      [ -z "$(SLURM_CONF="$conf" squeue --noheader --format=%i 2>/dev/null)" ] && break
      sleep 0.1
    done
  fi
  stop_all
  echo "one_node_slurm: stopped $state"
}

# A TCP port free on this machine now (the kernel's choice for port 0).
free_port() {
  python3 -c 'import socket; s = socket.socket(); s.bind(("", 0)); print(s.getsockname()[1])'
}

# Starts NAME (command line ARGS...) in the background, detached from this script's output and
# terminal, logging to STATE_DIR/NAME.out; records its pid in STATE_DIR/NAME.pid.
launch() {
  local name="$1"; shift
  setsid env SLURM_CONF="$conf" "$@" </dev/null >"$state/$name.out" 2>&1 &
  echo $! > "$state/$name.pid"
}

# Waits for CHECK (a command) to succeed while NAME stays alive, until start_timeout s after
# the start; CHECK's exit status 100 means it never will.
wait_for() {
  local name="$1" what="$2" out="" rc; shift 2
  while [ "$SECONDS" -lt "$start_timeout" ]; do
    rc=0; out="$("$@" 2>&1)" || rc=$?
    [ "$rc" -eq 0 ] && return 0
    [ "$rc" -eq 100 ] && fail "$what: $out"
    live_pid "$name" >/dev/null || fail "$name exited while waiting for $what (its output: $(tail -n 5 "$state/$name.out" 2>/dev/null))"
    sleep 0.1
  done
  fail "$what not within ${start_timeout} s of the start (the last check said: ${out:-nothing})"
}

# The node's state in sinfo: exit 0 when idle, 100 when slurmctld refused it (drained or
# invalid: the reason follows), 1 while it is not there yet (unknown, down, not responding).
node_idle() {
  local s
  s="$(SLURM_CONF="$conf" sinfo --noheader --nodes=localnode --format='%T|%E')" || return 1
  case "$s" in
    "idle|none") return 0 ;;
    *drain*|*inval*) echo "the node is ${s%%|*}, reason: ${s#*|}"; return 100 ;;
    *) echo "the node is ${s%%|*}"; return 1 ;;
  esac
}

do_start() {
  SECONDS=0
  [ "$(id -u)" -eq 0 ] || { echo "one_node_slurm: start needs root (SlurmUser=root, slurmd)" >&2; exit 1; }
  case "$state" in
    *[[:space:]]*) echo "one_node_slurm: STATE_DIR '$state' has white space (slurm.conf cannot hold it)" >&2; exit 1 ;;
  esac
  # A Unix socket's path has at most 107 bytes; the longest is a step's in slurmd's spool,
  # STATE_DIR/spool/localnode_JOBID.4294967291 (35 bytes more with a 7-digit job id).
  if [ $(( ${#state} + 35 )) -gt 107 ]; then
    echo "one_node_slurm: STATE_DIR '$state' is too long (${#state} bytes; at most 72: slurmd's step sockets are in it)" >&2
    exit 1
  fi
  local tool
  for tool in munged mungekey slurmctld slurmd sinfo python3; do
    command -v "$tool" >/dev/null || { echo "one_node_slurm: $tool not found (tools/scripts/setup.sh installs slurm-wlm and munge)" >&2; exit 1; }
  done
  for tool in "${daemons[@]}"; do
    if live_pid "$tool" >/dev/null; then
      echo "one_node_slurm: $tool of $state is already running (stop it first)" >&2; exit 1
    fi
  done
  mkdir -p "$state" || { echo "one_node_slurm: cannot create STATE_DIR $state" >&2; exit 1; }
  chmod 700 "$state"   # munged refuses a key or socket in a directory others can write
  rm -rf "$state/ctld" "$state/spool" "$state/env" "$state"/*.log "$state"/*.out
  mkdir -m 700 "$state/ctld" "$state/spool"

  # No SLURM_* of the caller's environment reaches the daemons or the checks below.
  local v
  for v in $(compgen -e | grep '^SLURM_' || true); do unset "$v"; done

  # munge: a key of its own, its own socket, pid, seed and log files. --force: munged refuses a
  # socket in a directory whose ancestors are not all executable by everyone (pytest's
  # tmp_path is under /tmp/pytest-of-USER, mode 700); it also makes munged take over a socket
  # another munged holds, which the check above rules out for this STATE_DIR.
  rm -f "$state/munge.key"
  mungekey --create --keyfile="$state/munge.key" >"$state/mungekey.out" 2>&1 \
    || fail "mungekey --create (its output: $(cat "$state/mungekey.out"))"
  chmod 600 "$state/munge.key"
  launch munged munged --foreground --force --socket="$socket" --key-file="$state/munge.key" \
    --pid-file="$state/munged.daemon.pid" --seed-file="$state/munge.seed" \
    --log-file="$state/munged.log"
  wait_for munged "munged's socket $socket" \
    bash -c 'munge --socket="$1" --no-input | unmunge --socket="$1"' _ "$socket"

  local host cpus mem_mb ctld_port slurmd_port
  host=localhost
  cpus="$(nproc)"
  # RealMemory: half of MemTotal (a node configured with more than it has is drained).
  mem_mb=$(( $(awk '/^MemTotal:/ { print $2 }' /proc/meminfo) / 1024 / 2 ))
  ctld_port="$(free_port)" || fail "choosing a free port for slurmctld"
  slurmd_port="$(free_port)" || fail "choosing a free port for slurmd"
  [ "$ctld_port" != "$slurmd_port" ] || slurmd_port="$(free_port)"

  cat > "$conf" <<EOF
# One-node cluster of tests/slurm/one_node_slurm.sh (written at start; all paths in $state)
ClusterName=obsloctest
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$socket
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/spool
SlurmctldPidFile=$state/slurmctld.daemon.pid
SlurmdPidFile=$state/slurmd.daemon.pid
SlurmctldLogFile=$state/slurmctld.log
SlurmdLogFile=$state/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
SwitchType=switch/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MailProg=/bin/true
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=1,bf_interval=1
MaxArraySize=100001
MaxJobCount=200000
ReturnToService=2
KillWait=2
NodeName=localnode NodeAddr=127.0.0.1 NodeHostname=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=test Nodes=localnode Default=YES MaxTime=INFINITE State=UP
EOF

  launch slurmctld slurmctld -D -f "$conf"
  wait_for slurmctld "slurmctld answering on port $ctld_port" env SLURM_CONF="$conf" sinfo --noheader
  launch slurmd slurmd -D -N localnode -f "$conf"
  wait_for slurmd "the node idle in sinfo" node_idle

  printf 'export SLURM_CONF=%q\n' "$conf" > "$state/env"
  cat "$state/env"
}

case "$action" in
  start) do_start ;;
  stop) do_stop ;;
  *) usage ;;
esac
