#!/usr/bin/env bash
# A/B timing of two vibrotwin builds over one segment of a run, for speed work on this
# kind of VM, where one binary's time moves by up to 2x within minutes (PERFORMANCE.md,
# "Measuring a change on this VM"): each round resumes the same checkpoint with both binaries *at the same
# time*, one per core (taskset), the cores swapped every round, so that both see the
# same machine; it prints each round's wall seconds and the median and summed ratio B/A.
# Both runs must write the same timeseries.csv (a change meant to keep every bit); a
# round where they differ is reported and the script exits 1 (--allow-diff to go on).
#
#   scripts/ab_segment.sh [--rounds N] [--allow-diff] CHECKPOINT_DIR STOP_S BIN_A BIN_B
#
# CHECKPOINT_DIR: the --out folder of a stopped run, e.g. the late fill and the drive:
#   target/release/vibrotwin sim configs/paper.toml --threads 1 --quiet --stop-at-s 0.9 --out /tmp/seg/l90
#   target/release/vibrotwin sim configs/paper.toml --threads 1 --quiet --stop-at-s 1.3 --out /tmp/seg/c130
# then e.g. `scripts/ab_segment.sh /tmp/seg/l90 0.92 /tmp/old /tmp/new`. The folder is
# copied for every run and never written. BIN_B = BIN_A gives the noise of the method
# (an A/A control; late fill median 1.007, drive 1.049 when measured). One thread only:
# two-thread runs cannot have a core each.
set -euo pipefail

die() { echo "ab_segment.sh: error: $*" >&2; exit 1; }

ROUNDS=8
ALLOW_DIFF=0
while [[ ${1:-} == --* ]]; do
    case $1 in
        --rounds)
            [[ ${2:-} =~ ^[1-9][0-9]*$ ]] || die "--rounds needs a positive integer, got '${2:-}'"
            ROUNDS=$2
            shift 2
            ;;
        --allow-diff) ALLOW_DIFF=1; shift ;;
        *) die "unknown option '$1'" ;;
    esac
done
[[ $# -eq 4 ]] || die "usage: $0 [--rounds N] [--allow-diff] CHECKPOINT_DIR STOP_S BIN_A BIN_B"
SEG=$1 STOP=$2 A=$3 B=$4
[[ -f $SEG/checkpoint.bin ]] || die "no checkpoint.bin in '$SEG' (make one with vibrotwin sim ... --stop-at-s T --out DIR)"
[[ $STOP =~ ^[0-9]+([.][0-9]+)?$ ]] || die "STOP_S must be a number of seconds, got '$STOP'"
for bin in "$A" "$B"; do
    [[ -x $bin ]] || die "'$bin' is not an executable"
done
for c in taskset python3; do
    command -v "$c" >/dev/null || die "'$c' not found"
done
[[ $(nproc) -ge 2 ]] || die "needs two cores"

WORK=$(mktemp -d /tmp/ab_segment.XXXXXX)
trap 'rm -rf "$WORK"' EXIT

run() { # BIN CORE DIR
    cp -r "$SEG"/. "$3"/
    local t0 t1
    t0=$(date +%s.%N)
    taskset -c "$2" "$1" sim --threads 1 --quiet --out "$3" --resume --stop-at-s "$STOP" \
        >"$3/log" 2>&1 || { echo "FAILED: $1 (see below)" >"$3/wall"; tail -5 "$3/log" >>"$3/wall"; return 0; }
    t1=$(date +%s.%N)
    python3 -c "print(f'{$t1 - $t0:.3f}')" >"$3/wall"
}

diffs=0
: >"$WORK/pairs"
for r in $(seq "$ROUNDS"); do
    DA=$WORK/a$r DB=$WORK/b$r
    mkdir -p "$DA" "$DB"
    if ((r % 2)); then ca=0 cb=1; else ca=1 cb=0; fi
    run "$A" "$ca" "$DA" &
    run "$B" "$cb" "$DB" &
    wait
    for d in "$DA" "$DB"; do
        grep -q FAILED "$d/wall" && die "round $r: $(cat "$d/wall")"
    done
    same=same
    cmp -s "$DA/timeseries.csv" "$DB/timeseries.csv" || { same=DIFFER; diffs=$((diffs + 1)); }
    echo "round $r (A on core $ca): A $(cat "$DA/wall") s, B $(cat "$DB/wall") s, series $same"
    echo "$(cat "$DA/wall") $(cat "$DB/wall")" >>"$WORK/pairs"
    rm -rf "$DA" "$DB"
done
python3 - "$WORK/pairs" <<'PY'
import statistics, sys
p = [tuple(map(float, l.split())) for l in open(sys.argv[1]) if l.strip()]
r = [b / a for a, b in p]
print(f"B/A: median {statistics.median(r):.3f}, sum {sum(b for _, b in p) / sum(a for a, _ in p):.3f}, "
      f"{sum(x < 1 for x in r)} of {len(r)} rounds B faster")
PY
if ((diffs > 0)); then
    echo "ab_segment.sh: $diffs round(s) wrote different timeseries.csv" >&2
    ((ALLOW_DIFF)) || exit 1
fi
