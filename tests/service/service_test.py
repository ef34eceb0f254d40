"""Integration test of rayd serve: a real daemon on a loopback port, driven
over HTTP (urllib) and WebSocket (python3-websockets), frames decoded with
python3-zstandard. Run by test_service.sh with Debian's /usr/bin/python3.
Every wait is bounded in count and time; nothing asserts wall-clock speed."""
import asyncio
import json
import struct
import sys
import time
import urllib.error
import urllib.request

import websockets
import zstandard

from svclib import BASE, check, http, parse_frame, summary


def pushed(m):
    """A status or event message the stream sends by itself (not an answer)."""
    return json.loads(m).get("type") in ("status", "event")


# --- HTTP ---
st, page, hdr = http("GET", "/", raw=True)
check("root_page", st == 200 and hdr.get("Content-Type", "").startswith("text/html"), st)
st, body, _ = http("GET", "/no/such/file.js")
check("static_404", st == 404 and body.get("code") == "not_found", (st, body))
st, body, hdr = http("GET", "/healthz")
check("healthz", st == 200 and body.get("status") == "ok")
st, body, hdr = http("GET", "/metrics", raw=True)
check("metrics", st == 200 and b"rayd_sessions" in body and hdr.get("Content-Type", "").startswith("text/plain"))

st, s1, _ = http("POST", "/api/v1/sessions", {"scene": "builtin:cornell", "width": 96, "height": 64})
check("create", st == 201 and len(s1.get("token", "")) == 32 and s1.get("width") == 96, (st, s1))
sid, tok = s1["id"], s1["token"]

bad_cases = [
    ("malformed_json", b"{\"scene\": ", 400, "bad_json"),
    ("not_object", b"[1,2]", 400, "bad_json"),
    ("escape_root", {"scene": "../../etc/passwd"}, 400, "bad_scene"),
    ("absolute_path", {"scene": "/etc/passwd"}, 400, "bad_scene"),
    ("unknown_builtin", {"scene": "builtin:nope"}, 400, "bad_scene"),
    ("huge_size", {"scene": "builtin:cornell", "width": 100000}, 400, "bad_request"),
    ("wrong_type", {"scene": "builtin:cornell", "width": "wide"}, 400, "bad_request"),
    ("bad_inline_scene", {"scene": {"camera": {}}}, 400, "bad_scene"),
]
for name, b, want_st, want_code in bad_cases:
    st, body, _ = http("POST", "/api/v1/sessions", b)
    check("create_" + name, st == want_st and isinstance(body, dict) and body.get("code") == want_code
          and body.get("type") == "error", (st, body))

# optional render settings at creation: max_bounces, bounces_per_tick,
# regen and seed, as the render edit takes them (seed at creation only)
def wait_done_of(a):
    d = None
    for _ in range(200):
        d = http("GET", "/api/v1/sessions/" + a["id"], token=a["token"])[1]
        if d["done"]:
            break
        time.sleep(0.05)
    return d


def rendered(body):
    """status, record, 16 probes of a row and the histogram of a session
    made with body and rendered to its spp target, deleted again"""
    st, a, _ = http("POST", "/api/v1/sessions", body)
    if st != 201:
        return st, a, None, None, None
    d = wait_done_of(a)
    rec = http("GET", "/api/v1/sessions/%s/record" % a["id"], token=a["token"])[1]
    row = [http("GET", "/api/v1/sessions/%s/probe?x=%d&y=20" % (a["id"], x), token=a["token"])[1]["radiance"]
           for x in range(8, 24)]
    hg = http("GET", "/api/v1/sessions/%s/histogram" % a["id"], token=a["token"])[1]
    http("DELETE", "/api/v1/sessions/" + a["id"], token=a["token"])
    return st, d, rec, row, hg


base = {"scene": "builtin:cornell", "width": 32, "height": 32, "spp": 4, "regen": "sync"}
st, d, rec, row_a, _ = rendered(dict(base, max_bounces=3, bounces_per_tick=2, seed=4000000000))
check("create_render_settings", st == 201 and d["done"] and d["max_bounces"] == 3 and d["bounces_per_tick"] == 2
      and d["regen"] == "sync" and rec["seed"] == 4000000000 and d["resets"] == 0, (st, d, rec))
