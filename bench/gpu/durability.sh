#!/usr/bin/env bash
# Issue 20's GPU measurements in one command (under $OUT, a table last):
#   gpu.txt       card, driver, binary version
#   memory.txt    the worker's memory check (aerosph-dev memory) beside
#                 nvidia-smi's free memory
#   verify.log    CPU/CUDA stage cross-check of every case (the binary runs
#                 right on this card)
#   ckpt-*.json   one job checkpoint's cost on the GPU at 1 M and 4 M, and
#                 on the CPU at 4 M on the same machine; the CUDA -> CPU
#                 resume check at 1 M
# Run from the repository root on the GPU machine:
#   OUT=$OUT bench/gpu/durability.sh target-carry/aerosph-dev
set -uo pipefail
BIN=${1:-target-carry/aerosph-dev}
OUT=${OUT:-bench/results/local}
mkdir -p "$OUT"
export AEROSPH_CUDA_CACHE=${AEROSPH_CUDA_CACHE:-/tmp/aerosph-ptx}
{
  date -u +"date %Y-%m-%dT%H:%M:%SZ"
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
  nproc | sed 's/^/cpu cores /'
  "$BIN" --version
} 2>&1 | tee "$OUT/gpu.txt"
{
  nvidia-smi --query-gpu=memory.free,memory.total --format=csv
  "$BIN" memory --backend cuda --particles 4000000,400000000,2000000000
  echo "memory exit $?"
} > "$OUT/memory.txt" 2>&1
timeout "${VERIFY_TIMEOUT:-150}" "$BIN" verify --backends cpu,cuda --steps 4 --no-metrics \
  --out "$OUT/verify.json" > "$OUT/verify.log" 2>&1
echo "verify exit $?" >> "$OUT/verify.log"
timeout "${CKPT_TIMEOUT:-200}" "$BIN" checkpoint --backend cuda --case stadium \
  --particles 1000000,4000000 --reps 3 --dir /tmp --resume-on cpu --resume-particles 1000000 \
  --out "$OUT/ckpt-cuda.json" > "$OUT/ckpt-cuda.log" 2>&1
echo "checkpoint cuda exit $?" >> "$OUT/ckpt-cuda.log"
timeout "${CPU_TIMEOUT:-120}" "$BIN" checkpoint --backend cpu --case stadium \
  --particles 4000000 --reps 1 --dir /tmp --out "$OUT/ckpt-cpu.json" > "$OUT/ckpt-cpu.log" 2>&1
echo "checkpoint cpu exit $?" >> "$OUT/ckpt-cpu.log"
echo "=== memory ==="; cat "$OUT/memory.txt"
echo "=== verify (tail) ==="; grep -v " INFO " "$OUT/verify.log" | grep -v '^\s*$' | tail -n 12
echo "=== checkpoint ==="; grep -v " INFO " "$OUT/ckpt-cuda.log" "$OUT/ckpt-cpu.log"
