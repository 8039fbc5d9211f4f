#!/usr/bin/env bash
# Reproduce every study of the paper (Secs. 3.2-3.4 and 4.2-4.4) from the bundled examples
# (rths/examples/paper/, `rths examples`), then the figures and one HTML report per study.
#   scripts/reproduce.sh [OUT_DIR]        (default results/paper; JOBS=2 workers)
# The ground-motion records are rths's built-in ones ({builtin: NAME}, `rths records`).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-results/paper}
JOBS=${JOBS:-2}
start=$(date +%s)

rths identify example:paper/identification --out "$OUT" --quiet          # Sec. 3.2, Table 4
for cfg in prescribed vrths kf_initial im_order error_model_size experiments; do
  echo "== example:paper/$cfg"
  # exit 1: some runs did not end ok (rows of the tables and figures all the same); 2: bad input
  rths run "example:paper/$cfg" --out "$OUT" --jobs "$JOBS" --quiet || [ $? -eq 1 ]   # Secs. 3.3-3.4, 4.2-4.4
done

rths plot "$OUT"
for study in "$OUT"/*/; do
  rths report "$study"
done
echo "reproduced in $(( $(date +%s) - start )) s -> $OUT"
