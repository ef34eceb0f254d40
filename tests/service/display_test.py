"""Integration test of the display-side and light edits of rayd serve:
display settings (Y_MAX, blue fix, remap), HDR10 metadata, the SDR
overlay upload, resolution scale, regeneration mode, light intensity and
colour in physical units, and frame.exr. A real daemon (argv[1]); every
wait bounded in count and time; nothing asserts wall-clock speed."""
import asyncio
import math
import struct
import time
import zlib

import websockets
import zstandard

from svclib import BASE, FLAG_CLL, FLAG_MDCV, check, http, parse_frame, schema_error, summary

W, H = 64, 48


def png_rgba(w, h, rgba):
    """A minimal 8-bit RGBA PNG (IHDR, one IDAT, IEND), filter 0 rows."""
    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data +
                struct.pack(">I", zlib.crc32(kind + data) & 0xffffffff))
    rows = b"".join(b"\0" + bytes(rgba[y * w * 4:(y + 1) * w * 4]) for y in range(h))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


def png_chunks(data):
    """{type: data} of a PNG's chunks (the last of a type), CRCs checked."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", data[:8]
    out, pos = {}, 8
    while pos + 12 <= len(data):
        (n,) = struct.unpack_from(">I", data, pos)
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        (crc,) = struct.unpack_from(">I", data, pos + 8 + n)
        assert crc == zlib.crc32(kind + body) & 0xffffffff, kind
        out[kind] = body
        pos += 12 + n
    return out


def exr_attrs(data):
    """{name: (type, bytes)} of a single-part EXR's header."""
    assert data[:4] == b"\x76\x2f\x31\x01", data[:4]
    out, pos = {}, 8
    while data[pos] != 0:
        name_end = data.index(b"\0", pos)
        type_end = data.index(b"\0", name_end + 1)
        (size,) = struct.unpack_from("<i", data, type_end + 1)
        out[data[pos:name_end].decode()] = (data[name_end + 1:type_end].decode(),
                                            data[type_end + 5:type_end + 5 + size])
        pos = type_end + 5 + size
    return out


def status(sid, tok):
    return http("GET", "/api/v1/sessions/" + sid, token=tok)[1]


def edit(sid, tok, e):
    return http("POST", "/api/v1/sessions/%s/edits" % sid, e, token=tok)


def wait_seq(sid, tok, seq, done=False):
    d = None
    for _ in range(200):
        d = status(sid, tok)
        if d["edit_seq"] >= seq and (not done or d["done"]):
            return d
        time.sleep(0.05)
    return d


async def frame_after(ws, seq, n=200, spp=0):
    """The first frame whose header reflects edit seq and has at least spp
    samples in every pixel (bounded)."""
    for _ in range(n):
        m = await asyncio.wait_for(ws.recv(), 10)
        if isinstance(m, bytes):
            f = parse_frame(m)
            if f["edit_seq"] >= seq and f["spp_min"] >= spp:
                return f
    return None


def pixels(f):
    return zstandard.ZstdDecompressor().decompress(f["payload"], max_output_size=f["raw_bytes"])


def rgba_at(px, x, y):
    i = 4 * (y * W + x)
    return px[i], px[i + 1], px[i + 2]


st, s1, _ = http("POST", "/api/v1/sessions", {"scene": "builtin:cornell", "width": W, "height": H, "spp": 64})
sid, tok = s1["id"], s1["token"]
# two stops up: the walls well inside the SDR range (a display edit)
st, e0, _ = http("POST", "/api/v1/sessions/%s/edits" % sid, {"type": "exposure", "stops": 2}, token=tok)
wsurl = BASE.replace("http", "ws") + "/api/v1/sessions/%s/stream?token=%s" % (sid, tok)


