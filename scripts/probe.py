#!/usr/bin/env python3
"""Attacks a running arealightd with issue 9's probes and the earlier hostile inputs; prints one
line per probe (what was sent, what came back, whether that is the expected refusal) and whether
the daemon still answers /v1/health afterwards. Python 3 standard library only.

  arealightd --port 8080 --threads 16 --max-upload-mb 8 --max-scenes-mb 256 --max-vpls 256 &
  scripts/probe.py --port 8080 [--token T] [--upload-mb 8] [--threads 16]
  scripts/probe.py --port 8080 --load 60 --clients 16 --pid PID   # load: 5xx count, RSS drift

Exit status 0 when every probe got its expected answer and the daemon answered after each one.
"""
import argparse
import base64
import gzip
import http.client
import json
import os
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import zlib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ARGS = None


def conn(timeout=60):
    return http.client.HTTPConnection(ARGS.host, ARGS.port, timeout=timeout)


def headers(extra=None):
    h = {}
    if ARGS.token:
        h["Authorization"] = "Bearer " + ARGS.token
    h.update(extra or {})
    return h


def call(method, path, body=None, ctype=None, extra=None, timeout=60):
    c = conn(timeout)
    h = headers(extra)
    if ctype:
        h["Content-Type"] = ctype
    c.request(method, path, body=body, headers=h)
    r = c.getresponse()
    data = r.read()
    c.close()
    return r.status, data


def raw(data, read=True, timeout=20):
    """Sends bytes on a fresh socket; the status line's code (or -1) and the bytes read."""
    s = socket.create_connection((ARGS.host, ARGS.port), timeout=timeout)
    try:
        s.sendall(data)
        if not read:
            return -1, b""
        out = b""
        while True:
            try:
                k = s.recv(65536)
            except (socket.timeout, ConnectionError):
                break
            if not k:
                break
            out += k
        code = int(out[9:12]) if out.startswith(b"HTTP/1.1 ") else -1
        return code, out
    finally:
        s.close()


def alive():
    try:
        return call("GET", "/v1/health", timeout=30)[0] == 200
    except Exception:
        return False


def png(w, h, rgb=(200, 100, 50)):
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    row = b"\x00" + bytes(rgb) * w
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(row * h, 9)) + chunk(b"IEND", b""))


def glb(doc, bin_bytes=b""):
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    bin_bytes += b"\0" * (-len(bin_bytes) % 4)
    body = struct.pack("<I", len(js)) + b"JSON" + js
    if bin_bytes:
        body += struct.pack("<I", len(bin_bytes)) + b"BIN\0" + bin_bytes
    return b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body


PATH = {"keyframes": [{"time": 0, "eye": [0, 1, 3], "target": [0, 1, 0]},
                      {"time": 1, "eye": [1, 1, 3], "target": [0, 1, 0]}]}
RESULTS = []


def probe(name, expect):
    """Decorator: runs the probe, records (name, got, ok, alive)."""
    def wrap(fn):
        try:
            got = fn()
        except Exception as e:  # a dropped connection is an answer too
            got = "error: %s" % type(e).__name__
        ok = expect(got)
        up = alive()
        RESULTS.append((name, got, ok, up))
        print("%-46s %-34s %-4s daemon %s" % (name, str(got)[:34], "ok" if ok else "FAIL",
                                             "answers" if up else "DOWN"), flush=True)
        return fn
    return wrap


def is_(*codes):
    return lambda got: got in codes


