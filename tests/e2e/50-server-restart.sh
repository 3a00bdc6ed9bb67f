# Restart the server (kill -9) mid-job: the job and every accepted upload
# survive, and the job still finishes.
. "$(dirname "$0")/lib.sh"
cube_id=$(cat "$E2E_DIR/cube_model_id")
good_job=$(cat "$E2E_DIR/good_job_id")

api POST /v1/jobs -H 'Content-Type: application/json' \
  --data-binary "$(small_scenario "$cube_id" "${E2E_FAULT_DURATION_S:-3.0}" 0.5)"
job=$(jf .id)
start_worker steady
check "job runs" wait_job "$job" "j['state']=='running'" 120
deadline=$(( $(date +%s) + 120 ))
while [ "$(date +%s)" -lt "$deadline" ]; do
  api GET "/v1/jobs/$job/artifacts"
  if jpy 'any(a["name"].startswith("snapshots/") for a in b)' 2>/dev/null; then break; fi
  sleep 0.2
done
cp "$last_body" "$E2E_DIR/before-restart.json"
last_body="$E2E_DIR/before-restart.json"
check "a snapshot segment was accepted before the restart" jpy 'any(a["name"].startswith("snapshots/") for a in b)'
api GET "/v1/jobs/$good_job/artifacts"; cp "$last_body" "$E2E_DIR/good-before.json"

stop_server KILL
start_server
check "server is back" curl -fsS "$E2E_URL/healthz" -o /dev/null
api GET "/v1/jobs/$job"
check "the job survived the restart" jpy 'b["state"] in ("running", "queued", "succeeded")'
api GET "/v1/jobs/$job/artifacts"
cp "$last_body" "$E2E_DIR/after-restart.json"
check "every upload accepted before the restart is still listed with the same SHA-256" python3 -c "
import json
before = {a['name']: a['sha256'] for a in json.load(open('$E2E_DIR/before-restart.json'))}
after = {a['name']: a['sha256'] for a in json.load(open('$E2E_DIR/after-restart.json'))}
assert before and all(after.get(n) == s for n, s in before.items()), (before, after)"
name=$(python3 -c "import json; print([a['name'] for a in json.load(open('$E2E_DIR/before-restart.json')) if a['name'].startswith('snapshots/')][0])")
want=$(python3 -c "import json; print([a['sha256'] for a in json.load(open('$E2E_DIR/before-restart.json')) if a['name']=='$name'][0])")
api GET "/v1/jobs/$job/artifacts/$name"
cp "$last_body" "$E2E_DIR/seg.mcap"
check "a pre-restart segment downloads intact" eq "$(sha256sum "$E2E_DIR/seg.mcap" | cut -d' ' -f1)" "$want"
api GET "/v1/jobs/$good_job/artifacts"
check "the earlier job's artifacts survived too" cmp -s "$last_body" "$E2E_DIR/good-before.json"
check "the job still finishes after the restart" wait_job "$job" "j['state']=='succeeded'" "${E2E_JOB_TIMEOUT_S:-240}"
stop_worker steady
