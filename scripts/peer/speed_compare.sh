#!/usr/bin/env bash
# Side-by-side speed benchmark (issue "Speed"): the paper case, 1 s generation + 0.5 s
# vibration, timed as whole processes in one run on the same machine:
#   (a) LIGGGHTS in.generate, then in.vibrate -var vib_steps 331126   (one process each)
#   (b) vibrotwin sim configs/paper.toml --vibration-s 0.5 --threads 1 --quiet
#   (c) the same with --threads 2
# Writes OUT_DIR/speed.md. About 8 minutes of two cores; run it on a quiet machine.
#
#   scripts/peer/speed_compare.sh [--smoke] OUT_DIR
#
# Env: SHARED (default ../shared beside the repo root), GEN_STEPS (662252), VIB_STEPS
# (331126), VT_VIBRATION_S (0.5), VT_EXTRA (more vibrotwin args, word-split), LIGGGHTS.
# --smoke: a run of a few seconds that only checks the plumbing (GEN_STEPS=3000,
# VIB_STEPS=1000, vibrotwin 0.02 s generation of 20 beads + 0.01 s vibration); its
# numbers are not a benchmark.
set -euo pipefail

die() { echo "speed_compare.sh: error: $*" >&2; exit 1; }

SMOKE=0
if [[ ${1:-} == --smoke ]]; then SMOKE=1; shift; fi
[[ $# -eq 1 ]] || die "usage: $0 [--smoke] OUT_DIR"
if ((SMOKE)); then
    GEN_STEPS=${GEN_STEPS:-3000}
    VIB_STEPS=${VIB_STEPS:-1000}
    VT_VIBRATION_S=${VT_VIBRATION_S:-0.01}
    VT_EXTRA=${VT_EXTRA:---set time.generation_s=0.02 --set fill.count=20 --set fill.rate_per_s=1000}
fi
GEN_STEPS=${GEN_STEPS:-662252}
VIB_STEPS=${VIB_STEPS:-331126}
VT_VIBRATION_S=${VT_VIBRATION_S:-0.5}
VT_EXTRA=${VT_EXTRA:-}
LIGGGHTS=${LIGGGHTS:-liggghts}

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
SHARED=${SHARED:-$ROOT/../shared}
SRC=$SHARED/bench/liggghts
mkdir -p "$1"
OUT_DIR=$(cd "$1" && pwd)

command -v "$LIGGGHTS" >/dev/null || die "'$LIGGGHTS' not found (apt-get install -y liggghts)"
command -v cargo >/dev/null || die "cargo not found"
command -v python3 >/dev/null || die "python3 not found"
[[ -d $SRC ]] || die "no input folder $SRC (set SHARED=/path/to/shared)"
for f in in.generate in.vibrate make_trough_stl.py; do
    [[ -f $SRC/$f ]] || die "missing $SRC/$f"
done
[[ -f $ROOT/configs/paper.toml ]] || die "missing $ROOT/configs/paper.toml"

now() { date +%s.%N; }
secs() { python3 -c "print(f'{$2 - $1:.2f}')"; }

# --- build (not timed) -------------------------------------------------------------------
echo "== cargo build --release (not timed)"
(cd "$ROOT" && cargo build --release) || die "cargo build --release failed"
VT=$ROOT/target/release/vibrotwin
[[ -x $VT ]] || die "no $VT after the build"

# --- (a) LIGGGHTS -------------------------------------------------------------------------
LG=$OUT_DIR/liggghts
mkdir -p "$LG"
cp "$SRC"/in.generate "$SRC"/in.vibrate "$SRC"/make_trough_stl.py "$LG"/
chmod u+w "$LG"/*
(cd "$LG" && python3 make_trough_stl.py trough.stl)
echo "== (a) LIGGGHTS: in.generate ($GEN_STEPS steps), then in.vibrate ($VIB_STEPS steps)"
t0=$(now)
(cd "$LG" && "$LIGGGHTS" -in in.generate -log none -var gen_steps "$GEN_STEPS" \
    >generate.log 2>&1) || die "LIGGGHTS in.generate failed, see $LG/generate.log"
t1=$(now)
(cd "$LG" && "$LIGGGHTS" -in in.vibrate -log none -var vib_steps "$VIB_STEPS" \
    >vibrate.log 2>&1) || die "LIGGGHTS in.vibrate failed, see $LG/vibrate.log"
t2=$(now)
LG_GEN=$(secs "$t0" "$t1"); LG_VIB=$(secs "$t1" "$t2"); LG_WALL=$(secs "$t0" "$t2")
echo "   generate $LG_GEN s, vibrate $LG_VIB s, total $LG_WALL s"
grep -h '^Loop time' "$LG"/generate.log "$LG"/vibrate.log | sed 's/^/   /'

# --- (b), (c) vibrotwin -----------------------------------------------------------------
declare -A VT_WALL=()
for n in 1 2; do
    echo "== ($([[ $n == 1 ]] && echo b || echo c)) vibrotwin --threads $n"
    # shellcheck disable=SC2086  # VT_EXTRA is word-split on purpose
    cmd=("$VT" sim "$ROOT/configs/paper.toml" --vibration-s "$VT_VIBRATION_S" \
        --threads "$n" --quiet --out "$OUT_DIR/vt$n" $VT_EXTRA)
    echo "   ${cmd[*]}"
    t0=$(now)
    "${cmd[@]}" >"$OUT_DIR/vt$n.log" 2>&1 || die "vibrotwin --threads $n failed, see $OUT_DIR/vt$n.log"
    t1=$(now)
    VT_WALL[$n]=$(secs "$t0" "$t1")
    echo "   ${VT_WALL[$n]} s: $(grep -m1 '^discharged' "$OUT_DIR/vt$n.log" || true)"
    [[ -f $OUT_DIR/vt$n/summary.json ]] || die "no $OUT_DIR/vt$n/summary.json"
done

# --- table ------------------------------------------------------------------------------
MACHINE="- machine: $(nproc) cores, $(lscpu | grep 'Model name' | sed 's/Model name:\s*//')
- date: $(date -u '+%Y-%m-%d %H:%M:%S UTC'); load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)
- $("$LIGGGHTS" -log none -h 2>/dev/null | sed -n 1p || true); vibrotwin $(cd "$ROOT" && git rev-parse --short HEAD 2>/dev/null || echo '?')"
NOTES=(--note "LIGGGHTS: in.generate $LG_GEN s + in.vibrate $LG_VIB s (gen_steps $GEN_STEPS, vib_steps $VIB_STEPS). vibrotwin: --vibration-s $VT_VIBRATION_S $VT_EXTRA.")
((SMOKE)) && NOTES+=(--note "SMOKE RUN: plumbing check only, not a benchmark.")
python3 "$HERE/speed_table.py" "$OUT_DIR/speed.md" \
    --liggghts "$LG_WALL" "$LG/generate.log" "$LG/vibrate.log" \
    --vibrotwin "vibrotwin, 1 thread" "${VT_WALL[1]}" "$OUT_DIR/vt1/summary.json" \
    --vibrotwin "vibrotwin, 2 threads" "${VT_WALL[2]}" "$OUT_DIR/vt2/summary.json" \
    --machine "$MACHINE" "${NOTES[@]}"
echo "wrote $OUT_DIR/speed.md"
