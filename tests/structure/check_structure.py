#!/usr/bin/env python3
"""The size limits of the code in renderer/ and server/: no file over 600 lines, no function
over 80 (a lambda's lines count toward the function around it). Functions are found by
universal-ctags (its `end:` field). Before checking the tree, the checker runs on files it writes
with one function and one file just over the limits and one of each at them, so that a ctags that
reports no ends (or no functions) fails the test instead of passing it.

Usage: check_structure.py [ROOT]   (ROOT: the repository, default the current folder)
"""
import os
import shutil
import subprocess
import sys
import tempfile

MAX_FILE_LINES = 600
MAX_FUNCTION_LINES = 80
FOLDERS = ("renderer", "server")
SUFFIXES = (".cpp", ".h")


def sources(root):
    for folder in FOLDERS:
        for dirpath, _, names in os.walk(os.path.join(root, folder)):
            for name in sorted(names):
                if name.endswith(SUFFIXES):
                    yield os.path.join(dirpath, name)


def long_functions(ctags, path):
    """(lines, first line, name) of each function in `path` over MAX_FUNCTION_LINES."""
    out = subprocess.run([ctags, "--language-force=C++", "--c++-kinds=f", "--fields=+ne",
                          "--extras=-q", "-o", "-", path],
                         check=True, capture_output=True, text=True).stdout
    found = []
    for row in out.splitlines():
        cols = row.split("\t")
        fields = dict(c.split(":", 1) for c in cols[3:] if ":" in c)
        if "line" in fields and "end" in fields:
            lines = int(fields["end"]) - int(fields["line"]) + 1
            if lines > MAX_FUNCTION_LINES:
                found.append((lines, int(fields["line"]), cols[0]))
    return found


def file_lines(path):
    with open(path, encoding="utf-8", errors="replace") as f:
        return sum(1 for _ in f)


def problems(ctags, paths, root):
    out = []
    for path in paths:
        rel = os.path.relpath(path, root)
        n = file_lines(path)
        if n > MAX_FILE_LINES:
            out.append(f"{rel}: {n} lines (at most {MAX_FILE_LINES})")
        for lines, line, name in long_functions(ctags, path):
            out.append(f"{rel}:{line}: function {name} is {lines} lines (at most {MAX_FUNCTION_LINES})")
    return out


def function(name, lines):
    body = "".join(f"  x += {i};\n" for i in range(lines - 3))
    return f"int {name}(int x) {{\n{body}  return x;\n}}\n"


def self_test(ctags):
    """The checker flags what is just over each limit and nothing at the limits."""
    with tempfile.TemporaryDirectory() as tmp:
        over_fn = os.path.join(tmp, "over_function.cpp")
        at_fn = os.path.join(tmp, "at_function.cpp")
        over_file = os.path.join(tmp, "over_file.h")
        at_file = os.path.join(tmp, "at_file.h")
        with open(over_fn, "w") as f:
            f.write(function("too_long", MAX_FUNCTION_LINES + 1))
        with open(at_fn, "w") as f:
            f.write(function("just_right", MAX_FUNCTION_LINES) + "auto l = [](int a) { return a; };\n")
        with open(over_file, "w") as f:
            f.write("// line\n" * (MAX_FILE_LINES + 1))
        with open(at_file, "w") as f:
            f.write("// line\n" * MAX_FILE_LINES)
        found = problems(ctags, [over_fn, at_fn, over_file, at_file], tmp)
        want = [f"over_function.cpp:1: function too_long is {MAX_FUNCTION_LINES + 1} lines",
                f"over_file.h: {MAX_FILE_LINES + 1} lines"]
        missing = [w for w in want if not any(p.startswith(w) for p in found)]
        extra = [p for p in found if not any(p.startswith(w) for w in want)]
        if missing or extra:
            print("the checker itself is broken (is this universal-ctags?):", file=sys.stderr)
            for m in missing:
                print(f"  not flagged: {m}", file=sys.stderr)
            for e in extra:
                print(f"  flagged wrongly: {e}", file=sys.stderr)
            return False
    return True


def main():
    root = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else ".")
    ctags = shutil.which("ctags-universal") or shutil.which("ctags")
    if ctags is None:
        print("universal-ctags is not installed (scripts/setup.sh installs it)", file=sys.stderr)
        return 2
    if not self_test(ctags):
        return 2
    found = problems(ctags, sources(root), root)
    for p in found:
        print(p)
    if found:
        print(f"{len(found)} over the limits", file=sys.stderr)
        return 1
    print(f"files in {', '.join(FOLDERS)}: at most {MAX_FILE_LINES} lines, functions at most "
          f"{MAX_FUNCTION_LINES}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
