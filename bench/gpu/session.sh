#!/usr/bin/env bash
# The whole of one GPU session's measurements in one command, in the order
# that matters if the machine is lost half-way, every result under $OUT in
# at most 8 files (the device tool's limit):
#   1. gpu.txt      card, driver, cores, binary version
#   2. sweep.txt    kernel variants at 4 M on the stadium (+ a baseline
#      sweep.jsonl  binary's rate on the same card, if BASE is given)
#   3. bench.json   the table at ~1/4/16/32 M with the fastest variant,
#      bench.log    the CPU's rate in the same run (snapshot costs with
#                   SNAPSHOT_REPS=1: ~30 s more, past BENCH_TIMEOUT's 170)
#   4. verify.log   CPU/CUDA cross-check of every case (+ verify.json);
#                   with CHECKPOINT=1 also one job checkpoint's cost at 4 M
#   5. orifice.json with ORIFICE_TIMEOUT=60, the orifice case on the GPU
#                   (its stage times; verify runs it too), or,
#      with NCU=1, ncu.txt: Nsight Compute's view of one hfc_rates launch
#      at 4 M with the fastest variant (speed of light, memory, warp
#      stalls, occupancy, scheduler, instruction mix, the source lines
#      that stall most) in its place
# The default timeouts add up to 530 s, under the device tool's 600 s per
# command (VARIANTS is space-separated; a variant may set several macros,
# comma-separated; the default sweeps the defaults against HFC_FAST_MATH=0,
# ROW_WALK=0 and both off, the walk and arithmetic of before).
# Run from the repository root on the GPU machine:
#   OUT=$OUT BASE=target-carry/aerosph-dev-base bench/gpu/session.sh target-carry/aerosph-dev
# (BIN is aerosph-dev, for bench and verify; the orifice case runs the
# aerosph-worker beside it, or WORKER.)
set -uo pipefail
BIN=${1:-target-carry/aerosph-dev}
WORKER=${WORKER:-$(dirname "$BIN")/aerosph-worker}
OUT=${OUT:-bench/results/local}
mkdir -p "$OUT"
export AEROSPH_CUDA_CACHE=${AEROSPH_CUDA_CACHE:-/tmp/aerosph-ptx}
{
  date -u +"date %Y-%m-%dT%H:%M:%SZ"
  nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.max.sm --format=csv,noheader
  nproc | sed 's/^/cpu cores /'
  "$BIN" --version
} 2>&1 | tee "$OUT/gpu.txt"
# BASE: space-separated binaries to compare with on the same card.
for base in ${BASE:-}; do
  timeout 40 "$base" bench --backend cuda --case stadium --particles 4000000 --steps 20 --snapshot-reps 0 > /tmp/aerosph-base.log 2>&1
  echo "baseline $base exit $?: $(grep -E '^cuda ' /tmp/aerosph-base.log | head -1)" | tee -a "$OUT/sweep.txt"
done
# shellcheck disable=SC2086
OUT=$OUT SWEEP_TIMEOUT=${SWEEP_TIMEOUT:-40} bench/gpu/sweep.sh "$BIN" "" ${VARIANTS:-HFC_FAST_MATH=0 ROW_WALK=0 ROW_WALK=0,HFC_FAST_MATH=0}
best=$(grep '^best \[' "$OUT/sweep.txt" | tail -1 | sed 's/^best \[\(.*\)\].*/\1/')
export AEROSPH_CUDA_DEFINES="$best"
echo "table and verify with AEROSPH_CUDA_DEFINES=[$best]" | tee -a "$OUT/sweep.txt"
timeout "${BENCH_TIMEOUT:-170}" "$BIN" bench --backend cuda --case stadium \
  --particles "${SIZES:-1000000,4000000,16000000,33554432}" --steps "${STEPS:-20}" \
  --cpu-particles 1000000 --cpu-steps 3 --snapshot-reps "${SNAPSHOT_REPS:-0}" \
  --out "$OUT/bench.json" > "$OUT/bench.log" 2>&1
echo "bench exit $?" >> "$OUT/bench.log"
timeout "${VERIFY_TIMEOUT:-200}" "$BIN" verify --backends cpu,cuda --steps 10 --out "$OUT/verify.json" > "$OUT/verify.log" 2>&1
echo "verify exit $?" >> "$OUT/verify.log"
# CHECKPOINT=1: what one job checkpoint costs at 4 M (issue 20: ≤ 2 s),
# appended to verify.log (the file count stays at 8).
if [ -n "${CHECKPOINT:-}" ]; then
  timeout "${CHECKPOINT_TIMEOUT:-90}" "$BIN" checkpoint --backend cuda --case stadium \
    --particles "${CHECKPOINT_SIZES:-4000000}" --dir /tmp >> "$OUT/verify.log" 2>&1
  echo "checkpoint exit $?" >> "$OUT/verify.log"
fi
if [ -n "${NCU:-}" ]; then
  NCU_BIN=$(command -v ncu || ls /opt/nvidia/nsight-compute/*/ncu 2>/dev/null | head -1)
  # Line information lets the source counters name the .cu lines that stall.
  AEROSPH_CUDA_DEFINES="${best:+$best,}LINE_INFO=1" timeout "${NCU_TIMEOUT:-90}" "$NCU_BIN" --clock-control none --kernel-name hfc_rates \
    --launch-skip 2 --launch-count 1 --section SpeedOfLight --section MemoryWorkloadAnalysis \
    --section WarpStateStats --section Occupancy --section LaunchStats --section SchedulerStats \
    --section InstructionStats --section SourceCounters \
    "$BIN" bench --backend cuda --case stadium --particles 4000000 --steps 3 --snapshot-reps 0 > "$OUT/ncu.txt" 2>&1
  echo "ncu exit $?" >> "$OUT/ncu.txt"
  ORIFICE_TIMEOUT=0
fi
[ "${ORIFICE_TIMEOUT:-0}" != 0 ] && timeout "${ORIFICE_TIMEOUT:-0}" "$WORKER" case orifice --backend cuda --out /tmp/aerosph-orifice > /dev/null 2>&1
echo "orifice exit $?"
cp /tmp/aerosph-orifice/summary.json "$OUT/orifice.json" 2>/dev/null
echo "=== sweep ==="; cat "$OUT/sweep.txt"
echo "=== verify (tail) ==="; grep -v " INFO " "$OUT/verify.log" | grep -v '^\s*$' | tail -n 30
[ -f "$OUT/ncu.txt" ] && { echo "=== ncu ==="; grep -E "Duration|Throughput|L1/TEX Hit|L2 Hit|Achieved Occupancy|Registers|Stall|Warp Cycles|Issued|Eligible|^ *(Memory|Compute)|exit" "$OUT/ncu.txt" | head -n 40; }
echo "=== bench ==="; grep -v " INFO " "$OUT/bench.log" | tail -n 24
