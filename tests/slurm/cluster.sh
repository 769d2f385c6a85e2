# A private single-node Slurm cluster for tests, sourced by tests/slurm/run.sh:
# munged, slurmctld and slurmd run from files in one temporary folder, on
# ports of their own, and stop by pid. No system service is touched.
#
#   cluster_start DIR    start it (needs root), export SLURM_CONF
#   cluster_stop         stop every daemon it started

cluster_pids=()

cluster_start() {
    local dir=$1 host port
    host=$(hostname -s)
    # Ports of our own, away from Slurm's defaults (6817-6819).
    port=$((20000 + RANDOM % 20000))
    mkdir -p "$dir/state" "$dir/spool" "$dir/log"
    dd if=/dev/urandom of="$dir/munge.key" bs=1024 count=1 status=none
    chmod 400 "$dir/munge.key"
    munged --force --key-file="$dir/munge.key" --socket="$dir/munge.socket" \
        --pid-file="$dir/munged.pid" --log-file="$dir/log/munged.log" \
        --seed-file="$dir/munge.seed"
    cluster_pids+=("$(cat "$dir/munged.pid")")
    cat >"$dir/slurm.conf" <<CONF
ClusterName=limntest
SlurmctldHost=$host
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$dir/munge.socket
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
KillWait=30
SlurmctldTimeout=30
SlurmdTimeout=30
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
    export SLURM_CONF=$dir/slurm.conf
    slurmctld -f "$SLURM_CONF" -i
    slurmd -f "$SLURM_CONF"
    local t
    for t in $(seq 1 100); do
        [ -s "$dir/slurmctld.pid" ] && [ -s "$dir/slurmd.pid" ] && break
        sleep 0.2
    done
    cluster_pids+=("$(cat "$dir/slurmctld.pid")" "$(cat "$dir/slurmd.pid")")
    # Ready when the node takes work.
    for t in $(seq 1 150); do
        case $(sinfo -h -N -o %T 2>/dev/null) in
            idle*) return 0 ;;
        esac
        sleep 0.2
    done
    echo "slurm test cluster did not come up; logs in $dir/log" >&2
    tail -n 20 "$dir"/log/*.log >&2
    return 1
}

cluster_stop() {
    local pid
    for pid in "${cluster_pids[@]}"; do
        kill "$pid" 2>/dev/null || true
    done
    for pid in "${cluster_pids[@]}"; do
        for _ in $(seq 1 50); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.1
        done
        kill -9 "$pid" 2>/dev/null || true
    done
    cluster_pids=()
}
