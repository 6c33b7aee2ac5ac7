#!/usr/bin/env bash
# The diagnosis's peer-made micro campaign (configs/campaigns/hidden/liggghts_micro*.toml):
# the micro trough (80 beads, 12 mm x 3 mm, the paper's teeth and model) in LIGGGHTS at
# A/f = 0.30/50, 0.35/50, 0.35/60 mm/Hz, 1.3 s of drive, two at a time (about 2 minutes
# on two cores). Each run's discharge curve is thinned (scripts/peer/thin_discharge.py)
# into FIXTURE_DIR/<id>.csv, the files the campaigns' truth_discharge_csv name.
#
#   scripts/peer/liggghts_micro.sh WORK_DIR [FIXTURE_DIR]   (default tests/fixtures/liggghts_micro)
set -euo pipefail

die() { echo "liggghts_micro.sh: error: $*" >&2; exit 1; }
[[ $# -ge 1 ]] || die "usage: $0 WORK_DIR [FIXTURE_DIR]"
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
WORK=$1
FIX=${2:-$ROOT/tests/fixtures/liggghts_micro}
mkdir -p "$WORK" "$FIX"
printf '%s\n' "A0.30_f50 0.0003 50" "A0.35_f50 0.00035 50" "A0.35_f60 0.00035 60" |
    xargs -P 2 -L 1 bash -c '
        "$0/liggghts_mini.sh" "$1/$2" -var L 0.012 -var W 0.003 -var N 80 -var tvib 1.3 \
            -var amp "$3" -var freq "$4" >"$1/$2.log" 2>&1 \
            || { echo "LIGGGHTS $2 failed, see $1/$2.log" >&2; exit 255; }' "$HERE" "$WORK"
for id in A0.30_f50 A0.35_f50 A0.35_f60; do
    python3 "$HERE/thin_discharge.py" "$WORK/$id/discharge.csv" "$FIX/$id.csv"
    echo "$id: $(tail -1 "$FIX/$id.csv")"
done
