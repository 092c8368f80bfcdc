#!/usr/bin/env python3
# The include graph of src/sigran between its folders (core, contact, solver, ...), read from the
# `#include "sigran/<folder>/..."` lines: every folder's dependencies and every cycle between folders.
# Usage: scripts/include_graph.py [--check] [--dot FILE]; --check exits 1 when there is a cycle.
"""The include graph between the folders of src/sigran, and its cycles."""
import argparse
import pathlib
import re
import sys

INCLUDE = re.compile(r'^\s*#\s*include\s*"sigran/([^/"]+)/([^"]+)"')


def folder_graph(root):
    """{folder: {dependency folder: [(file, included header), ...]}} over the .hpp and .cpp files."""
    graph = {}
    for path in sorted(root.glob("*/*.[hc]pp")):
        folder = path.parent.name
        deps = graph.setdefault(folder, {})
        for line in path.read_text(encoding="utf-8").splitlines():
            m = INCLUDE.match(line)
            if m and m.group(1) != folder:
                deps.setdefault(m.group(1), []).append((path.name, m.group(2)))
    return graph


def strongly_connected(graph):
    """Tarjan's components with more than one folder: each is a set of folders that include each other."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--check", action="store_true", help="exit 1 when the folders include each other")
    parser.add_argument("--dot", help="also write the folder graph in Graphviz dot format")
    parser.add_argument("--root", default=str(pathlib.Path(__file__).resolve().parent.parent / "src" / "sigran"))
    args = parser.parse_args()
    graph = folder_graph(pathlib.Path(args.root))
    for folder in sorted(graph):
        print(f"{folder} -> {', '.join(sorted(graph[folder])) or '(nothing)'}")
    cycles = strongly_connected(graph)
    for component in cycles:
        print(f"cycle: {' <-> '.join(component)}")
        for a in component:
            for b in component:
                for file, header in graph[a].get(b, []):
                    print(f"  {a}/{file} includes {b}/{header}")
    if not cycles:
        print("no cycle between folders")
    if args.dot:
        with open(args.dot, "w", encoding="utf-8") as f:
            f.write("digraph sigran {\n")
            for a in sorted(graph):
                for b in sorted(graph[a]):
                    f.write(f'  "{a}" -> "{b}";\n')
            f.write("}\n")
    return 1 if args.check and cycles else 0


if __name__ == "__main__":
    sys.exit(main())