# sync passes with one seed repeat the image; another seed changes it
_, _, rec5, row5, _ = rendered(dict(base, seed=5))
_, _, _, row5b, _ = rendered(dict(base, seed=5))
_, _, rec6, row6, _ = rendered(dict(base, seed=6))
check("create_seed_repeats", rec5["seed"] == 5 and row5 == row5b, (rec5["seed"], row5[:2], row5b[:2]))
check("create_seed_differs", rec6["seed"] == 6 and row6 != row5, (row5[:2], row6[:2]))
# max_bounces 0: direct light only, so the ceiling (the light faces down)
# is black; the default 8 bounces light it
_, d0, _, _, h0 = rendered(dict(base, max_bounces=0, spp=8))
_, d8, _, _, h8 = rendered(dict(base, spp=8))
check("create_max_bounces_takes_effect", d0["max_bounces"] == 0 and d8["max_bounces"] == 8
      and h0["black"] > h8["black"] + 32 * 32 // 20, (h0["black"], h8["black"]))
for name, extra in (("max_bounces_string", {"max_bounces": "8"}), ("max_bounces_high", {"max_bounces": 1025}),
                    ("max_bounces_low", {"max_bounces": -2}), ("max_bounces_fraction", {"max_bounces": 2.5}),
                    ("bounces_per_tick_zero", {"bounces_per_tick": 0}), ("bounces_per_tick_high", {"bounces_per_tick": 65}),
                    ("regen_unknown", {"regen": "fast"}), ("regen_number", {"regen": 1}),
                    ("seed_negative", {"seed": -1}), ("seed_fraction", {"seed": 1.5}),
                    ("seed_too_big", {"seed": 4294967296}), ("seed_string", {"seed": "7"}),
                    ("width_fraction", {"width": 10.5}), ("spp_fraction", {"spp": 2.5})):
    st, b, _ = http("POST", "/api/v1/sessions", dict(base, **extra))
    check("create_bad_" + name, st == 400 and isinstance(b, dict) and b.get("code") == "bad_request", (st, b))
    if st == 201:  # not to fill the session table
        http("DELETE", "/api/v1/sessions/" + b["id"], token=b["token"])
st, b, _ = http("GET", "/api/v1/sessions")
check("create_bad_settings_made_nothing", st == 200 and b["sessions"] == [sid], b)

# a body over the 8 MiB cap: 413, and the daemon goes on
st, body, _ = http("POST", "/api/v1/sessions", b"{" + b" " * (9 << 20) + b"}")
check("body_cap_413", st == 413 and body.get("code") == "too_large", (st, body if isinstance(body, dict) else "..."))
# the session cap (8 by default): the ninth answers 503 too_many_sessions
extra = []
for _ in range(12):
    st, b, _ = http("POST", "/api/v1/sessions", {"scene": "builtin:cornell", "width": 16, "height": 16})
    if st == 201:
        extra.append(b)
    else:
        break
check("session_cap", len(extra) == 7 and st == 503 and b.get("code") == "too_many_sessions", (len(extra), st))
for b in extra:
    http("DELETE", "/api/v1/sessions/" + b["id"], token=b["token"])
st, body, _ = http("GET", "/api/v1/sessions/" + sid)
check("no_token_401", st == 401 and body.get("code") == "no_token", (st, body))
st, body, _ = http("GET", "/api/v1/sessions/" + sid, token="0" * 32)
check("bad_token_403", st == 403 and body.get("code") == "bad_token", (st, body))
st, body, _ = http("GET", "/api/v1/sessions/nosuch", token=tok)
check("unknown_session_404", st == 404 and body.get("code") == "session_not_found")
st, body, _ = http("GET", "/nothing/here")
check("unknown_route_404", st == 404 and body.get("code") == "not_found")

# an error answer to a body with an "id" carries it as "ref" (escaped),
# one without has none; accepted edits are unchanged
from svclib import schema_error
edits_path = "/api/v1/sessions/%s/edits" % sid
ref_cases = [("number", 17), ("string", "r-1"), ("quotes", 'a"b\\c\n'), ("unicode", "\u00e9t\u00e9")]
for name, rid in ref_cases:
    st, b, _ = http("POST", edits_path, {"type": "bloom", "intensity": "lots", "id": rid}, token=tok)
    check("http_error_ref_" + name, st == 400 and isinstance(b, dict) and b.get("code") == "bad_edit"
          and b.get("ref") == rid and not schema_error(b, "error"), (st, b, isinstance(b, dict) and schema_error(b, "error")))
st, b, _ = http("POST", edits_path, {"type": "bloom", "intensity": "lots"}, token=tok)
check("http_error_no_id_no_ref", st == 400 and b.get("code") == "bad_edit" and "ref" not in b, b)
st, b, _ = http("POST", edits_path, {"type": "nope", "id": 5}, token=tok)
check("http_error_ref_unknown_type", st == 400 and b.get("ref") == 5, b)
st, b, _ = http("POST", "/api/v1/sessions", {"scene": "builtin:nope", "id": "mk-1"})
check("http_error_ref_create", st == 400 and b.get("code") == "bad_scene" and b.get("ref") == "mk-1", b)
st, b, _ = http("POST", "/api/v1/sessions/nosuch/edits", {"type": "pause", "id": 8}, token=tok)
check("http_error_ref_404", st == 404 and b.get("code") == "session_not_found" and b.get("ref") == 8, b)
st, b, _ = http("POST", edits_path, {"type": "exposure", "stops": 0, "id": 9}, token=tok)
check("http_ok_unchanged", st == 202 and set(b) == {"edit_seq"}, (st, b))

# progress: spp grows
st, a, _ = http("GET", "/api/v1/sessions/" + sid, token=tok)
for _ in range(50):
    time.sleep(0.1)
    st, b, _ = http("GET", "/api/v1/sessions/" + sid, token=tok)
    if b["spp"]["mean"] > a["spp"]["mean"] + 2:
        break
check("spp_grows", b["spp"]["mean"] > a["spp"]["mean"], (a["spp"], b["spp"]))
check("status_keys", all(k in b for k in ("seconds", "rays_per_second", "relmse_estimate",
                                           "nan_inf_dropped", "ticks", "edit_seq", "bloom",
                                           "debug_view", "max_bounces", "bounces_per_tick")), b)

st, png, hdr = http("GET", "/api/v1/sessions/%s/frame.png?display=sdr-srgb" % sid, token=tok, raw=True)
check("frame_png", st == 200 and png[:8] == b"\x89PNG\r\n\x1a\n" and hdr["Content-Type"] == "image/png")
st, png, _ = http("GET", "/api/v1/sessions/%s/frame.png?display=hdr10-1000&token=%s" % (sid, tok), raw=True)
check("frame_png_hdr_query_token", st == 200 and b"cICP" in png[:200], st)
st, pr, _ = http("GET", "/api/v1/sessions/%s/probe?x=48&y=32" % sid, token=tok)
check("probe", st == 200 and pr["samples"] > 0 and len(pr["standard_error"]) == 3, pr)
st, pr, _ = http("GET", "/api/v1/sessions/%s/probe?x=999&y=0" % sid, token=tok)
check("probe_outside", st == 400 and pr.get("code") == "bad_request")
st, sc, _ = http("GET", "/api/v1/sessions/%s/scene" % sid, token=tok)
check("scene_listing", st == 200 and sc["cameras"][0]["id"] == "camera" and sc["triangles"] == 32
      and sc["lights"][0]["kind"] == "rect" and any(m["emits"] for m in sc["materials"]), sc)

# display edits keep the samples, camera edits reset them
st, a, _ = http("GET", "/api/v1/sessions/" + sid, token=tok)
st, e, _ = http("POST", "/api/v1/sessions/%s/edits" % sid, {"type": "exposure", "stops": 1}, token=tok)
check("edit_accepted", st == 202 and e["edit_seq"] >= 1, (st, e))
for _ in range(50):
    time.sleep(0.05)
    st, b, _ = http("GET", "/api/v1/sessions/" + sid, token=tok)
    if b["edit_seq"] >= e["edit_seq"]:
        break
check("exposure_keeps_samples", b["resets"] == a["resets"] and b["spp"]["mean"] >= a["spp"]["mean"], (a, b))
cam = sc["cameras"][0]
st, e2, _ = http("POST", "/api/v1/sessions/%s/edits" % sid,
                 {"type": "camera", "origin": [0.3, 0.3, -0.9], "target": cam["target"]}, token=tok)
for _ in range(50):
    time.sleep(0.05)
    st, c, _ = http("GET", "/api/v1/sessions/" + sid, token=tok)
    if c["edit_seq"] >= e2["edit_seq"]:
        break
check("camera_resets", c["resets"] == b["resets"] + 1, (b["resets"], c["resets"]))
st, e3, _ = http("POST", "/api/v1/sessions/%s/edits" % sid, {"type": "camera", "origin": [1, "x", 0]}, token=tok)
st2, d, _ = http("GET", "/api/v1/sessions/" + sid, token=tok)
check("bad_edit_400", st == 400 and e3.get("code") == "bad_edit" and d["resets"] == c["resets"], (st, e3))

# light and material edits reset the accumulation and change the image
st, lm, _ = http("POST", "/api/v1/sessions", {"scene": "builtin:cornell", "width": 32, "height": 32, "spp": 16})
lid, ltok = lm["id"], lm["token"]
def wait_done(i, t):
    for _ in range(100):
        time.sleep(0.1)
        st, d = http("GET", "/api/v1/sessions/" + i, token=t)[:2]
        if d["done"]:
            return d
    return d
def probe_lum(i, t):
    return http("GET", "/api/v1/sessions/%s/probe?x=16&y=28" % i, token=t)[1]["luminance_nits"]
d0 = wait_done(lid, ltok)
p0 = probe_lum(lid, ltok)
scl = http("GET", "/api/v1/sessions/%s/scene" % lid, token=ltok)[1]
emitter = [m["name"] for m in scl["materials"] if m["emits"]][0]
st, e, _ = http("POST", "/api/v1/sessions/%s/edits" % lid, {"type": "material", "name": emitter, "emission_scale": 2}, token=ltok)
d1 = None
for _ in range(100):
    time.sleep(0.1)
    st, d1 = http("GET", "/api/v1/sessions/" + lid, token=ltok)[:2]
    if d1["edit_seq"] >= e["edit_seq"] and d1["done"]:
        break
p1 = probe_lum(lid, ltok)
check("emission_edit_resets_and_doubles", st == 200 and d1["resets"] == d0["resets"] + 1 and 1.6 < p1 / p0 < 2.4, (p0, p1))
# a geometry edit: the ceiling light (an emitting object) moved down; the
# BVH is rebuilt off the tick path and swapped in, the light's sampling
# moves with it, the floor under it brightens
objs = [o["id"] for o in scl["objects"]]
check("objects_listed", "tall_block" in objs and "ceiling_light" in objs, objs)
d2 = wait_done(lid, ltok)
# the light as the camera sees it: the brightest pixel of the top rows
def lum_at(x, y):
    return http("GET", "/api/v1/sessions/%s/probe?x=%d&y=%d" % (lid, x, y), token=ltok)[1]["luminance_nits"]
bright = max(((lum_at(x, y), x, y) for y in range(0, 8) for x in range(12, 21)))
st, e, _ = http("POST", "/api/v1/sessions/%s/edits" % lid, {"type": "object", "id": "ceiling_light", "translate": [0, -0.25, 0]}, token=ltok)
check("object_edit_accepted", st == 202 and e["edit_seq"] > 0, (st, e))
d3 = None
for _ in range(100):
    time.sleep(0.1)
    d3 = http("GET", "/api/v1/sessions/" + lid, token=ltok)[1]
    if d3["edit_seq"] >= e["edit_seq"] and d3["done"]:
        break
after = lum_at(bright[1], bright[2])
light_y = http("GET", "/api/v1/sessions/%s/scene" % lid, token=ltok)[1]["lights"][0]["position"][1]
# the emitter left that pixel (now the ceiling behind it), and its sampled
# position moved with the geometry
check("object_edit_moves_light", d3["resets"] > d2["resets"] and bright[0] > 1 and after < 0.2 * bright[0]
      and abs(light_y - (0.5478 - 0.25)) < 1e-3, (bright, after, light_y))
st, e, _ = http("POST", "/api/v1/sessions/%s/edits" % lid, {"type": "object", "id": "nope", "translate": [0, 1, 0]}, token=ltok)
check("object_unknown", st == 400 and e["code"] == "bad_edit", e)
st, e, _ = http("POST", "/api/v1/sessions/%s/edits" % lid, {"type": "light", "index": 0, "position": [0, 1, 0]}, token=ltok)
check("area_light_move_refused", st == 400 and e["code"] == "bad_edit", e)
st, e, _ = http("POST", "/api/v1/sessions/%s/edits" % lid, {"type": "light", "index": 0, "scale": 0.5}, token=ltok)
check("light_scale_accepted", st == 202, e)
st, e, _ = http("POST", "/api/v1/sessions/%s/edits" % lid, {"type": "material", "name": "nope", "albedo": [1, 1, 1]}, token=ltok)
check("unknown_material_refused", st == 400 and e["code"] == "bad_edit", e)
# roughness on a Lambert material would change nothing: refused, as the
# scene format refuses it (the built-in box is Lambert but for its light)
lambert = [m["name"] for m in scl["materials"] if not m["emits"]][0]
st, e, _ = http("POST", "/api/v1/sessions/%s/edits" % lid, {"type": "material", "name": lambert, "roughness": 0.3}, token=ltok)
check("roughness_on_lambert_refused", st == 400 and e["code"] == "bad_edit" and "roughness" in e.get("message", e.get("error", "")), e)
http("DELETE", "/api/v1/sessions/" + lid, token=ltok)

# weighted round-robin: a session of weight 3 gets about 3x the ticks of
# one of weight 1 (same size, both rendering; bounds 2..4.5 for noise)
st, wa, _ = http("POST", "/api/v1/sessions", {"scene": "builtin:cornell", "width": 48, "height": 32, "weight": 3})
st, wb, _ = http("POST", "/api/v1/sessions", {"scene": "builtin:cornell", "width": 48, "height": 32})
a0 = http("GET", "/api/v1/sessions/" + wa["id"], token=wa["token"])[1]["ticks"]
b0 = http("GET", "/api/v1/sessions/" + wb["id"], token=wb["token"])[1]["ticks"]
time.sleep(1.0)
a1 = http("GET", "/api/v1/sessions/" + wa["id"], token=wa["token"])[1]
b1 = http("GET", "/api/v1/sessions/" + wb["id"], token=wb["token"])[1]
ratio = (a1["ticks"] - a0) / max(1, b1["ticks"] - b0)
check("weighted_round_robin", a1["weight"] == 3 and 2.0 <= ratio <= 4.5, ratio)
st, e, _ = http("POST", "/api/v1/sessions", {"scene": "builtin:cornell", "weight": 99})
check("weight_range", st == 400 and e["code"] == "bad_request", e)
http("DELETE", "/api/v1/sessions/" + wa["id"], token=wa["token"])
http("DELETE", "/api/v1/sessions/" + wb["id"], token=wb["token"])

# stop targets, history, histogram, resize
st, t1, _ = http("POST", "/api/v1/sessions", {"scene": "builtin:cornell", "width": 48, "height": 32})
tid, ttok = t1["id"], t1["token"]
st, e, _ = http("POST", "/api/v1/sessions/%s/edits" % tid, {"type": "target", "error": 0.05}, token=ttok)
done = None
for _ in range(100):
    time.sleep(0.1)
    st, done = http("GET", "/api/v1/sessions/" + tid, token=ttok)[:2]
    if done["done"]:
        break
check("error_target_stops", done["done"] and 0 < done["relmse_estimate"] <= 0.05 * 1.1, done)
t_a = done["ticks"]
time.sleep(0.3)
st, d2, _ = http("GET", "/api/v1/sessions/" + tid, token=ttok)
check("stopped_means_no_ticks", d2["ticks"] == t_a, (t_a, d2["ticks"]))
st, h, _ = http("GET", "/api/v1/sessions/%s/history" % tid, token=ttok)
check("history", st == 200 and len(h["seconds"]) == len(h["relmse"]) >= 1 and
      all(a <= b for a, b in zip(h["seconds"], h["seconds"][1:])), h)
st, hg, _ = http("GET", "/api/v1/sessions/%s/histogram" % tid, token=ttok)
check("histogram", st == 200 and sum(hg["counts"]) + hg["black"] == 48 * 32 and len(hg["counts"]) == 64, hg)
st, e, _ = http("POST", "/api/v1/sessions/%s/edits" % tid, {"type": "target", "error": 0, "seconds": 0.5}, token=ttok)
st, e, _ = http("POST", "/api/v1/sessions/%s/edits" % tid, {"type": "resize", "width": 40, "height": 24}, token=ttok)
for _ in range(100):
    time.sleep(0.05)
    st, r2, _ = http("GET", "/api/v1/sessions/" + tid, token=ttok)
    if r2["edit_seq"] >= e["edit_seq"]:
        break
check("resize", r2["width"] == 40 and r2["height"] == 24, r2)
for _ in range(60):
    time.sleep(0.1)
    st, r3, _ = http("GET", "/api/v1/sessions/" + tid, token=ttok)
    if r3["done"]:
        break
check("time_target_stops", r3["done"] and r3["seconds"] >= 0.5, r3)
st, e, _ = http("POST", "/api/v1/sessions/%s/edits" % tid, {"type": "resize", "width": 100000, "height": 1}, token=ttok)
check("resize_too_big", st == 400 and e["code"] == "bad_edit", e)
http("DELETE", "/api/v1/sessions/" + tid, token=ttok)

# protocol/examples: every valid example is accepted, every invalid one
# answered with the code its file name records; examples checked against
# the JSON Schemas too (an invalid example may be schema-valid: a path
# outside the root, an unknown builtin)
import glob
import os
import jsonschema
schemas = {}
for f in glob.glob("protocol/schemas/*.json"):
    schemas[os.path.basename(f)[:-5]] = json.load(open(f))
st, ex, _ = http("POST", "/api/v1/sessions", {"scene": "builtin:cornell", "width": 32, "height": 32})
for f in sorted(glob.glob("protocol/examples/valid/*.json")):
    kind = os.path.basename(f).split("__")[0]
    body = json.load(open(f))
    try:
        jsonschema.validate(body, schemas[kind])
        sv = True
    except jsonschema.ValidationError as ex:
        sv = ex.message
    if kind == "create_session":
        st, ans, _ = http("POST", "/api/v1/sessions", body)
        okv = st == 201
        if okv:
            jsonschema.validate(ans, schemas["session_created"])
            http("DELETE", "/api/v1/sessions/" + ans["id"], token=ans["token"])
    else:
        st, ans, _ = http("POST", "/api/v1/sessions/%s/edits" % ex["id"], body, token=ex["token"])
        okv = st == 202
    check("valid_example_" + os.path.basename(f), okv and sv is True, (st, ans, sv))
http("DELETE", "/api/v1/sessions/" + ex["id"], token=ex["token"])
for f in sorted(glob.glob("protocol/examples/invalid/*.json")):
    kind, code = os.path.basename(f).split("__")[:2]
    raw = open(f, "rb").read()
    if kind == "create_session":
        st, ans, _ = http("POST", "/api/v1/sessions", raw)
    else:
        st, ans, _ = http("POST", "/api/v1/sessions/%s/edits" % sid, raw, token=tok)
    okc = isinstance(ans, dict) and ans.get("code") == code and 400 <= st < 500
    if okc:
        jsonschema.validate(ans, schemas["error"])
    check("invalid_example_" + os.path.basename(f), okc, (st, ans))
st, body, _ = http("GET", "/healthz")
check("serving_after_examples", st == 200)


# --- WebSocket ---
async def stream_tests():
    url = BASE.replace("http://", "ws://") + "/api/v1/sessions/%s/stream?token=%s" % (sid, tok)
    dctx = zstandard.ZstdDecompressor()
    async with websockets.connect(url, max_size=1 << 26) as ws:
        frames = []
        deadline = time.time() + 20
        while len(frames) < 3 and time.time() < deadline:
            m = await asyncio.wait_for(ws.recv(), 10)
            if isinstance(m, bytes):
                frames.append(parse_frame(m))
        f = frames[-1]
        check("ws_frames", len(frames) == 3 and f["magic"] == b"RAYD" and f["w"] == 96 and f["h"] == 64
              and f["fmt"] == 1 and f["transfer"] == 13 and f["session"] == sid,
              {k: v for k, v in f.items() if k != "payload"} if frames else None)
        raw = dctx.decompress(f["payload"], max_output_size=f["raw_bytes"])
        check("ws_zstd_payload", len(raw) == 96 * 64 * 4 and raw[3] == 255 and f["raw_bytes"] == len(raw))
        check("ws_sequence", [x["seq"] for x in frames] == sorted(x["seq"] for x in frames))
        # an edit over the socket is acknowledged, and a later frame reflects it
        await ws.send(json.dumps({"type": "exposure", "stops": 2, "id": 7}))
        ack = None
        while ack is None and time.time() < deadline:
            m = await asyncio.wait_for(ws.recv(), 10)
            if isinstance(m, str) and not pushed(m):
                ack = json.loads(m)
        check("ws_ack", ack and ack["type"] == "ack" and ack["ref"] == 7, ack)
        seen = 0
        while time.time() < deadline:
            m = await asyncio.wait_for(ws.recv(), 10)
            if isinstance(m, bytes) and parse_frame(m)["edit_seq"] >= ack["edit_seq"]:
                seen = 1
                break
        check("ws_frame_reflects_edit", seen)
        # a debug view keeps the samples and sends RGBA8 sRGB false colour
        await ws.send(json.dumps({"type": "debug_view", "view": "luminance", "id": 8}))
        dv = None
        while time.time() < deadline:
            m = await asyncio.wait_for(ws.recv(), 10)
            if isinstance(m, str):
                a8 = json.loads(m)
                continue
            fr = parse_frame(m)
            if fr["edit_seq"] >= ack["edit_seq"] + 1:
                dv = fr
                break
        check("ws_debug_view", dv and dv["fmt"] == 1 and dv["transfer"] == 13, dv and (dv["fmt"], dv["transfer"]))
        await ws.send(json.dumps({"type": "debug_view", "view": "none"}))
        await ws.send(json.dumps({"type": "bloom", "intensity": "lots", "id": 9}))
        be = None
        while be is None and time.time() < deadline:
            m = await asyncio.wait_for(ws.recv(), 10)
            if isinstance(m, str) and json.loads(m).get("ref") == 9:
                be = json.loads(m)
        check("ws_bad_edit_error", be and be["type"] == "error" and be["code"] == "bad_edit", be)
        # an id with quotes comes back whole, and a reason quoting an edit
        # type with a control character is still JSON
        for rid, typ in (('q"t\\', "bloom"), (11, "bad\ntype")):
            await ws.send(json.dumps({"type": typ, "intensity": "lots", "id": rid}))
            got = None
            while got is None and time.time() < deadline:
                m = await asyncio.wait_for(ws.recv(), 10)
                if isinstance(m, str) and not pushed(m):
                    try:
                        got = json.loads(m)
                    except ValueError:
                        got = {"not_json": m}
            check("ws_error_ref_" + ("quotes" if typ == "bloom" else "control_char"),
                  got and got.get("ref") == rid and got.get("code") == "bad_edit", got)
        await ws.send("{not json")
        err = None
        while err is None and time.time() < deadline:
            m = await asyncio.wait_for(ws.recv(), 10)
            if isinstance(m, str) and not pushed(m):
                err = json.loads(m)
        check("ws_bad_json_error", err and err["type"] == "error" and err["code"] == "bad_json", err)
    # the low-bandwidth path: JPEG frames (SOI marker), and delta-zstd
    for enc, want in (("jpeg", 3), ("delta-zstd", 2)):
        async with websockets.connect(url + "&encoding=" + enc + "&quality=80", max_size=1 << 26) as wj:
            fj = None
            t_end = time.time() + 10
            while fj is None and time.time() < t_end:
                m = await asyncio.wait_for(wj.recv(), 10)
                if isinstance(m, bytes):
                    fj = parse_frame(m)
            ok_payload = fj and (fj["payload"][:2] == b"\xff\xd8" if enc == "jpeg" else len(fj["payload"]) > 0)
            check("ws_encoding_" + enc, fj and fj["enc"] == want and ok_payload, fj and fj["enc"])
    try:
        async with websockets.connect(url + "&display=hdr10-1000&encoding=jpeg") as wbad:
            await wbad.recv()
        check("jpeg_hdr_refused", False)
    except websockets.exceptions.InvalidStatusCode as ex:
        check("jpeg_hdr_refused", ex.status_code == 400, ex.status_code)
    # two subscribers with different display transforms watch one accumulation
    url_hdr = url + "&display=hdr10-1000"
    async with websockets.connect(url, max_size=1 << 26) as a, websockets.connect(url_hdr, max_size=1 << 26) as b:
        fa = fb = None
        t_end = time.time() + 20
        while (fa is None or fb is None) and time.time() < t_end:
            if fa is None:
                m = await asyncio.wait_for(a.recv(), 10)
                if isinstance(m, bytes):
                    fa = parse_frame(m)
            if fb is None:
                m = await asyncio.wait_for(b.recv(), 10)
                if isinstance(m, bytes):
                    fb = parse_frame(m)
        check("two_displays", fa and fb and fa["transfer"] == 13 and fb["transfer"] == 16 and
              fb["fmt"] == 2 and fb["prim"] == 9 and fb["max_cll"] > 0, (fa and fa["transfer"], fb and fb["transfer"]))
    # a slow subscriber: a raw socket that upgrades and then reads nothing.
    # Its frames are skipped or replaced (counters), the session keeps
    # ticking, and a second subscriber keeps getting frames meanwhile.
    st, big, _ = http("POST", "/api/v1/sessions", {"scene": "builtin:cornell", "width": 480, "height": 270})
    host, port = BASE.split("//")[1].split(":")[0], int(BASE.rsplit(":", 1)[1])
    r2, w2 = await asyncio.open_connection(host, port)
    w2.write(("GET /api/v1/sessions/%s/stream?token=%s&fps=240 HTTP/1.1\r\nHost: x\r\n"
              "Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: "
              "dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n" % (big["id"], big["token"])).encode())
    await w2.drain()
    await asyncio.wait_for(r2.readline(), 10)
    good_url = BASE.replace("http://", "ws://") + "/api/v1/sessions/%s/stream?token=%s&fps=20" % (big["id"], big["token"])
    got = 0
    async with websockets.connect(good_url, max_size=1 << 26) as good:
        st0 = http("GET", "/api/v1/sessions/" + big["id"], token=big["token"])[1]
        t_end = time.time() + 3
        while time.time() < t_end:
            try:
                m = await asyncio.wait_for(good.recv(), 1)
                got += isinstance(m, bytes)
            except asyncio.TimeoutError:
                pass
        st1 = http("GET", "/api/v1/sessions/" + big["id"], token=big["token"])[1]
    subs = st1["subscribers"]
    slow = [x for x in subs if x["ticks_skipped"] + x["frames_dropped"] > 0]
    check("slow_subscriber_counted", len(slow) >= 1 and st1["ticks"] > st0["ticks"], subs)
    check("others_unaffected", got >= 5, got)
    w2.close()
    http("DELETE", "/api/v1/sessions/" + big["id"], token=big["token"])
    # a connection cut mid-stream leaves the daemon serving
    r, w = await asyncio.open_connection(BASE.split("//")[1].split(":")[0], int(BASE.rsplit(":", 1)[1]))
    w.write(("GET /api/v1/sessions/%s/stream?token=%s HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\n"
             "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
             "Sec-WebSocket-Version: 13\r\n\r\n" % (sid, tok)).encode())
    await w.drain()
    line = await asyncio.wait_for(r.readline(), 10)
    check("raw_upgrade_101", line.startswith(b"HTTP/1.1 101"), line)
    await asyncio.wait_for(r.read(100), 10)  # a piece of a frame, then cut
    w.close()
    # a broken frame: an unmasked client frame gets close 1002 and the
    # daemon goes on
    r3, w3 = await asyncio.open_connection(host, port)
    w3.write(("GET /api/v1/sessions/%s/stream?token=%s HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\n"
              "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
              "Sec-WebSocket-Version: 13\r\n\r\n" % (sid, tok)).encode())
    await w3.drain()
    head = await asyncio.wait_for(r3.readuntil(b"\r\n\r\n"), 10)
    w3.write(b"\x81\x05hello")  # FIN text, no mask bit
    await w3.drain()
    code = None
    t_end = time.time() + 10
    buf = b""
    while code is None and time.time() < t_end:
        chunk = await asyncio.wait_for(r3.read(65536), 10)
        if not chunk:
            break
        buf += chunk
        # walk server frames looking for a close (opcode 8)
        i = 0
        while i + 2 <= len(buf):
            op, ln = buf[i] & 15, buf[i + 1] & 127
            hl = 2 + (2 if ln == 126 else 8 if ln == 127 else 0)
            if i + hl > len(buf):
                break
            if ln == 126:
                ln = struct.unpack(">H", buf[i + 2:i + 4])[0]
            elif ln == 127:
                ln = struct.unpack(">Q", buf[i + 2:i + 10])[0]
            if i + hl + ln > len(buf):
                break
            if op == 8:
                code = struct.unpack(">H", buf[i + hl:i + hl + 2])[0]
                break
            i += hl + ln
    check("unmasked_frame_1002", head.startswith(b"HTTP/1.1 101") and code == 1002, code)
    w3.close()


asyncio.run(stream_tests())
st, body, _ = http("GET", "/healthz")
check("still_serving", st == 200)
st, body, _ = http("DELETE", "/api/v1/sessions/" + sid, token=tok)
check("delete", st == 200 and body.get("deleted") is True)
st, body, _ = http("GET", "/api/v1/sessions/" + sid, token=tok)
check("deleted_404", st == 404)
summary()
