# Scenario validation (422 naming the field), malformed JSON (400), auth
# (401 for wrong tokens), path traversal in artifact names (4xx), forged
# Host (421), foreign Origin (403), odd methods in /metrics.
. "$(dirname "$0")/lib.sh"
cube_id=$(cat "$E2E_DIR/cube_model_id")

api GET /v1/jobs
jobs_before=$(python3 -c "import json; print(len(json.load(open('$last_body'))['jobs']))")

submit() { api POST /v1/jobs -H 'Content-Type: application/json' --data-binary "$1"; }
field() { jf .error.details.field; }

submit "{\"model_id\":\"$cube_id\",\"wind\":{\"direction_deg\":270},\"duration_s\":1}"
check "missing wind.speed_m_s → 422" eq "$last_status" 422
check "422 names wind.speed_m_s" eq "$(field)" wind.speed_m_s
check "422 is a validation_failed error" is_error validation_failed
submit "{\"model_id\":\"$cube_id\",\"wind\":{\"speed_m_s\":-3,\"direction_deg\":270},\"duration_s\":1}"
check "negative speed → 422 wind.speed_m_s" eq "$(field)" wind.speed_m_s
submit "{\"model_id\":\"$cube_id\",\"wind\":{\"speed_m_s\":5,\"direction_deg\":270},\"duration_s\":0}"
check "zero duration → 422 duration_s" eq "$(field)" duration_s
submit "{\"model_id\":\"$cube_id\",\"wind\":{\"speed_m_s\":5,\"direction_deg\":270},\"duration_s\":1,\"outputs\":{\"probes\":[{\"name\":\"p\",\"position_m\":[0,0]}]}}"
check "short probe position → 422 outputs.probes[0].position_m" eq "$(field)" "outputs.probes[0].position_m"
submit "{\"model_id\":\"$cube_id\",\"wind\":{\"speed_m_s\":5,\"direction_deg\":270,\"profile\":{\"kind\":\"log\",\"roughness_length_m\":50}},\"duration_s\":1}"
check "roughness above reference height → 422" eq "$(field)" wind.profile.roughness_length_m
submit '{"model_id":"00000000-0000-7000-8000-000000000000","wind":{"speed_m_s":5,"direction_deg":270},"duration_s":1}'
check "unknown model → 422 model_id" eq "$(field)" model_id
submit "{\"model_id\":\"$cube_id\",\"wind\":{\"speed_m_s\":5,\"direction_deg\":270},\"duration_s\":86400,\"outputs\":{\"snapshot_interval_s\":1e-9}}"
check "a snapshot every step for a day → 422 outputs.snapshot_interval_s" eq "$(field)" outputs.snapshot_interval_s
submit '{"model_id": "x", "wind": {'
check "malformed JSON → 400" eq "$last_status" 400
check "malformed JSON → malformed_body error" is_error malformed_body
api POST /v1/jobs -H 'Content-Type: text/plain' --data-binary '{}'
check "non-JSON content type → 415" eq "$last_status" 415
api GET /v1/jobs
check "rejected submissions created no job" eq "$(python3 -c "import json; print(len(json.load(open('$last_body'))['jobs']))")" "$jobs_before"
api GET "/v1/jobs?state=sleeping"
check "unknown state filter → 400" eq "$last_status" 400

# Auth.
last_body="$E2E_DIR/last_body"
last_status=$(curl -sS -o "$last_body" -w '%{http_code}' -X POST -H 'Authorization: Bearer wrong-worker-token-123' \
  -H 'Content-Type: application/json' --data '{"worker_id":"e2e/x","backends":["cpu"]}' "$E2E_URL/v1/worker/claim?wait_s=0")
check "wrong worker token → 401" eq "$last_status" 401
check "401 is a JSON unauthorized error" is_error unauthorized
last_status=$(curl -sS -o "$last_body" -w '%{http_code}' -X POST \
  -H 'Content-Type: application/json' --data '{"worker_id":"e2e/x","backends":["cpu"]}' "$E2E_URL/v1/worker/claim?wait_s=0")
