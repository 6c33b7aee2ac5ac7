#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for testing `vibrotwin sweep --slurm`:
# Debian's slurm-wlm with munge, one node (this host, all its cores), one partition
# `debug`, no accounting, no cgroups (proctrack/linuxproc, task/none), daemons as root.
#
#   scripts/slurm/local_cluster.sh install  # apt-get install slurm-wlm munge, if missing
#   scripts/slurm/local_cluster.sh start    # install if needed, write the configs, start
#   scripts/slurm/local_cluster.sh status   # sinfo and the daemons' pids
#   scripts/slurm/local_cluster.sh stop     # stop slurmd, slurmctld, munged
#
# Needs root (apt-get, /etc/slurm, /etc/munge). Idempotent: `start` on a running cluster
# only waits for the node to be idle. Logs: /var/log/slurm/slurm{ctld,d}.log,
# /var/log/munge/munged.log. It overwrites /etc/slurm/slurm.conf: not for a real cluster.
set -euo pipefail

die() { echo "local_cluster.sh: error: $*" >&2; exit 1; }
say() { echo "local_cluster.sh: $*" >&2; }

cmd=${1:-start}
[[ $(id -u) -eq 0 ]] || die "must run as root"
NODE=$(hostname -s)
CONF=/etc/slurm/slurm.conf

install() {
    if command -v slurmctld >/dev/null && command -v slurmd >/dev/null \
        && command -v sbatch >/dev/null && command -v munged >/dev/null; then
        return
    fi
    say "installing slurm-wlm and munge (apt-get)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null || die "apt-get update failed"
    apt-get install -y -qq slurm-wlm munge >/dev/null || die "apt-get install slurm-wlm munge failed"
}

# Each daemon's pid file: a daemon is running when its file names a live process, and it
# is stopped by that pid only (other Slurm or munge processes on the host are not ours).
pidfile() {
    case $1 in
        munged) echo /run/munge/munged.pid ;;
        slurmctld) echo /run/slurmctld.pid ;;
        slurmd) echo /run/slurmd.pid ;;
    esac
}
pid_of() { local f; f=$(pidfile "$1"); [[ -s $f ]] && cat "$f"; }
running() { local p; p=$(pid_of "$1") && [[ -n $p ]] && kill -0 "$p" 2>/dev/null; }

start_munge() {
    running munged && return
    mkdir -p /etc/munge /var/lib/munge /var/log/munge /run/munge
    if [[ ! -s /etc/munge/munge.key ]]; then
        say "creating /etc/munge/munge.key"
        if command -v mungekey >/dev/null; then
            mungekey --create --keyfile=/etc/munge/munge.key --force
        else
            dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
        fi
    fi
    chown -R munge:munge /etc/munge /var/lib/munge /var/log/munge /run/munge
    chmod 0700 /etc/munge /var/lib/munge /var/log/munge
    chmod 0755 /run/munge
    chmod 0400 /etc/munge/munge.key
    runuser -u munge -- /usr/sbin/munged || die "munged did not start (see /var/log/munge/munged.log)"
    for _ in $(seq 50); do munge -n >/dev/null 2>&1 && return; sleep 0.1; done
    die "munge does not answer (munge -n)"
}

write_conf() {
    local cpus mem
    cpus=$(nproc)
    mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024 ))
    mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
    cat >"$CONF" <<CONF
# Written by vibrotwin scripts/slurm/local_cluster.sh: one node, for tests only.
ClusterName=vibrotwin-local
SlurmctldHost=$NODE
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=10
MinJobAge=300
NodeName=$NODE CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
    # No cgroup.conf: slurmd 22.05 loads a cgroup plugin in any case (autodetect finds
    # v1 here) and refuses `CgroupPlugin=disabled`, which only later versions know.
}

wait_idle() {
    for _ in $(seq 60); do
        state=$(sinfo -h -n "$NODE" -o %T 2>/dev/null | head -1 || true)
        case $state in
            idle|mixed|allocated) say "node $NODE is $state"; return ;;
            down*|drain*|fail*) scontrol update nodename="$NODE" state=resume >/dev/null 2>&1 || true ;;
        esac
        sleep 1
    done
    sinfo -N -l >&2 || true
    die "node $NODE not idle after 60 s (see /var/log/slurm/slurmd.log, slurmctld.log)"
}

start() {
    install
    start_munge
    if ! running slurmctld || ! running slurmd; then
        write_conf
    fi
    if ! running slurmctld; then
        say "starting slurmctld"
        slurmctld -c >/dev/null 2>&1 || slurmctld -c || die "slurmctld did not start (see /var/log/slurm/slurmctld.log)"
    fi
    if ! running slurmd; then
        say "starting slurmd"
        slurmd >/dev/null 2>&1 || slurmd || die "slurmd did not start (see /var/log/slurm/slurmd.log)"
    fi
    wait_idle
}

stop() {
    for d in slurmd slurmctld munged; do
        if running "$d"; then
            say "stopping $d (pid $(pid_of "$d"))"
            local p
            p=$(pid_of "$d")
            kill "$p" || true
            for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
        fi
    done
}

case $cmd in
    install) install ;;
    start) start ;;
    stop) stop ;;
    status)
        for d in munged slurmctld slurmd; do
            if running "$d"; then state="pid $(pid_of "$d")"; else state="not running"; fi
            printf '%-10s %s\n' "$d" "$state"
        done
        sinfo 2>&1 || true ;;
    *) die "usage: $0 install|start|status|stop" ;;
esac
