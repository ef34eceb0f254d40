#!/bin/sh
# The PNG writer's files checked by a reader that shares no code with it or
# with libpng: Python's struct and zlib walk the chunks, check every CRC,
# the place of cICP/mDCv/cLLi (before PLTE and IDAT, PNG 3rd edition), their
# bytes, and undo the scanline filters to compare every pixel with the
# pattern test_png.c wrote. Needs the built test_png (make test builds it).
BUILD=${BUILD:-build}
bin=$BUILD/tests/unit/encode/test_png
py=/usr/bin/python3
dir=$(mktemp -d /tmp/rd_test_png_chunks.XXXXXX) || exit 1
trap 'rm -rf "$dir"' EXIT

if [ ! -x "$bin" ] || ! "$bin" --write "$dir"; then
	echo "FAIL write: $bin --write did not make the files"
	echo "0 passed, 1 failed"
	exit 1
fi
if [ ! -x "$py" ]; then
	echo "FAIL python: $py is missing"
	echo "0 passed, 1 failed"
	exit 1
fi

"$py" - "$dir" <<'EOF'
import struct, sys, zlib

DIR = sys.argv[1]
SIG = b"\x89PNG\r\n\x1a\n"
W, H = 67, 33
passed = failed = 0


def check(name, problems):
    global passed, failed
    if problems:
        failed += 1
        print("FAIL %s: %s" % (name, "; ".join(problems)))
    else:
        passed += 1
        print("ok %s" % name)


def chunks(data):
    """[(type, body)] or raises ValueError naming what is wrong."""
    if data[:8] != SIG:
        raise ValueError("bad signature")
    out, off = [], 8
    while True:
        if off + 12 > len(data):
            raise ValueError("truncated chunk header at %d" % off)
        n, = struct.unpack(">I", data[off:off + 4])
        ctype = data[off + 4:off + 8]
        body = data[off + 8:off + 8 + n]
        if len(body) != n or off + 12 + n > len(data):
            raise ValueError("truncated %r" % ctype)
        crc, = struct.unpack(">I", data[off + 8 + n:off + 12 + n])
        if zlib.crc32(ctype + body) & 0xffffffff != crc:
            raise ValueError("bad CRC in %r" % ctype)
        out.append((ctype.decode("latin-1"), body))
        off += 12 + n
        if ctype == b"IEND":
            if off != len(data):
                raise ValueError("%d bytes after IEND" % (len(data) - off))
            return out


def paeth(a, b, c):
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    if pa <= pb and pa <= pc:
        return a
    return b if pb <= pc else c


def unfilter(raw, width, height, bpp):
    """Rows of width * bpp bytes, undoing filters 0-4; also the set of
    filter types seen."""
    stride = width * bpp
    rows, prev, seen, off = [], bytearray(stride), set(), 0
    for _ in range(height):
        ft = raw[off]
        line = bytearray(raw[off + 1:off + 1 + stride])
        off += 1 + stride
        seen.add(ft)
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if ft == 0:
                pass
            elif ft == 1:
                line[i] = (line[i] + a) & 255
            elif ft == 2:
                line[i] = (line[i] + b) & 255
            elif ft == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif ft == 4:
                line[i] = (line[i] + paeth(a, b, c)) & 255
            else:
                raise ValueError("filter type %d" % ft)
        rows.append(line)
        prev = line
    if off != len(raw):
        raise ValueError("%d extra bytes of image data" % (len(raw) - off))
    return rows, seen


def pattern16(x, y, c):
    # test_png.c's pattern16
    if x == W - 1 and y == H - 1:
        return (65535, 0, 65535)[c]
    return (x * 1031 + y * 2053 + c * 17389 + (x ^ y) * 97 * (c + 1)) & 0xffff


def pattern8(x, y, c):
    # test_png.c's pattern
    return (x * 37 + y * 11 + c * 101 + (x ^ y) * 3) & 0xff


