"""Service benchmark: edit-to-first-frame latency (a camera edit sent over
the WebSocket -> the first frame whose header says it reflects that edit,
received), frames per second and bytes per frame per subscriber, at 640x360
and 1280x720 on localhost. Starts its own daemon. Writes the "## Service"
section of tests/bench/RESULTS.md. Run: /usr/bin/python3 tests/bench/bench_service.py [RESULTS.md]"""
import asyncio
import json
import os
import re
import statistics
import struct
import subprocess
import sys
import time
import urllib.request

import websockets

RESULTS = sys.argv[1] if len(sys.argv) > 1 else None
EDITS = 60


def post(base, path, body, token=None):
    req = urllib.request.Request(base + path, data=json.dumps(body).encode(), method="POST")
    if token:
        req.add_header("Authorization", "Bearer " + token)
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


def edit_seq(msg):
    return struct.unpack_from("<Q", msg, 48)[0]


async def measure(base, w, h):
    s = post(base, "/api/v1/sessions", {"scene": "builtin:cornell", "width": w, "height": h})
    url = base.replace("http://", "ws://") + "/api/v1/sessions/%s/stream?token=%s&fps=60" % (s["id"], s["token"])
    lat, sizes = [], []
    async with websockets.connect(url, max_size=1 << 27) as ws:
        # warm up: a few frames
        n = 0
        t0 = time.time()
        while n < 10 and time.time() - t0 < 20:
            m = await ws.recv()
            if isinstance(m, bytes):
                n += 1
                sizes.append(len(m))
        # frames per second, undisturbed, over about 2 s
        n, t0 = 0, time.time()
        while time.time() - t0 < 2:
            m = await ws.recv()
            if isinstance(m, bytes):
                n += 1
                sizes.append(len(m))
        fps = n / (time.time() - t0)
        for k in range(EDITS):
            x = 0.278 + 0.05 * ((k % 5) - 2)
            t_send = time.perf_counter()
            await ws.send(json.dumps({"type": "camera", "origin": [x, 0.273, -0.8], "id": k}))
            want = None
            while True:
                m = await asyncio.wait_for(ws.recv(), 10)
                if isinstance(m, str):
                    a = json.loads(m)
                    if a.get("ref") == k:
                        want = a["edit_seq"]
                elif want is not None and edit_seq(m) >= want:
                    lat.append((time.perf_counter() - t_send) * 1e3)
                    break
            await asyncio.sleep(0.05)
    req = urllib.request.Request(base + "/api/v1/sessions/" + s["id"], method="DELETE")
    req.add_header("Authorization", "Bearer " + s["token"])
    urllib.request.urlopen(req, timeout=10).read()
    lat.sort()
    return dict(w=w, h=h, p50=statistics.median(lat), p95=lat[int(0.95 * (len(lat) - 1))],
                mx=lat[-1], fps=fps, bytes=statistics.median(sizes), raw=w * h * 4)


async def sessions_at_once(base, n, seconds=3.0):
    """n sessions of 320x180 at once, each watched by one subscriber at
    30 frames/s: per-session ticks/s (from the status) and frames/s."""
    ss = [post(base, "/api/v1/sessions", {"scene": "builtin:cornell", "width": 320, "height": 180})
          for _ in range(n)]
    counts = [0] * n

    async def watch(k, s):
        url = base.replace("http://", "ws://") + "/api/v1/sessions/%s/stream?token=%s&fps=30" % (s["id"], s["token"])
        async with websockets.connect(url, max_size=1 << 26) as ws:
            t_end = time.time() + seconds
            while time.time() < t_end:
                try:
                    m = await asyncio.wait_for(ws.recv(), max(0.01, t_end - time.time()))
                except asyncio.TimeoutError:
                    break
                if isinstance(m, bytes):
                    counts[k] += 1

    def status(s):
        req = urllib.request.Request(base + "/api/v1/sessions/" + s["id"])
        req.add_header("Authorization", "Bearer " + s["token"])
        return json.loads(urllib.request.urlopen(req, timeout=10).read())
    t0 = [status(s)["ticks"] for s in ss]
    await asyncio.gather(*(watch(k, s) for k, s in enumerate(ss)))
    t1 = [status(s)["ticks"] for s in ss]
    for s in ss:
        req = urllib.request.Request(base + "/api/v1/sessions/" + s["id"], method="DELETE")
        req.add_header("Authorization", "Bearer " + s["token"])
        urllib.request.urlopen(req, timeout=10).read()
    ticks = [(b - a) / seconds for a, b in zip(t0, t1)]
    return dict(n=n, ticks=statistics.mean(ticks), ticks_min=min(ticks),
                fps=statistics.mean(counts) / seconds, fps_min=min(counts) / seconds)


def main():
    proc = subprocess.Popen(["build/rayd", "serve", "--port", "0"], stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        base = re.search(r"(http://\S+?)/?$", line.strip()).group(1)
        rows = [asyncio.run(measure(base, w, h)) for (w, h) in ((640, 360), (1280, 720))]
        many = [asyncio.run(sessions_at_once(base, n)) for n in (1, 2, 4, 8)]
    finally:
        proc.terminate()
        proc.wait(10)
    load = open("/proc/loadavg").read().split()[0]
    out = ["## Service (edit-to-frame latency, localhost)\n",
           "Reproduce with `make bench` (`/usr/bin/python3 tests/bench/bench_service.py "
           "tests/bench/RESULTS.md` rewrites only this section). %s, load average %s, "
           "%d CPUs. A session of builtin:cornell streams sdr-srgb RGBA8 + zstd to one "
           "python3-websockets subscriber at up to 60 frames/s; %d camera edits are sent "
           "over the socket, 50 ms apart; latency is from the send to the arrival of the "
           "first frame whose header's edit sequence covers the edit (the edit is applied "
           "before the next tick, then that tick's frame goes out at once). Goal at 640x360: "
           "p50 <= 30 ms, p95 <= 60 ms.\n\n" % (time.strftime("%Y-%m-%d %H:%M:%S %Z"), load,
                                                  os.cpu_count(), EDITS),
           "| size | p50 ms | p95 ms | max ms | frames/s (undisturbed) | bytes a frame (median) | raw bytes |\n",
           "|---|--:|--:|--:|--:|--:|--:|\n"]
    for r in rows:
        out.append("| %dx%d | **%.1f** | **%.1f** | %.1f | %.1f | %d | %d |\n" %
                   (r["w"], r["h"], r["p50"], r["p95"], r["mx"], r["fps"], r["bytes"], r["raw"]))
    out.append("\nSessions at once: each of N sessions (builtin:cornell, 320x180) is watched by "
               "one subscriber at 30 frames/s for 3 s; ticks/s per session from the status (one "
               "scheduler shares the pool round-robin, so a session's tick rate is about the "
               "single-session rate over N), frames/s as received.\n\n")
    out.append("| sessions | ticks/s per session (mean / min) | frames/s per subscriber (mean / min) |\n|--:|--:|--:|\n")
    for r in many:
        out.append("| %d | %.1f / %.1f | %.1f / %.1f |\n" % (r["n"], r["ticks"], r["ticks_min"], r["fps"], r["fps_min"]))
    out.append("\n")
    text = "".join(out)
    print(text)
    if RESULTS:
        old = open(RESULTS).read() if os.path.exists(RESULTS) else ""
        i = old.find("\n## Service")
        if i >= 0:
            j = old.find("\n## ", i + 1)
            new = old[:i + 1] + text + (old[j + 1:] if j >= 0 else "")
        else:
            new = old.rstrip("\n") + "\n\n" + text
        open(RESULTS, "w").write(new)


main()
