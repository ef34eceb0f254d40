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
sed 's/MAT/w/; s/V/0/; s/L/-1/; s/"vfov_deg": 40/"vfov_deg": 40, "near_clip": -1/' "$T/base.json" >"$T/clip.json"
expect_exit negative_near_clip 2 "camera.near_clip: must be in [0, 1e30)" -- render "$T/clip.json"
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

# Bounces a tick: sync renders take every path of a pass to its end in one
# tick by default (64 bounces a tick; a chunk stops once its paths end, so
# 4 spp is 4 ticks), continuous ones advance 1; the flag overrides both, and
# the image does not depend on it
if "$RAYD" render builtin:cornell --width 16 --height 16 --spp 4 --quiet --out "$T/b64.png" \
	--stats "$T/b64.json" &&
	"$RAYD" render builtin:cornell --width 16 --height 16 --spp 4 --quiet --out "$T/b1.png" \
	--stats "$T/b1.json" --bounces-per-tick 1 &&
	"$RAYD" render builtin:cornell --width 16 --height 16 --spp 4 --quiet --out "$T/bc.png" \
	--stats "$T/bc.json" --regen continuous &&
	cmp -s "$T/b64.png" "$T/b1.png" &&
	python3 - "$T/b64.json" "$T/b1.json" "$T/bc.json" <<'PY'
import json, sys
a, b, c = (json.load(open(p)) for p in sys.argv[1:4])
assert a["bounces_per_tick"] == 64 and a["ticks"] == 4, (a["bounces_per_tick"], a["ticks"])
assert b["bounces_per_tick"] == 1 and b["ticks"] > 8, (b["bounces_per_tick"], b["ticks"])
assert c["bounces_per_tick"] == 1 and c["regen"] == "continuous"
PY
then ok bounces_per_tick_default; else bad bounces_per_tick_default "see $T/b64.json, $T/b1.json"; fi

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