def layout(cl, want_depth):
    """Problems with IHDR, IDAT and IEND placement."""
    p = []
    types = [t for t, _ in cl]
    if types[0] != "IHDR":
        p.append("first chunk is %s" % types[0])
    else:
        w, h, depth, ct, comp, filt, il = struct.unpack(">IIBBBBB", cl[0][1])
        if (w, h, depth, ct, comp, filt, il) != (W, H, want_depth, 2, 0, 0, 0):
            p.append("IHDR %r" % ((w, h, depth, ct, comp, filt, il),))
    idat = [i for i, t in enumerate(types) if t == "IDAT"]
    if not idat:
        p.append("no IDAT")
    elif idat != list(range(idat[0], idat[-1] + 1)):
        p.append("IDAT chunks not consecutive")
    if types[-1] != "IEND":
        p.append("last chunk is %s" % types[-1])
    for t in set(types):
        if t in ("IHDR", "PLTE", "IEND", "cICP", "mDCv", "cLLi", "sRGB",
                 "gAMA", "cHRM", "iCCP") and types.count(t) > 1:
            p.append("%d %s chunks" % (types.count(t), t))
    return p


def before(cl, name, limits):
    """Problems if chunk `name` is absent or not before every chunk in
    limits."""
    types = [t for t, _ in cl]
    if name not in types:
        return ["no %s" % name]
    i = types.index(name)
    return ["%s after %s" % (name, t) for t in limits
            if t in types and types.index(t) < i]


def body(cl, name):
    for t, b in cl:
        if t == name:
            return b
    return None


def pixels(cl, depth):
    raw = zlib.decompress(b"".join(b for t, b in cl if t == "IDAT"))
    bpp = 3 * depth // 8
    rows, seen = unfilter(raw, W, H, bpp)
    bad = []
    for y, row in enumerate(rows):
        for x in range(W):
            for c in range(3):
                if depth == 16:
                    got = struct.unpack(">H", row[(x * 3 + c) * 2:(x * 3 + c) * 2 + 2])[0]
                    want = pattern16(x, y, c)
                else:
                    got, want = row[x * 3 + c], pattern8(x, y, c)
                if got != want and len(bad) < 5:
                    bad.append("(%d,%d)[%d] = %d, want %d" % (x, y, c, got, want))
    return bad, seen


def read(name):
    with open("%s/%s" % (DIR, name), "rb") as f:
        return f.read()


def hdr_problems(data):
    """Everything wrong with the HDR file (empty when it is right)."""
    try:
        cl = chunks(data)
    except ValueError as e:
        return [str(e)]
    p = layout(cl, 16)
    p += before(cl, "cICP", ("PLTE", "IDAT"))
    p += before(cl, "mDCv", ("PLTE", "IDAT"))
    p += before(cl, "cLLi", ("IDAT",))
    if body(cl, "cICP") != bytes([9, 16, 0, 1]):
        p.append("cICP %r" % body(cl, "cICP"))
    m = body(cl, "mDCv")
    if m is None or len(m) != 24 or struct.unpack(">8HII", m) != (
            35400, 14600, 8500, 39850, 6550, 2300, 15635, 16450, 10000000, 1):
        p.append("mDCv %r" % (struct.unpack(">8HII", m) if m and len(m) == 24 else m))
    c = body(cl, "cLLi")
    if c is None or len(c) != 8 or struct.unpack(">II", c) != (10000000, 2505000):
        p.append("cLLi %r" % c)
    for t in ("sRGB", "gAMA", "cHRM", "iCCP"):
        if body(cl, t) is not None:
            p.append("%s next to a PQ cICP" % t)
    return p


# The HDR file
hdr = read("hdr16.png")
check("hdr16_chunks", hdr_problems(hdr))
try:
    bad, seen = pixels(chunks(hdr), 16)
    print("  filter types used: %s" % sorted(seen))
    check("hdr16_pixels", bad)
except (ValueError, zlib.error) as e:
    check("hdr16_pixels", [str(e)])

