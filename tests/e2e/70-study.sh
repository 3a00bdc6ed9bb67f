# A 4-direction comfort study of a symmetric block (the cube) at a tiny
# resolution through two real worker processes: fan-out into ordinary jobs,
# the study's states and SSE events, every study artifact read back (PNGs
# decoded, report.json's fields, study.mcap by the Python mcap reader), the
# 0°/90° symmetry of the jobs' fields/pedestrian.json after rotating the
# grid, a failed direction, and the cancel of a second study.
. "$(dirname "$0")/lib.sh"
cube_id=$(cat "$E2E_DIR/cube_model_id")

template() {
  local duration="${1:-1.0}"
  cat <<JSON
{"wind": {"speed_m_s": 10.0, "profile": {"kind": "uniform"}},
 "resolution": {"particle_spacing_m": ${E2E_SPACING_M:-2.0}},
 "domain": {"upstream_m": 10.0, "downstream_m": 20.0, "lateral_m": 10.0, "height_m": 20.0},
 "duration_s": $duration,
 "outputs": {"snapshot_interval_s": 0.25, "slice_heights_m": [2.0], "point_cloud_stride": 8,
             "probes": [{"name": "corner", "position_m": [12.0, 12.0, 1.75]}]},
 "backend": "cpu"}
JSON
}
study_body() {
  cat <<JSON
{"model_id": "$cube_id", "name": "e2e cube", "sectors": 4, "criteria": "lawson_lddc",
 "climate": {"reference_height_m": 10.0, "sectors": [
   {"direction_deg": 0, "frequency": 0.2, "weibull_a_m_s": 4.5, "weibull_k": 2.0},
   {"direction_deg": 90, "frequency": 0.2, "weibull_a_m_s": 5.0, "weibull_k": 2.0},
   {"direction_deg": 180, "frequency": 0.25, "weibull_a_m_s": 5.5, "weibull_k": 2.0},
   {"direction_deg": 270, "frequency": 0.35, "weibull_a_m_s": 6.5, "weibull_k": 2.0}]},
 "areas": [{"name": "east", "min_m": [11.0, 0.0], "max_m": [16.0, 10.0]}],
 "scenario": $(template "$1")}
JSON
}

# `wait_study ID PYTHON-CONDITION SECONDS` on `s`, the study dict.
wait_study() {
  local id="$1" cond="$2" secs="$3" deadline
  deadline=$(( $(date +%s) + secs ))
  while [ "$(date +%s)" -lt "$deadline" ]; do
    api GET "/v1/studies/$id"
    if [ "$last_status" = 200 ] && python3 -c "
import json,sys; s=json.load(open('$last_body')); sys.exit(0 if ($cond) else 1)" 2>/dev/null; then
      return 0
    fi
    sleep 0.3
  done
  echo "    timed out after ${secs}s waiting for: $cond (last: $(head -c 300 "$last_body"))" >&2
  return 1
}

api POST /v1/studies -H 'Content-Type: application/json' --data-binary "$(study_body 1.0)"
check "study submitted → 201 queued with 4 jobs" eq "$last_status/$(jf .state)/$(jf .progress.jobs_total)" 201/queued/4
study=$(jf .id)
api GET "/v1/jobs?study_id=$study"
check "its 4 jobs are ordinary jobs, one per direction" jpy \
  'sorted(j["scenario"]["wind"]["direction_deg"] for j in b["jobs"]) == [0, 90, 180, 270] and all(j["study_id"] == "'"$study"'" for j in b["jobs"])'

sse="$E2E_DIR/study-events.txt"
curl -sSN -H "Authorization: Bearer $E2E_CLIENT_TOKEN" "$E2E_URL/v1/studies/$study/events" >"$sse" &
sse_pid=$!
start_worker study-a; start_worker study-b
check "study runs" wait_study "$study" "s['state'] in ('running','aggregating','succeeded')" 60
check "study succeeds" wait_study "$study" "s['state']=='succeeded'" "${E2E_STUDY_TIMEOUT_S:-600}"
check "progress over all jobs is 1, all four succeeded" jpy 'b["progress"]["fraction"] == 1.0 and b["progress"]["jobs_succeeded"] == 4'
cp "$last_body" "$E2E_DIR/study.json"
for _ in $(seq 1 50); do kill -0 "$sse_pid" 2>/dev/null || break; sleep 0.1; done
kill "$sse_pid" 2>/dev/null; wait "$sse_pid" 2>/dev/null
check "study SSE: queued → running → aggregating → succeeded, then the stream ends" python3 - "$sse" <<'PY'
import json, sys
ev, cur = [], {}
for line in open(sys.argv[1]).read().split("\n"):
    if line == "":
        if "data" in cur: ev.append(cur)
        cur = {}
    elif not line.startswith(":"):
        k, _, v = line.partition(":"); cur[k] = cur.get(k, "") + v.lstrip(" ")
