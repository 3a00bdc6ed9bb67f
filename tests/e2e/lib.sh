# Shared helpers of the curl end-to-end suite; sourced by run.sh and every
# tests/e2e/NN-*.sh. Needs: AEROSPH_SERVER_BIN, AEROSPH_WORKER_BIN, E2E_DIR,
# E2E_PORT, E2E_CLIENT_TOKEN, E2E_WORKER_TOKEN, E2E_RESULTS (a file that
# collects one "pass"/"fail" line per check).

E2E_URL="http://127.0.0.1:${E2E_PORT}"
E2E_DATA="$E2E_DIR/data"
E2E_LEASE_S="${E2E_LEASE_S:-3}"

# One check: `check "what" test-command…` (the command's status decides).
check() {
  local what="$1"; shift
  if "$@"; then
    echo "ok - $what"; echo pass >>"$E2E_RESULTS"
  else
    echo "not ok - $what"; echo fail >>"$E2E_RESULTS"
    if [ -n "${last_body:-}" ] && [ -f "$last_body" ]; then
      echo "    last status: ${last_status:-?}; body: $(head -c 400 "$last_body")"
    fi
  fi
}

# Equality with a readable failure message.
eq() {
  if [ "$1" = "$2" ]; then return 0; fi
  echo "    expected [$2], got [$1]" >&2
  return 1
}

# `api METHOD PATH [curl args…]` as a client: sets last_status, last_body.
api() {
  local method="$1" path="$2"; shift 2
  last_body="$E2E_DIR/last_body"
  last_status=$(curl -sS -o "$last_body" -w '%{http_code}' -X "$method" \
    -H "Authorization: Bearer $E2E_CLIENT_TOKEN" "$@" "$E2E_URL$path") || last_status=000
}

# The same with the worker token.
wapi() {
  local method="$1" path="$2"; shift 2
  last_body="$E2E_DIR/last_body"
  last_status=$(curl -sS -o "$last_body" -w '%{http_code}' -X "$method" \
    -H "Authorization: Bearer $E2E_WORKER_TOKEN" "$@" "$E2E_URL$path") || last_status=000
}

# A field of the last JSON body (python, so no jq is needed): `jf '.error.code'`.
jf() {
  python3 - "$last_body" "$1" <<'PY'
import json, sys
v = json.load(open(sys.argv[1]))
for part in sys.argv[2].strip('.').split('.'):
    if part == '':
        continue
    v = v[int(part)] if isinstance(v, list) else v.get(part)
    if v is None:
        break
print('' if v is None else (json.dumps(v) if isinstance(v, (dict, list)) else v))
PY
}

# A Python condition on the last JSON body `b`: `jpy 'b["triangles"] == 12'`.
jpy() {
  python3 -c "import json,sys; b=json.load(open('$last_body')); sys.exit(0 if ($1) else 1)"
}

# Is the last body the API's JSON error with this code?
is_error() {
  python3 - "$last_body" "$1" <<'PY'
import json, sys
try:
    e = json.load(open(sys.argv[1]))["error"]
    ok = e["code"] == sys.argv[2] and isinstance(e["message"], str) and e["message"] and "details" in e
except Exception as ex:
    print("    not an error body:", ex, file=sys.stderr); ok = False
sys.exit(0 if ok else 1)
PY
}

start_server() {
  mkdir -p "$E2E_DATA"
  "$AEROSPH_SERVER_BIN" --listen "127.0.0.1:$E2E_PORT" --data-dir "$E2E_DATA" --workers 0 \
    --client-token "$E2E_CLIENT_TOKEN" --worker-token "$E2E_WORKER_TOKEN" \
    --lease-s "$E2E_LEASE_S" >>"$E2E_DIR/server.log" 2>&1 &
  echo $! >"$E2E_DIR/server.pid"
  local i
  for i in $(seq 1 100); do
    if curl -fsS "$E2E_URL/healthz" >/dev/null 2>&1; then return 0; fi
    sleep 0.1
  done
  echo "server did not become healthy; log:" >&2; tail -20 "$E2E_DIR/server.log" >&2
  return 1
}

stop_server() {
  local sig="${1:-TERM}" pid
  pid=$(cat "$E2E_DIR/server.pid" 2>/dev/null) || return 0
  kill "-$sig" "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  rm -f "$E2E_DIR/server.pid"
}

# `start_worker NAME` runs a separate aerosph-worker process; pid in $E2E_DIR/worker-NAME.pid.
start_worker() {
  local name="$1"
  "$AEROSPH_WORKER_BIN" --server "$E2E_URL" --token "$E2E_WORKER_TOKEN" --backend cpu \
    --work-dir "$E2E_DIR/work-$name" --worker-id "e2e/$name" >>"$E2E_DIR/worker-$name.log" 2>&1 &
  echo $! >"$E2E_DIR/worker-$name.pid"
}

stop_worker() {
  local name="$1" sig="${2:-TERM}" pid
  pid=$(cat "$E2E_DIR/worker-$name.pid" 2>/dev/null) || return 0
  kill "-$sig" "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  rm -f "$E2E_DIR/worker-$name.pid"
}

# `wait_job ID PYTHON-CONDITION SECONDS`: poll GET /v1/jobs/ID until the
# condition on `j` (the job dict) holds; the job JSON is left in $last_body.
wait_job() {
  local id="$1" cond="$2" secs="$3" deadline
  deadline=$(( $(date +%s) + secs ))
  while [ "$(date +%s)" -lt "$deadline" ]; do
    api GET "/v1/jobs/$id"
    if [ "$last_status" = 200 ] && python3 -c "
import json,sys; j=json.load(open('$last_body')); sys.exit(0 if ($cond) else 1)" 2>/dev/null; then
      return 0
    fi
    sleep 0.2
  done
  echo "    timed out after ${secs}s waiting for: $cond (last: $(head -c 300 "$last_body"))" >&2
  return 1
}

# Number of regular files under a folder (0 when it does not exist).
count_files() { find "$1" -type f 2>/dev/null | wc -l | tr -d ' '; }

# A small scenario on model $1: a cube in a short, coarse tunnel on the CPU.
# E2E_DURATION_S sets how long it simulates (the fault tests want longer runs).
small_scenario() {
  local model="$1" duration="${2:-${E2E_DURATION_S:-1.0}}" interval="${3:-0.25}"
  cat <<JSON
{"model_id": "$model", "name": "e2e cube",
 "wind": {"speed_m_s": 10.0, "direction_deg": 270.0, "profile": {"kind": "uniform"}},
 "resolution": {"particle_spacing_m": ${E2E_SPACING_M:-2.0}},
 "domain": {"upstream_m": 10.0, "downstream_m": 20.0, "lateral_m": 10.0, "height_m": 20.0},
 "duration_s": $duration,
 "outputs": {"snapshot_interval_s": $interval, "slice_heights_m": [2.0], "point_cloud_stride": 4,
             "probes": [{"name": "wake", "position_m": [10.0, 0.0, 2.0]}]},
 "backend": "cpu"}
JSON
}
