#!/usr/bin/env python3
"""Tables of a bench/rerun.sh run: OUT/summary.md, and OUT/stages.png with gnuplot.

    bench/rerun_summary.py OUT

The headline pairs (demo and Cornell box, old and new builds alternated) become one table of
multires, full and their ratio per run, and a table of stage medians; the other studies' printed
tables are copied as they are. Missing studies are skipped, so a partial run still summarises.
"""
import json
import os
import re
import shutil
import statistics
import subprocess
import sys


def load(out, name):
    path = os.path.join(out, name)
    if not os.path.exists(path):
        return None
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def rows(doc, mode):
    return [r for r in (doc or {}).get("rows", []) if r.get("mode") == mode]


def runs(out, prefix, build):
    """The JSON documents of prefix_<i>_<build>.json, i = 1, 2, ..."""
    docs, i = [], 1
    while True:
        doc = load(out, f"{prefix}_{i}_{build}.json")
        if doc is None:
            return docs
        docs.append(doc)
        i += 1


def stage_order():
    """The stage names in the order renderer/stages.h lists them (JSON objects lose the order)."""
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "renderer", "stages.h")
    try:
        with open(path) as f:
            return re.findall(r'=\s*"([a-z_]+)";', f.read())
    except OSError:
        return []


def ordered(stages):
    order = stage_order()
    rank = {n: i for i, n in enumerate(order)}
    return dict(sorted(stages.items(), key=lambda kv: rank.get(kv[0], len(order))))


def fmt(x, digits=1):
    return "-" if x is None else f"{x:.{digits}f}"


def pair_table(out, prefix, title):
    lines = [f"### {title}", "",
             "| run | build | multires ms | full ms | speedup | marked | dB vs full |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: |"]
    stages = {}
    for build in ("old", "new"):
        for i, doc in enumerate(runs(out, prefix, build), 1):
            m, f = rows(doc, "multires"), rows(doc, "full")
            if not m:
                continue
            m = m[0]
            full_ms = f[0]["frame_ms"] if f else None
            lines.append(f"| {i} | {build} | {fmt(m['frame_ms'])} | {fmt(full_ms)} | "
                         f"{fmt(m.get('speedup_vs_full'), 2)} | {100 * m['marked_fraction']:.1f}% | "
                         f"{fmt(m.get('psnr_linear_db'), 2)} |")
            for k, v in m["stages_ms"].items():
                stages.setdefault(build, {}).setdefault(k, []).append(v)
    if len(lines) == 4:
        return [], {}
    med = {b: ordered({k: statistics.median(v) for k, v in s.items()}) for b, s in stages.items()}
    names = list(dict.fromkeys(k for b in ("old", "new") for k in med.get(b, {})))
    lines += ["", "| stage (multires, median of the runs), ms | old | new |", "| --- | ---: | ---: |"]
    for k in names:
        lines.append(f"| `{k}` | {fmt(med.get('old', {}).get(k))} | {fmt(med.get('new', {}).get(k))} |")
    return lines + [""], med


def single_rows(out, name, title):
    lines = []
    for build in ("old", "new"):
        doc = load(out, f"{name}_{build}.json")
        for r in rows(doc, "multires") + rows(doc, "full"):
            st = " ".join(f"{k}={v:.1f}" for k, v in ordered(r["stages_ms"]).items())
            lines.append(f"| {build} | {r['mode']} | {fmt(r['frame_ms'])} | "
                         f"{fmt(r.get('speedup_vs_full'), 2)} | {st} |")
    if not lines:
        return []
    return [f"### {title}", "", "| build | mode | frame ms | speedup | stages (ms) |",
            "| --- | --- | ---: | ---: | --- |"] + lines + [""]


def daemon_rows(out):
    lines = []
    for scene in ("demo", "cornell"):
        for build in ("old", "new"):
            doc = load(out, f"daemon_{scene}_{build}.json")
            if not doc:
                continue
            for p in doc.get("phases", []):
                lines.append(f"| {scene} | {build} | {p['name']} | {p['requests']} | {p['requests_per_s']:.2f} | "
                             f"{p['p50_ms']:.1f} | {p['p99_ms']:.1f} | {p['mean_pipeline_ms']:.1f} | "
                             f"{100 * p['outside_pipeline_share']:.1f}% |")
            s = doc.get("stream", {})
            if s.get("frames"):
                lines.append(f"| {scene} | {build} | stream | {s['frames']} frames | {s['frames_per_s']:.2f} fps | "
                             f"| | | |")
    if not lines:
        return []
    return ["### The daemon on loopback (`load_bench`)", "",
            "| scene | build | phase | requests | req/s | p50 ms | p99 ms | pipeline ms | outside pipeline |",
            "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |"] + lines + [""]


