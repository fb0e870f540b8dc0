#!/usr/bin/env python3
"""Find include cycles among the C files of a directory (run by `make check-layers`).

Two graphs, both of `#include "..."` of files of the directory:
  - files: a.h -> b.h (a header cycle does not compile cleanly or hides an order dependency);
  - modules: the module of a file is its name without .c/.h, so x.c and x.h are one module,
    and module a depends on module b when a.c or a.h includes b.h.  A cycle here (the app
    includes the protocol's header and the protocol's source includes the app's) means two
    modules that cannot be understood, tested or replaced one without the other.
Prints every cycle (one strongly connected component per line) and exits 1 if there is one.
Standard library only.
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.MULTILINE)


def includes(path: Path, names: set[str]) -> list[str]:
    """The files of the directory that `path` includes (as "name.h", relative to the directory)."""
    text = path.read_text(encoding="utf-8", errors="replace")
    return [m for m in INCLUDE.findall(text) if m in names]


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node, or a node with a self-edge (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph.get(v, ()):
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def main(argv: list[str]) -> int:
    if len(argv) != 2 or not Path(argv[1]).is_dir():
        print(f"usage: {argv[0]} DIR", file=sys.stderr)
        return 2
    files = sorted(p for p in Path(argv[1]).iterdir() if p.suffix in (".c", ".h"))
    names = {p.name for p in files}
    file_graph: dict[str, set[str]] = {}
    module_graph: dict[str, set[str]] = {}
    for p in files:
        inc = includes(p, names)
        file_graph[p.name] = set(inc)
        module_graph.setdefault(p.stem, set()).update(Path(i).stem for i in inc if Path(i).stem != p.stem)
    bad = 0
    for kind, graph in (("files", file_graph), ("modules", module_graph)):
        for comp in cycles(graph):
            edges = [f"{a} -> {b}" for a in comp for b in sorted(graph[a]) if b in comp]
            print(f"*** include cycle among the {kind} of {argv[1]}: {', '.join(edges)}")
            bad = 1
    if not bad:
        print(f"  include cycles: none among the {len(files)} files ({len(module_graph)} modules) of {argv[1]}")
    return bad


if __name__ == "__main__":
    sys.exit(main(sys.argv))
