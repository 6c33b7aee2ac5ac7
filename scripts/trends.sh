#!/usr/bin/env bash
# The asperity trends of the seed paper (§4.2-4.3) on the mini trough: v_cs against Y_h
# (Y_a 0.2, Y_b 4) and against Y_a (Y_h 0.4, Y_b 4). Usage: scripts/trends.sh OUT [VT]
# VT is the vibrotwin binary (default target/release/vibrotwin). About 8 x 1 min.
set -euo pipefail
out=${1:?usage: scripts/trends.sh OUT [VIBROTWIN]}
vt=${2:-target/release/vibrotwin}
[ -x "$vt" ] || { echo "no vibrotwin binary at $vt (cargo build --release)" >&2; exit 1; }
mkdir -p "$out"
run() { # name y_h y_a y_b
  "$vt" sim configs/mini.toml --quiet --threads 1 --vibration-s 2 --out "$out/$1" \
    --set trough.asperity_height_mm="$(python3 -c "print($2*0.5)")" \
    --set trough.tan_alpha="$3" --set trough.tan_beta="$4" >/dev/null
  python3 - "$out/$1/summary.json" "$1" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"| {sys.argv[2]} | {s['y_h']:.2f} | {s['y_a']:.2f} | {s['y_b']:.1f} | {s['phi_a']:.2f} | "
      f"{s['vcs_mm_per_s'] if s['vcs_mm_per_s'] is not None else float('nan'):.2f} | {s['discharged_final']} |")
PY
}
echo "| case | Y_h | Y_a | Y_b | phi_a | v_cs (mm/s) | out after 2 s |"
echo "|---|---:|---:|---:|---:|---:|---:|"
for yh in 0.2 0.4 0.6 0.8; do run "yh$yh" "$yh" 0.2 4; done
for ya in 0.1 0.3 0.4 0.5; do run "ya$ya" 0.4 "$ya" 4; done
