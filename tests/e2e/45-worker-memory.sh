# A worker whose memory is too small for a job (--memory-limit forces it
# small) fails it permanently before laying it out: one attempt, state
# failed, the error naming the memory.
. "$(dirname "$0")/lib.sh"
cube_id=$(cat "$E2E_DIR/cube_model_id")

api POST /v1/jobs -H 'Content-Type: application/json' \
  --data-binary "$(small_scenario "$cube_id" 1.0 0.5)"
job=$(jf .id)
check "the job is accepted (the fleet's workers hold it)" eq "$last_status" 201
"$AEROSPH_WORKER_BIN" --server "$E2E_URL" --token "$E2E_WORKER_TOKEN" --backend cpu \
  --work-dir "$E2E_DIR/work-small" --worker-id e2e/small --memory-limit 1000000 --once \
  >>"$E2E_DIR/worker-small.log" 2>&1
status=$?
check "the --once worker exits non-zero for the failed job" eq "$([ "$status" -ne 0 ] && echo yes)" yes
check "the job failed on its first attempt" wait_job "$job" "j['state']=='failed' and j['attempts']==1" 30
check "the error names the memory and the worker's free memory" jpy \
  '"of host memory" in b["error"] and "1.0 MB free" in b["error"] and "--memory-limit" in b["error"]'
check "the worker never laid it out" jpy '(b["progress"] or {}).get("step", 0) == 0'
