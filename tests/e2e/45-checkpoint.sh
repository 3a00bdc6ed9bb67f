# Checkpoints and resume (API.md v1.1), on CPU workers with a checkpoint
# every E2E_CHECKPOINT_S of wall time (this file restarts the server so):
# 1. kill -9 at ~60 %: another worker resumes (first progress past 50 %),
#    attempts = 2, result.mcap holds every snapshot once;
# 2. SIGTERM: checkpoint written, job released, resumed elsewhere;
# 3. a truncated checkpoint: the next worker says so and starts at t = 0.
. "$(dirname "$0")/lib.sh"
cube_id=$(cat "$E2E_DIR/cube_model_id")
duration="${E2E_CHECKPOINT_DURATION_S:-4.0}"
interval=0.25
snapshots=$(python3 -c "print(round($duration / $interval) + 1)")

stop_server TERM
export AEROSPH_CHECKPOINT_INTERVAL_S="${E2E_CHECKPOINT_S:-1}"
start_server
unset AEROSPH_CHECKPOINT_INTERVAL_S

# `watch_events JOB` records the job's SSE stream from now on.
watch_events() {
  curl -sSN -H "Authorization: Bearer $E2E_CLIENT_TOKEN" "$E2E_URL/v1/jobs/$1/events" \
    >"$E2E_DIR/ckpt-events-$1.txt" 2>/dev/null &
  echo $! >"$E2E_DIR/ckpt-sse-$1.pid"
}

# `events_summary JOB` (after the job ended): states, the progress after
# each `running`, and the log lines, as JSON in $last_body.
events_summary() {
  local pid; pid=$(cat "$E2E_DIR/ckpt-sse-$1.pid")
  for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  kill "$pid" 2>/dev/null; wait "$pid" 2>/dev/null
  python3 - "$E2E_DIR/ckpt-events-$1.txt" >"$E2E_DIR/ckpt-summary-$1.json" <<'PY'
import json, sys
events, cur = [], {}
for line in open(sys.argv[1]).read().split("\n"):
    if line == "":
        if "data" in cur: events.append(cur)
        cur = {}
    elif not line.startswith(":"):
        k, _, v = line.partition(":")
        cur[k] = cur.get(k, "") + v.lstrip(" ")
states, runs, logs = [], [], []
for e in events:
    d = json.loads(e["data"])
    if e.get("event") == "state":
        states.append(d["state"])
        if d["state"] == "running": runs.append([])
    elif e.get("event") == "progress" and runs:
        runs[-1].append(d["fraction"])
    elif e.get("event") == "log":
        logs.append(d.get("message", d.get("line", json.dumps(d))))
print(json.dumps({"states": states, "runs": runs, "logs": logs}))
PY
  last_body="$E2E_DIR/ckpt-summary-$1.json"
}

# `result_check JOB`: result.mcap read by the Python mcap reader: one
# /particles message per snapshot time, none twice, none missing.
result_check() {
  curl -sS -o "$E2E_DIR/ckpt-result-$1.mcap" -H "Authorization: Bearer $E2E_CLIENT_TOKEN" \
    "$E2E_URL/v1/jobs/$1/artifacts/result.mcap"
  "$E2E_PY" - "$E2E_DIR/ckpt-result-$1.mcap" "$interval" >"$E2E_DIR/ckpt-mcap-$1.json" <<'PY'
import json, sys
from mcap.reader import make_reader
times, steps, models = [], [], 0
with open(sys.argv[1], "rb") as f:
    for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
        if channel.topic == "/particles": times.append(message.log_time)
        elif channel.topic == "/progress": steps.append(json.loads(message.data)["step"])
        elif channel.topic == "/model": models += 1
iv = float(sys.argv[2]) * 1e9
print(json.dumps({"snapshots": len(times), "distinct": len(set(times)),
  "on_the_grid": all(abs(t / iv - round(t / iv)) < 1e-6 for t in times),
  "in_order": times == sorted(times), "steps_increase": steps == sorted(set(steps)),
  "models": models}))
PY
  last_body="$E2E_DIR/ckpt-mcap-$1.json"
}

has_checkpoint() {
  api GET "/v1/jobs/$1/artifacts"
  jpy 'any(a["name"] == "checkpoints/latest.ckpt" for a in b)'
}

submit() {
  api POST /v1/jobs -H 'Content-Type: application/json' \
    --data-binary "$(small_scenario "$cube_id" "$duration" "$interval")"
  jf .id
}

# 1. kill -9 at ~60 %.
job=$(submit); watch_events "$job"
start_worker ck-victim
check "kill -9: the first worker passes 60 %" wait_job "$job" \
  "j['state']=='running' and (j['progress'] or {}).get('fraction',0) >= 0.6" "${E2E_JOB_TIMEOUT_S:-240}"
