#!/usr/bin/env python3
"""Every program the README's two commands run comes from a package scripts/setup.sh installs, or
from Debian's essential set (Essential: yes, or Priority: required), or is a direct dependency
of a package setup lists (g++ brings gcc-12, which owns cc; clang brings clang-14).

The programs are found, not listed by hand: the words in command position of scripts/test.sh,
scripts/demo.sh and every script they (or ctest's add_test lines) run with bash, source or python3;
the compilers and emulators the toolchain files name; the programs CMake looks up with find_program;
and the programs the tests start through std::system / popen (the first word of the command each one opens, installed here or not). Each is looked up on PATH
and its package found with dpkg -S. A program that is not on PATH, or whose package setup does not
install and Debian does not make essential, is a failure, named with its package.

  python3 tests/tools/check_setup_covers_tools.py [SOURCE_DIR]
"""
import os
import re
import shutil
import subprocess
import sys

root = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", ".."))

# A fresh Debian's PATH: what test.sh finds there (not a user's own python or /usr/local).
DEBIAN_PATH = "/usr/sbin:/usr/bin:/sbin:/bin"
KEYWORDS = set("""if then else elif fi for while until do done case esac in function select time coproc
! { } [[ ]] [ ( ) ;; echo printf cd set export local return exit shift source . eval exec trap wait read
true false test command type declare typeset unset break continue let shopt getopts umask ulimit alias
builtin hash kill jobs fg bg disown pushd popd dirs readonly mapfile""".split())


def setup_packages():
    text = "\n".join(l.split("#", 1)[0] for l in open(os.path.join(root, "scripts", "setup.sh")).read().splitlines())
    pkgs = set()
    for m in re.finditer(r"packages\+?=\(([^)]*)\)", text, re.S):
        pkgs.update(m.group(1).split())
    return pkgs


def strip_quoted(line):
    # Drops the contents of single- and double-quoted strings (but keeps $( ... ) inside double quotes
    # as code), so words inside messages are not taken for commands.
    out, i, q = [], 0, None
    while i < len(line):
        c = line[i]
        if q is None and c in "'\"":
            q = c
            out.append(" _q_ ")
        elif q == "'" and c == "'":
            q = None
        elif q == '"' and c == '"' and line[i - 1] != "\\":
            q = None
        elif q == '"' and line.startswith("$(", i):
            depth, j = 1, i + 2
            while j < len(line) and depth:
                depth += line[j] == "("
                depth -= line[j] == ")"
                j += 1
            out.append(" ; " + line[i + 2:j - 1] + " ; ")
            i = j
            continue
        elif q is None:
            out.append(c)
        i += 1
    return "".join(out)


