#!/usr/bin/env bash
# The seed paper's L16 orthogonal test (Tables 2 and 3; level numbers decoded as in
# shared/reference/NOTES.md): 16 runs of the paper case with e_pt, mu_s and mu_r set per
# row of configs/studies/orthogonal_L16.csv (e_pp 0.9; mu_s and mu_r shared by both
# pairs), JOBS at a time (default 2), then a table of R_c,s beside the paper's.
# Usage: scripts/orthogonal.sh OUT [JOBS] [extra vibrotwin sim args, e.g. --vibration-s 2]
# With ORDER_FROM=DIR (an earlier OUT of this script) the runs start longest first by
# their wall times there (summary.json), so that no long run is left alone at the end;
# runs without a time there start first. The order changes no result.
set -euo pipefail
out=${1:?usage: scripts/orthogonal.sh OUT [JOBS] [extra sim args]}
jobs=${2:-2}
shift $(( $# >= 2 ? 2 : 1 ))
export VT=${VIBROTWIN:-target/release/vibrotwin} OUT=$out EXTRA="$*"
[ -x "$VT" ] || { echo "no vibrotwin binary at $VT (cargo build --release)" >&2; exit 1; }
mkdir -p "$out"
one() { # run e_pt mu_s mu_r; extra sim args in $EXTRA (split on spaces)
  local run=$1 e=$2 mu=$3 mr=$4
  # shellcheck disable=SC2086
  "$VT" sim configs/paper.toml --quiet --threads 1 --out "$OUT/run$run" \
    --set contact.restitution_pw="$e" --set contact.friction_pp="$mu" \
    --set contact.friction_pw="$mu" --set contact.rolling_friction_pp="$mr" \
    --set contact.rolling_friction_pw="$mr" $EXTRA > "$OUT/run$run.log" 2>&1 \
    || echo "run $run failed (see $OUT/run$run.log)" >&2
}
export -f one
rows=$(tail -n +2 configs/studies/orthogonal_L16.csv | cut -d, -f1-4)
if [ -n "${ORDER_FROM:-}" ]; then
  rows=$(printf '%s\n' "$rows" | python3 -c '
import json, os, sys
prev = sys.argv[1]
def took(row):
    p = os.path.join(prev, "run" + row.split(",")[0], "summary.json")
    try:
        return json.load(open(p))["wall_s"]
    except (OSError, ValueError, KeyError):
        return float("inf")
rows = [r for r in sys.stdin.read().splitlines() if r]
print("\n".join(sorted(rows, key=took, reverse=True)))
' "$ORDER_FROM")
fi
printf '%s\n' "$rows" | tr , ' ' | xargs -P "$jobs" -L 1 bash -c 'one "$@"' _
python3 - "$out" <<'PY'
import csv, json, os, sys
out = sys.argv[1]
print("| run | e_pt | mu_s | mu_r | R_c,s vibrotwin (1/s) | R_c,s paper (1/s) |")
print("|---:|---:|---:|---:|---:|---:|")
for r in csv.DictReader(open("configs/studies/orthogonal_L16.csv")):
    p = os.path.join(out, f"run{r['run']}", "summary.json")
    rc = json.load(open(p))["rc_per_s"] if os.path.exists(p) else None
    v = "n/a" if rc is None else f"{rc:.3f}"
    print(f"| {r['run']} | {r['e_pt']} | {r['mu_s']} | {r['mu_r']} | {v} | {r['paper_rc_per_s']} |")
PY
