#!/bin/sh
# The rayd command line: help, version, outputs, statistics and exit codes
# for bad input (each bad input: exit 2 and one line naming the file/field).
BUILD=${BUILD:-build}
RAYD="$BUILD/rayd"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0; fail=0
ok() { echo "ok $1"; pass=$((pass + 1)); }
bad() { echo "FAIL $1: $2"; fail=$((fail + 1)); }

# expect_exit NAME CODE NEEDLE -- ARGS: exit status CODE, stderr one line
# containing NEEDLE
expect_exit() {
	name=$1; code=$2; needle=$3; shift 4
	"$RAYD" "$@" >"$T/out" 2>"$T/err"
	rc=$?
	lines=$(wc -l <"$T/err")
	if [ "$rc" -ne "$code" ]; then bad "$name" "exit $rc, wanted $code ($(cat "$T/err"))"
	elif [ "$code" -eq 2 ] && [ "$lines" -ne 1 ]; then bad "$name" "$lines lines on stderr"
	elif ! grep -qF -- "$needle" "$T/err"; then bad "$name" "stderr lacks '$needle': $(cat "$T/err")"
	else ok "$name"; fi
}

"$RAYD" --help >"$T/help" 2>&1 && grep -q "rayd render SCENE" "$T/help" &&
	grep -q -- "--bounces-per-tick" "$T/help" && ok help || bad help "no usage text"
"$RAYD" --version | grep -Eq '^rayd [0-9]+\.[0-9]+\.[0-9]+$' && ok version || bad version "bad version line"

expect_exit width_zero 2 "--width" -- render builtin:cornell --width 0
expect_exit width_huge 2 "--width" -- render builtin:cornell --width 100000
expect_exit spp_text 2 "--spp" -- render builtin:cornell --spp many
expect_exit unknown_option 2 "unknown option --fast" -- render builtin:cornell --fast
expect_exit no_scene 2 "needs a SCENE" -- render
expect_exit bad_out_ext 2 "--out" -- render builtin:cornell --out x.tiff
expect_exit unknown_builtin 2 "builtin:nope" -- render builtin:nope
expect_exit bad_display 2 "--display" -- render builtin:cornell --display hdr9000
expect_exit scrgb_png 2 "write it as .exr" -- render builtin:cornell --display scrgb --out "$T/x.png"
expect_exit res_scale_range 2 "--resolution-scale" -- render builtin:cornell --resolution-scale 2
expect_exit res_scale_aovs 2 "--aovs needs" -- render builtin:cornell --resolution-scale 0.5 --aovs
expect_exit bad_debug_view 2 "--debug-view" -- render builtin:cornell --debug-view xray
expect_exit bad_bloom 2 "--bloom" -- render builtin:cornell --bloom -1
# every debug view writes a PNG of the image's size; bloom changes the PNG
dv_ok=1
for v in luminance luminance-display gamut split; do
	"$RAYD" render builtin:cornell --width 64 --height 48 --spp 2 --quiet --debug-view $v \
		--out "$T/dv.png" 2>"$T/err" &&
		python3 -c "import struct,sys; d=open(sys.argv[1],'rb').read(24); sys.exit(0 if struct.unpack('>II', d[16:24]) == (64, 48) else 1)" "$T/dv.png" || dv_ok=0
done
[ $dv_ok = 1 ] && ok debug_views || bad debug_views "$(cat "$T/err")"
"$RAYD" render builtin:cornell --width 64 --height 48 --spp 4 --quiet --exposure 4 --out "$T/nb.png" &&
	"$RAYD" render builtin:cornell --width 64 --height 48 --spp 4 --quiet --exposure 4 --bloom 1 --out "$T/b.png" &&
	! cmp -s "$T/nb.png" "$T/b.png" && ok bloom_changes_png || bad bloom_changes_png "same bytes"