def script_commands(path, seen):
    """Programs in command position of a bash script, and the scripts it runs."""
    if path in seen or not os.path.exists(path):
        return set(), set()
    seen.add(path)
    text = open(path).read()
    funcs = set(re.findall(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*\(\)", text, re.M))
    progs, scripts = set(), set()
    for m in re.finditer(r"(?:bash|source|python3|\.)\s+((?:scripts|tests)/[\w./-]+\.(?:sh|py))", text):
        scripts.add(os.path.join(root, m.group(1)))
    # A library sourced from beside the script (. "$(dirname "$0")/lib.sh"): its functions are this
    # script's commands, and the programs they run are checked with it.
    for m in re.finditer(r"(?:^|[\s;])(?:source|\.)\s+\"?\$\(dirname \"\$0\"\)/([\w.-]+\.sh)\"?", text, re.M):
        lib = os.path.join(os.path.dirname(path), m.group(1))
        scripts.add(lib)
        if os.path.exists(lib):
            funcs |= set(re.findall(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*\(\)", open(lib).read(), re.M))
    joined = re.sub(r"\\\n", " ", text)
    # Compilers given to cmake; a cmake configure also runs make (its default generator), cc and c++.
    progs.update(re.findall(r"-DCMAKE_(?:C|CXX)_COMPILER=([\w+.-]+)", joined))
    if re.search(r"^\s*cmake\s+-S", joined, re.M):
        progs.update(("make", "cc", "c++"))
    # Here-documents (C sources, messages), arrays of words and arithmetic are not commands.
    joined = re.sub(r"<<-?\s*'?(\w+)'?.*?\n.*?^\s*\1\s*$", "", joined, flags=re.S | re.M)
    joined = re.sub(r"\b\w+\+?=\([^)]*\)", "", "\n".join(l.split("#", 1)[0] for l in joined.splitlines()), flags=re.S)
    joined = re.sub(r"\$\(\([^)]*\)\)", "_n_", joined)
    for raw in joined.splitlines():
        line = strip_quoted(raw)
        for seg in re.split(r"\|\||&&|[|;&]|\$\(|`|\bthen\b|\bdo\b|\belse\b|\(|\)|\{|\}|!", line):
            words = seg.split()
            while words and (re.match(r"^[A-Za-z_][A-Za-z0-9_]*(\[[^]]*\])?\+?=", words[0]) or words[0] in
                             ("if", "while", "until", "time", "exec", "command", "timeout", "xargs", "env", "nice")):
                w = words.pop(0)
                if w == "timeout" and words:
                    words.pop(0)  # the duration
                if w == "xargs":
                    progs.add("xargs")
                    while words and words[0].startswith("-"):
                        opt = words.pop(0)
                        if opt in ("-n", "-P", "-I", "-d") and words:
                            words.pop(0)
                if w in ("timeout", "nice", "env"):
                    progs.add(w)
            if not words:
                continue
            w = words[0]
            if w in KEYWORDS or w in funcs or w.startswith(("$", "-", "<", ">", "/dev/", "build", '"', "*")) \
                    or "/" in w or not re.match(r"^[A-Za-z][\w.+-]*$", w) or w.isdigit():
                continue
            progs.add(w)
    return progs, scripts


def all_script_programs():
    seen, progs = set(), set()
    todo = [os.path.join(root, "scripts", "test.sh"), os.path.join(root, "scripts", "demo.sh")]
    # Scripts ctest runs.
    for cm in ("tests/CMakeLists.txt", "tests/cross/CMakeLists.txt"):
        p = os.path.join(root, cm)
        if os.path.exists(p):
            for m in re.finditer(r"COMMAND\s+(bash|python3)\s+\$\{CMAKE_CURRENT_SOURCE_DIR\}/([\w./-]+)", open(p).read()):
                progs.add(m.group(1))
                todo.append(os.path.join(root, "tests", m.group(2)))
    while todo:
        p = todo.pop()
        if p.endswith(".py"):
            seen.add(p)
            progs.add("python3")
            continue
        pr, sc = script_commands(p, seen)
        progs |= pr
        todo += [s for s in sc if s not in seen]
    return progs, seen


def toolchain_programs():
    progs = set()
    tdir = os.path.join(root, "toolchains")
    for f in os.listdir(tdir):
        t = open(os.path.join(tdir, f)).read()
        for m in re.finditer(r"set\(CROSS_TRIPLE\s+(\S+)\)", t):
            progs |= {m.group(1) + "-gcc", m.group(1) + "-g++"}
        for m in re.finditer(r"set\(CROSS_QEMU\s+(\S+)\)", t):
            progs.add(m.group(1))
        progs |= set(re.findall(r"\b(arm-none-eabi-(?:gcc|g\+\+))\b", t))
    return progs


def test_programs():
    """Programs the tests start: on the lines that call std::system or popen, the first word of the
    string literal that opens the command (`system("X ..."`, `system(("X " + ...`) and of each shell
    segment after a separator in any literal (`command -v X` counts X). A literal that continues a
    command (`" -r " + cap`, a CLI subcommand passed to a helper, popen's "r") opens nothing. They are
    kept whether or not they are installed here: one setup.sh does not list must be reported on a
    machine that lacks it (not on PATH) as well as on one that has it (by its package)."""
    progs = set()
    for d, _, files in os.walk(os.path.join(root, "tests")):
        for f in files:
            if not f.endswith((".cpp", ".hpp")):
                continue
            for line in open(os.path.join(d, f), errors="replace"):
                if "system(" not in line and "popen(" not in line:
                    continue
                for m in re.finditer(r'"((?:[^"\\]|\\.)*)"', line):
                    opens = re.search(r"(?:system|popen)\(\s*\(*\s*$", line[:m.start()]) is not None
                    lit = re.sub(r"command -v\s+", "|", m.group(1))
                    segs = re.split(r"\|\||&&|[|;&(]|\$\(", lit)
                    for seg in segs if opens else segs[1:]:
                        w = seg.split()[0] if seg.split() else ""
                        if re.match(r"^[a-z][\w+.-]*$", w) and w not in KEYWORDS:
                            progs.add(w)
    return progs


def cmake_programs():
    """Programs the build looks up with find_program (the tests start them by the path it finds)."""
    progs = set()
    for d, _, files in os.walk(root):
        if "/build" in d or "/.git" in d:
            continue
        for f in files:
            if f == "CMakeLists.txt" or f.endswith(".cmake"):
                t = open(os.path.join(d, f), errors="replace").read()
                for m in re.finditer(r"find_program\(\s*\w+\s+(?:NAMES\s+)?([\w.+-]+)", t):
                    progs.add(m.group(1))
    return progs


def owners_of(paths):
    """dpkg -S for every path at once: {path: packages}. usrmerge: /usr/bin/bash is /bin/bash to dpkg."""
    alias = {}
    for p in paths:
        alias[p] = p
        alias.setdefault(re.sub(r"^/usr/(s?bin)/", r"/\1/", p), p)
    r = subprocess.run(["dpkg", "-S"] + sorted(alias), capture_output=True, text=True)
    found = {p: set() for p in paths}
    for line in r.stdout.splitlines():
        pkgs, _, path = line.partition(": ")
        if path.strip() in alias:
            found[alias[path.strip()]] |= {q.strip().split(":")[0] for q in pkgs.split(",")}
    return found


def depends_of(pkgs):
    r = subprocess.run(["dpkg-query", "-W", "-f=${Depends},${Pre-Depends}\n"] + sorted(pkgs), capture_output=True, text=True)
    return {d.strip().split()[0].split(":")[0] for alt in r.stdout.replace("\n", ",").split(",") for d in alt.split("|")
            if d.strip()}


def essential(pkg):
    r = subprocess.run(["dpkg-query", "-W", "-f=${Essential} ${Priority}", pkg], capture_output=True, text=True)
    return r.returncode == 0 and (r.stdout.startswith("yes") or r.stdout.endswith("required"))


def main():
    pkgs = setup_packages()
    # A listed package's direct dependencies count as listed: g++ brings the versioned gcc-12 that
    # owns cc, clang brings clang-14, gcc-arm-none-eabi its binutils.
    deps = depends_of(pkgs)
    sprogs, scripts = all_script_programs()
    progs = sprogs | toolchain_programs() | test_programs() | cmake_programs()
    bad = []
    where = {prog: shutil.which(prog, path=DEBIAN_PATH) for prog in progs}
    paths = {w for w in where.values() if w} | {os.path.realpath(w) for w in where.values() if w}
    own = owners_of(paths)
    for prog in sorted(progs):
        w = where[prog]
        if not w:
            bad.append(f"{prog}: not on PATH (which package installs it? add it to scripts/setup.sh)")
            continue
        # /usr/bin/X may be a symlink to /etc/alternatives: the real file's package counts too.
        cands = own.get(w, set()) | own.get(os.path.realpath(w), set())
        ok = [p for p in cands if p in pkgs or p in deps or essential(p)]
        if not ok:
            bad.append(f"{prog} ({w}): package {', '.join(sorted(cands)) or '(none found)'} is neither in "
                       "scripts/setup.sh nor essential")
    print(f"check_setup: {len(progs)} programs from {len(scripts)} scripts, the toolchains and the tests; "
          f"setup lists {len(pkgs)} packages")
    print("  " + " ".join(sorted(progs)), flush=True)
    for b in bad:
        print("check_setup: " + b, file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
