#!/usr/bin/env bash
# The diagnosis on the campaigns with a known truth (configs/campaigns/hidden/*.toml): each
# is synthesised, diagnosed with the whole library (and, where a library effect is hidden,
# with --apply of it), one after the other on one cache, so the first campaign's
# signatures serve the rest. Writes OUT_DIR/hidden.md: per campaign the truth, the
# verdict, the first-ranked effect (share, strength, interval, confusable set), the
# held-out error before and after applying, and each diagnosis's wall time.
#
#   scripts/bench/diagnose_hidden.sh OUT_DIR [CAMPAIGN ...]   (default: all of them)
set -euo pipefail
die() { echo "diagnose_hidden.sh: error: $*" >&2; exit 1; }
[[ $# -ge 1 ]] || die "usage: $0 OUT_DIR [CAMPAIGN ...]"
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
mkdir -p "$1"
OUT=$(cd "$1" && pwd)
shift
NAMES=("$@")
if [[ ${#NAMES[@]} -eq 0 ]]; then
    for f in "$ROOT"/configs/campaigns/hidden/*.toml; do NAMES+=("$(basename "$f" .toml)"); done
fi
(cd "$ROOT" && cargo build --release --quiet) || die "cargo build --release failed"
VT=$ROOT/target/release/vibrotwin
export VIBROTWIN_SWEEP_CACHE=$OUT/cache
# the library effect each campaign hides (none: nothing to apply)
declare -A HIDDEN=([micro_gauge_gain]=gauge_gain [micro_gauge_lag]=gauge_lag
    [micro_cohesion]=cohesion
    [micro_cross_axis]=cross_axis_motion [micro_gauge_offset]=gauge_offset [micro_silo_packing]=silo_packing [micro_tooth_height]=tooth_height [liggghts_micro_gauge_gain]=gauge_gain
    [liggghts_micro_gauge_lag]=gauge_lag)
now() { date +%s.%N; }
for n in "${NAMES[@]}"; do
    spec=$ROOT/configs/campaigns/hidden/$n.toml
    [[ -f $spec ]] || die "no campaign $spec"
    rm -rf "$OUT/$n" "$OUT/${n}_diag"
    "$VT" synth "$spec" --out "$OUT/$n" --quiet >"$OUT/$n.synth.log" 2>&1 || die "synth $n, see $OUT/$n.synth.log"
    args=(diagnose "$OUT/$n" --out "$OUT/${n}_diag" --quiet)
    [[ -n ${HIDDEN[$n]:-} ]] && args+=(--apply "${HIDDEN[$n]}")
    t0=$(now)
    "$VT" "${args[@]}" >"$OUT/$n.log" 2>&1 || die "diagnose $n, see $OUT/$n.log"
    python3 -c "print(f'{$(now) - $t0:.1f}')" >"$OUT/$n.wall"
    echo "$n: $(grep '^verdict' "$OUT/$n.log") ($(cat "$OUT/$n.wall") s)"
done
python3 - "$OUT" "${NAMES[@]}" <<'PY'
import json, sys, tomllib
out, names = sys.argv[1], sys.argv[2:]
rows = ["| campaign | truth | verdict | first (share, strength [95 %]) | confusable with | held out before -> after | wall s |",
        "|---|---|---|---|---|---|---:|"]
for n in names:
    d = json.load(open(f"{out}/{n}_diag/diagnosis.json"))
    notes = tomllib.load(open(f"configs/campaigns/hidden/{n}.toml", "rb"))["campaign"]["notes"]
    r = d["ranking"][0] if d["ranking"] else None
    first = "-" if r is None else f"{r['effect']} ({100*r['share_explained']:.0f} %, {r['strength']:.4g} [{r['interval'][0]:.4g}, {r['interval'][1]:.4g}])"
    conf = "-" if r is None or not r["confusable_with"] else ", ".join(r["confusable_with"])
    ho = "-" if "held_out_before" not in d else f"{d['held_out_before']:.2f} -> {d['held_out_after']:.2f}"
    wall = open(f"{out}/{n}.wall").read().strip()
    rows.append(f"| {n} | {notes} | {d['verdict']} | {first} | {conf} | {ho} | {wall} |")
open(f"{out}/hidden.md", "w").write("\n".join(rows) + "\n")
print("\n".join(rows))
PY
