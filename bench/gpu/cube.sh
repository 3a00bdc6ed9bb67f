#!/usr/bin/env bash
# The cube on the GPU over resolutions, with the CPU cross-check and the
# stadium's throughput beside a baseline binary (under $OUT, a table last;
# everything also packed into $OUT/cube.tgz, one file to bring back):
#   verify.log        CPU/CUDA stage cross-check of every case (4 steps)
#   verify-<case>.log the tunnel cases with their metrics on both backends
#   cube-<n>/         `aerosph-worker case cube --resolution n --backend cuda`
#   bench-{new,base}.json  the stadium at 4 M, each binary
# Run from the repository root on the GPU machine:
#   OUT=$OUT bash bench/gpu/cube.sh target-carry
# (target-carry/ holding aerosph-worker, aerosph-dev, aerosph-dev-base)
set -uo pipefail
DIR=${1:-target-carry}
OUT=${OUT:-bench/results/local}
SIZES=${SIZES:-"8 12 16 20"}
W=/tmp/cube-run
rm -rf "$W"; mkdir -p "$W" "$OUT"
export AEROSPH_CUDA_CACHE=${AEROSPH_CUDA_CACHE:-/tmp/aerosph-ptx}
{
  date -u +"date %Y-%m-%dT%H:%M:%SZ"
  nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
} > "$W/gpu.txt" 2>&1
timeout "${VERIFY_TIMEOUT:-200}" "$DIR/aerosph-dev" verify --backends cpu,cuda --steps 4 --no-metrics \
  > "$W/verify.log" 2>&1; echo "verify exit $?" >> "$W/verify.log"
for c in uniform-wind cube; do
  timeout 150 "$DIR/aerosph-dev" verify --backends cpu,cuda --case "$c" --steps 12 \
    > "$W/verify-$c.log" 2>&1; echo "verify $c exit $?" >> "$W/verify-$c.log"
done
for n in $SIZES; do
  /usr/bin/time -f "wall %e s" timeout 200 "$DIR/aerosph-worker" case cube --resolution "$n" \
    --backend cuda --out "$W/cube-$n" > "$W/cube-$n.log" 2>&1
  echo "cube $n exit $?" >> "$W/cube-$n.log"
done
for b in new base; do
  bin="$DIR/aerosph-dev"; [ "$b" = base ] && bin="$DIR/aerosph-dev-base"
  timeout 150 "$bin" bench --backend cuda --case stadium --particles 4000000 --steps 50 \
    --snapshot-reps 0 --out "$W/bench-$b.json" > "$W/bench-$b.log" 2>&1
done
tar czf "$OUT/cube.tgz" -C /tmp cube-run
cat "$W/gpu.txt"
echo "=== verify (tail) ==="; grep -v " INFO " "$W/verify.log" | grep -v '^\s*$' | tail -n 6
for c in uniform-wind cube; do grep -E "FAIL|passed|exit" "$W/verify-$c.log" | tail -n 3; done
echo "=== cube ==="
for n in $SIZES; do
  python3 - "$W/cube-$n/summary.json" "$n" "$W/cube-$n.log" <<'PY'
import json, sys
try:
    s = json.load(open(sys.argv[1]))
except Exception as e:
    print(f"cube {sys.argv[2]}: no summary ({e})"); sys.exit(0)
m = s.get("metrics", {}); r = s
wall = [l for l in open(sys.argv[3]) if l.startswith("wall")]
def f(k):
    v = m.get(k); return "null" if v is None else f"{v:.3f}"
print(f"cube {sys.argv[2]:>2}/edge  particles {r.get('particles')}  steps {r.get('steps')}  "
      f"X_R/H {f('recirculation_length_over_h')}  X_F/H {f('front_separation_over_h')}  "
      f"max Mach {f('max_mach')}  starved {m.get('inflow_starved_rows')}  {wall[-1].strip() if wall else ''}")
PY
done
echo "=== stadium at 4 M ==="
for b in new base; do grep -E "cuda +[0-9]" "$W/bench-$b.log" | sed "s/^/$b /" | tail -n 1; done
