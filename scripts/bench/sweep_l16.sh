#!/usr/bin/env bash
# The L16 orthogonal test through the sweep (issue "Many runs at once": at most 30 minutes
# from a cold cache, seconds from a warm one): configs/studies/orthogonal_L16.toml, 16
# paper runs (1 s fill, 10 s drive), --jobs 2,
#   cold: an empty cache (with TIMINGS_FROM=CACHE_DIR, that cache's kept wall times are
#         copied in first, results not: the runs then start longest first, as
#         ORDER_FROM did for scripts/orthogonal.sh);
#   warm: the same command again, every point from the cache.
# Checks that the warm table gives the cold one's numbers. Writes OUT_DIR/l16.md (both wall
# times, the load) and keeps OUT_DIR/cold/results.md (R_c,s beside the paper's). About
# 27-30 minutes of both cores: run it on a quiet machine (uptime's load < 0.5).
#
#   scripts/bench/sweep_l16.sh [--smoke] OUT_DIR
#
# --smoke: the plumbing at a size of seconds (30 beads, 0.05 s fill, 0.05 s drive); its
# numbers are not a benchmark.
set -euo pipefail

die() { echo "sweep_l16.sh: error: $*" >&2; exit 1; }
SMOKE=0
if [[ ${1:-} == --smoke ]]; then SMOKE=1; shift; fi
[[ $# -eq 1 ]] || die "usage: $0 [--smoke] OUT_DIR"
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
mkdir -p "$1"
OUT=$(cd "$1" && pwd)
SET=()
((SMOKE)) && SET=(--set fill.count=30 --set fill.rate_per_s=3000 --set time.generation_s=0.05
    --set time.vibration_s=0.05)
now() { date +%s.%N; }
secs() { python3 -c "print(f'{$2 - $1:.2f}')"; }
LOAD_BEFORE=$(cut -d' ' -f1-3 /proc/loadavg)

echo "== cargo build --release (not timed)"
(cd "$ROOT" && cargo build --release --quiet) || die "cargo build --release failed"
VT=$ROOT/target/release/vibrotwin

rm -rf "$OUT/cache" "$OUT/cold" "$OUT/warm"
if [[ -n ${TIMINGS_FROM:-} ]]; then
    [[ -d $TIMINGS_FROM/timings ]] || die "no $TIMINGS_FROM/timings"
    mkdir -p "$OUT/cache"
    printf 'layout = 1\n' >"$OUT/cache/CACHE.toml"
    cp -r "$TIMINGS_FROM/timings" "$OUT/cache/"
fi
cd "$ROOT"
echo "== cold: vibrotwin sweep configs/studies/orthogonal_L16.toml --jobs 2 (empty cache)"
t0=$(now)
"$VT" sweep configs/studies/orthogonal_L16.toml --out "$OUT/cold" --cache "$OUT/cache" \
    --jobs 2 --quiet "${SET[@]}" >"$OUT/cold.log" 2>&1 || die "the cold sweep failed, see $OUT/cold.log"
COLD=$(secs "$t0" "$(now)")
echo "   $COLD s: $(tail -1 "$OUT/cold.log")"
echo "== warm: the same again"
t0=$(now)
"$VT" sweep configs/studies/orthogonal_L16.toml --out "$OUT/warm" --cache "$OUT/cache" \
    --jobs 2 --quiet "${SET[@]}" >"$OUT/warm.log" 2>&1 || die "the warm sweep failed, see $OUT/warm.log"
WARM=$(secs "$t0" "$(now)")
echo "   $WARM s: $(tail -1 "$OUT/warm.log")"
grep -q "16 points: 0 ran, 16 cached" "$OUT/warm.log" || die "the warm sweep ran points"
python3 - "$OUT" "$COLD" "$WARM" "$SMOKE" "$LOAD_BEFORE" "$(cut -d' ' -f1-3 /proc/loadavg)" \
    "$(git rev-parse --short HEAD 2>/dev/null || echo '?')" <<'PY'
import csv, sys, datetime
out, cold, warm, smoke, lb, la, commit = sys.argv[1:]
def table(d):
    return {r["id"]: r for r in csv.DictReader(open(f"{out}/{d}/results.csv"))}
c, w = table("cold"), table("warm")
for k in c:
    for col in ("rc_per_s", "discharged_final", "key"):
        if c[k][col] != w[k][col]:
            sys.exit(f"warm {k} {col} {w[k][col]} != cold {c[k][col]}")
runs = [float(r["wall_s"]) for r in c.values()]
with open(f"{out}/l16.md", "w") as f:
    f.write("# The L16 orthogonal test through the sweep (--jobs 2)\n\n")
    if smoke == "1":
        f.write("**SMOKE RUN (30 beads, 0.05 s): plumbing only, not a benchmark.**\n\n")
    f.write(f"- {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}; vibrotwin {commit}; load before {lb}, after {la}\n")
    f.write(f"- cold (empty cache): **{float(cold) / 60:.1f} min** ({cold} s; runs {min(runs):.0f}-{max(runs):.0f} s, "
            f"{sum(runs):.0f} s summed, so {sum(runs) / 2 / 60:.1f} min is the best two cores can do)\n")
    f.write(f"- warm (every point cached): **{float(warm):.2f} s**; the same R_c,s and keys as cold\n\n")
    f.write(open(f"{out}/cold/results.md").read().split("\n", 2)[2])
print(open(f"{out}/l16.md").read())
PY
echo "wrote $OUT/l16.md"
