#!/usr/bin/env bash
# Reproduce every study of the paper (Secs. 3.2-3.4 and 4.2-4.4) from configs/paper/, then the
# figures and one HTML report per study.
#   scripts/reproduce.sh [OUT_DIR]        (default results/paper; JOBS=2 workers)
# The ground-motion records are read from ../shared/ground-motions/ (see configs/paper/*.yaml).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-results/paper}
JOBS=${JOBS:-2}
start=$(date +%s)

rths identify configs/paper/identification.yaml --out "$OUT" --quiet       # Sec. 3.2, Table 4
for cfg in prescribed vrths kf_initial im_order error_model_size experiments; do
  echo "== configs/paper/$cfg.yaml"
  rths run "configs/paper/$cfg.yaml" --out "$OUT" --jobs "$JOBS" --quiet     # Secs. 3.3-3.4, 4.2-4.4
done

rths plot "$OUT"
for study in "$OUT"/*/; do
  rths report "$study"
done
echo "reproduced in $(( $(date +%s) - start )) s -> $OUT"
