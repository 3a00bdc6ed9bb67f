#!/usr/bin/env bash
# Issue 17's validation report on the GPU (under $OUT, its section last):
#   validation.md   `aerosph-dev validate --backend cuda --gpu-size` over the
#                   cases named in CASES (default: all but the cube, whose
#                   20 spacings per edge take ~4e11 particle-steps, beyond
#                   one 10-minute call)
#   validation.log  the run's output
# Run from the repository root on the GPU machine:
#   OUT=$OUT bench/gpu/validation.sh target-carry/aerosph-dev
set -uo pipefail
BIN=${1:-target-carry/aerosph-dev}
OUT=${OUT:-bench/results/local}
CASES=${CASES:-sod,couette,hydrostatic,orifice,uniform-wind}
mkdir -p "$OUT"
export AEROSPH_CUDA_CACHE=${AEROSPH_CUDA_CACHE:-/tmp/aerosph-ptx}
cp bench/results/validation.md "$OUT/validation.md" 2>/dev/null
timeout "${VALIDATE_TIMEOUT:-150}" "$BIN" validate --backend cuda --gpu-size --case "$CASES" \
  --out "$OUT/validation.md" \
  --command "aerosph-dev validate --backend cuda --gpu-size --case $CASES" \
  > "$OUT/validation.log" 2>&1
echo "validate exit $?" >> "$OUT/validation.log"
echo "=== validation ==="; grep -v " INFO " "$OUT/validation.log" | tail -n 30
