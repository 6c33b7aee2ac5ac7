#!/usr/bin/env bash
# The mini case in LIGGGHTS (300 beads, 30 mm x 5 mm finned trough, A = 0.3 mm, f = 50 Hz,
# 5 s of vibration): about 2.5 minutes on one core.
#
#   scripts/peer/liggghts_mini.sh OUT_DIR [-var NAME VALUE ...]
#
# Copies the inputs from $SHARED/bench/liggghts (SHARED defaults to ../shared beside the
# repo root), writes mini.stl, runs
#   liggghts -in in.mini -log none -var tvib 5 -var amp 0.0003 -var freq 50 [extra args]
# in OUT_DIR with stdout in OUT_DIR/liggghts.log, then converts the second run's thermo
# table (the vibration stage) into OUT_DIR/discharge.csv (t_s,discharged).
# Extra -var args override the defaults (LIGGGHTS keeps the FIRST -var of a name, so a
# default is only passed when the caller does not set it). -var N / L / W are also used
# for the discharged count and the STL.
set -euo pipefail

die() { echo "liggghts_mini.sh: error: $*" >&2; exit 1; }

[[ $# -ge 1 ]] || die "usage: $0 OUT_DIR [-var NAME VALUE ...]"
OUT_DIR=$1; shift
EXTRA=("$@")

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
SHARED=${SHARED:-$ROOT/../shared}
SRC=$SHARED/bench/liggghts
LIGGGHTS=${LIGGGHTS:-liggghts}

command -v "$LIGGGHTS" >/dev/null || die "'$LIGGGHTS' not found (apt-get install -y liggghts)"
command -v python3 >/dev/null || die "python3 not found"
[[ -d $SRC ]] || die "no input folder $SRC (set SHARED=/path/to/shared)"
for f in in.mini make_trough_stl.py; do
    [[ -f $SRC/$f ]] || die "missing $SRC/$f"
done

# Defaults, and the values of N, L, W the caller may override.
declare -A VAL=([tvib]=5 [amp]=0.0003 [freq]=50 [N]=300 [L]=0.03 [W]=0.005)
declare -A GIVEN=()
for ((i = 0; i < ${#EXTRA[@]}; i++)); do
    if [[ ${EXTRA[i]} == -var || ${EXTRA[i]} == -v ]]; then
        ((i + 2 < ${#EXTRA[@]})) || die "'${EXTRA[i]}' needs NAME VALUE"
        GIVEN[${EXTRA[i + 1]}]=1
        VAL[${EXTRA[i + 1]}]=${EXTRA[i + 2]}
        i=$((i + 2))
    fi
done
ARGS=()
for v in tvib amp freq; do
    [[ -n ${GIVEN[$v]:-} ]] || ARGS+=(-var "$v" "${VAL[$v]}")
done
ARGS+=("${EXTRA[@]}")

mkdir -p "$OUT_DIR"
cp "$SRC"/in.* "$SRC"/make_trough_stl.py "$OUT_DIR"/
cd "$OUT_DIR"
chmod u+w in.* make_trough_stl.py
python3 make_trough_stl.py mini.stl 0.3e-3 0.35294117647 2.0 "${VAL[L]}" "${VAL[W]}" 6e-3

echo "$("$LIGGGHTS" -log none -h 2>/dev/null | sed -n 1p || true)"
echo "running in $(pwd): $LIGGGHTS -in in.mini -log none ${ARGS[*]}"
TIMER=()
[[ -x /usr/bin/time ]] && TIMER=(/usr/bin/time -v -o time.txt)
t0=$(date +%s.%N)
status=0
"${TIMER[@]}" "$LIGGGHTS" -in in.mini -log none "${ARGS[@]}" >liggghts.log 2>&1 || status=$?
t1=$(date +%s.%N)
wall=$(python3 -c "print(f'{$t1 - $t0:.1f}')")
echo "LIGGGHTS wall time: $wall s (exit status $status)"
grep '^Loop time' liggghts.log || echo "(no Loop time lines in liggghts.log)"
if [[ -f time.txt ]]; then
    grep -E 'User time|System time|Elapsed|Maximum resident' time.txt | sed 's/^\s*/  /'
fi
if ((status != 0)); then
    echo "--- last lines of $(pwd)/liggghts.log:" >&2
    tail -20 liggghts.log >&2
    die "liggghts failed with exit status $status"
fi
grep -q '^ERROR' liggghts.log && die "liggghts reported an ERROR, see $(pwd)/liggghts.log"
echo "$wall" >wall_s.txt
python3 "$HERE/thermo_to_csv.py" liggghts.log discharge.csv --n "${VAL[N]}" --run 2
