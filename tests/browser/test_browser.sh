#!/usr/bin/env bash
# Headless Chromium tests of the web viewer (clients/web) against a real daemon.
# Run from anywhere; ends with one line "N passed, N failed".
set -u
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$ROOT"
CHROMIUM="${CHROMIUM:-/usr/bin/chromium}"
fail() { echo "test_browser: $*" >&2; echo "0 passed, 1 failed"; exit 1; }

command -v node >/dev/null 2>&1 || fail "node is not installed (apt-get install nodejs npm)"
[ -x "$CHROMIUM" ] || fail "chromium not found at $CHROMIUM (apt-get install chromium, or make deps)"
BUILD="${BUILD:-build}"
case "$BUILD" in /*) ;; *) BUILD="$ROOT/$BUILD" ;; esac
RAYD="$BUILD/rayd"
[ -x "$RAYD" ] || fail "$RAYD is missing (run make all, or set BUILD)"
if [ ! -d tests/browser/node_modules/playwright-core ] || [ ! -d tests/browser/node_modules/zstddec ]; then
  command -v npm >/dev/null 2>&1 || fail "npm is not installed"
  PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --prefix tests/browser --no-audit --no-fund >&2 \
    || fail "npm ci --prefix tests/browser failed"
fi

# the viewer's zstd decoder is zstddec's own file, at the lockfile's version
# (make vendor copies it): a hand edit or a stale copy fails here
VEND=tests/browser/node_modules/zstddec
if ! cmp -s "$VEND/dist/zstddec.mjs" clients/web/vendor/zstddec.mjs ||
   ! cmp -s "$VEND/LICENSE" clients/web/vendor/zstddec.LICENSE; then
  echo "FAIL vendored_zstddec: clients/web/vendor/ differs from zstddec $(sed -n 's/.*"version": "\(.*\)".*/\1/p' "$VEND/package.json" 2>/dev/null) (make vendor)"
  echo "0 passed, 1 failed"
  exit 1
fi
echo "ok vendored_zstddec"

ART="$BUILD/browser"
mkdir -p "$ART"
LOG="$ART/rayd.log"
"$RAYD" serve --port 0 --threads 2 >"$LOG" 2>&1 &
RAYD_PID=$!
trap 'kill "$RAYD_PID" 2>/dev/null; wait "$RAYD_PID" 2>/dev/null' EXIT
URL=""
for _ in $(seq 1 100); do
  URL="$(head -n1 "$LOG" 2>/dev/null | sed -n 's/^listening on \(http:[^ ]*\).*/\1/p')"
  [ -n "$URL" ] && break
  kill -0 "$RAYD_PID" 2>/dev/null || break
  sleep 0.1
done
[ -n "$URL" ] || { cat "$LOG" >&2; fail "rayd serve did not print its URL"; }

OUT="$ART/node-test.tap"
RAYD_URL="$URL" CHROMIUM="$CHROMIUM" ARTIFACTS="$ART" RAYD_BIN="$RAYD" \
  timeout 480 node --test --test-concurrency=1 --test-reporter=tap \
    tests/browser/viewer.test.mjs tests/browser/controls.test.mjs tests/browser/scene.test.mjs \
    tests/browser/hdr.test.mjs \
    tests/browser/restart.test.mjs >"$OUT" 2>&1
RC=$?
cat "$OUT"
PASS=$(sed -n 's/^# pass \([0-9]*\)$/\1/p' "$OUT" | tail -n1)
FAILN=$(sed -n 's/^# fail \([0-9]*\)$/\1/p' "$OUT" | tail -n1)
PASS=$((${PASS:-0} + 1)); FAILN=${FAILN:-0} # + the vendored_zstddec check
if [ "$RC" -ne 0 ] && [ "$FAILN" -eq 0 ]; then FAILN=1; fi
echo "$PASS passed, $FAILN failed"
[ "$RC" -eq 0 ] && [ "$FAILN" -eq 0 ]
