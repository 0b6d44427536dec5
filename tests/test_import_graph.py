"""The modules of python/deploydyn import each other without a cycle, and no package imports one
above it in the layer table :data:`LAYERS`.

Every module is parsed with ``ast`` (nothing is imported); every ``import`` and ``from ... import``
counts, at module level, under ``if TYPE_CHECKING`` and inside functions alike, so a cycle or an
upward import cannot be hidden by moving an import into a function.
"""

from __future__ import annotations

import ast
from pathlib import Path

PKG = "deploydyn"
PKG_DIR = Path(__file__).resolve().parents[1] / "python" / PKG

Edge = tuple[str, int]  # (imported module, line of the import)


def package_modules(pkg_dir: Path = PKG_DIR) -> dict[str, Path | None]:
    """Module name -> source file (None for the compiled extension, which imports nothing)."""
    mods: dict[str, Path | None] = {}
    for p in sorted(pkg_dir.rglob("*.py")):
        parts = list(p.relative_to(pkg_dir).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join([PKG, *parts])] = p
    for p in pkg_dir.glob("*.so"):
        mods.setdefault(f"{PKG}.{p.name.split('.')[0]}", None)
    for p in pkg_dir.glob("*.pyi"):
        mods.setdefault(f"{PKG}.{p.stem}", None)
    return mods


def _imports(name: str, path: Path, modules: dict[str, Path | None]) -> list[Edge]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_pkg = path.name == "__init__.py"
    package = name if is_pkg else name.rpartition(".")[0]
    out: list[Edge] = []

    def known(target: str) -> str | None:
        while target and target not in modules:
            target = target.rpartition(".")[0]
        return target or None

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == PKG or alias.name.startswith(PKG + "."):
                    target = known(alias.name)
                    if target:
                        out.append((target, node.lineno))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if source != PKG and not source.startswith(PKG + "."):
                continue
            for alias in node.names:
                sub = f"{source}.{alias.name}"
                target = sub if sub in modules else known(source)  # a submodule, or a name of source
                if target:
                    out.append((target, node.lineno))
    return out


def import_graph(pkg_dir: Path = PKG_DIR) -> dict[str, list[Edge]]:
    """Module -> the package modules it imports (with the line of each import)."""
    modules = package_modules(pkg_dir)
    return {m: (_imports(m, p, modules) if p is not None else []) for m, p in modules.items()}


def find_cycle(graph: dict[str, list[Edge]]) -> list[tuple[str, int]] | None:
    """One cycle as ``[(module, line of its import of the next), ...]``, or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    stack: list[tuple[str, int]] = []

    def visit(m: str) -> list[tuple[str, int]] | None:
        state[m] = 1
        for target, line in graph.get(m, []):
            stack.append((m, line))
            if state.get(target) == 1:
                start = next(i for i, (x, _) in enumerate(stack) if x == target)
                return stack[start:]
            if target not in state:
                found = visit(target)
                if found:
                    return found
            stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state:
            found = visit(m)
            if found:
                return found
    return None


def describe(cycle: list[tuple[str, int]]) -> str:
    hops = [f"{m} (line {line})" for m, line in cycle]
    return " -> ".join([*hops, cycle[0][0]])


#: The layers of the package, top first: a module may import modules of its own layer and of the
#: layers below, never of a layer above. A package (``io``, ``plots``, ``sweeps``, ``design``,
#: ``cli``) is one entry: its modules import each other freely (without a cycle). The root module
#: (``deploydyn/__init__.py``, whose names load lazily from the layers below) and ``__main__`` sit
#: on top.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("", "__main__"),
    ("cli",),
    ("design",),
    ("sweeps", "io"),
    ("plots",),
    ("api", "results", "config"),
    ("keypath", "errors", "_util", "_output"),
    ("_extras", "_version", "_startsig", "_core"),
)
#: Imports that are refused whatever the layers say: (importer, imported).
FORBIDDEN: tuple[tuple[str, str], ...] = (("plots", "sweeps"), ("plots", "design"))


def unit(module: str) -> str:
    """The entry of :data:`LAYERS` a module belongs to: ``deploydyn.io.aem`` -> ``io``."""
    parts = module.split(".")
    assert parts[0] == PKG, module
    return parts[1] if len(parts) > 1 else ""


def layer_of(module: str, layers: tuple[tuple[str, ...], ...] = LAYERS) -> int:
    """Index of the module's layer (0 the top); a module no layer lists is an error."""
    u = unit(module)
    for i, names in enumerate(layers):
        if u in names:
            return i
    raise AssertionError(f"{module}: {u!r} is in no layer of the table; add it to LAYERS")


def layer_violations(
    graph: dict[str, list[Edge]],
    layers: tuple[tuple[str, ...], ...] = LAYERS,
    forbidden: tuple[tuple[str, str], ...] = FORBIDDEN,
) -> list[str]:
    """Every import of a layer above the importer's, and every forbidden import, one line each."""
    out = []
    for m in sorted(graph):
        for target, line in graph[m]:
            a, b = unit(m), unit(target)
            if a == b:
                continue
            if (a, b) in forbidden:
                out.append(f"{m} (line {line}) imports {target}: {a} never imports {b}")
            elif layer_of(target, layers) < layer_of(m, layers):
                out.append(f"{m} (line {line}) imports {target}, a layer above it")
    return out


