#!/bin/sh
# The include table of STYLE.md: each third-party header is included by the
# one or two files that own it, and data flows one way between stages.
pass=0; fail=0
check() { # NAME PATTERN ALLOWED-FILES...
	name=$1; pat=$2; shift 2
	found=$(grep -rlE "$pat" server | sort | tr '\n' ' ')
	allowed=$(printf '%s\n' "$@" | sort | tr '\n' ' ')
	extra=""
	for f in $found; do
		case " $allowed " in *" $f "*) ;; *) extra="$extra $f" ;; esac
	done
	if [ -z "$extra" ]; then echo "ok $name"; pass=$((pass + 1))
	else echo "FAIL $name: included by$extra"; fail=$((fail + 1)); fi
}
check embree '#include <embree3/' server/render/trace.c server/scene/accel.c
# OpenEXR: encode/ writes frames, scene/ reads environment maps and float
# textures (a loader; the stages never call each other)
check openexr '#include <openexr' server/encode/exr.c server/scene/exr_read.c
check libpng '#include <png\.h>' server/encode/png.c
# cJSON: the scene parser and the service's request handling (a proto/
# module takes the latter when the protocol grows)
check cjson '#include <cjson/' server/scene/scene_json.c server/session/service.c
check microhttpd '#include <microhttpd' server/net/http.c server/net/ws_io.c
check nettle '#include <nettle/' server/net/ws.c
check zstd '#include <zstd' server/encode/zstd.c
check turbojpeg '#include <turbojpeg' server/encode/jpeg.c
check assimp '#include <assimp/' server/scene/model.c
check stb '#include <stb_image' server/scene/texture.c
# stages never include the session layer; only main.c and session/ do
check session_is_top '#include "session/' server/main.c
# data flows scene -> render -> color -> encode; only session/ chains them
check_none() { # NAME PATTERN DIRS...
	name=$1; pat=$2; shift 2
	found=$(grep -rlE "$pat" "$@" | sort | tr '\n' ' ')
	if [ -z "$found" ]; then echo "ok $name"; pass=$((pass + 1))
	else echo "FAIL $name: included by $found"; fail=$((fail + 1)); fi
}
check_none lower_stages_no_color '#include "(color|encode|session|net)/' server/core server/scene server/render
check_none color_no_encode '#include "(encode|render|session|net)/' server/color
check_none encode_no_upper '#include "(render|color|session|net)/' server/encode
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
