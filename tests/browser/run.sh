#!/usr/bin/env bash
# Browser test of the dashboard: starts a real server with one embedded
# worker, drives Debian's Chromium (headless) with playwright-core through
# the dashboard — upload the cube, submit a small job, watch it run and
# succeed, see a slice image — and saves screenshots under tests/out/.
#
# Installs what it needs when missing: Debian's `chromium` (apt-get) and
# `playwright-core` (npm, into tests/browser/node_modules). Builds the
# release binaries unless AEROSPH_SERVER_BIN / AEROSPH_WORKER_BIN point at
# existing ones.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="$root/tests/out"
mkdir -p "$out"

if [ ! -x /usr/bin/chromium ]; then
  echo "browser test: installing Debian chromium" >&2
  sudo_cmd=""
  if [ "$(id -u)" != 0 ]; then sudo_cmd="sudo"; fi
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq chromium >/dev/null
fi

if [ ! -d "$here/node_modules/playwright-core" ]; then
  echo "browser test: installing playwright-core" >&2
  # playwright-core never downloads a browser; it drives /usr/bin/chromium.
  (cd "$here" && npm install --no-audit --no-fund --silent)
fi

target="${CARGO_TARGET_DIR:-$root/target}"
server_bin="${AEROSPH_SERVER_BIN:-}"
worker_bin="${AEROSPH_WORKER_BIN:-}"
if [ -z "$server_bin" ] || [ -z "$worker_bin" ]; then
  echo "browser test: building release binaries" >&2
  (cd "$root" && cargo build --release -q -p aerosph-server -p aerosph-worker)
  server_bin="${server_bin:-$target/release/aerosph-server}"
  worker_bin="${worker_bin:-$target/release/aerosph-worker}"
fi

export AEROSPH_SERVER_BIN="$server_bin" AEROSPH_WORKER_BIN="$worker_bin" AEROSPH_TEST_OUT="$out"
exec node "$here/dashboard.test.mjs"