# No hdr: plain 16-bit, no colour chunks
try:
    cl = chunks(read("plain16.png"))
    p = layout(cl, 16)
    p += ["%s present" % t for t in ("cICP", "mDCv", "cLLi", "sRGB", "gAMA",
                                     "cHRM", "iCCP") if body(cl, t) is not None]
    p += pixels(cl, 16)[0]
except (ValueError, zlib.error) as e:
    p = [str(e)]
check("plain16", p)

# 8-bit with an sRGB cICP: the sRGB chunk stays as the fallback
try:
    cl = chunks(read("srgb8.png"))
    p = layout(cl, 8)
    p += before(cl, "cICP", ("PLTE", "IDAT"))
    p += before(cl, "sRGB", ("PLTE", "IDAT"))
    if body(cl, "cICP") != bytes([1, 13, 0, 1]):
        p.append("cICP %r" % body(cl, "cICP"))
    if body(cl, "sRGB") != b"\x00":
        p.append("sRGB %r" % body(cl, "sRGB"))
    p += ["%s present" % t for t in ("mDCv", "cLLi") if body(cl, t) is not None]
    p += pixels(cl, 8)[0]
except (ValueError, zlib.error) as e:
    p = [str(e)]
check("srgb8", p)


# This reader catches what it is here to catch: damaged copies of the HDR
# file must each be rejected.
def rebuild(cl):
    out = bytearray(SIG)
    for t, b in cl:
        tb = t.encode("latin-1")
        out += struct.pack(">I", len(b)) + tb + b
        out += struct.pack(">I", zlib.crc32(tb + b) & 0xffffffff)
    return bytes(out)


cl = chunks(hdr)
types = [t for t, _ in cl]
mutants = {}
flip = bytearray(hdr)
flip[8 + 25 + 8] ^= 1  # the first data byte of the chunk after IHDR
mutants["crc"] = bytes(flip)
late = [c for c in cl if c[0] != "cICP"]
late.insert(len(late) - 1, ("cICP", bytes([9, 16, 0, 1])))
mutants["cicp_after_idat"] = rebuild(late)
late = [c for c in cl if c[0] != "cLLi"]
late.insert(len(late) - 1, ("cLLi", body(cl, "cLLi")))
mutants["clli_after_idat"] = rebuild(late)
mutants["no_mdcv"] = rebuild([c for c in cl if c[0] != "mDCv"])
mutants["wrong_clli"] = rebuild([(t, b if t != "cLLi" else b[:7] + b"\x29")
                                 for t, b in cl])
mutants["two_cicp"] = rebuild(cl[:1] + [("cICP", bytes([9, 16, 0, 1]))] + cl[1:])
mutants["srgb_added"] = rebuild(cl[:1] + [("sRGB", b"\x00")] + cl[1:])
missed = [name for name, d in mutants.items() if not hdr_problems(d)]
check("reader_rejects_damaged_copies",
      ["%s accepted" % n for n in missed] if missed else [])
# and the pixel reader sees a changed sample
raw = bytearray(zlib.decompress(b"".join(b for t, b in cl if t == "IDAT")))
raw[1 + 6 * 10 + 1] ^= 4
bent = rebuild([c for c in cl if c[0] != "IDAT"][:-1] +
               [("IDAT", zlib.compress(bytes(raw))), ("IEND", b"")])
check("reader_sees_changed_pixel",
      [] if pixels(chunks(bent), 16)[0] else ["changed sample not seen"])

# libpng may never pick the Average filter for these files: a worked
# example (row 2 = 5 6 7 under Average over 10 20 30 -> 10 21 32; Paeth
# over it, a=0 b=10 c=0 picks b, then a=11 b=21 c=10 picks b ...)
rows, _ = unfilter(bytes([0, 10, 20, 30, 3, 5, 6, 7, 4, 1, 1, 1]), 3, 3, 1)
check("unfilter_worked_example",
      [] if [list(r) for r in rows] == [[10, 20, 30], [10, 21, 32],
                                          [11, 22, 33]]
      else ["got %r" % [list(r) for r in rows]])

print("%d passed, %d failed" % (passed, failed))
sys.exit(1 if failed else 0)
EOF