# a resolution scale renders smaller and writes the output size
if "$RAYD" render builtin:cornell --width 200 --height 100 --spp 2 --resolution-scale 0.5 \
	--quiet --out "$T/rs.png" --stats "$T/rs.json" 2>"$T/err" &&
	python3 -c "import struct,sys; d=open(sys.argv[1],'rb').read(24); sys.exit(0 if struct.unpack('>II', d[16:24]) == (200, 100) else 1)" "$T/rs.png" &&
	grep -q '"width": 100' "$T/rs.json"; then ok resolution_scale
else bad resolution_scale "$(cat "$T/err")"; fi
expect_exit missing_file 2 "$T/missing.json: cannot open" -- render "$T/missing.json"
printf '{\n  "camera": {\n    "origin": [0, 0,\n' >"$T/trunc.json"
expect_exit malformed_file 2 "$T/trunc.json: line" -- render "$T/trunc.json"
cat >"$T/base.json" <<'JSON'
{"materials": {"w": {"type": "lambert", "albedo": [0.5, 0.5, 0.5]}},
 "camera": {"origin": [0, 0, -2], "target": [0, 0, 0], "up": [0, 1, 0], "vfov_deg": 40},
 "shapes": [{"material": "MAT", "triangles": [[[-1, -1, 0], [1, -1, 0], [V, 1, 0]]]}],
 "lights": [{"type": "quad", "radiance": [1, 1, 1], "quad": [[-1, 1, -1], [1, 1, -1], [1, 1, 0], [L, 1, 0]]}]}
JSON
sed 's/MAT/w/; s/V/0/; s/L/-1/' "$T/base.json" >"$T/good.json"
sed 's/MAT/gold/; s/V/0/; s/L/-1/' "$T/base.json" >"$T/mat.json"
sed 's/MAT/w/; s/V/1e999/; s/L/-1/' "$T/base.json" >"$T/nan.json"
expect_exit unknown_material 2 "shapes[0].material: unknown material \"gold\"" -- render "$T/mat.json"
expect_exit nan_vertex 2 "shapes[0].triangles[0][2][0]: not a finite number" -- render "$T/nan.json"
printf '%s\n' '{"materials": {"w": {"type": "lambert"}}, "camera": {"origin": [0,0,-2], "target": [0,0,0], "vfov_deg": 40},' \
	'"shapes": [{"material": "w", "triangles": [[[-1,-1,0],[1,-1,0],[0,1,0]]]}],' \
	'"lights": [{"type": "quad", "radiance": [1,1,1], "quad": [[0,1,0],[1,1,0],[2,1,0],[3,1,0]]}]}' >"$T/zero.json"
expect_exit zero_area_light 2 "lights[0].quad: zero-area light" -- render "$T/zero.json"
mkdir -p "$T/dir.json"
expect_exit directory_as_scene 2 "$T/dir.json" -- render "$T/dir.json"
expect_exit unwritable_output 2 "$T/nodir/x.exr: cannot write" -- render builtin:cornell --width 8 --height 8 --spp 1 --quiet --out "$T/nodir/x.exr"

# A real render: both outputs and the statistics
if "$RAYD" render builtin:cornell --width 32 --height 24 --spp 3 --seed 5 --out "$T/c.exr" \
	--out "$T/c.png" --stats "$T/s.json" 2>"$T/progress"; then
	[ -s "$T/c.exr" ] && [ -s "$T/c.png" ] && ok render_outputs || bad render_outputs "missing file"
	head -c 8 "$T/c.png" | od -An -tx1 | tr -d ' \n' | grep -q '^89504e470d0a1a0a$' &&
		ok png_signature || bad png_signature "not a PNG"
	head -c 4 "$T/c.exr" | od -An -tx1 | tr -d ' \n' | grep -q '^762f3101$' &&
		ok exr_magic || bad exr_magic "not an EXR"
	grep -q "spp" "$T/progress" && ok progress_lines || bad progress_lines "no progress on stderr"
	if python3 - "$T/s.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
for k in ["spp", "seconds", "scene_load_seconds", "rays", "rays_per_second",
          "nan_inf_dropped", "tick_ms", "threads", "seed"]:
    assert k in s, k
