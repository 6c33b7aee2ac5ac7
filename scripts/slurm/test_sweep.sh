#!/usr/bin/env bash
# `vibrotwin sweep --slurm` against a real single-node Slurm (scripts/slurm/local_cluster.sh):
# a tiny study (3 points, 20 beads, hundredths of a second) submitted as a job array,
# waited for and collected; its time series compared with a local sweep's; submitted
# again (nothing to run); then once more with --no-wait, left to finish in the queue, and
# collected with --collect. About 30 s after the install. Exits non-zero on any failure.
#
#   scripts/slurm/test_sweep.sh [WORK_DIR]       # as root (it starts the cluster)
#
# VIBROTWIN: the binary (default target/debug/vibrotwin, built if missing).
set -euo pipefail

die() { echo "test_sweep.sh: FAIL: $*" >&2; exit 1; }
say() { echo "test_sweep.sh: $*"; }
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
WORK=${1:-$(mktemp -d /tmp/vt_slurm_test.XXXXXX)}
mkdir -p "$WORK"
WORK=$(cd "$WORK" && pwd)
VT=${VIBROTWIN:-$ROOT/target/debug/vibrotwin}
[[ $VT == /* ]] || VT=$PWD/$VT
if [[ ! -x $VT ]]; then
    say "building $VT"
    (cd "$ROOT" && cargo build --quiet --bin vibrotwin) || die "cargo build failed"
fi

"$HERE/local_cluster.sh" start || die "the local cluster did not start"

cat >"$WORK/study.toml" <<TOML
name = "slurm_test"
seeds = [1, 2]
[base]
config = "$ROOT/configs/mini.toml"
set = ["fill.count=20", "fill.rate_per_s=2000", "fill.batch_interval_s=0.002",
       "time.generation_s=0.02", "time.vibration_s=0.02", "measures.coordination_times_s=[0.01]"]
[[point]]
id = "a30"
set = { drive.amplitude_mm = 0.30 }
[[point]]
id = "a25"
set = { drive.amplitude_mm = 0.25 }
TOML
rm -rf "$WORK/out" "$WORK/cache" "$WORK/local" "$WORK/cache_local" "$WORK/out2" "$WORK/cache2"
cd "$WORK"

say "submitting 4 points (--slurm, waiting)"
"$VT" sweep study.toml --out out --cache cache --slurm --quiet --sbatch-arg=--time=00:10:00 \
    >slurm1.log 2>&1 || { cat slurm1.log; die "the Slurm sweep failed"; }
cat slurm1.log
grep -q "submitted Slurm job [0-9]" slurm1.log || die "no job submitted"
grep -q "4 points: 4 ran, 0 cached, 0 failed, 0 not finished" slurm1.log || die "not 4 points ran"
ls out/slurm/*/logs/*_[0-3].out >/dev/null 2>&1 || die "no array task logs"
grep -h "point .*: ran" out/slurm/*/logs/*.out | sort

say "the same points locally"
"$VT" sweep study.toml --out local --cache cache_local --quiet >local.log 2>&1 \
    || { cat local.log; die "the local sweep failed"; }
for d in out/points/*/; do
    id=$(basename "$d")
    cmp -s "$d/timeseries.csv" "local/points/$id/timeseries.csv" || die "$id differs from the local run"
done
say "the 4 time series equal the local sweep's"

say "again: everything cached, nothing submitted"
"$VT" sweep study.toml --out out --cache cache --slurm --quiet >slurm2.log 2>&1 \
    || { cat slurm2.log; die "the second Slurm sweep failed"; }
grep -q "4 cached, 0 to submit" slurm2.log || { cat slurm2.log; die "points were submitted again"; }
grep -q "submitted" slurm2.log && die "submitted again"

say "--no-wait, then --collect"
"$VT" sweep study.toml --out out2 --cache cache2 --slurm --no-wait --quiet >slurm3.log 2>&1 \
    || { cat slurm3.log; die "the --no-wait submission failed"; }
job=$(sed -n 's/^submitted Slurm job \([0-9]*\).*/\1/p' slurm3.log)
[[ -n $job ]] || { cat slurm3.log; die "no job id"; }
for _ in $(seq 120); do
    [[ -z $(squeue -h -j "$job" 2>/dev/null) ]] && break
    sleep 1
done
[[ -z $(squeue -h -j "$job" 2>/dev/null) ]] || die "job $job still queued after 120 s"
"$VT" sweep study.toml --out out2 --cache cache2 --collect --quiet >collect.log 2>&1 \
    || { cat collect.log; die "--collect found unfinished points"; }
grep -q "4 points: 0 ran, 4 cached" collect.log || { cat collect.log; die "not all 4 collected"; }

say "a point whose run fails is reported from its task, the other kept"
printf 'not an stl' >"$WORK/bad.stl"
sed -e 's/^name = .*/name = "slurm_fail"/' -e '/^seeds/d' study.toml >fail.toml
printf '[[point]]\nid = "bad"\nset = { trough.mesh_stl = "%s" }\n' "$WORK/bad.stl" >>fail.toml
rm -rf out3 cache3
if "$VT" sweep fail.toml --out out3 --cache cache3 --slurm --quiet >fail.log 2>&1; then
    cat fail.log; die "a failing point did not fail the sweep"
fi
grep -q "3 points: 2 ran, 0 cached, 1 failed" fail.log || { cat fail.log; die "not 2 ran, 1 failed"; }
grep -q "failed: point bad: building the scenario" fail.log || { cat fail.log; die "no error of point bad"; }

say "Ctrl-C while waiting cancels the job; the stopped run's checkpoint is resumed"
sed -e 's/^name = .*/name = "slurm_stop"/' -e '/^seeds/d' -e 's/time.vibration_s=0.02/time.vibration_s=10/' \
    -e '/^\[\[point\]\]/,$d' study.toml >stop.toml
printf '[[point]]\nid = "long"\n' >>stop.toml
rm -rf out4 cache4
"$VT" sweep stop.toml --out out4 --cache cache4 --slurm --quiet >stop1.log 2>&1 &
sweep_pid=$!
# once the run is under way (50 rows of its 10 000), Ctrl-C the waiting sweep
rows() { cat cache4/*/partial/*/timeseries.csv 2>/dev/null | wc -l; }
for _ in $(seq 600); do
    (($(rows) > 50)) && break
    sleep 0.1
done
(($(rows) > 50)) || die "the long point did not start within 60 s"
kill -INT "$sweep_pid"
if wait "$sweep_pid"; then cat stop1.log; die "a stopped sweep exited 0"; fi
grep -q "0 ran, 0 cached, 0 failed, 1 not finished" stop1.log || { cat stop1.log; die "not stopped"; }
compgen -G "cache4/*/partial/*/checkpoint.bin" >/dev/null || die "no checkpoint kept"
grep -q '"status": "stopped"' out4/slurm/*/status/0.json || die "the task did not report a stop"
"$VT" sweep stop.toml --out out4 --cache cache4 --slurm --quiet >stop2.log 2>&1 \
    || { cat stop2.log; die "the resubmission failed"; }
grep -q "1 ran, 0 cached" stop2.log || { cat stop2.log; die "not resumed to the end"; }
compgen -G "cache4/*/partial/*" >/dev/null && die "the stopped run was not taken over"
say "PASS: Slurm job array sweep, resubmission from the cache, --no-wait and --collect, a failing task, scancel and resume"
