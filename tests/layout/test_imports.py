"""The layout as an architecture: which package may import which, and no import circles.

Product code (phong_core, the add-on phong_compare, phong_tools' batch, scenes, plugin,
extract and demo) never imports the rigs (phong_tools' bench, oracles, studies, packaging), and
no module reaches itself through the imports of others, lazy imports inside functions included.
The graph is read from the source with ast, so nothing is imported to check it.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = {"phong_core": ROOT / "phong_core", "phong_compare": ROOT / "addon" / "phong_compare",
            "phong_tools": ROOT / "phong_tools"}
RIGS = ("phong_tools.bench", "phong_tools.oracles", "phong_tools.studies", "phong_tools.packaging")


def _modules() -> dict[str, Path]:
    mods = {}
    for top, folder in PACKAGES.items():
        for path in folder.rglob("*.py"):
            rel = path.relative_to(folder).with_suffix("")
            parts = [top, *rel.parts]
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join(parts)] = path
    return mods


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The project modules ``name`` imports (module level, in functions, under TYPE_CHECKING)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")
                up = up[: len(up) - (node.level - 1)]
                base = ".".join(up + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


def _graph():
    mods = _modules()
    known = set(mods)
    return {m: _imports(m, p, known) for m, p in mods.items()}


def test_graph_is_read():
    """The reader finds edges it must find (or the other assertions would pass on an empty graph)."""
    g = _graph()
    assert "phong_compare.renders" in g["phong_compare.probes"]
    assert "phong_compare.probes" in g["phong_compare.pipeline"]
    assert "phong_tools.batch.comparing" in g["phong_tools.batch.native"]
    assert "phong_core.scene" in g["phong_tools.scenes.example"]


def test_product_does_not_import_rigs():
    bad = [(m, t) for m, deps in _graph().items() if not m.startswith(RIGS)
           for t in deps if t.startswith(RIGS)]
    assert not bad, "product modules importing test rigs: " + ", ".join(f"{m} -> {t}" for m, t in bad)


def test_core_imports_only_itself():
    bad = [(m, t) for m, deps in _graph().items() if m.startswith("phong_core")
           for t in deps if not t.startswith("phong_core")]
    assert not bad, bad


def test_no_import_circles():
    """No strongly connected component of more than one module (Tarjan's algorithm). A package's
    ``__init__`` importing its own submodules is not a circle: those edges are left out."""
    g = {m: {t for t in deps if not (m == t.rpartition(".")[0] or t == m.rpartition(".")[0])}
         for m, deps in _graph().items()}
    index, low, stack, on, comps = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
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

    for v in sorted(g):
        if v not in index:
            visit(v)
    assert not comps, "import circles: " + "; ".join(" <-> ".join(c) for c in comps)
