#!/usr/bin/env python3
"""Module dependency graph of one folder of the crate (default src/validate) and its cycles.

A module depends on another when its code (comments and `#[cfg(test)] mod tests` left out)
names it: `super::x`, `crate::validate::x`, `self::x`, or, in a `mod.rs`, a child `x::`.
A name inside `super::{...}` that is not a module is an item of the parent module.
Prints the edges and every strongly connected component of more than one module; exits 1
when there is one.
"""
import os, re, sys

root = sys.argv[1] if len(sys.argv) > 1 else "src/validate"
crate_path = "crate::" + os.path.relpath(root, "src").replace(os.sep, "::")
mods = {}  # module path ("validate::case") -> file
base = os.path.relpath(root, "src").replace(os.sep, "::")
for d, _, files in os.walk(root):
    for f in files:
        if not f.endswith(".rs"):
            continue
        rel = os.path.relpath(os.path.join(d, f), "src")[:-3].split(os.sep)
        if rel[-1] == "mod":
            rel = rel[:-1]
        mods["::".join(rel)] = os.path.join(d, f)
# test-only files (declared as `mod tests;`) are left out
mods = {m: f for m, f in mods.items() if not m.endswith("::tests")}

def code(path):
    text = open(path).read()
    text = re.split(r"#\[cfg\(test\)\]\s*mod tests", text)[0]
    text = re.sub(r"//[^\n]*", "", text)
    return text

def resolve(cur, parts):
    """Longest prefix of parts (from module cur's parent or crate) that is a module."""
    best = None
    for k in range(len(parts), 0, -1):
        m = "::".join(parts[:k])
        if m in mods:
            return m
    return best

def group_names(s):
    """Names of a `{a, b::c, d::{e}}` group: first segments."""
    depth, out, cur = 0, [], ""
    for ch in s:
        if ch == "{":
            depth += 1
            if depth == 1:
                continue
        elif ch == "}":
            depth -= 1
        if depth == 1 and ch == ",":
            out.append(cur); cur = ""
        elif depth >= 1:
            cur += ch
    out.append(cur)
    # the path of each entry up to a nested group or a rename: `b::c` of `b::c::{d, e}`
    return [re.split(r"::\{|\s", n.strip())[0].rstrip(":") for n in out if n.strip()]

edges = set()
for m, f in mods.items():
    src = code(f)
    is_dir_mod = f.endswith("mod.rs")
    parent = m.rsplit("::", 1)[0] if "::" in m else None
    # `super` of a::b is a, whether it is the file a/b.rs or a/b/mod.rs
    sup = parent
    targets = []
    for mt in re.finditer(r"\bsuper::(\{[^;]*?\}(?=\s*;)|[A-Za-z_][A-Za-z0-9_]*(?:::[A-Za-z_][A-Za-z0-9_]*)*)", src):
        t = mt.group(1)
        names = group_names(t) if t.startswith("{") else [t]
        for n in names:
            if n == "self":
                targets.append(sup)
            else:
                targets.append(resolve(m, (sup + "::" + n).split("::")) if sup else None)
    for mt in re.finditer(r"\bcrate::((?:[A-Za-z_][A-Za-z0-9_]*::)*[A-Za-z_][A-Za-z0-9_]*)", src):
        targets.append(resolve(m, mt.group(1).split("::")))
    children = [c for c in mods if c.startswith(m + "::") and c.count("::") == m.count("::") + 1]
    if is_dir_mod:
        for c in children:
            n = c.rsplit("::", 1)[1]
            if re.search(r"(?<![A-Za-z0-9_:])(self::)?" + n + r"::", src):
                targets.append(c)
    for t in targets:
        if t and t != m and t in mods:
            edges.add((m, t))

for a, b in sorted(edges):
    print(f"{a} -> {b}")
# Tarjan
index, low, stack, on, comps, i = {}, {}, [], set(), [], [0]
adj = {m: [b for a, b in edges if a == m] for m in mods}
def sc(v):
    index[v] = low[v] = i[0]; i[0] += 1; stack.append(v); on.add(v)
    for w in adj[v]:
        if w not in index:
            sc(w); low[v] = min(low[v], low[w])
        elif w in on:
            low[v] = min(low[v], index[w])
    if low[v] == index[v]:
        c = []
        while True:
            w = stack.pop(); on.discard(w); c.append(w)
            if w == v:
                break
        comps.append(c)
sys.setrecursionlimit(10000)
for v in mods:
    if v not in index:
        sc(v)
cyc = [sorted(c) for c in comps if len(c) > 1]
print(f"{len(mods)} modules, {len(edges)} edges, {len(cyc)} cycle(s)")
for c in cyc:
    print("cycle: " + ", ".join(c))
sys.exit(1 if cyc else 0)
