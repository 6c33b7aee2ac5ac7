#!/usr/bin/env bash
# The sweep's throughput benchmark (issue "Many runs at once"): 8 mini runs (300 beads,
# 0.5 s fill, 5 s of drive; A / f = 0.30/50, 0.25/50, 0.35/50, 0.30/40 mm/Hz, seeds
# 32452843 and 15485867: configs/studies/throughput_mini.toml), timed as whole
# processes one after the other in one run of this script:
#   (a) vibrotwin sweep --jobs 2            (two single-threaded runs at a time)
#   (b) vibrotwin sweep --jobs 1            (one single-threaded run at a time)
#   (c) vibrotwin sim --threads 2, the 8 runs one after the other
#   (d) LIGGGHTS in.mini (scripts/peer/liggghts_mini.sh), the 8 runs two at a time
# Each sweep starts from an empty cache. Points per hour = 8 / wall hours; the target is
# (a) >= 9x (d). (c)'s runs must give the same time series as (a)'s (thread counts change
# no bit; checked). Writes OUT_DIR/throughput.md. About 20-25 minutes of both cores:
# run it on a quiet machine (uptime's load < 0.5 before it starts).
#
#   scripts/bench/sweep_throughput.sh [--smoke] OUT_DIR
#
# --smoke: the same plumbing at a size of seconds (20 beads, 0.05 s of drive; LIGGGHTS
# -var N 20 -var tvib 0.05); its numbers are not a benchmark.
# Env: SHARED (default ../shared beside the repo root), LIGGGHTS.
set -euo pipefail

die() { echo "sweep_throughput.sh: error: $*" >&2; exit 1; }

