#!/usr/bin/env bash
# 200 concurrent pollers of GET /v1/jobs/{id} against a fresh release server
# on loopback (not a test: a measurement). Writes the JSON lines to
# bench/results/http-pollers.json; bench/results/http-pollers.md explains them.
# DB=postgres runs the servers on a throw-away Postgres (tests/pg.sh) and
# SERVERS=N (with Postgres) starts N servers on it, sharing one data folder,
# the pollers spread over them; the lines then go to http-pollers-postgres.json.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"
target="${CARGO_TARGET_DIR:-$root/target}"
server_bin="${AEROSPH_SERVER_BIN:-$target/release/aerosph-server}"
worker_bin="${AEROSPH_WORKER_BIN:-$target/release/aerosph-worker}"
pollers_bin="${POLLERS_BIN:-$target/release/examples/http-pollers}"
if [ -z "${AEROSPH_SERVER_BIN:-}" ]; then
  cargo build --release -q -p aerosph-server -p aerosph-worker
  cargo build --release -q -p aerosph-devtools --example http-pollers
fi
db="${DB:-sqlite}"
servers="${SERVERS:-1}"
if [ "$db" != postgres ] && [ "$servers" != 1 ]; then
  echo "SERVERS > 1 needs DB=postgres (SQLite is one server's database)" >&2; exit 2
fi
work="$(mktemp -d)"
chmod 755 "$work"
cleanup() {
  local p
  for p in "$work"/pid-*; do [ -f "$p" ] && kill "$(cat "$p")" 2>/dev/null; done
  [ "$db" = postgres ] && "$root/tests/pg.sh" stop "$work/pg" >/dev/null 2>&1
  rm -rf "$work"
}
trap cleanup EXIT
db_args=()
if [ "$db" = postgres ]; then
  db_args=(--database-url "$("$root/tests/pg.sh" start "$work/pg")")
fi
url_args=()
for n in $(seq 1 "$servers"); do
  port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
  RUST_LOG=warn "$server_bin" --listen "127.0.0.1:$port" --data-dir "$work/data" --workers 0 "${db_args[@]}" &
  echo $! >"$work/pid-$n"
  for _ in $(seq 1 100); do curl -fsS "http://127.0.0.1:$port/healthz" >/dev/null 2>&1 && break; sleep 0.1; done
  url_args+=(--url "http://127.0.0.1:$port")
done
url="${url_args[1]}"
"$worker_bin" geometry sample cube --out "$work/cube.stl" 2>/dev/null
model=$(curl -fsS --data-binary "@$work/cube.stl" -H 'Content-Type: model/stl' "$url/v1/models?name=cube" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
job=$(curl -fsS -H 'Content-Type: application/json' \
  --data "{\"model_id\":\"$model\",\"wind\":{\"speed_m_s\":10,\"direction_deg\":225},\"duration_s\":60}" \
  "$url/v1/jobs" | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
out="$root/bench/results/http-pollers.json"
[ "$db" = postgres ] && out="$root/bench/results/http-pollers-postgres.json"
: >"$out"
for interval in ${INTERVALS:-100 0}; do
  "$pollers_bin" "${url_args[@]}" --job "$job" --pollers "${POLLERS:-200}" \
    --interval-ms "$interval" --seconds "${SECONDS_PER_RUN:-20}" | tee -a "$out"
done
