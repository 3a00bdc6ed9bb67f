#!/usr/bin/env bash
# A throw-away local Postgres cluster for the tests (initdb + pg_ctl from
# the distribution's postgresql package, in a temp folder, on a free
# loopback port, trust authentication, never a system service).
#   tests/pg.sh start DIR   prints the URL of a cluster in DIR (created if
#                           needed): postgres://aerosph@127.0.0.1:PORT/postgres
#   tests/pg.sh stop DIR    stops it (the folder is the caller's to remove)
# Installs the package with apt-get when no initdb is found; with CI=true a
# cluster that cannot be started is an error (exit 1), elsewhere exit 77
# (the caller prints SKIPPED).
set -euo pipefail

cmd="${1:?usage: tests/pg.sh start|stop DIR}"
dir="${2:?usage: tests/pg.sh start|stop DIR}"

unavailable() {
  echo "tests/pg.sh: $*" >&2
  if [ "${CI:-}" = "true" ]; then exit 1; fi
  exit 77
}

find_bin() {
  local d
  for d in "${PG_BIN:-}" /usr/lib/postgresql/*/bin; do
    if [ -n "$d" ] && [ -x "$d/initdb" ] && [ -x "$d/pg_ctl" ]; then echo "$d"; return 0; fi
  done
  return 1
}

# Postgres refuses to run as root: run its tools as the `postgres` user then.
as_pg() {
  if [ "$(id -u)" = 0 ]; then
    runuser -u postgres -- "$@"
  else
    "$@"
  fi
}

bin=$(find_bin) || {
  if command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
    echo "tests/pg.sh: installing postgresql with apt-get" >&2
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q postgresql >&2 ||
      { apt-get update -q >&2 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q postgresql >&2; } ||
      unavailable "could not install postgresql"
  fi
  bin=$(find_bin) || unavailable "no initdb/pg_ctl (install the postgresql package or set PG_BIN)"
}

case "$cmd" in
  start)
    mkdir -p "$dir"
    if [ "$(id -u)" = 0 ]; then
      id postgres >/dev/null 2>&1 || unavailable "running as root and there is no postgres user"
      chown postgres "$dir"
    fi
    if [ ! -f "$dir/data/PG_VERSION" ]; then
      as_pg "$bin/initdb" -D "$dir/data" -U aerosph --auth=trust -E UTF8 --no-locale >"$dir/initdb.log" 2>&1 ||
        { cat "$dir/initdb.log" >&2; unavailable "initdb failed"; }
    fi
    port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
    # Loopback TCP only (no socket in /var/run); fsync stays on, as in production.
    as_pg "$bin/pg_ctl" -D "$dir/data" -l "$dir/postgres.log" -w -t 60 \
      -o "-c listen_addresses=127.0.0.1 -p $port -k $dir -c max_connections=400" start >&2 ||
      { tail -20 "$dir/postgres.log" >&2; unavailable "pg_ctl start failed"; }
    echo "$port" >"$dir/port"
    echo "postgres://aerosph@127.0.0.1:$port/postgres"
    ;;
  stop)
    if [ -f "$dir/data/postmaster.pid" ]; then
      as_pg "$bin/pg_ctl" -D "$dir/data" -m fast -w stop >&2 || true
    fi
    ;;
  *)
    echo "usage: tests/pg.sh start|stop DIR" >&2
    exit 2
    ;;
esac