SMOKE=0
if [[ ${1:-} == --smoke ]]; then SMOKE=1; shift; fi
[[ $# -eq 1 ]] || die "usage: $0 [--smoke] OUT_DIR"
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
mkdir -p "$1"
OUT=$(cd "$1" && pwd)
SPEC=$ROOT/configs/studies/throughput_mini.toml
# the spec's points, for (c) and (d): amplitude (mm), frequency (Hz); seeds
OPS=("0.30 50" "0.25 50" "0.35 50" "0.30 40")
SEEDS=(32452843 15485867)
if ((SMOKE)); then
    VT_SET=(--set fill.count=20 --set fill.rate_per_s=2000 --set fill.batch_interval_s=0.002
        --set time.generation_s=0.05 --set time.vibration_s=0.05)
    LG_VARS=(-var N 20 -var tvib 0.05)
else
    VT_SET=()
    LG_VARS=()
fi
for c in cargo python3; do command -v "$c" >/dev/null || die "'$c' not found"; done
LIGGGHTS=${LIGGGHTS:-liggghts}
command -v "$LIGGGHTS" >/dev/null || die "'$LIGGGHTS' not found (apt-get install -y liggghts)"

now() { date +%s.%N; }
secs() { python3 -c "print(f'{$2 - $1:.2f}')"; }
LOAD_BEFORE=$(cut -d' ' -f1-3 /proc/loadavg)

echo "== cargo build --release (not timed)"
(cd "$ROOT" && cargo build --release --quiet) || die "cargo build --release failed"
VT=$ROOT/target/release/vibrotwin

declare -A WALL=()
for j in 2 1; do
    echo "== ($([[ $j == 2 ]] && echo a || echo b)) vibrotwin sweep --jobs $j"
    rm -rf "$OUT/cache_j$j" "$OUT/sweep_j$j"
    t0=$(now)
    "$VT" sweep "$SPEC" --out "$OUT/sweep_j$j" --cache "$OUT/cache_j$j" --jobs "$j" --quiet \
        "${VT_SET[@]}" >"$OUT/sweep_j$j.log" 2>&1 || die "sweep --jobs $j failed, see $OUT/sweep_j$j.log"
    WALL[j$j]=$(secs "$t0" "$(now)")
    echo "   ${WALL[j$j]} s: $(tail -1 "$OUT/sweep_j$j.log")"
done

echo "== (c) vibrotwin sim --threads 2, one run at a time"
rm -rf "$OUT/t2"
mkdir -p "$OUT/t2"
t0=$(now)
for op in "${OPS[@]}"; do
    read -r a f <<<"$op"
    for s in "${SEEDS[@]}"; do
        id=A${a}_f${f}_seed$s
        "$VT" sim "$ROOT/configs/mini.toml" --threads 2 --quiet --out "$OUT/t2/$id" \
            --set time.vibration_s=5 --set drive.amplitude_mm="$a" --set drive.frequency_hz="$f" \
            --set run.seed="$s" "${VT_SET[@]}" >"$OUT/t2/$id.log" 2>&1 \
            || die "sim $id failed, see $OUT/t2/$id.log"
    done
done
WALL[t2]=$(secs "$t0" "$(now)")
echo "   ${WALL[t2]} s"
for d in "$OUT"/t2/*/; do
    id=$(basename "$d")
    cmp -s "$d/timeseries.csv" "$OUT/sweep_j2/points/$id/timeseries.csv" \
        || die "(c) $id differs from the sweep's run of the same point"
    cmp -s "$d/timeseries.csv" "$OUT/sweep_j1/points/$id/timeseries.csv" \
        || die "(b) $id differs from (a)'s"
done
echo "   the 8 time series equal the sweeps' (a) and (b), bit for bit"

echo "== (d) LIGGGHTS in.mini, two at a time"
rm -rf "$OUT/lg"
mkdir -p "$OUT/lg"
jobs_file=$OUT/lg/jobs.txt
: >"$jobs_file"
for op in "${OPS[@]}"; do
    read -r a f <<<"$op"
    amp=$(python3 -c "print($a * 1e-3)")
    for s in "${SEEDS[@]}"; do
        echo "A${a}_f${f}_seed$s $amp $f $s" >>"$jobs_file"
    done
done
export HERE OUT LG_VARS_STR="${LG_VARS[*]}"
t0=$(now)
# shellcheck disable=SC2016
xargs -P 2 -L 1 bash -c '
    id=$0 amp=$1 freq=$2 seed=$3
    # shellcheck disable=SC2086
    "$HERE/../peer/liggghts_mini.sh" "$OUT/lg/$id" -var amp "$amp" -var freq "$freq" \
        -var seed "$seed" $LG_VARS_STR >"$OUT/lg/$id.log" 2>&1 \
        || { echo "LIGGGHTS $id failed, see $OUT/lg/$id.log" >&2; exit 255; }
' <"$jobs_file" || die "a LIGGGHTS run failed"
WALL[lg]=$(secs "$t0" "$(now)")
echo "   ${WALL[lg]} s"

LOAD_AFTER=$(cut -d' ' -f1-3 /proc/loadavg)
python3 - "$OUT/throughput.md" "$SMOKE" "${WALL[j2]}" "${WALL[j1]}" "${WALL[t2]}" "${WALL[lg]}" \
    "$LOAD_BEFORE" "$LOAD_AFTER" "$(cd "$ROOT" && git rev-parse --short HEAD 2>/dev/null || echo '?')" \
    "$(nproc)" "$(lscpu | sed -n 's/^Model name:\s*//p')" \
    "$("$LIGGGHTS" -log none -h 2>/dev/null | sed -n 1p || true)" <<'PY'
import sys, datetime
out, smoke, j2, j1, t2, lg, lb, la, commit, ncpu, model, lgv = sys.argv[1:]
rows = [("(a) vibrotwin sweep --jobs 2", float(j2)), ("(b) vibrotwin sweep --jobs 1", float(j1)),
        ("(c) vibrotwin sim --threads 2, one at a time", float(t2)),
        ("(d) LIGGGHTS, two at a time", float(lg))]
lgph = 8 * 3600 / float(lg)
with open(out, "w") as f:
    f.write("# Sweep throughput: 8 mini runs (4 operating points x 2 seeds)\n\n")
    if smoke == "1":
        f.write("**SMOKE RUN (20 beads, 0.05 s of drive): plumbing only, not a benchmark.**\n\n")
    f.write(f"- {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}; vibrotwin {commit}; {lgv}\n")
    f.write(f"- machine: {ncpu} cores, {model}; load average before {lb}, after {la}\n\n")
    f.write("| how | wall s (8 runs) | points per hour | / LIGGGHTS |\n|---|---:|---:|---:|\n")
    for name, w in rows:
        ph = 8 * 3600 / w
        f.write(f"| {name} | {w:.1f} | {ph:.1f} | {ph / lgph:.2f}x |\n")
    j2ph = 8 * 3600 / float(j2)
    ok = "met" if j2ph >= 9 * lgph else "NOT met"
    f.write(f"\n--jobs 2 against --jobs 1: {float(j1) / float(j2):.2f}x; against one run at a time "
            f"on two threads: {float(t2) / float(j2):.2f}x. Target (a) >= 9x LIGGGHTS: {ok} "
            f"({j2ph / lgph:.2f}x).\n")
print(open(out).read())
PY
echo "wrote $OUT/throughput.md"
