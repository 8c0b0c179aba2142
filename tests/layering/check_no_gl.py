#!/usr/bin/env python3
"""renderer/technique/ and renderer/reference/ include no GL header, and link no GL library.

- Every source and header under those folders is followed through its project includes
  ("renderer/...", transitively); none may reach renderer/gl/, renderer/passes/, shaders/, or a
  system GL header (<epoxy/...>, <GL/...>, <EGL/...>, <GLES...>, <KHR/...>).
- The libraries' own link lists (written by CMake into the file named by AREALIGHT_LAYERING_LINKS)
  name no GL library and no GL target: the reference links the technique and Embree only.
- The same scan finds the GL in renderer/passes/ and in a header that reaches epoxy two includes
  down, so the check can fail.

Run from the repository root: python3 tests/layering/check_no_gl.py
"""
import os
import re
import sys
import tempfile
import unittest

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
GL_FOLDERS = ("renderer/gl/", "renderer/passes/", "shaders/")
GL_SYSTEM = re.compile(r"^(epoxy/|GL/|EGL/|GLES|KHR/)")
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]', re.MULTILINE)
GL_LINKS = re.compile(r"epoxy|EPOXY|OpenGL|\bGL\b|EGL|arealight_renderer|arealight_shaders")


def sources(root, folder):
    out = []
    for base, _, files in os.walk(os.path.join(root, folder)):
        out += [os.path.join(base, f) for f in sorted(files) if f.endswith((".h", ".cpp"))]
    return sorted(out)


def violations(root, folder):
    """(file, chain of includes) for every GL header reached from `folder`'s files."""
    found = []
    for start in sources(root, folder):
        seen = set()
        stack = [(start, [os.path.relpath(start, root)])]
        while stack:
            path, chain = stack.pop()
            if path in seen:
                continue
            seen.add(path)
            with open(path, encoding="utf-8") as f:
                text = f.read()
            for kind, name in INCLUDE.findall(text):
                if kind == "<":
                    if GL_SYSTEM.match(name):
                        found.append(chain + ["<" + name + ">"])
                    continue
                if name.startswith(GL_FOLDERS):
                    found.append(chain + [name])
                    continue
                target = os.path.join(root, name)
                if not os.path.isfile(target):
                    target = os.path.join(os.path.dirname(path), name)
                if os.path.isfile(target):
                    stack.append((target, chain + [name]))
    return found


class NoGlHeader(unittest.TestCase):
    def test_technique_and_reference_reach_no_gl_header(self):
        for folder in ("renderer/technique", "renderer/reference"):
            self.assertTrue(sources(ROOT, folder), folder + " has sources")
            bad = violations(ROOT, folder)
            self.assertEqual(bad, [], "\n".join(" -> ".join(c) for c in bad))

    def test_the_cpu_backend_reaches_no_gl_header(self):
        # renderer/cpu/ builds on the technique and the reference, not on the GL passes (it still
        # lives in arealight_renderer, whose other parts link GL).
        bad = violations(ROOT, "renderer/cpu")
        self.assertTrue(sources(ROOT, "renderer/cpu"))
        self.assertEqual(bad, [], "\n".join(" -> ".join(c) for c in bad))

    def test_the_scan_finds_gl_in_the_passes(self):
        bad = violations(ROOT, "renderer/passes")
        self.assertTrue(any(c[-1] == "<epoxy/gl.h>" or c[-1].startswith("renderer/gl/") for c in bad))

    def test_the_scan_follows_includes_transitively(self):
        with tempfile.TemporaryDirectory() as d:
            os.makedirs(os.path.join(d, "renderer", "technique"))
            os.makedirs(os.path.join(d, "renderer", "scene"))
            with open(os.path.join(d, "renderer", "technique", "a.cpp"), "w") as f:
                f.write('#include <vector>\n#include "renderer/scene/b.h"\n')
            with open(os.path.join(d, "renderer", "scene", "b.h"), "w") as f:
                f.write('#pragma once\n#include "c.h"\n')
            with open(os.path.join(d, "renderer", "scene", "c.h"), "w") as f:
                f.write("#pragma once\n#include <epoxy/gl.h>\n")
            bad = violations(d, "renderer/technique")
            self.assertEqual(bad, [["renderer/technique/a.cpp", "renderer/scene/b.h", "c.h", "<epoxy/gl.h>"]])


class NoGlLibrary(unittest.TestCase):
    def links(self):
        path = os.environ.get("AREALIGHT_LAYERING_LINKS")
        if not path:
            self.skipTest("AREALIGHT_LAYERING_LINKS not set (ctest sets it)")
        out = {}
        with open(path, encoding="utf-8") as f:
            for line in f:
                if "=" in line:
                    name, libs = line.strip().split("=", 1)
                    out[name] = [l for l in libs.split(";") if l]
        return out

    def test_the_libraries_link_no_gl(self):
        links = self.links()
        for name in ("arealight_technique", "arealight_reference"):
            self.assertIn(name, links)
            bad = [l for l in links[name] if GL_LINKS.search(l)]
            self.assertEqual(bad, [], name + " links " + ", ".join(bad))
        self.assertIn("arealight_technique", links["arealight_reference"])

    def test_the_link_check_sees_gl(self):
        links = self.links()
        self.assertTrue([l for l in links["arealight_renderer"] if GL_LINKS.search(l)])


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
