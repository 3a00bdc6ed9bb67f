#!/usr/bin/env bash
# Kernel-variant sweep in one GPU session: the same binary, the kernels
# recompiled by NVRTC with each set of tuning macros (AEROSPH_CUDA_DEFINES,
# see worker/cuda/src/compile.rs), benchmarked at one size. Run from the
# repository root on the GPU machine:
#   OUT=/dir PARTICLES=4000000 bench/gpu/sweep.sh BIN "" "NBR_TRIM=0" "HFC_BATCH=16"
# ("" is the defaults.) Prints one line per variant.
set -uo pipefail
BIN=$1; shift
OUT=${OUT:-bench/results/local}
mkdir -p "$OUT"
export AEROSPH_CUDA_CACHE=${AEROSPH_CUDA_CACHE:-/tmp/aerosph-ptx}
k=0
for v in "$@"; do
  k=$((k + 1))
  AEROSPH_CUDA_DEFINES="$v" timeout "${SWEEP_TIMEOUT:-120}" "$BIN" bench --backend cuda --case "${CASE:-stadium}" \
    --particles "${PARTICLES:-4000000}" --steps "${STEPS:-20}" --out "$OUT/sweep-$k.json" > "$OUT/sweep-$k.log" 2>&1
  echo "variant $k [${v:-defaults}] exit $?: $(grep -E '^cuda ' "$OUT/sweep-$k.log" | head -1)"
done
