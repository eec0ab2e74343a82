#!/usr/bin/env python3
"""Clang's thread-safety analysis over the sources that use the lock
annotations of common/thread_annotations.hpp.

    check_thread_safety.py SOURCE_DIR BUILD_DIR

The project builds with GCC, which ignores the annotations; this runs
`clang++ -fsyntax-only -Wthread-safety -Werror` with each source's compile
command from BUILD_DIR/compile_commands.json, on every .cpp that holds an
annotation or includes (directly) a project header that does. Exit 0 when
clang finds nothing, 1 with its diagnostics otherwise, 77 (skip) without
clang++.
"""
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

ANNOTATION = re.compile(r"\b(GUARDED_BY|PT_GUARDED_BY|REQUIRES|EXCLUDES|ACQUIRE|RELEASE)\(")
INCLUDE = re.compile(r'^#include "([^"]+)"', re.M)


def annotated(path, cache={}):
    if path not in cache:
        try:
            with open(path, encoding="utf-8") as f:
                text = f.read()
        except OSError:
            text = ""
        cache[path] = (bool(ANNOTATION.search(text)), INCLUDE.findall(text))
    return cache[path]


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    source_dir, build_dir = (os.path.abspath(a) for a in sys.argv[1:])
    clang = shutil.which("clang++")
    if not clang:
        print("check_thread_safety: SKIP: clang++ not found", file=sys.stderr)
        return 77
    with open(os.path.join(build_dir, "compile_commands.json"), encoding="utf-8") as f:
        commands = json.load(f)
    jobs = []
    for entry in commands:
        source = os.path.abspath(os.path.join(entry["directory"], entry["file"]))
        if not source.startswith(source_dir + os.sep) or not source.endswith(".cpp"):
            continue
        uses, includes = annotated(source)
        uses = uses or any(annotated(os.path.join(source_dir, i))[0] for i in includes)
        if uses and "thread_annotations.hpp" not in source:
            jobs.append(entry)
    if not jobs:
        print("check_thread_safety: no annotated source found", file=sys.stderr)
        return 1

    def check(entry):
        args = shlex.split(entry["command"]) if "command" in entry else list(entry["arguments"])
        while args and not re.search(r"(c\+\+|g\+\+|clang\+\+)$", args[0]):
            args.pop(0)  # the ccache launcher
        out = [clang]
        skip = False
        for a in args[1:]:
            if skip:
                skip = False
                continue
            if a == "-o":
                skip = True
                continue
            if a in ("-c", "-Werror") or a.startswith("-fno-fat-lto") or a.startswith("-flto"):
                continue
            out.append(a)
        out += ["-fsyntax-only", "-Wno-everything", "-Wthread-safety", "-Werror=thread-safety"]
        r = subprocess.run(out, cwd=entry["directory"], capture_output=True, text=True)
        return entry["file"], r.returncode, r.stderr

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        results = list(pool.map(check, jobs))
    failed = [(f, err) for f, rc, err in results if rc != 0]
    for f, err in failed:
        print(err, file=sys.stderr)
    print(f"check_thread_safety: {len(results)} sources, {len(failed)} with findings")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
