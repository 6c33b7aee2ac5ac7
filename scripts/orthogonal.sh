#!/usr/bin/env bash
# The seed paper's L16 orthogonal test: the sweep of configs/studies/orthogonal_L16.toml
# (16 paper runs, JOBS at a time, default 2; cached and resumable; longest first by the
# cache's kept wall times). The table of R_c,s beside the paper's is OUT/results.md.
# Usage: scripts/orthogonal.sh OUT [JOBS] [more `vibrotwin sweep` args, e.g. --set time.vibration_s=2]
set -euo pipefail
[ -z "${ORDER_FROM:-}" ] || echo "orthogonal.sh: ORDER_FROM is not needed any more: the sweep's cache keeps each run's wall time and starts the longest first" >&2
out=${1:?usage: scripts/orthogonal.sh OUT [JOBS] [sweep args]}; jobs=${2:-2}; shift $(($# >= 2 ? 2 : 1))
exec "${VIBROTWIN:-target/release/vibrotwin}" sweep configs/studies/orthogonal_L16.toml --out "$out" --jobs "$jobs" "$@"