assert s["spp"]["min"] == 3 and s["spp"]["mean"] == 3, s["spp"]
assert set(s["rays"]) >= {"camera", "extension", "shadow"}
assert s["rays"]["camera"] == 32 * 24 * 3, s["rays"]
assert set(s["tick_ms"]) >= {"min", "median", "p95", "max"}
assert s["tick_ms"]["min"] <= s["tick_ms"]["median"] <= s["tick_ms"]["p95"] <= s["tick_ms"]["max"]
assert s["seed"] == 5 and s["nan_inf_dropped"] == 0
assert s["features"]["lobes"] == ["diffuse"] and s["features"]["kernel"] == "flat_lambert"
assert s["rays_per_second"] > 0
PY
	then ok stats_json; else bad stats_json "keys or values wrong"; fi
else
	bad render_outputs "render failed: $(cat "$T/progress")"
fi

# The shared description renders like builtin:cornell (same seed: the same
# PNG; EXR headers carry a receipt with the render time, so compare PNGs
# and the receipts' scene hashes)
"$RAYD" render ../shared/scenes/cornell-pcg/scene.json --width 16 --height 16 --spp 2 --quiet --out "$T/f.png" --out "$T/f.exr" &&
	"$RAYD" render builtin:cornell --width 16 --height 16 --spp 2 --quiet --out "$T/b.png" --out "$T/b.exr" &&
	cmp -s "$T/f.png" "$T/b.png" &&
	[ "$(grep -ao 'scene_hash": "[0-9a-f]*' "$T/f.exr")" = "$(grep -ao 'scene_hash": "[0-9a-f]*' "$T/b.exr")" ] &&
	ok shared_file_equals_builtin || bad shared_file_equals_builtin "images differ"

# --spectral: the reference tracer writes the same outputs, its receipt
# and statistics say so; flags it does not take are refused
"$RAYD" render builtin:cornell --spectral --width 16 --height 16 --spp 4 --quiet --out "$T/s.exr" \
	--out "$T/s.png" --stats "$T/s.json" &&
	grep -aq '"mode": "spectral"' "$T/s.exr" && grep -q '"spp": 4,' "$T/s.json" && [ -s "$T/s.png" ] &&
	ok spectral_render || bad spectral_render "$(cat "$T/s.json" 2>/dev/null)"
# --target-error: the render stops once its relMSE estimate is at most the
# target, adaptive sampling takes tiles out (active fraction below 1), and
# a run stopped by --spp first predicts the time to the target from its
# measured rate (relMSE ~ 1/t: seconds x (estimate / target - 1))
if "$RAYD" render builtin:cornell --width 32 --height 32 --target-error 0.004 --threads 1 \
	--quiet --out "$T/te.exr" --stats "$T/te.json" 2>"$T/err" &&
	"$RAYD" render builtin:cornell --width 32 --height 32 --spp 16 --target-error 0.001 \
	--threads 1 --quiet --out "$T/te2.exr" --stats "$T/te2.json" 2>>"$T/err" &&
	python3 - "$T/te.json" "$T/te2.json" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
ok = (a["target_error"] == 0.004 and a["adaptive"] is True and
      0 < a["relmse_estimate"] <= 0.004 and a["spp"]["min"] >= 16 and
      a["adaptive_active_fraction"] < 1 and a["predicted_seconds_to_target"] == 0)
want = b["seconds"] * (b["relmse_estimate"] / 0.001 - 1)
ok = ok and b["spp"]["min"] == 16 and b["relmse_estimate"] > 0.001 and \
     abs(b["predicted_seconds_to_target"] - want) <= 1e-3 * want + 1e-6
if not ok:
    print(a, b, want)
sys.exit(0 if ok else 1)
PY
then ok target_error; else bad target_error "$(cat "$T/err")"; fi
expect_exit spectral_target_error 2 "--spectral takes" -- render builtin:cornell --spectral --target-error 0.1 --quiet --out "$T/x.exr"

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
