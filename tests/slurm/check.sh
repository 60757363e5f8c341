#!/usr/bin/env bash
# A real Slurm test of `tissue sweep slurm`: a one-node cluster on this host
# (munged, slurmctld and slurmd from Debian's slurm-wlm and munge packages,
# installed when missing), a small sweep submitted with the generated
# submit.sbatch, a bounded wait, every point complete per `tissue sweep
# collect` and `tissue sweep run`, and the daemons stopped by their pid
# files. Everything lives in a temporary directory; it passes when run
# twice in a row. Usage: tests/slurm/check.sh PATH_TO_TISSUE
set -euo pipefail
tissue=$(realpath "${1:?usage: tests/slurm/check.sh PATH_TO_TISSUE}")
here=$(cd "$(dirname "$0")" && pwd)

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  echo "installing slurm-wlm and munge"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi

root=$(mktemp -d /tmp/tissue-slurm.XXXXXX)
host=$(hostname -s)
cpus=$(nproc)
mkdir -p "$root"/{state,spool,log,munge,sweep}
export SLURM_CONF="$root/slurm.conf"

stop() {
  for pid in "$root/slurmd.pid" "$root/slurmctld.pid" "$root/munge/munged.pid"; do
    if [ -s "$pid" ]; then kill "$(cat "$pid")" 2>/dev/null || true; fi
  done
  sleep 1
}
trap stop EXIT

# Munge: a fresh key and a socket of our own.
dd if=/dev/urandom of="$root/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$root/munge/munge.key"
chmod 700 "$root/munge"
munged --force --key-file="$root/munge/munge.key" --socket="$root/munge/munge.socket" \
  --pid-file="$root/munge/munged.pid" --log-file="$root/munge/munged.log" \
  --seed-file="$root/munge/munged.seed"

cat > "$SLURM_CONF" <<CONF
ClusterName=tissuetest
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$root/munge/munge.socket
SlurmctldPort=16817
SlurmdPort=16818
StateSaveLocation=$root/state
SlurmdSpoolDir=$root/spool
SlurmctldPidFile=$root/slurmctld.pid
SlurmdPidFile=$root/slurmd.pid
SlurmctldLogFile=$root/log/slurmctld.log
SlurmdLogFile=$root/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=1024 State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF

slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 60); do
  if sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then break; fi
  sleep 1
done
sinfo -h -o '%P %T %c' || { cat "$root"/log/*.log; exit 1; }

sweep="$here/sweep.toml"
out="$root/sweep/out"
# The options most clusters require, written into the script and taken by
# this cluster's sbatch (no accounting here: the account and the QOS are
# recorded, not enforced).
submit=$("$tissue" sweep slurm "$sweep" --out "$out" --partition test --max-parallel "$cpus" \
  --mem 100M --account tissuetest --qos normal --sbatch-line=--comment=tissue-check)
for line in "--mem=100M" "--account=tissuetest" "--qos=normal" "--comment=tissue-check"; do
  grep -qx -- "#SBATCH $line" "$out/submit.sbatch" || { echo "no #SBATCH $line"; exit 1; }
done
echo "$submit"
job=$(${submit/sbatch/sbatch --parsable})
echo "submitted job array $job"
scontrol show job "$job" | grep -q "Comment=tissue-check" || { echo "the extra line did not reach Slurm"; exit 1; }
# Bounded wait: the array leaves the queue, or the test fails.
for _ in $(seq 300); do
  if [ -z "$(squeue -h -j "$job" 2>/dev/null)" ]; then break; fi
  sleep 1
done
if [ -n "$(squeue -h -j "$job" 2>/dev/null)" ]; then
  echo "the job array did not finish in 300 s"; squeue; exit 1
fi
"$tissue" sweep collect "$out"
n=$(grep -c ',complete,' "$out/table.csv" || true)
total=$(($(wc -l < "$out/table.csv") - 1))
echo "$n of $total points complete"
if [ "$total" -lt 4 ] || [ "$n" -ne "$total" ]; then
  cat "$out"/slurm/* 2>/dev/null | tail -20; exit 1
fi
# Resubmitting runs nothing new: every task finds its point complete.
"$tissue" sweep run "$sweep" --out "$out" | grep -q "0 run now, $total already complete"
trap - EXIT
stop
rm -rf "$root"
echo "slurm: ok"
