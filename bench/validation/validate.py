#!/usr/bin/env python3
"""Independent validation: arealight against Blender Cycles (direct light, one-sided emitters).

  python3 bench/validation/validate.py [--arealight BIN] [--scenes a,b] [--variants a,b]
      [--variant 'NAME=--flag value ...'] [--work DIR] [--images DIR] [--markdown FILE]
      [--brdf] [--cycles-timing] [--temporal] [--tv]

For every scene of scenes.json: Cycles renders it once (cached in the work folder), arealight
renders it once per variant with the same camera, and the metric is printed:

  PSNR (dB) on sRGB of the lit surfaces, after a least-squares exposure fit of the linear EXR:
  one scalar k minimising ||k*ours - cycles||^2 over the mask; the mask is the pixels Cycles
  covers (alpha > 0.5) minus emitters seen directly (Cycles' Emit pass or arealight's emission
  view) dilated by 3 px.

Extra studies: --brdf (Cornell box in Cycles with Principled vs pure Diffuse BSDF),
--cycles-timing (Cycles at 4 spp: time and PSNR against the converged image), --temporal
(mean frame-to-frame difference along a slow camera path, default settings vs exact reference),
--tv (region-by-region comparison of the TV room: emission view and lit surfaces).
"""

import argparse
import json
import math
import os
import shlex
import subprocess
import sys
import time

import numpy as np

try:
    import OpenImageIO as oiio
except ImportError:  # pragma: no cover
    sys.exit("validate.py: needs OpenImageIO's python module (apt: python3-openimageio)")

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)


# ---------------------------------------------------------------------------------------------
# images

def read_exr(path):
    """Returns {channel name: HxW float32 array}."""
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise RuntimeError("cannot open %s: %s" % (path, oiio.geterror()))
    spec = inp.spec()
    px = inp.read_image(0, 0, 0, spec.nchannels, oiio.FLOAT)
    inp.close()
    px = np.asarray(px, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels)
    return {name: px[:, :, i] for i, name in enumerate(spec.channelnames)}


def rgb(ch, prefix=""):
    return np.stack([ch[prefix + c] for c in "RGB"], axis=-1)


def read_cycles(path):
    ch = read_exr(path)
    p = "ViewLayer.Combined."
    return rgb(ch, p), ch[p + "A"], rgb(ch, "ViewLayer.Emit.")


def read_ours(path):
    return rgb(read_exr(path))


def srgb(x):
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def dilate(m, r):
    out = m.copy()
    h, w = m.shape
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            src = m[max(0, -dy):h - max(0, dy), max(0, -dx):w - max(0, dx)]
            out[max(0, dy):h - max(0, -dy), max(0, dx):w - max(0, -dx)] |= src
    return out


def make_mask(alpha, emit_cycles, emit_ours=None):
    emitters = emit_cycles.max(axis=-1) > 0.0
    if emit_ours is not None:
        emitters |= emit_ours.max(axis=-1) > 0.0
    return (alpha > 0.5) & ~dilate(emitters, 3)


def exposure_fit(ours, ref, mask):
    o, c = ours[mask], ref[mask]
    den = float((o * o).sum())
    return float((o * c).sum()) / den if den > 0 else 1.0


def psnr(ours, ref, mask, fit=True):
    k = exposure_fit(ours, ref, mask) if fit else 1.0
    d = srgb(k * ours)[mask] - srgb(ref)[mask]
    mse = float((d * d).mean())
    return (10.0 * math.log10(1.0 / mse) if mse > 0 else float("inf")), k


def write_png(path, img):
    img = np.ascontiguousarray(np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8))
    h, w, c = img.shape
    out = oiio.ImageOutput.create(path)
    out.open(path, oiio.ImageSpec(w, h, c, oiio.UINT8))
    out.write_image(img)
    out.close()


def diff_image(ours, ref, mask, k, gain=4.0):
    d = np.abs(srgb(k * ours) - srgb(ref)) * gain
    d[~mask] = np.array([0.1, 0.1, 0.25])
    return d


# ---------------------------------------------------------------------------------------------
# renderers

