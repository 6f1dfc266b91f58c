#!/usr/bin/env python3
"""Worst-case stack of each C ABI entry point, from GCC's -fcallgraph-info=su output.

  python3 scripts/stack_usage.py BUILD_DIR [--max BYTES]

Reads every .ci file (VCG call graphs with each function's static frame size) under BUILD_DIR,
joins them into one call graph and prints, for every ss_* function, the deepest chain of frames
below it. Calls through a function pointer (__indirect_call) are resolved to the library's own
callbacks, which are the only ones it installs (those of the entry point's file and, for
seamstream_c.cpp, of lib's Pipeline); the user's callbacks (ss_rx_points_fn, ss_filter_line_fn, and
the MAC) run on top of the figure printed. An indirect call that resolves to none of them fails the
gate unless its caller is in NO_TARGET, which names each such caller with the reason (Pipeline's
PipelineHooks, which the C ABI leaves empty; ss_filter's thunk to the user's ss_filter_line_fn).

Nothing is counted as 0 for want of information. Functions the call graphs name but do not size
(newlib's memcpy, libgcc's __aeabi_* helpers, libm) are sized from the linked image
(BUILD_DIR/bin/seamstream_m7_qemu.elf, disassembled with arm-none-eabi-objdump): every push, vpush and
sub sp in the function's body added up (an upper bound when they sit on different paths), plus the
worst of the functions it branches to; a function the images leave out is taken from the toolchain's
libc.a, libm.a and libgcc.a for this CPU. Such a function fails the gate when it branches to a
function in none of them or calls through a register (blx rN, bx rN other than a return), which the
disassembly cannot follow, unless IMAGE_INDIRECT names it with the reason (it names none: on the
2026-12-24 image no function reached this way calls through a register). An indirect call is resolved to the library's callbacks
its caller installs (the frame encoder's on_frame, the simplifier's and the receiver's on_cell). A complete-object constructor (C1) takes its base-object
twin's (C2) frame. The gate fails (exit 1), naming the function, on any of: a function reached from
an entry point with no size from either source, an image function's branch to an unknown function or
call through a register, an indirect call that reaches no callback, recursion, a frame of dynamic size without a bound,
no entry point found at all (an object built without -fcallgraph-info, e.g. from a compiler cache),
or an entry point's worst case over --max.
"""
import subprocess
import os
import re
import sys

NODE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
SIZE = re.compile(r"(\d+) bytes \((static|dynamic|dynamic,bounded)\)")
# The callbacks the library itself passes as function pointers (mangled-name fragments).
OWN_CALLBACKS = ["on_cell", "on_frame", "on_filtered", "on_vertex", "on_line", "stand_in"]
# Where the library defines the callbacks an entry point's calls reach besides its own file: ss_*
# of seamstream_c.cpp compose lib's Pipeline, which installs its own (lib/src/pipeline/pipeline.cpp:
# the simplifier's on_cell, the encoder's on_frame, the stream filter's on_filtered, the seam stage's
# on_vertex).
# ss_split_* of seamstream_split.cpp (the two-core ABI) drive an ss_instance, so they reach the same.
CALLBACK_FILES = {"seamstream_c.cpp": ["lib/src/pipeline/pipeline.cpp"],
                  "seamstream_split.cpp": ["lib/src/pipeline/pipeline.cpp"]}
# Callers whose indirect calls reach no callback of the library, with the reason; an indirect call
# anywhere else that resolves to no callback fails the gate (it would be counted as 0).
NO_TARGET = {
    "seamstream::pipeline::Pipeline::": "Pipeline's own indirect calls are its PipelineHooks (now_ns, on_points, "
                                        "on_vertex, on_frame; lib/src/pipeline/pipeline.cpp): the C ABI passes "
                                        "PipelineHooks{} (firmware_iface/src/seamstream_c.cpp), so none is called",
    "ss_filter::on_line": "the user's ss_filter_line_fn, which runs on top of the figure (seamstream_filter.h)",
}
# Recursion the gate accepts, with the number of frames it can stack and the reason; any other
# recursion fails it.
RECURSION = {
    # libstdc++'s std::sort calls __introsort_loop(first, last, 2 * __lg(n)); each level recurses with
    # the limit one less and the call that finds it at 0 falls back to heap sort, so a limit of 22
    # stacks 22 + 1 = 23 frames.
    "__introsort_loop": (22 + 1, "std::sort over the frame encoder's pending points, at most Encoder::kPending = "
                                 "2048 (lib/src/proto/out/frame.cpp): libstdc++ starts introsort at a depth limit "
                                 "of 2 log2(n) = 22 and recurses down to 0, 23 frames"),
}

# Functions known only from the disassembly that call through a register, with why the gate accepts
# them; any other such function fails it.
IMAGE_INDIRECT = {
}


def key(title):
    """A defined function's title is 'file:mangled'; external references are 'mangled'.
    Functions with internal linkage keep their file, the rest are joined by mangled name."""
    if ":" in title and not title.startswith("_Z") and "_GLOBAL__N_" not in title and "__indirect_call" not in title:
        return title.split(":", 1)[1]
    return title


