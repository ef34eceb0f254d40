"""What a session starts from and reports, against the daemon
test_service.sh starts (scene root tests/service): the scene listing's
rendering space and camera EV100, the scene file's render section as the
session's defaults (the create overrides them), frame.md's final flag
(set once the stop target is reached, cleared by an edit that resets),
and "done" meaning a target reached, not a pause. Every wait bounded;
nothing asserts speed."""
import asyncio
import json
import math
import time

import websockets

from svclib import BASE, FLAG_FINAL, check, http, parse_frame, schema_error, summary

SCALE_ONE_EV100 = math.log2(1 / 1.2)  # a camera without exposure: scale 1


def create(body):
    st, b, _ = http("POST", "/api/v1/sessions", body)
    return st, b


def status(a):
    return http("GET", "/api/v1/sessions/" + a["id"], token=a["token"])[1]


def listing(a):
    return http("GET", "/api/v1/sessions/%s/scene" % a["id"], token=a["token"])[1]


def edit(a, e):
    return http("POST", "/api/v1/sessions/%s/edits" % a["id"], e, token=a["token"])[1]


def delete(a):
    http("DELETE", "/api/v1/sessions/" + a["id"], token=a["token"])


def wait(a, cond, n=400):
    d = None
    for _ in range(n):
        d = status(a)
        if cond(d):
            return d
        time.sleep(0.025)
    return d


def floor_scene(**extra):
    s = {"camera": {"origin": [0, 1, 3], "target": [0, 0, 0], "vfov_deg": 40},
         "materials": {"w": {"type": "lambert", "albedo": [0.5, 0.5, 0.5]}},
         "shapes": [{"material": "w", "quads": [[[-2, 0, -2], [-2, 0, 2], [2, 0, 2], [2, 0, -2]]]}],
         "lights": [{"type": "point", "position": [0, 1.5, 0], "intensity_cd": 5}]}
    for k, v in extra.items():
        if k == "exposure":
            s["camera"]["exposure"] = v
        else:
            s[k] = v
    return s


# --- the listing: rendering space and each camera's EV100
cases = [
    ("builtin", "builtin:cornell", "rec709", SCALE_ONE_EV100, False),
    ("inline_acescg_ev100", floor_scene(rendering_space="acescg", exposure={"ev100": 2}), "acescg", 2.0, True),
    ("inline_rec2020_no_exposure", floor_scene(rendering_space="rec2020"), "rec2020", SCALE_ONE_EV100, False),
    # EV100 = log2(N^2 / t) - log2(S / 100) = log2(16 / 0.02) - 1
    ("file_aperture_shutter_iso", "render_defaults.json", "rec2020", math.log2(16 / 0.02) - 1, True),
]
for name, scene, space, ev, given in cases:
    st, a = create({"scene": scene, "width": 16, "height": 16})
    sc = listing(a) if st == 201 else {}
    cam = (sc.get("cameras") or [{}])[0]
    check("listing_space_" + name, sc.get("rendering_space") == space, (st, sc.get("rendering_space")))
    check("listing_ev100_" + name, isinstance(cam.get("ev100"), (int, float)) and abs(cam["ev100"] - ev) < 1e-5
          and cam.get("exposure_given") is given
          and abs(cam.get("exposure_scale", 0) - 1 / (1.2 * 2 ** ev)) < 1e-6 / (1.2 * 2 ** ev) * 10, cam)
    if st == 201 and name == "inline_acescg_ev100":
        # the exposure edit is an offset on it: the scene's EV100 stays listed
        e = edit(a, {"type": "exposure", "stops": 1.5})
        wait(a, lambda d: d["edit_seq"] >= e["edit_seq"])
        check("listing_ev100_after_exposure_edit", abs(listing(a)["cameras"][0].get("ev100", 0) - 2.0) < 1e-6)
    if st == 201:
        delete(a)