check "kill -9: a checkpoint is stored by then" has_checkpoint "$job"
stop_worker ck-victim KILL
check "kill -9: the job is queued again after the lease" wait_job "$job" "j['state']=='queued'" $((E2E_LEASE_S * 4))
start_worker ck-rescuer
check "kill -9: another worker completes it" wait_job "$job" "j['state']=='succeeded'" "${E2E_JOB_TIMEOUT_S:-240}"
check "kill -9: attempts = 2" eq "$(jf .attempts)" 2
check "kill -9: the second worker finished it" eq "$(jf .worker_id)" e2e/ck-rescuer
stop_worker ck-rescuer
events_summary "$job"
check "kill -9: two runs, the second's first progress past 50 %" \
  jpy 'len(b["runs"]) == 2 and b["runs"][1] and b["runs"][1][0] > 0.5'
check "kill -9: progress never fell back more than 10 % after the re-claim" \
  jpy 'min(b["runs"][1]) >= max(b["runs"][0]) - 0.1'
check "kill -9: the job log says it resumed" jpy 'any("resuming from the checkpoint" in l for l in b["logs"])'
result_check "$job"
check "kill -9: result.mcap holds every snapshot once ($snapshots)" \
  jpy "b['snapshots'] == $snapshots and b['distinct'] == $snapshots and b['on_the_grid'] and b['in_order']"
check "kill -9: result.mcap's progress steps and /model once" jpy 'b["steps_increase"] and b["models"] == 1'

# 2. SIGTERM: checkpoint, release, resume.
job=$(submit); watch_events "$job"
start_worker ck-term
check "SIGTERM: the worker passes 40 %" wait_job "$job" \
  "j['state']=='running' and (j['progress'] or {}).get('fraction',0) >= 0.4" "${E2E_JOB_TIMEOUT_S:-240}"
api GET "/v1/jobs/$job"; at=$(jf .progress.fraction)
stop_worker ck-term TERM
check "SIGTERM: the job is released (queued, attempt given back)" wait_job "$job" \
  "j['state']=='queued' and j['attempts']==0" 30
check "SIGTERM: its checkpoint is stored" has_checkpoint "$job"
start_worker ck-after
check "SIGTERM: another worker completes it" wait_job "$job" "j['state']=='succeeded'" "${E2E_JOB_TIMEOUT_S:-240}"
check "SIGTERM: attempts = 1 (the release gave its attempt back)" eq "$(jf .attempts)" 1
stop_worker ck-after
events_summary "$job"
check "SIGTERM: resumed where it stopped (first progress ≥ $at)" \
  jpy "len(b['runs']) == 2 and b['runs'][1] and b['runs'][1][0] >= $at"
result_check "$job"
check "SIGTERM: result.mcap holds every snapshot once" \
  jpy "b['snapshots'] == $snapshots and b['distinct'] == $snapshots and b['on_the_grid']"

# 3. A truncated checkpoint: refused, t = 0, no crash loop.
job=$(submit); watch_events "$job"
start_worker ck-broken
check "truncated: the first worker passes 50 % with a checkpoint" wait_job "$job" \
  "j['state']=='running' and (j['progress'] or {}).get('fraction',0) >= 0.5" "${E2E_JOB_TIMEOUT_S:-240}"
check "truncated: a checkpoint is stored" has_checkpoint "$job"
stop_worker ck-broken KILL
check "truncated: queued again" wait_job "$job" "j['state']=='queued'" $((E2E_LEASE_S * 4))
# Each upload is a new object (`latest.ckpt@<version>`); the newest is the one the row names.
ckpt=$(ls -t "$E2E_DATA/jobs/$job/checkpoints/"latest.ckpt@* | head -1)
size=$(stat -c %s "$ckpt")
truncate -s $((size / 2)) "$ckpt"
start_worker ck-fallback
# The whole job again from t = 0: twice the time of the others.
check "truncated: another worker completes it" wait_job "$job" "j['state']=='succeeded'" $((2 * ${E2E_JOB_TIMEOUT_S:-240}))
check "truncated: attempts = 2" eq "$(jf .attempts)" 2
stop_worker ck-fallback
events_summary "$job"
check "truncated: the job log says the checkpoint was refused and why" \
  jpy 'any("checkpoint refused" in l and ("truncated" in l or "checksum" in l) and "t = 0" in l for l in b["logs"])'
# (Its first beats may show the claimed checkpoint's progress until the
# worker has read the file.)
check "truncated: the second run started again from 0" jpy 'len(b["runs"]) == 2 and b["runs"][1] and min(b["runs"][1]) < 0.1'
result_check "$job"
check "truncated: result.mcap holds every snapshot once" \
  jpy "b['snapshots'] == $snapshots and b['distinct'] == $snapshots and b['on_the_grid']"

# The later files get the server as run.sh started it.
stop_server TERM
start_server
