#!/usr/bin/env bash
# A single-node SLURM cluster on localhost for `make test-slurm`: munge, MariaDB, slurmdbd (the executor plugin
# polls sacct, so the cluster needs accounting), slurmctld and slurmd, with this machine's CPUs and memory.
#   tests/slurm/cluster.sh start   # installs the Debian packages if missing (as root), writes the configs, starts
#   tests/slurm/cluster.sh stop    # stops the daemons this script started
# srun inside a job reads only /etc/slurm/slurm.conf (an exported SLURM_CONF does not reach it), so the configs go
# there; an existing /etc/slurm/slurm.conf that this script did not write is left alone (the start fails).
set -euo pipefail

ACCOUNT=hoi-test
CLUSTER=hoi-test
PIDS=/run/hoi-test-slurm
MARK="# written by hoi tests/slurm/cluster.sh"

log() { echo "[slurm-test] $*"; }

install() {
    local need=()
    for b in slurmctld slurmd slurmdbd munged mariadbd sacctmgr; do command -v "$b" >/dev/null || need+=("$b"); done
    if ((${#need[@]})); then
        log "installing slurm-wlm slurmdbd munge mariadb-server (missing: ${need[*]})"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm slurmdbd munge mariadb-server >/dev/null
    fi
}

write_configs() {
    local host cpus mem
    host=$(hostname -s)
    cpus=$(nproc)
    mem=$(($(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024))
    if [[ -f /etc/slurm/slurm.conf ]] && ! grep -q "$MARK" /etc/slurm/slurm.conf; then
        log "/etc/slurm/slurm.conf exists and is not this test's: refusing to overwrite it"
        exit 1
    fi
    mkdir -p /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm "$PIDS"
    cat >/etc/slurm/slurm.conf <<EOF
$MARK
ClusterName=$CLUSTER
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=$PIDS/slurmctld.pid
SlurmdPidFile=$PIDS/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/linux
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=127.0.0.1
AccountingStorageEnforce=associations
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MpiDefault=none
SchedulerType=sched/backfill
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=cpu Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
    cat >/etc/slurm/slurmdbd.conf <<EOF
$MARK
AuthType=auth/munge
DbdHost=$host
DbdAddr=127.0.0.1
SlurmUser=root
PidFile=$PIDS/slurmdbd.pid
LogFile=/var/log/slurm/slurmdbd.log
StorageType=accounting_storage/mysql
StorageHost=127.0.0.1
StorageUser=slurm
StoragePass=hoi-test-only
StorageLoc=slurm_acct_db
EOF
    chmod 600 /etc/slurm/slurmdbd.conf
}

wait_for() {  # wait_for SECONDS DESCRIPTION COMMAND...
    local t=$1 what=$2
    shift 2
    for _ in $(seq "$t"); do "$@" >/dev/null 2>&1 && return 0; sleep 1; done
    log "timed out waiting for $what"
    return 1
}

start() {
    install
    write_configs
    if [[ ! -s /etc/munge/munge.key ]]; then
        (mungekey --create 2>/dev/null || dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null)
    fi
    chown munge:munge /etc/munge/munge.key 2>/dev/null || true
    chmod 400 /etc/munge/munge.key
    mkdir -p /run/munge && chown munge:munge /run/munge 2>/dev/null || true
    if ! pgrep -x munged >/dev/null; then
        log "starting munged"
        (su -s /bin/sh munge -c "munged" 2>/dev/null || munged --force)
        touch "$PIDS/started-munged"
    fi
    wait_for 20 munge munge -n
    if ! pgrep -x mariadbd >/dev/null && ! pgrep -x mysqld >/dev/null; then
        log "starting MariaDB"
        mkdir -p /run/mysqld && chown mysql:mysql /run/mysqld
        (mysqld_safe --user=mysql >/var/log/slurm/mariadb.log 2>&1 &)
        touch "$PIDS/started-mariadb"
    fi
    wait_for 60 MariaDB mysqladmin ping
    mysql -u root <<'EOF'
CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY 'hoi-test-only';
CREATE USER IF NOT EXISTS 'slurm'@'127.0.0.1' IDENTIFIED BY 'hoi-test-only';
CREATE DATABASE IF NOT EXISTS slurm_acct_db;
GRANT ALL ON slurm_acct_db.* TO 'slurm'@'localhost';
GRANT ALL ON slurm_acct_db.* TO 'slurm'@'127.0.0.1';
FLUSH PRIVILEGES;
EOF
    log "starting slurmdbd"
    pgrep -x slurmdbd >/dev/null || slurmdbd
    wait_for 60 slurmdbd sacctmgr -n list cluster
    sacctmgr -i add cluster "$CLUSTER" >/dev/null 2>&1 || true
    log "starting slurmctld and slurmd"
    pgrep -x slurmctld >/dev/null || slurmctld
    wait_for 60 slurmctld scontrol ping
    pgrep -x slurmd >/dev/null || slurmd
    sacctmgr -i add account "$ACCOUNT" Cluster="$CLUSTER" Description="hoi tests" Organization=hoi >/dev/null 2>&1 || true
    sacctmgr -i add user root Account="$ACCOUNT" Cluster="$CLUSTER" >/dev/null 2>&1 || true
    scontrol update NodeName="$(hostname -s)" State=RESUME >/dev/null 2>&1 || true
    wait_for 60 "an idle node" sh -c "sinfo -h -o %T | grep -Eq 'idle|mixed'"
    log "cluster up: $(sinfo -h -o '%P %D %c %m %T' | head -1); account $ACCOUNT"
}

stop() {
    log "stopping the test cluster"
    scontrol shutdown >/dev/null 2>&1 || true
    pkill -x slurmd 2>/dev/null || true
    pkill -x slurmctld 2>/dev/null || true
    pkill -x slurmdbd 2>/dev/null || true
    if [[ -f "$PIDS/started-mariadb" ]]; then mysqladmin shutdown 2>/dev/null || true; rm -f "$PIDS/started-mariadb"; fi
    if [[ -f "$PIDS/started-munged" ]]; then pkill -x munged 2>/dev/null || true; rm -f "$PIDS/started-munged"; fi
}

case "${1:-}" in
    start) start ;;
    stop) stop ;;
    *) echo "usage: $0 start|stop" >&2; exit 2 ;;
esac
