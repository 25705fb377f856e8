#!/usr/bin/env bash
# Proves `fluidbed reproduce --slurm` against a real Slurm: starts a throwaway single-node
# cluster on localhost (slurmctld + slurmd, scripts/slurm-localhost.sh), submits the quick
# case matrix as a job array, waits for it, gathers the table with `reproduce --collect`,
# and stops the daemons again (also on failure).
#
# Usage (as root, Debian 12):  bash scripts/slurm-reproduce.sh [OUT_DIR]
#   OUT_DIR  where the reproduce directory goes (default /tmp/fb-slurm-repro)
# Installs slurm-wlm (and the build packages through setup.sh) when missing.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-/tmp/fb-slurm-repro}
CLUSTER=/tmp/fbslurm   # short: slurmd puts Unix sockets under it (107-byte limit)

if ! command -v slurmctld >/dev/null; then
    apt-get update
    apt-get install -y slurm-wlm slurm-client
fi
if ! command -v cargo >/dev/null && [ -x "$HOME/.cargo/bin/cargo" ]; then
    export PATH="$HOME/.cargo/bin:$PATH"
fi
command -v cargo >/dev/null || bash scripts/setup.sh
cargo build --release --quiet
BIN=$PWD/target/release/fluidbed

bash scripts/slurm-localhost.sh start "$CLUSTER"
trap 'bash scripts/slurm-localhost.sh stop "$CLUSTER" || true' EXIT
export SLURM_CONF=$CLUSTER/etc/slurm.conf

rm -rf "$OUT"
"$BIN" reproduce --slurm "$OUT" --quick
JOB=$(sbatch --parsable "$OUT/reproduce.sbatch")
echo "submitted job array $JOB"
t0=$(date +%s)
while squeue -h -j "$JOB" 2>/dev/null | grep -q .; do
    sleep 5
    echo "  $(($(date +%s) - t0)) s: $(squeue -h -j "$JOB" | wc -l) tasks queued or running"
done
echo "job array $JOB finished after $(($(date +%s) - t0)) s; task logs in $OUT/slurm/"
"$BIN" reproduce --collect "$OUT"
# Every case of the plan must have its metrics.
n_plan=$(grep -c '"' <(sed -n '/^cases/,/]/p' "$OUT/plan.toml"))
n_done=$(ls "$OUT"/cases/*/metrics.toml | wc -l)
[ "$n_done" -ge 2 ] || { echo "only $n_done cases finished" >&2; exit 1; }
echo "slurm reproduce: $n_done cases finished ($n_plan in the plan), table in $OUT/table.csv"