# A small PNG reader (8/16-bit RGB/RGBA, every filter; chunk CRCs checked)
# for the tests below: prints nothing, defines read_png(path)
cat >"$T/png.py" <<'PY'
import struct, zlib
def read_png(path):
    d = open(path, "rb").read()
    assert d[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, chunks = 8, b"", {}
    while pos < len(d):
        n, = struct.unpack(">I", d[pos:pos + 4])
        kind, body = d[pos + 4:pos + 8], d[pos + 8:pos + 8 + n]
        assert struct.unpack(">I", d[pos + 8 + n:pos + 12 + n])[0] == zlib.crc32(kind + body) & 0xffffffff
        pos += 12 + n
        if kind == b"IDAT":
            idat += body
        else:
            chunks[kind] = body
    w, h, depth, ctype = struct.unpack(">IIBB", chunks[b"IHDR"][:10])
    ch = {2: 3, 6: 4}[ctype]
    bpp, stride = ch * depth // 8, w * ch * depth // 8
    raw, rows, prev, i = zlib.decompress(idat), [], bytearray(stride), 0
    for _ in range(h):
        f, line = raw[i], bytearray(raw[i + 1:i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b, c = prev[x], (prev[x - bpp] if x >= bpp else 0)
            if f == 1: line[x] = (line[x] + a) & 255
            elif f == 2: line[x] = (line[x] + b) & 255
            elif f == 3: line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                q = a + b - c
                pa, pb, pc = abs(q - a), abs(q - b), abs(q - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    def px(x, y):
        r = rows[y]
        if depth == 8:
            return tuple(r[x * ch:(x + 1) * ch])
        return tuple(struct.unpack(">H", r[2 * (x * ch + k):2 * (x * ch + k) + 2])[0] for k in range(ch))
    return w, h, depth, ctype, chunks, px
PY

# rayd render without --display writes the sdr-srgb PNG: the same bytes as
# --display sdr-srgb (same seed), not those of sdr-rec709; 8-bit RGB with
# the sRGB cICP (1, 13, 0, 1)
if "$RAYD" render builtin:cornell --width 32 --height 24 --spp 2 --seed 3 --quiet --out "$T/dd.png" 2>"$T/err" &&
	"$RAYD" render builtin:cornell --width 32 --height 24 --spp 2 --seed 3 --quiet --display sdr-srgb --out "$T/ds.png" 2>>"$T/err" &&
	"$RAYD" render builtin:cornell --width 32 --height 24 --spp 2 --seed 3 --quiet --display sdr-rec709 --out "$T/d7.png" 2>>"$T/err" &&
	cmp -s "$T/dd.png" "$T/ds.png" && ! cmp -s "$T/dd.png" "$T/d7.png" &&
	python3 - "$T/png.py" "$T/dd.png" <<'PY'
import sys
exec(open(sys.argv[1]).read())
w, h, depth, ctype, chunks, px = read_png(sys.argv[2])
sys.exit(0 if (w, h, depth, ctype) == (32, 24, 8, 2) and tuple(chunks[b"cICP"]) == (1, 13, 0, 1) else 1)
PY
then ok default_display_is_sdr_srgb; else bad default_display_is_sdr_srgb "PNGs differ or not sRGB $(cat "$T/err")"; fi

# The EXR's chromaticities are the rendering space's: ACES AP1 with the
# ACES white for an acescg scene, Rec.709 for the same scene in rec709
sed 's/MAT/w/; s/V/0/; s/L/-1/; s/^{/{"rendering_space": "acescg", /' "$T/base.json" >"$T/cg.json"
if "$RAYD" render "$T/cg.json" --width 8 --height 8 --spp 1 --quiet --out "$T/cg.exr" 2>"$T/err" &&
	"$RAYD" render "$T/good.json" --width 8 --height 8 --spp 1 --quiet --out "$T/709.exr" 2>>"$T/err" &&
	python3 - "$T/cg.exr" "$T/709.exr" <<'PY'
import struct, sys
def chroma(path):
    d = open(path, "rb").read()
    assert d[:4] == b"\x76\x2f\x31\x01"
    pos = 8
    while d[pos] != 0:
        a = d.index(b"\0", pos); b = d.index(b"\0", a + 1)
        size, = struct.unpack_from("<i", d, b + 1)
        if d[pos:a] == b"chromaticities" and d[a + 1:b] == b"chromaticities":
            return struct.unpack_from("<8f", d, b + 5)
        pos = b + 5 + size
    return None
ap1 = (0.713, 0.293, 0.165, 0.830, 0.128, 0.044, 0.32168, 0.33767)
rec709 = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290)
got = chroma(sys.argv[1]), chroma(sys.argv[2])
good = all(g is not None and all(abs(x - y) < 1e-6 for x, y in zip(g, want))
           for g, want in zip(got, (ap1, rec709)))
if not good:
    print(got)
sys.exit(0 if good else 1)
PY
then ok exr_acescg_chromaticities; else bad exr_acescg_chromaticities "$(cat "$T/err")"; fi

# The luminance-display debug view of a flat image: a background of 4
# cd/m^2 seen at EV100 0 (display scale 1 / 1.2) is, after the display
# transform, 87.8 cd/m^2 on sdr-srgb (band 10-100, green) and 281 cd/m^2 on
# hdr10-1000 (band 200-400, yellow), while the scene-luminance view shows 4
# (band 1-10, teal). The expected light comes from rayd color and the
# display's EOTF; every pixel above the legend has its band's colour, and
# the legend's cells are the band table (cell k from k * width / 13)
cat >"$T/flat.json" <<'JSON'
{"camera": {"origin": [0, 0, 0], "target": [0, 0, 1], "vfov_deg": 40, "exposure": {"ev100": 0}},
 "materials": {"k": {"type": "lambert", "albedo": [0, 0, 0]}},
 "shapes": [{"material": "k", "triangles": [[[0, 0, -10], [1, 0, -10], [0, 1, -10]]]}],
 "background": {"radiance": [4, 4, 4]}}
JSON
ld_ok=1
for d in sdr-srgb hdr10-1000 scene; do
	if [ $d = scene ]; then view=luminance; disp=sdr-srgb; else view=luminance-display; disp=$d; fi
	"$RAYD" render "$T/flat.json" --width 130 --height 60 --spp 1 --quiet --display $disp \
		--debug-view $view --out "$T/ld.png" 2>"$T/err" || { ld_ok=0; break; }
	if [ $d = scene ]; then nits=4
	else
		sig=$(echo "4 4 4" | "$RAYD" color --from rec709 --display $d --exposure "$(python3 -c 'import math; print(repr(math.log2(1 / 1.2)))')" | cut -d' ' -f1)
		if [ $d = hdr10-1000 ]; then nits=$(echo "$sig" | "$RAYD" color --pq-decode)
		else nits=$(python3 -c "s = $sig; print(100 * (s / 12.92 if s <= 0.04045 else ((s + 0.055) / 1.055) ** 2.4))"); fi
	fi
	python3 - "$T/png.py" "$T/ld.png" "$nits" "$d" <<'PY' || ld_ok=0
import sys
exec(open(sys.argv[1]).read())
nits, name = float(sys.argv[3]), sys.argv[4]
edges = [0.001, 0.01, 0.1, 1, 10, 100, 200, 400, 1000, 2000, 4000, 10000]
rgb = [(0, 0, 0), (64, 0, 96), (0, 0, 200), (0, 110, 255), (0, 170, 170), (0, 190, 0), (160, 230, 0),
       (255, 255, 0), (255, 160, 0), (255, 70, 0), (200, 0, 0), (255, 0, 200), (255, 255, 255)]
band = sum(nits >= e for e in edges)
want_band = {"sdr-srgb": 5, "hdr10-1000": 7, "scene": 4}[name]
# far from the band's edges, so rounding cannot move it
lo, hi = ([0] + edges)[band], (edges + [1e9])[band]
w, h, depth, ctype, chunks, px = read_png(sys.argv[2])
legend = 9  # rd_debugview_legend_height(130, 60): one font row scale
body = {px(x, y)[:3] for y in range(h - legend) for x in range(w)}
cells = []
for k in range(13):
    x0, x1 = k * w // 13, (k + 1) * w // 13
    counts = {}
    for y in range(h - legend, h):
        for x in range(x0, x1):
            counts[px(x, y)[:3]] = counts.get(px(x, y)[:3], 0) + 1
    cells.append(max(counts, key=counts.get))
good = (band == want_band and 1.1 * lo < nits < hi / 1.1 and body == {rgb[band]} and
        cells == rgb and cells[band] == rgb[band] and (w, h, depth) == (130, 60, 8))
if not good:
    print(name, nits, band, body, cells)
sys.exit(0 if good else 1)
PY
done
[ $ld_ok = 1 ] && ok luminance_display_pixels || bad luminance_display_pixels "$(cat "$T/err")"

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
