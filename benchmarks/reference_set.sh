#!/usr/bin/env bash
# The reference set: short runs of every path a change may touch (AVM with
# both motility rules, TVM, SPV, each with cycling; capped steps; Heun with
# noise sub-steps; trajectories; `tissue events`; 1 and 2 threads), written
# by two binaries and compared file by file.
#
#   bash benchmarks/reference_set.sh OLD_BINARY NEW_BINARY [WORK_DIR]
#
# Prints one line per differing file and exits 1 if any differs. Files that
# hold wall-clock times or the binary's identity (meta.json, the timings of
# summary.json, progress logs) are compared with those fields removed, and
# with the JSON keys named in REFERENCE_NEW_KEYS (comma-separated) removed
# too: what a change adds to the summaries without touching the rest, as
# `REFERENCE_NEW_KEYS=stationarity` did.
# Runs take about a minute per binary on this machine kind.
set -euo pipefail
old=$(realpath "$1")
new=$(realpath "$2")
work=${3:-$(mktemp -d)}
mkdir -p "$work"

# name | arguments after `run` (or `events` for the single-event experiment)
cases=(
  "avm|run --set run.duration=40 --set run.relax=2 --set trajectory.every=2 --set observe.dynamics.max_lag=20"
  "avm-vm|run --set model.motility=vertex-mean --set run.duration=30 --set run.relax=2 --set observe.dynamics.max_lag=15"
  "avm-cyc|run configs/avm-cycling.toml --set cycling.tau_delta=30 --set run.duration=40 --set run.relax=2 --set observe.dynamics.max_lag=20 --set trajectory.every=5"
  "avm-cap|run --set cycling.tau_delta=30 --set run.max_move=0.002 --set run.duration=20 --set run.relax=2 --set observe.dynamics.max_lag=10"
  "tvm|run configs/tvm.toml --set run.duration=40 --set run.relax=2 --set observe.dynamics.max_lag=20 --set trajectory.every=5"
  "tvm-heun|run configs/tvm.toml --set run.integrator=heun --set run.noise_substeps=4 --set cycling.tau_delta=50 --set run.duration=30 --set run.relax=2 --set observe.dynamics.max_lag=15"
  "spv|run configs/spv.toml --set run.duration=40 --set run.relax=2 --set observe.dynamics.max_lag=20 --set trajectory.every=5"
  "spv-cyc|run configs/spv.toml --set cycling.tau_delta=30 --set run.max_move=0.01 --set run.duration=20 --set run.relax=2 --set observe.dynamics.max_lag=10"
  "events|events --realisations 4 --equilibrate 2 --window 3 --set run.relax=2"
  "replicas|run --set run.replicas=2 --set run.duration=20 --set run.relax=2 --set observe.dynamics.max_lag=10"
  "compare|compare benchmarks/reference_compare/avm.toml benchmarks/reference_compare/spv.toml"
)

run_case() { # binary out threads args...
  local bin=$1 out=$2 threads=$3
  shift 3
  rm -rf "$out"
  RAYON_NUM_THREADS=$threads "$bin" "$@" --out "$out" >"$out.log" 2>&1 || {
    echo "$bin $* failed (exit $?):" >&2
    tail -3 "$out.log" >&2
    return 1
  }
}

# A JSON file with the fields that differ between two identical runs
# (wall-clock times, the binary and the host) removed.
strip_json() {
  python3 -c '
import json, sys
import os
drop = {"wall_seconds", "relax_seconds", "loop_seconds", "steps_per_second",
        "microseconds_per_cell_step", "date_utc", "command_line", "git_revision"}
drop |= {k for k in os.environ.get("REFERENCE_NEW_KEYS", "").split(",") if k}
def clean(x):
    if isinstance(x, dict):
        return {k: clean(v) for k, v in x.items() if k not in drop}
    if isinstance(x, list):
        return [clean(v) for v in x]
    return x
print(json.dumps(clean(json.load(open(sys.argv[1]))), sort_keys=True, indent=1))
' "$1"
}

status=0
for threads in 1 2; do
  for case in "${cases[@]}"; do
    name=${case%%|*}
    args=${case#*|}
    # shellcheck disable=SC2086
    run_case "$old" "$work/old-$name-$threads" "$threads" $args
    # shellcheck disable=SC2086
    run_case "$new" "$work/new-$name-$threads" "$threads" $args
    a="$work/old-$name-$threads"
    b="$work/new-$name-$threads"
    while IFS= read -r rel; do
      if [[ ! -e "$b/$rel" ]]; then
        echo "missing in new: $name/$threads/$rel"; status=1; continue
      fi
      case "$rel" in
        *.json)
          if ! diff -q <(strip_json "$a/$rel") <(strip_json "$b/$rel") >/dev/null; then
            echo "differs: $name/$threads/$rel"; status=1
          fi ;;
        # compare.md's last column is steps per second (compare.json, with
        # its timings removed, holds the same table).
        *.log|*progress*|*compare.md) ;;
        *)
          if ! cmp -s "$a/$rel" "$b/$rel"; then
            echo "differs: $name/$threads/$rel"; status=1
          fi ;;
      esac
    done < <(cd "$a" && find . -type f | sort)
    while IFS= read -r rel; do
      [[ -e "$a/$rel" ]] || { echo "new only: $name/$threads/$rel"; status=1; }
    done < <(cd "$b" && find . -type f | sort)
  done
done
files=$(find "$work" -path "$work/old-*" -type f | wc -l)
echo "reference set: $files files per binary compared in $work"
exit $status