def run(cmd, log=None):
    t0 = time.time()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    dt = time.time() - t0
    if log:
        with open(log, "w") as f:
            f.write(" ".join(shlex.quote(c) for c in cmd) + "\n" + p.stdout)
    if p.returncode != 0:
        raise RuntimeError("failed (%d): %s\n%s" % (p.returncode, " ".join(cmd), p.stdout[-3000:]))
    return p.stdout, dt


def camera_flags(s, eye=None):
    return ["--eye", eye or s["eye"], "--target", s["target"], "--fov", str(s["fov"]),
            "--size", s["size"]]


def cycles(args, s, scene_file, out, samples, brdf="principled", extra=None):
    if os.path.exists(out) and not args.force_cycles:
        return None
    cmd = ["nice", args.blender, "-b", "--factory-startup", "-P",
           os.path.join(HERE, "cycles_render.py"), "--", "--scene", scene_file, "--out", out,
           "--eye=" + s["eye"], "--target=" + s["target"], "--fov", str(s["fov"]),
           "--size", s["size"], "--samples", str(samples), "--brdf", brdf]
    cmd += extra if extra is not None else [
        "--subdivide-textured-emitters", str(args.emitter_cuts)]
    if args.threads:
        cmd += ["--threads", str(args.threads)]
    text, _ = run(cmd, out + ".log")
    for line in text.splitlines():
        if line.startswith("CYCLES_SECONDS"):
            return float(line.split()[1])
    return None


def ours(args, s, scene_file, out, flags, eye=None):
    cmd = ["nice", args.arealight, "render", "--scene", scene_file] + camera_flags(s, eye) + \
        list(flags) + ["-o", out]
    _, dt = run(cmd, out + ".log")
    return dt


# ---------------------------------------------------------------------------------------------

def load_config(args):
    with open(os.path.join(HERE, "scenes.json")) as f:
        cfg = json.load(f)
    scenes = cfg["scenes"]
    if args.scenes:
        want = args.scenes.split(",")
        scenes = [s for s in scenes if s["name"] in want]
    variants = [(v["name"], v["flags"]) for v in cfg["variants"]]
    if args.variants:
        want = args.variants.split(",")
        variants = [v for v in variants if v[0] in want]
    for extra in args.variant:
        name, _, flags = extra.partition("=")
        variants.append((name.strip(), shlex.split(flags)))
    return scenes, variants


