"""No import cycles inside routekit (issue 28, item 8).

The test reads every module of the installed package with :mod:`ast` and draws an edge for every import of
another routekit module -- at module level or inside a function (a lazy import that closes a loop is still a
loop: it only moves the failure to the call that first runs it). Imports under ``if TYPE_CHECKING:`` are left
out, since they never run. A strongly connected component of two or more modules, or a module importing itself,
is a cycle.
"""

from __future__ import annotations

import ast
import importlib.util
import pkgutil
from pathlib import Path

import networkx as nx

import routekit


def _modules() -> dict[str, Path]:
    found = {"routekit": Path(routekit.__file__)}
    for info in pkgutil.walk_packages(routekit.__path__, "routekit."):
        spec = importlib.util.find_spec(info.name)
        found[info.name] = Path(spec.origin)
    return found


def _type_checking_only(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(name: str, path: Path, modules: set[str]) -> set[str]:
    """The routekit modules ``name`` imports (``from pkg import mod`` counts as importing ``pkg.mod``)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()

    def visit(node):
        if isinstance(node, ast.If) and _type_checking_only(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name in modules:
                    out.add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                if sub in modules:
                    out.add(sub)
                elif target in modules:
                    out.add(target)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(path.read_text(encoding="utf-8"), filename=str(path)))
    return out


def import_graph() -> nx.DiGraph:
    modules = _modules()
    graph = nx.DiGraph()
    graph.add_nodes_from(modules)
    for name, path in modules.items():
        graph.add_edges_from((name, target) for target in _imports(name, path, set(modules)))
    return graph


def test_the_walk_sees_the_package():
    graph = import_graph()
    assert {"routekit.segment.crf", "routekit.backend.decoding", "routekit.follow.dagger"} <= set(graph)
    assert graph.has_edge("routekit.segment.crf", "routekit.segment.tagging")  # relative imports resolve
    assert graph.has_edge("routekit.backend.cli", "routekit.segment.cli")  # absolute ones too


def cycles(graph: nx.DiGraph) -> set[frozenset[str]]:
    found = {frozenset(c) for c in nx.strongly_connected_components(graph) if len(c) > 1}
    return found | {frozenset([n]) for n in graph if graph.has_edge(n, n)}


def test_no_import_cycle():
    new = cycles(import_graph())
    assert not new, "import cycles: " + "; ".join(" <-> ".join(sorted(c)) for c in new)


def test_the_segment_crf_loop_is_broken():
    """crf -> tagging -> crfsuite_model -> crf (for _CRF_HEADER) was the loop issue 28 names."""
    graph = import_graph()
    assert not graph.has_edge("routekit.segment.crfsuite_model", "routekit.segment.crf")


def test_a_lazy_import_that_closes_a_loop_is_found(tmp_path):
    """The walk counts imports inside functions: the kind of loop crfsuite_model -> crf used to be."""
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("from .b import f\n")
    b.write_text("def f():\n    from .a import g\n")
    names = {"p.a", "p.b"}
    assert _imports("p.a", a, names) == {"p.b"} and _imports("p.b", b, names) == {"p.a"}
