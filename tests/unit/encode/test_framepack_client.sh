#!/bin/sh
# Frame messages read by a client that shares no code with the server:
# Python's struct reads the header as protocol/frame.md lays it out, the
# zstd command decompresses, numpy and plain loops undo the bands, byte
# planes and filters, and every pixel is compared with what
# test_framepack.c encoded; JPEG payloads are checked for their markers and
# size. Needs the built test_framepack (make test builds it) and zstd.
BUILD=${BUILD:-build}
bin=$BUILD/tests/unit/encode/test_framepack
py=/usr/bin/python3
dir=$(mktemp -d /tmp/rd_test_framepack_client.XXXXXX) || exit 1
trap 'rm -rf "$dir"' EXIT

if [ ! -x "$bin" ] || ! "$bin" --write "$dir"; then
	echo "FAIL write: $bin --write did not make the files"
	echo "0 passed, 1 failed"
	exit 1
fi
if [ ! -x "$py" ] || ! command -v zstd >/dev/null 2>&1; then
	echo "FAIL tools: $py or zstd is missing"
	echo "0 passed, 1 failed"
	exit 1
fi

"$py" - "$dir" <<'EOF'
import os, struct, subprocess, sys
import numpy as np

DIR = sys.argv[1]
HEADER = "<4sHH32sQQIIBBBBBbHIffffII8HIIHH"
NAMES = ("magic version header_bytes session sequence edit_seq width height "
         "format transfer primaries encoding filter level flags spp_min "
         "spp_mean error render_ms encode_ms payload_bytes raw_bytes").split()
BPP = {1: 4, 2: 4, 3: 8}
passed = failed = 0


def check(name, problems):
    global passed, failed
    if problems:
        failed += 1
        print("FAIL %s: %s" % (name, "; ".join(problems)))
    else:
        passed += 1
        print("ok %s" % name)


def parse(msg):
    v = struct.unpack_from(HEADER, msg)
    h = dict(zip(NAMES, v[:22]))
    h["mdcv_xy"] = v[22:30]
    h["mdcv_max_lum"], h["mdcv_min_lum"], h["max_cll"], h["max_fall"] = v[30:34]
    return h


def samples(pix, fmt):
    """Residual or pixel bytes (h, w, bpp) -> samples (h, w, 4), masks."""
    hh, ww = pix.shape[:2]
    if fmt == 1:
        return pix.astype(np.int64), [255] * 4
    if fmt == 3:
        return pix.copy().view("<u2").reshape(hh, ww, 4).astype(np.int64), [65535] * 4
    word = pix.copy().view("<u4").reshape(hh, ww).astype(np.int64)
    s = np.stack([(word >> (10 * c)) & (1023 if c < 3 else 3) for c in range(4)], -1)
    return s, [1023, 1023, 1023, 3]


def pack(s, fmt):
    if fmt == 1:
        return s.astype(np.uint8).tobytes()
    if fmt == 3:
        return s.astype("<u2").tobytes()
    word = s[..., 0] | s[..., 1] << 10 | s[..., 2] << 20 | s[..., 3] << 30
    return word.astype("<u4").tobytes()


def undo_delta(data, fmt, w, h, filt):
    bpp = BPP[fmt]
    band = 131072 // w
    buf = np.frombuffer(data, np.uint8)
    pix = np.empty((h, w, bpp), np.uint8)
    for y0 in range(0, h, band):
        y1 = min(h, y0 + band)
        n = (y1 - y0) * w
        planes = buf[y0 * w * bpp:y1 * w * bpp].reshape(bpp, n)
        pix[y0:y1] = planes.T.reshape(y1 - y0, w, bpp)
    r, masks = samples(pix, fmt)
    m = np.array(masks)
    if filt == 0:
        x = r
    elif filt == 1:
        x = np.cumsum(r, axis=1) & m
    elif filt == 2:
        x = np.cumsum(r, axis=0) & m
    else:
        rl = r.tolist()
        x = [[[0] * 4 for _ in range(w)] for _ in range(h)]
        for y in range(h):
            row, up = x[y], x[y - 1] if y else None
            for i in range(w):
                for c in range(4):
                    a = row[i - 1][c] if i else 0
                    b = up[i][c] if up else 0
                    d = up[i - 1][c] if up and i else 0
                    if filt == 3:
                        p = (a + b) >> 1
                    else:
                        q = a + b - d
                        pa, pb, pc = abs(q - a), abs(q - b), abs(q - d)
                        p = a if pa <= pb and pa <= pc else b if pb <= pc else d
                    row[i][c] = (rl[y][i][c] + p) & masks[c]
        x = np.array(x, np.int64)
    return pack(x, fmt)


