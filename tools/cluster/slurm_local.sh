#!/usr/bin/env bash
# Starts a one-node Slurm (slurmctld + slurmd on this host, munge auth) under /tmp/zedi-slurm and
# runs the job-array test against it: `bash tools/cluster/slurm_local.sh`. Installs Debian's
# slurm-wlm if it is missing. Exit 0 with "slurm: unavailable" when Slurm cannot be installed or
# started here (the test is then not run); the test's own failure is a failure.
set -uo pipefail
cd "$(dirname "$0")/../.."
unavailable() { echo "slurm: unavailable here ($1); the job-array test was not run" >&2; exit 0; }

if ! command -v slurmctld >/dev/null 2>&1; then
  command -v apt-get >/dev/null 2>&1 || unavailable "no apt-get"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q slurm-wlm >/tmp/zedi-slurm-apt.log 2>&1 \
    || unavailable "apt-get install slurm-wlm failed, see /tmp/zedi-slurm-apt.log"
fi
root=/tmp/zedi-slurm
host=$(hostname -s)
mkdir -p "$root/state" "$root/spool" "$root/log"
cat >"$root/slurm.conf" <<CONF
ClusterName=zedi
SlurmctldHost=$host
SlurmUser=root
AuthType=auth/munge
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
ReturnToService=2
NodeName=$host CPUs=$(nproc) RealMemory=$(free -m | awk '/Mem:/{print int($2 * 0.8)}') State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$root/slurm.conf
if [ ! -s /etc/munge/munge.key ]; then
  (command -v mungekey >/dev/null && mungekey --create --force) >/dev/null 2>&1 \
    || (dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null && chmod 400 /etc/munge/munge.key) \
    || unavailable "no munge key"
fi
mkdir -p /run/munge
munged --force >/dev/null 2>&1 || pgrep -x munged >/dev/null || unavailable "munged does not start"
slurmctld -f "$SLURM_CONF" || unavailable "slurmctld does not start"
slurmd -f "$SLURM_CONF" || unavailable "slurmd does not start"
stop() {
  for f in "$root/slurmd.pid" "$root/slurmctld.pid"; do
    [ -s "$f" ] && kill "$(cat "$f")" 2>/dev/null
  done
}
trap stop EXIT
for _ in $(seq 1 30); do
  sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)' && break
  sleep 1
done
sinfo -h -o %T 2>/dev/null | grep -qE '^(idle|mixed|allocated)' || unavailable "the node does not come up"
echo "slurm: one-node cluster up; running the job-array test" >&2
ZEDI_TEST_SLURM=1 cargo test --locked --test tests survey_slurm -- --nocapture