def scene_path(args, s):
    if "file" in s:
        return os.path.normpath(os.path.join(ROOT, s["file"]))
    return os.path.join(args.work, "scenes", s["generated"])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--arealight", default=os.environ.get(
        "AREALIGHT", os.path.join(ROOT, "build", "server", "arealight")))
    ap.add_argument("--blender", default=os.environ.get("BLENDER", "blender"))
    ap.add_argument("--work", default=os.path.join(ROOT, "build", "validation"))
    ap.add_argument("--scenes", default="")
    ap.add_argument("--variants", default="")
    ap.add_argument("--variant", action="append", default=[],
                    help="an extra variant: 'NAME=--flag value ...' (repeatable)")
    ap.add_argument("--samples", type=int, default=0, help="override Cycles' sample count")
    ap.add_argument("--threads", type=int, default=0, help="Cycles threads (0: all)")
    ap.add_argument("--force-cycles", action="store_true", help="re-render cached Cycles images")
    ap.add_argument("--emitter-cuts", type=int, default=7,
                    help="Cycles only: split textured emitters' edges this many times (0: off). "
                         "Cycles 3.4's light sampling misplaces the texture of a large emissive "
                         "triangle; see docs/validation.md")
    ap.add_argument("--images", default="", help="write side-by-side PNGs into this folder")
    ap.add_argument("--markdown", default="", help="write the table (markdown) to this file")
    ap.add_argument("--json", default="", help="write every number to this file")
    ap.add_argument("--brdf", action="store_true")
    ap.add_argument("--cycles-timing", action="store_true")
    ap.add_argument("--temporal", action="store_true")
    ap.add_argument("--temporal-frames", type=int, default=12)
    ap.add_argument("--tv", action="store_true")
    args = ap.parse_args()
    args.arealight = os.path.abspath(args.arealight)
    if not os.path.exists(args.arealight):
        sys.exit("validate.py: no arealight binary at %s (build it, or pass --arealight)" %
                 args.arealight)
    os.makedirs(os.path.join(args.work, "scenes"), exist_ok=True)
    import make_scenes
    make_scenes.write_all(os.path.join(args.work, "scenes"))

    scenes, variants = load_config(args)
    # A path inside the repository is recorded relative to it (results.json is committed).
    shown = os.path.relpath(args.arealight, ROOT)
    if shown.startswith(".."):
        shown = os.path.basename(args.arealight)
    results = {"arealight": shown, "scenes": {}}
    print("arealight: %s" % args.arealight)
    print("%-12s %-22s %8s %8s %9s" % ("scene", "variant", "PSNR dB", "k", "ours s"))
    for s in scenes:
        f = scene_path(args, s)
        wd = os.path.join(args.work, s["name"])
        os.makedirs(wd, exist_ok=True)
        samples = args.samples or s["samples"]
        cyc_path = os.path.join(wd, "cycles_%d.exr" % samples)
        t = cycles(args, s, f, cyc_path, samples)
        ref, alpha, emit_c = read_cycles(cyc_path)
        ours(args, s, f, os.path.join(wd, "emission.exr"), ["--view", "emission"])
        emit_o = read_ours(os.path.join(wd, "emission.exr"))
        mask = make_mask(alpha, emit_c, emit_o)
        res = {"cycles_samples": samples, "cycles_seconds": t, "mask_pixels": int(mask.sum()),
               "variants": {}}
        images = {}
        for name, flags in variants:
            out = os.path.join(wd, name.replace(" ", "_").replace("/", "_") + ".exr")
            try:
                dt = ours(args, s, f, out, flags)
                img = read_ours(out)
            except RuntimeError as e:  # one failed render (or a flag this build lacks)
                print("%-12s %-22s   failed: %s" % (s["name"], name, str(e).splitlines()[-1]),
                      flush=True)
                res["variants"][name] = {"error": str(e).splitlines()[-1], "flags": flags}
                continue
            p, k = psnr(img, ref, mask)
            res["variants"][name] = {"psnr": p, "k": k, "seconds": dt, "flags": flags}
            images[name] = (img, k)
            print("%-12s %-22s %8.2f %8.3f %9.2f" % (s["name"], name, p, k, dt), flush=True)
        results["scenes"][s["name"]] = res
        if args.images:
            os.makedirs(args.images, exist_ok=True)
            panels = [srgb(ref)]
            for name in ("default", "reference exact"):
                if name in images:
                    img, k = images[name]
                    panels += [srgb(k * img), diff_image(img, ref, mask, k)]
            write_png(os.path.join(args.images, s["name"] + ".png"), np.concatenate(panels, axis=1))
            if len(images) > 2:
                # Every variant's difference image, in the table's order, at half size.
                row = np.concatenate([diff_image(img, ref, mask, k)
                                      for img, k in images.values()], axis=1)
                h2, w2 = row.shape[0] // 2 * 2, row.shape[1] // 2 * 2
                row = row[:h2, :w2].reshape(h2 // 2, 2, w2 // 2, 2, 3).mean(axis=(1, 3))
                write_png(os.path.join(args.images, s["name"] + "_variants_diff.png"), row)

    if args.brdf:
        results["brdf"] = brdf_study(args)
    if args.cycles_timing:
        results["cycles_timing"] = cycles_timing(args)
    if args.temporal:
        results["temporal"] = temporal(args)
    if args.tv:
        results["tv"] = tv_study(args)

    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(markdown_table(results, variants))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


def markdown_table(results, variants):
    names = list(results["scenes"])
    lines = ["| variant | " + " | ".join(names) + " |",
             "| --- |" + " ---: |" * len(names)]
    for v, _ in variants:
        cells = []
        for n in names:
            r = results["scenes"][n]["variants"].get(v)
            cells.append("%.1f" % r["psnr"] if r and "psnr" in r else "")
        lines.append("| %s | %s |" % (v, " | ".join(cells)))
    return "\n".join(lines) + "\n"


def cornell(args):
    with open(os.path.join(HERE, "scenes.json")) as f:
        s = next(x for x in json.load(f)["scenes"] if x["name"] == "cornell")
    return s, scene_path(args, s), os.path.join(args.work, "cornell")


def brdf_study(args):
    """Our Lambert + GGX against what Cycles does with the same glTF, on the Cornell box:
    Cycles Principled as imported (the file's KHR_materials_specular/ior give it no specular
    lobe), Principled with the default specular 0.5 (F0 0.04, as ours: the file without those
    extensions), and a pure Lambert Diffuse BSDF; and those Cycles images against each other."""
    s, f, wd = cornell(args)
    os.makedirs(wd, exist_ok=True)
    samples = args.samples or s["samples"]
    plain = os.path.join(args.work, "scenes", "cornell_plain.glb")
    paths = {"principled": (f, "principled"), "principled_f0_0.04": (plain, "principled"),
             "diffuse": (f, "diffuse")}
    imgs = {}
    for name, (scene_file, brdf) in paths.items():
        path = os.path.join(wd, "cycles_%s_%d.exr" % (name, samples))
        if name == "principled":
            path = os.path.join(wd, "cycles_%d.exr" % samples)
        cycles(args, s, scene_file, path, samples, brdf=brdf)
        imgs[name] = read_cycles(path)
    _, alpha, emit = imgs["principled"]
    mask = make_mask(alpha, emit)
    out = {}
    for a, b in (("diffuse", "principled"), ("principled_f0_0.04", "principled"),
                 ("diffuse", "principled_f0_0.04")):
        p, k = psnr(imgs[a][0], imgs[b][0], mask)
        out["cycles %s vs cycles %s" % (a, b)] = {"psnr": p, "k": k}
    exact = os.path.join(wd, "reference_exact.exr")
    if not os.path.exists(exact):
        ours(args, s, f, exact, ["--reference", "exact"])
    img = read_ours(exact)
    for b in imgs:
        p, k = psnr(img, imgs[b][0], mask)
        out["exact vs cycles %s" % b] = {"psnr": p, "k": k}
    for key, v in out.items():
        print("BRDF: %-45s %6.2f dB (k %.4f)" % (key, v["psnr"], v["k"]))
    return out


def cycles_timing(args):
    s, f, wd = cornell(args)
    samples = args.samples or s["samples"]
    conv = os.path.join(wd, "cycles_%d.exr" % samples)
    cycles(args, s, f, conv, samples)
    ref, alpha, emit = read_cycles(conv)
    mask = make_mask(alpha, emit)
    out = {}
    for spp in (4, 16, 64):
        path = os.path.join(wd, "cycles_timing_%d.exr" % spp)
        if os.path.exists(path):
            os.remove(path)
        cycles(args, s, f, path, spp)
        img, _, _ = read_cycles(path)
        render_s = cycles_render_time(path)
        out[spp] = {"psnr": psnr(img, ref, mask)[0], "render_s": render_s}
        print("Cycles %4d spp: %.2f dB against %d spp, render %.2f s" % (
            spp, out[spp]["psnr"], samples, render_s))
    out[samples] = {"render_s": cycles_render_time(conv)}
    print("Cycles %4d spp: render %.2f s" % (samples, out[samples]["render_s"]))
    # arealight's default settings on the same frame, in the same run: the PSNR against the same
    # converged image and the pipeline's time of a warm frame (the stage sum of --timings after
    # --warm-up 2, as a daemon renders them: shaders compiled, Embree or GPU copies built), median
    # of 5 processes.
    ours_ms = []
    for k in range(5):
        exr = os.path.join(wd, "timing_default.exr")
        timings = os.path.join(wd, "timing_default_%d.json" % k)
        ours(args, s, f, exr, ["--warm-up", "2", "--timings", timings])
        with open(timings) as t:
            stages = json.load(t)
        ours_ms.append(sum(v for v in stages.values() if isinstance(v, (int, float))))
    img = read_ours(os.path.join(wd, "timing_default.exr"))
    p, _ = psnr(img, ref, mask)
    ms = float(np.median(ours_ms))
    out["arealight_default"] = {"psnr": p, "pipeline_ms": ms, "runs_ms": ours_ms}
    print("arealight default: %.2f dB against %d spp, pipeline %.1f ms (median of 5; Cycles 4 spp "
          "took %.0fx as long)" % (p, samples, ms, 1000.0 * out[4]["render_s"] / max(ms, 1e-9)))
    return out


def cycles_render_time(path):
    inp = oiio.ImageInput.open(path)
    v = inp.spec().getattribute("cycles.ViewLayer.render_time")
    inp.close()
    if not v:
        return float("nan")
    parts = [float(x) for x in str(v).split(":")]
    sec = 0.0
    for x in parts:
        sec = sec * 60.0 + x
    return sec


def temporal(args):
    """Mean |frame(i+1) - frame(i)| in 8-bit sRGB along a slow sideways dolly of the camera,
    on the lit surfaces of the Cornell box (fixed exposure, no fit)."""
    s, f, wd = cornell(args)
    td = os.path.join(wd, "temporal")
    os.makedirs(td, exist_ok=True)
    ex, ey, ez = (float(c) for c in s["eye"].split(","))
    n = args.temporal_frames
    eyes = ["%.4f,%.4f,%.4f" % (ex - 0.1 + 0.2 * i / (n - 1), ey, ez) for i in range(n)]
    out = {"frames": n, "step_m": 0.2 / (n - 1)}
    samples = args.samples or s["samples"]
    _, alpha, emit = read_cycles(os.path.join(wd, "cycles_%d.exr" % samples))
    mask = make_mask(alpha, emit)
    seq = {}
    for name, flags in (("default", []), ("reference exact", ["--reference", "exact"])):
        frames = []
        for i, e in enumerate(eyes):
            path = os.path.join(td, "%s_%02d.exr" % (name.replace(" ", "_"), i))
            ours(args, s, f, path, flags, eye=e)
            frames.append(srgb(read_ours(path)) * 255.0)
        diffs = [float(np.abs(frames[i + 1] - frames[i])[mask].mean()) for i in range(n - 1)]
        seq[name] = frames
        out[name] = {"mean": float(np.mean(diffs)), "max": float(np.max(diffs))}
        print("temporal %-16s mean frame-to-frame |diff| %.3f (max %.3f) of 255" % (
            name, out[name]["mean"], out[name]["max"]))
    # Flicker: how much the default's error against the exact reference changes between frames
    # (motion common to both cancels).
    err = [a - b for a, b in zip(seq["default"], seq["reference exact"])]
    fl = [float(np.abs(err[i + 1] - err[i])[mask].mean()) for i in range(n - 1)]
    out["flicker"] = {"mean": float(np.mean(fl)), "max": float(np.max(fl)),
                      "mean_abs_error": float(np.mean([np.abs(e)[mask].mean() for e in err]))}
    print("temporal flicker of default - exact: mean %.3f (max %.3f) of 255; mean |default - "
          "exact| %.3f" % (out["flicker"]["mean"], out["flicker"]["max"],
                            out["flicker"]["mean_abs_error"]))
    return out


def scene_cfg(name):
    with open(os.path.join(HERE, "scenes.json")) as f:
        return next(x for x in json.load(f)["scenes"] if x["name"] == name)


def project(s, p):
    """Pixel (row, column) of glTF point p for scene s's camera (up +Y)."""
    eye = np.array([float(c) for c in s["eye"].split(",")])
    tgt = np.array([float(c) for c in s["target"].split(",")])
    w, h = (int(c) for c in s["size"].split("x"))
    f = (tgt - eye) / np.linalg.norm(tgt - eye)
    r = np.cross(f, [0.0, 1.0, 0.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = np.asarray(p, dtype=float) - eye
    t = math.tan(math.radians(s["fov"]) / 2)
    x, y = d.dot(r) / d.dot(f) / (t * w / h), d.dot(u) / d.dot(f) / t
    return int((1 - y) / 2 * h), int((x + 1) / 2 * w)


def tv_study(args):
    """Where the TV's colours land. 1: the TV room seen directly, per quadrant. 2: the Cornell box
    with the TV: our exact reference against Cycles with the TV as imported (2 triangles), split
    into small triangles (the default here), and found by BSDF sampling only (no light
    sampling); then mean colours of ceiling patches, where left and right must differ."""
    out = {}
    s = scene_cfg("tv_room")
    wd = os.path.join(args.work, "tv_room")
    samples = args.samples or s["samples"]
    ref, alpha, emit_c = read_cycles(os.path.join(wd, "cycles_%d.exr" % samples))
    emit_o = read_ours(os.path.join(wd, "emission.exr"))
    final = read_ours(os.path.join(wd, "reference_exact.exr"))
    tv = (emit_c.max(axis=-1) > 0) & (emit_o.max(axis=-1) > 0)
    ys, xs = np.nonzero(tv)
    if len(ys):
        y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
        ym, xm = (y0 + y1) // 2, (x0 + x1) // 2
        quads = {"top-left": (slice(y0 + 2, ym - 1), slice(x0 + 2, xm - 1)),
                 "top-right": (slice(y0 + 2, ym - 1), slice(xm + 1, x1 - 2)),
                 "bottom-left": (slice(ym + 1, y1 - 2), slice(x0 + 2, xm - 1)),
                 "bottom-right": (slice(ym + 1, y1 - 2), slice(xm + 1, x1 - 2))}
        print("TV room, the TV seen directly (linear radiance): Cycles | arealight exact")
        for q, (sy, sx) in quads.items():
            c = ref[sy, sx].reshape(-1, 3).mean(axis=0)
            o = final[sy, sx].reshape(-1, 3).mean(axis=0)
            out["tv_room direct " + q] = {"cycles": c.tolist(), "ours": o.tolist()}
            print("  %-12s %s | %s" % (q, np.round(c, 3), np.round(o, 3)))

    s = scene_cfg("cornell_tv")
    wd = os.path.join(args.work, "cornell_tv")
    samples = args.samples or s["samples"]
    f = scene_path(args, s)
    plain = os.path.join(args.work, "scenes", "cornell_tv_plain.glb")
    runs = {  # name: (scene file, samples, Cycles flags)
        "as imported, 2 triangles": (f, samples, ["--subdivide-textured-emitters", "0"]),
        "split into 128 triangles": (f, samples, None),
        "specular 0.5, 2 triangles": (plain, samples, ["--subdivide-textured-emitters", "0"]),
        "specular 0.5, 128 triangles": (plain, samples, None),
        "specular 0.5, BSDF sampling only": (plain, 4 * samples, ["--no-light-sampling"]),
    }
    imgs = {}
    for i, (name, (scene_file, spp, extra)) in enumerate(runs.items()):
        path = os.path.join(wd, "cycles_%d.exr" % spp) if extra is None and scene_file == f \
            else os.path.join(wd, "cycles_study%d_%d.exr" % (i, spp))
        cycles(args, s, scene_file, path, spp, extra=extra)
        imgs[name] = read_cycles(path)
    exact = read_ours(os.path.join(wd, "reference_exact.exr"))
    emit_o = read_ours(os.path.join(wd, "emission.exr"))
    _, alpha, emit_c = imgs["split into 128 triangles"]
    mask = make_mask(alpha, emit_c, emit_o)
    print("Cornell box + TV: arealight --reference exact against Cycles")
    for name, (img, _, _) in imgs.items():
        p, k = psnr(exact, img, mask)
        out["cornell_tv exact vs cycles " + name] = {"psnr": p, "k": k}
        print("  %-34s %6.2f dB  k %.3f" % (name, p, k))
    print("Cornell box + TV: mean linear RGB of 7x7-pixel ceiling patches (y = 1.99)")
    patches = {}
    for z in (-0.3, 0.0):
        for x in (-0.3, 0.3):
            r, c = project(s, (x, 1.99, z))
            row = {n: im[r - 3:r + 4, c - 3:c + 4].reshape(-1, 3).mean(axis=0).tolist()
                   for n, (im, _, _) in imgs.items()}
            row["arealight exact"] = exact[r - 3:r + 4, c - 3:c + 4].reshape(-1, 3).mean(axis=0).tolist()
            patches["x %+.1f z %+.1f" % (x, z)] = row
            print("  x %+.1f z %+.1f" % (x, z))
            for n, v in row.items():
                print("    %-34s %s" % (n, np.round(v, 3)))
    out["cornell_tv ceiling patches"] = patches
    return out


if __name__ == "__main__":
    main()