states = [json.loads(e["data"])["state"] for e in ev if e.get("event") == "state"]
assert states == ["queued", "running", "aggregating", "succeeded"], states
assert sum(e.get("event") == "artifact" for e in ev) == 6
assert any(e.get("event") == "job" for e in ev)
PY

api GET "/v1/studies/$study/artifacts"
check "the six study artifacts" jpy 'sorted(a["name"] for a in b) == ["comfort.png","report.csv","report.json","safety.png","study.mcap","wind_rose.png"]'
for png in comfort safety wind_rose; do
  api GET "/v1/studies/$study/artifacts/$png.png"
  cp "$last_body" "$E2E_DIR/$png.png"
  check "$png.png decodes as a PNG with pixels" "$E2E_PY" - "$E2E_DIR/$png.png" <<'PY'
import struct, sys, zlib
b = open(sys.argv[1], "rb").read()
assert b[:8] == b"\x89PNG\r\n\x1a\n"
w, h = struct.unpack(">II", b[16:24]); assert w > 50 and h > 50, (w, h)
i, idat = 8, b""
while i < len(b):
    n = struct.unpack(">I", b[i:i+4])[0]; t = b[i+4:i+8]
    if t == b"IDAT": idat += b[i+8:i+8+n]
    i += 12 + n
assert len(zlib.decompress(idat)) >= w * h, "pixels"
PY
done
api GET "/v1/studies/$study/artifacts/report.json"
cp "$last_body" "$E2E_DIR/report.json"
check "report.json is the study's report, with the probe and the area" python3 - "$E2E_DIR/report.json" "$E2E_DIR/study.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1])); s = json.load(open(sys.argv[2]))
assert r == s["report"]
text = json.dumps(r)
assert "corner" in text and "east" in text, text[:400]
PY
api GET "/v1/studies/$study/artifacts/report.csv"
check "report.csv has a header and a row per probe and area" python3 -c "
rows=[l for l in open('$last_body').read().splitlines() if l.strip()]
assert len(rows) >= 3 and ',' in rows[0], rows"
api GET "/v1/studies/$study/artifacts/study.mcap"
cp "$last_body" "$E2E_DIR/study.mcap"
if "$E2E_PY" "$(dirname "$0")/read_mcap.py" "$E2E_DIR/study.mcap" >"$E2E_DIR/study-mcap.json" 2>"$E2E_DIR/study-mcap.err"; then
  last_body="$E2E_DIR/study-mcap.json"
  check "study.mcap: a ratio grid per direction, V5, class, P(>15), P(>20)" jpy \
    'sum(t.startswith("/study/ratio/") for t in b["topics"]) == 4 and all(t in b["topics"] for t in ["/study/v5","/study/class","/study/p_exceed_15","/study/p_exceed_20"]) and b["schemas"]["/study/v5"] == "foxglove.Grid"'
else
  last_body="$E2E_DIR/study-mcap.err"
  check "Python mcap reader reads study.mcap" false
fi

# Direction handling: the cube is symmetric under a 90° turn about its
# centre, so the 90° field at p equals the 0° field at p turned +90° about
# the centre (sampled bilinearly). The noise bar is measured in the same
# run: the 0° field's own mirror asymmetry (x → 2·cx − x, a symmetry of the
# flow from north, sampled the same way); the check allows twice that, and
# never less than 0.05 of U_ref, and prints all three numbers.
for d in 0 90; do
  j=$(python3 -c "import json; s=json.load(open('$E2E_DIR/study.json')); print([x['job_id'] for x in s['jobs'] if x['direction_deg']==$d][0])")
  api GET "/v1/jobs/$j/artifacts/fields/pedestrian.json"; cp "$last_body" "$E2E_DIR/ped-$d.json"
