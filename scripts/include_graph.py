#!/usr/bin/env python3
"""Pomona's include graph by folder (include/pomona/X/ and src/X/ are node X; each top-level
header such as types.hpp or pipeline.hpp is its own node), printed in layers from the bottom.

    scripts/include_graph.py            # the layers and each node's includes
    scripts/include_graph.py --check    # exit 1 when any include runs from a lower layer to a higher one

An include "runs back up" exactly when it closes a cycle, so --check fails on any cycle."""
import glob
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def node_of_file(rel):
    parts = rel.split("/")
    parts = parts[2:] if parts[0] == "include" else parts[1:]
    return parts[0] if len(parts) > 1 else os.path.splitext(parts[0])[0] + ".hpp"


def node_of_include(inc, here):
    if inc.startswith("pomona/"):
        inc = inc[len("pomona/"):]
    elif "/" not in inc:
        return here  # a sibling in the same folder
    first = inc.split("/")[0]
    return first if "/" in inc else os.path.splitext(inc)[0] + ".hpp"


def graph():
    edges = {}
    files = glob.glob(os.path.join(ROOT, "include/pomona/**/*.hpp"), recursive=True) + \
        glob.glob(os.path.join(ROOT, "src/**/*.[ch]pp"), recursive=True)
    for path in files:
        rel = os.path.relpath(path, ROOT)
        a = node_of_file(rel)
        edges.setdefault(a, {})
        for m in re.finditer(r'#include "([^"]+)"', open(path).read()):
            b = node_of_include(m.group(1), a)
            if b != a:
                edges[a].setdefault(b, rel)
                edges.setdefault(b, {})
    return edges


def layers(edges):
    level, todo = {}, set(edges)
    while todo:
        ready = [n for n in todo if all(d in level for d in edges[n])]
        if not ready:
            return level, sorted(todo)
        for n in ready:
            level[n] = 1 + max((level[d] for d in edges[n]), default=-1)
        todo -= set(ready)
    return level, []


def main():
    edges = graph()
    level, cyclic = layers(edges)
    if cyclic:
        for n in cyclic:
            for d, f in sorted(edges[n].items()):
                if d in cyclic:
                    print(f"cycle: {n} -> {d} ({f})")
        return 1
    if "--check" in sys.argv:
        print(f"include graph: {len(edges)} folders and files on {max(level.values()) + 1} layers, no include runs back up")
        return 0
    for k in range(max(level.values()) + 1):
        print(f"layer {k}: " + ", ".join(f"{n} -> {{{', '.join(sorted(edges[n]))}}}" for n in sorted(level) if level[n] == k))
    return 0


if __name__ == "__main__":
    sys.exit(main())
