"""The package's layers: every import points down (or within its folder), and none is circular."""
import ast
from pathlib import Path

import dem

PACKAGE = Path(dem.__file__).parent
#: dem.<folder> → its floor; the foundation modules (errors, paths, version) are below all
FLOORS = {"errors": 0, "paths": 0, "version": 0, "model": 1, "core": 2, "banana": 3, "study": 4, "faces": 5}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py") if p.parent.name != "__pycache__"}
SOURCES = {m: p for m, p in MODULES.items() if m not in ("dem", "dem.__main__")}


def imports(path: Path) -> set:
    """The dem modules that ``path`` imports (anywhere in it, functions included)."""
    name = module_name(path)
    package = (name if path.name == "__init__.py" else name.rpartition(".")[0]).split(".")
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "dem"}
        elif isinstance(node, ast.ImportFrom):
            base = ".".join(package[:len(package) - node.level + 1] + [node.module or ""]).strip(".") \
                if node.level else node.module
            if base.split(".")[0] == "dem":
                found |= {f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names}
    return found


def floor(module: str) -> int:
    return FLOORS[module.split(".")[1]]


def test_every_module_sits_on_a_floor():
    assert {m.split(".")[1] for m in SOURCES} <= set(FLOORS), "a module of dem/ outside the layers"


def test_imports_point_down():
    up = [(m, i) for m, p in SOURCES.items() for i in imports(p)
          if i not in ("dem",) and floor(i) > floor(m)]
    assert not up, f"imports that reach up a layer: {up}"


def test_no_import_cycle():
    graph = {m: {i for i in imports(p) if i in SOURCES and i != m} for m, p in SOURCES.items()}
    state = {}

    def visit(m, path):
        state[m] = "open"
        for n in graph[m]:
            if state.get(n) == "open":
                raise AssertionError(f"import cycle: {' → '.join(path[path.index(n):] + [n])}")
            if n not in state:
                visit(n, path + [n])
        state[m] = "done"
    for m in graph:
        if m not in state:
            visit(m, [m])


def test_the_generic_run_loop_sends_a_screen_scene_to_dem_run():
    """``dem.run`` is the one place that dispatches; the trajectory loop refuses a deck by name."""
    import pytest

    from dem.core.trajectory import run
    scene = dem.scenes.banana_screen(22.0, 2.2, 39.0, fidelity="quick", seed=0)
    with pytest.raises(ValueError, match=r"Scene.screen: .*dem.run\(scene\)"):
        run(scene)
