#!/bin/sh
# Starts rayd serve on a free loopback port and runs the integration test
# against it (Debian's python3 for python3-websockets and -zstandard).
BUILD=${BUILD:-build}
T=$(mktemp -d)
"$BUILD/rayd" serve --port 0 --bind 127.0.0.1 --threads 2 --scene-root tests/service >"$T/out" 2>"$T/err" &
pid=$!
trap 'kill $pid 2>/dev/null; wait $pid 2>/dev/null; rm -rf "$T"' EXIT
i=0
while ! grep -q "listening on" "$T/out" && [ $i -lt 100 ]; do sleep 0.1; i=$((i + 1)); done
url=$(sed -n 's/^listening on \(http:[^ ]*\)\/$/\1/p' "$T/out")
if [ -z "$url" ]; then
	echo "FAIL start: $(cat "$T/err")"
	echo "0 passed, 1 failed"
	exit 1
fi
timeout 120 /usr/bin/python3 tests/service/service_test.py "$url"
rc=$?
kill -INT $pid
i=0
while kill -0 $pid 2>/dev/null && [ $i -lt 50 ]; do sleep 0.1; i=$((i + 1)); done
if kill -0 $pid 2>/dev/null; then
	echo "FAIL clean_stop: still running 5 s after SIGINT"
	echo "0 passed, 1 failed"
	exit 1
fi
exit $rc