# --- the scene file's render section: max_bounces, spp (the stop
# target) and resolution are the session's defaults
st, a = create({"scene": "render_defaults.json"})
d = status(a) if st == 201 else {}
check("scene_render_defaults", st == 201 and a["width"] == 40 and a["height"] == 30 and
      d.get("max_bounces") == 3 and d.get("target_spp") == 6, (st, a, {k: d.get(k) for k in ("max_bounces", "target_spp")}))
d = wait(a, lambda d: d["done"])
check("scene_render_spp_is_the_target", d["done"] and d["spp"]["min"] >= 6 and d["spp"]["min"] < 64, d["spp"])
delete(a)
# the create overrides each
st, a = create({"scene": "render_defaults.json", "max_bounces": 5, "spp": 0, "width": 20, "height": 10})
d = status(a) if st == 201 else {}
check("create_overrides_scene_render", st == 201 and a["width"] == 20 and d.get("max_bounces") == 5 and
      d.get("target_spp") == 0 and not d.get("done"), (st, a, d.get("max_bounces"), d.get("target_spp")))
delete(a)
# inline scenes alike; above the create's range the ceiling is 1024
st, a = create({"scene": floor_scene(render={"max_bounces": 0, "spp": 3}), "width": 16, "height": 16})
d = status(a)
check("inline_render_defaults", d.get("max_bounces") == 0 and d.get("target_spp") == 3, d.get("max_bounces"))
delete(a)
st, a = create({"scene": floor_scene(render={"max_bounces": 5000}), "width": 16, "height": 16})
check("scene_max_bounces_capped", status(a).get("max_bounces") == 1024, status(a).get("max_bounces"))
delete(a)
# builtin:furnace asks for unbounded paths (its white furnace needs them)
st, a = create({"scene": "builtin:furnace", "width": 16, "height": 16})
check("builtin_furnace_unbounded", status(a).get("max_bounces") == -1, status(a).get("max_bounces"))
delete(a)
# without a render section: the service's defaults
st, a = create({"scene": floor_scene(), "width": 16, "height": 16})
d = status(a)
check("no_render_section_defaults", d.get("max_bounces") == 8 and d.get("target_spp") == 0, d)
delete(a)


# --- frame.md's final flag
async def final_flag():
    target = 96
    st, a = create({"scene": "builtin:cornell", "width": 24, "height": 24, "spp": target})
    url = BASE.replace("http", "ws") + "/api/v1/sessions/%s/stream?token=%s&fps=120" % (a["id"], a["token"])
    seen = {"early_clear": False, "early_final": False, "final": None, "reset_clear": False,
            "reset_final": False, "final_again": None, "display_final": None}

    async def frames(n, stop):
        for _ in range(n):
            m = await asyncio.wait_for(ws.recv(), 10)
            if isinstance(m, bytes):
                f = parse_frame(m)
                if stop(f):
                    return f
        return None

    async with websockets.connect(url, max_size=None) as ws:
        # before the target: frames under it carry no final flag
        def before(f):
            if f["spp_min"] < target:
                seen["early_clear"] |= not (f["flags"] & FLAG_FINAL)
                seen["early_final"] |= bool(f["flags"] & FLAG_FINAL)
            return f["spp_min"] >= target
        seen["final"] = await frames(2000, before)
        d = status(a)
        check("final_flag_set_when_done", seen["final"] is not None and bool(seen["final"]["flags"] & FLAG_FINAL)
              and d["done"], (seen["final"] and seen["final"]["flags"], d["done"]))
        check("final_flag_clear_before", seen["early_clear"] and not seen["early_final"], seen)
        # a display edit keeps the samples: still final
        e = edit(a, {"type": "exposure", "stops": 1})
        f = await frames(400, lambda f: f["edit_seq"] >= e["edit_seq"])
        check("final_flag_kept_by_display_edit", f is not None and bool(f["flags"] & FLAG_FINAL),
              f and (f["flags"], f["spp_min"]))
        # a camera edit resets: cleared until the target is reached again
        e = edit(a, {"type": "camera", "origin": [0.1, 1, 3.9]})

        def after(f):
            if f["edit_seq"] < e["edit_seq"]:
                return False
            if f["spp_min"] < target:
                seen["reset_clear"] |= not (f["flags"] & FLAG_FINAL)
                seen["reset_final"] |= bool(f["flags"] & FLAG_FINAL)
            return f["spp_min"] >= target
        f = await frames(2000, after)
        check("final_flag_cleared_by_reset", seen["reset_clear"] and not seen["reset_final"], seen)
        check("final_flag_set_again", f is not None and bool(f["flags"] & FLAG_FINAL), f and f["flags"])
        # clearing the target: no longer final
        e = edit(a, {"type": "target", "spp": 0})
        f = await frames(400, lambda f: f["edit_seq"] >= e["edit_seq"])
        check("final_flag_cleared_with_target", f is not None and not (f["flags"] & FLAG_FINAL), f and f["flags"])
        # a paused session without a target is not final either
        e = edit(a, {"type": "pause"})
        f = await frames(400, lambda f: f["edit_seq"] >= e["edit_seq"])
        check("final_flag_not_for_pause", f is not None and not (f["flags"] & FLAG_FINAL), f and f["flags"])
    delete(a)

