#!/usr/bin/env bash
# The diagnosis's speed on the mini bench (issue "Diagnose what the twin is missing": a
# whole diagnosis of a four-run mini campaign in at most 20 minutes from a cold cache, at
# most 5 minutes for a second campaign on the same bench, its signatures cached):
#   1. synthesise configs/campaigns/mini.toml and mini_cross_axis.toml (not timed);
#   2. cold: `vibrotwin diagnose` of the first on an empty cache;
#   3. warm: `vibrotwin diagnose` of the second on that cache (its own twin runs are new:
#      they replay its own records; the signatures on the commanded drive are cached);
# both with the whole library and the arguments in DIAG_ARGS (default: none, the
# command's defaults). Writes OUT_DIR/diagnose_mini.md: both wall times, the DEM runs each
# made (runs the cache did not hold), the cost line each printed, the verdicts, the load.
# About 20-40 minutes of both cores: run it on a quiet machine (uptime's load < 0.5).
#
#   [DIAG_ARGS="--seeds 2 --signature-seeds 1"] scripts/bench/diagnose_mini.sh OUT_DIR
set -euo pipefail
die() { echo "diagnose_mini.sh: error: $*" >&2; exit 1; }
[[ $# -eq 1 ]] || die "usage: $0 OUT_DIR"
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
mkdir -p "$1"
OUT=$(cd "$1" && pwd)
read -r -a EXTRA <<<"${DIAG_ARGS:-}"
(cd "$ROOT" && cargo build --release --quiet) || die "cargo build --release failed"
VT=$ROOT/target/release/vibrotwin
now() { date +%s.%N; }
LOAD_BEFORE=$(cut -d' ' -f1-3 /proc/loadavg)
for n in mini mini_cross_axis; do
    if [[ ! -f $OUT/$n/.synth-done ]]; then
        rm -rf "$OUT/$n"
        echo "== synth $n (not timed)"
        VIBROTWIN_SWEEP_CACHE=$OUT/synth-cache "$VT" synth "$ROOT/configs/campaigns/$n.toml" \
            --out "$OUT/$n" --quiet >"$OUT/$n.synth.log" 2>&1 || die "synth $n, see $OUT/$n.synth.log"
        touch "$OUT/$n/.synth-done"
    fi
done
rm -rf "$OUT/cache" "$OUT/mini_diag" "$OUT/mini_cross_axis_diag"
mkdir -p "$OUT/cache"
runs_in_cache() { { find "$OUT/cache" -name summary.json || true; } | wc -l; }
declare -A WALL RUNS
for n in mini mini_cross_axis; do
    label=$([[ $n == mini ]] && echo cold || echo warm)
    echo "== $label: vibrotwin diagnose $n ${EXTRA[*]}"
    before=$(runs_in_cache)
    t0=$(now)
    "$VT" diagnose "$OUT/$n" --out "$OUT/${n}_diag" --cache "$OUT/cache" --quiet "${EXTRA[@]}" \
        >"$OUT/$n.log" 2>"$OUT/$n.err" || die "diagnose $n, see $OUT/$n.err"
    WALL[$n]=$(python3 -c "print(f'{$(now) - $t0:.1f}')")
    RUNS[$n]=$(($(runs_in_cache) - before))
    echo "   ${WALL[$n]} s, ${RUNS[$n]} DEM runs made: $(grep '^verdict' "$OUT/$n.log" || true)"
done
python3 - "$OUT" "${WALL[mini]}" "${WALL[mini_cross_axis]}" "${RUNS[mini]}" \
    "${RUNS[mini_cross_axis]}" "${DIAG_ARGS:-}" "$LOAD_BEFORE" "$(cut -d' ' -f1-3 /proc/loadavg)" \
    "$(cd "$ROOT" && git rev-parse --short HEAD 2>/dev/null || echo '?')" <<'PY'
import datetime, json, sys
out, wc, ww, rc, rw, args, lb, la, rev = sys.argv[1:]
def cost(n):
    for line in open(f"{out}/{n}.err"):
        if line.startswith("diagnose:"):
            return line.strip()
    return "?"
def verdict(n):
    d = json.load(open(f"{out}/{n}_diag/diagnosis.json"))
    r = d["ranking"][0] if d["ranking"] else None
    first = "" if r is None else f"; first {r['effect']} ({100*r['share_explained']:.0f} %, {r['strength']:.4g})"
    return d["verdict"] + first
now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
lines = [
    "# The diagnosis's speed on the mini bench",
    "",
    f"- {now}; vibrotwin {rev}; `vibrotwin diagnose CAMPAIGN {args}`; load before {lb}, after {la}",
    f"- cold (empty cache), configs/campaigns/mini.toml: **{float(wc)/60:.1f} min** ({wc} s, {rc} DEM runs made); {verdict('mini')}",
    f"  - cost line: `{cost('mini')}`",
    f"- warm (second campaign, same bench), configs/campaigns/mini_cross_axis.toml: **{float(ww)/60:.1f} min** ({ww} s, {rw} DEM runs made); {verdict('mini_cross_axis')}",
    f"  - cost line: `{cost('mini_cross_axis')}`",
    "- targets: cold <= 20 min, warm <= 5 min",
]
open(f"{out}/diagnose_mini.md", "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
