"""The package's import graph, read from the source with ast (every import statement, the ones
inside functions included): no two modules import each other, directly or round a circle, and no
module imports another's private (`_name`) names."""
import ast
from pathlib import Path


PACKAGE = Path(__file__).resolve().parents[1] / "impetus_ros"


def module_names(root: Path) -> dict[str, Path]:
    """Dotted module name -> file, for every .py under the package folder `root` (a package is
    its __init__.py)."""
    out = {}
    for f in sorted(root.rglob("*.py")):
        parts = f.relative_to(root.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def imports_of(name: str, path: Path, modules) -> list[tuple[str, str | None, int]]:
    """(imported module, imported name or None, line) for each import in the file that reaches a
    module of `modules`. `from a import b` imports module a.b when there is one, else name b of a."""
    is_package = path.name == "__init__.py"
    here = name.split(".") if is_package else name.split(".")[:-1]  # the package that `from .` names
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                target = nearest_module(alias.name, modules)
                if target:
                    found.append((target, None, node.lineno))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[:len(here) - node.level + 1] if node.level > 1 else here
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module
            for alias in node.names:
                sub = f"{source}.{alias.name}"
                if sub in modules:
                    found.append((sub, None, node.lineno))
                else:
                    target = nearest_module(source, modules)
                    if target:
                        found.append((target, alias.name, node.lineno))
    return found


def nearest_module(dotted: str, modules) -> str | None:
    """The longest prefix of `dotted` that is one of `modules` (import a.b.c loads a.b.c)."""
    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        if ".".join(parts[:k]) in modules:
            return ".".join(parts[:k])
    return None


def import_graph(root: Path):
    """(module -> set of modules it imports, [(module, line, 'from x import _y')] private imports).
    A private module (`_m.py`) is private to the package it sits in."""
    modules = module_names(root)
    graph, private = {m: set() for m in modules}, []
    for name, path in modules.items():
        for target, imported, line in imports_of(name, path, modules):
            if target == name:
                continue
            graph[name].add(target)
            parent, leaf = target.rpartition(".")[::2]
            if imported and is_private(imported):
                private.append((name, line, f"from {target} import {imported}"))
            elif is_private(leaf) and not name.startswith(parent + "."):
                private.append((name, line, f"import {target}"))
    return graph, private


def is_private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan), each sorted: every
    module in one reaches every other through imports."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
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
    return sorted(out)


# ---- the finder itself, on graphs and a package made up here --------------------------------------
def test_the_cycle_finder_finds_circles_and_only_circles():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": set(), "d": {"a", "c"}}) == []
    assert cycles({"a": {"b"}, "b": {"a"}}) == [["a", "b"]]
    # a three-module circle with a tail into it and a second, separate pair
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a", "x"}, "t": {"a"}, "x": set(), "p": {"q"}, "q": {"p", "x"}}
    assert cycles(graph) == [["a", "b", "c"], ["p", "q"]]


def test_the_reader_sees_every_kind_of_import(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    files = {
        "__init__.py": "from .a import A\n",
        "a.py": "import os\nA = 1\n\ndef later():\n    from .sub import b  # inside a function\n",
        "sub/__init__.py": "",
        "sub/b.py": "from ..c import _hidden, shown\n",
        "c.py": "import pkg.sub.b\n_hidden = shown = 0\n",
        "d.py": "from pkg import a\nfrom . import sub\nfrom pkg.a import __doc__\nfrom .sub import _own\n",
        "sub/_own.py": "",
        "sub/e.py": "from . import _own\n",
    }
    for name, text in files.items():
        (pkg / name).write_text(text)
    graph, private = import_graph(pkg)
    assert graph == {"pkg": {"pkg.a"}, "pkg.a": {"pkg.sub.b"}, "pkg.sub": set(), "pkg.sub.b": {"pkg.c"},
                     "pkg.c": {"pkg.sub.b"}, "pkg.d": {"pkg.a", "pkg.sub", "pkg.sub._own"},
                     "pkg.sub._own": set(), "pkg.sub.e": {"pkg.sub._own"}}
    assert cycles(graph) == [["pkg.c", "pkg.sub.b"]]
    # sub/_own.py is private to pkg.sub: pkg.sub.e may import it, pkg.d may not
    assert sorted(private) == [("pkg.d", 4, "import pkg.sub._own"), ("pkg.sub.b", 1, "from pkg.c import _hidden")]


# ---- the package ----------------------------------------------------------------------------------
def test_no_import_circles_and_no_private_names_across_modules():
    graph, private = import_graph(PACKAGE)
    assert len(graph) > 50  # the walk found the package
    assert cycles(graph) == []
    assert private == []
