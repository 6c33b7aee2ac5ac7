#!/usr/bin/env bash
# The asperity trends of the seed paper (§4.2-4.3) on the mini trough: the sweep of
# configs/studies/asperity_trends.toml (8 runs of 2 s of drive). Table: OUT/results.md.
# Usage: scripts/trends.sh OUT [VIBROTWIN] [more `vibrotwin sweep` args]
set -euo pipefail
out=${1:?usage: scripts/trends.sh OUT [VIBROTWIN] [sweep args]}; vt=${2:-target/release/vibrotwin}; shift $(($# >= 2 ? 2 : 1))
exec "$vt" sweep configs/studies/asperity_trends.toml --out "$out" "$@"
