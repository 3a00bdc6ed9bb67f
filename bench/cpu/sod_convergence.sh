#!/usr/bin/env bash
# Sod shock tube at three resolutions on the CPU backend: L1 errors of
# rho, vx, p against the exact Riemann solution and the observed order
# log(L1_a/L1_b)/log(N_b/N_a) between successive resolutions.
#
#   bench/cpu/sod_convergence.sh [N1 N2 N3]     (default 100 200 300)
#
# Writes each run's summary.json/profile.csv under
# ${OUT:-/tmp/aerosph-sod-convergence}/N/ and prints a Markdown table.
set -euo pipefail
cd "$(dirname "$0")/../.."
res=("$@")
[ $# -eq 0 ] && res=(100 200 300)
out=${OUT:-/tmp/aerosph-sod-convergence}
cargo build --release -q -p aerosph-sph --example case
bin=${CARGO_TARGET_DIR:-target}/release/examples/case
echo "| N | particles | steps | wall s | particle-steps/s | L1 rho | L1 vx | L1 p |"
echo "|---|---|---|---|---|---|---|---|"
for n in "${res[@]}"; do
  "$bin" sod "$n" 0.2 "$out/$n" > /dev/null
  python3 - "$out/$n/summary.json" "$n" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); m = s["metrics"]
print(f"| {sys.argv[2]} | {s['particles']} | {s['steps']} | {s['wall_s']:.1f} | {s['particle_steps_per_s']:.3g} | {m['l1_rho']:.4f} | {m['l1_vx']:.4f} | {m['l1_p']:.4f} |")
PY
done
python3 - "$out" "${res[@]}" <<'PY'
import json, math, sys
out, res = sys.argv[1], sys.argv[2:]
m = [json.load(open(f"{out}/{n}/summary.json"))["metrics"] for n in res]
for a in range(len(res) - 1):
    r = math.log(int(res[a + 1]) / int(res[a]))
    orders = [math.log(m[a][k] / m[a + 1][k]) / r for k in ("l1_rho", "l1_vx", "l1_p")]
    print(f"observed order {res[a]}→{res[a+1]}: rho {orders[0]:.2f}, vx {orders[1]:.2f}, p {orders[2]:.2f}")
PY