def load(build):
    load.sized = set()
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
                m = SIZE.search(label)
                if len(parts) > 1 and ":" in parts[1]:
                    # Where it is defined: a sized node is the definition; an unsized one (a call to
                    # a function defined elsewhere) names its declaration's header, taken only
                    # until the definition is read (seamstream_split.cpp's .ci names ss_push's
                    # declaration in seamstream.h, which claimed ss_push's file when read first).
                    if m:
                        files[k] = parts[1].split(":", 1)[0]
                    else:
                        files.setdefault(k, parts[1].split(":", 1)[0])
                if m:
                    load.sized.add(k)
                    frames[k] = int(m.group(1))
                    names[k] = label.split("\\n")[0]
                    if m.group(2) == "dynamic":  # "dynamic,bounded": the size given is its bound
                        dynamic.add(k)
                else:
                    frames.setdefault(k, 0)
                    names.setdefault(k, label.split("\\n")[0])
            for src, dst in EDGE.findall(text):
                edges.setdefault(key(src), set()).add(key(dst))
    return frames, edges, names, dynamic, files


def elf_frames(elf):
    """Stack bytes of each function in an ARM image, from its disassembly, what it branches to, and
    its calls through a register (blx rN, bx rN other than a return), which the disassembly cannot follow."""
    out = subprocess.run(["arm-none-eabi-objdump", "-d", "--no-show-raw-insn", elf], capture_output=True, text=True,
                         check=True).stdout
    sizes, calls, cur = {}, {}, None
    indirect = {}
    for line in out.splitlines():
        m = re.match(r"^[0-9a-f]+ <([^>]+)>:$", line)
        if m:
            cur = m.group(1)
            sizes[cur], calls[cur] = 0, set()
            continue
        if cur is None or "\t" not in line:
            continue
        ins = line.split("\t", 1)[1]
        m = re.match(r"(push(?:\.w)?|stmdb(?:\.w)?\s+sp!,)\s*\{([^}]*)\}", ins) or re.match(r"(push(?:\.w)?)\s+\{([^}]*)\}", ins)
        if m:
            n = 0
            for r in m.group(2).split(","):
                r = r.strip()
                a = re.match(r"r(\d+)-r(\d+)", r)
                n += int(a.group(2)) - int(a.group(1)) + 1 if a else 1
            sizes[cur] += 4 * n
        m = re.match(r"vpush\s+\{([^}]*)\}", ins)
        if m:
            for r in m.group(1).split(","):
                a = re.match(r"\s*([ds])(\d+)(?:-[ds](\d+))?", r)
                if a:
                    cnt = int(a.group(3)) - int(a.group(2)) + 1 if a.group(3) else 1
                    sizes[cur] += cnt * (8 if a.group(1) == "d" else 4)
        m = re.match(r"sub(?:\.w|w)?\s+sp,\s*(?:sp,\s*)?#(\d+)", ins)
        if m:
            sizes[cur] += int(m.group(1))
        m = re.search(r"\[sp,\s*#-(\d+)\]!", ins)  # str / strd / vstr with sp written back
        if m:
            sizes[cur] += int(m.group(1))
        m = re.match(r"(?:bl|blx|b\.w|b)\s+[0-9a-f]+ <([^>+]+)>", ins)
        if m and m.group(1) != cur:
            calls[cur].add(m.group(1))
        m = re.match(r"(blx|bx)\s+(r\d+|ip|sl|fp)\b", ins)  # a call or tail call through a register
        if m:
            indirect.setdefault(cur, set()).add(m.group(1) + " " + m.group(2))
    return sizes, calls, indirect


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    build = sys.argv[1]
    limit = int(sys.argv[sys.argv.index("--max") + 1]) if "--max" in sys.argv else None
    frames, edges, names, dynamic, files = load(build)
    sized = set(load.sized)
    esizes, ecalls, eindirect, images = {}, {}, {}, []
    # The images first, then the toolchain's own libraries for this CPU (what an application that
    # links an entry point the images leave out, such as the robot side's, would get).
    libs = []
    for lib in ("libc.a", "libm.a", "libgcc.a"):
        r = subprocess.run(["arm-none-eabi-gcc", "-mcpu=cortex-m7", "-mfpu=fpv5-d16", "-mfloat-abi=hard", "-mthumb",
                            "-print-file-name=" + lib], capture_output=True, text=True)
        if r.returncode == 0 and os.path.isabs(r.stdout.strip()):
            libs.append(r.stdout.strip())
    for elf in [os.path.join(build, "bin", i) for i in ("seamstream_m7_qemu.elf", "seamstream_m7_firmware.elf")] + libs:
        if os.path.exists(elf):
            a, b, c = elf_frames(elf)
            for k, v in a.items():
                if elf in libs and k in esizes:
                    continue  # the linked image's copy decides
                esizes[k] = max(esizes.get(k, 0), v)
                ecalls.setdefault(k, set()).update(b[k])
                eindirect.setdefault(k, set()).update(c.get(k, ()))
            images.append(elf)
    elf = " or ".join(images) or os.path.join(build, "bin", "*.elf")
    problems = []
    memo, busy = {}, set()
    callbacks = []

    def external(name, seen=()):
        """Worst stack of a function known only from the image."""
        if name in seen:
            problems.append("recursion in the image: " + " > ".join(seen + (name,)))
            return 0
        if eindirect.get(name) and name not in IMAGE_INDIRECT:
            problems.append("%s calls through a register (%s), which the disassembly cannot follow" %
                            (name, ", ".join(sorted(eindirect[name]))))
        for c in ecalls.get(name, ()):
            if c not in esizes:
                problems.append("%s branches to %s, which is in no image or library" % (name, c))
        return esizes[name] + max([external(c, seen + (name,)) for c in ecalls.get(name, ()) if c in esizes] or [0])

    def own(k):
        """The frame of k: its call graph's size, its C2 twin's, or the image's; else a problem."""
        if k in sized:
            return frames[k]
        if "C1E" in k and k.replace("C1E", "C2E") in sized:
            return frames[k.replace("C1E", "C2E")]
        if k in esizes:
            return None  # sized with its callees by external()
        problems.append("no stack size for " + k + " (not in the call graphs, not in " + elf + ")")
        return 0

    def callbacks_of(k):
        """The library's callbacks an indirect call in k can reach: the frame encoder calls its frame
        callback (on_frame), the simplifier and the receiver their point callbacks (on_cell)."""
        if any(p in names.get(k, k) for p in NO_TARGET):
            return []
        want = ("on_frame" if "Encoder" in k else "on_cell" if ("Simplifier" in k or "Receiver" in k) else
                ("on_filtered" if "Pipeline" in " ".join(callbacks) else "on_line") if "StreamFilter" in k else "on_vertex" if ("SeamTracker" in k or "SeamStage" in k)
                else "")
        return [t for t in callbacks if want in t]

    def worst(k):
        if k in memo:
            return memo[k]
        if k in busy:
            problems.append("recursion through " + k)
            return (0, [k + " (recursion)"])
        if k in dynamic:
            problems.append("a frame of dynamic size in " + names.get(k, k))
        f = own(k)
        if f is None:
            memo[k] = (external(k), [k + " (image)"])
            return memo[k]
        busy.add(k)
        depth = next((b[0] for pat, b in RECURSION.items() if pat in k), 1)
        best = (0, [])
        for d in edges.get(k, ()):
            indirect = "__indirect_call" in d
            # An indirect call does not re-enter a function already on the chain: the C ABI refuses
            # re-entry from its callbacks (SS_ERR_STATE), so such a target is not this call's.
            targets = [t for t in callbacks_of(k) if t not in busy] if indirect else [d]
            if indirect and not callbacks_of(k) and not any(p in names.get(k, k) for p in NO_TARGET):
                problems.append("an indirect call in %s reaches none of the library's callbacks" % names.get(k, k))
            for t in targets:
                if t == k and depth > 1:
                    continue  # bounded self-recursion: counted as depth frames below
                w = worst(t)
                if w[0] > best[0]:
                    best = w
        busy.discard(k)
        memo[k] = (f * depth + best[0], [k if depth == 1 else "%s x%d" % (k, depth)] + best[1])
        return memo[k]

    entries = sorted(k for k in frames if re.match(r"^ss_\w+$", k))
    over = False
    if not entries:
        problems.append("no C ABI entry point in the call graphs under " + build +
                        " (built without -fcallgraph-info, or from a compiler cache that keeps no .ci files?)")
    print("%-24s %8s  deepest chain" % ("entry point", "bytes"))
    for e in entries:
        # An entry point's indirect calls reach the callbacks of its own file (the C ABI installs
        # them: seamstream_c.cpp's on_cell and on_frame, seamstream_rx.cpp's on_cell).
        more = [f for src, fs in CALLBACK_FILES.items() if files.get(e, "").endswith(src) for f in fs]
        callbacks[:] = [k for k in frames if (files.get(k) == files.get(e) or
                                              any(files.get(k, "").endswith(f) for f in more))
                        and any(c in k for c in OWN_CALLBACKS)]
        memo.clear()
        total, chain = worst(e)
        def label(c):
            base = re.sub(r" (\(image\)|x\d+)$", "", c)
            n = names.get(base, base).split("(")[0].split(" ")[-1].replace("seamstream::", "")
            size = frames[base] if base in sized else external(base) if base in esizes else 0
            return "%s %d%s" % (n, size, c[len(base):])
        shown = " > ".join(label(c) for c in chain[:32])
        print("%-24s %8d  %s" % (e, total, shown))
        if limit is not None and total > limit:
            problems.append("%s: %d bytes, over --max %d" % (e, total, limit))
    for p in sorted(set(problems)):
        print("stack_usage: " + p, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