def run_probes():
    mb = ARGS.upload_mb
    deep = "[" * 200000 + "]" * 200000

    probe("glTF asset.extras nested 200000 deep", is_(400))(
        lambda: call("POST", "/v1/scenes", '{"asset":{"version":"2.0","extras":%s}}' % deep,
                     "model/gltf+json")[0])
    probe("render body nested 100000 deep", is_(400))(
        lambda: call("POST", "/v1/scenes/demo/render", '{"camera":%s}' % ("[" * 100000 + "]" * 100000),
                     "application/json")[0])

    def make_mp4(source):
        """A one-second MP4 from an ffmpeg lavfi source in a temporary file; None if ffmpeg fails."""
        fd, path = tempfile.mkstemp(suffix=".mp4")
        os.close(fd)
        try:
            subprocess.run(["ffmpeg", "-loglevel", "error", "-y", "-f", "lavfi", "-i", source,
                            "-pix_fmt", "yuv420p", path], check=True)
            return path
        except Exception:
            os.unlink(path)
            return None

    secret = make_mp4("color=c=green:size=32x32:rate=4:duration=1") or "/nonexistent.mp4"
    mpd = ('<?xml version="1.0"?><MPD xmlns="urn:mpeg:dash:schema:mpd:2011" type="static" '
           'mediaPresentationDuration="PT1S"><Period><AdaptationSet mimeType="video/mp4">'
           '<Representation id="0" bandwidth="1"><BaseURL>file:%s</BaseURL></Representation>'
           '</AdaptationSet></Period></MPD>' % secret)
    probe("DASH manifest sent as video/mp4", is_(400))(
        lambda: call("PUT", "/v1/scenes/demo/lights/screen/texture", mpd, "video/mp4")[0])
    probe("ffconcat list sent as video/mp4", is_(400))(
        lambda: call("PUT", "/v1/scenes/demo/lights/screen/texture",
                     "ffconcat version 1.0\nfile '%s'\n" % secret, "video/mp4")[0])
    big = make_mp4("color=c=red:size=4112x16:rate=1:duration=1")
    if big:
        probe("MP4 with 4112-wide frames", is_(400))(
            lambda: call("PUT", "/v1/scenes/demo/lights/screen/texture", open(big, "rb").read(),
                         "video/mp4")[0])
    for f in (secret, big):
        if f and os.path.exists(f):
            os.unlink(f)

    def chunked():
        s = socket.create_connection((ARGS.host, ARGS.port), timeout=20)
        try:
            s.sendall(b"POST /v1/scenes HTTP/1.1\r\nHost: %s\r\nContent-Type: model/gltf-binary\r\n"
                      b"Transfer-Encoding: chunked\r\n%s\r\n" % (ARGS.host.encode(), auth_line()))
            sent = 0
            try:  # upload limit + 1 MiB, as long as the daemon keeps reading
                for _ in range(mb + 1):
                    s.sendall(b"100000\r\n" + b"x" * 0x100000 + b"\r\n")
                    sent += 1
                s.sendall(b"0\r\n\r\n")
            except OSError:
                pass
            try:
                out = s.recv(4096)
            except OSError:
                out = b""
            code = int(out[9:12]) if out.startswith(b"HTTP/1.1 ") else -1
            return "%d, %d MiB sent" % (code, sent)
        finally:
            s.close()
    probe("chunked body of upload limit + 1 MiB", lambda g: g.startswith(("411", "413")))(chunked)
    bomb = gzip.compress(b"\0" * (52 << 20), 9)
    probe("gzip body %d KB inflating to 52 MiB" % (len(bomb) >> 10), is_(415, 413))(
        lambda: call("POST", "/v1/scenes", bomb, "model/gltf-binary",
                     {"Content-Encoding": "gzip"})[0])

    def header_flood():
        s = socket.create_connection((ARGS.host, ARGS.port), timeout=20)
        sent = 0
        try:
            s.sendall(b"GET /v1/health HTTP/1.1\r\nX-A: ")
            block = b"a" * (1 << 20)
            while sent < (400 << 20):
                s.sendall(block)
                sent += len(block)
        except (ConnectionError, socket.timeout, BrokenPipeError):
            pass
        finally:
            s.close()
        return "cut after %d MiB" % (sent >> 20) if sent < (400 << 20) else "read 400 MiB"
    probe("header line with no newline (400 MiB)", lambda g: g.startswith("cut"))(header_flood)

    ranges = "bytes=0-300" + ",0-300" * 4000
    probe("4000 ranges on /v1/health", lambda g: g[0] in (200, 400, 431) and g[1] < 4096)(
        lambda: (lambda r: (r[0], len(r[1])))(call("GET", "/v1/health", extra={"Range": ranges})))
    probe("900 ranges on /v1/health", lambda g: g[0] == 200 and g[1] < 4096)(
        lambda: (lambda r: (r[0], len(r[1])))(
            call("GET", "/v1/health", extra={"Range": "bytes=0-300" + ",0-300" * 900})))

    zeros = {"asset": {"version": "2.0"},
             "accessors": [{"componentType": 5126, "count": 13000000, "type": "VEC3"}],
             "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
             "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]}
    probe("accessor without bufferView, 13M vertices", is_(400))(
        lambda: call("POST", "/v1/scenes", json.dumps(zeros), "model/gltf+json")[0])
    anim = {"asset": {"version": "2.0"},
            "buffers": [{"byteLength": 8, "uri": "data:application/octet-stream;base64,AAAAAAAAgD8="}],
            "bufferViews": [{"buffer": 0, "byteLength": 8}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR",
                           "min": [0], "max": [1]},
                          {"componentType": 5126, "count": 4000000, "type": "VEC4"}],
            "nodes": [{}], "scenes": [{"nodes": [0]}],
            "animations": [{"channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}] * 50,
                            "samplers": [{"input": 0, "output": 1}]}]}
    probe("animation channels sharing 4M unbacked keys", is_(400))(
        lambda: call("POST", "/v1/scenes", json.dumps(anim), "model/gltf+json")[0])
    probe("GLB: 64 buffers sharing one BIN chunk", is_(400))(
        lambda: call("POST", "/v1/scenes", glb({"asset": {"version": "2.0"},
                                                "buffers": [{"byteLength": 1 << 20}] * 64},
                                               b"\0" * (1 << 20)), "model/gltf-binary")[0])

    def textures():
        codes = []
        for i in range(24):
            s, b = call("POST", "/v1/scenes/demo/lights", json.dumps(
                {"position": [0, 1.5, 0], "size": [0.1, 0.1],
                 "texture": base64.b64encode(png(4096, 4096)).decode()}), "application/json")
            codes.append(s)
            if s != 201:
                break
        _, b = call("GET", "/v1/scenes/demo")
        return "%s, %d MB" % (codes[-1], json.loads(b)["bytes"] >> 20)
    probe("24 textured lights of 4096^2 on one scene", lambda g: g.startswith(("413", "429")))(textures)

    def lights():
        for i in range(400):
            s, _ = call("POST", "/v1/scenes/demo/lights",
                        json.dumps({"position": [0, 1.5, 0], "size": [0.05, 0.05]}), "application/json")
            if s != 201:
                return "%d after %d" % (s, i)
        return "400 lights added"
    probe("lights past --max-vpls", lambda g: g.startswith("429"))(lights)

    def long_path(end):
        p = dict(PATH)
        p["keyframes"] = [PATH["keyframes"][0], dict(PATH["keyframes"][1], time=end)]
        s, b = call("POST", "/v1/scenes/demo/paths", json.dumps(p), "application/json")
        if s != 201:
            return s
        return call("GET", json.loads(b)["stream"] + "?size=16x16&format=ndjson", timeout=30)[0]
    probe("path ending at t=1e6 (default frames)", is_(400, 429))(lambda: long_path(1e6))
    probe("path ending at t=1e30", is_(400, 429))(lambda: long_path(1e30))

    def paths():
        for i in range(300):
            s, _ = call("POST", "/v1/scenes/demo/paths", json.dumps(PATH), "application/json")
            if s != 201:
                return "%d after %d" % (s, i)
        return "300 paths"
    probe("camera paths per scene", lambda g: g.startswith("429"))(paths)

    def sessions():
        for i in range(300):
            s, _ = call("POST", "/v1/scenes/demo/sessions", "{}", "application/json")
            if s != 201:
                return "%d after %d" % (s, i)
        return "300 sessions"
    probe("sessions per scene", lambda g: g.startswith("429"))(sessions)

    def stream_after_delete():
        cornell = os.path.join(ROOT, "..", "shared", "scenes", "cornell-box-original",
                               "CornellBox-Original.glb")
        s, _ = call("PUT", "/v1/scenes/probe-victim", open(cornell, "rb").read(), "model/gltf-binary")
        if s not in (200, 201):
            return "upload %d" % s
        s, b = call("POST", "/v1/scenes/probe-victim/paths",
                    json.dumps({"keyframes": [PATH["keyframes"][0],
                                              dict(PATH["keyframes"][1], time=100)]}), "application/json")
        c = conn(120)
        c.request("GET", json.loads(b)["stream"] + "?size=8x8&vpls=4&format=ndjson&frames=3000",
                  headers=headers())
        r = c.getresponse()
        lines = 0
        for line in r:
            lines += 1
            if lines == 2:
                call("DELETE", "/v1/scenes/probe-victim")
        c.close()
        return "%d of 3000 frames" % lines
    probe("path stream after its scene's DELETE", lambda g: "of" in g and int(g.split()[0]) < 3000)(
        stream_after_delete)

    def slowloris():
        # --threads uploads whose bodies trickle hold every worker of the main pool; --threads+4
        # more connections trickle their headers. Health and metrics must still answer.
        socks, uploads = [], []
        for i in range(ARGS.threads):
            try:
                s = socket.create_connection((ARGS.host, ARGS.port), timeout=5)
                h = "".join("%s: %s\r\n" % kv for kv in headers().items())
                s.sendall(("PUT /v1/scenes/probe-slow%d HTTP/1.1\r\nHost: 127.0.0.1\r\n%s"
                           "Content-Type: model/gltf-binary\r\nContent-Length: 1000000\r\n\r\n"
                           "glTF" % (i, h)).encode())
                uploads.append(s)
            except OSError:
                pass
        for _ in range(ARGS.threads + 4):
            try:
                s = socket.create_connection((ARGS.host, ARGS.port), timeout=5)
                s.sendall(b"GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n")
                socks.append(s)
            except OSError:
                pass
        stop = threading.Event()

        def dribble():
            while not stop.is_set():
                for s in socks + uploads:
                    try:
                        s.sendall(b"X")
                    except OSError:
                        pass
                time.sleep(0.5)
        t = threading.Thread(target=dribble)
        t.start()
        time.sleep(1)
        t0 = time.time()
        try:
            code = "%d,%d" % (call("GET", "/v1/health", timeout=30)[0],
                              call("GET", "/metrics", timeout=30)[0])
        except Exception:
            code = "timeout"
        took = time.time() - t0
        stop.set()
        t.join()
        for s in socks + uploads:
            s.close()
        return "%s in %.1f s (%d+%d slow)" % (code, took, len(socks), len(uploads))
    probe("slowloris + every worker held by an upload", lambda g: g.startswith("200,200"))(
        slowloris)

    probe("frame 4096^2, full, 4096 VPLs, 64 march", is_(400))(
        lambda: call("POST", "/v1/scenes/demo/render", json.dumps(
            {"width": 4096, "height": 4096, "settings": {"mode": "full", "vpls": 4096,
                                                         "march_samples": 64}}),
            "application/json")[0])
    probe("Host: attacker.example (DNS rebinding)", is_(421))(
        lambda: call("GET", "/v1/scenes", extra={"Host": "attacker.example"})[0])
    probe("text/plain JSON body (cross-site form)", is_(415))(
        lambda: call("POST", "/v1/scenes/demo/paths", json.dumps(PATH), "text/plain")[0])
    if ARGS.token:
        probe("?access_token on a non-stream route", is_(401))(
            lambda: (lambda c: (c.request("GET", "/v1/scenes?access_token=" + ARGS.token),
                                c.getresponse().status)[1])(conn()))

    def ids():
        cornell = os.path.join(ROOT, "..", "shared", "scenes", "cornell-box-original",
                               "CornellBox-Original.glb")
        s, b = call("POST", "/v1/scenes", open(cornell, "rb").read(), "model/gltf-binary")
        if s != 201:
            return s
        scene = json.loads(b)["id"]
        s, b = call("POST", "/v1/scenes/%s/paths" % scene, json.dumps(PATH), "application/json")
        path = json.loads(b)["id"] if s == 201 else ""
        call("DELETE", "/v1/scenes/" + scene)
        return "%s %s" % (scene, path)
    probe("generated ids (scene, path)",
          lambda g: isinstance(g, str) and all(len(x) >= 22 for x in g.split(" ")))(ids)

    # The earlier hostile corpus: path escapes, broken containers, the fuzz seeds.
    probe("buffer uri ../../../etc/passwd", is_(400))(
        lambda: call("POST", "/v1/scenes", json.dumps(
            {"asset": {"version": "2.0"}, "buffers": [{"uri": "../../../etc/passwd",
                                                       "byteLength": 10}]}),
            "model/gltf+json")[0])
    probe("truncated GLB header", is_(400))(
        lambda: call("POST", "/v1/scenes", b"glTF\x02\0\0\0\xff\xff\xff\x7f", "model/gltf-binary")[0])
    probe("PNG header then garbage as texture", is_(400))(
        lambda: call("PUT", "/v1/scenes/demo/lights/0/texture", b"\x89PNG\r\n\x1a\n" + os.urandom(4096),
                     "image/png")[0])
    corpus = os.path.join(ROOT, "tests", "fuzz", "corpus")
    types = {"gltf": ("POST", "/v1/scenes", "model/gltf+json"),
             "image": ("PUT", "/v1/scenes/demo/lights/0/texture", "image/png"),
             "video": ("PUT", "/v1/scenes/demo/lights/0/texture", "video/mp4"),
             "json_bodies": ("POST", "/v1/scenes/demo/render", "application/json")}
    for sub, (method, path, ctype) in sorted(types.items()):
        d = os.path.join(corpus, sub)
        if not os.path.isdir(d):
            continue
        def send_all(d=d, method=method, path=path, ctype=ctype):
            codes = set()
            for f in sorted(os.listdir(d)):
                codes.add(call(method, path, open(os.path.join(d, f), "rb").read(), ctype)[0])
            return ",".join(str(c) for c in sorted(codes))
        probe("corpus %s/* (%d files)" % (sub, len(os.listdir(d))),
              lambda g: all(int(c) < 500 for c in g.split(",")))(send_all)


