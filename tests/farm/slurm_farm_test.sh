#!/usr/bin/env bash
# The farm on a real single-node Slurm (slurm_cluster.sh): the example scene, stretched to
# four chunks, baked as a four-task job array and merged must give the local bake's bytes;
# then one task killed mid-write (after its part, before its record) must cancel the merge,
# `probeforge merge` must refuse naming the chunk, and resubmitting that task alone must
# complete the bake, again byte-identical.
#   slurm_farm_test.sh PROBEFORGE EXAMPLES_DIR WORK_DIR
set -euo pipefail
pf=$1 examples=$2 work=$3
for tool in slurmctld slurmd sbatch scontrol sinfo munged; do
  command -v "$tool" > /dev/null || { echo "skipped: $tool is not installed (bash run.sh test installs Slurm)"; exit 77; }
done
[[ $(id -u) -eq 0 ]] || { echo "skipped: the single-node Slurm runs its daemons as root"; exit 77; }
here=$(cd "$(dirname "$0")" && pwd)
source "$here/slurm_cluster.sh"
rm -rf "$work"
mkdir -p "$work/cluster"
trap 'cluster_stop "$work/cluster"' EXIT
cluster_start "$work/cluster"

fail() { echo "FAIL: $*" >&2; exit 1; }

# Waits until Slurm has finished with job $1 (gone from the queue); prints its final state.
wait_job() {
  local i state
  for i in $(seq 600); do
    state=$(scontrol -o show job "$1" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | sort -u | tr '\n' ' ')
    case "$state" in
      *PENDING*|*RUNNING*|*CONFIGURING*|*COMPLETING*|"") sleep 0.2 ;;
      *) echo "$state"; return 0 ;;
    esac
  done
  fail "job $1 did not finish in 120 s"
}

same_as_local() {
  local n=0 f
  for f in "$work/local"/*; do
    cmp -s "$f" "$1/$(basename "$f")" || fail "$1/$(basename "$f") differs from the local bake"
    n=$((n + 1))
  done
  [[ $n -eq $(ls "$1" | wc -l) ]] || fail "$1 holds other files than the local bake"
  echo "$1: $n files byte-identical to the local bake"
}

cat > "$work/level.json" <<JSON
{"scene": "$examples/room.glb", "sky": {"zenith": [0.3, 0.5, 1.0], "horizon": [1.0, 0.9, 0.8]},
 "bounces": 2, "quality": "draft", "bounds": {"min": [58, 0, -2], "max": [70, 4, 10]}}
JSON
"$pf" bake -q "$work/level.json" -o "$work/local"

# 1. The whole farm through submit.sh.
out=$("$pf" farm slurm "$work/level.json" -o "$work/farm" --tasks 4 --submit)
echo "$out"
[[ $out == *"4 chunks in 4 array tasks"* ]] || fail "expected four array tasks"
merge=$(sed -n 's/.*merge \([0-9][0-9]*\).*/\1/p' <<< "$out")
[[ -n $merge ]] || fail "no merge job id"
state=$(wait_job "$merge")
[[ $state == *COMPLETED* ]] || fail "merge job ended $state: $(cat "$work/farm/farm/logs/merge.out")"
same_as_local "$work/farm/baked"

# 2. Task 2 killed after its part file, before its record; the other three run normally.
scripts=$work/farm2/farm
"$pf" farm slurm -q "$work/level.json" -o "$work/farm2" --tasks 4
good=$(sbatch --parsable --array=1,3,4 "$scripts/bake_array.sbatch")
bad=$(PROBEFORGE_FAULT_KILL_AFTER_FILES=1 sbatch --parsable --array=2 "$scripts/bake_array.sbatch")
merge=$(sbatch --parsable --dependency=afterok:${good%%;*}:${bad%%;*} --kill-on-invalid-dep=yes "$scripts/merge.sbatch")
state=$(wait_job "${bad%%;*}")
[[ $state != *COMPLETED* ]] || fail "the killed task reads as completed"
state=$(wait_job "$merge")
[[ $state == *CANCELLED* ]] || fail "the merge was not cancelled after a failed task (it ended $state)"
[[ ! -e $work/farm2/baked ]] || fail "a cancelled merge wrote output"
chunk=$(sed -n 2p "$scripts/tasks.txt")
if "$pf" merge "$work/level.json" "$work/farm2/parts" -o "$work/farm2/baked" > "$work/refused.txt" 2>&1; then
  fail "merge accepted a bake with a killed task"
fi
grep -q "chunk $chunk: missing" "$work/refused.txt" || fail "merge did not name chunk $chunk: $(cat "$work/refused.txt")"
[[ ! -e $work/farm2/baked ]] || fail "a refused merge wrote output"
if "$pf" farm status "$work/farm2" > "$work/status.txt"; then fail "farm status says done with a killed task"; fi
grep -q "task 2 ($chunk): 1 of 1 chunks not done" "$work/status.txt" || fail "farm status: $(cat "$work/status.txt")"
grep -q "resubmit: sbatch --array=2 " "$work/status.txt" || fail "farm status: $(cat "$work/status.txt")"
echo "task 2 ($chunk) killed: merge cancelled by Slurm, refused by hand naming the chunk, farm status names task 2"

# 3. Task 2 alone again, then the merge.
again=$(sbatch --parsable --array=2 "$scripts/bake_array.sbatch")
merge=$(sbatch --parsable --dependency=afterok:${again%%;*} --kill-on-invalid-dep=yes "$scripts/merge.sbatch")
state=$(wait_job "$merge")
[[ $state == *COMPLETED* ]] || fail "merge after the resubmitted task ended $state"
same_as_local "$work/farm2/baked"
"$pf" farm status -q "$work/farm2" || fail "farm status: not done after the resubmitted task"
echo "slurm farm: ok"
