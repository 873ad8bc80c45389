"""The package's layers: lower layers never import higher ones, and no module imports itself
back through a circle. Every import counts, including those inside functions (imported lazily
for speed, they are still a dependency)."""

import ast
from pathlib import Path


PACKAGE = Path(__file__).resolve().parents[1] / "evkat"

#: Layer of each top-level part of the package, lowest first (docs/architecture.md draws them).
LAYERS = {
    "errors": 0, "config": 0, "limits": 0, "files": 0, "jit": 0, "__init__": 0,
    "astro": 1, "devices": 1,
    "sky": 2,
    "pictures": 3,
    "night": 4,
    "commands": 5, "web": 5, "cli": 5, "__main__": 5,
    "validation": 6,
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path):
    """Absolute names of the evkat modules (or packages) a file imports."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "evkat":
                    yield alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "evkat":
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                yield sub if _exists(sub) else target


def _exists(module: str) -> bool:
    path = PACKAGE.parent.joinpath(*module.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def _graph():
    graph = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        graph[_module_name(path)] = set(_imports(path)) - {_module_name(path)}
    return graph


def _layer(module: str) -> int:
    parts = module.split(".")
    top = parts[1] if len(parts) > 1 else "__init__"
    assert top in LAYERS, f"{module} is in no layer: add its folder to LAYERS and the docs"
    return LAYERS[top]


def test_graph_is_read():
    graph = _graph()
    # A sanity check that the parser sees real edges, so the tests below cannot pass on nothing.
    assert "evkat.sky" in graph["evkat.pictures.render"]
    assert any(m.startswith("evkat.astro") for m in graph["evkat.night.twilight"])


def test_no_import_from_a_lower_layer_to_a_higher_one():
    upward = [f"{a} imports {b}" for a, deps in _graph().items() for b in deps
              if _layer(b) > _layer(a)]
    assert not upward, "\n".join(upward)


def _part(module: str) -> str:
    return (module.split(".") + [""])[1]


def test_devices_and_astronomy_are_independent():
    crossing = [f"{a} imports {b}" for a, deps in _graph().items() for b in deps
                if {_part(a), _part(b)} == {"astro", "devices"}]
    assert not crossing, "\n".join(crossing)


def test_no_import_circle():
    graph = _graph()
    # A package's __init__ importing its own submodules (re-exports) is not a circle.
    def deps(m):
        return {d for d in graph.get(m, ()) if not m.startswith(d + ".") and d in graph}
    state, cycles = {}, []

    def visit(m, stack):
        state[m] = 1
        stack.append(m)
        for d in sorted(deps(m)):
            if state.get(d) == 1:
                cycles.append(" -> ".join(stack[stack.index(d):] + [d]))
            elif d not in state:
                visit(d, stack)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    assert not cycles, "\n".join(cycles)


_KERNEL_DECORATORS = {"njit", "jit", "guvectorize", "vectorize", "lazy"}


def _decorator_name(node) -> str:
    node = node.func if isinstance(node, ast.Call) else node
    return node.attr if isinstance(node, ast.Attribute) else getattr(node, "id", "")


def _imports_jit(node) -> bool:
    """``from evkat import jit``, ``from .. import jit``, ``from evkat.jit import ...``."""
    if not isinstance(node, ast.ImportFrom):
        return False
    if node.module == "evkat.jit" or (node.level and node.module == "jit"):
        return True
    package = node.module == "evkat" or (node.level and node.module is None)
    return package and any(a.name == "jit" for a in node.names)


def test_every_module_with_kernels_imports_jit_before_them():
    """numba picks a kernel's cache folder when its decorator runs: ``evkat.jit`` (Evkat's user
    cache, never the installed package) must be imported by then. Each module with compiled
    kernels imports it itself, above its first kernel, rather than through another import
    (``evkat.sky`` loads its modules lazily, so ``from .. import sky`` no longer brings it)."""
    missing, checked = [], 0
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        kernels = [n.lineno for n in ast.walk(tree)
                   if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
                   and any(_decorator_name(d) in _KERNEL_DECORATORS for d in n.decorator_list)]
        if not kernels or path.name == "jit.py":
            continue
        checked += 1
        imports = [n.lineno for n in ast.walk(tree) if _imports_jit(n)]
        if not imports or min(imports) > min(kernels):
            missing.append(f"{path.relative_to(PACKAGE.parent)}: first kernel at line "
                           f"{min(kernels)}, evkat.jit imported at {imports or 'no line'}")
    assert checked >= 5  # the model, the measured mode, the renderer, the objects, the display
    assert not missing, "\n".join(missing)


def test_the_sky_package_resolves_every_name_it_lists():
    """``evkat.sky`` imports its modules at first use: each listed name is its module's own, and
    every module of the folder is reachable as an attribute."""
    import importlib

    from evkat import sky

    files = {p.stem for p in (PACKAGE / "sky").glob("*.py")} - {"__init__"}
    assert set(sky._MODULES) == files
    for module, names in sky._PUBLIC.items():
        home = importlib.import_module(f"evkat.sky.{module}")
        for name in names:
            assert getattr(sky, name) is getattr(home, name), name
    assert set(dir(sky)) >= set(sky.__all__) | files
