"""Access and limits of rayd serve, against a daemon test_service.sh starts
for it: --server-token (argv[3]), --max-sessions 2 and --scene-root
(argv[2], an empty directory this test fills). Checks the server token
(none: 401 no_token, wrong: 403 bad_token), the session cap (the third
create: 503 too_many_sessions), GET /api/v1/sessions, and scene files
under the root: a real one loads, one reached through .. or through a
symlink out of the root is refused with bad_scene, although the file it
names would load. Every wait bounded; nothing asserts speed."""
import json
import os
import sys
import urllib.request

from svclib import BASE, check, http, summary

ROOT, TOKEN = sys.argv[2], sys.argv[3]
OUTSIDE = os.path.join(os.path.dirname(ROOT.rstrip("/")), "outside")
SIBLING = ROOT.rstrip("/") + "2"  # shares the root's name as a prefix


def scene(light_cd):
    """A floor lit by a point light of light_cd candela (the listing
    shows it: which file loaded)."""
    return {"camera": {"origin": [0, 1, 3], "target": [0, 0, 0], "vfov_deg": 40},
            "materials": {"w": {"type": "lambert", "albedo": [0.5, 0.5, 0.5]}},
            "shapes": [{"material": "w", "quads": [[[-2, 0, -2], [-2, 0, 2], [2, 0, 2], [2, 0, -2]]]}],
            "lights": [{"type": "point", "position": [0, 1.5, 0], "intensity_cd": light_cd}]}


def write(path, obj):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(obj, f)


write(os.path.join(ROOT, "room.json"), scene(7))
write(os.path.join(ROOT, "sub", "inner.json"), scene(9))
write(os.path.join(OUTSIDE, "escape.json"), scene(11))  # valid: only the path is wrong
write(os.path.join(SIBLING, "escape.json"), scene(13))
os.symlink(os.path.join(ROOT, "room.json"), os.path.join(ROOT, "link_in.json"))
os.symlink(os.path.join(OUTSIDE, "escape.json"), os.path.join(ROOT, "link_out.json"))
os.symlink("../../outside/escape.json", os.path.join(ROOT, "sub", "link_rel_out.json"))
os.symlink(OUTSIDE, os.path.join(ROOT, "linkdir"))
os.symlink(os.path.join(SIBLING, "escape.json"), os.path.join(ROOT, "link_sibling.json"))


def create(body, token=TOKEN):
    return http("POST", "/api/v1/sessions", body, token=token)


def listed():
    st, b, _ = http("GET", "/api/v1/sessions")
    return st, b.get("sessions") if isinstance(b, dict) else b


small = {"scene": "builtin:cornell", "width": 16, "height": 16}

# --- the server token: none, wrong, right (header or ?token=)
st, b, _ = create(small, token=None)
check("server_token_none_401", st == 401 and b.get("code") == "no_token", (st, b))
st, b, _ = create(small, token="x" + TOKEN)
check("server_token_wrong_403", st == 403 and b.get("code") == "bad_token", (st, b))
st, b, _ = create(small, token=TOKEN[:-1])
check("server_token_prefix_403", st == 403 and b.get("code") == "bad_token", (st, b))
st, list0 = listed()
check("list_empty", st == 200 and list0 == [], (st, list0))
st, a, _ = create(small)
check("server_token_right_201", st == 201 and len(a.get("token", "")) == 32, (st, a))
st, b2, _ = http("POST", "/api/v1/sessions?token=" + TOKEN, small)
check("server_token_query_201", st == 201, (st, b2))
# the server token is not a session's capability
st, b, _ = http("GET", "/api/v1/sessions/" + a["id"], token=TOKEN)
check("server_token_not_session_token", st == 403 and b.get("code") == "bad_token", (st, b))

# --- GET /api/v1/sessions: the ids of the open sessions, no tokens
st, ids = listed()
check("list_sessions", st == 200 and sorted(ids) == sorted([a["id"], b2["id"]]), (st, ids))
st, raw, _ = http("GET", "/api/v1/sessions", raw=True)
check("list_has_no_tokens", a["token"].encode() not in raw and b2["token"].encode() not in raw, raw)

# --- --max-sessions 2: the third create is refused, the token checked first
st, b, _ = create(small)
check("max_sessions_503", st == 503 and b.get("code") == "too_many_sessions", (st, b))
st, b, _ = create(small, token="wrong")
check("max_sessions_token_first", st == 403 and b.get("code") == "bad_token", (st, b))
http("DELETE", "/api/v1/sessions/" + b2["id"], token=b2["token"])
st, ids = listed()
check("list_after_delete", ids == [a["id"]], ids)
st, c, _ = create(small)
check("max_sessions_slot_freed", st == 201, (st, c))
for s in (a, c):
    http("DELETE", "/api/v1/sessions/" + s["id"], token=s["token"])
check("list_empty_again", listed()[1] == [], listed())


# --- scene files under --scene-root
def loads(path):
    """(status, code or the point light's intensity in cd) of a session of
    that scene, deleted again."""
    st, b, _ = create({"scene": path, "width": 16, "height": 16})
    if st != 201:
        return st, b.get("code") if isinstance(b, dict) else b
    sc = http("GET", "/api/v1/sessions/%s/scene" % b["id"], token=b["token"])[1]
    http("DELETE", "/api/v1/sessions/" + b["id"], token=b["token"])
    return st, round(sc["lights"][0]["intensity"], 6)


check("scene_root_file_loads", loads("room.json") == (201, 7), loads("room.json"))
check("scene_root_subdir_loads", loads("sub/inner.json") == (201, 9), loads("sub/inner.json"))
check("scene_root_symlink_inside_loads", loads("link_in.json") == (201, 7), loads("link_in.json"))
refused = {
    "dotdot": "../outside/escape.json",
    "dotdot_inner": "sub/../../outside/escape.json",
    "symlink_file": "link_out.json",
    "symlink_relative": "sub/link_rel_out.json",
    "symlink_dir": "linkdir/escape.json",
    "symlink_sibling_prefix": "link_sibling.json",
    "absolute_inside": os.path.join(ROOT, "room.json"),
    "absolute_outside": os.path.join(OUTSIDE, "escape.json"),
    "missing": "nosuch.json",
}
for name, path in refused.items():
    got = loads(path)
    check("scene_root_refuses_" + name, got == (400, "bad_scene"), (path, got))
# the refusals touched nothing: the root's own file still loads
check("scene_root_after_refusals", loads("room.json") == (201, 7))
st, body, _ = http("GET", "/healthz")
check("access_still_serving", st == 200)
summary()