def jpeg_size(data):
    """(width, height) from the first SOF marker, or None."""
    i = 2
    while i + 9 < len(data):
        if data[i] != 0xFF:
            return None
        marker, length = data[i + 1], struct.unpack_from(">H", data, i + 2)[0]
        if marker in (0xC0, 0xC1, 0xC2):
            hh, ww = struct.unpack_from(">HH", data, i + 5)
            return ww, hh
        i += 2 + length
    return None


for line in open(os.path.join(DIR, "index.txt")):
    name, fmt, w, h, enc, filt = line.split()
    fmt, w, h, enc, filt = int(fmt), int(w), int(h), int(enc), int(filt)
    k = int(name[1:])
    msg = open(os.path.join(DIR, name + ".msg"), "rb").read()
    raw = open(os.path.join(DIR, name + ".raw"), "rb").read()
    hd = parse(msg)
    bad = []
    want = {"magic": b"RAYD", "version": 1, "header_bytes": 128, "sequence": k + 1,
            "edit_seq": 1000 + k, "width": w, "height": h, "format": fmt,
            "transfer": 16, "primaries": 9, "encoding": enc, "filter": filt,
            "flags": 2, "spp_min": 3, "spp_mean": 3.5, "error": 0.125,
            "raw_bytes": w * h * BPP[fmt], "max_cll": 1000, "max_fall": 250,
            "mdcv_max_lum": 0, "mdcv_min_lum": 0, "mdcv_xy": (0,) * 8}
    for key, val in want.items():
        if hd[key] != val:
            bad.append("%s %r, want %r" % (key, hd[key], val))
    sid = b"client-test-0123456789abcdefghij" if k % 2 == 0 else b"s-py" + b"\0" * 28
    if hd["session"] != sid:
        bad.append("session %r" % hd["session"])
    if len(msg) != hd["header_bytes"] + hd["payload_bytes"]:
        bad.append("message of %d bytes, header says %d + %d"
                   % (len(msg), hd["header_bytes"], hd["payload_bytes"]))
    if not hd["encode_ms"] >= 0:
        bad.append("encode_ms %r" % hd["encode_ms"])
    payload = msg[hd["header_bytes"]:]
    if enc == 3:
        size = jpeg_size(payload)
        if payload[:2] != b"\xff\xd8" or payload[-2:] != b"\xff\xd9" or size != (w, h):
            bad.append("not a %dx%d JPEG (%r)" % (w, h, size))
    elif not bad:
        out = subprocess.run(["zstd", "-d", "-c", "-q"], input=payload,
                             capture_output=True)
        data = out.stdout
        if out.returncode or len(data) != hd["raw_bytes"]:
            bad.append("zstd gave %d bytes (rc %d)" % (len(data), out.returncode))
        else:
            pixels = data if enc == 1 else undo_delta(data, fmt, w, h, filt)
            if pixels != raw:
                diff = sum(1 for a, b in zip(pixels, raw) if a != b)
                bad.append("%d bytes differ" % diff)
    check("%s fmt %d %dx%d enc %d filter %d" % (name, fmt, w, h, enc, filt), bad)

print("%d passed, %d failed" % (passed, failed))
sys.exit(1 if failed else 0)
EOF
