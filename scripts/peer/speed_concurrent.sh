#!/usr/bin/env bash
# The one-thread speed ratio measured with both programs running at the same time, so
# that both see the same machine: this VM's speed drifts by up to 2x within minutes,
# which a one-after-the-other run (speed_compare.sh) cannot tell from the programs.
#   core 0: LIGGGHTS in.generate, then in.vibrate -var vib_steps 331126 (as speed_compare.sh)
#   core 1: vibrotwin sim configs/paper.toml --vibration-s 0.5 --threads 1, back to back,
#           as long as LIGGGHTS runs (a run that has started is finished)
# Ratio: LIGGGHTS's wall time over the mean of the vibrotwin runs. With --swap, a second
# pass with the cores the other way round. Writes OUT_DIR/concurrent.md.
#
#   scripts/peer/speed_concurrent.sh [--swap] OUT_DIR
#
# Env as speed_compare.sh: SHARED, GEN_STEPS (662252), VIB_STEPS (331126),
# VT_VIBRATION_S (0.5), LIGGGHTS.
set -euo pipefail

die() { echo "speed_concurrent.sh: error: $*" >&2; exit 1; }

PASSES="0:1"
if [[ ${1:-} == --swap ]]; then PASSES="0:1 1:0"; shift; fi
[[ $# -eq 1 ]] || die "usage: $0 [--swap] OUT_DIR"
GEN_STEPS=${GEN_STEPS:-662252}
VIB_STEPS=${VIB_STEPS:-331126}
VT_VIBRATION_S=${VT_VIBRATION_S:-0.5}
LIGGGHTS=${LIGGGHTS:-liggghts}

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
SHARED=${SHARED:-$ROOT/../shared}
SRC=$SHARED/bench/liggghts
mkdir -p "$1"
OUT_DIR=$(cd "$1" && pwd)

for c in "$LIGGGHTS" cargo python3 taskset; do
    command -v "$c" >/dev/null || die "'$c' not found"
done
[[ $(nproc) -ge 2 ]] || die "needs two cores"
for f in in.generate in.vibrate make_trough_stl.py; do
    [[ -f $SRC/$f ]] || die "missing $SRC/$f (set SHARED=/path/to/shared)"
done

now() { date +%s.%N; }
secs() { python3 -c "print(f'{$2 - $1:.2f}')"; }

echo "== cargo build --release (not timed)"
(cd "$ROOT" && cargo build --release) || die "cargo build --release failed"
VT=$ROOT/target/release/vibrotwin

REPORT=$OUT_DIR/concurrent.md
{
    echo "# LIGGGHTS and vibrotwin at the same time, one core each"
    echo
    echo "- machine: $(nproc) cores, $(lscpu | grep 'Model name' | sed 's/Model name:\s*//')"
    echo "- $("$LIGGGHTS" -log none -h 2>/dev/null | sed -n 1p || true); vibrotwin $(cd "$ROOT" && git rev-parse --short HEAD 2>/dev/null || echo '?')"
    echo "- LIGGGHTS: in.generate ($GEN_STEPS steps) then in.vibrate ($VIB_STEPS steps);"
    echo "  vibrotwin: sim configs/paper.toml --vibration-s $VT_VIBRATION_S --threads 1, back to back"
    echo
    echo "| pass | LIGGGHTS core | LIGGGHTS wall s | vibrotwin runs (wall s each) | vibrotwin mean s | LIGGGHTS / vibrotwin |"
    echo "|---:|---:|---:|---|---:|---:|"
} >"$REPORT"

pass=0
for cores in $PASSES; do
    pass=$((pass + 1))
    lc=${cores%%:*}
    vc=${cores##*:}
    LG=$OUT_DIR/pass$pass/liggghts
    mkdir -p "$LG"
    cp "$SRC"/in.generate "$SRC"/in.vibrate "$SRC"/make_trough_stl.py "$LG"/
    chmod u+w "$LG"/*
    (cd "$LG" && python3 make_trough_stl.py trough.stl >/dev/null)
    echo "== pass $pass: LIGGGHTS on core $lc, vibrotwin on core $vc"
    (
        cd "$LG"
        t0=$(now)
        taskset -c "$lc" "$LIGGGHTS" -in in.generate -log none -var gen_steps "$GEN_STEPS" \
            >generate.log 2>&1 || exit 1
        taskset -c "$lc" "$LIGGGHTS" -in in.vibrate -log none -var vib_steps "$VIB_STEPS" \
            >vibrate.log 2>&1 || exit 1
        secs "$t0" "$(now)" >wall_s
    ) &
    lpid=$!
    times=()
    k=0
    while kill -0 "$lpid" 2>/dev/null; do
        k=$((k + 1))
        out=$OUT_DIR/pass$pass/vt$k
        t0=$(now)
        taskset -c "$vc" "$VT" sim "$ROOT/configs/paper.toml" --vibration-s "$VT_VIBRATION_S" \
            --threads 1 --quiet --out "$out" >"$out.log" 2>&1 \
            || die "vibrotwin failed, see $out.log"
        times+=("$(secs "$t0" "$(now)")")
        echo "   vibrotwin run $k: ${times[-1]} s"
    done
    wait "$lpid" || die "LIGGGHTS failed, see $LG/*.log"
    lwall=$(cat "$LG/wall_s")
    echo "   LIGGGHTS: $lwall s"
    # every run of the same case must give the same series
    for ((j = 2; j <= k; j++)); do
        cmp -s "$OUT_DIR/pass$pass/vt1/timeseries.csv" "$OUT_DIR/pass$pass/vt$j/timeseries.csv" \
            || die "vibrotwin runs 1 and $j of pass $pass differ"
    done
    python3 - "$REPORT" "$pass" "$lc" "$lwall" "${times[@]}" <<'PY'
import sys
report, p, core, lwall, *runs = sys.argv[1:]
t = [float(x) for x in runs]
mean = sum(t) / len(t)
with open(report, "a") as f:
    f.write(f"| {p} | {core} | {float(lwall):.2f} | {', '.join(f'{x:.2f}' for x in t)} | "
            f"{mean:.2f} | **{float(lwall) / mean:.2f}x** |\n")
PY
done
echo >>"$REPORT"
echo "Date at the end: $(date -u '+%Y-%m-%d %H:%M:%S UTC'). Each pass's vibrotwin runs gave identical time series." >>"$REPORT"
echo "wrote $REPORT"
