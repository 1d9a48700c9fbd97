#!/usr/bin/env python3
"""The shape of src/: the longest functions, and the imports between its
modules (the floors of docs/dev/architecture.md), with any circle and any
import that runs up the floors.

    python3 scripts/house.py [--max-fn 150] [--top 15] [--src DIR]

A function's length is counted from its `fn` line to its closing brace
(braces inside strings, chars and comments are skipped). An import is a
`crate::a::b` path (in a `use` or inline) from one module to another, where a
module is a file of src/ or a folder of src/ with a mod.rs. Exit status 1
when a function is longer than --max-fn, when the import graph has a circle,
or when more than one import runs up the floors. Needs only Python 3.
"""
import os
import re
import sys

SRC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")

# The floors, ground first: a module may import from its own floor or below.
FLOORS = [
    ["error", "simd", "cexp", "linalg", "allocator"],
    ["scenario"],
    ["model"],
    ["solver"],
    ["checks", "summary"],
    ["lib"],
    ["io"],
    ["sweep"],
    ["main"],
]
FLOOR = {m: i for i, ms in enumerate(FLOORS) for m in ms}


def strip(text):
    """Text with strings, chars and comments blanked (line structure kept)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == "r" and re.match(r'r#*"', text[i:i + 10]) and not (i and (text[i - 1].isalnum() or text[i - 1] == "_")):
            hashes = re.match(r'r(#*)"', text[i:]).group(1)
            end = '"' + hashes
            j = text.find(end, i + 2 + len(hashes))
            j = n if j < 0 else j + len(end)
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append(re.sub(r"[^\n]", " ", text[i:j + 1]))
            i = j + 1
        elif c == "'" and re.match(r"'(\\.|[^\\'])'", text[i:i + 4]) or re.match(r"'\\u\{[0-9a-fA-F]+\}'", text[i:i + 12]):
            m = re.match(r"'(\\u\{[0-9a-fA-F]+\}|\\.|[^\\'])'", text[i:])
            out.append(" " * len(m.group(0)))
            i += len(m.group(0))
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(path):
    text = strip(open(path, encoding="utf-8").read())
    lines = text.split("\n")
    found = []
    for k, line in enumerate(lines):
        m = re.match(r"\s*(pub(\([^)]*\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?(extern\s+\"C\"\s+)?fn\s+(\w+)", line)
        if not m:
            continue
        # The body opens at the first `{` after the signature (or it is a declaration ending in `;`).
        depth, start, j = 0, None, k
        while j < len(lines):
            seg = lines[j] if j != k else line[m.end():]
            for ch in seg:
                if start is None and ch == ";" and depth == 0:
                    start = -1
                    break
                if ch == "{":
                    depth += 1
                    start = j if start is None else start
                elif ch == "}":
                    depth -= 1
                    if depth == 0 and start is not None:
                        found.append((j - k + 1, m.group(7), k + 1))
                        start = -2
                        break
            if start in (-1, -2):
                break
            j += 1
    return found


def module_of(rel):
    parts = rel[:-3].split(os.sep)
    return parts[0]


def main():
    global SRC
    if "--src" in sys.argv:
        SRC = sys.argv[sys.argv.index("--src") + 1]
    max_fn = int(sys.argv[sys.argv.index("--max-fn") + 1]) if "--max-fn" in sys.argv else 150
    top = int(sys.argv[sys.argv.index("--top") + 1]) if "--top" in sys.argv else 15
    fns, edges = [], {}
    for root, _, files in os.walk(SRC):
        for f in files:
            if not f.endswith(".rs"):
                continue
            path = os.path.join(root, f)
            rel = os.path.relpath(path, SRC)
            for n, name, line in functions(path):
                fns.append((n, f"src/{rel}:{line} {name}"))
            me = module_of(rel)
            text = strip(open(path, encoding="utf-8").read())
            uses = set(re.findall(r"\bcrate::(\w+)", text))
            # `use crate::{a, b::c}` groups.
            for group in re.findall(r"\bcrate::\{([^}]*)\}", text):
                uses |= set(re.findall(r"(?:^|,)\s*(\w+)", group))
            if me == "main":
                uses |= set(re.findall(r"\bbumpsweep::(\w+)", text))
            for u in uses:
                if u in FLOOR and u != me:
                    edges.setdefault(me, set()).add(u)
    fns.sort(reverse=True)
    print(f"longest functions (of {len(fns)}):")
    for n, where in fns[:top]:
        print(f"  {n:4d}  {where}")
    bad = False
    over = [w for n, w in fns if n > max_fn]
    if over:
        print(f"{len(over)} function(s) over {max_fn} lines")
        bad = True
    n_edges = sum(len(v) for v in edges.values())
    up = sorted((a, b) for a, bs in edges.items() for b in bs if FLOOR[b] > FLOOR.get(a, 99))
    print(f"imports between modules: {n_edges}; running up the floors: {len(up)}")
    for a, b in up:
        print(f"  {a} -> {b}")
    if len(up) > 1:
        bad = True
    # Circles: strongly connected components with more than one module.
    index, low, stack, on, comps, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in list(edges):
        if v not in index:
            visit(v)
    print(f"circles: {len(comps)}")
    for c in comps:
        print("  " + " <-> ".join(c))
    if comps:
        bad = True
    sys.exit(1 if bad else 0)


main()