done
api GET "/v1/models/$cube_id"; cp "$last_body" "$E2E_DIR/cube.json"
check "0° and 90° agree after rotating the grid, within the measured noise" python3 - "$E2E_DIR" <<'PY'
import json, math, sys
d = sys.argv[1]
f0, f90 = (json.load(open(f"{d}/ped-{a}.json")) for a in (0, 90))
bb = json.load(open(f"{d}/cube.json"))["bbox"]
cx, cy = ((bb["min"][i] + bb["max"][i]) / 2 for i in (0, 1))
half = max(bb["max"][0] - bb["min"][0], bb["max"][1] - bb["min"][1])
def at(f, x, y):
    # Bilinear between the four cell centres around (x, y); None near solids.
    u = (x - f["origin_m"][0]) / f["cell_m"] - 0.5; v = (y - f["origin_m"][1]) / f["cell_m"] - 0.5
    c, r = math.floor(u), math.floor(v)
    if not (0 <= c < f["columns"] - 1 and 0 <= r < f["rows"] - 1):
        return None
    q = [f["mean_speed_m_s"][(r + j) * f["columns"] + c + i] for j in (0, 1) for i in (0, 1)]
    if any(w is None for w in q):
        return None
    a, b = u - c, v - r
    val = (q[0] * (1 - a) + q[1] * a) * (1 - b) + (q[2] * (1 - a) + q[3] * a) * b
    return val / f["reference_speed_m_s"]
def cells(f):
    for r in range(f["rows"]):
        for c in range(f["columns"]):
            v = f["mean_speed_m_s"][r * f["columns"] + c]
            x = f["origin_m"][0] + (c + .5) * f["cell_m"]; y = f["origin_m"][1] + (r + .5) * f["cell_m"]
            if v is not None and abs(x - cx) <= 1.5 * half and abs(y - cy) <= 1.5 * half:
                yield x, y, v / f["reference_speed_m_s"]
def rms(pairs):
    return math.sqrt(sum((a - b) ** 2 for a, b in pairs) / len(pairs))
rot = [(v, w) for x, y, v in cells(f90) if (w := at(f0, cx - (y - cy), cy + (x - cx))) is not None]
mir = [(v, w) for x, y, v in cells(f0) if (w := at(f0, 2 * cx - x, y)) is not None]
assert len(rot) >= 20 and len(mir) >= 20, (len(rot), len(mir))
r_rot, r_mir = rms(rot), rms(mir)
bar = max(2.0 * r_mir, 0.05)
print(f"    0°/90° RMS ratio difference {r_rot:.4f} over {len(rot)} cells; mirror noise {r_mir:.4f}; bar {bar:.4f}")
open(f"{d}/symmetry.txt", "w").write(f"{r_rot} {r_mir} {len(rot)}\n")
assert r_rot <= bar, (r_rot, bar)
PY

# A second study, cancelled while it runs: every job of it ends cancelled.
api POST /v1/studies -H 'Content-Type: application/json' --data-binary "$(study_body 600)"
long=$(jf .id)
check "second study reaches running" wait_study "$long" "s['state']=='running' and s['progress']['jobs_running'] >= 1" 60
api POST "/v1/studies/$long/cancel"
check "cancel a running study → 202 cancelled" eq "$last_status/$(jf .state)" 202/cancelled
check "every job of the cancelled study ends cancelled" wait_study "$long" "all(j['state']=='cancelled' for j in s['jobs'])" 60
stop_worker study-a; stop_worker study-b

# A failed direction: as the worker, claim a job of a third study and fail it for good.
api POST /v1/studies -H 'Content-Type: application/json' --data-binary "$(study_body 1.0)"
third=$(jf .id)
wapi POST "/v1/worker/claim?wait_s=5" -H 'Content-Type: application/json' \
  --data '{"worker_id": "e2e/failer", "backends": ["cpu"]}'
fjob=$(jf .job.id); ftoken=$(jf .lease_token)
wapi POST "/v1/worker/jobs/$fjob/fail" -H 'Content-Type: application/json' \
  --data "{\"lease_token\": \"$ftoken\", \"error\": \"e2e: the solver diverged\", \"retryable\": false}"
check "a direction failed for good fails the study with its error" wait_study "$third" \
  "s['state']=='failed' and 'the solver diverged' in s['error'] and sum(j['state']=='cancelled' for j in s['jobs'])==3" 30
