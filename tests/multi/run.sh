#!/usr/bin/env bash
# Two aerosph-server processes on one throw-away Postgres (tests/pg.sh) and
# one shared data folder, with separate aerosph-worker processes:
#   1. 12 workers (6 through each server) racing for 3 jobs: each job is
#      claimed once and succeeds on its first attempt;
#   2. an SSE stream on server B sees a job finished through server A;
#   3. server A killed (kill -9) while clients submit through it: every job
#      it acknowledged (201) is there through server B, and A comes back.
# Prints `N passed, N failed` last; exits non-zero on any failure, 77 when
# no Postgres can be started outside CI (tests/pg.sh).
# Needs AEROSPH_SERVER_BIN and AEROSPH_WORKER_BIN.
set -uo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
: "${AEROSPH_SERVER_BIN:?set AEROSPH_SERVER_BIN}" "${AEROSPH_WORKER_BIN:?set AEROSPH_WORKER_BIN}"
export E2E_DIR="${MULTI_DIR:-$root/tests/out/multi}"
rm -rf "$E2E_DIR"; mkdir -p "$E2E_DIR"
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
export E2E_PORT="$(free_port)"
port_b="$(free_port)"
export E2E_CLIENT_TOKEN="multi-client-$(od -An -N8 -tx8 /dev/urandom | tr -d ' ')"
export E2E_WORKER_TOKEN="multi-worker-$(od -An -N8 -tx8 /dev/urandom | tr -d ' ')"
export E2E_RESULTS="$E2E_DIR/results"
: >"$E2E_RESULTS"
unset AEROSPH_WORKER_TOKEN AEROSPH_CLIENT_TOKEN AEROSPH_DATABASE_URL

# Long leases: nothing here loses a worker, and a loaded machine must not
# reap the curl worker's lease between its claim and its completion.
export E2E_LEASE_S="${E2E_LEASE_S:-30}"
. "$root/tests/e2e/lib.sh"
url_a="$E2E_URL"
url_b="http://127.0.0.1:$port_b"

pg_rc=0
db_url=$("$root/tests/pg.sh" start "$E2E_DIR/pg") || pg_rc=$?
if [ "$pg_rc" -ne 0 ]; then
  echo "no Postgres for the multi-server suite (tests/pg.sh exit $pg_rc)"
  [ "$pg_rc" -eq 77 ] && exit 77
  echo "0 passed, 1 failed"; exit 1
fi

# `on URL command…`: run an lib.sh helper (api, wapi, wait_job) against URL.
on() {
  local saved="$E2E_URL"
  E2E_URL="$1"; shift
  "$@"; local rc=$?
  E2E_URL="$saved"
  return $rc
}

# `serve NAME PORT`: one server process on the shared database and folder.
serve() {
  local name="$1" port="$2" i
  "$AEROSPH_SERVER_BIN" --listen "127.0.0.1:$port" --data-dir "$E2E_DATA" --workers 0 \
    --database-url "$db_url" --client-token "$E2E_CLIENT_TOKEN" \
    --worker-token "$E2E_WORKER_TOKEN" --lease-s "$E2E_LEASE_S" \
    >>"$E2E_DIR/server-$name.log" 2>&1 &
  echo $! >"$E2E_DIR/server-$name.pid"
  for i in $(seq 1 100); do
    curl -fsS "http://127.0.0.1:$port/healthz" >/dev/null 2>&1 && return 0
    sleep 0.1
  done
  echo "server $name did not become healthy; log:" >&2; tail -20 "$E2E_DIR/server-$name.log" >&2
  return 1
}

stop_pid_file() {
  local f="$1" sig="${2:-TERM}" pid
  pid=$(cat "$f" 2>/dev/null) || return 0
  kill "-$sig" "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  rm -f "$f"
}

# `work NAME URL`: a worker process claiming through URL.
work() {
  local name="$1" url="$2"
  "$AEROSPH_WORKER_BIN" --server "$url" --token "$E2E_WORKER_TOKEN" --backend cpu \
    --work-dir "$E2E_DIR/work-$name" --worker-id "multi/$name" >>"$E2E_DIR/worker-$name.log" 2>&1 &
  echo $! >"$E2E_DIR/worker-$name.pid"
}

cleanup() {
  local f
  for f in "$E2E_DIR"/worker-*.pid "$E2E_DIR"/sse-*.pid; do
    [ -f "$f" ] && kill -9 "$(cat "$f")" 2>/dev/null
  done
  for f in "$E2E_DIR"/server-*.pid; do
    [ -f "$f" ] && stop_pid_file "$f" TERM
  done
  "$root/tests/pg.sh" stop "$E2E_DIR/pg" >/dev/null 2>&1
}
trap cleanup EXIT

mkdir -p "$E2E_DATA"
if ! serve a "$E2E_PORT" || ! serve b "$port_b"; then
  echo "0 passed, 1 failed"; exit 1
fi

"$AEROSPH_WORKER_BIN" geometry sample cube --out "$E2E_DIR/cube.stl" >/dev/null 2>&1
on "$url_a" api POST "/v1/models?name=cube" --data-binary "@$E2E_DIR/cube.stl" -H 'Content-Type: model/stl'
check "the cube is stored through A" eq "$last_status" 201
model=$(jf .id)

