#!/usr/bin/python3
"""The layering of docs/architecture.md, checked: no include that points up, no link that points up,
no cycle in the CMake target graph.

    scripts/check_layers.py [--graphviz DOT]

Include lines: every `#include "underfoot/<layer>/..."` of a file must name its own layer or a lower
one. A file's layer is its folder: src/<layer>/ (its headers in src/<layer>/include/underfoot/<layer>/), tests/<layer>/ (a
layer's tests see only that layer and below, plus tests/support and the simulators of sim/, their
test data); src/cli, bindings/, firmware/, bench/, tools/ and tests/cli are the top. Layers of one
level (features and sim) do not include each other.

--graphviz DOT: the file `cmake --graphviz=DOT` wrote (in the build folder). Every link between
underfoot_* libraries, and from a layer's test binary underfoot_tests_<layer>, must point to the same
layer or down (TARGET_LAYER below; a test binary may also link the simulators), and the graph of all
targets must have no cycle.

Exit status 0 when everything holds, 1 with every violation listed, 2 on misuse.
"""
import argparse
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent

# Level of each layer, lowest first; one level may hold several layers that do not see each other.
LEVEL = {
    "core": 0,
    "features": 1, "sim": 1,
    "models": 2,
    "io": 3,
    "eval": 4,
    "pipelines": 5,
    "top": 6,
}
# The folders of the top: they may include every layer (but tests/support only for tests).
TOP_DIRS = ("src/cli", "bindings", "firmware", "bench", "tools", "tests/cli", "fuzz")
# CMake library -> layer.
TARGET_LAYER = {
    "underfoot_core": "core",
    "underfoot_features": "features",
    "underfoot_impact_pad": "features",
    "underfoot_sim": "sim",
    "underfoot_models": "models",
    "underfoot_models_train": "models",
    "underfoot_embedded_check": "models",
    "underfoot_io": "io",
    "underfoot_eval": "eval",
    "underfoot_pipelines": "pipelines",
}
INCLUDE = re.compile(r'^\s*#\s*include\s+"underfoot/([a-z_]+)/', re.M)
SOURCES = ("*.hpp", "*.cpp", "*.h", "*.cc")


def layer_of(rel):
    """The layer of a repository-relative path, or None when the file is outside the layered tree."""
    s = rel.as_posix()
    if any(s == d or s.startswith(d + "/") for d in TOP_DIRS):
        return "top"
    parts = rel.parts
    if parts[0] in ("src", "tests") and len(parts) > 2:
        return parts[1] if parts[1] in LEVEL else ("support" if parts[1] == "support" else None)
    if parts[0] == "src":
        return "top" if rel.suffix == ".cpp" else None
    return None


def check_includes():
    problems = []
    files = []
    if (ROOT / "include").exists():
        problems.append("include/: headers live in the folder of their layer, src/<layer>/include/underfoot/<layer>/")
    for base in ("src", "tests", "bindings", "firmware", "bench", "tools", "fuzz"):
        d = ROOT / base
        if d.is_dir():
            for pat in SOURCES:
                files.extend(d.rglob(pat))
    for f in sorted(set(files)):
        rel = f.relative_to(ROOT)
        if any(p.startswith("build") for p in rel.parts):
            continue
        layer = layer_of(rel)
        if layer is None or layer == "support":
            continue
        if layer not in LEVEL:
            problems.append(f"{rel}: folder '{layer}' is not a layer of scripts/check_layers.py (LEVEL)")
            continue
        parts = rel.parts
        if len(parts) > 4 and parts[0] == "src" and parts[2] == "include" and (parts[3] != "underfoot" or parts[4] != layer):
            problems.append(f"{rel}: a header of src/{layer}/ must be under src/{layer}/include/underfoot/{layer}/")
        text = f.read_text(errors="replace")
        for m in INCLUDE.finditer(text):
            target = m.group(1)
            line = text.count("\n", 0, m.start()) + 1
            if target not in LEVEL:
                problems.append(f"{rel}:{line}: includes underfoot/{target}/, which is not a layer")
            elif LEVEL[target] > LEVEL[layer]:
                problems.append(f"{rel}:{line}: {layer} includes underfoot/{target}/, a higher layer")
            elif target == "sim" and rel.parts[0] == "tests":
                continue  # the simulators are every layer's test data (docs/architecture.md, Layers)
            elif LEVEL[target] == LEVEL[layer] and target != layer:
                problems.append(f"{rel}:{line}: {layer} includes underfoot/{target}/, a layer of its own level")
    return problems, len(files)


def check_graph(dot_path):
    """Links between underfoot libraries point down; no cycle among all targets."""
    text = pathlib.Path(dot_path).read_text()
    names = dict(re.findall(r'"(node\d+)"\s*\[\s*label\s*=\s*"([^"]+)"', text))
    # A target's edge to itself is not a link: CMake draws one for an executable that a build step
    # of its own runs (gtest_discover_tests).
    edges = [(names.get(a, a), names.get(b, b)) for a, b in re.findall(r'"(node\d+)"\s*->\s*"(node\d+)"', text) if a != b]
    problems = []

    def target_layer(t):
        # A layer's test binary (tests/CMakeLists.txt) is of that layer.
        if t.startswith("underfoot_tests_") and t[len("underfoot_tests_"):] in LEVEL:
            return t[len("underfoot_tests_"):]
        return TARGET_LAYER.get(t)

    for a, b in edges:
        la, lb = target_layer(a), target_layer(b)
        if la is None or lb is None:
            continue
        if a.startswith("underfoot_tests_") and b == "underfoot_sim":
            continue  # the simulators are every layer's test data
        if LEVEL[lb] > LEVEL[la] or (LEVEL[lb] == LEVEL[la] and la != lb):
            problems.append(f"CMake: {a} ({la}) links {b} ({lb}): not a lower layer")
    graph = {}
    for a, b in edges:
        graph.setdefault(a, []).append(b)
    state = {}

    def visit(n, path):
        state[n] = 1
        for m in graph.get(n, []):
            if state.get(m) == 1:
                problems.append("CMake: a cycle: " + " -> ".join(path[path.index(m):] + [m]) if m in path else f"CMake: a cycle through {m}")
            elif m not in state:
                visit(m, path + [m])
        state[n] = 2

    for n in list(graph):
        if n not in state:
            visit(n, [n])
    return problems, len(edges)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--graphviz", help="the .dot file of `cmake --graphviz`")
    a = ap.parse_args()
    problems, nfiles = check_includes()
    nedges = 0
    if a.graphviz:
        if not pathlib.Path(a.graphviz).is_file():
            print(f"check_layers: {a.graphviz} does not exist", file=sys.stderr)
            return 2
        graph_problems, nedges = check_graph(a.graphviz)
        problems += graph_problems
    if problems:
        print(f"check_layers: {len(problems)} violation(s) of the layering (docs/architecture.md, Layers):", file=sys.stderr)
        for p in problems:
            print(f"  {p}", file=sys.stderr)
        return 1
    print(f"check_layers: {nfiles} files, no include pointing up" +
          (f"; {nedges} CMake links, none pointing up, no cycle" if a.graphviz else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