check "no worker token → 401" eq "$last_status" 401
last_status=$(curl -sS -o "$last_body" -w '%{http_code}' "$E2E_URL/v1/jobs")
check "no client token → 401" eq "$last_status" 401
last_status=$(curl -sS -o "$last_body" -w '%{http_code}' -H "Authorization: Bearer $E2E_WORKER_TOKEN" "$E2E_URL/v1/jobs")
check "worker token on client API → 403" eq "$last_status" 403
wapi POST "/v1/worker/claim?wait_s=0" -H 'Content-Type: application/json' --data '{"worker_id":"e2e/probe","backends":["cuda"]}'
check "right worker token, nothing for cuda → 204" eq "$last_status" 204

# Path traversal: a queued job to aim at (cancelled afterwards).
submit "$(small_scenario "$cube_id")"
check "small scenario accepted → 201" eq "$last_status" 201
tid=$(jf .id)
for name in '../../aerosph.db' '..%2F..%2Faerosph.db' '%2e%2e/%2e%2e/aerosph.db' 'a/../../../aerosph.db' '.hidden' '%2Fetc%2Fpasswd'; do
  api GET "/v1/jobs/$tid/artifacts/$name" --path-as-is
  check "artifact download $name → 4xx" test "${last_status:0:1}" = 4
  check "artifact download $name → JSON error" python3 -c "import json; json.load(open('$last_body'))['error']"
done
wapi PUT "/v1/worker/jobs/$tid/artifacts/..%2F..%2Fevil" --path-as-is -H 'X-Lease-Token: x' --data-binary 'x'
check "artifact upload with .. → 4xx" test "${last_status:0:1}" = 4
check "traversal wrote nothing outside the job" test ! -e "$E2E_DATA/evil"
api POST "/v1/jobs/$tid/cancel"
check "cancel a queued job → 202" eq "$last_status" 202
check "queued job is cancelled at once" eq "$(jf .state)" cancelled
api POST "/v1/jobs/$tid/cancel"
check "cancel again is idempotent (202)" eq "$last_status" 202

api GET /v1/nothing-here
check "unknown route → 404 JSON" is_error not_found
api DELETE /v1/jobs
check "wrong method → 405 JSON" is_error method_not_allowed
last_status=$(curl -sS -o "$last_body" -w '%{http_code}' "$E2E_URL/v1/openapi.json")
check "openapi document served" python3 -c "import json; d=json.load(open('$last_body')); assert '/v1/jobs' in d['paths'] and 'Scenario' in d['components']['schemas']"

# Foreign web pages (DNS rebinding, cross-origin fetches) and odd methods.
api GET /v1/models -H "Host: evil.example:$E2E_PORT"
check "forged Host → 421" eq "$last_status" 421
check "421 is a misdirected_request error" is_error misdirected_request
api GET /v1/models -H "Host: localhost:$E2E_PORT"
check "Host localhost:port → 200" eq "$last_status" 200
curl -sS -D "$E2E_DIR/headers" -o "$last_body" -H "Authorization: Bearer $E2E_CLIENT_TOKEN" \
  -H 'Origin: https://evil.example' "$E2E_URL/v1/models" >/dev/null
check "foreign Origin → 403" grep -q '^HTTP/1.1 403' "$E2E_DIR/headers"
check "no CORS header for a foreign Origin" bash -c "! grep -qi '^access-control-allow-origin' '$E2E_DIR/headers'"
api GET /v1/models -H "Origin: $E2E_URL"
check "the server's own Origin (the dashboard) → 200" eq "$last_status" 200
for i in 1 2 3; do api "ODD$i$(printf 'X%.0s' $(seq 300))" /healthz; done
check "odd method → 405" eq "$last_status" 405
last_status=$(curl -sS -o "$last_body" -w '%{http_code}' "$E2E_URL/metrics")
check "metrics in Prometheus text" grep -q '^aerosph_jobs{state="cancelled"} 1' "$last_body"
check "odd methods share one metrics label" grep -q '^aerosph_http_requests_total{method="other",route="/healthz",status="405"} 3' "$last_body"
check "no odd method name in /metrics" bash -c "! grep -q XXXX '$last_body'"