async def stream_checks():
    # --- display settings keep the samples; Y_MAX reaches the tone scale
    # and the ST 2086 max luminance in the frame header
    async with websockets.connect(wsurl + "&display=hdr10-1000&format=rgb10a2&fps=30",
                                  max_size=None) as ws:
        d0 = wait_seq(sid, tok, e0["edit_seq"], done=True)
        f0 = await frame_after(ws, e0["edit_seq"], spp=64)
        st, e, _ = edit(sid, tok, {"type": "display", "y_max": 4000, "y_min": 0.001})
        f1 = await frame_after(ws, e["edit_seq"])
        d1 = status(sid, tok)
        check("display_y_max_status", st == 202 and d1["y_max"] == 4000 and d1["y_min"] == 0.001, d1)
        check("display_edit_keeps_samples", d1["resets"] == d0["resets"], (d0["resets"], d1["resets"]))
        # mastering defaults follow Y_MAX/Y_MIN: units of 0.0001 cd/m^2
        check("hdr10_mdcv_from_y_max", f0["mdcv_max"] == 1000 * 10000 and f1["mdcv_max"] == 4000 * 10000
              and f1["mdcv_min"] == 10 and f1["mdcv_xy"][0] == 35400, (f0["mdcv_max"], f1["mdcv_max"], f1["mdcv_xy"]))
        # frame.md: the ST 2086 and MaxCLL/MaxFALL fields count only with
        # their flag bits (0 and 1) set
        check("hdr10_frame_flags", all(f["flags"] & (FLAG_MDCV | FLAG_CLL) == FLAG_MDCV | FLAG_CLL
                                       for f in (f0, f1)), (f0["flags"], f1["flags"]))
        # the brightest pixels are brighter on a 4000-nit tone scale
        def top_code(f):
            words = struct.unpack("<%dI" % (W * H), pixels(f))
            return max(max(w & 1023, (w >> 10) & 1023, (w >> 20) & 1023) for w in words)
        check("y_max_brightens_highlights", top_code(f1) > top_code(f0) + 20, (top_code(f0), top_code(f1)))
        check("cll_in_status", d1["hdr10"]["max_cll"] > 0, d1["hdr10"])
        # explicit mastering metadata, then back to the defaults
        st, e, _ = edit(sid, tok, {"type": "hdr10", "max_nits": 600, "min_nits": 0.005,
                                   "primaries": [[0.68, 0.32], [0.265, 0.69], [0.15, 0.06]],
                                   "white": [0.3127, 0.329]})
        f2 = await frame_after(ws, e["edit_seq"])
        check("hdr10_edit_in_header", st == 202 and f2["flags"] & FLAG_MDCV and f2["mdcv_max"] == 6000000
              and f2["mdcv_min"] == 50
              and f2["mdcv_xy"][:2] == (34000, 16000) and f2["mdcv_xy"][6:] == (15635, 16450), f2["mdcv_xy"])
        # the same overridden metadata in an HDR frame.png's mDCv chunk
        # (big-endian: R, G, B, white xy in 0.00002, then max and min
        # luminance in 0.0001 cd/m^2), with cICP 9/16/0/1 beside it
        st, png, _ = http("GET", "/api/v1/sessions/%s/frame.png?display=hdr10-1000" % sid, token=tok, raw=True)
        try:
            ch = png_chunks(png)
            mdcv = struct.unpack(">8HII", ch[b"mDCv"])
            cicp = tuple(ch[b"cICP"])
            depth = ch[b"IHDR"][8]
        except (AssertionError, KeyError, struct.error) as ex:
            mdcv, cicp, depth = repr(ex), None, None
        check("frame_png_mdcv_override", st == 200 and depth == 16 and cicp == (9, 16, 0, 1) and
              mdcv == (34000, 16000, 13250, 34500, 7500, 3000, 15635, 16450, 6000000, 50), (st, depth, cicp, mdcv))
        st, e, _ = edit(sid, tok, {"type": "hdr10", "reset": True})
        f3 = await frame_after(ws, e["edit_seq"])
        check("hdr10_reset", f3["mdcv_max"] == 40000000 and f3["mdcv_xy"][0] == 35400, f3["mdcv_max"])
        st, e, _ = edit(sid, tok, {"type": "display", "y_max": 1000, "y_min": 0.0001})
        e_last = e["edit_seq"]

    # --- SDR: remap to P3 primaries desaturates the red wall in the panel's
    # signal and leaves the white wall; blue fix changes only the status
    async with websockets.connect(wsurl + "&display=sdr-srgb&format=rgba8&fps=30", max_size=None) as ws:
        f0 = await frame_after(ws, e_last)
        # an SDR frame carries no HDR10 metadata, and says so
        check("sdr_frame_no_hdr_flags", f0["flags"] & (FLAG_MDCV | FLAG_CLL) == 0 and f0["mdcv_max"] == 0,
              (f0["flags"], f0["mdcv_max"]))
        st, e, _ = edit(sid, tok, {"type": "display", "display": "sdr-srgb",
                                   "remap": {"primaries": [[0.68, 0.32], [0.265, 0.69], [0.15, 0.06]],
                                             "white": [0.3127, 0.329]}})
        f1 = await frame_after(ws, e["edit_seq"])
        p0, p1 = pixels(f0), pixels(f1)
        # the reddest pixel of the left wall and the brightest neutral one
        red = max(((rgba_at(p0, x, y)[0] - rgba_at(p0, x, y)[1], x, y) for y in range(H) for x in range(W // 4)))
        grey = max(((min(rgba_at(p0, x, y)) - (max(rgba_at(p0, x, y)) - min(rgba_at(p0, x, y))), x, y)
                    for y in range(H) for x in range(W)))
        red0, red1 = rgba_at(p0, red[1], red[2]), rgba_at(p1, red[1], red[2])
        back0, back1 = rgba_at(p0, grey[1], grey[2]), rgba_at(p1, grey[1], grey[2])
        # a Rec.709 red in P3 has G and B above 0 and R below the original
        check("remap_p3_red_wall", red1[0] < red0[0] and red1[1] > red0[1] + 3, (red0, red1))
        check("remap_keeps_white", all(abs(a - b) <= 3 for a, b in zip(back0, back1)), (back0, back1))
        st, e, _ = edit(sid, tok, {"type": "display", "remap": None, "blue_fix": 0.7})
        d = wait_seq(sid, tok, e["edit_seq"])
        check("remap_off_blue_fix_status", d["remap"] is None and abs(d["blue_fix"] - 0.7) < 1e-9, d)
        st, e, _ = edit(sid, tok, {"type": "display", "blue_fix": 0})

        # --- the overlay: an opaque black 8x8 square in the top-left corner
        # makes those pixels black; elsewhere alpha 0 changes nothing (the
        # frames differ only by their dither: 2 codes)
        f0 = await frame_after(ws, e["edit_seq"])
        ov = bytearray(W * H * 4)
        for y in range(8):
            for x in range(8):
                ov[4 * (y * W + x) + 3] = 255
        st, e, _ = http("PUT", "/api/v1/sessions/%s/overlay" % sid, png_rgba(W, H, ov), token=tok)
        f1 = await frame_after(ws, e["edit_seq"] if st == 202 else 1 << 60, 120)
        ok = st == 202 and f1 is not None
        if ok:
            p0, p1 = pixels(f0), pixels(f1)
            corner = [rgba_at(p1, x, y) for y in range(8) for x in range(8)]
            rest = max(abs(p0[i] - p1[i]) for i in range(len(p1)) if (i // 4) % W >= 8 or (i // 4) // W >= 8)
            ok = all(c == (0, 0, 0) for c in corner) and rest <= 2
            check("overlay_black_corner", ok, (corner[:3], rest))
        else:
            check("overlay_black_corner", False, (st, e))
        d = status(sid, tok)
        check("overlay_status", d["overlay"] is True and d["overlay_nits"] == 200, d.get("overlay"))
        st, e, _ = http("PUT", "/api/v1/sessions/%s/overlay" % sid, png_rgba(8, 8, bytes(256)), token=tok)
        check("overlay_wrong_size", st == 400 and e["code"] == "bad_overlay" and not schema_error(e, "error"),
              (st, e, schema_error(e, "error")))
        st, e, _ = http("PUT", "/api/v1/sessions/%s/overlay" % sid, b"not a png", token=tok)
        check("overlay_not_png", st == 400 and e["code"] == "bad_overlay", (st, e))
        st, e, _ = edit(sid, tok, {"type": "overlay", "nits": 300})
        check("overlay_nits", st == 202 and wait_seq(sid, tok, e["edit_seq"])["overlay_nits"] == 300, e)
        st, e, _ = http("DELETE", "/api/v1/sessions/%s/overlay" % sid, token=tok)
        d = wait_seq(sid, tok, e["edit_seq"])
        check("overlay_delete", st == 202 and d["overlay"] is False, d.get("overlay"))

        # --- resolution scale: the render shrinks, frames keep their size,
        # the image stays the same on average
        d0 = status(sid, tok)
        st, e, _ = edit(sid, tok, {"type": "resolution_scale", "scale": 0.5})
        d1 = wait_seq(sid, tok, e["edit_seq"], done=True)
        f1 = await frame_after(ws, e["edit_seq"], spp=64)
        check("resolution_scale_status", d1["render_width"] == W // 2 and d1["render_height"] == H // 2
              and d1["width"] == W and d1["resolution_scale"] == 0.5 and d1["resets"] > d0["resets"], d1)
        m0 = sum(pixels(f0)) / len(pixels(f0))
        m1 = sum(pixels(f1)) / len(pixels(f1))
        check("resolution_scale_frames", f1["w"] == W and f1["h"] == H and abs(m1 - m0) < 0.08 * m0, (m0, m1))
        pr = http("GET", "/api/v1/sessions/%s/probe?x=%d&y=%d" % (sid, W - 1, H - 1), token=tok)
        check("resolution_scale_probe", pr[0] == 200 and pr[1]["samples"] > 0, pr[:2])
        edit(sid, tok, {"type": "resolution_scale", "scale": 1})


asyncio.run(stream_checks())


# --- display edits keep every sample: a session at its spp target does
# not tick again after HDR10, bloom, debug-view and overlay edits (a reset
# would start it over: resets, ticks and spp would move), and frames that
# reflect them have all the samples. Bloom changes the frame, and bloom
# off gives the frame back (it runs on a copy of the mean).
async def keep_checks():
    st, k, _ = http("POST", "/api/v1/sessions", {"scene": "builtin:cornell", "width": 48, "height": 32, "spp": 32})
    kid, ktok = k["id"], k["token"]
    st, e, _ = edit(kid, ktok, {"type": "exposure", "stops": 2})
    d0 = wait_seq(kid, ktok, e["edit_seq"], done=True)
    url = BASE.replace("http", "ws") + "/api/v1/sessions/%s/stream?token=%s&fps=30" % (kid, ktok)
    ov = bytearray(48 * 32 * 4)
    for i in range(0, len(ov), 4):
        ov[i:i + 4] = b"\xff\xff\xff\x40"  # a faint white veil everywhere
    steps = [("hdr10", {"type": "hdr10", "max_nits": 600, "min_nits": 0.01}),
             ("bloom", {"type": "bloom", "intensity": 4}),
             ("bloom_off", {"type": "bloom", "intensity": 0}),
             ("debug_view", {"type": "debug_view", "view": "luminance"}),
             ("debug_view_none", {"type": "debug_view", "view": "none"}),
             ("overlay_nits", {"type": "overlay", "nits": 300}),
             ("overlay_upload", "PUT"), ("overlay_delete", "DELETE"),
             ("hdr10_reset", {"type": "hdr10", "reset": True})]
    frames = {}
    async with websockets.connect(url, max_size=None) as ws:
        frames["before"] = await frame_after(ws, e["edit_seq"], spp=32)
        for name, body in steps:
            if body == "PUT":
                st, a, _ = http("PUT", "/api/v1/sessions/%s/overlay" % kid, png_rgba(48, 32, ov), token=ktok)
            elif body == "DELETE":
                st, a, _ = http("DELETE", "/api/v1/sessions/%s/overlay" % kid, token=ktok)
            else:
                st, a, _ = edit(kid, ktok, body)
            f = await frame_after(ws, a["edit_seq"]) if st == 202 else None
            d = wait_seq(kid, ktok, a["edit_seq"]) if st == 202 else {}
            frames[name] = f
            check("keeps_samples_" + name, f is not None and d.get("resets") == d0["resets"]
                  and d.get("ticks") == d0["ticks"] and d.get("spp") == d0["spp"]
                  and f["spp_min"] == d0["spp"]["min"] and abs(f["spp_mean"] - d0["spp"]["mean"]) < 1e-3,
                  (st, a, f and (f["spp_min"], f["spp_mean"]), d0["spp"], d.get("spp"),
                   (d0["resets"], d.get("resets")), (d0["ticks"], d.get("ticks"))))
    http("DELETE", "/api/v1/sessions/" + kid, token=ktok)

    def diff(fa, fb):
        pa, pb = pixels(fa), pixels(fb)
        changed = sum(1 for i in range(0, len(pa), 4) if max(abs(pa[i + c] - pb[i + c]) for c in range(3)) > 2)
        return changed, sum(pb) - sum(pa)
    ok = all(frames.get(n) for n in ("before", "bloom", "bloom_off"))
    changed, brighter = diff(frames["before"], frames["bloom"]) if ok else (0, 0)
    back, _ = diff(frames["before"], frames["bloom_off"]) if ok else (1, 0)
    # the light spreads: many pixels (beyond the dither's 2 codes) and more
    # light in all; off again, only dither is left
    check("bloom_changes_frame", ok and changed > 48 * 32 // 20 and brighter > 0, (changed, brighter))
    check("bloom_off_restores_frame", ok and back == 0, back)


asyncio.run(keep_checks())


# --- pause stops the ticks (they stay put over a bounded wait, and the
# samples are kept); resume starts them again
st, pz, _ = http("POST", "/api/v1/sessions", {"scene": "builtin:cornell", "width": 32, "height": 32})
pid_, ptok = pz["id"], pz["token"]
for _ in range(100):
    if status(pid_, ptok)["ticks"] > 3:
        break
    time.sleep(0.05)
st, e, _ = edit(pid_, ptok, {"type": "pause"})
p0 = wait_seq(pid_, ptok, e["edit_seq"])
time.sleep(0.6)
p1 = status(pid_, ptok)
check("pause_stops_ticks", st == 202 and p0["paused"] is True and p0["ticks"] > 3 and p1["ticks"] == p0["ticks"]
      and p1["spp"] == p0["spp"] and p1["resets"] == p0["resets"], (p0["ticks"], p1["ticks"], p0["spp"], p1["spp"]))
st, e, _ = edit(pid_, ptok, {"type": "resume"})
p2 = wait_seq(pid_, ptok, e["edit_seq"])
for _ in range(100):
    p3 = status(pid_, ptok)
    if p3["ticks"] > p2["ticks"] + 2:
        break
    time.sleep(0.05)
check("resume_restarts_ticks", st == 202 and p2["paused"] is False and p3["ticks"] > p2["ticks"] + 2
      and p3["spp"]["mean"] > p1["spp"]["mean"] and p3["resets"] == p1["resets"], (p1, p2["ticks"], p3["ticks"]))
http("DELETE", "/api/v1/sessions/" + pid_, token=ptok)

# --- regeneration mode
st, e, _ = edit(sid, tok, {"type": "render", "regen": "sync"})
check("regen_sync", st == 202 and wait_seq(sid, tok, e["edit_seq"])["regen"] == "sync", e)

# --- light intensity in its unit (nits for the Cornell area light) and
# colour in a picker space
sc = http("GET", "/api/v1/sessions/%s/scene" % sid, token=tok)[1]
l0 = sc["lights"][0]
check("light_listing_units", l0["unit"] == "nits" and l0["intensity"] > 0 and
      abs(l0["color"][0] * 0.2126 + l0["color"][1] * 0.7152 + l0["color"][2] * 0.0722 - 1) < 1e-3, l0)
d0 = wait_seq(sid, tok, 0, done=True)
p0 = http("GET", "/api/v1/sessions/%s/probe?x=%d&y=%d" % (sid, W // 2, H - 4), token=tok)[1]
st, e, _ = edit(sid, tok, {"type": "light", "index": 0, "intensity": 2 * l0["intensity"]})
d1 = wait_seq(sid, tok, e["edit_seq"], done=True)
p1 = http("GET", "/api/v1/sessions/%s/probe?x=%d&y=%d" % (sid, W // 2, H - 4), token=tok)[1]
l1 = http("GET", "/api/v1/sessions/%s/scene" % sid, token=tok)[1]["lights"][0]
# the floor under the light, 64 spp: its standard error is a few per cent,
# so 2x within 1.6..2.4 is many sigma wide
ratio = p1["luminance_nits"] / p0["luminance_nits"]
check("light_intensity_doubles", abs(l1["intensity"] / l0["intensity"] - 2) < 1e-3 and 1.6 < ratio < 2.4
      and d1["resets"] > d0["resets"], (l1["intensity"], ratio))
st, e, _ = edit(sid, tok, {"type": "light", "index": 0, "color": [1, 0, 0], "color_space": "rec709"})
wait_seq(sid, tok, e["edit_seq"], done=True)
l2 = http("GET", "/api/v1/sessions/%s/scene" % sid, token=tok)[1]["lights"][0]
p2 = http("GET", "/api/v1/sessions/%s/probe?x=%d&y=%d" % (sid, W // 2, H - 4), token=tok)[1]
check("light_color_red", l2["color"][1] == 0 and l2["color"][2] == 0 and abs(l2["intensity"] - l1["intensity"]) < 1e-3 * l1["intensity"]
      and p2["radiance"][0] > 20 * max(p2["radiance"][1], p2["radiance"][2], 1e-9), (l2, p2["radiance"]))

# --- frame.exr: linear, with the variance and first-hit AOVs
st, exr, hdr = http("GET", "/api/v1/sessions/%s/frame.exr" % sid, token=tok, raw=True)
check("frame_exr", st == 200 and exr[:4] == b"\x76\x2f\x31\x01" and b"albedo.R" in exr and b"variance.G" in exr
      and b"depth.Z" in exr and b"rayd.receipt" in exr and hdr.get("Content-Type") == "image/x-exr", (st, exr[:8]))
st, png, hdr = http("GET", "/api/v1/sessions/%s/frame.png?display=hdr10-1000" % sid, token=tok, raw=True)
check("frame_png_hdr_mdcv", st == 200 and b"mDCv" in png and b"cLLi" in png, st)
# the defaults again after the reset: the display's Rec.2020 primaries,
# D65, Y_MAX 1000 and Y_MIN 0.0001 cd/m^2
try:
    mdcv = struct.unpack(">8HII", png_chunks(png)[b"mDCv"])
except (AssertionError, KeyError, struct.error) as ex:
    mdcv = repr(ex)
check("frame_png_mdcv_defaults", st == 200 and
      mdcv == (35400, 14600, 8500, 39850, 6550, 2300, 15635, 16450, 10000000, 1), mdcv)

# --- frame.exr of a scene rendered in Rec.2020 carries Rec.2020's
# chromaticities (float32: R, G, B, white xy), not Rec.709's
wide = {"rendering_space": "rec2020",
        "materials": {"w": {"type": "lambert", "albedo": [0.5, 0.5, 0.5]}},
        "camera": {"origin": [0, 0, -2], "target": [0, 0, 0], "vfov_deg": 40},
        "shapes": [{"material": "w", "triangles": [[[-1, -1, 0], [1, -1, 0], [0, 1, 0]]]}],
        "lights": [{"type": "quad", "radiance": [1, 1, 1],
                    "quad": [[-1, 1, -1], [1, 1, -1], [1, 1, 0], [-1, 1, 0]]}]}
st, c, _ = http("POST", "/api/v1/sessions", {"scene": wide, "width": 16, "height": 16, "spp": 2})
if st == 201:
    wait_seq(c["id"], c["token"], 0, done=True)
    st, exr, _ = http("GET", "/api/v1/sessions/%s/frame.exr" % c["id"], token=c["token"], raw=True)
    try:
        kind, raw = exr_attrs(exr)["chromaticities"]
        chroma = struct.unpack("<8f", raw) if kind == "chromaticities" else kind
    except (AssertionError, KeyError, ValueError, struct.error) as ex:
        chroma = repr(ex)
    want = (0.708, 0.292, 0.170, 0.797, 0.131, 0.046, 0.3127, 0.3290)
    check("frame_exr_rec2020_chromaticities", st == 200 and not isinstance(chroma, str) and
          all(abs(a - b) < 1e-6 for a, b in zip(chroma, want)), (st, chroma))
    http("DELETE", "/api/v1/sessions/" + c["id"], token=c["token"])
else:
    check("frame_exr_rec2020_chromaticities", False, (st, c))

# --- geometry edits beyond translation: the ceiling light (an emitting
# object) turned over about its centre faces the ceiling, so the floor under
# it darkens; scaled by 0.5 its area and power are a quarter, and the floor
# follows (a wrong light area would bias next-event estimation)
st, g, _ = http("POST", "/api/v1/sessions", {"scene": "builtin:cornell", "width": 32, "height": 32, "spp": 64})
gid, gtok = g["id"], g["token"]


def floor_lum():
    wait_seq(gid, gtok, 0, done=True)
    return sum(http("GET", "/api/v1/sessions/%s/probe?x=%d&y=%d" % (gid, x, 29), token=gtok)[1]["luminance_nits"]
               for x in range(12, 20)) / 8


def light0():
    return http("GET", "/api/v1/sessions/%s/scene" % gid, token=gtok)[1]["lights"][0]


f0, l0 = floor_lum(), light0()
st, e, _ = edit(gid, gtok, {"type": "object", "id": "ceiling_light", "scale": 0.5})
wait_seq(gid, gtok, e["edit_seq"], done=True)
f1, l1 = floor_lum(), light0()
# the light's corner moves toward its centre by half the half-diagonal;
# the floor gets about a quarter (0.15..0.4: near-field geometry and noise)
check("object_scale_quarter", st == 202 and 0.15 < f1 / f0 < 0.4, (st, e, f0, f1))
st, e, _ = edit(gid, gtok, {"type": "object", "id": "ceiling_light", "rotate": {"axis": [1, 0, 0], "degrees": 180}})
wait_seq(gid, gtok, e["edit_seq"], done=True)
f2, l2 = floor_lum(), light0()
check("object_rotate_turns_light", st == 202 and f2 < 0.5 * f1 and abs(l2["position"][1] - l1["position"][1]) < 1e-3,
      (f1, f2, l1["position"], l2["position"]))
st, e, _ = edit(gid, gtok, {"type": "object", "id": "ceiling_light", "rotate": {"axis": [0, 0, 0], "degrees": 30}})
check("object_rotate_zero_axis", st == 400 and e["code"] == "bad_edit", e)
st, e, _ = edit(gid, gtok, {"type": "object", "id": "ceiling_light", "scale": -1})
check("object_scale_negative", st == 400 and e["code"] == "bad_edit", e)
http("DELETE", "/api/v1/sessions/" + gid, token=gtok)

# --- adaptive sampling toward an error target: the same relMSE target
# with and without it; the adaptive session stops tiles at their share of
# the target, so it reaches it with fewer samples a pixel on average
def to_target(adaptive):
    st, a, _ = http("POST", "/api/v1/sessions", {"scene": "builtin:cornell", "width": 48, "height": 32})
    st, e, _ = edit(a["id"], a["token"], {"type": "target", "error": 0.004, "adaptive": adaptive})
    d = wait_seq(a["id"], a["token"], e["edit_seq"])
    fr = 1.0
    for _ in range(600):
        d = status(a["id"], a["token"])
        fr = min(fr, d["active_fraction"])
        if d["done"]:
            break
        time.sleep(0.05)
    http("DELETE", "/api/v1/sessions/" + a["id"], token=a["token"])
    return d, fr
da, fa = to_target(True)
dn, fn = to_target(False)
check("adaptive_fewer_samples", da["done"] and dn["done"] and da["adaptive"] is True and dn["adaptive"] is False
      and fa < 1 and fn == 1 and da["spp"]["mean"] < 0.8 * dn["spp"]["mean"],
      (da["spp"], dn["spp"], fa, fn, da["relmse_estimate"], dn["relmse_estimate"]))
st, e, _ = edit(sid, tok, {"type": "target", "adaptive": "yes"})
check("adaptive_bool", st == 400 and e["code"] == "bad_edit", e)

# --- debug views after tone mapping and the SDR/HDR split: frames are
# RGBA8 sRGB; the split's two halves differ (SDR codes left, PQ codes right)
async def debug_views():
    async with websockets.connect(wsurl + "&display=hdr10-1000&fps=30", max_size=None) as ws:
        st, e, _ = edit(sid, tok, {"type": "debug_view", "view": "split"})
        f = await frame_after(ws, e["edit_seq"])
        px = pixels(f)
        left = sum(px[4 * (y * W + x)] for y in range(H) for x in range(W // 2 - 8, W // 2 - 2))
        right = sum(px[4 * (y * W + x)] for y in range(H) for x in range(W // 2 + 2, W // 2 + 8))
        d = status(sid, tok)
        check("debug_split", f["fmt"] == 1 and f["transfer"] == 13 and d["debug_view"] == "split"
              and left != right, (f["fmt"], f["transfer"], d["debug_view"], left, right))
        st, e, _ = edit(sid, tok, {"type": "debug_view", "view": "luminance-display"})
        f = await frame_after(ws, e["edit_seq"])
        d = status(sid, tok)
        check("debug_luminance_display", f["fmt"] == 1 and d["debug_view"] == "luminance-display", d["debug_view"])
        st, e, _ = edit(sid, tok, {"type": "debug_view", "view": "none"})
        f = await frame_after(ws, e["edit_seq"])
        check("debug_none_back_to_pq", f["transfer"] == 16, f["transfer"])
asyncio.run(debug_views())

# --- a scene far from the origin is rebased at load (stored = world -
# world_offset); clients keep the file's coordinates: the listing shows
# them, camera and light edits take them
far = {"camera": {"origin": [100000.5, 100001, 100003], "target": [100000.5, 100000, 100000], "vfov_deg": 40},
       "materials": {"w": {"type": "lambert", "albedo": [0.5, 0.5, 0.5]}},
       "shapes": [{"material": "w", "quads": [[[99998, 100000, 99998], [99998, 100000, 100002],
                                                [100002, 100000, 100002], [100002, 100000, 99998]]]}],
       "lights": [{"type": "point", "position": [100000.5, 100002, 100000], "intensity_cd": 10}]}
st, fs, _ = http("POST", "/api/v1/sessions", {"scene": far, "width": 16, "height": 16})
sc = http("GET", "/api/v1/sessions/%s/scene" % fs["id"], token=fs["token"])[1] if st == 201 else {}
cam = sc.get("cameras", [{}])[0]
check("far_scene_listing_world", st == 201 and sc["world_offset"][1] != 0 and abs(cam["origin"][0] - 100000.5) < 1e-6
      and abs(sc["lights"][0]["position"][1] - 100002) < 1e-6, (st, sc.get("world_offset"), cam, sc.get("lights")))
st, e, _ = edit(fs["id"], fs["token"], {"type": "camera", "origin": [100000.25, 100001.5, 100003]})
st2, e2, _ = edit(fs["id"], fs["token"], {"type": "light", "index": 0, "position": [100000.75, 100002.5, 100000]})
wait_seq(fs["id"], fs["token"], e2["edit_seq"])
sc = http("GET", "/api/v1/sessions/%s/scene" % fs["id"], token=fs["token"])[1]
check("far_scene_edits_world", abs(sc["cameras"][0]["origin"][0] - 100000.25) < 1e-6
      and abs(sc["cameras"][0]["origin"][1] - 100001.5) < 1e-6
      and abs(sc["lights"][0]["position"][0] - 100000.75) < 1e-6, (sc["cameras"], sc["lights"][0]["position"]))
http("DELETE", "/api/v1/sessions/" + fs["id"], token=fs["token"])

# --- the status summarises tick times and the features simulated
d = status(sid, tok)
check("status_tick_stats", d["tick_ms"]["n"] > 0 and 0 < d["tick_ms"]["p50"] <= d["tick_ms"]["p95"] <= d["tick_ms"]["max"],
      d.get("tick_ms"))
check("status_features", isinstance(d.get("features"), dict) and len(d["features"]) > 3, d.get("features"))

# --- the session record: the create request and the edits applied; made
# again from it, a session has the same camera, lights and settings
st, rec, _ = http("GET", "/api/v1/sessions/%s/record" % sid, token=tok)
types = [e["type"] for e in rec.get("edits", [])]
check("record_lists_edits", st == 200 and rec["create"]["scene"] == "builtin:cornell" and "light" in types
      and "resolution_scale" in types and rec["truncated"] is False, (st, types))
st, s2, _ = http("POST", "/api/v1/sessions", rec["create"])
for e in rec["edits"]:
    st, a2, _ = edit(s2["id"], s2["token"], e)
wait_seq(s2["id"], s2["token"], a2["edit_seq"])
d1, d2 = status(sid, tok), status(s2["id"], s2["token"])
l1 = http("GET", "/api/v1/sessions/%s/scene" % sid, token=tok)[1]
l2 = http("GET", "/api/v1/sessions/%s/scene" % s2["id"], token=s2["token"])[1]
same = [k for k in ("exposure_stops", "regen", "display", "y_max", "blue_fix", "resolution_scale", "max_bounces")
        if d1[k] != d2[k]]
check("record_replays", not same and l1["lights"][0]["intensity"] == l2["lights"][0]["intensity"]
      and l1["lights"][0]["color"] == l2["lights"][0]["color"] and l1["cameras"] == l2["cameras"], same)
http("DELETE", "/api/v1/sessions/" + s2["id"], token=s2["token"])


# --- light shape edits: a spot's cone and its kind, a sphere's radius, a
# sun's angular size, each keeping the light's amount in its unit (cd,
# nits, lux); probes on the floor where the spot reaches and where only a
# wider cone does
shp = {"camera": {"origin": [0, 3, -4], "target": [0, 0, 0], "vfov_deg": 60},
       "materials": {"w": {"type": "lambert", "albedo": [0.6, 0.6, 0.6]}},
       "shapes": [{"material": "w", "triangles": [[[-5, 0, -5], [5, 0, -5], [5, 0, 5]],
                                                  [[-5, 0, -5], [5, 0, 5], [-5, 0, 5]]]}],
       "lights": [{"type": "spot", "position": [0, 2, 0], "direction": [0, -1, 0],
                   "cone_angle_deg": 90, "blend": 0.1, "intensity_cd": 20},
                  {"type": "sphere", "position": [3, 1, 3], "radius": 0.2, "radiance_nits": 5},
                  {"type": "sun", "direction": [0.3, 1, 0.2], "illuminance_lux": 0.01,
                   "angular_diameter_deg": 2},
                  {"type": "point", "position": [-3, 1, 3], "intensity_cd": 0.01}]}
SW, SH = 48, 32


def pixel_of(pt):
    """The pixel (column, row from the top) that sees world point pt."""
    o, t = [0, 3, -4], [0, 0, 0]
    f = [t[k] - o[k] for k in range(3)]
    n = math.sqrt(sum(x * x for x in f))
    f = [x / n for x in f]
    r = [f[1] * 0 - f[2] * 1, f[2] * 0 - f[0] * 0, f[0] * 1 - f[1] * 0]  # f x up
    n = math.sqrt(sum(x * x for x in r))
    r = [x / n for x in r]
    u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]]
    d = [pt[k] - o[k] for k in range(3)]
    z = sum(d[k] * f[k] for k in range(3))
    tn = math.tan(math.radians(30))
    x = sum(d[k] * r[k] for k in range(3)) / z / (tn * SW / SH)
    y = sum(d[k] * u[k] for k in range(3)) / z / tn
    return int((x + 1) * SW / 2), int((1 - y) * SH / 2)


st, ls, _ = http("POST", "/api/v1/sessions", {"scene": shp, "width": SW, "height": SH, "spp": 256})
lid2, ltok2 = ls.get("id"), ls.get("token")
inner_px, mid_px = pixel_of([0.3, 0, 0.3]), pixel_of([1.5, 0, 0])


def lum_at2(px):
    return http("GET", "/api/v1/sessions/%s/probe?x=%d&y=%d" % (lid2, px[0], px[1]), token=ltok2)[1]["luminance_nits"]


def lights2():
    return http("GET", "/api/v1/sessions/%s/scene" % lid2, token=ltok2)[1]["lights"]


wait_seq(lid2, ltok2, 0, done=True)
L0 = lights2()
a0, b0 = lum_at2(inner_px), lum_at2(mid_px)
check("light_shape_listing", st == 201 and abs(L0[0]["cone_angle_deg"] - 90) < 1e-3 and abs(L0[0]["blend"] - 0.1) < 1e-4
      and abs(L0[1]["radius"] - 0.2) < 1e-6 and abs(L0[2]["angular_diameter_deg"] - 2) < 1e-4
      and L0[0]["direction"] == [0, -1, 0] and b0 > 0.2 * a0, (st, L0[:3], a0, b0))
# a 40-degree cone: the point 36.9 degrees off the axis leaves it, the one
# under the spot keeps its light (the spot is a delta light: next-event
# estimation sees it exactly; the bounds are the sphere's and the sun's noise)
st, e, _ = edit(lid2, ltok2, {"type": "light", "index": 0, "cone_angle_deg": 40})
wait_seq(lid2, ltok2, e["edit_seq"], done=True)
L1 = lights2()
a1, b1 = lum_at2(inner_px), lum_at2(mid_px)
check("spot_cone_edit", st == 202 and abs(L1[0]["cone_angle_deg"] - 40) < 1e-3 and abs(L1[0]["blend"] - 0.1) < 1e-4
      and abs(L1[0]["intensity"] - L0[0]["intensity"]) < 1e-6 * L0[0]["intensity"]
      and 0.8 < a1 / a0 < 1.25 and b1 < 0.2 * b0, (st, L1[0], a0, a1, b0, b1))
st, e, _ = edit(lid2, ltok2, {"type": "light", "index": 0, "kind": "point"})
wait_seq(lid2, ltok2, e["edit_seq"], done=True)
L2 = lights2()
b2 = lum_at2(mid_px)
check("spot_to_point", st == 202 and L2[0]["kind"] == "point" and "cone_angle_deg" not in L2[0]
      and abs(L2[0]["intensity"] - L0[0]["intensity"]) < 1e-6 * L0[0]["intensity"] and 0.8 < b2 / b0 < 1.25,
      (st, L2[0], b0, b2))
st, e, _ = edit(lid2, ltok2, {"type": "light", "index": 0, "kind": "spot", "cone_angle_deg": 60, "blend": 0})
wait_seq(lid2, ltok2, e["edit_seq"], done=True)
L3 = lights2()
check("point_to_spot", st == 202 and L3[0]["kind"] == "spot" and abs(L3[0]["cone_angle_deg"] - 60) < 1e-3
      and L3[0]["blend"] < 1e-4 and L3[0]["direction"] == [0, -1, 0], (st, L3[0]))
st, e, _ = edit(lid2, ltok2, {"type": "light", "index": 1, "radius": 0.4})
st2, e2, _ = edit(lid2, ltok2, {"type": "light", "index": 2, "angular_diameter_deg": 4})
wait_seq(lid2, ltok2, e2.get("edit_seq", 0), done=True)
L4 = lights2()
check("sphere_radius_sun_size", st == 202 and st2 == 202 and abs(L4[1]["radius"] - 0.4) < 1e-6
      and abs(L4[1]["intensity"] - L0[1]["intensity"]) < 1e-6 * L0[1]["intensity"]
      and abs(L4[2]["angular_diameter_deg"] - 4) < 1e-4
      and abs(L4[2]["intensity"] - L0[2]["intensity"]) < 1e-4 * L0[2]["intensity"], (st, st2, L4[1:3]))
bad = [{"index": 1, "cone_angle_deg": 30}, {"index": 0, "kind": "sun"}, {"index": 1, "kind": "spot"},
       {"index": 1, "radius": -1}, {"index": 2, "angular_diameter_deg": 0}, {"index": 0, "blend": 2},
       {"index": 3, "kind": "spot"}, {"index": 0, "cone_angle_deg": "wide"}, {"index": 2, "radius": 1}]
codes = [edit(lid2, ltok2, dict(b, type="light"))[1].get("code") for b in bad]
check("light_shape_bad_input", codes == ["bad_edit"] * len(bad), codes)
http("DELETE", "/api/v1/sessions/" + lid2, token=ltok2)


# --- subscriber cap: the ninth stream of a session is refused at the
# upgrade with 503 too_many_subscribers (the default cap is 8)
async def sub_cap():
    conns, refused = [], None
    try:
        for _ in range(8):
            conns.append(await websockets.connect(wsurl + "&fps=1", max_size=None))
        for _ in range(50):
            if status(sid, tok)["subscribers"].__len__() >= 8:
                break
            await asyncio.sleep(0.05)
        try:
            c = await websockets.connect(wsurl + "&fps=1", max_size=None)
            await c.close()
        except Exception as ex:  # InvalidStatus / InvalidStatusCode by version
            refused = str(ex)
    finally:
        for c in conns:
            await c.close()
    return refused
refused = asyncio.run(sub_cap())
check("too_many_subscribers", refused is not None and "503" in refused, refused)

http("DELETE", "/api/v1/sessions/" + sid, token=tok)
st, body, _ = http("GET", "/healthz")
check("still_serving", st == 200)
summary()