echo "# 1. twelve workers, three jobs, two servers"
for i in 1 2 3 4 5 6; do work "a$i" "$url_a"; work "b$i" "$url_b"; done
sleep 2  # every worker is long-polling before the jobs exist
jobs=()
for via in "$url_a" "$url_b" "$url_a"; do
  on "$via" api POST /v1/jobs -H 'Content-Type: application/json' --data "$(small_scenario "$model")"
  jobs+=("$(jf .id)")
done
check "three jobs are queued through both servers" eq "${#jobs[@]}" 3
for id in "${jobs[@]}"; do
  check "job $id succeeds" on "$url_b" wait_job "$id" 'j["state"] == "succeeded"' 240
  check "job $id was claimed once (attempts 1)" jpy 'b["attempts"] == 1'
done
claims=$(cat "$E2E_DIR"/server-a.log "$E2E_DIR"/server-b.log | grep -c 'job claimed')
check "three claims in all, over both servers' logs" eq "$claims" 3
owners=$(for id in "${jobs[@]}"; do on "$url_a" api GET "/v1/jobs/$id"; jf .worker_id; done | sort -u | wc -l | tr -d ' ')
check "three different workers ran them" eq "$owners" 3
on "$url_a" api GET "/v1/jobs/${jobs[0]}/artifacts/result.mcap"
check "a result.mcap is served through A" eq "$last_status" 200
for f in "$E2E_DIR"/worker-*.pid; do stop_pid_file "$f" TERM; done

echo "# 2. SSE on B, the job finished through A"
on "$url_a" api POST /v1/jobs -H 'Content-Type: application/json' --data "$(small_scenario "$model")"
sse_job=$(jf .id)
curl -sSN -H "Authorization: Bearer $E2E_CLIENT_TOKEN" "$url_b/v1/jobs/$sse_job/events" \
  >"$E2E_DIR/sse-b.txt" 2>/dev/null &
echo $! >"$E2E_DIR/sse-b.pid"
on "$url_a" wapi POST "/v1/worker/claim?wait_s=5" -H 'Content-Type: application/json' \
  --data '{"worker_id": "multi/curl", "backends": ["cpu"]}'
check "a curl worker claims it through A" eq "$(jf .job.id)" "$sse_job"
lease=$(jf .lease_token)
sleep 1
on "$url_a" wapi POST "/v1/worker/jobs/$sse_job/complete" -H 'Content-Type: application/json' \
  --data "{\"lease_token\": \"$lease\", \"summary\": {\"via\": \"A\"}}"
check "it completes through A" eq "$last_status" 200
# B's stream ends by itself after the terminal state.
for _ in $(seq 1 50); do kill -0 "$(cat "$E2E_DIR/sse-b.pid")" 2>/dev/null || break; sleep 0.1; done
check "B's stream ended after the terminal state" bash -c "! kill -0 $(cat "$E2E_DIR/sse-b.pid") 2>/dev/null"
check "B's stream carried running then succeeded" python3 - "$E2E_DIR/sse-b.txt" <<'PY'
import json, sys
states = [json.loads(l[5:])["state"] for l in open(sys.argv[1]) if l.startswith("data:") and '"state"' in l]
sys.exit(0 if states[-2:] == ["running", "succeeded"] else print("states:", states) or 1)
PY
rm -f "$E2E_DIR/sse-b.pid"

echo "# 3. kill -9 of server A mid-request"
: >"$E2E_DIR/acked"
submitter() {
  local i body code
  for i in $(seq 1 400); do
    body="$E2E_DIR/submit-$1.json"
    code=$(curl -sS -o "$body" -w '%{http_code}' -H "Authorization: Bearer $E2E_CLIENT_TOKEN" \
      -H 'Content-Type: application/json' --data "$(small_scenario "$model")" "$url_a/v1/jobs" 2>/dev/null) || return 0
    [ "$code" = 201 ] && python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["id"])' "$body" >>"$E2E_DIR/acked"
  done
}
pids=()
for s in 1 2 3 4; do submitter "$s" & pids+=($!); done
sleep 1.5
pid_a=$(cat "$E2E_DIR/server-a.pid")
kill -9 "$pid_a"; wait "$pid_a" 2>/dev/null; rm -f "$E2E_DIR/server-a.pid"
for p in "${pids[@]}"; do wait "$p"; done
acked=$(sort -u "$E2E_DIR/acked" | grep -c .)
check "A acknowledged submissions before it was killed ($acked)" test "$acked" -gt 0
missing=0
while read -r id; do
  on "$url_b" api GET "/v1/jobs/$id"
  [ "$last_status" = 200 ] || { missing=$((missing + 1)); echo "    lost: $id ($last_status)"; }
done < <(sort -u "$E2E_DIR/acked")
check "every acknowledged job is there through B" eq "$missing" 0
check "A starts again on the same database" serve a "$E2E_PORT"
on "$url_a" api GET "/v1/jobs?state=queued&limit=1"
check "A answers again" eq "$last_status" 200

passed=$(grep -c '^pass$' "$E2E_RESULTS")
failed=$(grep -c '^fail$' "$E2E_RESULTS")
[ "$failed" -gt 0 ] && echo "# logs are in $E2E_DIR (server-*.log, worker-*.log, pg/postgres.log)"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
