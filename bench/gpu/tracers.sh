#!/usr/bin/env bash
# Issue 19's tracer cost on the GPU, a candidate binary against a baseline
# in the same run (under $OUT, a table last):
#   gpu.txt                  card, driver, both binaries' versions
#   {new,base}-auto-N.json   tracers-bench at a job's K (--substeps 0),
#                            run alternately, REPS times each
#   {new,base}-k1.json       the same with a sample every step (K = 1)
#   verify-<case>.log        the candidate's CPU/CUDA cross-check of the
#                            tunnel cases that carry tracers
# Run from the repository root on the GPU machine:
#   OUT=$OUT bash bench/gpu/tracers.sh target-carry/aerosph-dev target-carry/aerosph-dev-base
set -uo pipefail
NEW=${1:-target-carry/aerosph-dev}
BASE=${2:-target-carry/aerosph-dev-base}
OUT=${OUT:-bench/results/local}
REPS=${REPS:-2}
STEPS=${STEPS:-240}
mkdir -p "$OUT"
export AEROSPH_CUDA_CACHE=${AEROSPH_CUDA_CACHE:-/tmp/aerosph-ptx}
{
  date -u +"date %Y-%m-%dT%H:%M:%SZ"
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
  echo "new: $("$NEW" --version)"
  echo "base: $("$BASE" --version)"
} 2>&1 | tee "$OUT/gpu.txt"
bench() { # name binary substeps steps
  timeout "${BENCH_TIMEOUT:-150}" "$2" tracers-bench --backend cuda --substeps "$3" --steps "$4" \
    --out "$OUT/$1.json" > "$OUT/$1.log" 2>&1
  echo "$1 exit $?" >> "$OUT/$1.log"
}
for r in $(seq 1 "$REPS"); do
  bench "new-auto-$r" "$NEW" 0 "$STEPS"
  bench "base-auto-$r" "$BASE" 0 "$STEPS"
done
bench new-k1 "$NEW" 1 50
bench base-k1 "$BASE" 1 50
for c in uniform-wind cube; do
  timeout "${VERIFY_TIMEOUT:-120}" "$NEW" verify --backends cpu,cuda --case "$c" --steps 12 \
    > "$OUT/verify-$c.log" 2>&1
  echo "verify $c exit $?" >> "$OUT/verify-$c.log"
done
for c in uniform-wind cube; do
  echo "=== verify $c (tail) ==="; grep -v " INFO " "$OUT/verify-$c.log" | grep -v '^\s*$' | tail -n 8
done
echo "=== tracers-bench ==="
for f in "$OUT"/*-auto-*.json "$OUT"/*-k1.json; do
  [ -f "$f" ] || continue
  python3 - "$f" <<'PY'
import json, os, sys
j = json.load(open(sys.argv[1]))
print(f"{os.path.basename(sys.argv[1]):18} K {j['substeps']:3}  air {j['air_ms_per_step']:7.3f} ms  "
      f"with tracers {j['with_tracers_ms_per_step']:7.3f} ms  share {100 * j['tracer_share']:6.2f} %  "
      f"active {j['tracers_active_at_end']}")
PY
done
