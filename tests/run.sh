#!/usr/bin/env bash
# Every test of aerosph, the README's test command (and what CI runs):
#   1. installs what the tests need when missing: the Python `mcap` reader,
#      openapi-spec-validator, openapi-python-client and moto's S3 server
#      (PyPI, pinned, into tests/.venv) and the NVRTC wheel (unpacked under .nvrtc/,
#      so the CUDA kernels compile-check without a GPU);
#   2. the formatting and lint gates: cargo fmt --check, and cargo clippy
#      over every target with warnings as errors;
#   3. cargo test --workspace --release, then the server's tests again on a
#      throw-away Postgres cluster (tests/pg.sh, AEROSPH_TEST_DATABASE_URL),
#      aerosph-sph's decomposition
#      tests with its off-by-default `decomp` feature; the release binaries,
#      checking that the worker's build after the server's compiles nothing
#      shared again (tests/one-build.sh);
#   4. the curl end-to-end suite (tests/e2e) against a freshly started
#      server and separate worker processes, then the multi-server suite
#      (tests/multi: two servers on one Postgres);
#   5. the browser test of the dashboard (tests/browser/run.sh); outside CI
#      it may be SKIPPED for a prerequisite it cannot install, and the
#      summary then says so.
# Well under 30 minutes on 2 cores. Exits non-zero if anything failed.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
step() { printf '\n=== %s\n' "$*"; }

step "test dependencies"
venv="$root/tests/.venv"
# The mcap reader, the OpenAPI validator and client generator (pinned: the
# contract test depends on what they accept), and what the generated client imports.
py_pins=(mcap==1.6.0 openapi-spec-validator==0.9.0 openapi-python-client==0.29.1
  httpx==0.28.1 attrs==26.1.0 python-dateutil==2.9.0.post0
  'moto[server]==5.2.5')  # moto_server: the S3-compatible store of server/tests/s3_store.rs
if ! "$venv/bin/python" - "${py_pins[@]}" 2>/dev/null <<'PY'
import sys
from importlib.metadata import version
sys.exit(any(version(n.split("[")[0]) != v for n, v in (p.split("==") for p in sys.argv[1:])))
PY
then
  echo "installing ${py_pins[*]} into tests/.venv"
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check "${py_pins[@]}"
fi
nvrtc_lib="$root/.nvrtc/nvidia/cu13/lib"
if [ ! -e "$nvrtc_lib/libnvrtc.so.13" ]; then
  echo "fetching the NVRTC wheel (nvidia-cuda-nvrtc==13.0.88) into .nvrtc/"
  mkdir -p "$root/.nvrtc/wheel"
  "$venv/bin/pip" download --quiet --disable-pip-version-check --no-deps \
    nvidia-cuda-nvrtc==13.0.88 -d "$root/.nvrtc/wheel"
  "$venv/bin/python" -m zipfile -e "$root/.nvrtc/wheel"/nvidia_cuda_nvrtc-*.whl "$root/.nvrtc"
fi
export LD_LIBRARY_PATH="$nvrtc_lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
ls "$nvrtc_lib"/libnvrtc.so* >/dev/null

status=0
step "cargo fmt --all --check"
cargo fmt --all --check || status=1
step "cargo clippy --workspace --all-targets --features aerosph-sph/decomp -- -D warnings"
cargo clippy --workspace --all-targets --features aerosph-sph/decomp -- -D warnings || status=1

step "cargo test --workspace --release --no-fail-fast"
cargo test --workspace --release --no-fail-fast || status=1
# Exit 77 of tests/pg.sh: no Postgres outside CI (with CI=true it fails).
skipped=""
skip() { skipped="${skipped:+$skipped; }$*"; }
step "the server's tests on Postgres (tests/pg.sh: a throw-away cluster)"
pg_dir="$(mktemp -d)"
trap '"$root/tests/pg.sh" stop "$pg_dir" >/dev/null 2>&1; rm -rf "$pg_dir"' EXIT
pg_rc=0
pg_url=$("$root/tests/pg.sh" start "$pg_dir") || pg_rc=$?
case "$pg_rc" in
  0) AEROSPH_TEST_DATABASE_URL="$pg_url" cargo test --release -p aerosph-server --no-fail-fast || status=1 ;;
  77) skip "the server's Postgres tests: tests/pg.sh could not start Postgres" ;;
  *) status=1 ;;
esac
step "cargo test --release -p aerosph-sph --features decomp --lib --test decomp_equivalence"
cargo test --release -p aerosph-sph --features decomp --no-fail-fast --lib --test decomp_equivalence || status=1

step "release binaries, the server then the worker, as README builds them: one build (tests/one-build.sh)"
"$root/tests/one-build.sh" || status=1
target="${CARGO_TARGET_DIR:-$root/target}"
export AEROSPH_SERVER_BIN="$target/release/aerosph-server"
export AEROSPH_WORKER_BIN="$target/release/aerosph-worker"

step "curl end-to-end suite (tests/e2e)"
E2E_PY="$venv/bin/python" "$root/tests/e2e/run.sh" || status=1

step "multi-server suite (tests/multi: two servers, one Postgres)"
multi=0
"$root/tests/multi/run.sh" || multi=$?
case "$multi" in
  0) ;;
  77) skip "multi-server suite: tests/pg.sh could not start Postgres" ;;
  *) status=1 ;;
esac

step "browser test (tests/browser/run.sh)"
# Exit 77: skipped outside CI for a prerequisite it could not install.
browser=0
"$root/tests/browser/run.sh" || browser=$?
case "$browser" in
  0) ;;
  77) skip "browser test: $(cat "$root/tests/out/browser-skipped.txt" 2>/dev/null || echo 'no reason recorded')" ;;
  *) status=1 ;;
esac

if [ -n "$skipped" ]; then step "SKIPPED: $skipped"; fi
if [ "$status" -eq 0 ]; then step "all tests passed${skipped:+ (but one suite was SKIPPED, above)}"; else step "SOME TESTS FAILED"; fi
exit "$status"