asyncio.run(final_flag())

# --- the stream's own text messages: the status every second and events
# (reset, paused, resumed, done), each with the edit_seq it reflects
async def stream_text():
    st, a = create({"scene": "builtin:cornell", "width": 24, "height": 24})
    url = BASE.replace("http", "ws") + "/api/v1/sessions/%s/stream?token=%s&fps=10" % (a["id"], a["token"])
    got, seen_all = [], []
    async with websockets.connect(url, max_size=None) as ws:
        async def collect(secs, until=None):
            t_end = time.time() + secs
            while time.time() < t_end:
                try:
                    m = await asyncio.wait_for(ws.recv(), max(0.05, t_end - time.time()))
                except asyncio.TimeoutError:
                    break
                if isinstance(m, str):
                    j = json.loads(m)
                    got.append(j)
                    seen_all.append(j)
                    if until and until(j):
                        return j
            return None

        def event(name, seq):
            return lambda j: j["type"] == "event" and j["event"] == name and j["edit_seq"] >= seq

        await collect(2.6)
        sts = [j["status"] for j in got if j["type"] == "status"]
        check("stream_status_every_second", 2 <= len(sts) <= 4 and all(x["id"] == a["id"] for x in sts)
              and sts[-1]["spp"]["mean"] > sts[0]["spp"]["mean"] and sts[-1]["ticks"] > sts[0]["ticks"],
              [(x["spp"]["mean"], x["ticks"]) for x in sts])
        check("stream_no_event_unprompted", not [j for j in got if j["type"] == "event"], got)
        e = edit(a, {"type": "pause"})
        j = await collect(5, event("paused", e["edit_seq"]))
        check("stream_event_paused", j is not None, got[-3:])
        e = edit(a, {"type": "resume"})
        j = await collect(5, event("resumed", e["edit_seq"]))
        check("stream_event_resumed", j is not None, got[-3:])
        # a display edit keeps the samples: its status comes, no reset event
        got.clear()
        e = edit(a, {"type": "exposure", "stops": 1})
        j = await collect(5, lambda j: j["type"] == "status" and j["status"]["edit_seq"] >= e["edit_seq"])
        check("stream_display_edit_no_reset", j is not None and
              not [x for x in got if x["type"] == "event" and x["event"] == "reset"], got)
        # a camera edit resets: one reset event
        e = edit(a, {"type": "camera", "origin": [0.3, 0.27, -0.7]})
        j = await collect(5, event("reset", e["edit_seq"]))
        check("stream_event_reset", j is not None, got[-3:])
        # a stop target reached: done, once
        got.clear()
        e = edit(a, {"type": "target", "spp": 8})
        j = await collect(20, event("done", e["edit_seq"]))
        await collect(1.2)
        dones = [x for x in got if x["type"] == "event" and x["event"] == "done"]
        sts = [x["status"] for x in got if x["type"] == "status"]
        check("stream_event_done", j is not None and len(dones) == 1 and sts and sts[-1]["done"] is True,
              (dones, sts and sts[-1]["done"]))
    bad = [(j, schema_error(j, "stream_" + j["type"])) for j in seen_all
           if j["type"] in ("status", "event") and schema_error(j, "stream_" + j["type"])]
    check("stream_messages_valid", len(seen_all) > 5 and not bad, bad[:2])
    delete(a)

