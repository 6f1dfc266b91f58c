#!/usr/bin/env python3
"""Worst-case stack of each C ABI entry point, from GCC's -fcallgraph-info=su output.

  python3 scripts/stack_usage.py BUILD_DIR [--max BYTES]

Reads every .ci file (VCG call graphs with each function's static frame size) under BUILD_DIR,
joins them into one call graph and prints, for every ss_* function, the deepest chain of frames
below it. Calls through a function pointer (__indirect_call) are resolved to the library's own
callbacks, which are the only ones it installs; the user's callbacks (ss_rx_points_fn, and the
MAC) run on top of the figure printed. A recursive or dynamic-sized frame is reported as such.
Exit status 1 when an entry point's worst case is over --max (default: no limit).
"""
import os
import re
import sys

NODE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
SIZE = re.compile(r"(\d+) bytes \((static|dynamic|dynamic,bounded)\)")
# The callbacks the library itself passes as function pointers (mangled-name fragments).
OWN_CALLBACKS = ["on_cell", "on_frame", "stand_in"]


def key(title):
    """A defined function's title is 'file:mangled'; external references are 'mangled'.
    Functions with internal linkage keep their file, the rest are joined by mangled name."""
    if ":" in title and not title.startswith("_Z") and "_GLOBAL__N_" not in title and "__indirect_call" not in title:
        return title.split(":", 1)[1]
    return title


def load(build):
    frames, edges, names, dynamic = {}, {}, {}, set()
    files = {}
    for root, _, names_in_dir in os.walk(build):
        for f in names_in_dir:
            if not f.endswith(".ci") or "CompilerId" in root:
                continue
            text = open(os.path.join(root, f), errors="replace").read()
            for title, label in NODE.findall(text):
                k = key(title)
                parts = label.split("\\n")
                if len(parts) > 1 and ":" in parts[1]:
                    files.setdefault(k, parts[1].split(":", 1)[0])  # where it is defined
                m = SIZE.search(label)
                if m:
                    frames[k] = int(m.group(1))
                    names[k] = label.split("\\n")[0]
                    if m.group(2) != "static":
                        dynamic.add(k)
                else:
                    frames.setdefault(k, 0)
                    names.setdefault(k, label.split("\\n")[0])
            for src, dst in EDGE.findall(text):
                edges.setdefault(key(src), set()).add(key(dst))
    return frames, edges, names, dynamic, files


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    build = sys.argv[1]
    limit = int(sys.argv[sys.argv.index("--max") + 1]) if "--max" in sys.argv else None
    frames, edges, names, dynamic, files = load(build)
    memo, busy = {}, set()
    callbacks = []

    def worst(k):
        if k in memo:
            return memo[k]
        if k in busy:
            return (0, [k + " (recursion)"])
        busy.add(k)
        best = (0, [])
        for d in edges.get(k, ()):
            targets = callbacks if "__indirect_call" in d else [d]
            for t in targets:
                w = worst(t)
                if w[0] > best[0]:
                    best = w
        busy.discard(k)
        memo[k] = (frames.get(k, 0) + best[0], [k] + best[1])
        return memo[k]

    entries = sorted(k for k in frames if re.match(r"^ss_\w+$", k))
    over = False
    print("%-24s %8s  deepest chain" % ("entry point", "bytes"))
    for e in entries:
        # An entry point's indirect calls reach the callbacks of its own file (the C ABI installs
        # them: seamstream_c.cpp's on_cell and on_frame, seamstream_rx.cpp's on_cell).
        callbacks[:] = [k for k in frames if files.get(k) == files.get(e) and any(c in k for c in OWN_CALLBACKS)]
        memo.clear()
        total, chain = worst(e)
        shown = " > ".join("%s %d" % (names.get(c, c).split("(")[0].split(" ")[-1].replace("seamstream::", ""), frames.get(c, 0))
                           for c in chain[:12])
        flag = " (a frame of dynamic size)" if any(c in dynamic for c in chain) else ""
        print("%-24s %8d  %s%s" % (e, total, shown, flag))
        over = over or (limit is not None and total > limit)
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main())