def printed(out, name, title):
    path = os.path.join(out, f"{name}.log")
    if not os.path.exists(path):
        return []
    # Paths of this checkout and of the output folder are written relative, so the summary can be
    # committed without the machine's paths.
    root = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")) + os.sep
    out_dir = os.path.abspath(out) + os.sep
    with open(path) as f:
        text = [l.rstrip().replace(out_dir, "OUT/").replace(root, "")
                for l in f if " info " not in l and "GL context" not in l]
    return [f"### {title} (as printed)", "", "```"] + text + ["```", ""]


def ascii_chart(bars):
    """One line per bar: each stage's name and one # per 4 ms (at least one)."""
    lines = []
    for label, st in bars:
        parts = [f"{k} {'#' * max(1, round(v / 4))}" for k, v in st.items() if v >= 0.05]
        lines.append(f"{label:<8} " + " ".join(parts) + f"  {sum(st.values()):.0f} ms")
    return ["```"] + lines + ["```", ""]


def gnuplot_chart(out, bars):
    if not bars or shutil.which("gnuplot") is None:
        return None
    names = list(ordered({k: 0 for _, st in bars for k in st}))
    dat = os.path.join(out, "stages.dat")
    with open(dat, "w") as f:
        for label, st in bars:
            f.write(f'"{label}" ' + " ".join(f"{st.get(k, 0.0):.3f}" for k in names) + "\n")
    png = os.path.join(out, "stages.png")
    cols = " ".join(f"'{dat}' using {i + 2}:xtic(1) title '{n}'," for i, n in enumerate(names)).rstrip(",")
    script = (f"set terminal pngcairo noenhanced size 900,500; set output '{png}';"
              "set style data histograms; set style histogram rowstacked; set style fill solid border -1;"
              "set boxwidth 0.6; set ylabel 'ms per frame (multires, median of runs)';"
              "set title 'Demo scene 512x512, 256 VPLs, voxel shadows: frame time by stage';"
              "set key outside right; set yrange [0:*];"
              f"plot {cols}")
    r = subprocess.run(["gnuplot", "-e", script], capture_output=True, text=True)
    return png if r.returncode == 0 else None


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "build/rerun"
    md = ["# bench/rerun.sh summary", ""]
    try:
        with open(os.path.join(out, "machine.txt")) as f:
            md += ["```"] + [l.rstrip() for l in f] + ["```", ""]
    except OSError:
        pass
    demo, demo_med = pair_table(out, "pairs_demo", "Demo 512², 256 VPLs, shadows, default backend")
    cornell, _ = pair_table(out, "pairs_cornell", "Cornell box 256², 256 VPLs, shadows, default backend")
    md += demo + cornell
    gl = single_rows(out, "gl_demo", "Demo 512², GL pipeline (`--backend gl`)")
    md += gl
    bars = [(f"{b} auto", demo_med[b]) for b in ("old", "new") if b in demo_med]
    for b in ("old", "new"):
        m = rows(load(out, f"gl_demo_{b}.json"), "multires")
        if m:
            bars.append((f"{b} gl", ordered(m[0]["stages_ms"])))
    if bars:
        md += ["### Frame time by stage, before and after (demo 512², multires)", ""] + ascii_chart(bars)
        png = gnuplot_chart(out, bars)
        if png:
            md += [f"![frame time by stage]({os.path.basename(png)})", ""]
    md += daemon_rows(out)
    for name, title in [("table_new", "Main table"), ("big_new", "1024²"), ("voxel_new", "Voxelization"),
                        ("moving_new", "Moving geometry"), ("temporal_256_new", "Temporal path 256²"),
                        ("temporal_512_new", "Temporal path 512²"),
                        ("temporal_gl_256_new", "Temporal path 256², GL"), ("backends_demo_old", "Backends, demo, old"),
                        ("backends_demo_new", "Backends, demo, new"), ("backends_cornell_new", "Backends, Cornell"),
                        ("backends_atrium_new", "Backends, atrium"), ("light_old", "Light samples, old"),
                        ("light_new", "Light samples, new"), ("validation", "Validation against Cycles"),
                        ("cycles_timing", "Against Cycles, timed")]:
        md += printed(out, name, title)
    with open(os.path.join(out, "summary.md"), "w") as f:
        f.write("\n".join(md) + "\n")


if __name__ == "__main__":
    main()