def test_the_package_import_graph_is_acyclic():
    graph = import_graph()
    assert f"{PKG}.api" in graph and f"{PKG}.sweeps" in graph, sorted(graph)
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + describe(cycle)


def test_no_package_imports_one_above_it():
    graph = import_graph()
    for m in graph:
        layer_of(m)  # every module is in the table
    assert {unit(m) for m in graph} == {u for names in LAYERS for u in names}, "a layer names no module"
    bad = layer_violations(graph)
    assert bad == [], "\n".join(bad)


def test_the_layer_check_reports_an_upward_and_a_forbidden_import():
    g: dict[str, list[Edge]] = {
        f"{PKG}.config": [(f"{PKG}.errors", 1), (f"{PKG}.results", 2)],  # down, then the same layer
        f"{PKG}.plots.report": [(f"{PKG}.plots.figures", 3), (f"{PKG}.io.aem", 440)],  # up: io
        f"{PKG}.errors": [(f"{PKG}._util", 1)],
        f"{PKG}._util": [],
        f"{PKG}.results": [],
        f"{PKG}.plots.figures": [],
        f"{PKG}.io.aem": [(f"{PKG}.results", 1)],
    }
    assert layer_violations(g) == [f"{PKG}.plots.report (line 440) imports {PKG}.io.aem, a layer above it"]
    # plots and sweeps on one layer: allowed by the layers, refused by FORBIDDEN
    flat = tuple(names for names in LAYERS if "plots" not in names and "sweeps" not in names)
    flat = flat[:3] + (("sweeps", "io", "plots"),) + flat[3:]
    g2: dict[str, list[Edge]] = {f"{PKG}.plots.figures": [(f"{PKG}.sweeps.ledger", 7)], f"{PKG}.sweeps.ledger": []}
    assert layer_violations(g2, flat) == [
        f"{PKG}.plots.figures (line 7) imports {PKG}.sweeps.ledger: plots never imports sweeps"
    ]
    assert layer_violations(g2, flat, forbidden=()) == []
    # the bottom importing the layer above it (as _extras once imported errors)
    assert layer_violations({f"{PKG}._extras": [(f"{PKG}.errors", 14)], f"{PKG}.errors": []}) == [
        f"{PKG}._extras (line 14) imports {PKG}.errors, a layer above it"
    ]
    try:
        layer_of(f"{PKG}.newmodule")
    except AssertionError as e:
        assert "in no layer" in str(e)
    else:  # pragma: no cover
        raise AssertionError("a module outside the table passed")


def test_the_graph_sees_function_level_and_type_checking_imports():
    graph = import_graph()
    targets = {m: {t for t, _ in edges} for m, edges in graph.items()}
    assert f"{PKG}.cli.sweep" in targets[f"{PKG}.cli"]  # imported inside a function
    assert f"{PKG}.results" in targets[f"{PKG}.plots.figures"]  # imported under TYPE_CHECKING
    assert f"{PKG}._core" in targets[f"{PKG}._version"]  # `from . import _core`: the submodule
    assert f"{PKG}.plots" in targets[f"{PKG}.io.results_dir"]  # `from ..plots import`: the package


def test_find_cycle_reports_a_cycle():
    graph = {"a": [("b", 3)], "b": [("c", 7)], "c": [("a", 1)], "d": [("a", 2)]}
    cycle = find_cycle(graph)
    assert cycle is not None
    assert describe(cycle) == "a (line 3) -> b (line 7) -> c (line 1) -> a"
    assert find_cycle({"a": [("b", 1)], "b": [], "c": [("a", 1), ("b", 2)]}) is None


def test_importing_the_package_itself_counts(tmp_path):
    pkg = tmp_path / PKG
    pkg.mkdir()
    (pkg / "__init__.py").write_text("from .a import f\n")
    (pkg / "a.py").write_text("def f():\n    from . import __version__\n    return __version__\n")
    cycle = find_cycle(import_graph(pkg))
    assert cycle is not None and {m for m, _ in cycle} == {PKG, f"{PKG}.a"}


def test_relative_imports_in_a_subpackage_resolve(tmp_path):
    pkg = tmp_path / PKG
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "top.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from .leaf import g\n")
    (pkg / "sub" / "leaf.py").write_text("from .. import top\nfrom ..top import x\nfrom . import other\n")
    (pkg / "sub" / "other.py").write_text("")
    graph = import_graph(pkg)
    assert {t for t, _ in graph[f"{PKG}.sub"]} == {f"{PKG}.sub.leaf"}
    assert [t for t, _ in graph[f"{PKG}.sub.leaf"]] == [f"{PKG}.top", f"{PKG}.top", f"{PKG}.sub.other"]


def test_matplotlib_is_imported_only_by_the_plotting_modules():
    users = set()
    for name, path in package_modules().items():
        if path is None:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            mods = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom) and not node.level
                else []
            )
            if any(m == "matplotlib" or m.startswith("matplotlib.") for m in mods):
                users.add(name)
    assert users == {f"{PKG}.plots.figures", f"{PKG}.sweeps.plots", f"{PKG}.design.output"}