asyncio.run(stream_text())

# --- the camera's near clip through the service: the listing and the
# record carry it, and a clip beyond the box's back wall (1.36 m from the
# camera) leaves only the black background
st, a = create({"scene": "builtin:cornell", "width": 16, "height": 16})
check("near_clip_listed_default", listing(a)["cameras"][0]["near_clip"] == 0, listing(a)["cameras"][0])
e = edit(a, {"type": "camera", "near_clip": 10})
d = wait(a, lambda d: d["edit_seq"] >= e["edit_seq"] and d["spp"]["min"] >= 2)
pr = http("GET", "/api/v1/sessions/%s/probe?x=8&y=8" % a["id"], token=a["token"])[1]
rec = http("GET", "/api/v1/sessions/%s/record" % a["id"], token=a["token"])[1]
cams = [x for x in rec["edits"] if x["type"] == "camera"]
check("near_clip_edit", listing(a)["cameras"][0]["near_clip"] == 10 and cams and cams[-1]["near_clip"] == 10
      and max(pr["radiance"]) == 0, (listing(a)["cameras"][0].get("near_clip"), cams[-1:], pr))
e = edit(a, {"type": "camera", "near_clip": 0})
d = wait(a, lambda d: d["edit_seq"] >= e["edit_seq"] and d["spp"]["min"] >= 2)
pr = http("GET", "/api/v1/sessions/%s/probe?x=8&y=8" % a["id"], token=a["token"])[1]
check("near_clip_off", max(pr["radiance"]) > 0, pr)
st, b, _ = http("POST", "/api/v1/sessions/%s/edits" % a["id"], {"type": "camera", "near_clip": -1}, token=a["token"])
check("near_clip_negative_refused", st == 400 and b["code"] == "bad_edit", (st, b))
delete(a)

# --- "done" is a target reached, not a pause (a report: a session paused
# after its target was cleared said done: true)
st, a = create({"scene": "builtin:cornell", "width": 16, "height": 16, "spp": 1000000})
e = edit(a, {"type": "target", "spp": 0})
e = edit(a, {"type": "pause"})
d = wait(a, lambda d: d["edit_seq"] >= e["edit_seq"])
check("paused_without_target_not_done", d["paused"] is True and d["done"] is False, (d["paused"], d["done"]))
time.sleep(0.2)
d = status(a)
check("paused_stays_not_done", d["paused"] is True and d["done"] is False, (d["paused"], d["done"]))
# a target not yet reached while paused stays unreached (no ticks);
# resumed, it is reached (the target is 4 above the samples the session
# had when it paused: a 16x16 session makes many passes before the pause)
goal = d["spp"]["min"] + 4
e = edit(a, {"type": "target", "spp": goal})
d = wait(a, lambda d: d["edit_seq"] >= e["edit_seq"])
check("paused_with_unreached_target_not_done", d["done"] is False and d["spp"]["min"] < goal, (d["done"], d["spp"], goal))
e = edit(a, {"type": "resume"})
d = wait(a, lambda d: d["done"])
check("resumed_reaches_target_done", d["done"] is True and d["paused"] is False and d["spp"]["min"] >= goal, d["spp"])
e = edit(a, {"type": "pause"})
d = wait(a, lambda d: d["edit_seq"] >= e["edit_seq"])
check("paused_after_target_still_done", d["done"] is True and d["paused"] is True, (d["done"], d["paused"]))
# cleared while paused: neither done nor ticking
e = edit(a, {"type": "target", "spp": 0})
d = wait(a, lambda d: d["edit_seq"] >= e["edit_seq"])
t0 = d["ticks"]
time.sleep(0.3)
d = status(a)
check("cleared_while_paused", d["done"] is False and d["paused"] is True and d["ticks"] == t0, (d["done"], d["ticks"], t0))
delete(a)
summary()
