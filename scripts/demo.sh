#!/usr/bin/env bash
# The demo, with no hardware: a simulated bench runs a short recipe on the mini trough
# (configs/recipes/demo.toml: 300 beads, 0.3 mm at 50 Hz, 3 s of hold) with a DEM run as
# its plant (the heap gauge reads the DEM's heap), writes the run record, then the twin
# replays the record (3 seeds of the paper's model) and compares predicted with measured
# heap height and R_c: the numbers printed, comparison.json and the PNG written.
#
#   scripts/demo.sh [OUT]            (default out/demo; a previous demo there is replaced)
#
# Extra physics in the plant that the twin's model lacks, e.g. cohesion:
#   PLANT_SET='contact.cohesion={ model = "sjkr", energy_density_j_per_m3 = 3e4 }' scripts/demo.sh
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/demo}
if [ -e "$out" ]; then
    if [ -e "$out/.vibrotwin-demo" ]; then
        rm -rf "$out"
    else
        echo "$out exists and is not a demo's folder: name another, scripts/demo.sh DIR" >&2
        exit 1
    fi
fi
mkdir -p "$out"
touch "$out/.vibrotwin-demo"
plant=()
if [ -n "${PLANT_SET:-}" ]; then
    plant=(--plant-set "$PLANT_SET")
fi
started=$(date +%s)
cargo build --release --quiet
bin=${CARGO_TARGET_DIR:-target}/release/vibrotwin

echo "== 1. simulated bench, DEM plant: configs/recipes/demo.toml -> $out/runs"
"$bin" bench run --simulate --plant dem "${plant[@]}" \
    --recipe configs/recipes/demo.toml --out "$out/runs"
"$bin" bench check "$out/runs"

echo "== 2. the twin of the record -> $out/twin"
"$bin" twin "$out/runs" --out "$out/twin"

echo "== 3. the comparison"
for c in "$out"/twin/*/comparison.json; do
    echo "$c"
done
for p in "$out"/twin/*/*.png; do
    echo "PNG: $p"
done
echo "demo done in $(( $(date +%s) - started )) s"
