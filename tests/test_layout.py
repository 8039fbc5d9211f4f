"""The layout a newcomer reads: no import cycle between rths's modules (function-level imports
included), no module much over 500 lines, and a command line that imports only what it uses."""

import ast
import subprocess
import sys

from helpers import ROOT

PACKAGE = ROOT / "rths"
MAX_LINES = 560


def _modules():
    mods = {}
    for f in PACKAGE.rglob("*.py"):
        rel = f.relative_to(ROOT).with_suffix("")
        parts = rel.parts[:-1] if rel.parts[-1] == "__init__" else rel.parts
        mods[".".join(parts)] = f
    return mods


def import_graph():
    """{module: {module it imports}} for rths's own modules, from the AST."""
    mods = _modules()
    edges = {m: set() for m in mods}
    for m, f in mods.items():
        package = m if f.name == "__init__.py" else m.rpartition(".")[0]
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    stem = ".".join(base + ([node.module] if node.module else []))
                else:
                    stem = node.module or ""
                targets = [f"{stem}.{a.name}" if f"{stem}.{a.name}" in mods else stem for a in node.names]
            for t in targets:
                while t and t not in mods:
                    t = t.rpartition(".")[0]
                # a package re-exporting its own children is not a cycle
                if t and t != m and not m.startswith(t + ".") and t.startswith("rths"):
                    edges[m].add(t)
    return edges


def cycles(edges):
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]
    for root in edges:
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(edges[w]))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_the_import_graph_has_no_cycle():
    assert cycles(import_graph()) == []


def package_graph(edges):
    """{package: {package it imports}}: rths.blocks.compose counts as rths.blocks; a top-level
    module (rths.cli) is its own node."""
    def package(m):
        return ".".join(m.split(".")[:2])

    out = {package(m): set() for m in edges}
    for m, targets in edges.items():
        out[package(m)] |= {package(t) for t in targets if package(t) != package(m)}
    return out


def test_the_packages_import_in_one_direction():
    """No cycle between packages either: the layers (blocks < config models < results < ... <
    study < commands) are a newcomer's map of who may use whom."""
    graph = package_graph({m: ts for m, ts in import_graph().items() if "__pycache__" not in m})
    assert cycles(graph) == []
    assert "rths.study" not in graph["rths.results"] and "rths.blocks" not in graph["rths.controllers"]


def test_the_cycle_finder_finds_one():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_module_is_much_over_500_lines():
    long = {str(f.relative_to(ROOT)): n for f in PACKAGE.rglob("*.py")
            if (n := len(f.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert not long, long


def _imported(code):
    probe = code + ("\nimport sys\nprint('loaded:' + ','.join(sorted(m for m in ('numba', 'pandas', 'scipy', "
                    "'matplotlib', 'pyarrow') if m in sys.modules)))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=ROOT)
    line = [x for x in out.stdout.splitlines() if x.startswith("loaded:")][-1]
    return set(filter(None, line[len("loaded:"):].split(",")))


def test_the_command_line_and_validation_import_no_simulation_stack():
    assert _imported("import rths.cli") == set()
    # validating a config loads the schema, not the kernels, the tables or the figures
    loaded = _imported("from rths.study import load_studies\nload_studies('rths/examples/baseline.yaml')")
    assert not loaded & {"numba", "pandas", "matplotlib", "pyarrow"}, loaded
