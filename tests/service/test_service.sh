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
timeout 120 /usr/bin/python3 tests/service/service_test.py "$url" | tee "$T/py"
rc=$?
# display settings, HDR10 metadata, overlay, resolution scale, lights, EXR
timeout 200 /usr/bin/python3 tests/service/display_test.py "$url" | tee "$T/py2" || rc=1
# the scene listing's space and EV100, the scene's render section, the
# final flag, done and pause
timeout 120 /usr/bin/python3 tests/service/session_test.py "$url" | tee "$T/session" || rc=1
# the error codes: the sources, PROTOCOL.md and error.json agree (static)
timeout 60 /usr/bin/python3 tests/service/codes_test.py "$url" | tee "$T/codes" || rc=1
# a second client library: node's ws
if command -v node >/dev/null && [ -f /usr/share/nodejs/ws/index.js ]; then
	timeout 60 node tests/service/node_client.js "$url" | tee "$T/node" || rc=1
fi
# the scene-size cap: a daemon of --max-triangles 100 refuses the
# 1280-triangle furnace with too_large and keeps serving the Cornell box
"$BUILD/rayd" serve --port 0 --bind 127.0.0.1 --threads 1 --max-triangles 100 >"$T/out2" 2>"$T/err2" &
pid2=$!
i=0
while ! grep -q "listening on" "$T/out2" && [ $i -lt 100 ]; do sleep 0.1; i=$((i + 1)); done
url2=$(sed -n 's/^listening on \(http:[^ ]*\)\/$/\1/p' "$T/out2")
big=$(curl -s -X POST -d '{"scene":"builtin:furnace","width":8,"height":8}' "$url2/api/v1/sessions")
small=$(curl -s -o /dev/null -w '%{http_code}' -X POST -d '{"scene":"builtin:cornell","width":8,"height":8}' "$url2/api/v1/sessions")
kill $pid2 2>/dev/null; wait $pid2 2>/dev/null
if echo "$big" | grep -q '"code":"too_large"' && [ "$small" = 201 ]; then
	echo "ok scene_triangle_cap"; echo "1 passed, 0 failed" >"$T/cap"
else
	echo "FAIL scene_triangle_cap: $big / $small"; echo "0 passed, 1 failed" >"$T/cap"
fi
# access and limits: a daemon with a server token, --max-sessions 2 and a
# scene root the test fills (files, and symlinks out of it)
mkdir -p "$T/scenes/root"
"$BUILD/rayd" serve --port 0 --bind 127.0.0.1 --threads 1 --max-sessions 2 \
	--server-token s3cret-token --scene-root "$T/scenes/root" >"$T/out3" 2>"$T/err3" &
pid3=$!
i=0
while ! grep -q "listening on" "$T/out3" && [ $i -lt 100 ]; do sleep 0.1; i=$((i + 1)); done
url3=$(sed -n 's/^listening on \(http:[^ ]*\)\/$/\1/p' "$T/out3")
timeout 60 /usr/bin/python3 tests/service/access_test.py "$url3" "$T/scenes/root" s3cret-token | tee "$T/access"
# the files scene files name (models, side files, textures, environment
# maps) stay under the same root
timeout 120 /usr/bin/python3 tests/service/confine_test.py "$url3" "$T/scenes/root" s3cret-token | tee "$T/confine"
kill $pid3 2>/dev/null; wait $pid3 2>/dev/null
# an empty server token is a usage error (exit 2) at the start: it would
# let anyone in (a daemon that starts anyway is stopped after 5 s)
timeout 5 "$BUILD/rayd" serve --port 0 --bind 127.0.0.1 --server-token "" >/dev/null 2>"$T/err4"
if [ $? -eq 2 ] && grep -q -- "--server-token" "$T/err4"; then
	echo "ok empty_server_token_refused"; echo "1 passed, 0 failed" >"$T/empty"
else
	echo "FAIL empty_server_token_refused: $(cat "$T/err4")"; echo "0 passed, 1 failed" >"$T/empty"
fi
# one summary line for tests/run.sh: the sum of both clients' checks
p=0; f=0
for l in $(cat "$T/py" "$T/py2" "$T/session" "$T/codes" "$T/access" "$T/confine" "$T/empty" "$T/node" "$T/cap" 2>/dev/null | grep -E '^[0-9]+ passed, [0-9]+ failed' | sed -E 's/^([0-9]+) passed, ([0-9]+) failed.*/\1:\2/'); do
	p=$((p + ${l%%:*})); f=$((f + ${l##*:}))
done
grep -q ' passed, ' "$T/py" || f=$((f + 1)) # the Python client died before its summary
grep -q ' passed, ' "$T/py2" || f=$((f + 1))
grep -q ' passed, ' "$T/session" || f=$((f + 1))
grep -q ' passed, ' "$T/codes" || f=$((f + 1))
grep -q ' passed, ' "$T/access" || f=$((f + 1))
grep -q ' passed, ' "$T/confine" || f=$((f + 1))
echo "$p passed, $f failed"
[ "$f" -eq 0 ] || rc=1
kill -INT $pid
i=0
while kill -0 $pid 2>/dev/null && [ $i -lt 50 ]; do sleep 0.1; i=$((i + 1)); done
if kill -0 $pid 2>/dev/null; then
	echo "FAIL clean_stop: still running 5 s after SIGINT"
	echo "0 passed, 1 failed"
	exit 1
fi
exit $rc