def auth_line():
    return ("Authorization: Bearer %s\r\n" % ARGS.token).encode() if ARGS.token else b""


def rss_kb(pid):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def load(seconds, clients):
    """Mixed renders, uploads and streams from `clients` threads; counts statuses."""
    cornell = open(os.path.join(ROOT, "..", "shared", "scenes", "cornell-box-original",
                                "CornellBox-Original.glb"), "rb").read()
    counts = {}
    lock = threading.Lock()
    stop = time.time() + seconds
    s, b = call("POST", "/v1/scenes/demo/paths", json.dumps(PATH), "application/json")
    stream = json.loads(b)["stream"]

    def worker(i):
        n = 0
        while time.time() < stop:
            kind = n % 3
            n += 1
            try:
                if kind == 0:
                    code, _ = call("POST", "/v1/scenes/demo/render", json.dumps(
                        {"width": 96, "height": 96, "settings": {"vpls": 32}}), "application/json")
                elif kind == 1:
                    code, _ = call("PUT", "/v1/scenes/load-%d" % (i % 4), cornell, "model/gltf-binary")
                else:
                    code, _ = call("GET", stream + "?size=64x64&vpls=16&frames=5&format=ndjson")
            except Exception as e:
                code = type(e).__name__
            with lock:
                counts[code] = counts.get(code, 0) + 1
    threads = [threading.Thread(target=worker, args=(i,)) for i in range(clients)]
    for t in threads:
        t.start()
    rss = []
    t0 = time.time()
    while any(t.is_alive() for t in threads):
        time.sleep(5)
        if ARGS.pid:
            rss.append((time.time() - t0, rss_kb(ARGS.pid)))
    for t in threads:
        t.join()
    print("load: %d clients, %d s: %s" % (clients, seconds, json.dumps(
        {str(k): v for k, v in sorted(counts.items(), key=lambda kv: str(kv[0]))})))
    fivexx = sum(v for k, v in counts.items() if isinstance(k, int) and k >= 500)
    print("5xx answers: %d" % fivexx)
    if rss:
        warm = [r for t, r in rss if t >= 10]
        if warm:
            base, last, peak = warm[0], warm[-1], max(warm)
            print("RSS after warm-up %d MiB, at end %d MiB (%+.1f%%), peak %d MiB" %
                  (base >> 10, last >> 10, 100.0 * (last - base) / base, peak >> 10))
    return fivexx == 0


def main():
    global ARGS
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8080)
    p.add_argument("--token", default=os.environ.get("AREALIGHT_TOKEN", ""))
    p.add_argument("--upload-mb", type=int, default=8, help="the daemon's --max-upload-mb")
    p.add_argument("--threads", type=int, default=16, help="the daemon's --threads")
    p.add_argument("--load", type=int, default=0, help="seconds of mixed load instead of probes")
    p.add_argument("--clients", type=int, default=16)
    p.add_argument("--pid", type=int, default=0, help="the daemon's pid, to sample its RSS")
    ARGS = p.parse_args()
    if ARGS.load:
        sys.exit(0 if load(ARGS.load, ARGS.clients) else 1)
    run_probes()
    bad = [r for r in RESULTS if not (r[2] and r[3])]
    print("%d probes, %d unexpected, daemon %s" % (len(RESULTS), len(bad),
                                                    "answers" if alive() else "DOWN"))
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
