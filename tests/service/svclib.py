"""Helpers shared by the service integration tests: checks that count,
HTTP through urllib, and the frame header of protocol/frame.md."""
import json
import struct
import sys
import urllib.error
import urllib.request

BASE = sys.argv[1]  # http://127.0.0.1:PORT
counts = {"passed": 0, "failed": 0}


def check(name, cond, detail=""):
    if cond:
        counts["passed"] += 1
        print("ok", name)
    else:
        counts["failed"] += 1
        print("FAIL", name, detail)


def summary():
    """The line tests/run.sh adds up; exits 1 on any failure."""
    print("%d passed, %d failed" % (counts["passed"], counts["failed"]))
    sys.exit(1 if counts["failed"] else 0)


def http(method, path, body=None, token=None, raw=False):
    data = None if body is None else (body if isinstance(body, bytes) else json.dumps(body).encode())
    req = urllib.request.Request(BASE + path, data=data, method=method)
    if token:
        req.add_header("Authorization", "Bearer " + token)
    try:
        with urllib.request.urlopen(req, timeout=20) as r:
            out = r.read()
            return r.status, (out if raw else json.loads(out or b"null")), r.headers
    except urllib.error.HTTPError as e:
        out = e.read()
        try:
            return e.code, json.loads(out), e.headers
        except ValueError:
            return e.code, out, e.headers


# frame.md's flag bits: the ST 2086 fields are meaningful, MaxCLL/MaxFALL
# are, the stop target was reached, a reduced-resolution preview
FLAG_MDCV, FLAG_CLL, FLAG_FINAL, FLAG_PREVIEW = 1, 2, 4, 8


def schema_error(obj, kind):
    """None when obj is valid against protocol/schemas/KIND.json, else why."""
    import jsonschema
    with open("protocol/schemas/%s.json" % kind) as f:
        schema = json.load(f)
    try:
        jsonschema.validate(obj, schema)
        return None
    except jsonschema.ValidationError as ex:
        return ex.message


def parse_frame(msg):
    """The fixed little-endian header of protocol/frame.md and the payload."""
    magic = msg[:4]
    version, hbytes = struct.unpack_from("<HH", msg, 4)
    session = msg[8:40].rstrip(b"\0").decode()
    seq, edit_seq, w, h = struct.unpack_from("<QQII", msg, 40)
    fmt, transfer, prim, enc = msg[64], msg[65], msg[66], msg[67]
    (flags,) = struct.unpack_from("<H", msg, 70)
    spp_min, spp_mean, err = struct.unpack_from("<Iff", msg, 72)
    payload_bytes, raw_bytes = struct.unpack_from("<II", msg, 92)
    max_cll, max_fall = struct.unpack_from("<HH", msg, 124)
    mdcv_xy = struct.unpack_from("<8H", msg, 100)
    mdcv_max, mdcv_min = struct.unpack_from("<II", msg, 116)
    return dict(magic=magic, version=version, hbytes=hbytes, session=session, seq=seq,
                edit_seq=edit_seq, w=w, h=h, fmt=fmt, transfer=transfer, prim=prim, enc=enc, flags=flags,
                spp_min=spp_min, spp_mean=spp_mean, err=err, payload=msg[hbytes:hbytes + payload_bytes],
                payload_bytes=payload_bytes, raw_bytes=raw_bytes, max_cll=max_cll,
                max_fall=max_fall, mdcv_xy=mdcv_xy, mdcv_max=mdcv_max, mdcv_min=mdcv_min)


