#!/usr/bin/env bash
# One GPU session's measurements, in one command: the CPU/CUDA cross-check
# (verify) and the throughput table (bench) at ~1 M, 4 M, 16 M and 2^25
# particles on the sample stadium, with the CPU backend's rate in the same
# run. Run from the repository root on the GPU machine:
#   OUT=/some/dir bench/gpu/run.sh [path/to/aerosph-dev]
# Writes gpu.txt, verify.json/.log, bench.json/.log, tracers.json/.log under $OUT and prints
# the tables last.
set -uo pipefail
BIN=${1:-target-carry/aerosph-dev}
OUT=${OUT:-bench/results/local}
SIZES=${SIZES:-1000000,4000000,16000000,33554432}
STEPS=${STEPS:-50}
mkdir -p "$OUT"
export AEROSPH_CUDA_CACHE=${AEROSPH_CUDA_CACHE:-/tmp/aerosph-ptx}
export RUST_LOG=${RUST_LOG:-info}
{
  date -u +"date %Y-%m-%dT%H:%M:%SZ"
  nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.max.sm --format=csv,noheader
  nproc | sed 's/^/cpu cores /'
  "$BIN" --version
} 2>&1 | tee "$OUT/gpu.txt"
if [ "${SKIP_VERIFY:-0}" != 1 ]; then
  timeout "${VERIFY_TIMEOUT:-240}" "$BIN" verify --backends cpu,cuda --steps "${VERIFY_STEPS:-10}" ${VERIFY_ARGS:-} \
    --out "$OUT/verify.json" > "$OUT/verify.log" 2>&1
  echo "verify exit $?" >> "$OUT/verify.log"
fi
timeout "${BENCH_TIMEOUT:-300}" "$BIN" bench --backend cuda --case "${CASE:-stadium}" --particles "$SIZES" --steps "$STEPS" \
  --cpu-particles "${CPU_PARTICLES:-1000000}" --cpu-steps "${CPU_STEPS:-5}" \
  --out "$OUT/bench.json" > "$OUT/bench.log" 2>&1
echo "bench exit $?" >> "$OUT/bench.log"
# The passive tracers' cost beside the air (issue 19: <= 5 % at 1 M tracers, 4 M particles).
if [ "${SKIP_TRACERS:-0}" != 1 ]; then
  timeout "${TRACERS_TIMEOUT:-150}" "$BIN" tracers-bench --backend cuda --case "${CASE:-stadium}" \
    --particles "${TRACER_PARTICLES:-4000000}" --tracers "${TRACERS:-1000000}" --steps "$STEPS" \
    --substeps "${TRACER_SUBSTEPS:-0}" \
    --out "$OUT/tracers.json" > "$OUT/tracers.log" 2>&1
  echo "tracers-bench exit $?" >> "$OUT/tracers.log"
fi
echo "=== verify (tail) ==="
grep -v "^\s*$" "$OUT/verify.log" 2>/dev/null | grep -v " INFO " | tail -n 60
echo "=== bench ==="
grep -v " INFO " "$OUT/bench.log" | tail -n 40
echo "=== tracers ==="
grep -v " INFO " "$OUT/tracers.log" 2>/dev/null | tail -n 5
