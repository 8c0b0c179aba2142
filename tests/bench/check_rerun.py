#!/usr/bin/env python3
"""bench/rerun.sh --quick over the headline studies, the build set beside itself as the old one:
every study it runs must leave its JSON, and the summary must hold a row of each build for the
pairs, the GL rows, the stage chart and the daemon's phases. It measures nothing (one frame at
small sizes); it checks that the re-run of docs/benchmarks.md still runs end to end.

    check_rerun.py ROOT BUILD OUT
"""
import os
import re
import shutil
import subprocess
import sys


def main():
    root, build, out = sys.argv[1:4]
    shutil.rmtree(out, ignore_errors=True)
    r = subprocess.run(["bash", os.path.join(root, "bench", "rerun.sh"), "--quick", "--new", build, "--old", build,
                        "--out", out, "--only", "pairs,gl,daemon"], capture_output=True, text=True, timeout=900)
    print(r.stdout[-4000:], r.stderr[-4000:])
    problems = []
    if r.returncode != 0:
        problems.append(f"rerun.sh exited {r.returncode}")
    if "failed" in r.stdout:
        problems.append("a study failed (its line says which)")
    for name in ["pairs_demo_1_new", "pairs_demo_1_old", "pairs_cornell_1_new", "gl_demo_old", "gl_demo_new",
                 "daemon_demo_new", "daemon_cornell_old"]:
        if not os.path.exists(os.path.join(out, name + ".json")):
            problems.append(f"no {name}.json")
    summary = open(os.path.join(out, "summary.md")).read() if os.path.exists(os.path.join(out, "summary.md")) else ""
    for build_name in ("old", "new"):
        if not re.search(rf"^\| 1 \| {build_name} \| [0-9.]+ \| [0-9.]+ \| [0-9.]+ \|", summary, re.M):
            problems.append(f"no pairs row for the {build_name} build in summary.md")
        if not re.search(rf"^{build_name} gl +gbuffer #", summary, re.M):
            problems.append(f"no chart line for the {build_name} GL frame")
        if not re.search(rf"^\| cornell \| {build_name} \| 1 client \| 2 \|", summary, re.M):
            problems.append(f"no daemon row for the Cornell box on the {build_name} build")
    if "| `gather` |" not in summary:
        problems.append("no stage table")
    for p in problems:
        print("FAIL:", p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
