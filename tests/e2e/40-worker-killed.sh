# kill -9 the worker mid-job: after the lease expires the job is queued
# again and a second worker completes it (attempts = 2).
. "$(dirname "$0")/lib.sh"
cube_id=$(cat "$E2E_DIR/cube_model_id")

api POST /v1/jobs -H 'Content-Type: application/json' \
  --data-binary "$(small_scenario "$cube_id" "${E2E_FAULT_DURATION_S:-3.0}" 0.5)"
job=$(jf .id)
start_worker victim
check "job runs on the first worker" wait_job "$job" "j['state']=='running' and j['worker_id']=='e2e/victim' and (j['progress'] or {}).get('step',0) > 0" 120
stop_worker victim KILL
check "after the lease expires the job is queued again" wait_job "$job" "j['state']=='queued'" $((E2E_LEASE_S * 4))
check "the requeued job counted one attempt" eq "$(jf .attempts)" 1
start_worker rescuer
check "a second worker completes it" wait_job "$job" "j['state']=='succeeded'" "${E2E_JOB_TIMEOUT_S:-240}"
check "the job took two attempts" eq "$(jf .attempts)" 2
check "the second worker finished it" eq "$(jf .worker_id)" e2e/rescuer
api GET "/v1/jobs/$job/artifacts"
check "the rescued job has result.mcap" jpy 'any(a["name"] == "result.mcap" for a in b)'
stop_worker rescuer
